//! Reads a feel recording back: metadata, joint-state series and the contacts
//! segmented from their hold windows. A file whose recorder was killed is read
//! up to the last complete chunk, and what was lost is said.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use enumset::enum_set;
use feel_rig::{FINGERS, FingerStop};
use mcap::read::Options as ReadOption;
use mcap::records::Record;

use crate::msgs::{self, Contact, Decision, JointState};
use crate::{
    CONTACT_TOPIC, CONTACT_TYPE, HAND_TOPIC, JOINT_STATE_TYPE, LogError, MATRIX_COLUMNS, SESSION_METADATA,
    SessionMeta, TABLE_TOPIC,
};
use crate::{DECISION_TOPIC, DECISION_TYPE};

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

    /// Index of a joint by name.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Position of joint `joint` in sample `sample`.
    pub fn position(&self, sample: usize, joint: usize) -> f64 {
        self.positions[sample * self.names.len() + joint]
    }

    /// Index of the sample stamped exactly `stamp_nanos`.
    pub fn at(&self, stamp_nanos: u64) -> Option<usize> {
        self.stamps_nanos.binary_search(&stamp_nanos).ok()
    }

    fn push(&mut self, stamp_nanos: u64, state: JointState) -> Result<(), String> {
        if self.names.is_empty() {
            self.names = state.name;
        } else if state.name != self.names {
            return Err(format!("joint names changed at stamp {stamp_nanos}"));
        }
        let joints = self.names.len();
        if state.position.len() != joints {
            return Err(format!(
                "{} positions for {joints} joints at stamp {stamp_nanos}",
                state.position.len()
            ));
        }
        if !state.effort.is_empty() && state.effort.len() != joints {
            return Err(format!("{} efforts for {joints} joints at stamp {stamp_nanos}", state.effort.len()));
        }
        if self.stamps_nanos.last().is_some_and(|&last| last >= stamp_nanos) {
            return Err(format!("stamp {stamp_nanos} is not after the previous sample"));
        }
        if self.efforts.len() != self.positions.len() && !state.effort.is_empty() {
            return Err(format!("efforts appear at stamp {stamp_nanos} after samples without"));
        }
        if state.effort.is_empty() && !self.efforts.is_empty() {
            return Err(format!("efforts missing at stamp {stamp_nanos}"));
        }
        self.stamps_nanos.push(stamp_nanos);
        self.positions.extend(state.position);
        self.efforts.extend(state.effort);
        Ok(())
    }
}

/// One contact segmented from the log: its hold window and the paper's
/// `samples × 5` matrix (finger 1, finger 2, finger 3, spread, wrist yaw).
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
    /// One row per hold sample, columns as [`MATRIX_COLUMNS`].
    pub matrix: Vec<[f64; 5]>,
}

/// Count and time span of one channel's messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicStats {
    /// Messages read.
    pub messages: u64,
    /// First log time, ns.
    pub first_nanos: u64,
    /// Last log time, ns.
    pub last_nanos: u64,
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
    /// `/hand/joint_states`.
    pub hand: JointSeries,
    /// `/table/joint_states`.
    pub table: JointSeries,
    /// Decisions of a live exploration, in order (empty for plain recordings).
    pub decisions: Vec<Decision>,
    /// Message counts per topic.
    pub topics: BTreeMap<String, TopicStats>,
    /// True if the file ends with its summary and footer (it was finished).
    pub finished: bool,
    /// Everything wrong with the file that did not stop it being read.
    pub problems: Vec<String>,
}

