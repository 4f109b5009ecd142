use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong reading or writing a feel recording.
#[derive(Debug, Error)]
pub enum LogError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not an MCAP file.
    #[error("{path}: not an MCAP file ({reason})")]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// What was found instead.
        reason: String,
    },
    /// The file is MCAP but not a feel recording, or its session metadata is bad.
    #[error("{path}: not a feel recording: {reason}")]
    NotFeel {
        /// The file.
        path: PathBuf,
        /// What is missing or wrong.
        reason: String,
    },
    /// A message in an intact part of the file is wrong (its channel's type,
    /// or it does not decode).
    #[error("{path}: {reason}")]
    Content {
        /// The file.
        path: PathBuf,
        /// What was wrong, naming the channel.
        reason: String,
    },
    /// A channel has the wrong schema, encoding or contents.
    #[error("{path}: channel {topic}: {reason}")]
    Channel {
        /// The file.
        path: PathBuf,
        /// The channel's topic.
        topic: String,
        /// What was wrong.
        reason: String,
    },
    /// The MCAP writer failed.
    #[error("{path}: writing MCAP: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: mcap::McapError,
    },
    /// A message could not be encoded.
    #[error("encoding {type_name}: {source}")]
    Encode {
        /// The message type.
        type_name: &'static str,
        /// The cause.
        source: cdr::Error,
    },
}
