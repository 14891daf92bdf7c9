//! What a QP step found out beyond its answer: how each level was solved,
//! the bounds and dampers the answer sits on, and what had to give way.

use clarabel::solver::SolverStatus;

use crate::model::JointId;

/// How a level was solved this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LevelOutcome {
    /// By the closed-form equality cascade: no bound was in the way.
    Dense,
    /// By the active-set method, exactly (see [`LevelReport::iterations`]).
    ActiveSet,
    /// By clarabel, the last resort where the active-set budget ran out.
    Clarabel(SolverStatus),
    /// Not solved: this level or one above could not be; θ̇ is the optimum
    /// of the levels above the first such.
    Skipped,
}

impl LevelOutcome {
    /// A phrase for reports.
    pub fn describe(&self) -> String {
        match self {
            LevelOutcome::Dense => "dense".into(),
            LevelOutcome::ActiveSet => "active set".into(),
            LevelOutcome::Clarabel(s) => format!("clarabel {s:?}"),
            LevelOutcome::Skipped => "skipped".into(),
        }
    }
}

/// How one level was solved in the last step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelReport {
    /// |A θ̇ − b|∞ of the level's rows at the returned θ̇.
    pub residual: f64,
    /// |√W (A θ̇ − b)|₂, the level's objective (what it minimises).
    pub error: f64,
    /// Active-set iterations, or clarabel's.
    pub iterations: u32,
    /// Which method answered, and whether the level was met.
    pub outcome: LevelOutcome,
    /// Time spent on the level's solve, µs.
    pub micros: f64,
}

/// A clearance damper that the returned θ̇ sits on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ActiveClearance {
    /// The pair (see [`Clearance::pair_names`](super::Clearance::pair_names)).
    pub pair: usize,
}

/// A joint bound that the returned θ̇ sits on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ActiveBound {
    /// The joint.
    pub joint: JointId,
    /// Its upper bound (else its lower one).
    pub upper: bool,
}

/// The hard constraints that could not all hold this step, and what gave
/// way. Empty in a step where everything held.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Conflicts {
    /// Joints whose acceleration bound gave way to their own position or
    /// velocity limit: approaching a limit (or past it) faster than they can
    /// brake, they keep the speed nearest the acceleration bound that the
    /// limit allows.
    pub braking: Vec<JointId>,
    /// Joints that start outside their position limits (a robot switched on
    /// past one): the acceleration bound wins, and they head back as fast as
    /// it and the velocity limit allow.
    pub outside: Vec<JointId>,
    /// Joints whose acceleration bound gave way because a damper or a free
    /// joint's row could not hold with it: their θ̇ leaves the window
    /// θ̇_prev ± a·dt.
    pub released: Vec<JointId>,
    /// Dampers that could not hold even then (within the velocity and
    /// position limits): the pair and by how much its approach speed exceeds
    /// the damper's bound (m/s), the least excess possible.
    pub dampers: Vec<(usize, f64)>,
    /// The largest residual of the free joints' rows that could not be met
    /// (0 when they hold).
    pub free_residual: f64,
}

impl Conflicts {
    /// Did a hard constraint other than a braking acceleration bound give way?
    pub fn any_released(&self) -> bool {
        !self.released.is_empty() || !self.dampers.is_empty() || self.free_residual > 0.0
    }

    pub(crate) fn clear(&mut self) {
        self.braking.clear();
        self.outside.clear();
        self.released.clear();
        self.dampers.clear();
        self.free_residual = 0.0;
    }
}

/// Everything a step found out beyond [`StepResult`](crate::StepResult).
#[derive(Clone, Debug, Default)]
pub struct QpReport {
    /// One report per level, in priority order.
    pub levels: Vec<LevelReport>,
    /// The joint bounds the returned θ̇ sits on.
    pub active: Vec<ActiveBound>,
    /// The clearance dampers the returned θ̇ sits on.
    pub active_clearance: Vec<ActiveClearance>,
    /// The smallest distance between watched bodies this step (m; ∞ with none).
    pub min_clearance: f64,
    /// Pairs within influence that found no room among the dampers (see
    /// [`ClearanceSettings::max_dampers`](crate::geometry::ClearanceSettings::max_dampers)).
    pub dampers_dropped: usize,
    /// Hard constraints that could not all hold together this step.
    pub conflicts: Conflicts,
    /// |A θ̇ − b|∞ of each task, levels in order and tasks in order within
    /// them (names in [`QpResolver::level_names`](super::QpResolver::level_names)).
    pub task_residuals: Vec<f64>,
    /// Was clarabel called (the active-set budget ran out)?
    pub used_qp: bool,
    /// The first level that was not solved (its θ̇ is the level above's).
    pub failed_level: Option<usize>,
    /// Time of the whole step, µs.
    pub micros: f64,
}
