//! The bounding-volume hierarchy of the obstacles, against brute force: the
//! boxes of the shapes from their extreme points, the boxes' distance from the
//! gaps along the axes, and the queries against a scan of every shape.
//!
//! The clearance dampers ask it which obstacles are near a link and which one
//! is nearest; a pruning test that is off by a sign or a bound drops an
//! obstacle silently, so each query is compared with the scan on scenes large
//! enough to have inner nodes several levels deep.

use nalgebra::Vector3;
use trident::geometry::{proximity, Aabb, Bvh, Shape};
use trident::math::so3;
use trident::Se3;

fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

/// A reproducible stream of numbers in [0, 1) (xorshift64*), so no scene
/// depends on a crate's generator.
struct Stream(u64);

impl Stream {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn within(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }

    fn point(&mut self, reach: f64) -> Vector3<f64> {
        v(self.within(-reach, reach), self.within(-reach, reach), self.within(-reach, reach))
    }

    fn shape(&mut self, reach: f64) -> Shape {
        let c = self.point(reach);
        match (self.next() * 3.0) as u32 {
            0 => Shape::Sphere { center: c, radius: self.within(0.05, 0.8) },
            1 => Shape::Capsule { a: c, b: c + self.point(1.0), radius: self.within(0.05, 0.5) },
            _ => {
                let axis = self.point(1.0);
                let rotation = so3::exp(&(axis.normalize() * self.within(0.0, 3.0)));
                let half_extents = v(self.within(0.05, 0.7), self.within(0.05, 0.7), self.within(0.05, 0.7));
                Shape::Box { pose: Se3::new(rotation, c), half_extents }
            }
        }
    }
}

/// The box of a shape from its extreme points: a sphere's centre ± r, a
/// capsule's two end spheres, a box's eight corners.
fn reference_box(shape: &Shape) -> (Vector3<f64>, Vector3<f64>) {
    let mut points: Vec<(Vector3<f64>, f64)> = Vec::new();
    match *shape {
        Shape::Sphere { center, radius } => points.push((center, radius)),
        Shape::Capsule { a, b, radius } => points.extend([(a, radius), (b, radius)]),
        Shape::Box { pose, half_extents: h } => {
            for k in 0..8 {
                let corner = v(
                    if k & 1 == 0 { -h.x } else { h.x },
                    if k & 2 == 0 { -h.y } else { h.y },
                    if k & 4 == 0 { -h.z } else { h.z },
                );
                points.push((pose.transform_point(&corner), 0.0));
            }
        }
    }
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for (p, r) in points {
        for i in 0..3 {
            lo[i] = lo[i].min(p[i] - r);
            hi[i] = hi[i].max(p[i] + r);
        }
    }
    (lo, hi)
}

/// The distance between two boxes: the length of the vector of the gaps
/// along each axis, a gap being zero where the intervals meet.
fn reference_distance(a: &(Vector3<f64>, Vector3<f64>), b: &(Vector3<f64>, Vector3<f64>)) -> f64 {
    let mut sum = 0.0;
    for i in 0..3 {
        let gap = if b.0[i] > a.1[i] {
            b.0[i] - a.1[i]
        } else if a.0[i] > b.1[i] {
            a.0[i] - b.1[i]
        } else {
            0.0
        };
        sum += gap * gap;
    }
    sum.sqrt()
}

fn aabb(lo: Vector3<f64>, hi: Vector3<f64>) -> Aabb {
    Aabb { min: lo, max: hi }
}

fn scene(seed: u64, n: usize, reach: f64) -> Vec<Shape> {
    let mut s = Stream(seed);
    (0..n).map(|_| s.shape(reach)).collect()
}

#[test]
fn the_box_of_each_shape_is_the_one_its_extreme_points_span() {
    let mut s = Stream(7);
    for _ in 0..300 {
        let shape = s.shape(5.0);
        let (lo, hi) = reference_box(&shape);
        let got = Aabb::of(&shape);
        assert!((got.min - lo).amax() < 1e-12 && (got.max - hi).amax() < 1e-12, "{shape:?}: {got:?}, want {lo} {hi}");
    }
    // A box turned by a quarter turn about z swaps its x and y extents.
    let turned = Shape::Box {
        pose: Se3::new(so3::exp(&(Vector3::z() * std::f64::consts::FRAC_PI_2)), v(1.0, 2.0, 3.0)),
        half_extents: v(0.5, 1.5, 2.5),
    };
    let got = Aabb::of(&turned);
    assert!((got.min - v(-0.5, 1.5, 0.5)).amax() < 1e-12 && (got.max - v(2.5, 2.5, 5.5)).amax() < 1e-12, "{got:?}");
}

