//! Redundancy resolution: every resolver turns the desired motion of some
//! frames into joint velocities, behind one [`Resolver`] trait.
//!
//! - [`Unified`]: the paper's Eq. 7, θ̇ = J⁺ẋ + (I − J⁺J) z on the stacked
//!   Jacobian of all task frames.
//! - [`WristPartitioned`]: the paper's simplified IK (Eqs. 8–15): wrist
//!   centres by pseudo-inverse, wrist angles in closed form.
//! - [`solve_pose`]: position-level IK for waypoints.

mod ik;
mod nullspace;
mod pinv;
pub mod qp;
pub mod spherical;
mod unified;
mod wrist;

pub use ik::{solve_pose, IkSettings, IkSolution, IkStatus, PoseTarget};
pub use nullspace::NullSpace;
pub use pinv::{PinvInfo, PinvSettings};
pub use qp::{LevelSpec, Mode, QpError, QpResolver, QpSettings, QpSolver};
pub use unified::Unified;
pub use wrist::{NotAWrist, WristPartitioned};

use std::fmt;

use thiserror::Error;

use crate::math::{Se3, Twist};
use crate::model::{FrameId, JointId, Model};

/// The pose feedback gain K (1/s) of every resolver and frame task when
/// none is given: a pose error decays as e^(−K t), to 1/e in 0.1 s.
pub const DEFAULT_GAIN: f64 = 10.0;

/// Settings of the paper's two resolved-rate resolvers, [`Unified`] (Eq. 7)
/// and [`WristPartitioned`] (Eqs. 8–15): θ̇ from the pseudo-inverse of the
/// stacked rows they track (the frames' twists, or the wrist centres'
/// velocities) plus a null-space term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResolvedRateSettings {
    /// Pseudo-inverse of the stacked Jacobian.
    pub pinv: PinvSettings,
    /// Feedback gain K (1/s), used when a target has a pose: on the pose
    /// error, V_ref = V_d + K·log(g_d g⁻¹) (unified), or on the wrist
    /// centres' position error (wrist-partitioned). Default [`DEFAULT_GAIN`].
    pub gain: f64,
    /// The null-space term z (the wrist-partitioned resolver drops its wrist
    /// joints' entries). Default `NullSpace::Zero` (minimum norm).
    pub null_space: NullSpace,
    /// A step counts as solved when its rows' |J θ̇ − ẋ|∞ ≤ tolerance ·
    /// max(1, |ẋ|∞). Default 1e-9.
    pub tolerance: f64,
}

impl Default for ResolvedRateSettings {
    fn default() -> Self {
        Self { pinv: PinvSettings::default(), gain: DEFAULT_GAIN, null_space: NullSpace::Zero, tolerance: 1e-9 }
    }
}

/// The robot's state at the start of a step.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// Joint positions (rad, m), in joint order.
    pub q: Vec<f64>,
    /// Joint velocities of the previous step (rad/s, m/s).
    pub qd: Vec<f64>,
}

impl State {
    /// The robot at `q`, at rest (q̇ = 0).
    pub fn at_rest(q: Vec<f64>) -> Self {
        let n = q.len();
        Self { q, qd: vec![0.0; n] }
    }
}

/// The desired motion of one frame now: a spatial twist (v, ω) and,
/// optionally, the pose it should have, for closed-loop correction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// The task frame the target is for.
    pub frame: FrameId,
    /// Desired spatial twist (v, ω) of the frame, ġ g⁻¹ in the space frame (m/s, rad/s).
    pub twist: Twist,
    /// Desired pose of the frame in the space frame now, if the resolver
    /// should correct drift towards it (closed-loop IK).
    pub pose: Option<Se3>,
}

