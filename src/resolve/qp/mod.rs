//! The QP resolver: every step, joint velocities that track the frame
//! targets while joint limits hold exactly, with secondary goals met in the
//! order the configuration ranks them.
//!
//! A level is a set of tasks (rows A θ̇ ≈ b, weighted within the level).
//! Strict mode solves a cascade, one level after another, each keeping the
//! rows of every level above within `level_tolerance` of their optimum;
//! weighted mode merges all tasks into one level for comparison. Hard
//! constraints (the joint box of [`bounds`]) hold at every level; task rows
//! carry slack variables, so level 1 is never infeasible.
//!
//! A joint let go by a fault ([`QpResolver::release`]) adds its zero-torque
//! row, a hard equality held at every level (see `free`).
//!
//! First the equality-only cascade is solved densely in closed form; when its
//! θ̇ already satisfies every bound it is the exact optimum of the
//! constrained hierarchy and clarabel is not called. Otherwise the cascade
//! is solved again in the face of the last step's answer and taken when
//! certified optimal (see `face`); only if that does not settle is each
//! level a clarabel QP, built once with a fixed pattern and updated in place.

mod bounds;
mod cascade;
pub mod clearance;
mod face;
mod free;
mod level;
mod tasks;

pub use bounds::BoxConflicts;
pub use clearance::{Body, Clearance, ClearanceSettings, World};
pub use tasks::{
    ClearanceObjective, FrameAxes, FrameTask, JointCentering, Manipulability, MinAcceleration, MinKineticEnergy,
    MinTorque, MinVelocity, Needs, PostureTask, RelativeTask, Task, TaskContext,
};

use std::time::Instant;

use clarabel::solver::SolverStatus;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::{Mat, Par, RowRef};
use nalgebra::DMatrix;

use super::{check_inputs, Failure, Resolver, State, Status, StepResult, Target};
use crate::dynamics::{bias_into, mass_matrix_into, DynData};
use crate::kinematics::{forward_kinematics, KinData, StackedJacobian};
use crate::model::{FrameId, JointId, Model};
use cascade::EqualityCascade;
use face::{Face, Held, Verdict};
use free::FreeJoints;
use level::LevelQp;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// One QP per level, each keeping the optimum of the levels above.
    Strict,
    /// One QP with every task weighted by its level's weight.
    Weighted,
}

/// Settings of the QP resolver; the defaults are the measured ones.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpSettings {
    pub mode: Mode,
    /// ε of the ½ ε |θ̇|² term that keeps each level's QP strictly convex.
    /// Default 1e-9.
    pub regularization: f64,
    /// How far (absolute, plus the same relative) a lower level may move a
    /// higher level's task velocity rows from their optimum. Default 1e-7.
    pub level_tolerance: f64,
    /// Width of the zone before a position limit in which a joint is slowed
    /// down (rad or m). Default 0.1.
    pub limit_zone: f64,
    /// Level-1 tasks count as met when |A θ̇ − b|∞ ≤ (task_tolerance +
    /// 2 level_tolerance) · max(1, |b|∞). Default 1e-8.
    pub task_tolerance: f64,
    /// Singular values below rcond · σ_max are dropped in the dense cascade.
    /// Default 1e-9.
    pub rcond: f64,
    /// clarabel's iteration limit per level. Default 50.
    pub max_iterations: u32,
    /// clarabel's gap and feasibility tolerances. Default 1e-9.
    pub tolerance: f64,
    /// clarabel's iterative refinement of the KKT solves. Default on.
    pub iterative_refinement: bool,
    /// Before clarabel, try the face of the last step's answer and take it
    /// when certified optimal (see `face`). Default on.
    pub warm_start: bool,
}

