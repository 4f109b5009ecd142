//! What can go wrong setting the simulator's parameters.

use thiserror::Error;

/// A simulator parameter that cannot be set (by name, as the recordings'
/// metadata writes them).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamError {
    /// The value as written is not a number.
    #[error("{rig} parameter {name}: '{text}' is not a number")]
    NotANumber {
        /// `sim` or `gripper`.
        rig: &'static str,
        /// The parameter.
        name: String,
        /// Its value as written.
        text: String,
    },
    /// The value is negative, infinite or NaN.
    #[error("{rig} parameter {name}: {value} is not a finite non-negative number")]
    OutOfRange {
        /// `sim` or `gripper`.
        rig: &'static str,
        /// The parameter.
        name: String,
        /// The value.
        value: f64,
    },
    /// No parameter has this name.
    #[error("unknown {rig} parameter '{name}': expected one of {}", known.join(", "))]
    Unknown {
        /// `sim` or `gripper`.
        rig: &'static str,
        /// The name given.
        name: String,
        /// The parameters there are.
        known: Vec<&'static str>,
    },
}
