//! The QP resolver: every step, joint velocities that track the frame
//! targets while joint limits hold exactly, with secondary goals met in the
//! order the configuration ranks them.
//!
//! A level is a set of tasks (rows A θ̇ ≈ b, weighted within the level).
//! Strict mode solves the levels lexicographically: each level's optimum
//! within the optimum set of the levels above, then the least |θ̇|; weighted
//! mode merges all tasks into one level for comparison. Hard constraints
//! hold at every level: the joint box of `bounds` (velocity, position after
//! integration, acceleration, locked joints), the clearance dampers of the
//! pairs in influence ([`Clearance`]) and the rows of joints a fault let go
//! (`free`).
//!
//! How a step is solved (`hierarchy`):
//! - the equality cascade in closed form (`cascade`): when its θ̇ keeps
//!   every bound it is the exact answer;
//! - otherwise a primal active-set method (`active_set`), level by level in
//!   the null space of the levels above, from the face the last step's
//!   answer sat on, after a feasibility phase when the start breaks a damper
//!   or a free joint's row (`feasibility`): exact to rounding, with a budget;
//! - clarabel (`fallback`), built once with a fixed pattern and updated in
//!   place, only for the levels the budget did not reach.
//!
//! The rows of the hard constraints are written once per step (`hard`); each
//! level's are written by its tasks ([`Task`]).

mod active_set;
mod bounds;
mod cascade;
mod dense;
mod fallback;
mod feasibility;
mod free;
mod hard;
mod hierarchy;
mod normal;
mod report;
mod tasks;
mod tolerance;

use crate::geometry::{Clearance, World};
pub use report::{ActiveBound, ActiveClearance, Conflicts, LevelOutcome, LevelReport, QpReport};
pub use tasks::{
    ClearanceObjective, Directional, FrameAxes, FrameTask, HoldCenterOfMass, HoldMomentum, JointCentering, JointGoal,
    Manipulability, MinAcceleration, MinKineticEnergy, MinTorque, MinVelocity, Needs, PostureTask, RelativeTask,
    StartPosture, Task, TaskContext,
};

use std::time::Instant;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::{Mat, Par};
use nalgebra::DMatrix;
use thiserror::Error;

use super::{check_inputs, Failure, Resolver, ResolverError, Shortfall, State, Status, StepResult, Target};
use crate::dynamics::{mass_matrix_and_bias_into, DynData};
use crate::kinematics::{forward_kinematics, StackedJacobian};
use crate::model::{FrameId, JointId, Model};
use fallback::{Layout, LevelQp, Row};
use free::FreeJoints;
use hard::Hard;
use hierarchy::Hierarchy;

/// Which solver decides the levels (`solver = "active_set"` or
/// `"clarabel"` in a problem file's `[resolver]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize), serde(rename_all = "snake_case"))]
pub enum QpSolver {
    /// The closed-form cascade where no bound is in the way, else the
    /// active-set method, with clarabel as the last resort.
    ActiveSet,
    /// clarabel for every level: the independent reference the active-set
    /// method is tested against (slower, and its levels hold the ones above
    /// within `level_tolerance`, not exactly).
    Clarabel,
}

/// How the levels are combined.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The levels in strict order: each keeps the optimum of the levels above.
    Strict,
    /// One level with every task weighted by its level's weight.
    Weighted,
}

/// Settings of the QP resolver; the defaults are the measured ones.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpSettings {
    /// Strict priorities or one weighted QP. Default [`Mode::Strict`].
    pub mode: Mode,
    /// Default [`QpSolver::ActiveSet`].
    pub solver: QpSolver,
    /// clarabel's ε of the ½ ε |θ̇|² term that keeps each level's QP
    /// strictly convex. Default 1e-9.
    pub regularization: f64,
    /// How far (absolute, plus the same relative) clarabel may move a higher
    /// level's task velocity rows from their optimum. Default 1e-7.
    pub level_tolerance: f64,
    /// Width of the zone before a position limit in which a joint is slowed
    /// down (rad or m). Default 0.1.
    pub limit_zone: f64,
    /// Level-1 tasks count as met when |A θ̇ − b|∞ ≤ (task_tolerance +
    /// 2 level_tolerance) · max(1, |b|∞). Default 1e-8.
    pub task_tolerance: f64,
    /// Singular values (and pivots) below rcond · the largest are dropped
    /// in the cascade and the active-set method. Default 1e-9.
    pub rcond: f64,
    /// clarabel's iteration limit per level. Default 50.
    pub max_iterations: u32,
    /// clarabel's gap and feasibility tolerances. Default 1e-9.
    pub tolerance: f64,
    /// clarabel's iterative refinement of the KKT solves. Default on.
    pub iterative_refinement: bool,
    /// Start the active-set method from the face the last step's answer sat
    /// on, while faces hold from step to step (off: from the cascade's
    /// answer clamped onto the box). Default on.
    pub warm_start: bool,
}

