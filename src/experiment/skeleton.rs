//! The robot as drawn: its link shapes, plus a rod from each joint to every
//! joint and frame its link carries, so the drawing follows the tree's parent
//! links and shows the robot in one piece.
//!
//! The link shapes alone leave gaps: a capsule runs from its joint to the
//! next joint of its own branch, so the link that carries two branches (the
//! trinal16's central body) does not reach their first joints. The rods close
//! those gaps. Only the drawings use them; the collision model is the
//! problem's own shapes.

use nalgebra::Vector3;

use crate::geometry::Shape;
use crate::model::{JointId, JointKind, Model};
use crate::resolve::qp::World;

/// Rods thinner than this are drawn with it (m).
const DEFAULT_RADIUS: f64 = 0.03;
/// Points closer than this are the same point (m).
const SAME: f64 = 1e-6;

/// One drawn piece of a link, at the zero configuration in the model's base
/// frame; joint `joint`'s prefix product moves it.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Piece {
    pub name: String,
    pub joint: JointId,
    pub shape: Shape,
}

/// Where each joint is drawn, at the zero configuration: a point on a
/// revolute joint's axis (the one nearest to where its link's capsule starts,
/// else to its parent's point), or for a prismatic joint its capsule's middle
/// (else its parent's point). The root's parent point is the origin.
pub(crate) fn joint_points(model: &Model, world: &World) -> Vec<Vector3<f64>> {
    let mut out: Vec<Vector3<f64>> = Vec::with_capacity(model.nq());
    for (j, joint) in model.joints().iter().enumerate() {
        let parent = joint.parent.map_or(Vector3::zeros(), |p| out[p]);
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
        out.push(point);
    }
    out
}

/// The pieces drawn for the robot: every link shape of `world`, then per
/// joint a rod from its point to each child joint's point (a leaf link: to
/// each frame on it), unless a link shape already joins the two (a capsule between
/// them). A rod has its link capsule's radius, else [`DEFAULT_RADIUS`].
pub(crate) fn pieces(model: &Model, world: &World) -> Vec<Piece> {
    let points = joint_points(model, world);
    let mut out: Vec<Piece> = world
        .bodies
        .iter()
        .filter_map(|b| b.joint.map(|joint| Piece { name: b.name.clone(), joint, shape: b.shape }))
        .collect();
    let covered = |joint: JointId, p: &Vector3<f64>, q: &Vector3<f64>| {
        world.bodies.iter().any(|b| match (b.joint, b.shape) {
            (Some(k), Shape::Capsule { a, b, .. }) if k == joint => {
                ((a - p).norm() < SAME && (b - q).norm() < SAME) || ((a - q).norm() < SAME && (b - p).norm() < SAME)
            }
            _ => false,
        })
    };
    for (j, joint) in model.joints().iter().enumerate() {
        let radius = world
            .bodies
            .iter()
            .find_map(|b| match (b.joint, b.shape) {
                (Some(k), Shape::Capsule { radius, .. }) if k == j && radius > 0.0 => Some(radius),
                _ => None,
            })
            .unwrap_or(DEFAULT_RADIUS);
        let children = model
            .joints()
            .iter()
            .enumerate()
            .filter(|(_, c)| c.parent == Some(j))
            .map(|(c, child)| (format!("{} → {}", joint.name, child.name), points[c]))
            .collect::<Vec<_>>();
        // A leaf link reaches out to its frames (the tool tip); on a link with
        // children, a frame (a wrist centre) sits on the way to them.
        let leaf = children.is_empty();
        let frames = model
            .frames()
            .iter()
            .filter(|f| leaf && f.joint == Some(j))
            .map(|f| (format!("{} → {}", joint.name, f.name), f.pose0.translation));
        for (name, end) in children.into_iter().chain(frames).collect::<Vec<_>>() {
            let start = points[j];
            if (end - start).norm() < SAME || covered(j, &start, &end) {
                continue;
            }
            out.push(Piece { name, joint: j, shape: Shape::Capsule { a: start, b: end, radius } });
        }
    }
    out
}
