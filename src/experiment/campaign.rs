//! A closed-loop campaign against the QP resolver: random scenarios near the
//! limits on several robots, every hard constraint checked after every step
//! from the robot's own limits (not from the box the QP computed), and the
//! step times.
//!
//! A scenario: the robot's hierarchy (its problem file's QP levels, or
//! tracking every frame) with up to two random goals below it, sometimes in
//! weighted mode; a start with joints near their limits, moving; targets
//! whose twists wander and now and then jump, with pose feedback or
//! without; a control period of 5, 10 or 20 ms; now and then a joint that
//! brakes or goes limp part-way. Starts closer than the safety distance to
//! an obstacle are drawn again.

use serde::Serialize;

use crate::dynamics::{bias_into, mass_matrix_into, DynData};
use crate::experiment::bench::{Clock, StepTimes};
use crate::experiment::CampaignError;
use crate::geometry::World;
use crate::kinematics::{forward_kinematics, KinData};
use crate::model::synthetic::{tree, SplitMix64, TreeShape};
use crate::model::{FrameId, JointId, Model};
use crate::problem::resolver::{BuildError, Form, LevelEntry, ObjectiveEntry, QpSpec, ResolverSpec, TaskEntry};
use crate::problem::Problem;
use crate::resolve::qp::{Mode, QpResolver};
use crate::resolve::{Resolver, State, Status, Target};
use crate::{Se3, Twist};

/// A robot the campaign drives.
pub struct Robot {
    /// The name reports give it: the problem file's stem (`trinal16`), or
    /// `tree 32x4`.
    pub name: String,
    /// The robot.
    pub model: Model,
    /// The obstacles and link shapes the QP keeps clear of each other, with
    /// the dampers' settings; empty for a synthetic tree.
    pub world: World,
    /// The frames that get targets.
    pub frames: Vec<FrameId>,
    /// The QP levels every scenario starts from: the problem's `[resolver]`
    /// if it is a QP, else the QP tracking `frames` alone.
    pub spec: QpSpec,
    /// The configuration the scenarios' random starts are drawn around.
    pub q_start: Vec<f64>,
}

impl Robot {
    /// A problem file's robot, world and QP levels (tracking its start
    /// frames when it has none), from the IK of its start poses. Targets go
    /// to the frames with a start pose, or to the problem's tips when there is
    /// none ([`Problem::tips`]). Fails, naming the file, when the start poses
    /// are out of reach.
    pub fn from_problem(p: &Problem) -> Result<Self, CampaignError> {
        let m = &p.model;
        let q_start = super::play::start(p)?;
        let frames: Vec<FrameId> =
            if p.start.poses.is_empty() { p.tips.clone() } else { p.start.poses.iter().map(|&(f, _)| f).collect() };
        let spec = match &p.resolver {
            Some(ResolverSpec::Qp(s)) => s.clone(),
            _ => QpSpec::default(),
        };
        let name = p.path.file_stem().map_or_else(|| m.name().to_string(), |s| s.to_string_lossy().into_owned());
        Ok(Self { name, model: m.clone(), world: p.world.clone(), frames, spec, q_start })
    }

    /// A synthetic tree of `joints` joints and `effectors` end effectors
    /// (see [`TreeShape::for_size`]), tracking every end effector, from the
    /// zero configuration. `None` when no such tree can be built.
    pub fn tree(joints: usize, effectors: usize) -> Option<Self> {
        let model = tree(TreeShape::for_size(joints, effectors)?, crate::experiment::bench::TREE_SEED);
        let frames: Vec<FrameId> = model.frame_ids().collect();
        Some(Self {
            name: format!("tree {joints}x{effectors}"),
            q_start: vec![0.0; model.nq()],
            world: World::default(),
            frames,
            spec: QpSpec::default(),
            model,
        })
    }
}

/// The worst excess over a hard constraint, beyond 1e-9, outside the
/// conflicts the steps reported (0 when none).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Excess {
    /// Over a velocity limit (rad/s, m/s).
    pub velocity: f64,
    /// Past a position limit after the step (rad, m).
    pub position: f64,
    /// Over an acceleration bound (rad/s², m/s²).
    pub acceleration: f64,
    /// An approach faster than a damper allows (m/s).
    pub damper: f64,
    /// A limp joint's torque beyond its damping's, relative to the
    /// torques it sums.
    pub free_torque: f64,
}

