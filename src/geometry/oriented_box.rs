//! Distances from points and segments to a box, in the box frame where it is
//! the axis-aligned box [−h, h].

use nalgebra::Vector3;

use super::direction::unit;
use super::proximity::Proximity;
use crate::math::Se3;

/// Where a point stands relative to a box: the nearest surface point (for a
/// point inside, the one on the shallowest face), the point's signed distance
/// and the unit normal from the box toward the point.
#[derive(Clone, Copy, Debug)]
struct BoxContact {
    surface: Vector3<f64>,
    signed_distance: f64,
    normal: Vector3<f64>,
}

/// The point of the solid box nearest to p.
pub(crate) fn clamp_to_box(p: &Vector3<f64>, h: &Vector3<f64>) -> Vector3<f64> {
    // max/min rather than clamp, which panics when −h > h.
    p.zip_map(h, |x, h| x.max(-h).min(h))
}

/// Relative difference of depth below which two faces count as equally shallow.
const TIE: f64 = 1e-10;

/// The contact of the point p with the box [−h, h]. `along` is the direction
/// of the segment p lies on (zero for a point): it decides between faces that
/// are equally shallow.
fn point_box(p: &Vector3<f64>, h: &Vector3<f64>, along: &Vector3<f64>) -> BoxContact {
    let inside = (0..3).all(|i| p[i].abs() <= h[i]);
    if inside {
        // Out through the shallowest face. The deepest point of a segment is
        // usually equally deep under two faces, so rounding must not choose:
        // faces within a tolerance of the least depth tie. Of those, the face
        // the segment runs most nearly along wins (the face a segment lying in a
        // face or along an edge touches), then the first of +x, −x, +y, −y, +z, −z.
        let depth = |face: usize| h[face / 2] - if face % 2 == 0 { p[face / 2] } else { -p[face / 2] };
        let least = (0..6).map(depth).fold(f64::INFINITY, f64::min);
        let (tolerance, slack) = (TIE * (1.0 + h.amax()), TIE * along.amax());
        let face = (0..6)
            .filter(|&face| depth(face) <= least + tolerance)
            .reduce(|best, face| if along[face / 2].abs() < along[best / 2].abs() - slack { face } else { best })
            .unwrap_or(0);
        let (k, side) = (face / 2, if face % 2 == 0 { 1.0 } else { -1.0 });
        let mut surface = *p;
        surface[k] = side * h[k];
        let mut normal = Vector3::zeros();
        normal[k] = side;
        return BoxContact { surface, signed_distance: -depth(face), normal };
    }
    let surface = clamp_to_box(p, h);
    let offset = p - surface;
    // Outside, some coordinate differs from its clamp, so `unit` succeeds on finite input.
    let normal = unit(&offset).unwrap_or_else(Vector3::x);
    BoxContact { surface, signed_distance: offset.norm(), normal }
}

/// The parameter t ∈ [0, 1] minimising the squared distance from a + t d to
/// the solid box, and that squared distance (zero where the segment meets it).
///
/// Exact: the squared distance is convex and piecewise quadratic in t, with
/// knots where a coordinate crosses a face plane; on each piece the quadratic
/// is minimised in closed form.
pub(crate) fn segment_box_outside(a: &Vector3<f64>, d: &Vector3<f64>, h: &Vector3<f64>) -> (f64, f64) {
    let squared = |t: f64| {
        let p = a + d * t;
        (p - clamp_to_box(&p, h)).norm_squared()
    };
    let mut knots = [0.0; 8];
    knots[1] = 1.0;
    let mut count = 2;
    for i in 0..3 {
        if d[i] != 0.0 {
            for face in [-h[i], h[i]] {
                let t = (face - a[i]) / d[i];
                if t > 0.0 && t < 1.0 {
                    knots[count] = t;
                    count += 1;
                }
            }
        }
    }
    let knots = &mut knots[..count];
    knots.sort_unstable_by(f64::total_cmp);

    let mut best = (0.0, squared(0.0));
    let mut consider = |t: f64| {
        let f = squared(t);
        if f < best.1 {
            best = (t, f);
        }
    };
    for piece in knots.windows(2) {
        let (t0, t1) = (piece[0], piece[1]);
        consider(t1);
        // The faces a piece lies beyond are those its midpoint lies beyond.
        let mid = 0.5 * (t0 + t1);
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..3 {
            let x = a[i] + d[i] * mid;
            let face = if x > h[i] {
                h[i]
            } else if x < -h[i] {
                -h[i]
            } else {
                continue;
            };
            num += d[i] * (face - a[i]);
            den += d[i] * d[i];
        }
        if den > 0.0 {
            consider((num / den).max(t0).min(t1));
        } else {
            // A piece inside the box: its midpoint is there without the rounding of a knot.
            consider(mid);
        }
    }
    best
}

