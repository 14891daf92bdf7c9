//! Timed control steps, shared by the criterion benches (`benches/`) and
//! `trident bench-scaling`, so that both time the same workloads.
//!
//! A workload is a resolver, a start configuration and a [`Motion`] of the
//! target frames. A reference resolver tracks the motion in closed loop
//! ([`trajectory`]); criterion times one step, repeated, at the state it
//! reaches at the motion's peak speed, and `trident bench-scaling` times the
//! step at every state of the loop ([`time_steps`]) and reports the median
//! and the 99th percentile, which criterion does not.
//!
//! Two families: every resolver on the seed robot ([`SeedBench`]), free and
//! with limits binding; and the QP step on synthetic trees of 16 to 128
//! joints ([`scaling`]).

use std::time::Instant;

use nalgebra::{Matrix6xX, Vector3};
use serde::Serialize;

use crate::geometry::{Body, ClearanceSettings, Shape, World};
use crate::kinematics::spatial_jacobian_into;
use crate::model::synthetic::{tree, TreeShape};
use crate::model::FrameId;
use crate::resolve::qp::{FrameAxes, FrameTask, JointCentering, Manipulability, MinTorque, Task};
use crate::resolve::DEFAULT_GAIN;
use crate::{
    forward_kinematics, parse_problem, solve_pose, IkSettings, IkStatus, KinData, LevelSpec, Model, PinvSettings,
    QpResolver, QpSettings, ResolvedRateSettings, Resolver, Se3, State, Status, Target, Twist, Unified,
    WristPartitioned,
};

/// Control period of every workload (s).
pub const DT: f64 = 0.01;

/// Every tracked frame screws out along a twist ξ from its start pose and
/// back, starting and ending at rest: g_d(t) = exp(ξ̂ s(t)) g(0) with
/// s(t) = (T/2π)(1 − cos 2πt/T), so V_d = ξ sin(2πt/T), at its peak ξ at
/// t = T/4. It can run for ever and stays near the start poses, and it asks
/// for no jump in speed.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    frames: Vec<FrameId>,
    start: Vec<Se3>,
    screws: Vec<Twist>,
    /// T (s).
    period: f64,
}

impl Motion {
    /// `screws[i]` for `frames[i]`, from their poses at `q`.
    #[track_caller]
    pub fn new(model: &Model, q: &[f64], frames: &[FrameId], screws: Vec<Twist>, period: f64) -> Self {
        assert_eq!(frames.len(), screws.len(), "one screw per frame");
        let mut data = KinData::new(model);
        forward_kinematics(model, &mut data, q);
        let start = frames.iter().map(|&f| *data.frame_pose(f)).collect();
        Self { frames: frames.to_vec(), start, screws, period }
    }

    /// The frames that get targets, in the order of the targets.
    pub fn frames(&self) -> &[FrameId] {
        &self.frames
    }

    /// The time of peak speed, T/4 (s).
    pub fn peak(&self) -> f64 {
        0.25 * self.period
    }

    /// The targets at time `t` (s), into `out` (cleared first).
    pub fn targets_into(&self, t: f64, out: &mut Vec<Target>) {
        let w = std::f64::consts::TAU / self.period;
        let (s, speed) = ((1.0 - (w * t).cos()) / w, (w * t).sin());
        out.clear();
        out.extend(self.frames.iter().zip(&self.start).zip(&self.screws).map(|((&frame, g0), xi)| Target {
            frame,
            twist: xi * speed,
            pose: Some(Se3::exp(&(xi * s)) * *g0),
        }));
    }
}

/// The spatial twist of a body whose point `p` moves at `velocity` while
/// it turns at `angular` (about an axis through `p`).
pub fn twist_at(p: Vector3<f64>, velocity: Vector3<f64>, angular: Vector3<f64>) -> Twist {
    let v = velocity - angular.cross(&p);
    Twist::new(v.x, v.y, v.z, angular.x, angular.y, angular.z)
}

/// The input of one step: the state at its start and the targets.
pub type Step = (State, Vec<Target>);

