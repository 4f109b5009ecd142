//! `feel import rosbag`: the joint states of a rosbag2 bag, cut into
//! contacts, as a feel session.
//!
//! The hand's `sensor_msgs/msg/JointState` topic gives fingers 1–3 and the
//! spread, picked by joint name; the wrist yaw may come from another topic.
//! Stamps are the messages' header stamps (the driver's clock). Hold windows
//! come from feel's own `/feel/contact` markers, from a `std_msgs/msg/Bool`
//! topic that is true while the hand holds (its messages have no header, so
//! such windows are matched on the bag's receive times), or from the joint
//! states alone ([`crate::segment`]). Each window's samples are resampled to
//! a fixed number of rows, evenly spaced, and its location is the protocol
//! step nearest the wrist yaw.

use std::collections::BTreeMap;
use std::path::Path;

use feel_log::cdr_read::{self, CdrReader, JointStateView};
use feel_log::{CONTACT_TOPIC, Contact};
use feel_rig::{FINGERS, FingerStop};

use crate::ImportError;
use crate::bag::{Bag, BagMessage};
use crate::segment::{self, JointSegmentOptions};
use crate::session::{ImportedContact, ImportedSession};

/// Where the matrix's joints are.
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
    /// Joint mapping.
    pub map: JointMap,
    /// Segmentation.
    pub segmentation: Segmentation,
    /// Locations of the protocol.
    pub locations: usize,
    /// Wrist yaw between locations, degrees.
    pub step_deg: f64,
    /// A hold's yaw may be this far from its location's, degrees.
    pub yaw_tolerance_deg: f64,
    /// Rows per contact.
    pub samples: usize,
}

impl Default for RosbagOptions {
    fn default() -> Self {
        RosbagOptions {
            map: JointMap::default(),
            segmentation: Segmentation::Auto,
            locations: 30,
            step_deg: 12.0,
            yaw_tolerance_deg: 3.0,
            samples: 50,
        }
    }
}

/// One bag's import: the session (without its labels) and what was skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct RosbagImport {
    /// Contacts, the source's rate and the provenance metadata.
    pub session: ImportedSession,
    /// Hand samples read.
    pub hand_samples: usize,
    /// Windows that gave no contact, and parts of the bag that could not be
    /// read, each naming the bag, topic and time.
    pub skipped: Vec<String>,
    /// How the windows were found (`markers`, `bool:/topic`, `joints`).
    pub segmented_by: String,
}

/// A time as seconds with nanoseconds.
fn at(stamp_nanos: u64) -> String {
    format!("{}.{:09} s", stamp_nanos / 1_000_000_000, stamp_nanos % 1_000_000_000)
}

/// A joint-state topic's samples of chosen joints.
#[derive(Debug, Default)]
struct Picked {
    /// Header stamps, ns.
    stamps_nanos: Vec<u64>,
    /// Receive times, ns.
    receive_nanos: Vec<u64>,
    /// Values, one row per sample.
    values: Vec<Vec<f64>>,
}

/// Collects `joints` from the joint states of `topic`; an error names the
/// topic, the joint and the time.
struct JointPicker<'a> {
    topic: &'a str,
    joints: Vec<&'a str>,
    scale: f64,
    /// Names of the last message and where the joints are among them.
    cached: Option<(Vec<String>, Vec<usize>)>,
    picked: Picked,
}

impl<'a> JointPicker<'a> {
    fn new(topic: &'a str, joints: Vec<&'a str>, scale: f64) -> Self {
        JointPicker { topic, joints, scale, cached: None, picked: Picked::default() }
    }

