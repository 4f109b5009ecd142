//! The six objects of METHOD.md §1 as solids on the base, sized for the BH8.
//!
//! World frame: z up, origin at the centre of the base's top surface, where
//! the object is placed. Each solid is convex and given in its own frame
//! (centred, z up); [`ObjectModel::pose`] puts it on the base.

use feel_rig::bh8::SceneGeometry;
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::shape::{Ball, ConvexPolyhedron, Cuboid, Cylinder, SharedShape};

/// A solid and the height of its centre above the base.
#[derive(Clone)]
pub struct ObjectModel {
    /// Class name.
    pub name: &'static str,
    /// The solid, centred at its own origin.
    pub shape: SharedShape,
    /// Height of the solid's centre above the base top, m.
    pub centre_height_m: f64,
    /// Human-readable dimensions, for the rig description.
    pub dimensions: &'static str,
    /// The solid as URDF draws it, where a URDF primitive is exact.
    pub scene: Option<SceneGeometry>,
    /// Roll about x taking the URDF primitive's axis to the solid's.
    pub scene_roll_rad: f64,
}

impl ObjectModel {
    /// The object's pose on the base, displaced by a placement offset in the
    /// base plane and a yaw about the vertical.
    pub fn pose(&self, offset_x_m: f64, offset_y_m: f64, yaw_rad: f64) -> Pose {
        Pose::new(Vector::new(offset_x_m, offset_y_m, self.centre_height_m), Vector::new(0.0, 0.0, yaw_rad))
    }
}

/// Builds the solid for a class name, or `None` for an unknown name.
pub fn object_model(name: &str) -> Option<ObjectModel> {
    let model = match name {
        // Equilateral triangular prism standing on one end: side 85 mm, 100 mm tall.
        "triangle" => {
            let side = 0.085;
            let circumradius = side / 3f64.sqrt();
            let half_height = 0.05;
            let mut points = Vec::new();
            for k in 0..3 {
                let angle = f64::from(k) * 2.0 * std::f64::consts::PI / 3.0;
                let (x, y) = (circumradius * libm::cos(angle), circumradius * libm::sin(angle));
                points.push(Vector::new(x, y, -half_height));
                points.push(Vector::new(x, y, half_height));
            }
            ObjectModel {
                name: "triangle",
                shape: convex_hull(&points),
                centre_height_m: half_height,
                dimensions: "equilateral prism, side 85 mm, height 100 mm",
                scene: None,
                scene_roll_rad: 0.0,
            }
        }
        // Cylinder lying on its side: radius 35 mm, 120 mm long, axis along the object's y.
        "cylinder" => ObjectModel {
            name: "cylinder",
            // parry's cylinder axis is its local y, which is horizontal here.
            shape: SharedShape::new(Cylinder::new(0.06, 0.035)),
            centre_height_m: 0.035,
            dimensions: "lying cylinder, radius 35 mm, length 120 mm",
            scene: Some(SceneGeometry::Cylinder { radius_m: 0.035, length_m: 0.12 }),
            // URDF's cylinder axis is its z; this one lies along y.
            scene_roll_rad: std::f64::consts::FRAC_PI_2,
        },
        "ball1" => ObjectModel {
            name: "ball1",
            shape: SharedShape::new(Ball::new(0.040)),
            centre_height_m: 0.040,
            dimensions: "sphere, radius 40 mm",
            scene: Some(SceneGeometry::Sphere(0.040)),
            scene_roll_rad: 0.0,
        },
        // A slightly oblong ball: like ball1 from some sides, not from others.
        "ball2" => ObjectModel {
            name: "ball2",
            shape: ellipsoid(0.040, 0.047, 0.042),
            centre_height_m: 0.042,
            dimensions: "ellipsoid, semi-axes 40 x 47 x 42 mm",
            scene: None,
            scene_roll_rad: 0.0,
        },
        "box1" => ObjectModel {
            name: "box1",
            shape: SharedShape::new(Cuboid::new(Vector::new(0.030, 0.040, 0.045))),
            centre_height_m: 0.045,
            dimensions: "cuboid, 60 x 80 x 90 mm",
            scene: Some(SceneGeometry::Box([0.060, 0.080, 0.090])),
            scene_roll_rad: 0.0,
        },
        "box2" => ObjectModel {
            name: "box2",
            shape: SharedShape::new(Cuboid::new(Vector::new(0.030, 0.046, 0.050))),
            centre_height_m: 0.050,
            dimensions: "cuboid, 60 x 92 x 100 mm",
            scene: Some(SceneGeometry::Box([0.060, 0.092, 0.100])),
            scene_roll_rad: 0.0,
        },
        _ => return None,
    };
    Some(model)
}

