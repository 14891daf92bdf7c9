//! Box–box proximity.
//!
//! Separated: for two convex polytopes some closest pair has a point on an
//! edge of one of them (a vertex of the contact set of the two supporting
//! faces lies on an edge of either face), so the least of the 24 edge–box
//! distances, each exact, is the exact distance.
//!
//! Overlapping: the penetration depth of two polytopes is the least overlap of
//! their projections over the face normals of their Minkowski difference,
//! which are among the 15 separating axes (3 + 3 face normals, 9 edge cross
//! products); any other unit axis only overestimates, so the minimum is exact.

use nalgebra::{Matrix3, Vector3};

use super::direction::unit;
use super::oriented_box::{clamp_to_box, segment_box_outside};
use super::proximity::Proximity;
use crate::math::Se3;

/// The twelve edges of the box [−h, h] at `pose`, as world endpoints.
fn edges(pose: &Se3, h: &Vector3<f64>) -> [(Vector3<f64>, Vector3<f64>); 12] {
    let mut edges = [(Vector3::zeros(), Vector3::zeros()); 12];
    for (n, edge) in edges.iter_mut().enumerate() {
        let (axis, corner) = (n / 4, n % 4);
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let mut low = Vector3::zeros();
        low[u] = if corner & 1 == 0 { -h[u] } else { h[u] };
        low[v] = if corner & 2 == 0 { -h[v] } else { h[v] };
        low[axis] = -h[axis];
        let mut high = low;
        high[axis] = h[axis];
        *edge = (pose.transform_point(&low), pose.transform_point(&high));
    }
    edges
}

/// The nearest pair of points of the solid boxes (a point of each, world) and
/// their squared distance, zero when they meet.
fn closest_points(
    pose_a: &Se3,
    ha: &Vector3<f64>,
    pose_b: &Se3,
    hb: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>, f64) {
    let mut best = (pose_a.translation, pose_b.translation, f64::INFINITY);
    // Edges of `from` against the solid box `to`; `flip` says `from` is b.
    let mut search = |from: &Se3, hf: &Vector3<f64>, to: &Se3, ht: &Vector3<f64>, flip: bool| {
        let into = to.inverse();
        for (e0, e1) in edges(from, hf) {
            let (l0, l1) = (into.transform_point(&e0), into.transform_point(&e1));
            let (t, squared) = segment_box_outside(&l0, &(l1 - l0), ht);
            if squared < best.2 {
                let on_edge = e0 + (e1 - e0) * t;
                let on_box = to.transform_point(&clamp_to_box(&(l0 + (l1 - l0) * t), ht));
                best = if flip { (on_box, on_edge, squared) } else { (on_edge, on_box, squared) };
            }
        }
    };
    search(pose_a, ha, pose_b, hb, false);
    search(pose_b, hb, pose_a, ha, true);
    best
}

/// Half the width of the box with axes `rotation` and half extents h along u.
fn projected_radius(rotation: &Matrix3<f64>, h: &Vector3<f64>, u: &Vector3<f64>) -> f64 {
    (0..3).map(|i| h[i] * rotation.column(i).dot(u).abs()).sum()
}

/// The least overlap of the projections over the 15 separating axes, and its
/// axis, pointing from a toward b.
fn least_overlap(pose_a: &Se3, ha: &Vector3<f64>, pose_b: &Se3, hb: &Vector3<f64>) -> (f64, Vector3<f64>) {
    let (ra, rb) = (&pose_a.rotation, &pose_b.rotation);
    let between = pose_b.translation - pose_a.translation;
    let mut best = (f64::INFINITY, Vector3::x());
    let mut consider = |axis: Vector3<f64>| {
        // Nearly parallel edges give an inaccurate cross product, but any unit
        // axis bounds the depth from above, so it is safe to keep.
        let Some(u) = unit(&axis) else { return };
        let u = if u.dot(&between) < 0.0 { -u } else { u };
        let overlap = projected_radius(ra, ha, &u) + projected_radius(rb, hb, &u) - u.dot(&between);
        if overlap < best.0 {
            best = (overlap, u);
        }
    };
    for i in 0..3 {
        consider(ra.column(i).into_owned());
    }
    for j in 0..3 {
        consider(rb.column(j).into_owned());
    }
    for i in 0..3 {
        for j in 0..3 {
            consider(ra.column(i).cross(&rb.column(j)));
        }
    }
    best
}

pub(crate) fn box_box(pose_a: &Se3, ha: &Vector3<f64>, pose_b: &Se3, hb: &Vector3<f64>) -> Proximity {
    let (on_a, on_b, squared) = closest_points(pose_a, ha, pose_b, hb);
    if squared > 0.0 {
        if let Some(normal) = unit(&(on_b - on_a)) {
            return Proximity { distance: (on_b - on_a).norm(), point_a: on_a, point_b: on_b, normal };
        }
    }
    let (depth, normal) = least_overlap(pose_a, ha, pose_b, hb);
    // Lifted along the normal past the depth, b is separated from a by a gap
    // along the normal, and its closest pair is where the two touch after the
    // minimal translation: the deepest points, once b is put back.
    let lift = depth.max(0.0) + ha.norm() + hb.norm();
    let lifted = Se3::new(pose_b.rotation, pose_b.translation + normal * lift);
    let (on_a, on_lifted, _) = closest_points(pose_a, ha, &lifted, hb);
    Proximity { distance: -depth, point_a: on_a, point_b: on_lifted - normal * lift, normal }
}
