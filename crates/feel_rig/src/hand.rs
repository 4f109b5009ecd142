//! The hands feel's rigs carry: their joints, the perception's channels that
//! their contact matrices have, and their kinematic trees (METHOD.md §1, "Any
//! hand").

use std::borrow::Cow;
use std::sync::Arc;

use crate::tree::{FrameTransform, SceneObject};
use crate::{RigSample, bh8, gripper};

/// A hand on the positioning table.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Hand {
    /// The paper's Barrett BH8-280: three fingers, two of them on a spread
    /// axis; channels f1, f2, f3 (inner links), spread and the wrist yaw.
    #[default]
    Bh8,
    /// A parallel-jaw gripper: two jaws on one drive; channels width (the
    /// opening between the jaws) and the wrist yaw.
    Gripper,
    /// A lab's own hand as its rig file describes it (a real rig through
    /// ROS 2): its joints, channels and fingers, no kinematic tree.
    Custom(Arc<CustomHand>),
}

/// A hand described by data rather than built into feel.
#[derive(Debug, Clone, PartialEq)]
pub struct CustomHand {
    /// Its joints, in the order of a sample's readings.
    pub joints: Vec<String>,
    /// The contact matrix's columns.
    pub columns: Vec<HandColumn>,
    /// The joint each finger closes with (indexes into `joints`).
    pub closing: Vec<usize>,
    /// How far a closing joint may travel while the hand holds still.
    pub hold_tolerance: f64,
}

/// One column of a hand's contact matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct HandColumn {
    /// Channel name.
    pub name: Cow<'static, str>,
    /// Index of the hand joint it reads ([`Hand::joints`]); `None`: the
    /// table's wrist yaw.
    pub joint: Option<usize>,
    /// It reads the joint's effort, not its position.
    pub effort: bool,
    /// Factor from the joint's reading to the channel's value.
    pub scale: f64,
    /// The unit of the channel's values.
    pub unit: Cow<'static, str>,
}

const fn column(name: &'static str, joint: usize, scale: f64, unit: &'static str) -> HandColumn {
    HandColumn {
        name: Cow::Borrowed(name),
        joint: Some(joint),
        effort: false,
        scale,
        unit: Cow::Borrowed(unit),
    }
}

/// The wrist yaw column, last in every built-in hand's matrix.
const WRIST: HandColumn = HandColumn {
    name: Cow::Borrowed("yaw"),
    joint: None,
    effort: false,
    scale: 1.0,
    unit: Cow::Borrowed("rad"),
};

const BH8_COLUMNS: [HandColumn; 5] = [
    column("f1", 2, 1.0, "rad"),
    column("f2", 3, 1.0, "rad"),
    column("f3", 4, 1.0, "rad"),
    column("spread", 0, 1.0, "rad"),
    WRIST,
];
const GRIPPER_COLUMNS: [HandColumn; 2] = [column("width", 0, 2.0, "m"), WRIST];

impl Hand {
    /// Every built-in hand, the default first.
    pub const ALL: [Hand; 2] = [Hand::Bh8, Hand::Gripper];