/// Why a step returned zero velocity instead of a solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Failure {
    /// The step length `dt` (s) is not finite and positive.
    NonPositiveDt(f64),
    /// q or q̇ does not have one entry per joint.
    StateLength {
        /// Length of q given.
        q: usize,
        /// Length of q̇ given.
        qd: usize,
        /// Number of joints of the model.
        joints: usize,
    },
    /// Two targets for the same frame in one step.
    DuplicateTarget {
        /// The frame targeted twice.
        frame: FrameId,
    },
    /// q or q̇ has a NaN or infinite entry.
    NonFiniteState,
    /// A target's twist or pose has a NaN or infinite entry.
    NonFiniteTarget {
        /// The frame of that target.
        frame: FrameId,
    },
    /// A target names a frame the resolver was not set up for.
    UnknownTarget {
        /// The frame named.
        frame: FrameId,
    },
    /// The resolver needs the target pose of this frame.
    MissingPose {
        /// The frame whose target has no pose.
        frame: FrameId,
    },
    /// The wrist of this frame is at (or within tolerance of) its singularity:
    /// the first and last wrist axes line up.
    WristSingular {
        /// The frame the wrist carries.
        frame: FrameId,
    },
    /// No wrist angles give the target orientation (non-orthogonal wrist).
    WristUnreachable {
        /// The frame the wrist carries.
        frame: FrameId,
    },
    /// The SVD did not converge or the result was not finite.
    Numerical,
    /// The QP solver found no solution for level 1 (the hard constraints
    /// conflict, or it did not converge).
    Solver,
}

/// Why a level of a step was not met.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shortfall {
    /// Its rows lost rank (a singularity): `rank` of `rows`.
    Rank {
        /// Numerical rank of the level's rows.
        rank: usize,
        /// Number of rows of the level.
        rows: usize,
    },
    /// Its rows kept full rank, but the damped pseudo-inverse of the unified
    /// and wrist resolvers (damping λ > 0) shortens the step, trading the
    /// residual for smaller velocities.
    Damped {
        /// The damping λ.
        damping: f64,
    },
    /// The hard limits keep it from being met. (Below level 1: the answer
    /// sits on some bound or damper, and the levels above may share the
    /// blame.)
    Limits,
    /// A required level below the first is not met and no bound or damper
    /// is active: the directions the levels above leave it (or its own rows'
    /// rank in them) do not reach its targets.
    Priority,
    /// The hard constraints could not all hold: acceleration bounds gave
    /// way, or a damper or a free joint's row was kept at its least
    /// violation (the QP's report says which).
    Conflict,
    /// The solver did not finish it; θ̇ is the optimum of the levels above.
    Unsolved,
    /// A joint starts outside its position limits (the QP's report says
    /// which): it heads back as fast as its velocity and acceleration bounds
    /// allow, and the tasks get what the other joints can do.
    OutsideLimits,
}

/// The outcome of a step, never to be ignored.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Status {
    /// The tasks that must be met are, to tolerance, and every level is
    /// solved. For the QP these are level 1's tasks and those of the levels
    /// marked required (`LevelSpec::required`); the other levels are
    /// optimised as far as the levels above leave room, not judged (their
    /// residuals are in `QpReport::task_residuals`).
    Solved,
    /// The best that could be done: the tasks of `level` (0 is the first)
    /// were not met, or not solved, for the reason `cause`; `residual` is
    /// their |A θ̇ − b|∞.
    Degraded {
        /// The first level not met (0 is the first).
        level: usize,
        /// |A θ̇ − b|∞ of that level, in the units of its rows.
        residual: f64,
        /// Why it was not met.
        cause: Shortfall,
    },
    /// No solution; `qd` is zero.
    Failed(Failure),
}

impl Status {
    /// `"solved"`, `"degraded"` or `"failed"`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Solved => "solved",
            Status::Degraded { .. } => "degraded",
            Status::Failed(_) => "failed",
        }
    }

    /// Is this [`Status::Solved`]?
    pub fn is_solved(&self) -> bool {
        matches!(self, Status::Solved)
    }
}

/// Frames by index: `frame #3`.
impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.write(f, &|f, frame| write!(f, "frame #{}", frame.index()))
    }
}

/// A [`Status`] in words with the model's frame names, from
/// [`Status::named`].
pub struct NamedStatus<'a> {
    status: &'a Status,
    model: &'a Model,
}

impl fmt::Display for NamedStatus<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.status.write(f, &|f, frame| match self.model.frames().get(frame.index()) {
            Some(named) => write!(f, "frame `{}`", named.name),
            None => write!(f, "frame #{}", frame.index()),
        })
    }
}

type FrameWords<'f> = dyn Fn(&mut fmt::Formatter<'_>, FrameId) -> fmt::Result + 'f;

