//! URDF import: any tree-structured URDF robot as a trident [`Model`].
//!
//! urdf-rs reads the XML; this module turns its links and joints into the
//! model's space-frame twists, frames and inertias at the zero
//! configuration, where the root link's frame is the space frame.
//!
//! - **Joints.** Revolute and continuous joints become revolute twists (a
//!   continuous joint has no position limits), prismatic joints prismatic
//!   twists, each through the origin of its child link, along its `<axis>`
//!   (normalised). `<limit>` gives the position limits, the velocity limit
//!   (required: trident bounds every joint's speed) and, from URDF 1.2, the
//!   acceleration limit; effort, `<dynamics>`, `<calibration>` and
//!   `<safety_controller>` are not used.
//! - **Fixed joints are merged.** A link fixed to another moves with the
//!   nearest moving joint above it (or with the base); its inertia is added to
//!   that joint's body and it stays a frame under its own name. The inertia
//!   of the root link and of links fixed to it is not used, unless the base
//!   floats ([`UrdfOptions::floating_base`]).
//! - **Frames.** Every link is a frame, on the joint that moves it, unless
//!   [`UrdfOptions::frames`] lists the links to keep.
//! - **Joint order.** By default depth first from the root link, a link's
//!   child joints taken in the order the file writes them; or the order of
//!   [`UrdfOptions::joint_order`], which must list each parent before its
//!   children.
//! - **Mimic joints** are coupled by default, as pinocchio's
//!   `buildModelFromUrdf(path, mimic=True)` couples them: a follower has no
//!   coordinate of its own, θ = multiplier · θ_leader + offset, so q holds
//!   only the independent joints; the follower's twist enters its leader's
//!   Jacobian column times the multiplier, the dynamics are those of the
//!   reduced coordinates, and the follower's position, velocity and
//!   acceleration limits bound its leader (divided by the multiplier, its
//!   sign and offset applied), intersected with the leader's own; effort is
//!   not used. A follower of a follower follows the first leader through the
//!   composed map; multiplier 0 holds the follower at its offset, which must
//!   be within its limits. [`MimicMode::Independent`] keeps followers as
//!   joints of their own (pinocchio's default). [`UrdfRobot::mimics`] lists
//!   the couplings either way. Refused at the follower's line: a leader
//!   that is not a moving joint, a cycle of mimics, a non-finite
//!   multiplier or offset, limits that leave the leader no position.
//! - **Collision shapes.** Each `<collision>` sphere, box, cylinder and
//!   capsule, placed by its `<origin>` in its link's frame, is kept in
//!   [`UrdfLink::collisions`] in the space frame at the zero configuration;
//!   a cylinder as the capsule of the same radius whose axis segment is the
//!   cylinder's full length (it contains the cylinder). A mesh is kept by
//!   file name, not loaded.
//! - `<gazebo>`, `<transmission>`, `<sensor>` and unknown elements are
//!   ignored; mesh file names are kept in [`UrdfLink::meshes`], not loaded.
//! - **Refused**, in one line naming the file and the line of the element
//!   at fault: floating, planar and spherical joints, a link with two
//!   parents, a joint whose parent or child link is missing, a zero or
//!   non-finite axis or origin, a missing velocity limit, more than one root
//!   link, a cycle, a repeated name, more joints than [`InputLimits::joints`],
//!   malformed XML (with its column), and whatever urdf-rs refuses (placed
//!   by the outline reader (`urdf_outline.rs`) where urdf-rs gives no position).

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use urdf_rs::{Geometry, JointType};

use super::input::{read_text, InputLimits};
use super::urdf_outline::Outline;
use super::Branch;
use crate::geometry::Shape;
use crate::math::{so3, Se3};
use crate::model::{
    check_inertia, FloatingBase, FrameDef, Inertia, JointDef, JointId, JointKind, Limits, MimicDef, Model,
    ModelBuilder, ModelError, Screw,
};

/// How a URDF becomes a model. The default: every link a frame, depth-first
/// joint order, no gravity.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UrdfOptions {
    /// The moving joints in q order, each once, every parent before its
    /// children. `None`: depth first from the root link.
    pub joint_order: Option<Vec<String>>,
    /// The links to keep as frames, in this order. `None`: every link, depth
    /// first from the root.
    pub frames: Option<Vec<String>>,
    /// Gravity in the root link's frame (m/s²). URDF does not say; zero, as
    /// for every trident model, unless given.
    pub gravity: Vector3<f64>,
    /// What `<mimic>` does; coupled by default.
    pub mimic: MimicMode,
    /// `Some`: the root link floats, its pose six coordinates before every
    /// joint ([`FloatingBase`], named after the root link, in the root
    /// link's frame at zero), carrying the inertia of the root link and of
    /// the links fixed to it, as pinocchio's `JointModelFreeFlyer` root.
    /// `None`, the default: the root link is fixed.
    pub floating_base: Option<FloatingOptions>,
}

