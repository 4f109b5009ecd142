//! Reads a feel recording back: metadata, joint-state series and the contacts
//! segmented from their hold windows. A file whose recorder was killed is read
//! up to the last complete chunk, and what was lost is said.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use feel_perception::Matrix;
use feel_rig::{FINGERS, FingerStop};

use crate::cdr_read::{self, CdrError, JointStateView};
use crate::msgs::{Contact, Decision};
use crate::scan::{self, Damage, Ending, ScanError};
use crate::{
    CONTACT_TOPIC, CONTACT_TYPE, HAND_TOPIC, JOINT_STATE_TYPE, LogError, SESSION_METADATA, SessionMeta,
    TABLE_TOPIC, channels,
};
use crate::{
    DECISION_TOPIC, DECISION_TYPE, ROBOT_DESCRIPTION_TOPIC, STRING_TYPE, TF_STATIC_TOPIC, TF_TOPIC, TF_TYPE,
};

/// All samples of one joint-state channel, in stamp order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointSeries {
    /// Joint names, as in the channel's first message.
    pub names: Vec<String>,
    /// Stamp of each sample, ns.
    pub stamps_nanos: Vec<u64>,
    /// Positions, `names.len()` per sample.
    pub positions: Vec<f64>,
    /// Efforts, `names.len()` per sample, or empty if the channel has none.
    pub efforts: Vec<f64>,
    /// The names as encoded in the first message, to recognise them in the
    /// next ones without decoding.
    encoded_names: Vec<u8>,
}

impl JointSeries {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.stamps_nanos.len()
    }

    /// True if there are no samples.
    pub fn is_empty(&self) -> bool {
        self.stamps_nanos.is_empty()
    }

    /// The samples of a run still in memory (a contact a rig just made, as
    /// the writer puts it on `hand`'s and the table's joint-state topics):
    /// `(hand series, table series)`.
    pub fn of_run(run: &feel_rig::ContactRun) -> (JointSeries, JointSeries) {
        let mut hand = JointSeries::default();
        let mut table = JointSeries::default();
        for sample in &run.samples {
            let (h, t) = crate::msgs::joint_states(sample, &run.hand);
            for (series, state) in [(&mut hand, h), (&mut table, t)] {
                if series.names.is_empty() {
                    series.names = state.name;
                }
                series.stamps_nanos.push(sample.stamp_nanos);
                series.positions.extend(&state.position);
                series.efforts.extend(&state.effort);
            }
        }
        (hand, table)
    }

    /// Index of a joint by name.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Position of joint `joint` in sample `sample`.
    pub fn position(&self, sample: usize, joint: usize) -> f64 {
        self.positions[sample * self.names.len() + joint]
    }

    /// Effort of joint `joint` in sample `sample` (NaN in a series without
    /// efforts).
    pub fn effort(&self, sample: usize, joint: usize) -> f64 {
        self.efforts.get(sample * self.names.len() + joint).copied().unwrap_or(f64::NAN)
    }

    /// Index of the sample stamped exactly `stamp_nanos`.
    pub fn at(&self, stamp_nanos: u64) -> Option<usize> {
        self.stamps_nanos.binary_search(&stamp_nanos).ok()
    }

    /// Appends one joint state; its names must be the series' names.
    pub fn push(&mut self, stamp_nanos: u64, state: &JointStateView) -> Result<(), SeriesError> {
        self.admit(
            stamp_nanos,
            state.names.raw(),
            || Some(state.names.clone()),
            state.position.len(),
            state.effort.len(),
        )?;
        self.stamps_nanos.push(stamp_nanos);
        self.positions.extend(state.position.iter());
        self.efforts.extend(state.effort.iter());
        Ok(())
    }

    /// Appends values already decoded, whose names are encoded as `raw`
    /// in a message of the given byte order.
    fn push_decoded(
        &mut self,
        stamp_nanos: u64,
        (raw, little): (&[u8], bool),
        positions: &[f64],
        efforts: &[f64],
    ) -> Result<(), SeriesError> {
        self.admit(
            stamp_nanos,
            raw,
            || cdr_read::StrSeq::from_raw(raw, little),
            positions.len(),
            efforts.len(),
        )?;
        self.stamps_nanos.push(stamp_nanos);
        self.positions.extend_from_slice(positions);
        self.efforts.extend_from_slice(efforts);
        Ok(())
    }

    /// Checks that a sample of these names (`raw` as encoded; `names`
    /// decodes them) and value counts can join the series; the first sets
    /// its names.
    fn admit<'a>(
        &mut self,
        stamp_nanos: u64,
        raw: &[u8],
        names: impl FnOnce() -> Option<cdr_read::StrSeq<'a>>,
        positions: usize,
        efforts: usize,
    ) -> Result<(), SeriesError> {
        if self.stamps_nanos.is_empty() {
            let names =
                names().filter(cdr_read::StrSeq::all_utf8).ok_or(SeriesError::NameNotUtf8 { stamp_nanos })?;
            let names: Vec<String> = names.iter().map(str::to_owned).collect();
            if let Some(twice) = names.iter().enumerate().find(|(i, n)| names[..*i].contains(n)) {
                return Err(SeriesError::NamedTwice { joint: twice.1.clone(), stamp_nanos });
            }
            self.names = names;
            self.encoded_names = raw.to_vec();
        } else if raw != self.encoded_names.as_slice() && !names().is_some_and(|n| n.equals(&self.names)) {
            return Err(SeriesError::NamesChanged { stamp_nanos });
        }
        let joints = self.names.len();
        if positions != joints {
            return Err(SeriesError::Positions { values: positions, joints, stamp_nanos });
        }
        if efforts != 0 && efforts != joints {
            return Err(SeriesError::Efforts { values: efforts, joints, stamp_nanos });
        }
        if self.stamps_nanos.last().is_some_and(|&last| last >= stamp_nanos) {
            return Err(SeriesError::NotAfter { stamp_nanos });
        }
        if self.efforts.len() != self.positions.len() && efforts != 0 {
            return Err(SeriesError::EffortsAppear { stamp_nanos });
        }
        if efforts == 0 && !self.efforts.is_empty() {
            return Err(SeriesError::EffortsMissing { stamp_nanos });
        }
        Ok(())
    }
}

