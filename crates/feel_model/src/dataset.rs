//! Contacts gathered from recordings, labelled by class, and split by session.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use feel_log::Recording;
use feel_perception::{Matrix, TrainingContact};
use feel_rig::OBJECT_NAMES;

use crate::ModelError;

/// One recording's contacts, with what identifies where they came from.
#[derive(Debug, Clone)]
pub struct SessionData {
    /// The file, as given.
    pub path: PathBuf,
    /// BLAKE3 of the file's bytes, hex.
    pub blake3: String,
    /// Object class name (from the file's metadata).
    pub object: String,
    /// Session number.
    pub session: u32,
    /// Problems the reader reported (a partly recovered file).
    pub problems: Vec<String>,
    /// The rig it was recorded on (`sim`, `ros2`, `import`, …).
    pub rig_kind: String,
    /// The rig's parameters, as recorded.
    pub rig_params: std::collections::BTreeMap<String, String>,
    /// Its joint-state rate, Hz.
    pub rate_hz: u32,
    /// Complete contacts: (contact index, location, matrix).
    pub contacts: Vec<(u32, usize, Matrix)>,
}

/// Contacts of many sessions, with the class list and protocol they share.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// Class names, in class-index order.
    pub classes: Vec<String>,
    /// Locations per session.
    pub locations: usize,
    /// Samples per contact.
    pub samples_per_contact: usize,
    /// Wrist yaw between locations, degrees.
    pub location_step_deg: f64,
    /// The hand's channels, the matrices' columns (the BH8's `f1, f2, f3,
    /// spread, yaw`, or another hand's).
    pub channels: Vec<String>,
    /// Sessions, sorted by (class, session, path).
    pub sessions: Vec<SessionData>,
}

/// How [`Dataset::load_known`] reads a recording, known by the BLAKE3 of
/// its bytes.
#[derive(Debug, Clone, Copy)]
pub enum Known<'a> {
    /// In full: its contacts cut from its joint states.
    Unknown,
    /// For its metadata only: its session has no contacts.
    MetadataOnly,
    /// For its metadata only: its contacts and problems are these, cut from
    /// the same bytes when a model was trained.
    Cut(&'a crate::CutContacts),
}

/// Class order: the paper's six first (METHOD.md §1), then any others by name.
fn class_order(names: &BTreeSet<String>) -> Vec<String> {
    let mut classes: Vec<String> =
        OBJECT_NAMES.iter().filter(|n| names.contains(**n)).map(|n| (*n).to_owned()).collect();
    classes.extend(names.iter().filter(|n| !OBJECT_NAMES.contains(&n.as_str())).cloned());
    classes
}

/// Two location steps are the same protocol (as written in metadata, to
/// rounding).
pub fn same_step(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

impl Dataset {
    /// The distinct joint-state rates of the sessions that `keep` selects, Hz.
    pub fn rates_hz(&self, keep: impl Fn(&SessionData) -> bool) -> Vec<u32> {
        let mut rates: Vec<u32> = self.sessions.iter().filter(|s| keep(s)).map(|s| s.rate_hz).collect();
        rates.sort_unstable();
        rates.dedup();
        rates
    }

    /// Reads every file. All must share one protocol.
    pub fn load(files: &[PathBuf]) -> Result<Dataset, ModelError> {
        Dataset::load_known(files, &|_| Known::Unknown)
    }

    /// [`Dataset::load`], but each file read as `known` says from the
    /// BLAKE3 of its bytes: a model's training recordings, when only its
    /// test sessions are replayed, for their metadata only; a model's
    /// inputs, whose contacts it holds, for their metadata and those
    /// contacts. A file whose metadata cannot be read alone is read in full.
    pub fn load_known<'a>(
        files: &[PathBuf],
        known: &(dyn Fn(&str) -> Known<'a> + Sync),
    ) -> Result<Dataset, ModelError> {
        use rayon::prelude::*;
        // Files are read in parallel; everything that depends on their
        // order (the first error, duplicates, the protocol) is decided in
        // the order given, so the result is the same on any thread count.
        // One file a task, so that no thread idles while another reads the
        // last few files of its share.
        let not_in_full = |blake3: &str| !matches!(known(blake3), Known::Unknown);
        let read: Vec<Result<(Recording, String, bool), ModelError>> = files
            .par_iter()
            .with_max_len(1)
            .map(|path| Ok(crate::open(path, &not_in_full, false)?))
            .collect();
        let mut sessions = Vec::new();
        let mut admitted = Admitted::default();
        for (path, read) in files.iter().zip(read) {
            let (recording, blake3, metadata_only) = read?;
            admitted.admit(path, &recording, &blake3)?;
            let (problems, contacts) = match known(&blake3) {
                Known::Cut(cut) if metadata_only => {
                    (cut.problems.clone(), cut.matrices(recording.meta.channels.len()))
                }
                _ => (
                    recording.problems.clone(),
                    recording.contacts.into_iter().map(|c| (c.contact_index, c.location, c.matrix)).collect(),
                ),
            };
            sessions.push(SessionData {
                path: path.clone(),
                blake3,
                object: recording.meta.object.clone(),
                session: recording.meta.session,
                problems,
                rig_kind: recording.meta.rig_kind.clone(),
                rig_params: recording.meta.rig_params.clone(),
                rate_hz: recording.meta.rate_hz,
                contacts,
            });
        }
        let Some((locations, samples_per_contact, location_step_deg, _)) = admitted.protocol else {
            return Err(ModelError::Mismatch("no recordings given".into()));
        };
        let names: BTreeSet<String> = sessions.iter().map(|s| s.object.clone()).collect();
        let classes = class_order(&names);
        sessions.sort_by(|a, b| {
            let class = |s: &SessionData| classes.iter().position(|c| *c == s.object);
            (class(a), a.session, &a.path).cmp(&(class(b), b.session, &b.path))
        });
        let channels = admitted.channels.map(|(names, _)| names).unwrap_or_default();
        Ok(Dataset { classes, locations, samples_per_contact, location_step_deg, channels, sessions })
    }

    /// The column of the wrist's yaw among the channels, if the hand has one.
    pub fn wrist(&self) -> Option<usize> {
        feel_log::channels::wrist_column(&self.channels)
    }

    /// Class index of a session's object.
    pub fn class_of(&self, session: &SessionData) -> Option<usize> {
        self.classes.iter().position(|c| *c == session.object)
    }

    /// Every session number present, sorted.
    pub fn session_numbers(&self) -> Vec<u32> {
        let set: BTreeSet<u32> = self.sessions.iter().map(|s| s.session).collect();
        set.into_iter().collect()
    }

    /// The training contacts of the sessions in `split.train`.
    pub fn training_contacts(&self, split: &Split) -> Vec<TrainingContact<'_>> {
        let mut out = Vec::new();
        for session in self.sessions.iter().filter(|s| split.train.contains(&s.session)) {
            if let Some(class) = self.class_of(session) {
                for (_, location, matrix) in &session.contacts {
                    out.push(TrainingContact { class, location: *location, matrix });
                }
            }
        }
        out
    }
}

