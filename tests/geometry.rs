//! Collision geometry checked against closed forms, against its own invariants
//! (witnesses on the surfaces, symmetry, rigid motion), against brute-force
//! sampling of the surfaces and against finite differences of the distance.

mod counting;

mod reproducible;

use std::f64::consts::{FRAC_1_SQRT_2, PI, SQRT_2};

use approx::assert_relative_eq;
use counting::allocations;
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use reproducible::reproducible;
use trident::geometry::{proximity, Proximity, Shape};
use trident::math::so3;
use trident::{Se3, Twist};

// ---------------------------------------------------------------- shapes and references

fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

fn sphere(center: Vector3<f64>, radius: f64) -> Shape {
    Shape::Sphere { center, radius }
}

fn capsule(a: Vector3<f64>, b: Vector3<f64>, radius: f64) -> Shape {
    Shape::Capsule { a, b, radius }
}

fn cuboid(pose: Se3, half_extents: Vector3<f64>) -> Shape {
    Shape::Box { pose, half_extents }
}

fn unit_cube() -> Shape {
    cuboid(Se3::identity(), v(1.0, 1.0, 1.0))
}

fn rotation_about(axis: Vector3<f64>, angle: f64) -> Matrix3<f64> {
    so3::exp(&(axis.normalize() * angle))
}

