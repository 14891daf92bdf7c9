//! A campaign against the QP's hierarchy solver (the cascade and the
//! active-set method): random states near the limits, fast targets, random
//! hierarchies, obstacles, locked and free joints and weighted mode, each
//! run as a sequence of steps (the active-set method starts from the last
//! step's face). Every step the answer is checked against the hard
//! constraints exactly and against clarabel's (every level by clarabel, a
//! narrow band) lexicographically: a wrong answer shows as one worse than
//! clarabel's at the first level where the two differ, or as a bound it
//! breaks.
//!
//! `HIERARCHY_CASES=k` runs k times as many cases (a heavier campaign).

#![cfg(feature = "cli")]

mod common;

use common::{joint_box_by_hand, Lcg};
use nalgebra::DMatrix;
use trident::dynamics::{bias_into, mass_matrix_into, DynData};
use trident::experiment::bench::SeedBench;
use trident::geometry::World;
use trident::resolve::qp::{
    ClearanceObjective, FrameAxes, FrameTask, JointCentering, LevelOutcome, Manipulability, MinAcceleration,
    MinKineticEnergy, MinTorque, MinVelocity, PostureTask, QpReport, RelativeTask, Task,
};
use trident::{
    forward_kinematics, JointId, KinData, LevelSpec, Mode, Model, QpResolver, QpSettings, QpSolver, Resolver, Se3,
    State, Status, StepResult, Target, Twist,
};

/// A number in [lo, hi).
fn uniform(rng: &mut Lcg, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * 0.5 * (rng.next() + 1.0)
}

/// An index below `n`.
fn index(rng: &mut Lcg, n: usize) -> usize {
    ((uniform(rng, 0.0, 1.0) * n as f64) as usize).min(n - 1)
}

fn chance(rng: &mut Lcg, p: f64) -> bool {
    uniform(rng, 0.0, 1.0) < p
}

/// A goal below the tracking levels.
#[derive(Clone, Debug)]
enum Goal {
    Torque,
    Centering(f64),
    Manipulability(f64),
    Velocity,
    Acceleration,
    KineticEnergy,
    Posture(Vec<f64>, f64),
    Clearance(f64),
}

impl Goal {
    fn random(rng: &mut Lcg, bench: &SeedBench, obstacles: bool) -> Self {
        let n = bench.model.nq();
        match index(rng, if obstacles { 8 } else { 7 }) {
            0 => Goal::Torque,
            1 => Goal::Centering(uniform(rng, 0.1, 5.0)),
            2 => Goal::Manipulability(uniform(rng, 0.1, 3.0)),
            3 => Goal::Velocity,
            4 => Goal::Acceleration,
            5 => Goal::KineticEnergy,
            6 => {
                let q_ref = (0..n).map(|j| bench.q_start[j] + 0.5 * rng.next()).collect();
                Goal::Posture(q_ref, uniform(rng, 0.5, 5.0))
            }
            _ => Goal::Clearance(uniform(rng, 0.2, 2.0)),
        }
    }

    fn task(&self, bench: &SeedBench) -> Box<dyn Task> {
        match self {
            Goal::Torque => Box::new(MinTorque),
            Goal::Centering(gain) => Box::new(JointCentering { gain: *gain }),
            Goal::Manipulability(gain) => Box::new(Manipulability::new(&bench.model, bench.frames.clone(), *gain)),
            Goal::Velocity => Box::new(MinVelocity),
            Goal::Acceleration => Box::new(MinAcceleration),
            Goal::KineticEnergy => Box::new(MinKineticEnergy),
            Goal::Posture(q_ref, gain) => Box::new(PostureTask { q_ref: q_ref.clone(), gain: *gain }),
            Goal::Clearance(gain) => Box::new(ClearanceObjective { gain: *gain }),
        }
    }
}

/// How the frames are tracked, in the first level (or two).
#[derive(Clone, Debug)]
enum Tracking {
    /// Both frames' full twists in level 1.
    Full,
    /// Some world axes of each frame in level 1.
    Axes(Vec<([bool; 3], [bool; 3])>),
    /// E2 in level 1, E3 in level 2.
    Split,
    /// E3 held in E2's frame in level 1, E2 tracked in level 2.
    Relative,
}

