//! Information gain (beyond the paper): the location whose next contact
//! maximises the expected reduction of the entropy of P(n), the expectation
//! taken over the training contacts at that location under the current
//! posterior.

use std::sync::Arc;

use crate::{EpisodeRng, Exploration, Policy, pick_best};

/// Per-class log-likelihood vectors (Eq. 4) of every training contact,
/// grouped by location and true class.
#[derive(Debug, Clone)]
pub struct TrainingLikelihoods {
    classes: usize,
    /// `[location][class]` → that class's training contacts at the location,
    /// each a vector of `classes` log-likelihoods.
    by_location: Arc<Vec<Vec<Vec<Vec<f64>>>>>,
}

impl TrainingLikelihoods {
    /// From `by_location[location][class][contact][class']`.
    pub fn new(classes: usize, by_location: Vec<Vec<Vec<Vec<f64>>>>) -> TrainingLikelihoods {
        TrainingLikelihoods { classes, by_location: Arc::new(by_location) }
    }
}

pub struct InfoGain {
    training: TrainingLikelihoods,
}

impl InfoGain {
    pub fn new(training: TrainingLikelihoods) -> InfoGain {
        InfoGain { training }
    }

    /// Expected posterior entropy after one more contact at `location`.
    fn expected_entropy(&self, log_posterior: &[f64], posterior: &[f64], location: usize) -> f64 {
        let n = self.training.classes;
        let mut expected = 0.0;
        let mut updated = vec![0.0; n];
        for (truth, contacts) in self.training.by_location[location].iter().enumerate() {
            if contacts.is_empty() || posterior[truth] == 0.0 {
                continue;
            }
            let mut mean_entropy = 0.0;
            for likelihood in contacts {
                for k in 0..n {
                    updated[k] = log_posterior[k] + likelihood[k];
                }
                let norm = feel_perception::log_sum_exp(&updated);
                let mut h = 0.0;
                for &u in &updated {
                    let log_p = u - norm;
                    h -= log_p.exp() * log_p;
                }
                mean_entropy += h;
            }
            expected += posterior[truth] * mean_entropy / contacts.len() as f64;
        }
        expected
    }
}

impl Policy for InfoGain {
    fn name(&self) -> &'static str {
        "infogain"
    }

    fn choose(&self, exploration: &Exploration, rng: &mut EpisodeRng) -> usize {
        let log_posterior = exploration.posterior().log_probabilities();
        let posterior = exploration.posterior().probabilities();
        // Maximising the expected reduction H(P) − E[H] is minimising E[H].
        let expected: Vec<f64> = (0..exploration.locations())
            .map(|s| self.expected_entropy(log_posterior, &posterior, s))
            .collect();
        pick_best(&expected, |a, b| a < b, rng)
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
        let log_p = e.posterior().log_probabilities();
        let p = e.posterior().probabilities();
        assert!((policy.expected_entropy(log_p, &p, 0) - 2f64.ln()).abs() < 1e-12);
        // Either class's contact leaves P = (1, e^−2.9) / (1 + e^−2.9) or its mirror.
        let q = 1.0 / (1.0 + (-2.9f64).exp());
        let h = -(q * q.ln() + (1.0 - q) * (1.0 - q).ln());
        assert!((policy.expected_entropy(log_p, &p, 1) - h).abs() < 1e-12);
    }
}
