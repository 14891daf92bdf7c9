//! Problem files: TOML read with serde, unknown fields refused, and every
//! error located by file, line and field.
//!
//! The robot is written as branches, the way the seed paper describes it: a
//! branch is a chain of joints, each mounted on the previous one, the first on
//! the branch's `parent` joint (or on the base). A joint may name another
//! `parent` to describe a general tree. Joint order in the file is joint order
//! in q. See `problems/trinal16.toml` for every key.

pub mod collision;
mod description;
pub mod input;
pub mod mjcf;
pub mod resolver;
pub mod scenario;
pub mod srdf;
pub mod urdf;
mod urdf_outline;

use description::one_line;
pub use description::DescriptionError;
pub use input::InputLimits;

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Matrix4, Vector3};
use serde::Deserialize;
use thiserror::Error;
use toml::Spanned;

use crate::geometry::{Body, ClearanceSettings, LinkPairs, Shape, World};
use crate::math::{so3, Se3, Twist};
use crate::model::{
    FrameDef, FrameId, Inertia, JointDef, JointId, JointKind, Limits, MimicDef, Model, ModelBuilder, ModelError, Screw,
};
use crate::resolve::PoseTarget;
use crate::scenario::Scenario;
use collision::collision_model;
use input::read_text;
use resolver::{ResolverSpec, ResolverTable};
use scenario::ScenarioSpec;
use urdf::{load_urdf_with, FloatingOptions, MimicMode, UrdfError, UrdfOptions, UrdfRobot};

/// A problem file that could not be read, with its location.
#[derive(Debug, Error)]
pub enum ProblemError {
    /// The file (or one it includes) could not be read.
    #[error("{}: cannot read: {source}", one_line(file))]
    Io {
        /// The file, as named.
        file: String,
        /// Why it could not be read.
        source: std::io::Error,
    },
    /// A value is malformed or inconsistent: where, which field, and why.
    #[error("{}:{line}:{column}: {}: {}", one_line(file), one_line(field), one_line(message))]
    Invalid {
        /// The file, as named.
        file: String,
        /// 1-based line of the value (or of its table).
        line: usize,
        /// 1-based column.
        column: usize,
        /// The dotted path of the field, `robot.branch[0].joint[1].lower`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// The URDF the file names could not be imported.
    #[error(transparent)]
    Urdf(UrdfError),
    /// The MJCF the file names could not be imported.
    #[error(transparent)]
    Mjcf(mjcf::MjcfError),
}

/// A loaded problem: the model and the start of the task.
#[derive(Clone, Debug)]
pub struct Problem {
    /// The file it was read from.
    pub path: PathBuf,
    /// The robot, from the `[robot]` table or its URDF.
    pub model: Model,
    /// The branches as the file gives them, with their joints.
    pub branches: Vec<Branch>,
    /// The `[start]` table: the poses the task starts from.
    pub start: Start,
    /// The `[resolver]` table, if the file has one.
    pub resolver: Option<ResolverSpec>,
    /// Link capsules and obstacles, and the clearance dampers' settings.
    pub world: World,
    /// The `[scenario]`: timed targets per frame from their start poses.
    pub scenario: Option<Scenario>,
    /// The `[[compare]]` variants (empty: `trident compare` uses its defaults).
    pub compare: Vec<Variant>,
    /// The frames a report shows when none is named: every frame of a robot
    /// written in the file; of a URDF robot, the links no joint hangs from
    /// (or every link its `frames` lists).
    pub tips: Vec<FrameId>,
    /// `world.bodies[..robot_bodies]` are the robot's own (link capsules, a
    /// URDF's collision primitives), the rest obstacles.
    pub robot_bodies: usize,
    /// What the import left out, one line each, `file:line: ...`: a URDF's
    /// collision meshes.
    pub notes: Vec<String>,
}

/// A value of a problem file that is wrong: the field
/// (`resolver.level[1].tasks[0]`), what is wrong, and where the table it is
/// in is written, when that is narrower than the section's.
#[derive(Clone, Debug, PartialEq, Error)]
#[error("{field}: {message}")]
pub struct FieldError {
    /// The dotted path of the field.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
    /// The byte range of its table in the file, when narrower than the section.
    pub span: Option<Range<usize>>,
}

impl FieldError {
    /// The error of `field`, with `message`, located at `span` if given.
    pub fn new(field: impl Into<String>, message: impl Into<String>, span: Option<Range<usize>>) -> Self {
        Self { field: field.into(), message: message.into(), span }
    }
}

/// A named resolver configuration to compare.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    /// Its name in the comparison's table (and, as a slug, its run's folder).
    pub name: String,
    /// The resolver it plays the scenario with.
    pub resolver: ResolverSpec,
}

/// A named chain of joints, as written in the problem file.
#[derive(Clone, Debug, PartialEq)]
pub struct Branch {
    /// Its `name`.
    pub name: String,
    /// Its joints, in the file's order (the first on the branch's parent).
    pub joints: Vec<JointId>,
}

/// Where a task starts: target poses of some frames (position IK reaches
/// them) and an optional seed configuration for that IK.
#[derive(Clone, Debug, Default)]
pub struct Start {
    /// `seed`: the configuration the IK starts from (else zero).
    pub seed: Option<Vec<f64>>,
    /// `pose.FRAME`: each frame's start pose in the space frame.
    pub poses: Vec<(FrameId, Se3)>,
}