#[test]
fn the_union_holds_both_boxes_and_no_more() {
    let a = aabb(v(0.0, -1.0, 2.0), v(1.0, 3.0, 4.0));
    let b = aabb(v(-2.0, 0.0, 3.0), v(0.5, 5.0, 6.0));
    let u = a.union(&b);
    assert_eq!(u, aabb(v(-2.0, -1.0, 2.0), v(1.0, 5.0, 6.0)));
    assert_eq!(b.union(&a), u);
}

#[test]
fn the_distance_of_two_boxes_is_the_length_of_their_gaps() {
    let unit = aabb(v(0.0, 0.0, 0.0), v(1.0, 1.0, 1.0));
    // Apart along x only, along x and z (a 2, 0, 4 gap), and on each side.
    assert_eq!(unit.distance(&aabb(v(3.0, 0.5, 0.5), v(4.0, 2.0, 0.7))), 2.0);
    assert_eq!(unit.distance(&aabb(v(3.0, 0.0, 5.0), v(4.0, 1.0, 6.0))), 20f64.sqrt());
    assert_eq!(unit.distance(&aabb(v(-4.0, -3.0, 0.2), v(-1.0, -2.0, 0.3))), 5f64.sqrt());
    // Overlapping, touching, one inside the other: zero.
    assert_eq!(unit.distance(&aabb(v(0.5, 0.5, 0.5), v(2.0, 2.0, 2.0))), 0.0);
    assert_eq!(unit.distance(&aabb(v(1.0, -1.0, 0.0), v(2.0, 0.0, 1.0))), 0.0);
    assert_eq!(unit.distance(&aabb(v(0.2, 0.2, 0.2), v(0.3, 0.3, 0.3))), 0.0);
    let mut s = Stream(11);
    for _ in 0..500 {
        let (p, q) = (s.point(3.0), s.point(3.0));
        let (r, t) = (s.point(3.0), s.point(3.0));
        let a = (p.inf(&q), p.sup(&q));
        let b = (r.inf(&t), r.sup(&t));
        let want = reference_distance(&a, &b);
        for (x, y) in [(a, b), (b, a)] {
            let got = aabb(x.0, x.1).distance(&aabb(y.0, y.1));
            assert!((got - want).abs() <= 1e-14 * (1.0 + want), "{x:?} to {y:?}: {got}, want {want}");
        }
    }
}

/// The shapes whose boxes are within `reach` of `query`, by scanning them all.
fn scan_within(shapes: &[Shape], query: &(Vector3<f64>, Vector3<f64>), reach: f64) -> Vec<usize> {
    (0..shapes.len()).filter(|&i| reference_distance(&reference_box(&shapes[i]), query) <= reach).collect()
}

fn bvh_within(bvh: &Bvh, query: &(Vector3<f64>, Vector3<f64>), reach: f64) -> Vec<usize> {
    let mut found = Vec::new();
    bvh.within(&aabb(query.0, query.1), reach, |i| found.push(i));
    found.sort_unstable();
    found
}

#[test]
fn within_finds_exactly_the_shapes_a_scan_finds() {
    // From one shape (a single leaf) to 600 (inner nodes eight levels deep below the root),
    // dense scenes and sparse ones, small queries and large reaches.
    for (seed, n, spread) in
        [(1, 1, 3.0), (2, 3, 3.0), (3, 4, 3.0), (4, 5, 3.0), (5, 17, 4.0), (6, 200, 10.0), (7, 600, 20.0)]
    {
        let shapes = scene(seed, n, spread);
        let bvh = Bvh::new(&shapes);
        assert_eq!(bvh.len(), n);
        assert!(!bvh.is_empty());
        let mut s = Stream(seed + 100);
        let mut total = 0;
        for _ in 0..16 {
            let (p, q) = (s.point(spread), s.point(spread) * 0.1);
            let query = (p - q.abs(), p + q.abs());
            for reach in [0.0, 0.3, 2.0, 6.0] {
                let want = scan_within(&shapes, &query, reach);
                let got = bvh_within(&bvh, &query, reach);
                assert_eq!(got, want, "{n} shapes, query {query:?}, reach {reach}");
                total += want.len();
            }
        }
        assert!(total > 0, "{n} shapes: the queries must find something");
    }
}

