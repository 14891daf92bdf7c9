//! The proximity of two shapes: signed distance, witness points and normal.

use nalgebra::Vector3;

use super::box_box::box_box;
use super::oriented_box::segment_box_proximity;
use super::segment::segment_segment;
use super::shape::Shape;
use crate::math::Se3;

/// How two shapes a and b stand to each other.
///
/// Always `point_b − point_a = distance · normal` (to rounding), and `normal`
/// is a unit vector, so to first order a velocity damper may use
/// d/dt distance = normal · (ṗ_b − ṗ_a) for the witness points moving rigidly
/// with their shapes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Proximity {
    /// Distance between the surfaces; negative when the shapes overlap, and
    /// then minus a penetration depth (see [`proximity`] for how exact).
    pub distance: f64,
    /// The point of a nearest to b; for an overlap, the point of a deepest in b.
    pub point_a: Vector3<f64>,
    /// The point of b nearest to a; for an overlap, the point of b deepest in a.
    pub point_b: Vector3<f64>,
    /// Unit vector from a toward b: moving b along it increases the distance.
    pub normal: Vector3<f64>,
}

impl Proximity {
    /// The same proximity seen from b: points exchanged, normal reversed.
    pub fn swapped(&self) -> Proximity {
        Proximity { distance: self.distance, point_a: self.point_b, point_b: self.point_a, normal: -self.normal }
    }

    /// The proximity of the cores grown by radii: the witnesses move out along
    /// the normal, which is the exact signed distance of the grown shapes
    /// because a core's Minkowski difference with a point or segment core has
    /// no interior (and a box core is never grown).
    fn grown(self, radius_a: f64, radius_b: f64) -> Proximity {
        Proximity {
            distance: self.distance - radius_a - radius_b,
            point_a: self.point_a + self.normal * radius_a,
            point_b: self.point_b - self.normal * radius_b,
            normal: self.normal,
        }
    }
}

/// A shape as a core and the radius it is grown by.
enum Core {
    Segment { a: Vector3<f64>, b: Vector3<f64>, radius: f64 },
    Box { pose: Se3, half_extents: Vector3<f64> },
}

fn core(shape: &Shape) -> Core {
    match *shape {
        Shape::Sphere { center, radius } => Core::Segment { a: center, b: center, radius },
        Shape::Capsule { a, b, radius } => Core::Segment { a, b, radius },
        Shape::Box { pose, half_extents } => Core::Box { pose, half_extents },
    }
}

/// Signed distance, witness points and normal between shapes a and b.
///
/// Exact (to rounding) whenever the shapes are separated, for every pair.
/// For overlaps:
/// - sphere and capsule pairs: exact penetration depth;
/// - sphere–box: exact; capsule–box: the depth of the segment point deepest in
///   the box, out through its shallowest face, plus the radius (a lower bound
///   on the depth, exact when one translation frees every point of the segment,
///   e.g. a sphere, or a segment parallel to that face);
/// - box–box: exact, from the 15 separating axes; the witnesses are where the
///   boxes touch after b is moved back by the depth along the normal.
///
/// When the closest features are not unique (parallel segments, a centre on a
/// segment or at a box's centre) a fixed choice among them is returned; inside
/// a box, faces within 1e-10 (relative to the box size) of the shallowest count
/// as tied, so that rounding does not flip the normal between them.
pub fn proximity(a: &Shape, b: &Shape) -> Proximity {
    match (core(a), core(b)) {
        (Core::Segment { a: a0, b: a1, radius: ra }, Core::Segment { a: b0, b: b1, radius: rb }) => {
            segment_segment(&a0, &a1, &b0, &b1).grown(ra, rb)
        }
        (Core::Segment { a: a0, b: a1, radius }, Core::Box { pose, half_extents }) => {
            segment_box_proximity(&a0, &a1, &pose, &half_extents).grown(radius, 0.0)
        }
        (Core::Box { pose, half_extents }, Core::Segment { a: b0, b: b1, radius }) => {
            segment_box_proximity(&b0, &b1, &pose, &half_extents).grown(radius, 0.0).swapped()
        }
        (Core::Box { pose: pa, half_extents: ha }, Core::Box { pose: pb, half_extents: hb }) => {
            box_box(&pa, &ha, &pb, &hb)
        }
    }
}
