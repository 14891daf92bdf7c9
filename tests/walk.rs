//! Walking by base switching: re-rooting keeps every frame where it is, maps
//! q and q̇ joint by joint, and `problems/walk.toml` walks within its limits.

#![cfg(feature = "cli")]

mod common;

use std::sync::OnceLock;

use common::Lcg;
use nalgebra::{Matrix6xX, Vector3};
use serde_json::Value;
use trident::experiment::{animation, prepare, run_scenario, Metrics, RunLog};
use trident::kinematics::spatial_jacobian_into;
use trident::math::so3;
use trident::model::{reroot, reroot_with_base};
use trident::{forward_kinematics, load_problem, solve_pose, FrameId, IkSettings, KinData, Model, Problem, Se3};
use trident::{ResolvedRateSettings, Unified};

fn robot() -> Model {
    load_problem(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal15.toml")).expect("robot loads").model
}

fn random_q(model: &Model, rng: &mut Lcg) -> Vec<f64> {
    model.joints().iter().map(|j| 0.9 * j.limits.upper.min(3.0) * rng.next()).collect()
}

fn poses(model: &Model, q: &[f64]) -> Vec<Se3> {
    let mut kin = KinData::new(model);
    forward_kinematics(model, &mut kin, q);
    model.frame_ids().map(|f| *kin.frame_pose(f)).collect()
}

fn max_diff(a: &Se3, b: &Se3) -> f64 {
    (a.to_matrix() - b.to_matrix()).amax()
}

fn in_new(r: &trident::model::Rerooted, q: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; q.len()];
    r.to_new(q, &mut out);
    out
}

#[test]
fn rerooting_keeps_every_frame_in_place_at_random_configurations() {
    let model = robot();
    let mut rng = Lcg(7);
    for case in 0..50 {
        let q = random_q(&model, &mut rng);
        for at in model.frame_ids() {
            let r = reroot(&model, &q, at).unwrap();
            let qn = in_new(&r, &q);
            for (f, (a, b)) in poses(&model, &q).iter().zip(poses(&r.model, &qn)).enumerate() {
                let d = max_diff(a, &b);
                assert!(d < 1e-12, "case {case}, rerooted at {at:?}: frame {f} moved by {d:e}");
            }
            // Every joint's world axis is the same line, reversed on the path.
            let (mut ko, mut kn) = (KinData::new(&model), KinData::new(&r.model));
            forward_kinematics(&model, &mut ko, &q);
            forward_kinematics(&r.model, &mut kn, &qn);
            for (jn, &jo) in r.model.joint_ids().zip(&r.old_of_new) {
                let sign = if r.reversed[jn.index()] { -1.0 } else { 1.0 };
                let d = (kn.joint_twist(jn) - ko.joint_twist(jo) * sign).amax();
                assert!(d < 1e-12, "case {case}: joint {} twist differs by {d:e}", model.joint(jo).name);
            }
        }
    }
}

/// Near the switch configuration the new model moves the robot as the old one
/// would with the new base link held: every frame's pose relative to the new
/// base's link is the same in both models, and that link stays put.
#[test]
fn rerooted_model_matches_the_old_one_relative_to_the_new_base() {
    let model = robot();
    let e2 = model.frame_id("E2").unwrap();
    let mut rng = Lcg(11);
    for _ in 0..30 {
        let q = random_q(&model, &mut rng);
        let r = reroot(&model, &q, e2).unwrap();
        let q2: Vec<f64> = q.iter().map(|x| x + 0.3 * rng.next()).collect();
        let (old, new) = (poses(&model, &q2), poses(&r.model, &in_new(&r, &q2)));
        let e = e2.index();
        let held = poses(&model, &q)[e];
        assert!(max_diff(&new[e], &held) < 1e-12, "the new base's frame moved");
        for f in 0..old.len() {
            let d = max_diff(&(old[e].inverse() * old[f]), &(new[e].inverse() * new[f]));
            assert!(d < 1e-12, "frame {f}: relative pose differs by {d:e}");
        }
    }
}

