//! The rig file (`--rig-config FILE.toml`): topics, joints, rates,
//! thresholds and timeouts of a hand and a table behind ROS 2 drivers. Every
//! key has a default (a BH8 on feel's simulated table, as `feel rig serve`
//! offers it); `docs/rig-ros2.toml` is the commented example.

use std::collections::BTreeMap;
use std::path::Path;

use std::sync::Arc;

use feel_log::{Channels, JointValue};
use feel_rig::{CustomHand, FINGERS, Hand, HandColumn, Protocol};
use serde::Deserialize;

use crate::Ros2Error;

/// The hand: its state and command topics and how feel closes it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HandConfig {
    /// `sensor_msgs/msg/JointState` of the hand.
    pub state_topic: String,
    /// `std_msgs/msg/Float64MultiArray` to the hand's forward position controller.
    pub command_topic: String,
    /// The controller's joints, in its order: a finger's name gets the
    /// finger's command, any other joint the spread.
    pub command_joints: Vec<String>,
    /// The closing joint of each finger: its command advances while
    /// closing, its effort is compared with the force threshold. The BH8's
    /// three inner links (their positions are the matrix's finger columns);
    /// another hand's (with `channels`) any number of them.
    pub fingers: Vec<String>,
    /// The spread joint (the matrix's spread column).
    pub spread: String,
    /// A second spread joint, if the driver reports one.
    pub spread_2: Option<String>,
    /// Outer-link joints of fingers 1–3, if the driver reports them.
    pub outer: Option<[String; 3]>,
    /// Joint-state rate, Hz.
    pub rate_hz: u32,
    /// Commanded spread, rad.
    pub spread_rad: f64,
    /// A finger stops closing once its effort exceeds this.
    pub force_threshold: f64,
    /// How far a closing finger's command advances per joint state, rad.
    pub close_step_rad: f64,
    /// A finger at this angle has closed fully (travel limit), rad.
    pub travel_limit_rad: f64,
    /// Fingers below this angle are open, rad.
    pub open_below_rad: f64,
    /// Joint states between the last finger stopping and the hold.
    pub settle_samples: usize,
    /// Another hand than the BH8: its channels, the contact matrix's
    /// columns, as `feel import rosbag --channels` takes them
    /// (`NAME=JOINT[:effort][*SCALE][@UNIT]`, comma-separated; a joint is on
    /// `state_topic`, and `yaw=TABLE_STATE_TOPIC:YAW_JOINT` is the table's
    /// wrist yaw). Unset: the BH8, whose channels are `fingers`, `spread`
    /// and the wrist yaw.
    pub channels: Option<String>,
    /// With `channels`: the hand joints recorded, in order. Default: every
    /// joint that `channels`, `fingers` and `command_joints` name, in that
    /// order.
    pub joints: Option<Vec<String>>,
    /// A finger's command when open; it closes from here toward
    /// `travel_limit_rad` (the BH8: 0 rad; a gripper reporting its jaws'
    /// opening: the opening's maximum, closing toward 0).
    pub open_position: f64,
}

impl HandConfig {
    /// Which way closing runs from `open_position` toward
    /// `travel_limit_rad`: 1 toward larger values (the BH8), −1 toward
    /// smaller (a gripper reporting its opening).
    pub fn closing_sign(&self) -> f64 {
        (self.travel_limit_rad - self.open_position).signum()
    }
}

impl Default for HandConfig {
    fn default() -> Self {
        let names = feel_log::HAND_JOINTS;
        HandConfig {
            state_topic: feel_log::HAND_TOPIC.into(),
            command_topic: "/hand_controller/commands".into(),
            command_joints: [names[2], names[3], names[4], names[0], names[1]].map(str::to_owned).to_vec(),
            fingers: [names[2], names[3], names[4]].map(str::to_owned).to_vec(),
            spread: names[0].into(),
            spread_2: Some(names[1].into()),
            outer: Some([names[5], names[6], names[7]].map(str::to_owned)),
            rate_hz: 50,
            spread_rad: 60f64.to_radians(),
            force_threshold: 600.0,
            close_step_rad: 0.016,
            travel_limit_rad: 140f64.to_radians(),
            open_below_rad: 0.02,
            settle_samples: 1,
            channels: None,
            joints: None,
            open_position: 0.0,
        }
    }
}

