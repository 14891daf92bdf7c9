//! The robot as drawn: its link shapes, plus a rod from each joint to every
//! joint and frame its link carries, so the drawing follows the tree's parent
//! links and shows the robot in one piece.
//!
//! The link shapes alone can leave gaps: a capsule written from a joint to
//! the next joint of its own branch does not reach the first joints of the
//! other branches its link carries, and a URDF's link boxes need not meet.
//! The rods close those gaps, in the drawings only: the collision model is
//! the problem's own shapes, so a rod drawn is a gap the clearance model has
//! (the bundled seed robot gives its central body a capsule to each branch,
//! and has none).

use nalgebra::Vector3;

use crate::geometry::{proximity, Shape, World};
use crate::model::{FrameId, JointId, JointKind, Model};

/// Rods thinner than this are drawn with it (m).
const DEFAULT_RADIUS: f64 = 0.03;
/// Points closer than this are the same point (m).
const SAME: f64 = 1e-6;

/// One drawn piece of a link, at the zero configuration in the model's base
/// frame; joint `joint`'s prefix product moves it.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Piece {
    /// The body's name, or for a rod `j5 → j11` (a joint to the joint or
    /// frame its link carries).
    pub name: String,
    /// The joint whose link it belongs to.
    pub joint: JointId,
    /// Its shape at the zero configuration, m.
    pub shape: Shape,
}

/// Where each joint is drawn, at the zero configuration: a point on a
/// revolute joint's axis (the one nearest to where its link's capsule starts,
/// else to its parent's point), or for a prismatic joint its capsule's middle
/// (else its parent's point). The root's parent point is the origin.
pub(crate) fn joint_points(model: &Model, world: &World) -> Vec<Vector3<f64>> {
    // Every joint of the tree, mimic followers too, parents first.
    let joints = model.tree_joints();
    let mut out: Vec<Vector3<f64>> = vec![Vector3::zeros(); joints.len()];
    for &j in model.tree_order() {
        let joint = model.joint(j);
        let parent = joint.parent.map_or(Vector3::zeros(), |p| out[p.index()]);
        let capsule = world.bodies.iter().find_map(|b| match (b.joint, b.shape) {
            (Some(k), Shape::Capsule { a, b, .. }) if k == j => Some((a, b)),
            _ => None,
        });
        let v: Vector3<f64> = joint.twist.fixed_rows::<3>(0).into_owned();
        let w: Vector3<f64> = joint.twist.fixed_rows::<3>(3).into_owned();
        let point = match joint.kind {
            JointKind::Revolute if w.norm() > 0.5 => {
                // v = −ω × p: ω × v is the axis point nearest the origin.
                let w = w.normalize();
                let foot = w.cross(&v);
                let on_axis = |r: Vector3<f64>| foot + w * w.dot(&(r - foot));
                let distance = |r: Vector3<f64>| (r - on_axis(r)).norm();
                // The capsule's end at the joint is the one nearer the axis.
                let start = capsule.map(|(a, b)| if distance(a) <= distance(b) { a } else { b });
                on_axis(start.unwrap_or(parent))
            }
            _ => capsule.map_or(parent, |(a, b)| (a + b) / 2.0),
        };
        out[j.index()] = point;
    }
    out
}

/// The index in `effectors` of the one end effector joint `joint` moves
/// alone, if there is one: the drawings give its link that one's colour.
pub(crate) fn sole_effector(model: &Model, effectors: &[FrameId], joint: JointId) -> Option<usize> {
    let mut served = (0..effectors.len()).filter(|&e| model.path(effectors[e]).contains(&joint));
    match (served.next(), served.next()) {
        (Some(e), None) => Some(e),
        _ => None,
    }
}

/// Frames within this of a drawn segment need no rod of their own (m).
const ON_A_LINK: f64 = 1e-3;

