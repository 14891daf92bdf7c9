//! Plays a scenario: targets from the trajectories, one resolver step per
//! period, joint velocities integrated, everything recorded.

use std::time::Instant;

use crate::dynamics::{inverse_dynamics_into, DynData};
use crate::geometry::{Clearance, World};
use crate::kinematics::{forward_kinematics, manipulability, KinData};
use crate::math::{so3, Se3};
use crate::model::{reroot_with_base, FrameId, Inertia, JointId, Model};
use crate::resolve::{Resolver, ResolverError, State, Status, Target};
use crate::scenario::{Fault, FaultMode, Scenario, Trajectory};

/// What one step did, at time `t` (the state before the step).
#[derive(Clone, Debug, PartialEq)]
pub struct StepRecord {
    /// The step's time, s, from the start of the run.
    pub t: f64,
    /// The configuration before the step, in the model's joint order.
    pub q: Vec<f64>,
    /// The joint velocities the resolver returned, in the model's joint
    /// order; the run integrates q + q̇·dt with them.
    pub qd: Vec<f64>,
    /// Per frame of [`RunLog::frames`]: the distance of its origin from its
    /// target's, m (for a frame the phase does not track, from its pose at
    /// the phase's start).
    pub position_error: Vec<f64>,
    /// Per frame of [`RunLog::frames`]: the angle of the rotation from the
    /// frame to its target, rad.
    pub orientation_error: Vec<f64>,
    /// Joint torques for the step's acceleration (q̈ = (q̇ − q̇_prev)/dt) at
    /// the state before the step (semi-implicit Euler, as `q` integrates).
    /// N·m for a revolute joint, N for a prismatic one, in the model's joint
    /// order.
    pub torque: Vec<f64>,
    /// Per frame of [`RunLog::frames`]: its manipulability at `q`; NaN while
    /// the phase does not track it.
    pub manipulability: Vec<f64>,
    /// Per grasp of the scenario: how far the carried frame's pose in its
    /// carrier's frame is from the grasp, position (m) and orientation (rad).
    pub grasp_position_error: Vec<f64>,
    /// Per grasp of the scenario, as [`RunLog::grasps`] orders them: the
    /// angle of the rotation between the carried frame's pose in its
    /// carrier's frame and the grasp's, rad.
    pub grasp_orientation_error: Vec<f64>,
    /// Smallest distance between watched bodies (∞ with none).
    pub min_clearance: f64,
    /// The world pose of the model's base (the scenario's first base link):
    /// identity until a switch moves it. Any link's world pose is `base` times
    /// its pose by the model's forward kinematics at `q`, as re-rooting keeps
    /// every relative pose.
    pub base: Se3,
    /// Per frame of [`RunLog::frames`]: its desired pose at this step, `None`
    /// while the phase does not track it (the base, or idle).
    pub target: Vec<Option<Se3>>,
    /// How the resolver's step ended.
    pub status: Status,
    /// Did the QP need clarabel, its last resort, in this step?
    pub clarabel: bool,
    /// The resolver's step, wall-clock time, µs.
    pub step_us: f64,
}

/// Every step of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunLog {
    /// The resolver's [`Resolver::name`] (of the first phase's resolver).
    pub resolver: &'static str,
    /// The control period, s.
    pub dt: f64,
    /// Names of the tracked frames, in the order of the per-frame columns.
    pub frames: Vec<String>,
    /// Names of the grasps (`E3 in E2`), in the order of their columns.
    pub grasps: Vec<String>,
    /// Why the run stopped before the scenario's end (a base switch that
    /// could not be made), if it did.
    pub stopped: Option<String>,
    /// The joints let swing freely by a fault: no actuator holds their
    /// limits then.
    pub free: Vec<FreeSpan>,
    /// The steps played, in time order: one per period from t = 0 to the
    /// scenario's end, both included, unless the run stopped.
    pub steps: Vec<StepRecord>,
}

/// Joint `joint` (the model's order) swung freely from `from` until `until`
/// (s; ∞: to the end).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeSpan {
    /// The joint, in the model's joint order.
    pub joint: JointId,
    /// The time of the step at which the fault took effect, s.
    pub from: f64,
    /// The time of the step at which a later fault of the joint ended the
    /// span, s; ∞ if none did.
    pub until: f64,
}

impl RunLog {
    /// Was joint `joint` swinging freely at time `t`?
    pub fn is_free(&self, joint: JointId, t: f64) -> bool {
        self.free.iter().any(|s| s.joint == joint && s.from <= t && t < s.until)
    }
}