impl Excess {
    fn max(&mut self, o: &Excess) {
        self.velocity = self.velocity.max(o.velocity);
        self.position = self.position.max(o.position);
        self.acceleration = self.acceleration.max(o.acceleration);
        self.damper = self.damper.max(o.damper);
        self.free_torque = self.free_torque.max(o.free_torque);
    }

    /// Is every excess zero?
    pub fn none(&self) -> bool {
        *self == Excess::default()
    }

    /// The largest excess and the constraint it is over.
    pub fn worst(&self) -> (&'static str, f64) {
        [
            ("velocity", self.velocity),
            ("position", self.position),
            ("acceleration", self.acceleration),
            ("damper", self.damper),
            ("free_torque", self.free_torque),
        ]
        .into_iter()
        .fold(("none", 0.0), |w, e| if e.1 > w.1 { e } else { w })
    }
}

/// A step worth a closer look, and how to run its scenario alone:
/// `trident campaign ROBOT --scenarios 1 --steps STEPS --seed SEED`.
#[derive(Clone, Debug, Serialize)]
pub struct Incident {
    /// The scenario's number in the campaign, from 0.
    pub scenario: usize,
    /// The step's number in its scenario, from 0.
    pub step: usize,
    /// The seed that plays this scenario as a campaign's first.
    pub seed: u64,
    /// The status of a failed step, or the constraint exceeded and by how much.
    pub what: String,
}

/// What the campaign saw on one robot.
#[derive(Clone, Debug, Serialize)]
pub struct RobotReport {
    /// The robot's [`Robot::name`].
    pub robot: String,
    /// Its number of joints.
    pub joints: usize,
    /// Scenarios played.
    pub scenarios: usize,
    /// Steps played, over every scenario.
    pub steps: usize,
    /// Steps whose status was [`Status::Failed`].
    pub failed: usize,
    /// Steps whose status was [`Status::Degraded`].
    pub degraded: usize,
    /// Steps where the hard constraints conflicted and some gave way (reported).
    pub conflicts: usize,
    /// Steps that needed clarabel.
    pub clarabel: usize,
    /// Active-set iterations per step, on average and at most.
    pub iterations_mean: f64,
    /// The most active-set iterations of one step.
    pub iterations_max: u32,
    /// The worst excess over each hard constraint, over every step.
    pub excess: Excess,
    /// The smallest distance between watched bodies (m; `None` without any).
    pub min_clearance: Option<f64>,
    /// The QP steps' times by the campaign's [`Clock`], µs, over every step,
    /// with the counts of clarabel, degraded and failed steps.
    pub times: StepTimes,
    /// The first failed step.
    pub first_failure: Option<Incident>,
    /// The step with the largest excess over a hard constraint (`None`: every
    /// excess was zero).
    pub worst_excess: Option<Incident>,
    /// The first step that needed clarabel.
    pub first_clarabel: Option<Incident>,
    /// The slowest step by the campaign's clock.
    pub slowest: Option<Incident>,
}

