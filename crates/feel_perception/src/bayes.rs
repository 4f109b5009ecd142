//! The recursive Bayesian update (Eqs. 1, 2, 5) in log space, and the
//! threshold decision (Eq. 6).

/// `log Σ exp(x)`, stable: the maximum is subtracted first. `-inf` for an
/// empty slice or one of only `-inf`.
pub fn log_sum_exp(values: &[f64]) -> f64 {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY {
        return max;
    }
    max + libm::log(values.iter().map(|v| libm::exp(v - max)).sum::<f64>())
}

/// Below this a probability is carried by its logarithm: a class that
/// fell this far can come back, and a product of small numbers cannot.
const TINY: f64 = 1e-290;

/// A contact's likelihood relative to its largest: `linear[n]` =
/// exp(ℓ_n − max), in (0, 1], with `max` = max_n ℓ_n. What a Bayes step
/// multiplies by; computed once per contact ([`Relative::of`]).
#[derive(Debug, Clone, Copy)]
pub struct Relative<'a> {
    /// max_n ℓ_n.
    pub max: f64,
    /// exp(ℓ_n − max) per class.
    pub linear: &'a [f64],
}

impl Relative<'_> {
    /// Fills `linear` from `log_likelihood` and returns the maximum. The one
    /// function every caller uses, so a contact scored live and the same
    /// contact replayed multiply by the same numbers.
    pub fn of(log_likelihood: &[f64], linear: &mut Vec<f64>) -> f64 {
        let max = log_likelihood.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        linear.clear();
        linear.extend(log_likelihood.iter().map(|l| libm::exp(l - max)));
        max
    }
}

/// A belief held as probabilities alone (every one at least 10⁻²⁹⁰, no
/// logarithms) and its MAP class, borrowed ([`Belief::start_from`]).
#[derive(Debug, Clone, Copy)]
pub struct Settled<'a> {
    /// The probabilities.
    pub probabilities: &'a [f64],
    /// The most probable class, lowest index on ties.
    pub map: usize,
}

/// A normalised distribution over classes, updated by Bayes' rule: its
/// probabilities, and their logarithms once one of them is tiny.
///
/// While every probability is at least `TINY` (10⁻²⁹⁰) a step is a product and a
/// division: P′_n = P_n · r_n / Z with r = exp(ℓ − max ℓ) and
/// Z = Σ_n P_n · r_n, no logarithm and no exponential. When a step would
/// take a probability below `TINY` (10⁻²⁹⁰), the logarithms are taken once and
/// kept from then on (log P′ = log P + ℓ − max ℓ − ln Z, one logarithm a
/// step), so a class that fell out of floating-point range can come back as
/// it does in log space; a class below `TINY` (10⁻²⁹⁰) takes its probability from
/// its logarithm, as does one whose factor r_n or product falls below that
/// or out of full precision. When Z itself is too small to trust (every likely class
/// far below the contact's best), the step is done in log space throughout.
#[derive(Debug, Clone, PartialEq)]
pub struct Belief {
    probabilities: Vec<f64>,
    /// Empty while every probability is at least `TINY` (10⁻²⁹⁰).
    logs: Vec<f64>,
    /// The most probable class, lowest index on ties.
    map: usize,
}

impl Belief {
    /// The uniform distribution over `classes`.
    pub fn uniform(classes: usize) -> Belief {
        let mut belief = Belief { probabilities: Vec::new(), logs: Vec::new(), map: 0 };
        belief.reset_uniform(classes);
        belief
    }

    /// Back to uniform, keeping the buffers.
    pub fn reset_uniform(&mut self, classes: usize) {
        self.probabilities.clear();
        self.probabilities.resize(classes, 1.0 / classes as f64);
        self.logs.clear();
        self.map = 0;
    }

    /// From probabilities that sum to 1.
    fn set(&mut self, probabilities: impl Iterator<Item = f64>) {
        self.probabilities.clear();
        self.probabilities.extend(probabilities);
        self.logs.clear();
        if self.probabilities.iter().any(|&p| p < TINY) {
            self.logs.extend(self.probabilities.iter().map(|&p| libm::log(p)));
        }
        self.map = argmax(&self.probabilities);
    }

