//! The model file: magic, format version, the BLAKE3 of the body (32
//! bytes), then the body: the postcard encoding of [`ModelFile`] — options,
//! bin edges, counts, the inputs with their BLAKE3 hashes and the contacts
//! cut from each test input.

use std::path::Path;

use feel_perception::{Histograms, Matrix, ModelOptions};
use serde::{Deserialize, Serialize};

use crate::{Dataset, Known, ModelError, Split};

/// First bytes of every model file.
pub const MAGIC: &[u8; 8] = b"FEELMODL";
/// Version of the model file format. Version 2 added the BLAKE3 of the body
/// after the version; version 3 the location step and the training data's
/// joint-state rates; version 4 the hand's channels; version 5 the contacts
/// cut from its test inputs. Versions 2 and 3 still load (as the BH8's), and
/// version 4 (its inputs are then read in full).
pub const FORMAT_VERSION: u32 = 5;

/// The most recordings a model file may name as its inputs.
pub const MAX_INPUTS: usize = 100_000;

/// The longest input path a model file may hold, bytes (Linux's PATH_MAX).
pub const MAX_INPUT_PATH: usize = 4096;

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

/// The contacts `feel train` cut from one of its test inputs and what was
/// wrong with it, kept in the model: a replay of the same bytes (by BLAKE3)
/// with the same reader ([`cut_by`]) reads the file's metadata and takes
/// these, rather than decoding every joint state again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CutContacts {
    /// The reader's problems with the file, as it reported them.
    pub problems: Vec<String>,
    /// Each complete contact's index and location.
    pub contacts: Vec<(u32, u32)>,
    /// Their matrices' values, a contact after another, each row after
    /// row: the model's samples per contact × channels a contact.
    #[serde(with = "le_f64")]
    pub values: Vec<f64>,
}

impl CutContacts {
    /// The contacts as a session's (index, location, matrix), the matrices
    /// of `channels` columns.
    pub fn matrices(&self, channels: usize) -> Vec<(u32, usize, Matrix)> {
        let width = self.values.len() / self.contacts.len().max(1);
        self.contacts
            .iter()
            .zip(self.values.chunks_exact(width.max(1)))
            .filter_map(|(&(index, location), values)| {
                Some((index, location as usize, Matrix::from_values(channels, values.to_vec())?))
            })
            .collect()
    }
}

/// A `Vec<f64>` as its values' little-endian bytes, one run of bytes: a
/// model's kept contacts load as fast as their bytes copy.
mod le_f64 {
    use serde::{Deserializer, Serializer, de};

    pub fn serialize<S: Serializer>(values: &[f64], serializer: S) -> Result<S::Ok, S::Error> {
        // On a little-endian machine the values' memory is their bytes.
        if cfg!(target_endian = "little") {
            return serializer.serialize_bytes(bytemuck::cast_slice(values));
        }
        let mut bytes = Vec::with_capacity(values.len() * 8);
        values.iter().for_each(|v| bytes.extend_from_slice(&v.to_le_bytes()));
        serializer.serialize_bytes(&bytes)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Vec<f64>, D::Error> {
        struct LeBytes;
        impl de::Visitor<'_> for LeBytes {
            type Value = Vec<f64>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("f64 values as little-endian bytes")
            }
            fn visit_bytes<E: de::Error>(self, bytes: &[u8]) -> Result<Vec<f64>, E> {
                if !bytes.len().is_multiple_of(8) {
                    return Err(E::invalid_length(bytes.len(), &self));
                }
                let value = |b: &[u8]| {
                    let mut le = [0u8; 8];
                    le.copy_from_slice(b);
                    f64::from_le_bytes(le)
                };
                Ok(bytes.chunks_exact(8).map(value).collect())
            }
        }
        deserializer.deserialize_bytes(LeBytes)
    }
}

