//! The document `feel info --json` prints: a list with one object per file,
//! a feel recording ([`RecordingInfo`]), any other bag ([`BagInfo`]) or a
//! file that could not be read ([`Unreadable`]).
//!
//! Keys come in alphabetical order at every level.

use std::collections::BTreeMap;

use feel_log::{Recording, TopicStats};
use serde::Serialize;

use crate::live::LiveKeys;

/// One file of the list.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum InfoEntry {
    /// A feel recording.
    Recording(Box<RecordingInfo>),
    /// Another rosbag2 bag.
    Bag(BagInfo),
    /// A file that could not be read.
    Unreadable(Unreadable),
}

/// The list, as printed.
pub fn document(entries: &[InfoEntry]) -> String {
    serde_json::to_string(entries).expect("info entries are plain data")
}

/// A file that could not be read, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Unreadable {
    /// Why.
    pub error: String,
    /// The file, as given.
    pub path: String,
}

/// A feel recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordingInfo {
    /// Messages per topic.
    pub channels: BTreeMap<String, u64>,
    /// Its complete contacts.
    pub contacts: Vec<ContactInfo>,
    /// Locations its contacts touch.
    pub distinct_locations: usize,
    /// Its span, ns.
    pub duration_nanos: u64,
    /// Its last message, UTC.
    pub end_utc: String,
    /// The feel that wrote it.
    pub feel_version: String,
    /// The file as a container.
    pub file: FileInfo,
    /// The file ends with its summary and footer.
    pub finished: bool,
    /// How a live session explored and what it decided; null otherwise.
    pub live: Option<LiveInfo>,
    /// What is unusual and cost nothing.
    pub notes: Vec<String>,
    /// The object.
    pub object: String,
    /// The file, as given.
    pub path: String,
    /// What is wrong with it that did not stop it being read.
    pub problems: Vec<String>,
    /// The rig's kind.
    pub rig: String,
    /// The rig's parameters.
    pub rig_params: BTreeMap<String, String>,
    /// The recording's seed.
    pub seed: u64,
    /// The session number.
    pub session: u32,
    /// Its first message, UTC.
    pub start_utc: String,
    /// Each topic's type, count and rate.
    pub topics: BTreeMap<String, TopicInfo>,
}

/// The file as a container.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FileInfo {
    /// Size, bytes.
    pub bytes: u64,
    /// Intact chunks.
    pub chunks: usize,
    /// Chunk compression formats.
    pub compression: Vec<String>,
    /// Damaged parts skipped.
    pub damaged: usize,
    /// The data section's CRC was verified.
    pub data_crc_verified: bool,
    /// The library that wrote it.
    pub library: String,
    /// The MCAP profile.
    pub profile: String,
}

/// One contact.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactInfo {
    /// Its index in the session.
    pub contact: u32,
    /// Its end, ns.
    pub end_nanos: u64,
    /// Why each finger stopped.
    pub finger_stop: Vec<String>,
    /// Its location.
    pub location: usize,
    /// Its samples × channels matrix, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub matrix: Option<Vec<Vec<f64>>>,
    /// Its start, ns.
    pub start_nanos: u64,
    /// The wrist's yaw, rad.
    pub wrist_yaw_rad: f64,
}

/// A live session: how it explored and what it decided.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LiveInfo {
    /// The last decision hit the contact cap.
    pub capped: bool,
    /// Contacts until it decided, if it did.
    pub contacts_to_decision: Option<u32>,
    /// The class it decided, if it did.
    pub decided_class: Option<String>,
    /// The model's BLAKE3.
    pub model_blake3: Option<String>,
    /// The perception.
    pub perception: String,
    /// The policy.
    pub policy: String,
    /// The reading.
    pub reading: String,
    /// The belief threshold.
    pub threshold: Option<f64>,
}

/// One topic of a recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TopicInfo {
    /// Messages.
    pub messages: u64,
    /// Mean rate, Hz (null for fewer than two messages).
    pub rate_hz: Option<f64>,
    /// Its message type.
    #[serde(rename = "type")]
    pub message_type: String,
}

/// A topic's mean rate: messages after the first over its span.
pub fn rate_hz(messages: u64, first_nanos: u64, last_nanos: u64) -> Option<f64> {
    let span = last_nanos.saturating_sub(first_nanos);
    (messages > 1 && span > 0).then(|| (messages - 1) as f64 / (span as f64 / 1e9))
}

/// How many locations a recording's contacts touch.
pub fn distinct_locations(recording: &Recording) -> usize {
    recording.contacts.iter().map(|c| c.location).collect::<std::collections::BTreeSet<_>>().len()
}

/// A recording topic's mean rate.
pub fn topic_rate(stats: &TopicStats) -> Option<f64> {
    rate_hz(stats.messages, stats.first_nanos, stats.last_nanos)
}

