//! The `[resolver]` table of a problem file: which resolver, its settings
//! and, for the QP resolver, the ranked levels of tasks and objectives.
//!
//! ```toml
//! [resolver]
//! kind = "qp"            # "unified" (Eq. 7), "wrist" (Eqs. 8–15) or "qp"
//! gain = 10.0            # pose feedback gain K, 1/s
//! mode = "strict"        # QP: "strict" cascade or one "weighted" QP
//!
//! [[resolver.level]]     # QP: level 1, then 2, …
//! tasks = ["E2", "E3"]   # a frame name tracks that frame's target
//!
//! [[resolver.level]]
//! tasks = ["torque"]     # or an objective: torque, kinetic_energy,
//!                        # manipulability, clearance, joint_centering,
//!                        # posture, min_velocity, min_acceleration,
//!                        # momentum, com
//! required = false       # below level 1: must a step meet it to be solved?
//! ```
//! `locked = ["J5"]` holds joints still (QP only), as after an actuator fault.
//! A task may also be a table: `{ frame = "E2", position = [true, true, true],
//! orientation = [false, false, false], gain = 5.0 }` to track selected axes,
//! or `{ objective = "joint_centering", gain = 2.0 }`, or `{ relative = "E3",
//! to = "E2" }` to track E3's pose in E2's frame (a grasp on a carried object).
//!
//! The gradient objectives (manipulability, clearance, joint_centering,
//! posture) are one row by default, ĝᵀθ̇ ≈ |g| along their gradient step g,
//! so a level below them keeps the other directions; `{ objective =
//! "manipulability", form = "full" }` asks θ̇ ≈ g of every joint instead,
//! which takes every direction the levels above leave. `{ objective =
//! "posture", q = [..] }` moves towards q; without `q`, towards the first
//! step's configuration. `momentum` keeps the robot's spatial momentum at
//! the first step's (a free-floating robot's is conserved), `com` its
//! centre of mass where the first step has it (gain 1/s).
//!
//! The table is read as written ([`ResolverTable`]), then becomes the chosen
//! resolver's own settings over its defaults ([`ResolverSpec`]: the
//! paper's resolvers' [`ResolvedRateSettings`] or the QP's [`QpSpec`]); a
//! key the chosen resolver does not read is refused there, as is a value
//! out of range.

use serde::Deserialize;
use thiserror::Error;

use super::FieldError;
use crate::geometry::World;
use crate::model::{FrameId, Model};
use crate::resolve::qp::{
    ClearanceObjective, Directional, FrameAxes, FrameTask, HoldCenterOfMass, HoldMomentum, JointCentering, JointGoal,
    LevelSpec, Manipulability, MinAcceleration, MinKineticEnergy, MinTorque, MinVelocity, Mode, PostureTask,
    QpResolver, QpSettings, QpSolver, RelativeTask, StartPosture, Task,
};
use crate::resolve::{
    NullSpace, PinvSettings, ResolvedRateSettings, Resolver, ResolverError, Unified, WristPartitioned, DEFAULT_GAIN,
};