/// The object's outline seen from above, in its own frame (x, y in mm,
/// counter-clockwise): what a report draws the 30 locations around. A
/// location's wrist yaw θ points the hand's x axis (fingers 1 and 2) along
/// (cos θ, sin θ) in this frame.
pub fn top_outline_mm(name: &str) -> Option<Vec<[f64; 2]>> {
    let rectangle = |hx: f64, hy: f64| vec![[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]];
    let ellipse = |a: f64, b: f64| {
        (0..72)
            .map(|k| {
                let t = f64::from(k) * std::f64::consts::PI / 36.0;
                [a * libm::cos(t), b * libm::sin(t)]
            })
            .collect()
    };
    Some(match name {
        "triangle" => {
            let circumradius = 85.0 / 3f64.sqrt();
            (0..3)
                .map(|k| {
                    let angle = f64::from(k) * 2.0 * std::f64::consts::PI / 3.0;
                    [circumradius * libm::cos(angle), circumradius * libm::sin(angle)]
                })
                .collect()
        }
        "cylinder" => rectangle(35.0, 60.0),
        "ball1" => ellipse(40.0, 40.0),
        "ball2" => ellipse(40.0, 47.0),
        "box1" => rectangle(30.0, 40.0),
        "box2" => rectangle(30.0, 46.0),
        _ => return None,
    })
}

fn convex_hull(points: &[Vector]) -> SharedShape {
    match ConvexPolyhedron::from_convex_hull(points) {
        Some(hull) => SharedShape::new(hull),
        // Only reachable if the fixed point sets above were degenerate.
        None => SharedShape::new(Ball::new(0.04)),
    }
}

/// A convex polyhedron approximating an ellipsoid (latitude–longitude grid).
fn ellipsoid(a: f64, b: f64, c: f64) -> SharedShape {
    let mut points = Vec::new();
    let (rings, segments) = (16, 32);
    points.push(Vector::new(0.0, 0.0, c));
    points.push(Vector::new(0.0, 0.0, -c));
    for i in 1..rings {
        let polar = std::f64::consts::PI * f64::from(i) / f64::from(rings);
        for j in 0..segments {
            let azimuth = 2.0 * std::f64::consts::PI * f64::from(j) / f64::from(segments);
            points.push(Vector::new(
                a * libm::sin(polar) * libm::cos(azimuth),
                b * libm::sin(polar) * libm::sin(azimuth),
                c * libm::cos(polar),
            ));
        }
    }
    convex_hull(&points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outlines_lie_on_the_solids_widest_section() {
        for name in feel_rig::OBJECT_NAMES {
            let model = object_model(name).unwrap();
            let outline = top_outline_mm(name).unwrap();
            assert!(outline.len() >= 3, "{name}");
            // The outline is the section through the centre for every shape here.
            for [x, y] in outline {
                let point = Vector::new(x / 1000.0, y / 1000.0, 0.0);
                let distance = model.shape.distance_to_local_point(point, false);
                let inside = model.shape.contains_local_point(point);
                // 1 mm: the ellipsoid is a faceted approximation.
                assert!(distance < 1e-3 || inside, "{name} ({x}, {y}): {distance} m off the solid");
                let outside = Vector::new(x / 1000.0 * 1.05, y / 1000.0 * 1.05, 0.0);
                assert!(!model.shape.contains_local_point(outside), "{name} ({x}, {y}) is inside the solid");
            }
        }
    }
}