impl Tracking {
    fn random(rng: &mut Lcg, frames: usize) -> Self {
        match index(rng, 7) {
            0 | 1 => Tracking::Full,
            2..=4 => {
                let mut mask = || {
                    let mut m = [[false; 3]; 2];
                    while m.iter().flatten().all(|b| !b) {
                        for b in m.iter_mut().flatten() {
                            *b = chance(rng, 0.6);
                        }
                    }
                    (m[0], m[1])
                };
                Tracking::Axes((0..frames).map(|_| mask()).collect())
            }
            5 => Tracking::Split,
            _ => Tracking::Relative,
        }
    }

    fn levels(&self) -> usize {
        if matches!(self, Tracking::Split | Tracking::Relative) {
            2
        } else {
            1
        }
    }
}

/// An actuator fault, applied to both resolvers before a step.
#[derive(Clone, Copy, Debug)]
enum Fault {
    Lock(JointId),
    Unlock(JointId),
    /// The joint and its damping.
    Release(JointId, f64),
}

/// What a campaign puts into its cases.
#[derive(Clone, Copy, Debug)]
struct Features {
    obstacles: bool,
    faults: bool,
    weighted: bool,
}

/// One sequence of steps: a hierarchy, a start state and targets.
#[derive(Clone, Debug)]
struct Case {
    seed: u64,
    tracking: Tracking,
    /// The levels below tracking, each one or two goals.
    goals: Vec<Vec<Goal>>,
    mode: Mode,
    /// Per level (tracking first), for weighted mode.
    weights: Vec<f64>,
    obstacles: usize,
    q0: Vec<f64>,
    qd0: Vec<f64>,
    /// The first twist of each frame, and how far it wanders per step.
    twists: Vec<Twist>,
    wander: f64,
    /// Every this many steps the targets jump to new random twists.
    jump: usize,
    /// Targets with a pose (closed-loop feedback) or twists alone.
    feedback: bool,
    /// Faults and the steps they happen before.
    faults: Vec<(usize, Fault)>,
    dt: f64,
    steps: usize,
}

