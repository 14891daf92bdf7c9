//! Closest points between two segments, either of which may have zero length
//! (a sphere's core is the segment from its centre to itself).

use nalgebra::Vector3;

use super::direction::{perpendicular, unit};
use super::proximity::Proximity;

/// The parameter t ∈ [0, 1] of the point of the segment from `a` along `d`
/// nearest to p.
fn nearest_parameter(p: &Vector3<f64>, a: &Vector3<f64>, d: &Vector3<f64>) -> f64 {
    let length2 = d.norm_squared();
    if length2 > 0.0 {
        ((p - a).dot(d) / length2).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Core proximity of the segments [a0, a1] and [b0, b1]: the exact closest
/// points, normal from the first toward the second.
///
/// The squared distance is a convex quadratic on the square [0, 1]² of the two
/// parameters, so its minimum is the stationary point of the lines when that
/// lies inside, or else on one of the four sides, where it is an endpoint
/// against the other segment. Taking the best of those five candidates needs no
/// special case for parallel or zero-length segments.
pub(crate) fn segment_segment(a0: &Vector3<f64>, a1: &Vector3<f64>, b0: &Vector3<f64>, b1: &Vector3<f64>) -> Proximity {
    let (da, db) = (a1 - a0, b1 - b0);
    let on_a = |s: f64| a0 + da * s;
    let on_b = |t: f64| b0 + db * t;

    let first = on_b(nearest_parameter(a0, b0, &db));
    let mut best = (*a0, first, (first - a0).norm_squared());
    let mut consider = |p: Vector3<f64>, q: Vector3<f64>| {
        let gap2 = (q - p).norm_squared();
        if gap2 < best.2 {
            best = (p, q, gap2);
        }
    };
    consider(*a1, on_b(nearest_parameter(a1, b0, &db)));
    consider(on_a(nearest_parameter(b0, a0, &da)), *b0);
    consider(on_a(nearest_parameter(b1, a0, &da)), *b1);

    let n = da.cross(&db);
    let n2 = n.norm_squared();
    if n2 > 0.0 {
        // Stationary point of the two lines from cross products, which lose no
        // accuracy as the segments turn parallel (unlike a·e − b²). Clamping is
        // harmless: a stationary point outside the square loses to a side.
        let w = b0 - a0;
        let s = (w.cross(&db).dot(&n) / n2).clamp(0.0, 1.0);
        consider(on_a(s), on_b(nearest_parameter(&on_a(s), b0, &db)));
    }

    let (p, q, _) = best;
    let distance = (q - p).norm();
    // Where the cores touch, q − p is rounding noise; any direction normal to
    // both segments keeps the distance growing as b moves along it.
    let scale = 1.0 + a0.amax().max(a1.amax()).max(b0.amax()).max(b1.amax());
    let across = || unit(&n).unwrap_or_else(|| perpendicular(if da == Vector3::zeros() { &db } else { &da }));
    let normal = if distance > TOUCH * scale { unit(&(q - p)).unwrap_or_else(across) } else { across() };
    Proximity { distance, point_a: p, point_b: q, normal }
}

/// Core distance, relative to the size of the coordinates, below which the
/// cores count as touching: well above the rounding of the closest points.
const TOUCH: f64 = 1e-12;
