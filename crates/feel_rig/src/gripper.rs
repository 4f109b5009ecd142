//! A parallel-jaw gripper on the same positioning table as the BH8, as a
//! kinematic tree: two flat jaws that slide toward each other along the palm's
//! y axis, the URDF that describes it and the transforms of its links for a
//! sample.
//!
//! `gripper_base_link` is the palm centre, facing down (−z) toward the
//! object. Each jaw's joint reads the distance of its inner face from the
//! palm centre (half the opening, as a Franka Hand reports its fingers), so
//! the opening between the jaws is twice a joint's reading.

use crate::RigSample;
pub use crate::tree::FrameTransform;
use crate::tree::{self, Joint, Motion, SceneObject, Y, visual};

/// The palm centre.
pub const PALM_FRAME: &str = "gripper_base_link";
/// Hand joints, in the order of a sample's readings: the left jaw (+y) and
/// the right jaw (−y), each its inner face's distance from the palm centre, m.
pub const JOINTS: [&str; 2] = ["gripper_finger_joint1", "gripper_finger_joint2"];
/// Each jaw's travel from the centre, m: the gripper opens to twice this.
pub const JAW_MAX_M: f64 = 0.08;
/// A jaw pad's length below the palm, m.
pub const JAW_LENGTH_M: f64 = 0.09;
/// A jaw pad's width along the palm's x axis, m.
pub const JAW_WIDTH_M: f64 = 0.022;
/// A jaw pad's thickness, m.
pub const JAW_THICKNESS_M: f64 = 0.008;

/// The joints from the world to the jaws, parents before children.
/// The travel of one of the gripper's joints (its URDF limits).
pub(crate) fn travel(joint: &str) -> Option<(f64, f64)> {
    tree::travel_of(&joints(), joint)
}

fn joints() -> [Joint; 6] {
    let [table_x, table_y, table_z, table_yaw] = tree::table_joints(PALM_FRAME);
    let jaw = |name, child, axis| Joint {
        name,
        parent: PALM_FRAME,
        child,
        origin: [0.0; 3],
        origin_pitch_rad: 0.0,
        origin_yaw_rad: 0.0,
        motion: Motion::Prismatic(axis, 0.0, JAW_MAX_M),
    };
    [
        table_x,
        table_y,
        table_z,
        table_yaw,
        jaw(JOINTS[0], "gripper_left_jaw", Y),
        jaw(JOINTS[1], "gripper_right_jaw", [0.0, -1.0, 0.0]),
    ]
}

/// The moving joints' transforms for one sample, parents first: what
/// `robot_state_publisher` publishes on `/tf` for the sample's joint states.
pub fn moving_transforms(sample: &RigSample) -> Vec<FrameTransform> {
    tree::moving_transforms(&joints(), &JOINTS, sample)
}

/// The fixed joints' transforms (the object's, if known): what goes on `/tf_static`.
pub fn fixed_transforms(object: Option<&SceneObject>) -> Vec<FrameTransform> {
    tree::fixed_transforms(&joints(), object)
}

/// The URDF of the gripper on its table, with the object if given: the same
/// tree as [`moving_transforms`] and [`fixed_transforms`].
pub fn urdf(object: Option<&SceneObject>) -> String {
    let header = "<?xml version=\"1.0\"?>\n<!-- A parallel-jaw gripper on a 4-DoF positioning table, as feel's rigs move it. -->\n<robot name=\"feel_gripper\">\n";
    let pad = format!("<box size=\"{JAW_WIDTH_M} {JAW_THICKNESS_M} {JAW_LENGTH_M}\"/>");
    // A jaw's frame sits on its inner face; the pad reaches outward from it.
    let outward = JAW_THICKNESS_M / 2.0;
    let visuals = |joint: &Joint| match joint.child {
        PALM_FRAME => {
            visual([0.0, 0.0, 0.02], [0.0; 3], "<box size=\"0.05 0.2 0.04\"/>", "hand")
                + &visual([0.0, 0.0, 0.14], [0.0; 3], "<cylinder radius=\"0.02\" length=\"0.2\"/>", "hand")
        }
        "gripper_left_jaw" => visual([0.0, outward, -JAW_LENGTH_M / 2.0], [0.0; 3], &pad, "finger"),
        "gripper_right_jaw" => visual([0.0, -outward, -JAW_LENGTH_M / 2.0], [0.0; 3], &pad, "finger"),
        _ => String::new(),
    };
    tree::render_urdf(header, &joints(), &visuals, object)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{HandState, TableState};

    #[test]
    fn jaws_sit_at_their_readings_either_side_of_the_palm() {
        let sample = RigSample {
            stamp_nanos: 0,
            hand: HandState { position: vec![0.03, 0.05], effort: vec![0.0; 2] },
            table: TableState { x_m: 0.0, y_m: 0.0, z_m: 0.12, yaw_rad: std::f64::consts::FRAC_PI_2 },
        };
        let transforms = moving_transforms(&sample);
        let mut pose = tree::Transform::IDENTITY;
        let mut jaws = Vec::new();
        for t in &transforms {
            if t.parent == PALM_FRAME {
                jaws.push(pose.then(&t.transform).apply([0.0; 3]));
            } else {
                pose = pose.then(&t.transform);
            }
        }
        // Turned a quarter: the palm's y axis is the world's −x.
        assert!((jaws[0][0] + 0.03).abs() < 1e-12 && jaws[0][1].abs() < 1e-12, "{:?}", jaws[0]);
        assert!((jaws[1][0] - 0.05).abs() < 1e-12 && (jaws[1][2] - 0.12).abs() < 1e-12, "{:?}", jaws[1]);
        let urdf = urdf(None);
        assert!(urdf.contains("<joint name=\"gripper_finger_joint2\" type=\"prismatic\">"));
        assert!(urdf.contains("<limit lower=\"0\" upper=\"0.08\""));
    }
}
