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
/// The contacts of each true class are a block of their own (every
/// location's in turn, each block padded to a multiple of [`LANES`]), so
/// that the look-ahead can work out one class's contacts at every location
/// at once; they are stored [`LANES`] at a time, each class's values for
/// them together (`[chunk][class][contact in the chunk]`).
#[derive(Debug, Clone, Default)]
struct Tables {
    /// L, `[chunk][class][contact in the chunk]`, flattened.
    linear: Vec<f64>,
    /// A, laid out as `linear`.
    weighted: Vec<f64>,
    /// Per location, per true class, its contacts' range.
    locations: Vec<Vec<std::ops::Range<usize>>>,
    /// Contacts of every class, each class's padded to a multiple of
    /// [`LANES`] (the padding contacts, L = 1 and A = 0, are in no range).
    contacts: usize,
    /// Per true class, the chunks of its block.
    blocks: Vec<std::ops::Range<usize>>,
    /// Per true class, per location: its contacts' range and 1 / their
    /// count (0 if none), as the look-ahead's bounds walk them.
    by_class: Vec<Vec<(std::ops::Range<usize>, f64)>>,
    /// Every L and A is finite (no log-likelihood is −∞), as [`SLACK`]
    /// needs; otherwise every location is worked out in full.
    finite: bool,
}

impl TrainingLikelihoods {
    /// From `by_location[location][class][contact][class']`.
    pub fn new(classes: usize, by_location: Vec<Vec<Vec<Vec<f64>>>>) -> TrainingLikelihoods {
        // [contact][class] first: each true class's block, every location's
        // contacts in turn, padded.
        let (mut linear, mut weighted) = (Vec::new(), Vec::new());
        let mut relative = Vec::with_capacity(classes);
        let mut locations: Vec<Vec<std::ops::Range<usize>>> =
            by_location.iter().map(|by_truth| vec![0..0; by_truth.len()]).collect();
        let truths = by_location.iter().map(Vec::len).max().unwrap_or(0);
        let mut m = 0;
        let mut blocks = Vec::with_capacity(truths);
        for truth in 0..truths {
            let first = m / LANES;
            for (by_truth, ranges) in by_location.iter().zip(&mut locations) {
                let Some(contacts) = by_truth.get(truth) else { continue };
                for likelihood in contacts {
                    // The relative likelihood perception's Bayes step uses.
                    let max = feel_perception::Relative::of(likelihood, &mut relative);
                    for (&l, &r) in likelihood.iter().zip(&relative) {
                        linear.push(r);
                        weighted.push(r * (l - max));
                    }
                }
                ranges[truth] = m..m + contacts.len();
                m += contacts.len();
            }
            for _ in m..m.next_multiple_of(LANES) {
                linear.extend(std::iter::repeat_n(1.0, classes));
                weighted.extend(std::iter::repeat_n(0.0, classes));
            }
            m = m.next_multiple_of(LANES);
            blocks.push(first..m / LANES);
        }
        let by_class = (0..truths)
            .map(|truth| {
                locations
                    .iter()
                    .map(|ranges| match ranges.get(truth) {
                        Some(r) if !r.is_empty() => (r.clone(), 1.0 / r.len() as f64),
                        _ => (0..0, 0.0),
                    })
                    .collect()
            })
            .collect();
        let finite = linear.iter().chain(&weighted).all(|x| x.is_finite());
        let mut tables = Tables { locations, contacts: m, blocks, by_class, finite, ..Tables::default() };
        // Then [chunk of LANES contacts][class][contact in the chunk].
        for chunk in (0..m).step_by(LANES) {
            for k in 0..classes {
                for c in chunk..chunk + LANES {
                    tables.linear.push(linear[c * classes + k]);
                    tables.weighted.push(weighted[c * classes + k]);
                }
            }
        }
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let id = NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        TrainingLikelihoods { classes, id, tables: Arc::new(tables) }
    }
}

/// The look-ahead takes the contacts this many at a time (one AVX-512
/// vector, two AVX2 ones: on AVX2, four at a time was slower); each true
/// class's contacts are padded to a multiple of it, so no scalar remainder
/// is left.
const LANES: usize = 8;

