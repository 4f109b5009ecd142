//! `feel convert`'s folder: recordings as tidy tables for polars
//! (`samples`, `contacts`, and for live sessions `decisions`, each `.parquet`
//! or `.csv`) and `manifest.json`, every input with its BLAKE3.
//!
//! Every table starts with the same keys: `file` (the recording's path, as
//! replay's steps.parquet names it: [`crate::paths::shown_path`]), `policy`
//! and `threshold` (a live session's; null for a recording) and `seed`.
//! Missing values are nulls.

use std::path::{Path, PathBuf};

use feel_log::Recording;
use feel_rig::FINGERS;
use feel_tables::{StrColumn, Table};
use serde::{Deserialize, Serialize};

use crate::ResultsError;
use crate::live::LiveKeys;
use crate::paths::shown_path;

/// The tables' columns, each written and read by this name only.
pub mod columns {
    /// The recording's path ([`crate::paths::shown_path`]).
    pub const FILE: &str = "file";
    /// A live session's policy (null for a recording).
    pub const POLICY: &str = "policy";
    /// A live session's β (null for a recording).
    pub const THRESHOLD: &str = "threshold";
    /// The rig's seed.
    pub const SEED: &str = "seed";
    /// Object label.
    pub const OBJECT: &str = "object";
    /// Session number.
    pub const SESSION: &str = "session";
    /// A live episode's number.
    pub const EPISODE: &str = "episode";
    /// A decision's step, from 1.
    pub const STEP: &str = "step";
    /// The contact's index in its recording.
    pub const CONTACT: &str = "contact";
    /// A location, 0 to locations − 1.
    pub const LOCATION: &str = "location";
    /// The reading of Eq. 9.
    pub const READING: &str = "reading";
    /// located or what-where.
    pub const PERCEPTION: &str = "perception";
    /// Whether the episode decided at this step.
    pub const DONE: &str = "done";
    /// Whether the cap stopped it.
    pub const CAPPED: &str = "capped";
    /// Where the policy goes next (null once decided).
    pub const NEXT_LOCATION: &str = "next_location";
    /// The class decided (null before the decision).
    pub const DECIDED_CLASS: &str = "decided_class";
    /// What-where: the MAP yaw offset, in location steps.
    pub const YAW_OFFSET: &str = "yaw_offset";
    /// A sample's stamp, ns.
    pub const STAMP_NANOS: &str = "stamp_nanos";
    /// A joint-state topic.
    pub const TOPIC: &str = "topic";
    /// A joint's name.
    pub const JOINT: &str = "joint";
    /// A joint's position.
    pub const POSITION: &str = "position";
    /// A joint's effort (null where none).
    pub const EFFORT: &str = "effort";
    /// The contact's commanded wrist yaw, rad.
    pub const WRIST_YAW_RAD: &str = "wrist_yaw_rad";
    /// Stamp of the contact's first hold sample, ns.
    pub const START_NANOS: &str = "start_nanos";
    /// Stamp of its last hold sample, ns.
    pub const END_NANOS: &str = "end_nanos";
    /// A hold sample's row in the contact's matrix, from 0; the channels' columns follow it.
    pub const SAMPLE: &str = "sample";
    /// Why finger `f` (0-based) stopped closing.
    pub fn stop(f: usize) -> String {
        format!("stop_f{}", f + 1)
    }
    /// The prefix of a channel named like a key column.
    pub const CHANNEL_PREFIX: &str = "channel_";
}

use columns as col;

/// `manifest.json`.
pub const MANIFEST: &str = "manifest.json";
/// `samples`: one row per joint per joint-state message.
pub const SAMPLES: &str = "samples";
/// `contacts`: one row per hold sample of every contact.
pub const CONTACTS: &str = "contacts";
/// `decisions`: one row per `/feel/decision` of live sessions.
pub const DECISIONS: &str = "decisions";

/// A table's file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// Apache Parquet (zstd).
    Parquet,
    /// Comma-separated values with a header row.
    Csv,
}

impl Format {
    /// The files' extension.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Parquet => "parquet",
            Format::Csv => "csv",
        }
    }
}

/// `manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// `convert`.
    pub command: String,
    /// The commit feel was built from.
    pub feel_commit: String,
    /// feel's version.
    pub feel_version: String,
    /// The tables' format.
    pub format: Format,
    /// Every recording converted, in the tables' order.
    pub inputs: Vec<ManifestInput>,
}