/// A floating base's speed limits, and a body it carries besides the root
/// link. Default: 1 m/s and 1 rad/s, no body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloatingOptions {
    /// Of x, y and z, each (m/s); finite and positive.
    pub linear: f64,
    /// Of the yaw, pitch and roll rates, each (rad/s); finite and positive.
    pub angular: f64,
    /// Added to the root link's inertia, in its frame at zero: for a URDF
    /// whose root link is massless (a fixed base's usual "base" or
    /// "world"), the body that floats. A massless base leaves motions
    /// that cost nothing (the base moving one way, the first joint the
    /// other), which no kinetic-energy objective can settle.
    pub body: Inertia,
}

impl Default for FloatingOptions {
    fn default() -> Self {
        Self { linear: 1.0, angular: 1.0, body: Inertia::zero() }
    }
}

/// What a URDF's `<mimic>` elements do to the model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MimicMode {
    /// A follower moves with its leader and has no coordinate of its own
    /// (pinocchio's `mimic=True`).
    #[default]
    Coupled,
    /// A follower is a joint of its own, the `<mimic>` only reported
    /// (pinocchio's default).
    Independent,
}

impl MimicMode {
    /// `"coupled"` or `"independent"`, as written in problem files.
    pub fn as_str(self) -> &'static str {
        match self {
            MimicMode::Coupled => "coupled",
            MimicMode::Independent => "independent",
        }
    }
}

/// A URDF robot as a model, with what the model itself does not keep.
#[derive(Clone, Debug)]
pub struct UrdfRobot {
    /// The moving joints (fixed joints merged into their parent link) and a
    /// frame per kept link.
    pub model: Model,
    /// Every link, depth first from the root.
    pub links: Vec<UrdfLink>,
    /// Chains of joints between branch points, each named after the link at
    /// its end.
    pub branches: Vec<Branch>,
    /// The `<mimic>` couplings as the URDF declares them (each to its own
    /// leader, before chains are composed); coupled followers are the
    /// model's joints from `nq()` on.
    pub mimics: Vec<Mimic>,
}

/// A URDF link: where it is and what rides on it.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfLink {
    /// Its `name`.
    pub name: String,
    /// The joint that moves the link; `None` for the base.
    pub joint: Option<JointId>,
    /// Pose in the space frame at the zero configuration.
    pub pose0: Se3,
    /// No joint hangs from the link.
    pub leaf: bool,
    /// File names of its visual and collision meshes, as written; not loaded.
    pub meshes: Vec<String>,
    /// Its `<collision>` elements, in file order.
    pub collisions: Vec<UrdfCollision>,
}

/// One `<collision>` element of a link.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfCollision {
    /// The line of the `<collision>` element.
    pub line: usize,
    /// What it holds.
    pub geometry: CollisionGeometry,
}

/// The geometry of a `<collision>`.
#[derive(Clone, Debug, PartialEq)]
pub enum CollisionGeometry {
    /// A sphere, box, cylinder (as the capsule around it) or capsule, in the
    /// space frame at the zero configuration.
    Primitive(Shape),
    /// A mesh, by file name as written: not loaded.
    Mesh(String),
}

/// A joint the URDF declares as following `leader`:
/// θ = multiplier · θ_leader + offset. Coupled, `joint` is a follower of the
/// model (see [`crate::model::Model::coordinate`]); independent, a variable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mimic {
    /// The following joint.
    pub joint: JointId,
    /// The joint it follows.
    pub leader: JointId,
    /// `multiplier` (default 1).
    pub multiplier: f64,
    /// `offset` (rad or m, default 0).
    pub offset: f64,
}

/// A URDF that could not be imported.
pub type UrdfError = super::description::DescriptionError;

/// Reads and imports a URDF file within the default [`InputLimits`].
pub fn load_urdf(path: impl AsRef<Path>, options: &UrdfOptions) -> Result<UrdfRobot, UrdfError> {
    load_urdf_with(path, options, &InputLimits::default())
}

