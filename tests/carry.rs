//! Cooperative carrying: the relative task's rows against finite
//! differences, carried targets, and the grasp held through carry.toml.

#![cfg(feature = "cli")]

mod common;

use common::{seed_robot_at_start, Lcg};
use faer::Mat;
use trident::experiment::{prepare, Metrics};
use trident::geometry::{Clearance, World};
use trident::resolve::qp::{RelativeTask, Task, TaskContext};
use trident::{forward_kinematics, load_problem, FrameId, JointId, KinData, Se3, StackedJacobian, Target, Twist};

const CARRY: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/carry.toml");

/// g_ref⁻¹ g of `frame` in `reference` at q.
fn relative(model: &trident::Model, q: &[f64], frame: FrameId, reference: FrameId) -> Se3 {
    let mut kin = KinData::new(model);
    forward_kinematics(model, &mut kin, q);
    kin.frame_pose(reference).inverse() * *kin.frame_pose(frame)
}

#[test]
fn relative_task_rows_are_the_derivative_of_the_relative_pose() {
    let (model, frames, q0) = seed_robot_at_start();
    let (e2, e3) = (frames[0], frames[1]);
    let n = model.nq();
    let mut rng = Lcg(5);
    for _ in 0..20 {
        let q: Vec<f64> = q0.iter().map(|x| x + 0.5 * rng.next()).collect();
        let mut kin = KinData::new(&model);
        forward_kinematics(&model, &mut kin, &q);
        let mut stacked = StackedJacobian::new(&model, &[e3]);
        stacked.update(&kin);
        let (mass, mass_factor) = (Mat::zeros(n, n), Mat::zeros(n, n));
        let clearance = Clearance::new(&model, World::default());
        let targets: Vec<Target> = Vec::new();
        let ctx = TaskContext {
            model: &model,
            kin: &kin,
            stacked: &stacked,
            q: &q,
            qd_prev: &q,
            dt: 0.01,
            targets: &targets,
            mass: mass.as_ref(),
            bias: &q,
            mass_factor: mass_factor.as_ref(),
            clearance: &clearance,
        };
        let mut task = RelativeTask::new(&model, e3, e2, 10.0);
        let mut a = Mat::<f64>::zeros(6, n);
        let mut b = vec![0.0; 6];
        task.write(&ctx, a.as_mut(), &mut b);
        // Column j: the spatial twist of g_rel when joint j moves, by
        // central differences on the group.
        let h = 1e-6;
        for j in 0..n {
            let (mut plus, mut minus) = (q.clone(), q.clone());
            plus[j] += h;
            minus[j] -= h;
            let d = relative(&model, &plus, e3, e2) * relative(&model, &minus, e3, e2).inverse();
            let fd: Twist = d.log() / (2.0 * h);
            for r in 0..6 {
                assert!((a[(r, j)] - fd[r]).abs() < 1e-7, "joint {j} row {r}: {} vs {}", a[(r, j)], fd[r]);
            }
            let shared = model.supports(e2).contains(&JointId::new(j)) && model.supports(e3).contains(&JointId::new(j));
            assert!(!shared || (0..6).all(|r| a[(r, j)] == 0.0), "a shared joint moves both alike");
        }
        // No targets: it holds the relative pose of its first step, so b = 0.
        assert!(b.iter().all(|x| x.abs() < 1e-12), "{b:?}");
    }
}

#[test]
fn the_grasp_holds_through_carry_toml() {
    let p = load_problem(CARRY).expect("the bundled carrying scenario loads");
    let scenario = p.scenario.as_ref().unwrap();
    assert_eq!(scenario.grasps.len(), 1);
    let mut prepared = prepare(&p, None).expect("it can run");
    let log = prepared.play(&p, &mut |_, _| {});
    let m = Metrics::of(&p.model, &log);
    let grasp = &m.grasps["E3 in E2"];
    assert!(grasp["max_position_error"].as_f64().unwrap() < 1e-6, "{grasp}");
    assert!(grasp["max_orientation_error"].as_f64().unwrap() < 1e-6, "{grasp}");
    // The beam did move: E2 went 0.1 m along it and back.
    let e2 = p.model.frame_id("E2").unwrap();
    let mut kin = KinData::new(&p.model);
    let ys: Vec<f64> = log
        .steps
        .iter()
        .map(|s| {
            forward_kinematics(&p.model, &mut kin, &s.q);
            kin.frame_pose(e2).translation.y
        })
        .collect();
    let span = ys.iter().cloned().fold(f64::MIN, f64::max) - ys.iter().cloned().fold(f64::MAX, f64::min);
    assert!(span > 0.09, "E2 moved {span} m along the beam");
    assert_eq!((m.violations.position.count, m.violations.velocity.count, m.violations.acceleration.count), (0, 0, 0));
    assert_eq!((m.steps.degraded, m.steps.failed), (0, 0));
}

#[test]
fn carried_by_needs_a_carrier_with_segments() {
    let base = format!(
        "include = {:?}\n[scenario]\ndt = 0.01\n",
        concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml")
    );
    let path = std::path::Path::new("c.toml");
    let err = |frames: &str| trident::parse_problem(&format!("{base}{frames}"), path).unwrap_err().to_string();
    let msg = err("[[scenario.frame]]\nframe = \"E3\"\ncarried_by = \"E9\"\n");
    assert!(
        msg.contains("scenario.frame[0].carried_by") && msg.contains("`E9` is not a frame of this scenario"),
        "{msg}"
    );
    let msg = err("[[scenario.frame]]\nframe = \"E3\"\n");
    assert!(msg.contains("give `segments` or `carried_by`"), "{msg}");
    let both = "[[scenario.frame]]\nframe = \"E2\"\nsegments = [{ motion = \"hold\", duration = 1.0 }]\n[[scenario.frame]]\nframe = \"E3\"\ncarried_by = \"E2\"\nsegments = [{ motion = \"hold\", duration = 1.0 }]\n";
    assert!(err(both).contains("not both"));
}