/// Why a resolver spec could not build its resolver: a value of the spec
/// (checked against another model than [`ResolverSpec::check`]'s), or the
/// resolver itself.
#[derive(Debug, Error)]
pub enum BuildError {
    /// A value of the spec does not fit the model: a task names no frame or
    /// objective, a `posture` `q` has the wrong length, a locked joint does
    /// not exist.
    #[error(transparent)]
    Field(#[from] FieldError),
    /// The resolver refused what the spec gave it: a target frame's branch
    /// ends in no spherical wrist (wrist), or the QP's levels do not make a
    /// QP (no task, a frame tracked twice, clarabel refusing a level).
    #[error(transparent)]
    Resolver(#[from] ResolverError),
}

/// Which resolver a `[resolver]` table builds (`kind`), and the command
/// line's `--resolver`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum ResolverKind {
    /// `"unified"`: the unified pseudo-inverse of the paper's Eq. 7
    /// ([`Unified`]); the default when `kind` is absent.
    #[default]
    #[cfg_attr(feature = "cli", value(help = "The paper's unified pseudo-inverse (Eq. 7)"))]
    Unified,
    /// `"wrist"`: the simplified wrist-partitioned method of Eqs. 8–15
    /// ([`WristPartitioned`]).
    #[cfg_attr(feature = "cli", value(help = "The paper's simplified wrist-partitioned IK (Eqs. 8–15)"))]
    Wrist,
    /// `"qp"`: the hierarchical QP ([`QpResolver`]).
    #[cfg_attr(feature = "cli", value(help = "The QP resolver: hard limits and ranked secondary goals"))]
    Qp,
}

impl ResolverKind {
    /// The kind as a problem file spells it (`"unified"`, `"wrist"`, `"qp"`),
    /// as `summary.json` and the CLI's output name the resolver.
    pub fn as_str(self) -> &'static str {
        match self {
            ResolverKind::Unified => "unified",
            ResolverKind::Wrist => "wrist",
            ResolverKind::Qp => "qp",
        }
    }
}

/// The QP's `mode`: how its levels are ranked ([`Mode`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModeSpec {
    /// `"strict"`: a strict hierarchy, each level optimal with the levels
    /// above held exactly ([`Mode::Strict`]).
    Strict,
    /// `"weighted"`: one QP, each level's tasks weighed by its `weight`
    /// ([`Mode::Weighted`]).
    Weighted,
}

/// A problem file's `[resolver]` table (or a `[[compare]]` variant's
/// `resolver`) as written: every key of every kind, those absent from the
/// file `None`. [`ResolverSpec::try_from`] turns it into the settings of the
/// resolver its `kind` names.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResolverTable {
    /// Which resolver. Default [`ResolverKind::Unified`].
    #[serde(default)]
    pub kind: ResolverKind,
    /// Pose feedback gain K (1/s).
    pub gain: Option<f64>,
    /// Unified and wrist: the null-space term.
    pub null_space: Option<NullSpaceSpec>,
    /// The rank cut-off: of the pseudo-inverse (unified, wrist), or of the
    /// QP's cascade and active-set method.
    pub rcond: Option<f64>,
    /// Unified and wrist: the pseudo-inverse's damping.
    pub damping: Option<f64>,
    /// When a step's tasks count as met: the unified and wrist resolvers'
    /// `tolerance`, the QP's level-1 `task_tolerance`.
    pub task_tolerance: Option<f64>,
    /// QP: strict hierarchy or one weighted QP.
    pub mode: Option<ModeSpec>,
    /// QP: [`QpSettings::limit_zone`].
    pub limit_zone: Option<f64>,
    /// QP with clarabel: [`QpSettings::level_tolerance`].
    pub level_tolerance: Option<f64>,
    /// QP with clarabel: [`QpSettings::regularization`].
    pub regularization: Option<f64>,
    /// QP with clarabel: [`QpSettings::max_iterations`].
    pub max_iterations: Option<u32>,
    /// QP with clarabel: [`QpSettings::tolerance`].
    pub tolerance: Option<f64>,
    /// QP with clarabel: [`QpSettings::iterative_refinement`].
    pub iterative_refinement: Option<bool>,
    /// QP: [`QpSettings::solver`].
    pub solver: Option<QpSolver>,
    /// QP: [`QpSettings::warm_start`].
    pub warm_start: Option<bool>,
    /// QP: joints held still, as after an actuator fault.
    #[serde(default)]
    pub locked: Vec<String>,
    /// QP: the `[[resolver.level]]` tables, level 1 first, each with where it
    /// is written in the file (for errors).
    #[serde(default)]
    pub level: Vec<toml::Spanned<LevelEntry>>,
}