/// Which sessions train the model; the others test it.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Split {
    /// Training session numbers, sorted.
    pub train: Vec<u32>,
    /// How the split was chosen, for people: `sessions 1-5`, `fold 2 of 5`.
    pub description: String,
}

impl Split {
    /// Sessions named explicitly.
    pub fn sessions(train: &[u32]) -> Split {
        let mut train = train.to_vec();
        train.sort_unstable();
        train.dedup();
        let description = format!("sessions {}", format_sessions(&train));
        Split { train, description }
    }

    /// k-fold over the given session numbers: fold `fold` (1-based) of `folds`
    /// is held out for testing; sessions are dealt to folds in sorted order,
    /// contiguous and as equal as possible.
    pub fn k_fold(all: &[u32], folds: usize, fold: usize) -> Result<Split, ModelError> {
        if folds < 2 || fold == 0 || fold > folds || folds > all.len() {
            return Err(ModelError::Mismatch(format!(
                "fold {fold} of {folds} over {} sessions: need 2 ≤ folds ≤ sessions and 1 ≤ fold ≤ folds",
                all.len()
            )));
        }
        let mut sorted = all.to_vec();
        sorted.sort_unstable();
        let (n, k) = (sorted.len(), folds);
        let start = (fold - 1) * n / k;
        let end = fold * n / k;
        let train: Vec<u32> =
            sorted.iter().enumerate().filter(|(i, _)| *i < start || *i >= end).map(|(_, s)| *s).collect();
        Ok(Split {
            train,
            description: format!(
                "fold {fold} of {folds} (test sessions {})",
                format_sessions(&sorted[start..end])
            ),
        })
    }

    /// True if `session` is a test session under this split.
    pub fn is_test(&self, session: u32) -> bool {
        !self.train.contains(&session)
    }
}

/// `1-5,8` style.
pub fn format_sessions(sessions: &[u32]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < sessions.len() {
        let mut j = i;
        while j + 1 < sessions.len() && sessions[j + 1] == sessions[j] + 1 {
            j += 1;
        }
        parts.push(if j > i { format!("{}-{}", sessions[i], sessions[j]) } else { sessions[i].to_string() });
        i = j + 1;
    }
    parts.join(",")
}

/// Why a list of sessions does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SessionsError {
    /// A part is not a number.
    #[error("'{0}' is not a session number")]
    NotANumber(String),
    /// A range whose end comes first.
    #[error("range '{0}' runs backwards")]
    Backwards(String),
    /// Nothing named.
    #[error("'{0}' names no sessions")]
    Empty(String),
}