/// Every input of a model trained on `dataset` under `split`, and the
/// contacts it keeps of each test input (a training input's are in the
/// histograms), in the data set's order.
fn inputs_and_cut(dataset: &Dataset, split: &Split) -> (Vec<TrainingInput>, Vec<Option<CutContacts>>) {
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
    let cut = dataset
        .sessions
        .iter()
        .map(|s| {
            (!split.train.contains(&s.session)).then(|| {
                let matrices = || s.contacts.iter().map(|(_, _, matrix)| matrix.values());
                let mut values = Vec::with_capacity(matrices().map(<[f64]>::len).sum());
                matrices().for_each(|m| values.extend_from_slice(m));
                CutContacts {
                    problems: s.problems.clone(),
                    contacts: s
                        .contacts
                        .iter()
                        .map(|(index, location, _)| (*index, *location as u32))
                        .collect(),
                    values,
                }
            })
        })
        .collect();
    (inputs, cut)
}

/// Who cut a model's kept contacts: this reader, by feel's version and
/// [`feel_log::CONTACT_CUT_REVISION`].
pub fn cut_by() -> String {
    format!("feel {} contact cut {}", feel_log::FEEL_VERSION, feel_log::CONTACT_CUT_REVISION)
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
    /// Wrist yaw between locations of the recordings, degrees.
    pub location_step_deg: f64,
    /// The joint-state rates of the training sessions, Hz (empty in a
    /// version 2 file, which did not record them).
    pub training_rates_hz: Vec<u32>,
    /// The hand's channels, the training matrices' columns, which
    /// `histograms.options.channels` index (the BH8's in a version 2 or 3
    /// file).
    pub channels: Vec<String>,
    /// The reader that cut [`ModelFile::cut`] ([`cut_by`] then; empty in a
    /// file before version 5).
    pub cut_by: String,
    /// The contacts cut from each test input (`None` for a training
    /// input), in the order of [`ModelFile::inputs`] (empty before version
    /// 5).
    pub cut: Vec<Option<CutContacts>>,
}

/// The body of a version 4 file: version 3's fields, then the channels.
#[derive(Deserialize)]
struct ModelFileV4 {
    v3: ModelFileV3,
    channels: Vec<String>,
}

/// The body of a version 3 file: version 2's fields, then two more
/// (postcard writes a struct's fields one after the other, nested or not).
#[derive(Deserialize)]
struct ModelFileV3 {
    v2: ModelFileV2,
    location_step_deg: f64,
    training_rates_hz: Vec<u32>,
}

/// The BH8's channels, which every version 2 and 3 file was trained on.
fn bh8_channels() -> Vec<String> {
    feel_log::CHANNEL_NAMES.iter().map(|n| (*n).to_owned()).collect()
}

/// The body of a version 2 file.
#[derive(Deserialize)]
struct ModelFileV2 {
    feel_version: String,
    classes: Vec<String>,
    samples_per_contact: usize,
    split: Split,
    inputs: Vec<TrainingInput>,
    histograms: Histograms,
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
        // The histograms on one thread, the inputs and the test sessions'
        // contacts on another.
        let (histograms, (inputs, cut)) = rayon::join(
            || Histograms::train(options, dataset.classes.len(), dataset.locations, &contacts),
            || inputs_and_cut(dataset, split),
        );
        let histograms = histograms.map_err(|e| {
            match e {
                feel_perception::PerceptionError::Training(reason) if reason.starts_with("class ") => {
                    // Name the class rather than its index.
                    let index: Option<usize> = reason.split_whitespace().nth(1).and_then(|n| n.parse().ok());
                    let name = index.and_then(|i| dataset.classes.get(i)).cloned().unwrap_or_default();
                    ModelError::Mismatch(format!(
                        "class {name} has no contacts in the training sessions ({})",
                        split.description
                    ))
                }
                other => ModelError::Perception(other),
            }
        })?;
        Ok(ModelFile {
            feel_version: feel_version.into(),
            classes: dataset.classes.clone(),
            samples_per_contact: dataset.samples_per_contact,
            split: split.clone(),
            inputs,
            histograms,
            location_step_deg: dataset.location_step_deg,
            training_rates_hz: dataset.rates_hz(|s| split.train.contains(&s.session)),
            channels: dataset.channels.clone(),
            cut_by: cut_by(),
            cut,
        })
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, ModelError> {
        let cannot = |e: postcard::Error| ModelError::Mismatch(format!("cannot encode the model: {e}"));
        // The body is encoded in its place, after the header and its hash:
        // a buffer of its size is taken once, not grown while encoding and
        // then copied behind the hash (1.9 MB for the reference recordings).
        let head = MAGIC.len() + 4 + blake3::OUT_LEN;
        let size =
            postcard::serialize_with_flavor(self, postcard::ser_flavors::Size::default()).map_err(cannot)?;
        let mut bytes = vec![0; head + size];
        let written = postcard::to_slice(self, &mut bytes[head..]).map_err(cannot)?.len();
        if written != size {
            return Err(ModelError::Mismatch(format!(
                "cannot encode the model: {written} bytes written, {size} counted"
            )));
        }
        let hash = blake3::hash(&bytes[head..]);
        bytes[..MAGIC.len()].copy_from_slice(MAGIC);
        bytes[MAGIC.len()..MAGIC.len() + 4].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
        bytes[MAGIC.len() + 4..head].copy_from_slice(hash.as_bytes());
        Ok(bytes)
    }

