//! The six objects of SPEC §1 as solids on the base, sized for the BH8.
//!
//! World frame: z up, origin at the centre of the base's top surface, where
//! the object is placed. Each solid is convex and given in its own frame
//! (centred, z up); [`ObjectModel::pose`] puts it on the base.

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
            }
        }
        // Cylinder lying on its side: radius 35 mm, 120 mm long, axis along the object's y.
        "cylinder" => ObjectModel {
            name: "cylinder",
            // parry's cylinder axis is its local y, which is horizontal here.
            shape: SharedShape::new(Cylinder::new(0.06, 0.035)),
            centre_height_m: 0.035,
            dimensions: "lying cylinder, radius 35 mm, length 120 mm",
        },
        "ball1" => ObjectModel {
            name: "ball1",
            shape: SharedShape::new(Ball::new(0.040)),
            centre_height_m: 0.040,
            dimensions: "sphere, radius 40 mm",
        },
        // A slightly oblong ball: like ball1 from some sides, not from others.
        "ball2" => ObjectModel {
            name: "ball2",
            shape: ellipsoid(0.040, 0.047, 0.042),
            centre_height_m: 0.042,
            dimensions: "ellipsoid, semi-axes 40 x 47 x 42 mm",
        },
        "box1" => ObjectModel {
            name: "box1",
            shape: SharedShape::new(Cuboid::new(Vector::new(0.030, 0.040, 0.045))),
            centre_height_m: 0.045,
            dimensions: "cuboid, 60 x 80 x 90 mm",
        },
        "box2" => ObjectModel {
            name: "box2",
            shape: SharedShape::new(Cuboid::new(Vector::new(0.030, 0.046, 0.050))),
            centre_height_m: 0.050,
            dimensions: "cuboid, 60 x 92 x 100 mm",
        },
        _ => return None,
    };
    Some(model)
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