/// Signed distance from p to a shape, written independently of the crate.
fn signed_distance(shape: &Shape, p: &Vector3<f64>) -> f64 {
    match *shape {
        Shape::Sphere { center, radius } => (p - center).norm() - radius,
        Shape::Capsule { a, b, radius } => {
            let d = b - a;
            let t = if d.norm_squared() > 0.0 { ((p - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0) } else { 0.0 };
            (p - (a + d * t)).norm() - radius
        }
        Shape::Box { pose, half_extents } => {
            let q = pose.inverse().transform_point(p).abs() - half_extents;
            q.map(|x| x.max(0.0)).norm() + q.max().min(0.0)
        }
    }
}

/// The support function h(u) = max over the shape of u · x.
fn support(shape: &Shape, u: &Vector3<f64>) -> f64 {
    match *shape {
        Shape::Sphere { center, radius } => center.dot(u) + radius * u.norm(),
        Shape::Capsule { a, b, radius } => a.dot(u).max(b.dot(u)) + radius * u.norm(),
        Shape::Box { pose, half_extents } => {
            pose.translation.dot(u)
                + (0..3).map(|i| half_extents[i] * pose.rotation.column(i).dot(u).abs()).sum::<f64>()
        }
    }
}

/// An orthonormal pair perpendicular to the unit vector u.
fn basis_perpendicular(u: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if u.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let e1 = u.cross(&helper).normalize();
    (e1, u.cross(&e1))
}

/// n roughly even directions (a Fibonacci lattice).
fn directions(n: usize) -> impl Iterator<Item = Vector3<f64>> {
    let golden = PI * (3.0 - 5f64.sqrt());
    (0..n).map(move |i| {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        let phi = golden * i as f64;
        v(r * phi.cos(), r * phi.sin(), z)
    })
}

/// Points on the surface of a shape, about `density` per unit of length.
fn surface_samples(shape: &Shape, density: usize) -> Vec<Vector3<f64>> {
    let mut points = Vec::new();
    match *shape {
        Shape::Sphere { center, radius } => points.extend(directions(density * density).map(|u| center + u * radius)),
        Shape::Capsule { a, b, radius } => {
            let axis = b - a;
            let length = axis.norm();
            if length > 0.0 {
                let u = axis / length;
                let (e1, e2) = basis_perpendicular(&u);
                let rings = (density as f64 * length).ceil() as usize + 1;
                for i in 0..=rings {
                    let c = a + axis * (i as f64 / rings as f64);
                    for k in 0..4 * density {
                        let phi = 2.0 * PI * k as f64 / (4 * density) as f64;
                        points.push(c + (e1 * phi.cos() + e2 * phi.sin()) * radius);
                    }
                }
                // Only the outer half of each end sphere is surface.
                for w in directions(2 * density * density) {
                    if w.dot(&u) <= 0.0 {
                        points.push(a + w * radius);
                    } else {
                        points.push(b + w * radius);
                    }
                }
            } else {
                points.extend(directions(density * density).map(|w| a + w * radius));
            }
        }
        Shape::Box { pose, half_extents: h } => {
            for axis in 0..3 {
                let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
                let (ni, nj) =
                    ((density as f64 * h[i]).ceil() as usize + 1, (density as f64 * h[j]).ceil() as usize + 1);
                for side in [-1.0, 1.0] {
                    for a in 0..=ni {
                        for b in 0..=nj {
                            let mut p = Vector3::zeros();
                            p[axis] = side * h[axis];
                            p[i] = h[i] * (2.0 * a as f64 / ni as f64 - 1.0);
                            p[j] = h[j] * (2.0 * b as f64 / nj as f64 - 1.0);
                            points.push(pose.transform_point(&p));
                        }
                    }
                }
            }
        }
    }
    points
}

fn assert_finite(p: &Proximity) {
    assert!(p.distance.is_finite(), "{p:?}");
    assert!(p.point_a.iter().chain(p.point_b.iter()).chain(p.normal.iter()).all(|x| x.is_finite()), "{p:?}");
    assert!((p.normal.norm() - 1.0).abs() < 1e-12, "normal not unit: {p:?}");
}

fn check(p: &Proximity, distance: f64, point_a: Vector3<f64>, point_b: Vector3<f64>, normal: Vector3<f64>) {
    assert_finite(p);
    assert_relative_eq!(p.distance, distance, epsilon = 1e-12);
    assert_relative_eq!(p.point_a, point_a, epsilon = 1e-12);
    assert_relative_eq!(p.point_b, point_b, epsilon = 1e-12);
    assert_relative_eq!(p.normal, normal, epsilon = 1e-12);
}

// ---------------------------------------------------------------- closed forms: spheres and capsules

#[test]
fn two_spheres() {
    let a = sphere(v(0.0, 0.0, 0.0), 1.0);
    let p = proximity(&a, &sphere(v(3.0, 0.0, 0.0), 0.5));
    check(&p, 1.5, v(1.0, 0.0, 0.0), v(2.5, 0.0, 0.0), Vector3::x());
    // Overlapping: the deepest point of each lies inside the other.
    let p = proximity(&a, &sphere(v(0.0, 1.2, 0.0), 0.5));
    check(&p, -0.3, v(0.0, 1.0, 0.0), v(0.0, 0.7, 0.0), Vector3::y());
}

#[test]
fn concentric_spheres_get_a_valid_normal() {
    let p = proximity(&sphere(v(1.0, 2.0, 3.0), 1.0), &sphere(v(1.0, 2.0, 3.0), 0.5));
    assert_finite(&p);
    assert_relative_eq!(p.distance, -1.5, epsilon = 1e-15);
    assert_relative_eq!(p.point_b - p.point_a, p.normal * p.distance, epsilon = 1e-15);
}

#[test]
fn sphere_beside_and_beyond_a_capsule() {
    let link = capsule(v(-1.0, 0.0, 0.0), v(1.0, 0.0, 0.0), 0.2);
    let side = proximity(&sphere(v(0.3, 2.0, 0.0), 0.5), &link);
    check(&side, 1.3, v(0.3, 1.5, 0.0), v(0.3, 0.2, 0.0), -Vector3::y());
    // Beyond the end the nearest core point is the endpoint.
    let end = proximity(&link, &sphere(v(3.0, 0.0, 4.0), 0.5));
    let u = v(2.0, 0.0, 4.0) / 20f64.sqrt();
    check(&end, 20f64.sqrt() - 0.7, v(1.0, 0.0, 0.0) + u * 0.2, v(3.0, 0.0, 4.0) - u * 0.5, u);
    // A centre on the core: overlap by both radii, normal perpendicular to the axis.
    let on_axis = proximity(&link, &sphere(v(0.5, 0.0, 0.0), 0.5));
    assert_finite(&on_axis);
    assert_relative_eq!(on_axis.distance, -0.7, epsilon = 1e-15);
    assert_relative_eq!(on_axis.normal.x, 0.0, epsilon = 1e-15);
}

#[test]
fn parallel_capsules() {
    // Overlapping spans: any pair across the overlap is closest; the distance is fixed.
    let a = capsule(v(0.0, 0.0, 0.0), v(2.0, 0.0, 0.0), 0.1);
    let p = proximity(&a, &capsule(v(1.0, 1.0, 0.0), v(3.0, 1.0, 0.0), 0.1));
    assert_finite(&p);
    assert_relative_eq!(p.distance, 0.8, epsilon = 1e-12);
    assert_relative_eq!(p.normal, Vector3::y(), epsilon = 1e-12);
    assert!((1.0..=2.0).contains(&p.point_a.x), "{p:?}");
    assert_relative_eq!(p.point_b - p.point_a, v(0.0, 0.8, 0.0), epsilon = 1e-12);
    // Disjoint spans: endpoint to endpoint.
    let p = proximity(&a, &capsule(v(3.0, 1.0, 0.0), v(5.0, 1.0, 0.0), 0.1));
    let u = v(1.0, 1.0, 0.0) * FRAC_1_SQRT_2;
    check(&p, SQRT_2 - 0.2, v(2.0, 0.0, 0.0) + u * 0.1, v(3.0, 1.0, 0.0) - u * 0.1, u);
    // Collinear and overlapping: negative by both radii, a normal across the axis.
    let p = proximity(&a, &capsule(v(1.0, 0.0, 0.0), v(3.0, 0.0, 0.0), 0.1));
    assert_finite(&p);
    assert_relative_eq!(p.distance, -0.2, epsilon = 1e-15);
    assert_relative_eq!(p.normal.x, 0.0, epsilon = 1e-15);
}

#[test]
fn parallel_cores_keep_the_first_of_their_closest_pairs() {
    // Overlapping along 1 ≤ x ≤ 2, every pair across is closest. The candidates come in a fixed
    // order (a's ends against b, then b's against a) and a later one is taken only if nearer:
    // a's end (2, 0, 0) against (2, 1, 0) is found before b's end (1, 1, 0) against (1, 0, 0),
    // at the same gap, and kept.
    let a = capsule(v(0.0, 0.0, 0.0), v(2.0, 0.0, 0.0), 0.0);
    let p = proximity(&a, &capsule(v(1.0, 1.0, 0.0), v(3.0, 1.0, 0.0), 0.0));
    assert_eq!((p.distance, p.point_a, p.point_b, p.normal), (1.0, v(2.0, 0.0, 0.0), v(2.0, 1.0, 0.0), Vector3::y()));
}

#[test]
fn crossing_and_skew_capsules() {
    let a = capsule(v(-1.0, 0.0, 0.0), v(1.0, 0.0, 0.0), 0.1);
    // Crossing cores: the normal is along the common perpendicular.
    let p = proximity(&a, &capsule(v(0.0, -1.0, 0.0), v(0.0, 1.0, 0.0), 0.1));
    assert_finite(&p);
    assert_relative_eq!(p.distance, -0.2, epsilon = 1e-15);
    assert_relative_eq!(p.normal.z.abs(), 1.0, epsilon = 1e-15);
    // Skew, closest in both interiors.
    let p = proximity(&a, &capsule(v(0.3, -1.0, 2.0), v(0.3, 1.0, 2.0), 0.25));
    check(&p, 1.65, v(0.3, 0.0, 0.1), v(0.3, 0.0, 1.75), Vector3::z());
    // Skew, with the lines' closest points beyond an end of a.
    let p = proximity(
        &capsule(v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), 0.0),
        &capsule(v(2.0, -1.0, 1.0), v(2.0, 1.0, 1.0), 0.0),
    );
    check(&p, SQRT_2, v(1.0, 0.0, 0.0), v(2.0, 0.0, 1.0), v(1.0, 0.0, 1.0) * FRAC_1_SQRT_2);
    // Nearly parallel and nearly touching: the exact skew distance, not an endpoint's.
    let tilt = 1e-9;
    let p = proximity(
        &capsule(v(-1.0, 0.0, 0.0), v(1.0, 0.0, 0.0), 0.0),
        &capsule(v(-1.0, -tilt, 1e-12), v(1.0, tilt, 1e-12), 0.0),
    );
    assert_relative_eq!(p.distance, 1e-12, epsilon = 1e-20);
}