/// For a segment that meets the box: the parameter of its deepest point, which
/// minimises maxᵢ (|xᵢ| − hᵢ), the signed distance inside the box.
///
/// Exact: that function is the upper envelope of six lines in t, so its minimum
/// over [0, 1] is at an end or where two of the lines cross. `meeting` (a
/// parameter where the segment is in the box) is a candidate too, so the
/// answer is in the box (to the tie tolerance). A segment at constant depth (along a face or an
/// edge) has a flat minimum; its middle is taken, where the shallowest face is
/// the one the segment runs along, not one it happens to end on.
fn segment_box_deepest(a: &Vector3<f64>, d: &Vector3<f64>, h: &Vector3<f64>, meeting: f64) -> f64 {
    let mut offset = [0.0; 6];
    let mut slope = [0.0; 6];
    for i in 0..3 {
        offset[2 * i] = a[i] - h[i];
        slope[2 * i] = d[i];
        offset[2 * i + 1] = -a[i] - h[i];
        slope[2 * i + 1] = -d[i];
    }
    let envelope = |t: f64| (0..6).map(|k| offset[k] + slope[k] * t).fold(f64::NEG_INFINITY, f64::max);

    // 3 + 15 candidates: the ends, `meeting` and the crossings of each pair of lines.
    let mut candidates = [0.0; 18];
    candidates[1] = 1.0;
    candidates[2] = meeting;
    let mut count = 3;
    for j in 0..6 {
        for k in j + 1..6 {
            if slope[j] != slope[k] {
                let t = (offset[k] - offset[j]) / (slope[j] - slope[k]);
                if t > 0.0 && t < 1.0 {
                    candidates[count] = t;
                    count += 1;
                }
            }
        }
    }
    let candidates = &candidates[..count];
    let least = candidates.iter().map(|&t| envelope(t)).fold(f64::INFINITY, f64::min);
    // The envelope is convex, so the candidates within the tolerance of the least
    // value span the flat bottom, and its middle is on it too.
    let tolerance = TIE * (1.0 + h.amax());
    let (low, high) = candidates
        .iter()
        .filter(|&&t| envelope(t) <= least + tolerance)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(low, high), &t| (low.min(t), high.max(t)));
    if low <= high {
        0.5 * (low + high)
    } else {
        meeting
    }
}

/// The parameter of the segment's point nearest to the box, or deepest inside
/// it, with that point's contact; all in the box frame.
fn segment_box(a: &Vector3<f64>, b: &Vector3<f64>, h: &Vector3<f64>) -> (f64, BoxContact) {
    let d = b - a;
    let (t, squared) = segment_box_outside(a, &d, h);
    let t = if squared > 0.0 { t } else { segment_box_deepest(a, &d, h, t) };
    (t, point_box(&(a + d * t), h, &d))
}