/// Runs `scenario` from configuration `q0` at rest with `resolver`, keeping
/// clearance from `world`'s bodies; see [`run_scenario_with`].
pub fn run_scenario(
    model: &Model,
    scenario: &Scenario,
    world: &World,
    resolver: &mut dyn Resolver,
    q0: &[f64],
) -> RunLog {
    run_scenario_with(model, scenario, world, resolver, q0, &mut |_, _| {})
}

/// Builds the resolver of a phase of a scenario with base switches: for the
/// re-rooted model, the frames tracked in the phase and the world's bodies
/// on that model.
pub type ResolverFactory<'a> = dyn FnMut(&Model, &[FrameId], &World) -> Result<Box<dyn Resolver>, String> + 'a;

/// [`run_scenario`], calling `on_step(k, total)` after step k of `total`
/// (for a progress bar).
///
/// A scenario that switches its base stops at its first switch, with the
/// steps before it and why in [`RunLog::stopped`]: use
/// [`run_scenario_switching`], which can rebuild the resolver for each phase.
/// A fault that `resolver` cannot apply (only the QP locks or frees joints)
/// stops the run the same way.
#[track_caller]
pub fn run_scenario_with(
    model: &Model,
    scenario: &Scenario,
    world: &World,
    resolver: &mut dyn Resolver,
    q0: &[f64],
    on_step: &mut dyn FnMut(usize, usize),
) -> RunLog {
    // With base switches it stops at the first (`RunLog::stopped` says so):
    // those need `run_scenario_switching` and a resolver per phase.
    run_phases(model, scenario, world, resolver, None, q0, on_step)
}

/// Runs a scenario with base switches. At each switch the model is re-rooted
/// at the configuration reached ([`reroot`](crate::model::reroot())), q and
/// q̇ carried over unchanged joint by joint (so q̇_prev still bounds the
/// acceleration), and `build` makes the next phase's resolver; `resolver`
/// plays the first phase. The log
/// keeps `model`'s joint order, each step says where `model`'s base link is
/// then ([`StepRecord::base`]), and its frames are every frame tracked in
/// some phase: while a frame is not tracked its error is measured from its
/// pose at the phase's start (zero for the base) and its manipulability is
/// NaN. Where a switch cannot be made, a resolver cannot be built or a fault
/// cannot be applied, the run stops there, with the steps up to it and why
/// in [`RunLog::stopped`].
pub fn run_scenario_switching(
    model: &Model,
    scenario: &Scenario,
    world: &World,
    resolver: &mut dyn Resolver,
    build: &mut ResolverFactory<'_>,
    q0: &[f64],
    on_step: &mut dyn FnMut(usize, usize),
) -> RunLog {
    run_phases(model, scenario, world, resolver, Some(build), q0, on_step)
}

