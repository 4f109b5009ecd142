//! `feel import rosbag`: a rosbag2 bag as a feel session, kept whole.
//!
//! The recording keeps the bag's hand and wrist joint-state topics message
//! for message, at the bag's rate, with every joint, position, velocity and
//! effort as recorded; `/tf`, `/tf_static` and `/robot_description` when the
//! bag has them, a `--contacts-topic`, and any topic a `--keep-topic` pattern
//! names, each with its message definition and QoS. feel adds its
//! `/feel/contact` hold-window markers and the `feel.session` metadata, which
//! names the topic and joint of each matrix column ([`feel_log::Channels`]).
//!
//! Hold windows come from feel's own `/feel/contact` markers, from a
//! `std_msgs/msg/Bool` topic that is true while the hand holds (its messages
//! have no header, so such windows are matched on the bag's receive times),
//! or from the joint states alone ([`crate::segment`]). A window's matrix rows
//! are its samples picked evenly ([`feel_log::HoldRows::EvenlySpaced`]: every
//! sample when the window holds exactly the protocol's samples); its
//! location is the protocol step nearest the wrist yaw, or the marker's.

use std::collections::BTreeMap;

use feel_log::cdr_read::{self, CdrReader, JointStateView};
use feel_log::channels::Columns;
use feel_log::{
    CONTACT_TOPIC, Channels, Contact, DECISION_TOPIC, HoldRows, JointSeries, JointValue, KeptChannel,
    KeptMarker, KeptMessage, Matrix, ROBOT_DESCRIPTION_TOPIC, TF_STATIC_TOPIC, TF_TOPIC,
};
use feel_rig::{FINGERS, FingerStop, Protocol};

use crate::ImportError;
use crate::bag::{Bag, BagTopic};
use crate::segment::{self, JointSegmentOptions};
use crate::session::{ImportedContact, ImportedSession, KeptBag};

/// Where the BH8's joints are (`--joints`, `--yaw`, `--unit`): one way
/// to name its five channels ([`JointMap::channels`]).
#[derive(Debug, Clone, PartialEq)]
pub struct JointMap {
    /// The hand's joint-state topic.
    pub hand_topic: String,
    /// Joint names of finger 1, 2, 3 (inner links) and the spread.
    pub joints: [String; 4],
    /// The wrist yaw's topic and joint.
    pub yaw_topic: String,
    /// The wrist yaw's joint name.
    pub yaw_joint: String,
    /// Multiplies every position read (1 for radians, π/180 for degrees).
    pub scale: f64,
}

impl Default for JointMap {
    fn default() -> Self {
        JointMap {
            hand_topic: feel_log::HAND_TOPIC.into(),
            joints: [0, 1, 2, 3].map(|i| feel_log::MATRIX_COLUMNS[i].to_owned()),
            yaw_topic: feel_log::TABLE_TOPIC.into(),
            yaw_joint: feel_log::MATRIX_COLUMNS[4].into(),
            scale: 1.0,
        }
    }
}

impl JointMap {
    /// The BH8's channels these joints are.
    pub fn channels(&self) -> Channels {
        let joints = [0, 1, 2, 3].map(|i| self.joints[i].as_str());
        Channels::bh8(&self.hand_topic, joints, &self.yaw_topic, &self.yaw_joint, self.scale)
    }

    /// The joints of `channels` if they are the BH8's as `--joints` and
    /// `--yaw` name them: its five channels, fingers and spread on one
    /// topic, positions, one factor.
    pub fn from_channels(channels: &Channels) -> Option<JointMap> {
        let c = &channels.columns;
        let map = JointMap {
            hand_topic: c.first()?.topic.clone(),
            joints: std::array::from_fn(|i| c.get(i).map(|s| s.joint.clone()).unwrap_or_default()),
            yaw_topic: c.get(4)?.topic.clone(),
            yaw_joint: c.get(4)?.joint.clone(),
            scale: c[0].scale,
        };
        (map.channels() == *channels).then_some(map)
    }
}

/// How hold windows are found.
#[derive(Debug, Clone, PartialEq)]
pub enum Segmentation {
    /// feel's `/feel/contact` markers if the bag has them, else the joints.
    Auto,
    /// feel's `/feel/contact` markers.
    FeelMarkers,
    /// A `std_msgs/msg/Bool` topic, true while the hand holds.
    BoolTopic(String),
    /// The joint states alone.
    Joints(JointSegmentOptions),
}

/// Everything `feel import rosbag` needs besides the bag.
#[derive(Debug, Clone, PartialEq)]
pub struct RosbagOptions {
    /// The hand's channels: where each column of the matrix is read (the
    /// first channel's topic is the hand's, whose samples are the rows;
    /// the channel named `yaw` is the wrist, which places a hold).
    pub channels: Channels,
    /// Segmentation.
    pub segmentation: Segmentation,
    /// Locations of the protocol.
    pub locations: usize,
    /// Wrist yaw between locations, degrees.
    pub step_deg: f64,
    /// A hold's yaw may be this far from its location's, degrees.
    pub yaw_tolerance_deg: f64,
    /// Rows per contact (the protocol's samples per hold).
    pub samples: usize,
    /// Further topics to copy unchanged: patterns where `*` matches any run
    /// of characters and `?` one.
    pub keep_topics: Vec<String>,
}