impl Default for QpSettings {
    fn default() -> Self {
        Self {
            mode: Mode::Strict,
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

/// One priority level as configured: its tasks and, for weighted mode, its
/// weight.
pub struct LevelSpec {
    pub tasks: Vec<Box<dyn Task>>,
    pub weight: f64,
}

impl LevelSpec {
    pub fn new(tasks: Vec<Box<dyn Task>>) -> Self {
        Self { tasks, weight: 1.0 }
    }
}

/// How a level was solved this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LevelOutcome {
    /// By the dense equality cascade (no bound was active).
    Dense,
    /// By the dense cascade in the face of the constraints a QP level above
    /// found active.
    Refined,
    /// By the dense cascade in the face of the constraints the last step's
    /// answer sat on (adjusted), with a certificate that it is the optimum
    /// of every level: clarabel was not called.
    Face,
    /// By clarabel.
    Qp(SolverStatus),
    /// Not solved: a level above failed, its solution was kept.
    Skipped,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelReport {
    /// |A θ̇ − b|∞ of the level's rows at the returned θ̇.
    pub residual: f64,
    /// |√W (A θ̇ − b)|₂, the level's objective (what it minimises).
    pub error: f64,
    pub iterations: u32,
    pub outcome: LevelOutcome,
    /// Time spent on the level's solve, µs.
    pub micros: f64,
}

/// A clearance damper that the returned θ̇ sits on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ActiveClearance {
    /// Index of the pair (see [`Clearance::pair_names`]).
    pub pair: usize,
}

/// A joint bound that the returned θ̇ sits on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ActiveBound {
    pub joint: JointId,
    pub upper: bool,
}

/// Everything a step found out beyond [`StepResult`].
#[derive(Clone, Debug, Default)]
pub struct QpReport {
    pub levels: Vec<LevelReport>,
    pub active: Vec<ActiveBound>,
    pub active_clearance: Vec<ActiveClearance>,
    /// The smallest distance between watched bodies this step (m; ∞ with none).
    pub min_clearance: f64,
    pub conflicts: BoxConflicts,
    /// |A θ̇ − b|∞ of each task, levels in order and tasks in order within
    /// them (names in [`QpResolver::level_names`]).
    pub task_residuals: Vec<f64>,
    /// Was clarabel called?
    pub used_qp: bool,
    /// The first level clarabel could not solve (its θ̇ is the level above's).
    pub failed_level: Option<usize>,
    /// Time of the whole step, µs.
    pub micros: f64,
}

struct Level {
    tasks: Vec<Box<dyn Task>>,
    /// First row of each task.
    offsets: Vec<usize>,
    rows: usize,
    row_weight: Vec<f64>,
    a: Mat<f64>,
    b: Vec<f64>,
    /// The rows scaled by √w for the dense cascade.
    scaled_a: Mat<f64>,
    scaled_b: Vec<f64>,
    /// A θ̇ at this level's optimum, held by the levels below.
    achieved: Vec<f64>,
    qp: LevelQp,
}

pub struct QpResolver {
    levels: Vec<Level>,
    frames: Vec<FrameId>,
    settings: QpSettings,
    needs: Needs,
    kin: KinData,
    stacked: StackedJacobian,
    dynamics: DynData,
    mass: DMatrix<f64>,
    bias: Vec<f64>,
    mass_factor: Mat<f64>,
    factor_mem: MemBuffer,
    cascade: EqualityCascade,
    /// The constraints a QP level found active, as equality rows.
    active_a: Mat<f64>,
    active_b: Vec<f64>,
    clearance: Clearance,
    locked: Vec<bool>,
    free: FreeJoints,
    /// The warm start: the face of the last step's answer.
    face: Face,
    /// A level's gradient, for the face's certificate.
    gradient: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    x: Vec<f64>,
    result: StepResult,
    report: QpReport,
}

/// A level's task rows: its tasks, the first row of each and the rows'
/// weights.
struct TaskRows<'a> {
    tasks: &'a [Box<dyn Task>],
    offsets: &'a [usize],
    row_weight: &'a [f64],
}

impl TaskRows<'_> {
    fn pattern(&self, model: &Model, row: usize, joint: usize) -> bool {
        let k = self.offsets.iter().rposition(|&o| o <= row).unwrap_or(0);
        self.tasks[k].pattern(model, row - self.offsets[k], joint)
    }
}

impl Level {
    fn task_rows(&self) -> TaskRows<'_> {
        TaskRows { tasks: &self.tasks, offsets: &self.offsets, row_weight: &self.row_weight }
    }
}

/// A level's clarabel QP below the levels `above`. Its rows, in order: its
/// task rows, the joint box (2 n), each row of the levels above held both
/// ways, a damper per clearance pair and each free joint's dynamics row held
/// both ways.
fn level_qp(
    model: &Model,
    own: &TaskRows<'_>,
    above: &[Level],
    clearance: &Clearance,
    free: &FreeJoints,
    settings: &QpSettings,
) -> Result<LevelQp, String> {
    let n = model.nq();
    let rows = own.row_weight.len();
    let higher: Vec<(usize, usize)> =
        above.iter().enumerate().flat_map(|(i, l)| (0..l.rows).map(move |r| (i, r))).collect();
    let pattern = |r: usize, c: usize| -> bool {
        if r < rows {
            return own.pattern(model, r, c);
        }
        let r = r - rows;
        if r < 2 * n {
            return r % n == c;
        }
        let r = r - 2 * n;
        if r < 2 * higher.len() {
            let (i, hr) = higher[r / 2];
            return above[i].task_rows().pattern(model, hr, c);
        }
        let r = r - 2 * higher.len();
        if r < clearance.len() {
            return clearance.pattern(model, r, c);
        }
        free.pattern(model, (r - clearance.len()) / 2, c)
    };
    let inequalities = 2 * n + 2 * higher.len() + clearance.len() + 2 * free.rows();
    LevelQp::new(n, rows, inequalities, own.row_weight, pattern, settings)
}