/// How far below a location's E[H] the sum of some of its classes' terms
/// may lie. Every term p_t · mean H is at least −2·10⁻¹² when the
/// posterior's least probability is [`BOUNDED_BELOW`] or more: then Z ≥ that
/// probability for every contact (its most likely class has L = 1), |ln Z|
/// ≤ 461 and |S / Z| ≤ 461 + 745 (the weights p_k L_k / Z of
/// ln p_k + ℓ_k − m_k, where L_k > 0 means ℓ_k − m_k > −745), so that the
/// entropy, ≥ 0, is computed within 2·10⁻¹². Adding the terms rounds them by
/// less again. This bound is 500 times that.
const SLACK: f64 = 1e-9;

/// The least posterior probability for which [`SLACK`] holds.
const BOUNDED_BELOW: f64 = 1e-200;

pub struct InfoGain {
    training: TrainingLikelihoods,
}

impl InfoGain {
    pub fn new(training: TrainingLikelihoods) -> InfoGain {
        InfoGain { training }
    }

    /// Expected posterior entropy after one more contact at each of the
    /// first `locations` locations, given the posterior `p`: every location's
    /// (`all`), or only those of the locations that can be the least, the
    /// others +∞ ([`InfoGain::least_entropies`]). Either way the least and the
    /// locations that tie for it are the same, bit for bit.
    fn expected_entropies(&self, posterior: &[f64], locations: usize, all: bool) -> Box<[f64]> {
        let n = self.training.classes;
        let tables = &*self.training.tables;
        // p ln p, 0 where p underflows to 0.
        let lanes: Vec<[[f64; LANES]; 2]> = posterior[..n]
            .iter()
            .map(|&p| [[p; LANES], [if p == 0.0 { 0.0 } else { p * libm::log(p) }; LANES]])
            .collect();
        SCRATCH.with_borrow_mut(|scratch| {
            scratch.entropy.resize(tables.contacts, 0.0);
            if all || !tables.finite || !posterior[..n].iter().all(|&p| p >= BOUNDED_BELOW) {
                let entropy = &mut scratch.entropy[..tables.contacts];
                contact_entropies(entropy, &lanes, (&tables.linear, &tables.weighted));
                return tables.locations[..locations]
                    .iter()
                    .map(|by_truth| mean_after(by_truth, posterior, entropy))
                    .collect();
            }
            self.least_entropies(posterior, locations, &lanes, scratch)
        })
    }