/// At the switch, frame f's spatial Jacobian in the new model is its old one
/// less the old Jacobian of the new base's frame (the velocity relative to the
/// gripping end), column for column through the permutation.
#[test]
fn spatial_jacobians_map_through_the_permutation() {
    let model = robot();
    let e2 = model.frame_id("E2").unwrap();
    let n = model.nq();
    let mut rng = Lcg(13);
    for _ in 0..20 {
        let q = random_q(&model, &mut rng);
        let r = reroot(&model, &q, e2).unwrap();
        let qn = in_new(&r, &q);
        let (mut ko, mut kn) = (KinData::new(&model), KinData::new(&r.model));
        forward_kinematics(&model, &mut ko, &q);
        forward_kinematics(&r.model, &mut kn, &qn);
        let (mut jb, mut jo, mut jn) = (Matrix6xX::zeros(n), Matrix6xX::zeros(n), Matrix6xX::zeros(n));
        spatial_jacobian_into(&model, &ko, e2, &mut jb);
        for f in model.frame_ids() {
            spatial_jacobian_into(&model, &ko, f, &mut jo);
            spatial_jacobian_into(&r.model, &kn, f, &mut jn);
            for (c, &o) in r.old_of_new.iter().enumerate() {
                let d = (jn.column(c) - (jo.column(o.index()) - jb.column(o.index()))).amax();
                assert!(
                    d < 1e-12,
                    "frame {}, joint {}: column differs by {d:e}",
                    model.frame(f).name,
                    model.joint(o).name
                );
            }
        }
    }
}

#[test]
fn q_and_qd_round_trip_and_switching_back_restores_the_model() {
    let model = robot();
    let (e1, e3) = (model.frame_id("E1").unwrap(), model.frame_id("E3").unwrap());
    let mut rng = Lcg(17);
    let q = random_q(&model, &mut rng);
    let r = reroot(&model, &q, e3).unwrap();
    let qn = in_new(&r, &q);
    let mut back = vec![0.0; q.len()];
    r.to_old(&qn, &mut back);
    assert_eq!(back, q);
    let names: Vec<&str> = r.model.joints().iter().map(|j| j.name.as_str()).collect();
    let mut sorted = names.clone();
    sorted.sort();
    let mut expected: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
    expected.sort();
    assert_eq!(sorted, expected, "every joint keeps its name");
    assert_eq!(names[0], "j15", "the new base's joint comes first");
    for (k, j) in r.model.joint_ids().zip(r.model.joints()) {
        assert!(j.parent.is_none_or(|p| p < k), "parent after child at {}", j.name);
    }
    // Back to E1, handing back E3's link: the original model again.
    let r2 = reroot_with_base(&r.model, &r.base_inertia, &qn, e1).unwrap();
    for (k, j) in r2.model.joints().iter().enumerate() {
        let o = model.joint_id(&j.name).unwrap();
        assert_eq!(r.old_of_new[r2.old_of_new[k].index()], o);
        assert!((j.twist - model.joint(o).twist).amax() < 1e-12, "{}: twist", j.name);
        assert_eq!(j.parent.map(|p| &r2.model.joint(p).name), model.joint(o).parent.map(|p| &model.joint(p).name));
        assert_eq!(j.limits, model.joint(o).limits);
        let (a, b) = (&j.inertia, &model.joint(o).inertia);
        let same = (a.mass - b.mass).abs() < 1e-12
            && (a.com - b.com).amax() < 1e-12
            && (a.rotational - b.rotational).amax() < 1e-12;
        assert!(same, "{}: inertia", j.name);
    }
    for (f, frame) in r2.model.frame_ids().zip(r2.model.frames()) {
        assert!(max_diff(&frame.pose0, &model.frame(f).pose0) < 1e-12);
    }
}

