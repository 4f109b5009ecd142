//! The hands feel's rigs carry: their joints, the perception's channels that
//! their contact matrices have, and their kinematic trees (METHOD.md §1, "Any
//! hand").

use crate::tree::{FrameTransform, SceneObject};
use crate::{RigSample, bh8, gripper};

/// A hand on the positioning table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Hand {
    /// The paper's Barrett BH8-280: three fingers, two of them on a spread
    /// axis; channels f1, f2, f3 (inner links), spread and the wrist yaw.
    #[default]
    Bh8,
    /// A parallel-jaw gripper: two jaws on one drive; channels width (the
    /// opening between the jaws) and the wrist yaw.
    Gripper,
}

/// One column of a hand's contact matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandColumn {
    /// Channel name.
    pub name: &'static str,
    /// Index of the hand joint it reads ([`Hand::joints`]); `None`: the
    /// table's wrist yaw.
    pub joint: Option<usize>,
    /// Factor from the joint's reading to the channel's value.
    pub scale: f64,
    /// The unit of the channel's values.
    pub unit: &'static str,
}

const fn column(name: &'static str, joint: usize, scale: f64, unit: &'static str) -> HandColumn {
    HandColumn { name, joint: Some(joint), scale, unit }
}

/// The wrist yaw column, last in every hand's matrix.
const WRIST: HandColumn = HandColumn { name: "yaw", joint: None, scale: 1.0, unit: "rad" };

const BH8_COLUMNS: [HandColumn; 5] = [
    column("f1", 2, 1.0, "rad"),
    column("f2", 3, 1.0, "rad"),
    column("f3", 4, 1.0, "rad"),
    column("spread", 0, 1.0, "rad"),
    WRIST,
];
const GRIPPER_COLUMNS: [HandColumn; 2] = [column("width", 0, 2.0, "m"), WRIST];

impl Hand {
    /// Every hand, the default first.
    pub const ALL: [Hand; 2] = [Hand::Bh8, Hand::Gripper];

    /// Its name on the command line and in recordings.
    pub fn name(self) -> &'static str {
        match self {
            Hand::Bh8 => "bh8",
            Hand::Gripper => "gripper",
        }
    }

    /// The hand of a name, if it is one of [`Hand::ALL`].
    pub fn from_name(name: &str) -> Option<Hand> {
        Hand::ALL.into_iter().find(|h| h.name() == name)
    }

    /// The hand's joints, in the order of a sample's readings and of its
    /// `/hand/joint_states`.
    pub fn joints(self) -> &'static [&'static str] {
        match self {
            Hand::Bh8 => &bh8::JOINTS,
            Hand::Gripper => &gripper::JOINTS,
        }
    }

    /// The hand joint each finger closes with: one per finger (the gripper's
    /// two jaws share one drive, one "finger").
    pub fn closing_joints(self) -> &'static [usize] {
        match self {
            Hand::Bh8 => &[2, 3, 4],
            Hand::Gripper => &[0],
        }
    }

    /// The perception's channels: the columns of a contact's matrix.
    pub fn columns(self) -> &'static [HandColumn] {
        match self {
            Hand::Bh8 => &BH8_COLUMNS,
            Hand::Gripper => &GRIPPER_COLUMNS,
        }
    }

    /// How far a closing joint may travel while the hand holds still on the
    /// object (a pressing finger creeps under its force controller), in the
    /// joint's unit.
    pub fn hold_tolerance(self) -> f64 {
        match self {
            Hand::Bh8 => 0.5,
            Hand::Gripper => 0.01,
        }
    }

    /// The URDF of the hand on its table, with the object if given.
    pub fn urdf(self, object: Option<&SceneObject>) -> String {
        match self {
            Hand::Bh8 => bh8::urdf(object),
            Hand::Gripper => gripper::urdf(object),
        }
    }

    /// The moving links' transforms for a sample (`/tf`).
    pub fn moving_transforms(self, sample: &RigSample) -> Vec<FrameTransform> {
        match self {
            Hand::Bh8 => bh8::moving_transforms(sample),
            Hand::Gripper => gripper::moving_transforms(sample),
        }
    }

    /// The fixed links' transforms, and the object's if known (`/tf_static`).
    pub fn fixed_transforms(self, object: Option<&SceneObject>) -> Vec<FrameTransform> {
        match self {
            Hand::Bh8 => bh8::fixed_transforms(object),
            Hand::Gripper => gripper::fixed_transforms(object),
        }
    }
}

impl std::fmt::Display for Hand {
    /// As prose names it: "BH8", "gripper".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Hand::Bh8 => "BH8",
            Hand::Gripper => "gripper",
        })
    }
}