/// One converted recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestInput {
    /// Its BLAKE3, hex.
    pub blake3: String,
    /// Object label.
    pub object: String,
    /// Its path, as the tables' `file` column names it.
    pub path: String,
    /// A live session's policy (null for a recording).
    pub policy: Option<String>,
    /// What was lost reading it.
    pub problems: Vec<String>,
    /// The rig it was recorded on.
    pub rig: String,
    /// The rig's seed.
    pub seed: u64,
    /// Session number.
    pub session: u32,
    /// A live session's β (null for a recording).
    pub threshold: Option<f64>,
}

/// How many rows each table got.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Written {
    /// Rows of `samples`.
    pub samples: usize,
    /// Rows of `contacts`.
    pub contact_rows: usize,
    /// Contacts in `contacts`.
    pub contacts: usize,
    /// Rows of `decisions` (0: no live session, no table).
    pub decisions: usize,
}

/// The tables, built recording by recording.
#[derive(Default)]
pub struct ConvertTables {
    samples: SampleColumns,
    contacts: ContactColumns,
    decisions: DecisionColumns,
    inputs: Vec<ManifestInput>,
}

impl ConvertTables {
    /// Adds a recording's rows (`blake3`: the file's).
    pub fn add(&mut self, recording: &Recording, blake3: &str) {
        let keys = FileKeys::of(recording);
        self.samples.add(recording, &keys);
        self.contacts.add(recording, &keys);
        self.decisions.add(recording, &keys);
        self.inputs.push(ManifestInput {
            blake3: blake3.to_owned(),
            object: recording.meta.object.clone(),
            path: keys.path.clone(),
            policy: keys.policy.clone(),
            problems: recording.problems.clone(),
            rig: recording.meta.rig_kind.clone(),
            seed: recording.meta.seed,
            session: recording.meta.session,
            threshold: keys.threshold,
        });
    }

    /// Writes the tables and the manifest into `folder`; `feel_commit` is
    /// the build's commit.
    pub fn write(self, folder: &Path, format: Format, feel_commit: &str) -> Result<Written, ResultsError> {
        let written = Written {
            samples: self.samples.session.len(),
            contact_rows: self.contacts.session.len(),
            contacts: self.contacts.count,
            decisions: self.decisions.step.len(),
        };
        write(&self.samples.table(), &table_path(folder, SAMPLES, format), format)?;
        write(&self.contacts.table(), &table_path(folder, CONTACTS, format), format)?;
        if written.decisions > 0 {
            write(&self.decisions.table(), &table_path(folder, DECISIONS, format), format)?;
        }
        let manifest = Manifest {
            command: "convert".into(),
            feel_commit: feel_commit.to_owned(),
            feel_version: env!("CARGO_PKG_VERSION").to_owned(),
            format,
            inputs: self.inputs,
        };
        let path = folder.join(MANIFEST);
        // Strings, numbers and lists always serialise.
        let text = serde_json::to_string_pretty(&manifest).unwrap_or_default() + "\n";
        std::fs::write(&path, text).map_err(|source| ResultsError::Io { path, source })?;
        Ok(written)
    }
}

/// Where table `name` (one of [`SAMPLES`], [`CONTACTS`], [`DECISIONS`]) is
/// in `folder`.
pub fn table_path(folder: &Path, name: &str, format: Format) -> PathBuf {
    folder.join(format!("{name}.{}", format.extension()))
}

fn write(table: &Table, path: &Path, format: Format) -> Result<(), ResultsError> {
    match format {
        Format::Parquet => table.write_parquet(path).map(|_| ())?,
        Format::Csv => table.write_csv(path)?,
    }
    Ok(())
}

/// What identifies a file's rows: its path and, for a live session, the
/// policy and β that drove it (a batch shares session numbers).
struct FileKeys {
    path: String,
    policy: Option<String>,
    threshold: Option<f64>,
    seed: u64,
}

impl FileKeys {
    fn of(recording: &Recording) -> FileKeys {
        let live = LiveKeys::of(&recording.meta.extra);
        FileKeys {
            path: shown_path(&recording.path),
            policy: live.map(|l| l.policy.to_owned()),
            threshold: live.and_then(|l| l.threshold_value()),
            seed: recording.meta.seed,
        }
    }
}

/// The file, policy, threshold and seed columns every table starts with.
#[derive(Default)]
struct KeyColumns {
    file: StrColumn,
    policy: StrColumn,
    threshold: Vec<Option<f64>>,
    seed: Vec<u64>,
}

impl KeyColumns {
    fn push(&mut self, keys: &FileKeys) {
        self.push_repeat(keys, 1);
    }

    fn push_repeat(&mut self, keys: &FileKeys, rows: usize) {
        self.file.push_repeat(&keys.path, rows);
        self.policy.push_repeat_opt(keys.policy.as_deref(), rows);
        self.threshold.extend(std::iter::repeat_n(keys.threshold, rows));
        self.seed.extend(std::iter::repeat_n(keys.seed, rows));
    }

