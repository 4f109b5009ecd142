//! Writes one session to one MCAP file, flushing a chunk after every contact
//! so that a recorder killed mid-session loses at most the contact in
//! progress.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use feel_rig::tree::SceneObject;
use feel_rig::{ContactRun, Hand, Rig, RigSample};

use crate::msgs::{self, Contact, Decision, Header, JointState, StringMessage, Time};
use crate::{
    CONTACT_TOPIC, CONTACT_TYPE, DECISION_TOPIC, DECISION_TYPE, HAND_TOPIC, JOINT_STATE_TYPE, LogError,
    ROBOT_DESCRIPTION_TOPIC, SESSION_METADATA, STRING_TYPE, SessionMeta, TABLE_TOPIC, TF_STATIC_TOPIC,
    TF_TOPIC, TF_TYPE, schema,
};

/// Options of the MCAP writer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriterOptions {
    /// zstd level of the chunks (0: zstd's default).
    pub compression_level: u32,
    /// Interval between `/tf` messages on the rig clock, ns; 0 writes no
    /// `/tf`, `/tf_static` or `/robot_description`.
    pub tf_period_nanos: u64,
}

impl WriterOptions {
    /// `/tf` at 10 Hz: a 3-D view of the hand moves smoothly (viewers
    /// interpolate), at a fifth of the joint states' 50 Hz.
    pub const DEFAULT_TF_PERIOD_NANOS: u64 = 100_000_000;
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions { compression_level: 0, tf_period_nanos: Self::DEFAULT_TF_PERIOD_NANOS }
    }
}

/// Writes a feel session: `/hand/joint_states`, `/table/joint_states`,
/// `/feel/contact`, the rig's robot description and transforms, and the
/// `feel.session` metadata record.
pub struct SessionWriter<W: Write + Seek> {
    path: PathBuf,
    mcap: mcap::Writer<W>,
    options: WriterOptions,
    /// Channel ids by slot; the slots after [`CONTACT`] are added at their
    /// first message, so a file has only the channels it uses.
    channels: [Option<u16>; 7],
    sequences: [u32; 7],
    /// The object for the robot description, until the first sample writes it.
    scene: Option<Option<SceneObject>>,
    /// The hand whose joint readings the samples carry.
    hand: Hand,
    /// The stamp from which the next `/tf` is due.
    next_tf_nanos: Option<u64>,
}

const HAND: usize = 0;
const TABLE: usize = 1;
const CONTACT: usize = 2;
const DECISION: usize = 3;
const ROBOT_DESCRIPTION: usize = 4;
const TF_STATIC: usize = 5;
const TF: usize = 6;

/// The `offered_qos_profiles` channel metadata of the MCAP `ros2` profile
/// (required there): reliable, keep last; `latched` topics (the robot
/// description, `/tf_static`) transient local with depth 1, as their ROS
/// publishers offer them, so `ros2 bag play` latches them again. Numeric
/// enums: rosbag2 reads a bare MCAP file's profiles as metadata version 2.
fn qos_metadata(latched: bool) -> BTreeMap<String, String> {
    let (depth, durability) = if latched { (1, 1) } else { (10, 2) };
    let infinite = "\n    sec: 9223372036\n    nsec: 854775807";
    let yaml = format!(
        "- history: 1\n  depth: {depth}\n  reliability: 1\n  durability: {durability}\n  deadline:{infinite}\n  lifespan:{infinite}\n  liveliness: 1\n  liveliness_lease_duration:{infinite}\n  avoid_ros_namespace_conventions: false"
    );
    BTreeMap::from([("offered_qos_profiles".to_owned(), yaml)])
}

/// Topic and type of each lazily added slot.
fn lazy_slot(slot: usize) -> (&'static str, &'static str) {
    match slot {
        DECISION => (DECISION_TOPIC, DECISION_TYPE),
        ROBOT_DESCRIPTION => (ROBOT_DESCRIPTION_TOPIC, STRING_TYPE),
        TF_STATIC => (TF_STATIC_TOPIC, TF_TYPE),
        _ => (TF_TOPIC, TF_TYPE),
    }
}

/// Opens `path` for writing (creating it, replacing any file there) and
/// locks it: a second writer of the same path is refused rather than mixed in.
fn create_locked(path: &Path) -> Result<BufWriter<File>, LogError> {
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
    Ok(BufWriter::new(file))
}