/// The first `steps` steps of `resolver`'s closed loop along `motion` from
/// rest at `q0` (θ ← θ + θ̇ dt).
pub fn trajectory<R: Resolver + ?Sized>(
    model: &Model,
    resolver: &mut R,
    q0: &[f64],
    motion: &Motion,
    steps: usize,
) -> Vec<Step> {
    let mut out: Vec<Step> = Vec::with_capacity(steps);
    let mut state = State::at_rest(q0.to_vec());
    for k in 0..steps {
        let mut targets = Vec::with_capacity(motion.frames().len());
        motion.targets_into(k as f64 * DT, &mut targets);
        let qd = resolver.step(model, &state, &targets, DT).qd.clone();
        let q = state.q.iter().zip(&qd).map(|(q, v)| q + v * DT).collect();
        out.push((std::mem::replace(&mut state, State { q, qd }), targets));
    }
    out
}

/// What a step's time is measured by (the command line's `--clock`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Clock {
    /// Wall-clock time: what a control loop sees.
    #[default]
    Wall,
    /// The thread's CPU time: leaves out the time other processes held the
    /// core, so a shared machine's load does not inflate the tail.
    Cpu,
}

impl Clock {
    /// Now, in µs from an arbitrary origin.
    pub fn micros(self) -> f64 {
        match self {
            Clock::Wall => {
                use std::sync::OnceLock;
                static ORIGIN: OnceLock<Instant> = OnceLock::new();
                ORIGIN.get_or_init(Instant::now).elapsed().as_secs_f64() * 1e6
            }
            Clock::Cpu => cpu_time::ThreadTime::now().as_duration().as_secs_f64() * 1e6,
        }
    }
}

/// Per-step times (µs) and what the steps returned.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StepTimes {
    /// Steps timed (after the warm-up).
    pub steps: usize,
    /// The median step time, µs.
    pub median: f64,
    /// The 99th percentile (nearest rank), µs.
    pub p99: f64,
    /// The slowest step, µs.
    pub max: f64,
    /// Timed steps that called clarabel (QP resolver only; 0 otherwise).
    pub clarabel_steps: usize,
    /// Timed steps whose status was [`Status::Degraded`].
    pub degraded: usize,
    /// Timed steps whose status was [`Status::Failed`].
    pub failed: usize,
}

impl StepTimes {
    /// The median, p99 and max of `micros` (sorted here), with the counts;
    /// all zero for no steps.
    pub fn from_micros(micros: &mut [f64], clarabel_steps: usize, degraded: usize, failed: usize) -> Self {
        if micros.is_empty() {
            return Self::default();
        }
        micros.sort_by(f64::total_cmp);
        let pick = |q: f64| micros[((micros.len() - 1) as f64 * q).round() as usize];
        Self {
            steps: micros.len(),
            median: pick(0.5),
            p99: pick(0.99),
            max: pick(1.0),
            clarabel_steps,
            degraded,
            failed,
        }
    }
}

/// Runs `resolver` on each of `steps` in turn and times the steps after the
/// first `warmup` one by one (the step alone) by `clock`.
///
/// # Panics
/// If no step is left to time.
#[track_caller]
pub fn time_steps<R: Resolver + ?Sized>(
    model: &Model,
    resolver: &mut R,
    steps: &[Step],
    warmup: usize,
    clock: Clock,
) -> StepTimes {
    assert!(steps.len() > warmup, "{} steps leave none to time after a warm-up of {warmup}", steps.len());
    let mut micros = Vec::with_capacity(steps.len() - warmup);
    let (mut clarabel_steps, mut degraded, mut failed) = (0, 0, 0);
    for (k, (state, targets)) in steps.iter().enumerate() {
        let start = clock.micros();
        let r = resolver.step(model, state, targets, DT);
        let elapsed = clock.micros() - start;
        let (status, clarabel) = (r.status, r.info.clarabel);
        if k >= warmup {
            micros.push(elapsed);
            clarabel_steps += usize::from(clarabel);
            degraded += usize::from(matches!(status, Status::Degraded { .. }));
            failed += usize::from(matches!(status, Status::Failed(_)));
        }
    }
    StepTimes::from_micros(&mut micros, clarabel_steps, degraded, failed)
}

/// The least-squares slope of ln y against ln x, one slope shared by every
/// group and an intercept per group (a group: the points of one end-effector
/// count). `None` without two distinct x in some group.
pub fn fit_exponent(groups: &[Vec<(f64, f64)>]) -> Option<f64> {
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for g in groups.iter().filter(|g| !g.is_empty()) {
        let logs: Vec<(f64, f64)> = g.iter().map(|&(x, y)| (x.ln(), y.ln())).collect();
        let n = logs.len() as f64;
        let (mx, my) = logs.iter().fold((0.0, 0.0), |(a, b), &(x, y)| (a + x / n, b + y / n));
        for (x, y) in logs {
            sxy += (x - mx) * (y - my);
            sxx += (x - mx) * (x - mx);
        }
    }
    (sxx > 1e-12).then(|| sxy / sxx)
}