impl ResolverTable {
    /// The table of a resolver of this kind that sets nothing else.
    pub fn of_kind(kind: ResolverKind) -> Self {
        Self { kind, ..Self::default() }
    }
}

/// The resolver a problem file asks for, with its settings: a `[resolver]`
/// table's values over the resolver's own defaults. Built from the table
/// ([`ResolverSpec::try_from`]), which refuses values out of range and keys
/// the chosen resolver does not read; [`check`](ResolverSpec::check)
/// validates its names against a model.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(try_from = "ResolverTable")]
pub enum ResolverSpec {
    /// `kind = "unified"`: the paper's unified pseudo-inverse (Eq. 7).
    Unified(ResolvedRateSettings),
    /// `kind = "wrist"`: the paper's wrist-partitioned method (Eqs. 8–15).
    Wrist(ResolvedRateSettings),
    /// `kind = "qp"`: the hierarchical QP.
    Qp(QpSpec),
}

/// The QP resolver's part of a problem file: its settings, its levels of
/// tasks and the joints it holds still.
#[derive(Clone, Debug, PartialEq)]
pub struct QpSpec {
    /// The resolver's settings.
    pub settings: QpSettings,
    /// Pose feedback gain K (1/s) of the frame tasks that give none of their
    /// own. Default [`DEFAULT_GAIN`].
    pub gain: f64,
    /// Joints held still, as after an actuator fault.
    pub locked: Vec<String>,
    /// The `[[resolver.level]]` tables, level 1 first, each with where it is
    /// written in the file (for errors). Empty: the QP tracks the target
    /// frames at level 1 and nothing else.
    pub levels: Vec<toml::Spanned<LevelEntry>>,
}

impl Default for QpSpec {
    fn default() -> Self {
        Self { settings: QpSettings::default(), gain: DEFAULT_GAIN, locked: Vec::new(), levels: Vec::new() }
    }
}

/// The `null_space` of the unified and wrist resolvers, `{ kind = "..", gain
/// = .. }` ([`NullSpace`]).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum NullSpaceSpec {
    /// `"zero"`: no null-space term, the minimum-norm solution.
    Zero,
    /// `"joint_centering"`: drift toward the middle of each joint's range.
    JointCentering {
        /// The gain k of the gradient step.
        gain: f64,
    },
    /// `"manipulability"`: raise the manipulability of every target frame.
    Manipulability {
        /// The gain k of the gradient step.
        gain: f64,
    },
}

/// One `[[resolver.level]]` table of the QP: the tasks of one priority level.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LevelEntry {
    /// Weight of the level's tasks in weighted mode. Default 1.
    pub weight: Option<f64>,
    /// Must a step meet this level to be solved (strict mode)? Level 1
    /// always must; default false below it ([`LevelSpec::required`]).
    pub required: Option<bool>,
    /// The level's tasks and objectives; at least one.
    pub tasks: Vec<TaskEntry>,
}

/// One entry of a level's `tasks`: a name, or a table for a task with
/// settings of its own.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum TaskEntry {
    /// A frame name, or an objective's name.
    Name(String),
    /// A frame's target, on selected axes or with a gain of its own.
    Frame(FrameEntry),
    /// An objective with a gain, a form or (`posture`) a configuration.
    Objective(ObjectiveEntry),
    /// One frame's pose relative to another's.
    Relative(RelativeEntry),
}

/// `{ relative = "E3", to = "E2", gain = .. }`: E3's pose in E2's frame.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RelativeEntry {
    /// The frame whose relative pose is tracked (E3).
    pub relative: String,
    /// The frame it is measured in (E2).
    pub to: String,
    /// Pose feedback gain K, 1/s. Default: the resolver's `gain`.
    pub gain: Option<f64>,
}

