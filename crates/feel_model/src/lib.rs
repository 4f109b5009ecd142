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

pub use dataset::{
    Dataset, Known, SessionData, SessionsError, Split, expand_inputs, format_sessions, parse_sessions,
};
pub use error::ModelError;
pub use evaluate::{Evaluation, single_contacts};
pub use feel_perception::argmax;
pub use file::{CutContacts, FORMAT_VERSION, MAGIC, ModelFile, TrainingInput, cut_by};

/// BLAKE3 of `bytes`, as lowercase hex: how feel names file contents.
pub fn blake3_hex(bytes: &[u8]) -> String {
    blake3::hash(bytes).to_hex().to_string()
}

/// Reads the recording at `path` and the BLAKE3 of its bytes, reading the
/// file once.
pub fn open_recording(path: &std::path::Path) -> Result<(feel_log::Recording, String), feel_log::LogError> {
    let (recording, blake3, _) = open(path, &|_| false, true)?;
    Ok((recording, blake3))
}

/// What a data set reads of the recording at `path`, and the BLAKE3 of its
/// bytes: its contacts, without the joint-state series
/// ([`feel_log::Recording::contacts_from_bytes`]); a file whose BLAKE3
/// `known` accepts for its metadata only ([`feel_log::Recording::metadata_only`];
/// its contacts too if that fails).
pub fn open_recording_known(
    path: &std::path::Path,
    known: &(dyn Fn(&str) -> bool + Sync),
) -> Result<(feel_log::Recording, String), feel_log::LogError> {
    let (recording, blake3, _) = open(path, known, false)?;
    Ok((recording, blake3))
}

/// The recording at `path`, the BLAKE3 of its bytes, and true if it was
/// read for its metadata only.
pub(crate) fn open(
    path: &std::path::Path,
    known: &(dyn Fn(&str) -> bool + Sync),
    series: bool,
) -> Result<(feel_log::Recording, String, bool), feel_log::LogError> {
    // Within the budget of input bytes: a data set read on many threads
    // holds no more files at once than on one.
    let read = feel_log::with_input(path, |bytes| {
        let blake3 = blake3_hex(bytes);
        let recording =
            match known(&blake3).then(|| feel_log::Recording::metadata_only(path, bytes)).flatten() {
                Some(recording) => (recording, blake3, true),
                None if series => (feel_log::Recording::from_bytes(path, bytes)?, blake3, false),
                None => (feel_log::Recording::contacts_from_bytes(path, bytes)?, blake3, false),
            };
        Ok(recording)
    });
    read.map_err(|source| feel_log::LogError::Io { path: path.into(), source })?
}

/// The `.feel` model file whose BLAKE3 is `hash`, looked for beside
/// `session`, in its parent folders (up to three) and in the current folder.
pub fn find_model(session: &std::path::Path, hash: &str) -> Option<std::path::PathBuf> {
    use std::path::{Path, PathBuf};
    let mut folders: Vec<PathBuf> = session.ancestors().skip(1).take(4).map(Path::to_path_buf).collect();
    folders.push(PathBuf::from("."));
    for folder in folders {
        let folder = if folder.as_os_str().is_empty() { PathBuf::from(".") } else { folder };
        let Ok(entries) = std::fs::read_dir(&folder) else { continue };
        let mut candidates: Vec<PathBuf> = entries
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|e| e == "feel"))
            .collect();
        candidates.sort();
        for candidate in candidates {
            if feel_log::read_input(&candidate).is_ok_and(|bytes| blake3_hex(&bytes) == hash) {
                return Some(candidate);
            }
        }
    }
    None
}