impl QpResolver {
    /// Builds every level's QP once. The frames of the frame tasks are the
    /// frames this resolver accepts targets for.
    pub fn new(model: &Model, levels: Vec<LevelSpec>, settings: QpSettings) -> Result<Self, String> {
        Self::with_world(model, levels, settings, World::default())
    }

    /// As [`new`](Self::new), with clearance kept between the bodies of `world`.
    pub fn with_world(
        model: &Model,
        levels: Vec<LevelSpec>,
        settings: QpSettings,
        world: World,
    ) -> Result<Self, String> {
        let n = model.nq();
        let clearance = Clearance::new(model, world);
        let pairs = clearance.len();
        // Each level as (task, weight of its rows).
        let grouped: Vec<Vec<(Box<dyn Task>, f64)>> = match settings.mode {
            Mode::Strict => levels.into_iter().map(|l| l.tasks.into_iter().map(|t| (t, 1.0)).collect()).collect(),
            Mode::Weighted => {
                vec![levels.into_iter().flat_map(|l| l.tasks.into_iter().map(move |t| (t, l.weight))).collect()]
            }
        };
        if grouped.iter().all(|l| l.is_empty()) {
            return Err("the QP resolver needs at least one task".into());
        }
        let mut frames: Vec<FrameId> = Vec::new();
        let mut needs = Needs::default();
        for (t, w) in grouped.iter().flatten() {
            if !(w.is_finite() && *w > 0.0) {
                return Err(format!("task `{}`: weight must be finite and positive, got {w}", t.name()));
            }
            if let Some(f) = t.frame() {
                if frames.contains(&f) {
                    return Err(format!("frame `{}` has two tasks", model.frame(f).name));
                }
                frames.push(f);
            }
            needs.dynamics |= t.needs().dynamics;
            needs.mass_factor |= t.needs().mass_factor;
        }

        let free = FreeJoints::new(n);
        let mut built: Vec<Level> = Vec::with_capacity(grouped.len());
        let mut max_rows = 0;
        for group in grouped {
            let mut offsets = Vec::new();
            let mut row_weight = Vec::new();
            let mut tasks = Vec::new();
            for (t, w) in group {
                offsets.push(row_weight.len());
                row_weight.extend(std::iter::repeat_n(w, t.rows(model)));
                tasks.push(t);
            }
            let rows = row_weight.len();
            max_rows = max_rows.max(rows);
            let own = TaskRows { tasks: &tasks, offsets: &offsets, row_weight: &row_weight };
            let qp = level_qp(model, &own, &built, &clearance, &free, &settings)?;
            built.push(Level {
                tasks,
                offsets,
                rows,
                row_weight,
                a: Mat::zeros(rows, n),
                b: vec![0.0; rows],
                scaled_a: Mat::zeros(rows, n),
                scaled_b: vec![0.0; rows],
                achieved: vec![0.0; rows],
                qp,
            });
        }
        let levels = built.len();
        let tasks = built.iter().map(|l| l.tasks.len()).sum();
        let report = QpReport {
            levels: Vec::with_capacity(built.len()),
            active: Vec::with_capacity(2 * n),
            active_clearance: Vec::with_capacity(pairs),
            task_residuals: Vec::with_capacity(tasks),
            min_clearance: f64::INFINITY,
            ..QpReport::default()
        };
        Ok(Self {
            stacked: StackedJacobian::new(model, &frames),
            frames,
            cascade: EqualityCascade::new(n, max_rows.max(n + pairs), settings.rcond),
            active_a: Mat::zeros(n + pairs, n),
            active_b: vec![0.0; n + pairs],
            levels: built,
            clearance,
            settings,
            needs,
            kin: KinData::new(model),
            dynamics: DynData::new(model),
            mass: DMatrix::zeros(n, n),
            bias: vec![0.0; n],
            mass_factor: Mat::zeros(n, n),
            factor_mem: MemBuffer::new(cholesky_in_place_scratch::<f64>(n, Par::Seq, Default::default())),
            locked: vec![false; n],
            free,
            face: Face::new(n, pairs, levels),
            gradient: vec![0.0; n],
            lower: vec![0.0; n],
            upper: vec![0.0; n],
            x: vec![0.0; n],
            result: StepResult::new(n),
            report,
        })
    }

    /// Locks joint `j` (an actuator failure): from the next step θ̇_j = 0 and
    /// the remaining redundancy serves the tasks.
    pub fn lock(&mut self, j: JointId) {
        self.free.hold(j);
        self.locked[j] = true;
        self.face.held.clear(); // the last step's face was another problem's
    }

    pub fn unlock(&mut self, j: JointId) {
        self.locked[j] = false;
        self.face.held.clear();
    }

