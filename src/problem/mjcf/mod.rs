//! MJCF import: a MuJoCo model's kinematic tree, inertias, sites and
//! collision geoms as a trident [`Model`], read as MuJoCo's compiler reads
//! them (MuJoCo itself is the oracle, `tests/oracle/mujoco_check.py`).
//!
//! - **Bodies.** `<worldbody>`'s nested `<body>`s, each placed by `pos` and
//!   `quat`, `axisangle`, `euler` (in `<compiler eulerseq>`), `xyaxes` or
//!   `zaxis`; angles in `<compiler angle>`'s unit, degrees unless it says
//!   `radian`, as in MuJoCo. `<frame>`s place what they hold. Every body is
//!   a frame under its name (an unnamed one `body<id>`, MuJoCo's id), and
//!   so is `world`.
//! - **Joints.** `hinge` and `slide` joints, their `pos` and `axis` in their
//!   body's frame. A body without a joint is welded to its parent; a body
//!   with several is a chain of them at that body, in the order written
//!   (MuJoCo's), the body's inertia on the last. `range` bounds a joint when
//!   `limited` is `true`, or `auto` under `<compiler autolimits>` (default
//!   true); MuJoCo's refusal of a `range` with `limited="auto"` and
//!   `autolimits="false"` is kept. MJCF has no velocity limits: every joint
//!   gets [`MjcfOptions::velocity`] (default 1 rad/s or m/s), said in
//!   [`MjcfRobot::notes`]. `armature` is the joint's
//!   [`armature`](crate::JointDef::armature), on the mass matrix's diagonal
//!   as in MuJoCo. q order is MuJoCo's qpos order, and q is qpos: a joint's
//!   `ref` is the q at which its body sits as written, so the zero
//!   configuration turns (or slides) each such joint back by its `ref`.
//! - **Inertias.** `<inertial>` (`pos`, an orientation, `mass`,
//!   `diaginertia` or `fullinertia`), or from the body's geoms as
//!   `<compiler inertiafromgeom>` says (`auto`: when a body has no
//!   `<inertial>`), for geoms in `inertiagrouprange` (see `geom.rs` for the
//!   shapes). A body welded to another adds its inertia to it; the inertia
//!   of bodies welded to the world is not used.
//! - **Defaults.** `<default>` classes, nested, chosen by `class` and
//!   `childclass`, for `<joint>`, `<geom>` and `<site>` (see `document.rs`);
//!   `<include file>` relative to the main file's folder, as MuJoCo reads it.
//! - **Sites** are frames on their body's joint, under their names (an
//!   unnamed one `site<id>`); a report's default frames are the sites, or
//!   the leaf bodies when there are none.
//! - **Collision.** Geoms as collision bodies (`geom.rs`), named after their
//!   body (`body[k]` when it has several); pairs on one rigid body or on a
//!   joint and its parent are not watched (as for a URDF), nor pairs whose
//!   `contype`/`conaffinity` bits never meet, nor `<contact><exclude>`d ones.
//! - **Gravity** is `<option gravity>` (MuJoCo's default 0 0 −9.81) unless
//!   [`MjcfOptions::gravity`] says otherwise.
//! - **A free joint** (`<freejoint>`, `type="free"`) makes its body the
//!   model's floating base ([`FloatingBase`]): six coordinates first in q,
//!   x, y, z from where the body is written along the world axes, then
//!   yaw, pitch and roll of its turn from the orientation written (R_z R_y
//!   R_x about world axes through the body), where MuJoCo's qpos has seven
//!   (position, quaternion) and its qvel the angular velocity in the
//!   body's frame; the rest of q is qpos. One free joint, on a body of the
//!   world, alone in it, before every other joint's body.
//! - **Refused**, naming the file, the line and the element or attribute:
//!   `ball` joints, a second free joint or one elsewhere, a
//!   mocap body anywhere but on the world (one there is fixed, noted),
//!   `<composite>`, `<flexcomp>`, `<replicate>`,
//!   `<attach>`, unknown elements in a body, a class that does not exist,
//!   malformed numbers, zero axes, a range with lower ≥ upper, an inertia
//!   that would need a mesh, compiler switches that rescale inertias, and
//!   malformed XML (with its column). `<actuator>`, `<sensor>`, `<tendon>`,
//!   `<equality>` (noted), `<asset>`, cameras and lights are not used.

mod document;
mod frame;
mod geom;
pub(super) mod problem;