/// [`load_urdf`] within `limits`: a regular file of at most
/// `limits.file_bytes`, with at most `limits.joints` moving joints.
pub fn load_urdf_with(
    path: impl AsRef<Path>,
    options: &UrdfOptions,
    limits: &InputLimits,
) -> Result<UrdfRobot, UrdfError> {
    let path = path.as_ref();
    let src = read_text(path, limits.file_bytes)
        .map_err(|source| UrdfError::Io { file: path.display().to_string(), source })?;
    parse_urdf_with(&src, path, options, limits)
}

/// Imports a URDF's text; `path` names it in errors.
pub fn parse_urdf(src: &str, path: &Path, options: &UrdfOptions) -> Result<UrdfRobot, UrdfError> {
    parse_urdf_with(src, path, options, &InputLimits::default())
}

/// [`parse_urdf`] with at most `limits.joints` moving joints.
pub fn parse_urdf_with(
    src: &str,
    path: &Path,
    options: &UrdfOptions,
    limits: &InputLimits,
) -> Result<UrdfRobot, UrdfError> {
    let file = path.display().to_string();
    // First the outline, which refuses malformed XML with its place (and
    // nesting too deep for urdf-rs to read) before urdf-rs reads it.
    let outline = Outline::parse(src).map_err(|e| {
        let message = format!("malformed URDF: {}", e.message);
        let xml_rs = UrdfError::Invalid { file: file.clone(), line: e.line, column: Some(e.column), message };
        // urdf-rs's XML reader words some syntax errors better; take its
        // message when it places one.
        if e.too_large {
            return xml_rs;
        }
        match urdf_rs::read_from_string(src) {
            Err(other) if other.to_string().starts_with("Parse error") => {
                let at = Source { file: file.clone(), outline: Outline::empty() };
                at.urdf_rs(&other.to_string())
            }
            _ => xml_rs,
        }
    })?;
    let at = Source { file, outline };
    let robot = urdf_rs::read_from_string(src).map_err(|e| at.urdf_rs(&e.to_string()))?;
    let tree = Tree::new(&at, &robot, limits)?;
    tree.import(&at, options, limits)
}

/// The URDF's outline, to place errors by line.
struct Source {
    file: String,
    outline: Outline,
}

impl Source {
    /// An error about `<tag name="name">`, at its line (the robot's when it
    /// cannot be found).
    fn error(&self, tag: &str, name: &str, message: String) -> UrdfError {
        let line = self.outline.top(tag, name).map_or_else(|| self.outline.root_line(), |e| e.line);
        UrdfError::Invalid { file: self.file.clone(), line, column: None, message }
    }

    /// An error about the robot as a whole, at its `<robot>` line.
    fn whole(&self, message: String) -> UrdfError {
        UrdfError::Invalid { file: self.file.clone(), line: self.outline.root_line(), column: None, message }
    }

    fn option(&self, option: &'static str, message: String) -> UrdfError {
        UrdfError::Option { file: self.file.clone(), option, message }
    }

    /// urdf-rs's refusal of a well-formed document, in one line, at the
    /// line and column its XML parser reports ("Parse error; Line: 3,
    /// Column: 7, Reason: ...") or else at the element it is about.
    fn urdf_rs(&self, text: &str) -> UrdfError {
        let number = |key: &str| -> Option<usize> {
            let rest = &text[text.find(key)? + key.len()..];
            rest.trim_start().split(|c: char| !c.is_ascii_digit()).next()?.parse().ok()
        };
        let (line, column) = match (number("Line:"), number("Column:")) {
            (Some(line), column) if text.starts_with("Parse error") => (line, column),
            _ => (self.outline.locate(text), None),
        };
        let reason = text.find("Reason:").map_or(text, |i| text[i + "Reason:".len()..].trim());
        // serde's wording for a field urdf-rs's types require.
        let reason = reason.strip_prefix("custom: ").unwrap_or(reason);
        let message = format!("malformed URDF: {}", in_words(reason));
        UrdfError::Invalid { file: self.file.clone(), line, column, message }
    }
}

/// urdf-rs's wording on one line, and its reader's internal wording for an
/// element that ends where another was expected put plainly.
fn in_words(reason: &str) -> String {
    let ended = reason.split_once("found EndElement(").and_then(|(_, rest)| rest.split_once(')')).map(|(tag, _)| tag);
    match ended {
        Some("geometry") => {
            "<geometry> is empty: it needs one of <box>, <cylinder>, <capsule>, <sphere> or <mesh>".into()
        }
        Some(tag) if reason.starts_with("Expected token") => {
            format!("<{tag}> ends where an element or a value was expected")
        }
        _ => reason.split_whitespace().collect::<Vec<_>>().join(" "),
    }
}