    /// Writes the model to `path`.
    pub fn save(&self, path: &Path) -> Result<Vec<u8>, ModelError> {
        let bytes = self.to_bytes()?;
        std::fs::write(path, &bytes).map_err(|source| ModelError::Io { path: path.into(), source })?;
        Ok(bytes)
    }

    /// The format version in a model file's header; `None` if `bytes` do
    /// not start with one.
    pub fn format_of(bytes: &[u8]) -> Option<u32> {
        let version = bytes.strip_prefix(MAGIC)?.get(..4)?;
        Some(u32::from_le_bytes([version[0], version[1], version[2], version[3]]))
    }

    /// True if the contacts the model keeps are taken in place of its
    /// recordings': this reader cut them ([`cut_by`]).
    pub fn kept_contacts_usable(&self) -> bool {
        self.cut_by == cut_by()
    }

    /// Decodes a model file's bytes; `path` names it in errors.
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<ModelFile, ModelError> {
        let bad = |reason: String| ModelError::BadModel { path: path.into(), reason };
        let Some(version) = ModelFile::format_of(bytes) else {
            return Err(bad("not a feel model file (no FEELMODL header)".into()));
        };
        if !(2..=FORMAT_VERSION).contains(&version) {
            return Err(bad(format!(
                "model format version {version}; this feel reads versions 2 to {FORMAT_VERSION} (retrain with this feel)"
            )));
        }
        let rest = &bytes[MAGIC.len() + 4..];
        if rest.len() < 32 {
            return Err(bad("model file is damaged: it ends before its checksum".into()));
        }
        let (saved, body) = rest.split_at(32);
        if blake3::hash(body).as_bytes() != saved {
            return Err(bad("model file is damaged: its checksum does not match its contents".into()));
        }
        let damaged = |e: postcard::Error| bad(format!("model file is damaged: {e}"));
        let model: ModelFile = if version == FORMAT_VERSION {
            postcard::from_bytes(body).map_err(damaged)?
        } else {
            let v4 = match version {
                4 => postcard::from_bytes::<ModelFileV4>(body).map_err(damaged)?,
                3 => ModelFileV4 {
                    v3: postcard::from_bytes::<ModelFileV3>(body).map_err(damaged)?,
                    channels: bh8_channels(),
                },
                _ => {
                    let v2: ModelFileV2 = postcard::from_bytes(body).map_err(damaged)?;
                    // Version 2 did not record the step: its locations went round the object.
                    let location_step_deg = 360.0 / v2.histograms.locations.max(1) as f64;
                    let v3 = ModelFileV3 { v2, location_step_deg, training_rates_hz: Vec::new() };
                    ModelFileV4 { v3, channels: bh8_channels() }
                }
            };
            let ModelFileV4 { v3, channels } = v4;
            ModelFile {
                feel_version: v3.v2.feel_version,
                classes: v3.v2.classes,
                samples_per_contact: v3.v2.samples_per_contact,
                split: v3.v2.split,
                inputs: v3.v2.inputs,
                histograms: v3.v2.histograms,
                location_step_deg: v3.location_step_deg,
                training_rates_hz: v3.training_rates_hz,
                channels,
                cut_by: String::new(),
                cut: Vec::new(),
            }
        };
        model.validate().map_err(|reason| bad(format!("model file is inconsistent: {reason}")))?;
        Ok(model)
    }