/// The positioning table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TableConfig {
    /// `sensor_msgs/msg/JointState` of the table.
    pub state_topic: String,
    /// `std_msgs/msg/Float64MultiArray` to the table's forward position controller.
    pub command_topic: String,
    /// x, y, z and yaw joints, in the controller's order.
    pub joints: [String; 4],
    /// x and y the table holds, m.
    pub x_m: f64,
    /// See `x_m`.
    pub y_m: f64,
    /// Height of home (fingers clear of the object), m.
    pub home_z_m: f64,
    /// Height of the target (the hand around the object), m.
    pub target_z_m: f64,
    /// The table has reached its yaw within this, rad.
    pub yaw_tolerance_rad: f64,
    /// The table has reached its height within this, m.
    pub z_tolerance_m: f64,
}

impl Default for TableConfig {
    fn default() -> Self {
        TableConfig {
            state_topic: feel_log::TABLE_TOPIC.into(),
            command_topic: "/table_controller/commands".into(),
            joints: feel_log::TABLE_JOINTS.map(str::to_owned),
            x_m: 0.0,
            y_m: 0.0,
            home_z_m: 0.18,
            target_z_m: 0.15,
            yaw_tolerance_rad: 0.1f64.to_radians(),
            z_tolerance_m: 0.0005,
        }
    }
}

/// How long feel waits.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TimeoutConfig {
    /// No joint state for this long: the driver has stopped, s.
    pub state_s: f64,
    /// A table move or the opening of the fingers, at most, s of rig time.
    pub move_s: f64,
    /// Closing the fingers, at most, s of rig time.
    pub close_s: f64,
}

impl Default for TimeoutConfig {
    fn default() -> Self {
        TimeoutConfig { state_s: 2.0, move_s: 20.0, close_s: 10.0 }
    }
}

/// Zenoh endpoints in the rig file (the command line overrides them).
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ZenohConfig {
    /// Endpoints to connect to.
    pub connect: Option<Vec<String>>,
    /// Endpoints to listen on.
    pub listen: Option<Vec<String>>,
    /// ROS domain id.
    pub domain_id: Option<u32>,
    /// The attachment layout feel writes: `auto` (follow the graph),
    /// `keyed` (rmw_zenoh 0.2.0–0.2.3) or `compact` (0.2.4 and later).
    pub attachment: Option<crate::node::AttachmentChoice>,
}

/// The exploration protocol the rig runs (the paper's 30 locations 12°
/// apart, 50 samples per hold, by default): written into every recording,
/// and checked against a model's where the two meet.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ProtocolConfig {
    /// Locations around the object.
    pub locations: usize,
    /// Wrist yaw between consecutive locations, degrees.
    pub location_step_deg: f64,
    /// Joint states recorded in each hold window.
    pub samples_per_contact: usize,
}

impl Default for ProtocolConfig {
    fn default() -> Self {
        let p = Protocol::default();
        ProtocolConfig {
            locations: p.locations,
            location_step_deg: p.location_step_deg,
            samples_per_contact: p.samples_per_contact,
        }
    }
}

/// A whole rig file.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RigConfig {
    /// Zenoh endpoints.
    pub zenoh: ZenohConfig,
    /// The hand.
    pub hand: HandConfig,
    /// The table.
    pub table: TableConfig,
    /// Timeouts.
    pub timeouts: TimeoutConfig,
    /// The protocol.
    pub protocol: ProtocolConfig,
}

impl RigConfig {
    /// The protocol the rig file asks for.
    pub fn protocol(&self) -> Protocol {
        Protocol {
            locations: self.protocol.locations,
            location_step_deg: self.protocol.location_step_deg,
            samples_per_contact: self.protocol.samples_per_contact,
        }
    }