impl Default for RosbagOptions {
    fn default() -> Self {
        let protocol = Protocol::default();
        RosbagOptions {
            channels: JointMap::default().channels(),
            segmentation: Segmentation::Auto,
            locations: protocol.locations,
            step_deg: protocol.location_step_deg,
            yaw_tolerance_deg: 3.0,
            samples: protocol.samples_per_contact,
            keep_topics: Vec::new(),
        }
    }
}

/// What became of one of the bag's topics.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicOutcome {
    /// The topic.
    pub topic: String,
    /// Its type.
    pub type_name: String,
    /// Messages copied (0 if left out).
    pub messages: usize,
    /// Copied into the recording.
    pub kept: bool,
    /// Why it was kept or left out.
    pub why: TopicWhy,
}

/// Why a bag's topic was kept or left out.
#[derive(Debug, Clone, PartialEq)]
pub enum TopicWhy {
    /// feel's own markers or decisions: the import writes its hold windows anew.
    FeelOwn,
    /// The hand's joint states.
    Hand,
    /// The wrist yaw's joint states.
    WristYaw,
    /// Another topic the hand's channels are read from.
    HandChannels,
    /// The Bool topic the hold windows come from.
    HoldWindows,
    /// `/tf`, `/tf_static` or `/robot_description`, for 3-D viewers.
    Viewers,
    /// A keep pattern the user gave matches it.
    KeepPattern(String),
    /// No keep pattern matches it.
    NotAsked,
}

impl TopicWhy {
    /// The reason in words (a keep pattern quoted as given).
    pub fn describe(&self) -> String {
        match self {
            TopicWhy::FeelOwn => "feel's own; the import writes its hold windows anew".into(),
            TopicWhy::Hand => "the hand".into(),
            TopicWhy::WristYaw => "the wrist yaw".into(),
            TopicWhy::HandChannels => "the hand's channels".into(),
            TopicWhy::HoldWindows => "the hold windows".into(),
            TopicWhy::Viewers => "for 3-D viewers".into(),
            TopicWhy::KeepPattern(p) => format!("kept by the pattern {p}"),
            TopicWhy::NotAsked => "not asked for".into(),
        }
    }
}

/// How a hold's rows were chosen from the bag's samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldRowsUsed {
    /// Rows per contact.
    pub rows: usize,
    /// Fewest and most samples a contact's hold window held.
    pub held: (usize, usize),
}

/// One bag's import: the session (without its labels), the bag's kept
/// topics, and what was skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct RosbagImport {
    /// Contacts, the source's rate and the provenance metadata.
    pub session: ImportedSession,
    /// The bag's topics and markers, as the recording keeps them.
    pub kept: KeptBag,
    /// Hand samples read.
    pub hand_samples: usize,
    /// Windows that gave no contact, and parts of the bag that could not be
    /// read, each naming the bag, topic and time.
    pub skipped: Vec<String>,
    /// How the windows were found (`markers`, `bool:/topic`, `joints`).
    pub segmented_by: String,
    /// Every topic of the bag, kept or not.
    pub topics: Vec<TopicOutcome>,
    /// How rows were chosen, if any contact was found.
    pub rows: Option<HoldRowsUsed>,
}

/// A time as seconds with nanoseconds.
fn at(stamp_nanos: u64) -> String {
    format!("{}.{:09} s", stamp_nanos / 1_000_000_000, stamp_nanos % 1_000_000_000)
}

/// True if `topic` matches `pattern` (`*`: any run of characters, `?`: one).
pub fn topic_matches(pattern: &str, topic: &str) -> bool {
    let (p, t): (Vec<char>, Vec<char>) = (pattern.chars().collect(), topic.chars().collect());
    // Where the last `*` was, and the topic position it has matched up to.
    let (mut pi, mut ti, mut star): (usize, usize, Option<(usize, usize)>) = (0, 0, None);
    while ti < t.len() {
        if pi < p.len() && (p[pi] == '?' || p[pi] == t[ti]) {
            pi += 1;
            ti += 1;
        } else if pi < p.len() && p[pi] == '*' {
            star = Some((pi, ti));
            pi += 1;
        } else if let Some((sp, st)) = star {
            pi = sp + 1;
            ti = st + 1;
            star = Some((sp, st + 1));
        } else {
            return false;
        }
    }
    p[pi..].iter().all(|&c| c == '*')
}

/// A joint-state message of a matrix topic, before it is put in stamp order.
struct Raw {
    stamp: u64,
    receive: u64,
    publish: u64,
    data: Vec<u8>,
}

/// A hold window as a range of the hand series and, if a marker said, its
/// location and finger stops.
struct Window {
    first: usize,
    last: usize,
    marked: Option<(usize, [FingerStop; FINGERS])>,
}