impl Default for QpSettings {
    fn default() -> Self {
        Self {
            mode: Mode::Strict,
            solver: QpSolver::ActiveSet,
            regularization: 1e-9,
            level_tolerance: 1e-7,
            limit_zone: 0.1,
            task_tolerance: 1e-8,
            rcond: 1e-9,
            max_iterations: 50,
            tolerance: 1e-9,
            iterative_refinement: true,
            warm_start: true,
        }
    }
}

/// Why a QP resolver could not be built or changed.
#[derive(Debug, Error)]
pub enum QpError {
    /// No level has a task.
    #[error("the QP resolver needs at least one task")]
    NoTasks,
    /// A level's weight is not finite and positive.
    #[error("task `{task}`: weight must be finite and positive, got {weight}")]
    Weight {
        /// The first task of the level.
        task: String,
        /// The weight given.
        weight: f64,
    },
    /// Two tasks track the same frame (name given).
    #[error("frame `{0}` has two tasks")]
    FrameTwice(String),
    /// [`QpResolver::release`] was given a negative or non-finite damping.
    #[error("joint `{joint}`: damping must be finite and ≥ 0, got {damping}")]
    Damping {
        /// The joint to release.
        joint: String,
        /// The damping given (N·m·s/rad, or N·s/m).
        damping: f64,
    },
    /// clarabel refused to set up a level's QP.
    #[error("clarabel refused a level: {0}")]
    Clarabel(#[from] clarabel::solver::SolverError),
    /// clarabel's presolve changed a level's sparsity pattern, so it cannot
    /// be updated in place every step.
    #[error("clarabel changed the problem's structure; in-place updates are impossible")]
    Pattern,
}

/// The rows of the last step's problem as the hierarchy solved them, to
/// check an answer with another method: min |A_k θ̇ − b_k| for each level k
/// in order (rows scaled by √w), each keeping the rows `kept` of the levels
/// above at their optimum, then the least |θ̇|, subject to
/// `lower ≤ θ̇ ≤ upper`, `dampers · θ̇ ≤ damper_bounds` and
/// `free · θ̇ = free_b`.
pub struct QpProblem<'a> {
    /// The joint box's lower velocity bounds, one per joint.
    pub lower: &'a [f64],
    /// The joint box's upper velocity bounds.
    pub upper: &'a [f64],
    /// One row per clearance damper in use.
    pub dampers: faer::MatRef<'a, f64>,
    /// The dampers' right-hand sides.
    pub damper_bounds: &'a [f64],
    /// One row per freed joint: its zero-torque condition.
    pub free: faer::MatRef<'a, f64>,
    /// The freed joints' right-hand sides.
    pub free_b: &'a [f64],
    /// The levels, highest priority first.
    pub levels: Vec<QpLevel<'a>>,
}

/// One level of a [`QpProblem`].
pub struct QpLevel<'a> {
    /// The level's rows, scaled by √w.
    pub a: faer::MatRef<'a, f64>,
    /// Their targets, scaled alike.
    pub b: &'a [f64],
    /// The rows the levels below keep: `a` itself, or fewer.
    pub kept: faer::MatRef<'a, f64>,
}

/// One priority level as configured: its tasks, for weighted mode its
/// weight, and whether a step's status judges it.
pub struct LevelSpec {
    /// The level's tasks, met together in least squares.
    pub tasks: Vec<Box<dyn Task>>,
    /// The tasks' weight in weighted mode (ignored in strict mode).
    pub weight: f64,
    /// Must the level be met for a step to be [`Status::Solved`]? Level 1
    /// always must; a level below it is otherwise optimised as far as the
    /// levels above leave room, its residual reported but not judged. In
    /// weighted mode the one QP is judged whole.
    pub required: bool,
}

impl LevelSpec {
    /// A level of `tasks` with weight 1, not required below level 1.
    pub fn new(tasks: Vec<Box<dyn Task>>) -> Self {
        Self { tasks, weight: 1.0, required: false }
    }