impl Recording {
    /// Reads the recording at `path`.
    pub fn open(path: &Path) -> Result<Recording, LogError> {
        let bytes = std::fs::read(path).map_err(|source| LogError::Io { path: path.into(), source })?;
        Recording::from_bytes(path, &bytes)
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

    /// Reads a recording from its bytes; `path` names it in messages.
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Recording, LogError> {
        let not_mcap = |reason: String| LogError::NotMcap { path: path.into(), reason };
        if bytes.len() < mcap::MAGIC.len() || &bytes[..mcap::MAGIC.len()] != mcap::MAGIC {
            return Err(not_mcap(if bytes.is_empty() {
                "the file is empty".into()
            } else {
                "it does not start with the MCAP magic bytes".into()
            }));
        }
        let mut problems = Vec::new();
        let finished = matches!(mcap::read::Summary::read(bytes), Ok(Some(_)));
        if !finished {
            problems.push(
                "the file has no summary: the recorder stopped before finishing it; \
                 everything up to the last complete chunk was read"
                    .to_owned(),
            );
        }
        let meta = read_meta(path, bytes)?;

        let mut hand = JointSeries::default();
        let mut table = JointSeries::default();
        let mut markers: Vec<Contact> = Vec::new();
        let mut decisions: Vec<Decision> = Vec::new();
        let mut topics: BTreeMap<String, TopicStats> = BTreeMap::new();
        let stream = mcap::MessageStream::new_with_options(bytes, enum_set!(ReadOption::IgnoreEndMagic))
            .map_err(|e| not_mcap(e.to_string()))?;
        for message in stream {
            let message = match message {
                Ok(m) => m,
                Err(e) => {
                    problems.push(format!("reading stopped early: {e}"));
                    break;
                }
            };
            let topic = message.channel.topic.as_str();
            let channel_error =
                |reason: String| LogError::Channel { path: path.into(), topic: topic.to_owned(), reason };
            let expected_type = match topic {
                HAND_TOPIC | TABLE_TOPIC => JOINT_STATE_TYPE,
                CONTACT_TOPIC => CONTACT_TYPE,
                DECISION_TOPIC => DECISION_TYPE,
                _ => "",
            };
            if !expected_type.is_empty() {
                let schema = message.channel.schema.as_ref().map(|s| s.name.as_str()).unwrap_or("");
                if schema != expected_type || message.channel.message_encoding != "cdr" {
                    return Err(channel_error(format!(
                        "expected {expected_type} in cdr, found {schema:?} in {:?}",
                        message.channel.message_encoding
                    )));
                }
            }
            let stats = topics.entry(topic.to_owned()).or_insert(TopicStats {
                messages: 0,
                first_nanos: message.log_time,
                last_nanos: message.log_time,
            });
            stats.messages += 1;
            stats.first_nanos = stats.first_nanos.min(message.log_time);
            stats.last_nanos = stats.last_nanos.max(message.log_time);
            match topic {
                HAND_TOPIC | TABLE_TOPIC => {
                    let state: JointState = msgs::decode(&message.data).map_err(|e| {
                        channel_error(format!("message {} does not decode: {e}", message.sequence))
                    })?;
                    let stamp = state.header.stamp.to_nanos().ok_or_else(|| {
                        channel_error(format!("message {} has a negative stamp", message.sequence))
                    })?;
                    let series = if topic == HAND_TOPIC { &mut hand } else { &mut table };
                    series.push(stamp, state).map_err(channel_error)?;
                }
                CONTACT_TOPIC => {
                    let contact: Contact = msgs::decode(&message.data).map_err(|e| {
                        channel_error(format!("message {} does not decode: {e}", message.sequence))
                    })?;
                    markers.push(contact);
                }
                DECISION_TOPIC => {
                    let decision: Decision = msgs::decode(&message.data).map_err(|e| {
                        channel_error(format!("message {} does not decode: {e}", message.sequence))
                    })?;
                    decisions.push(decision);
                }
                _ => {}
            }
        }
        let contacts = segment_contacts(path, &meta, &hand, &table, &markers, &mut problems)?;
        Ok(Recording {
            path: path.into(),
            meta,
            contacts,
            hand,
            table,
            decisions,
            topics,
            finished,
            problems,
        })
    }
}

fn read_meta(path: &Path, bytes: &[u8]) -> Result<SessionMeta, LogError> {
    let not_feel = |reason: String| LogError::NotFeel { path: path.into(), reason };
    let records = mcap::read::LinearReader::new_with_options(bytes, enum_set!(ReadOption::IgnoreEndMagic))
        .map_err(|e| LogError::NotMcap { path: path.into(), reason: e.to_string() })?;
    for record in records {
        match record {
            Ok(Record::Metadata(m)) if m.name == SESSION_METADATA => {
                return SessionMeta::from_map(&m.metadata).map_err(not_feel);
            }
            Ok(_) => {}
            Err(e) => {
                return Err(not_feel(format!("no '{SESSION_METADATA}' metadata before the file ends ({e})")));
            }
        }
    }
    Err(not_feel(format!("no '{SESSION_METADATA}' metadata record")))
}

/// Pairs start and end markers and cuts each hold window out of the series.
fn segment_contacts(
    path: &Path,
    meta: &SessionMeta,
    hand: &JointSeries,
    table: &JointSeries,
    markers: &[Contact],
    problems: &mut Vec<String>,
) -> Result<Vec<ContactWindow>, LogError> {
    let column = |series: &JointSeries, topic: &str, name: &str| {
        series.joint(name).ok_or_else(|| LogError::Channel {
            path: path.into(),
            topic: topic.into(),
            reason: format!("has no joint '{name}'"),
        })
    };
    let mut contacts = Vec::new();
    if markers.is_empty() {
        return Ok(contacts);
    }
    let hand_columns = [
        column(hand, HAND_TOPIC, MATRIX_COLUMNS[0])?,
        column(hand, HAND_TOPIC, MATRIX_COLUMNS[1])?,
        column(hand, HAND_TOPIC, MATRIX_COLUMNS[2])?,
        column(hand, HAND_TOPIC, MATRIX_COLUMNS[3])?,
    ];
    let yaw_column = column(table, TABLE_TOPIC, MATRIX_COLUMNS[4])?;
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
            (Contact::PHASE_END, Some(start)) if start.contact_index == marker.contact_index => {
                open = None;
                match cut_window(meta, hand, table, hand_columns, yaw_column, start, marker) {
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
    hand: &JointSeries,
    table: &JointSeries,
    hand_columns: [usize; 4],
    yaw_column: usize,
    start: &Contact,
    end: &Contact,
) -> Result<ContactWindow, String> {
    let start_nanos = start.header.stamp.to_nanos().ok_or("negative start stamp")?;
    let end_nanos = end.header.stamp.to_nanos().ok_or("negative end stamp")?;
    let first = hand.stamps_nanos.partition_point(|&s| s < start_nanos);
    let last = hand.stamps_nanos.partition_point(|&s| s <= end_nanos);
    let samples = last.saturating_sub(first);
    if samples != meta.protocol.samples_per_contact {
        return Err(format!(
            "hold window has {samples} hand samples, expected {}",
            meta.protocol.samples_per_contact
        ));
    }
    let location = usize::from(start.location_index);
    if location >= meta.protocol.locations {
        return Err(format!("location is outside 0..{}", meta.protocol.locations));
    }
    let mut finger_stop = [FingerStop::ForceThreshold; FINGERS];
    for (stop, &code) in finger_stop.iter_mut().zip(&start.finger_stop) {
        *stop = FingerStop::from_code(code).ok_or_else(|| format!("unknown finger stop code {code}"))?;
    }
    let mut matrix = Vec::with_capacity(samples);
    for i in first..last {
        let stamp = hand.stamps_nanos[i];
        let t = table.at(stamp).ok_or_else(|| format!("no {TABLE_TOPIC} sample at stamp {stamp}"))?;
        matrix.push([
            hand.position(i, hand_columns[0]),
            hand.position(i, hand_columns[1]),
            hand.position(i, hand_columns[2]),
            hand.position(i, hand_columns[3]),
            table.position(t, yaw_column),
        ]);
    }
    Ok(ContactWindow {
        contact_index: start.contact_index,
        location,
        wrist_yaw_rad: start.wrist_yaw_rad,
        start_nanos,
        end_nanos,
        finger_stop,
        matrix,
    })
}
