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
/// Each location's block stores a class's row at a time
/// (`[class][contact]`), so the look-ahead takes [`LANES`] contacts of the
/// location at once; the blocks follow one another in location order, so
/// one pass works out the entropies after every location's contacts.
#[derive(Debug, Clone, Default)]
struct Tables {
    /// L, per location `[class][contact]`, flattened.
    linear: Vec<f64>,
    /// A, laid out as `linear`.
    weighted: Vec<f64>,
    /// Per location, where its contacts are.
    locations: Vec<LocationContacts>,
    /// Contacts of every location (padding included).
    contacts: usize,
}

/// Where one location's training contacts are in [`Tables`].
#[derive(Debug, Clone, Default)]
struct LocationContacts {
    /// Its first contact, counted over every location: its block of
    /// `linear` starts at `first · classes`.
    first: usize,
    /// Contacts at the location, padded to a multiple of [`LANES`] (the
    /// padding contacts, L = 1 and A = 0, are in no class's range).
    contacts: usize,
    /// Per true class, its contacts' range (counted over every location).
    by_truth: Vec<std::ops::Range<usize>>,
}

impl TrainingLikelihoods {
    /// From `by_location[location][class][contact][class']`.
    pub fn new(classes: usize, by_location: Vec<Vec<Vec<Vec<f64>>>>) -> TrainingLikelihoods {
        let mut tables = Tables::default();
        let mut relative = Vec::with_capacity(classes);
        for by_truth in &by_location {
            // [contact][class] first, then turned into rows per class.
            let (mut linear, mut weighted) = (Vec::new(), Vec::new());
            let mut table = LocationContacts { first: tables.contacts, ..LocationContacts::default() };
            for contacts in by_truth {
                let first = table.first + table.contacts;
                for likelihood in contacts {
                    // The relative likelihood perception's Bayes step uses.
                    let max = feel_perception::Relative::of(likelihood, &mut relative);
                    for (&l, &r) in likelihood.iter().zip(&relative) {
                        linear.push(r);
                        weighted.push(r * (l - max));
                    }
                }
                table.contacts += contacts.len();
                table.by_truth.push(first..table.first + table.contacts);
            }
            let m = table.contacts;
            let padded = m.next_multiple_of(LANES);
            for k in 0..classes {
                tables.linear.extend((0..m).map(|c| linear[c * classes + k]));
                tables.linear.resize(tables.linear.len() + padded - m, 1.0);
                tables.weighted.extend((0..m).map(|c| weighted[c * classes + k]));
                tables.weighted.resize(tables.weighted.len() + padded - m, 0.0);
            }
            table.contacts = padded;
            tables.contacts += padded;
            tables.locations.push(table);
        }
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let id = NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        TrainingLikelihoods { classes, id, tables: Arc::new(tables) }
    }
}

/// The look-ahead takes a location's contacts this many at a time (one
/// AVX-512 vector, two AVX2 ones: on AVX2, four at a time was slower); each
/// location's contacts are padded to a multiple of it, so no scalar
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
        let p_log_p: Vec<f64> =
            posterior.iter().map(|&p| if p == 0.0 { 0.0 } else { p * libm::log(p) }).collect();
        let mut entropy = vec![0.0; tables.contacts];
        contact_entropies(
            &mut entropy,
            (&posterior[..n], &p_log_p[..n]),
            (&tables.linear, &tables.weighted),
            &tables.locations,
        );
        let mean_after = |table: &LocationContacts| {
            let mut expected = 0.0;
            for (truth, contacts) in table.by_truth.iter().enumerate() {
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
        };
        tables.locations[..locations].iter().map(mean_after).collect()
    }
}

/// Every contact's posterior entropy H = ln Z − S / Z, with
/// Z = Σ_k p_k L_k and S = Σ_k (L_k · p_k ln p_k + p_k A_k), classes added
/// in order from 0; `linear` and `weighted` are per location
/// `[class][contact]` and each location's contacts a multiple of [`LANES`],
/// taken that many at a time (the sums in registers). One call for every
/// location: one dispatch, and the entropies ready before the means'
/// chains of additions start. With the `avx2` feature, built for AVX2 and AVX-512 as well and chosen at
/// run time (the same operations on each contact: the same bits).
#[cfg_attr(feature = "avx2", multiversion::multiversion(targets("x86_64+avx512f", "x86_64+avx2")))]
fn contact_entropies(
    entropy: &mut [f64],
    (posterior, p_log_p): (&[f64], &[f64]),
    (linear, weighted): (&[f64], &[f64]),
    locations: &[LocationContacts],
) {
    let n = posterior.len();
    for table in locations {
        let m = table.contacts;
        let (linear, weighted) = (&linear[table.first * n..][..n * m], &weighted[table.first * n..][..n * m]);
        let out = &mut entropy[table.first..][..m];
        for (first, out) in (0..m).step_by(LANES).zip(out.chunks_exact_mut(LANES)) {
            let (mut z, mut s) = ([0.0; LANES], [0.0; LANES]);
            for (k, (&p, &q)) in posterior.iter().zip(p_log_p).enumerate() {
                let l = &linear[k * m + first..][..LANES];
                let a = &weighted[k * m + first..][..LANES];
                for j in 0..LANES {
                    z[j] += p * l[j];
                    s[j] += l[j] * q + p * a[j];
                }
            }
            let ln_z = feel_perception::ln_lanes(&z);
            for j in 0..LANES {
                out[j] = ln_z[j] - s[j] / z[j];
            }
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
}