#[test]
fn a_gap_below_the_rounding_of_the_coordinates_counts_as_touching() {
    // Parallel cores along x, 10.5 from the origin at most: touching, every direction across
    // both is a normal and a fixed one is returned; 1.1e-11 apart, within 1e-12 of the
    // coordinates' size (1 + 10.5), they count as touching and get the same one, not the
    // direction of what may be rounding; 1e-9 apart, the direction of the gap.
    let a = capsule(v(9.0, 0.0, 0.0), v(10.0, 0.0, 0.0), 0.1);
    let beside = |gap: f64| proximity(&a, &capsule(v(9.5, gap, 0.0), v(10.5, gap, 0.0), 0.1));
    let touching = beside(0.0);
    assert_finite(&touching);
    assert_eq!(touching.normal.x, 0.0, "{touching:?}");
    let near = beside(1.1e-11);
    assert_relative_eq!(near.distance, 1.1e-11 - 0.2, epsilon = 1e-15);
    assert_eq!(near.normal, touching.normal, "{near:?}");
    let apart = beside(1e-9);
    assert_relative_eq!(apart.normal, Vector3::y(), epsilon = 1e-12);
    assert_relative_eq!(apart.distance, 1e-9 - 0.2, epsilon = 1e-15);
}

#[test]
fn a_gap_of_exactly_the_touching_tolerance_counts_as_touching() {
    // a along x from the origin, b along z at x = ½, y = g: the closest pair is (½, 0, 0) and
    // (½, g, 0), the coordinates' size 1 + 1, so the cores count as touching up to a gap of
    // 10⁻¹² · 2 itself: there the normal is the one across both cores, da × db / |da × db| = −y
    // (either way across is a normal while they touch), and a double beyond it the gap's, +y.
    let a = capsule(v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), 0.0);
    let beside = |g: f64| proximity(&a, &capsule(v(0.5, g, -0.5), v(0.5, g, 0.5), 0.0));
    let limit = 1e-12 * 2.0;
    let touching = beside(limit);
    assert_eq!((touching.distance, touching.normal), (limit, -Vector3::y()), "{touching:?}");
    let beyond = f64::from_bits(limit.to_bits() + 1);
    let apart = beside(beyond);
    assert_eq!((apart.distance, apart.normal), (beyond, Vector3::y()), "{apart:?}");
}

#[test]
fn collinear_cores_get_the_normal_across_the_axis_least_aligned_with_them() {
    // Overlapping along v, every direction across v is a normal: the fixed one is v × e, e the
    // coordinate axis least aligned with v (the best conditioned product), normalised.
    let across = |v: Vector3<f64>, e: Vector3<f64>| v.cross(&e) / v.cross(&e).norm();
    for (along, least) in
        [(v(3.0, 1.0, 2.0), Vector3::y()), (v(1.0, 3.0, 2.0), Vector3::x()), (v(2.0, 3.0, 1.0), Vector3::z())]
    {
        let p = proximity(&capsule(Vector3::zeros(), along, 0.1), &capsule(along * 0.5, along * 1.5, 0.2));
        assert_relative_eq!(p.distance, -0.3, epsilon = 1e-15);
        assert_relative_eq!(p.normal, across(along, least), epsilon = 1e-15);
    }
}

#[test]
fn huge_coordinates_give_a_unit_normal() {
    // 5e150 apart: the squared gap (2.5e301) is finite, but not the square of the gap times its
    // largest coordinate, so the normal must be scaled down before it is normalised.
    let p = proximity(&sphere(Vector3::zeros(), 1.0), &sphere(v(3e150, 4e150, 0.0), 1.0));
    assert_relative_eq!(p.distance, 5e150, max_relative = 1e-15);
    assert_relative_eq!(p.normal, v(0.6, 0.8, 0.0), epsilon = 1e-15);
}

#[test]
fn zero_length_capsule_is_a_sphere() {
    let link = capsule(v(-1.0, 0.0, 0.0), v(1.0, 0.0, 0.0), 0.2);
    let c = v(0.3, 2.0, 0.5);
    let as_capsule = proximity(&capsule(c, c, 0.5), &link);
    let as_sphere = proximity(&sphere(c, 0.5), &link);
    assert_eq!(as_capsule, as_sphere);
    assert_relative_eq!(as_sphere.distance, (2.0f64 * 2.0 + 0.25).sqrt() - 0.7, epsilon = 1e-12);
}

// ---------------------------------------------------------------- closed forms: boxes