#[test]
fn within_includes_a_shape_exactly_at_the_reach() {
    // Spheres of radius 1 at x = 5, 10, …: their boxes start at x = 4, 9, …,
    // so the gap to the box [0, 1]³ is 3, 8, … exactly. With one sphere the
    // root is a leaf, with twenty it is an inner node whose box is at the
    // same gap as the nearest sphere's.
    for n in [1, 20] {
        let shapes: Vec<Shape> =
            (0..n).map(|k| Shape::Sphere { center: v(5.0 * f64::from(k + 1), 0.5, 0.5), radius: 1.0 }).collect();
        let bvh = Bvh::new(&shapes);
        let query = (v(0.0, 0.0, 0.0), v(1.0, 1.0, 1.0));
        assert_eq!(bvh_within(&bvh, &query, 3.0), vec![0], "{n} spheres at reach 3");
        assert_eq!(bvh_within(&bvh, &query, 2.999), Vec::<usize>::new(), "{n} spheres below reach 3");
        if n > 1 {
            assert_eq!(bvh_within(&bvh, &query, 8.0), vec![0, 1], "{n} spheres at reach 8");
        }
    }
}

/// A sphere's distance to another sphere, the exact value `nearest` is given.
fn sphere_gap(a: &Shape, b: &Shape) -> f64 {
    match (a, b) {
        (Shape::Sphere { center: ca, radius: ra }, Shape::Sphere { center: cb, radius: rb }) => {
            (ca - cb).norm() - ra - rb
        }
        _ => unreachable!("spheres only"),
    }
}

#[test]
fn nearest_is_the_least_exact_distance_a_scan_finds() {
    for (seed, n, spread) in [(21, 1, 3.0), (22, 4, 3.0), (23, 9, 5.0), (24, 300, 15.0)] {
        let shapes = scene(seed, n, spread);
        let bvh = Bvh::new(&shapes);
        let mut s = Stream(seed + 100);
        for _ in 0..12 {
            let query = s.shape(spread);
            let exact = |i: usize| proximity(&query, &shapes[i]).distance;
            let least = (0..n).map(exact).fold(f64::INFINITY, f64::min);
            let got = bvh.nearest(&Aabb::of(&query), f64::INFINITY, exact);
            assert_eq!(got, least, "{n} shapes, query {query:?}");
            // A bound already below every shape is returned as it is; one
            // above the least still finds the least.
            let below = least.min(0.0) - 1.0;
            assert_eq!(bvh.nearest(&Aabb::of(&query), below, exact), below);
            assert_eq!(bvh.nearest(&Aabb::of(&query), least + 1.0, exact), least);
        }
    }
}

#[test]
fn nearest_prunes_what_its_boxes_rule_out() {
    // Unit spheres on a 20 × 20 × 5 grid 3 apart, the query a small sphere
    // next to one of them: the nearest is found, and a branch and bound that
    // searches the nearer child first asks for the exact distance of few
    // shapes, not of the scene (the documented cost: what it finds and the
    // logarithm of the scene).
    let mut shapes = Vec::new();
    for i in 0..20 {
        for j in 0..20 {
            for k in 0..5 {
                shapes.push(Shape::Sphere {
                    center: v(3.0 * f64::from(i), 3.0 * f64::from(j), 3.0 * f64::from(k)),
                    radius: 1.0,
                });
            }
        }
    }
    let bvh = Bvh::new(&shapes);
    let mut s = Stream(31);
    for _ in 0..50 {
        let at = v(s.within(0.0, 57.0), s.within(0.0, 57.0), s.within(0.0, 12.0));
        let calls = nearest_counted(&bvh, &shapes, Shape::Sphere { center: at, radius: 0.2 });
        assert!(calls <= 40, "query at {at}: {calls} exact distances of {}", shapes.len());
    }
}

#[test]
fn an_empty_hierarchy_finds_nothing_and_keeps_the_bound() {
    let bvh = Bvh::new(&[]);
    assert!(bvh.is_empty());
    assert_eq!(bvh.len(), 0);
    let query = aabb(v(0.0, 0.0, 0.0), v(1.0, 1.0, 1.0));
    bvh.within(&query, 1e9, |i| panic!("found {i} in an empty hierarchy"));
    assert_eq!(bvh.nearest(&query, 2.5, |i| panic!("exact({i}) in an empty hierarchy")), 2.5);
}