/// The joint states of a matrix topic: put in stamp order, then read as the
/// recording's reader will. A message that does not decode, changes the
/// topic's joint names, or shares its stamp with another of other content
/// is dropped and named, its stamp added to `doubtful` (a hold spanning it
/// is left out); a byte-identical repeat is dropped.
fn order_joint_states(
    bag: &Bag,
    topic: &str,
    mut raw: Vec<Raw>,
    skipped: &mut Vec<String>,
    doubtful: &mut Vec<u64>,
) -> (JointSeries, Vec<Raw>) {
    let backwards = raw.windows(2).filter(|w| w[1].stamp < w[0].stamp).count();
    if backwards > 0 {
        skipped.push(format!(
            "{}: topic {topic}: {backwards} messages arrived with stamps earlier than the one before; put in stamp order",
            bag.path.display()
        ));
    }
    raw.sort_by_key(|r| r.stamp);
    // Each message decoded once; the joint names and effort layout most of
    // them share read the topic: one message with other names costs only
    // itself, not every message after it.
    let views: Vec<Result<JointStateView<'_>, cdr_read::CdrError>> =
        raw.iter().map(|r| JointStateView::read(&r.data)).collect();
    let common =
        cdr_read::common_layout(views.iter().filter_map(|v| v.as_ref().ok()).map(JointStateView::layout));
    let mut series = JointSeries::default();
    let mut keep = vec![false; raw.len()];
    let mut last_kept: Option<usize> = None;
    for (i, (r, view)) in raw.iter().zip(&views).enumerate() {
        if let Some(k) = last_kept.map(|k| &raw[k]).filter(|k| k.stamp == r.stamp) {
            let differs = k.data != r.data;
            skipped.push(format!(
                "{}: topic {topic}: two messages stamped {}{}; the second was dropped",
                bag.path.display(),
                at(r.stamp),
                if differs { " with different contents (a hold spanning them is left out)" } else { "" }
            ));
            if differs {
                doubtful.push(r.stamp);
            }
            continue;
        }
        let read = view.as_ref().map_err(|e| format!("does not decode: {e}")).and_then(|state| {
            if Some(state.layout()) != common {
                return Err("has joint names or efforts other than most of the topic's".to_owned());
            }
            series
                .push(r.stamp, state)
                .map_err(|e| format!("{e} (feel keeps a topic's joint names, and efforts, fixed)"))
        });
        if let Err(reason) = read {
            skipped.push(format!(
                "{}: topic {topic}: the message received at {} {reason}; dropped (a hold spanning it is left out)",
                bag.path.display(),
                at(r.receive)
            ));
            doubtful.push(r.stamp);
            continue;
        }
        keep[i] = true;
        last_kept = Some(i);
    }
    drop(views);
    let kept = raw.into_iter().zip(keep).filter_map(|(r, k)| k.then_some(r)).collect();
    (series, kept)
}

/// Imports one bag: which topics it keeps and why, its messages read once,
/// the hold windows found, a contact cut from each, the provenance said.
pub fn import_bag(bag: &Bag, options: &RosbagOptions) -> Result<RosbagImport, ImportError> {
    let bag_error = |reason: String| ImportError::Bag { path: bag.path.clone(), reason };
    if options.samples == 0 || options.samples > 100_000 {
        return Err(bag_error(format!("{} samples per contact is not 1..=100000", options.samples)));
    }
    let columns = &options.channels;
    let hand_topic = columns.hand_topic();
    let topics = bag.topics()?;
    let names: Vec<&str> = topics.iter().map(|t| t.name.as_str()).collect();
    for topic in columns.topics() {
        if !names.contains(&topic) {
            return Err(bag_error(format!("no topic {topic} (the bag has: {})", names.join(", "))));
        }
    }
    let segmentation = segmentation_of(options, &names).map_err(bag_error)?;
    let (mut outcomes, kept_topics) = plan_topics(&topics, options, &segmentation);
    let kept_channels: Vec<KeptChannel> = kept_topics.iter().map(|t| kept_channel(t)).collect();
    let slot_of = |topic: &str| kept_topics.iter().position(|t| t.name == topic);
    let read = read_bag(bag, columns, &kept_topics, &segmentation)?;
    let mut skipped = read.damage;
    skipped.extend(read.unreadable);
    let mut doubtful = read.doubtful;

    // The matrix topics in stamp order, read as the recording will be.
    let mut series: Vec<(String, JointSeries)> = Vec::new();
    let mut ordered: Vec<(usize, Vec<Raw>)> = Vec::new();
    for (topic, raw) in columns.topics().iter().zip(read.raw) {
        let (s, kept) = order_joint_states(bag, topic, raw, &mut skipped, &mut doubtful);
        let slot = slot_of(topic).ok_or_else(|| bag_error(format!("topic {topic} is not kept")))?;
        series.push(((*topic).to_owned(), s));
        ordered.push((slot, kept));
    }
    let hand = &series[0].1;
    let hand_receive: Vec<u64> = ordered[0].1.iter().map(|r| r.receive).collect();
    if hand.len() < 2 {
        return Err(bag_error(format!("topic {hand_topic}: {} joint states, too few to import", hand.len())));
    }
    if let Some((topic, _)) = series.iter().find(|(_, s)| s.is_empty()) {
        return Err(bag_error(format!("topic {topic}: no joint states")));
    }
    let found = Columns::find(columns, &series).map_err(|m| {
        bag_error(if m.no_efforts {
            format!("topic {}: {}", m.topic, m.reason())
        } else {
            format!(
                "topic {}: no joint '{}' in its messages (it has: {})",
                m.topic,
                m.joint,
                m.has.join(", ")
            )
        })
    })?;

    // The windows, as sample ranges of the hand series.
    let (windows, segmented_by) = match &segmentation {
        Segmentation::FeelMarkers => {
            (marker_windows(bag, hand_topic, hand, &read.feel_markers, &mut skipped), "markers".to_owned())
        }
        Segmentation::BoolTopic(topic) => {
            let windows = bool_windows(bag, topic, hand_topic, &hand_receive, &read.bool_edges, &mut skipped);
            (windows, format!("bool:{topic}"))
        }
        Segmentation::Joints(joint_options) => {
            let windows = joint_windows(bag, columns, &found, hand, joint_options, &mut skipped)?;
            (windows, "joints".to_owned())
        }
        Segmentation::Auto => unreachable!("resolved by segmentation_of"),
    };
    let cut = Cutter { bag, options, found: &found, hand, hand_receive: &hand_receive, doubtful: &doubtful };
    let (contacts, markers, held_range) = cut.contacts(&windows, &mut skipped)?;

    let messages = kept_messages(ordered, read.others, &mut outcomes, &kept_channels);

    // The hand's median sampling period gives the session's rate.
    let rate_hz = crate::session::median_rate_hz(&hand.stamps_nanos).unwrap_or(1);
    let extra = import_extra(bag, options, &segmentation, &segmented_by, &kept_channels);
    Ok(RosbagImport {
        session: ImportedSession {
            object: String::new(),
            session: 0,
            source: bag.path.display().to_string(),
            locations: options.locations,
            location_step_deg: options.step_deg,
            rate_hz,
            extra,
            channel_names: Vec::new(),
            contacts,
        },
        kept: KeptBag { channels: kept_channels, messages, markers, columns: columns.clone() },
        hand_samples: hand.len(),
        skipped,
        segmented_by,
        topics: outcomes,
        rows: held_range.map(|held| HoldRowsUsed { rows: options.samples, held }),
    })
}

