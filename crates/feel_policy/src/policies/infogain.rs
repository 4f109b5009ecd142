//! Information gain (beyond the paper): the location whose next contact
//! maximises the expected reduction of the entropy of P(n), the expectation
//! taken over the training contacts at that location under the current
//! posterior.

use std::sync::Arc;

use crate::{EpisodeRng, Exploration, Policy, pick_best};

/// Per-class log-likelihood vectors (Eq. 4) of every training contact,
/// grouped by location and true class, with what the look-ahead needs of
/// them precomputed.
#[derive(Debug, Clone)]
pub struct TrainingLikelihoods {
    classes: usize,
    /// Names these tables in the look-ahead's memo (clones share it).
    id: u64,
    /// Every location's contacts, one after another.
    tables: Arc<Tables>,
}

/// The training contacts of every location. For contact c with
/// log-likelihoods ℓ_c and m_c = max_k ℓ_ck: L_ck = exp(ℓ_ck − m_c) and
/// A_ck = L_ck · (ℓ_ck − m_c), so that after the contact the posterior
/// q ∝ p · L_c and its entropy is H = ln Z − S / Z with Z = Σ_k p_k L_ck and
/// S = Σ_k L_ck p_k ln p_k + Σ_k p_k A_ck: two dot products and one
/// logarithm per contact, whatever the posterior.
///
/// The contacts of every location, one location after another, are stored
/// [`LANES`] at a time, each class's values for them together
/// (`[chunk][class][contact in the chunk]`): the look-ahead takes that many
/// contacts at once, and one pass works out the entropies after every
/// location's contacts.
#[derive(Debug, Clone, Default)]
struct Tables {
    /// L, `[chunk][class][contact in the chunk]`, flattened.
    linear: Vec<f64>,
    /// A, laid out as `linear`.
    weighted: Vec<f64>,
    /// Per location, per true class, its contacts' range.
    locations: Vec<Vec<std::ops::Range<usize>>>,
    /// Contacts of every location, padded to a multiple of [`LANES`] (the
    /// padding contacts, L = 1 and A = 0, are in no class's range).
    contacts: usize,
}

impl TrainingLikelihoods {
    /// From `by_location[location][class][contact][class']`.
    pub fn new(classes: usize, by_location: Vec<Vec<Vec<Vec<f64>>>>) -> TrainingLikelihoods {
        // [contact][class] first, every location's in turn.
        let (mut linear, mut weighted) = (Vec::new(), Vec::new());
        let mut relative = Vec::with_capacity(classes);
        let mut locations = Vec::with_capacity(by_location.len());
        let mut m = 0;
        for by_truth in &by_location {
            let mut ranges = Vec::with_capacity(by_truth.len());
            for contacts in by_truth {
                for likelihood in contacts {
                    // The relative likelihood perception's Bayes step uses.
                    let max = feel_perception::Relative::of(likelihood, &mut relative);
                    for (&l, &r) in likelihood.iter().zip(&relative) {
                        linear.push(r);
                        weighted.push(r * (l - max));
                    }
                }
                ranges.push(m..m + contacts.len());
                m += contacts.len();
            }
            locations.push(ranges);
        }
        // Then [chunk of LANES contacts][class][contact in the chunk].
        let padded = m.next_multiple_of(LANES);
        let mut tables = Tables { locations, contacts: padded, ..Tables::default() };
        for chunk in (0..padded).step_by(LANES) {
            for k in 0..classes {
                for c in chunk..chunk + LANES {
                    let (l, a) =
                        if c < m { (linear[c * classes + k], weighted[c * classes + k]) } else { (1.0, 0.0) };
                    tables.linear.push(l);
                    tables.weighted.push(a);
                }
            }
        }
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let id = NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        TrainingLikelihoods { classes, id, tables: Arc::new(tables) }
    }
}