/// `{ frame = "E2", position = [..], orientation = [..], gain = .. }`
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameEntry {
    /// The tracked frame's name.
    pub frame: String,
    /// Which world axes (x, y, z) of the frame origin's velocity to track.
    /// When only `orientation` is given, none.
    pub position: Option<[bool; 3]>,
    /// Which world axes of the angular velocity to track. When only
    /// `position` is given, none. Neither given: the full spatial twist.
    pub orientation: Option<[bool; 3]>,
    /// Pose feedback gain K, 1/s. Default: the resolver's `gain`.
    pub gain: Option<f64>,
}

/// `{ objective = "joint_centering", gain = .., form = .. }`, or
/// `{ objective = "posture", q = [..] }` towards a configuration (without
/// `q`, the posture of the first step).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveEntry {
    /// The objective's name: torque, kinetic_energy, manipulability,
    /// clearance, joint_centering, posture, min_velocity, min_acceleration,
    /// momentum or com.
    pub objective: String,
    /// The gradient objectives' gain K. Default 1; the other objectives
    /// accept it and ignore it.
    pub gain: Option<f64>,
    /// For a gradient objective: what the levels below keep of it, the rate
    /// along the gradient (the default) or every joint's velocity.
    pub form: Option<Form>,
    /// For `posture`: the configuration to move towards, one value per joint.
    pub q: Option<Vec<f64>>,
}

/// How a gradient objective asks for its step g.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Form {
    /// θ̇ ≈ g, and the levels below keep the rate along g reached, ĝᵀθ̇.
    #[default]
    Directional,
    /// θ̇ ≈ g, and the levels below keep every joint's velocity reached.
    Full,
}

const OBJECTIVES: &str = "torque, kinetic_energy, manipulability, clearance, joint_centering, posture, min_velocity, \
                          min_acceleration, momentum, com";

impl TryFrom<ResolverTable> for ResolverSpec {
    type Error = FieldError;

    /// The settings `table` gives, over the defaults of the resolver its
    /// `kind` names. Refuses a value out of range, and a key that resolver
    /// does not read (it would be ignored in silence), naming the field.
    fn try_from(t: ResolverTable) -> Result<Self, FieldError> {
        t.check_values()?;
        t.check_keys()?;
        let null_space = match t.null_space {
            None | Some(NullSpaceSpec::Zero) => NullSpace::Zero,
            Some(NullSpaceSpec::JointCentering { gain }) => NullSpace::JointCentering { gain },
            Some(NullSpaceSpec::Manipulability { gain }) => NullSpace::Manipulability { gain },
        };
        let d = ResolvedRateSettings::default();
        let rate = ResolvedRateSettings {
            pinv: PinvSettings { rcond: t.rcond.unwrap_or(d.pinv.rcond), damping: t.damping.unwrap_or(d.pinv.damping) },
            gain: t.gain.unwrap_or(d.gain),
            null_space,
            tolerance: t.task_tolerance.unwrap_or(d.tolerance),
        };
        Ok(match t.kind {
            ResolverKind::Unified => ResolverSpec::Unified(rate),
            ResolverKind::Wrist => ResolverSpec::Wrist(rate),
            ResolverKind::Qp => {
                let d = QpSpec::default();
                let s = d.settings;
                let settings = QpSettings {
                    mode: match t.mode {
                        Some(ModeSpec::Weighted) => Mode::Weighted,
                        Some(ModeSpec::Strict) => Mode::Strict,
                        None => s.mode,
                    },
                    limit_zone: t.limit_zone.unwrap_or(s.limit_zone),
                    level_tolerance: t.level_tolerance.unwrap_or(s.level_tolerance),
                    regularization: t.regularization.unwrap_or(s.regularization),
                    max_iterations: t.max_iterations.unwrap_or(s.max_iterations),
                    tolerance: t.tolerance.unwrap_or(s.tolerance),
                    task_tolerance: t.task_tolerance.unwrap_or(s.task_tolerance),
                    rcond: t.rcond.unwrap_or(s.rcond),
                    iterative_refinement: t.iterative_refinement.unwrap_or(s.iterative_refinement),
                    solver: t.solver.unwrap_or(s.solver),
                    warm_start: t.warm_start.unwrap_or(s.warm_start),
                };
                ResolverSpec::Qp(QpSpec { settings, gain: t.gain.unwrap_or(d.gain), locked: t.locked, levels: t.level })
            }
        })
    }
}