/// Why a joint state does not join its series.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SeriesError {
    /// The first sample's names are not UTF-8.
    #[error("a joint name at stamp {stamp_nanos} is not UTF-8")]
    NameNotUtf8 {
        /// The sample's stamp.
        stamp_nanos: u64,
    },
    /// A joint named twice in the first sample.
    #[error("joint '{joint}' is named twice at stamp {stamp_nanos}")]
    NamedTwice {
        /// The joint.
        joint: String,
        /// The sample's stamp.
        stamp_nanos: u64,
    },
    /// Names other than the series'.
    #[error("joint names changed at stamp {stamp_nanos}")]
    NamesChanged {
        /// The sample's stamp.
        stamp_nanos: u64,
    },
    /// Not one position per joint.
    #[error("{values} positions for {joints} joints at stamp {stamp_nanos}")]
    Positions {
        /// Positions the sample has.
        values: usize,
        /// Joints the series has.
        joints: usize,
        /// The sample's stamp.
        stamp_nanos: u64,
    },
    /// Efforts, but not one per joint.
    #[error("{values} efforts for {joints} joints at stamp {stamp_nanos}")]
    Efforts {
        /// Efforts the sample has.
        values: usize,
        /// Joints the series has.
        joints: usize,
        /// The sample's stamp.
        stamp_nanos: u64,
    },
    /// A stamp not after the last one.
    #[error("stamp {stamp_nanos} is not after the previous sample")]
    NotAfter {
        /// The sample's stamp.
        stamp_nanos: u64,
    },
    /// Efforts after samples without.
    #[error("efforts appear at stamp {stamp_nanos} after samples without")]
    EffortsAppear {
        /// The sample's stamp.
        stamp_nanos: u64,
    },
    /// No efforts after samples with.
    #[error("efforts missing at stamp {stamp_nanos}")]
    EffortsMissing {
        /// The sample's stamp.
        stamp_nanos: u64,
    },
}

/// One contact segmented from the log: its hold window and its `samples ×
/// channels` matrix (the BH8's finger 1, finger 2, finger 3, spread, wrist
/// yaw; another hand's channels as its metadata lists them).
#[derive(Debug, Clone, PartialEq)]
pub struct ContactWindow {
    /// Index of the contact within the session.
    pub contact_index: u32,
    /// Location index.
    pub location: usize,
    /// Commanded wrist yaw, rad.
    pub wrist_yaw_rad: f64,
    /// Stamp of the first hold sample, ns.
    pub start_nanos: u64,
    /// Stamp of the last hold sample, ns.
    pub end_nanos: u64,
    /// Why each finger stopped.
    pub finger_stop: [FingerStop; FINGERS],
    /// One row per hold sample, one column per channel of
    /// [`crate::SessionMeta::channels`].
    pub matrix: Matrix,
    /// The stamp of each row's hand sample, ns.
    pub stamps_nanos: Vec<u64>,
}

/// Count and time span of one channel's messages.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicStats {
    /// Message type (the channel's schema name).
    pub message_type: String,
    /// Messages read.
    pub messages: u64,
    /// First log time, ns.
    pub first_nanos: u64,
    /// Last log time, ns.
    pub last_nanos: u64,
}

/// The file as a container: size, chunks, compression, integrity.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileStats {
    /// Size, bytes.
    pub bytes: u64,
    /// The MCAP header's profile.
    pub profile: String,
    /// The library that wrote it.
    pub library: String,
    /// Intact chunks.
    pub chunks: usize,
    /// Damaged parts that were skipped.
    pub damaged: usize,
    /// Chunk compression formats.
    pub compression: Vec<String>,
    /// The data section's CRC was verified (false: the file has none).
    pub data_crc_verified: bool,
}

/// A feel recording, read back.
#[derive(Debug, Clone)]
pub struct Recording {
    /// Where it was read from.
    pub path: PathBuf,
    /// Its `feel.session` metadata.
    pub meta: SessionMeta,
    /// Complete contacts, in recording order.
    pub contacts: Vec<ContactWindow>,
    /// The hand's joint states (fingers and spread): `/hand/joint_states`,
    /// or an imported file's own topic.
    pub hand: JointSeries,
    /// The table's joint states (wrist yaw): `/table/joint_states`, or an
    /// imported file's own topic; empty if the yaw is read from the hand's.
    pub table: JointSeries,
    /// Topic of [`Recording::hand`].
    pub hand_topic: String,
    /// Topic of [`Recording::table`] (empty if the yaw is on the hand's).
    pub table_topic: String,
    /// Decisions of a live exploration, in order (empty for plain recordings).
    pub decisions: Vec<Decision>,
    /// Message counts per topic.
    pub topics: BTreeMap<String, TopicStats>,
    /// The file as a container.
    pub file: FileStats,
    /// True if the file ends with its summary and footer (it was finished).
    pub finished: bool,
    /// Everything wrong with the file that did not stop it being read.
    pub problems: Vec<String>,
    /// What is unusual about the file and cost nothing (every record was
    /// read).
    pub notes: Vec<String>,
}

impl Recording {
    /// Reads the recording at `path`.
    pub fn open(path: &Path) -> Result<Recording, LogError> {
        let bytes = crate::read_input(path).map_err(|source| LogError::Io { path: path.into(), source })?;
        Recording::from_bytes(path, &bytes)
    }

    /// The recording at `path` without its joint-state series, as
    /// [`Recording::contacts_from_bytes`] reads it.
    pub fn open_contacts(path: &Path) -> Result<Recording, LogError> {
        let bytes = crate::read_input(path).map_err(|source| LogError::Io { path: path.into(), source })?;
        Recording::contacts_from_bytes(path, &bytes)
    }

    /// True if anything was lost or is inconsistent.
    pub fn is_lossy(&self) -> bool {
        !self.finished || !self.problems.is_empty()
    }

    /// Recording time from the first to the last message, ns.
    pub fn duration_nanos(&self) -> u64 {
        let first = self.topics.values().map(|t| t.first_nanos).min().unwrap_or(0);
        let last = self.topics.values().map(|t| t.last_nanos).max().unwrap_or(0);
        last - first
    }

    /// A recording's metadata alone, its chunks left closed: no contacts, no
    /// joint states, nothing about its messages. For a file already known
    /// by its BLAKE3 (a model's training input, read in full when the
    /// model was trained). `None` if the file is not whole or its metadata
    /// is not a single readable `feel.session` record.
    pub fn metadata_only(path: &Path, bytes: &[u8]) -> Option<Recording> {
        let records = scan::metadata_only(bytes)?;
        let sessions: Vec<_> = records.iter().filter(|m| m.name == SESSION_METADATA).collect();
        let [one] = sessions[..] else { return None };
        let meta = SessionMeta::from_map(&one.map).ok()?;
        Some(Recording {
            path: path.into(),
            meta,
            contacts: Vec::new(),
            hand: JointSeries::default(),
            table: JointSeries::default(),
            hand_topic: String::new(),
            table_topic: String::new(),
            decisions: Vec::new(),
            topics: BTreeMap::new(),
            file: FileStats {
                bytes: bytes.len() as u64,
                profile: String::new(),
                library: String::new(),
                chunks: 0,
                damaged: 0,
                compression: Vec::new(),
                data_crc_verified: false,
            },
            finished: true,
            problems: Vec::new(),
            notes: vec!["read for its metadata only".into()],
        })
    }