/// Every kept message in one stream: each matrix topic in stamp order (so
/// the reader sees its stamps increase), merged with the rest by receive
/// time; each topic's outcome counts its messages.
fn kept_messages(
    ordered: Vec<(usize, Vec<Raw>)>,
    others: Vec<KeptMessage>,
    outcomes: &mut [TopicOutcome],
    kept_channels: &[KeptChannel],
) -> Vec<KeptMessage> {
    let mut streams: Vec<Vec<KeptMessage>> = ordered
        .into_iter()
        .map(|(slot, raw)| {
            raw.into_iter()
                .map(|r| KeptMessage {
                    channel: slot,
                    log_time: r.receive,
                    publish_time: r.publish,
                    data: r.data,
                })
                .collect()
        })
        .collect();
    streams.push(others);
    let messages = merge_by_log_time(streams);
    for m in &messages {
        if let Some(o) = outcomes.iter_mut().find(|o| o.topic == kept_channels[m.channel].topic) {
            o.messages += 1;
        }
    }
    messages
}

/// How the bag is cut into holds: `Auto` resolved by the topics it has,
/// and a segmentation that needs a topic or the wrist checked for it.
fn segmentation_of(options: &RosbagOptions, names: &[&str]) -> Result<Segmentation, String> {
    let columns = &options.channels;
    let segmentation = match &options.segmentation {
        Segmentation::Auto if names.contains(&CONTACT_TOPIC) => Segmentation::FeelMarkers,
        Segmentation::Auto => Segmentation::Joints(JointSegmentOptions::default()),
        Segmentation::FeelMarkers if !names.contains(&CONTACT_TOPIC) => {
            return Err(format!("no topic {CONTACT_TOPIC} to take the hold windows from"));
        }
        Segmentation::BoolTopic(t) if !names.contains(&t.as_str()) => {
            return Err(format!(
                "no topic {t} to take the hold windows from (the bag has: {})",
                names.join(", ")
            ));
        }
        other => other.clone(),
    };
    if columns.wrist().is_none() && segmentation != Segmentation::FeelMarkers {
        return Err(format!(
            "the hand's channels ({}) have no '{}': a hold found from {} is placed at a location by the wrist's yaw; name the wrist's channel '{}'",
            columns.names().join(", "),
            feel_log::WRIST_NAME,
            if matches!(segmentation, Segmentation::BoolTopic(_)) {
                "a contacts topic"
            } else {
                "the joints"
            },
            feel_log::WRIST_NAME
        ));
    }
    Ok(segmentation)
}

/// The `std_msgs/msg/Bool` topic that gives the holds, if one does.
fn bool_topic(segmentation: &Segmentation) -> Option<&str> {
    match segmentation {
        Segmentation::BoolTopic(t) => Some(t.as_str()),
        _ => None,
    }
}