impl ResolverTable {
    /// Every number in range, every level with a task.
    fn check_values(&self) -> Result<(), FieldError> {
        let positive = |field: &str, v: Option<f64>| match v {
            Some(x) if !(x.is_finite() && x > 0.0) => {
                Err(FieldError::new(format!("resolver.{field}"), format!("must be finite and positive, got {x}"), None))
            }
            _ => Ok(()),
        };
        positive("gain", self.gain)?;
        positive("limit_zone", self.limit_zone)?;
        positive("level_tolerance", self.level_tolerance)?;
        positive("regularization", self.regularization)?;
        positive("tolerance", self.tolerance)?;
        positive("task_tolerance", self.task_tolerance)?;
        positive("rcond", self.rcond)?;
        let non_negative = |field: &str, v: Option<f64>| match v {
            Some(x) if !(x.is_finite() && x >= 0.0) => Err(FieldError::new(
                format!("resolver.{field}"),
                format!("must be finite and not negative, got {x}"),
                None,
            )),
            _ => Ok(()),
        };
        non_negative("damping", self.damping)?;
        if let Some(NullSpaceSpec::JointCentering { gain } | NullSpaceSpec::Manipulability { gain }) = self.null_space {
            non_negative("null_space.gain", Some(gain))?;
        }
        if self.max_iterations == Some(0) {
            return Err(FieldError::new("resolver.max_iterations", "must be at least 1", None));
        }
        for (k, level) in self.level.iter().enumerate() {
            let span = Some(level.span());
            let level = level.get_ref();
            positive(&format!("level[{k}].weight"), level.weight)
                .map_err(|e| FieldError { span: span.clone(), ..e })?;
            if k == 0 && level.required == Some(false) {
                return Err(FieldError::new(
                    "resolver.level[0].required",
                    "level 1 is always required: a step is judged by it",
                    span,
                ));
            }
            if level.tasks.is_empty() {
                return Err(FieldError::new(
                    format!("resolver.level[{k}].tasks"),
                    "a level needs at least one task",
                    span,
                ));
            }
            for (i, t) in level.tasks.iter().enumerate() {
                let gain = match t {
                    TaskEntry::Frame(FrameEntry { gain, .. })
                    | TaskEntry::Objective(ObjectiveEntry { gain, .. })
                    | TaskEntry::Relative(RelativeEntry { gain, .. }) => *gain,
                    TaskEntry::Name(_) => None,
                };
                if let Some(g) = gain.filter(|g| !(g.is_finite() && *g > 0.0)) {
                    return Err(FieldError::new(
                        format!("resolver.level[{k}].tasks[{i}].gain"),
                        format!("must be finite and positive, got {g}"),
                        span,
                    ));
                }
            }
        }
        Ok(())
    }