pub use problem::{load_mjcf_problem, load_mjcf_problem_with};

use std::collections::{BTreeSet, HashMap};
use std::path::Path;

use nalgebra::{Matrix3, Vector3};

use super::collision::CollisionModel;
use super::input::InputLimits;
use super::urdf::{branches, combined};
use super::Branch;
use crate::geometry::Body;
use crate::math::Se3;
use crate::model::{
    FloatingBase, FrameDef, Inertia, JointDef, JointId, JointKind, Limits, Model, ModelBuilder, ModelError, Screw,
};
use document::{boolean, Document, Node};
use frame::{local_pose, number, numbers, vector};
use geom::Geom;

/// The velocity limit every joint gets when none is given (rad/s or m/s):
/// MJCF has none.
pub const DEFAULT_VELOCITY: f64 = 1.0;

/// How an MJCF model becomes a trident model.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MjcfOptions {
    /// The bodies and sites to keep as frames, in this order. `None`: every
    /// body and site.
    pub frames: Option<Vec<String>>,
    /// Gravity in the world frame (m/s²); `None`: the file's `<option gravity>`.
    pub gravity: Option<Vector3<f64>>,
    /// Every joint's velocity limit (rad/s or m/s); `None`: [`DEFAULT_VELOCITY`].
    pub velocity: Option<f64>,
}

/// An MJCF model as a trident model, with what the model itself does not keep.
#[derive(Clone, Debug)]
pub struct MjcfRobot {
    /// The hinge and slide joints, in MuJoCo's qpos order, and the frames.
    pub model: Model,
    /// Every body, `world` first, in MuJoCo's body order.
    pub bodies: Vec<MjcfBody>,
    /// The sites' names, in MuJoCo's site order.
    pub sites: Vec<String>,
    /// Chains of joints between branch points, each named after the body at its end.
    pub branches: Vec<Branch>,
    /// The collision geoms as bodies, the pairs never watched, and the geoms skipped.
    pub collision: CollisionModel,
    /// What the import left out or assumed, one line each, `file:line: ...`.
    pub notes: Vec<String>,
}

/// A body of the MJCF.
#[derive(Clone, Debug, PartialEq)]
pub struct MjcfBody {
    /// Its `name` (`body<id>` when it has none; `world` for the world).
    pub name: String,
    /// The joint that moves it; `None` when welded to the world.
    pub joint: Option<JointId>,
    /// Pose in the world frame at the zero configuration.
    pub pose0: Se3,
    /// No body hangs from it.
    pub leaf: bool,
}

/// An MJCF model that could not be imported.
pub type MjcfError = super::description::DescriptionError;

/// Reads and imports an MJCF file (and the files it includes) within the
/// default [`InputLimits`].
pub fn load_mjcf(path: impl AsRef<Path>, options: &MjcfOptions) -> Result<MjcfRobot, MjcfError> {
    load_mjcf_with(path, options, &InputLimits::default())
}

/// [`load_mjcf`] within `limits`: each file at most `limits.file_bytes`, at
/// most `limits.joints` joints, `limits.frames` frames and `limits.bodies`
/// collision bodies.
pub fn load_mjcf_with(
    path: impl AsRef<Path>,
    options: &MjcfOptions,
    limits: &InputLimits,
) -> Result<MjcfRobot, MjcfError> {
    let path = path.as_ref();
    let doc = Document::load(path, limits)?;
    let file = path.display().to_string();
    let option = |option: &'static str, message: String| MjcfError::Option { file: file.clone(), option, message };
    let velocity = options.velocity.unwrap_or(DEFAULT_VELOCITY);
    if !(velocity.is_finite() && velocity > 0.0) {
        return Err(option("velocity", format!("must be finite and positive, got {velocity}")));
    }
    if let Some(g) = options.gravity.filter(|g| !g.iter().all(|x| x.is_finite())) {
        return Err(option("gravity", format!("{g:?} has a non-finite value")));
    }
    let mut walk = Walk::new(&doc, velocity, limits);
    if options.velocity.is_none() {
        walk.notes.push(format!(
            "{file}: MJCF gives no joint velocity limits: every joint's is {DEFAULT_VELOCITY} (rad/s or m/s); \
             set `velocity` in the problem file's [robot]"
        ));
    }
    walk.world()?;
    walk.finish(&file, options)
}