    /// Frees joint `j` (an actuator failure that leaves it limp): from the
    /// next step no torque but viscous `damping` ≥ 0 (N·m·s/rad, N·s/m for a
    /// prismatic joint) acts on it, the dynamics decide how it moves, and the
    /// other joints serve the tasks knowing that. Rebuilds the levels' QPs
    /// the first time a joint is freed: set-up, not a step.
    pub fn release(&mut self, model: &Model, j: JointId, damping: f64) -> Result<(), String> {
        if !(damping.is_finite() && damping >= 0.0) {
            return Err(format!("joint `{}`: damping must be finite and ≥ 0, got {damping}", model.joint(j).name));
        }
        let mut free = self.free.clone();
        if free.free(j, damping) {
            // Every level's QP with the new row, or none if one fails.
            let (levels, clearance, settings) = (&self.levels, &self.clearance, &self.settings);
            let qps = (0..levels.len())
                .map(|k| level_qp(model, &levels[k].task_rows(), &levels[..k], clearance, &free, settings))
                .collect::<Result<Vec<_>, _>>()?;
            for (level, qp) in self.levels.iter_mut().zip(qps) {
                level.qp = qp;
            }
        }
        self.free = free;
        self.locked[j] = false;
        self.face.held.clear();
        Ok(())
    }

    /// Is joint `j` swinging freely?
    pub fn is_free(&self, j: JointId) -> bool {
        self.free.is_free(j)
    }

    pub fn locked(&self) -> &[bool] {
        &self.locked
    }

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

    /// Lower and upper joint-velocity bounds of the last step.
    pub fn bounds(&self) -> (&[f64], &[f64]) {
        (&self.lower, &self.upper)
    }

    fn write_tasks(&mut self, model: &Model, state: &State, targets: &[Target], dt: f64) {
        let ctx = TaskContext {
            model,
            kin: &self.kin,
            stacked: &self.stacked,
            q: &state.q,
            qd_prev: &state.qd,
            dt,
            targets,
            mass: &self.mass,
            bias: &self.bias,
            mass_factor: &self.mass_factor,
            clearance: &self.clearance,
        };
        for level in &mut self.levels {
            level.a.fill(0.0);
            level.b.fill(0.0); // a task with no target this step writes nothing
            for (k, task) in level.tasks.iter_mut().enumerate() {
                let (start, rows) = (level.offsets[k], task.rows(model));
                task.write(&ctx, level.a.as_mut().subrows_mut(start, rows), &mut level.b[start..start + rows]);
            }
            // A locked joint's column would make the dense cascade move it and
            // then fall back to clarabel; without it the cascade solves the
            // problem of the joints that remain.
            for (c, _) in self.locked.iter().enumerate().filter(|(_, &l)| l) {
                level.a.col_mut(c).fill(0.0);
            }
            for r in 0..level.rows {
                let w = level.row_weight[r].sqrt();
                level.scaled_b[r] = w * level.b[r];
                for c in 0..model.nq() {
                    level.scaled_a[(r, c)] = w * level.a[(r, c)];
                }
            }
        }
    }

    /// The dense equality cascade: the rank of level 1 and whether θ̇ meets
    /// every bound (then it is clamped onto the box); `None` if an SVD failed.
    fn solve_dense(&mut self) -> Option<(usize, bool)> {
        self.cascade.reset(&mut self.x);
        if self.free.rows() > 0 {
            self.cascade.push(self.free.a.as_ref(), &self.free.b, &mut self.x)?;
        }
        let mut rank1 = 0;
        for (k, level) in self.levels.iter().enumerate() {
            self.face.keep_null_space(k, self.cascade.null_space());
            let info = self.cascade.push(level.scaled_a.as_ref(), &level.scaled_b, &mut self.x)?;
            if k == 0 {
                rank1 = info.rank;
            }
        }
        self.face.keep_null_space(self.levels.len(), self.cascade.null_space());
        let mut x = std::mem::take(&mut self.x);
        let feasible = self.feasible(&mut x);
        self.x = x;
        Some((rank1, feasible))
    }