fn run_phases(
    model: &Model,
    scenario: &Scenario,
    world: &World,
    resolver: &mut dyn Resolver,
    mut build: Option<&mut ResolverFactory<'_>>,
    q0: &[f64],
    on_step: &mut dyn FnMut(usize, usize),
) -> RunLog {
    let n = model.nq();
    let dt = scenario.dt;
    let steps = (scenario.duration() / dt).round() as usize;
    // The current phase: its model (None: `model`), world, resolver and
    // trajectories from `phase_start`; `orig_of_cur` maps its joints to `model`'s.
    let mut rerooted: Option<Model> = None;
    let mut phase_world: World;
    let mut phase_resolver: Option<Box<dyn Resolver>> = None;
    let mut trajectories = scenario.trajectories.clone();
    let mut phase_start = 0.0;
    let mut orig_of_cur: Vec<JointId> = model.joint_ids().collect();
    // The scenario's base (the station mount) has no modelled mass.
    let mut base_inertia = Inertia::zero();
    // Per joint of `model`: the current joint moving its link, and the pose of
    // the current zero configuration relative to `model`'s.
    let mut link_mover: Vec<Option<JointId>> = model.joint_ids().map(Some).collect();
    let mut zero_pose = Se3::identity();
    // The current joint moving `model`'s base link (None while it is the base).
    let mut base_mover: Option<JointId> = None;
    let mut kin = KinData::new(model);
    let mut dynamics = DynData::new(model);
    let mut clearance = Clearance::new(model, world.clone());
    let mut state = State::at_rest(q0.to_vec());
    let mut targets: Vec<Target> = trajectories_targets(&trajectories);
    let mut frames: Vec<FrameId> = trajectories.iter().map(|&(f, _)| f).collect();
    for sw in &scenario.switches {
        for &(f, _) in &sw.frames {
            if !frames.contains(&f) {
                frames.push(f);
            }
        }
    }
    forward_kinematics(model, &mut kin, q0);
    let mut held: Vec<Se3> = frames.iter().map(|&f| *kin.frame_pose(f)).collect();
    let mut log = RunLog {
        resolver: resolver.name(),
        dt,
        frames: frames.iter().map(|&f| model.frame(f).name.clone()).collect(),
        grasps: scenario
            .grasps
            .iter()
            .map(|g| format!("{} in {}", model.frame(g.frame).name, model.frame(g.carrier).name))
            .collect(),
        steps: Vec::with_capacity(steps + 1),
        stopped: None,
        free: Vec::new(),
    };
    let mut torque = vec![0.0; n];
    let mut faults = scenario.faults.iter().peekable();
    // The faults so far, to be applied again to each new phase's resolver.
    let mut failed: Vec<Fault> = Vec::new();
    let mut switches = scenario.switches.iter().peekable();
    let mut buffer = vec![0.0; n];
    for k in 0..=steps {
        let t = k as f64 * dt;
        if let Some(sw) = switches.next_if(|s| s.at <= t + 0.5 * dt) {
            let m = rerooted.as_ref().unwrap_or(model);
            let r = match reroot_with_base(m, &base_inertia, &state.q, sw.base) {
                Ok(r) => r,
                Err(e) => {
                    log.stopped = Some(format!("switch at {} s: {e}", sw.at));
                    break;
                }
            };
            base_inertia = r.base_inertia;
            r.to_new(&state.q, &mut buffer);
            state.q.copy_from_slice(&buffer);
            r.to_new(&state.qd, &mut buffer);
            state.qd.copy_from_slice(&buffer);
            orig_of_cur = r.old_of_new.iter().map(|&o| orig_of_cur[o.index()]).collect();
            // From the scenario's world, so a link's shapes come back when it
            // stops being the base: each body to the joint now moving its link.
            link_mover = link_mover.iter().map(|&l| r.mover(l)).collect();
            base_mover = r.mover(base_mover);
            zero_pose = r.base_pose * zero_pose;
            phase_world = world.clone();
            phase_world.bodies.retain(|b| b.joint.is_none_or(|j| link_mover[j.index()].is_some()));
            for body in &mut phase_world.bodies {
                if let Some(j) = body.joint {
                    body.joint = link_mover[j.index()];
                    body.shape = body.shape.transformed(&zero_pose);
                }
            }
            let m = r.model;
            kin = KinData::new(&m);
            dynamics = DynData::new(&m);
            clearance = Clearance::new(&m, phase_world.clone());
            forward_kinematics(&m, &mut kin, &state.q);
            trajectories = match sw.trajectories(|f| *kin.frame_pose(f)) {
                Ok(t) => t,
                Err(e) => {
                    log.stopped = Some(format!("switch at {} s: {e}", sw.at));
                    break;
                }
            };
            targets = trajectories_targets(&trajectories);
            phase_start = t;
            held = frames.iter().map(|&f| *kin.frame_pose(f)).collect();
            let tracked: Vec<FrameId> = trajectories.iter().map(|&(f, _)| f).collect();
            let built = match build.as_mut() {
                Some(build) => build(&m, &tracked, &phase_world),
                None => Err("a scenario with base switches needs a resolver for each phase".into()),
            };
            let mut next = match built {
                Ok(next) => next,
                Err(e) => {
                    log.stopped = Some(format!("switch at {} s: {e}", sw.at));
                    break;
                }
            };
            let applied = failed.iter().try_for_each(|f| apply(next.as_mut(), &m, f, cur_of(&orig_of_cur, f.joint)));
            if let Err(e) = applied {
                log.stopped = Some(format!("switch at {} s: {e}", sw.at));
                break;
            }
            phase_resolver = Some(next);
            rerooted = Some(m);
        }
        let m = rerooted.as_ref().unwrap_or(model);
        let resolver: &mut dyn Resolver = match &mut phase_resolver {
            Some(r) => r.as_mut(),
            None => &mut *resolver,
        };
        // `prepare` has checked that a scenario with faults has a QP.
        let mut fault_failed = None;
        while let Some(f) = faults.next_if(|f| f.at <= t + 0.5 * dt) {
            failed.push(*f);
            for span in log.free.iter_mut().filter(|s| s.joint == f.joint && s.until == f64::INFINITY) {
                span.until = t;
            }
            if let FaultMode::Free { .. } = f.mode {
                log.free.push(FreeSpan { joint: f.joint, from: t, until: f64::INFINITY });
            }
            if let Err(e) = apply(resolver, m, f, cur_of(&orig_of_cur, f.joint)) {
                fault_failed = Some(format!("fault at {} s: {e}", f.at));
            }
        }
        if fault_failed.is_some() {
            log.stopped = fault_failed;
            break;
        }
        for (target, (_, traj)) in targets.iter_mut().zip(&trajectories) {
            let (pose, twist, _) = traj.at(t - phase_start);
            target.pose = Some(pose);
            target.twist = twist;
        }
        forward_kinematics(m, &mut kin, &state.q);
        clearance.update(m, &kin);
        let (mut position_error, mut orientation_error, mut manip) = (Vec::new(), Vec::new(), Vec::new());
        let mut desired = Vec::with_capacity(frames.len());
        for (&frame, held) in frames.iter().zip(&held) {
            let target = targets.iter().find(|t| t.frame == frame);
            let (g, gd) = (kin.frame_pose(frame), target.map_or(*held, |t| t.pose.unwrap_or_default()));
            position_error.push((gd.translation - g.translation).norm());
            orientation_error.push(so3::log(&(gd.rotation * g.rotation.transpose())).norm());
            manip.push(target.map_or(f64::NAN, |_| manipulability(m, &kin, frame)));
            desired.push(target.and_then(|t| t.pose));
        }
        // At the current zero configuration `model`'s base link is at
        // `zero_pose`; its current mover carries it from there.
        let base = base_mover.map_or(zero_pose, |j| *kin.joint_prefix(j) * zero_pose);
        let (mut grasp_position_error, mut grasp_orientation_error) = (Vec::new(), Vec::new());
        for g in &scenario.grasps {
            let held = kin.frame_pose(g.carrier).inverse() * *kin.frame_pose(g.frame);
            grasp_position_error.push((held.translation - g.relative.translation).norm());
            grasp_orientation_error.push(so3::log(&(g.relative.rotation * held.rotation.transpose())).norm());
        }
        let start = Instant::now();
        let result = resolver.step(m, &state, &targets, dt);
        let step_us = start.elapsed().as_secs_f64() * 1e6;
        let qd = result.qd.clone();
        let (status, clarabel) = (result.status, result.info.clarabel);
        let qdd: Vec<f64> = qd.iter().zip(&state.qd).map(|(a, b)| (a - b) / dt).collect();
        // Forces at the state before the step, as the integration applies them.
        inverse_dynamics_into(m, &mut dynamics, &state.q, &state.qd, &qdd, &mut torque);
        let in_model_order = |v: &[f64]| {
            let mut out = vec![0.0; n];
            for (x, &o) in v.iter().zip(&orig_of_cur) {
                out[o.index()] = *x;
            }
            out
        };
        log.steps.push(StepRecord {
            t,
            q: in_model_order(&state.q),
            qd: in_model_order(&qd),
            position_error,
            orientation_error,
            torque: in_model_order(&torque),
            manipulability: manip,
            grasp_position_error,
            grasp_orientation_error,
            min_clearance: clearance.min_distance(),
            base,
            target: desired,
            status,
            clarabel,
            step_us,
        });
        state.q = state.q.iter().zip(&qd).map(|(q, v)| q + v * dt).collect();
        state.qd = qd;
        on_step(k + 1, steps + 1);
    }
    log
}

fn trajectories_targets(trajectories: &[(FrameId, Trajectory)]) -> Vec<Target> {
    trajectories.iter().map(|&(frame, _)| Target { frame, twist: Default::default(), pose: None }).collect()
}

/// Applies `fault` to `resolver`, for the joint that is `joint` in `model`.
fn apply(resolver: &mut dyn Resolver, model: &Model, fault: &Fault, joint: JointId) -> Result<(), ResolverError> {
    match fault.mode {
        FaultMode::Lock => resolver.lock_joint(joint),
        FaultMode::Free { damping } => resolver.release_joint(model, joint, damping),
    }
}

/// The current index of joint `orig` of the scenario's model.
fn cur_of(orig_of_cur: &[JointId], orig: JointId) -> JointId {
    JointId::new(orig_of_cur.iter().position(|&o| o == orig).expect("a permutation"))
}
