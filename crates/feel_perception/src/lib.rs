//! Bayesian perception of touch (paper §III-C, METHOD.md §2–3): histogram
//! likelihoods over the hand's finger, spread and wrist positions, a
//! log-space posterior update and the belief-threshold decision.
//!
//! Pure: no files, no clock, no randomness, no printing.
//!
//! ```
//! use feel_perception::{Histograms, Matrix, ModelOptions, Posterior, TrainingContact};
//! // 50 samples of the BH8's five channels (any hand: its own count).
//! let a = Matrix::from_rows(&[[0.0, 0.0, 0.0, 0.0, 0.0]; 50]);
//! let b = Matrix::from_rows(&[[1.0, 1.0, 1.0, 1.0, 1.0]; 50]);
//! let training = [
//!     TrainingContact { class: 0, location: 0, matrix: &a },
//!     TrainingContact { class: 1, location: 0, matrix: &b },
//! ];
//! let model = Histograms::train(&ModelOptions::default(), 2, 1, &training).unwrap().log_model();
//! let mut posterior = Posterior::uniform(2);
//! posterior.update(&model.contact_log_likelihood(0, &a).unwrap());
//! assert!(posterior.probabilities()[0] > 0.5);
//! ```

mod bayes;
mod error;
mod histogram;
mod ln;
mod matrix;

pub use bayes::{Belief, Posterior, Relative, Settled, argmax, log_sum_exp};
pub use error::PerceptionError;
pub use histogram::{
    BinEdges, Histograms, LogModel, MAX_CELLS, MAX_SMOOTHING_WORK, ModelKind, ModelOptions, Normalise,
    Smoothing, TrainingContact, check_cells,
};
pub use ln::{ln_into, ln_lanes};
pub use matrix::Matrix;