/// What is copied, and why (every topic, kept or not), and the kept topics
/// in the bag's order; feel writes its own markers and decisions.
fn plan_topics<'a>(
    topics: &'a [BagTopic],
    options: &RosbagOptions,
    segmentation: &Segmentation,
) -> (Vec<TopicOutcome>, Vec<&'a BagTopic>) {
    let columns = &options.channels;
    let wrist = columns.wrist().map(|w| &columns.columns[w]);
    let matrix_topics = columns.topics();
    let mut outcomes = Vec::new();
    let mut kept_topics: Vec<&BagTopic> = Vec::new();
    for t in topics {
        let name = t.name.as_str();
        let why = if name == CONTACT_TOPIC || name == DECISION_TOPIC {
            TopicWhy::FeelOwn
        } else if name == columns.hand_topic() {
            TopicWhy::Hand
        } else if wrist.is_some_and(|w| w.topic == name) {
            TopicWhy::WristYaw
        } else if matrix_topics.contains(&name) {
            TopicWhy::HandChannels
        } else if Some(name) == bool_topic(segmentation) {
            TopicWhy::HoldWindows
        } else if [TF_TOPIC, TF_STATIC_TOPIC, ROBOT_DESCRIPTION_TOPIC].contains(&name) {
            TopicWhy::Viewers
        } else if let Some(p) = options.keep_topics.iter().find(|p| topic_matches(p, name)) {
            TopicWhy::KeepPattern(p.clone())
        } else {
            TopicWhy::NotAsked
        };
        let kept = !matches!(why, TopicWhy::FeelOwn | TopicWhy::NotAsked);
        if kept {
            kept_topics.push(t);
        }
        outcomes.push(TopicOutcome {
            topic: t.name.clone(),
            type_name: t.type_name.clone(),
            messages: 0,
            kept,
            why,
        });
    }
    (outcomes, kept_topics)
}

/// What one pass over the bag gave.
struct BagRead {
    /// Each matrix topic's joint states, in the order received.
    raw: Vec<Vec<Raw>>,
    /// The bag's damage, as its reader found it.
    damage: Vec<String>,
    /// Messages dropped, each named.
    unreadable: Vec<String>,
    /// The times of matrix-topic messages dropped: a hold spanning one is left out.
    doubtful: Vec<u64>,
    /// The other kept topics' messages.
    others: Vec<KeptMessage>,
    /// feel's `/feel/contact` markers, when they give the holds.
    feel_markers: Vec<Contact>,
    /// A Bool hold topic's values at their receive times.
    bool_edges: Vec<(u64, bool)>,
}

/// Reads the kept topics and the hold markers' topic once.
fn read_bag(
    bag: &Bag,
    columns: &Channels,
    kept_topics: &[&BagTopic],
    segmentation: &Segmentation,
) -> Result<BagRead, ImportError> {
    let matrix_topics = columns.topics();
    let slot_of = |topic: &str| kept_topics.iter().position(|t| t.name == topic);
    let mut read = BagRead {
        raw: matrix_topics.iter().map(|_| Vec::new()).collect(),
        damage: Vec::new(),
        unreadable: Vec::new(),
        doubtful: Vec::new(),
        others: Vec::new(),
        feel_markers: Vec::new(),
        bool_edges: Vec::new(),
    };
    let marker_topic = match segmentation {
        Segmentation::FeelMarkers => Some(CONTACT_TOPIC),
        _ => bool_topic(segmentation),
    };
    let mut wanted: Vec<&str> = kept_topics.iter().map(|t| t.name.as_str()).collect();
    wanted.extend(marker_topic);
    let report = bag.read(&wanted, &mut |message| {
        let topic = message.topic.name.as_str();
        let undecodable = |e: cdr_read::CdrError| {
            format!(
                "topic {topic}: the message received at {} does not decode: {e}",
                at(message.receive_nanos)
            )
        };
        if let Some(m) = matrix_topics.iter().position(|t| *t == topic) {
            if message.topic.type_name != feel_log::JOINT_STATE_TYPE {
                return Err(format!(
                    "topic {topic} is {}, not {}",
                    message.topic.type_name,
                    feel_log::JOINT_STATE_TYPE
                ));
            }
            // One that does not decode costs the hold it falls in (by its
            // receive time, its stamp being unreadable), not the bag.
            let stamp = JointStateView::read(message.data).map_err(&undecodable).and_then(|state| {
                state.stamp.to_nanos().ok_or_else(|| {
                    format!(
                        "topic {topic}: the message received at {} has a negative stamp",
                        at(message.receive_nanos)
                    )
                })
            });
            match stamp {
                Ok(stamp) => read.raw[m].push(Raw {
                    stamp,
                    receive: message.receive_nanos,
                    publish: message.publish_nanos,
                    data: message.data.to_vec(),
                }),
                Err(reason) => {
                    read.unreadable.push(format!(
                        "{}: {reason}; dropped (a hold spanning it is left out)",
                        bag.path.display()
                    ));
                    read.doubtful.push(message.receive_nanos);
                    return Ok(());
                }
            }
        } else if let Some(slot) = slot_of(topic) {
            read.others.push(KeptMessage {
                channel: slot,
                log_time: message.receive_nanos,
                publish_time: message.publish_nanos,
                data: message.data.to_vec(),
            });
        }
        if Some(topic) != marker_topic {
            return Ok(());
        }
        if *segmentation == Segmentation::FeelMarkers {
            match cdr_read::read_contact(message.data) {
                Ok(marker) => read.feel_markers.push(marker),
                // Its hold then has one marker, and no window.
                Err(e) => read.unreadable.push(format!(
                    "{}: {}; dropped (the hold it marks is not imported)",
                    bag.path.display(),
                    undecodable(e)
                )),
            }
        } else {
            if message.topic.type_name != "std_msgs/msg/Bool" {
                return Err(format!("topic {topic} is {}, not std_msgs/msg/Bool", message.topic.type_name));
            }
            let value = CdrReader::new(message.data).and_then(|mut r| r.bool()).map_err(undecodable)?;
            read.bool_edges.push((message.receive_nanos, value));
        }
        Ok(())
    })?;
    read.damage = report.damage;
    Ok(read)
}

