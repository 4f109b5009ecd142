//! Where to touch next (paper §III-D, METHOD.md §4).
//!
//! An [`Exploration`] holds what a policy may look at: the global posterior,
//! the location-resolved beliefs `B_t[s][n]` (the posterior from the contacts
//! made at location s only), the prediction errors `e_t(s) = B_t[s][ĉ_t] − β`
//! (Eq. 9) and the interestingness I_t(s) = e_{t−1}(s) · e_t(s) (Eq. 8). A
//! [`Policy`] chooses the next location from it; ties are broken uniformly at
//! random with the episode's own random stream.
//!
//! Pure: no files, no clock, no global randomness, no printing.
//!
//! ```
//! use feel_policy::{Exploration, EpisodeRng, policy_by_name};
//! use rand::SeedableRng;
//! let novelty = policy_by_name("novelty", None).unwrap();
//! let mut exploration = Exploration::new(6, 30, 0.9);
//! exploration.observe(4, &[-1.0, -2.0, -2.0, -2.0, -2.0, -2.0]);
//! let mut rng = EpisodeRng::seed_from_u64(1);
//! let next = novelty.choose(&exploration, &mut rng);
//! assert!(next < 30);
//! ```

mod exploration;
pub mod policies;
pub mod reference;

pub use exploration::{Evidence, Exploration, ExplorationOptions, Perception, Reading};
pub use policies::{POLICY_NAMES, TrainingLikelihoods, UnknownPolicy, policy_by_name, policy_names};

/// The random stream of one episode: PCG's 128-bit multiplicative
/// generator with the XSL-RR output (portable, seeded, a multiply per
/// draw, 16 bytes of state: an episode starts its stream in nanoseconds).
pub type EpisodeRng = rand_pcg::Pcg64Mcg;

/// An exploration policy: one small module in [`policies`] each.
pub trait Policy: Send + Sync {
    /// Its name on the command line and in results.
    fn name(&self) -> &'static str;

    /// True if it reads the interestingness (results then record it).
    fn uses_interestingness(&self) -> bool {
        false
    }

    /// True if it reads anything per location besides the visits: the
    /// interestingness, prediction errors or location beliefs. For a policy
    /// that says false the off-line engine keeps only the posterior up to
    /// date ([`Exploration::set_posterior_only`]); the safe answer is true.
    fn reads_locations(&self) -> bool {
        true
    }

    /// The next location, 0..locations.
    fn choose(&self, exploration: &Exploration, rng: &mut EpisodeRng) -> usize;
}

/// Index of a uniformly chosen one among the values equal to the best, where
/// `better(a, b)` says a beats b (a strict order: `<` or `>`). One draw from
/// `rng` when there is a tie. A NaN is never the best, unless it comes first
/// (then the first index is returned).
pub fn pick_best(values: &[f64], better: impl Fn(f64, f64) -> bool, rng: &mut EpisodeRng) -> usize {
    use rand::RngExt;
    // The best in four interleaved runs, so that the comparisons do not wait
    // on one another: which of several equal values (+0 and −0) wins does
    // not matter, as the index is found by equality below.
    let keep = |best: f64, v: f64| if better(v, best) { v } else { best };
    let mut lanes = [values[0]; 4];
    let chunks = values.chunks_exact(4);
    let rest = chunks.remainder();
    for chunk in chunks {
        for (lane, &v) in lanes.iter_mut().zip(chunk) {
            *lane = keep(*lane, v);
        }
    }
    let best = rest.iter().fold(keep(keep(lanes[0], lanes[1]), keep(lanes[2], lanes[3])), |b, &v| keep(b, v));
    let ties = values.iter().filter(|&&v| v == best).count();
    let chosen = if ties <= 1 { 0 } else { rng.random_range(0..ties) };
    nth_equal(values, best, chosen)
}

/// The index of the `nth` value (from 0) equal to `best`; 0 if none is.
fn nth_equal(values: &[f64], best: f64, nth: usize) -> usize {
    values.iter().enumerate().filter(|(_, v)| **v == best).nth(nth).map_or(0, |(i, _)| i)
}

