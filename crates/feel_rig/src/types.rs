use std::collections::BTreeMap;

/// The six object classes of the paper, in class order (METHOD.md §1).
pub const OBJECT_NAMES: [&str; 6] = ["triangle", "cylinder", "ball1", "ball2", "box1", "box2"];

/// Number of fingers on the BH8 (and slots in a contact message's
/// `finger_stop`).
pub const FINGERS: usize = 3;

/// Class index of an object name, if it is one of [`OBJECT_NAMES`].
pub fn object_index(name: &str) -> Option<usize> {
    OBJECT_NAMES.iter().position(|&n| n == name)
}

/// The hand's joint readings at one instant, in the order of its
/// [`Hand`](crate::Hand)'s joints ([`Hand::joints`](crate::Hand::joints)):
/// what its `/hand/joint_states` message carries.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HandState {
    /// Joint positions (rad or m).
    pub position: Vec<f64>,
    /// Joint efforts (a strain gauge's units, N), one per joint; 0 where a
    /// joint has no sensor.
    pub effort: Vec<f64>,
}

/// The BH8's joint readings at one instant, by finger.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bh8State {
    /// Spread joints of fingers 1 and 2 (`bh_j11_joint`, `bh_j21_joint`), rad.
    pub spread_rad: [f64; 2],
    /// Inner links of fingers 1–3 (`bh_j12/j22/j32_joint`), rad.
    pub inner_rad: [f64; FINGERS],
    /// Outer links of fingers 1–3 (`bh_j13/j23/j33_joint`), rad.
    pub outer_rad: [f64; FINGERS],
    /// Strain gauge reading at each finger's base, in gauge units.
    pub strain: [f64; FINGERS],
}

impl From<Bh8State> for HandState {
    /// In the order of [`crate::bh8::JOINTS`]; the strains are the inner
    /// links' efforts.
    fn from(h: Bh8State) -> HandState {
        HandState {
            position: vec![
                h.spread_rad[0],
                h.spread_rad[1],
                h.inner_rad[0],
                h.inner_rad[1],
                h.inner_rad[2],
                h.outer_rad[0],
                h.outer_rad[1],
                h.outer_rad[2],
            ],
            effort: vec![0.0, 0.0, h.strain[0], h.strain[1], h.strain[2], 0.0, 0.0, 0.0],
        }
    }
}

impl Bh8State {
    /// The BH8's readings from a hand state in the order of
    /// [`crate::bh8::JOINTS`]; a reading the state lacks is NaN.
    pub fn of(hand: &HandState) -> Bh8State {
        let p = |i: usize| hand.position.get(i).copied().unwrap_or(f64::NAN);
        let e = |i: usize| hand.effort.get(i).copied().unwrap_or(f64::NAN);
        Bh8State {
            spread_rad: [p(0), p(1)],
            inner_rad: [p(2), p(3), p(4)],
            outer_rad: [p(5), p(6), p(7)],
            strain: [e(2), e(3), e(4)],
        }
    }
}

/// The positioning table's joint readings at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableState {
    /// Table x, m.
    pub x_m: f64,
    /// Table y, m.
    pub y_m: f64,
    /// Table z, m.
    pub z_m: f64,
    /// Wrist yaw, rad.
    pub yaw_rad: f64,
}

/// One sample of every joint, hand and table, at the same stamp.
#[derive(Debug, Clone, PartialEq)]
pub struct RigSample {
    /// Rig clock, nanoseconds since the start of the session.
    pub stamp_nanos: u64,
    /// Hand joints.
    pub hand: HandState,
    /// Table joints.
    pub table: TableState,
}

/// Why a finger stopped closing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FingerStop {
    /// Its strain exceeded the force threshold (it is touching the object).
    ForceThreshold,
    /// It closed fully without meeting enough resistance.
    TravelLimit,
    /// The close command ran out of time.
    Timeout,
}

impl FingerStop {
    /// Stable wire code (the `STOP_*` constants of `feel_msgs/msg/Contact`).
    pub fn code(self) -> u8 {
        match self {
            FingerStop::ForceThreshold => 0,
            FingerStop::TravelLimit => 1,
            FingerStop::Timeout => 2,
        }
    }

    /// Inverse of [`FingerStop::code`].
    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(FingerStop::ForceThreshold),
            1 => Some(FingerStop::TravelLimit),
            2 => Some(FingerStop::Timeout),
            _ => None,
        }
    }

    /// The stop of a [`FingerStop::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        [FingerStop::ForceThreshold, FingerStop::TravelLimit, FingerStop::Timeout]
            .into_iter()
            .find(|s| s.name() == name)
    }

    /// Short human-readable name.
    pub fn name(self) -> &'static str {
        match self {
            FingerStop::ForceThreshold => "force",
            FingerStop::TravelLimit => "travel-limit",
            FingerStop::Timeout => "timeout",
        }
    }
}

/// What a rig is: its kind (`sim`, `hardware`, …) and the parameters that
/// determine its output, as sorted key–value pairs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RigDescription {
    /// Rig kind.
    pub kind: String,
    /// Parameters, sorted by key.
    pub params: BTreeMap<String, String>,
}