impl RecordingInfo {
    /// What `recording` holds; with `matrices`, every contact's matrix.
    pub fn of(recording: &Recording, matrices: bool) -> RecordingInfo {
        let meta = &recording.meta;
        let file = &recording.file;
        let contacts = recording
            .contacts
            .iter()
            .map(|c| ContactInfo {
                contact: c.contact_index,
                end_nanos: c.end_nanos,
                finger_stop: c.finger_stop.iter().map(|s| s.name().to_owned()).collect(),
                location: c.location,
                matrix: matrices.then(|| c.matrix.rows().map(<[f64]>::to_vec).collect()),
                start_nanos: c.start_nanos,
                wrist_yaw_rad: c.wrist_yaw_rad,
            })
            .collect();
        let topics = &recording.topics;
        RecordingInfo {
            channels: topics.iter().map(|(t, s)| (t.clone(), s.messages)).collect(),
            contacts,
            distinct_locations: distinct_locations(recording),
            duration_nanos: recording.duration_nanos(),
            end_utc: feel_log::utc_text(topics.values().map(|t| t.last_nanos).max().unwrap_or(0)),
            feel_version: meta.feel_version.clone(),
            file: FileInfo {
                bytes: file.bytes,
                chunks: file.chunks,
                compression: file.compression.clone(),
                damaged: file.damaged,
                data_crc_verified: file.data_crc_verified,
                library: file.library.clone(),
                profile: file.profile.clone(),
            },
            finished: recording.finished,
            live: LiveInfo::of(recording),
            notes: recording.notes.clone(),
            object: meta.object.clone(),
            path: recording.path.display().to_string(),
            problems: recording.problems.clone(),
            rig: meta.rig_kind.clone(),
            rig_params: meta.rig_params.clone(),
            seed: meta.seed,
            session: meta.session,
            start_utc: feel_log::utc_text(topics.values().map(|t| t.first_nanos).min().unwrap_or(0)),
            topics: topics
                .iter()
                .map(|(t, s)| {
                    let info = TopicInfo {
                        messages: s.messages,
                        rate_hz: topic_rate(s),
                        message_type: s.message_type.clone(),
                    };
                    (t.clone(), info)
                })
                .collect(),
        }
    }
}

impl LiveInfo {
    /// A live session's exploration and decision; None for other recordings.
    pub fn of(recording: &Recording) -> Option<LiveInfo> {
        let keys = LiveKeys::of(&recording.meta.extra)?;
        let last = recording.decisions.last();
        let decided = last.filter(|d| d.done);
        Some(LiveInfo {
            capped: last.is_some_and(|d| d.capped),
            contacts_to_decision: decided.map(|d| d.step),
            decided_class: decided.map(|d| d.decided_class.clone()),
            model_blake3: keys.model_blake3.map(str::to_owned),
            perception: keys.perception.to_owned(),
            policy: keys.policy.to_owned(),
            reading: keys.reading.to_owned(),
            threshold: keys.threshold.and_then(|t| t.parse::<f64>().ok()),
        })
    }
}

/// A rosbag2 bag that is not a feel recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BagInfo {
    /// The bag as a whole.
    pub bag: BagFileInfo,
    /// A starting point to import it, if it has a joint-state topic.
    pub import_command: Option<String>,
    /// The bag, as given.
    pub path: String,
    /// Parts that could not be read.
    pub problems: Vec<String>,
    /// Each topic.
    pub topics: BTreeMap<String, BagTopicInfo>,
}

/// A bag as a whole.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BagFileInfo {
    /// Size of its storage files, bytes.
    pub bytes: u64,
    /// From its first message to its last, ns.
    pub duration_nanos: u64,
    /// Its last message, UTC.
    pub end_utc: String,
    /// Its storage files.
    pub files: usize,
    /// Messages.
    pub messages: u64,
    /// Its first message, UTC.
    pub start_utc: String,
    /// `mcap` or `sqlite3`.
    pub storage: String,
}

/// One topic of a bag.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BagTopicInfo {
    /// A joint-state topic's joint names.
    pub joints: Option<Vec<String>>,
    /// Messages.
    pub messages: u64,
    /// Mean rate, Hz.
    pub rate_hz: Option<f64>,
    /// Its message type.
    #[serde(rename = "type")]
    pub message_type: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_alphabetical_and_missing_values_null() {
        let bag = InfoEntry::Bag(BagInfo {
            bag: BagFileInfo {
                bytes: 10,
                duration_nanos: 2,
                end_utc: "b".into(),
                files: 1,
                messages: 3,
                start_utc: "a".into(),
                storage: "mcap".into(),
            },
            import_command: None,
            path: "x".into(),
            problems: vec![],
            topics: BTreeMap::from([(
                "/t".to_owned(),
                BagTopicInfo { joints: None, messages: 1, rate_hz: None, message_type: "m".into() },
            )]),
        });
        let gone = InfoEntry::Unreadable(Unreadable { error: "e".into(), path: "p".into() });
        assert_eq!(
            document(&[bag, gone]),
            r#"[{"bag":{"bytes":10,"duration_nanos":2,"end_utc":"b","files":1,"messages":3,"start_utc":"a","storage":"mcap"},"import_command":null,"path":"x","problems":[],"topics":{"/t":{"joints":null,"messages":1,"rate_hz":null,"type":"m"}}},{"error":"e","path":"p"}]"#
        );
        assert_eq!(rate_hz(3, 0, 1_000_000_000), Some(2.0));
        assert_eq!(rate_hz(1, 0, 1_000_000_000), None);
    }
}