#[test]
fn sphere_and_box() {
    let p = proximity(&unit_cube(), &sphere(v(0.2, -0.3, 3.0), 1.0));
    check(&p, 1.0, v(0.2, -0.3, 1.0), v(0.2, -0.3, 2.0), Vector3::z());
    // Off a corner.
    let p = proximity(&sphere(v(2.0, 2.0, 2.0), 0.5), &unit_cube());
    let u = v(1.0, 1.0, 1.0) / 3f64.sqrt();
    check(&p, 3f64.sqrt() - 0.5, v(2.0, 2.0, 2.0) - u * 0.5, v(1.0, 1.0, 1.0), -u);
    // Centre inside: out through the shallowest face (+z at depth 0.3), plus the radius.
    let p = proximity(&sphere(v(0.2, 0.1, 0.7), 0.1), &unit_cube());
    check(&p, -0.4, v(0.2, 0.1, 0.6), v(0.2, 0.1, 1.0), -Vector3::z());
    // Centre at the centre of a cube: every face ties; still a valid normal.
    let p = proximity(&unit_cube(), &sphere(Vector3::zeros(), 0.5));
    assert_finite(&p);
    assert_relative_eq!(p.distance, -1.5, epsilon = 1e-15);
}

#[test]
fn capsule_above_a_face() {
    let p = proximity(&capsule(v(-0.5, 0.0, 2.0), v(0.5, 0.0, 3.0), 0.25), &unit_cube());
    check(&p, 0.75, v(-0.5, 0.0, 1.75), v(-0.5, 0.0, 1.0), -Vector3::z());
    // Parallel to the face: every point of the span is closest; the distance is fixed.
    let p = proximity(&unit_cube(), &capsule(v(-0.5, 0.2, 2.0), v(0.5, 0.2, 2.0), 0.25));
    assert_relative_eq!(p.distance, 0.75, epsilon = 1e-12);
    assert_relative_eq!(p.normal, Vector3::z(), epsilon = 1e-12);
    assert_relative_eq!(p.point_a.z, 1.0, epsilon = 1e-12);
    // Of those the first, its end: a later parameter is taken only if nearer.
    assert_relative_eq!(p.point_b, v(-0.5, 0.2, 1.75), epsilon = 1e-12);
    assert_relative_eq!(p.point_a, v(-0.5, 0.2, 1.0), epsilon = 1e-12);
}

#[test]
fn capsule_near_an_edge_and_a_corner() {
    // Parallel to the edge x = z = 1.
    let p = proximity(&capsule(v(2.0, -3.0, 2.0), v(2.0, 3.0, 2.0), 0.1), &unit_cube());
    let u = v(1.0, 0.0, 1.0) * FRAC_1_SQRT_2;
    assert_relative_eq!(p.distance, SQRT_2 - 0.1, epsilon = 1e-12);
    assert_relative_eq!(p.normal, -u, epsilon = 1e-12);
    assert_relative_eq!(p.point_b.x, 1.0, epsilon = 1e-12);
    assert_relative_eq!(p.point_b.z, 1.0, epsilon = 1e-12);
    // Skew to the edge x = z = 1: p(t) = (2 − 2t, −1 + 2t, 1 + 2t) is (1 − 2t, 2t) off the
    // edge's line, nearest at t = ¼, inside both the segment and the edge.
    let p = proximity(&capsule(v(2.0, -1.0, 1.0), v(0.0, 1.0, 3.0), 0.1), &unit_cube());
    let (nearest, on_edge) = (v(1.5, -0.5, 1.5), v(1.0, -0.5, 1.0));
    let n = -u;
    check(&p, 0.5f64.sqrt() - 0.1, nearest + n * 0.1, on_edge, n);
    // Passing by the corner (1, 1, 1), nearest at the middle of the segment.
    let p = proximity(&capsule(v(-0.5, 3.5, 1.5), v(3.5, -0.5, 1.5), 0.2), &unit_cube());
    let u = v(1.0, 1.0, 1.0) / 3f64.sqrt();
    check(&p, 0.75f64.sqrt() - 0.2, v(1.5, 1.5, 1.5) - u * 0.2, v(1.0, 1.0, 1.0), -u);
    // An end nearest to the corner.
    let p = proximity(&unit_cube(), &capsule(v(2.0, 2.0, 2.0), v(5.0, 5.0, 9.0), 0.2));
    check(&p, 3f64.sqrt() - 0.2, v(1.0, 1.0, 1.0), v(2.0, 2.0, 2.0) - u * 0.2, u);
}

#[test]
fn capsule_through_a_box_is_negative() {
    // Deepest where the core is farthest from every face: 0.5 below +z.
    let p = proximity(&capsule(v(-3.0, 0.0, 0.5), v(3.0, 0.0, 0.5), 0.2), &unit_cube());
    assert_finite(&p);
    assert_relative_eq!(p.distance, -0.7, epsilon = 1e-12);
    assert_relative_eq!(p.normal, -Vector3::z(), epsilon = 1e-12);
    assert_relative_eq!(p.point_b.z, 1.0, epsilon = 1e-12);
    assert_relative_eq!(p.point_a.z, 0.3, epsilon = 1e-12);
    assert!(p.point_a.x.abs() <= 0.5 + 1e-12, "{p:?}");
    // Dipping through a face: depth of the tip plus the radius.
    let p = proximity(&unit_cube(), &capsule(v(0.0, 0.0, 0.8), v(0.0, 0.0, 4.0), 0.1));
    check(&p, -0.3, v(0.0, 0.0, 1.0), v(0.0, 0.0, 0.7), Vector3::z());
    // Outside the core's reach but within the radius: exact depth.
    let p = proximity(&unit_cube(), &capsule(v(-1.0, 0.0, 1.1), v(1.0, 0.0, 1.3), 0.3));
    check(&p, -0.2, v(-1.0, 0.0, 1.0), v(-1.0, 0.0, 0.8), Vector3::z());
}

#[test]
fn a_core_through_a_box_is_inside_though_its_face_crossings_round_outside() {
    // Along x from −2.78 to 3.36 the crossings of x = ∓1 are parameters whose points round to
    // just outside the box (|x| = 1 + 2⁻⁵² or so): the core is inside between them all the
    // same, 0.5 under +y along −0.5 ≤ x ≤ 0.5, whose middle is the deepest point taken.
    let p = proximity(&capsule(v(-2.78, 0.5, 0.0), v(3.36, 0.5, 0.0), 0.1), &unit_cube());
    check(&p, -0.6, v(0.0, 0.4, 0.0), v(0.0, 1.0, 0.0), -Vector3::y());
}