impl Start {
    /// The start poses as position-IK targets.
    pub fn pose_targets(&self) -> Vec<PoseTarget> {
        self.poses.iter().map(|&(frame, pose)| PoseTarget { frame, pose }).collect()
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ProblemSpec {
    /// Another problem file (relative to this one) whose robot, start,
    /// resolver, obstacles and scenario this one starts from.
    include: Option<Spanned<String>>,
    robot: Option<Spanned<RobotSpec>>,
    start: Option<StartSpec>,
    resolver: Option<Spanned<ResolverTable>>,
    #[serde(default)]
    obstacle: Vec<Spanned<ObstacleSpec>>,
    clearance: Option<Spanned<ClearanceSpec>>,
    scenario: Option<Spanned<ScenarioSpec>>,
    /// Resolver variants for `trident compare`.
    #[serde(default)]
    compare: Vec<Spanned<VariantSpec>>,
    /// Read by `experiment::Sweep`; a problem itself is one case.
    #[allow(dead_code)]
    sweep: Option<toml::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct VariantSpec {
    name: String,
    resolver: ResolverTable,
}

/// A fixed obstacle: one of `sphere`, `capsule` or `box`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleSpec {
    name: String,
    sphere: Option<SphereSpec>,
    capsule: Option<CapsuleSpec>,
    #[serde(rename = "box")]
    cuboid: Option<BoxSpec>,
}

#[derive(Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct SphereSpec {
    center: [f64; 3],
    radius: f64,
}

/// The points within `radius` of the segment a–b (space frame, at the zero
/// configuration for a link).
#[derive(Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct CapsuleSpec {
    a: [f64; 3],
    b: [f64; 3],
    radius: f64,
}

#[derive(Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
struct BoxSpec {
    center: [f64; 3],
    half_extents: [f64; 3],
    /// Rows of the box's orientation; identity when absent.
    rotation: Option<[[f64; 3]; 3]>,
}

/// The velocity dampers (see `ClearanceSettings`).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ClearanceSpec {
    influence: Option<f64>,
    safety: Option<f64>,
    speed: Option<f64>,
    max_dampers: Option<usize>,
}

/// A robot written out (`name`, `branch`, `frame`) or read from a URDF
/// (`urdf`, with optional `frames` and `joint_order`) or an MJCF (`mjcf`,
/// with optional `frames` and `velocity`).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotSpec {
    name: Option<String>,
    /// Zero when not given, but for an MJCF, whose `<option gravity>` it overrides.
    gravity: Option<[f64; 3]>,
    #[serde(default)]
    branch: Vec<Spanned<BranchSpec>>,
    #[serde(default)]
    frame: Vec<Spanned<FrameSpec>>,
    /// A URDF file, relative to this one.
    urdf: Option<String>,
    /// An MJCF file, relative to this one.
    mjcf: Option<String>,
    /// An MJCF's joints' velocity limit (rad/s or m/s); MJCF has none.
    velocity: Option<f64>,
    /// The URDF's links to keep as frames; default every link.
    frames: Option<Vec<String>>,
    /// The URDF's moving joints in q order; default depth first.
    joint_order: Option<Vec<String>>,
    /// Whether the URDF's `<collision>` primitives are bodies; default true.
    collision: Option<bool>,
    /// An SRDF, relative to this file, whose `disable_collisions` pairs are
    /// never watched.
    srdf: Option<String>,
    /// More pairs of the URDF's links never watched.
    disable_collisions: Option<Vec<[String; 2]>>,
    /// What the URDF's `<mimic>` elements do; default coupled.
    mimic: Option<MimicModeSpec>,
    /// The URDF's root link floats, with these speed limits.
    floating_base: Option<FloatingBaseSpec>,
}

/// `floating_base = { linear = .., angular = .., mass = .., com = [..],
/// inertia = [..] }`: the speed limits of the base's x, y, z (m/s) and of its
/// yaw, pitch and roll rates (rad/s), 1 by default; and a body added to the
/// root link's inertia, as a joint's (none by default).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FloatingBaseSpec {
    linear: Option<f64>,
    angular: Option<f64>,
    #[serde(default)]
    mass: f64,
    #[serde(default)]
    com: [f64; 3],
    /// [ixx, iyy, izz, ixy, ixz, iyz] about the centre of mass.
    #[serde(default)]
    inertia: [f64; 6],
}

#[derive(Deserialize)]
#[serde(rename_all = "lowercase")]
enum MimicModeSpec {
    Coupled,
    Independent,
}

/// A joint that follows another: θ = multiplier · θ_joint + offset.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MimicSpec {
    joint: String,
    #[serde(default = "unit")]
    multiplier: f64,
    #[serde(default)]
    offset: f64,
}

fn unit() -> f64 {
    1.0
}