/// Parses `1-5,8` style lists.
pub fn parse_sessions(text: &str) -> Result<Vec<u32>, SessionsError> {
    let mut out = Vec::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let number =
            |s: &str| s.trim().parse::<u32>().map_err(|_| SessionsError::NotANumber(s.trim().to_owned()));
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (number(a)?, number(b)?);
                if a > b {
                    return Err(SessionsError::Backwards(part.to_owned()));
                }
                out.extend(a..=b);
            }
            None => out.push(number(part)?),
        }
    }
    if out.is_empty() {
        return Err(SessionsError::Empty(text.to_owned()));
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

/// Files as given, with folders expanded to the `.mcap` files below them.
pub fn expand_inputs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, ModelError> {
    let mut files = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let before = files.len();
            collect_mcap(input, &mut files)?;
            if files.len() == before {
                return Err(ModelError::Mismatch(format!(
                    "{}: folder holds no .mcap files",
                    input.display()
                )));
            }
        } else {
            files.push(input.clone());
        }
    }
    Ok(files)
}

fn collect_mcap(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), ModelError> {
    let entries = std::fs::read_dir(dir).map_err(|source| ModelError::Io { path: dir.into(), source })?;
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for path in paths {
        if path.is_dir() {
            collect_mcap(&path, out)?;
        } else if path.extension().is_some_and(|e| e == "mcap") {
            out.push(path);
        }
    }
    Ok(())
}

/// The recordings admitted to a data set so far, and what they must share.
#[derive(Default)]
struct Admitted {
    /// Locations, samples per contact, step (°) and the first file's path.
    protocol: Option<(usize, usize, f64, PathBuf)>,
    /// The hand's channels and the first file's path.
    channels: Option<(Vec<String>, PathBuf)>,
    /// Each recording's BLAKE3 and path.
    seen: std::collections::BTreeMap<String, PathBuf>,
    /// Each (object, session) and its path.
    labels: std::collections::BTreeMap<(String, u32), PathBuf>,
}

impl Admitted {
    /// Admits one more recording: not one already given, a label of its
    /// own, the same channels and protocol as the rest, finite values.
    fn admit(&mut self, path: &Path, recording: &Recording, blake3: &str) -> Result<(), ModelError> {
        if let Some(first) = self.seen.insert(blake3.to_owned(), path.to_owned()) {
            return Err(ModelError::Mismatch(format!(
                "{} and {} are the same recording (BLAKE3 {}): it would count twice",
                first.display(),
                path.display(),
                feel_log::prefix(blake3, 16)
            )));
        }
        let label = (recording.meta.object.clone(), recording.meta.session);
        if let Some(first) = self.labels.insert(label, path.to_owned()) {
            return Err(ModelError::Mismatch(format!(
                "{} and {} are both {} session {}: each recording needs its own session number",
                first.display(),
                path.display(),
                recording.meta.object,
                recording.meta.session
            )));
        }
        let names = recording.meta.channels.names();
        match &self.channels {
            None => self.channels = Some((names, path.to_owned())),
            Some((first_names, first)) if *first_names != names => {
                return Err(ModelError::Mismatch(format!(
                    "{}: the hand's channels are {}, but {} has {}: one model reads one set of channels",
                    path.display(),
                    names.join(", "),
                    first.display(),
                    first_names.join(", ")
                )));
            }
            Some(_) => {}
        }
        if let Some(c) = recording.contacts.iter().find(|c| c.matrix.values().iter().any(|v| !v.is_finite()))
        {
            return Err(ModelError::Mismatch(format!(
                "{}: contact {} (location {}) holds NaN or infinite joint values",
                path.display(),
                c.contact_index,
                c.location
            )));
        }
        let p = &recording.meta.protocol;
        let this = (p.locations, p.samples_per_contact, p.location_step_deg);
        match &self.protocol {
            None => self.protocol = Some((this.0, this.1, this.2, path.to_owned())),
            Some((l, s, step, first)) if (*l, *s) != (this.0, this.1) || !same_step(*step, this.2) => {
                return Err(ModelError::Mismatch(format!(
                    "{}: {} locations {}° apart × {} samples per contact, but {} has {l} locations {step}° apart × {s}",
                    path.display(),
                    this.0,
                    this.2,
                    this.1,
                    first.display()
                )));
            }
            Some(_) => {}
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn session_lists_parse_and_format() {
        assert_eq!(parse_sessions("1-5").unwrap(), [1, 2, 3, 4, 5]);
        assert_eq!(parse_sessions("3,1, 2-2,8").unwrap(), [1, 2, 3, 8]);
        assert!(parse_sessions("5-1").is_err());
        assert!(parse_sessions("x").is_err());
        assert!(parse_sessions("").is_err());
        assert_eq!(format_sessions(&[1, 2, 3, 5, 7, 8]), "1-3,5,7-8");
    }

    #[test]
    fn k_fold_holds_out_each_session_once() {
        let all: Vec<u32> = (1..=10).collect();
        let mut held_out: Vec<u32> = Vec::new();
        for fold in 1..=5 {
            let split = Split::k_fold(&all, 5, fold).unwrap();
            assert_eq!(split.train.len(), 8);
            held_out.extend(all.iter().copied().filter(|s| split.is_test(*s)));
        }
        held_out.sort_unstable();
        assert_eq!(held_out, all);
        assert!(Split::k_fold(&all, 1, 1).is_err());
        assert!(Split::k_fold(&all, 5, 6).is_err());
        assert!(Split::k_fold(&all, 11, 1).is_err());
    }
}