    /// The joint names the hand's and the table's states carry, in the
    /// order of feel's own (`feel_log::HAND_JOINTS`, `TABLE_JOINTS`): what
    /// `feel rig serve` publishes. Joints the file does not name (a second
    /// spread, the outer links) keep feel's names.
    pub fn state_names(&self) -> ([String; 8], [String; 4]) {
        let h = &self.hand;
        let own = feel_log::HAND_JOINTS.map(str::to_owned);
        let outer = h.outer.clone().unwrap_or_else(|| [own[5].clone(), own[6].clone(), own[7].clone()]);
        let hand = [
            h.spread.clone(),
            h.spread_2.clone().unwrap_or_else(|| own[1].clone()),
            h.fingers.first().cloned().unwrap_or_else(|| own[2].clone()),
            h.fingers.get(1).cloned().unwrap_or_else(|| own[3].clone()),
            h.fingers.get(2).cloned().unwrap_or_else(|| own[4].clone()),
            outer[0].clone(),
            outer[1].clone(),
            outer[2].clone(),
        ];
        (hand, self.table.joints.clone())
    }

    /// Reads and checks a rig file.
    pub fn read(path: &Path) -> Result<RigConfig, Ros2Error> {
        let bad = |reason: String| Ros2Error::Config { path: path.into(), reason };
        let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
        let config: RigConfig = toml::from_str(&text).map_err(|e| bad(e.to_string()))?;
        config.check().map_err(bad)?;
        Ok(config)
    }

