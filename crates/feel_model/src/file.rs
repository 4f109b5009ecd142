//! The model file: magic, format version, then the postcard encoding of
//! [`ModelFile`] — options, bin edges, counts and the training inputs with
//! their BLAKE3 hashes.

use std::path::Path;

use feel_perception::{Histograms, ModelOptions};
use serde::{Deserialize, Serialize};

use crate::{Dataset, ModelError, Split};

/// First bytes of every model file.
pub const MAGIC: &[u8; 8] = b"FEELMODL";
/// Version of the model file format; other versions are refused.
pub const FORMAT_VERSION: u32 = 1;

/// A recording given to `feel train`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrainingInput {
    /// Path as given.
    pub path: String,
    /// BLAKE3 of its bytes, hex.
    pub blake3: String,
    /// Object class.
    pub object: String,
    /// Session number.
    pub session: u32,
    /// Contacts it holds.
    pub contacts: u32,
    /// True if it is a training session under the split.
    pub trained: bool,
}

/// A trained measurement model and where it came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelFile {
    /// feel's version.
    pub feel_version: String,
    /// Class names, in class-index order.
    pub classes: Vec<String>,
    /// Samples per contact of the recordings.
    pub samples_per_contact: usize,
    /// The train/test split by session.
    pub split: Split,
    /// Every recording given, training or not, sorted as the data set is.
    pub inputs: Vec<TrainingInput>,
    /// The histograms, with their options and bin edges.
    pub histograms: Histograms,
}

impl ModelFile {
    /// Trains the model of `options` on the training sessions of `dataset`.
    pub fn train(
        dataset: &Dataset,
        options: &ModelOptions,
        split: &Split,
        feel_version: &str,
    ) -> Result<ModelFile, ModelError> {
        let present = dataset.session_numbers();
        let missing: Vec<u32> = split.train.iter().copied().filter(|s| !present.contains(s)).collect();
        if !missing.is_empty() {
            return Err(ModelError::Mismatch(format!(
                "no recordings of training session(s) {} (recordings have sessions {})",
                crate::format_sessions(&missing),
                crate::format_sessions(&present)
            )));
        }
        let contacts = dataset.training_contacts(split);
        let histograms = Histograms::train(options, dataset.classes.len(), dataset.locations, &contacts)
            .map_err(|e| {
                match e {
                    feel_perception::PerceptionError::Training(reason) if reason.starts_with("class ") => {
                        // Name the class rather than its index.
                        let index: Option<usize> =
                            reason.split_whitespace().nth(1).and_then(|n| n.parse().ok());
                        let name = index.and_then(|i| dataset.classes.get(i)).cloned().unwrap_or_default();
                        ModelError::Mismatch(format!(
                            "class {name} has no contacts in the training sessions ({})",
                            split.description
                        ))
                    }
                    other => ModelError::Perception(other),
                }
            })?;
        let inputs = dataset
            .sessions
            .iter()
            .map(|s| TrainingInput {
                path: s.path.display().to_string(),
                blake3: s.blake3.clone(),
                object: s.object.clone(),
                session: s.session,
                contacts: s.contacts.len() as u32,
                trained: split.train.contains(&s.session),
            })
            .collect();
        Ok(ModelFile {
            feel_version: feel_version.into(),
            classes: dataset.classes.clone(),
            samples_per_contact: dataset.samples_per_contact,
            split: split.clone(),
            inputs,
            histograms,
        })
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, ModelError> {
        let mut bytes = MAGIC.to_vec();
        bytes.extend(FORMAT_VERSION.to_le_bytes());
        let body = postcard::to_stdvec(self)
            .map_err(|e| ModelError::Mismatch(format!("cannot encode the model: {e}")))?;
        bytes.extend(body);
        Ok(bytes)
    }

    /// Writes the model to `path` (through a temporary file, so a failed
    /// write never leaves half a model).
    pub fn save(&self, path: &Path) -> Result<Vec<u8>, ModelError> {
        let bytes = self.to_bytes()?;
        let temporary = path.with_extension("partial");
        let io = |source| ModelError::Io { path: path.into(), source };
        std::fs::write(&temporary, &bytes).map_err(io)?;
        std::fs::rename(&temporary, path).map_err(io)?;
        Ok(bytes)
    }

    /// Decodes a model file's bytes; `path` names it in errors.
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<ModelFile, ModelError> {
        let bad = |reason: String| ModelError::BadModel { path: path.into(), reason };
        if bytes.len() < MAGIC.len() + 4 || &bytes[..MAGIC.len()] != MAGIC {
            return Err(bad("not a feel model file (no FEELMODL header)".into()));
        }
        let mut version = [0u8; 4];
        version.copy_from_slice(&bytes[MAGIC.len()..MAGIC.len() + 4]);
        let version = u32::from_le_bytes(version);
        if version != FORMAT_VERSION {
            return Err(bad(format!(
                "model format version {version}; this feel reads version {FORMAT_VERSION} (retrain with this feel)"
            )));
        }
        let model: ModelFile = postcard::from_bytes(&bytes[MAGIC.len() + 4..])
            .map_err(|e| bad(format!("model file is damaged: {e}")))?;
        model.histograms.options.validate().map_err(|e| bad(e.to_string()))?;
        let h = &model.histograms;
        let expected = h.classes * h.locations * h.options.channels.len() * h.options.bins;
        if h.counts.len() != expected
            || h.edges.len() != h.options.channels.len()
            || h.classes != model.classes.len()
        {
            return Err(bad("model file is damaged: its tables do not match its options".into()));
        }
        Ok(model)
    }

    /// Reads a model file.
    pub fn load(path: &Path) -> Result<ModelFile, ModelError> {
        let bytes = std::fs::read(path).map_err(|source| ModelError::Io { path: path.into(), source })?;
        ModelFile::from_bytes(path, &bytes)
    }

    /// Checks recordings can be scored by this model: same number of
    /// locations and samples per contact, objects among its classes.
    pub fn check_fits(&self, dataset: &Dataset) -> Result<(), ModelError> {
        if dataset.locations != self.histograms.locations {
            return Err(ModelError::Mismatch(format!(
                "the model has {} locations, the recordings {}",
                self.histograms.locations, dataset.locations
            )));
        }
        if dataset.samples_per_contact != self.samples_per_contact {
            return Err(ModelError::Mismatch(format!(
                "the model was trained on {} samples per contact, the recordings have {}",
                self.samples_per_contact, dataset.samples_per_contact
            )));
        }
        for session in &dataset.sessions {
            if !self.classes.contains(&session.object) {
                return Err(ModelError::Mismatch(format!(
                    "{}: object '{}' is not one of the model's classes ({})",
                    session.path.display(),
                    session.object,
                    self.classes.join(", ")
                )));
            }
        }
        Ok(())
    }
}
