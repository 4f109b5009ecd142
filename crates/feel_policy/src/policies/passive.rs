//! Passive exploration (Eq. 7): a uniformly random location.

use rand::RngExt;

use crate::{EpisodeRng, Exploration, Policy};

pub struct Passive;

impl Policy for Passive {
    fn name(&self) -> &'static str {
        "passive"
    }

    fn choose(&self, exploration: &Exploration, rng: &mut EpisodeRng) -> usize {
        rng.random_range(0..exploration.locations())
    }
}