/// A collision geom, before the bodies are named.
struct CollisionGeom {
    body: usize,
    joint: Option<JointId>,
    geom: Geom,
    /// The pose of what holds the geom (its body, or a `<frame>` in it) at zero.
    holder: Se3,
    file: usize,
    line: usize,
    label: String,
}

/// A geom of the body being read, for its inertia: the geom, the pose of
/// what holds it (the body or a `<frame>` in it), and its file, line and label.
type BodyGeom = (Geom, Se3, (usize, usize, String));

/// The import's state while it walks the bodies.
struct Walk<'a> {
    doc: &'a Document,
    velocity: f64,
    limits: &'a InputLimits,
    joints: Vec<JointDef>,
    /// Per joint: the inertias of the bodies it moves, and where it is written.
    parts: Vec<Vec<Inertia>>,
    joint_at: Vec<(usize, usize)>,
    frames: Vec<FrameDef>,
    frame_at: Vec<(usize, usize)>,
    bodies: Vec<MjcfBody>,
    /// Per body: where it is written (the world: the first `<worldbody>`).
    body_at: Vec<(usize, usize)>,
    /// Per body: the joint that moves its parent body (`None` for the world and its children).
    parent_joint: Vec<Option<JointId>>,
    sites: Vec<String>,
    geoms: Vec<CollisionGeom>,
    notes: Vec<String>,
    /// The free joint's floating base, its six joints the first of `joints`.
    floating: Option<FloatingBase>,
}

/// What a walk over a body's children does on this pass: MuJoCo numbers a
/// body's own sites before its children's, so they come first.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Pass {
    Own,
    Children,
}

impl<'a> Walk<'a> {
    fn new(doc: &'a Document, velocity: f64, limits: &'a InputLimits) -> Self {
        Walk {
            doc,
            velocity,
            limits,
            joints: Vec::new(),
            parts: Vec::new(),
            joint_at: Vec::new(),
            frames: Vec::new(),
            frame_at: Vec::new(),
            bodies: Vec::new(),
            body_at: Vec::new(),
            parent_joint: Vec::new(),
            sites: Vec::new(),
            geoms: Vec::new(),
            notes: Vec::new(),
            floating: None,
        }
    }

    fn note(&mut self, node: &Node, message: String) {
        self.notes.push(format!("{}:{}: {message}", self.doc.files[node.file], node.line));
    }

    /// The world body and everything in every `<worldbody>`.
    fn world(&mut self) -> Result<(), MjcfError> {
        let doc = self.doc;
        let worlds: Vec<&Node> = doc.root.all("worldbody").collect();
        let at = worlds.first().map_or((0, doc.root.line), |w| (w.file, w.line));
        self.bodies.push(MjcfBody { name: "world".into(), joint: None, pose0: Se3::identity(), leaf: true });
        self.body_at.push(at);
        self.parent_joint.push(None);
        self.frames.push(FrameDef { name: "world".into(), joint: None, pose0: Se3::identity() });
        self.frame_at.push(at);
        for section in ["equality", "tendon"] {
            for node in doc.root.all(section) {
                for c in &node.children {
                    let message =
                        format!("<{section}> <{}>: not modelled; its joints move independently in trident", c.name);
                    self.note(c, message);
                }
            }
        }
        for pass in [Pass::Own, Pass::Children] {
            for w in &worlds {
                for key in ["childclass", "pos", "quat", "euler", "axisangle", "xyaxes", "zaxis"] {
                    if w.attribute(key).is_some() {
                        return Err(doc.error(w, format!("<worldbody> {key}: the world body takes no `{key}`")));
                    }
                }
                self.contents(w, &Se3::identity(), None, "main", 0, pass, &mut Vec::new())?;
            }
        }
        Ok(())
    }

