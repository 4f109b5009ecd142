//! The kinematic trees of feel's hands on their positioning table: rigid
//! transforms, joints, and the URDF and `/tf` transforms that a tree gives,
//! what `robot_state_publisher` would publish from the same URDF and joint
//! states. [`crate::bh8`] and [`crate::gripper`] are the trees.
//!
//! Frames: `world` is the centre of the base's top surface, z up, where the
//! object is placed. The table carries the wrist: `table_x`, `table_y`,
//! `table_z` (prismatic, m; `table_z` is the palm's height above the base)
//! and `table_yaw` (revolute about z, rad), down to the hand's palm frame.

use crate::{RigSample, TableState};

/// The root frame: the base's top surface, z up.
pub const WORLD_FRAME: &str = "world";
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
pub(crate) enum Motion {
    Fixed,
    /// Along the axis, m, within limits.
    Prismatic([f64; 3], f64, f64),
    /// About the axis, rad, within limits.
    Revolute([f64; 3], f64, f64),
    /// About the axis, rad, without limits (the wrist turns a whole circle).
    Continuous([f64; 3]),
}

/// The travel of the joint `name` among `joints`: (lower, upper), for a
/// prismatic or revolute joint.
pub(crate) fn travel_of(joints: &[Joint], name: &str) -> Option<(f64, f64)> {
    match joints.iter().find(|j| j.name == name)?.motion {
        Motion::Prismatic(_, lower, upper) | Motion::Revolute(_, lower, upper) => Some((lower, upper)),
        Motion::Fixed | Motion::Continuous(_) => None,
    }
}

/// One joint of the tree: its child's origin in the parent at zero.
pub(crate) struct Joint {
    pub(crate) name: &'static str,
    pub(crate) parent: &'static str,
    pub(crate) child: &'static str,
    pub(crate) origin: [f64; 3],
    /// Fixed rotation of the origin, as a pitch about y, rad.
    pub(crate) origin_pitch_rad: f64,
    /// Fixed rotation of the origin, as a yaw about z, rad.
    pub(crate) origin_yaw_rad: f64,
    pub(crate) motion: Motion,
}

pub(crate) const Z: [f64; 3] = [0.0, 0.0, 1.0];
pub(crate) const Y: [f64; 3] = [0.0, 1.0, 0.0];

impl Joint {
    pub(crate) fn origin_transform(&self) -> Transform {
        let [x, y, z] = self.origin;
        Transform::translation(x, y, z)
            .then(&Transform::rotation(Z, self.origin_yaw_rad))
            .then(&Transform::rotation(Y, self.origin_pitch_rad))
    }