/// The hold windows feel's own `/feel/contact` markers give, each with the
/// marker's location and finger stops; an unpaired marker is named.
fn marker_windows(
    bag: &Bag,
    hand_topic: &str,
    hand: &JointSeries,
    feel_markers: &[Contact],
    skipped: &mut Vec<String>,
) -> Vec<Window> {
    let mut windows = Vec::new();
    let mut open: Option<&Contact> = None;
    let unpaired = |m: &Contact, why: &str| {
        format!(
            "{}: {CONTACT_TOPIC}: the marker of contact {} {why}; its hold is not imported",
            bag.path.display(),
            m.contact_index
        )
    };
    for m in feel_markers {
        match (m.phase, open) {
            (Contact::PHASE_START, previous) => {
                if let Some(p) = previous {
                    skipped.push(unpaired(p, "starts a hold that never ends"));
                }
                open = Some(m);
            }
            (Contact::PHASE_END, Some(s)) if s.contact_index == m.contact_index => {
                open = None;
                let (Some(a), Some(b)) = (s.header.stamp.to_nanos(), m.header.stamp.to_nanos()) else {
                    skipped.push(unpaired(m, "is stamped before 1970"));
                    continue;
                };
                let first = hand.stamps_nanos.partition_point(|&t| t < a);
                let last = hand.stamps_nanos.partition_point(|&t| t <= b);
                let mut stops = [FingerStop::ForceThreshold; FINGERS];
                for (stop, &code) in stops.iter_mut().zip(&s.finger_stop) {
                    *stop = FingerStop::from_code(code).unwrap_or(FingerStop::ForceThreshold);
                }
                if last == 0 || last <= first {
                    skipped.push(format!(
                        "{}: contact {} ({} to {}): no joint states on {} inside its hold window",
                        bag.path.display(),
                        s.contact_index,
                        at(a),
                        at(b),
                        hand_topic
                    ));
                    continue;
                }
                windows.push(Window {
                    first,
                    last: last - 1,
                    marked: Some((usize::from(s.location_index), stops)),
                });
            }
            (Contact::PHASE_END, Some(s)) => {
                skipped.push(unpaired(m, &format!("ends a hold that contact {} started", s.contact_index)));
                skipped.push(unpaired(s, "starts a hold that never ends"));
                open = None;
            }
            (Contact::PHASE_END, None) => skipped.push(unpaired(m, "ends a hold that never started")),
            (phase, _) => skipped.push(unpaired(m, &format!("has phase {phase}, neither start nor end"))),
        }
    }
    if let Some(s) = open {
        skipped.push(unpaired(s, "starts a hold that never ends"));
    }
    windows
}

/// The hold windows a Bool topic gives: the hand samples received while it
/// was true.
fn bool_windows(
    bag: &Bag,
    topic: &str,
    hand_topic: &str,
    hand_receive: &[u64],
    edges: &[(u64, bool)],
    skipped: &mut Vec<String>,
) -> Vec<Window> {
    let mut windows = Vec::new();
    let mut start: Option<u64> = None;
    for &(t, holding) in edges {
        match (holding, start) {
            (true, None) => start = Some(t),
            (false, Some(s)) => {
                start = None;
                let first = hand_receive.partition_point(|&r| r < s);
                let last = hand_receive.partition_point(|&r| r <= t);
                if last > first {
                    windows.push(Window { first, last: last - 1, marked: None });
                } else {
                    skipped.push(format!(
                        "{}: {topic} true from {} to {}: no joint states on {} received inside",
                        bag.path.display(),
                        at(s),
                        at(t),
                        hand_topic
                    ));
                }
            }
            _ => {}
        }
    }
    windows
}