/// An MCAP writer with feel's header (profile `ros2`, library `feel`, zstd
/// chunks, no worker threads) and the session metadata written first,
/// outside any chunk, so a killed writer still leaves the ground truth.
fn start_mcap<W: Write + Seek>(
    sink: W,
    path: &Path,
    meta: &SessionMeta,
    compression_level: u32,
) -> Result<mcap::Writer<W>, LogError> {
    let fail = |source| LogError::Write { path: path.into(), source };
    let mut mcap = mcap::WriteOptions::new()
        .profile("ros2")
        .library("feel")
        .compression(Some(mcap::Compression::Zstd))
        .compression_level(compression_level)
        // One zstd worker per CPU would make the bytes depend on the machine.
        .compression_threads(0)
        .create(sink)
        .map_err(fail)?;
    mcap.write_metadata(&mcap::records::Metadata { name: SESSION_METADATA.into(), metadata: meta.to_map() })
        .map_err(fail)?;
    Ok(mcap)
}

impl SessionWriter<BufWriter<File>> {
    /// Creates `path` (replacing any file there) and writes the header and
    /// session metadata. The file stays locked while it is written: a second
    /// writer of the same path is refused rather than mixed in.
    pub fn create(path: &Path, meta: &SessionMeta, options: WriterOptions) -> Result<Self, LogError> {
        SessionWriter::new(create_locked(path)?, path, meta, options)
    }
}

impl<W: Write + Seek> SessionWriter<W> {
    /// Starts a session on `sink`; `path` names it in errors.
    pub fn new(sink: W, path: &Path, meta: &SessionMeta, options: WriterOptions) -> Result<Self, LogError> {
        let path = path.to_path_buf();
        let fail = |source| LogError::Write { path: path.clone(), source };
        let mut mcap = start_mcap(sink, &path, meta, options.compression_level)?;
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
        let qos = qos_metadata(false);
        let channels = [
            Some(mcap.add_channel(joint_state, HAND_TOPIC, "cdr", &qos).map_err(fail)?),
            Some(mcap.add_channel(joint_state, TABLE_TOPIC, "cdr", &qos).map_err(fail)?),
            Some(mcap.add_channel(contact, CONTACT_TOPIC, "cdr", &qos).map_err(fail)?),
            None,
            None,
            None,
            None,
        ];
        // The declarations get a chunk of their own, so that a damaged
        // contact chunk never takes them (and every later message) with it.
        mcap.flush().map_err(fail)?;
        let scene = (options.tf_period_nanos > 0).then_some(None);
        Ok(SessionWriter {
            path,
            mcap,
            options,
            channels,
            sequences: [0; 7],
            scene,
            hand: Hand::Bh8,
            next_tf_nanos: None,
        })
    }

    /// The object on the base, for the robot description written before the
    /// first sample (a rig's [`feel_rig::Rig::scene_object`]).
    pub fn set_scene_object(&mut self, object: Option<SceneObject>) {
        if let Some(scene) = &mut self.scene {
            *scene = object;
        }
    }

    /// The hand whose samples are written (the BH8 unless set): its joint
    /// names, robot description and transforms.
    pub fn set_hand(&mut self, hand: Hand) {
        self.hand = hand;
    }

    /// The hand and the object of `rig`, before its first sample.
    pub fn set_rig(&mut self, rig: &dyn Rig) {
        self.set_hand(rig.hand());
        self.set_scene_object(rig.scene_object());
    }

    /// The channel of a slot, declared at first use. A caller that declares
    /// flushes before writing to it, so the declaration has a chunk of its
    /// own: a damaged message chunk never takes it with it.
    fn channel(&mut self, slot: usize) -> Result<u16, LogError> {
        if let Some(id) = self.channels[slot] {
            return Ok(id);
        }
        let (topic, type_name) = lazy_slot(slot);
        let fail = |source| LogError::Write { path: self.path.clone(), source };
        let text = schema::ros2msg_schema(type_name).ok_or_else(|| LogError::Channel {
            path: self.path.clone(),
            topic: topic.into(),
            reason: "no embedded definition".into(),
        })?;
        let schema_id = self.mcap.add_schema(type_name, "ros2msg", text.as_bytes()).map_err(fail)?;
        let latched = matches!(slot, ROBOT_DESCRIPTION | TF_STATIC);
        let id = self.mcap.add_channel(schema_id, topic, "cdr", &qos_metadata(latched)).map_err(fail)?;
        self.channels[slot] = Some(id);
        Ok(id)
    }

