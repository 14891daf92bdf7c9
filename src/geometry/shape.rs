//! The shapes a link or an obstacle is made of.

use nalgebra::Vector3;

use crate::math::Se3;

/// A convex collision shape in the coordinates of some frame.
///
/// Preconditions (not checked, since shapes are built once at set-up):
/// radii and half extents are non-negative and `pose.rotation` is a rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// The points within `radius` of `center`.
    Sphere {
        /// Centre (m).
        center: Vector3<f64>,
        /// Radius (m).
        radius: f64,
    },
    /// The points within `radius` of the segment from `a` to `b`.
    Capsule {
        /// One end of the axis segment (m).
        a: Vector3<f64>,
        /// The other end of the axis segment (m).
        b: Vector3<f64>,
        /// Radius (m).
        radius: f64,
    },
    /// The box [−h, h] (h = `half_extents`) in the frame `pose`, so centred at
    /// `pose.translation`.
    Box {
        /// Pose of the box's own frame: centre and axes.
        pose: Se3,
        /// Half the side lengths along the box's axes (m).
        half_extents: Vector3<f64>,
    },
}

impl Shape {
    /// The shape moved rigidly by g: its points p become g · p.
    pub fn transformed(&self, g: &Se3) -> Shape {
        match *self {
            Shape::Sphere { center, radius } => Shape::Sphere { center: g.transform_point(&center), radius },
            Shape::Capsule { a, b, radius } => {
                Shape::Capsule { a: g.transform_point(&a), b: g.transform_point(&b), radius }
            }
            Shape::Box { pose, half_extents } => Shape::Box { pose: *g * pose, half_extents },
        }
    }
}
