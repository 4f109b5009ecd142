//! Rust mirrors of the ROS 2 messages in `schemas/`, field for field in
//! declaration order, for CDR encoding with serde.

use serde::Serialize;

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, 0..1e9.
    pub nanosec: u32,
}

impl Time {
    /// From nanoseconds on the rig clock.
    pub fn from_nanos(stamp_nanos: u64) -> Time {
        Time { sec: (stamp_nanos / 1_000_000_000) as i32, nanosec: (stamp_nanos % 1_000_000_000) as u32 }
    }

    /// To nanoseconds; `None` for a negative time.
    pub fn to_nanos(self) -> Option<u64> {
        u64::try_from(self.sec).ok().map(|s| s * 1_000_000_000 + u64::from(self.nanosec))
    }
}

/// A stamp as UTC, RFC 3339 with milliseconds: `2025-12-06T05:46:40.000Z`
/// (stamps count from the Unix epoch; the simulator's start at 0).
pub fn utc_text(stamp_nanos: u64) -> String {
    let seconds = stamp_nanos / 1_000_000_000;
    let millis = (stamp_nanos % 1_000_000_000) / 1_000_000;
    let (days, day_seconds) = (seconds / 86_400, seconds % 86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}.{millis:03}Z",
        day_seconds / 3600,
        (day_seconds / 60) % 60,
        day_seconds % 60
    )
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Header {
    /// Stamp.
    pub stamp: Time,
    /// Frame.
    pub frame_id: String,
}

/// `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointState {
    /// Header.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions, rad or m.
    pub position: Vec<f64>,
    /// Velocities (empty: not measured).
    pub velocity: Vec<f64>,
    /// Efforts (empty: not measured).
    pub effort: Vec<f64>,
}

/// `feel_msgs/msg/Contact`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Contact {
    /// Stamp of the first (start) or last (end) hold sample.
    pub header: Header,
    /// Contact index within the session.
    pub contact_index: u32,
    /// Location index.
    pub location_index: u8,
    /// Commanded wrist yaw, rad.
    pub wrist_yaw_rad: f64,
    /// [`Contact::PHASE_START`] or [`Contact::PHASE_END`].
    pub phase: u8,
    /// Per finger, a `STOP_*` code.
    pub finger_stop: [u8; 3],
}

impl Contact {
    /// Start of a hold window.
    pub const PHASE_START: u8 = 0;
    /// End of a hold window.
    pub const PHASE_END: u8 = 1;
}

/// `feel_msgs/msg/Decision`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Decision {
    /// Stamp of the step's last hold sample.
    pub header: Header,
    /// Episode index within the session.
    pub episode: u32,
    /// Contacts made so far in this episode, from 1.
    pub step: u32,
    /// `contact_index` of the step's contact markers.
    pub contact_index: u32,
    /// Location of the step's contact.
    pub location_index: u8,
    /// Policy name.
    pub policy: String,
    /// Belief threshold.
    pub threshold: f64,
    /// Class names.
    pub classes: Vec<String>,
    /// Posterior, one per class.
    pub posterior: Vec<f64>,
    /// Interestingness per location (empty if unused).
    pub interestingness: Vec<f64>,
    /// The episode has decided.
    pub done: bool,
    /// It decided because of the cap.
    pub capped: bool,
    /// Next location, −1 when done.
    pub next_location: i16,
    /// Decided class when done, else empty.
    pub decided_class: String,
    /// Reading of Eq. 9 (`located` when recorded before the field existed).
    pub reading: String,
    /// `located` or `what-where`.
    pub perception: String,
    /// What-where: MAP yaw offset of the MAP class, location steps.
    pub yaw_offset: i16,
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

/// `geometry_msgs/msg/Transform`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Transform {
    /// Translation, m.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// Child frame.
    pub child_frame_id: String,
    /// The child in the parent.
    pub transform: Transform,
}

/// `tf2_msgs/msg/TFMessage`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TfMessage {
    /// Transforms.
    pub transforms: Vec<TransformStamped>,
}

/// `std_msgs/msg/String`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StringMessage {
    /// The text.
    pub data: String,
}

/// The transforms of a kinematic tree as one `tf2_msgs/msg/TFMessage`.
pub fn tf_message(stamp_nanos: u64, transforms: &[feel_rig::tree::FrameTransform]) -> TfMessage {
    let stamp = Time::from_nanos(stamp_nanos);
    TfMessage {
        transforms: transforms
            .iter()
            .map(|t| {
                let [x, y, z] = t.transform.translation;
                let [qx, qy, qz, qw] = t.transform.rotation;
                TransformStamped {
                    header: Header { stamp, frame_id: t.parent.into() },
                    child_frame_id: t.child.into(),
                    transform: Transform {
                        translation: Vector3 { x, y, z },
                        rotation: Quaternion { x: qx, y: qy, z: qz, w: qw },
                    },
                }
            })
            .collect(),
    }
}

/// Encodes a message as CDR (little endian, with the encapsulation header).
pub fn encode<T: Serialize>(message: &T) -> Result<Vec<u8>, cdr::Error> {
    cdr::serialize::<_, _, cdr::CdrLe>(message, cdr::Infinite)
}

/// One rig sample of `hand` as the hand's and the table's
/// `sensor_msgs/msg/JointState` (feel's joint names; the BH8's strain gauge
/// at each finger's base is its inner joint's effort) — what recordings hold
/// and what `feel rig serve` publishes.
pub fn joint_states(sample: &feel_rig::RigSample, hand: &feel_rig::Hand) -> (JointState, JointState) {
    let header = Header { stamp: Time::from_nanos(sample.stamp_nanos), frame_id: String::new() };
    let h = &sample.hand;
    let hand = JointState {
        header: header.clone(),
        name: hand.joints().iter().map(|&n| n.to_owned()).collect(),
        position: h.position.clone(),
        velocity: Vec::new(),
        effort: h.effort.clone(),
    };
    let t = &sample.table;
    let table = JointState {
        header,
        name: crate::TABLE_JOINTS.map(str::to_owned).to_vec(),
        position: vec![t.x_m, t.y_m, t.z_m, t.yaw_rad],
        velocity: Vec::new(),
        effort: Vec::new(),
    };
    (hand, table)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_print_as_utc() {
        assert_eq!(utc_text(0), "1970-01-01T00:00:00.000Z");
        assert_eq!(utc_text(1_765_000_000_123_456_789), "2025-12-06T05:46:40.123Z");
        assert_eq!(utc_text(951_782_400_000_000_000), "2000-02-29T00:00:00.000Z");
    }

    #[test]
    fn time_round_trips_nanoseconds() {
        let t = Time::from_nanos(3_020_000_000);
        assert_eq!(t, Time { sec: 3, nanosec: 20_000_000 });
        assert_eq!(t.to_nanos(), Some(3_020_000_000));
    }

    #[test]
    fn contact_round_trips_through_cdr() {
        let contact = Contact {
            header: Header { stamp: Time::from_nanos(42), frame_id: String::new() },
            contact_index: 7,
            location_index: 29,
            wrist_yaw_rad: 1.25,
            phase: Contact::PHASE_END,
            finger_stop: [0, 1, 2],
        };
        let bytes = encode(&contact).unwrap();
        // Encapsulation header: CDR little endian.
        assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
        assert_eq!(crate::cdr_read::read_contact(&bytes).unwrap(), contact);
    }
}