/// Runs `scenarios` scenarios of `steps` steps on `robot`, seeded by `seed`,
/// timing each QP step by `clock`; `on_scenario(k)` after scenario k of them
/// (from 1). Fails when a random scenario's QP cannot be built from
/// `robot.spec`.
pub fn campaign(
    robot: &Robot,
    scenarios: usize,
    steps: usize,
    seed: u64,
    clock: Clock,
    on_scenario: &mut dyn FnMut(usize),
) -> Result<RobotReport, CampaignError> {
    let m = &robot.model;
    let mut report = RobotReport {
        robot: robot.name.clone(),
        joints: m.nq(),
        scenarios,
        steps: 0,
        failed: 0,
        degraded: 0,
        conflicts: 0,
        clarabel: 0,
        iterations_mean: 0.0,
        iterations_max: 0,
        excess: Excess::default(),
        min_clearance: None,
        times: StepTimes::default(),
        first_failure: None,
        worst_excess: None,
        first_clarabel: None,
        slowest: None,
    };
    let mut slowest = 0.0;
    let mut micros = Vec::with_capacity(scenarios * steps);
    let mut closest = f64::INFINITY;
    for k in 0..scenarios {
        // Scenario k of `seed` is scenario 0 of `alone`.
        let alone = seed ^ (k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let mut rng = SplitMix64(alone);
        let mut scenario = Scenario::random(robot, &mut rng, steps)?;
        for step in 0..steps {
            let outcome = scenario.step(robot, &mut rng, clock);
            let incident = |what: String| Some(Incident { scenario: k, step, seed: alone, what });
            if matches!(outcome.status, Status::Failed(_)) && report.first_failure.is_none() {
                report.first_failure = incident(outcome.status.named(&robot.model).to_string());
            }
            let (over, by) = outcome.excess.worst();
            if by > report.excess.worst().1 {
                report.worst_excess = incident(format!("{over} exceeded by {by:.3e}"));
            }
            if outcome.clarabel && report.first_clarabel.is_none() {
                report.first_clarabel = incident(format!("{} iterations, then clarabel", outcome.iterations));
            }
            if outcome.micros > slowest {
                slowest = outcome.micros;
                let how = if outcome.clarabel { ", then clarabel" } else { "" };
                report.slowest = incident(format!("{:.0} µs, {} iterations{how}", outcome.micros, outcome.iterations));
            }
            micros.push(outcome.micros);
            report.steps += 1;
            report.failed += usize::from(matches!(outcome.status, Status::Failed(_)));
            report.degraded += usize::from(matches!(outcome.status, Status::Degraded { .. }));
            report.conflicts += usize::from(outcome.conflict);
            report.clarabel += usize::from(outcome.clarabel);
            report.iterations_mean += outcome.iterations as f64;
            report.iterations_max = report.iterations_max.max(outcome.iterations);
            report.excess.max(&outcome.excess);
            closest = closest.min(outcome.min_clearance);
        }
        on_scenario(k + 1);
    }
    report.iterations_mean /= report.steps.max(1) as f64;
    report.times = StepTimes::from_micros(&mut micros, report.clarabel, report.degraded, report.failed);
    report.min_clearance = closest.is_finite().then_some(closest);
    Ok(report)
}

/// One step's outcome as the campaign checks it.
struct Outcome {
    status: Status,
    iterations: u32,
    micros: f64,
    conflict: bool,
    clarabel: bool,
    excess: Excess,
    min_clearance: f64,
}

/// A fault part-way: a joint that brakes, or goes limp with some damping.
#[derive(Clone, Copy)]
enum Fault {
    Lock(JointId),
    Free(JointId, f64),
}

struct Scenario {
    qp: QpResolver,
    state: State,
    twists: Vec<Twist>,
    poses: Vec<Se3>,
    feedback: bool,
    wander: f64,
    jump: usize,
    dt: f64,
    fault: Option<(usize, Fault)>,
    free: Vec<(JointId, f64)>,
    step: usize,
    dynamics: DynData,
    mass: nalgebra::DMatrix<f64>,
    bias: Vec<f64>,
}

fn uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.uniform()
}

fn chance(rng: &mut SplitMix64, p: f64) -> bool {
    rng.uniform() < p
}

fn index(rng: &mut SplitMix64, n: usize) -> usize {
    ((rng.uniform() * n as f64) as usize).min(n - 1)
}

/// A goal below the robot's own levels.
fn random_goal(rng: &mut SplitMix64, world: &World) -> TaskEntry {
    let objective = |name: &str, gain: f64, form: Option<Form>| {
        TaskEntry::Objective(ObjectiveEntry { objective: name.into(), gain: Some(gain), form, q: None })
    };
    let form = |rng: &mut SplitMix64| Some(if chance(rng, 0.5) { Form::Directional } else { Form::Full });
    let choices = if world.bodies.is_empty() { 7 } else { 8 };
    match index(rng, choices) {
        0 => TaskEntry::Name("torque".into()),
        1 => TaskEntry::Name("min_velocity".into()),
        2 => TaskEntry::Name("min_acceleration".into()),
        3 => TaskEntry::Name("kinetic_energy".into()),
        4 => {
            let gain = uniform(rng, 0.1, 3.0);
            objective("joint_centering", gain, form(rng))
        }
        5 | 6 => {
            let gain = uniform(rng, 0.1, 2.0);
            objective("manipulability", gain, form(rng))
        }
        _ => {
            let gain = uniform(rng, 0.2, 2.0);
            objective("clearance", gain, form(rng))
        }
    }
}