    /// Every part of the model agrees with the others.
    pub(crate) fn validate(&self) -> Result<(), String> {
        self.histograms.validate().map_err(|e| e.to_string())?;
        if self.histograms.classes != self.classes.len() {
            return Err(format!(
                "{} class names for {} classes",
                self.classes.len(),
                self.histograms.classes
            ));
        }
        // In linear time: a file may name 100,000 classes.
        let mut seen = std::collections::BTreeSet::new();
        for class in &self.classes {
            if !feel_log::valid_label(class) {
                return Err(format!(
                    "class '{}' is not an object label (letters, digits, _ and -, at most 64)",
                    feel_log::prefix(class, 64)
                ));
            }
            if !seen.insert(class.as_str()) {
                return Err(format!("class '{class}' is named twice"));
            }
        }
        if self.channels.is_empty() || self.channels.len() > feel_log::channels::MAX_CHANNELS {
            return Err(format!("{} channels", self.channels.len()));
        }
        for (i, name) in self.channels.iter().enumerate() {
            if !feel_log::channels::valid_channel_name(name) || self.channels[..i].contains(name) {
                return Err(format!(
                    "channel name '{}' is not usable or named twice",
                    feel_log::prefix(name, 64)
                ));
            }
        }
        if let Some(&c) = self.histograms.options.channels.iter().find(|&&c| c >= self.channels.len()) {
            return Err(format!("the histograms read channel {c} of {}", self.channels.len()));
        }
        if !(self.location_step_deg.is_finite() && self.location_step_deg > 0.0) {
            return Err(format!("a location step of {}°", self.location_step_deg));
        }
        if self.samples_per_contact == 0 || self.samples_per_contact > 100_000 {
            return Err(format!("{} samples per contact", self.samples_per_contact));
        }
        // Bounded, and duplicates found in linear time before any is read.
        if self.inputs.len() > MAX_INPUTS {
            return Err(format!("{} inputs, more than a model holds ({MAX_INPUTS})", self.inputs.len()));
        }
        let mut paths = std::collections::HashSet::with_capacity(self.inputs.len());
        let mut hashes = std::collections::HashSet::with_capacity(self.inputs.len());
        let mut sessions = std::collections::HashSet::with_capacity(self.inputs.len());
        for input in &self.inputs {
            if input.path.is_empty() || input.path.len() > MAX_INPUT_PATH {
                return Err(format!(
                    "an input's path is {} bytes long ('{}…'), not 1 to {MAX_INPUT_PATH}",
                    input.path.len(),
                    feel_log::prefix(&input.path, 64)
                ));
            }
            if !paths.insert(input.path.as_str()) {
                return Err(format!("input {} is named twice", input.path));
            }
            if !hashes.insert(input.blake3.as_str()) {
                return Err(format!(
                    "input {} has the BLAKE3 of an input before it: the same recording twice",
                    input.path
                ));
            }
            if !sessions.insert((input.object.as_str(), input.session)) {
                return Err(format!(
                    "input {} is {} session {}, like an input before it",
                    input.path, input.object, input.session
                ));
            }
            if input.blake3.len() != 64 || !input.blake3.bytes().all(|b| b.is_ascii_hexdigit()) {
                return Err(format!(
                    "the hash of input {} is '{}', not 64 hex digits",
                    input.path, input.blake3
                ));
            }
            if !self.classes.contains(&input.object) {
                return Err(format!("input {} is of object '{}', not a class", input.path, input.object));
            }
        }
        if !self.cut.is_empty() && self.cut.len() != self.inputs.len() {
            return Err(format!(
                "the contacts of {} inputs, for {} inputs",
                self.cut.len(),
                self.inputs.len()
            ));
        }
        let width = self.samples_per_contact * self.channels.len();
        for (input, cut) in self.inputs.iter().zip(&self.cut) {
            let Some(cut) = cut else { continue };
            if cut.contacts.len() != input.contacts as usize || cut.values.len() != cut.contacts.len() * width
            {
                return Err(format!(
                    "input {} holds {} contacts of {width} values, and the model keeps {} contacts and {} values",
                    input.path,
                    input.contacts,
                    cut.contacts.len(),
                    cut.values.len()
                ));
            }
            if let Some((index, location)) =
                cut.contacts.iter().find(|(_, location)| *location as usize >= self.histograms.locations)
            {
                return Err(format!(
                    "input {}'s contact {index} is at location {location}, not one of {}",
                    input.path, self.histograms.locations
                ));
            }
            if cut.values.iter().any(|v| !v.is_finite()) {
                return Err(format!("input {}'s contacts hold NaN or infinite values", input.path));
            }
        }
        Ok(())
    }