/// Where the seed-robot workloads run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Regime {
    /// The targets move slowly: the least-norm motion comes nowhere near a
    /// limit.
    Free,
    /// The targets move 10× faster, beyond what the joints' speed and
    /// acceleration limits allow.
    VelocityLimitsBind,
    /// The wrist roll of each branch starts 0.02 rad inside a position limit
    /// and the targets roll the tools the way that joint would take them.
    PositionLimitsBind,
}

impl Regime {
    /// Every regime, in the order the benches report them.
    pub const ALL: [Regime; 3] = [Regime::Free, Regime::VelocityLimitsBind, Regime::PositionLimitsBind];

    /// The regime's name in bench names and `bench-scaling`'s output
    /// (`free`, `velocity_limits_bind`, `position_limits_bind`).
    pub fn as_str(self) -> &'static str {
        match self {
            Regime::Free => "free",
            Regime::VelocityLimitsBind => "velocity_limits_bind",
            Regime::PositionLimitsBind => "position_limits_bind",
        }
    }
}

/// The resolver of a workload.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// The paper's Eq. 7, undamped.
    Unified,
    /// The paper's Eqs. 8–15.
    Wrist,
    /// Eq. 7 with damping λ = 0.01: the dense damped-least-squares step.
    DenseDls,
    /// The QP: both frame tasks, then `secondary` strict levels out of
    /// torque, manipulability and joint centring (in that order), with
    /// `obstacles` balls near the tools.
    Qp {
        /// Strict levels below tracking, 0 to 3.
        secondary: usize,
        /// Balls placed around the tool tips ([`SeedBench::obstacles`]); with
        /// any, the tools' capsules are watched as well.
        obstacles: usize,
    },
}

/// A resolver in a regime on the seed robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Workload {
    /// The resolver.
    pub method: Method,
    /// Where it runs: free, or with limits binding.
    pub regime: Regime,
}

impl Workload {
    /// The full workload of the targets: both tasks, three strict
    /// levels, limits and four obstacles.
    pub fn full(regime: Regime) -> Self {
        Self { method: Method::Qp { secondary: 3, obstacles: 4 }, regime }
    }

    /// The bench name after `step/`: `unified/trinal16`, `qp/3_levels/free`, …
    pub fn name(&self) -> String {
        let regime = self.regime.as_str();
        let plain = |method: &str| match self.regime {
            Regime::Free => format!("{method}/trinal16"),
            _ => format!("{method}/trinal16/{regime}"),
        };
        match self.method {
            Method::Unified => plain("unified"),
            Method::Wrist => plain("wrist"),
            Method::DenseDls => plain("dense_dls"),
            Method::Qp { secondary, obstacles } => {
                let levels = match secondary {
                    0 => "tasks_only".to_string(),
                    1 => "1_level".to_string(),
                    n => format!("{n}_levels"),
                };
                match (obstacles, self.regime) {
                    (0, _) => format!("qp/{levels}/{regime}"),
                    (n, Regime::Free) => format!("qp/{levels}/{n}_obstacles"),
                    (n, _) => format!("qp/{levels}/{n}_obstacles/{regime}"),
                }
            }
        }
    }

    /// Every workload the benches and `trident bench-scaling --workloads`
    /// time: each resolver free and binding; the QP with 0, 1, 2 and 3
    /// secondary levels, and with 0, 4 and 16 obstacles.
    pub fn all() -> Vec<Workload> {
        let mut out = Vec::new();
        for method in [Method::DenseDls, Method::Unified, Method::Wrist] {
            out.extend(Regime::ALL.map(|regime| Workload { method, regime }));
        }
        let qp = |secondary, obstacles, regime| Workload { method: Method::Qp { secondary, obstacles }, regime };
        out.push(qp(0, 0, Regime::Free));
        out.push(qp(1, 0, Regime::Free));
        out.push(qp(2, 0, Regime::Free));
        out.extend(Regime::ALL.map(|regime| qp(3, 0, regime)));
        out.extend(Regime::ALL.map(Workload::full));
        out.push(qp(3, 16, Regime::Free));
        out
    }
}

