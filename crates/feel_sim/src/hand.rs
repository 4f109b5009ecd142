//! BH8 kinematics: palm, finger 3 fixed, fingers 1 and 2 on the spread axis,
//! inner link driven, outer link coupled (Barrett BH8-280 link lengths).

use parry3d_f64::math::Vector;

pub use feel_rig::bh8::{
    INNER_LINK_M, INNER_MAX_RAD, KNUCKLE_M, LINK_RADIUS_M, OUTER_LINK_M, OUTER_MAX_RAD, OUTER_OFFSET_RAD,
    PALM_RADIUS_M, SPREAD_AXIS_OFFSET_M, SPREAD_MAX_RAD,
};

/// Outer joint angle coupled to an inner joint angle.
pub fn coupled_outer_rad(inner_rad: f64) -> f64 {
    inner_rad * (OUTER_MAX_RAD / INNER_MAX_RAD)
}

/// Where the hand is: palm centre in the world, its yaw, palm facing down.
#[derive(Debug, Clone, Copy)]
pub struct HandPose {
    /// Palm centre, world frame, m.
    pub palm: Vector,
    /// Yaw of the hand's x axis about the world vertical, rad.
    pub yaw_rad: f64,
}

/// The two links of one finger as segments (inner: knuckle → joint,
/// outer: joint → tip), world frame.
#[derive(Debug, Clone, Copy)]
pub struct FingerLinks {
    /// Knuckle (inner joint).
    pub knuckle: Vector,
    /// Joint between inner and outer links.
    pub joint: Vector,
    /// Fingertip.
    pub tip: Vector,
}

/// Forward kinematics of finger `finger` (0, 1, 2 for fingers 1–3).
pub fn finger_links(pose: HandPose, spread_rad: f64, finger: usize, inner_rad: f64) -> FingerLinks {
    let (c, s) = (libm::cos(pose.yaw_rad), libm::sin(pose.yaw_rad));
    let hand_x = Vector::new(c, s, 0.0);
    let hand_y = Vector::new(-s, c, 0.0);
    // The palm faces down, toward the object.
    let palm_normal = Vector::new(0.0, 0.0, -1.0);
    let (axis_x, axis_y, radial_angle) = match finger {
        0 => (PALM_RADIUS_M, SPREAD_AXIS_OFFSET_M, spread_rad),
        1 => (PALM_RADIUS_M, -SPREAD_AXIS_OFFSET_M, -spread_rad),
        _ => (-PALM_RADIUS_M, 0.0, std::f64::consts::PI),
    };
    let axis = pose.palm + hand_x * axis_x + hand_y * axis_y;
    let radial = hand_x * libm::cos(radial_angle) + hand_y * libm::sin(radial_angle);
    let knuckle = axis + radial * KNUCKLE_M;
    let alpha = inner_rad;
    let joint = knuckle + (radial * libm::cos(alpha) + palm_normal * libm::sin(alpha)) * INNER_LINK_M;
    let beta = inner_rad + OUTER_OFFSET_RAD + coupled_outer_rad(inner_rad);
    let tip = joint + (radial * libm::cos(beta) + palm_normal * libm::sin(beta)) * OUTER_LINK_M;
    FingerLinks { knuckle, joint, tip }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn level_pose() -> HandPose {
        HandPose { palm: Vector::new(0.0, 0.0, 0.2), yaw_rad: 0.0 }
    }

    #[test]
    fn open_finger_lies_in_the_palm_plane() {
        let links = finger_links(level_pose(), 0.0, 2, 0.0);
        assert!((links.knuckle.z - 0.2).abs() < 1e-12);
        assert!((links.joint.z - 0.2).abs() < 1e-12);
        assert!((links.joint.x + PALM_RADIUS_M + KNUCKLE_M + INNER_LINK_M).abs() < 1e-12);
        // The outer link is bent 42° toward the palm normal even when open.
        assert!(links.tip.z < links.joint.z);
    }

    #[test]
    fn closing_curls_the_finger_down_and_in() {
        let open = finger_links(level_pose(), 0.0, 2, 0.0);
        let half = finger_links(level_pose(), 0.0, 2, std::f64::consts::FRAC_PI_2);
        assert!((half.joint.x - open.knuckle.x).abs() < 1e-12);
        assert!((half.joint.z - (0.2 - INNER_LINK_M)).abs() < 1e-12);
        // The tip has moved toward the hand's centre line.
        assert!(half.tip.x > half.joint.x);
    }

    #[test]
    fn the_robot_description_tree_puts_the_fingertips_where_the_simulator_does() {
        use feel_rig::{Bh8State, RigSample, TableState};
        for (spread, inner, yaw, z) in [(0.0, 0.0, 0.0, 0.15), (0.7, 1.1, 2.5, 0.18), (3.0, 2.3, -1.2, 0.15)]
        {
            let inner_rad = [inner, inner * 0.9, inner * 0.8];
            let sample = RigSample {
                stamp_nanos: 0,
                hand: Bh8State {
                    spread_rad: [spread; 2],
                    inner_rad,
                    outer_rad: inner_rad.map(coupled_outer_rad),
                    strain: [0.0; 3],
                }
                .into(),
                table: TableState { x_m: 0.0, y_m: 0.0, z_m: z, yaw_rad: yaw },
            };
            let pose = HandPose { palm: Vector::new(0.0, 0.0, z), yaw_rad: yaw };
            for finger in 0..3 {
                let ours = finger_links(pose, spread, finger, inner_rad[finger]).tip;
                let tree = feel_rig::bh8::fingertip(&sample, finger);
                for (a, b) in [ours.x, ours.y, ours.z].into_iter().zip(tree) {
                    assert!((a - b).abs() < 1e-12, "finger {finger}: simulator {ours:?}, tree {tree:?}");
                }
            }
        }
    }

    #[test]
    fn spread_mirrors_fingers_one_and_two() {
        let spread = 0.7;
        let f1 = finger_links(level_pose(), spread, 0, 1.0);
        let f2 = finger_links(level_pose(), spread, 1, 1.0);
        assert!((f1.tip.x - f2.tip.x).abs() < 1e-12);
        assert!((f1.tip.y + f2.tip.y).abs() < 1e-12);
        assert!((f1.tip.z - f2.tip.z).abs() < 1e-12);
    }
}