    /// The floored log probabilities for scoring, knowing the hand's wrist
    /// channel (if it has one).
    pub fn log_model(&self) -> feel_perception::LogModel {
        self.histograms.log_model().with_wrist(feel_log::channels::wrist_column(&self.channels))
    }

    /// Names of the channels the histograms use, in their order.
    pub fn used_channels(&self) -> Vec<&str> {
        self.histograms.options.channels.iter().map(|&c| self.channels[c].as_str()).collect()
    }

    /// Reads a model file.
    pub fn load(path: &Path) -> Result<ModelFile, ModelError> {
        Ok(ModelFile::read(path)?.0)
    }

    /// Reads a model file, and its bytes (whose BLAKE3 results record).
    pub fn read(path: &Path) -> Result<(ModelFile, Vec<u8>), ModelError> {
        let bytes =
            feel_log::read_input(path).map_err(|source| ModelError::Io { path: path.into(), source })?;
        Ok((ModelFile::from_bytes(path, &bytes)?, bytes))
    }

    /// The recordings the model was trained and tested on (or `given` ones
    /// in their place), each checked to be one of them, unchanged.
    pub fn recordings(&self, given: &[std::path::PathBuf]) -> Result<Dataset, ModelError> {
        self.recordings_for(given, true)
    }

    /// [`ModelFile::recordings`]; without `training_contacts`, a recording
    /// byte for byte a training input of the model (by BLAKE3) is read for
    /// its metadata only and its session has no contacts: what a replay
    /// of the test sessions needs, unless a policy looks ahead over the
    /// training contacts. Any other input of the model, byte for byte, is
    /// read for its metadata and takes the contacts the model keeps of it,
    /// if this reader cut them ([`cut_by`]); a recording the model does not
    /// know, or keeps no contacts of, is read in full.
    pub fn recordings_for(
        &self,
        given: &[std::path::PathBuf],
        training_contacts: bool,
    ) -> Result<Dataset, ModelError> {
        let files: Vec<std::path::PathBuf> = if given.is_empty() {
            self.inputs.iter().map(|i| std::path::PathBuf::from(&i.path)).collect()
        } else {
            crate::expand_inputs(given)?
        };
        let dataset = Dataset::load_known(&files, &self.reads(training_contacts))?;
        for session in &dataset.sessions {
            let known =
                self.inputs.iter().find(|i| i.object == session.object && i.session == session.session);
            match known {
                Some(input) if input.blake3 == session.blake3 => {}
                Some(input) => {
                    return Err(ModelError::Mismatch(format!(
                        "{}: its contents differ from the {} the model was trained with (blake3 {} vs {})",
                        session.path.display(),
                        input.path,
                        feel_log::prefix(&session.blake3, 16),
                        feel_log::prefix(&input.blake3, 16)
                    )));
                }
                None => {
                    return Err(ModelError::Mismatch(format!(
                        "{}: {} session {} is not among the model's recordings",
                        session.path.display(),
                        session.object,
                        session.session
                    )));
                }
            }
        }
        Ok(dataset)
    }