    /// The clarabel cascade. Returns the index of the first level that
    /// failed, if any (its θ̇ is that of the level above).
    fn solve_qp(&mut self, n: usize) -> Option<usize> {
        let tol = self.settings.level_tolerance;
        for k in 0..self.levels.len() {
            let start = Instant::now();
            let (above, rest) = self.levels.split_at_mut(k);
            let level = &mut rest[0];
            let rows = level.rows;
            let qp = &mut level.qp;
            for r in 0..rows {
                for c in 0..n {
                    *qp.at(r, c) = level.a[(r, c)];
                }
                qp.b[r] = level.b[r];
            }
            for j in 0..n {
                *qp.at(rows + j, j) = 1.0;
                qp.b[rows + j] = self.upper[j];
                *qp.at(rows + n + j, j) = -1.0;
                qp.b[rows + n + j] = -self.lower[j];
            }
            let mut row = rows + 2 * n;
            for higher in above.iter() {
                for r in 0..higher.rows {
                    row = qp.hold(row, higher.a.as_ref().row(r), higher.achieved[r], tol);
                }
            }
            for p in 0..self.clearance.len() {
                let damper = self.clearance.damper(p);
                for c in 0..n {
                    *qp.at(row, c) = if damper.is_some() { -self.clearance.gradient[(p, c)] } else { 0.0 };
                }
                // A hair inside the damper, so solver tolerance cannot cross it.
                qp.b[row] = damper.map_or(clearance::LOOSE, |d| d - 1e-9);
                row += 1;
            }
            for r in 0..self.free.rows() {
                row = qp.hold(row, self.free.a.as_ref().row(r), self.free.b[r], tol);
            }
            let mut x = std::mem::take(&mut self.x);
            let solve = qp.solve(&mut x);
            let ok = matches!(solve.status, SolverStatus::Solved | SolverStatus::AlmostSolved)
                && x.iter().all(|v| v.is_finite());
            self.report.levels[k].iterations = solve.iterations;
            self.report.levels[k].outcome = LevelOutcome::Qp(solve.status);
            self.report.levels[k].micros = start.elapsed().as_secs_f64() * 1e6;
            if !ok {
                self.x = x;
                return Some(k);
            }
            // Solver tolerance can leave θ̇ a hair outside the box: project,
            // then make sure the dampers and the rows held for the levels
            // above still hold (an AlmostSolved answer may be loose).
            let mut shift = 0.0f64;
            for ((xj, lo), hi) in x.iter_mut().zip(&self.lower).zip(&self.upper) {
                let clamped = xj.clamp(*lo, *hi);
                shift = shift.max((clamped - *xj).abs());
                *xj = clamped;
            }
            let held = above
                .iter()
                .all(|h| (0..h.rows).all(|r| within_band(h.a.as_ref().row(r), &x, h.achieved[r], tol, shift)))
                && (0..self.free.rows())
                    .all(|r| within_band(self.free.a.as_ref().row(r), &x, self.free.b[r], tol, shift));
            if !held || !dampers_hold(&self.clearance, &x) {
                self.x = x;
                return Some(k);
            }
            for r in 0..rows {
                level.achieved[r] = (0..n).map(|c| level.a[(r, c)] * x[c]).sum();
            }
            self.result.qd.copy_from_slice(&x);
            self.x = x;
            if self.refine(k, n) {
                for l in &mut self.report.levels[k + 1..] {
                    l.outcome = LevelOutcome::Refined;
                }
                return None;
            }
        }
        None
    }

    /// After level `k` was solved by clarabel: hold the constraints it found
    /// active as equalities and solve every level densely in that face. The
    /// result is returned when it satisfies every bound and keeps what the
    /// levels ≤ k achieved: then it is their optimum (exactly, without the
    /// solver's tolerance). The levels below are optimal within that face; a
    /// lower level that would gain by leaving a held bound does not leave it.
    fn refine(&mut self, k: usize, n: usize) -> bool {
        let start = Instant::now();
        // The face is the warm start's, but the step's end sets it anew.
        let level = &self.levels[k];
        let above: usize = self.levels[..k].iter().map(|l| l.rows).sum();
        self.face.held.clear();
        for j in 0..n {
            if level.qp.is_active(j) {
                self.face.held.push(Held::Upper(j));
            } else if level.qp.is_active(n + j) {
                self.face.held.push(Held::Lower(j));
            }
        }
        for p in 0..self.clearance.len() {
            if self.clearance.damper(p).is_some() && level.qp.is_active(2 * n + 2 * above + p) {
                self.face.held.push(Held::Damper(p));
            }
        }
        let mut x = std::mem::take(&mut self.x);
        let ok = self.solve_in_held(n, &mut x);
        // The dense solve must not give up any of what clarabel achieved.
        let tol = self.settings.level_tolerance;
        let feasible = ok && self.feasible(&mut x) && {
            let kept = |l: &Level| {
                let clarabel = l.achieved.iter().zip(&l.b).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
                let scale = 1.0 + l.b.iter().map(|b| b * b).sum::<f64>().sqrt();
                level_error(l, &x, false) <= clarabel + tol * scale
            };
            self.levels[..=k].iter().all(kept)
        };
        if feasible {
            self.result.qd.copy_from_slice(&x);
        }
        self.x = x;
        let micros = start.elapsed().as_secs_f64() * 1e6;
        self.report.levels[k].micros += micros;
        feasible
    }

