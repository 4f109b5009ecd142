//! Novelty (Eq. 11): the most interesting location, argmax_s I_t(s).

use crate::{EpisodeRng, Exploration, Policy, pick_best, pick_best_sparse};

pub struct Novelty;

impl Policy for Novelty {
    fn name(&self) -> &'static str {
        "novelty"
    }

    fn uses_interestingness(&self) -> bool {
        true
    }

    fn choose(&self, exploration: &Exploration, rng: &mut EpisodeRng) -> usize {
        let values = exploration.interestingness();
        let better = |a: f64, b: f64| a > b;
        let choice = match exploration.untouched_interestingness() {
            Some(sparse) => pick_best_sparse(values, sparse, better, rng),
            None => pick_best(values, better, rng),
        };
        exploration.location_of_choice(choice)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn leaves_a_location_whose_belief_crossed_the_threshold() {
        let mut e = Exploration::new(3, 5, 0.6);
        e.observe(2, &[0.8f64.ln(), 0.1f64.ln(), 0.1f64.ln()]);
        let mut rng = EpisodeRng::seed_from_u64(1);
        let mut seen = [false; 5];
        for _ in 0..200 {
            let s = Novelty.choose(&e, &mut rng);
            assert_ne!(s, 2);
            seen[s] = true;
        }
        // The four untouched locations tie and are all chosen: not index order.
        assert_eq!(seen, [true, true, false, true, true]);
    }

    #[test]
    fn below_the_threshold_it_returns_to_a_growing_belief() {
        // β = 0.9: location 1's belief grows toward β but stays below it; the
        // product of two errors below β is positive and largest where... the
        // error is most negative: the untouched locations (1/3 − 0.9)².
        let mut e = Exploration::new(3, 3, 0.9);
        e.observe(1, &[0.5f64.ln(), 0.25f64.ln(), 0.25f64.ln()]);
        let i = e.interestingness();
        assert!(i[0] > i[1] && (i[0] - i[2]).abs() < 1e-15);
        let mut rng = EpisodeRng::seed_from_u64(2);
        assert_ne!(Novelty.choose(&e, &mut rng), 1);
    }
}