#[test]
fn a_core_equally_deep_under_two_faces_leaves_through_the_first() {
    // The core (0.4, 0, 0.6)–(0.6, 0, 0.4) is deepest at its middle, 0.5 under +x and +z
    // alike, and runs as nearly along either face: the first, +x, is the way out.
    let p = proximity(&capsule(v(0.4, 0.0, 0.6), v(0.6, 0.0, 0.4), 0.1), &unit_cube());
    check(&p, -0.6, v(0.4, 0.0, 0.5), v(1.0, 0.0, 0.5), -Vector3::x());
}

#[test]
fn rotated_box_matches_the_axis_aligned_one() {
    let g = Se3::new(rotation_about(v(1.0, -2.0, 0.5), 1.1), v(0.3, -4.0, 2.0));
    let link = capsule(v(-0.5, 3.5, 1.5), v(3.5, -0.5, 1.5), 0.2);
    let p = proximity(&link.transformed(&g), &unit_cube().transformed(&g));
    let u = v(1.0, 1.0, 1.0) / 3f64.sqrt();
    assert_relative_eq!(p.distance, 0.75f64.sqrt() - 0.2, epsilon = 1e-12);
    assert_relative_eq!(p.point_b, g.transform_point(&v(1.0, 1.0, 1.0)), epsilon = 1e-12);
    assert_relative_eq!(p.normal, g.rotation * -u, epsilon = 1e-12);
}

#[test]
fn boxes_face_to_face_and_edge_to_edge() {
    let p = proximity(&unit_cube(), &cuboid(Se3::from_translation(v(3.0, 0.5, 0.0)), v(0.5, 1.0, 1.0)));
    assert_relative_eq!(p.distance, 1.5, epsilon = 1e-12);
    assert_relative_eq!(p.normal, Vector3::x(), epsilon = 1e-12);
    assert_relative_eq!(p.point_a.x, 1.0, epsilon = 1e-12);
    assert_relative_eq!(p.point_b.x, 2.5, epsilon = 1e-12);
    // a's edge along y points at +x, b's edge along z points at −x: they cross at 0.5.
    let a = cuboid(Se3::new(rotation_about(Vector3::y(), PI / 4.0), Vector3::zeros()), v(1.0, 1.0, 1.0));
    let b = cuboid(Se3::new(rotation_about(Vector3::z(), PI / 4.0), v(2.0 * SQRT_2 + 0.5, 0.0, 0.0)), v(1.0, 1.0, 1.0));
    check(&proximity(&a, &b), 0.5, v(SQRT_2, 0.0, 0.0), v(SQRT_2 + 0.5, 0.0, 0.0), Vector3::x());
    // A corner of b (turned about x then z) at 0.25 from a's face.
    let turn = rotation_about(Vector3::z(), PI / 4.0) * rotation_about(Vector3::x(), PI / 4.0);
    let corner = (0..8)
        .map(|k| {
            turn * v(
                if k & 1 == 0 { -1.0 } else { 1.0 },
                if k & 2 == 0 { -1.0 } else { 1.0 },
                if k & 4 == 0 { -1.0 } else { 1.0 },
            )
        })
        .fold(v(f64::INFINITY, 0.0, 0.0), |m, c| if c.x < m.x { c } else { m });
    let deepest = corner.x;
    let center = v(1.25 - deepest, 0.0, 0.0) - v(0.0, corner.y, corner.z);
    let p = proximity(&unit_cube(), &cuboid(Se3::new(turn, center), v(1.0, 1.0, 1.0)));
    assert_relative_eq!(p.distance, 0.25, epsilon = 1e-12);
    assert_relative_eq!(p.point_b, v(1.25, 0.0, 0.0), epsilon = 1e-12);
    assert_relative_eq!(p.point_a, v(1.0, 0.0, 0.0), epsilon = 1e-12);
}

#[test]
fn crossing_edges_are_found_whichever_edges_of_the_cubes_they_are() {
    // The crossing of a's edge along y and b's edge along z, 0.5 apart, as above. A rotation
    // mapping the cube onto itself leaves either box where it is but makes a different one of
    // its twelve edges the crossing one: over all 24 of them, for each box, every edge of a
    // meets every edge of b, and the closest pair is the same.
    let mut symmetries = Vec::new();
    for (i, j, k) in [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)] {
        for signs in 0..8 {
            let sign = |bit: usize| if signs & bit == 0 { 1.0 } else { -1.0 };
            let mut s = Matrix3::zeros();
            (s[(i, 0)], s[(j, 1)], s[(k, 2)]) = (sign(1), sign(2), sign(4));
            if s.determinant() > 0.0 {
                symmetries.push(s);
            }
        }
    }
    assert_eq!(symmetries.len(), 24);
    let (turn_a, turn_b) = (rotation_about(Vector3::y(), PI / 4.0), rotation_about(Vector3::z(), PI / 4.0));
    for sa in &symmetries {
        for sb in &symmetries {
            let a = cuboid(Se3::new(turn_a * sa, Vector3::zeros()), v(1.0, 1.0, 1.0));
            let b = cuboid(Se3::new(turn_b * sb, v(2.0 * SQRT_2 + 0.5, 0.0, 0.0)), v(1.0, 1.0, 1.0));
            check(&proximity(&a, &b), 0.5, v(SQRT_2, 0.0, 0.0), v(SQRT_2 + 0.5, 0.0, 0.0), Vector3::x());
        }
    }
}