    /// Does `x` satisfy the joint box and the dampers (to 1e-10)? Projects it
    /// onto the box when it does. NaN satisfies nothing.
    fn feasible(&self, x: &mut [f64]) -> bool {
        let slack = |b: f64| 1e-10 * (1.0 + b.abs());
        let inside = x
            .iter()
            .zip(&self.lower)
            .zip(&self.upper)
            .all(|((&v, &lo), &hi)| v.is_finite() && v >= lo - slack(lo) && v <= hi + slack(hi));
        if !inside || !dampers_hold(&self.clearance, x) {
            return false;
        }
        for ((xj, lo), hi) in x.iter_mut().zip(&self.lower).zip(&self.upper) {
            *xj = xj.clamp(*lo, *hi);
        }
        true
    }
}

/// Does every damper in influence hold at `x` (to 1e-10)?
fn dampers_hold(clearance: &Clearance, x: &[f64]) -> bool {
    (0..clearance.len()).all(|p| match clearance.damper(p) {
        Some(bound) => {
            let rate: f64 = (0..x.len()).map(|j| clearance.gradient[(p, j)] * x[j]).sum();
            rate.is_finite() && -rate <= bound + 1e-10 * (1.0 + bound.abs())
        }
        None => true,
    })
}

/// |A x − b| of a level's rows, weighted (√W) or not.
fn level_error(level: &Level, x: &[f64], weighted: bool) -> f64 {
    let (a, b) = if weighted { (&level.scaled_a, &level.scaled_b) } else { (&level.a, &level.b) };
    (0..level.rows)
        .map(|r| {
            let ax: f64 = (0..x.len()).map(|c| a[(r, c)] * x[c]).sum();
            (ax - b[r]).powi(2)
        })
        .sum::<f64>()
        .sqrt()
}

/// Is row `a` at `x` within the band `tol` a level's QP held it in around
/// `held`, allowing for `shift`, how far projecting onto the box moved any
/// θ̇_j? A breach beyond that is a loose solve (e.g. `AlmostSolved`), not
/// rounding.
fn within_band(a: RowRef<'_, f64>, x: &[f64], held: f64, tol: f64, shift: f64) -> bool {
    let (mut ax, mut norm) = (0.0, 0.0);
    for (c, xc) in x.iter().enumerate() {
        ax += a[c] * xc;
        norm += a[c].abs();
    }
    // Twice the band the QP imposed: the solver may sit on its edge, a
    // feasibility tolerance beyond.
    (ax - held).abs() <= 2.0 * tol * (1.0 + held.abs()) + 2.0 * norm * shift
}

impl QpResolver {
    /// Every level, densely when that meets every bound, else with clarabel:
    /// the first level that failed, if any, and the rank of level 1.
    fn solve_levels(&mut self, n: usize) -> (Option<usize>, usize) {
        self.report.levels.clear();
        self.report.used_qp = false;
        for _ in 0..self.levels.len() {
            self.report.levels.push(LevelReport {
                residual: 0.0,
                error: 0.0,
                iterations: 0,
                outcome: LevelOutcome::Dense,
                micros: 0.0,
            });
        }
        let dense_start = Instant::now();
        let dense = self.solve_dense();
        let rank1 = dense.map_or(self.levels[0].rows, |(rank, _)| rank);
        let failed = match dense {
            Some((_, true)) => {
                self.result.qd.copy_from_slice(&self.x);
                let micros = dense_start.elapsed().as_secs_f64() * 1e6 / self.levels.len() as f64;
                self.report.levels.iter_mut().for_each(|l| l.micros = micros);
                None
            }
            Some(_) if self.settings.warm_start && self.solve_in_face(n) => {
                let micros = dense_start.elapsed().as_secs_f64() * 1e6 / self.levels.len() as f64;
                for l in &mut self.report.levels {
                    (l.outcome, l.micros) = (LevelOutcome::Face, micros);
                }
                None
            }
            _ => {
                self.report.used_qp = true;
                self.solve_qp(n)
            }
        };
        (failed, rank1)
    }
}

/// Rounds of the face's warm start before clarabel decides.
const FACE_ROUNDS: usize = 16;

impl QpResolver {
    /// Every level, densely, in the face of the last step's answer, adjusted
    /// for a few rounds (see [`face`]): true, with θ̇ in the result, when the
    /// answer is certified as the optimum of every level.
    fn solve_in_face(&mut self, n: usize) -> bool {
        let clearance = &self.clearance;
        self.face.held.retain(|c| !matches!(*c, Held::Damper(p) if clearance.damper(p).is_none()));
        for _ in 0..FACE_ROUNDS {
            let mut x = std::mem::take(&mut self.x);
            if !self.solve_in_held(n, &mut x) {
                self.x = x;
                return false;
            }
            if let Some(c) = self.most_violated(&x) {
                self.x = x;
                if !self.face.join(c) {
                    return false;
                }
                continue;
            }
            let mut verdict = Verdict::Optimal;
            for k in 0..=self.levels.len() {
                let scale = match self.levels.get(k) {
                    Some(l) => level_gradient(l, &x, &mut self.gradient),
                    None => {
                        self.gradient.copy_from_slice(&x); // the least norm
                        x.iter().fold(0.0f64, |m, v| m.max(v.abs()))
                    }
                };
                let gradient = &self.clearance.gradient;
                verdict = self.face.certify(k, &self.gradient, scale, |p, j| gradient[(p, j)]);
                if verdict != Verdict::Optimal {
                    break;
                }
            }
            let certified = verdict == Verdict::Optimal && self.feasible(&mut x);
            if certified {
                self.result.qd.copy_from_slice(&x);
            }
            self.x = x;
            match verdict {
                Verdict::Optimal => return certified,
                Verdict::Leave(i) => {
                    self.face.held.remove(i);
                }
                Verdict::Unknown => return false,
            }
        }
        false
    }