    /// No key the chosen resolver does not read: it would be ignored in
    /// silence.
    fn check_keys(&self) -> Result<(), FieldError> {
        let qp = self.kind == ResolverKind::Qp;
        if qp && self.null_space.is_some() {
            return Err(FieldError::new(
                "resolver.null_space",
                "is for the unified and wrist resolvers; the QP takes goals as levels ([[resolver.level]])",
                None,
            ));
        }
        if !qp && !self.level.is_empty() {
            return Err(FieldError::new(
                "resolver.level",
                "only the QP resolver (kind = \"qp\") has levels; the unified and wrist resolvers take a null_space",
                Some(self.level[0].span()),
            ));
        }
        if !qp && !self.locked.is_empty() {
            return Err(FieldError::new(
                "resolver.locked[0]",
                "only the QP resolver (kind = \"qp\") can lock joints",
                None,
            ));
        }
        let qp_only = [
            ("mode", self.mode.is_some()),
            ("limit_zone", self.limit_zone.is_some()),
            ("level_tolerance", self.level_tolerance.is_some()),
            ("regularization", self.regularization.is_some()),
            ("max_iterations", self.max_iterations.is_some()),
            ("tolerance", self.tolerance.is_some()),
            ("iterative_refinement", self.iterative_refinement.is_some()),
            ("solver", self.solver.is_some()),
            ("warm_start", self.warm_start.is_some()),
        ];
        let pinv_only = [("damping", self.damping.is_some())];
        let (unread, readers) = if qp {
            (&pinv_only[..], "the unified and wrist resolvers")
        } else {
            (&qp_only[..], "the QP resolver (kind = \"qp\")")
        };
        match unread.iter().find(|(_, given)| *given) {
            Some((key, _)) => Err(FieldError::new(
                format!("resolver.{key}"),
                format!("is read only by {readers}, not by kind = \"{}\"", self.kind.as_str()),
                None,
            )),
            None => Ok(()),
        }
    }
}

impl ResolverSpec {
    /// The spec of a resolver of this kind with every default.
    pub fn of_kind(kind: ResolverKind) -> Self {
        match kind {
            ResolverKind::Unified => ResolverSpec::Unified(ResolvedRateSettings::default()),
            ResolverKind::Wrist => ResolverSpec::Wrist(ResolvedRateSettings::default()),
            ResolverKind::Qp => ResolverSpec::Qp(QpSpec::default()),
        }
    }

    /// Which resolver this spec builds.
    pub fn kind(&self) -> ResolverKind {
        match self {
            ResolverSpec::Unified(_) => ResolverKind::Unified,
            ResolverSpec::Wrist(_) => ResolverKind::Wrist,
            ResolverSpec::Qp(_) => ResolverKind::Qp,
        }
    }

    /// The pose feedback gain K (1/s): of the paper's resolvers, or of the
    /// QP's frame tasks that give none of their own.
    pub fn gain(&self) -> f64 {
        match self {
            ResolverSpec::Unified(s) => s.gain,
            ResolverSpec::Wrist(s) => s.gain,
            ResolverSpec::Qp(s) => s.gain,
        }
    }

    /// The same spec with pose feedback gain `gain`.
    pub fn with_gain(mut self, gain: f64) -> Self {
        match &mut self {
            ResolverSpec::Unified(s) => s.gain = gain,
            ResolverSpec::Wrist(s) => s.gain = gain,
            ResolverSpec::Qp(s) => s.gain = gain,
        }
        self
    }

    /// The QP's part, if this is the QP resolver.
    pub fn as_qp(&self) -> Option<&QpSpec> {
        match self {
            ResolverSpec::Qp(s) => Some(s),
            _ => None,
        }
    }

    /// Builds the resolver for targets on `frames`; the QP keeps clearance
    /// between the bodies of `world`. A QP spec without levels tracks `frames`
    /// at level 1 and nothing else. The error names the offending entry.
    pub fn build(&self, model: &Model, frames: &[FrameId], world: &World) -> Result<Box<dyn Resolver>, BuildError> {
        match self {
            ResolverSpec::Unified(s) => Ok(Box::new(Unified::new(model, frames, *s))),
            ResolverSpec::Wrist(s) => {
                Ok(Box::new(WristPartitioned::new(model, frames, *s).map_err(ResolverError::from)?))
            }
            ResolverSpec::Qp(s) => Ok(Box::new(s.build(model, frames, world)?)),
        }
    }

    /// The spec of `table`, its names checked against `model`: what a problem
    /// file's `[resolver]` and each `[[compare]]` variant's `resolver` become.
    pub fn read(table: ResolverTable, model: &Model) -> Result<Self, FieldError> {
        let spec = Self::try_from(table)?;
        spec.check(model)?;
        Ok(spec)
    }

