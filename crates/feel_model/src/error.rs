use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong building, saving, loading or applying a model.
#[derive(Debug, Error)]
pub enum ModelError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A recording could not be read.
    #[error(transparent)]
    Log(#[from] feel_log::LogError),
    /// The perception model refused the data or options.
    #[error(transparent)]
    Perception(#[from] feel_perception::PerceptionError),
    /// The file is not a model, or not one this feel reads.
    #[error("{path}: {reason}")]
    BadModel {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Inputs do not fit together (recordings, options, model).
    #[error("{0}")]
    Mismatch(String),
}