    /// Reads a recording from its bytes; `path` names it in messages.
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Recording, LogError> {
        Recording::read_bytes(path, bytes, true)
    }

    /// [`Recording::from_bytes`] without the joint-state series
    /// ([`Recording::hand`] and [`Recording::table`] are left empty; the
    /// contacts, problems and everything else are the same): what a data
    /// set reads. The series' buffers are kept for the thread's next file.
    pub fn contacts_from_bytes(path: &Path, bytes: &[u8]) -> Result<Recording, LogError> {
        Recording::read_bytes(path, bytes, false)
    }

    fn read_bytes(path: &Path, bytes: &[u8], keep_series: bool) -> Result<Recording, LogError> {
        let mut gathered = Gathered::default();
        let scanned = scan::scan(bytes, &mut |message| gathered.visit(message)).map_err(|e| match e {
            ScanError::NotMcap(reason) => LogError::NotMcap { path: path.into(), reason },
            ScanError::Visit(reason) => LogError::Content { path: path.into(), reason },
        })?;
        let Gathered { joint_states, mut unreadable, markers, decisions, kinds: _, stats } = gathered;
        let topics: BTreeMap<String, TopicStats> = stats.into_iter().collect();
        let meta = session_meta(path, &scanned)?;
        let finished = scanned.ending == Ending::Finished;
        let (mut problems, notes) = file_problems(&scanned);
        problems.append(&mut unreadable);
        let (mut series, holes) = matrix_series(&meta, joint_states, &mut problems);
        if markers.is_empty() && series.iter().any(|(_, s)| !s.is_empty()) {
            problems.push(format!(
                "the file has joint states but no {CONTACT_TOPIC} markers: no contact can be cut from it"
            ));
        }
        let mut contacts = segment_contacts(path, &meta, &series, &markers, &mut problems)?;
        drop_contacts_with_holes(&mut contacts, &holes, &mut problems);
        let mut take = |topic: &str| {
            series.iter().position(|(t, _)| t == topic).map(|i| series.swap_remove(i).1).unwrap_or_default()
        };
        let hand_topic = meta.channels.hand_topic().to_owned();
        // The table: where the channels not on the hand's topic are read.
        let table_topic = meta
            .channels
            .topics()
            .into_iter()
            .find(|t| *t != hand_topic)
            .map(str::to_owned)
            .unwrap_or_default();
        let (mut hand, mut table) = (take(&hand_topic), take(&table_topic));
        if !keep_series {
            for series in [&mut hand, &mut table]
                .into_iter()
                .map(std::mem::take)
                .chain(series.into_iter().map(|(_, s)| s))
            {
                series.keep();
            }
        }
        for damage in &scanned.damage {
            problems.push(format!("{}: {}", describe_damage(damage), lost_contacts(damage, &contacts)));
        }
        drop_duplicate_contacts(&mut contacts, &mut problems);
        check_finite(&mut contacts, &mut problems);
        check_ranges(&mut contacts, &meta.channels, &mut problems);
        Ok(Recording {
            path: path.into(),
            meta,
            contacts,
            hand,
            table,
            hand_topic,
            table_topic,
            decisions,
            topics,
            file: FileStats {
                bytes: bytes.len() as u64,
                profile: scanned.profile,
                library: scanned.library,
                chunks: scanned.chunks,
                damaged: scanned.damage.len(),
                compression: scanned.compression,
                data_crc_verified: scanned.data_crc_ok.is_some(),
            },
            finished,
            problems,
            notes,
        })
    }
}

/// What a channel is, worked out at its first message.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    /// A `sensor_msgs/msg/JointState` channel: its slot in `joint_states`.
    Joints(usize),
    Contact,
    Decision,
    /// The rig's description and transforms: counted, not read.
    Scene,
    /// Anything else (a lab's own topics kept by an import): counted.
    Other,
}

/// What one pass over a recording's messages gathers.
#[derive(Default)]
struct Gathered {
    /// Every joint-state channel, by topic, with its messages as the file
    /// holds them; which of them carry the matrix the metadata says is
    /// known once the metadata is.
    joint_states: Vec<(String, Decoded)>,
    /// Markers and decisions that could not be read: each costs at most
    /// its own contact or step.
    unreadable: Vec<String>,
    markers: Vec<Contact>,
    decisions: Vec<Decision>,
    /// Each channel id's kind and slot in `stats`.
    kinds: Vec<Option<(Kind, usize)>>,
    stats: Vec<(String, TopicStats)>,
}

impl Gathered {
    fn visit(&mut self, message: scan::MessageRef<'_>) -> Result<(), String> {
        let (kind, slot) = self.kind_of(&message)?;
        let channel = message.channel;
        let entry = &mut self.stats[slot].1;
        entry.messages += 1;
        entry.first_nanos = entry.first_nanos.min(message.log_time);
        entry.last_nanos = entry.last_nanos.max(message.log_time);
        let undecodable = |e: CdrError| {
            format!("channel {}: message {} does not decode: {e}", channel.topic, message.sequence)
        };
        match kind {
            // Read once the whole channel is known (`series_of`).
            Kind::Joints(j) => self.joint_states[j].1.push(&channel.topic, &message),
            Kind::Scene | Kind::Other => {}
            Kind::Contact => match cdr_read::read_contact(message.data) {
                Ok(marker) => self.markers.push(marker),
                Err(e) => self.unreadable.push(format!("{}; skipped", undecodable(e))),
            },
            Kind::Decision => match cdr_read::read_decision(message.data) {
                Ok(decision) => self.decisions.push(decision),
                Err(e) => self.unreadable.push(format!("{}; skipped", undecodable(e))),
            },
        }
        Ok(())
    }

