//! The BH8 on its positioning table as a kinematic tree: Barrett BH8-280
//! link lengths, the URDF that describes it (with the object on the base,
//! where the rig knows it) and the transforms of its links for a sample —
//! what `robot_state_publisher` would publish on `/tf` and `/tf_static` from
//! the same URDF and joint states.
//!
//! Frames: `world` is the centre of the base's top surface, z up, where the
//! object is placed. The table carries the wrist: `table_x`, `table_y`,
//! `table_z` (prismatic, m; `table_z` is the palm's height above the base)
//! and `table_yaw` (revolute about z, rad). `bh_base_link` is the palm
//! centre; its x axis points between fingers 1 and 2, and the palm faces
//! down (−z), toward the object.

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

/// The root frame: the base's top surface, z up.
pub const WORLD_FRAME: &str = "world";
/// The palm centre.
pub const PALM_FRAME: &str = "bh_base_link";
/// The object on the base.
pub const OBJECT_FRAME: &str = "object";

/// A rigid transform: the child frame's origin and orientation in its parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// Translation, m.
    pub translation: [f64; 3],
    /// Rotation as a unit quaternion (x, y, z, w).
    pub rotation: [f64; 4],
}

impl Transform {
    /// No motion.
    pub const IDENTITY: Transform = Transform { translation: [0.0; 3], rotation: [0.0, 0.0, 0.0, 1.0] };

    /// A translation.
    pub fn translation(x: f64, y: f64, z: f64) -> Transform {
        Transform { translation: [x, y, z], ..Transform::IDENTITY }
    }

    /// A rotation of `angle_rad` about the unit `axis`.
    pub fn rotation(axis: [f64; 3], angle_rad: f64) -> Transform {
        // libm: the same bits on every platform, as everywhere in feel.
        let (s, c) = (libm::sin(angle_rad / 2.0), libm::cos(angle_rad / 2.0));
        Transform { translation: [0.0; 3], rotation: [axis[0] * s, axis[1] * s, axis[2] * s, c] }
    }

    /// This transform followed by `then` (expressed in this one's child frame).
    pub fn then(&self, then: &Transform) -> Transform {
        let moved = rotate(self.rotation, then.translation);
        Transform {
            translation: [
                self.translation[0] + moved[0],
                self.translation[1] + moved[1],
                self.translation[2] + moved[2],
            ],
            rotation: multiply(self.rotation, then.rotation),
        }
    }

    /// Where `point` (in the child frame) lies in the parent frame.
    pub fn apply(&self, point: [f64; 3]) -> [f64; 3] {
        let moved = rotate(self.rotation, point);
        [moved[0] + self.translation[0], moved[1] + self.translation[1], moved[2] + self.translation[2]]
    }
}

fn multiply(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [x, y, z, _] = multiply(multiply(q, [v[0], v[1], v[2], 0.0]), [-q[0], -q[1], -q[2], q[3]]);
    [x, y, z]
}

/// A link-to-link transform of the tree, named as `/tf` names them.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameTransform {
    /// Parent frame.
    pub parent: &'static str,
    /// Child frame.
    pub child: &'static str,
    /// The child in the parent.
    pub transform: Transform,
}

/// How a joint moves its child link.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Motion {
    Fixed,
    /// Along the axis, m.
    Prismatic([f64; 3]),
    /// About the axis, rad, within limits.
    Revolute([f64; 3], f64, f64),
    /// About the axis, rad, without limits (the wrist turns a whole circle).
    Continuous([f64; 3]),
}

/// One joint of the tree: its child's origin in the parent at zero.
struct Joint {
    name: &'static str,
    parent: &'static str,
    child: &'static str,
    origin: [f64; 3],
    /// Fixed rotation of the origin, as a pitch about y, rad.
    origin_pitch_rad: f64,
    /// Fixed rotation of the origin, as a yaw about z, rad.
    origin_yaw_rad: f64,
    motion: Motion,
}