/// A branch may be empty (`joint = []`): it mounts nothing, but its `parent`,
/// like any, must name a joint listed before it.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BranchSpec {
    name: String,
    parent: Option<String>,
    joint: Vec<Spanned<JointSpec>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JointSpec {
    name: String,
    kind: JointKind,
    parent: Option<String>,
    twist: Option<[f64; 6]>,
    axis: Option<[f64; 3]>,
    point: Option<[f64; 3]>,
    lower: f64,
    upper: f64,
    velocity: f64,
    acceleration: Option<f64>,
    #[serde(default)]
    mass: f64,
    #[serde(default)]
    com: [f64; 3],
    /// [ixx, iyy, izz, ixy, ixz, iyz] about the centre of mass.
    #[serde(default)]
    inertia: [f64; 6],
    /// The drive's inertia reflected to the joint.
    #[serde(default)]
    armature: f64,
    /// The link's collision capsule, for clearance.
    capsule: Option<CapsuleSpec>,
    /// Or its capsules, for a link that carries several branches and so
    /// must reach each of their first joints.
    #[serde(default)]
    capsules: Vec<CapsuleSpec>,
    /// The joint it follows, with no coordinate of its own.
    mimic: Option<MimicSpec>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FrameSpec {
    name: String,
    joint: Option<String>,
    position: [f64; 3],
    /// Rows of the rotation; identity when absent.
    rotation: Option<[[f64; 3]; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StartSpec {
    seed: Option<Spanned<Vec<f64>>>,
    #[serde(default)]
    pose: BTreeMap<String, Spanned<[[f64; 4]; 4]>>,
}

/// Reads and validates a problem file, or imports a URDF (a file named
/// `*.urdf`) with the default [`UrdfOptions`] or an MJCF (`*.xml`) with the
/// default [`mjcf::MjcfOptions`], within the default [`InputLimits`].
pub fn load_problem(path: impl AsRef<Path>) -> Result<Problem, ProblemError> {
    load_problem_with(path, &InputLimits::default())
}

/// [`load_problem`] within `limits`.
pub fn load_problem_with(path: impl AsRef<Path>, limits: &InputLimits) -> Result<Problem, ProblemError> {
    let path = path.as_ref();
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("urdf")) {
        return load_urdf_problem_with(path, &UrdfOptions::default(), limits);
    }
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("xml")) {
        return mjcf::load_mjcf_problem_with(path, &mjcf::MjcfOptions::default(), limits);
    }
    let src = read_problem_text(path, limits)?;
    parse_problem_with(&src, path, limits)
}

/// The text of the problem file at `path`, within `limits`.
pub(crate) fn read_problem_text(path: &Path, limits: &InputLimits) -> Result<String, ProblemError> {
    read_text(path, limits.file_bytes).map_err(|source| ProblemError::Io { file: path.display().to_string(), source })
}

/// A URDF as a problem: its robot, no start, resolver, obstacles or scenario.
pub fn load_urdf_problem(path: impl AsRef<Path>, options: &UrdfOptions) -> Result<Problem, ProblemError> {
    load_urdf_problem_with(path, options, &InputLimits::default())
}

/// [`load_urdf_problem`] within `limits`.
pub fn load_urdf_problem_with(
    path: impl AsRef<Path>,
    options: &UrdfOptions,
    limits: &InputLimits,
) -> Result<Problem, ProblemError> {
    let path = path.as_ref();
    let robot = load_urdf_with(path, options, limits).map_err(ProblemError::Urdf)?;
    let tips = urdf_tips(&robot, options);
    let file = path.display().to_string();
    let parts = urdf_bodies(&robot, &file, &[]).map_err(ProblemError::Urdf)?;
    if let Some(past) = parts.bodies.get(limits.bodies) {
        let message = format!(
            "{} collision primitives, more than the {} bodies a problem may have (the first past it is on `{}`)",
            parts.bodies.len(),
            limits.bodies,
            past.name
        );
        return Err(ProblemError::Urdf(UrdfError::Invalid { file, line: 1, column: None, message }));
    }
    Ok(parts.into_problem(path, robot.model, robot.branches, tips, Vec::new()))
}

/// The bodies a robot brings (link capsules of a written robot, a URDF's
/// collision primitives), how they pair, and what was left out.
#[derive(Default)]
pub(crate) struct RobotBodies {
    bodies: Vec<Body>,
    link_pairs: LinkPairs,
    ignored: Vec<(String, String)>,
    notes: Vec<String>,
}

impl RobotBodies {
    /// A robot file read as a problem: its robot among these bodies, with
    /// the import's `notes` before the bodies' own; no start, resolver,
    /// obstacles or scenario.
    pub(crate) fn into_problem(
        self,
        path: &Path,
        model: Model,
        branches: Vec<Branch>,
        tips: Vec<FrameId>,
        mut notes: Vec<String>,
    ) -> Problem {
        notes.extend(self.notes);
        let robot_bodies = self.bodies.len();
        let world =
            World { bodies: self.bodies, link_pairs: self.link_pairs, ignored: self.ignored, ..World::default() };
        Problem {
            path: path.to_path_buf(),
            model,
            branches,
            start: Start::default(),
            resolver: None,
            world,
            scenario: None,
            compare: Vec::new(),
            tips,
            robot_bodies,
            notes,
        }
    }
}

/// A URDF's collision model, every two links paired but the adjacent and
/// `disabled` ones.
fn urdf_bodies(robot: &UrdfRobot, file: &str, disabled: &[(String, String)]) -> Result<RobotBodies, UrdfError> {
    let c = collision_model(robot, file, disabled)?;
    Ok(RobotBodies { bodies: c.bodies, link_pairs: LinkPairs::AllLinks, ignored: c.ignored, notes: c.skipped })
}

/// Every frame when `frames` chose them, else the leaf links.
fn urdf_tips(robot: &UrdfRobot, options: &UrdfOptions) -> Vec<FrameId> {
    match options.frames {
        Some(_) => robot.model.frame_ids().collect(),
        None => robot.links.iter().filter(|l| l.leaf).filter_map(|l| robot.model.frame_id(&l.name)).collect(),
    }
}

/// Parses and validates a problem file's text; `path` names it in errors
/// and anchors relative includes.
pub fn parse_problem(src: &str, path: &Path) -> Result<Problem, ProblemError> {
    parse_problem_with(src, path, &InputLimits::default())
}

/// [`parse_problem`] within `limits`, which bound the includes and URDFs it
/// reads and the model, bodies and scenario it builds.
pub fn parse_problem_with(src: &str, path: &Path, limits: &InputLimits) -> Result<Problem, ProblemError> {
    parse_nested(src, path, 0, limits)
}

/// How deep includes may nest.
const MAX_INCLUDES: usize = 8;

pub(crate) type RobotParts = (Model, Vec<Branch>, RobotBodies, Vec<FrameId>);

fn parse_nested(src: &str, path: &Path, depth: usize, limits: &InputLimits) -> Result<Problem, ProblemError> {
    let at = Locator { file: path.display().to_string(), src };
    let spec: ProblemSpec = {
        let de = toml::Deserializer::parse(src).map_err(|e| at.toml(e, String::new()))?;
        serde_path_to_error::deserialize(de).map_err(|e| {
            // `toml::Spanned` shows in the path as a field the user never wrote.
            let field = e.path().to_string().replace(".$__serde_spanned_private_value", "");
            at.toml(e.into_inner(), field)
        })?
    };
    if let (Some(include), Some(_)) = (&spec.include, &spec.robot) {
        let msg = "give either a [robot] table or `include`, not both".to_string();
        return Err(at.error(&include.span(), "include".into(), msg));
    }
    let base = match &spec.include {
        Some(include) if depth >= MAX_INCLUDES => {
            let msg = format!("more than {MAX_INCLUDES} nested includes (a cycle?)");
            return Err(at.error(&include.span(), "include".into(), msg));
        }
        Some(include) => {
            let file = path.parent().unwrap_or(Path::new(".")).join(include.get_ref());
            let src = read_text(&file, limits.file_bytes).map_err(|e| {
                at.error(&include.span(), "include".into(), format!("cannot read {}: {e}", file.display()))
            })?;
            Some(parse_nested(&src, &file, depth + 1, limits)?)
        }
        None => None,
    };
    let (model, branches, robot_bodies, tips) = match (spec.robot, &base) {
        (Some(robot), _) => build_robot(&at, path, robot, limits)?,
        (None, Some(b)) => {
            let notes = b.notes.clone();
            (b.model.clone(), b.branches.clone(), RobotBodies { notes, ..RobotBodies::default() }, b.tips.clone())
        }
        (None, None) => {
            let msg = "missing: give a [robot] table or `include = \"robot.toml\"`".to_string();
            return Err(at.error(&(0..0), "robot".into(), msg));
        }
    };

    let mut start = base.as_ref().map(|b| b.start.clone()).unwrap_or_default();
    if let Some(s) = spec.start {
        if let Some(seed) = s.seed {
            let span = seed.span();
            let q = seed.into_inner();
            if q.len() != model.nq() {
                let msg = format!("has {} numbers; the model has {} joints", q.len(), model.nq());
                return Err(at.error(&span, "start.seed".into(), msg));
            }
            if !q.iter().all(|x| x.is_finite()) {
                return Err(at.error(&span, "start.seed".into(), "has a non-finite value".into()));
            }
            start.seed = Some(q);
        }
        for (name, pose) in &s.pose {
            let span = pose.span();
            let field = format!("start.pose.{name}");
            let frame = model.find_frame(name).map_err(|e| at.error(&span, field.clone(), e.to_string()))?;
            let m = pose.get_ref();
            let g = pose_from_rows(m).map_err(|msg| at.error(&span, field.clone(), msg))?;
            start.poses.retain(|(f, _)| *f != frame); // this file's pose replaces an included one
            start.poses.push((frame, g));
        }
    }
    let resolver = match spec.resolver {
        Some(r) => {
            let (span, r) = (r.span(), r.into_inner());
            Some(ResolverSpec::read(r, &model).map_err(|e| at.error(&e.span.unwrap_or(span), e.field, e.message))?)
        }
        None => base.as_ref().and_then(|b| b.resolver.clone()),
    };
    let mut world = base.as_ref().map(|b| b.world.clone()).unwrap_or_default();
    let RobotBodies { bodies, link_pairs, ignored, notes } = robot_bodies;
    // The robot's bodies come first: its own here, or the included file's.
    let robot_bodies = match &base {
        Some(b) => b.robot_bodies,
        None => {
            world = World { bodies, link_pairs, ignored, ..World::default() };
            world.bodies.len()
        }
    };
    for (k, obstacle) in spec.obstacle.iter().enumerate() {
        let (span, o) = (obstacle.span(), obstacle.get_ref());
        let field = format!("obstacle[{k}]");
        // Ignored pairs name bodies: an obstacle must not take a link body's name.
        if world.link_pairs == LinkPairs::AllLinks && world.bodies[..robot_bodies].iter().any(|b| b.name == o.name) {
            let msg =
                format!("`{}` is the name of one of the robot's collision bodies; name the obstacle otherwise", o.name);
            return Err(at.error(&span, format!("{field}.name"), msg));
        }
        let shape = match (o.sphere, o.capsule, o.cuboid) {
            (Some(s), None, None) if s.radius.is_finite() && s.radius >= 0.0 && finite(&s.center) => {
                Shape::Sphere { center: Vector3::from(s.center), radius: s.radius }
            }
            (Some(_), None, None) => {
                return Err(at.error(&span, format!("{field}.sphere"), "needs a finite centre and radius ≥ 0".into()))
            }
            (None, Some(c), None) => capsule(&c).map_err(|m| at.error(&span, format!("{field}.capsule"), m))?,
            (None, None, Some(b)) => cuboid(&b).map_err(|m| at.error(&span, format!("{field}.box"), m))?,
            _ => {
                let msg = format!("obstacle `{}`: give exactly one of `sphere`, `capsule` or `box`", o.name);
                return Err(at.error(&span, field, msg));
            }
        };
        if world.bodies.len() >= limits.bodies {
            let msg = format!(
                "more than {} bodies (link capsules and obstacles), the most a problem may have",
                limits.bodies
            );
            return Err(at.error(&span, field, msg));
        }
        world.bodies.push(Body { name: o.name.clone(), joint: None, shape });
    }
    if let Some(c) = spec.clearance {
        let (span, c) = (c.span(), c.into_inner());
        let d = ClearanceSettings::default();
        let settings = ClearanceSettings {
            influence: c.influence.unwrap_or(d.influence),
            safety: c.safety.unwrap_or(d.safety),
            speed: c.speed.unwrap_or(d.speed),
            max_dampers: c.max_dampers.unwrap_or(d.max_dampers),
        };
        let ok = settings.safety.is_finite()
            && settings.safety >= 0.0
            && settings.influence.is_finite()
            && settings.influence > settings.safety
            && settings.speed.is_finite()
            && settings.speed > 0.0;
        if !ok {
            let msg = "needs 0 ≤ safety < influence and speed > 0, all finite".to_string();
            return Err(at.error(&span, "clearance".into(), msg));
        }
        world.settings = settings;
    }
    let scenario = match spec.scenario {
        Some(sc) => {
            let (span, sc) = (sc.span(), sc.into_inner());
            let built = sc.build(&model, &start.poses);
            let built = built.map_err(|e| at.error(&e.span.unwrap_or(span.clone()), e.field, e.message))?;
            // A run keeps every step: refuse one too long to hold before it starts.
            let steps = (built.duration() / built.dt).round() + 1.0;
            let joint_steps = steps * model.nq() as f64;
            if joint_steps > limits.joint_steps as f64 {
                let msg = format!(
                    "{steps} steps of {} joints make {joint_steps:.3e} joint-steps, more than the limit of {:.0e}",
                    model.nq(),
                    limits.joint_steps as f64
                );
                return Err(at.error(&span, "scenario.dt".into(), msg));
            }
            // A base switch moves the old base link, but its bodies are fixed ones.
            let on_base = world.bodies[..robot_bodies].iter().find(|b| b.joint.is_none());
            if let (Some(body), false) = (on_base, built.switches.is_empty()) {
                let msg = format!(
                    "base switches are not supported with collision bodies on the URDF's base link (`{}`): \
                     they would stay fixed when the base moves; give `robot.collision = false`",
                    body.name
                );
                return Err(at.error(&span, "scenario.switch".into(), msg));
            }
            Some(built)
        }
        None => base.as_ref().and_then(|b| b.scenario.clone()),
    };
    let mut compare = Vec::new();
    for (k, v) in spec.compare.into_iter().enumerate() {
        let (span, v) = (v.span(), v.into_inner());
        let field = |f: &str| format!("compare[{k}].{f}");
        if compare.iter().any(|c: &Variant| c.name == v.name) {
            return Err(at.error(&span, field("name"), format!("a second variant named `{}`", v.name)));
        }
        let resolver = ResolverSpec::read(v.resolver, &model)
            .map_err(|e| at.error(&e.span.unwrap_or(span), field(&e.field), e.message))?;
        compare.push(Variant { name: v.name, resolver });
    }
    if compare.is_empty() {
        compare = base.as_ref().map(|b| b.compare.clone()).unwrap_or_default();
    }
    Ok(Problem {
        path: path.to_path_buf(),
        model,
        branches,
        start,
        resolver,
        world,
        scenario,
        compare,
        tips,
        robot_bodies,
        notes,
    })
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn capsule(c: &CapsuleSpec) -> Result<Shape, String> {
    if !(finite(&c.a) && finite(&c.b) && c.radius.is_finite() && c.radius >= 0.0) {
        return Err("a capsule needs finite end points and a radius ≥ 0".into());
    }
    Ok(Shape::Capsule { a: Vector3::from(c.a), b: Vector3::from(c.b), radius: c.radius })
}

fn cuboid(b: &BoxSpec) -> Result<Shape, String> {
    if !(finite(&b.center) && b.half_extents.iter().all(|h| h.is_finite() && *h >= 0.0)) {
        return Err("a box needs a finite centre and half extents ≥ 0".into());
    }
    let rotation = b.rotation.map(|r| Matrix3::from_fn(|i, j| r[i][j])).unwrap_or_else(Matrix3::identity);
    if !so3::is_rotation(&rotation, 1e-6) {
        return Err("the box rotation is not orthonormal with determinant 1 (to 1e-6)".into());
    }
    Ok(Shape::Box { pose: Se3::new(rotation, Vector3::from(b.center)), half_extents: Vector3::from(b.half_extents) })
}

/// A homogeneous pose from its four rows, checked: a rotation block that is
/// orthonormal with determinant 1, a finite position, a bottom row 0 0 0 1.
pub fn pose_from_rows(m: &[[f64; 4]; 4]) -> Result<Se3, String> {
    let mat = Matrix4::from_fn(|i, j| m[i][j]);
    if !mat.iter().all(|x| x.is_finite()) {
        return Err("the pose has a non-finite value".into());
    }
    if (mat.row(3) - nalgebra::RowVector4::new(0.0, 0.0, 0.0, 1.0)).amax() > 1e-12 {
        return Err("the bottom row of a pose must be 0 0 0 1".into());
    }
    let g = Se3::from_matrix(&mat);
    if !so3::is_rotation(&g.rotation, 1e-6) {
        return Err("the rotation block is not orthonormal with determinant 1 (to 1e-6)".into());
    }
    Ok(g)
}

/// A body's inertia as a problem file writes it: mass, centre and
/// [ixx, iyy, izz, ixy, ixz, iyz] about the centre.
fn inertia(mass: f64, com: [f64; 3], i: [f64; 6]) -> Inertia {
    Inertia { mass, com: Vector3::from(com), rotational: Inertia::tensor(i) }
}

fn joint_def(j: &JointSpec, chained_parent: Option<String>) -> Result<JointDef, (&'static str, String)> {
    let screw = match (j.twist, j.axis) {
        (Some(t), None) => {
            if j.point.is_some() {
                return Err(("point", "give either `twist` or `axis` (+ `point`), not both".into()));
            }
            Screw::Twist(Twist::from_row_slice(&t))
        }
        (None, Some(axis)) => {
            let point = match (j.kind, j.point) {
                (JointKind::Revolute, Some(p)) => Vector3::from(p),
                (JointKind::Revolute, None) => return Err(("point", "a revolute `axis` needs a `point` on it".into())),
                (JointKind::Prismatic, None) => Vector3::zeros(),
                (JointKind::Prismatic, Some(_)) => {
                    return Err(("point", "a prismatic joint has only a direction; remove `point`".into()))
                }
            };
            Screw::Axis { axis: Vector3::from(axis), point }
        }
        (Some(_), Some(_)) => return Err(("axis", "give either `twist` or `axis`, not both".into())),
        (None, None) => return Err(("twist", "missing: give `twist` = [v, ω] or `axis` (+ `point`)".into())),
    };
    Ok(JointDef {
        name: j.name.clone(),
        kind: j.kind,
        parent: j.parent.clone().or(chained_parent),
        screw,
        limits: Limits { lower: j.lower, upper: j.upper, velocity: j.velocity, acceleration: j.acceleration },
        inertia: inertia(j.mass, j.com, j.inertia),
        armature: j.armature,
    })
}

pub(crate) struct Locator<'a> {
    file: String,
    src: &'a str,
}

/// An error at byte `offset` of `src`, the text of `file`.
// Used by the sweep reader, in the experiment layer.
#[cfg_attr(not(feature = "experiment"), allow(dead_code))]
pub(crate) fn error_at(file: &Path, src: &str, offset: usize, field: String, message: String) -> ProblemError {
    let at = Locator { file: file.display().to_string(), src };
    let (line, column) = at.line_col(offset);
    ProblemError::Invalid { file: at.file, line, column, field, message }
}

impl Locator<'_> {
    fn line_col(&self, offset: usize) -> (usize, usize) {
        let before = &self.src[..offset.min(self.src.len())];
        let line = before.matches('\n').count() + 1;
        // Characters, not bytes: editors count `ω` as one column.
        let column = before[before.rfind('\n').map_or(0, |i| i + 1)..].chars().count() + 1;
        (line, column)
    }

    /// An error at `span`, or more precisely at the line where the field's
    /// own key is written, when it can be found from the span's start to the
    /// next header (a `[[table]]`'s span is its header). A key written inside
    /// an inline table (`tasks = [{ gain = 0 }]`) is placed at the key of the
    /// path's nearest segment that starts a line. (No line after an inline
    /// value of the same table can start with a key of its path: that would
    /// be a key written twice.)
    pub(crate) fn error(&self, span: &Range<usize>, field: String, message: String) -> ProblemError {
        let end = span.end.min(self.src.len());
        let rest = &self.src[end..];
        let text = &self.src[span.start.min(end)..end + rest.find("\n[").unwrap_or(rest.len())];
        let line_of_key = |key: &str| {
            let mut offset = 0;
            text.split_inclusive('\n').find_map(|line| {
                let here = offset;
                offset += line.len();
                let rest = line.trim_start().strip_prefix(key)?;
                rest.trim_start().starts_with('=').then(|| here + line.len() - line.trim_start().len())
            })
        };
        // The keys as written: the path's segments, last first, without an index.
        let mut keys = field.rsplit('.').map(|s| s.split('[').next().unwrap_or_default()).filter(|k| !k.is_empty());
        let start = span.start + keys.find_map(line_of_key).unwrap_or(0);
        let (line, column) = self.line_col(start);
        ProblemError::Invalid { file: self.file.clone(), line, column, field, message }
    }

    fn toml(&self, e: toml::de::Error, field: String) -> ProblemError {
        let span = e.span().unwrap_or(0..0);
        let field = if field.is_empty() || field == "." { "(document)".into() } else { field };
        self.error(&span, field, e.message().trim().to_string())
    }
}