/// `problems/walk.toml` and its run, played once for every test here.
fn walk() -> &'static (Problem, RunLog) {
    static WALK: OnceLock<(Problem, RunLog)> = OnceLock::new();
    WALK.get_or_init(|| {
        let problem = load_problem(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/walk.toml")).expect("walk loads");
        let log = prepare(&problem, None).unwrap().play(&problem, &mut |_, _| {});
        assert!(log.stopped.is_none(), "{:?}", log.stopped);
        (problem, log)
    })
}

#[test]
fn walk_toml_walks_two_switches_within_every_limit() {
    let (problem, log) = walk();
    let scenario = problem.scenario.as_ref().unwrap();
    assert!(scenario.switches.len() >= 2, "at least two base switches");
    let metrics = Metrics::of(&problem.model, log);
    let v = metrics.violations;
    assert_eq!((v.position.count, v.velocity.count, v.acceleration.count), (0, 0, 0), "{v:?}");
    assert_eq!(metrics.steps.failed, 0);
    for step in &log.steps {
        for (f, e) in log.frames.iter().zip(&step.position_error) {
            assert!(*e < 1e-3, "{f} off its target by {e} m at {} s", step.t);
        }
    }
    // Across each switch no joint velocity jumps by more than its bound allows.
    let m = &problem.model;
    for sw in &scenario.switches {
        let k = (sw.at / log.dt).round() as usize;
        for i in [k - 1, k, k + 1] {
            let (before, after) = (&log.steps[i - 1].qd, &log.steps[i].qd);
            for (j, joint) in m.joints().iter().enumerate() {
                let a = (after[j] - before[j]).abs() / log.dt;
                let bound = joint.limits.acceleration.unwrap();
                assert!(a <= bound + 1e-9, "{} accelerates at {a} > {bound} at {} s", joint.name, log.steps[i].t);
            }
        }
    }
    // The walk got somewhere: E1, which started at the origin, now grips H2
    // and E2 H3, 1.2 m further along -x (their relative pose needs no base).
    let last = log.steps.last().unwrap();
    let (e1, e2) = (m.frame_id("E1").unwrap(), m.frame_id("E2").unwrap());
    let mut kin = KinData::new(m);
    forward_kinematics(m, &mut kin, &last.q);
    let rel = kin.frame_pose(e1).inverse() * *kin.frame_pose(e2);
    // E1 is turned half a turn about z at H2, so H3 is at +1.2 m in its x.
    assert!((rel.translation - nalgebra::Vector3::new(1.2, 0.0, 0.0)).norm() < 1e-3, "{:?}", rel.translation);
    let idx = |f: &str| log.frames.iter().position(|n| n == f).unwrap();
    let at_h2 = log.steps.iter().find(|s| s.t >= 22.9).unwrap();
    assert!(at_h2.position_error[idx("E1")] < 1e-3);
}

/// The handholds of `walk.toml`: H0 at the origin, then 1.2 m apart along -x.
fn handhold(k: usize) -> Vector3<f64> {
    Vector3::new(-1.2 * k as f64, 0.0, 0.0)
}

/// Per step of the walk: every frame's world pose by the log, the model's
/// forward kinematics at the step's q moved to the step's base.
fn world_poses(model: &Model, log: &RunLog) -> Vec<Vec<Se3>> {
    let mut kin = KinData::new(model);
    log.steps
        .iter()
        .map(|s| {
            forward_kinematics(model, &mut kin, &s.q);
            model.frame_ids().map(|f| s.base * *kin.frame_pose(f)).collect()
        })
        .collect()
}