    /// E[H] at the locations that can have the least, +∞ at the others,
    /// when every class's probability is [`BOUNDED_BELOW`] or more (and the
    /// tables are finite). The classes are taken most probable first: each
    /// one's contacts are looked ahead at the locations still in the running
    /// (its whole block while they are half or more), which adds its term to
    /// their lower bounds. After the first class, the location with the least
    /// bound is worked out in full; from then on a location whose bound, less
    /// [`SLACK`], exceeds the least E[H] worked out is out of the running.
    /// Those left once every class is in are worked out in full (they have
    /// been looked ahead at). In the offset-regime study, after the two most
    /// probable classes about 2.6 of the 30 locations are left.
    fn least_entropies(
        &self,
        posterior: &[f64],
        locations: usize,
        lanes: &[[[f64; LANES]; 2]],
        scratch: &mut Scratch,
    ) -> Box<[f64]> {
        let tables = &*self.training.tables;
        let Scratch { entropy, done, bound, running, order, wanted } = scratch;
        done.clear();
        done.resize(tables.contacts / LANES, false);
        bound.clear();
        bound.resize(locations, 0.0);
        running.clear();
        running.extend(0..locations);
        order.clear();
        order.extend(0..lanes.len());
        // Most probable first; equal ones in class order.
        order.sort_by(|&a, &b| posterior[b].total_cmp(&posterior[a]));
        let mut expected = vec![f64::INFINITY; locations].into_boxed_slice();
        let mut least = f64::INFINITY;
        // Looks ahead at the chunks holding `ranges` not looked ahead at yet.
        let mut look_ahead = |ranges: &mut dyn Iterator<Item = std::ops::Range<usize>>,
                              entropy: &mut [f64]| {
            wanted.clear();
            for range in ranges.filter(|r| !r.is_empty()) {
                for chunk in range.start / LANES..=(range.end - 1) / LANES {
                    if !done[chunk] {
                        done[chunk] = true;
                        wanted.push(chunk);
                    }
                }
            }
            wanted.sort_unstable();
            // Runs of consecutive chunks, one call each.
            let block = lanes.len() * LANES;
            let mut i = 0;
            while i < wanted.len() {
                let first = wanted[i];
                let mut end = first + 1;
                i += 1;
                while i < wanted.len() && wanted[i] == end {
                    end += 1;
                    i += 1;
                }
                contact_entropies(
                    &mut entropy[first * LANES..end * LANES],
                    lanes,
                    (
                        &tables.linear[first * block..end * block],
                        &tables.weighted[first * block..end * block],
                    ),
                );
            }
        };
        for (level, &truth) in order.iter().enumerate() {
            // A class without training contacts adds nothing.
            if let Some(of_class) = tables.by_class.get(truth) {
                if running.len() * 2 >= locations {
                    // Most locations still run: the class's whole block at once.
                    let chunks = tables.blocks[truth].clone();
                    look_ahead(&mut std::iter::once(chunks.start * LANES..chunks.end * LANES), entropy);
                } else {
                    look_ahead(&mut running.iter().map(|&s| of_class[s].0.clone()), entropy);
                }
                let p = posterior[truth];
                for &s in running.iter() {
                    let (contacts, inverse) = &of_class[s];
                    let mut sum = 0.0;
                    for &h in &entropy[contacts.clone()] {
                        sum += h;
                    }
                    // Rounded otherwise than mean_after's term, by far less
                    // than SLACK (no contacts here: 0).
                    bound[s] += p * sum * inverse;
                }
            }
            if level == 0 {
                // The most promising location, in full.
                let Some(&lead) = running.iter().min_by(|&&a, &&b| bound[a].total_cmp(&bound[b])) else {
                    break;
                };
                look_ahead(&mut tables.locations[lead].iter().cloned(), entropy);
                expected[lead] = mean_after(&tables.locations[lead], posterior, entropy);
                least = expected[lead];
                running.retain(|&s| s != lead);
            }
            running.retain(|&s| bound[s] - SLACK <= least);
            if running.is_empty() {
                break;
            }
        }
        // Still in the running with every class's term in: their contacts
        // are all looked ahead at.
        for &s in running.iter() {
            expected[s] = mean_after(&tables.locations[s], posterior, entropy);
        }
        expected
    }
}

/// What a thread's look-aheads reuse from one choice to the next.
#[derive(Default)]
struct Scratch {
    /// The entropies after each training contact.
    entropy: Vec<f64>,
    /// Per chunk of contacts: looked ahead at for this posterior.
    done: Vec<bool>,
    /// Per location: the sum of the terms of the classes taken so far.
    bound: Vec<f64>,
    /// The locations that can still have the least E[H].
    running: Vec<usize>,
    /// The classes, most probable first.
    order: Vec<usize>,
    /// Chunks to look ahead at next.
    wanted: Vec<usize>,
}