const Z: [f64; 3] = [0.0, 0.0, 1.0];
const Y: [f64; 3] = [0.0, 1.0, 0.0];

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
    [
        j("table_x", WORLD_FRAME, "table_x_link", [0.0; 3], 0.0, 0.0, Motion::Prismatic([1.0, 0.0, 0.0])),
        j("table_y", "table_x_link", "table_y_link", [0.0; 3], 0.0, 0.0, Motion::Prismatic(Y)),
        j("table_z", "table_y_link", "table_z_link", [0.0; 3], 0.0, 0.0, Motion::Prismatic(Z)),
        j("table_yaw", "table_z_link", PALM_FRAME, [0.0; 3], 0.0, 0.0, Motion::Continuous(Z)),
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

impl Joint {
    fn origin_transform(&self) -> Transform {
        let [x, y, z] = self.origin;
        Transform::translation(x, y, z)
            .then(&Transform::rotation(Z, self.origin_yaw_rad))
            .then(&Transform::rotation(Y, self.origin_pitch_rad))
    }

    fn at(&self, position: f64) -> Transform {
        let motion = match self.motion {
            Motion::Fixed => Transform::IDENTITY,
            Motion::Prismatic(axis) => {
                Transform::translation(axis[0] * position, axis[1] * position, axis[2] * position)
            }
            Motion::Revolute(axis, _, _) | Motion::Continuous(axis) => Transform::rotation(axis, position),
        };
        self.origin_transform().then(&motion)
    }
}

/// A joint's position in a sample, by the joint-state names recordings use.
fn position(sample: &RigSample, joint: &str) -> f64 {
    let (h, t) = (&sample.hand, &sample.table);
    match joint {
        "table_x" => t.x_m,
        "table_y" => t.y_m,
        "table_z" => t.z_m,
        "table_yaw" => t.yaw_rad,
        "bh_j11_joint" => h.spread_rad[0],
        "bh_j21_joint" => h.spread_rad[1],
        "bh_j12_joint" => h.inner_rad[0],
        "bh_j22_joint" => h.inner_rad[1],
        "bh_j32_joint" => h.inner_rad[2],
        "bh_j13_joint" => h.outer_rad[0],
        "bh_j23_joint" => h.outer_rad[1],
        "bh_j33_joint" => h.outer_rad[2],
        _ => 0.0,
    }
}

/// The moving joints' transforms for one sample, parents first: what
/// `robot_state_publisher` publishes on `/tf` for the sample's joint states.
pub fn moving_transforms(sample: &RigSample) -> Vec<FrameTransform> {
    joints()
        .into_iter()
        .filter(|j| j.motion != Motion::Fixed)
        .map(|j| FrameTransform {
            parent: j.parent,
            child: j.child,
            transform: j.at(position(sample, j.name)),
        })
        .collect()
}

/// The fixed joints' transforms (and the object's, if known): what goes on
/// `/tf_static`.
pub fn fixed_transforms(object: Option<&SceneObject>) -> Vec<FrameTransform> {
    let mut fixed: Vec<FrameTransform> = joints()
        .into_iter()
        .filter(|j| j.motion == Motion::Fixed)
        .map(|j| FrameTransform { parent: j.parent, child: j.child, transform: j.at(0.0) })
        .collect();
    if let Some(object) = object {
        fixed.push(FrameTransform { parent: WORLD_FRAME, child: OBJECT_FRAME, transform: object.pose() });
    }
    fixed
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
            pose = pose.then(&joint.at(position(sample, joint.name)));
        }
    }
    pose.apply([OUTER_LINK_M, 0.0, 0.0])
}

/// The solid a rig places on the base, as URDF draws it.
#[derive(Debug, Clone, PartialEq)]
pub enum SceneGeometry {
    /// A cuboid, full side lengths x, y, z, m.
    Box([f64; 3]),
    /// A cylinder along its own z, m.
    Cylinder {
        /// Radius, m.
        radius_m: f64,
        /// Length, m.
        length_m: f64,
    },
    /// A sphere, m.
    Sphere(f64),
}

/// The object on the base, where the rig put it.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneObject {
    /// Class name.
    pub name: String,
    /// Its solid, when URDF's primitives draw it exactly.
    pub geometry: Option<SceneGeometry>,
    /// Centre of the solid, world frame, m.
    pub centre_m: [f64; 3],
    /// Yaw about the vertical, rad.
    pub yaw_rad: f64,
    /// A roll about x applied first (a cylinder lying on its side), rad.
    pub roll_rad: f64,
}

impl SceneObject {
    /// The solid's frame in the world.
    pub fn pose(&self) -> Transform {
        let [x, y, z] = self.centre_m;
        Transform::translation(x, y, z)
            .then(&Transform::rotation(Z, self.yaw_rad))
            .then(&Transform::rotation([1.0, 0.0, 0.0], self.roll_rad))
    }
}