    /// The same level, required: a step that falls short of it is
    /// [`Status::Degraded`] at this level (the end effectors' tracking below
    /// a free-flying base's momentum, say).
    pub fn required(self) -> Self {
        Self { required: true, ..self }
    }
}

struct Level {
    tasks: Vec<Box<dyn Task>>,
    /// Judged by the step's status (level 1 always is).
    required: bool,
    /// First row of each task.
    offsets: Vec<usize>,
    rows: usize,
    row_weight: Vec<f64>,
    /// √ of each row's weight, the factor of its scaled row.
    row_scale: Vec<f64>,
    a: Mat<f64>,
    b: Vec<f64>,
    /// The rows scaled by √w, as the level minimises them.
    scaled_a: Mat<f64>,
    scaled_b: Vec<f64>,
    /// The rows the levels below keep, when fewer than its own (see
    /// [`Task::kept_rows`]); `None`: all of `a`.
    kept: Option<Mat<f64>>,
    /// Those rows at this level's optimum, held by clarabel's levels below.
    achieved: Vec<f64>,
    qp: LevelQp,
}

/// A level's task rows: its tasks, the first row of each and the rows'
/// weights.
struct TaskRows<'a> {
    tasks: &'a [Box<dyn Task>],
    offsets: &'a [usize],
    row_weight: &'a [f64],
}

impl TaskRows<'_> {
    fn pattern(&self, model: &Model, row: usize, joint: JointId) -> bool {
        let k = self.offsets.iter().rposition(|&o| o <= row).unwrap_or(0);
        self.tasks[k].pattern(model, row - self.offsets[k], joint)
    }
}

impl Level {
    fn task_rows(&self) -> TaskRows<'_> {
        TaskRows { tasks: &self.tasks, offsets: &self.offsets, row_weight: &self.row_weight }
    }

    /// The rows the levels below keep.
    fn kept(&self) -> faer::MatRef<'_, f64> {
        self.kept.as_ref().map_or(self.a.as_ref(), |k| k.as_ref())
    }

    /// Can kept row `r` have a coefficient on `joint`?
    fn kept_pattern(&self, model: &Model, r: usize, joint: JointId) -> bool {
        self.kept.is_some() || self.task_rows().pattern(model, r, joint)
    }
}

/// A level's clarabel QP below the levels `above` (see [`Layout`]).
fn level_qp(
    model: &Model,
    own: &TaskRows<'_>,
    above: &[Level],
    dampers: usize,
    free: &FreeJoints,
    settings: &QpSettings,
) -> Result<LevelQp, QpError> {
    let higher: Vec<(usize, usize)> =
        above.iter().enumerate().flat_map(|(i, l)| (0..l.kept().nrows()).map(move |r| (i, r))).collect();
    let layout =
        Layout { tasks: own.row_weight.len(), joints: model.nq(), held: higher.len(), dampers, free: free.rows() };
    let pattern = |row: Row, c: usize| -> bool {
        let joint = JointId::new(c);
        match row {
            Row::Task(r) => own.pattern(model, r, joint),
            Row::Upper(j) | Row::Lower(j) => j == c,
            Row::Held(i) => {
                let (l, r) = higher[i];
                above[l].kept_pattern(model, r, joint)
            }
            Row::Damper(_) => true,
            Row::Free(r) => free.pattern(model, r, joint),
        }
    };
    LevelQp::new(layout, own.row_weight, pattern, settings)
}

/// The QP resolver: joint velocities that meet the levels' tasks in
/// priority order while every hard bound holds. Build it once (the
/// factorisations and clarabel's patterns are made here), then call
/// [`Resolver::step`] each control period; see the module docs.
pub struct QpResolver {
    levels: Vec<Level>,
    frames: Vec<FrameId>,
    settings: QpSettings,
    needs: Needs,
    stacked: StackedJacobian,
    /// Also holds the step's kinematics, so that one forward pass serves the
    /// tasks and the dynamics.
    dynamics: DynData,
    mass: DMatrix<f64>,
    bias: Vec<f64>,
    mass_factor: Mat<f64>,
    factor_mem: MemBuffer,
    clearance: Clearance,
    hard: Hard,
    locked: Vec<bool>,
    hierarchy: Hierarchy,
    x: Vec<f64>,
    /// A level's rows times θ̇.
    ax: Vec<f64>,
    /// clarabel's answer before it is checked.
    y: Vec<f64>,
    result: StepResult,
    report: QpReport,
}