/// The hold windows the finger positions give ([`segment::hold_windows`]).
fn joint_windows(
    bag: &Bag,
    columns: &Channels,
    found: &Columns<'_>,
    hand: &JointSeries,
    joint_options: &JointSegmentOptions,
    skipped: &mut Vec<String>,
) -> Result<Vec<Window>, ImportError> {
    let hand_topic = columns.hand_topic();
    // The fingers: the BH8's f1–f3 (its spread stays put, opened or
    // closed); another hand's positions on its own topic but the wrist.
    let fingers: Vec<usize> = if columns.are_bh8() {
        (0..3).filter(|&c| found.on_hand_topic(c)).collect()
    } else {
        (0..columns.len())
            .filter(|&c| {
                found.on_hand_topic(c)
                    && Some(c) != columns.wrist()
                    && columns.columns[c].value == JointValue::Position
            })
            .collect()
    };
    if fingers.is_empty() {
        return Err(ImportError::Bag {
            path: bag.path.clone(),
            reason: format!(
                "segmenting by the joints needs finger positions on the hand's topic {hand_topic}; the channels read none"
            ),
        });
    }
    let mut positions = Matrix::with_capacity(fingers.len(), hand.len());
    let mut row = vec![0.0; fingers.len()];
    for i in 0..hand.len() {
        for (value, &f) in row.iter_mut().zip(&fingers) {
            *value = found.hand_value(f, i);
        }
        positions.push_row(&row);
    }
    let (found, rejected) = segment::hold_windows(&hand.stamps_nanos, &positions, joint_options);
    for r in rejected {
        skipped.push(format!(
            "{}: topic {}: the grasp starting at {}: {}",
            bag.path.display(),
            hand_topic,
            at(r.start_nanos),
            r.reason
        ));
    }
    Ok(found.into_iter().map(|w| Window { first: w.first, last: w.last, marked: None }).collect())
}

/// Cuts contacts from hold windows of the hand series.
struct Cutter<'a> {
    bag: &'a Bag,
    options: &'a RosbagOptions,
    found: &'a Columns<'a>,
    hand: &'a JointSeries,
    hand_receive: &'a [u64],
    doubtful: &'a [u64],
}

/// The contacts cut, their kept markers in log-time order, and the fewest
/// and most samples a hold spanned.
type Cut = (Vec<ImportedContact>, Vec<KeptMarker>, Option<(usize, usize)>);

impl Cutter<'_> {
    /// A contact from each window that gives one; each that does not is named.
    fn contacts(&self, windows: &[Window], skipped: &mut Vec<String>) -> Result<Cut, ImportError> {
        let (bag, hand) = (self.bag, self.hand);
        let mut contacts = Vec::new();
        let mut markers = Vec::new();
        let mut held_range: Option<(usize, usize)> = None;
        for w in windows {
            let Some(contact) = self.contact(w, contacts.len() as u32).map_err(|why| skipped.push(why)).ok()
            else {
                continue;
            };
            let held = w.last + 1 - w.first;
            held_range = Some(held_range.map_or((held, held), |(a, b)| (a.min(held), b.max(held))));
            let at = |sample: usize| (self.hand_receive[sample], hand.stamps_nanos[sample]);
            markers.extend(
                contact.markers(at(w.first), at(w.last)).map_err(|reason| ImportError::Bag {
                    path: bag.path.clone(),
                    reason: reason.to_string(),
                })?,
            );
            contacts.push(contact);
        }
        markers.sort_by_key(|m| m.log_time);
        Ok((contacts, markers, held_range))
    }

    /// The contact of one window, or why it gives none.
    fn contact(&self, w: &Window, index: u32) -> Result<ImportedContact, String> {
        let (bag, options, hand) = (self.bag, self.options, self.hand);
        let columns = &options.channels;
        let (start, end) = (hand.stamps_nanos[w.first], hand.stamps_nanos[w.last]);
        let name = format!("the hold from {} to {}", at(start), at(end));
        // A dropped message between the hand samples just outside the hold
        // could have been one of its rows or the table state beside one.
        let before = w.first.checked_sub(1).map_or(0, |i| hand.stamps_nanos[i] + 1);
        let after = hand.stamps_nanos.get(w.last + 1).map_or(u64::MAX, |t| t - 1);
        if let Some(&d) = self.doubtful.iter().find(|d| (before..=after).contains(*d)) {
            return Err(format!(
                "{}: {name}: a message stamped {} was dropped (said above); contact left out",
                bag.path.display(),
                at(d)
            ));
        }
        let cut = self.found.cut(start, end, options.samples, HoldRows::EvenlySpaced).map_err(|reason| {
            format!(
                "{}: topic {}: {name}: {reason} ({} samples per contact)",
                bag.path.display(),
                columns.hand_topic(),
                options.samples
            )
        })?;
        if let Some(bad) = cut.matrix.values().iter().position(|v| !v.is_finite()) {
            let (row, column) = (bad / columns.len(), bad % columns.len());
            return Err(format!(
                "{}: {name}: joint '{}' is not a finite number at {}",
                bag.path.display(),
                columns.columns[column].joint,
                at(cut.stamps_nanos[row])
            ));
        }
        let (location, stops) = match (w.marked, columns.wrist()) {
            (Some(marked), _) => marked,
            (None, None) => return Err(format!("{}: {name}: no wrist yaw places it", bag.path.display())),
            // The bag does not say why fingers stopped.
            (None, Some(wrist_column)) => {
                (self.location_of(&cut.matrix, wrist_column, &name)?, [FingerStop::ForceThreshold; FINGERS])
            }
        };
        if location >= options.locations {
            return Err(format!(
                "{}: {name}: location {location} is outside 0..{}",
                bag.path.display(),
                options.locations
            ));
        }
        Ok(ImportedContact {
            index,
            location,
            wrist_yaw_rad: location as f64 * options.step_deg.to_radians(),
            stamps_nanos: cut.stamps_nanos,
            finger_stop: stops,
            matrix: cut.matrix,
        })
    }

    /// The protocol location nearest a hold's median wrist yaw, if within
    /// the tolerance.
    fn location_of(&self, matrix: &Matrix, wrist_column: usize, name: &str) -> Result<usize, String> {
        let options = self.options;
        let wrist = &options.channels.columns[wrist_column];
        let (step_rad, tolerance_rad) =
            (options.step_deg.to_radians(), options.yaw_tolerance_deg.to_radians());
        let mut yaws: Vec<f64> = matrix.column(wrist_column).collect();
        yaws.sort_by(f64::total_cmp);
        let yaw_rad = yaws[yaws.len() / 2];
        let steps = yaw_rad / step_rad;
        let nearest_step = steps.round();
        let off = (steps - nearest_step).abs() * step_rad;
        if off > tolerance_rad {
            return Err(format!(
                "{}: topic {} joint '{}': {name} is at yaw {:.3}°, {:.3}° from the nearest location (tolerance {}°)",
                self.bag.path.display(),
                wrist.topic,
                wrist.joint,
                yaw_rad.to_degrees(),
                off.to_degrees(),
                options.yaw_tolerance_deg
            ));
        }
        Ok((nearest_step as i64).rem_euclid(options.locations as i64) as usize)
    }
}

