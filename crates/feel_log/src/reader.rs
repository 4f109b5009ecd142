//! Reads a feel recording back: metadata, joint-state series and the contacts
//! segmented from their hold windows. A file whose recorder was killed is read
//! up to the last complete chunk, and what was lost is said.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use feel_perception::Matrix;
use feel_rig::{FINGERS, FingerStop};

use crate::cdr_read::{self, JointStateView};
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
    pub fn push(&mut self, stamp_nanos: u64, state: &JointStateView) -> Result<(), String> {
        if self.stamps_nanos.is_empty() {
            if !state.names.all_utf8() {
                return Err(format!("a joint name at stamp {stamp_nanos} is not UTF-8"));
            }
            let names: Vec<String> = state.names.iter().map(str::to_owned).collect();
            if let Some(twice) = names.iter().enumerate().find(|(i, n)| names[..*i].contains(n)) {
                return Err(format!("joint '{}' is named twice at stamp {stamp_nanos}", twice.1));
            }
            self.names = names;
            self.encoded_names = state.names.raw().to_vec();
        } else if state.names.raw() != self.encoded_names.as_slice() && !state.names.equals(&self.names) {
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
        self.positions.extend(state.position.iter());
        self.efforts.extend(state.effort.iter());
        Ok(())
    }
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
        // Every joint-state channel, by topic, with the first reason it could
        // not be read; which of them carry the matrix the metadata says.
        let mut joint_states: Vec<(String, JointSeries, Option<String>)> = Vec::new();
        let mut markers: Vec<Contact> = Vec::new();
        let mut decisions: Vec<Decision> = Vec::new();
        // What each channel is, worked out at its first message.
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
        let mut kinds: Vec<Option<(Kind, usize)>> = Vec::new();
        let mut stats: Vec<(String, TopicStats)> = Vec::new();
        let mut visit = |message: scan::MessageRef| -> Result<(), String> {
            let channel = message.channel;
            let id = usize::from(channel.id);
            if kinds.len() <= id {
                kinds.resize(id + 1, None);
            }
            let (kind, slot) = match kinds[id] {
                Some(known) => known,
                None => {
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
                    if kind != Kind::Other
                        && (channel.schema_name != expected_type || channel.message_encoding != "cdr")
                    {
                        return Err(format!(
                            "channel {topic}: expected {expected_type} in cdr, found {:?} in {:?}",
                            channel.schema_name, channel.message_encoding
                        ));
                    }
                    let kind = match kind {
                        Kind::Joints(_) => {
                            Kind::Joints(match joint_states.iter().position(|(t, _, _)| t == topic) {
                                Some(j) => j,
                                None => {
                                    joint_states.push((topic.to_owned(), JointSeries::default(), None));
                                    joint_states.len() - 1
                                }
                            })
                        }
                        other => other,
                    };
                    let slot = match stats.iter().position(|(t, _)| t == topic) {
                        Some(slot) => slot,
                        None => {
                            let t = message.log_time;
                            stats.push((
                                topic.to_owned(),
                                TopicStats {
                                    message_type: channel.schema_name.clone(),
                                    messages: 0,
                                    first_nanos: t,
                                    last_nanos: t,
                                },
                            ));
                            stats.len() - 1
                        }
                    };
                    kinds[id] = Some((kind, slot));
                    (kind, slot)
                }
            };
            let entry = &mut stats[slot].1;
            entry.messages += 1;
            entry.first_nanos = entry.first_nanos.min(message.log_time);
            entry.last_nanos = entry.last_nanos.max(message.log_time);
            let in_channel = |reason: String| format!("channel {}: {reason}", channel.topic);
            let undecodable =
                |e: String| in_channel(format!("message {} does not decode: {e}", message.sequence));
            match kind {
                Kind::Joints(j) => {
                    let (_, series, failed) = &mut joint_states[j];
                    if failed.is_some() {
                        return Ok(());
                    }
                    let pushed = JointStateView::read(message.data).map_err(undecodable).and_then(|state| {
                        let stamp = state.stamp.to_nanos().ok_or_else(|| {
                            in_channel(format!("message {} has a negative stamp", message.sequence))
                        })?;
                        series.push(stamp, &state).map_err(in_channel)
                    });
                    // Whether this channel matters is known once the metadata is.
                    if let Err(reason) = pushed {
                        *failed = Some(reason);
                    }
                    Ok(())
                }
                Kind::Scene | Kind::Other => Ok(()),
                Kind::Contact => {
                    markers.push(cdr_read::read_contact(message.data).map_err(undecodable)?);
                    Ok(())
                }
                Kind::Decision => {
                    decisions.push(cdr_read::read_decision(message.data).map_err(undecodable)?);
                    Ok(())
                }
            }
        };
        let scanned = scan::scan(bytes, &mut visit).map_err(|e| match e {
            ScanError::NotMcap(reason) => LogError::NotMcap { path: path.into(), reason },
            ScanError::Visit(reason) => LogError::Content { path: path.into(), reason },
        })?;
        let topics: BTreeMap<String, TopicStats> = stats.into_iter().collect();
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
            [one] => SessionMeta::from_map(&one.map).map_err(not_feel)?,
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

        let mut problems = Vec::new();
        let mut notes = Vec::new();
        let finished = scanned.ending == Ending::Finished;
        if !finished {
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
        // The channels the matrix is read from must have been readable.
        let channel_topics = meta.channels.topics();
        for (topic, _, failed) in &joint_states {
            if let Some(reason) = failed
                && (channel_topics.contains(&topic.as_str()) || topic == HAND_TOPIC || topic == TABLE_TOPIC)
            {
                return Err(LogError::Content { path: path.into(), reason: reason.clone() });
            }
        }
        let mut series: Vec<(String, JointSeries)> = joint_states
            .into_iter()
            .filter(|(topic, _, _)| channel_topics.contains(&topic.as_str()))
            .map(|(topic, series, _)| (topic, series))
            .collect();
        if markers.is_empty() && series.iter().any(|(_, s)| !s.is_empty()) {
            problems.push(format!(
                "the file has joint states but no {CONTACT_TOPIC} markers: no contact can be cut from it"
            ));
        }
        let mut contacts = segment_contacts(path, &meta, &series, &markers, &mut problems)?;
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
        let hand = take(&hand_topic);
        let table = take(&table_topic);
        for damage in &scanned.damage {
            problems.push(format!("{}: {}", describe_damage(damage), lost_contacts(damage, &contacts)));
        }
        drop_duplicate_contacts(&mut contacts, &mut problems);
        check_finite(&contacts, &mut problems);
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
fn check_finite(contacts: &[ContactWindow], problems: &mut Vec<String>) {
    for c in contacts {
        let bad = c.matrix.values().iter().filter(|v| !v.is_finite()).count();
        if bad > 0 {
            problems.push(format!(
                "contact {} (location {}): {bad} of its matrix values are NaN or infinite",
                c.contact_index, c.location
            ));
        }
    }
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
    })
}