/// Core proximity of the segment [a, b] (world) against the box [−h, h] at
/// `pose`, normal from the segment toward the box. A point is the segment [p, p].
pub(crate) fn segment_box_proximity(a: &Vector3<f64>, b: &Vector3<f64>, pose: &Se3, h: &Vector3<f64>) -> Proximity {
    let to_box = pose.inverse();
    let (t, contact) = segment_box(&to_box.transform_point(a), &to_box.transform_point(b), h);
    Proximity {
        distance: contact.signed_distance,
        point_a: a + (b - a) * t,
        point_b: pose.transform_point(&contact.surface),
        normal: -(pose.rotation * contact.normal),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The face `point_box` leaves through, as (axis, side).
    fn face(p: [f64; 3], h: [f64; 3], along: [f64; 3]) -> (usize, f64) {
        let c = point_box(&Vector3::from(p), &Vector3::from(h), &Vector3::from(along));
        let k = c.normal.iamax();
        (k, c.normal[k])
    }

    /// The parameter `segment_box` takes on the segment [a, b].
    fn parameter(a: [f64; 3], b: [f64; 3], h: [f64; 3]) -> f64 {
        segment_box(&Vector3::from(a), &Vector3::from(b), &Vector3::from(h)).0
    }

    #[test]
    fn depths_within_the_tie_tolerance_of_the_least_are_one_flat_bottom() {
        // Inside the unit cube, 0.5 under +x at t = 0 and shallower by δ at t = 1, no two
        // faces' depths crossing between: within the tolerance, 1e-10 · (1 + 1), the bottom is
        // flat and its middle is taken; past it, the deeper end. δ = 5e-10 leaves the middle
        // (δ/2) past it too, so the answer does not hang on which point of the segment, all
        // in the box, segment_box_outside returns.
        assert_eq!(parameter([0.5, 0.1, 0.0], [0.5 + 1.5e-10, 0.4, 0.0], [1.0; 3]), 0.5);
        assert_eq!(parameter([0.5, 0.1, 0.0], [0.5 + 5e-10, 0.4, 0.0], [1.0; 3]), 0.0);
    }

    #[test]
    fn faces_within_the_tie_tolerance_of_the_shallowest_are_equally_shallow() {
        // +x is deeper than +y by d. The tolerance is 1e-10 · (1 + the largest
        // half extent): within it the first face (+x) is taken, past it +y.
        let (h, e) = (1.0, 0.1);
        assert_eq!(face([h - e - 1.5e-10, h - e, 0.0], [h; 3], [0.0; 3]), (0, 1.0));
        assert_eq!(face([h - e - 2.5e-10, h - e, 0.0], [h; 3], [0.0; 3]), (1, 1.0));
        // The tolerance grows with the box: 5e-9 ties on a 1000 m box.
        let h = 1000.0;
        assert_eq!(face([h - e - 5e-9, h - e, 0.0], [h; 3], [0.0; 3]), (0, 1.0));
        assert_eq!(face([h - e - 5e-7, h - e, 0.0], [h; 3], [0.0; 3]), (1, 1.0));
    }

    #[test]
    fn of_equally_shallow_faces_the_one_the_segment_runs_along_wins() {
        // Equally deep under +x and +y: a segment along x runs along +y's
        // face, one along y along +x's.
        let p = [0.9, 0.9, 0.0];
        assert_eq!(face(p, [1.0; 3], [1.0, 0.1, 0.0]), (1, 1.0));
        assert_eq!(face(p, [1.0; 3], [0.1, 1.0, 0.0]), (0, 1.0));
        // Directions alike to 1e-10 of their length do not choose: the first
        // face wins. The slack scales with the direction's length (here 3).
        assert_eq!(face(p, [1.0; 3], [3.0, 3.0 - 2e-10, 0.0]), (0, 1.0));
        assert_eq!(face(p, [1.0; 3], [3.0, 3.0 - 6e-10, 0.0]), (1, 1.0));
        // Shorter by the slack exactly is still alike.
        assert_eq!(face(p, [1.0; 3], [1.0, 1.0 - 1e-10, 0.0]), (0, 1.0));
        // Three faces tie at a corner: the least component of the direction
        // wins, here y's over x's, then over z's.
        assert_eq!(face([0.9, 0.9, 0.9], [1.0; 3], [1.0, 0.5, 0.7]), (1, 1.0));
        assert_eq!(face([0.9, 0.9, 0.9], [1.0; 3], [1.0, 0.7, 0.5]), (2, 1.0));
    }
}