    fn into_table(self, t: &mut Table) {
        t.strs(col::FILE, self.file)
            .strs(col::POLICY, self.policy)
            .opt_f64(col::THRESHOLD, self.threshold)
            .u64(col::SEED, self.seed);
    }
}

/// `decisions`: one row per `/feel/decision` of live sessions (the live
/// counterpart of replay's steps.parquet).
#[derive(Default)]
struct DecisionColumns {
    keys: KeyColumns,
    object: StrColumn,
    session: Vec<u32>,
    episode: Vec<u32>,
    step: Vec<u32>,
    contact: Vec<u32>,
    location: Vec<u32>,
    reading: StrColumn,
    perception: StrColumn,
    done: Vec<bool>,
    capped: Vec<bool>,
    next_location: Vec<Option<u32>>,
    decided_class: StrColumn,
    yaw_offset: Vec<i64>,
    /// Per class, in the order the sessions list their classes (the
    /// model's): P(class) per row (None where a session lacks it).
    posterior: Vec<(String, Vec<Option<f64>>)>,
    /// Per location: I_t(s) per row (None where unused).
    interestingness: Vec<Vec<Option<f64>>>,
}

impl DecisionColumns {
    fn add(&mut self, recording: &Recording, keys: &FileKeys) {
        let locations = recording.meta.protocol.locations;
        if self.interestingness.len() < locations {
            let rows = self.step.len();
            self.interestingness.resize(locations, vec![None; rows]);
        }
        for d in &recording.decisions {
            let row = self.step.len();
            self.keys.push(keys);
            self.object.push(&recording.meta.object);
            self.session.push(recording.meta.session);
            self.episode.push(d.episode);
            self.step.push(d.step);
            self.contact.push(d.contact_index);
            self.location.push(u32::from(d.location_index));
            self.reading.push(&d.reading);
            self.perception.push(&d.perception);
            self.done.push(d.done);
            self.capped.push(d.capped);
            self.next_location.push(u32::try_from(d.next_location).ok());
            self.decided_class.push_opt(Some(d.decided_class.as_str()).filter(|c| !c.is_empty()));
            self.yaw_offset.push(i64::from(d.yaw_offset));
            for (class, p) in d.classes.iter().zip(&d.posterior) {
                let at = match self.posterior.iter().position(|(name, _)| name == class) {
                    Some(at) => at,
                    None => {
                        self.posterior.push((class.clone(), vec![None; row]));
                        self.posterior.len() - 1
                    }
                };
                let column = &mut self.posterior[at].1;
                column.resize(row, None);
                column.push(Some(*p));
            }
            for (s, column) in self.interestingness.iter_mut().enumerate() {
                column.resize(row, None);
                column.push(d.interestingness.get(s).copied());
            }
        }
    }

    fn table(self) -> Table {
        let rows = self.step.len();
        let mut t = Table::new();
        self.keys.into_table(&mut t);
        t.strs(col::OBJECT, self.object)
            .u32(col::SESSION, self.session)
            .u32(col::EPISODE, self.episode)
            .u32(col::STEP, self.step)
            .u32(col::CONTACT, self.contact)
            .u32(col::LOCATION, self.location)
            .strs(col::READING, self.reading)
            .strs(col::PERCEPTION, self.perception)
            .bool(col::DONE, self.done)
            .bool(col::CAPPED, self.capped)
            .opt_u32(col::NEXT_LOCATION, self.next_location)
            .strs(col::DECIDED_CLASS, self.decided_class)
            .i64(col::YAW_OFFSET, self.yaw_offset);
        for (class, mut column) in self.posterior {
            column.resize(rows, None);
            t.opt_f64(&crate::replay::columns::posterior(&class), column);
        }
        for (s, mut column) in self.interestingness.into_iter().enumerate() {
            column.resize(rows, None);
            t.opt_f64(&crate::replay::columns::interestingness(s), column);
        }
        t
    }
}

/// `samples`: one row per joint per joint-state message.
#[derive(Default)]
struct SampleColumns {
    keys: KeyColumns,
    session: Vec<u32>,
    object: StrColumn,
    stamp_nanos: Vec<u64>,
    topic: StrColumn,
    joint: StrColumn,
    position: Vec<f64>,
    effort: Vec<Option<f64>>,
}

