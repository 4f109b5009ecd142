//! What can go wrong making a report.

use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong making a report.
#[derive(Debug, Error)]
pub enum ReportError {
    /// No results were given.
    #[error("no results given: name replay folders (with run.json) or live session files")]
    NoInputs,
    /// A results file or folder is missing or malformed.
    #[error("{path}: {reason}")]
    Input {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A table could not be read.
    #[error(transparent)]
    Table(#[from] feel_tables::TableError),
    /// A results folder could not be read.
    #[error(transparent)]
    Results(#[from] feel_results::ResultsError),
    /// A live session could not be read.
    #[error(transparent)]
    Log(#[from] feel_log::LogError),
    /// Results from different models, without `allow_mixed`.
    #[error(
        "the results come from {count} different models ({list}); allow mixed models to report them side by side"
    )]
    MixedModels {
        /// How many.
        count: usize,
        /// Their hashes (shortened) and where each was seen.
        list: String,
    },
    /// Two replay folders hold the same episodes (same model, seed, policy
    /// and threshold): they would count twice.
    #[error(
        "{}: holds the same episodes as {} (same model, seed {seed}, {policy} at β {threshold}): they would \
         count twice; replay with another seed to pool runs",
        dir.display(),
        other.display()
    )]
    CountedTwice {
        /// The folder named second.
        dir: PathBuf,
        /// The folder named first.
        other: PathBuf,
        /// Their seed.
        seed: u64,
        /// The policy both hold.
        policy: String,
        /// The threshold both hold.
        threshold: f64,
    },
    /// A figure could not be drawn.
    #[error("drawing {figure}: {reason}")]
    Plot {
        /// The figure.
        figure: String,
        /// Why.
        reason: String,
    },
    /// Writing the report failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}
