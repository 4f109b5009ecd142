//! Passive exploration (Eq. 7): a uniformly random location.

use rand::RngExt;

use crate::{EpisodeRng, Exploration, Policy};

pub struct Passive;

impl Policy for Passive {
    fn name(&self) -> &'static str {
        "passive"
    }

    fn reads_locations(&self) -> bool {
        false
    }

    fn choose(&self, exploration: &Exploration, rng: &mut EpisodeRng) -> usize {
        rng.random_range(0..exploration.locations())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn draws_every_location_uniformly_whatever_the_beliefs() {
        let mut e = Exploration::new(3, 6, 0.6);
        // Make one location very interesting and one very familiar: passive ignores both.
        e.observe(2, &[0.8f64.ln(), 0.1f64.ln(), 0.1f64.ln()]);
        assert!(!Passive.uses_interestingness());
        let mut rng = EpisodeRng::seed_from_u64(11);
        let mut hits = [0usize; 6];
        for _ in 0..6000 {
            hits[Passive.choose(&e, &mut rng)] += 1;
        }
        for h in hits {
            assert!((850..1150).contains(&h), "{hits:?}");
        }
    }
}
