//! The paper's two resolvers and position IK on the seed robot.

#![cfg(feature = "cli")]

mod common;

use common::{seed_problem, seed_robot_at_start, Lcg};
use nalgebra::{Matrix6xX, Vector3};
use trident::kinematics::spatial_jacobian_into;
use trident::math::so3;
use trident::resolve::Failure;
use trident::{
    forward_kinematics, solve_pose, FrameId, IkSettings, IkStatus, JointId, KinData, Model, NullSpace, PoseTarget,
    ResolvedRateSettings, Resolver, Se3, Shortfall, State, Status, Target, Twist, Unified, WristPartitioned,
};

fn random_twist(rng: &mut Lcg, scale: f64) -> Twist {
    Twist::from_fn(|_, _| scale * rng.next())
}

/// |J_f θ̇ − ẋ|∞ for one frame.
fn task_error(model: &Model, q: &[f64], qd: &[f64], target: &Target) -> f64 {
    let mut data = KinData::new(model);
    forward_kinematics(model, &mut data, q);
    let mut j = Matrix6xX::zeros(model.nq());
    spatial_jacobian_into(model, &data, target.frame, &mut j);
    (j * nalgebra::DVector::from_column_slice(qd) - target.twist).amax()
}

#[test]
fn unified_meets_both_task_twists() {
    let (model, [e2, e3], q) = seed_robot_at_start();
    let mut resolver = Unified::new(&model, &[e2, e3], ResolvedRateSettings::default());
    let mut rng = Lcg(7);
    for _ in 0..20 {
        let targets = [
            Target { frame: e2, twist: random_twist(&mut rng, 0.1), pose: None },
            Target { frame: e3, twist: random_twist(&mut rng, 0.1), pose: None },
        ];
        let r = resolver.step(&model, &State::at_rest(q.clone()), &targets, 0.01);
        assert_eq!(r.status, Status::Solved);
        for t in &targets {
            assert!(task_error(&model, &q, &r.qd, t) < 1e-9);
        }
    }
}

#[test]
fn null_space_terms_change_no_task_velocity() {
    let (model, [e2, e3], q) = seed_robot_at_start();
    let targets = [
        Target { frame: e2, twist: Twist::new(0.01, -0.02, 0.03, 0.0, 0.05, 0.0), pose: None },
        Target { frame: e3, twist: Twist::new(0.0, 0.02, -0.01, 0.04, 0.0, -0.02), pose: None },
    ];
    let state = State::at_rest(q.clone());
    let plain =
        Unified::new(&model, &[e2, e3], ResolvedRateSettings::default()).step(&model, &state, &targets, 0.01).clone();
    for null_space in [NullSpace::JointCentering { gain: 5.0 }, NullSpace::Manipulability { gain: 50.0 }] {
        let settings = ResolvedRateSettings { null_space, ..ResolvedRateSettings::default() };
        let r = Unified::new(&model, &[e2, e3], settings).step(&model, &state, &targets, 0.01).clone();
        assert_eq!(r.status, Status::Solved);
        let moved: f64 = r.qd.iter().zip(&plain.qd).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(moved > 1e-4, "{null_space:?} did nothing");
        for t in &targets {
            assert!(task_error(&model, &q, &r.qd, t) < 1e-9, "{null_space:?} disturbed a task");
        }
    }
}

#[test]
fn unified_single_arm_form_leaves_the_other_arm_free() {
    let (model, [e2, _], q) = seed_robot_at_start();
    let targets = [Target { frame: e2, twist: Twist::new(0.02, 0.0, 0.0, 0.0, 0.0, 0.1), pose: None }];
    let r = Unified::new(&model, &[e2], ResolvedRateSettings::default())
        .step(&model, &State::at_rest(q.clone()), &targets, 0.01)
        .clone();
    assert_eq!(r.status, Status::Solved);
    assert!(task_error(&model, &q, &r.qd, &targets[0]) < 1e-9);
    // Minimum norm: joints that cannot move E2 (branch 3) stay still.
    assert!(r.qd[11..].iter().all(|&x| x == 0.0));
}