    /// One Bayes step (Eqs. 1, 5) with a contact's log-likelihood and its
    /// [`Relative`] form.
    pub fn update(&mut self, log_likelihood: &[f64], relative: Relative<'_>) {
        let mut z = 0.0;
        for (p, r) in self.probabilities.iter().zip(relative.linear) {
            z += p * r;
        }
        if !(z >= 1e-200 && z.is_finite()) {
            self.update_in_logs(log_likelihood);
        } else if self.logs.is_empty() {
            let scale = 1.0 / z;
            let tiny = self
                .probabilities
                .iter()
                .zip(relative.linear)
                .any(|(p, &r)| r < f64::MIN_POSITIVE || p * (r * scale) < TINY);
            if tiny {
                self.logs.extend(self.probabilities.iter().map(|&p| libm::log(p)));
                self.step_with_logs(log_likelihood, relative, z);
            } else {
                for (p, r) in self.probabilities.iter_mut().zip(relative.linear) {
                    *p *= r * scale;
                }
            }
        } else {
            self.step_with_logs(log_likelihood, relative, z);
        }
        self.map = argmax(&self.probabilities);
    }

    fn step_with_logs(&mut self, log_likelihood: &[f64], relative: Relative<'_>, z: f64) {
        let log_z = libm::log(z) + relative.max;
        let scale = 1.0 / z;
        for ((lp, p), (l, r)) in self
            .logs
            .iter_mut()
            .zip(self.probabilities.iter_mut())
            .zip(log_likelihood.iter().zip(relative.linear))
        {
            *lp += l - log_z;
            // The product only from full-precision factors to a value
            // that stays in range; the logarithm otherwise. (r · (1/Z)
            // first: it is at least the result, where P · r may leave the
            // normal range.)
            let next = *p * (r * scale);
            *p = if *p >= TINY && *r >= f64::MIN_POSITIVE && next >= TINY { next } else { libm::exp(*lp) };
        }
    }

    fn update_in_logs(&mut self, log_likelihood: &[f64]) {
        if self.logs.is_empty() {
            self.logs.extend(self.probabilities.iter().map(|&p| libm::log(p)));
        }
        for (lp, l) in self.logs.iter_mut().zip(log_likelihood) {
            *lp += l;
        }
        let norm = log_sum_exp(&self.logs);
        for (lp, p) in self.logs.iter_mut().zip(self.probabilities.iter_mut()) {
            *lp -= norm;
            *p = libm::exp(*lp);
        }
    }

    /// The belief a uniform prior over `log_likelihood.len()` classes
    /// becomes after this one contact, if [`Belief::update`] keeps it as
    /// probabilities alone (every one at least 10⁻²⁹⁰, no logarithms): then
    /// [`Belief::start_from`] with its probabilities and MAP class leaves a
    /// uniform belief exactly as that update would. A contact met many times (off-line replay's) can
    /// have it worked out once.
    pub fn after_uniform(log_likelihood: &[f64], relative: Relative<'_>) -> Option<Belief> {
        let mut belief = Belief::uniform(log_likelihood.len());
        belief.update(log_likelihood, relative);
        belief.logs.is_empty().then_some(belief)
    }

    /// Takes the probabilities and MAP class of a belief that
    /// [`Belief::after_uniform`] gave: in place of a uniform belief, the bits
    /// of updating it with that contact.
    pub fn start_from(&mut self, settled: Settled<'_>) {
        self.probabilities.clear();
        self.probabilities.extend_from_slice(settled.probabilities);
        self.logs.clear();
        self.map = settled.map;
    }

    /// The probabilities.
    pub fn probabilities(&self) -> &[f64] {
        &self.probabilities
    }

    /// log P per class: kept ones, or the logarithms of the probabilities.
    pub fn log_probabilities(&self) -> Vec<f64> {
        if self.logs.is_empty() {
            self.probabilities.iter().map(|&p| libm::log(p)).collect()
        } else {
            self.logs.clone()
        }
    }

    /// The most probable class, lowest index on ties.
    pub fn map_class(&self) -> usize {
        self.map
    }
}