/// `before`, the frame in words, `after`.
fn framed(f: &mut fmt::Formatter<'_>, frame: &FrameWords<'_>, before: &str, i: FrameId, after: &str) -> fmt::Result {
    f.write_str(before)?;
    frame(f, i)?;
    f.write_str(after)
}

impl Status {
    /// The status in words, naming frames as `model` does (`frame `E2``)
    /// where [`Display`](fmt::Display) gives their index.
    pub fn named<'a>(&'a self, model: &'a Model) -> NamedStatus<'a> {
        NamedStatus { status: self, model }
    }

    fn write(&self, f: &mut fmt::Formatter<'_>, frame: &FrameWords<'_>) -> fmt::Result {
        match self {
            Status::Solved => write!(f, "solved"),
            Status::Degraded { level, residual, cause } => {
                let level = level + 1;
                match cause {
                    Shortfall::Rank { rank, rows } => {
                        write!(f, "degraded: level {level} lost rank ({rank} of {rows} rows), residual {residual:.3e}")
                    }
                    Shortfall::Damped { damping } => write!(
                        f,
                        "degraded: level {level} is damped (damping {damping}, full rank), residual {residual:.3e}"
                    ),
                    Shortfall::Limits => write!(
                        f,
                        "degraded: level {level} cannot be met within the hard limits, residual {residual:.3e}"
                    ),
                    Shortfall::Priority => write!(
                        f,
                        "degraded: level {level} cannot be met in what the levels above leave (no limit active), \
                         residual {residual:.3e}"
                    ),
                    Shortfall::Conflict => write!(
                        f,
                        "degraded: the hard constraints conflict (acceleration bounds gave way), level {level} \
                         residual {residual:.3e}"
                    ),
                    Shortfall::OutsideLimits => write!(
                        f,
                        "degraded: a joint starts outside its limits and heads back, level {level} residual \
                         {residual:.3e}"
                    ),
                    Shortfall::Unsolved => {
                        write!(
                            f,
                            "degraded: level {level} was not solved (the levels above were), residual {residual:.3e}"
                        )
                    }
                }
            }
            Status::Failed(why) => match why {
                Failure::NonPositiveDt(dt) => write!(f, "failed: dt must be finite and positive, got {dt}"),
                Failure::NonFiniteState => write!(f, "failed: the state has a non-finite value"),
                Failure::StateLength { q, qd, joints } => {
                    write!(f, "failed: q has {q} and q̇ {qd} entries; the model has {joints} joints")
                }
                Failure::DuplicateTarget { frame: i } => framed(f, frame, "failed: ", *i, " has two targets"),
                Failure::NonFiniteTarget { frame: i } => framed(f, frame, "failed: target of ", *i, " is not finite"),
                Failure::UnknownTarget { frame: i } => {
                    framed(f, frame, "failed: ", *i, " is not a task of this resolver")
                }
                Failure::MissingPose { frame: i } => framed(f, frame, "failed: ", *i, " needs a target pose"),
                Failure::WristSingular { frame: i } => framed(f, frame, "failed: the wrist of ", *i, " is singular"),
                Failure::WristUnreachable { frame: i } => {
                    framed(f, frame, "failed: no wrist angles reach the orientation of ", *i, "")
                }
                Failure::Numerical => write!(f, "failed: numerical breakdown"),
                Failure::Solver => write!(f, "failed: the QP solver found no solution for level 1"),
            },
        }
    }
}

/// How a step was computed, beside its answer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepInfo {
    /// Iterations of the iterative solvers (the QP's active-set method and
    /// clarabel); 0 for a step in closed form.
    pub iterations: u32,
    /// Did the QP need clarabel, its last resort?
    pub clarabel: bool,
}

/// The result of a step: joint velocities, status and the largest task
/// velocity residual |J θ̇ − ẋ|∞ of the first level.
#[derive(Clone, Debug, PartialEq)]
pub struct StepResult {
    /// Joint velocities for the step (rad/s, m/s), in joint order; zero on failure.
    pub qd: Vec<f64>,
    /// Solved, degraded or failed, and why.
    pub status: Status,
    /// |J θ̇ − ẋ|∞ of the first level (m/s, rad/s); +∞ on failure.
    pub residual: f64,
    /// Iterations and solver used.
    pub info: StepInfo,
}

