//! The clearance dampers on a three-hinge fork with spheres on its links:
//! which pairs are watched and how they are numbered, which become dampers
//! (the nearest, up to the capacity), the distance gradients against finite
//! differences, and the damper bound against its formula.

#![cfg(feature = "cli")]

mod common;

use common::{fork, limits};
use nalgebra::Vector3;
use trident::geometry::{proximity, Shape};
use trident::geometry::{Body, Clearance, ClearanceSettings, World};
use trident::{forward_kinematics, JointId, KinData, Model};

const SETTINGS: ClearanceSettings = ClearanceSettings { influence: 0.625, safety: 0.125, speed: 0.25, max_dampers: 16 };

fn sphere(x: f64, y: f64, z: f64) -> Shape {
    Shape::Sphere { center: Vector3::new(x, y, z), radius: 0.125 }
}

fn body(name: &str, joint: Option<usize>, shape: Shape) -> Body {
    Body { name: name.into(), joint: joint.map(JointId::new), shape }
}

/// A sphere on each hinge's link and three obstacles: `o0` touches the
/// base link by design (never watched), `o1` is 0.375 from `arm1`, `o2`
/// 0.25 from `arm2` (at q = 0).
fn world(settings: ClearanceSettings) -> World {
    World {
        bodies: vec![
            body("base", Some(0), sphere(0.0, 0.0, 0.0)),
            body("o0", None, sphere(0.0, 0.0, -0.25)),
            body("arm1", Some(1), sphere(1.0, 0.0, 0.0)),
            body("o1", None, sphere(1.625, 0.0, 0.0)),
            body("arm2", Some(2), sphere(0.0, 1.0, 0.0)),
            body("o2", None, sphere(0.0, 1.5, 0.0)),
        ],
        settings,
        ..World::default()
    }
}

fn model() -> Model {
    fork([limits(-3.0, 3.0); 3])
}

/// The clearance of `world` updated at `q`.
fn updated(model: &Model, world: World, q: &[f64]) -> Clearance {
    let mut kin = KinData::new(model);
    forward_kinematics(model, &mut kin, q);
    let mut clearance = Clearance::new(model, world);
    clearance.update(model, &kin);
    clearance
}

/// The names of each near pair, in order.
fn near_names(clearance: &Clearance) -> Vec<(&str, &str)> {
    clearance.near().iter().map(|n| clearance.pair_names(n.pair)).collect()
}

/// Links a = base, arm1, arm2 and obstacles k = o0, o1, o2: the one pair
/// of links on different branches first, then link a against obstacle k as
/// 1 + 3a + k; the touching pair (base, o0) is not counted.
#[test]
fn pairs_are_numbered_links_first_then_link_by_obstacle() {
    let model = model();
    let clearance = Clearance::new(&model, world(SETTINGS));
    assert_eq!(clearance.len(), 9);
    assert!(!clearance.is_empty());
    assert_eq!(clearance.capacity(), 10, "every pair, touching or not, up to max_dampers");
    assert_eq!(clearance.settings(), &SETTINGS);
    assert_eq!(clearance.pair_names(0), ("arm1", "arm2"));
    let (links, obstacles) = (["base", "arm1", "arm2"], ["o0", "o1", "o2"]);
    for (a, link) in links.iter().enumerate() {
        for (k, obstacle) in obstacles.iter().enumerate() {
            assert_eq!(clearance.pair_names(1 + 3 * a + k), (*link, *obstacle), "pair {}", 1 + 3 * a + k);
        }
    }
    let capped = Clearance::new(&model, world(ClearanceSettings { max_dampers: 4, ..SETTINGS }));
    assert_eq!(capped.capacity(), 4);
    let empty = Clearance::new(&model, World::default());
    assert!(empty.is_empty());
    assert_eq!((empty.len(), empty.min_distance()), (0, f64::INFINITY));
}

/// The pairs within influence are the dampers, sorted by pair, each with
/// its own proximity; the touching pair is neither a damper nor the
/// smallest distance.
#[test]
fn the_pairs_within_influence_are_the_dampers() {
    let model = model();
    let clearance = updated(&model, world(SETTINGS), &[0.0; 3]);
    assert_eq!(near_names(&clearance), [("arm1", "o1"), ("arm2", "o2")]);
    let pairs: Vec<usize> = clearance.near().iter().map(|n| n.pair).collect();
    assert_eq!(pairs, [1 + 3 + 1, 1 + 6 + 2]);
    let distances: Vec<f64> = clearance.near().iter().map(|n| n.proximity.distance).collect();
    assert_eq!(distances, [0.375, 0.25]);
    let exact = proximity(&sphere(1.0, 0.0, 0.0), &sphere(1.625, 0.0, 0.0));
    assert_eq!(clearance.near()[0].proximity, exact);
    assert_eq!((clearance.min_distance(), clearance.dropped()), (0.25, 0));
}

/// Only the touching pair itself is left out: the same obstacle near
/// another link is a damper like any other.
#[test]
fn an_obstacle_that_touches_one_link_is_watched_for_the_others() {
    let model = model();
    let mut world = world(SETTINGS);
    world.bodies[4].shape = sphere(0.0, 0.5, -0.25); // arm2, 0.25 from o0
    let clearance = updated(&model, world, &[0.0; 3]);
    assert_eq!(near_names(&clearance), [("arm1", "o1"), ("arm2", "o0")]);
    assert_eq!(clearance.min_distance(), 0.25);
}