    /// A `<body>` and what it holds, under the joint `parent` at `parent_pose`.
    fn body(
        &mut self,
        node: &Node,
        parent_pose: &Se3,
        parent: Option<JointId>,
        inherited: &str,
        holder: usize,
    ) -> Result<(), MjcfError> {
        let doc = self.doc;
        let class = doc.childclass(node, inherited)?;
        let id = self.bodies.len();
        self.bodies[holder].leaf = false;
        let name = node.attribute("name").map_or_else(|| format!("body{id}"), str::to_string);
        // A mocap body (a target a controller moves, as mink's examples
        // have) is a fixed body where it is written.
        if node.attribute("mocap").is_some_and(|m| m == "true") {
            if parent.is_some() || holder != 0 || node.all("joint").next().is_some() {
                let message =
                    format!("{} mocap=\"true\": a mocap body hangs from the world and has no joint", node.label());
                return Err(doc.error(node, message));
            }
            self.note(node, format!("{}: a mocap body, fixed where it is written", node.label()));
        }
        let mut pose = *parent_pose * local_pose(doc, node, "main")?;
        let mut carrier = parent;
        for j in &node.children {
            let free = match j.name.as_str() {
                "freejoint" => true,
                "joint" => doc.value(j, doc.class_of(j, class)?, "type").is_some_and(|v| v.text == "free"),
                _ => continue,
            };
            if free {
                carrier = Some(self.free_joint(node, j, &pose, parent, holder, &name)?);
            } else {
                let (joint, to_zero) = self.joint(j, class, &pose, carrier, &name)?;
                // What the file writes is the pose at qpos = ref; q = 0 is
                // that joint turned back by ref, and all it carries with it.
                pose = to_zero * pose;
                carrier = Some(joint);
            }
        }
        self.bodies.push(MjcfBody { name: name.clone(), joint: carrier, pose0: pose, leaf: true });
        self.body_at.push((node.file, node.line));
        self.parent_joint.push(parent);
        self.frames.push(FrameDef { name, joint: carrier.map(|j| self.joints[j.index()].name.clone()), pose0: pose });
        self.frame_at.push((node.file, node.line));

        let inertials: Vec<&Node> = node.all("inertial").collect();
        if let Some(second) = inertials.get(1) {
            return Err(doc.error(second, format!("{}: a second <inertial>", node.label())));
        }
        let mut geoms = Vec::new();
        self.contents(node, &pose, carrier, class, id, Pass::Own, &mut geoms)?;
        if let Some(j) = carrier {
            let from_geoms = match (doc.compiler.inertiafromgeom, inertials.first()) {
                (document::FromGeom::True, _) | (document::FromGeom::Auto, None) => true,
                (document::FromGeom::False, _) | (document::FromGeom::Auto, Some(_)) => false,
            };
            let inertia = if from_geoms {
                let [lo, hi] = doc.compiler.inertiagrouprange;
                let mut parts = Vec::new();
                for (g, holder, at) in geoms.iter().filter(|(g, _, _)| (lo..=hi).contains(&g.group)) {
                    let Some(i) = g.inertia(holder) else {
                        let message = format!(
                            "{}: the inertia of {} would come from this {} geom (inertiafromgeom), which trident \
                             does not compute; give the body an <inertial>",
                            at.2,
                            node.label(),
                            g.type_name
                        );
                        return Err(doc.error_at(at.0, at.1, message));
                    };
                    parts.push(i);
                }
                if parts.is_empty() {
                    Inertia::zero()
                } else {
                    combined(&parts)
                }
            } else if let Some(i) = inertials.first() {
                inertial(doc, i, &pose)?
            } else {
                Inertia::zero()
            };
            self.parts[j.index()].push(inertia);
        }
        self.contents(node, &pose, carrier, class, id, Pass::Children, &mut geoms)
    }