    fn add(&mut self, message: &BagMessage) -> Result<(), String> {
        if message.topic.type_name != feel_log::JOINT_STATE_TYPE {
            return Err(format!(
                "topic {} is {}, not {}",
                self.topic,
                message.topic.type_name,
                feel_log::JOINT_STATE_TYPE
            ));
        }
        let state = JointStateView::read(message.data).map_err(|e| {
            format!(
                "topic {}: the message received at {} does not decode: {e}",
                self.topic,
                at(message.receive_nanos)
            )
        })?;
        let stamp = state.stamp.to_nanos().ok_or_else(|| {
            format!(
                "topic {}: the message received at {} has a negative stamp",
                self.topic,
                at(message.receive_nanos)
            )
        })?;
        let fresh = match &self.cached {
            Some((names, _)) => !state.names.equals(names),
            None => true,
        };
        if fresh {
            let names: Vec<String> = state.names.iter().map(str::to_owned).collect();
            let mut indexes = Vec::with_capacity(self.joints.len());
            for joint in &self.joints {
                let index = names.iter().position(|n| n == joint).ok_or_else(|| {
                    format!(
                        "topic {}: no joint '{joint}' in the message stamped {} (it has: {})",
                        self.topic,
                        at(stamp),
                        names.join(", ")
                    )
                })?;
                indexes.push(index);
            }
            self.cached = Some((names, indexes));
        }
        let Some((_, indexes)) = &self.cached else { return Ok(()) };
        if state.position.len() != state.names.len() {
            return Err(format!(
                "topic {}: the message stamped {} has {} positions for {} joints",
                self.topic,
                at(stamp),
                state.position.len(),
                state.names.len()
            ));
        }
        self.picked.stamps_nanos.push(stamp);
        self.picked.receive_nanos.push(message.receive_nanos);
        self.picked.values.push(indexes.iter().map(|&i| state.position.get(i) * self.scale).collect());
        Ok(())
    }

    /// The samples in stamp order; equal stamps keep the first.
    fn finish(self, skipped: &mut Vec<String>, bag: &Path) -> Picked {
        let p = self.picked;
        let mut order: Vec<usize> = (0..p.stamps_nanos.len()).collect();
        order.sort_by_key(|&i| (p.stamps_nanos[i], i));
        let backwards = order.windows(2).filter(|w| w[1] < w[0]).count();
        if backwards > 0 {
            skipped.push(format!(
                "{}: topic {}: {backwards} messages arrived with stamps earlier than the one before; put in stamp order",
                bag.display(),
                self.topic
            ));
        }
        let mut out = Picked::default();
        for i in order {
            if out.stamps_nanos.last() == Some(&p.stamps_nanos[i]) {
                skipped.push(format!(
                    "{}: topic {}: two messages stamped {}; the second was dropped",
                    bag.display(),
                    self.topic,
                    at(p.stamps_nanos[i])
                ));
                continue;
            }
            out.stamps_nanos.push(p.stamps_nanos[i]);
            out.receive_nanos.push(p.receive_nanos[i]);
            out.values.push(p.values[i].clone());
        }
        out
    }
}

/// A hold window as a range of stamps and, if a marker said, its location
/// and finger stops.
struct Window {
    first: usize,
    last: usize,
    marked: Option<(usize, [FingerStop; FINGERS])>,
}

