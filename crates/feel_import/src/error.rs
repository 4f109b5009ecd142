use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong importing data.
#[derive(Debug, Error)]
pub enum ImportError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Writing the imported session failed.
    #[error(transparent)]
    Log(#[from] feel_log::LogError),
    /// A bag could not be read, or holds something unusable.
    #[error("{path}: {reason}")]
    Bag {
        /// The bag (file or folder).
        path: PathBuf,
        /// What was wrong, naming the topic, joint and time where there is one.
        reason: String,
    },
    /// A table could not be read (it names the file and the column).
    #[cfg(feature = "tables")]
    #[error(transparent)]
    Table(#[from] feel_tables::TableError),
    /// The data to write is inconsistent.
    #[error("{source_name}: {reason}")]
    Invalid {
        /// Where the data came from.
        source_name: String,
        /// What was wrong.
        reason: String,
    },
}