    /// The children of a body, frame or world body at `pose`: on the `Own`
    /// pass its geoms and sites, on the `Children` pass its bodies.
    #[allow(clippy::too_many_arguments)]
    fn contents(
        &mut self,
        node: &Node,
        pose: &Se3,
        carrier: Option<JointId>,
        class: &str,
        body: usize,
        pass: Pass,
        geoms: &mut Vec<BodyGeom>,
    ) -> Result<(), MjcfError> {
        let doc = self.doc;
        for c in &node.children {
            match (c.name.as_str(), pass) {
                ("geom", Pass::Own) => {
                    let geom = Geom::read(doc, c, doc.class_of(c, class)?)?;
                    if geom.collides() {
                        let (file, line, label) = (c.file, c.line, c.label());
                        let (joint, holder) = (carrier, *pose);
                        self.geoms.push(CollisionGeom { body, joint, geom: geom.clone(), holder, file, line, label });
                    }
                    geoms.push((geom, *pose, (c.file, c.line, c.label())));
                }
                ("site", Pass::Own) => {
                    let id = self.sites.len();
                    let name = c.attribute("name").map_or_else(|| format!("site{id}"), str::to_string);
                    let site_class = doc.class_of(c, class)?;
                    let local = match frame::fromto(doc, c, site_class)? {
                        Some((at, _)) => at,
                        None => local_pose(doc, c, site_class)?,
                    };
                    let pose0 = *pose * local;
                    self.sites.push(name.clone());
                    self.frames.push(FrameDef {
                        name,
                        joint: carrier.map(|j| self.joints[j.index()].name.clone()),
                        pose0,
                    });
                    self.frame_at.push((c.file, c.line));
                }
                ("body", Pass::Children) => self.body(c, pose, carrier, class, body)?,
                ("frame", _) => {
                    let inner = doc.childclass(c, class)?;
                    let at = *pose * local_pose(doc, c, "main")?;
                    self.contents(c, &at, carrier, inner, body, pass, geoms)?;
                }
                ("joint" | "freejoint" | "inertial", _) if node.name == "body" => {}
                ("joint" | "freejoint" | "inertial", _) => {
                    let message = format!("<{}> in <{}>: only a <body> holds a <{}>", c.name, node.name, c.name);
                    return Err(doc.error(c, message));
                }
                ("composite" | "flexcomp" | "replicate" | "attach", _) => {
                    let message =
                        format!("<{}>: not supported; expand it into bodies (MuJoCo's saved XML does)", c.name);
                    return Err(doc.error(c, message));
                }
                ("geom" | "site" | "body" | "camera" | "light" | "plugin", _) => {}
                (other, _) => {
                    let message = format!("<{other}> in <{}>: not an element MJCF allows here", node.name);
                    return Err(doc.error(c, message));
                }
            }
        }
        Ok(())
    }

    /// A `<freejoint>` (or `<joint type="free">`) `joint` of `body` at
    /// `pose`: the floating base, its six joints the first of the model;
    /// the index of the last, which carries the body. MuJoCo allows one only
    /// on a body of the world, alone in it; trident one in the model, before
    /// every other joint (its coordinates come first in q).
    fn free_joint(
        &mut self,
        body: &Node,
        joint: &Node,
        pose: &Se3,
        parent: Option<JointId>,
        holder: usize,
        name: &str,
    ) -> Result<JointId, MjcfError> {
        let doc = self.doc;
        let label = format!("<body name=\"{name}\"> {}", joint.label());
        let refuse = |why: &str| Err(doc.error(joint, format!("{label}: {why}")));
        if parent.is_some() || holder != 0 {
            return refuse("a free joint belongs to a body of the world (as MuJoCo requires)");
        }
        if body.children.iter().filter(|c| c.name == "joint" || c.name == "freejoint").count() > 1 {
            return refuse("a free joint is its body's only joint (as MuJoCo requires)");
        }
        if self.floating.is_some() {
            return refuse("a second free joint; trident's model has one floating base");
        }
        if !self.joints.is_empty() {
            return refuse("the free body must come before every other joint's body: its coordinates are q's first");
        }
        let prefix = joint.attribute("name").unwrap_or(name);
        let frame = Se3::from_translation(pose.translation);
        let base = FloatingBase::new(prefix, frame, Inertia::zero(), self.velocity, self.velocity);
        for def in base.joints() {
            self.joints.push(def);
            self.parts.push(Vec::new());
            self.joint_at.push((joint.file, joint.line));
        }
        self.note(
            joint,
            format!(
                "{label}: the base floats; q begins with six coordinates, x, y, z from where the body is written and \
                 yaw, pitch, roll of its turn from the orientation written (R_z R_y R_x, world axes), where qpos has \
                 seven (position, quaternion)"
            ),
        );
        self.floating = Some(base);
        Ok(JointId::new(5))
    }