/// The link tree of a URDF, checked: one root, one parent per link, every
/// joint between known links, no cycle.
struct Tree<'a> {
    robot: &'a urdf_rs::Robot,
    /// Per link: the joint it hangs from (index into `robot.joints`).
    parent: Vec<Option<usize>>,
    /// Per link: the joints that hang from it, in file order.
    children: Vec<Vec<usize>>,
    /// Per joint: its parent and child link.
    ends: Vec<(usize, usize)>,
    /// The links depth first from the root.
    order: Vec<usize>,
}

impl<'a> Tree<'a> {
    fn new(at: &Source, robot: &'a urdf_rs::Robot, limits: &InputLimits) -> Result<Self, UrdfError> {
        if let Some(past) = robot.links.get(limits.frames) {
            let message =
                format!("{} links, more than the {} frames a model may have", robot.links.len(), limits.frames);
            return Err(at.error("link", &past.name, format!("link `{}`: {message}", past.name)));
        }
        let mut index: HashMap<&str, usize> = HashMap::new();
        for (i, link) in robot.links.iter().enumerate() {
            if index.insert(&link.name, i).is_some() {
                return Err(at.error("link", &link.name, format!("link `{}`: the name is used twice", link.name)));
            }
        }
        let known = || robot.links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>().join(", ");
        let mut parent: Vec<Option<usize>> = vec![None; robot.links.len()];
        let mut children = vec![Vec::new(); robot.links.len()];
        let mut ends = Vec::with_capacity(robot.joints.len());
        let mut names = std::collections::HashSet::new();
        for (j, joint) in robot.joints.iter().enumerate() {
            let fail = |message: String| at.error("joint", &joint.name, format!("joint `{}`: {message}", joint.name));
            if !names.insert(joint.name.as_str()) {
                return Err(fail("the name is used twice".into()));
            }
            let unsupported = match joint.joint_type {
                JointType::Floating => Some("floating"),
                JointType::Planar => Some("planar"),
                JointType::Spherical => Some("spherical"),
                JointType::Revolute | JointType::Continuous | JointType::Prismatic | JointType::Fixed => None,
            };
            if let Some(kind) = unsupported {
                let why = if kind == "floating" {
                    "a floating root link is `floating_base` in the problem file (UrdfOptions::floating_base), \
                     with the joint and the link above it left out"
                } else {
                    "trident's joints are revolute, continuous, prismatic or fixed"
                };
                return Err(fail(format!("{kind} joints are not supported ({why})")));
            }
            let link = |role: &str, name: &str| {
                index
                    .get(name)
                    .copied()
                    .ok_or_else(|| fail(format!("unknown {role} link `{name}`; links are {}", known())))
            };
            let (p, c) = (link("parent", &joint.parent.link)?, link("child", &joint.child.link)?);
            if let Some(other) = parent[c] {
                let other = &robot.joints[other].name;
                let name = &robot.links[c].name;
                return Err(fail(format!("link `{name}` has two parents, `{other}` and this one; a robot is a tree")));
            }
            parent[c] = Some(j);
            children[p].push(j);
            ends.push((p, c));
        }
        let roots: Vec<usize> = (0..robot.links.len()).filter(|&l| parent[l].is_none()).collect();
        let root = match roots[..] {
            [root] => root,
            [] if robot.links.is_empty() => return Err(at.whole("the robot has no links".into())),
            [] => {
                return Err(at.whole("no root link: every link hangs from a joint, so the joints form a cycle".into()))
            }
            [first, second, ..] => {
                let (a, b) = (&robot.links[first].name, &robot.links[second].name);
                let message =
                    format!("link `{b}` has no parent joint, and neither has `{a}`; a robot has one root link");
                return Err(at.error("link", b, message));
            }
        };
        // Depth first, children in file order: a stack popped from the end
        // takes them reversed.
        let mut order = Vec::with_capacity(robot.links.len());
        let mut reached = vec![false; robot.links.len()];
        let mut stack = vec![root];
        while let Some(l) = stack.pop() {
            order.push(l);
            reached[l] = true;
            stack.extend(children[l].iter().rev().map(|&j| ends[j].1));
        }
        if let Some(lost) = reached.iter().position(|r| !r) {
            let (name, root) = (&robot.links[lost].name, &robot.links[root].name);
            let message = format!("link `{name}` is not connected to the root link `{root}`; its joints form a cycle");
            return Err(at.error("link", name, message));
        }
        Ok(Self { robot, parent, children, ends, order })
    }