impl QpResolver {
    /// Builds every level's QP once. The frames of the frame tasks are the
    /// frames this resolver accepts targets for.
    pub fn new(model: &Model, levels: Vec<LevelSpec>, settings: QpSettings) -> Result<Self, QpError> {
        Self::with_world(model, levels, settings, World::default())
    }

    /// As [`new`](Self::new), with clearance kept between the bodies of `world`.
    pub fn with_world(
        model: &Model,
        levels: Vec<LevelSpec>,
        settings: QpSettings,
        world: World,
    ) -> Result<Self, QpError> {
        let n = model.nq();
        let clearance = Clearance::new(model, world);
        let dampers = clearance.capacity();
        // Each level as its (task, weight of its rows) and whether the
        // step's status judges it: level 1 always, weighted mode's one QP whole.
        type Group = (Vec<(Box<dyn Task>, f64)>, bool);
        let grouped: Vec<Group> = match settings.mode {
            Mode::Strict => levels
                .into_iter()
                .enumerate()
                .map(|(k, l)| (l.tasks.into_iter().map(|t| (t, 1.0)).collect(), k == 0 || l.required))
                .collect(),
            Mode::Weighted => {
                vec![(levels.into_iter().flat_map(|l| l.tasks.into_iter().map(move |t| (t, l.weight))).collect(), true)]
            }
        };
        if grouped.iter().all(|(l, _)| l.is_empty()) {
            return Err(QpError::NoTasks);
        }
        let mut frames: Vec<FrameId> = Vec::new();
        let mut needs = Needs::default();
        for (t, w) in grouped.iter().flat_map(|(l, _)| l) {
            if !(w.is_finite() && *w > 0.0) {
                return Err(QpError::Weight { task: t.name().to_string(), weight: *w });
            }
            if let Some(f) = t.frame() {
                if frames.contains(&f) {
                    return Err(QpError::FrameTwice(model.frame(f).name.clone()));
                }
                frames.push(f);
            }
            needs.dynamics |= t.needs().dynamics;
            needs.mass_factor |= t.needs().mass_factor;
        }

        let hard = Hard::new(n, dampers);
        let mut built: Vec<Level> = Vec::with_capacity(grouped.len());
        for (group, required) in grouped {
            let mut offsets = Vec::new();
            let mut row_weight = Vec::new();
            let mut tasks = Vec::new();
            for (t, w) in group {
                offsets.push(row_weight.len());
                row_weight.extend(std::iter::repeat_n(w, t.rows(model)));
                tasks.push(t);
            }
            let rows = row_weight.len();
            let kept_rows: usize = tasks.iter().map(|t| t.kept_rows(model).unwrap_or(t.rows(model))).sum();
            let keeps_fewer = tasks.iter().any(|t| t.kept_rows(model).is_some());
            let own = TaskRows { tasks: &tasks, offsets: &offsets, row_weight: &row_weight };
            let qp = level_qp(model, &own, &built, dampers, &hard.free, &settings)?;
            built.push(Level {
                tasks,
                required,
                offsets,
                rows,
                row_scale: row_weight.iter().map(|w| w.sqrt()).collect(),
                row_weight,
                a: Mat::zeros(rows, n),
                b: vec![0.0; rows],
                scaled_a: Mat::zeros(rows, n),
                scaled_b: vec![0.0; rows],
                kept: keeps_fewer.then(|| Mat::zeros(kept_rows, n)),
                achieved: vec![0.0; kept_rows],
                qp,
            });
        }
        let level_rows: Vec<usize> = built.iter().map(|l| l.rows).collect();
        let tasks = built.iter().map(|l| l.tasks.len()).sum();
        let report = QpReport {
            levels: Vec::with_capacity(built.len()),
            active: Vec::with_capacity(2 * n),
            active_clearance: Vec::with_capacity(dampers),
            task_residuals: Vec::with_capacity(tasks),
            min_clearance: f64::INFINITY,
            conflicts: Conflicts {
                braking: Vec::with_capacity(n),
                outside: Vec::with_capacity(n),
                released: Vec::with_capacity(n),
                dampers: Vec::with_capacity(dampers),
                free_residual: 0.0,
            },
            ..QpReport::default()
        };
        Ok(Self {
            stacked: StackedJacobian::new(model, &frames),
            frames,
            hierarchy: Hierarchy::new(n, dampers, n, &level_rows, settings.rcond),
            levels: built,
            clearance,
            hard,
            settings,
            needs,
            dynamics: DynData::new(model),
            mass: DMatrix::zeros(n, n),
            bias: vec![0.0; n],
            mass_factor: Mat::zeros(n, n),
            factor_mem: MemBuffer::new(cholesky_in_place_scratch::<f64>(n, Par::Seq, Default::default())),
            locked: vec![false; n],
            x: vec![0.0; n],
            ax: vec![0.0; level_rows.iter().copied().max().unwrap_or(0)],
            y: vec![0.0; n],
            result: StepResult::new(n),
            report,
        })
    }