    /// Checks every name against `model`: the QP's tasks and locked joints
    /// (the paper's resolvers name none). The error gives the field
    /// (`resolver.level[1].tasks[0]`), what is wrong and, for a level, where
    /// the level is written.
    pub fn check(&self, model: &Model) -> Result<(), FieldError> {
        match self {
            ResolverSpec::Qp(s) => s.check(model),
            ResolverSpec::Unified(_) | ResolverSpec::Wrist(_) => Ok(()),
        }
    }
}

impl QpSpec {
    /// Checks the locked joints' and the levels' names against `model`.
    pub fn check(&self, model: &Model) -> Result<(), FieldError> {
        for (k, name) in self.locked.iter().enumerate() {
            if model.joint_id(name).is_none() {
                let known: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
                return Err(FieldError::new(
                    format!("resolver.locked[{k}]"),
                    format!("no joint `{name}`; joints are {}", known.join(", ")),
                    None,
                ));
            }
        }
        for (k, level) in self.levels.iter().enumerate() {
            for (i, t) in level.get_ref().tasks.iter().enumerate() {
                task(model, t, 1.0, &[])
                    .map_err(|e| FieldError::new(format!("resolver.level[{k}].tasks[{i}]"), e, Some(level.span())))?;
            }
        }
        Ok(())
    }

    /// The QP resolver of this spec, for targets on `frames`, keeping
    /// clearance between the bodies of `world`.
    pub fn build(&self, model: &Model, frames: &[FrameId], world: &World) -> Result<QpResolver, BuildError> {
        let gain = self.gain;
        let levels = if self.levels.is_empty() {
            let tasks = frames
                .iter()
                .map(|&f| Box::new(FrameTask::new(model, f, FrameAxes::Full, gain)) as Box<dyn Task>)
                .collect();
            vec![LevelSpec::new(tasks)]
        } else {
            // Manipulability serves the frames that have tasks.
            let tracked: Vec<FrameId> = self
                .levels
                .iter()
                .flat_map(|l| &l.get_ref().tasks)
                .filter_map(|t| match t {
                    TaskEntry::Name(name)
                    | TaskEntry::Frame(FrameEntry { frame: name, .. })
                    | TaskEntry::Relative(RelativeEntry { relative: name, .. }) => model.frame_id(name),
                    TaskEntry::Objective(_) => None,
                })
                .collect();
            let mut levels = Vec::new();
            for (k, entry) in self.levels.iter().enumerate() {
                let span = Some(entry.span());
                let entry = entry.get_ref();
                let mut tasks = Vec::with_capacity(entry.tasks.len());
                for (i, t) in entry.tasks.iter().enumerate() {
                    let field = || format!("resolver.level[{k}].tasks[{i}]");
                    tasks.push(task(model, t, gain, &tracked).map_err(|e| FieldError::new(field(), e, span.clone()))?);
                }
                levels.push(LevelSpec {
                    tasks,
                    weight: entry.weight.unwrap_or(1.0),
                    required: entry.required.unwrap_or(false),
                });
            }
            levels
        };
        let mut qp =
            QpResolver::with_world(model, levels, self.settings, world.clone()).map_err(ResolverError::from)?;
        for (k, name) in self.locked.iter().enumerate() {
            let no_joint = || FieldError::new(format!("resolver.locked[{k}]"), format!("no joint `{name}`"), None);
            qp.lock(model.joint_id(name).ok_or_else(no_joint)?);
        }
        Ok(qp)
    }
}