/// The look-ahead takes the contacts this many at a time (one AVX-512
/// vector, two AVX2 ones: on AVX2, four at a time was slower); the contacts
/// of all locations together are padded to a multiple of it, so no scalar
/// remainder is left.
const LANES: usize = 8;

pub struct InfoGain {
    training: TrainingLikelihoods,
}

impl InfoGain {
    pub fn new(training: TrainingLikelihoods) -> InfoGain {
        InfoGain { training }
    }

    /// Expected posterior entropy after one more contact at each of the
    /// first `locations` locations, given the posterior `p`.
    fn expected_entropies(&self, posterior: &[f64], locations: usize) -> Box<[f64]> {
        let n = self.training.classes;
        let tables = &*self.training.tables;
        // p ln p, 0 where p underflows to 0.
        let lanes: Vec<[[f64; LANES]; 2]> = posterior[..n]
            .iter()
            .map(|&p| [[p; LANES], [if p == 0.0 { 0.0 } else { p * libm::log(p) }; LANES]])
            .collect();
        ENTROPY.with_borrow_mut(|entropy| {
            entropy.resize(tables.contacts, 0.0);
            contact_entropies(&mut entropy[..tables.contacts], &lanes, (&tables.linear, &tables.weighted));
            tables.locations[..locations]
                .iter()
                .map(|by_truth| mean_after(by_truth, posterior, entropy))
                .collect()
        })
    }
}