    /// Locks joint `j` (an actuator failure): from the next step θ̇_j = 0 and
    /// the remaining redundancy serves the tasks.
    pub fn lock(&mut self, j: JointId) {
        self.hard.free.hold(j);
        self.locked[j.index()] = true;
        self.hierarchy.face.clear(); // the last step's face was another problem's
    }

    /// Lets joint `j` move again after [`lock`](Self::lock).
    pub fn unlock(&mut self, j: JointId) {
        self.locked[j.index()] = false;
        self.hierarchy.face.clear();
    }

    /// Frees joint `j` (an actuator failure that leaves it limp): from the
    /// next step no torque but viscous `damping` ≥ 0 (N·m·s/rad, N·s/m for a
    /// prismatic joint) acts on it, the dynamics decide how it moves, and the
    /// other joints serve the tasks knowing that. Rebuilds the levels' QPs
    /// the first time a joint is freed: set-up, not a step.
    pub fn release(&mut self, model: &Model, j: JointId, damping: f64) -> Result<(), QpError> {
        if !(damping.is_finite() && damping >= 0.0) {
            return Err(QpError::Damping { joint: model.joint(j).name.clone(), damping });
        }
        let mut free = self.hard.free.clone();
        if free.free(j, damping) {
            // Every level's QP with the new row, or none if one fails.
            let (levels, dampers, settings) = (&self.levels, self.clearance.capacity(), &self.settings);
            let qps = (0..levels.len())
                .map(|k| level_qp(model, &levels[k].task_rows(), &levels[..k], dampers, &free, settings))
                .collect::<Result<Vec<_>, _>>()?;
            for (level, qp) in self.levels.iter_mut().zip(qps) {
                level.qp = qp;
            }
        }
        self.hard.free = free;
        self.locked[j.index()] = false;
        self.hierarchy.face.clear();
        Ok(())
    }

    /// Is joint `j` swinging freely?
    pub fn is_free(&self, j: JointId) -> bool {
        self.hard.free.is_free(j)
    }

    /// Which joints are held still, one flag per joint.
    pub fn locked(&self) -> &[bool] {
        &self.locked
    }

    /// The settings it was built with.
    pub fn settings(&self) -> &QpSettings {
        &self.settings
    }

    /// The frames this resolver tracks.
    pub fn frames(&self) -> &[FrameId] {
        &self.frames
    }

    /// Per-level residuals, iterations and timings, and the active bounds, of
    /// the last step.
    pub fn report(&self) -> &QpReport {
        &self.report
    }

    /// Names of each level's tasks, for reports.
    pub fn level_names(&self) -> Vec<Vec<String>> {
        self.levels.iter().map(|l| l.tasks.iter().map(|t| t.name().to_string()).collect()).collect()
    }

    /// The watched pairs and their proximities at the last step.
    pub fn clearance(&self) -> &Clearance {
        &self.clearance
    }