/// Imports one bag.
pub fn import_bag(bag: &Bag, options: &RosbagOptions) -> Result<RosbagImport, ImportError> {
    let bag_error = |reason: String| ImportError::Bag { path: bag.path.clone(), reason };
    if options.samples == 0 || options.samples > 100_000 {
        return Err(bag_error(format!("--samples {} is not 1..=100000", options.samples)));
    }
    let map = &options.map;
    let topics = bag.topics()?;
    let names: Vec<&str> = topics.iter().map(|t| t.name.as_str()).collect();
    for topic in [&map.hand_topic, &map.yaw_topic] {
        if !names.contains(&topic.as_str()) {
            return Err(bag_error(format!("no topic {topic} (the bag has: {})", names.join(", "))));
        }
    }
    let segmentation = match &options.segmentation {
        Segmentation::Auto if names.contains(&CONTACT_TOPIC) => Segmentation::FeelMarkers,
        Segmentation::Auto => Segmentation::Joints(JointSegmentOptions::default()),
        Segmentation::FeelMarkers if !names.contains(&CONTACT_TOPIC) => {
            return Err(bag_error(format!("no topic {CONTACT_TOPIC} to take the hold windows from")));
        }
        Segmentation::BoolTopic(t) if !names.contains(&t.as_str()) => {
            return Err(bag_error(format!(
                "no topic {t} to take the hold windows from (the bag has: {})",
                names.join(", ")
            )));
        }
        other => other.clone(),
    };
    let marker_topic = match &segmentation {
        Segmentation::FeelMarkers => Some(CONTACT_TOPIC.to_owned()),
        Segmentation::BoolTopic(t) => Some(t.clone()),
        _ => None,
    };

    let same_topic = map.yaw_topic == map.hand_topic;
    let mut hand_joints: Vec<&str> = map.joints.iter().map(String::as_str).collect();
    if same_topic {
        hand_joints.push(&map.yaw_joint);
    }
    let mut hand = JointPicker::new(&map.hand_topic, hand_joints, map.scale);
    let mut yaw = JointPicker::new(&map.yaw_topic, vec![map.yaw_joint.as_str()], map.scale);
    let mut feel_markers: Vec<Contact> = Vec::new();
    let mut bool_edges: Vec<(u64, bool)> = Vec::new();
    let mut wanted = vec![map.hand_topic.as_str(), map.yaw_topic.as_str()];
    if let Some(t) = &marker_topic {
        wanted.push(t);
    }
    let report = bag.read(&wanted, &mut |message| {
        let topic = message.topic.name.as_str();
        if topic == map.hand_topic {
            hand.add(&message)?;
        } else if topic == map.yaw_topic {
            yaw.add(&message)?;
        }
        if Some(topic) == marker_topic.as_deref() {
            match &segmentation {
                Segmentation::FeelMarkers => {
                    feel_markers.push(cdr_read::read_contact(message.data).map_err(|e| {
                        format!(
                            "topic {topic}: the message received at {} does not decode: {e}",
                            at(message.receive_nanos)
                        )
                    })?)
                }
                _ => {
                    if message.topic.type_name != "std_msgs/msg/Bool" {
                        return Err(format!(
                            "topic {topic} is {}, not std_msgs/msg/Bool",
                            message.topic.type_name
                        ));
                    }
                    let value = CdrReader::new(message.data).and_then(|mut r| r.bool()).map_err(|e| {
                        format!(
                            "topic {topic}: the message received at {} does not decode: {e}",
                            at(message.receive_nanos)
                        )
                    })?;
                    bool_edges.push((message.receive_nanos, value));
                }
            }
        }
        Ok(())
    })?;
    let mut skipped: Vec<String> = report.damage;
    let hand = hand.finish(&mut skipped, &bag.path);
    let yaw = if same_topic { None } else { Some(yaw.finish(&mut skipped, &bag.path)) };
    if hand.stamps_nanos.len() < 2 {
        return Err(bag_error(format!(
            "topic {}: {} joint states, too few to import",
            map.hand_topic,
            hand.stamps_nanos.len()
        )));
    }
    let yaw_at = |stamp: u64| -> f64 {
        match &yaw {
            None => {
                let i = hand.stamps_nanos.partition_point(|&s| s < stamp).min(hand.stamps_nanos.len() - 1);
                hand.values[i][4]
            }
            Some(y) => nearest(&y.stamps_nanos, stamp).map_or(f64::NAN, |i| y.values[i][0]),
        }
    };
    if yaw.as_ref().is_some_and(|y| y.stamps_nanos.is_empty()) {
        return Err(bag_error(format!("topic {}: no joint states", map.yaw_topic)));
    }

    // The windows, as sample ranges of the hand series.
    let mut windows: Vec<Window> = Vec::new();
    let segmented_by = match &segmentation {
        Segmentation::FeelMarkers => {
            let mut open: Option<&Contact> = None;
            for m in &feel_markers {
                match (m.phase, open) {
                    (Contact::PHASE_START, _) => open = Some(m),
                    (Contact::PHASE_END, Some(s)) if s.contact_index == m.contact_index => {
                        open = None;
                        let (Some(a), Some(b)) = (s.header.stamp.to_nanos(), m.header.stamp.to_nanos())
                        else {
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
                                map.hand_topic
                            ));
                            continue;
                        }
                        windows.push(Window {
                            first,
                            last: last - 1,
                            marked: Some((usize::from(s.location_index), stops)),
                        });
                    }
                    _ => {}
                }
            }
            "markers".to_owned()
        }
        Segmentation::BoolTopic(topic) => {
            let mut start: Option<u64> = None;
            for &(t, holding) in &bool_edges {
                match (holding, start) {
                    (true, None) => start = Some(t),
                    (false, Some(s)) => {
                        start = None;
                        let first = hand.receive_nanos.partition_point(|&r| r < s);
                        let last = hand.receive_nanos.partition_point(|&r| r <= t);
                        if last > first {
                            windows.push(Window { first, last: last - 1, marked: None });
                        } else {
                            skipped.push(format!(
                                "{}: {topic} true from {} to {}: no joint states on {} received inside",
                                bag.path.display(),
                                at(s),
                                at(t),
                                map.hand_topic
                            ));
                        }
                    }
                    _ => {}
                }
            }
            format!("bool:{topic}")
        }
        Segmentation::Joints(joint_options) => {
            let fingers: Vec<[f64; 3]> = hand.values.iter().map(|v| [v[0], v[1], v[2]]).collect();
            let (found, rejected) = segment::hold_windows(&hand.stamps_nanos, &fingers, joint_options);
            for r in rejected {
                skipped.push(format!(
                    "{}: topic {}: the grasp starting at {}: {}",
                    bag.path.display(),
                    map.hand_topic,
                    at(r.start_nanos),
                    r.reason
                ));
            }
            windows.extend(found.into_iter().map(|w| Window { first: w.first, last: w.last, marked: None }));
            "joints".to_owned()
        }
        Segmentation::Auto => unreachable!("resolved above"),
    };

    let step_rad = options.step_deg.to_radians();
    let tolerance_rad = options.yaw_tolerance_deg.to_radians();
    let mut contacts = Vec::new();
    for w in &windows {
        let (start, end) = (hand.stamps_nanos[w.first], hand.stamps_nanos[w.last]);
        let held = w.last + 1 - w.first;
        let name = format!("the hold from {} to {}", at(start), at(end));
        if held < options.samples {
            skipped.push(format!(
                "{}: topic {}: {name} has {held} joint states, fewer than --samples {}",
                bag.path.display(),
                map.hand_topic,
                options.samples
            ));
            continue;
        }
        let rows: Vec<usize> = (0..options.samples).map(|k| w.first + k * held / options.samples).collect();
        let mut matrix = Vec::with_capacity(rows.len());
        let mut stamps = Vec::with_capacity(rows.len());
        for &i in &rows {
            let v = &hand.values[i];
            matrix.push([v[0], v[1], v[2], v[3], yaw_at(hand.stamps_nanos[i])]);
            stamps.push(hand.stamps_nanos[i]);
        }
        if let Some(bad) = matrix.iter().flatten().position(|v| !v.is_finite()) {
            let (row, column) = (bad / 5, bad % 5);
            let joint = if column < 4 { &map.joints[column] } else { &map.yaw_joint };
            skipped.push(format!(
                "{}: {name}: joint '{joint}' is not a finite number at {}",
                bag.path.display(),
                at(stamps[row])
            ));
            continue;
        }
        let mut yaws: Vec<f64> = matrix.iter().map(|r| r[4]).collect();
        yaws.sort_by(f64::total_cmp);
        let yaw_rad = yaws[yaws.len() / 2];
        let (location, stops) = match w.marked {
            Some(marked) => marked,
            None => {
                let steps = yaw_rad / step_rad;
                let nearest_step = steps.round();
                let off = (steps - nearest_step).abs() * step_rad;
                if off > tolerance_rad {
                    skipped.push(format!(
                        "{}: topic {} joint '{}': {name} is at yaw {:.3}°, {:.3}° from the nearest location (tolerance {}°)",
                        bag.path.display(),
                        map.yaw_topic,
                        map.yaw_joint,
                        yaw_rad.to_degrees(),
                        off.to_degrees(),
                        options.yaw_tolerance_deg
                    ));
                    continue;
                }
                let location = (nearest_step as i64).rem_euclid(options.locations as i64) as usize;
                // The bag does not say why fingers stopped.
                (location, [FingerStop::ForceThreshold; FINGERS])
            }
        };
        if location >= options.locations {
            skipped.push(format!(
                "{}: {name}: location {location} is outside 0..{}",
                bag.path.display(),
                options.locations
            ));
            continue;
        }
        contacts.push(ImportedContact {
            index: contacts.len() as u32,
            location,
            wrist_yaw_rad: location as f64 * step_rad,
            stamps_nanos: stamps,
            finger_stop: stops,
            matrix,
        });
    }

    // The hand's median sampling period gives the session's rate.
    let mut periods: Vec<u64> = hand.stamps_nanos.windows(2).map(|w| w[1] - w[0]).collect();
    periods.sort_unstable();
    let period = periods[periods.len() / 2].max(1);
    let rate_hz = ((1e9 / period as f64).round() as u32).max(1);

    let mut extra = BTreeMap::new();
    let mut put = |key: &str, value: String| {
        extra.insert(format!("import.{key}"), value);
    };
    put("source_blake3", bag.blake3.clone());
    put("storage", bag.storage.name().into());
    put("hand_topic", map.hand_topic.clone());
    put(
        "joints",
        format!("f1={},f2={},f3={},spread={}", map.joints[0], map.joints[1], map.joints[2], map.joints[3]),
    );
    put("yaw", format!("{}:{}", map.yaw_topic, map.yaw_joint));
    put("scale", format!("{:e}", map.scale));
    put("samples", options.samples.to_string());
    put("step_deg", options.step_deg.to_string());
    put("yaw_tolerance_deg", options.yaw_tolerance_deg.to_string());
    put("segment", segmented_by.clone());
    if let Segmentation::Joints(j) = &segmentation {
        for (key, value) in j.describe() {
            put(&format!("segment.{key}"), value);
        }
    }
    Ok(RosbagImport {
        session: ImportedSession {
            object: String::new(),
            session: 0,
            source: bag.path.display().to_string(),
            locations: options.locations,
            rate_hz,
            extra,
            contacts,
        },
        hand_samples: hand.stamps_nanos.len(),
        skipped,
        segmented_by,
    })
}

/// Index of the stamp nearest `stamp` in sorted `stamps`.
fn nearest(stamps: &[u64], stamp: u64) -> Option<usize> {
    if stamps.is_empty() {
        return None;
    }
    let i = stamps.partition_point(|&s| s < stamp);
    if i == 0 {
        return Some(0);
    }
    if i == stamps.len() {
        return Some(i - 1);
    }
    Some(if stamps[i] - stamp < stamp - stamps[i - 1] { i } else { i - 1 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_picks_the_closer_stamp() {
        let stamps = [10, 20, 30];
        assert_eq!(nearest(&stamps, 0), Some(0));
        assert_eq!(nearest(&stamps, 14), Some(0));
        assert_eq!(nearest(&stamps, 16), Some(1));
        assert_eq!(nearest(&stamps, 99), Some(2));
        assert_eq!(nearest(&[], 5), None);
    }
}
