//! From recordings to a measurement model and back: data sets of labelled
//! contacts, session splits (fixed or k-fold), the versioned model file, and
//! single-contact evaluation.
//!
//! ```no_run
//! use feel_model::{Dataset, ModelFile, Split, expand_inputs};
//! use feel_perception::ModelOptions;
//! let files = expand_inputs(&["recordings".into()]).unwrap();
//! let dataset = Dataset::load(&files).unwrap();
//! let model = ModelFile::train(&dataset, &ModelOptions::default(), &Split::sessions(&[1, 2, 3, 4, 5]), "0.1.0").unwrap();
//! model.save("model.feel".as_ref()).unwrap();
//! ```

mod dataset;
mod error;
mod evaluate;
mod file;

pub use dataset::{Dataset, SessionData, Split, expand_inputs, format_sessions, parse_sessions};
pub use error::ModelError;
pub use evaluate::{Evaluation, argmax, single_contacts};
pub use file::{FORMAT_VERSION, MAGIC, ModelFile, TrainingInput};

/// BLAKE3 of `bytes`, as lowercase hex: how feel names file contents.
pub fn blake3_hex(bytes: &[u8]) -> String {
    blake3::hash(bytes).to_hex().to_string()
}

/// Reads the recording at `path` and the BLAKE3 of its bytes, reading the
/// file once.
pub fn open_recording(path: &std::path::Path) -> Result<(feel_log::Recording, String), feel_log::LogError> {
    // Within the budget of input bytes: a data set read on many threads
    // holds no more files at once than on one.
    let read = feel_log::with_input(path, |bytes| {
        Ok((feel_log::Recording::from_bytes(path, bytes)?, blake3_hex(bytes)))
    });
    read.map_err(|source| feel_log::LogError::Io { path: path.into(), source })?
}