    /// The kind of a message's channel and its slot in `stats`, worked out
    /// at the channel's first message; a feel topic of another type is an error.
    fn kind_of(&mut self, message: &scan::MessageRef<'_>) -> Result<(Kind, usize), String> {
        let channel = message.channel;
        let id = usize::from(channel.id);
        if self.kinds.len() <= id {
            self.kinds.resize(id + 1, None);
        }
        if let Some(known) = self.kinds[id] {
            return Ok(known);
        }
        let topic = channel.topic.as_str();
        let (kind, expected_type) = match topic {
            HAND_TOPIC | TABLE_TOPIC => (Kind::Joints(0), JOINT_STATE_TYPE),
            CONTACT_TOPIC => (Kind::Contact, CONTACT_TYPE),
            DECISION_TOPIC => (Kind::Decision, DECISION_TYPE),
            ROBOT_DESCRIPTION_TOPIC => (Kind::Scene, STRING_TYPE),
            TF_TOPIC | TF_STATIC_TOPIC => (Kind::Scene, TF_TYPE),
            _ if channel.schema_name == JOINT_STATE_TYPE && channel.message_encoding == "cdr" => {
                (Kind::Joints(0), JOINT_STATE_TYPE)
            }
            _ => (Kind::Other, ""),
        };
        if kind != Kind::Other && (channel.schema_name != expected_type || channel.message_encoding != "cdr")
        {
            return Err(format!(
                "channel {topic}: expected {expected_type} in cdr, found {:?} in {:?}",
                channel.schema_name, channel.message_encoding
            ));
        }
        let kind = match kind {
            Kind::Joints(_) => Kind::Joints(match self.joint_states.iter().position(|(t, _)| t == topic) {
                Some(j) => j,
                None => {
                    self.joint_states.push((topic.to_owned(), Decoded::spare()));
                    self.joint_states.len() - 1
                }
            }),
            other => other,
        };
        let slot = match self.stats.iter().position(|(t, _)| t == topic) {
            Some(slot) => slot,
            None => {
                let t = message.log_time;
                self.stats.push((
                    topic.to_owned(),
                    TopicStats {
                        message_type: channel.schema_name.clone(),
                        messages: 0,
                        first_nanos: t,
                        last_nanos: t,
                    },
                ));
                self.stats.len() - 1
            }
        };
        self.kinds[id] = Some((kind, slot));
        Ok((kind, slot))
    }
}

/// The recording's one `feel.session` metadata record; none, several, or
/// one a CRC mismatch puts in doubt is an error.
fn session_meta(path: &Path, scanned: &scan::Scan) -> Result<SessionMeta, LogError> {
    let not_feel = |reason: String| LogError::NotFeel { path: path.into(), reason };
    let sessions: Vec<_> = scanned.metadata.iter().filter(|m| m.name == SESSION_METADATA).collect();
    let meta = match sessions[..] {
        [] if scanned.damage.is_empty() => {
            return Err(not_feel(format!("no '{SESSION_METADATA}' metadata record")));
        }
        [] => {
            return Err(not_feel(format!(
                "no readable '{SESSION_METADATA}' metadata record ({})",
                describe_damage(&scanned.damage[0])
            )));
        }
        [one] => SessionMeta::from_map(&one.map).map_err(|e| not_feel(e.to_string()))?,
        [first, second, ..] => {
            return Err(not_feel(format!(
                "{} '{SESSION_METADATA}' metadata records (at offsets {} and {}): which one is the truth is unknown",
                sessions.len(),
                first.offset,
                second.offset
            )));
        }
    };
    if scanned.data_crc_ok == Some(false)
        && scanned.damage.is_empty()
        && !sessions[0].map.contains_key(crate::meta::CHECKSUM_KEY)
    {
        return Err(not_feel(
            "the data section's CRC does not match although every chunk checks out: the damage is in \
             the metadata or channel records, so the session's labels cannot be trusted"
                .into(),
        ));
    }
    Ok(meta)
}

/// What the file's structure says: problems (something lost or in doubt)
/// and notes (read past, nothing lost).
fn file_problems(scanned: &scan::Scan) -> (Vec<String>, Vec<String>) {
    let mut problems = Vec::new();
    let mut notes = Vec::new();
    if scanned.ending != Ending::Finished {
        problems.push(
            "the file has no summary: the recorder stopped before finishing it; \
             everything up to the last complete chunk was read"
                .to_owned(),
        );
    }
    if scanned.data_crc_ok == Some(false) {
        problems.push("the data section's CRC does not match its contents".to_owned());
    }
    // Allowed by the format, and read past: said, but nothing was lost.
    for offset in &scanned.inner_data_ends {
        notes.push(format!(
            "a data end record at offset {offset} inside the data section; the records after it were read"
        ));
    }
    for (channel, count) in &scanned.undeclared {
        problems.push(format!(
            "{count} messages on channel {channel}, which the file never declares (its declaration was lost); skipped"
        ));
    }
    (problems, notes)
}

/// The joint-state channels the matrix is read from, as series, and the
/// log times of their messages that could not be read: each costs the
/// contact whose hold it falls in.
fn matrix_series(
    meta: &SessionMeta,
    joint_states: Vec<(String, Decoded)>,
    problems: &mut Vec<String>,
) -> (Vec<(String, JointSeries)>, Unreadable) {
    let channel_topics = meta.channels.topics();
    let mut holes: Unreadable = Vec::new();
    let mut joint_states: Vec<(String, JointSeries, Unreadable)> = joint_states
        .into_iter()
        .map(|(topic, mut messages)| {
            let (series, bad) = series_of(&topic, &mut messages);
            messages.keep();
            (topic, series, bad)
        })
        .collect();
    for (topic, _, bad) in &mut joint_states {
        if bad.is_empty()
            || !(channel_topics.contains(&topic.as_str()) || topic == HAND_TOPIC || topic == TABLE_TOPIC)
        {
            continue;
        }
        problems.push(format!(
            "{} on {topic} could not be read (the first at log time {} ns: {}); skipped",
            match bad.len() {
                1 => "a message".to_owned(),
                n => format!("{n} messages"),
            },
            bad[0].0,
            bad[0].1
        ));
        holes.append(bad);
    }
    let series = joint_states
        .into_iter()
        .filter(|(topic, _, _)| channel_topics.contains(&topic.as_str()))
        .map(|(topic, series, _)| (topic, series))
        .collect();
    (series, holes)
}

fn describe_damage(damage: &Damage) -> String {
    let times = damage
        .log_times
        .map(|(a, b)| format!(", messages stamped {:.3}–{:.3} s", a as f64 / 1e9, b as f64 / 1e9))
        .unwrap_or_default();
    format!(
        "damaged data at offset {} ({} bytes skipped{times}): {}",
        damage.offset, damage.skipped_bytes, damage.reason
    )
}

/// Which contacts a damaged part took with it: those whose index is missing
/// between the intact contacts around it.
fn lost_contacts(damage: &Damage, contacts: &[ContactWindow]) -> String {
    let Some((first, last)) = damage.log_times else {
        return "the contacts it held are lost".into();
    };
    let before = contacts.iter().filter(|c| c.end_nanos < first).map(|c| c.contact_index).max();
    let after = contacts.iter().filter(|c| c.start_nanos > last).map(|c| c.contact_index).min();
    let from = before.map_or(0, |b| b + 1);
    match after {
        Some(to) if to > from => {
            let lost: Vec<String> = (from..to).map(|c| c.to_string()).collect();
            format!("lost contact{} {}", if lost.len() == 1 { "" } else { "s" }, lost.join(", "))
        }
        Some(_) => "no contact lost (it held no complete contact)".into(),
        None => format!("lost the contacts from {from} on that it held"),
    }
}