    /// The dense cascade with the face's constraints held as equalities,
    /// after the free joints' rows and before every level, into `x`; false if
    /// an SVD failed.
    fn solve_in_held(&mut self, n: usize, x: &mut [f64]) -> bool {
        self.active_a.fill(0.0);
        for (i, c) in self.face.held.iter().enumerate() {
            self.active_b[i] = match *c {
                Held::Upper(j) => {
                    self.active_a[(i, j)] = 1.0;
                    self.upper[j]
                }
                Held::Lower(j) => {
                    self.active_a[(i, j)] = 1.0;
                    self.lower[j]
                }
                Held::Damper(p) => {
                    for j in 0..n {
                        self.active_a[(i, j)] = -self.clearance.gradient[(p, j)];
                    }
                    self.clearance.damper(p).expect("a held damper is in influence")
                }
            };
        }
        let m = self.face.held.len();
        self.cascade.reset(x);
        let mut ok = self.free.rows() == 0 || self.cascade.push(self.free.a.as_ref(), &self.free.b, x).is_some();
        ok = ok && self.cascade.push(self.active_a.as_ref().subrows(0, m), &self.active_b[..m], x).is_some();
        for l in &self.levels {
            ok = ok && self.cascade.push(l.scaled_a.as_ref(), &l.scaled_b, x).is_some();
        }
        ok
    }

    /// The bound or damper `x` breaks most (beyond 1e-10), if any.
    fn most_violated(&self, x: &[f64]) -> Option<Held> {
        let slack = |b: f64| 1e-10 * (1.0 + b.abs());
        let mut worst: (f64, Option<Held>) = (0.0, None);
        let mut consider = |excess: f64, allowed: f64, c: Held| {
            if excess > allowed && excess > worst.0 {
                worst = (excess, Some(c));
            }
        };
        for (j, &v) in x.iter().enumerate() {
            consider(v - self.upper[j], slack(self.upper[j]), Held::Upper(j));
            consider(self.lower[j] - v, slack(self.lower[j]), Held::Lower(j));
        }
        for p in 0..self.clearance.len() {
            if let Some(bound) = self.clearance.damper(p) {
                let rate: f64 = (0..x.len()).map(|j| self.clearance.gradient[(p, j)] * x[j]).sum();
                consider(-rate - bound, slack(bound), Held::Damper(p));
            }
        }
        worst.1
    }
}

/// The gradient of a level's ½ |√W (A θ̇ − b)|² at `x` into `out`, and the
/// size of the terms it sums (what its rounding errors scale with).
fn level_gradient(level: &Level, x: &[f64], out: &mut [f64]) -> f64 {
    out.fill(0.0);
    let mut scale = 0.0f64;
    for r in 0..level.rows {
        let (mut ax, mut size) = (0.0, level.scaled_b[r].abs());
        for (c, xc) in x.iter().enumerate() {
            ax += level.scaled_a[(r, c)] * xc;
            size += (level.scaled_a[(r, c)] * xc).abs();
        }
        let e = ax - level.scaled_b[r];
        for (c, o) in out.iter_mut().enumerate() {
            *o += level.scaled_a[(r, c)] * e;
            scale = scale.max((level.scaled_a[(r, c)] * size).abs());
        }
    }
    scale
}