/// The model, branches, link capsules and tips of a `[robot]` table.
fn build_robot(
    at: &Locator<'_>,
    path: &Path,
    robot: Spanned<RobotSpec>,
    limits: &InputLimits,
) -> Result<RobotParts, ProblemError> {
    let robot_span = robot.span();
    let robot = robot.into_inner();
    if robot.mjcf.is_some() {
        return mjcf::problem::mjcf_robot(at, path, &robot_span, robot, limits);
    }
    if robot.velocity.is_some() {
        let msg = "`velocity` applies to an MJCF robot, which has no velocity limits; give `mjcf` too".to_string();
        return Err(at.error(&robot_span, "robot.velocity".into(), msg));
    }
    if robot.urdf.is_some() {
        return urdf_robot(at, path, &robot_span, robot, limits);
    }
    let urdf_keys = [
        ("frames", robot.frames.is_some()),
        ("joint_order", robot.joint_order.is_some()),
        ("collision", robot.collision.is_some()),
        ("srdf", robot.srdf.is_some()),
        ("disable_collisions", robot.disable_collisions.is_some()),
        ("mimic", robot.mimic.is_some()),
        ("floating_base", robot.floating_base.is_some()),
    ];
    for (key, given) in urdf_keys {
        if given {
            let msg = format!("`{key}` applies to a URDF robot; give `urdf` too, or write the robot out");
            return Err(at.error(&robot_span, format!("robot.{key}"), msg));
        }
    }
    let Some(name) = robot.name.clone() else {
        return Err(at.error(&robot_span, "robot".into(), "missing field `name` (or `urdf`)".into()));
    };

    // Where each joint and frame was written, in order, to place the builder's errors.
    let mut joints: Vec<(&str, String, Range<usize>)> = Vec::new();
    let mut frames: Vec<(&str, String, Range<usize>)> = Vec::new();
    // Every joint's name, in file order, which is q order.
    let all: Vec<&str> =
        robot.branch.iter().flat_map(|b| &b.get_ref().joint).map(|j| j.get_ref().name.as_str()).collect();
    // Each joint as (branch, index in it, span), to blame the first past the limit.
    let mut written = robot
        .branch
        .iter()
        .enumerate()
        .flat_map(|(b, branch)| branch.get_ref().joint.iter().enumerate().map(move |(k, j)| (b, k, j.span())));
    if let Some((b, k, span)) = written.nth(limits.joints) {
        let msg = format!("{} joints, more than the {} a model may have", all.len(), limits.joints);
        return Err(at.error(&span, format!("robot.branch[{b}].joint[{k}]"), msg));
    }
    let mut builder = ModelBuilder::new(name).gravity(Vector3::from(robot.gravity.unwrap_or_default()));
    let mut branch_joints: Vec<(String, Vec<String>)> = Vec::new();
    // (joint, body name, shape)
    let mut link_shapes: Vec<(String, String, Shape)> = Vec::new();
    for (b, branch) in robot.branch.iter().enumerate() {
        let (branch_span, branch) = (branch.span(), branch.get_ref());
        // Checked here rather than by the builder, to blame the branch's own
        // `parent` key, and to check the parent of an empty branch too.
        let listed = &all[..joints.len()];
        if let Some(p) = branch.parent.as_deref().filter(|p| !listed.contains(p)) {
            let message = if all.contains(&p) {
                format!("branch `{}`: its parent `{p}` comes after it; list a parent before its children", branch.name)
            } else {
                format!("branch `{}`: unknown parent `{p}`; joints are {}", branch.name, all.join(", "))
            };
            return Err(at.error(&branch_span, format!("robot.branch[{b}].parent"), message));
        }
        branch_joints.push((branch.name.clone(), branch.joint.iter().map(|j| j.get_ref().name.clone()).collect()));
        let mut previous = branch.parent.clone();
        for (k, joint) in branch.joint.iter().enumerate() {
            let key = format!("robot.branch[{b}].joint[{k}]");
            let span = joint.span();
            let j = joint.get_ref();
            let def = joint_def(j, previous.clone())
                .map_err(|(field, message)| at.error(&span, format!("{key}.{field}"), message))?;
            if j.capsule.is_some() && !j.capsules.is_empty() {
                let msg = "give `capsule` or `capsules`, not both".to_string();
                return Err(at.error(&span, format!("{key}.capsules"), msg));
            }
            if let Some(c) = j.capsule {
                let shape = capsule(&c).map_err(|m| at.error(&span, format!("{key}.capsule"), m))?;
                link_shapes.push((j.name.clone(), format!("link {}", j.name), shape));
            }
            for (i, c) in j.capsules.iter().enumerate() {
                let shape = capsule(c).map_err(|m| at.error(&span, format!("{key}.capsules[{i}]"), m))?;
                // Named as the URDF import names a link's several bodies.
                link_shapes.push((j.name.clone(), format!("link {}[{i}]", j.name), shape));
            }
            joints.push((&j.name, key, span));
            previous = Some(j.name.clone());
            builder = builder.joint(def);
            if let Some(m) = &j.mimic {
                let (multiplier, offset) = (m.multiplier, m.offset);
                builder =
                    builder.mimic(MimicDef { joint: j.name.clone(), leader: m.joint.clone(), multiplier, offset });
            }
        }
    }
    if let Some(past) = robot.frame.get(limits.frames) {
        let msg = format!("{} frames, more than the {} a model may have", robot.frame.len(), limits.frames);
        return Err(at.error(&past.span(), format!("robot.frame[{}]", limits.frames), msg));
    }
    for (k, frame) in robot.frame.iter().enumerate() {
        let f = frame.get_ref();
        let key = format!("robot.frame[{k}]");
        let rotation = f.rotation.map(|r| Matrix3::from_fn(|i, j| r[i][j])).unwrap_or_else(Matrix3::identity);
        builder = builder.frame(FrameDef {
            name: f.name.clone(),
            joint: f.joint.clone(),
            pose0: Se3::new(rotation, Vector3::from(f.position)),
        });
        frames.push((&f.name, key, frame.span()));
    }
    let model = builder.build().map_err(|e| {
        // A repeated name is the fault of its second definition; any other
        // error of a repeated name is met first, at its first definition.
        let nth = usize::from(matches!(e, ModelError::DuplicateJoint { .. } | ModelError::DuplicateFrame { .. }));
        let place = match (e.joint(), e.frame()) {
            (Some(name), _) => joints.iter().filter(|p| p.0 == name).nth(nth),
            (_, Some(name)) => frames.iter().filter(|p| p.0 == name).nth(nth),
            (None, None) => None,
        };
        // Errors of the whole model (gravity, no joints) belong to `[robot]`.
        let (key, span) = place.map_or(("robot", &robot_span), |(_, key, span)| (key.as_str(), span));
        at.error(span, format!("{key}.{}", e.field()), e.to_string())
    })?;
    // A branch lists its variables: a mimic follower has no coordinate.
    let branches = branch_joints
        .into_iter()
        .map(|(name, joints)| Branch { name, joints: joints.iter().filter_map(|j| model.joint_id(j)).collect() })
        .collect();
    let tips = model.frame_ids().collect();
    let bodies = link_shapes
        .into_iter()
        .map(|(joint, name, shape)| Body { joint: model.tree_joint_id(&joint), name, shape })
        .collect();
    Ok((model, branches, RobotBodies { bodies, ..RobotBodies::default() }, tips))
}