impl Case {
    fn random(seed: u64, bench: &SeedBench, features: Features, steps: usize) -> Self {
        let mut rng = Lcg(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15).wrapping_add(17));
        let m = &bench.model;
        let n = m.nq();
        let tracking = Tracking::random(&mut rng, bench.frames.len());
        let obstacles = if features.obstacles { [2, 4, 8, 16][index(&mut rng, 4)] } else { 0 };
        let levels = index(&mut rng, 4); // 0..=3 levels below tracking
        let goals: Vec<Vec<Goal>> = (0..levels)
            .map(|_| {
                let count = if chance(&mut rng, 0.25) { 2 } else { 1 };
                (0..count).map(|_| Goal::random(&mut rng, bench, features.obstacles)).collect()
            })
            .collect();
        let mode = if features.weighted { Mode::Weighted } else { Mode::Strict };
        let tracking_levels = tracking.levels();
        let weights = (0..tracking_levels + goals.len())
            .map(|k| {
                if k < tracking_levels {
                    10f64.powf(uniform(&mut rng, 0.0, 4.0))
                } else {
                    uniform(&mut rng, 0.01, 1.0)
                }
            })
            .collect();
        // Joints near a position limit (within 0.05), the rest near the start.
        let mut q0: Vec<f64> = (0..n)
            .map(|j| {
                let l = &m.joint(JointId::new(j)).limits;
                if chance(&mut rng, 0.5) {
                    let inside = uniform(&mut rng, 0.001, 0.05);
                    if chance(&mut rng, 0.5) {
                        l.upper - inside
                    } else {
                        l.lower + inside
                    }
                } else {
                    (bench.q_start[j] + 0.4 * rng.next()).clamp(l.lower + 0.05, l.upper - 0.05)
                }
            })
            .collect();
        // Now and then a wrist (pitch joints 9 and 14) at or near its
        // singularity.
        for j in [9, 14] {
            if chance(&mut rng, 0.1) {
                q0[j] = if chance(&mut rng, 0.3) { 0.0 } else { 1e-3 * rng.next() };
            }
        }
        // Moving at half to all of the velocity limit, toward the nearer
        // limit more often than not.
        let qd0 = (0..n)
            .map(|j| {
                let l = &m.joint(JointId::new(j)).limits;
                let toward = if q0[j] > m.mid_range(JointId::new(j)) { 1.0 } else { -1.0 };
                let sign = if chance(&mut rng, 0.7) { toward } else { -toward };
                sign * uniform(&mut rng, 0.5, 1.0) * l.velocity
            })
            .collect();
        let scale = 10f64.powf(uniform(&mut rng, -2.5, 0.5));
        let twists = bench.frames.iter().map(|_| Twist::from_fn(|_, _| scale * rng.next())).collect();
        let wander = scale * uniform(&mut rng, 0.0, 0.1);
        let jump = [7, 13, 25, steps + 1][index(&mut rng, 4)];
        let feedback = chance(&mut rng, 0.5);
        let mut faults = Vec::new();
        if features.faults {
            let joint = |rng: &mut Lcg| JointId::new(index(rng, n));
            let when = |rng: &mut Lcg| if chance(rng, 0.3) { 0 } else { 1 + index(rng, steps - 1) };
            let later = |rng: &mut Lcg, t: usize| t + 1 + index(rng, steps.saturating_sub(t + 1).max(1));
            let (a, b) = (joint(&mut rng), joint(&mut rng));
            let damping = uniform(&mut rng, 0.0, 1.0);
            let (t1, t2) = (when(&mut rng), when(&mut rng));
            match index(&mut rng, 5) {
                0 => faults.push((t1, Fault::Lock(a))),
                1 => faults.push((t1, Fault::Release(b, damping))),
                2 if a != b => {
                    faults.push((t1, Fault::Lock(a)));
                    faults.push((t2, Fault::Release(b, damping)));
                }
                // Released, then braked again: its row goes.
                2 | 3 => {
                    faults.push((t1, Fault::Release(b, damping)));
                    faults.push((later(&mut rng, t1), Fault::Lock(b)));
                }
                _ => {
                    faults.push((t1, Fault::Lock(a)));
                    faults.push((later(&mut rng, t1), Fault::Unlock(a)));
                }
            }
        }
        let dt = [0.01, 0.01, 0.005, 0.02][index(&mut rng, 4)];
        Case {
            seed,
            tracking,
            goals,
            mode,
            weights,
            obstacles,
            q0,
            qd0,
            twists,
            wander,
            jump,
            feedback,
            faults,
            dt,
            steps,
        }
    }

    fn levels(&self, bench: &SeedBench) -> Vec<LevelSpec> {
        let (m, frames) = (&bench.model, &bench.frames);
        let full = |f| Box::new(FrameTask::new(m, f, FrameAxes::Full, 10.0)) as Box<dyn Task>;
        let mut levels: Vec<LevelSpec> = match &self.tracking {
            Tracking::Full => vec![LevelSpec::new(frames.iter().map(|&f| full(f)).collect())],
            Tracking::Axes(masks) => vec![LevelSpec::new(
                frames
                    .iter()
                    .zip(masks)
                    .map(|(&f, &(position, orientation))| {
                        Box::new(FrameTask::new(m, f, FrameAxes::Axes { position, orientation }, 10.0)) as Box<dyn Task>
                    })
                    .collect(),
            )],
            Tracking::Split => frames.iter().map(|&f| LevelSpec::new(vec![full(f)])).collect(),
            Tracking::Relative => vec![
                LevelSpec::new(vec![Box::new(RelativeTask::new(m, frames[1], frames[0], 10.0))]),
                LevelSpec::new(vec![full(frames[0])]),
            ],
        };
        levels.extend(self.goals.iter().map(|g| LevelSpec::new(g.iter().map(|g| g.task(bench)).collect())));
        for (l, &w) in levels.iter_mut().zip(&self.weights) {
            l.weight = w;
        }
        levels
    }

    fn resolver(&self, bench: &SeedBench, solver: QpSolver) -> QpResolver {
        // clarabel holds the levels above, and a free joint's dynamics row,
        // within a band; the active-set method holds them exactly. A light
        // joint's row allows θ̇ far more than the band itself (1e-9 of the
        // row is about 1e-6 rad/s of a wrist joint), which buys a lower level
        // more than the comparison's tolerance: with a free joint the band is
        // narrower. Both resolvers alike, so that where the active-set method
        // gives up, clarabel's answers below are alike too.
        let free = self.faults.iter().any(|(_, f)| matches!(f, Fault::Release(..)));
        let band = if free { 1e-11 } else { 1e-9 };
        let settings = QpSettings { mode: self.mode, solver, level_tolerance: band, ..QpSettings::default() };
        let world = if self.obstacles == 0 { World::default() } else { bench.obstacles(&self.q0, self.obstacles) };
        QpResolver::with_world(&bench.model, self.levels(bench), settings, world).expect("a valid hierarchy")
    }
}