/// Integrates a resolver toward fixed target poses and returns the largest
/// position (m) and orientation (rad) error after `steps` steps.
fn close_pose_error(
    model: &Model,
    resolver: &mut dyn Resolver,
    q: &mut [f64],
    targets: &[Target],
    steps: usize,
) -> f64 {
    let dt = 0.01;
    let mut data = KinData::new(model);
    for _ in 0..steps {
        let r = resolver.step(model, &State::at_rest(q.to_vec()), targets, dt);
        assert!(!matches!(r.status, Status::Failed(_)), "{}", r.status);
        for (x, v) in q.iter_mut().zip(&r.qd) {
            *x += v * dt;
        }
    }
    forward_kinematics(model, &mut data, q);
    targets
        .iter()
        .map(|t| {
            let g = data.frame_pose(t.frame);
            let gd = t.pose.unwrap();
            let dp = (gd.translation - g.translation).norm();
            let dr = so3::log(&(gd.rotation * g.rotation.transpose())).norm();
            dp.max(dr)
        })
        .fold(0.0, f64::max)
}

/// Targets a few centimetres and degrees away from the current poses.
fn offset_targets(model: &Model, q: &[f64], frames: [FrameId; 2]) -> Vec<Target> {
    let mut data = KinData::new(model);
    forward_kinematics(model, &mut data, q);
    let offsets = [Twist::new(0.03, -0.02, 0.01, 0.05, -0.03, 0.04), Twist::new(-0.02, 0.01, 0.03, -0.04, 0.02, 0.05)];
    frames
        .iter()
        .zip(offsets)
        .map(|(&frame, d)| Target { frame, twist: Twist::zeros(), pose: Some(Se3::exp(&d) * *data.frame_pose(frame)) })
        .collect()
}

#[test]
fn wrist_resolver_closes_pose_errors_on_both_end_effectors() {
    let (model, frames, q0) = seed_robot_at_start();
    let targets = offset_targets(&model, &q0, frames);
    let mut resolver = WristPartitioned::new(&model, &frames, ResolvedRateSettings::default()).unwrap();
    let mut q = q0.clone();
    // Gain 10/s at dt 0.01: the wrist-centre error shrinks by 0.9 a step.
    let err = close_pose_error(&model, &mut resolver, &mut q, &targets, 300);
    assert!(err < 1e-9, "pose error {err}");
}

#[test]
fn unified_closes_pose_errors_with_feedback() {
    let (model, frames, q0) = seed_robot_at_start();
    let targets = offset_targets(&model, &q0, frames);
    let mut resolver = Unified::new(&model, &frames, ResolvedRateSettings::default());
    let mut q = q0.clone();
    let err = close_pose_error(&model, &mut resolver, &mut q, &targets, 300);
    assert!(err < 1e-9, "pose error {err}");
}

#[test]
fn wrist_resolver_follows_a_moving_target_to_first_order() {
    // With a target twist and the pose it starts from, one step lands on the
    // target advanced by dt: orientation exactly (closed form), the wrist
    // centre to O(dt²).
    let (model, frames, q) = seed_robot_at_start();
    let mut data = KinData::new(&model);
    forward_kinematics(&model, &mut data, &q);
    let twists = [Twist::new(0.02, 0.01, -0.01, 0.0, 0.1, 0.0), Twist::new(0.0, -0.02, 0.01, 0.1, 0.0, 0.05)];
    let targets: Vec<Target> = frames
        .iter()
        .zip(twists)
        .map(|(&f, v)| Target { frame: f, twist: v, pose: Some(*data.frame_pose(f)) })
        .collect();
    let dt = 0.001;
    let mut resolver = WristPartitioned::new(&model, &frames, ResolvedRateSettings::default()).unwrap();
    let r = resolver.step(&model, &State::at_rest(q.clone()), &targets, dt).clone();
    assert_eq!(r.status, Status::Solved);
    let next: Vec<f64> = q.iter().zip(&r.qd).map(|(a, b)| a + b * dt).collect();
    forward_kinematics(&model, &mut data, &next);
    for t in &targets {
        let want = Se3::exp(&(t.twist * dt)) * t.pose.unwrap();
        let got = data.frame_pose(t.frame);
        assert!(so3::log(&(want.rotation * got.rotation.transpose())).norm() < 1e-12);
        assert!((want.translation - got.translation).norm() < 1e-5);
    }
}