fn task(model: &Model, entry: &TaskEntry, default_gain: f64, tracked: &[FrameId]) -> Result<Box<dyn Task>, String> {
    let frame_task = |name: &str, axes: FrameAxes, gain: f64| -> Result<Box<dyn Task>, String> {
        let f = model.find_frame(name).map_err(|e| e.to_string())?;
        Ok(Box::new(FrameTask::new(model, f, axes, gain)))
    };
    match entry {
        TaskEntry::Name(name) => match objective(model, name, None, Form::default(), None, tracked)? {
            Some(t) => Ok(t),
            None => frame_task(name, FrameAxes::Full, default_gain).map_err(|_| {
                format!(
                    "`{name}` is neither a frame ({}) nor an objective ({OBJECTIVES})",
                    model.frame_names().join(", ")
                )
            }),
        },
        TaskEntry::Frame(FrameEntry { frame, position, orientation, gain }) => {
            let axes = match (position, orientation) {
                (None, None) => FrameAxes::Full,
                (p, o) => FrameAxes::Axes { position: p.unwrap_or([false; 3]), orientation: o.unwrap_or([false; 3]) },
            };
            frame_task(frame, axes, gain.unwrap_or(default_gain))
        }
        TaskEntry::Objective(ObjectiveEntry { objective: name, gain, form, q }) => {
            if form.is_some() && !GRADIENTS.contains(&name.as_str()) {
                return Err(format!("`form` is for the gradient objectives ({}), not `{name}`", GRADIENTS.join(", ")));
            }
            if let Some(q) = q {
                if name != "posture" {
                    return Err(format!("`q` is for `posture`, not `{name}`"));
                }
                if q.len() != model.nq() {
                    return Err(format!("`q` has {} values; the robot has {} joints", q.len(), model.nq()));
                }
                if let Some(x) = q.iter().find(|x| !x.is_finite()) {
                    return Err(format!("`q` must be finite, got {x}"));
                }
            }
            objective(model, name, *gain, form.unwrap_or_default(), q.as_deref(), tracked)?
                .ok_or_else(|| format!("unknown objective `{name}`; objectives are {OBJECTIVES}"))
        }
        TaskEntry::Relative(RelativeEntry { relative, to, gain }) => {
            let frame = model.find_frame(relative).map_err(|e| e.to_string())?;
            let reference = model.find_frame(to).map_err(|e| e.to_string())?;
            if frame == reference {
                return Err(format!("`{relative}` relative to itself"));
            }
            Ok(Box::new(RelativeTask::new(model, frame, reference, gain.unwrap_or(default_gain))))
        }
    }
}

/// The objectives that step along a gradient, and so have two forms.
const GRADIENTS: [&str; 4] = ["manipulability", "clearance", "joint_centering", "posture"];

/// The objective `name` (`None`: no objective has that name), or why this
/// robot cannot have it.
fn objective(
    model: &Model,
    name: &str,
    gain: Option<f64>,
    form: Form,
    posture: Option<&[f64]>,
    tracked: &[FrameId],
) -> Result<Option<Box<dyn Task>>, String> {
    fn shaped<G: JointGoal + Task + 'static>(model: &Model, goal: G, form: Form) -> Box<dyn Task> {
        match form {
            Form::Directional => Box::new(Directional::new(model, goal)),
            Form::Full => Box::new(goal),
        }
    }
    let gain = gain.unwrap_or(1.0);
    Ok(Some(match name {
        "torque" => Box::new(MinTorque),
        "kinetic_energy" => Box::new(MinKineticEnergy),
        "manipulability" => shaped(model, Manipulability::new(model, tracked.to_vec(), gain), form),
        "clearance" => shaped(model, ClearanceObjective { gain }, form),
        "joint_centering" => shaped(model, JointCentering { gain }, form),
        "posture" => match posture {
            Some(q) => shaped(model, PostureTask { q_ref: q.to_vec(), gain }, form),
            None => shaped(model, StartPosture::new(model, gain), form),
        },
        "min_velocity" => Box::new(MinVelocity),
        "min_acceleration" => Box::new(MinAcceleration),
        "momentum" => Box::new(HoldMomentum::new(model)),
        "com" => match HoldCenterOfMass::new(model, gain) {
            Some(task) => Box::new(task),
            None => return Err("`com`: every link of the robot is massless, so it has no centre of mass".into()),
        },
        _ => return Ok(None),
    }))
}