impl StepResult {
    /// A solved result with zero velocity for `nq` joints, the buffer a
    /// resolver fills each step.
    pub fn new(nq: usize) -> Self {
        Self { qd: vec![0.0; nq], status: Status::Solved, residual: 0.0, info: StepInfo::default() }
    }

    fn fail(&mut self, why: Failure) -> &StepResult {
        self.qd.fill(0.0);
        self.status = Status::Failed(why);
        self.residual = f64::INFINITY;
        self
    }
}

/// A redundancy resolver. Built once for a model and a set of task frames;
/// `step` is called every control period and does not allocate.
pub trait Resolver {
    /// A short name: `unified`, `wrist`, …
    fn name(&self) -> &'static str;

    /// Joint velocities that realise `targets` (a subset of the resolver's
    /// frames) from `state` over a period `dt` (s).
    fn step(&mut self, model: &Model, state: &State, targets: &[Target], dt: f64) -> &StepResult;

    /// Holds joint `j` still from the next step on, as after an actuator
    /// fault; an error if this resolver cannot (only the QP can).
    fn lock_joint(&mut self, _j: JointId) -> Result<(), ResolverError> {
        Err(ResolverError::Unsupported { resolver: self.name(), what: "lock a joint" })
    }

    /// Lets joint `j` swing freely from the next step on, with viscous
    /// `damping`, as after an actuator fault that leaves it limp; an error if
    /// this resolver cannot (only the QP can).
    fn release_joint(&mut self, _model: &Model, _j: JointId, _damping: f64) -> Result<(), ResolverError> {
        Err(ResolverError::Unsupported { resolver: self.name(), what: "let a joint swing freely" })
    }

    /// The QP resolver behind this one, if it is one: its last step's
    /// [`QpResolver::report`] (levels, active bounds, dampers, clearance,
    /// timings), its level names and its clearance pairs, for a caller that
    /// holds a `dyn Resolver` built from a problem file.
    fn as_qp(&self) -> Option<&QpResolver> {
        None
    }
}

/// Why a resolver could not be built or changed.
#[derive(Debug, Error)]
pub enum ResolverError {
    /// A QP resolver could not be built or changed.
    #[error(transparent)]
    Qp(#[from] QpError),
    /// A task frame's branch does not end in a spherical wrist.
    #[error(transparent)]
    NotAWrist(#[from] NotAWrist),
    /// The resolver cannot do what was asked.
    #[error("the {resolver} resolver cannot {what}; the QP resolver can")]
    Unsupported {
        /// The resolver's [`Resolver::name`].
        resolver: &'static str,
        /// What was asked, in words (`lock a joint`, …).
        what: &'static str,
    },
}

/// Checks the inputs every resolver needs; `frames` are its task frames.
pub(crate) fn check_inputs(
    model: &Model,
    state: &State,
    targets: &[Target],
    frames: &[FrameId],
    dt: f64,
) -> Result<(), Failure> {
    if state.q.len() != model.nq() || state.qd.len() != model.nq() {
        return Err(Failure::StateLength { q: state.q.len(), qd: state.qd.len(), joints: model.nq() });
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Failure::NonPositiveDt(dt));
    }
    if !state.q.iter().chain(&state.qd).all(|x| x.is_finite()) {
        return Err(Failure::NonFiniteState);
    }
    for (k, t) in targets.iter().enumerate() {
        if !frames.contains(&t.frame) {
            return Err(Failure::UnknownTarget { frame: t.frame });
        }
        if targets[..k].iter().any(|u| u.frame == t.frame) {
            return Err(Failure::DuplicateTarget { frame: t.frame });
        }
        let pose_ok = t.pose.is_none_or(|g| g.rotation.iter().chain(g.translation.iter()).all(|x| x.is_finite()));
        if !pose_ok || !t.twist.iter().all(|x| x.is_finite()) {
            return Err(Failure::NonFiniteTarget { frame: t.frame });
        }
    }
    Ok(())
}

/// The reference twist of a target: V_d + K·log(g_d g⁻¹) when a pose is
/// given (closed-loop IK), V_d alone otherwise.
pub(crate) fn reference_twist(target: &Target, current: &Se3, gain: f64) -> Twist {
    match target.pose {
        Some(gd) => target.twist + (gd * current.inverse()).log() * gain,
        None => target.twist,
    }
}