/// The seed robot (the bundled `problems/trinal16.toml`) set up for timing.
pub struct SeedBench {
    /// The seed robot, 16 joints.
    pub model: Model,
    /// E2 and E3.
    pub frames: Vec<FrameId>,
    /// The paper's initial poses, by position IK from the file's seed.
    pub q_start: Vec<f64>,
}

impl SeedBench {
    /// The seed robot from the copy of `problems/trinal16.toml` built into
    /// the crate, at the IK of its start poses.
    ///
    /// # Panics
    /// If that file no longer loads or its start poses are out of reach.
    pub fn new() -> Self {
        let src = include_str!("../../problems/trinal16.toml");
        let p = parse_problem(src, "problems/trinal16.toml".as_ref()).expect("the bundled problem loads");
        let seed = p.start.seed.clone().expect("the bundled problem has a seed");
        let ik = solve_pose(&p.model, &p.start.pose_targets(), &seed, &IkSettings::default());
        assert_eq!(ik.status, IkStatus::Converged, "the paper's initial poses are reachable");
        let frames = p.start.poses.iter().map(|&(f, _)| f).collect();
        Self { model: p.model, frames, q_start: ik.q }
    }

    /// Where a regime's loop starts and how its targets move.
    pub fn start(&self, regime: Regime) -> (Vec<f64>, Motion) {
        let m = &self.model;
        // E2 slides at 4 cm/s and turns at 0.1 rad/s about the vertical through
        // its tip; E3 slides as fast and turns about x.
        let mut data = KinData::new(m);
        forward_kinematics(m, &mut data, &self.q_start);
        let tip = |f: FrameId| data.frame_pose(f).translation;
        let screws = vec![
            twist_at(tip(self.frames[0]), Vector3::new(0.03, -0.02, 0.02), Vector3::new(0.0, 0.0, 0.1)),
            twist_at(tip(self.frames[1]), Vector3::new(0.02, 0.02, -0.02), Vector3::new(0.1, 0.0, 0.0)),
        ];
        match regime {
            Regime::Free => (self.q_start.clone(), Motion::new(m, &self.q_start, &self.frames, screws, 4.0)),
            Regime::VelocityLimitsBind => {
                let fast = screws.into_iter().map(|s| s * 10.0).collect();
                (self.q_start.clone(), Motion::new(m, &self.q_start, &self.frames, fast, 2.0))
            }
            Regime::PositionLimitsBind => {
                let mut q = self.q_start.clone();
                let mut toward = Vec::new();
                for &f in &self.frames {
                    // The joint that carries the tool (the wrist roll), near
                    // the limit it is nearer: turning it rolls the tool about
                    // its own axis, so the tip stays clear of the obstacles.
                    let j = m.frame(f).joint.expect("the tools are on joints");
                    let l = &m.joint(j).limits;
                    let up = q[j.index()] >= m.mid_range(j);
                    q[j.index()] = if up { l.upper - 0.02 } else { l.lower + 0.02 };
                    toward.push((j, if up { 1.0 } else { -1.0 }));
                }
                // Each frame's twist when its joint alone turns toward the limit at 0.2 rad/s:
                // the least-norm motion pushes that joint on.
                let mut data = KinData::new(m);
                forward_kinematics(m, &mut data, &q);
                let mut jac = Matrix6xX::zeros(m.nq());
                let screws = self
                    .frames
                    .iter()
                    .zip(&toward)
                    .map(|(&f, &(j, sign))| {
                        spatial_jacobian_into(m, &data, f, &mut jac);
                        jac.column(j.index()) * (0.2 * sign)
                    })
                    .collect();
                let motion = Motion::new(m, &q, &self.frames, screws, 8.0);
                (q, motion)
            }
        }
    }

    /// The QP's levels: both frame tasks, then `secondary` (at most 3) of
    /// torque, manipulability and joint centring.
    pub fn levels(&self, secondary: usize) -> Vec<LevelSpec> {
        let m = &self.model;
        let tracking: Vec<Box<dyn Task>> = self
            .frames
            .iter()
            .map(|&f| Box::new(FrameTask::new(m, f, FrameAxes::Full, DEFAULT_GAIN)) as Box<dyn Task>)
            .collect();
        let lower: [Box<dyn Task>; 3] = [
            Box::new(MinTorque),
            Box::new(Manipulability::new(m, self.frames.clone(), 0.5)),
            Box::new(JointCentering { gain: 0.2 }),
        ];
        assert!(secondary <= lower.len(), "at most {} secondary levels", lower.len());
        let mut out = vec![LevelSpec::new(tracking)];
        out.extend(lower.into_iter().take(secondary).map(|t| LevelSpec::new(vec![t])));
        out
    }