#[test]
fn the_logged_base_puts_each_tracked_frame_where_the_runner_measured_it() {
    let (problem, log) = walk();
    let m = &problem.model;
    let poses = world_poses(m, log);
    let ids: Vec<FrameId> = log.frames.iter().map(|f| m.frame_id(f).unwrap()).collect();
    let mut checked = 0;
    for (step, poses) in log.steps.iter().zip(&poses) {
        for (i, &f) in ids.iter().enumerate() {
            let Some(gd) = step.target[i] else { continue };
            let g = poses[f.index()];
            let position = (gd.translation - g.translation).norm();
            let orientation = so3::log(&(gd.rotation * g.rotation.transpose())).norm();
            let d = (position - step.position_error[i]).abs().max((orientation - step.orientation_error[i]).abs());
            assert!(d < 1e-9, "{} at {} s: the log's pose is {d:e} off the measured one", log.frames[i], step.t);
            checked += 1;
        }
    }
    // One frame is tracked at a time: E2, then E1, then E2 again.
    assert_eq!(checked, log.steps.len());
    let tracked = |t: f64| {
        let step = log.steps.iter().find(|s| s.t >= t).unwrap();
        log.frames.iter().zip(&step.target).filter(|(_, g)| g.is_some()).map(|(f, _)| f.as_str()).collect::<Vec<_>>()
    };
    assert_eq!((tracked(2.0), tracked(10.0), tracked(30.0)), (vec!["E2"], vec!["E1"], vec!["E2"]));
}

#[test]
fn the_gripping_end_stays_at_its_handhold_through_its_phase_and_nothing_jumps() {
    let (problem, log) = walk();
    let (m, scenario) = (&problem.model, problem.scenario.as_ref().unwrap());
    let poses = world_poses(m, log);
    let e1 = m.frame_id("E1").unwrap();
    // Each phase: from when, which frame is the base and at which handhold.
    let mut phases = vec![(0.0, e1, handhold(0))];
    for (k, sw) in scenario.switches.iter().enumerate() {
        phases.push((sw.at, sw.base, handhold(k + 1)));
    }
    for (p, &(from, base, hold)) in phases.iter().enumerate() {
        let until = phases.get(p + 1).map_or(f64::INFINITY, |next| next.0);
        let within: Vec<usize> = (0..log.steps.len()).filter(|&k| (from..until).contains(&log.steps[k].t)).collect();
        let first = poses[within[0]][base.index()];
        // The switch comes when the end has come down onto its handhold.
        assert!((first.translation - hold).norm() < 1e-3, "phase {p}: the base is at {:?}", first.translation);
        for &k in &within {
            let d = (poses[k][base.index()].to_matrix() - first.to_matrix()).amax();
            assert!(d < 1e-9, "phase {p}: {} moved by {d:e} at {} s", m.frame(base).name, log.steps[k].t);
        }
    }
    // Across the switches too, every frame (E3, not tracked, as well) moves
    // less than 1 cm a step (6 mm at most here), never by a jump.
    for (k, pair) in poses.windows(2).enumerate() {
        for (f, (before, after)) in m.frame_ids().zip(pair[0].iter().zip(&pair[1])) {
            let d = (after.translation - before.translation).norm();
            assert!(d < 0.01, "{} jumps by {d} m at {} s", m.frame(f).name, log.steps[k + 1].t);
        }
    }
    // The walk ends with E2 on H3.
    let e2 = m.frame_id("E2").unwrap();
    let end = poses.last().unwrap()[e2.index()].translation;
    assert!((end - handhold(3)).norm() < 1e-3, "E2 ends at {end:?}");
}

#[test]
fn without_switches_the_base_stays_at_the_origin_and_targets_are_the_trajectories() {
    let p = load_problem(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/cabinet.toml")).unwrap();
    let scenario = p.scenario.as_ref().unwrap();
    let start = solve_pose(&p.model, &p.start.pose_targets(), p.start.seed.as_ref().unwrap(), &IkSettings::default());
    let frames: Vec<_> = scenario.trajectories.iter().map(|&(f, _)| f).collect();
    let mut resolver = Unified::new(&p.model, &frames, ResolvedRateSettings::default());
    let log = run_scenario(&p.model, scenario, &p.world, &mut resolver, &start.q);
    assert_eq!(log.steps.len(), 2001);
    for step in &log.steps {
        assert_eq!(step.base, Se3::identity(), "at {} s", step.t);
        let expected: Vec<Option<Se3>> = scenario.trajectories.iter().map(|(_, tr)| Some(tr.at(step.t).0)).collect();
        assert_eq!(step.target, expected, "at {} s", step.t);
    }
}

/// The JSON blob of an animation page.
fn animation_data(html: &str) -> Value {
    let open = "<script type=\"application/json\" id=\"run\">";
    let start = html.find(open).expect("the page has its data") + open.len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).expect("the data is JSON")
}