#[test]
fn shapes_are_indexed_as_given_whatever_the_tree_reorders() {
    // Identical spheres but one, placed so that the median splits reorder
    // them: within and nearest must name the odd one by its own index.
    let mut shapes: Vec<Shape> =
        (0..64).rev().map(|k| Shape::Sphere { center: v(2.0 * f64::from(k), 0.0, 0.0), radius: 0.5 }).collect();
    shapes[17] = Shape::Sphere { center: v(0.0, 50.0, 0.0), radius: 0.5 };
    let bvh = Bvh::new(&shapes);
    let query = (v(-0.1, 49.9, -0.1), v(0.1, 50.1, 0.1));
    assert_eq!(bvh_within(&bvh, &query, 0.0), vec![17]);
    let probe = Shape::Sphere { center: v(0.0, 50.0, 0.0), radius: 0.1 };
    let mut asked = Vec::new();
    let d = bvh.nearest(&Aabb::of(&probe), 1.0, |i| {
        asked.push(i);
        sphere_gap(&probe, &shapes[i])
    });
    assert_eq!(asked, vec![17]);
    assert!((d + 0.6).abs() < 1e-15, "{d}");
}

#[test]
fn nearest_asks_only_for_shapes_whose_boxes_are_nearer_than_the_bound() {
    // One leaf of two unit spheres against the query box [0, 1]³ with the
    // bound 3: the box of the sphere at (5, 0.5, 0.5) is exactly 3 away, so
    // it is not nearer and its exact distance (3) is not asked for; the box of
    // the sphere at (4, 4, 0.5) is 2√2 away, nearer, and its exact distance
    // 3√2 − 1 does not beat the bound.
    let shapes = [
        Shape::Sphere { center: v(4.0, 4.0, 0.5), radius: 1.0 },
        Shape::Sphere { center: v(5.0, 0.5, 0.5), radius: 1.0 },
    ];
    let bvh = Bvh::new(&shapes);
    let query = aabb(v(0.0, 0.0, 0.0), v(1.0, 1.0, 1.0));
    let mut asked = Vec::new();
    let got = bvh.nearest(&query, 3.0, |i| {
        asked.push(i);
        let Shape::Sphere { center, radius } = shapes[i] else { unreachable!() };
        (center - center.zip_map(&v(1.0, 1.0, 1.0), |x, h| x.clamp(0.0, h))).norm() - radius
    });
    assert_eq!(asked, vec![0]);
    assert_eq!(got, 3.0);
}

#[test]
fn the_tree_splits_along_the_longest_axis_at_the_median_of_the_centres() {
    // Spheres 3 apart along −x, of radii from 0.5 to 1, given in a shuffled order: the
    // longest axis is x, and split at the median of the centres along it each node holds a
    // run of neighbours, so a small query beside the line asks for the exact distances of one
    // leaf (at most 4) or fewer. Split along another axis (where every centre is 0) or by the
    // spheres' sizes, a node holds spheres from all along the line, and the nearest is found
    // all the same but after the exact distances of many more.
    let mut s = Stream(41);
    let mut shapes: Vec<Shape> = (0..64)
        .map(|k| Shape::Sphere { center: v(-3.0 * f64::from(k), 0.0, 0.0), radius: s.within(0.5, 1.0) })
        .collect();
    for i in (1..shapes.len()).rev() {
        shapes.swap(i, (s.next() * (i + 1) as f64) as usize);
    }
    let bvh = Bvh::new(&shapes);
    let mut most = 0;
    for _ in 0..40 {
        let at = v(s.within(-190.0, 1.0), s.within(-1.5, 1.5), s.within(-1.5, 1.5));
        most = most.max(nearest_counted(&bvh, &shapes, Shape::Sphere { center: at, radius: 0.1 }));
    }
    assert!(most <= 4, "{most} exact distances of {}", shapes.len());
}

/// The tree's nearest gap to the sphere `query`, checked against every
/// shape's: how many exact distances the tree asked for.
#[track_caller]
fn nearest_counted(bvh: &Bvh, shapes: &[Shape], query: Shape) -> usize {
    let mut calls = 0;
    let got = bvh.nearest(&Aabb::of(&query), f64::INFINITY, |i| {
        calls += 1;
        sphere_gap(&query, &shapes[i])
    });
    let least = shapes.iter().map(|b| sphere_gap(&query, b)).fold(f64::INFINITY, f64::min);
    assert_eq!(got, least, "query {query:?}");
    calls
}