/// What the campaigns saw.
#[derive(Clone, Copy, Debug, Default)]
struct Tally {
    cases: usize,
    steps: usize,
    /// Steps where some bound was in the way (the active-set method ran).
    binding: usize,
    /// Steps the active-set method decided (clarabel not needed).
    face: usize,
    /// Steps compared lexicographically, and those where the warm answer
    /// was better.
    compared: usize,
    better: usize,
    /// Steps where clarabel failed level 1.
    cold_failed: usize,
    /// Steps where the hard constraints conflicted and acceleration bounds
    /// gave way (clarabel, holding them, has no answer: not compared).
    relaxed: usize,
    /// Steps not compared because clarabel's answer breaks a free joint's
    /// row beyond 1e-10.
    loose: usize,
    /// Face steps with a free joint, a locked joint, an active damper.
    face_free: usize,
    face_locked: usize,
    face_damper: usize,
}

impl std::ops::AddAssign for Tally {
    fn add_assign(&mut self, o: Self) {
        self.cases += o.cases;
        self.steps += o.steps;
        self.binding += o.binding;
        self.face += o.face;
        self.compared += o.compared;
        self.better += o.better;
        self.cold_failed += o.cold_failed;
        self.relaxed += o.relaxed;
        self.loose += o.loose;
        self.face_free += o.face_free;
        self.face_locked += o.face_locked;
        self.face_damper += o.face_damper;
    }
}

fn outcomes(r: &QpReport) -> Vec<LevelOutcome> {
    r.levels.iter().map(|l| l.outcome).collect()
}

fn errors(r: &QpReport) -> Vec<f64> {
    r.levels.iter().map(|l| l.error).collect()
}

/// Did the active-set method decide the step (clarabel not needed)?
fn decided(r: &QpReport) -> bool {
    !r.used_qp
}

/// Did the active-set method run (a bound in the way of the cascade)?
fn binding(r: &QpReport) -> bool {
    r.levels.iter().any(|l| l.outcome == LevelOutcome::ActiveSet)
}

/// The lexicographic walk: `Ok(true)` if warm is better at the first level
/// where they differ, `Ok(false)` if equal within the tolerance throughout,
/// `Err(level)` where warm is worse.
fn lexicographic(warm: &[f64], cold: &[f64]) -> Result<bool, usize> {
    for (level, (&w, &c)) in warm.iter().zip(cold).enumerate() {
        if w < c - 1e-12 * (1.0 + c) {
            return Ok(true);
        }
        if w > c + 1e-7 * (1.0 + c) {
            return Err(level);
        }
    }
    Ok(false)
}

/// One step's inputs and what the checks need of it.
struct Step<'a> {
    model: &'a Model,
    state: &'a State,
    dt: f64,
    warm: &'a QpResolver,
    free: &'a [(JointId, f64)],
    locked: &'a [JointId],
    mass: &'a DMatrix<f64>,
    bias: &'a [f64],
}

/// Per free joint, |τ_j + d θ̇_j| relative to the terms it sums: zero torque
/// means τ_j = M_j· q̈ + h_j = −d θ̇_j with q̈ = (θ̇ − θ̇_prev)/dt.
fn free_torque(s: &Step<'_>, qd: &[f64]) -> Vec<(JointId, f64)> {
    let n = s.model.nq();
    s.free
        .iter()
        .map(|&(id, damping)| {
            let j = id.index();
            let inertial: Vec<f64> = (0..n).map(|c| s.mass[(j, c)] * (qd[c] - s.state.qd[c]) / s.dt).collect();
            let tau = inertial.iter().sum::<f64>() + s.bias[j];
            let scale = 1.0 + inertial.iter().map(|t| t.abs()).sum::<f64>() + s.bias[j].abs();
            (id, (tau + damping * qd[j]).abs() / scale)
        })
        .collect()
}