fn point(v: &Value, k: usize) -> Option<Vector3<f64>> {
    let x = |i: usize| v.as_array()?.get(3 * k + i)?.as_f64();
    Some(Vector3::new(x(0)?, x(1)?, x(2)?))
}

#[test]
fn the_animation_draws_the_walk_in_the_world_with_a_target_only_where_tracked() {
    let (problem, log) = walk();
    let d = animation_data(&animation(&problem.model, log, &problem.world));
    let t: Vec<f64> = d["t"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let effector = |name: &str| d["effectors"].as_array().unwrap().iter().find(|e| e["name"] == name).unwrap();
    let link = |name: &str| d["links"].as_array().unwrap().iter().find(|l| l["name"] == name).unwrap();
    let (e1, e2) = (effector("E1"), effector("E2"));
    // E2's tool capsule ends at E2; E1, the file's base, is where j1's capsule starts.
    let (e2_tool, e1_tool) =
        (|k: usize| point(&link("link j10")["frames"][k], 1), |k| point(&link("link j1")["frames"][k], 0));
    let near = |p: Option<Vector3<f64>>, q: Vector3<f64>| p.is_some_and(|p| (p - q).norm() < 2e-3);
    // Mid-swing (14 s): E2 grips H1 and has no target; E1, swinging, has one.
    let k = t.iter().position(|&x| x >= 14.0).unwrap();
    assert!(near(point(&e2["actual"][k], 0), handhold(1)) && near(e2_tool(k), handhold(1)), "{}", e2["actual"][k]);
    assert!(e2["target"][k].is_null() && !e1["target"][k].is_null());
    assert!(!near(e1_tool(k), handhold(0)), "E1 has left H0");
    // At the end: E1 grips H2 (no target), E2 is down on H3 (holding its target).
    let k = t.len() - 1;
    assert!(near(point(&e1["actual"][k], 0), handhold(2)) && near(e1_tool(k), handhold(2)), "{}", e1["actual"][k]);
    assert!(near(point(&e2["actual"][k], 0), handhold(3)) && near(e2_tool(k), handhold(3)), "{}", e2["actual"][k]);
    assert!(e1["target"][k].is_null() && near(point(&e2["target"][k], 0), handhold(3)));
}

/// A replay of `trajectory.csv` alone finds the walk: q on the file's model,
/// moved by the row's base pose.
#[test]
fn the_csv_records_the_base_so_a_replay_finds_the_gripping_ends_on_their_handholds() {
    let out = std::env::temp_dir().join(format!("trident-walk-csv-{}", std::process::id()));
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/walk.toml");
    let run = common::trident(&["run", file, "--out", out.to_str().unwrap()]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    std::fs::remove_dir_all(&out).ok();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let last: Vec<f64> = csv.lines().last().unwrap().split(',').map(|x| x.parse().unwrap_or(f64::NAN)).collect();
    let column = |name: &str| last[header.iter().position(|&h| h == name).unwrap_or_else(|| panic!("no {name}"))];
    let m = &load_problem(file).unwrap().model;
    let q: Vec<f64> = m.joints().iter().map(|j| column(&format!("q_{}", j.name))).collect();
    let at = |axis: &str| {
        Vector3::new(column(&format!("{axis}x")), column(&format!("{axis}y")), column(&format!("{axis}z")))
    };
    let base = Se3::new(so3::exp(&at("base_r")), at("base_"));
    let mut kin = KinData::new(m);
    forward_kinematics(m, &mut kin, &q);
    for (frame, hold) in [("E1", handhold(2)), ("E2", handhold(3))] {
        let p = (base * *kin.frame_pose(m.frame_id(frame).unwrap())).translation;
        assert!((p - hold).norm() < 1e-3, "{frame} replays to {p:?}");
    }
}