/// A contact index seen twice keeps its first occurrence.
fn drop_duplicate_contacts(contacts: &mut Vec<ContactWindow>, problems: &mut Vec<String>) {
    let mut seen = BTreeSet::new();
    contacts.retain(|c| {
        let first = seen.insert(c.contact_index);
        if !first {
            problems.push(format!(
                "contact {} appears twice; the second (location {}) was dropped",
                c.contact_index, c.location
            ));
        }
        first
    });
}

/// A NaN or infinite value inside a hold window cannot be binned.
fn check_finite(contacts: &mut Vec<ContactWindow>, problems: &mut Vec<String>) {
    contacts.retain(|c| {
        let bad = c.matrix.values().iter().filter(|v| !v.is_finite()).count();
        if bad > 0 {
            problems.push(format!(
                "contact {} (location {}): {bad} of its matrix values are NaN or infinite; dropped",
                c.contact_index, c.location
            ));
        }
        bad == 0
    });
}

/// Messages of a channel that could not be read: (log time, reason).
type Unreadable = Vec<(u64, String)>;

/// A channel's joint states, decoded as they come (values kept, names once
/// per layout); which of them make its series is decided once the channel
/// is complete (`series_of`).
#[derive(Default)]
struct Decoded {
    reader: cdr_read::JointStateReader,
    /// The messages while every one so far is in line; `messages` then
    /// stays empty.
    line: InLine,
    /// True once a message was not in line: from then on `messages` holds
    /// every message, those in line before it included.
    spilled: bool,
    messages: Vec<DecodedMessage>,
    /// Every layout seen: the names as encoded, and whether efforts are
    /// absent; `last` is the one the last message had.
    layouts: Vec<(Vec<u8>, bool)>,
    layout_of: std::collections::HashMap<(Vec<u8>, bool), usize>,
    last: usize,
    positions: Vec<f64>,
    efforts: Vec<f64>,
}

/// The messages of a channel each of which joins its series as it comes:
/// decoded, with the first's names, byte order and numbers of values, and
/// stamps increasing. They need no sample each: the i-th's values are the
/// i-th run of the channel's positions and efforts.
#[derive(Default)]
struct InLine {
    log_times: Vec<u64>,
    sequences: Vec<u32>,
    stamps: Vec<u64>,
    little: bool,
    positions: usize,
    efforts: usize,
}

impl InLine {
    fn clear(&mut self) {
        self.log_times.clear();
        self.sequences.clear();
        self.stamps.clear();
    }
}

struct DecodedMessage {
    log_time: u64,
    sequence: u32,
    /// The sample, or why the message is not one.
    read: Result<Sample, String>,
}

struct Sample {
    stamp: u64,
    layout: usize,
    little: bool,
    positions: std::ops::Range<usize>,
    efforts: std::ops::Range<usize>,
}

/// Buffers a thread's reader used for its last file, emptied and kept for
/// its next: a data set's files are alike, and buffers grown afresh for
/// every file cost more in page faults than decoding the messages does.
#[derive(Default)]
struct Spare {
    channels: Vec<Decoded>,
    series: Vec<JointSeries>,
}

std::thread_local! {
    static SPARE: std::cell::RefCell<Spare> = std::cell::RefCell::default();
}

/// Spare buffers a thread keeps of each kind, and the most values one may
/// hold to be kept (a huge file's are let go).
const SPARE_BUFFERS: usize = 4;
const SPARE_VALUES: usize = 1 << 23;

/// The most messages, and values, a channel's buffers are sized for ahead
/// (a summary's count is a hint no one checked; past these they grow).
const RESERVED_MESSAGES: u64 = 1 << 20;
const RESERVED_VALUES: usize = 1 << 24;

impl Spare {
    /// Keeps `buffers` in the thread's list `list` picks, if it has room.
    fn shelve<T>(buffers: T, list: fn(&mut Spare) -> &mut Vec<T>) {
        SPARE.with(|spare| {
            let mut spare = spare.borrow_mut();
            let list = list(&mut spare);
            if list.len() < SPARE_BUFFERS {
                list.push(buffers);
            }
        });
    }
}

impl JointSeries {
    /// An empty series, in buffers left by an earlier file if there are.
    fn spare() -> JointSeries {
        SPARE.with(|spare| spare.borrow_mut().series.pop()).unwrap_or_default()
    }

    /// Empties the series and keeps its buffers for the next file.
    fn keep(mut self) {
        if self.positions.capacity() + self.efforts.capacity() + self.stamps_nanos.capacity() > SPARE_VALUES {
            return;
        }
        self.names.clear();
        self.encoded_names.clear();
        self.stamps_nanos.clear();
        self.positions.clear();
        self.efforts.clear();
        Spare::shelve(self, |spare| &mut spare.series);
    }
}

impl Decoded {
    /// An empty channel, in buffers left by an earlier file if there are.
    fn spare() -> Decoded {
        SPARE.with(|spare| spare.borrow_mut().channels.pop()).unwrap_or_default()
    }

    /// Empties the channel and keeps its buffers for the next file.
    fn keep(mut self) {
        let messages = self.messages.capacity() * 8 + self.line.stamps.capacity() * 2;
        if self.positions.capacity() + self.efforts.capacity() + messages > SPARE_VALUES {
            return;
        }
        self.reader = cdr_read::JointStateReader::default();
        self.line.clear();
        self.spilled = false;
        self.messages.clear();
        self.layouts.clear();
        self.layout_of.clear();
        self.last = 0;
        self.positions.clear();
        self.efforts.clear();
        Spare::shelve(self, |spare| &mut spare.channels);
    }

    fn push(&mut self, topic: &str, message: &scan::MessageRef<'_>) {
        let (log_time, sequence) = (message.log_time, message.sequence);
        // Buffers of the size the summary says, not grown by doubling
        // (whose copies and page faults cost more than the decoding).
        let expected = message.channel_messages.map_or(0, |count| count.min(RESERVED_MESSAGES) as usize);
        let read = self.reader.read_noting_repeats(message.data);
        if !self.spilled {
            if let Ok((view, repeated)) = &read
                && let Some(stamp) = view.stamp.to_nanos()
                && self.in_line(view, *repeated, stamp, expected)
            {
                let line = &mut self.line;
                line.log_times.push(log_time);
                line.sequences.push(sequence);
                line.stamps.push(stamp);
                self.positions.extend(view.position.iter());
                self.efforts.extend(view.effort.iter());
                return;
            }
            self.spill(expected);
        }
        let read = match read.map(|(view, _)| view) {
            Err(e) => Err(format!("channel {topic}: message {sequence} does not decode: {e}")),
            Ok(view) => match view.stamp.to_nanos() {
                None => Err(format!("channel {topic}: message {sequence} has a negative stamp")),
                Some(stamp) => {
                    let (names, no_efforts) = view.layout();
                    let known =
                        self.layouts.get(self.last).is_some_and(|(n, e)| *e == no_efforts && n == names);
                    if !known {
                        let next = self.layouts.len();
                        self.last = *self.layout_of.entry((names.to_vec(), no_efforts)).or_insert(next);
                        if self.last == next {
                            self.layouts.push((names.to_vec(), no_efforts));
                        }
                    }
                    if self.positions.is_empty() {
                        self.reserve_values(self.messages.capacity(), &view);
                    }
                    let start = (self.positions.len(), self.efforts.len());
                    self.positions.extend(view.position.iter());
                    self.efforts.extend(view.effort.iter());
                    Ok(Sample {
                        stamp,
                        layout: self.last,
                        little: view.names.little_endian(),
                        positions: start.0..self.positions.len(),
                        efforts: start.1..self.efforts.len(),
                    })
                }
            },
        };
        self.messages.push(DecodedMessage { log_time, sequence, read });
    }