    pub(crate) fn at(&self, position: f64) -> Transform {
        let motion = match self.motion {
            Motion::Fixed => Transform::IDENTITY,
            Motion::Prismatic(axis, ..) => {
                Transform::translation(axis[0] * position, axis[1] * position, axis[2] * position)
            }
            Motion::Revolute(axis, _, _) | Motion::Continuous(axis) => Transform::rotation(axis, position),
        };
        self.origin_transform().then(&motion)
    }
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

pub(crate) fn xyz(v: [f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

/// One `<visual>`: a geometry element at an origin, in a material.
pub(crate) fn visual(xyz_m: [f64; 3], rpy_rad: [f64; 3], geometry: &str, material: &str) -> String {
    format!(
        "    <visual>\n      <origin xyz=\"{}\" rpy=\"{}\"/>\n      <geometry>{geometry}</geometry>\n      <material name=\"{material}\"/>\n    </visual>\n",
        xyz(xyz_m),
        xyz(rpy_rad)
    )
}

/// A rod of `length_m` along a link's x axis from its origin (URDF's
/// cylinders lie along z: pitched a quarter turn).
pub(crate) fn rod(length_m: f64, radius_m: f64, material: &str) -> String {
    let geometry = format!("<cylinder radius=\"{radius_m}\" length=\"{length_m}\"/>");
    visual([length_m / 2.0, 0.0, 0.0], [0.0, std::f64::consts::FRAC_PI_2, 0.0], &geometry, material)
}

/// The table's four joints, from the world down to the palm frame `palm`.
pub(crate) fn table_joints(palm: &'static str) -> [Joint; 4] {
    let j = |name, parent, child, motion| Joint {
        name,
        parent,
        child,
        origin: [0.0; 3],
        origin_pitch_rad: 0.0,
        origin_yaw_rad: 0.0,
        motion,
    };
    [
        j("table_x", WORLD_FRAME, "table_x_link", Motion::Prismatic([1.0, 0.0, 0.0], -1.0, 1.0)),
        j("table_y", "table_x_link", "table_y_link", Motion::Prismatic(Y, -1.0, 1.0)),
        j("table_z", "table_y_link", "table_z_link", Motion::Prismatic(Z, -1.0, 1.0)),
        j("table_yaw", "table_z_link", palm, Motion::Continuous(Z)),
    ]
}

/// A table joint's reading, by its joint-state name.
fn table_position(table: &TableState, joint: &str) -> Option<f64> {
    match joint {
        "table_x" => Some(table.x_m),
        "table_y" => Some(table.y_m),
        "table_z" => Some(table.z_m),
        "table_yaw" => Some(table.yaw_rad),
        _ => None,
    }
}

/// A joint's position in a sample, by the joint-state names recordings use:
/// the table's, or the hand's (`hand_joints`, in the order of the sample's
/// readings). A joint that is not read (a fixed one) is at 0.
pub(crate) fn position(sample: &RigSample, hand_joints: &[&str], joint: &str) -> f64 {
    table_position(&sample.table, joint)
        .or_else(|| {
            let index = hand_joints.iter().position(|&n| n == joint)?;
            sample.hand.position.get(index).copied()
        })
        .unwrap_or(0.0)
}

/// The moving joints' transforms for one sample, parents first.
pub(crate) fn moving_transforms(
    joints: &[Joint],
    hand_joints: &[&str],
    sample: &RigSample,
) -> Vec<FrameTransform> {
    joints
        .iter()
        .filter(|j| j.motion != Motion::Fixed)
        .map(|j| FrameTransform {
            parent: j.parent,
            child: j.child,
            transform: j.at(position(sample, hand_joints, j.name)),
        })
        .collect()
}

/// The fixed joints' transforms, and the object's if known.
pub(crate) fn fixed_transforms(joints: &[Joint], object: Option<&SceneObject>) -> Vec<FrameTransform> {
    let mut fixed: Vec<FrameTransform> = joints
        .iter()
        .filter(|j| j.motion == Motion::Fixed)
        .map(|j| FrameTransform { parent: j.parent, child: j.child, transform: j.at(0.0) })
        .collect();
    if let Some(object) = object {
        fixed.push(FrameTransform { parent: WORLD_FRAME, child: OBJECT_FRAME, transform: object.pose() });
    }
    fixed
}

/// The URDF of a tree: `header` (the XML declaration, a comment, the
/// `<robot>` element), the materials, the base plate, each joint's child link
/// with the visuals `visuals` gives it, and the object if given.
pub(crate) fn render_urdf(
    header: &str,
    joints: &[Joint],
    visuals: &dyn Fn(&Joint) -> String,
    object: Option<&SceneObject>,
) -> String {
    let mut out = String::from(header);
    out.push_str("  <material name=\"hand\"><color rgba=\"0.55 0.57 0.62 1\"/></material>\n");
    out.push_str("  <material name=\"finger\"><color rgba=\"0.25 0.27 0.32 1\"/></material>\n");
    out.push_str("  <material name=\"base\"><color rgba=\"0.82 0.80 0.74 1\"/></material>\n");
    out.push_str("  <material name=\"object\"><color rgba=\"0.90 0.55 0.20 1\"/></material>\n");
    let link = |name: &str, visuals: &str| format!("  <link name=\"{name}\">\n{visuals}  </link>\n");
    // The base plate under the object, its top at z = 0.
    let plate = visual([0.0, 0.0, -0.01], [0.0; 3], "<box size=\"0.4 0.4 0.02\"/>", "base");
    out.push_str(&link(WORLD_FRAME, &plate));
    for joint in joints {
        let visuals = visuals(joint);
        out.push_str(&link(joint.child, &visuals));
        let kind = match joint.motion {
            Motion::Fixed => "fixed",
            Motion::Prismatic(..) => "prismatic",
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
            Motion::Prismatic(axis, lower, upper) => {
                out.push_str(&format!("    <axis xyz=\"{}\"/>\n", xyz(axis)));
                out.push_str(&format!(
                    "    <limit lower=\"{lower}\" upper=\"{upper}\" effort=\"100\" velocity=\"0.5\"/>\n"
                ));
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