fn xyz(v: [f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

/// One `<visual>`: a geometry element at an origin, in a material.
fn visual(xyz_m: [f64; 3], rpy_rad: [f64; 3], geometry: &str, material: &str) -> String {
    format!(
        "    <visual>\n      <origin xyz=\"{}\" rpy=\"{}\"/>\n      <geometry>{geometry}</geometry>\n      <material name=\"{material}\"/>\n    </visual>\n",
        xyz(xyz_m),
        xyz(rpy_rad)
    )
}

/// A rod of `length_m` along a link's x axis from its origin (URDF's
/// cylinders lie along z: pitched a quarter turn).
fn rod(length_m: f64, radius_m: f64, material: &str) -> String {
    let geometry = format!("<cylinder radius=\"{radius_m}\" length=\"{length_m}\"/>");
    visual([length_m / 2.0, 0.0, 0.0], [0.0, std::f64::consts::FRAC_PI_2, 0.0], &geometry, material)
}

/// The URDF of the BH8 on its table, with the object if given: the same tree
/// as [`moving_transforms`] and [`fixed_transforms`].
pub fn urdf(object: Option<&SceneObject>) -> String {
    let mut out = String::from(
        "<?xml version=\"1.0\"?>\n<!-- A Barrett BH8-280 on a 4-DoF positioning table, as feel's rigs move it. -->\n<robot name=\"feel_bh8\">\n",
    );
    out.push_str("  <material name=\"hand\"><color rgba=\"0.55 0.57 0.62 1\"/></material>\n");
    out.push_str("  <material name=\"finger\"><color rgba=\"0.25 0.27 0.32 1\"/></material>\n");
    out.push_str("  <material name=\"base\"><color rgba=\"0.82 0.80 0.74 1\"/></material>\n");
    out.push_str("  <material name=\"object\"><color rgba=\"0.90 0.55 0.20 1\"/></material>\n");
    let link = |name: &str, visuals: &str| format!("  <link name=\"{name}\">\n{visuals}  </link>\n");
    // The base plate under the object, its top at z = 0.
    let plate = visual([0.0, 0.0, -0.01], [0.0; 3], "<box size=\"0.4 0.4 0.02\"/>", "base");
    out.push_str(&link(WORLD_FRAME, &plate));
    for joint in joints() {
        let visuals = match joint.child {
            // The palm's body above the palm plane, and the wrist going up to the table.
            PALM_FRAME => {
                visual([0.0, 0.0, 0.04], [0.0; 3], "<cylinder radius=\"0.045\" length=\"0.08\"/>", "hand")
                    + &visual(
                        [0.0, 0.0, 0.18],
                        [0.0; 3],
                        "<cylinder radius=\"0.02\" length=\"0.2\"/>",
                        "hand",
                    )
            }
            child if child.ends_with("1_link") => rod(KNUCKLE_M, LINK_RADIUS_M * 1.2, "hand"),
            child if child.ends_with("2_link") => rod(INNER_LINK_M, LINK_RADIUS_M, "finger"),
            child if child.ends_with("3_link") => rod(OUTER_LINK_M, LINK_RADIUS_M, "finger"),
            _ => String::new(),
        };
        out.push_str(&link(joint.child, &visuals));
        let kind = match joint.motion {
            Motion::Fixed => "fixed",
            Motion::Prismatic(_) => "prismatic",
            Motion::Revolute(..) => "revolute",
            Motion::Continuous(_) => "continuous",
        };
        out.push_str(&format!("  <joint name=\"{}\" type=\"{kind}\">\n", joint.name));
        out.push_str(&format!(
            "    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n",
            joint.parent, joint.child
        ));
        out.push_str(&format!(
            "    <origin xyz=\"{}\" rpy=\"0 {} {}\"/>\n",
            xyz(joint.origin),
            joint.origin_pitch_rad,
            joint.origin_yaw_rad
        ));
        match joint.motion {
            Motion::Fixed => {}
            Motion::Prismatic(axis) => {
                out.push_str(&format!("    <axis xyz=\"{}\"/>\n", xyz(axis)));
                out.push_str("    <limit lower=\"-1\" upper=\"1\" effort=\"100\" velocity=\"0.5\"/>\n");
            }
            Motion::Continuous(axis) => out.push_str(&format!("    <axis xyz=\"{}\"/>\n", xyz(axis))),
            Motion::Revolute(axis, lower, upper) => {
                out.push_str(&format!("    <axis xyz=\"{}\"/>\n", xyz(axis)));
                out.push_str(&format!(
                    "    <limit lower=\"{lower}\" upper=\"{upper}\" effort=\"10\" velocity=\"2\"/>\n"
                ));
            }
        }
        out.push_str("  </joint>\n");
    }
    if let Some(object) = object {
        let geometry = match &object.geometry {
            Some(SceneGeometry::Box(size)) => format!("<box size=\"{}\"/>", xyz(*size)),
            Some(SceneGeometry::Cylinder { radius_m, length_m }) => {
                format!("<cylinder radius=\"{radius_m}\" length=\"{length_m}\"/>")
            }
            Some(SceneGeometry::Sphere(radius_m)) => format!("<sphere radius=\"{radius_m}\"/>"),
            None => String::new(),
        };
        let visual = if geometry.is_empty() {
            format!(
                "    <!-- {}: URDF has no primitive for this solid; only its frame is given. -->\n",
                object.name
            )
        } else {
            format!(
                "    <visual>\n      <geometry>{geometry}</geometry>\n      <material name=\"object\"/>\n    </visual>\n"
            )
        };
        out.push_str(&link(OBJECT_FRAME, &visual));
        out.push_str(&format!(
            "  <joint name=\"object_placement\" type=\"fixed\">\n    <parent link=\"{WORLD_FRAME}\"/>\n    <child link=\"{OBJECT_FRAME}\"/>\n    <origin xyz=\"{}\" rpy=\"{} 0 {}\"/>\n  </joint>\n",
            xyz(object.centre_m),
            object.roll_rad,
            object.yaw_rad
        ));
    }
    out.push_str("</robot>\n");
    out
}