    /// Each tool (from its wrist frame to its end effector, radius 0.04 m)
    /// and `count` balls of radius 0.05 m, half around each tool tip at `q`:
    /// evenly on a ring of radius 0.2 m across the tool, so every ball starts
    /// within the dampers' influence (0.11 m away) and none in the way.
    pub fn obstacles(&self, q: &[f64], count: usize) -> World {
        let m = &self.model;
        let mut data = KinData::new(m);
        forward_kinematics(m, &mut data, q);
        let mut bodies = Vec::new();
        let per_tool = count.div_ceil(self.frames.len());
        for (k, &e) in self.frames.iter().enumerate() {
            // The seed robot names the wrist centre of end effector `E2` `W2`.
            let wrist = m.frame_id(&m.frame(e).name.replacen('E', "W", 1)).expect("each tool has a wrist frame");
            bodies.push(Body {
                name: format!("tool_{}", m.frame(e).name),
                joint: m.frame(e).joint,
                shape: Shape::Capsule {
                    a: m.frame(wrist).pose0.translation,
                    b: m.frame(e).pose0.translation,
                    radius: 0.04,
                },
            });
            let tip = data.frame_pose(e).translation;
            let axis = (tip - data.frame_pose(wrist).translation).normalize();
            let across = axis.cross(&if axis.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() }).normalize();
            let third = axis.cross(&across);
            for i in 0..per_tool.min(count.saturating_sub(k * per_tool)) {
                let angle = std::f64::consts::TAU * i as f64 / per_tool as f64;
                let center = tip + (across * angle.cos() + third * angle.sin()) * 0.2;
                bodies.push(Body {
                    name: format!("ball{}", bodies.len()),
                    joint: None,
                    shape: Shape::Sphere { center, radius: 0.05 },
                });
            }
        }
        World { bodies, settings: ClearanceSettings::default(), ..World::default() }
    }

    /// The QP of a workload, its obstacles placed at the regime's start.
    pub fn qp(&self, secondary: usize, obstacles: usize, regime: Regime) -> QpResolver {
        let world = if obstacles == 0 { World::default() } else { self.obstacles(&self.start(regime).0, obstacles) };
        QpResolver::with_world(&self.model, self.levels(secondary), QpSettings::default(), world)
            .expect("the seed workloads are valid QPs")
    }

    /// The resolver of a workload.
    pub fn resolver(&self, w: Workload) -> Box<dyn Resolver> {
        let (m, frames) = (&self.model, &self.frames);
        match w.method {
            Method::Unified => Box::new(Unified::new(m, frames, ResolvedRateSettings::default())),
            Method::Wrist => Box::new(
                WristPartitioned::new(m, frames, ResolvedRateSettings::default()).expect("the seed robot has wrists"),
            ),
            Method::DenseDls => {
                let pinv = PinvSettings { damping: 0.01, ..PinvSettings::default() };
                Box::new(Unified::new(m, frames, ResolvedRateSettings { pinv, ..ResolvedRateSettings::default() }))
            }
            Method::Qp { secondary, obstacles } => Box::new(self.qp(secondary, obstacles, w.regime)),
        }
    }

    /// The steps every workload of a regime is timed at: the closed loop of a
    /// reference resolver, the least-norm Eq. 7 in free motion (no limit is
    /// near) and, when limits bind, the QP tracking alone within the limits
    /// and the 4 obstacles (the least-norm motion they allow; lower levels
    /// would add motions of their own). Every resolver then sees the same
    /// states, whatever its own choices would have made of them.
    pub fn trajectory(&self, regime: Regime, steps: usize) -> Vec<Step> {
        let (q0, motion) = self.start(regime);
        match regime {
            Regime::Free => {
                let mut unified = Unified::new(&self.model, &self.frames, ResolvedRateSettings::default());
                trajectory(&self.model, &mut unified, &q0, &motion, steps)
            }
            _ => trajectory(&self.model, &mut self.qp(0, 4, regime), &q0, &motion, steps),
        }
    }

    /// The step criterion times for a regime: the reference's state at the
    /// motion's peak speed, and the targets there.
    pub fn bench_state(&self, regime: Regime) -> Step {
        let peak = (self.start(regime).1.peak() / DT).round() as usize;
        self.trajectory(regime, peak + 1).pop().expect("one step at least")
    }

    /// Times a workload's resolver at each of `steps` (from [`trajectory`](Self::trajectory)
    /// of its regime) after `warmup` of them.
    pub fn time(&self, w: Workload, steps: &[Step], warmup: usize, clock: Clock) -> StepTimes {
        time_steps(&self.model, self.resolver(w).as_mut(), steps, warmup, clock)
    }
}