#[test]
fn wrist_decomposition_round_trips_random_angles_on_both_branches() {
    let (model, frames, _) = seed_robot_at_start();
    let resolver = WristPartitioned::new(&model, &frames, ResolvedRateSettings::default()).unwrap();
    assert_eq!(resolver.wrist_joints(frames[0]), Some([8, 9, 10].map(JointId::new)));
    assert_eq!(resolver.wrist_joints(frames[1]), Some([13, 14, 15].map(JointId::new)));
    let mut rng = Lcg(11);
    for &f in &frames {
        let wrist = resolver.wrist(f).unwrap();
        for _ in 0..200 {
            let angles = [3.0 * rng.next(), 0.1 + 2.9 * rng.next().abs(), 3.0 * rng.next()];
            let angles = if rng.next() < 0.0 { [angles[0], -angles[1], angles[2]] } else { angles };
            let r = wrist.rotation(angles);
            let both = wrist.solve(&r).unwrap();
            // Both solutions give R, and one of them is the input.
            for s in &both {
                assert!((wrist.rotation(*s) - r).amax() < 1e-12);
            }
            let found = wrist.solve_nearest(&r, angles).unwrap();
            assert!(Vector3::from(found).metric_distance(&Vector3::from(angles)) < 1e-9);
        }
    }
}

#[test]
fn wrist_singularity_is_reported_not_returned() {
    let (model, frames, mut q) = seed_robot_at_start();
    q[9] = 0.0; // branch 2's wrist pitch: axes 8 and 10 line up
    let mut data = KinData::new(&model);
    forward_kinematics(&model, &mut data, &q);
    let targets: Vec<Target> =
        frames.iter().map(|&f| Target { frame: f, twist: Twist::zeros(), pose: Some(*data.frame_pose(f)) }).collect();
    let mut resolver = WristPartitioned::new(&model, &frames, ResolvedRateSettings::default()).unwrap();
    let r = resolver.step(&model, &State::at_rest(q), &targets, 0.01);
    assert_eq!(r.status, Status::Failed(Failure::WristSingular { frame: frames[0] }));
    assert!(r.qd.iter().all(|&x| x == 0.0));
}

#[test]
fn bad_inputs_give_a_status_and_zero_velocity() {
    let (model, frames, q) = seed_robot_at_start();
    let ok = Target { frame: frames[0], twist: Twist::zeros(), pose: None };
    let nan = Target { frame: frames[0], twist: Twist::new(f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0), pose: None };
    let w3 = model.frame_id("W3").unwrap();
    let cases: [(Vec<f64>, Target, f64, Failure); 5] = [
        (q.clone(), ok, 0.0, Failure::NonPositiveDt(0.0)),
        (q.clone(), ok, -0.01, Failure::NonPositiveDt(-0.01)),
        (q.clone(), nan, 0.01, Failure::NonFiniteTarget { frame: frames[0] }),
        (vec![f64::INFINITY; 16], ok, 0.01, Failure::NonFiniteState),
        (q.clone(), Target { frame: w3, ..ok }, 0.01, Failure::UnknownTarget { frame: w3 }),
    ];
    let mut unified = Unified::new(&model, &frames, ResolvedRateSettings::default());
    let mut wrist = WristPartitioned::new(&model, &frames, ResolvedRateSettings::default()).unwrap();
    for (q, target, dt, why) in cases {
        let with_pose = Target { pose: Some(Se3::identity()), ..target };
        for (resolver, t) in [(&mut unified as &mut dyn Resolver, target), (&mut wrist, with_pose)] {
            let name = resolver.name();
            let r = resolver.step(&model, &State::at_rest(q.clone()), &[t], dt);
            assert_eq!(r.status, Status::Failed(why), "{name}");
            assert!(r.qd.iter().all(|&x| x == 0.0));
        }
    }
    let r = wrist.step(&model, &State::at_rest(q.clone()), &[ok], 0.01);
    assert_eq!(r.status, Status::Failed(Failure::MissingPose { frame: frames[0] }));
    // Wrong lengths and a frame targeted twice are statuses too, not panics.
    let short = State { q: q.clone(), qd: vec![0.0; 3] };
    let r = unified.step(&model, &short, &[ok], 0.01);
    assert_eq!(r.status, Status::Failed(Failure::StateLength { q: 16, qd: 3, joints: 16 }));
    let r = unified.step(&model, &State::at_rest(q), &[ok, ok], 0.01);
    assert_eq!(r.status, Status::Failed(Failure::DuplicateTarget { frame: frames[0] }));
}