    /// A `<joint>` of the body `body` at `pose`, mounted on `parent`: its
    /// index, and the motion (in space) from the pose as written, at the
    /// joint's `ref`, to the one at 0.
    fn joint(
        &mut self,
        node: &Node,
        inherited: &str,
        pose: &Se3,
        parent: Option<JointId>,
        body: &str,
    ) -> Result<(JointId, Se3), MjcfError> {
        let doc = self.doc;
        let class = doc.class_of(node, inherited)?;
        let id = self.joints.len();
        let label = node.label();
        let type_value = doc.value(node, class, "type");
        let kind = match type_value.as_ref().map_or("hinge", |v| v.text) {
            "hinge" => JointKind::Revolute,
            "slide" => JointKind::Prismatic,
            "ball" => {
                let v = type_value.expect("written");
                let message = format!(
                    "<body name=\"{body}\"> {label} type=\"ball\": ball joints are not supported (trident's joints \
                     have one degree of freedom)"
                );
                return Err(doc.error_at(v.file, v.line, message));
            }
            other => {
                let v = type_value.expect("written");
                let message =
                    format!("{label} type=\"{other}\": unknown joint type; MuJoCo's are free, ball, slide, hinge");
                return Err(doc.error_at(v.file, v.line, message));
            }
        };
        if id >= self.limits.joints {
            let message = format!("{label}: more than the {} joints a model may have", self.limits.joints);
            return Err(doc.error(node, message));
        }
        let name = node.attribute("name").map_or_else(|| format!("joint{id}"), str::to_string);
        let axis = vector(doc, node, class, "axis", Vector3::z())?;
        if axis.norm() < 1e-12 {
            return Err(doc.error(node, format!("{label}: zero axis")));
        }
        let point = vector(doc, node, class, "pos", Vector3::zeros())?;
        let reference = number(doc, node, class, "ref", 0.0)?;
        let armature = number(doc, node, class, "armature", 0.0)?;
        if armature < 0.0 {
            return Err(doc.error(node, format!("{label}: armature must be non-negative, got {armature}")));
        }
        let range = numbers(doc, node, class, "range", 2)?;
        let limited_value = doc.value(node, class, "limited");
        let limited = match limited_value.as_ref().map_or("auto", |v| v.text) {
            "auto" if doc.compiler.autolimits => range.is_some(),
            "auto" if range.is_some() => {
                let message = format!(
                    "{label}: has `range` but not `limited`; set <compiler autolimits=\"true\">, give `limited`, or remove `range` (MuJoCo refuses it too)"
                );
                return Err(doc.error(node, message));
            }
            "auto" => false,
            other => boolean(other).ok_or_else(|| {
                let v = limited_value.as_ref().expect("written");
                doc.error_at(v.file, v.line, format!("{label} limited=\"{other}\": expected `true`, `false` or `auto`"))
            })?,
        };
        let (lower, upper) = if limited {
            let r = range.unwrap_or_else(|| vec![0.0, 0.0]);
            let (lo, hi) = match kind {
                JointKind::Revolute => (doc.compiler.radians(r[0]), doc.compiler.radians(r[1])),
                JointKind::Prismatic => (r[0], r[1]),
            };
            if lo >= hi {
                let message = format!("{label}: a limited joint needs range[0] < range[1], got {} {}", r[0], r[1]);
                return Err(doc.error(node, message));
            }
            (lo, hi)
        } else {
            (f64::NEG_INFINITY, f64::INFINITY)
        };
        let (axis, point) = (pose.rotation * axis.normalize(), pose.transform_point(&point));
        let reference = match kind {
            JointKind::Revolute => doc.compiler.radians(reference),
            JointKind::Prismatic => reference,
        };
        self.joints.push(JointDef {
            name,
            kind,
            parent: parent.map(|p| self.joints[p.index()].name.clone()),
            screw: Screw::Axis { axis, point },
            limits: Limits { lower, upper, velocity: self.velocity, acceleration: None },
            inertia: Inertia::zero(),
            armature,
        });
        self.parts.push(Vec::new());
        self.joint_at.push((node.file, node.line));
        // No followers: the builder's order is the model's.
        Ok((JointId::new(id), Se3::exp_joint(&kind.unit_twist(&axis, &point), -reference)))
    }

