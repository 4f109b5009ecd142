//! The BH8 on its positioning table as a kinematic tree: Barrett BH8-280
//! link lengths, the URDF that describes it (with the object on the base,
//! where the rig knows it) and the transforms of its links for a sample —
//! what `robot_state_publisher` would publish on `/tf` and `/tf_static` from
//! the same URDF and joint states.
//!
//! Frames (the table's are in [`crate::tree`]): `bh_base_link` is the palm
//! centre; its x axis points between fingers 1 and 2, and the palm faces
//! down (−z), toward the object.

use crate::tree::{self, Joint, Motion, Y, Z, rod, visual};
pub use crate::tree::{FrameTransform, OBJECT_FRAME, SceneGeometry, SceneObject, Transform, WORLD_FRAME};
use crate::{FINGERS, RigSample};

/// Palm centre to each finger's spread axis, m (Barrett's `Aw`).
pub const PALM_RADIUS_M: f64 = 0.025;
/// Lateral offset of fingers 1 and 2 from the hand's x axis, m.
pub const SPREAD_AXIS_OFFSET_M: f64 = 0.025;
/// Spread axis to inner joint, m (`A1`).
pub const KNUCKLE_M: f64 = 0.050;
/// Inner link length, m (`A2`).
pub const INNER_LINK_M: f64 = 0.070;
/// Outer link length, m (`A3`).
pub const OUTER_LINK_M: f64 = 0.050;
/// Fixed bend of the outer link relative to the inner one, rad (`φ3` = 42°).
pub const OUTER_OFFSET_RAD: f64 = 42.0 * std::f64::consts::PI / 180.0;
/// Inner joint travel, rad (0–140°).
pub const INNER_MAX_RAD: f64 = 140.0 * std::f64::consts::PI / 180.0;
/// Outer joint travel, rad (0–48°), coupled linearly to the inner joint.
pub const OUTER_MAX_RAD: f64 = 48.0 * std::f64::consts::PI / 180.0;
/// Spread travel, rad (0–180°).
pub const SPREAD_MAX_RAD: f64 = std::f64::consts::PI;
/// Finger half-thickness: links are capsules of this radius, m.
pub const LINK_RADIUS_M: f64 = 0.010;

/// The palm centre.
pub const PALM_FRAME: &str = "bh_base_link";

/// Hand joints, in the order of a sample's readings and of
/// `/hand/joint_states`: spread of fingers 1 and 2, inner links of fingers
/// 1–3, outer links of fingers 1–3.
pub const JOINTS: [&str; 8] = [
    "bh_j11_joint",
    "bh_j21_joint",
    "bh_j12_joint",
    "bh_j22_joint",
    "bh_j32_joint",
    "bh_j13_joint",
    "bh_j23_joint",
    "bh_j33_joint",
];

/// The travel of one of the hand's joints (its URDF limits).
pub(crate) fn travel(joint: &str) -> Option<(f64, f64)> {
    tree::travel_of(&joints(), joint)
}