impl Default for SeedBench {
    fn default() -> Self {
        Self::new()
    }
}

/// Seed of the synthetic trees of the scaling bench.
pub const TREE_SEED: u64 = 1;

/// The QP of the scaling bench: one level tracking every end effector's
/// full pose, 6 rows each, and the joint limits; nothing grows with the
/// number of joints but the columns.
pub fn scaling_qp(model: &Model) -> QpResolver {
    let tasks = model
        .frame_ids()
        .map(|f| Box::new(FrameTask::new(model, f, FrameAxes::Full, DEFAULT_GAIN)) as Box<dyn Task>)
        .collect();
    QpResolver::new(model, vec![LevelSpec::new(tasks)], QpSettings::default()).expect("one frame task per effector")
}

/// The scaling bench's motion from the zero configuration: end effector i of
/// k slides at 5 cm/s in direction φ = 2πi/k about the vertical and turns at
/// 0.1 rad/s about its own horizontal axis across that direction; period 4 s.
pub fn scaling_motion(model: &Model) -> Motion {
    let q0 = vec![0.0; model.nq()];
    let k = model.frames().len();
    let screws = model
        .frames()
        .iter()
        .enumerate()
        .map(|(i, frame)| {
            let phi = std::f64::consts::TAU * i as f64 / k as f64;
            let (v, w) =
                (Vector3::new(phi.cos(), phi.sin(), 0.0) * 0.05, Vector3::new(-phi.sin(), phi.cos(), 0.0) * 0.1);
            twist_at(frame.pose0.translation, v, w)
        })
        .collect();
    let frames: Vec<FrameId> = model.frame_ids().collect();
    Motion::new(model, &q0, &frames, screws, 4.0)
}

/// One cell of the scaling table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScalingRow {
    /// The tree's number of joints.
    pub joints: usize,
    /// Its number of end effectors.
    pub effectors: usize,
    /// `None`: the combination cannot be built ([`TreeShape::for_size`]).
    pub shape: Option<TreeShape>,
    /// The QP step's times on that tree; `None` when it cannot be built.
    pub times: Option<StepTimes>,
}

/// Times the scaling bench's loop on the synthetic tree of every
/// combination of `joints` and `effectors`.
pub fn scaling(joints: &[usize], effectors: &[usize], warmup: usize, steps: usize, clock: Clock) -> Vec<ScalingRow> {
    let mut rows = Vec::new();
    for &n in joints {
        for &k in effectors {
            let shape = TreeShape::for_size(n, k);
            let times = shape.map(|s| {
                let model = tree(s, TREE_SEED);
                let mut qp = scaling_qp(&model);
                let q0 = vec![0.0; model.nq()];
                // The QP's own closed loop, replayed under the clock.
                let steps = trajectory(&model, &mut qp, &q0, &scaling_motion(&model), warmup + steps);
                time_steps(&model, &mut qp, &steps, warmup, clock)
            });
            rows.push(ScalingRow { joints: n, effectors: k, shape, times });
        }
    }
    rows
}

/// The fitted exponent of the median step time in the number of joints:
/// per end-effector count with at least two sizes, then one slope over all
/// of them (an intercept per count).
pub fn scaling_exponents(rows: &[ScalingRow]) -> (Vec<(usize, f64)>, Option<f64>) {
    let mut counts: Vec<usize> = rows.iter().map(|r| r.effectors).collect();
    counts.sort_unstable();
    counts.dedup();
    let groups: Vec<(usize, Vec<(f64, f64)>)> = counts
        .into_iter()
        .map(|k| {
            let points = rows
                .iter()
                .filter(|r| r.effectors == k)
                .filter_map(|r| r.times.map(|t| (r.joints as f64, t.median)))
                .collect();
            (k, points)
        })
        .collect();
    let each = groups.iter().filter_map(|(k, g)| fit_exponent(std::slice::from_ref(g)).map(|e| (*k, e))).collect();
    let all: Vec<Vec<(f64, f64)>> = groups.into_iter().map(|(_, g)| g).collect();
    (each, fit_exponent(&all))
}