    /// True if a message read as `view` is in line with the channel's
    /// messages so far (`repeated`: its names are the last full read's);
    /// the first of all sets the line.
    fn in_line(&mut self, view: &JointStateView, repeated: bool, stamp: u64, expected: usize) -> bool {
        let Some(&before) = self.line.stamps.last() else {
            let line = &mut self.line;
            line.little = view.names.little_endian();
            line.positions = view.position.len();
            line.efforts = view.effort.len();
            line.log_times.reserve(expected);
            line.sequences.reserve(expected);
            line.stamps.reserve(expected);
            let layout = (view.names.raw().to_vec(), view.effort.is_empty());
            self.layout_of.insert(layout.clone(), 0);
            self.layouts.push(layout);
            self.last = 0;
            self.reserve_values(expected, view);
            return true;
        };
        let line = &self.line;
        stamp > before
            && view.position.len() == line.positions
            && view.effort.len() == line.efforts
            && view.names.little_endian() == line.little
            && (repeated || view.names.raw() == self.layouts[0].0.as_slice())
    }

    /// Room for the values of `messages` messages like `view`.
    fn reserve_values(&mut self, messages: usize, view: &JointStateView) {
        let values = |per: usize| (messages * per).min(RESERVED_VALUES);
        self.positions.reserve(values(view.position.len()));
        self.efforts.reserve(values(view.effort.len()));
    }

    /// Lists the messages in line so far as samples, as if each had been
    /// decided message by message, for the channel's later messages to be.
    fn spill(&mut self, expected: usize) {
        self.spilled = true;
        let line = &mut self.line;
        let (p, e) = (line.positions, line.efforts);
        self.messages.reserve(expected.max(line.stamps.len() + 1));
        for (i, ((&log_time, &sequence), &stamp)) in
            line.log_times.iter().zip(&line.sequences).zip(&line.stamps).enumerate()
        {
            let sample = Sample {
                stamp,
                layout: 0,
                little: line.little,
                positions: i * p..(i + 1) * p,
                efforts: i * e..(i + 1) * e,
            };
            self.messages.push(DecodedMessage { log_time, sequence, read: Ok(sample) });
        }
        line.clear();
    }
}

/// A joint-state channel's series, and the messages left out of it. One bad
/// message costs only itself: the names and the effort layout are those
/// most of the channel's messages have, and the stamps those of the longest
/// run in increasing order (a message whose stamp jumps ahead would
/// otherwise make every later one look out of order).
fn series_of(topic: &str, decoded: &mut Decoded) -> (JointSeries, Unreadable) {
    match whole_channel(decoded) {
        Some(series) => (series, Vec::new()),
        None => series_by_message(topic, decoded),
    }
}

/// [`series_of`], deciding message by message.
fn series_by_message(topic: &str, decoded: &Decoded) -> (JointSeries, Unreadable) {
    let mut bad: Unreadable = Vec::new();
    let mut read = Vec::with_capacity(decoded.messages.len());
    for m in &decoded.messages {
        match &m.read {
            Ok(sample) => read.push((m, sample)),
            Err(reason) => bad.push((m.log_time, reason.clone())),
        }
    }
    // The layout most messages share (names as encoded, and whether they
    // carry efforts); of equals, the first seen.
    let mut seen: Vec<(usize, usize)> = vec![(usize::MAX, 0); decoded.layouts.len()];
    for (i, (_, sample)) in read.iter().enumerate() {
        let (first, count) = &mut seen[sample.layout];
        *first = (*first).min(i);
        *count += 1;
    }
    let common = (0..seen.len())
        .filter(|&l| seen[l].1 > 0)
        .max_by(|&a, &b| seen[a].1.cmp(&seen[b].1).then(seen[b].0.cmp(&seen[a].0)));
    let (fits, differs): (Vec<_>, Vec<_>) = read.into_iter().partition(|(_, s)| Some(s.layout) == common);
    for (m, _) in differs {
        bad.push((
            m.log_time,
            format!(
                "channel {topic}: message {}'s joint names or efforts differ from the channel's",
                m.sequence
            ),
        ));
    }
    let keep = increasing_run(&fits.iter().map(|(_, s)| s.stamp).collect::<Vec<_>>());
    let mut series = JointSeries::spare();
    series.stamps_nanos.reserve(fits.len());
    series.positions.reserve(decoded.positions.len());
    series.efforts.reserve(decoded.efforts.len());
    for (i, (m, sample)) in fits.into_iter().enumerate() {
        let pushed = if keep[i] {
            let names = decoded.layouts[sample.layout].0.as_slice();
            series
                .push_decoded(
                    sample.stamp,
                    (names, sample.little),
                    &decoded.positions[sample.positions.clone()],
                    &decoded.efforts[sample.efforts.clone()],
                )
                .map_err(|e| e.to_string())
        } else {
            Err(format!("its stamp {} is out of order with the channel's others", sample.stamp))
        };
        if let Err(reason) = pushed {
            bad.push((m.log_time, format!("channel {topic}: message {}: {reason}", m.sequence)));
        }
    }
    bad.sort_by_key(|(t, _)| *t);
    (series, bad)
}

/// The series of a channel whose every message was in line, as
/// [`series_of`] would build it message by message, or `None` if one might
/// not join it (the messages then spilled, for `series_of` to decide): the
/// first starts it, and the others followed it in line. The decoded stamps
/// and values become the series' without being copied.
fn whole_channel(decoded: &mut Decoded) -> Option<JointSeries> {
    if decoded.spilled {
        return None;
    }
    let line = &mut decoded.line;
    let &first = line.stamps.first()?;
    let mut series = JointSeries::spare();
    let admitted = series.push_decoded(
        first,
        (decoded.layouts[0].0.as_slice(), line.little),
        &decoded.positions[..line.positions],
        &decoded.efforts[..line.efforts],
    );
    if admitted.is_err() {
        series.keep();
        decoded.spill(0);
        return None;
    }
    series.stamps_nanos.clear();
    series.positions.clear();
    series.efforts.clear();
    std::mem::swap(&mut series.stamps_nanos, &mut line.stamps);
    std::mem::swap(&mut series.positions, &mut decoded.positions);
    std::mem::swap(&mut series.efforts, &mut decoded.efforts);
    Some(series)
}

