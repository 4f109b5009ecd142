//! The recursive Bayesian update (Eqs. 1, 2, 5) in log space, and the
//! threshold decision (Eq. 6).

/// `log Σ exp(x)`, stable: the maximum is subtracted first. `-inf` for an
/// empty slice or one of only `-inf`.
pub fn log_sum_exp(values: &[f64]) -> f64 {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY {
        return max;
    }
    max + values.iter().map(|v| (v - max).exp()).sum::<f64>().ln()
}

/// The posterior over classes, kept as normalised log probabilities.
#[derive(Debug, Clone, PartialEq)]
pub struct Posterior {
    log_probabilities: Vec<f64>,
}

impl Posterior {
    /// The uniform prior P(n) = 1/N (Eq. 2).
    pub fn uniform(classes: usize) -> Posterior {
        Posterior { log_probabilities: vec![-(classes as f64).ln(); classes] }
    }

    /// Back to the uniform prior, keeping the buffer.
    pub fn reset_uniform(&mut self, classes: usize) {
        self.log_probabilities.clear();
        self.log_probabilities.resize(classes, -(classes as f64).ln());
    }

    /// From unnormalised log weights (normalised here).
    pub fn from_log_weights(log_weights: &[f64]) -> Posterior {
        let norm = log_sum_exp(log_weights);
        Posterior { log_probabilities: log_weights.iter().map(|w| w - norm).collect() }
    }

    /// Sets it from positive weights (normalised here), in place.
    pub fn set_from_weights(&mut self, weights: &[f64]) {
        let sum: f64 = weights.iter().sum();
        self.log_probabilities.clear();
        self.log_probabilities.extend(weights.iter().map(|w| (w / sum).ln()));
    }

    /// Adds one contact's evidence (Eqs. 1, 5): log P(n | z_1..t) =
    /// log P(z_t | n) + log P(n | z_1..t−1) − log Σ_n (…).
    pub fn update(&mut self, log_likelihood: &[f64]) {
        for (p, l) in self.log_probabilities.iter_mut().zip(log_likelihood) {
            *p += l;
        }
        let norm = log_sum_exp(&self.log_probabilities);
        for p in &mut self.log_probabilities {
            *p -= norm;
        }
    }

    /// Log probabilities, normalised.
    pub fn log_probabilities(&self) -> &[f64] {
        &self.log_probabilities
    }

    /// Probabilities.
    pub fn probabilities(&self) -> Vec<f64> {
        self.log_probabilities.iter().map(|p| p.exp()).collect()
    }

    /// The MAP class; ties break toward the lowest index (METHOD.md §3).
    pub fn map_class(&self) -> usize {
        let mut best = 0;
        for (n, &p) in self.log_probabilities.iter().enumerate() {
            if p > self.log_probabilities[best] {
                best = n;
            }
        }
        best
    }

    /// Probability of the MAP class.
    pub fn max_probability(&self) -> f64 {
        self.log_probabilities[self.map_class()].exp()
    }

    /// Eq. 6: the decided class once max_n P(n | z) > β (strictly), else `None`.
    pub fn decision(&self, threshold: f64) -> Option<usize> {
        (self.max_probability() > threshold).then(|| self.map_class())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_sum_exp_is_stable_for_large_magnitudes() {
        assert!((log_sum_exp(&[1000.0, 1000.0]) - (1000.0 + 2f64.ln())).abs() < 1e-12);
        assert!((log_sum_exp(&[-1000.0, -1000.0]) - (-1000.0 + 2f64.ln())).abs() < 1e-12);
        assert_eq!(log_sum_exp(&[]), f64::NEG_INFINITY);
        assert_eq!(log_sum_exp(&[f64::NEG_INFINITY]), f64::NEG_INFINITY);
    }

    #[test]
    fn update_matches_bayes_rule_by_hand() {
        // Prior 1/2, 1/2; likelihoods 0.2 and 0.6: posterior 0.25, 0.75.
        let mut posterior = Posterior::uniform(2);
        posterior.update(&[0.2f64.ln(), 0.6f64.ln()]);
        let p = posterior.probabilities();
        assert!((p[0] - 0.25).abs() < 1e-12 && (p[1] - 0.75).abs() < 1e-12);
        // A second contact with likelihoods 0.5, 0.1: ∝ 0.125, 0.075.
        posterior.update(&[0.5f64.ln(), 0.1f64.ln()]);
        let p = posterior.probabilities();
        assert!((p[0] - 0.625).abs() < 1e-12, "{p:?}");
    }

    #[test]
    fn decision_needs_strictly_more_than_the_threshold() {
        let mut posterior = Posterior::uniform(2);
        posterior.update(&[0.5f64.ln(), 0.5f64.ln()]);
        assert_eq!(posterior.decision(0.5), None);
        assert_eq!(posterior.decision(0.49), Some(0)); // tie: lowest index
        posterior.update(&[0.1f64.ln(), 0.9f64.ln()]);
        assert_eq!(posterior.decision(0.85), Some(1));
        assert_eq!(posterior.decision(0.9), None);
    }

    #[test]
    fn threshold_zero_decides_at_once() {
        let posterior = Posterior::uniform(6);
        assert_eq!(posterior.decision(0.0), Some(0));
    }
}