/// The index of the largest value, the lowest on ties (METHOD.md §3); 0 for
/// none, and a NaN is never larger. The best value is kept in a register
/// and chosen without a branch: which class leads changes from contact to
/// contact, and a branch on it is mispredicted about as often.
pub fn argmax(values: &[f64]) -> usize {
    let Some((&first, rest)) = values.split_first() else { return 0 };
    let (mut best, mut best_value) = (0, first);
    for (n, &p) in (1..).zip(rest) {
        let larger = p > best_value;
        best = if larger { n } else { best };
        best_value = if larger { p } else { best_value };
    }
    best
}

/// The posterior over classes P(n | z_1..t) (METHOD.md §3).
#[derive(Debug, Clone, PartialEq)]
pub struct Posterior {
    belief: Belief,
}

impl Posterior {
    /// The uniform prior P(n) = 1/N (Eq. 2).
    pub fn uniform(classes: usize) -> Posterior {
        Posterior { belief: Belief::uniform(classes) }
    }

    /// Back to the uniform prior, keeping the buffers.
    pub fn reset_uniform(&mut self, classes: usize) {
        self.belief.reset_uniform(classes);
    }

    /// Sets it from positive weights (normalised here), in place.
    pub fn set_from_weights(&mut self, weights: &[f64]) {
        let sum: f64 = weights.iter().sum();
        self.belief.set(weights.iter().map(|w| w / sum));
    }

    /// Adds one contact's evidence (Eqs. 1, 5): P(n | z_1..t) ∝
    /// P(z_t | n) · P(n | z_1..t−1).
    pub fn update(&mut self, log_likelihood: &[f64]) {
        let mut linear = Vec::with_capacity(log_likelihood.len());
        let max = Relative::of(log_likelihood, &mut linear);
        self.update_relative(log_likelihood, Relative { max, linear: &linear });
    }

    /// A uniform posterior's first contact, its update worked out already
    /// ([`Belief::start_from`]).
    pub fn start_from(&mut self, settled: Settled<'_>) {
        self.belief.start_from(settled);
    }

    /// [`Posterior::update`] with the contact's [`Relative`] likelihood
    /// already computed (off-line replay computes it once per contact).
    pub fn update_relative(&mut self, log_likelihood: &[f64], relative: Relative<'_>) {
        self.belief.update(log_likelihood, relative);
    }

    /// Log probabilities, normalised.
    pub fn log_probabilities(&self) -> Vec<f64> {
        self.belief.log_probabilities()
    }

    /// Probabilities, as a new vector.
    pub fn probabilities(&self) -> Vec<f64> {
        self.belief.probabilities.clone()
    }

    /// Probabilities, borrowed.
    pub fn linear(&self) -> &[f64] {
        &self.belief.probabilities
    }

    /// The MAP class; ties break toward the lowest index (METHOD.md §3).
    pub fn map_class(&self) -> usize {
        self.belief.map
    }

    /// Probability of the MAP class.
    pub fn max_probability(&self) -> f64 {
        self.belief.probabilities[self.belief.map]
    }

    /// Eq. 6: the decided class once max_n P(n | z) > β (strictly), else `None`.
    pub fn decision(&self, threshold: f64) -> Option<usize> {
        (self.max_probability() > threshold).then_some(self.belief.map)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn argmax_takes_the_lowest_index_of_the_largest_and_never_a_nan() {
        assert_eq!(argmax(&[]), 0);
        assert_eq!(argmax(&[0.2, 0.5, 0.1, 0.5]), 1);
        assert_eq!(argmax(&[0.7, 0.5, 0.7]), 0);
        assert_eq!(argmax(&[0.1, 0.2, 0.3]), 2);
        assert_eq!(argmax(&[0.1, f64::NAN, 0.3, f64::NAN]), 2);
        assert_eq!(argmax(&[f64::NAN, 0.3]), 0, "nothing is larger than a NaN in the lead");
        assert_eq!(argmax(&[-0.0, 0.0]), 0, "-0 and +0 tie");
        // As the scan it replaces, on every ordering of a few values.
        let values = [0.25, 0.5, 0.5, 0.125, 1.0, 1.0];
        for rotation in 0..values.len() {
            let mut v = values;
            v.rotate_left(rotation);
            let mut best = 0;
            for (n, &p) in v.iter().enumerate() {
                if p > v[best] {
                    best = n;
                }
            }
            assert_eq!(argmax(&v), best, "{v:?}");
        }
    }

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