    /// The rows of the last step's problem (see [`QpProblem`]).
    pub fn problem(&self) -> QpProblem<'_> {
        let hard = &self.hard;
        QpProblem {
            lower: &hard.lower,
            upper: &hard.upper,
            dampers: hard.normal.as_ref().subrows(0, hard.dampers),
            damper_bounds: &hard.bound[..hard.dampers],
            free: hard.free.a.as_ref(),
            free_b: &hard.free.b,
            levels: self
                .levels
                .iter()
                .map(|l| QpLevel { a: l.scaled_a.as_ref(), b: &l.scaled_b, kept: l.kept() })
                .collect(),
        }
    }

    /// Lower and upper joint-velocity bounds the last step kept (the
    /// acceleration bounds of joints a conflict released opened as far as
    /// it needed).
    pub fn bounds(&self) -> (&[f64], &[f64]) {
        (&self.hard.lower, &self.hard.upper)
    }

    /// Level `k`'s rows are met at the returned θ̇: |A θ̇ − b|∞ within the
    /// task tolerance, scaled by max(1, |b|∞). Lower levels may move them
    /// within clarabel's band: that is still met.
    fn met(&self, k: usize) -> bool {
        let scale = self.levels[k].b.iter().fold(1.0f64, |m, b| m.max(b.abs()));
        let met = (self.settings.task_tolerance + 2.0 * self.settings.level_tolerance) * scale;
        self.report.levels[k].residual <= met
    }

    /// The status once level 1 is met: the first level below it, in order,
    /// that the solver did not finish or that is required and not met.
    fn below_first(&self, failed: Option<usize>) -> Status {
        for k in 1..self.levels.len() {
            let residual = self.report.levels[k].residual;
            if failed == Some(k) {
                return Status::Degraded { level: k, residual, cause: Shortfall::Unsolved };
            }
            if self.levels[k].required && !self.met(k) {
                let limited = !self.report.active.is_empty() || !self.report.active_clearance.is_empty();
                let cause = if limited { Shortfall::Limits } else { Shortfall::Priority };
                return Status::Degraded { level: k, residual, cause };
            }
        }
        Status::Solved
    }

    fn write_tasks(&mut self, model: &Model, state: &State, targets: &[Target], dt: f64) {
        let ctx = TaskContext {
            model,
            kin: &self.dynamics.kin,
            stacked: &self.stacked,
            q: &state.q,
            qd_prev: &state.qd,
            dt,
            targets,
            mass: mass_view(&self.mass),
            bias: &self.bias,
            mass_factor: self.mass_factor.as_ref(),
            clearance: &self.clearance,
        };
        for level in &mut self.levels {
            level.a.fill(0.0);
            level.b.fill(0.0); // a task with no target this step writes nothing
            for (k, task) in level.tasks.iter_mut().enumerate() {
                let (start, rows) = (level.offsets[k], task.rows(model));
                task.write(&ctx, level.a.as_mut().subrows_mut(start, rows), &mut level.b[start..start + rows]);
            }
            if let Some(kept) = &mut level.kept {
                kept.fill(0.0);
                let mut row = 0;
                for (k, task) in level.tasks.iter().enumerate() {
                    let (start, rows) = (level.offsets[k], task.rows(model));
                    let count = task.kept_rows(model).unwrap_or(rows);
                    let mut into = kept.as_mut().subrows_mut(row, count);
                    match task.kept_rows(model) {
                        Some(_) => task.write_kept(into),
                        None => into.copy_from(level.a.as_ref().subrows(start, rows)),
                    }
                    row += count;
                }
            }
            // A locked joint cannot move: without its column the cascade
            // solves the problem of the joints that remain.
            for (c, _) in self.locked.iter().enumerate().filter(|(_, &l)| l) {
                level.a.col_mut(c).fill(0.0);
                if let Some(kept) = &mut level.kept {
                    kept.col_mut(c).fill(0.0);
                }
            }
            for r in 0..level.rows {
                level.scaled_b[r] = level.row_scale[r] * level.b[r];
            }
            for c in 0..model.nq() {
                let (from, to) = (level.a.col_as_slice(c), level.scaled_a.col_as_slice_mut(c));
                for ((s, a), w) in to.iter_mut().zip(from).zip(&level.row_scale) {
                    *s = w * a;
                }
            }
        }
    }

    /// Every level: the first level not solved, if any, and the rank of
    /// level 1.
    fn solve_levels(&mut self) -> (Option<usize>, usize) {
        self.report.levels.clear();
        for _ in 0..self.levels.len() {
            self.report.levels.push(LevelReport {
                residual: 0.0,
                error: 0.0,
                iterations: 0,
                outcome: LevelOutcome::Skipped,
                micros: 0.0,
            });
        }
        if self.settings.solver == QpSolver::Clarabel {
            self.report.used_qp = true;
            let mut x = std::mem::take(&mut self.x);
            let failed = self.solve_clarabel(0, &mut x);
            self.result.qd.copy_from_slice(&x);
            self.x = x;
            return (failed, self.levels[0].rows);
        }
        if !self.settings.warm_start {
            self.hierarchy.face.clear();
        }
        let start = Instant::now();
        let solved = self.hierarchy.solve(
            &mut self.hard,
            &self.levels,
            self.settings.rcond,
            &mut self.report.levels,
            &mut self.report.conflicts,
            &mut self.x,
        );
        let micros = start.elapsed().as_secs_f64() * 1e6 / self.levels.len() as f64;
        let (from, rank1) = match solved {
            Ok(s) => {
                for l in self.report.levels.iter_mut().filter(|l| l.outcome != LevelOutcome::Skipped) {
                    l.micros = micros;
                }
                match s.unsolved {
                    None => {
                        self.result.qd.copy_from_slice(&self.x);
                        return (None, s.rank1);
                    }
                    Some(k) => (k, s.rank1),
                }
            }
            Err(_) => {
                // Nothing is known: clarabel from level 1, on the step's own
                // box and dampers.
                self.hard.tighten();
                self.hard.write_dampers(&self.clearance);
                self.report.conflicts.released.clear();
                self.report.conflicts.dampers.clear();
                self.report.conflicts.free_residual = 0.0;
                (0, self.levels[0].rows)
            }
        };
        self.report.used_qp = true;
        let mut x = std::mem::take(&mut self.x);
        let failed = self.solve_clarabel(from, &mut x);
        self.result.qd.copy_from_slice(&x);
        self.x = x;
        (failed, rank1)
    }

    /// Residuals, the bounds and dampers the answer sits on, what gave way.
    fn summarise(&mut self) {
        let qd = &self.result.qd;
        self.report.task_residuals.clear();
        for (k, level) in self.levels.iter().enumerate() {
            let ax = &mut self.ax[..level.rows];
            times(&level.a, qd, ax);
            let mut worst = 0.0f64;
            for (t, &start) in level.offsets.iter().enumerate() {
                let end = level.offsets.get(t + 1).copied().unwrap_or(level.rows);
                let task_worst = (start..end).map(|r| (ax[r] - level.b[r]).abs()).fold(0.0, f64::max);
                self.report.task_residuals.push(task_worst);
                worst = worst.max(task_worst);
            }
            self.report.levels[k].residual = worst;
            // The weighted error from the same product: √w (A x − b).
            self.report.levels[k].error = (ax.iter().zip(&level.b).zip(&level.row_scale))
                .map(|((ax, b), w)| (w * (ax - b)).powi(2))
                .sum::<f64>()
                .sqrt();
        }
        let hard = &self.hard;
        for (j, &v) in qd.iter().enumerate() {
            let joint = JointId::new(j);
            let eps = tolerance::ACTIVE * (1.0 + hard.upper[j].abs().max(hard.lower[j].abs()));
            if v >= hard.upper[j] - eps {
                self.report.active.push(ActiveBound { joint, upper: true });
            } else if v <= hard.lower[j] + eps {
                self.report.active.push(ActiveBound { joint, upper: false });
            }
            let tight = tolerance::FEASIBLE * (1.0 + hard.tight_upper[j].abs().max(hard.tight_lower[j].abs()));
            if v > hard.tight_upper[j] + tight || v < hard.tight_lower[j] - tight {
                self.report.conflicts.released.push(joint);
            }
        }
        let ineq = hard.inequalities();
        for i in 0..hard.dampers {
            if ineq.slack(active_set::Constraint::Row(i), qd) <= tolerance::ACTIVE * (1.0 + hard.bound[i].abs()) {
                self.report.active_clearance.push(ActiveClearance { pair: hard.pair[i] });
            }
        }
    }
}