    /// The model and the rest, once every body is read.
    fn finish(mut self, file: &str, options: &MjcfOptions) -> Result<MjcfRobot, MjcfError> {
        let doc = self.doc;
        let gravity = match options.gravity {
            Some(g) => g,
            None => {
                let mut g = Vector3::new(0.0, 0.0, -9.81);
                let mut on = true;
                for o in doc.root.all("option") {
                    g = vector(doc, o, "main", "gravity", g)?;
                    // <flag gravity="disable"> turns it off.
                    on &= !o.all("flag").any(|f| f.attribute("gravity") == Some("disable"));
                }
                if on {
                    g
                } else {
                    Vector3::zeros()
                }
            }
        };
        let name = doc.root.attribute("model").unwrap_or("MuJoCo Model").to_string();
        let mut builder = ModelBuilder::new(name).gravity(gravity);
        // A free joint's six come from the floating base, with its body's inertia.
        let mut first = 0;
        if let Some(mut base) = self.floating.take() {
            if !self.parts[5].is_empty() {
                base.inertia = combined(&self.parts[5]);
            }
            builder = builder.floating_base(base);
            first = 6;
        }
        for (j, mut def) in self.joints.iter().cloned().enumerate().skip(first) {
            if !self.parts[j].is_empty() {
                def.inertia = combined(&self.parts[j]);
            }
            builder = builder.joint(def);
        }
        let frames: Vec<usize> = match &options.frames {
            None => (0..self.frames.len()).collect(),
            Some(names) => {
                let mut out: Vec<usize> = Vec::with_capacity(names.len());
                for n in names {
                    let Some(k) = self.frames.iter().position(|f| &f.name == n) else {
                        let known = self.frames.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", ");
                        let message = format!("unknown body or site `{n}`; they are {known}");
                        return Err(MjcfError::Option { file: file.into(), option: "frames", message });
                    };
                    if out.contains(&k) {
                        return Err(MjcfError::Option {
                            file: file.into(),
                            option: "frames",
                            message: format!("`{n}` is listed twice"),
                        });
                    }
                    out.push(k);
                }
                out
            }
        };
        if frames.len() > self.limits.frames {
            let (f, l) = self.frame_at[frames[self.limits.frames]];
            let message = format!(
                "{} bodies and sites, more than the {} frames a model may have",
                frames.len(),
                self.limits.frames
            );
            return Err(doc.error_at(f, l, message));
        }
        for &k in &frames {
            builder = builder.frame(self.frames[k].clone());
        }
        let model = builder.build().map_err(|e| {
            let at = match (e.joint(), e.frame()) {
                (Some(name), _) => self.joints.iter().position(|j| j.name == name).map(|j| self.joint_at[j]),
                // A repeated name is the fault of its second use.
                (_, Some(name)) => {
                    let uses: Vec<usize> =
                        self.frames.iter().enumerate().filter(|(_, f)| f.name == name).map(|(k, _)| k).collect();
                    uses.get(usize::from(uses.len() > 1)).map(|&k| self.frame_at[k])
                }
                _ => None,
            };
            let (f, l) = at.unwrap_or((0, doc.root.line));
            let message = match &e {
                ModelError::Empty => "the model has no hinge or slide joint".to_string(),
                ModelError::DuplicateFrame { frame } => {
                    format!("`{frame}` names two bodies or sites; trident's frames share one namespace, rename one")
                }
                _ => e.to_string(),
            };
            doc.error_at(f, l, message)
        })?;