/// Beyond influence no pair is a damper, but the smallest distance is
/// still reported.
#[test]
fn the_smallest_distance_is_reported_beyond_influence() {
    let model = model();
    let clearance = updated(&model, world(ClearanceSettings { influence: 0.2, ..SETTINGS }), &[0.0; 3]);
    assert!(clearance.near().is_empty());
    assert_eq!(clearance.min_distance(), 0.25);
}

/// Over the capacity the nearest pairs stay and the rest are counted: the
/// nearer arm2–o2, found second, takes the place of arm1–o1.
#[test]
fn over_capacity_the_nearest_pairs_stay() {
    let model = model();
    let clearance = updated(&model, world(ClearanceSettings { max_dampers: 1, ..SETTINGS }), &[0.0; 3]);
    assert_eq!(near_names(&clearance), [("arm2", "o2")]);
    assert_eq!(clearance.dropped(), 1);
}

/// At equal distances the pair already kept stays: the link pair, found
/// first, against arm2–o2 at the same 0.25.
#[test]
fn over_capacity_a_tie_keeps_the_pair_found_first() {
    let model = model();
    let mut world = world(ClearanceSettings { max_dampers: 1, ..SETTINGS });
    // arm1 0.5 from arm2's centre: the link pair's gap is 0.25 too.
    world.bodies[2].shape = sphere(0.5, 1.0, 0.0);
    let clearance = updated(&model, world, &[0.0; 3]);
    assert_eq!(clearance.near()[0].proximity.distance, 0.25);
    assert_eq!(near_names(&clearance), [("arm1", "arm2")]);
    assert_eq!(clearance.dropped(), 2, "arm1–o2 and arm2–o2 found no room");
}

/// Each damper's row is ∂d/∂θ: both links' motion for the link pair, the
/// link's alone against an obstacle, by central differences at a generic q.
#[test]
fn damper_rows_are_the_distance_gradient() {
    let model = model();
    let settings = ClearanceSettings { influence: 2.0, ..SETTINGS };
    let q = [0.3, -0.4, 0.5];
    let clearance = updated(&model, world(settings), &q);
    let pairs: Vec<usize> = clearance.near().iter().map(|n| n.pair).collect();
    assert!(pairs.contains(&0) && pairs.len() >= 5, "the link pair and link–obstacle pairs: {pairs:?}");
    let h = 1e-6;
    let distance = |q: &[f64], pair: usize| {
        let c = updated(&model, world(settings), q);
        c.near().iter().find(|n| n.pair == pair).expect("still near").proximity.distance
    };
    for (row, &pair) in pairs.iter().enumerate() {
        for j in 0..3 {
            let (mut plus, mut minus) = (q, q);
            plus[j] += h;
            minus[j] -= h;
            let fd = (distance(&plus, pair) - distance(&minus, pair)) / (2.0 * h);
            let g = clearance.gradient[(row, j)];
            assert!((g - fd).abs() < 1e-7, "pair {pair} joint {j}: {g} vs {fd}");
        }
    }
    // The link pair: each branch's hinge moves one sphere, and the shared
    // hinge turns both alike, which keeps their distance.
    let link_row = pairs.iter().position(|&p| p == 0).unwrap();
    let row: Vec<f64> = (0..3).map(|j| clearance.gradient[(link_row, j)]).collect();
    assert!(row[0].abs() < 1e-12 && row[1].abs() > 0.05 && row[2].abs() > 0.05, "{row:?}");
}

/// The bound −∇d·θ̇ ≤ ξ (d − d_s)/(d_i − d_s): here 0.25 · 0.25 / 0.5.
#[test]
fn damper_bound_is_the_approach_speed_scaled_by_the_distance() {
    let model = model();
    let clearance = updated(&model, world(SETTINGS), &[0.0; 3]);
    assert_eq!(clearance.near()[0].proximity.distance, 0.375);
    assert_eq!(clearance.damper(0), 0.125);
    assert_eq!(clearance.damper(1), 0.0625);
}

/// With every link paired (a URDF's collision model) the base link's
/// sphere is paired with both arms too, and the ignored pairs, link–link
/// or link–obstacle and in either order, are left out of the numbering's
/// watched pairs and never become dampers.
#[test]
fn all_link_pairs_less_the_ignored_ones() {
    use trident::geometry::LinkPairs;
    let model = model();
    let all = World { link_pairs: LinkPairs::AllLinks, ..world(SETTINGS) };
    let clearance = Clearance::new(&model, all.clone());
    fn names(c: &Clearance) -> Vec<(&str, &str)> {
        c.watched().map(|p| c.pair_names(p)).collect()
    }
    assert_eq!(&names(&clearance)[..3], [("base", "arm1"), ("base", "arm2"), ("arm1", "arm2")]);
    assert_eq!(clearance.len(), 3 + 9 - 1, "three link pairs, nine link–obstacle pairs less the touching one");

    let ignored = vec![("arm1".to_string(), "base".to_string()), ("arm1".to_string(), "o1".to_string())];
    let clearance = updated(&model, World { ignored, ..all }, &[0.0; 3]);
    let watched = names(&clearance);
    assert_eq!(&watched[..2], [("base", "arm2"), ("arm1", "arm2")]);
    assert!(!watched.contains(&("arm1", "o1")) && watched.contains(&("arm1", "o0")), "{watched:?}");
    assert_eq!(clearance.len(), watched.len());
    assert_eq!(clearance.len(), 2 + 9 - 2);
    // arm1–o1 at 0.375 was a damper; ignored, only arm2–o2 is left.
    assert_eq!(near_names(&clearance), [("arm2", "o2")]);
}