    /// Every value usable.
    pub fn check(&self) -> Result<(), String> {
        let h = &self.hand;
        let t = &self.table;
        let positive = [
            ("hand.force_threshold", h.force_threshold),
            ("hand.close_step_rad", h.close_step_rad),
            ("hand.open_below_rad", h.open_below_rad),
            ("table.yaw_tolerance_rad", t.yaw_tolerance_rad),
            ("table.z_tolerance_m", t.z_tolerance_m),
            ("timeouts.state_s", self.timeouts.state_s),
            ("timeouts.move_s", self.timeouts.move_s),
            ("timeouts.close_s", self.timeouts.close_s),
        ];
        for (key, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(format!("{key} = {value} must be a positive number"));
            }
        }
        for (key, value) in [
            ("table.home_z_m", t.home_z_m),
            ("table.target_z_m", t.target_z_m),
            ("hand.spread_rad", h.spread_rad),
            ("hand.open_position", h.open_position),
            ("hand.travel_limit_rad", h.travel_limit_rad),
        ] {
            if !value.is_finite() {
                return Err(format!("{key} = {value} is not a number"));
            }
        }
        let p = &self.protocol;
        if !(1..=256).contains(&p.locations) {
            return Err(format!("protocol.locations = {} is not 1..=256", p.locations));
        }
        if !(p.location_step_deg.is_finite() && p.location_step_deg > 0.0 && p.location_step_deg <= 360.0) {
            return Err(format!("protocol.location_step_deg = {} is not in (0, 360]", p.location_step_deg));
        }
        if !(1..=100_000).contains(&p.samples_per_contact) {
            return Err(format!(
                "protocol.samples_per_contact = {} is not 1..=100000",
                p.samples_per_contact
            ));
        }
        if h.channels.is_none() && h.fingers.len() != FINGERS {
            return Err(format!(
                "hand.fingers names {} joints: the BH8 has 3 (another hand names its hand.channels)",
                h.fingers.len()
            ));
        }
        if h.fingers.is_empty() || h.fingers.len() > 64 {
            return Err(format!("hand.fingers names {} joints, not 1 to 64", h.fingers.len()));
        }
        if h.channels.is_none() && (h.joints.is_some() || h.open_position != 0.0) {
            return Err(
                "hand.joints and hand.open_position go with hand.channels (another hand than the BH8)".into(),
            );
        }
        if h.travel_limit_rad == h.open_position {
            return Err(format!(
                "hand.travel_limit_rad = hand.open_position = {}: the fingers cannot close",
                h.open_position
            ));
        }
        if h.channels.is_some() {
            self.hand_profile()?;
        }
        let mut names: Vec<&String> = h.fingers.iter().chain([&h.spread]).collect();
        names.extend(h.spread_2.iter());
        names.extend(h.outer.iter().flatten());
        for (i, name) in names.iter().enumerate() {
            if names[..i].contains(name) {
                return Err(format!("hand joint '{name}' is named twice"));
            }
        }
        for (i, name) in t.joints.iter().enumerate() {
            if t.joints[..i].contains(name) {
                return Err(format!("table joint '{name}' is named twice"));
            }
        }
        if !(1..=10_000).contains(&h.rate_hz) {
            return Err(format!("hand.rate_hz = {} is not 1..=10000", h.rate_hz));
        }
        if h.settle_samples > 1000 {
            return Err(format!("hand.settle_samples = {} is more than 1000", h.settle_samples));
        }
        if h.command_joints.is_empty() {
            return Err("hand.command_joints is empty".into());
        }
        for topic in [&h.state_topic, &h.command_topic, &t.state_topic, &t.command_topic] {
            if !topic.starts_with('/') || topic.len() < 2 || topic.contains(['*', '$', '?', '#', ' ']) {
                return Err(format!("topic '{topic}' is not an absolute ROS 2 topic name"));
            }
        }
        Ok(())
    }

    /// The hand the file describes: the BH8 without `hand.channels`, else
    /// its own joints, channels and fingers.
    pub fn hand_profile(&self) -> Result<Hand, String> {
        let h = &self.hand;
        let Some(spec) = &h.channels else { return Ok(Hand::Bh8) };
        let channels = Channels::parse(spec, &h.state_topic).map_err(|e| format!("hand.channels: {e}"))?;
        let joints: Vec<String> = match &h.joints {
            Some(joints) => joints.clone(),
            None => {
                let mut joints: Vec<String> = Vec::new();
                let named = channels
                    .columns
                    .iter()
                    .filter(|c| c.topic == h.state_topic)
                    .map(|c| &c.joint)
                    .chain(&h.fingers)
                    .chain(&h.command_joints);
                for joint in named {
                    if !joints.contains(joint) {
                        joints.push(joint.clone());
                    }
                }
                joints
            }
        };
        for (i, joint) in joints.iter().enumerate() {
            if joint.is_empty() || joints[..i].contains(joint) {
                return Err(format!("hand.joints: '{joint}' is empty or named twice"));
            }
        }
        if joints.len() > 1024 {
            return Err(format!("hand.joints names {} joints, more than 1024", joints.len()));
        }
        let index = |joint: &str, what: &str| {
            joints.iter().position(|j| j == joint).ok_or_else(|| {
                format!("{what} '{joint}' is not one of the recorded hand.joints [{}]", joints.join(", "))
            })
        };
        let mut columns = Vec::with_capacity(channels.len());
        for c in &channels.columns {
            let joint = if c.topic == h.state_topic {
                Some(index(&c.joint, &format!("hand.channels: channel {}'s joint", c.name))?)
            } else if c.topic == self.table.state_topic && c.joint == self.table.joints[3] {
                None
            } else {
                return Err(format!(
                    "hand.channels: channel {} reads {}:{}; a channel reads a joint of {} or the table's yaw ({}:{})",
                    c.name, c.topic, c.joint, h.state_topic, self.table.state_topic, self.table.joints[3]
                ));
            };
            columns.push(HandColumn {
                name: c.name.clone().into(),
                joint,
                effort: c.value == JointValue::Effort,
                scale: c.scale,
                unit: c.unit.clone().into(),
            });
        }
        let closing =
            h.fingers.iter().map(|f| index(f, "hand.fingers: joint")).collect::<Result<Vec<_>, _>>()?;
        Ok(Hand::Custom(Arc::new(CustomHand {
            joints,
            columns,
            closing,
            hold_tolerance: 0.2 * (h.travel_limit_rad - h.open_position).abs(),
        })))
    }

    /// The file's values as sorted key–value pairs, for the session metadata.
    pub fn params(&self) -> BTreeMap<String, String> {
        let h = &self.hand;
        let t = &self.table;
        let mut p = BTreeMap::new();
        let mut put = |k: &str, v: String| {
            p.insert(k.to_owned(), v);
        };
        put("hand.state_topic", h.state_topic.clone());
        put("hand.command_topic", h.command_topic.clone());
        put("hand.command_joints", h.command_joints.join(","));
        put("hand.fingers", h.fingers.join(","));
        put("hand.spread", h.spread.clone());
        put("hand.rate_hz", h.rate_hz.to_string());
        put("hand.spread_rad", format!("{:e}", h.spread_rad));
        put("hand.force_threshold", format!("{:e}", h.force_threshold));
        put("hand.close_step_rad", format!("{:e}", h.close_step_rad));
        put("hand.travel_limit_rad", format!("{:e}", h.travel_limit_rad));
        put("hand.open_below_rad", format!("{:e}", h.open_below_rad));
        put("hand.settle_samples", h.settle_samples.to_string());
        // Another hand's profile (the BH8's files keep their keys).
        if let Some(channels) = &h.channels {
            put("hand.channels", channels.clone());
            put("hand.open_position", format!("{:e}", h.open_position));
            if let Ok(hand) = self.hand_profile() {
                put("hand.joints", hand.joints().join(","));
            }
        }
        put("table.state_topic", t.state_topic.clone());
        put("table.command_topic", t.command_topic.clone());
        put("table.joints", t.joints.join(","));
        put("table.home_z_m", format!("{:e}", t.home_z_m));
        put("table.target_z_m", format!("{:e}", t.target_z_m));
        put("table.yaw_tolerance_rad", format!("{:e}", t.yaw_tolerance_rad));
        put("table.z_tolerance_m", format!("{:e}", t.z_tolerance_m));
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_example_file_is_the_defaults() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/rig-ros2.toml");
        let read = RigConfig::read(&path).unwrap();
        assert_eq!(read.hand, HandConfig::default());
        assert_eq!(read.table, TableConfig::default());
        assert_eq!(read.timeouts, TimeoutConfig::default());
        assert_eq!(read.protocol(), Protocol::default());
        assert_eq!(read.state_names().0, feel_log::HAND_JOINTS.map(str::to_owned));
        assert_eq!(read.state_names().1, feel_log::TABLE_JOINTS.map(str::to_owned));
        assert_eq!(read.hand_profile().unwrap(), Hand::Bh8);
        // The gripper's file: its own joints, channels and one closing drive.
        let gripper = RigConfig::read(&path.with_file_name("rig-ros2-gripper.toml")).unwrap();
        let Hand::Custom(hand) = gripper.hand_profile().unwrap() else { panic!("not another hand") };
        assert_eq!(hand.joints, ["gripper_finger_joint1", "gripper_finger_joint2"]);
        assert_eq!(hand.closing, [0]);
        let names: Vec<&str> = hand.columns.iter().map(|c| c.name.as_ref()).collect();
        assert_eq!(names, ["width", "yaw"]);
        assert_eq!(
            (hand.columns[0].joint, hand.columns[0].scale, hand.columns[1].joint),
            (Some(0), 2.0, None)
        );
        assert_eq!(
            gripper.params().get("hand.joints").map(String::as_str),
            Some("gripper_finger_joint1,gripper_finger_joint2")
        );
    }

    #[test]
    fn bad_files_name_the_key() {
        let scratch = tempfile::Builder::new().prefix("feel-ros2-config-").tempdir().unwrap();
        let dir = scratch.path();
        for (text, expected) in [
            ("[hand]\nforce_threshold = -1\n", "hand.force_threshold = -1"),
            ("[hand]\nthreshold = 5\n", "unknown field `threshold`"),
            ("[table]\nstate_topic = \"joint_states\"\n", "'joint_states' is not an absolute"),
            ("[hand\n", "TOML parse error"),
            ("[protocol]\nlocations = 0\n", "protocol.locations = 0"),
            ("[protocol]\nsamples_per_contact = 0\n", "protocol.samples_per_contact = 0"),
            ("[table]\njoints = [\"x\", \"x\", \"z\", \"yaw\"]\n", "table joint 'x' is named twice"),
            ("[hand]\nfingers = [\"a\"]\n", "hand.fingers names 1 joints: the BH8 has 3"),
            ("[hand]\nopen_position = 0.08\n", "hand.joints and hand.open_position go with hand.channels"),
            (
                "[hand]\nchannels = \"w=jaw\"\nfingers = [\"jaw\"]\njoints = [\"other\"]\n",
                "channel w's joint 'jaw' is not one of the recorded hand.joints [other]",
            ),
            (
                "[hand]\nchannels = \"w=jaw, z=/table/joint_states:table_z\"\nfingers = [\"jaw\"]\n",
                "channel z reads /table/joint_states:table_z",
            ),
            ("[hand]\nchannels = \"w=jaw@m s\"\nfingers = [\"jaw\"]\n", "is not a unit"),
        ] {
            let path = dir.join("rig.toml");
            std::fs::write(&path, text).unwrap();
            let err = RigConfig::read(&path).unwrap_err().to_string();
            assert!(err.contains("rig.toml") && err.contains(expected), "{text}: {err}");
        }
    }
}
