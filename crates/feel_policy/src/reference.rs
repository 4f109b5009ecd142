//! The located reading and perception (Eqs. 1, 5, 8, 9) as written, in log
//! space with the platform's `exp` and `ln`, every prediction error read
//! again at every step: what the tests hold [`crate::Exploration`] to (the
//! posterior, every location's belief and the interestingness within 1e-12,
//! choices among the exact ties). Slow on purpose; never used to decide.

use crate::Reading;

fn log_sum_exp(values: &[f64]) -> f64 {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    max + values.iter().map(|v| (v - max).exp()).sum::<f64>().ln()
}

fn normalise(logs: &mut [f64]) {
    let norm = log_sum_exp(logs);
    for l in logs {
        *l -= norm;
    }
}

/// One episode's state, nothing kept between steps but the logarithms and
/// the last errors.
#[derive(Debug, Clone)]
pub struct Reference {
    reading: Reading,
    threshold: f64,
    posterior: Vec<f64>,
    /// [s][n] log beliefs.
    beliefs: Vec<Vec<f64>>,
    previous_error: Vec<f64>,
    error: Vec<f64>,
}

impl Reference {
    /// Before the first contact; `reading` is [`Reading::Located`] or
    /// [`Reading::LocationMax`] (the joint readings are not written here).
    pub fn new(reading: Reading, classes: usize, locations: usize, threshold: f64) -> Reference {
        let uniform = -(classes as f64).ln();
        let e0 = 1.0 / classes as f64 - threshold;
        Reference {
            reading,
            threshold,
            posterior: vec![uniform; classes],
            beliefs: vec![vec![uniform; classes]; locations],
            previous_error: vec![e0; locations],
            error: vec![e0; locations],
        }
    }

    /// A contact at `location` with per-class log-likelihood `log_likelihood`.
    pub fn observe(&mut self, location: usize, log_likelihood: &[f64]) {
        for (p, l) in self.posterior.iter_mut().zip(log_likelihood) {
            *p += l;
        }
        normalise(&mut self.posterior);
        for (b, l) in self.beliefs[location].iter_mut().zip(log_likelihood) {
            *b += l;
        }
        normalise(&mut self.beliefs[location]);
        let map = self.map();
        self.previous_error = self.error.clone();
        for (s, belief) in self.beliefs.iter().enumerate() {
            let read = match self.reading {
                Reading::LocationMax => belief.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                _ => belief[map],
            };
            self.error[s] = read.exp() - self.threshold;
        }
    }

    /// log P(n | z_1..t), normalised.
    pub fn posterior(&self) -> &[f64] {
        &self.posterior
    }

    /// log `B_t[s][n]` for every location.
    pub fn beliefs(&self) -> &[Vec<f64>] {
        &self.beliefs
    }

    /// The MAP class, lowest index on ties.
    pub fn map(&self) -> usize {
        let mut best = 0;
        for (n, &p) in self.posterior.iter().enumerate() {
            if p > self.posterior[best] {
                best = n;
            }
        }
        best
    }

    /// I_t(s) = e_{t−1}(s) · e_t(s) for every location.
    pub fn interestingness(&self) -> Vec<f64> {
        self.previous_error.iter().zip(&self.error).map(|(a, b)| a * b).collect()
    }
}