/// The hard constraints of the warm answer: the box, the joint limits of
/// driven joints, locked joints still, the dampers and free joints'
/// dynamics. Returns what breaks.
fn hard_constraints(s: &Step<'_>, r: &StepResult) -> Vec<String> {
    let (model, q, qd_prev) = (s.model, &s.state.q, &s.state.qd);
    let report = s.warm.report();
    let mut out = Vec::new();
    if r.qd.iter().any(|v| !v.is_finite()) {
        out.push(format!("non-finite θ̇ {:?}", r.qd));
        return out;
    }
    let (lo, hi) = s.warm.bounds();
    for (j, id) in model.joint_ids().enumerate() {
        let v = r.qd[j];
        if !(lo[j] - 1e-9 <= v && v <= hi[j] + 1e-9) {
            out.push(format!("joint {j}: θ̇ {v:.12e} outside the box [{:.12e}, {:.12e}]", lo[j], hi[j]));
        }
        if s.locked.contains(&id) && v != 0.0 {
            out.push(format!("locked joint {j} moves at {v:e}"));
        }
        // A free joint swings as the dynamics say; a locked one stops at
        // once, whatever its acceleration bound.
        if s.free.iter().any(|&(f, _)| f == id) || s.locked.contains(&id) {
            continue;
        }
        let l = &model.joint(id).limits;
        if v.abs() > l.velocity + 1e-9 {
            out.push(format!("joint {j}: θ̇ {v:.12e} beyond the velocity limit {}", l.velocity));
        }
        let inside = l.lower <= q[j] && q[j] <= l.upper;
        let next = q[j] + v * s.dt;
        if inside && !(l.lower - 1e-9 <= next && next <= l.upper + 1e-9) {
            out.push(format!("joint {j}: q {next:.12e} after the step beyond [{}, {}]", l.lower, l.upper));
        }
        let c = &report.conflicts;
        let gave_way = c.braking.contains(&id) || c.outside.contains(&id) || c.released.contains(&id);
        if let (Some(a), false) = (l.acceleration, gave_way) {
            if (v - qd_prev[j]).abs() > a * s.dt + 1e-9 {
                out.push(format!("joint {j}: Δθ̇ {:.12e} beyond the acceleration limit", v - qd_prev[j]));
            }
        }
        // The box worked out from the limits, dt and θ̇_prev: the resolver's
        // may be no tighter (clarabel, given the same box, would agree with a
        // box too tight), and the answer keeps to it, braking included.
        let zone = QpSettings::default().limit_zone;
        if let (Some((by_hand_lo, by_hand_hi)), false) = (joint_box_by_hand(l, q[j], qd_prev[j], s.dt, zone), gave_way)
        {
            let tol = 1e-12 * (1.0 + by_hand_lo.abs().max(by_hand_hi.abs()));
            if lo[j] > by_hand_lo + tol || hi[j] < by_hand_hi - tol {
                out.push(format!(
                    "joint {j}: the box [{:.12e}, {:.12e}] is tighter than its limits' [{by_hand_lo:.12e}, {by_hand_hi:.12e}]",
                    lo[j], hi[j]
                ));
            }
            if !(by_hand_lo - 1e-9 <= v && v <= by_hand_hi + 1e-9) {
                out.push(format!("joint {j}: θ̇ {v:.12e} outside [{by_hand_lo:.12e}, {by_hand_hi:.12e}] of its limits"));
            }
        }
    }
    let clearance = s.warm.clearance();
    for (i, near) in clearance.near().iter().enumerate() {
        let bound = clearance.damper(i);
        let rate: f64 = (0..model.nq()).map(|j| clearance.gradient[(i, j)] * r.qd[j]).sum();
        let gave_way = report.conflicts.dampers.iter().any(|&(p, _)| p == near.pair);
        if -rate > bound + 1e-9 && !gave_way {
            out.push(format!("damper {}: approach {:.12e} beyond {bound:.12e}", near.pair, -rate));
        }
    }
    // The active-set method holds the rows exactly; clarabel within its
    // band, and an answer it only almost solved (projected onto the box)
    // looser still.
    let tol = if decided(report) { 1e-9 } else { 1e-4 };
    for (j, residual) in free_torque(s, &r.qd) {
        if residual > tol {
            out.push(format!("free joint {}: τ + d θ̇ is {residual:e} of the torques it sums", j.index()));
        }
    }
    out
}

