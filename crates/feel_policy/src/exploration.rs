use feel_perception::Posterior;

/// The state of one episode that policies read (SPEC §4).
#[derive(Debug, Clone)]
pub struct Exploration {
    threshold: f64,
    contacts: usize,
    posterior: Posterior,
    /// B_t[s][n], as normalised probabilities, flattened [s][n].
    location_beliefs: Vec<f64>,
    /// Location beliefs in log space, flattened [s][n].
    location_log_beliefs: Vec<f64>,
    classes: usize,
    /// e_{t−1}(s) and e_t(s).
    previous_error: Vec<f64>,
    error: Vec<f64>,
    /// I_t(s).
    interestingness: Vec<f64>,
}

impl Exploration {
    /// Before the first contact: uniform posterior and beliefs, e_0(s) = 1/N − β.
    pub fn new(classes: usize, locations: usize, threshold: f64) -> Exploration {
        let uniform = 1.0 / classes as f64;
        let e0 = uniform - threshold;
        Exploration {
            threshold,
            contacts: 0,
            posterior: Posterior::uniform(classes),
            location_beliefs: vec![uniform; classes * locations],
            location_log_beliefs: vec![-(classes as f64).ln(); classes * locations],
            classes,
            previous_error: vec![e0; locations],
            error: vec![e0; locations],
            interestingness: vec![e0 * e0; locations],
        }
    }

    /// Adds a contact at `location` with per-class log-likelihood
    /// `log_likelihood` (Eq. 4): updates the posterior (Eqs. 1, 5), the
    /// location's belief, the prediction errors (Eq. 9) and the
    /// interestingness (Eq. 8).
    pub fn observe(&mut self, location: usize, log_likelihood: &[f64]) {
        self.contacts += 1;
        self.posterior.update(log_likelihood);
        let n = self.classes;
        let logs = &mut self.location_log_beliefs[location * n..(location + 1) * n];
        for (b, l) in logs.iter_mut().zip(log_likelihood) {
            *b += l;
        }
        let norm = feel_perception::log_sum_exp(logs);
        let probabilities = &mut self.location_beliefs[location * n..(location + 1) * n];
        for (p, b) in probabilities.iter_mut().zip(logs.iter_mut()) {
            *b -= norm;
            *p = b.exp();
        }
        let map = self.posterior.map_class();
        std::mem::swap(&mut self.previous_error, &mut self.error);
        for (s, e) in self.error.iter_mut().enumerate() {
            *e = self.location_beliefs[s * n + map] - self.threshold;
        }
        for (i, (prev, now)) in
            self.interestingness.iter_mut().zip(self.previous_error.iter().zip(&self.error))
        {
            *i = prev * now;
        }
    }

    /// The belief threshold β.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// Contacts observed so far.
    pub fn contacts(&self) -> usize {
        self.contacts
    }

    /// Number of locations.
    pub fn locations(&self) -> usize {
        self.error.len()
    }

    /// Number of classes.
    pub fn classes(&self) -> usize {
        self.classes
    }

    /// The global posterior P(n | z_1..t).
    pub fn posterior(&self) -> &Posterior {
        &self.posterior
    }

    /// B_t[location][·] as probabilities.
    pub fn location_belief(&self, location: usize) -> &[f64] {
        &self.location_beliefs[location * self.classes..(location + 1) * self.classes]
    }

    /// e_t(s) for every location.
    pub fn prediction_error(&self) -> &[f64] {
        &self.error
    }

    /// I_t(s) for every location.
    pub fn interestingness(&self) -> &[f64] {
        &self.interestingness
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ln(p: &[f64]) -> Vec<f64> {
        p.iter().map(|x: &f64| x.ln()).collect()
    }

    #[test]
    fn before_any_contact_everything_is_uniform() {
        let e = Exploration::new(4, 3, 0.8);
        assert_eq!(e.prediction_error(), &[0.25 - 0.8; 3]);
        for i in e.interestingness() {
            assert!((i - 0.55 * 0.55).abs() < 1e-15);
        }
        assert_eq!(e.location_belief(2), &[0.25; 4]);
    }

    #[test]
    fn beliefs_are_per_location_and_errors_follow_eq_9() {
        // Two classes, β = 0.5. A contact at location 1 with likelihoods 0.2, 0.6.
        let mut e = Exploration::new(2, 3, 0.5);
        e.observe(1, &ln(&[0.2, 0.6]));
        // Global posterior and B[1]: 0.25, 0.75; MAP ĉ = 1.
        assert!((e.location_belief(1)[1] - 0.75).abs() < 1e-12);
        assert_eq!(e.location_belief(0), &[0.5, 0.5]);
        let err = e.prediction_error();
        assert!((err[1] - 0.25).abs() < 1e-12);
        assert!(err[0].abs() < 1e-12 && err[2].abs() < 1e-12);
        // I_1(s) = e_0(s) · e_1(s), e_0 = 1/2 − 1/2 = 0.
        assert!(e.interestingness().iter().all(|i| i.abs() < 1e-12));

        // A second contact at location 0 favouring class 0 (0.9, 0.1):
        // global ∝ 0.25·0.9, 0.75·0.1 = 0.225, 0.075 → ĉ = 0.
        e.observe(0, &ln(&[0.9, 0.1]));
        assert_eq!(e.posterior().map_class(), 0);
        let err = e.prediction_error().to_vec();
        assert!((err[0] - (0.9 - 0.5)).abs() < 1e-12);
        assert!((err[1] - (0.25 - 0.5)).abs() < 1e-12);
        assert!(err[2].abs() < 1e-12);
        // I_2 = e_1 · e_2: location 1: 0.25 · (−0.25); location 0: 0 · 0.4.
        let i = e.interestingness();
        assert!((i[1] + 0.0625).abs() < 1e-12);
        assert!(i[0].abs() < 1e-12 && i[2].abs() < 1e-12);
    }

    #[test]
    fn interestingness_changes_sign_when_a_belief_crosses_the_threshold() {
        // Three classes, β = 0.6. Location 0 belief in class 0 goes 1/3 → 0.8.
        let mut e = Exploration::new(3, 2, 0.6);
        e.observe(0, &ln(&[0.8, 0.1, 0.1]));
        let e1 = 0.8 - 0.6;
        let e0 = 1.0 / 3.0 - 0.6;
        assert!((e.interestingness()[0] - e0 * e1).abs() < 1e-12);
        assert!(e.interestingness()[0] < 0.0, "crossing β makes I negative");
        // An unexplored location keeps (1/N − β)² > 0.
        assert!((e.interestingness()[1] - e0 * e0).abs() < 1e-12);
        // Touching 0 again in the same direction: both errors above β, I > 0.
        e.observe(0, &ln(&[0.8, 0.1, 0.1]));
        assert!(e.interestingness()[0] > 0.0);
    }
}