    fn import(&self, at: &Source, options: &UrdfOptions, input: &InputLimits) -> Result<UrdfRobot, UrdfError> {
        let robot = self.robot;
        let n_links = robot.links.len();
        // Per link: pose at zero and the moving joint (index into robot.joints) that carries it.
        let mut pose = vec![Se3::identity(); n_links];
        let mut owner: Vec<Option<usize>> = vec![None; n_links];
        let mut moving = Vec::new();
        for &l in &self.order[1..] {
            let j = self.parent[l].expect("every link but the root has a parent");
            let joint = &robot.joints[j];
            let (p, _) = self.ends[j];
            let origin = origin_pose(&joint.origin).ok_or_else(|| {
                at.error("joint", &joint.name, format!("joint `{}`: the origin has a non-finite value", joint.name))
            })?;
            pose[l] = pose[p] * origin;
            owner[l] = if joint.joint_type == JointType::Fixed {
                owner[p]
            } else {
                moving.push(j);
                Some(j)
            };
        }

        if let Some(&past) = moving.get(input.joints) {
            let message = format!("{} moving joints, more than the {} a model may have", moving.len(), input.joints);
            return Err(at.error(
                "joint",
                &robot.joints[past].name,
                format!("joint `{}`: {message}", robot.joints[past].name),
            ));
        }
        let order = match &options.joint_order {
            None => moving.clone(),
            Some(names) => self.requested_order(at, &moving, &owner, names)?,
        };
        let name_of = |j: usize| robot.joints[j].name.clone();

        // Each moving joint's body: its child link and every link fixed to
        // it; and, when it floats, the base's: the root link and those fixed to it.
        let mut bodies: HashMap<usize, Vec<Inertia>> = HashMap::new();
        let mut base = Vec::new();
        for &l in &self.order {
            match owner[l] {
                Some(j) => bodies.entry(j).or_default().push(link_inertia(at, &robot.links[l], &pose[l])?),
                None if options.floating_base.is_some() => base.push(link_inertia(at, &robot.links[l], &pose[l])?),
                None => {}
            }
        }

        if !options.gravity.iter().all(|g| g.is_finite()) {
            return Err(at.option("gravity", format!("{:?} has a non-finite value", options.gravity)));
        }
        let mut builder = ModelBuilder::new(robot.name.clone()).gravity(options.gravity);
        // What the base carries rides on a floating base's last joint.
        let mut carrier = None;
        if let Some(speed) = options.floating_base {
            for (field, value) in [("linear", speed.linear), ("angular", speed.angular)] {
                if !(value.is_finite() && value > 0.0) {
                    let message = format!("the {field} speed limit must be finite and positive, got {value}");
                    return Err(at.option("floating_base", message));
                }
            }
            let root = &robot.links[self.order[0]].name;
            check_inertia("floating_base", &speed.body).map_err(|e| match e {
                ModelError::BadInertia { reason, .. } => at.option("floating_base", format!("the body: {reason}")),
                other => at.option("floating_base", other.to_string()),
            })?;
            base.push(speed.body);
            let base = FloatingBase::new(root, Se3::identity(), combined(&base), speed.linear, speed.angular);
            carrier = Some(base.carrier());
            builder = builder.floating_base(base);
        }
        for &j in &order {
            let joint = &robot.joints[j];
            let c = self.ends[j].1;
            builder = builder.joint(JointDef {
                name: joint.name.clone(),
                kind: if joint.joint_type == JointType::Prismatic { JointKind::Prismatic } else { JointKind::Revolute },
                parent: owner[self.ends[j].0].map(name_of).or_else(|| carrier.clone()),
                screw: screw(at, joint, &pose[c])?,
                limits: limits(at, joint)?,
                inertia: combined(&bodies[&j]),
                // URDF has no drive inertia.
                armature: 0.0,
            });
        }
        let frames: Vec<usize> = match &options.frames {
            None => self.order.clone(),
            Some(names) => self.requested_frames(at, names)?,
        };
        for &l in &frames {
            let name = robot.links[l].name.clone();
            builder = builder.frame(FrameDef {
                name,
                joint: owner[l].map(name_of).or_else(|| carrier.clone()),
                pose0: pose[l],
            });
        }
        // The leaders first, checked here to place the error at the follower.
        let mut declared = Vec::new();
        for &j in &order {
            let Some(m) = &robot.joints[j].mimic else { continue };
            let Some(&leader) = order.iter().find(|&&k| robot.joints[k].name == m.joint) else {
                let name = &robot.joints[j].name;
                let message = format!(
                    "joint `{name}`: mimics `{}`, which is not a revolute, continuous or prismatic joint",
                    m.joint
                );
                return Err(at.error("joint", name, message));
            };
            declared.push((j, leader, m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0)));
        }
        if options.mimic == MimicMode::Coupled {
            for &(j, leader, multiplier, offset) in &declared {
                builder = builder.mimic(MimicDef { joint: name_of(j), leader: name_of(leader), multiplier, offset });
            }
        }
        let model = builder.build().map_err(|e| match (&e, e.joint()) {
            (ModelError::Empty, _) => at.whole("the robot has no revolute, continuous or prismatic joint".into()),
            (_, Some(joint)) => at.error("joint", joint, e.to_string()),
            _ => at.whole(e.to_string()),
        })?;

