//! Writes one session to one MCAP file, flushing a chunk after every contact
//! so that a recorder killed mid-session loses at most the contact in
//! progress.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use feel_rig::{ContactRun, RigSample};

use crate::msgs::{self, Contact, Decision, Header, JointState, Time};
use crate::{
    CONTACT_TOPIC, CONTACT_TYPE, HAND_TOPIC, JOINT_STATE_TYPE, LogError, SESSION_METADATA, SessionMeta,
    TABLE_TOPIC, schema,
};
use crate::{DECISION_TOPIC, DECISION_TYPE};

/// Options of the MCAP writer.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WriterOptions {
    /// zstd level of the chunks (0: zstd's default).
    pub compression_level: u32,
}

/// Writes a feel session: `/hand/joint_states`, `/table/joint_states`,
/// `/feel/contact` and the `feel.session` metadata record.
pub struct SessionWriter<W: Write + Seek> {
    path: PathBuf,
    mcap: mcap::Writer<W>,
    channels: [u16; 3],
    sequences: [u32; 4],
    /// Added on the first decision, so plain recordings have no such channel.
    decision_channel: Option<u16>,
}

const HAND: usize = 0;
const TABLE: usize = 1;
const CONTACT: usize = 2;
const DECISION: usize = 3;

impl SessionWriter<BufWriter<File>> {
    /// Creates `path` (replacing any file there) and writes the header and
    /// session metadata. The file stays locked while it is written: a second
    /// writer of the same path is refused rather than mixed in.
    pub fn create(path: &Path, meta: &SessionMeta, options: WriterOptions) -> Result<Self, LogError> {
        let io = |source| LogError::Io { path: path.into(), source };
        let file = File::options().write(true).create(true).truncate(false).open(path).map_err(io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(io(std::io::Error::new(
                    std::io::ErrorKind::ResourceBusy,
                    "another process is writing this recording",
                )));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
        }
        file.set_len(0).map_err(io)?;
        SessionWriter::new(BufWriter::new(file), path, meta, options)
    }
}

impl<W: Write + Seek> SessionWriter<W> {
    /// Starts a session on `sink`; `path` names it in errors.
    pub fn new(sink: W, path: &Path, meta: &SessionMeta, options: WriterOptions) -> Result<Self, LogError> {
        let path = path.to_path_buf();
        let fail = |source| LogError::Write { path: path.clone(), source };
        let mut mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .library("feel")
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(options.compression_level)
            // One zstd worker per CPU would make the bytes depend on the machine.
            .compression_threads(0)
            .create(sink)
            .map_err(fail)?;
        // Metadata first, outside any chunk, so a killed recorder still leaves
        // the ground truth in the file.
        mcap.write_metadata(&mcap::records::Metadata {
            name: SESSION_METADATA.into(),
            metadata: meta.to_map(),
        })
        .map_err(fail)?;
        let mut schema_id = |type_name: &str| -> Result<u16, LogError> {
            let text = schema::ros2msg_schema(type_name).ok_or_else(|| LogError::Channel {
                path: path.clone(),
                topic: type_name.into(),
                reason: "no embedded definition".into(),
            })?;
            mcap.add_schema(type_name, "ros2msg", text.as_bytes()).map_err(fail)
        };
        let joint_state = schema_id(JOINT_STATE_TYPE)?;
        let contact = schema_id(CONTACT_TYPE)?;
        let none = BTreeMap::new();
        let channels = [
            mcap.add_channel(joint_state, HAND_TOPIC, "cdr", &none).map_err(fail)?,
            mcap.add_channel(joint_state, TABLE_TOPIC, "cdr", &none).map_err(fail)?,
            mcap.add_channel(contact, CONTACT_TOPIC, "cdr", &none).map_err(fail)?,
        ];
        // The declarations get a chunk of their own, so that a damaged
        // contact chunk never takes them (and every later message) with it.
        mcap.flush().map_err(fail)?;
        Ok(SessionWriter { path, mcap, channels, sequences: [0; 4], decision_channel: None })
    }