#[test]
fn overlapping_boxes_are_negative() {
    let p = proximity(&unit_cube(), &cuboid(Se3::from_translation(v(1.5, 0.2, -0.1)), v(1.0, 1.0, 1.0)));
    assert_finite(&p);
    assert_relative_eq!(p.distance, -0.5, epsilon = 1e-12);
    assert_relative_eq!(p.normal, Vector3::x(), epsilon = 1e-12);
    assert_relative_eq!(p.point_b - p.point_a, p.normal * p.distance, epsilon = 1e-12);
    assert_relative_eq!(p.point_a.x, 1.0, epsilon = 1e-12);
    assert_relative_eq!(p.point_b.x, 0.5, epsilon = 1e-12);
    // A thin plate through a cube: out sideways (0.9 + 0.05), not along its length.
    let plate = cuboid(Se3::from_translation(v(0.0, 0.1, 0.0)), v(3.0, 0.05, 3.0));
    let p = proximity(&unit_cube(), &plate);
    assert_relative_eq!(p.distance, -1.15 + 0.2, epsilon = 1e-12);
    assert_relative_eq!(p.normal, Vector3::y(), epsilon = 1e-12);
    // Identical boxes: a full width.
    let p = proximity(&unit_cube(), &unit_cube());
    assert_finite(&p);
    assert_relative_eq!(p.distance, -2.0, epsilon = 1e-12);
}

#[test]
fn identical_boxes_leave_along_the_first_axis_from_the_first_edge() {
    // Every one of the 15 axes overlaps by the full width 2 and the centres coincide, so no axis
    // points from a toward b: the first, a's x, is kept as it is (a later axis only if it
    // overlaps less). Lifted along it, b faces a's +x face, every point of which is closest: the
    // pair is the first of a's edges (by axis, then corners −−, +−, −+, ++ of the other two),
    // along x at y = z = −1, at its end on the face, and b's point across it, put back.
    let p = proximity(&unit_cube(), &unit_cube());
    check(&p, -2.0, v(1.0, -1.0, -1.0), v(-1.0, -1.0, -1.0), Vector3::x());
}

#[test]
fn a_small_box_deep_inside_a_large_one_leaves_through_the_nearest_face() {
    // b (half extent 0.01, a corner first: turned about x then z by π/4) sits 0.2 off the
    // centre of a (half extent 0.5). Its corner (−1, 1, −1) reaches 0.01 (1 + 1/√2) toward −x,
    // the least overlap is along x, 0.3 + that reach (the next of the 15 axes, 35° or more off
    // x, overlap by 0.51 or more). Lifting b out along the normal must clear a whatever the
    // sizes: the large box is a here, then b.
    let turn = rotation_about(Vector3::z(), PI / 4.0) * rotation_about(Vector3::x(), PI / 4.0);
    let (small, large) = (0.01, 0.5);
    let corner = v(-1.0 - FRAC_1_SQRT_2, 1.0 - FRAC_1_SQRT_2, 0.0) * small;
    let deepest = v(0.2, 0.0, 0.0) + corner;
    let depth = large - deepest.x;
    let on_face = v(large, deepest.y, deepest.z);
    let a = cuboid(Se3::identity(), v(large, large, large));
    let b = cuboid(Se3::new(turn, v(0.2, 0.0, 0.0)), v(small, small, small));
    check(&proximity(&a, &b), -depth, on_face, deepest, Vector3::x());
    check(&proximity(&b, &a), -depth, deepest, on_face, -Vector3::x());
}

// ---------------------------------------------------------------- degenerate input

#[test]
fn degenerate_shapes_stay_finite() {
    let c = v(0.5, 0.0, 0.0);
    let shapes = [
        sphere(Vector3::zeros(), 0.0),
        sphere(c, 1.0),
        capsule(c, c, 0.3),
        capsule(v(-1.0, 0.0, 0.0), v(1.0, 0.0, 0.0), 0.0),
        capsule(v(1.0, 1.0, 1.0), v(1.0, 1.0, -1.0), 0.1),
        unit_cube(),
        cuboid(Se3::identity(), Vector3::zeros()),
        cuboid(Se3::from_translation(c), v(1.0, 0.0, 0.0)),
        cuboid(Se3::new(rotation_about(v(1.0, 1.0, 0.0), 0.7), c), v(1.0, 1.0, 1.0)),
    ];
    for a in &shapes {
        for b in &shapes {
            let p = proximity(a, b);
            assert_finite(&p);
            assert_relative_eq!(p.distance, proximity(b, a).distance, epsilon = 1e-12);
            assert_relative_eq!(p.point_b - p.point_a, p.normal * p.distance, epsilon = 1e-12);
        }
    }
}

#[test]
fn proximity_does_not_allocate() {
    let shapes = [
        sphere(v(0.0, 0.0, 3.0), 0.5),
        capsule(v(-1.0, 2.0, 0.0), v(1.0, 2.5, 0.3), 0.2),
        cuboid(Se3::new(rotation_about(v(1.0, 2.0, 3.0), 0.4), v(3.0, 0.0, 0.0)), v(0.5, 1.0, 0.2)),
        unit_cube(),
    ];
    let mut total = 0.0;
    let n = allocations(|| {
        for a in &shapes {
            for b in &shapes {
                total += proximity(a, b).distance;
            }
        }
    });
    assert!(total.is_finite());
    assert_eq!(n, 0);
}

// ---------------------------------------------------------------- properties

fn point(range: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| v(x, y, z))
}

fn rigid_motion() -> impl Strategy<Value = Se3> {
    (point(PI), point(3.0)).prop_map(|(w, p)| Se3::new(so3::exp(&w), p))
}

fn any_sphere() -> impl Strategy<Value = Shape> {
    (point(2.5), 0.05..1.0).prop_map(|(center, radius)| sphere(center, radius))
}

fn any_capsule() -> impl Strategy<Value = Shape> {
    (point(2.5), point(1.5), 0.05..0.8).prop_map(|(c, half, radius)| capsule(c - half, c + half, radius))
}