        // The model's index of URDF joint j: variables first, then followers.
        let position =
            |j: usize| model.tree_joint_id(&robot.joints[j].name).expect("every moving joint is in the model");
        let mimics = declared
            .iter()
            .map(|&(j, leader, multiplier, offset)| Mimic {
                joint: position(j),
                leader: position(leader),
                multiplier,
                offset,
            })
            .collect();
        // A floating base's last coordinate carries the base's links.
        let on_base = model.floating_base().map(|b| JointId::new(b.end - 1));
        let mut links = Vec::with_capacity(self.order.len());
        for &l in &self.order {
            links.push(UrdfLink {
                name: robot.links[l].name.clone(),
                joint: owner[l].map(position).or(on_base),
                pose0: pose[l],
                leaf: self.children[l].is_empty(),
                meshes: meshes(&robot.links[l]),
                collisions: collisions(at, &robot.links[l], &pose[l])?,
            });
        }
        let mut ends = vec![robot.links[self.order[0]].name.clone(); model.tree_joints().len()];
        for &j in &order {
            ends[position(j).index()] = robot.links[self.ends[j].1].name.clone();
        }
        let branches = branches(&model, &ends);
        Ok(UrdfRobot { model, links, branches, mimics })
    }

    /// The moving joints in the order `names` gives, checked.
    fn requested_order(
        &self,
        at: &Source,
        moving: &[usize],
        owner: &[Option<usize>],
        names: &[String],
    ) -> Result<Vec<usize>, UrdfError> {
        let joints = &self.robot.joints;
        let fail = |message: String| at.option("joint_order", message);
        let listed = || moving.iter().map(|&j| joints[j].name.as_str()).collect::<Vec<_>>().join(", ");
        let mut order: Vec<usize> = Vec::with_capacity(names.len());
        for name in names {
            let Some(j) = joints.iter().position(|k| &k.name == name) else {
                return Err(fail(format!("unknown joint `{name}`; the moving joints are {}", listed())));
            };
            if !moving.contains(&j) {
                return Err(fail(format!("`{name}` is a fixed joint; list only the moving joints: {}", listed())));
            }
            if order.contains(&j) {
                return Err(fail(format!("`{name}` is listed twice")));
            }
            order.push(j);
        }
        let missing: Vec<&str> =
            moving.iter().filter(|j| !order.contains(j)).map(|&j| joints[j].name.as_str()).collect();
        if !missing.is_empty() {
            return Err(fail(format!("misses {}; list every moving joint once", quoted(&missing))));
        }
        for (k, &j) in order.iter().enumerate() {
            if let Some(p) = owner[self.ends[j].0].filter(|p| !order[..k].contains(p)) {
                let (name, parent) = (&joints[j].name, &joints[p].name);
                return Err(fail(format!(
                    "`{name}` comes before `{parent}`, which carries it; trident needs every parent before its children"
                )));
            }
        }
        Ok(order)
    }

    /// The links named in `names`, checked.
    fn requested_frames(&self, at: &Source, names: &[String]) -> Result<Vec<usize>, UrdfError> {
        let links = &self.robot.links;
        let mut out: Vec<usize> = Vec::with_capacity(names.len());
        for name in names {
            let Some(l) = links.iter().position(|l| &l.name == name) else {
                let known = self.order.iter().map(|&l| links[l].name.as_str()).collect::<Vec<_>>().join(", ");
                return Err(at.option("frames", format!("unknown link `{name}`; links are {known}")));
            };
            if out.contains(&l) {
                return Err(at.option("frames", format!("`{name}` is listed twice")));
            }
            out.push(l);
        }
        Ok(out)
    }
}

