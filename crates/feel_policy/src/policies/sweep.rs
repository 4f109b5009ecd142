//! Sweep (a control beyond the paper): the locations in a uniformly random
//! order, none repeated until every one has been touched — a uniformly
//! random choice among the least-visited locations.

use rand::RngExt;

use crate::{EpisodeRng, Exploration, Policy};

pub struct Sweep;

impl Policy for Sweep {
    fn name(&self) -> &'static str {
        "sweep"
    }

    fn reads_locations(&self) -> bool {
        false
    }

    fn choose(&self, exploration: &Exploration, rng: &mut EpisodeRng) -> usize {
        let visits = exploration.visits();
        let least = visits.iter().copied().min().unwrap_or(0);
        let candidates = visits.iter().filter(|&&v| v == least).count();
        let chosen = rng.random_range(0..candidates);
        visits.iter().enumerate().filter(|(_, v)| **v == least).nth(chosen).map_or(0, |(s, _)| s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn touches_every_location_once_before_any_twice() {
        let mut rng = EpisodeRng::seed_from_u64(5);
        let mut e = Exploration::new(3, 7, 0.99);
        let flat = [-(3f64).ln(); 3];
        let mut order = vec![3];
        e.observe(3, &flat);
        for _ in 0..13 {
            let s = Sweep.choose(&e, &mut rng);
            e.observe(s, &flat);
            order.push(s);
        }
        let mut first: Vec<usize> = order[..7].to_vec();
        first.sort_unstable();
        assert_eq!(first, (0..7).collect::<Vec<_>>());
        let mut second: Vec<usize> = order[7..].to_vec();
        second.sort_unstable();
        assert_eq!(second, (0..7).collect::<Vec<_>>());
        assert_ne!(&order[..7], &[3, 0, 1, 2, 4, 5, 6], "not index order");
    }
}
