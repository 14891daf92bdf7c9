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

use std::collections::{BTreeMap, BTreeSet, HashMap};

use super::urdf::{CollisionGeometry, UrdfError, UrdfRobot};
use crate::geometry::Body;
use crate::model::JointId;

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
/// links in `disabled` never watched. Refused: two bodies of one name (a
/// link named `a[0]` beside a link `a` with several primitives), since pairs
/// are ignored by name.
pub fn collision_model(
    robot: &UrdfRobot,
    file: &str,
    disabled: &[(String, String)],
) -> Result<CollisionModel, UrdfError> {
    let mut out = CollisionModel::default();
    let mut named: HashMap<String, &str> = HashMap::new();
    // Per body: its link's index in `robot.links`.
    let mut link_of = Vec::new();
    for (l, link) in robot.links.iter().enumerate() {
        let several = link.collisions.len() > 1;
        for (k, c) in link.collisions.iter().enumerate() {
            match &c.geometry {
                CollisionGeometry::Primitive(shape) => {
                    let name = if several { format!("{}[{k}]", link.name) } else { link.name.clone() };
                    if let Some(other) = named.insert(name.clone(), &link.name) {
                        let message = format!(
                            "link `{}`: its collision body would be named `{name}`, as one of link `{other}`'s; \
                             rename one of the links",
                            link.name
                        );
                        return Err(UrdfError::Invalid { file: file.into(), line: c.line, column: None, message });
                    }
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
    // Only the ignored pairs are visited: bodies by rigid body and by link.
    let mut on_joint: BTreeMap<Option<JointId>, Vec<usize>> = BTreeMap::new();
    let mut on_link: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (b, body) in out.bodies.iter().enumerate() {
        on_joint.entry(body.joint).or_default().push(b);
        on_link.entry(robot.links[link_of[b]].name.as_str()).or_default().push(b);
    }
    let mut ignored: BTreeSet<(usize, usize)> = BTreeSet::new();
    let mut across = |a: &[usize], b: &[usize]| {
        for &x in a {
            ignored.extend(b.iter().filter(|&&y| y != x).map(|&y| (x.min(y), x.max(y))));
        }
    };
    // Bodies of one rigid body are never paired; a child's with its parent's are ignored.
    for (&joint, bodies) in &on_joint {
        let Some(j) = joint else { continue };
        if let Some(parent) = on_joint.get(&robot.model.joint(j).parent) {
            across(bodies, parent);
        }
    }
    for (a, b) in disabled {
        if let (Some(x), Some(y)) = (on_link.get(a.as_str()), on_link.get(b.as_str())) {
            across(x, y);
        }
    }
    out.ignored = ignored.into_iter().map(|(a, b)| (out.bodies[a].name.clone(), out.bodies[b].name.clone())).collect();
    Ok(out)
}