/// [`pick_best`] over `values` where every index but those in `touched`
/// (each once) holds `rest`, bit for bit: the best and how many tie for it
/// are found from the touched values and `rest` alone, and the choice and
/// the draws are `pick_best`'s.
pub fn pick_best_sparse(
    values: &[f64],
    (touched, rest): (&[usize], f64),
    better: impl Fn(f64, f64) -> bool,
    rng: &mut EpisodeRng,
) -> usize {
    use rand::RngExt;
    if values[0].is_nan() {
        return pick_best(values, better, rng);
    }
    let keep = |best: f64, v: f64| if better(v, best) { v } else { best };
    let untouched = values.len() - touched.len();
    let mut best = if untouched > 0 { keep(values[0], rest) } else { values[0] };
    for &s in touched {
        best = keep(best, values[s]);
    }
    let mut ties = if rest == best { untouched } else { 0 };
    let mut tied = None;
    for &s in touched {
        if values[s] == best {
            ties += 1;
            tied = Some(s);
        }
    }
    match (ties, tied) {
        (1, Some(s)) => s,
        (0 | 1, _) => nth_equal(values, best, 0),
        _ => nth_equal(values, best, rng.random_range(0..ties)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn pick_best_breaks_ties_uniformly() {
        let values = [1.0, 3.0, 2.0, 3.0, 3.0];
        let mut rng = EpisodeRng::seed_from_u64(7);
        let mut hits = [0usize; 5];
        for _ in 0..3000 {
            hits[pick_best(&values, |a, b| a > b, &mut rng)] += 1;
        }
        assert_eq!(hits[0] + hits[2], 0);
        for i in [1, 3, 4] {
            assert!((800..1200).contains(&hits[i]), "{hits:?}");
        }
    }

    /// The plain scan `pick_best` replaces: best so far, its first index
    /// and how many equal it.
    fn scan(values: &[f64], better: impl Fn(f64, f64) -> bool, rng: &mut EpisodeRng) -> usize {
        use rand::RngExt;
        let mut best = values[0];
        let (mut first, mut ties) = (0, 0usize);
        for (i, &v) in values.iter().enumerate() {
            if better(v, best) {
                best = v;
                (first, ties) = (i, 1);
            } else if v == best {
                ties += 1;
            }
        }
        if ties <= 1 {
            return first;
        }
        let chosen = rng.random_range(0..ties);
        values.iter().enumerate().filter(|(_, v)| **v == best).nth(chosen).map_or(0, |(i, _)| i)
    }

    #[test]
    fn pick_best_chooses_as_the_plain_scan_and_draws_the_same() {
        use rand::RngExt;
        // Few distinct values, so that ties, ±0 and NaNs are common, at
        // every length from 1 to 40 (the interleaved runs and their rest).
        let pool = [0.25, -0.5, 0.0, -0.0, 1e-300, -1e-300, f64::NAN, 0.25 + f64::EPSILON];
        let mut values_rng = EpisodeRng::seed_from_u64(11);
        for case in 0..20_000u32 {
            let len = 1 + case as usize % 40;
            let values: Vec<f64> = (0..len).map(|_| pool[values_rng.random_range(0..pool.len())]).collect();
            for lower in [true, false] {
                let better = move |a: f64, b: f64| if lower { a < b } else { a > b };
                let (mut a, mut b) =
                    (EpisodeRng::seed_from_u64(u64::from(case)), EpisodeRng::seed_from_u64(u64::from(case)));
                assert_eq!(pick_best(&values, better, &mut a), scan(&values, better, &mut b), "{values:?}");
                assert_eq!(a, b, "the same draws: {values:?}");
            }
        }
    }

    #[test]
    fn pick_best_sparse_chooses_and_draws_as_pick_best() {
        use rand::RngExt;
        let pool = [0.25, -0.5, 0.0, -0.0, 1e-300, f64::NAN, 0.0625];
        let mut values_rng = EpisodeRng::seed_from_u64(12);
        for case in 0..20_000u32 {
            let len = 1 + case as usize % 35;
            let rest = pool[values_rng.random_range(0..pool.len())];
            let mut values = vec![rest; len];
            // A few touched indexes, in the order first touched, each once.
            let mut touched: Vec<usize> = Vec::new();
            for _ in 0..values_rng.random_range(0..=len.min(6)) {
                let s = values_rng.random_range(0..len);
                if !touched.contains(&s) {
                    touched.push(s);
                    values[s] = pool[values_rng.random_range(0..pool.len())];
                }
            }
            for lower in [true, false] {
                let better = move |a: f64, b: f64| if lower { a < b } else { a > b };
                let seed = u64::from(case);
                let (mut a, mut b) = (EpisodeRng::seed_from_u64(seed), EpisodeRng::seed_from_u64(seed));
                assert_eq!(
                    pick_best_sparse(&values, (&touched, rest), better, &mut a),
                    pick_best(&values, better, &mut b),
                    "{values:?}, touched {touched:?}"
                );
                assert_eq!(a, b, "the same draws: {values:?}");
            }
        }
    }

    #[test]
    fn pick_best_without_ties_draws_nothing() {
        let mut a = EpisodeRng::seed_from_u64(3);
        let b = a.clone();
        assert_eq!(pick_best(&[0.5, -1.0, 0.2], |x, y| x < y, &mut a), 1);
        assert_eq!(a, b);
    }
}