    fn write(&mut self, channel: usize, stamp_nanos: u64, bytes: &[u8]) -> Result<(), LogError> {
        let channel_id = match channel {
            DECISION => self.decision_channel.unwrap_or_default(),
            _ => self.channels[channel],
        };
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequences[channel],
            log_time: stamp_nanos,
            publish_time: stamp_nanos,
        };
        self.sequences[channel] += 1;
        self.mcap
            .write_to_known_channel(&header, bytes)
            .map_err(|source| LogError::Write { path: self.path.clone(), source })
    }

    /// Writes one sample of the hand and of the table.
    pub fn write_sample(&mut self, sample: &RigSample) -> Result<(), LogError> {
        let (hand, table) = msgs::joint_states(sample);
        let encode = |m: &JointState| {
            msgs::encode(m).map_err(|source| LogError::Encode { type_name: JOINT_STATE_TYPE, source })
        };
        let (hand, table) = (encode(&hand)?, encode(&table)?);
        self.write(HAND, sample.stamp_nanos, &hand)?;
        self.write(TABLE, sample.stamp_nanos, &table)
    }

    fn write_marker(
        &mut self,
        run: &ContactRun,
        contact_index: u32,
        phase: u8,
        stamp_nanos: u64,
    ) -> Result<(), LogError> {
        let marker = Contact {
            header: Header { stamp: Time::from_nanos(stamp_nanos), frame_id: String::new() },
            contact_index,
            location_index: u8::try_from(run.location).map_err(|_| LogError::Channel {
                path: self.path.clone(),
                topic: CONTACT_TOPIC.into(),
                reason: format!("location {} does not fit the message's uint8", run.location),
            })?,
            wrist_yaw_rad: run.yaw_rad,
            phase,
            finger_stop: run.finger_stop.map(|s| s.code()),
        };
        let bytes =
            msgs::encode(&marker).map_err(|source| LogError::Encode { type_name: CONTACT_TYPE, source })?;
        self.write(CONTACT, stamp_nanos, &bytes)
    }

    /// Writes a whole contact: its samples, with the hold window's start and
    /// end markers around the held samples, then closes the chunk and flushes
    /// it to the file.
    pub fn write_contact(&mut self, run: &ContactRun, contact_index: u32) -> Result<(), LogError> {
        self.write_contact_paced(run, contact_index, &mut |_| {})
    }

    /// Like [`SessionWriter::write_contact`], calling `before_sample` with each
    /// sample's stamp before it is written (to pace a live recording).
    pub fn write_contact_paced(
        &mut self,
        run: &ContactRun,
        contact_index: u32,
        before_sample: &mut dyn FnMut(u64),
    ) -> Result<(), LogError> {
        if run.hold.is_empty() || run.hold.end > run.samples.len() {
            return Err(LogError::Channel {
                path: self.path.clone(),
                topic: CONTACT_TOPIC.into(),
                reason: format!("contact {contact_index} has an empty or out-of-range hold window"),
            });
        }
        for (i, sample) in run.samples.iter().enumerate() {
            before_sample(sample.stamp_nanos);
            if i == run.hold.start {
                self.write_marker(run, contact_index, Contact::PHASE_START, sample.stamp_nanos)?;
            }
            self.write_sample(sample)?;
            if i + 1 == run.hold.end {
                self.write_marker(run, contact_index, Contact::PHASE_END, sample.stamp_nanos)?;
            }
        }
        self.flush()
    }

    /// Writes the decision state after a step of a live exploration on
    /// `/feel/decision`, stamped `stamp_nanos` (the step's last hold sample),
    /// then flushes it to the file.
    pub fn write_decision(&mut self, stamp_nanos: u64, decision: &Decision) -> Result<(), LogError> {
        if self.decision_channel.is_none() {
            let fail = |source| LogError::Write { path: self.path.clone(), source };
            let text = schema::ros2msg_schema(DECISION_TYPE).ok_or_else(|| LogError::Channel {
                path: self.path.clone(),
                topic: DECISION_TOPIC.into(),
                reason: "no embedded definition".into(),
            })?;
            let schema_id = self.mcap.add_schema(DECISION_TYPE, "ros2msg", text.as_bytes()).map_err(fail)?;
            let channel =
                self.mcap.add_channel(schema_id, DECISION_TOPIC, "cdr", &BTreeMap::new()).map_err(fail)?;
            self.decision_channel = Some(channel);
            self.flush()?;
        }
        let mut decision = decision.clone();
        decision.header = Header { stamp: Time::from_nanos(stamp_nanos), frame_id: String::new() };
        let bytes = msgs::encode(&decision)
            .map_err(|source| LogError::Encode { type_name: DECISION_TYPE, source })?;
        self.write(DECISION, stamp_nanos, &bytes)?;
        self.flush()
    }

    /// Closes the current chunk and flushes it to the file.
    pub fn flush(&mut self) -> Result<(), LogError> {
        self.mcap.flush().map_err(|source| LogError::Write { path: self.path.clone(), source })
    }

    /// Writes the summary and footer. Errors are returned, never dropped.
    pub fn finish(mut self) -> Result<W, LogError> {
        self.mcap.finish().map_err(|source| LogError::Write { path: self.path.clone(), source })?;
        let mut sink = self.mcap.into_inner();
        sink.flush().map_err(|source| LogError::Io { path: self.path.clone(), source })?;
        Ok(sink)
    }
}