fn any_box() -> impl Strategy<Value = Shape> {
    (point(PI), point(2.5), 0.05..1.2, 0.05..1.2, 0.05..1.2)
        .prop_map(|(w, p, x, y, z)| cuboid(Se3::new(so3::exp(&w), p), v(x, y, z)))
}

fn any_shape() -> impl Strategy<Value = Shape> {
    prop_oneof![any_sphere(), any_capsule(), any_box()]
}

fn any_twist() -> impl Strategy<Value = Twist> {
    (point(1.0), point(1.0)).prop_map(|(lin, ang)| Twist::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z))
}

/// The velocity of a point p moving with the spatial twist ξ = (v, ω).
fn point_velocity(xi: &Twist, p: &Vector3<f64>) -> Vector3<f64> {
    let lin = xi.fixed_rows::<3>(0).into_owned();
    let ang = xi.fixed_rows::<3>(3).into_owned();
    lin + ang.cross(p)
}

proptest! {
    #![proptest_config(reproducible(512, 2005))]

    #[test]
    fn witnesses_lie_on_the_shapes(a in any_shape(), b in any_shape()) {
        let p = proximity(&a, &b);
        assert_finite(&p);
        prop_assert!((p.point_b - p.point_a - p.normal * p.distance).norm() < 1e-9, "{:?}", p);
        let (on_a, on_b) = (signed_distance(&a, &p.point_a), signed_distance(&b, &p.point_b));
        if p.distance > 1e-9 {
            prop_assert!((p.point_b - p.point_a).norm() - p.distance < 1e-12, "{:?}", p);
            prop_assert!(on_a.abs() < 1e-9 && on_b.abs() < 1e-9, "off the surfaces: {} {} {:?}", on_a, on_b, p);
        } else {
            prop_assert!(on_a < 1e-9 && on_b < 1e-9, "outside its shape: {} {} {:?}", on_a, on_b, p);
            // Between the deepest points the shapes share a point, but for two boxes, whose
            // witnesses touch after the least translation: a thin box may be pierced right through.
            if !matches!((a, b), (Shape::Box { .. }, Shape::Box { .. })) {
                let shared = (0..=200).map(|k| p.point_a + (p.point_b - p.point_a) * (k as f64 / 200.0)).any(|x| {
                    signed_distance(&a, &x) < 1e-9 && signed_distance(&b, &x) < 1e-9
                });
                prop_assert!(shared, "no common point for an overlap: {:?}", p);
            }
        }
    }

    #[test]
    fn no_direction_separates_more_than_the_distance(a in any_shape(), b in any_shape()) {
        // Moving b by s·u clears a exactly when s exceeds overlap(u), so the signed distance is
        // at least −overlap(u) for every unit u, with equality along the normal wherever the
        // depth is exact (all pairs but a capsule's core inside a box).
        let p = proximity(&a, &b);
        let overlap = |u: &Vector3<f64>| support(&a, u) + support(&b, &-u);
        for u in directions(400) {
            prop_assert!(p.distance >= -overlap(&u) - 1e-9, "{:?} separate by {} along {:?}", p, -overlap(&u), u);
        }
        let core_in_box = match (a, b) {
            (Shape::Box { .. }, Shape::Box { .. }) => false,
            (Shape::Box { .. }, _) | (_, Shape::Box { .. }) => p.distance < 0.0,
            _ => false,
        };
        if !core_in_box {
            prop_assert!((p.distance + overlap(&p.normal)).abs() < 1e-9, "{:?} vs {}", p, -overlap(&p.normal));
        }
    }

    #[test]
    fn a_core_meets_a_box_at_its_least_signed_distance(
        a in prop_oneof![any_sphere(), any_capsule()],
        b in any_box(),
    ) {
        // Against a box the distance is the least signed distance of a core point, minus the radius.
        let p = proximity(&a, &b);
        let (a0, a1, radius) = match a {
            Shape::Sphere { center, radius } => (center, center, radius),
            Shape::Capsule { a, b, radius } => (a, b, radius),
            Shape::Box { .. } => return Err(TestCaseError::fail("not a sphere or capsule")),
        };
        let least = (0..=1000)
            .map(|k| signed_distance(&b, &(a0 + (a1 - a0) * (k as f64 / 1000.0))))
            .fold(f64::INFINITY, f64::min);
        prop_assert!(p.distance <= least - radius + 1e-9, "{:?} but a core point at {}", p, least);
        prop_assert!(p.distance >= least - radius - 1e-3 * (a1 - a0).norm() - 1e-9, "{:?} vs samples {}", p, least);
    }

    #[test]
    fn swapping_the_shapes_swaps_the_answer(a in any_shape(), b in any_shape()) {
        let (ab, ba) = (proximity(&a, &b), proximity(&b, &a));
        prop_assert!((ab.distance - ba.distance).abs() < 1e-9, "{:?} {:?}", ab, ba);
        prop_assert!((ab.point_a - ba.point_b).norm() < 1e-7, "{:?} {:?}", ab, ba);
        prop_assert!((ab.point_b - ba.point_a).norm() < 1e-7, "{:?} {:?}", ab, ba);
        prop_assert!((ab.normal + ba.normal).norm() < 1e-7, "{:?} {:?}", ab, ba);
    }

    #[test]
    fn a_common_rigid_motion_moves_the_answer_with_it(a in any_shape(), b in any_shape(), g in rigid_motion()) {
        let before = proximity(&a, &b);
        let after = proximity(&a.transformed(&g), &b.transformed(&g));
        prop_assert!((before.distance - after.distance).abs() < 1e-9, "{:?} {:?}", before, after);
        prop_assert!((g.transform_point(&before.point_a) - after.point_a).norm() < 1e-7, "{:?} {:?}", before, after);
        prop_assert!((g.transform_point(&before.point_b) - after.point_b).norm() < 1e-7, "{:?} {:?}", before, after);
        prop_assert!((g.rotation * before.normal - after.normal).norm() < 1e-7, "{:?} {:?}", before, after);
    }

    #[test]
    fn the_distance_rate_is_the_normal_velocity(a in any_shape(), b in any_shape(), xi in any_twist(), eta in any_twist()) {
        let p = proximity(&a, &b);
        prop_assume!(p.distance > 0.05);
        let step = 1e-6;
        let at = |s: f64| {
            let (ga, gb) = (Se3::exp(&(eta * s)), Se3::exp(&(xi * s)));
            proximity(&a.transformed(&ga), &b.transformed(&gb)).distance
        };
        // b moves with twist ξ and a with η: d/dt distance = n · (ṗ_b − ṗ_a).
        let rate = (at(step) - at(-step)) / (2.0 * step);
        let predicted = p.normal.dot(&(point_velocity(&xi, &p.point_b) - point_velocity(&eta, &p.point_a)));
        prop_assert!((rate - predicted).abs() < 1e-6 * (1.0 + predicted.abs()), "rate {} predicted {} {:?}", rate, predicted, p);
    }
}