    fn write(&mut self, channel: usize, stamp_nanos: u64, bytes: &[u8]) -> Result<(), LogError> {
        let channel_id = self.channel(channel)?;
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

    /// Writes one sample of the hand and of the table, and the transforms
    /// they put the hand's links at when `/tf` is due.
    pub fn write_sample(&mut self, sample: &RigSample) -> Result<(), LogError> {
        if let Some(object) = self.scene.take() {
            self.write_scene(sample.stamp_nanos, object.as_ref())?;
        }
        let joints = self.hand.joint_count();
        if sample.hand.position.len() != joints || sample.hand.effort.len() != joints {
            return Err(LogError::Channel {
                path: self.path.clone(),
                topic: crate::HAND_TOPIC.into(),
                reason: format!(
                    "a sample at {} ns has {} positions and {} efforts, the {} has {joints} joints",
                    sample.stamp_nanos,
                    sample.hand.position.len(),
                    sample.hand.effort.len(),
                    self.hand
                ),
            });
        }
        let (hand, table) = msgs::joint_states(sample, &self.hand);
        let encode = |m: &JointState| {
            msgs::encode(m).map_err(|source| LogError::Encode { type_name: JOINT_STATE_TYPE, source })
        };
        let (hand, table) = (encode(&hand)?, encode(&table)?);
        self.write(HAND, sample.stamp_nanos, &hand)?;
        self.write(TABLE, sample.stamp_nanos, &table)?;
        if self.options.tf_period_nanos > 0
            && self.hand.has_tree()
            && self.next_tf_nanos.is_none_or(|due| sample.stamp_nanos >= due)
        {
            let transforms = self.hand.moving_transforms(sample);
            // A joint a source did not measure (NaN in an imported table) has no
            // pose: no transforms for that sample rather than NaN ones.
            let finite = transforms
                .iter()
                .all(|t| t.transform.translation.iter().chain(&t.transform.rotation).all(|v| v.is_finite()));
            if !finite {
                return Ok(());
            }
            let tf = msgs::tf_message(sample.stamp_nanos, &transforms);
            let bytes =
                msgs::encode(&tf).map_err(|source| LogError::Encode { type_name: TF_TYPE, source })?;
            self.write(TF, sample.stamp_nanos, &bytes)?;
            self.next_tf_nanos = Some(sample.stamp_nanos.saturating_add(self.options.tf_period_nanos));
        }
        Ok(())
    }

    /// `/robot_description` and `/tf_static`, once, in a chunk of their own
    /// (like the declarations: no damaged contact takes them with it).
    fn write_scene(&mut self, stamp_nanos: u64, object: Option<&SceneObject>) -> Result<(), LogError> {
        // A hand without a tree has no description and no transforms.
        let Some(urdf) = self.hand.urdf(object) else { return Ok(()) };
        for slot in [ROBOT_DESCRIPTION, TF_STATIC, TF] {
            self.channel(slot)?;
        }
        self.flush()?;
        let description = StringMessage { data: urdf };
        let bytes = msgs::encode(&description)
            .map_err(|source| LogError::Encode { type_name: STRING_TYPE, source })?;
        self.write(ROBOT_DESCRIPTION, stamp_nanos, &bytes)?;
        let fixed = msgs::tf_message(stamp_nanos, &self.hand.fixed_transforms(object));
        let bytes = msgs::encode(&fixed).map_err(|source| LogError::Encode { type_name: TF_TYPE, source })?;
        self.write(TF_STATIC, stamp_nanos, &bytes)?;
        self.flush()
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
            finger_stop: run.message_stops().map(|s| s.code()),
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
        if self.channels[DECISION].is_none() {
            self.channel(DECISION)?;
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

/// A channel of another recording (a lab's bag), copied as it was.
#[derive(Debug, Clone, PartialEq)]
pub struct KeptChannel {
    /// Topic.
    pub topic: String,
    /// Message type (`sensor_msgs/msg/JointState`).
    pub schema_name: String,
    /// Encoding of the definition (`ros2msg`); empty when there is none.
    pub schema_encoding: String,
    /// The message definition; empty when the source has none.
    pub schema_data: Vec<u8>,
    /// Message encoding (`cdr`).
    pub message_encoding: String,
    /// Channel metadata (`offered_qos_profiles`).
    pub metadata: BTreeMap<String, String>,
}

/// One message of a [`KeptChannel`], its bytes as they were.
#[derive(Debug, Clone, PartialEq)]
pub struct KeptMessage {
    /// Index into the channels given to [`write_kept`].
    pub channel: usize,
    /// Receive time, ns.
    pub log_time: u64,
    /// Publish time, ns.
    pub publish_time: u64,
    /// The serialized message.
    pub data: Vec<u8>,
}

/// A hold-window marker to write among the kept messages, at `log_time`.
#[derive(Debug, Clone, PartialEq)]
pub struct KeptMarker {
    /// Receive time of the sample it marks, ns (the file's clock for ordering).
    pub log_time: u64,
    /// The marker; its stamp is the sample's header stamp.
    pub contact: Contact,
}

/// Writes a session made of another recording's channels, copied message for
/// message (`messages` in log-time order), with feel's `/feel/contact`
/// markers among them and the `feel.session` metadata first; a chunk is
/// closed after every hold window's end.
pub fn write_kept(
    path: &Path,
    meta: &SessionMeta,
    channels: &[KeptChannel],
    messages: &[KeptMessage],
    markers: &[KeptMarker],
) -> Result<(), LogError> {
    let fail = |source| LogError::Write { path: path.into(), source };
    let mut mcap = start_mcap(create_locked(path)?, path, meta, 0)?;
    let mut ids = Vec::with_capacity(channels.len());
    for c in channels {
        let schema = if c.schema_encoding.is_empty() {
            0
        } else {
            mcap.add_schema(&c.schema_name, &c.schema_encoding, &c.schema_data).map_err(fail)?
        };
        ids.push(mcap.add_channel(schema, &c.topic, &c.message_encoding, &c.metadata).map_err(fail)?);
    }
    let text = schema::ros2msg_schema(CONTACT_TYPE).ok_or_else(|| LogError::Channel {
        path: path.into(),
        topic: CONTACT_TOPIC.into(),
        reason: "no embedded definition".into(),
    })?;
    let contact_schema = mcap.add_schema(CONTACT_TYPE, "ros2msg", text.as_bytes()).map_err(fail)?;
    let contact_channel =
        mcap.add_channel(contact_schema, CONTACT_TOPIC, "cdr", &qos_metadata(false)).map_err(fail)?;
    mcap.flush().map_err(fail)?;
    let mut sequences = vec![0u32; channels.len()];
    let mut marker_sequence = 0u32;
    let mut pending = markers.iter().peekable();
    let mut write_markers_before = |mcap: &mut mcap::Writer<BufWriter<File>>, time: Option<u64>| {
        while let Some(m) = pending.next_if(|m| time.is_none_or(|t| m.log_time <= t)) {
            let bytes = msgs::encode(&m.contact)
                .map_err(|source| LogError::Encode { type_name: CONTACT_TYPE, source })?;
            let header = mcap::records::MessageHeader {
                channel_id: contact_channel,
                sequence: marker_sequence,
                log_time: m.log_time,
                publish_time: m.log_time,
            };
            marker_sequence += 1;
            mcap.write_to_known_channel(&header, &bytes).map_err(fail)?;
            if m.contact.phase == Contact::PHASE_END {
                mcap.flush().map_err(fail)?;
            }
        }
        Ok::<(), LogError>(())
    };
    for m in messages {
        let id = *ids.get(m.channel).ok_or_else(|| LogError::Channel {
            path: path.into(),
            topic: String::new(),
            reason: format!("a message names channel {}, of {}", m.channel, channels.len()),
        })?;
        write_markers_before(&mut mcap, Some(m.log_time))?;
        let header = mcap::records::MessageHeader {
            channel_id: id,
            sequence: sequences[m.channel],
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        sequences[m.channel] = sequences[m.channel].wrapping_add(1);
        mcap.write_to_known_channel(&header, &m.data).map_err(fail)?;
    }
    write_markers_before(&mut mcap, None)?;
    mcap.finish().map_err(fail)?;
    let mut sink = mcap.into_inner();
    sink.flush().map_err(|source| LogError::Io { path: path.into(), source })?;
    Ok(())
}
