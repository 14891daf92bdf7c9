//! A URDF robot's collision model, as MoveIt and pinocchio build it: each
//! `<collision>` primitive a body on its link, every two bodies of different
//! links a pair, less the pairs that cannot or may not collide.
//!
//! - **Adjacent links are never paired**: a link and its parent, where fixed
//!   joints are merged first (links fixed together are one rigid body, so a
//!   link fixed to the parent's parent is adjacent too), as MoveIt's setup
//!   assistant disables them ("Adjacent"). Bodies of one rigid body never
//!   move apart and are not paired either.
//! - **Disabled pairs**: the SRDF's `disable_collisions` and the problem
//!   file's `disable_collisions`, by link name.
//! - Bodies of the base (the root link and links fixed to it) are fixed
//!   bodies, like obstacles, watched against every other link's bodies.
//! - Meshes are not loaded: each is skipped, with a note naming it.

use std::collections::BTreeSet;

use super::urdf::{CollisionGeometry, UrdfRobot};
use crate::geometry::Body;
use crate::model::{JointId, Model};

/// The bodies of a URDF robot's `<collision>` primitives and the pairs of
/// them never watched.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CollisionModel {
    /// One body per primitive, named after its link (`link[k]`, k counted
    /// from 0 over the link's `<collision>` elements, when it has several).
    pub bodies: Vec<Body>,
    /// Pairs of body names never watched: adjacent or disabled links.
    pub ignored: Vec<(String, String)>,
    /// One note per skipped mesh: `file:line: link `l`: ...`.
    pub skipped: Vec<String>,
}

/// The collision model of `robot` (imported from `file`), with the pairs of
/// links in `disabled` never watched.
pub fn collision_model(robot: &UrdfRobot, file: &str, disabled: &[(String, String)]) -> CollisionModel {
    let mut out = CollisionModel::default();
    // Per body: its link's index in `robot.links`.
    let mut link_of = Vec::new();
    for (l, link) in robot.links.iter().enumerate() {
        let several = link.collisions.len() > 1;
        for (k, c) in link.collisions.iter().enumerate() {
            match &c.geometry {
                CollisionGeometry::Primitive(shape) => {
                    let name = if several { format!("{}[{k}]", link.name) } else { link.name.clone() };
                    out.bodies.push(Body { name, joint: link.joint, shape: *shape });
                    link_of.push(l);
                }
                CollisionGeometry::Mesh(mesh) => out.skipped.push(format!(
                    "{file}:{}: link `{}`: collision mesh `{mesh}` skipped (meshes are not loaded; \
                     give the link a primitive <collision> to watch it)",
                    c.line, link.name
                )),
            }
        }
    }
    let disabled: BTreeSet<(&str, &str)> =
        disabled.iter().flat_map(|(a, b)| [(a.as_str(), b.as_str()), (b.as_str(), a.as_str())]).collect();
    for a in 0..out.bodies.len() {
        for b in a + 1..out.bodies.len() {
            let (la, lb) = (&robot.links[link_of[a]], &robot.links[link_of[b]]);
            if adjacent(&robot.model, la.joint, lb.joint) || disabled.contains(&(la.name.as_str(), lb.name.as_str())) {
                out.ignored.push((out.bodies[a].name.clone(), out.bodies[b].name.clone()));
            }
        }
    }
    out
}

/// Are the rigid bodies moved by joints `a` and `b` (`None`: the base) one
/// body, or parent and child?
fn adjacent(model: &Model, a: Option<JointId>, b: Option<JointId>) -> bool {
    let parent = |j: Option<JointId>| j.map(|j| model.joint(j).parent);
    a == b || parent(a) == Some(b) || parent(b) == Some(a)
}