fn quoted(names: &[&str]) -> String {
    names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
}

/// The transform of an `<origin xyz rpy>`: R = Rz(yaw) Ry(pitch) Rx(roll).
fn origin_pose(origin: &urdf_rs::Pose) -> Option<Se3> {
    let (xyz, rpy) = (Vector3::from(origin.xyz.0), Vector3::from(origin.rpy.0));
    if !xyz.iter().chain(rpy.iter()).all(|x| x.is_finite()) {
        return None;
    }
    Some(Se3::new(rotation_rpy(&rpy), xyz))
}

fn rotation_rpy(rpy: &Vector3<f64>) -> Matrix3<f64> {
    so3::exp(&(Vector3::z() * rpy.z)) * so3::exp(&(Vector3::y() * rpy.y)) * so3::exp(&(Vector3::x() * rpy.x))
}

/// The joint's axis, given in its child link's frame, in the space frame.
fn screw(at: &Source, joint: &urdf_rs::Joint, child: &Se3) -> Result<Screw, UrdfError> {
    let fail = |what: &str| at.error("joint", &joint.name, format!("joint `{}`: {what}", joint.name));
    let axis = Vector3::from(joint.axis.xyz.0);
    if !axis.iter().all(|x| x.is_finite()) {
        return Err(fail("the axis has a non-finite value"));
    }
    if axis.norm() < 1e-12 {
        return Err(fail("zero axis"));
    }
    Ok(Screw::Axis { axis: child.rotation * axis.normalize(), point: child.translation })
}

fn limits(at: &Source, joint: &urdf_rs::Joint) -> Result<Limits, UrdfError> {
    let l = &joint.limit;
    if !(l.velocity.is_finite() && l.velocity > 0.0) {
        let message = format!(
            "joint `{}`: needs a velocity limit, <limit velocity=\"...\">, finite and positive (got {}; \
             a missing one reads as 0 before URDF 1.2, as inf from 1.2); trident bounds every joint's speed",
            joint.name, l.velocity
        );
        return Err(at.error("joint", &joint.name, message));
    }
    let (lower, upper) =
        if joint.joint_type == JointType::Continuous { (f64::NEG_INFINITY, f64::INFINITY) } else { (l.lower, l.upper) };
    // URDF 1.2 reads a missing acceleration limit as infinite: none.
    let acceleration = l.acceleration.is_finite().then_some(l.acceleration);
    Ok(Limits { lower, upper, velocity: l.velocity, acceleration })
}

/// A link's `<inertial>` in the space frame at the zero configuration.
fn link_inertia(at: &Source, link: &urdf_rs::Link, pose: &Se3) -> Result<Inertia, UrdfError> {
    let fail = |what: String| at.error("link", &link.name, format!("link `{}`: {what}", link.name));
    let i = &link.inertial;
    let mass = i.mass.value;
    if !(mass.is_finite() && mass >= 0.0) {
        return Err(fail(format!("the mass must be finite and non-negative, got {mass}")));
    }
    let t = &i.inertia;
    let tensor = Matrix3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
    let origin = origin_pose(&i.origin).ok_or_else(|| fail("the inertial origin has a non-finite value".into()))?;
    if !tensor.iter().all(|x| x.is_finite()) {
        return Err(fail("the inertia tensor has a non-finite value".into()));
    }
    let frame = *pose * origin;
    let r = frame.rotation;
    let rotational = r * tensor * r.transpose();
    Ok(Inertia { mass, com: frame.translation, rotational: (rotational + rotational.transpose()) * 0.5 })
}

/// One rigid body from several: total mass, joint centre of mass, and the
/// rotational inertia about it (parallel-axis theorem).
pub(super) fn combined(parts: &[Inertia]) -> Inertia {
    let mass: f64 = parts.iter().map(|p| p.mass).sum();
    let com = if mass > 0.0 {
        parts.iter().map(|p| p.com * p.mass).sum::<Vector3<f64>>() / mass
    } else {
        parts.first().map_or_else(Vector3::zeros, |p| p.com)
    };
    let rotational = parts
        .iter()
        .map(|p| {
            let d = p.com - com;
            p.rotational + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * p.mass
        })
        .sum();
    Inertia { mass, com, rotational }
}