/// Compares one step's answers; returns what is wrong.
fn compare(s: &Step<'_>, cold: &QpResolver, rw: &StepResult, rc: &StepResult, tally: &mut Tally) -> Vec<String> {
    let (w, c) = (s.warm.report(), cold.report());
    let mut problems = Vec::new();
    match (rw.status, rc.status) {
        (Status::Failed(a), Status::Failed(b)) => {
            tally.cold_failed += 1;
            if a != b {
                problems.push(format!("warm failed with {a:?}, clarabel with {b:?}"));
            }
        }
        (Status::Failed(a), _) => problems.push(format!("warm failed with {a:?}, clarabel did not")),
        (_, Status::Failed(_)) => {
            tally.cold_failed += 1;
            tally.relaxed += usize::from(w.conflicts.any_released());
            problems.extend(hard_constraints(s, rw));
        }
        (sw, sc) => {
            problems.extend(hard_constraints(s, rw));
            if w.conflicts.any_released() {
                tally.relaxed += 1;
                return problems;
            }
            if w.conflicts.braking != c.conflicts.braking {
                problems.push(format!("braking: {:?}, clarabel {:?}", w.conflicts.braking, c.conflicts.braking));
            }
            // clarabel's answer may break a free joint's row a little (its
            // band, and the projection onto the box after it): then it can
            // be better than the exact optimum.
            if free_torque(s, &rc.qd).iter().any(|&(_, r)| r > 1e-10) {
                tally.loose += 1;
                return problems;
            }
            tally.compared += 1;
            let (ew, ec) = (errors(w), errors(c));
            match lexicographic(&ew, &ec) {
                Ok(better) => {
                    tally.better += usize::from(better);
                    let warm_better_first = ew[0] < ec[0] - 1e-12 * (1.0 + ec[0]);
                    if sw.is_solved() != sc.is_solved() && !(sw.is_solved() && warm_better_first) {
                        problems.push(format!("status: warm {sw}, clarabel {sc}"));
                    }
                }
                Err(level) => problems.push(format!(
                    "level {level}: warm error {:.12e} > clarabel {:.12e} (+{:.3e})",
                    ew[level],
                    ec[level],
                    ew[level] - ec[level]
                )),
            }
        }
    }
    problems
}

/// Runs a case with the warm start and without, step by step on the warm
/// run's states; returns what it saw and what failed.
fn run(case: &Case, bench: &SeedBench) -> (Tally, Vec<String>) {
    let m = &bench.model;
    let n = m.nq();
    let mut warm = case.resolver(bench, QpSolver::ActiveSet);
    let mut cold = case.resolver(bench, QpSolver::Clarabel);
    let mut rng = Lcg(case.seed ^ 0x5eed);
    let mut kin = KinData::new(m);
    forward_kinematics(m, &mut kin, &case.q0);
    let mut poses: Vec<Se3> = bench.frames.iter().map(|&f| *kin.frame_pose(f)).collect();
    let mut twists = case.twists.clone();
    let mut state = State { q: case.q0.clone(), qd: case.qd0.clone() };
    let (mut dynamics, mut mass, mut bias) = (DynData::new(m), DMatrix::zeros(n, n), vec![0.0; n]);
    let (mut free, mut locked): (Vec<(JointId, f64)>, Vec<JointId>) = (Vec::new(), Vec::new());
    let mut tally = Tally { cases: 1, ..Tally::default() };
    let mut failures = Vec::new();
    for k in 0..case.steps {
        for &(_, fault) in case.faults.iter().filter(|&&(at, _)| at == k) {
            match fault {
                Fault::Lock(j) => {
                    warm.lock(j);
                    cold.lock(j);
                    free.retain(|&(f, _)| f != j);
                    locked.push(j);
                }
                Fault::Unlock(j) => {
                    warm.unlock(j);
                    cold.unlock(j);
                    locked.retain(|&l| l != j);
                }
                Fault::Release(j, d) => {
                    warm.release(m, j, d).unwrap();
                    cold.release(m, j, d).unwrap();
                    locked.retain(|&l| l != j);
                    free.push((j, d));
                }
            }
        }
        if k > 0 && k % case.jump == 0 {
            let scale = case.twists[0].amax().max(1e-3);
            for t in &mut twists {
                *t = Twist::from_fn(|_, _| scale * rng.next());
            }
        }
        let targets: Vec<Target> = bench
            .frames
            .iter()
            .zip(&twists)
            .zip(&poses)
            .map(|((&frame, &twist), &pose)| Target { frame, twist, pose: case.feedback.then_some(pose) })
            .collect();
        let rw = warm.step(m, &state, &targets, case.dt).clone();
        let rc = cold.step(m, &state, &targets, case.dt).clone();
        let (w, c) = (warm.report(), cold.report());
        tally.steps += 1;
        tally.binding += usize::from(binding(w));
        if decided(w) {
            tally.face += 1;
            tally.face_free += usize::from(!free.is_empty());
            tally.face_locked += usize::from(!locked.is_empty());
            tally.face_damper += usize::from(!w.active_clearance.is_empty());
        }
        if !free.is_empty() {
            mass_matrix_into(m, &mut dynamics, &state.q, &mut mass);
            bias_into(m, &mut dynamics, &state.q, &state.qd, &mut bias);
        }
        let s = Step {
            model: m,
            state: &state,
            dt: case.dt,
            warm: &warm,
            free: &free,
            locked: &locked,
            mass: &mass,
            bias: &bias,
        };
        let problems = compare(&s, &cold, &rw, &rc, &mut tally);
        if !problems.is_empty() {
            failures.push(format!(
                "case {} step {k}: {}\n    conflicts {:?} status {}\n    warm {:?} errors {:?}: {}\n    cold {:?} errors {:?}: {}",
                case.seed,
                problems.join("; "),
                w.conflicts,
                rw.status,
                outcomes(w),
                errors(w),
                rw.status,
                outcomes(c),
                errors(c),
                rc.status,
            ));
        }
        // On along the warm run's answer.
        for (pose, twist) in poses.iter_mut().zip(&twists) {
            *pose = Se3::exp(&(twist * case.dt)) * *pose;
        }
        for t in &mut twists {
            *t += Twist::from_fn(|_, _| case.wander * rng.next());
        }
        state.q = state.q.iter().zip(&rw.qd).map(|(q, v)| q + v * case.dt).collect();
        state.qd = rw.qd;
    }
    (tally, failures)
}