#[test]
fn a_damped_pseudo_inverse_at_full_rank_says_it_is_damped_not_singular() {
    let (model, [e2, e3], q) = seed_robot_at_start();
    let targets = [
        Target { frame: e2, twist: Twist::new(0.05, 0.0, 0.0, 0.0, 0.0, 0.2), pose: None },
        Target { frame: e3, twist: Twist::new(0.0, 0.02, 0.0, 0.1, 0.0, 0.0), pose: None },
    ];
    let step = |damping: f64| {
        let mut settings = ResolvedRateSettings::default();
        settings.pinv.damping = damping;
        let mut resolver = Unified::new(&model, &[e2, e3], settings);
        resolver.step(&model, &State::at_rest(q.clone()), &targets, 0.01).clone()
    };
    assert_eq!(step(0.0).status, Status::Solved);
    let r = step(0.5);
    // Damping shortens the step, so the twists are missed, by the residual.
    let missed = targets.iter().map(|t| task_error(&model, &q, &r.qd, t)).fold(0.0, f64::max);
    assert!(missed > 1e-6, "{missed}");
    match r.status {
        Status::Degraded { level: 0, residual, cause: Shortfall::Damped { damping } } => {
            assert_eq!(damping, 0.5);
            assert!((residual - r.residual).abs() <= 1e-15 && residual > 1e-6, "{residual}");
        }
        other => panic!("{other}"),
    }
    assert!(r.status.to_string().contains("damped (damping 0.5, full rank)"), "{}", r.status);
}

#[test]
fn unified_with_more_task_rows_than_joints_degrades_to_least_squares() {
    // E2 and its own wrist centre W2: W2 takes 6 of the rank and the wrist
    // adds only its 3 joints, so 12 rows have rank 9 and the pseudo-inverse
    // gives the least-squares θ̇.
    let (model, [e2, _], q) = seed_robot_at_start();
    let w2 = model.frame_id("W2").unwrap();
    let targets = [
        Target { frame: e2, twist: Twist::new(0.01, 0.0, 0.0, 0.0, 0.0, 0.2), pose: None },
        Target { frame: w2, twist: Twist::new(0.0, 0.01, 0.0, 0.1, 0.0, 0.0), pose: None },
    ];
    let mut resolver = Unified::new(&model, &[e2, w2], ResolvedRateSettings::default());
    let r = resolver.step(&model, &State::at_rest(q.clone()), &targets, 0.01);
    assert!(matches!(r.status, Status::Degraded { cause: Shortfall::Rank { rank: 9, rows: 12 }, .. }), "{}", r.status);
    // Normal equations: Jᵀ (J θ̇ − ẋ) = 0.
    let mut data = KinData::new(&model);
    forward_kinematics(&model, &mut data, &q);
    let qd = nalgebra::DVector::from_column_slice(&r.qd);
    let mut normal = nalgebra::DVector::zeros(model.nq());
    for t in &targets {
        let mut j = Matrix6xX::zeros(model.nq());
        spatial_jacobian_into(&model, &data, t.frame, &mut j);
        normal += j.transpose() * (&j * &qd - t.twist);
    }
    assert!(normal.amax() < 1e-10, "{normal}");
}

#[test]
fn position_ik_reaches_the_papers_initial_poses_within_limits() {
    let p = seed_problem();
    let targets: Vec<PoseTarget> = p.start.pose_targets();
    assert_eq!(targets.len(), 2);
    let sol = solve_pose(&p.model, &targets, p.start.seed.as_ref().unwrap(), &IkSettings::default());
    assert_eq!(sol.status, IkStatus::Converged);
    assert!(sol.residual < 1e-9);
    let mut data = KinData::new(&p.model);
    forward_kinematics(&p.model, &mut data, &sol.q);
    for t in &targets {
        assert!((data.frame_pose(t.frame).to_matrix() - t.pose.to_matrix()).amax() < 1e-9);
    }
    for (x, j) in sol.q.iter().zip(p.model.joints()) {
        assert!(j.limits.lower <= *x && *x <= j.limits.upper, "{} out of its limits", j.name);
    }
    // Away from both wrist singularities (sin of the wrist pitch).
    assert!(sol.q[9].sin().abs() > 0.2 && sol.q[14].sin().abs() > 0.2);
}

#[test]
fn position_ik_from_the_symmetric_zero_seed_still_converges() {
    let p = seed_problem();
    let targets: Vec<PoseTarget> = p.start.pose_targets();
    let sol = solve_pose(&p.model, &targets, &[0.0; 16], &IkSettings::default());
    assert_eq!(sol.status, IkStatus::Converged, "residual {}", sol.residual);
    // Converged means there: the forward kinematics of its answer reach both
    // poses, within the joint limits.
    let mut data = KinData::new(&p.model);
    forward_kinematics(&p.model, &mut data, &sol.q);
    for t in &targets {
        let err = (data.frame_pose(t.frame).to_matrix() - t.pose.to_matrix()).amax();
        assert!(err < 1e-9, "frame {:?}: pose off by {err}", t.frame);
    }
    for (x, j) in sol.q.iter().zip(p.model.joints()) {
        assert!(j.limits.lower <= *x && *x <= j.limits.upper, "{} = {x} out of its limits", j.name);
    }
}

