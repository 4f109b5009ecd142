//! Familiarity (Eq. 10): the least interesting location, argmin_s I_t(s).

use crate::{EpisodeRng, Exploration, Policy, pick_best, pick_best_sparse};

pub struct Familiarity;

impl Policy for Familiarity {
    fn name(&self) -> &'static str {
        "familiarity"
    }

    fn uses_interestingness(&self) -> bool {
        true
    }

    fn choose(&self, exploration: &Exploration, rng: &mut EpisodeRng) -> usize {
        let values = exploration.interestingness();
        let better = |a: f64, b: f64| a < b;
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
    fn goes_where_the_belief_just_crossed_the_threshold() {
        // β = 0.6: location 2's belief crosses β, its I turns negative; every
        // other location keeps (1/N − β)² > 0.
        let mut e = Exploration::new(3, 5, 0.6);
        e.observe(2, &[0.8f64.ln(), 0.1f64.ln(), 0.1f64.ln()]);
        let mut rng = EpisodeRng::seed_from_u64(1);
        assert_eq!(Familiarity.choose(&e, &mut rng), 2);
    }
}