fn meshes(link: &urdf_rs::Link) -> Vec<String> {
    let visual = link.visual.iter().map(|v| &v.geometry);
    let collision = link.collision.iter().map(|c| &c.geometry);
    visual
        .chain(collision)
        .filter_map(|g| match g {
            Geometry::Mesh { filename, .. } => Some(filename.clone()),
            _ => None,
        })
        .collect()
}

/// A link's `<collision>` elements, placed by their origins on the link's
/// pose `link_pose` at zero; a cylinder becomes the capsule that contains it.
fn collisions(at: &Source, link: &urdf_rs::Link, link_pose: &Se3) -> Result<Vec<UrdfCollision>, UrdfError> {
    let element = at.outline.top("link", &link.name);
    let mut out = Vec::with_capacity(link.collision.len());
    for (k, c) in link.collision.iter().enumerate() {
        let line = element
            .and_then(|e| at.outline.child(e, "collision", k))
            .map_or_else(|| at.outline.root_line(), |e| e.line);
        let fail = |what: String| UrdfError::Invalid {
            file: at.file.clone(),
            line,
            column: None,
            message: format!("link `{}`: <collision> {}: {what}", link.name, k + 1),
        };
        let size = |what: &str, values: &[f64]| {
            if values.iter().all(|v| v.is_finite() && *v >= 0.0) {
                Ok(())
            } else {
                Err(fail(format!("the {what} must be finite and ≥ 0, got {values:?}")))
            }
        };
        let origin = origin_pose(&c.origin).ok_or_else(|| fail("the origin has a non-finite value".into()))?;
        let frame = *link_pose * origin;
        // A cylinder or capsule's axis is its frame's z, centred on its origin.
        let axis = |length: f64, radius: f64| Shape::Capsule {
            a: frame.transform_point(&Vector3::new(0.0, 0.0, -length / 2.0)),
            b: frame.transform_point(&Vector3::new(0.0, 0.0, length / 2.0)),
            radius,
        };
        let geometry = match &c.geometry {
            Geometry::Sphere { radius } => {
                size("sphere radius", &[*radius])?;
                CollisionGeometry::Primitive(Shape::Sphere { center: frame.translation, radius: *radius })
            }
            Geometry::Box { size: s } => {
                size("box size", &s.0)?;
                let half_extents = Vector3::from(s.0) / 2.0;
                CollisionGeometry::Primitive(Shape::Box { pose: frame, half_extents })
            }
            Geometry::Cylinder { radius, length } => {
                size("cylinder radius and length", &[*radius, *length])?;
                CollisionGeometry::Primitive(axis(*length, *radius))
            }
            Geometry::Capsule { radius, length } => {
                size("capsule radius and length", &[*radius, *length])?;
                CollisionGeometry::Primitive(axis(*length, *radius))
            }
            Geometry::Mesh { filename, .. } => CollisionGeometry::Mesh(filename.clone()),
        };
        out.push(UrdfCollision { line, geometry });
    }
    Ok(out)
}

/// The tree cut into chains: a joint continues its parent's chain when it is
/// the parent's only child. `ends[j]` names joint j's child link. A branch
/// lists variables: mimic followers are left out, and a chain of followers
/// only is no branch.
pub(super) fn branches(model: &Model, ends: &[String]) -> Vec<Branch> {
    let joints = model.tree_joints();
    let mut children = vec![0usize; joints.len()];
    for joint in joints {
        if let Some(p) = joint.parent {
            children[p.index()] += 1;
        }
    }
    let mut chains: Vec<Vec<JointId>> = Vec::new();
    for &j in model.tree_order() {
        let joint = model.joint(j);
        let chain = joint
            .parent
            .filter(|&p| children[p.index()] == 1)
            .and_then(|p| chains.iter_mut().find(|c| c.last() == Some(&p)));
        match chain {
            Some(chain) => chain.push(j),
            None => chains.push(vec![j]),
        }
    }
    chains
        .into_iter()
        .filter_map(|chain| {
            let name = ends[chain.last().expect("chains are not empty").index()].clone();
            let joints: Vec<JointId> = chain.into_iter().filter(|&j| j.index() < model.nq()).collect();
            (!joints.is_empty()).then_some(Branch { name, joints })
        })
        .collect()
}