/// The robot of a `[robot]` table that names a URDF.
fn urdf_robot(
    at: &Locator<'_>,
    path: &Path,
    span: &Range<usize>,
    robot: RobotSpec,
    limits: &InputLimits,
) -> Result<RobotParts, ProblemError> {
    let urdf = robot.urdf.expect("called for a URDF robot");
    let written =
        [("name", robot.name.is_some()), ("branch", !robot.branch.is_empty()), ("frame", !robot.frame.is_empty())];
    if let Some((key, _)) = written.iter().find(|(_, given)| *given) {
        let msg = format!("a [robot] with `urdf` takes its name, joints and frames from the URDF; remove `{key}`");
        return Err(at.error(span, format!("robot.{key}"), msg));
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let file = dir.join(urdf);
    let mimic = match robot.mimic {
        None | Some(MimicModeSpec::Coupled) => MimicMode::Coupled,
        Some(MimicModeSpec::Independent) => MimicMode::Independent,
    };
    let gravity = Vector3::from(robot.gravity.unwrap_or_default());
    let floating_base = robot.floating_base.map(|b| {
        let d = FloatingOptions::default();
        FloatingOptions {
            linear: b.linear.unwrap_or(d.linear),
            angular: b.angular.unwrap_or(d.angular),
            body: inertia(b.mass, b.com, b.inertia),
        }
    });
    let options = UrdfOptions { joint_order: robot.joint_order, frames: robot.frames, gravity, mimic, floating_base };
    let imported = load_urdf_with(&file, &options, limits).map_err(|e| match e {
        UrdfError::Option { option, message, .. } => at.error(span, format!("robot.{option}"), message),
        other => at.error(span, "robot.urdf".into(), other.to_string()),
    })?;
    let tips = urdf_tips(&imported, &options);
    let bodies = if robot.collision == Some(false) {
        for (key, given) in [("srdf", robot.srdf.is_some()), ("disable_collisions", robot.disable_collisions.is_some())]
        {
            if given {
                let msg = format!("`{key}` filters collision pairs, and `collision = false` leaves none; remove one");
                return Err(at.error(span, format!("robot.{key}"), msg));
            }
        }
        RobotBodies::default()
    } else {
        let links: Vec<&str> = imported.links.iter().map(|l| l.name.as_str()).collect();
        let mut disabled: Vec<(String, String)> = Vec::new();
        if let Some(srdf) = &robot.srdf {
            let pairs = srdf::load_srdf(&dir.join(srdf), limits.file_bytes, &links)
                .map_err(|e| at.error(span, "robot.srdf".into(), e.to_string()))?;
            disabled.extend(pairs.into_iter().map(|p| (p.link1, p.link2)));
        }
        for (k, [a, b]) in robot.disable_collisions.iter().flatten().enumerate() {
            if let Some(unknown) = [a, b].into_iter().find(|n| !links.contains(&n.as_str())) {
                let msg = format!("unknown link `{unknown}`; links are {}", links.join(", "));
                return Err(at.error(span, format!("robot.disable_collisions[{k}]"), msg));
            }
            disabled.push((a.clone(), b.clone()));
        }
        let bodies = urdf_bodies(&imported, &file.display().to_string(), &disabled)
            .map_err(|e| at.error(span, "robot.urdf".into(), e.to_string()))?;
        if bodies.bodies.len() > limits.bodies {
            let msg = format!(
                "the URDF has {} collision primitives, more than the {} bodies a problem may have",
                bodies.bodies.len(),
                limits.bodies
            );
            return Err(at.error(span, "robot.urdf".into(), msg));
        }
        bodies
    };
    Ok((imported.model, imported.branches, bodies, tips))
}