std::thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::default();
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
                &self.expected_entropies(posterior, exploration.locations(), false),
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
            let expected = self.expected_entropies(posterior, exploration.locations(), false);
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
        let expected = policy.expected_entropies(&e.posterior().probabilities(), 2, true);
        let at = |s: usize| expected[s];
        assert!((at(0) - 2f64.ln()).abs() < 1e-12);
        // Either class's contact leaves P = (1, e^−2.9) / (1 + e^−2.9) or its mirror.
        let q = 1.0 / (1.0 + (-2.9f64).exp());
        let h = -(q * q.ln() + (1.0 - q) * (1.0 - q).ln());
        assert!((at(1) - h).abs() < 1e-12);
    }

    /// Uniform values in [0, 1) from a xorshift stream started at `state`.
    fn uniform(mut state: u64) -> impl FnMut() -> f64 {
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        }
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
        // of LANES run across locations and each class's last one is padded.
        let classes = 5;
        let mut next = uniform(0x2545_f491_4f6c_dd1d);
        // Ten chunks (taken in pairs), and nine (four pairs and one alone).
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
                let expected = policy.expected_entropies(&posterior, by_location.len(), true);
                let plain = plain_expected(&posterior, &by_location);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&expected), bits(&plain), "{posterior:?}: {expected:?} against {plain:?}");
            }
        }
    }

    /// Plain E[H] of every location and the look-ahead that leaves out the
    /// locations that cannot have the least: the same least, the same
    /// locations tying for it (bit for bit), and +∞ only where the plain
    /// E[H] is more; the same choice and the same draws after it.
    #[test]
    fn leaving_out_locations_keeps_the_least_and_its_ties() {
        let (classes, locations) = (6, 30);
        let mut next = uniform(0x9e37_79b9_7f4a_7c15);
        // Five contacts of each class at each location, but four at
        // location 7 for class 2 (blocks of uneven length).
        let random: Vec<Vec<Vec<Vec<f64>>>> = (0..locations)
            .map(|s| {
                (0..classes)
                    .map(|truth| {
                        let count = if (s, truth) == (7, 2) { 4 } else { 5 };
                        (0..count)
                            .map(|_| {
                                (0..classes)
                                    .map(|k| if k == truth { -3.0 * next() } else { -12.0 * next() })
                                    .collect()
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        // And with locations 11 and 23 alike and the best at telling the
        // classes apart, so that they tie for the least.
        let mut alike = random.clone();
        for (truth, contacts) in alike[11].iter_mut().enumerate() {
            for likelihood in contacts.iter_mut() {
                for (k, l) in likelihood.iter_mut().enumerate() {
                    *l = if k == truth { -0.5 * next() } else { -8.0 - 30.0 * next() };
                }
            }
        }
        alike[23] = alike[11].clone();
        let (mut left_out, mut tied) = (0, 0);
        for by_location in [random, alike] {
            let policy = InfoGain::new(TrainingLikelihoods::new(classes, by_location));
            for trial in 0..400 {
                // From uniform to nearly certain, one class or two ahead.
                let sharpness = (trial % 20) as f64;
                let mut posterior: Vec<f64> = (0..classes).map(|_| (-sharpness * next()).exp()).collect();
                if trial % 3 == 0 {
                    posterior[trial % classes] += 0.5 * sharpness;
                }
                let sum: f64 = posterior.iter().sum();
                posterior.iter_mut().for_each(|p| *p /= sum);
                let all = policy.expected_entropies(&posterior, locations, true);
                let least = policy.expected_entropies(&posterior, locations, false);
                let best = all.iter().copied().fold(f64::INFINITY, f64::min);
                for (s, (&a, &l)) in all.iter().zip(least.iter()).enumerate() {
                    if l == f64::INFINITY {
                        assert!(a > best, "trial {trial}: location {s} left out, its E[H] {a} is the least");
                        left_out += 1;
                    } else {
                        assert_eq!(a.to_bits(), l.to_bits(), "trial {trial}: location {s}");
                    }
                }
                if all.iter().filter(|&&a| a == best).count() > 1 {
                    tied += 1;
                }
                for seed in 0..4 {
                    use rand::RngExt;
                    let (mut r1, mut r2) = (EpisodeRng::seed_from_u64(seed), EpisodeRng::seed_from_u64(seed));
                    assert_eq!(
                        pick_best(&all, |a, b| a < b, &mut r1),
                        pick_best(&least, |a, b| a < b, &mut r2)
                    );
                    assert_eq!(r1.random::<u64>(), r2.random::<u64>());
                }
            }
        }
        // It leaves out most locations, or it is no quicker; the two alike
        // tie for the least.
        assert!(left_out > 800 * locations / 2, "{left_out} locations left out");
        assert!(tied >= 200, "{tied} trials with the least tied");
    }
}