impl Scenario {
    fn random(robot: &Robot, rng: &mut SplitMix64, steps: usize) -> Result<Self, BuildError> {
        let m = &robot.model;
        let n = m.nq();
        let mut spec = robot.spec.clone();
        if spec.levels.is_empty() {
            let tasks = robot.frames.iter().map(|&f| TaskEntry::Name(m.frame(f).name.clone())).collect();
            spec.levels.push(toml::Spanned::new(0..0, LevelEntry { weight: None, required: None, tasks }));
        }
        for _ in 0..index(rng, 3) {
            let entry = LevelEntry {
                weight: Some(uniform(rng, 0.01, 1.0)),
                required: None,
                tasks: vec![random_goal(rng, &robot.world)],
            };
            spec.levels.push(toml::Spanned::new(0..0, entry));
        }
        if chance(rng, 0.15) {
            spec.settings.mode = Mode::Weighted;
            spec.levels[0].get_mut().weight = Some(10f64.powf(uniform(rng, 1.0, 4.0)));
        }
        let qp = spec.build(m, &robot.frames, &robot.world)?;
        let mut kin = KinData::new(m);
        // Joints near a limit (within 0.05), the rest near the start; away
        // from obstacles.
        let mut q = robot.q_start.clone();
        // Built once: its broad phase over the world is the set-up.
        let mut clearance = crate::geometry::Clearance::new(m, robot.world.clone());
        for attempt in 0.. {
            q = m
                .joint_ids()
                .map(|j| {
                    let l = &m.joint(j).limits;
                    if chance(rng, 0.4) {
                        let inside = uniform(rng, 0.001, 0.05);
                        if chance(rng, 0.5) {
                            l.upper - inside
                        } else {
                            l.lower + inside
                        }
                    } else {
                        (robot.q_start[j.index()] + 0.3 * uniform(rng, -1.0, 1.0)).clamp(l.lower + 0.05, l.upper - 0.05)
                    }
                })
                .collect();
            forward_kinematics(m, &mut kin, &q);
            clearance.update(m, &kin);
            if clearance.min_distance() > robot.world.settings.safety || attempt == 50 {
                break;
            }
        }
        // Moving at up to half the velocity limit, toward the nearer limit
        // more often than not.
        let qd = m
            .joint_ids()
            .map(|j| {
                let l = &m.joint(j).limits;
                let toward = if q[j.index()] > m.mid_range(j) { 1.0 } else { -1.0 };
                let sign = if chance(rng, 0.7) { toward } else { -toward };
                sign * uniform(rng, 0.0, 0.5) * l.velocity
            })
            .collect();
        let scale = 10f64.powf(uniform(rng, -2.5, 0.0));
        let twists = robot.frames.iter().map(|_| Twist::from_fn(|_, _| scale * uniform(rng, -1.0, 1.0))).collect();
        let poses = robot.frames.iter().map(|&f| *kin.frame_pose(f)).collect();
        let fault = chance(rng, 0.2).then(|| {
            let (at, j) = (index(rng, steps.max(1)), JointId::new(index(rng, n)));
            (at, if chance(rng, 0.5) { Fault::Lock(j) } else { Fault::Free(j, uniform(rng, 0.0, 1.0)) })
        });
        Ok(Self {
            qp,
            state: State { q, qd },
            twists,
            poses,
            feedback: chance(rng, 0.5),
            wander: scale * uniform(rng, 0.0, 0.1),
            jump: [7, 13, 25, usize::MAX][index(rng, 4)],
            dt: [0.005, 0.01, 0.01, 0.02][index(rng, 4)],
            fault,
            free: Vec::new(),
            step: 0,
            dynamics: DynData::new(m),
            mass: nalgebra::DMatrix::zeros(n, n),
            bias: vec![0.0; n],
        })
    }

