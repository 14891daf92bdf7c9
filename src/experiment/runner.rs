//! Plays a scenario: targets from the trajectories, one resolver step per
//! period, joint velocities integrated, everything recorded.

use std::time::Instant;

use crate::dynamics::{inverse_dynamics_into, DynData};
use crate::kinematics::{forward_kinematics, manipulability, KinData};
use crate::math::so3;
use crate::model::Model;
use crate::resolve::qp::{Clearance, World};
use crate::resolve::{Resolver, State, Status, Target};
use crate::scenario::Scenario;

/// What one step did, at time `t` (the state before the step).
#[derive(Clone, Debug, PartialEq)]
pub struct StepRecord {
    pub t: f64,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    /// Per tracked frame: position (m) and orientation (rad) error.
    pub position_error: Vec<f64>,
    pub orientation_error: Vec<f64>,
    /// Joint torques for the step's acceleration (q̈ = (q̇ − q̇_prev)/dt).
    pub torque: Vec<f64>,
    pub manipulability: Vec<f64>,
    /// Per grasp of the scenario: how far the carried frame's pose in its
    /// carrier's frame is from the grasp, position (m) and orientation (rad).
    pub grasp_position_error: Vec<f64>,
    pub grasp_orientation_error: Vec<f64>,
    /// Smallest distance between watched bodies (∞ with none).
    pub min_clearance: f64,
    pub status: Status,
    pub step_us: f64,
}

/// Every step of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunLog {
    pub resolver: &'static str,
    pub dt: f64,
    /// Names of the tracked frames, in the order of the per-frame columns.
    pub frames: Vec<String>,
    /// Names of the grasps (`E3 in E2`), in the order of their columns.
    pub grasps: Vec<String>,
    pub steps: Vec<StepRecord>,
}

/// Runs `scenario` from configuration `q0` at rest.
pub fn run_scenario(
    model: &Model,
    scenario: &Scenario,
    world: &World,
    resolver: &mut dyn Resolver,
    q0: &[f64],
) -> RunLog {
    run_scenario_with(model, scenario, world, resolver, q0, &mut |_, _| {})
}

/// [`run_scenario`], calling `on_step(k, total)` after step k of `total`
/// (for a progress bar).
pub fn run_scenario_with(
    model: &Model,
    scenario: &Scenario,
    world: &World,
    resolver: &mut dyn Resolver,
    q0: &[f64],
    on_step: &mut dyn FnMut(usize, usize),
) -> RunLog {
    let n = model.nq();
    let dt = scenario.dt;
    let steps = (scenario.duration() / dt).round() as usize;
    let mut kin = KinData::new(model);
    let mut dynamics = DynData::new(model);
    let mut clearance = Clearance::new(model, world.clone());
    let mut state = State::at_rest(q0.to_vec());
    let mut targets: Vec<Target> = scenario
        .trajectories
        .iter()
        .map(|&(frame, _)| Target { frame, twist: Default::default(), pose: None })
        .collect();
    let mut log = RunLog {
        resolver: resolver.name(),
        dt,
        frames: scenario.trajectories.iter().map(|&(f, _)| model.frame(f).name.clone()).collect(),
        grasps: scenario
            .grasps
            .iter()
            .map(|g| format!("{} in {}", model.frame(g.frame).name, model.frame(g.carrier).name))
            .collect(),
        steps: Vec::with_capacity(steps + 1),
    };
    let mut torque = vec![0.0; n];
    let mut faults = scenario.faults.iter().peekable();
    for k in 0..=steps {
        let t = k as f64 * dt;
        // `prepare` has checked that a scenario with faults has a QP.
        while let Some(f) = faults.next_if(|f| f.at <= t + 0.5 * dt) {
            resolver.lock_joint(f.joint);
        }
        for (target, (_, traj)) in targets.iter_mut().zip(&scenario.trajectories) {
            let (pose, twist, _) = traj.at(t);
            target.pose = Some(pose);
            target.twist = twist;
        }
        forward_kinematics(model, &mut kin, &state.q);
        clearance.update(model, &kin);
        let (mut position_error, mut orientation_error, mut manip) = (Vec::new(), Vec::new(), Vec::new());
        for target in &targets {
            let (g, gd) = (kin.frame_pose(target.frame), target.pose.unwrap_or_default());
            position_error.push((gd.translation - g.translation).norm());
            orientation_error.push(so3::log(&(gd.rotation * g.rotation.transpose())).norm());
            manip.push(manipulability(model, &kin, target.frame));
        }
        let (mut grasp_position_error, mut grasp_orientation_error) = (Vec::new(), Vec::new());
        for g in &scenario.grasps {
            let held = kin.frame_pose(g.carrier).inverse() * *kin.frame_pose(g.frame);
            grasp_position_error.push((held.translation - g.relative.translation).norm());
            grasp_orientation_error.push(so3::log(&(g.relative.rotation * held.rotation.transpose())).norm());
        }
        let start = Instant::now();
        let result = resolver.step(model, &state, &targets, dt);
        let step_us = start.elapsed().as_secs_f64() * 1e6;
        let qd = result.qd.clone();
        let status = result.status;
        let qdd: Vec<f64> = qd.iter().zip(&state.qd).map(|(a, b)| (a - b) / dt).collect();
        inverse_dynamics_into(model, &mut dynamics, &state.q, &qd, &qdd, &mut torque);
        log.steps.push(StepRecord {
            t,
            q: state.q.clone(),
            qd: qd.clone(),
            position_error,
            orientation_error,
            torque: torque.clone(),
            manipulability: manip,
            grasp_position_error,
            grasp_orientation_error,
            min_clearance: clearance.min_distance(),
            status,
            step_us,
        });
        state.q = state.q.iter().zip(&qd).map(|(q, v)| q + v * dt).collect();
        state.qd = qd;
        on_step(k + 1, steps + 1);
    }
    log
}