        let collision = self.collision_model()?;
        // A chain ends at the body its last joint moves (a joint before
        // another in the same body is named after itself).
        let ends: Vec<String> = model
            .joint_ids()
            .map(|j| {
                let body = self.bodies.iter().find(|b| b.joint == Some(j));
                body.map_or_else(|| model.joint(j).name.clone(), |b| b.name.clone())
            })
            .collect();
        let branches = branches(&model, &ends);
        self.notes.extend(collision.skipped.iter().cloned());
        Ok(MjcfRobot { model, bodies: self.bodies, sites: self.sites, branches, collision, notes: self.notes })
    }

    /// The collision geoms as bodies and the pairs never watched.
    fn collision_model(&self) -> Result<CollisionModel, MjcfError> {
        let doc = self.doc;
        let mut out = CollisionModel::default();
        let mut per_body: HashMap<usize, usize> = HashMap::new();
        for g in &self.geoms {
            if g.geom.shape(&g.holder).is_some() {
                *per_body.entry(g.body).or_default() += 1;
            }
        }
        // Per watched body: its MuJoCo body and its geom's bits.
        let mut owners: Vec<(usize, i64, i64)> = Vec::new();
        let mut counts: HashMap<usize, usize> = HashMap::new();
        for g in &self.geoms {
            let Some(shape) = g.geom.shape(&g.holder) else {
                let what = match &g.geom.mesh {
                    Some(mesh) => format!("mesh `{mesh}`"),
                    None => g.geom.type_name.clone(),
                };
                let reason = match &g.geom.mesh {
                    Some(_) => "meshes are not loaded".to_string(),
                    None => format!("trident has no {} primitive", g.geom.type_name),
                };
                out.skipped.push(format!(
                    "{}:{}: body `{}`: collision geom {} ({what}) skipped ({reason}; give the body a primitive geom to watch it)",
                    doc.files[g.file], g.line, self.bodies[g.body].name, g.label
                ));
                continue;
            };
            let body = &self.bodies[g.body].name;
            let k = counts.entry(g.body).or_default();
            let name = if per_body[&g.body] > 1 { format!("{body}[{k}]") } else { body.clone() };
            *k += 1;
            if out.bodies.iter().any(|b| b.name == name) {
                let message = format!(
                    "body `{body}`: its collision body would be named `{name}`, as another's; rename one of the bodies"
                );
                return Err(doc.error_at(g.file, g.line, message));
            }
            out.bodies.push(Body { name, joint: g.joint, shape });
            owners.push((g.body, g.geom.contype, g.geom.conaffinity));
        }
        if out.bodies.len() > self.limits.bodies {
            let message = format!(
                "{} collision geoms, more than the {} bodies a problem may have",
                out.bodies.len(),
                self.limits.bodies
            );
            return Err(MjcfError::Invalid { file: doc.files[0].clone(), line: doc.root.line, column: None, message });
        }
        let mut excluded: BTreeSet<(usize, usize)> = BTreeSet::new();
        for contact in doc.root.all("contact") {
            for e in contact.all("exclude") {
                let mut ends = [0; 2];
                for (k, key) in ["body1", "body2"].iter().enumerate() {
                    let Some(name) = e.attribute(key) else {
                        return Err(doc.error(e, format!("<exclude> needs `{key}`")));
                    };
                    ends[k] = self
                        .bodies
                        .iter()
                        .position(|b| b.name == name)
                        .ok_or_else(|| doc.error(e, format!("<exclude> {key}=\"{name}\": no such body")))?;
                }
                excluded.insert((ends[0].min(ends[1]), ends[0].max(ends[1])));
            }
        }
        let joint_of = |b: usize| self.bodies[b].joint;
        let mut ignored = Vec::new();
        for x in 0..out.bodies.len() {
            for y in x + 1..out.bodies.len() {
                let ((bx, tx, ax), (by, ty, ay)) = (owners[x], owners[y]);
                let (jx, jy) = (joint_of(bx), joint_of(by));
                // A body and its parent body, whatever joints lie between them.
                // The world is no one's parent here: MuJoCo filters a body against
                // its parent only when neither is welded to the world.
                let adjacent =
                    jx.is_some() && jy.is_some() && (self.parent_joint[bx] == jy || self.parent_joint[by] == jx);
                let bits = tx & ay != 0 || ty & ax != 0;
                let exclude = excluded.contains(&(bx.min(by), bx.max(by)));
                if jx != jy && (adjacent || !bits || exclude) {
                    ignored.push((out.bodies[x].name.clone(), out.bodies[y].name.clone()));
                }
            }
        }
        out.ignored = ignored;
        Ok(out)
    }
}

/// An `<inertial>` in the world frame, its body at `body`.
fn inertial(doc: &Document, node: &Node, body: &Se3) -> Result<Inertia, MjcfError> {
    let label = "<inertial>";
    let Some(mass) = numbers(doc, node, "main", "mass", 1)?.map(|v| v[0]) else {
        return Err(doc.error(node, format!("{label} needs a `mass`")));
    };
    if mass < 0.0 {
        return Err(doc.error(node, format!("{label} mass=\"{mass}\": must be ≥ 0")));
    }
    if node.attribute("pos").is_none() {
        return Err(doc.error(node, format!("{label} needs a `pos` (MuJoCo requires it)")));
    }
    let local = local_pose(doc, node, "main")?;
    let tensor = match (numbers(doc, node, "main", "diaginertia", 3)?, numbers(doc, node, "main", "fullinertia", 6)?) {
        (Some(d), None) => Matrix3::from_diagonal(&Vector3::new(d[0], d[1], d[2])),
        (None, Some(f)) => {
            if ["quat", "axisangle", "euler", "xyaxes", "zaxis"].iter().any(|k| node.attribute(k).is_some()) {
                return Err(doc.error(node, format!("{label}: give `fullinertia` or an orientation, not both")));
            }
            Inertia::tensor(f.try_into().expect("`numbers` read six"))
        }
        (Some(_), Some(_)) => {
            return Err(doc.error(node, format!("{label}: give `diaginertia` or `fullinertia`, not both")))
        }
        (None, None) => return Err(doc.error(node, format!("{label} needs `diaginertia` or `fullinertia`"))),
    };
    let frame = *body * local;
    let r = frame.rotation;
    let rotational = r * tensor * r.transpose();
    Ok(Inertia { mass, com: frame.translation, rotational: (rotational + rotational.transpose()) * 0.5 })
}