/// Any finite number, from subnormal to huge, of either sign.
fn wild() -> impl Strategy<Value = f64> {
    use proptest::num::f64::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    prop_oneof![(NORMAL | SUBNORMAL | ZERO | POSITIVE | NEGATIVE), -10.0..10.0f64]
}

fn wild_shape() -> impl Strategy<Value = Shape> {
    let point = || (wild(), wild(), wild()).prop_map(|(x, y, z)| v(x, y, z));
    prop_oneof![
        (point(), wild()).prop_map(|(center, radius)| sphere(center, radius)),
        (point(), point(), wild()).prop_map(|(a, b, radius)| capsule(a, b, radius)),
        // Not even a rotation: the preconditions are broken, but nothing may panic.
        (point(), point(), point(), point(), point())
            .prop_map(|(c0, c1, c2, p, h)| cuboid(Se3::new(Matrix3::from_columns(&[c0, c1, c2]), p), h)),
    ]
}

/// Numbers of either sign up to 10 in magnitude, degenerate ones included:
/// zeros, subnormals and tiny ones.
fn degenerate() -> impl Strategy<Value = f64> {
    use proptest::num::f64::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    prop_oneof![
        (NORMAL | SUBNORMAL | ZERO | POSITIVE | NEGATIVE).prop_map(|x: f64| if x.abs() > 10.0 { x % 10.0 } else { x }),
        -1e-6..1e-6f64,
        Just(0.0),
        -10.0..10.0f64
    ]
}

/// Shapes that meet the preconditions (radii and half extents ≥ 0, a
/// rotation), degenerate ones among them: points, flat boxes, zero radii.
fn degenerate_shape() -> impl Strategy<Value = Shape> {
    let point = || (degenerate(), degenerate(), degenerate()).prop_map(|(x, y, z)| v(x, y, z));
    prop_oneof![
        (point(), degenerate()).prop_map(|(center, radius)| sphere(center, radius.abs())),
        (point(), point(), degenerate()).prop_map(|(a, b, radius)| capsule(a, b, radius.abs())),
        (point(), (-4.0..4.0f64, -4.0..4.0f64, -4.0..4.0f64), point())
            .prop_map(|(p, (x, y, z), h)| cuboid(Se3::new(so3::exp(&v(x, y, z)), p), h.abs())),
    ]
}

proptest! {
    #![proptest_config(reproducible(2000, 2005))]

    #[test]
    fn finite_input_never_panics(a in wild_shape(), b in wild_shape()) {
        // What comes back for broken preconditions is unspecified, but it comes back.
        let returned = std::panic::catch_unwind(|| proximity(&a, &b));
        prop_assert!(returned.is_ok(), "proximity panicked on {:?} and {:?}", a, b);
    }

    #[test]
    fn degenerate_shapes_keep_the_documented_invariants(a in degenerate_shape(), b in degenerate_shape()) {
        // point_b − point_a = distance · normal with a unit normal, to
        // rounding relative to the shapes' size: a wrong sign or a normal off
        // the witnesses' line moves the witnesses by about the distance.
        let p = proximity(&a, &b);
        let size = |s: &Shape| match *s {
            Shape::Sphere { center, radius } => center.amax().max(radius),
            Shape::Capsule { a, b, radius } => a.amax().max(b.amax()).max(radius),
            Shape::Box { pose, half_extents } => pose.translation.amax().max(half_extents.amax()),
        };
        let scale = size(&a).max(size(&b)).max(1.0);
        prop_assert!(p.distance.is_finite(), "{:?}", p);
        prop_assert!((p.normal.norm() - 1.0).abs() < 1e-12, "{:?}", p);
        prop_assert!((p.point_b - p.point_a - p.normal * p.distance).amax() < 1e-9 * scale, "{:?}", p);
    }
}

proptest! {
    #![proptest_config(reproducible(96, 2005))]

    #[test]
    fn no_sampled_pair_is_nearer(a in prop_oneof![any_capsule(), any_box()], b in prop_oneof![any_capsule(), any_box()]) {
        let p = proximity(&a, &b);
        let (on_a, on_b) = (surface_samples(&a, 12), surface_samples(&b, 12));
        let nearest = on_a.iter().flat_map(|x| on_b.iter().map(move |y| (y - x).norm())).fold(f64::INFINITY, f64::min);
        prop_assert!(p.distance <= nearest + 1e-9, "distance {} but samples {} apart: {:?}", p.distance, nearest, p);
        if p.distance > 1e-9 {
            // A separated pair has no surface point of one inside the other.
            prop_assert!(on_a.iter().all(|x| signed_distance(&b, x) > -1e-9), "{:?}", p);
            prop_assert!(on_b.iter().all(|y| signed_distance(&a, y) > -1e-9), "{:?}", p);
        }
    }
}