impl Resolver for QpResolver {
    fn name(&self) -> &'static str {
        "qp"
    }

    fn lock_joint(&mut self, j: JointId) -> bool {
        self.lock(j);
        true
    }

    fn release_joint(&mut self, model: &Model, j: JointId, damping: f64) -> Result<(), String> {
        self.release(model, j, damping)
    }

    fn step(&mut self, model: &Model, state: &State, targets: &[Target], dt: f64) -> &StepResult {
        let start = Instant::now();
        let n = model.nq();
        self.report.levels.clear();
        self.report.active.clear();
        self.report.active_clearance.clear();
        self.report.used_qp = false;
        if let Err(why) = check_inputs(model, state, targets, &self.frames, dt) {
            return self.result.fail(why);
        }
        forward_kinematics(model, &mut self.kin, &state.q);
        self.stacked.update(&self.kin);
        self.clearance.update(model, &self.kin);
        self.report.min_clearance = self.clearance.min_distance();
        if self.needs.dynamics || self.free.any() {
            mass_matrix_into(model, &mut self.dynamics, &state.q, &mut self.mass);
            bias_into(model, &mut self.dynamics, &state.q, &state.qd, &mut self.bias);
        }
        if self.needs.mass_factor && !factor_in_place(&self.mass, &mut self.mass_factor, &mut self.factor_mem) {
            return self.result.fail(Failure::Numerical);
        }
        let joint_box = |qp: &mut Self, accelerate: bool| {
            let (lower, upper) = (&mut qp.lower, &mut qp.upper);
            let zone = qp.settings.limit_zone;
            let conflicts =
                bounds::joint_box(model, &state.q, &state.qd, dt, &qp.locked, zone, accelerate, lower, upper);
            qp.free.widen(model, lower, upper);
            conflicts
        };
        self.free.write(&self.mass, &self.bias, &state.qd, dt, &self.locked);
        self.report.conflicts = joint_box(self, true);
        self.write_tasks(model, state, targets, dt);
        let (mut failed, mut rank1) = self.solve_levels(n);
        if failed == Some(0) && model.joints().iter().any(|j| j.limits.acceleration.is_some()) {
            // The hard constraints conflict: a damper or a limit asks for
            // more braking than the acceleration bounds allow. Let those give
            // way, as the box lets them give way to position and velocity.
            self.report.conflicts = joint_box(self, false);
            self.report.conflicts.acceleration = n;
            (failed, rank1) = self.solve_levels(n);
        }
        self.report.failed_level = failed;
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

        // Residuals, the status and the bounds the answer sits on.
        self.report.task_residuals.clear();
        for (k, level) in self.levels.iter().enumerate() {
            let mut worst = 0.0f64;
            for (t, &start) in level.offsets.iter().enumerate() {
                let end = level.offsets.get(t + 1).copied().unwrap_or(level.rows);
                let mut task_worst = 0.0f64;
                for r in start..end {
                    let ax: f64 = (0..n).map(|c| level.a[(r, c)] * self.result.qd[c]).sum();
                    task_worst = task_worst.max((ax - level.b[r]).abs());
                }
                self.report.task_residuals.push(task_worst);
                worst = worst.max(task_worst);
            }
            self.report.levels[k].residual = worst;
            self.report.levels[k].error = level_error(level, &self.result.qd, true);
        }
        for j in 0..n {
            let eps = 1e-9 * (1.0 + self.upper[j].abs().max(self.lower[j].abs()));
            if self.result.qd[j] >= self.upper[j] - eps {
                self.report.active.push(ActiveBound { joint: j, upper: true });
            } else if self.result.qd[j] <= self.lower[j] + eps {
                self.report.active.push(ActiveBound { joint: j, upper: false });
            }
        }
        for p in 0..self.clearance.len() {
            if let Some(bound) = self.clearance.damper(p) {
                let rate: f64 = (0..n).map(|j| self.clearance.gradient[(p, j)] * self.result.qd[j]).sum();
                if -rate >= bound - 1e-9 * (1.0 + bound.abs()) {
                    self.report.active_clearance.push(ActiveClearance { pair: p });
                }
            }
        }
        // The next step starts from this answer's face.
        self.face.held.clear();
        for a in &self.report.active {
            self.face.held.push(if a.upper { Held::Upper(a.joint) } else { Held::Lower(a.joint) });
        }
        self.face.held.extend(self.report.active_clearance.iter().map(|c| Held::Damper(c.pair)));
        let first = &self.levels[0];
        let scale = first.b.iter().fold(1.0f64, |m, b| m.max(b.abs()));
        let residual = self.report.levels[0].residual;
        self.result.residual = residual;
        // Lower levels may move level 1's rows within the hold band: that is
        // still met.
        let met = (self.settings.task_tolerance + 2.0 * self.settings.level_tolerance) * scale;
        self.result.status = if residual <= met {
            Status::Solved
        } else {
            Status::Degraded { level: 0, rank: rank1, rows: first.rows, residual }
        };
        self.report.micros = start.elapsed().as_secs_f64() * 1e6;
        &self.result
    }
}

/// L with M = L Lᵀ into the lower triangle of `l` (faer, in place, scratch
/// made once); false if M is not positive definite.
fn factor_in_place(m: &DMatrix<f64>, l: &mut Mat<f64>, mem: &mut MemBuffer) -> bool {
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            l[(i, j)] = m[(i, j)];
        }
    }
    cholesky_in_place(l.as_mut(), Default::default(), Par::Seq, MemStack::new(mem), Default::default()).is_ok()
}