impl Resolver for QpResolver {
    fn name(&self) -> &'static str {
        "qp"
    }

    fn lock_joint(&mut self, j: JointId) -> Result<(), ResolverError> {
        self.lock(j);
        Ok(())
    }

    fn release_joint(&mut self, model: &Model, j: JointId, damping: f64) -> Result<(), ResolverError> {
        Ok(self.release(model, j, damping)?)
    }

    fn as_qp(&self) -> Option<&QpResolver> {
        Some(self)
    }

    fn step(&mut self, model: &Model, state: &State, targets: &[Target], dt: f64) -> &StepResult {
        let start = Instant::now();
        self.report.levels.clear();
        self.report.active.clear();
        self.report.active_clearance.clear();
        self.report.conflicts.clear();
        self.report.used_qp = false;
        self.report.failed_level = None;
        self.result.info = Default::default();
        if let Err(why) = check_inputs(model, state, targets, &self.frames, dt) {
            return self.result.fail(why);
        }
        if self.needs.dynamics || self.hard.free.any() {
            mass_matrix_and_bias_into(model, &mut self.dynamics, &state.q, &state.qd, &mut self.mass, &mut self.bias);
        } else {
            forward_kinematics(model, &mut self.dynamics.kin, &state.q);
        }
        self.stacked.update(&self.dynamics.kin);
        self.clearance.update(model, &self.dynamics.kin);
        self.report.min_clearance = self.clearance.min_distance();
        self.report.dampers_dropped = self.clearance.dropped();
        if self.needs.mass_factor && !factor_in_place(&self.mass, &mut self.mass_factor, &mut self.factor_mem) {
            return self.result.fail(Failure::Numerical);
        }
        let zone = self.settings.limit_zone;
        let hard = &mut self.hard;
        hard.free.write(&self.mass, &self.bias, &state.qd, dt, &self.locked);
        let (q, qd) = (&state.q, &state.qd);
        let conflicts = &mut self.report.conflicts;
        let locked = &self.locked;
        bounds::joint_box(
            model,
            q,
            qd,
            dt,
            locked,
            zone,
            true,
            &mut hard.tight_lower,
            &mut hard.tight_upper,
            Some(&mut *conflicts),
        );
        bounds::joint_box(model, q, qd, dt, locked, zone, false, &mut hard.wide_lower, &mut hard.wide_upper, None);
        hard.free.widen(model, &mut hard.tight_lower, &mut hard.tight_upper);
        // Nothing brakes a limp joint.
        conflicts.braking.retain(|&j| !hard.free.is_free(j));
        conflicts.outside.retain(|&j| !hard.free.is_free(j));
        hard.free.widen(model, &mut hard.wide_lower, &mut hard.wide_upper);
        hard.tighten();
        hard.write_dampers(&self.clearance);
        self.write_tasks(model, state, targets, dt);
        let (failed, rank1) = self.solve_levels();
        self.report.failed_level = failed;
        self.result.info.clarabel = self.report.used_qp;
        self.result.info.iterations = self.report.levels.iter().map(|l| l.iterations).sum();
        if failed == Some(0) {
            return self.result.fail(Failure::Solver);
        }
        if let Some(k) = failed {
            for l in &mut self.report.levels[k + 1..] {
                l.outcome = LevelOutcome::Skipped;
            }
        }
        if !self.result.qd.iter().all(|v| v.is_finite()) {
            return self.result.fail(Failure::Numerical);
        }
        self.summarise();

        let first = &self.levels[0];
        let residual = self.report.levels[0].residual;
        self.result.residual = residual;
        let conflicts = &self.report.conflicts;
        self.result.status = if conflicts.any_released() {
            Status::Degraded { level: 0, residual, cause: Shortfall::Conflict }
        } else if !conflicts.outside.is_empty() {
            Status::Degraded { level: 0, residual, cause: Shortfall::OutsideLimits }
        } else if !self.met(0) {
            let cause =
                if rank1 < first.rows { Shortfall::Rank { rank: rank1, rows: first.rows } } else { Shortfall::Limits };
            Status::Degraded { level: 0, residual, cause }
        } else {
            self.below_first(failed)
        };
        self.report.micros = start.elapsed().as_secs_f64() * 1e6;
        &self.result
    }
}

/// out ← A x, column by column (contiguous columns, so the loop vectorises).
fn times(a: &Mat<f64>, x: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    for (c, &xc) in x.iter().enumerate().filter(|(_, &xc)| xc != 0.0) {
        for (o, a) in out.iter_mut().zip(a.col_as_slice(c)) {
            *o += a * xc;
        }
    }
}

/// The dynamics' M, column-major in nalgebra, as a faer view of the same
/// memory: the tasks read one matrix type, and nothing is copied.
fn mass_view(m: &DMatrix<f64>) -> faer::MatRef<'_, f64> {
    faer::MatRef::from_column_major_slice(m.as_slice(), m.nrows(), m.ncols())
}

/// L with M = L Lᵀ into the lower triangle of `l` (faer, in place, scratch
/// made once); false if M is not positive definite.
fn factor_in_place(m: &DMatrix<f64>, l: &mut Mat<f64>, mem: &mut MemBuffer) -> bool {
    l.copy_from(mass_view(m));
    cholesky_in_place(l.as_mut(), Default::default(), Par::Seq, MemStack::new(mem), Default::default()).is_ok()
}