/// The joints from the world to the fingertips, parents before children.
fn joints() -> [Joint; 13] {
    let origin = |x: f64, y: f64| [x, y, 0.0];
    let pi = std::f64::consts::PI;
    let inner = Motion::Revolute(Y, 0.0, INNER_MAX_RAD);
    let outer = Motion::Revolute(Y, 0.0, OUTER_MAX_RAD);
    let spread = |axis| Motion::Revolute(axis, 0.0, SPREAD_MAX_RAD);
    let j = |name, parent, child, origin, origin_pitch_rad, origin_yaw_rad, motion| Joint {
        name,
        parent,
        child,
        origin,
        origin_pitch_rad,
        origin_yaw_rad,
        motion,
    };
    let [table_x, table_y, table_z, table_yaw] = tree::table_joints(PALM_FRAME);
    [
        table_x,
        table_y,
        table_z,
        table_yaw,
        j(
            "bh_j11_joint",
            PALM_FRAME,
            "bh_finger_11_link",
            origin(PALM_RADIUS_M, SPREAD_AXIS_OFFSET_M),
            0.0,
            0.0,
            spread(Z),
        ),
        j("bh_j12_joint", "bh_finger_11_link", "bh_finger_12_link", origin(KNUCKLE_M, 0.0), 0.0, 0.0, inner),
        j(
            "bh_j13_joint",
            "bh_finger_12_link",
            "bh_finger_13_link",
            origin(INNER_LINK_M, 0.0),
            OUTER_OFFSET_RAD,
            0.0,
            outer,
        ),
        // Finger 2 mirrors finger 1: the same spread reading turns it the other way.
        j(
            "bh_j21_joint",
            PALM_FRAME,
            "bh_finger_21_link",
            origin(PALM_RADIUS_M, -SPREAD_AXIS_OFFSET_M),
            0.0,
            0.0,
            spread([0.0, 0.0, -1.0]),
        ),
        j("bh_j22_joint", "bh_finger_21_link", "bh_finger_22_link", origin(KNUCKLE_M, 0.0), 0.0, 0.0, inner),
        j(
            "bh_j23_joint",
            "bh_finger_22_link",
            "bh_finger_23_link",
            origin(INNER_LINK_M, 0.0),
            OUTER_OFFSET_RAD,
            0.0,
            outer,
        ),
        // Finger 3 does not spread: it faces fingers 1 and 2 across the palm.
        j(
            "bh_j31_joint",
            PALM_FRAME,
            "bh_finger_31_link",
            origin(-PALM_RADIUS_M, 0.0),
            0.0,
            pi,
            Motion::Fixed,
        ),
        j("bh_j32_joint", "bh_finger_31_link", "bh_finger_32_link", origin(KNUCKLE_M, 0.0), 0.0, 0.0, inner),
        j(
            "bh_j33_joint",
            "bh_finger_32_link",
            "bh_finger_33_link",
            origin(INNER_LINK_M, 0.0),
            OUTER_OFFSET_RAD,
            0.0,
            outer,
        ),
    ]
}

/// The moving joints' transforms for one sample, parents first: what
/// `robot_state_publisher` publishes on `/tf` for the sample's joint states.
pub fn moving_transforms(sample: &RigSample) -> Vec<FrameTransform> {
    tree::moving_transforms(&joints(), &JOINTS, sample)
}

/// The fixed joints' transforms (and the object's, if known): what goes on
/// `/tf_static`.
pub fn fixed_transforms(object: Option<&SceneObject>) -> Vec<FrameTransform> {
    tree::fixed_transforms(&joints(), object)
}

/// Where a finger's fingertip is in the world for a sample (finger 0, 1, 2),
/// by walking the tree: the check that the tree and a rig's own kinematics
/// agree.
pub fn fingertip(sample: &RigSample, finger: usize) -> [f64; 3] {
    let chain = ["table_x", "table_y", "table_z", "table_yaw"];
    let digit = finger.min(FINGERS - 1) + 1;
    let names = [format!("bh_j{digit}1_joint"), format!("bh_j{digit}2_joint"), format!("bh_j{digit}3_joint")];
    let mut pose = Transform::IDENTITY;
    for joint in joints() {
        if chain.contains(&joint.name) || names.iter().any(|n| n == joint.name) {
            pose = pose.then(&joint.at(tree::position(sample, &JOINTS, joint.name)));
        }
    }
    pose.apply([OUTER_LINK_M, 0.0, 0.0])
}

/// The URDF of the BH8 on its table, with the object if given: the same tree
/// as [`moving_transforms`] and [`fixed_transforms`].
pub fn urdf(object: Option<&SceneObject>) -> String {
    let header = "<?xml version=\"1.0\"?>\n<!-- A Barrett BH8-280 on a 4-DoF positioning table, as feel's rigs move it. -->\n<robot name=\"feel_bh8\">\n";
    let visuals = |joint: &Joint| match joint.child {
        // The palm's body above the palm plane, and the wrist going up to the table.
        PALM_FRAME => {
            visual([0.0, 0.0, 0.04], [0.0; 3], "<cylinder radius=\"0.045\" length=\"0.08\"/>", "hand")
                + &visual([0.0, 0.0, 0.18], [0.0; 3], "<cylinder radius=\"0.02\" length=\"0.2\"/>", "hand")
        }
        child if child.ends_with("1_link") => rod(KNUCKLE_M, LINK_RADIUS_M * 1.2, "hand"),
        child if child.ends_with("2_link") => rod(INNER_LINK_M, LINK_RADIUS_M, "finger"),
        child if child.ends_with("3_link") => rod(OUTER_LINK_M, LINK_RADIUS_M, "finger"),
        _ => String::new(),
    };
    tree::render_urdf(header, &joints(), &visuals, object)
}
