//! feel's own result formats, each written and read here and nowhere else:
//!
//! - [`run`]: `run.json`, every option of a replay in the CLI's words;
//! - [`replay`]: the results folder `feel replay` writes (run.json and the
//!   episodes, steps, interestingness and visits tables);
//! - [`convert`]: the tables and `manifest.json` `feel convert` writes;
//! - [`study`]: the folder `feel study` writes;
//! - [`model`]: the table `feel model export` writes;
//! - [`live`]: the `explore.*` metadata of live sessions;
//! - [`info`]: the document `feel info --json` prints;
//! - [`paths`]: the one form every result gives a file's path in, so tables
//!   join on it.
//!
//! Without the default `tables` feature only [`run`], [`live`], [`info`]
//! and [`paths`] are built, and polars is not (`feel_explore` writes live
//! metadata but no tables).

mod error;
pub mod foxglove;
pub mod info;
pub mod live;
pub mod paths;
pub mod run;

#[cfg(feature = "tables")]
pub mod convert;
#[cfg(feature = "tables")]
pub mod model;
#[cfg(feature = "tables")]
pub mod replay;
#[cfg(feature = "tables")]
pub mod study;

pub use error::ResultsError;
