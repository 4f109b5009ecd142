use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong writing or reading one of feel's result files.
#[derive(Debug, Error)]
pub enum ResultsError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not what feel writes there.
    #[error("{path}: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A table could not be written or read.
    #[cfg(feature = "tables")]
    #[error(transparent)]
    Table(#[from] feel_tables::TableError),
}