/// Which of `stamps` form the longest strictly increasing run in order
/// (one of them, when there are several).
fn increasing_run(stamps: &[u64]) -> Vec<bool> {
    // Patience sorting: tails[k] ends the best run of length k + 1.
    let mut tails: Vec<usize> = Vec::new();
    let mut before: Vec<Option<usize>> = vec![None; stamps.len()];
    for (i, &stamp) in stamps.iter().enumerate() {
        // The tails' stamps increase: a stamp after the last one extends
        // the longest run (nearly always, in a channel in order).
        let k = match tails.last() {
            Some(&t) if stamps[t] < stamp => tails.len(),
            _ => tails.partition_point(|&t| stamps[t] < stamp),
        };
        before[i] = k.checked_sub(1).map(|k| tails[k]);
        if k == tails.len() {
            tails.push(i);
        } else {
            tails[k] = i;
        }
    }
    let mut keep = vec![false; stamps.len()];
    let mut at = tails.last().copied();
    while let Some(i) = at {
        keep[i] = true;
        at = before[i];
    }
    keep
}

/// How far past its joint's travel a channel may read before it is taken to
/// be wrong, as a share of the travel (a real finger's encoder overshoots a
/// little; a value far outside is a fault of the rig or the file).
const RANGE_MARGIN: f64 = 0.05;

/// Drops the contacts with a value no hand can have: a channel reading a
/// built-in hand's joint (by its name) outside that joint's travel, naming
/// the contact, sample, channel and value. Such a value would stretch the
/// model's bin range and lower every other sample's resolution.
fn check_ranges(contacts: &mut Vec<ContactWindow>, channels: &crate::Channels, problems: &mut Vec<String>) {
    let ranges: Vec<Option<(f64, f64)>> = channels
        .columns
        .iter()
        .map(|c| match c.value {
            channels::JointValue::Position => feel_rig::Hand::joint_channel_range(&c.joint),
            _ => None,
        })
        .collect();
    if ranges.iter().all(Option::is_none) {
        return;
    }
    contacts.retain(|contact| {
        for (row, values) in contact.matrix.rows().enumerate() {
            for ((value, range), source) in values.iter().zip(&ranges).zip(&channels.columns) {
                let Some((lower, upper)) = *range else { continue };
                let margin = (upper - lower) * RANGE_MARGIN;
                if *value < lower - margin || *value > upper + margin {
                    problems.push(format!(
                        "contact {} (location {}), sample {row}: channel {} ({} of {}) reads {value}, outside \
                         its travel {lower:.4}…{upper:.4}; dropped",
                        contact.contact_index, contact.location, source.name, source.joint, source.topic
                    ));
                    return false;
                }
            }
        }
        true
    });
}

/// Drops the contacts whose hold window holds a joint state that could not
/// be read (its matrix would be cut around the gap), naming each.
fn drop_contacts_with_holes(
    contacts: &mut Vec<ContactWindow>,
    holes: &[(u64, String)],
    problems: &mut Vec<String>,
) {
    if holes.is_empty() {
        return;
    }
    contacts.retain(|c| {
        let inside: Vec<&(u64, String)> =
            holes.iter().filter(|(t, _)| (c.start_nanos..=c.end_nanos).contains(t)).collect();
        if let Some((t, reason)) = inside.first() {
            let what = match inside.len() {
                1 => "a joint state".to_owned(),
                n => format!("{n} joint states"),
            };
            problems.push(format!(
                "contact {} (location {}): {what} in its hold could not be read (at log time {t} ns: {reason}); dropped",
                c.contact_index, c.location,
            ));
        }
        inside.is_empty()
    });
}

/// Pairs start and end markers and cuts each hold window out of the series.
fn segment_contacts(
    path: &Path,
    meta: &SessionMeta,
    series: &[(String, JointSeries)],
    markers: &[Contact],
    problems: &mut Vec<String>,
) -> Result<Vec<ContactWindow>, LogError> {
    let mut contacts = Vec::new();
    if markers.is_empty() {
        return Ok(contacts);
    }
    let columns = channels::Columns::find(&meta.channels, series).map_err(|missing| LogError::Channel {
        path: path.into(),
        reason: missing.reason(),
        topic: missing.topic,
    })?;
    let mut open: Option<&Contact> = None;
    for marker in markers {
        let name = format!("contact {} (location {})", marker.contact_index, marker.location_index);
        match (marker.phase, open) {
            (Contact::PHASE_START, None) => open = Some(marker),
            (Contact::PHASE_START, Some(previous)) => {
                problems
                    .push(format!("contact {}: started but never ended; dropped", previous.contact_index));
                open = Some(marker);
            }
            (Contact::PHASE_END, Some(start))
                if start.contact_index == marker.contact_index
                    && start.location_index != marker.location_index =>
            {
                open = None;
                problems.push(format!(
                    "contact {}: starts at location {} but ends at location {}; dropped",
                    marker.contact_index, start.location_index, marker.location_index
                ));
            }
            (Contact::PHASE_END, Some(start)) if start.contact_index == marker.contact_index => {
                open = None;
                match cut_window(meta, &columns, start, marker) {
                    Ok(window) => contacts.push(window),
                    Err(reason) => problems.push(format!("{name}: {reason}; dropped")),
                }
            }
            (Contact::PHASE_END, _) => {
                problems.push(format!("{name}: ends without having started; ignored"));
            }
            (phase, _) => problems.push(format!("{name}: unknown phase {phase}; ignored")),
        }
    }
    if let Some(start) = open {
        problems.push(format!(
            "contact {} (location {}): the recording stops during its hold window; dropped",
            start.contact_index, start.location_index
        ));
    }
    Ok(contacts)
}