    /// Its name on the command line and in recordings.
    pub fn name(&self) -> &'static str {
        match self {
            Hand::Bh8 => "bh8",
            Hand::Gripper => "gripper",
            Hand::Custom(_) => "custom",
        }
    }

    /// The built-in hand of a name, if it is one of [`Hand::ALL`].
    pub fn from_name(name: &str) -> Option<Hand> {
        Hand::ALL.into_iter().find(|h| h.name() == name)
    }

    /// The hand's joints, in the order of a sample's readings and of its
    /// `/hand/joint_states`.
    pub fn joints(&self) -> Vec<&str> {
        match self {
            Hand::Bh8 => bh8::JOINTS.to_vec(),
            Hand::Gripper => gripper::JOINTS.to_vec(),
            Hand::Custom(c) => c.joints.iter().map(String::as_str).collect(),
        }
    }

    /// How many joints the hand has (the length of [`Hand::joints`]).
    pub fn joint_count(&self) -> usize {
        match self {
            Hand::Bh8 => bh8::JOINTS.len(),
            Hand::Gripper => gripper::JOINTS.len(),
            Hand::Custom(c) => c.joints.len(),
        }
    }

    /// The hand joint each finger closes with: one per finger (the gripper's
    /// two jaws share one drive, one "finger").
    pub fn closing_joints(&self) -> Vec<usize> {
        match self {
            Hand::Bh8 => vec![2, 3, 4],
            Hand::Gripper => vec![0],
            Hand::Custom(c) => c.closing.clone(),
        }
    }

    /// The perception's channels: the columns of a contact's matrix.
    pub fn columns(&self) -> Vec<HandColumn> {
        match self {
            Hand::Bh8 => BH8_COLUMNS.to_vec(),
            Hand::Gripper => GRIPPER_COLUMNS.to_vec(),
            Hand::Custom(c) => c.columns.clone(),
        }
    }

    /// How far a closing joint may travel while the hand holds still on the
    /// object (a pressing finger creeps under its force controller), in the
    /// joint's unit.
    pub fn hold_tolerance(&self) -> f64 {
        match self {
            Hand::Bh8 => 0.5,
            Hand::Gripper => 0.01,
            Hand::Custom(c) => c.hold_tolerance,
        }
    }

    /// The range a channel's values can take: the travel of the joint its
    /// column reads (the URDF limits) times the column's factor; `None` for
    /// the wrist yaw (it turns a whole circle), an effort, or a hand without
    /// a tree.
    pub fn column_range(&self, column: &HandColumn) -> Option<(f64, f64)> {
        let joint = *self.joints().get(column.joint?)?;
        if column.effort {
            return None;
        }
        let (lower, upper) = match self {
            Hand::Bh8 => bh8::travel(joint)?,
            Hand::Gripper => gripper::travel(joint)?,
            Hand::Custom(_) => return None,
        };
        let (a, b) = (lower * column.scale, upper * column.scale);
        Some((a.min(b), a.max(b)))
    }

    /// The range a channel reading `joint`'s position can take, from the
    /// built-in hand that has that joint (a lab's BH8 logs the BH8's joint
    /// names); `None` for a joint of no built-in hand.
    pub fn joint_channel_range(joint: &str) -> Option<(f64, f64)> {
        Hand::ALL.iter().find_map(|hand| {
            let i = hand.joints().iter().position(|j| *j == joint)?;
            let column = hand.columns().into_iter().find(|c| c.joint == Some(i) && !c.effort)?;
            hand.column_range(&column)
        })
    }

    /// Whether feel knows the hand's kinematic tree (and so writes its
    /// robot description and transforms).
    pub fn has_tree(&self) -> bool {
        !matches!(self, Hand::Custom(_))
    }

    /// The URDF of the hand on its table, with the object if given; `None`
    /// for a hand without a tree.
    pub fn urdf(&self, object: Option<&SceneObject>) -> Option<String> {
        match self {
            Hand::Bh8 => Some(bh8::urdf(object)),
            Hand::Gripper => Some(gripper::urdf(object)),
            Hand::Custom(_) => None,
        }
    }

    /// The moving links' transforms for a sample (`/tf`).
    pub fn moving_transforms(&self, sample: &RigSample) -> Vec<FrameTransform> {
        match self {
            Hand::Bh8 => bh8::moving_transforms(sample),
            Hand::Gripper => gripper::moving_transforms(sample),
            Hand::Custom(_) => Vec::new(),
        }
    }

    /// The fixed links' transforms, and the object's if known (`/tf_static`).
    pub fn fixed_transforms(&self, object: Option<&SceneObject>) -> Vec<FrameTransform> {
        match self {
            Hand::Bh8 => bh8::fixed_transforms(object),
            Hand::Gripper => gripper::fixed_transforms(object),
            Hand::Custom(_) => Vec::new(),
        }
    }
}

impl std::fmt::Display for Hand {
    /// As prose names it: "BH8", "gripper".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Hand::Bh8 => "BH8",
            Hand::Gripper => "gripper",
            Hand::Custom(_) => "rig file's hand",
        })
    }
}