/// The pieces drawn for the robot: every link shape of `world`, then per
/// joint a rod from its point to each child joint's point, unless a capsule
/// of the link already runs through the child's point; then a rod from a joint's point to
/// each frame on its link (a tool tip) that no segment drawn so far passes
/// within 1 mm of (a wrist centre, where the next link starts, has none).
/// A rod has its link capsule's radius, else [`DEFAULT_RADIUS`].
pub(crate) fn pieces(model: &Model, world: &World) -> Vec<Piece> {
    let points = joint_points(model, world);
    let mut out: Vec<Piece> = world
        .bodies
        .iter()
        .filter_map(|b| b.joint.map(|joint| Piece { name: b.name.clone(), joint, shape: b.shape }))
        .collect();
    // A child's joint on the drawn line of one of the link's capsules (or in
    // its box) needs no rod; on a capsule's surface it would look detached.
    let reaches = |joint: JointId, child: &Vector3<f64>| {
        let point = Shape::Sphere { center: *child, radius: 0.0 };
        world.bodies.iter().filter(|b| b.joint == Some(joint)).any(|b| {
            let core = match b.shape {
                Shape::Capsule { a, b, .. } => Shape::Capsule { a, b, radius: 0.0 },
                Shape::Sphere { center, .. } => Shape::Sphere { center, radius: 0.0 },
                cuboid => cuboid,
            };
            proximity(&point, &core).distance <= SAME
        })
    };
    let radius = |j: JointId| {
        world
            .bodies
            .iter()
            .find_map(|b| match (b.joint, b.shape) {
                (Some(k), Shape::Capsule { radius, .. }) if k == j && radius > 0.0 => Some(radius),
                _ => None,
            })
            .unwrap_or(DEFAULT_RADIUS)
    };
    let joints = || model.tree_joint_ids().zip(model.tree_joints());
    for (j, joint) in joints() {
        for (c, child) in joints().filter(|(_, c)| c.parent == Some(j)) {
            let (start, end) = (points[j.index()], points[c.index()]);
            if (end - start).norm() < SAME || reaches(j, &end) {
                continue;
            }
            let name = format!("{} → {}", joint.name, child.name);
            out.push(Piece { name, joint: j, shape: Shape::Capsule { a: start, b: end, radius: radius(j) } });
        }
    }
    for frame in model.frames() {
        let Some(j) = frame.joint else { continue };
        let (start, end) = (points[j.index()], frame.pose0.translation);
        let point = Shape::Sphere { center: end, radius: 0.0 };
        let reached = out.iter().any(|p| match p.shape {
            Shape::Capsule { a, b, .. } => {
                proximity(&point, &Shape::Capsule { a, b, radius: 0.0 }).distance < ON_A_LINK
            }
            _ => false,
        });
        if (end - start).norm() < SAME || reached {
            continue;
        }
        let name = format!("{} → {}", model.joint(j).name, frame.name);
        out.push(Piece { name, joint: j, shape: Shape::Capsule { a: start, b: end, radius: radius(j) } });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trinal16s_central_body_reaches_the_first_joints_of_both_branches() {
        let p = crate::load_problem(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml")).unwrap();
        let points = joint_points(&p.model, &p.world);
        let at = |name: &str| points[p.model.joint_id(name).unwrap().index()];
        // Each on its axis, where its capsule starts (problems/trinal16.toml).
        assert!((at("j5") - Vector3::new(0.0, -0.1, 0.83)).norm() < 1e-12, "{}", at("j5"));
        assert!((at("j6") - Vector3::new(0.0, -0.1, 1.21)).norm() < 1e-12, "{}", at("j6"));
        assert!((at("j11") - Vector3::new(0.0, -0.43, 1.02)).norm() < 1e-12, "{}", at("j11"));
        // The prismatic track: its capsule's middle.
        assert!((at("j0") - Vector3::new(0.0, 0.0, -0.05)).norm() < 1e-12, "{}", at("j0"));
        // Its central body reaches both branches; the track's carriage meets
        // j1's link only at its capsule's surface, so a rod joins the lines.
        let rods = |world: &World| -> Vec<Piece> {
            let links = world.bodies.iter().filter(|b| b.joint.is_some()).count();
            pieces(&p.model, world).into_iter().skip(links).collect()
        };
        let names = |rods: &[Piece]| rods.iter().map(|r| r.name.clone()).collect::<Vec<_>>();
        assert_eq!(names(&rods(&p.world)), ["j0 → j1"]);
        // Without the two capsules that reach the branches, a rod closes each
        // gap, from j5's point to the child's with j5's capsule radius.
        let mut gaps = p.world.clone();
        gaps.bodies.retain(|b| b.name != "link j5[1]" && b.name != "link j5[2]");
        let rods = rods(&gaps);
        assert_eq!(names(&rods), ["j0 → j1", "j5 → j6", "j5 → j11"]);
        assert_eq!(rods[1].shape, Shape::Capsule { a: at("j5"), b: at("j6"), radius: 0.05 });
        assert_eq!(rods[2].shape, Shape::Capsule { a: at("j5"), b: at("j11"), radius: 0.05 });
    }

    #[test]
    fn the_collision_bodies_of_each_bundled_link_reach_its_children() {
        for file in ["trinal16.toml", "trinal15.toml"] {
            let p = crate::load_problem(format!("{}/problems/{file}", env!("CARGO_MANIFEST_DIR"))).unwrap();
            let points = joint_points(&p.model, &p.world);
            for (c, child) in p.model.joints().iter().enumerate() {
                let Some(j) = child.parent else { continue };
                let point = Shape::Sphere { center: points[c], radius: 0.0 };
                let gap = p
                    .world
                    .bodies
                    .iter()
                    .filter(|b| b.joint == Some(j))
                    .map(|b| proximity(&point, &b.shape).distance)
                    .fold(f64::INFINITY, f64::min);
                let parent = &p.model.joint(j).name;
                assert!(gap <= 1e-12, "{file}: {}'s joint is {gap} m outside {parent}'s link bodies", child.name);
            }
        }
    }
}