fn cut_window(
    meta: &SessionMeta,
    columns: &channels::Columns<'_>,
    start: &Contact,
    end: &Contact,
) -> Result<ContactWindow, String> {
    let start_nanos = start.header.stamp.to_nanos().ok_or("negative start stamp")?;
    let end_nanos = end.header.stamp.to_nanos().ok_or("negative end stamp")?;
    let location = usize::from(start.location_index);
    let cut = columns.cut(start_nanos, end_nanos, meta.protocol.samples_per_contact, meta.hold_rows)?;
    if location >= meta.protocol.locations {
        return Err(format!("location is outside 0..{}", meta.protocol.locations));
    }
    let mut finger_stop = [FingerStop::ForceThreshold; FINGERS];
    for (stop, &code) in finger_stop.iter_mut().zip(&start.finger_stop) {
        *stop = FingerStop::from_code(code).ok_or_else(|| format!("unknown finger stop code {code}"))?;
    }
    Ok(ContactWindow {
        contact_index: start.contact_index,
        location,
        wrist_yaw_rad: start.wrist_yaw_rad,
        start_nanos,
        end_nanos,
        finger_stop,
        matrix: cut.matrix,
        stamps_nanos: cut.stamps_nanos,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The joint-state channels of a recording, decoded as a read decodes them.
    fn channels(bytes: &[u8]) -> Vec<(String, Decoded)> {
        let mut gathered = Gathered::default();
        scan::scan(bytes, &mut |m| gathered.visit(m)).unwrap();
        gathered.joint_states
    }

    fn recording(object: &str, session: u32) -> Vec<u8> {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("../../recordings/{object}/session-{session:02}.mcap"));
        std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    }

    #[test]
    fn a_whole_channel_is_its_series_built_message_by_message() {
        for (object, session) in [("ball1", 1), ("ball2", 4), ("box1", 7), ("triangle", 10)] {
            let bytes = recording(object, session);
            let fast = channels(&bytes);
            assert_eq!(fast.len(), 2, "{object} {session}: the hand's and the table's channels");
            for ((topic, mut fast), (_, mut slow)) in fast.into_iter().zip(channels(&bytes)) {
                assert!(!fast.spilled && fast.messages.is_empty(), "{topic}: every message in line");
                slow.spill(0);
                assert_eq!(slow.messages.len(), fast.line.stamps.len(), "{topic}");
                let whole = whole_channel(&mut fast).unwrap_or_else(|| panic!("{topic}: read whole"));
                let (series, bad) = series_by_message(&topic, &slow);
                assert!(bad.is_empty(), "{topic}: {bad:?}");
                assert!(whole.len() > 1000, "{topic}: {} samples", whole.len());
                assert_eq!(whole, series, "{object} {session} {topic}");
            }
        }
    }

    /// A recording's joint-state channels, read as a read reads them and
    /// with every message decided one by one; each message of the hand's
    /// channel passed first through `spoil` (its index among them, the
    /// stamp of the one before it as recorded, or zero, and its bytes).
    fn read_both_ways(
        bytes: &[u8],
        spoil: &dyn Fn(usize, crate::msgs::Time, &mut Vec<u8>),
    ) -> Vec<(String, Decoded, Decoded)> {
        let mut gathered = Gathered::default();
        let mut by_message: Vec<(String, Decoded)> = Vec::new();
        let (mut hand, mut before) = (0, crate::msgs::Time { sec: 0, nanosec: 0 });
        scan::scan(bytes, &mut |m| {
            let mut data = m.data.to_vec();
            if m.channel.topic == HAND_TOPIC {
                let stamp = JointStateView::read(&data).unwrap().stamp;
                spoil(hand, before, &mut data);
                (hand, before) = (hand + 1, stamp);
            }
            let m = scan::MessageRef { data: &data, ..m };
            if m.channel.schema_name == JOINT_STATE_TYPE {
                let topic = &m.channel.topic;
                let slot = by_message.iter().position(|(t, _)| t == topic).unwrap_or_else(|| {
                    by_message.push((topic.clone(), Decoded { spilled: true, ..Decoded::default() }));
                    by_message.len() - 1
                });
                by_message[slot].1.push(topic, &m);
            }
            gathered.visit(m)
        })
        .unwrap();
        gathered
            .joint_states
            .into_iter()
            .zip(by_message)
            .map(|((topic, fast), (_, slow))| (topic, fast, slow))
            .collect()
    }

    /// The message `bytes` encodes, changed by `change` and encoded again.
    fn reencoded(bytes: &mut Vec<u8>, change: impl FnOnce(&mut crate::msgs::JointState)) {
        use crate::msgs::{Header, JointState, encode};
        let view = JointStateView::read(bytes).unwrap();
        let mut state = JointState {
            header: Header { stamp: view.stamp, frame_id: view.frame_id.to_owned() },
            name: view.names.iter().map(str::to_owned).collect(),
            position: view.position.iter().collect(),
            velocity: view.velocity.iter().collect(),
            effort: view.effort.iter().collect(),
        };
        change(&mut state);
        *bytes = encode(&state).unwrap();
    }

    #[test]
    fn messages_out_of_line_make_the_series_a_read_message_by_message_makes() {
        use crate::msgs::Time;
        // The spoilt message's bytes, and the stamp of the one before it.
        type Spoil = fn(&mut Vec<u8>, Time);
        let spoils: [(&str, Spoil, bool); 10] = [
            ("nothing", |_, _| {}, false),
            ("another frame id", |b, _| reencoded(b, |s| s.header.frame_id = "elsewhere".into()), false),
            (
                "a stamp back at zero",
                |b, _| reencoded(b, |s| s.header.stamp = Time { sec: 0, nanosec: 0 }),
                true,
            ),
            ("the stamp before repeated", |b, before| reencoded(b, |s| s.header.stamp = before), true),
            ("a negative stamp", |b, _| reencoded(b, |s| s.header.stamp.sec = -1), true),
            ("another joint's name", |b, _| reencoded(b, |s| s.name[0].push('x')), true),
            ("no efforts", |b, _| reencoded(b, |s| s.effort.clear()), true),
            ("a position more", |b, _| reencoded(b, |s| s.position.push(0.5)), true),
            ("cut short", |b, _| b.truncate(b.len() - 9), true),
            ("a big-endian header", |b, _| b[1] = 0, true),
        ];
        let bytes = recording("box2", 3);
        for (what, spoil, spills) in spoils {
            for at in [0, 1, 7, 4000] {
                let both = read_both_ways(&bytes, &|i, before, b| {
                    if i == at {
                        spoil(b, before)
                    }
                });
                assert_eq!(both.len(), 2);
                // A first message stamped zero (the stamp "before" the
                // first is zero) is still before the next.
                let first_at_zero =
                    at == 0 && matches!(what, "a stamp back at zero" | "the stamp before repeated");
                for (topic, mut fast, mut slow) in both {
                    let spoilt = spills && topic == HAND_TOPIC && !first_at_zero;
                    assert_eq!(fast.spilled, spoilt, "{what} at {at}: {topic}");
                    let (fast, slow) = (series_of(&topic, &mut fast), series_of(&topic, &mut slow));
                    assert!(fast.0.len() > 4000, "{what} at {at}: {topic}");
                    assert_eq!(fast, slow, "{what} at {at}: {topic}");
                    assert_eq!(fast.1.len(), usize::from(spoilt), "{what} at {at}: {topic}");
                }
            }
        }
    }
}