impl SampleColumns {
    fn add(&mut self, recording: &Recording, keys: &FileKeys) {
        for (topic, series) in [
            (recording.hand_topic.as_str(), &recording.hand),
            (recording.table_topic.as_str(), &recording.table),
        ] {
            if topic.is_empty() {
                continue;
            }
            let joints = series.names.len();
            let rows = series.stamps_nanos.len() * joints;
            // Columns constant over the series in one go; the joints by code.
            self.keys.push_repeat(keys, rows);
            self.session.extend(std::iter::repeat_n(recording.meta.session, rows));
            self.object.push_repeat(&recording.meta.object, rows);
            self.topic.push_repeat(topic, rows);
            let codes: Vec<u32> = series.names.iter().map(|name| self.joint.code(name)).collect();
            for (i, &stamp) in series.stamps_nanos.iter().enumerate() {
                for (j, &code) in codes.iter().enumerate() {
                    self.stamp_nanos.push(stamp);
                    self.joint.push_code(code);
                    self.position.push(series.positions[i * joints + j]);
                    self.effort.push(series.efforts.get(i * joints + j).copied());
                }
            }
        }
    }

    fn table(self) -> Table {
        let mut t = Table::new();
        self.keys.into_table(&mut t);
        t.u32(col::SESSION, self.session)
            .strs(col::OBJECT, self.object)
            .u64(col::STAMP_NANOS, self.stamp_nanos)
            .strs(col::TOPIC, self.topic)
            .strs(col::JOINT, self.joint)
            .f64(col::POSITION, self.position)
            .opt_f64(col::EFFORT, self.effort);
        t
    }
}

/// `contacts`: one row per hold sample of every contact, with its matrix
/// row and the stamp of its hand sample.
#[derive(Default)]
struct ContactColumns {
    keys: KeyColumns,
    session: Vec<u32>,
    object: StrColumn,
    contact: Vec<u32>,
    location: Vec<u32>,
    wrist_yaw_rad: Vec<f64>,
    start_nanos: Vec<u64>,
    end_nanos: Vec<u64>,
    stops: [StrColumn; FINGERS],
    sample: Vec<u32>,
    stamp_nanos: Vec<u64>,
    /// One column per channel, by name, as the recordings list them (the
    /// BH8's f1, f2, f3, spread, yaw); NaN in rows of a recording without it.
    matrix: Vec<(String, Vec<f64>)>,
    /// Contacts added.
    count: usize,
}

impl ContactColumns {
    fn add(&mut self, recording: &Recording, keys: &FileKeys) {
        let before = self.sample.len();
        let columns: Vec<usize> = recording
            .meta
            .channels
            .columns
            .iter()
            .map(|channel| match self.matrix.iter().position(|(name, _)| *name == channel.name) {
                Some(m) => m,
                None => {
                    self.matrix.push((channel.name.clone(), vec![f64::NAN; before]));
                    self.matrix.len() - 1
                }
            })
            .collect();
        for c in &recording.contacts {
            self.count += 1;
            for (j, (row, &stamp)) in c.matrix.rows().zip(&c.stamps_nanos).enumerate() {
                self.keys.push(keys);
                self.session.push(recording.meta.session);
                self.object.push(&recording.meta.object);
                self.contact.push(c.contact_index);
                self.location.push(c.location as u32);
                self.wrist_yaw_rad.push(c.wrist_yaw_rad);
                self.start_nanos.push(c.start_nanos);
                self.end_nanos.push(c.end_nanos);
                for f in 0..FINGERS {
                    self.stops[f].push(c.finger_stop[f].name());
                }
                self.sample.push(j as u32);
                self.stamp_nanos.push(stamp);
                for (&m, v) in columns.iter().zip(row) {
                    self.matrix[m].1.push(*v);
                }
            }
        }
        let rows = self.sample.len();
        for (_, values) in &mut self.matrix {
            values.resize(rows, f64::NAN);
        }
    }

    fn table(self) -> Table {
        let mut t = Table::new();
        self.keys.into_table(&mut t);
        t.u32(col::SESSION, self.session)
            .strs(col::OBJECT, self.object)
            .u32(col::CONTACT, self.contact)
            .u32(col::LOCATION, self.location)
            .f64(col::WRIST_YAW_RAD, self.wrist_yaw_rad)
            .u64(col::START_NANOS, self.start_nanos)
            .u64(col::END_NANOS, self.end_nanos);
        for (f, stops) in self.stops.into_iter().enumerate() {
            t.strs(&col::stop(f), stops);
        }
        // The channels follow `sample`, as `feel import contacts` reads them.
        t.u64(col::STAMP_NANOS, self.stamp_nanos).u32(col::SAMPLE, self.sample);
        for (name, values) in self.matrix {
            // A channel named like one of the columns above keeps both.
            let name = if t.has(&name) { format!("{}{name}", col::CHANNEL_PREFIX) } else { name };
            t.f64(&name, values);
        }
        t
    }
}
