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
    /// Per location, every training contact as `classes` pairs, contiguous.
    by_location: Arc<Vec<LocationContacts>>,
}

/// The training contacts of one location. For contact c with
/// log-likelihoods ℓ_c and m_c = max_k ℓ_ck: L_ck = exp(ℓ_ck − m_c) and
/// A_ck = L_ck · (ℓ_ck − m_c), so that after the contact the posterior
/// q ∝ p · L_c and its entropy is H = ln Z − S / Z with Z = Σ_k p_k L_ck and
/// S = Σ_k L_ck p_k ln p_k + Σ_k p_k A_ck: two dot products and one
/// logarithm per contact, whatever the posterior.
#[derive(Debug, Clone, Default)]
struct LocationContacts {
    /// `[contact][class]`, flattened.
    linear: Vec<f64>,
    /// `[contact][class]`, flattened.
    weighted: Vec<f64>,
    /// Per true class, its contacts' range (in contacts).
    by_truth: Vec<std::ops::Range<usize>>,
}

impl TrainingLikelihoods {
    /// From `by_location[location][class][contact][class']`.
    pub fn new(classes: usize, by_location: Vec<Vec<Vec<Vec<f64>>>>) -> TrainingLikelihoods {
        let tables = by_location
            .iter()
            .map(|by_truth| {
                let mut table = LocationContacts::default();
                for contacts in by_truth {
                    let first = table.linear.len() / classes.max(1);
                    for likelihood in contacts {
                        let max = likelihood.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                        for &l in likelihood {
                            let shifted = l - max;
                            let linear = shifted.exp();
                            table.linear.push(linear);
                            table.weighted.push(linear * shifted);
                        }
                    }
                    table.by_truth.push(first..first + contacts.len());
                }
                table
            })
            .collect();
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let id = NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        TrainingLikelihoods { classes, id, by_location: Arc::new(tables) }
    }
}

pub struct InfoGain {
    training: TrainingLikelihoods,
}

impl InfoGain {
    pub fn new(training: TrainingLikelihoods) -> InfoGain {
        InfoGain { training }
    }

    /// Expected posterior entropy after one more contact at `location`,
    /// given the posterior `p` and `p_log_p` = p_k ln p_k.
    fn expected_entropy(&self, posterior: &[f64], p_log_p: &[f64], location: usize) -> f64 {
        let n = self.training.classes;
        let table = &self.training.by_location[location];
        let mut expected = 0.0;
        for (truth, contacts) in table.by_truth.iter().enumerate() {
            if contacts.is_empty() || posterior[truth] == 0.0 {
                continue;
            }
            let mut mean_entropy = 0.0;
            for c in contacts.clone() {
                let linear = &table.linear[c * n..(c + 1) * n];
                let weighted = &table.weighted[c * n..(c + 1) * n];
                let (mut z, mut s) = (0.0, 0.0);
                for k in 0..n {
                    z += posterior[k] * linear[k];
                    s += linear[k] * p_log_p[k] + posterior[k] * weighted[k];
                }
                mean_entropy += libm::log(z) - s / z;
            }
            expected += posterior[truth] * mean_entropy / contacts.len() as f64;
        }
        expected
    }
}

/// Most posteriors a thread remembers the look-ahead of before it forgets
/// them all (about 16 MB at 30 locations).
const MEMO_ENTRIES: usize = 1 << 16;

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

impl InfoGain {
    /// E[H] after one more contact at every location, for `posterior`.
    fn expected_entropies(&self, posterior: &[f64], locations: usize) -> Box<[f64]> {
        // p ln p, 0 where p underflows to 0.
        let p_log_p: Vec<f64> =
            posterior.iter().map(|&p| if p == 0.0 { 0.0 } else { p * libm::log(p) }).collect();
        (0..locations).map(|s| self.expected_entropy(posterior, &p_log_p, s)).collect()
    }
}

impl Policy for InfoGain {
    fn name(&self) -> &'static str {
        "infogain"
    }

    fn choose(&self, exploration: &Exploration, rng: &mut EpisodeRng) -> usize {
        let posterior = exploration.posterior().linear();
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
        let p = e.posterior().probabilities();
        let p_log_p: Vec<f64> = p.iter().map(|p| p * libm::log(*p)).collect();
        assert!((policy.expected_entropy(&p, &p_log_p, 0) - 2f64.ln()).abs() < 1e-12);
        // Either class's contact leaves P = (1, e^−2.9) / (1 + e^−2.9) or its mirror.
        let q = 1.0 / (1.0 + (-2.9f64).exp());
        let h = -(q * q.ln() + (1.0 - q) * (1.0 - q).ln());
        assert!((policy.expected_entropy(&p, &p_log_p, 1) - h).abs() < 1e-12);
    }
}