/// Runs `cases` random cases (seeds from `first`) of `steps` steps; panics
/// with the failures.
fn campaign(name: &str, first: u64, cases: u64, steps: usize, features: Features) -> Tally {
    let scale: u64 = std::env::var("HIERARCHY_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(1);
    let bench = SeedBench::new();
    let mut tally = Tally::default();
    let (mut failed, mut report) = (0, Vec::new());
    for seed in first..first + cases * scale {
        let case = Case::random(seed, &bench, features, steps);
        let (t, f) = run(&case, &bench);
        tally += t;
        if !f.is_empty() {
            failed += 1;
            if report.len() < 12 {
                report.extend(f.into_iter().take(2));
            }
        }
    }
    println!("{name}: {tally:?}");
    assert!(failed == 0, "{name}: {failed} of {} cases failed; {tally:?}\n{}", tally.cases, report.join("\n"));
    tally
}

#[test]
fn strict_hierarchies_near_the_limits() {
    let features = Features { obstacles: false, faults: false, weighted: false };
    let t = campaign("strict", 1000, 60, 40, features);
    assert!(t.face >= t.steps / 2 && t.compared >= t.steps * 9 / 10, "{t:?}");
}

#[test]
fn strict_hierarchies_among_obstacles() {
    let features = Features { obstacles: true, faults: false, weighted: false };
    let t = campaign("obstacles", 2000, 45, 40, features);
    assert!(t.face >= t.steps / 3 && t.face_damper >= t.steps / 10, "{t:?}");
}

#[test]
fn locked_and_free_joints() {
    let features = Features { obstacles: false, faults: true, weighted: false };
    let t = campaign("faults", 3000, 45, 40, features);
    assert!(t.face >= t.steps / 2 && t.face_free >= t.steps / 5 && t.face_locked >= t.steps / 5, "{t:?}");
    assert!(t.compared >= t.steps * 3 / 4, "{t:?}");
}

#[test]
fn weighted_mode() {
    let features = Features { obstacles: true, faults: true, weighted: true };
    let t = campaign("weighted", 4000, 40, 40, features);
    assert!(t.face >= t.steps / 2 && t.face_damper > 0 && t.face_free > 0 && t.face_locked > 0, "{t:?}");
}

/// Both frames' positions, weight 1.
fn positions(bench: &SeedBench) -> LevelSpec {
    let axes = FrameAxes::Axes { position: [true; 3], orientation: [false; 3] };
    LevelSpec::new(
        bench.frames.iter().map(|&f| Box::new(FrameTask::new(&bench.model, f, axes, 10.0)) as Box<dyn Task>).collect(),
    )
}

/// Regression, minimised from the weighted campaign: one step from the
/// start pose, moving, with targets beyond the limits, in weighted mode
/// (positions and torque in one level). From the empty face the warm start
/// joined violated bounds and certified a face clarabel beat by 0.4 %: the
/// certificate forgave a KKT residual of 1e-8 of the largest term of the
/// level's gradient, which the torque rows (M/dt against M θ̇_prev/dt) made
/// 3e7, so a residual of 0.23 against |Zᵀg| = 16 passed.
#[test]
fn a_torque_term_does_not_loosen_the_weighted_certificate() {
    let bench = SeedBench::new();
    let m = &bench.model;
    let levels = || vec![positions(&bench), LevelSpec::new(vec![Box::new(MinTorque)])];
    let build = |warm_start| {
        let settings = QpSettings { mode: Mode::Weighted, warm_start, level_tolerance: 1e-9, ..QpSettings::default() };
        QpResolver::new(m, levels(), settings).unwrap()
    };
    let (mut warm, mut cold) = (build(true), build(false));
    let mut rng = Lcg(59);
    let qd: Vec<f64> = m.joint_ids().map(|j| 0.8 * m.joint(j).limits.velocity * rng.next()).collect();
    let targets: Vec<Target> = bench
        .frames
        .iter()
        .map(|&frame| Target { frame, twist: Twist::from_fn(|_, _| rng.next()), pose: None })
        .collect();
    let state = State { q: bench.q_start.clone(), qd };
    warm.step(m, &state, &targets, 0.01);
    cold.step(m, &state, &targets, 0.01);
    let (w, c) = (warm.report().levels[0].error, cold.report().levels[0].error);
    // With the loose certificate: 1.464833 against clarabel's 1.458880.
    assert!(w <= c + 1e-7 * (1.0 + c), "warm start {w:.9e} ({:?}), clarabel {c:.9e}", outcomes(warm.report()));
}

/// Regression, minimised from the strict campaigns: positions, then torque
/// alone, from the start pose; the fourth step of the closed loop. The
/// torque level's certificate forgave a KKT residual of 0.055 (tolerance
/// 0.14 from a gradient scale of 1.4e7, |Zᵀg| = 1.3e4), and clarabel,
/// holding the positions as well, found torques 5e-5 lower.
#[test]
fn a_torque_term_does_not_loosen_a_strict_levels_certificate() {
    let bench = SeedBench::new();
    let m = &bench.model;
    let levels = || vec![positions(&bench), LevelSpec::new(vec![Box::new(MinTorque)])];
    let build = |warm_start| {
        let settings = QpSettings { warm_start, level_tolerance: 1e-9, ..QpSettings::default() };
        QpResolver::new(m, levels(), settings).unwrap()
    };
    let (mut warm, mut cold) = (build(true), build(false));
    let mut rng = Lcg(139);
    let qd: Vec<f64> = m.joint_ids().map(|j| 0.5 * m.joint(j).limits.velocity * rng.next()).collect();
    let targets: Vec<Target> = bench
        .frames
        .iter()
        .map(|&frame| Target { frame, twist: Twist::from_fn(|_, _| 0.3 * rng.next()), pose: None })
        .collect();
    let mut state = State { q: bench.q_start.clone(), qd };
    for step in 0..4 {
        let qd = warm.step(m, &state, &targets, 0.01).qd.clone();
        cold.step(m, &state, &targets, 0.01);
        let (w, c) = (errors(warm.report()), errors(cold.report()));
        // With the loose certificate, step 3: torque 41.736730 warm, 41.736679 by
        // clarabel, positions equal to 1e-9.
        assert!(
            lexicographic(&w, &c).is_ok(),
            "step {step}: warm {w:?} ({:?}), clarabel {c:?}",
            outcomes(warm.report())
        );
        state.q = state.q.iter().zip(&qd).map(|(q, v)| q + v * 0.01).collect();
        state.qd = qd;
    }
}