#[test]
fn position_ik_reports_an_unreachable_pose() {
    let p = seed_problem();
    let e2 = p.model.frame_id("E2").unwrap();
    let far = PoseTarget { frame: e2, pose: Se3::from_translation(Vector3::new(5.0, 0.0, 0.0)) };
    let settings = IkSettings { restarts: 2, ..IkSettings::default() };
    let sol = solve_pose(&p.model, &[far], &[0.0; 16], &settings);
    assert_ne!(sol.status, IkStatus::Converged);
    assert!(sol.residual > 1.0 && sol.q.iter().all(|x| x.is_finite()));
    let nan = PoseTarget { frame: e2, pose: Se3::from_translation(Vector3::new(f64::NAN, 0.0, 0.0)) };
    assert_eq!(solve_pose(&p.model, &[nan], &[0.0; 16], &settings).status, IkStatus::InvalidInput);
}

/// A frame the model does not have, or one frame twice, is bad input: a
/// status, not a panic.
#[test]
fn position_ik_refuses_an_unknown_or_repeated_frame() {
    let p = seed_problem();
    let e2 = p.model.frame_id("E2").unwrap();
    let at = |frame| PoseTarget { frame, pose: Se3::from_translation(Vector3::new(0.0, 0.5, 1.5)) };
    let settings = IkSettings::default();
    let unknown = solve_pose(&p.model, &[at(FrameId::new(p.model.frames().len()))], &[0.0; 16], &settings);
    assert_eq!((unknown.status, unknown.q.as_slice()), (IkStatus::InvalidInput, &[0.0; 16][..]));
    assert_eq!(solve_pose(&p.model, &[at(e2), at(e2)], &[0.0; 16], &settings).status, IkStatus::InvalidInput);
    assert_ne!(solve_pose(&p.model, &[at(e2)], &[0.0; 16], &settings).status, IkStatus::InvalidInput);
}

#[test]
fn a_status_names_its_frame_even_where_one_name_is_a_prefix_of_another_index() {
    // Thirteen frames f0 … f12 on one joint: frame #12 must not be read as
    // frame #1 followed by a 2.
    let mut src = String::from(
        "[robot]\nname = \"thirteen\"\n[[robot.branch]]\nname = \"b\"\n[[robot.branch.joint]]\nname = \"j\"\n\
         kind = \"revolute\"\naxis = [0, 0, 1]\npoint = [0, 0, 0]\nlower = -3\nupper = 3\nvelocity = 1\n",
    );
    for i in 0..13 {
        src += &format!("[[robot.frame]]\nname = \"f{i}\"\njoint = \"j\"\nposition = [0, 0, {}]\n", i as f64 + 1.0);
    }
    let model = trident::parse_problem(&src, std::path::Path::new("thirteen.toml")).unwrap().model;
    let twelve = model.frame_id("f12").unwrap();
    let cases = [
        (Failure::DuplicateTarget { frame: twelve }, "failed: frame `f12` has two targets"),
        (Failure::NonFiniteTarget { frame: twelve }, "failed: target of frame `f12` is not finite"),
        (Failure::UnknownTarget { frame: twelve }, "failed: frame `f12` is not a task of this resolver"),
        (Failure::MissingPose { frame: twelve }, "failed: frame `f12` needs a target pose"),
        (Failure::WristSingular { frame: twelve }, "failed: the wrist of frame `f12` is singular"),
        (Failure::WristUnreachable { frame: twelve }, "failed: no wrist angles reach the orientation of frame `f12`"),
    ];
    for (why, words) in cases {
        let status = Status::Failed(why);
        assert_eq!(status.named(&model).to_string(), words);
        assert_eq!(status.to_string(), words.replace("frame `f12`", "frame #12"));
    }
    // An index the model does not have keeps its number.
    assert_eq!(
        Status::Failed(Failure::MissingPose { frame: FrameId::new(40) }).named(&model).to_string(),
        "failed: frame #40 needs a target pose"
    );
}