/// The import's provenance, as `import.*` metadata of the session.
fn import_extra(
    bag: &Bag,
    options: &RosbagOptions,
    segmentation: &Segmentation,
    segmented_by: &str,
    kept_channels: &[KeptChannel],
) -> BTreeMap<String, String> {
    let columns = &options.channels;
    let mut extra = BTreeMap::new();
    let mut put = |key: &str, value: String| {
        extra.insert(format!("import.{key}"), value);
    };
    put("source_blake3", bag.blake3.clone());
    put("storage", bag.storage.name().into());
    put("hand_topic", columns.hand_topic().to_owned());
    match JointMap::from_channels(columns) {
        // The BH8 named by its joints and yaw: said as they were.
        Some(map) => {
            put(
                "joints",
                format!(
                    "f1={},f2={},f3={},spread={}",
                    map.joints[0], map.joints[1], map.joints[2], map.joints[3]
                ),
            );
            put("yaw", format!("{}:{}", map.yaw_topic, map.yaw_joint));
            put("scale", format!("{:e}", map.scale));
        }
        None => put("channels", columns.describe().join(",")),
    }
    put("samples", options.samples.to_string());
    put("step_deg", options.step_deg.to_string());
    put("yaw_tolerance_deg", options.yaw_tolerance_deg.to_string());
    put("segment", segmented_by.to_owned());
    put("kept_topics", kept_channels.iter().map(|c| c.topic.as_str()).collect::<Vec<_>>().join(","));
    if let Segmentation::Joints(j) = segmentation {
        for (key, value) in j.describe() {
            put(&format!("segment.{key}"), value);
        }
    }
    extra
}

/// A bag topic as a channel of the recording: its definition as the bag
/// holds it, or feel's for the types it knows; its QoS as offered.
fn kept_channel(topic: &BagTopic) -> KeptChannel {
    let (schema_encoding, schema_data) = if topic.schema_encoding.is_empty() {
        match feel_log::schema::ros2msg_schema(&topic.type_name) {
            Some(text) => ("ros2msg".to_owned(), text.into_bytes()),
            None => (String::new(), Vec::new()),
        }
    } else {
        (topic.schema_encoding.clone(), topic.schema_data.clone())
    };
    KeptChannel {
        topic: topic.name.clone(),
        schema_name: topic.type_name.clone(),
        schema_encoding,
        schema_data,
        message_encoding: topic.serialization_format.clone(),
        metadata: topic
            .offered_qos_profiles
            .iter()
            .map(|q| ("offered_qos_profiles".to_owned(), q.clone()))
            .collect(),
    }
}

/// Merges streams, each kept in its own order, by the log time at their heads.
fn merge_by_log_time(streams: Vec<Vec<KeptMessage>>) -> Vec<KeptMessage> {
    let total = streams.iter().map(Vec::len).sum();
    let mut iters: Vec<std::iter::Peekable<std::vec::IntoIter<KeptMessage>>> =
        streams.into_iter().map(|s| s.into_iter().peekable()).collect();
    let mut out = Vec::with_capacity(total);
    loop {
        let next = iters
            .iter_mut()
            .enumerate()
            .filter_map(|(i, it)| it.peek().map(|m| (m.log_time, i)))
            .min()
            .map(|(_, i)| i);
        match next.and_then(|i| iters[i].next()) {
            Some(m) => out.push(m),
            None => return out,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topic_patterns_match_like_shell_globs() {
        assert!(topic_matches("/camera/*", "/camera/image/compressed"));
        assert!(topic_matches("/rosout", "/rosout"));
        assert!(topic_matches("*", "/diagnostics"));
        assert!(topic_matches("/diag?ostics", "/diagnostics"));
        assert!(topic_matches("/*/joint_states", "/bhand/joint_states"));
        assert!(!topic_matches("/camera/*", "/rosout"));
        assert!(!topic_matches("/rosout", "/rosout_agg"));
        assert!(!topic_matches("/a*b", "/acd"));
    }
}