std::thread_local! {
    /// The entropies after each training contact, reused from choice to
    /// choice on a thread.
    static ENTROPY: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// E[H] at a location whose training contacts of each true class are
/// `by_truth`, from every contact's entropy H: each class's mean weighed by
/// its posterior, classes added in order.
fn mean_after(by_truth: &[std::ops::Range<usize>], posterior: &[f64], entropy: &[f64]) -> f64 {
    let mut expected = 0.0;
    for (truth, contacts) in by_truth.iter().enumerate() {
        if contacts.is_empty() || posterior[truth] == 0.0 {
            continue;
        }
        let mut mean_entropy = 0.0;
        for &h in &entropy[contacts.clone()] {
            mean_entropy += h;
        }
        expected += posterior[truth] * mean_entropy / contacts.len() as f64;
    }
    expected
}

/// Every contact's posterior entropy H = ln Z − S / Z, with
/// Z = Σ_k p_k L_k and S = Σ_k (L_k · p_k ln p_k + p_k A_k), classes added
/// in order from 0; `linear` and `weighted` are laid out as in [`Tables`],
/// and `posterior` is each p_k and p_k ln p_k repeated [`LANES`] times.
/// Two chunks of [`LANES`] contacts at a time, their four sums side by side
/// in registers (a chunk at a time left the adder waiting on each sum's
/// chain). One call for every location: one dispatch, and the entropies
/// ready before the means' chains of additions start. With the `avx2`
/// feature, built for AVX2 and AVX-512 as well and chosen at run time (the
/// same operations on each contact: the same bits).
#[cfg_attr(feature = "avx2", multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2")))]
fn contact_entropies(
    entropy: &mut [f64],
    posterior: &[[[f64; LANES]; 2]],
    (linear, weighted): (&[f64], &[f64]),
) {
    let n = posterior.len();
    let (linear, weighted) = (linear.as_chunks::<LANES>().0, weighted.as_chunks::<LANES>().0);
    let (pairs, pairs_w) = (linear.chunks_exact(2 * n), weighted.chunks_exact(2 * n));
    let (linear_rest, weighted_rest) = (pairs.remainder(), pairs_w.remainder());
    let (out, out_rest) = entropy.as_chunks_mut::<{ 2 * LANES }>();
    for ((linear, weighted), out) in pairs.zip(pairs_w).zip(out) {
        let (mut z0, mut s0, mut z1, mut s1) = ([0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES]);
        let ((l0, l1), (a0, a1)) = (linear.split_at(n), weighted.split_at(n));
        for ((((l0, l1), a0), a1), [p, q]) in l0.iter().zip(l1).zip(a0).zip(a1).zip(posterior) {
            for j in 0..LANES {
                z0[j] += p[j] * l0[j];
                s0[j] += l0[j] * q[j] + p[j] * a0[j];
                z1[j] += p[j] * l1[j];
                s1[j] += l1[j] * q[j] + p[j] * a1[j];
            }
        }
        let (first, second) = out.split_at_mut(LANES);
        let (ln0, ln1) = (feel_perception::ln_lanes(&z0), feel_perception::ln_lanes(&z1));
        for j in 0..LANES {
            first[j] = ln0[j] - s0[j] / z0[j];
            second[j] = ln1[j] - s1[j] / z1[j];
        }
    }
    if !out_rest.is_empty() {
        let (mut z, mut s) = ([0.0; LANES], [0.0; LANES]);
        for ((l, a), [p, q]) in linear_rest.iter().zip(weighted_rest).zip(posterior) {
            for j in 0..LANES {
                z[j] += p[j] * l[j];
                s[j] += l[j] * q[j] + p[j] * a[j];
            }
        }
        let ln_z = feel_perception::ln_lanes(&z);
        for j in 0..LANES {
            out_rest[j] = ln_z[j] - s[j] / z[j];
        }
    }
}

/// Most posteriors a thread remembers the look-ahead of before it forgets
/// them all (about 16 MB at 30 locations).
const MEMO_ENTRIES: usize = 1 << 16;

/// Posteriors after at most this many contacts are remembered. Later ones
/// almost never repeat (in the offset-regime study, 2,400 of the 600,000
/// choices after four or more contacts were of a posterior seen before),
/// and remembering them would push out the early ones, which do.
const MEMO_DEPTH: usize = 3;

/// A posterior's bits and the tables it was looked ahead with.
type MemoKey = (u64, Vec<u64>);

std::thread_local! {
    /// The expected entropies per location of posteriors already looked
    /// ahead from, on this thread. An episode's posterior after its first
    /// contacts is one of few (a class, a location, one of its contacts), and
    /// the same across thresholds: most choices repeat one made before. The
    /// values are those computed afresh, bit for bit, so results do not
    /// depend on what a thread happens to remember.
    static MEMO: std::cell::RefCell<std::collections::HashMap<MemoKey, Box<[f64]>>> =
        std::cell::RefCell::new(std::collections::HashMap::new());
}

impl Policy for InfoGain {
    fn name(&self) -> &'static str {
        "infogain"
    }

    fn reads_locations(&self) -> bool {
        false
    }

    fn choose(&self, exploration: &Exploration, rng: &mut EpisodeRng) -> usize {
        let posterior = exploration.posterior().linear();
        if exploration.contacts() > MEMO_DEPTH {
            // Almost surely a posterior never seen: not worth a key.
            return pick_best(
                &self.expected_entropies(posterior, exploration.locations()),
                |a, b| a < b,
                rng,
            );
        }
        let key: MemoKey = (self.training.id, posterior.iter().map(|p| p.to_bits()).collect());
        // Maximising the expected reduction H(P) − E[H] is minimising E[H].
        MEMO.with(|memo| {
            let mut memo = memo.borrow_mut();
            if let Some(expected) = memo.get(&key) {
                return pick_best(expected, |a, b| a < b, rng);
            }
            let expected = self.expected_entropies(posterior, exploration.locations());
            let chosen = pick_best(&expected, |a, b| a < b, rng);
            if memo.len() >= MEMO_ENTRIES {
                memo.clear();
            }
            memo.insert(key, expected);
            chosen
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn prefers_the_location_that_separates_the_classes() {
        // Two classes, two locations. At location 0 contacts say nothing
        // (equal likelihoods); at location 1 they identify the class.
        let flat = vec![vec![-1.0, -1.0]];
        let training = TrainingLikelihoods::new(
            2,
            vec![vec![flat.clone(), flat], vec![vec![vec![-0.1, -3.0]], vec![vec![-3.0, -0.1]]]],
        );
        let policy = InfoGain::new(training);
        let e = Exploration::new(2, 2, 0.9);
        let mut rng = EpisodeRng::seed_from_u64(1);
        assert_eq!(policy.choose(&e, &mut rng), 1);
        let expected = policy.expected_entropies(&e.posterior().probabilities(), 2);
        let at = |s: usize| expected[s];
        assert!((at(0) - 2f64.ln()).abs() < 1e-12);
        // Either class's contact leaves P = (1, e^−2.9) / (1 + e^−2.9) or its mirror.
        let q = 1.0 / (1.0 + (-2.9f64).exp());
        let h = -(q * q.ln() + (1.0 - q) * (1.0 - q).ln());
        assert!((at(1) - h).abs() < 1e-12);
    }

    /// E[H] the plain way, one contact and one class at a time, in the
    /// order the look-ahead adds them.
    fn plain_expected(posterior: &[f64], by_location: &[Vec<Vec<Vec<f64>>>]) -> Vec<f64> {
        let p_log_p: Vec<f64> =
            posterior.iter().map(|&p| if p == 0.0 { 0.0 } else { p * libm::log(p) }).collect();
        let mut relative = Vec::new();
        by_location
            .iter()
            .map(|by_truth| {
                let mut expected = 0.0;
                for (truth, contacts) in by_truth.iter().enumerate() {
                    if contacts.is_empty() || posterior[truth] == 0.0 {
                        continue;
                    }
                    let mut mean = 0.0;
                    for likelihood in contacts {
                        let max = feel_perception::Relative::of(likelihood, &mut relative);
                        let (mut z, mut s) = (0.0, 0.0);
                        for k in 0..posterior.len() {
                            let a = relative[k] * (likelihood[k] - max);
                            z += posterior[k] * relative[k];
                            s += relative[k] * p_log_p[k] + posterior[k] * a;
                        }
                        mean += libm::log(z) - s / z;
                    }
                    expected += posterior[truth] * mean / contacts.len() as f64;
                }
                expected
            })
            .collect()
    }

    #[test]
    fn looks_ahead_with_the_bits_of_the_plain_sums() {
        // Five classes, four locations of uneven counts (one class without
        // contacts at a location, one location without any), so that chunks
        // of LANES run across locations and the last one is padded.
        let classes = 5;
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        // 61 contacts (eight chunks, taken in pairs) and 53 (seven: three
        // pairs and one alone).
        let layouts = [
            [[3, 0, 5, 1, 2], [7, 7, 7, 7, 7], [0, 0, 0, 0, 0], [1, 2, 3, 4, 5]],
            [[3, 0, 5, 1, 2], [7, 7, 7, 7, 7], [0, 0, 0, 0, 0], [1, 2, 3, 0, 1]],
        ];
        for counts in layouts {
            let by_location: Vec<Vec<Vec<Vec<f64>>>> = counts
                .iter()
                .map(|by_truth| {
                    by_truth
                        .iter()
                        .map(|&count| {
                            (0..count).map(|_| (0..classes).map(|_| -40.0 * next()).collect()).collect()
                        })
                        .collect()
                })
                .collect();
            let policy = InfoGain::new(TrainingLikelihoods::new(classes, by_location.clone()));
            for posterior in [
                vec![0.2; 5],
                vec![0.5, 0.25, 0.125, 0.0625, 0.0625],
                vec![0.0, 0.7, 0.0, 0.1, 0.2],
                vec![1.0 - 4e-300, 1e-300, 1e-300, 1e-300, 1e-300],
            ] {
                let expected = policy.expected_entropies(&posterior, by_location.len());
                let plain = plain_expected(&posterior, &by_location);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&expected), bits(&plain), "{posterior:?}: {expected:?} against {plain:?}");
            }
        }
    }
}