    /// How a data set reads each recording for this model
    /// ([`Dataset::load_known`]), known by the BLAKE3 of its bytes: a
    /// training input, when its contacts are not needed
    /// (`training_contacts` false), for its metadata alone; an input whose
    /// contacts the model keeps as this reader cuts them ([`cut_by`]), for
    /// its metadata and those contacts; anything else in full.
    pub fn reads<'a>(&'a self, training_contacts: bool) -> impl Fn(&str) -> Known<'a> + Sync + 'a {
        let by_hash: std::collections::HashMap<&str, usize> =
            self.inputs.iter().enumerate().map(|(i, input)| (input.blake3.as_str(), i)).collect();
        let kept = self.kept_contacts_usable();
        move |blake3: &str| {
            let Some(&i) = by_hash.get(blake3) else { return Known::Unknown };
            let input = &self.inputs[i];
            if !training_contacts && input.trained && self.split.train.contains(&input.session) {
                Known::MetadataOnly
            } else if let Some(cut) = self.cut.get(i).filter(|_| kept).and_then(Option::as_ref) {
                Known::Cut(cut)
            } else {
                Known::Unknown
            }
        }
    }

    /// Checks a rig's protocol is the model's: locations, their step and
    /// samples per contact; the error names both.
    pub fn check_protocol(&self, protocol: &feel_rig::Protocol) -> Result<(), ModelError> {
        let ours = (self.histograms.locations, self.samples_per_contact);
        if ours != (protocol.locations, protocol.samples_per_contact)
            || !crate::dataset::same_step(self.location_step_deg, protocol.location_step_deg)
        {
            return Err(ModelError::Mismatch(format!(
                "the model's protocol is {} locations {}° apart with {} samples per contact; the rig's is {} locations {}° apart with {}",
                ours.0,
                self.location_step_deg,
                ours.1,
                protocol.locations,
                protocol.location_step_deg,
                protocol.samples_per_contact
            )));
        }
        Ok(())
    }

    /// A warning when test recordings come at a joint-state rate the model
    /// was not trained at (their hold windows then span other times).
    pub fn rate_warning(
        &self,
        dataset: &Dataset,
        keep: impl Fn(&crate::SessionData) -> bool,
    ) -> Option<String> {
        self.rate_warning_for(&dataset.rates_hz(keep))
    }

    /// [`ModelFile::rate_warning`] for test data at `rates` Hz.
    pub fn rate_warning_for(&self, rates: &[u32]) -> Option<String> {
        let other: Vec<String> =
            rates.iter().filter(|r| !self.training_rates_hz.contains(r)).map(|r| format!("{r} Hz")).collect();
        if self.training_rates_hz.is_empty() || other.is_empty() {
            return None;
        }
        let trained: Vec<String> = self.training_rates_hz.iter().map(|r| format!("{r} Hz")).collect();
        Some(format!(
            "the model was trained on joint states at {}; these recordings come at {}: a hold of {} samples spans another time, and the likelihoods may not carry over",
            trained.join(", "),
            other.join(", "),
            self.samples_per_contact
        ))
    }

    /// Checks a hand's channels (`whose`: "the recordings", "the rig's
    /// hand") are the model's; the error names both.
    pub fn check_channels(&self, channels: &[String], whose: &str) -> Result<(), ModelError> {
        if channels != self.channels {
            return Err(ModelError::Mismatch(format!(
                "the model reads the channels {}, {whose} {} {}",
                self.channels.join(", "),
                if whose.starts_with("the recordings") { "have" } else { "has" },
                channels.join(", ")
            )));
        }
        Ok(())
    }

    /// Checks recordings can be scored by this model: the same channels,
    /// number of locations and samples per contact, objects among its classes.
    pub fn check_fits(&self, dataset: &Dataset) -> Result<(), ModelError> {
        self.check_channels(&dataset.channels, "the recordings")?;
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
        if !crate::dataset::same_step(dataset.location_step_deg, self.location_step_deg) {
            return Err(ModelError::Mismatch(format!(
                "the model's locations are {}° apart, the recordings' {}°",
                self.location_step_deg, dataset.location_step_deg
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