    fn step(&mut self, robot: &Robot, rng: &mut SplitMix64, clock: Clock) -> Outcome {
        let m = &robot.model;
        let n = m.nq();
        // Before the step's solve, so a fault drawn at step 0 holds from the start.
        if let Some((_, fault)) = self.fault.filter(|&(at, _)| at == self.step) {
            match fault {
                Fault::Lock(j) => self.qp.lock(j),
                Fault::Free(j, d) => {
                    if self.qp.release(m, j, d).is_ok() {
                        self.free.push((j, d));
                    }
                }
            }
        }
        if self.step > 0 && self.step % self.jump == 0 {
            let scale = self.twists.iter().map(|t| t.amax()).fold(1e-3, f64::max);
            for t in &mut self.twists {
                *t = Twist::from_fn(|_, _| scale * uniform(rng, -1.0, 1.0));
            }
        }
        let targets: Vec<Target> = robot
            .frames
            .iter()
            .zip(&self.twists)
            .zip(&self.poses)
            .map(|((&frame, &twist), &pose)| Target { frame, twist, pose: self.feedback.then_some(pose) })
            .collect();
        let start = clock.micros();
        let r = self.qp.step(m, &self.state, &targets, self.dt);
        let micros = clock.micros() - start;
        let (status, qd, iterations) = (r.status, r.qd.clone(), r.info.iterations);
        let report = self.qp.report();
        let c = &report.conflicts;
        let mut excess = Excess::default();
        if !matches!(status, Status::Failed(_)) {
            let free = |j: JointId| self.free.iter().any(|&(f, _)| f == j);
            for (id, joint) in m.joint_ids().zip(m.joints()).filter(|&(j, _)| !free(j)) {
                let j = id.index();
                let l = &joint.limits;
                let (q, v) = (self.state.q[j], qd[j]);
                let over = |x: f64| if x > 1e-9 { x } else { 0.0 };
                excess.velocity = excess.velocity.max(over(v.abs() - l.velocity));
                let next = q + v * self.dt;
                if l.lower <= q && q <= l.upper {
                    excess.position = excess.position.max(over((l.lower - next).max(next - l.upper)));
                }
                let gave_way = c.braking.contains(&id) || c.outside.contains(&id) || c.released.contains(&id);
                if let (Some(a), false) = (l.acceleration, gave_way || self.qp.locked()[j]) {
                    let accel = (v - self.state.qd[j]).abs() / self.dt;
                    excess.acceleration = excess.acceleration.max(over(accel - a));
                }
            }
            let clearance = self.qp.clearance();
            for (i, near) in clearance.near().iter().enumerate() {
                if c.dampers.iter().any(|&(p, _)| p == near.pair) {
                    continue;
                }
                let approach: f64 = -(0..n).map(|j| clearance.gradient[(i, j)] * qd[j]).sum::<f64>();
                excess.damper = excess.damper.max((approach - clearance.damper(i) - 1e-9).max(0.0));
            }
            if !self.free.is_empty() && c.free_residual == 0.0 {
                mass_matrix_into(m, &mut self.dynamics, &self.state.q, &mut self.mass);
                bias_into(m, &mut self.dynamics, &self.state.q, &self.state.qd, &mut self.bias);
                for &(joint, damping) in &self.free {
                    let j = joint.index();
                    let inertial: Vec<f64> =
                        (0..n).map(|k| self.mass[(j, k)] * (qd[k] - self.state.qd[k]) / self.dt).collect();
                    let tau = inertial.iter().sum::<f64>() + self.bias[j] + damping * qd[j];
                    let size = 1.0 + inertial.iter().map(|t| t.abs()).sum::<f64>() + self.bias[j].abs();
                    excess.free_torque = excess.free_torque.max(((tau / size).abs() - 1e-9).max(0.0));
                }
            }
        }
        let outcome = Outcome {
            status,
            iterations,
            micros,
            conflict: c.any_released(),
            clarabel: report.used_qp,
            excess,
            min_clearance: report.min_clearance,
        };
        // On along the answer (zero velocity after a failure).
        for (pose, twist) in self.poses.iter_mut().zip(&self.twists) {
            *pose = Se3::exp(&(twist * self.dt)) * *pose;
        }
        for t in &mut self.twists {
            *t += Twist::from_fn(|_, _| self.wander * uniform(rng, -1.0, 1.0));
        }
        self.state.q = self.state.q.iter().zip(&qd).map(|(q, v)| q + v * self.dt).collect();
        self.state.qd = qd;
        self.step += 1;
        outcome
    }
}
