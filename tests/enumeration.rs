//! The QP's answers against an exhaustive enumeration of faces, on robots
//! small enough to try them all.
//!
//! The lexicographic optimum of a strict hierarchy under bounds lies on some
//! face (the bounds and dampers it sits on). Held as equalities, that face
//! leaves an equality hierarchy, whose optimum the cascade of least-squares
//! levels in their null spaces gives in closed form. So the best of the
//! feasible faces' answers (each joint free, at its lower bound or at its
//! upper; each damper free or held) is the optimum, found here without any
//! active-set logic, and the QP's answer must equal it: every level's error,
//! and θ̇ itself (the least-norm tie-break makes it unique).

#![cfg(feature = "cli")]

mod common;

use common::Lcg;
use faer::{Mat, MatRef};
use nalgebra::{Matrix3, Vector3};
use trident::geometry::Shape;
use trident::geometry::{Body, ClearanceSettings, World};
use trident::resolve::qp::{
    Directional, FrameAxes, FrameTask, JointCentering, MinTorque, MinVelocity, PostureTask, QpProblem, Task,
};
use trident::{
    forward_kinematics, FrameDef, Inertia, JointDef, JointId, JointKind, KinData, LevelSpec, Limits, Mode, Model,
    ModelBuilder, QpResolver, QpSettings, Resolver, Screw, Se3, State, Status, Target, Twist,
};

fn revolute(name: &str, parent: Option<&str>, axis: [f64; 3], point: [f64; 3], top: [f64; 3]) -> JointDef {
    let (a, b) = (Vector3::from(point), Vector3::from(top));
    JointDef {
        name: name.into(),
        kind: JointKind::Revolute,
        parent: parent.map(Into::into),
        screw: Screw::Axis { axis: Vector3::from(axis), point: a },
        limits: Limits { lower: -2.0, upper: 2.0, velocity: 1.0, acceleration: Some(4.0) },
        inertia: Inertia { mass: 1.0, com: (a + b) * 0.5, rotational: Matrix3::identity() * 0.01 },
        armature: 0.0,
    }
}

fn frame(name: &str, joint: &str, at: [f64; 3]) -> FrameDef {
    FrameDef { name: name.into(), joint: Some(joint.into()), pose0: Se3::from_translation(Vector3::from(at)) }
}

/// A five-joint arm with its tool E at the tip.
fn arm() -> Model {
    let z = |h: f64| [0.0, 0.0, h];
    ModelBuilder::new("arm5")
        .joint(revolute("j0", None, [0.0, 0.0, 1.0], z(0.0), z(0.3)))
        .joint(revolute("j1", Some("j0"), [0.0, 1.0, 0.0], z(0.3), z(0.6)))
        .joint(revolute("j2", Some("j1"), [0.0, 1.0, 0.0], z(0.6), z(0.9)))
        .joint(revolute("j3", Some("j2"), [1.0, 0.0, 0.0], z(0.9), z(1.1)))
        .joint(revolute("j4", Some("j3"), [0.0, 1.0, 0.0], z(1.1), z(1.3)))
        .frame(frame("E", "j4", z(1.3)))
        .build()
        .expect("a valid arm")
}

/// A trunk joint and two branches of three, tools A and B: seven joints.
fn tree() -> Model {
    ModelBuilder::new("tree7")
        .joint(revolute("t", None, [0.0, 0.0, 1.0], [0.0; 3], [0.0, 0.0, 0.3]))
        .joint(revolute("a1", Some("t"), [0.0, 1.0, 0.0], [0.0, 0.0, 0.3], [0.0, 0.0, 0.7]))
        .joint(revolute("a2", Some("a1"), [0.0, 1.0, 0.0], [0.0, 0.0, 0.7], [0.0, 0.0, 1.1]))
        .joint(revolute("a3", Some("a2"), [1.0, 0.0, 0.0], [0.0, 0.0, 1.1], [0.0, 0.0, 1.3]))
        .joint(revolute("b1", Some("t"), [1.0, 0.0, 0.0], [0.4, 0.0, 0.3], [0.4, 0.0, 0.7]))
        .joint(revolute("b2", Some("b1"), [1.0, 0.0, 0.0], [0.4, 0.0, 0.7], [0.4, 0.0, 1.1]))
        .joint(revolute("b3", Some("b2"), [0.0, 1.0, 0.0], [0.4, 0.0, 1.1], [0.4, 0.0, 1.3]))
        .frame(frame("A", "a3", [0.0, 0.0, 1.3]))
        .frame(frame("B", "b3", [0.4, 0.0, 1.3]))
        .build()
        .expect("a valid tree")
}

// ---- the reference: every face, each by the cascade in closed form ----

/// The minimum-norm least squares of M x = r, and a basis of M's null space
/// (singular values below 1e-10 σ_max are dropped); `None` if the SVD fails.
fn lstsq(m: MatRef<'_, f64>, r: &[f64]) -> Option<(Vec<f64>, Mat<f64>)> {
    let (rows, n) = (m.nrows(), m.ncols());
    if rows == 0 {
        return Some((vec![0.0; n], Mat::identity(n, n)));
    }
    let svd = m.svd().ok()?;
    let (u, s, v) = (svd.U(), svd.S().column_vector(), svd.V());
    let k = rows.min(n);
    let top = (0..k).map(|i| s[i]).fold(0.0, f64::max);
    let rank = (0..k).filter(|&i| s[i] > 1e-10 * top && s[i] > 0.0).count();
    let mut x = vec![0.0; n];
    for i in 0..rank {
        let c: f64 = (0..rows).map(|row| u[(row, i)] * r[row]).sum::<f64>() / s[i];
        for (j, xj) in x.iter_mut().enumerate() {
            *xj += v[(j, i)] * c;
        }
    }
    let null = Mat::from_fn(n, n - rank, |i, c| v[(i, rank + c)]);
    Some((x, null))
}

/// A face: per joint 0 free, 1 at its lower bound, 2 at its upper; per
/// damper whether it is held.
struct Face {
    joints: Vec<u8>,
    dampers: Vec<bool>,
}

/// The equality hierarchy of a face: the free joints' rows and the face's
/// constraints held, then each level in the null space left, then the least
/// norm. `None` if the held rows cannot all hold.
fn in_face(p: &QpProblem<'_>, face: &Face) -> Option<Vec<f64>> {
    let n = p.lower.len();
    let held = face.joints.iter().filter(|&&s| s != 0).count() + face.dampers.iter().filter(|&&d| d).count();
    let rows = p.free.nrows() + held;
    let mut e = Mat::<f64>::zeros(rows, n);
    let mut target = vec![0.0; rows];
    for r in 0..p.free.nrows() {
        for j in 0..n {
            e[(r, j)] = p.free[(r, j)];
        }
        target[r] = p.free_b[r];
    }
    let mut row = p.free.nrows();
    for (j, &side) in face.joints.iter().enumerate().filter(|(_, &s)| s != 0) {
        e[(row, j)] = 1.0;
        target[row] = if side == 1 { p.lower[j] } else { p.upper[j] };
        row += 1;
    }
    for (i, _) in face.dampers.iter().enumerate().filter(|(_, &d)| d) {
        for j in 0..n {
            e[(row, j)] = p.dampers[(i, j)];
        }
        target[row] = p.damper_bounds[i];
        row += 1;
    }
    let (mut x, mut z) = lstsq(e.as_ref(), &target)?;
    let misfit =
        (0..rows).map(|r| ((0..n).map(|j| e[(r, j)] * x[j]).sum::<f64>() - target[r]).abs()).fold(0.0, f64::max);
    if misfit > 1e-9 * (1.0 + target.iter().fold(0.0f64, |m, t| m.max(t.abs()))) {
        return None;
    }
    for level in &p.levels {
        if z.ncols() == 0 {
            break;
        }
        let (a, b) = (level.a, level.b);
        let az = a * z.as_ref();
        let r: Vec<f64> = (0..a.nrows()).map(|i| b[i] - (0..n).map(|j| a[(i, j)] * x[j]).sum::<f64>()).collect();
        let (y, _) = lstsq(az.as_ref(), &r)?;
        for (j, xj) in x.iter_mut().enumerate() {
            *xj += (0..y.len()).map(|c| z[(j, c)] * y[c]).sum::<f64>();
        }
        // The levels below keep the level's kept rows.
        let (_, null) = lstsq((level.kept * z.as_ref()).as_ref(), &vec![0.0; level.kept.nrows()])?;
        z = z.as_ref() * null.as_ref();
    }
    Some(x)
}

/// Does x keep the box and the dampers, to rounding?
fn feasible(p: &QpProblem<'_>, x: &[f64]) -> bool {
    let slack = |b: f64| 1e-9 * (1.0 + b.abs());
    let boxed = x.iter().zip(p.lower).zip(p.upper).all(|((&v, &lo), &hi)| v >= lo - slack(lo) && v <= hi + slack(hi));
    boxed
        && (0..p.dampers.nrows()).all(|i| {
            let rate: f64 = (0..x.len()).map(|j| p.dampers[(i, j)] * x[j]).sum();
            rate <= p.damper_bounds[i] + slack(p.damper_bounds[i])
        })
}

/// |A_k x − b_k| per level, then |x|.
fn objectives(p: &QpProblem<'_>, x: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = p
        .levels
        .iter()
        .map(|l| {
            (0..l.a.nrows())
                .map(|i| ((0..x.len()).map(|j| l.a[(i, j)] * x[j]).sum::<f64>() - l.b[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect();
    out.push(x.iter().map(|v| v * v).sum::<f64>().sqrt());
    out
}

/// Is `a` lexicographically below `b` beyond rounding?
fn below(a: &[f64], b: &[f64]) -> bool {
    for (&x, &y) in a.iter().zip(b) {
        let tol = 1e-10 * (1.0 + x.abs().max(y.abs()));
        if x < y - tol {
            return true;
        }
        if x > y + tol {
            return false;
        }
    }
    false
}

/// The lexicographic optimum by trying every face.
fn enumerate(p: &QpProblem<'_>) -> Vec<f64> {
    let n = p.lower.len();
    let m = p.dampers.nrows();
    let sides = |j: usize| if p.lower[j] == p.upper[j] { vec![1u8] } else { vec![0, 1, 2] };
    let mut best: Option<(Vec<f64>, Vec<f64>)> = None;
    let mut face = Face { joints: vec![0; n], dampers: vec![false; m] };
    let options: Vec<Vec<u8>> = (0..n).map(sides).collect();
    let count: usize = options.iter().map(|o| o.len()).product::<usize>() << m;
    for code in 0..count {
        let mut c = code;
        for d in face.dampers.iter_mut() {
            *d = c & 1 == 1;
            c >>= 1;
        }
        for j in 0..n {
            face.joints[j] = options[j][c % options[j].len()];
            c /= options[j].len();
        }
        let Some(x) = in_face(p, &face) else { continue };
        if !feasible(p, &x) {
            continue;
        }
        let f = objectives(p, &x);
        if best.as_ref().is_none_or(|(_, g)| below(&f, g)) {
            best = Some((x, f));
        }
    }
    best.expect("some face is feasible: the box alone always is").0
}

// ---- the cases ----

fn uniform(rng: &mut Lcg, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * 0.5 * (rng.next() + 1.0)
}

/// A configuration with some joints near a limit, a previous velocity, and
/// twists for every frame of up to `speed`.
fn random_state(model: &Model, rng: &mut Lcg, speed: f64) -> (State, Vec<Target>) {
    let q = model
        .joints()
        .iter()
        .map(|j| {
            let l = &j.limits;
            match (rng.next() * 3.0) as i32 {
                1 => l.upper - uniform(rng, 0.0, 0.05),
                -1 => l.lower + uniform(rng, 0.0, 0.05),
                _ => uniform(rng, l.lower, l.upper) * 0.8,
            }
        })
        .collect();
    let qd = model.joints().iter().map(|j| j.limits.velocity * rng.next()).collect();
    let targets = model
        .frame_ids()
        .map(|f| Target { frame: f, twist: Twist::from_fn(|_, _| speed * rng.next()), pose: None })
        .collect();
    (State { q, qd }, targets)
}

/// A capsule on the link of joint `link` from `a` to `b` (at the zero
/// configuration), and a ball 0.02–0.12 m from it at `q`, so that its
/// damper is in influence.
fn ball_near(model: &Model, q: &[f64], link: JointId, (a, b): ([f64; 3], [f64; 3]), rng: &mut Lcg) -> World {
    let mut kin = KinData::new(model);
    forward_kinematics(model, &mut kin, q);
    let radius = 0.04;
    let capsule = Shape::Capsule { a: Vector3::from(a), b: Vector3::from(b), radius };
    let tip = kin.joint_prefix(link).transform_point(&Vector3::from(b));
    let direction = Vector3::new(rng.next(), rng.next(), rng.next()).normalize();
    let center = tip + direction * (radius + 0.05 + uniform(rng, 0.02, 0.12));
    World {
        bodies: vec![
            Body { name: "link".into(), joint: Some(link), shape: capsule },
            Body { name: "ball".into(), joint: None, shape: Shape::Sphere { center, radius: 0.05 } },
        ],
        settings: ClearanceSettings::default(),
        ..World::default()
    }
}

/// What the steps of a case bound.
#[derive(Default)]
struct Bound {
    /// A joint bound.
    joint: bool,
    /// A damper.
    damper: bool,
}

/// Steps `qp` from `state` toward `targets` a few times in closed loop (so
/// that it starts from the last step's face), holding each answer against
/// the enumeration's.
fn check(model: &Model, qp: &mut QpResolver, state: &State, targets: &[Target], case: &str) -> Bound {
    let mut state = state.clone();
    let mut bound = Bound::default();
    for step in 0..4 {
        let qd = check_step(model, qp, &state, targets, &format!("{case}, step {step}"));
        bound.joint |= !qp.report().active.is_empty();
        bound.damper |= !qp.report().active_clearance.is_empty();
        state.q = state.q.iter().zip(&qd).map(|(q, v)| q + v * 0.01).collect();
        state.qd = qd;
    }
    bound
}

/// One step of `qp` against the enumeration; its θ̇.
fn check_step(model: &Model, qp: &mut QpResolver, state: &State, targets: &[Target], case: &str) -> Vec<f64> {
    let r = qp.step(model, state, targets, 0.01).clone();
    assert!(!matches!(r.status, Status::Failed(_)), "{case}: {}", r.status);
    let p = qp.problem();
    let reference = enumerate(&p);
    let (ours, theirs) = (objectives(&p, &r.qd), objectives(&p, &reference));
    for (k, (a, b)) in ours.iter().zip(&theirs).enumerate() {
        assert!(
            (a - b).abs() <= 1e-9 * (1.0 + b),
            "{case}: level {k}: {a:.12e}, by enumeration {b:.12e}\n{ours:?}\n{theirs:?}"
        );
    }
    let gap = r.qd.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(gap <= 1e-7, "{case}: θ̇ differs from the enumeration's by {gap:e}\n{:?}\n{reference:?}", r.qd);
    r.qd
}

fn frame_task(model: &Model, name: &str, axes: FrameAxes) -> Box<dyn Task> {
    Box::new(FrameTask::new(model, model.frame_id(name).unwrap(), axes, 10.0))
}

const POSITION: FrameAxes = FrameAxes::Axes { position: [true; 3], orientation: [false; 3] };

#[test]
fn the_arm_tracking_its_tool_then_the_least_velocity() {
    let model = arm();
    let mut rng = Lcg(1);
    let mut binding = 0;
    for trial in 0..40 {
        let levels =
            vec![LevelSpec::new(vec![frame_task(&model, "E", POSITION)]), LevelSpec::new(vec![Box::new(MinVelocity)])];
        let mut qp = QpResolver::new(&model, levels, QpSettings::default()).unwrap();
        let (state, targets) = random_state(&model, &mut rng, if trial % 4 == 0 { 0.05 } else { 2.0 });
        binding += usize::from(check(&model, &mut qp, &state, &targets, &format!("arm trial {trial}")).joint);
    }
    assert!(binding >= 25, "bounds bound in {binding} of 40 trials");
}

#[test]
fn the_arm_with_more_task_rows_than_joints_and_a_directional_centring() {
    let model = arm();
    let mut rng = Lcg(2);
    for trial in 0..40 {
        let levels = vec![
            LevelSpec::new(vec![frame_task(&model, "E", FrameAxes::Full)]),
            LevelSpec::new(vec![Box::new(Directional::new(&model, JointCentering { gain: 1.0 }))]),
        ];
        let mut qp = QpResolver::new(&model, levels, QpSettings::default()).unwrap();
        let (state, targets) = random_state(&model, &mut rng, 1.0);
        check(&model, &mut qp, &state, &targets, &format!("arm (6 rows) trial {trial}"));
    }
}

#[test]
fn the_arm_with_freedom_left_to_the_least_norm() {
    let model = arm();
    let mut rng = Lcg(6);
    for trial in 0..40 {
        // Three rows, then one: a direction of five is left to the least norm.
        let levels = vec![
            LevelSpec::new(vec![frame_task(&model, "E", POSITION)]),
            LevelSpec::new(vec![Box::new(Directional::new(&model, JointCentering { gain: 1.0 }))]),
        ];
        let mut qp = QpResolver::new(&model, levels, QpSettings::default()).unwrap();
        let (state, targets) = random_state(&model, &mut rng, [0.05, 0.2, 0.5, 2.0][trial % 4]);
        check(&model, &mut qp, &state, &targets, &format!("arm, least norm, trial {trial}"));
    }
}

#[test]
fn the_tree_with_two_tools_centring_and_torque() {
    let model = tree();
    let mut rng = Lcg(3);
    let mut binding = 0;
    for trial in 0..30 {
        let levels = vec![
            LevelSpec::new(vec![frame_task(&model, "A", POSITION), frame_task(&model, "B", POSITION)]),
            LevelSpec::new(vec![Box::new(MinTorque)]),
            LevelSpec::new(vec![Box::new(JointCentering { gain: 1.0 })]),
        ];
        let mut qp = QpResolver::new(&model, levels, QpSettings::default()).unwrap();
        let (state, targets) = random_state(&model, &mut rng, if trial % 3 == 0 { 0.05 } else { 2.0 });
        binding += usize::from(check(&model, &mut qp, &state, &targets, &format!("tree trial {trial}")).joint);
    }
    assert!(binding >= 15, "bounds bound in {binding} of 30 trials");
}

#[test]
fn the_tree_near_a_ball_with_a_locked_joint_and_weighted_mode() {
    let model = tree();
    let mut rng = Lcg(4);
    let mut held = 0;
    for trial in 0..30 {
        let (state, targets) = random_state(&model, &mut rng, 1.0);
        let (link, ends) =
            [(3, ([0.0, 0.0, 1.1], [0.0, 0.0, 1.3])), (6, ([0.4, 0.0, 1.1], [0.4, 0.0, 1.3]))][trial % 2];
        let world = ball_near(&model, &state.q, JointId::new(link), ends, &mut rng);
        let mode = if trial % 3 == 2 { Mode::Weighted } else { Mode::Strict };
        let mut levels = vec![
            LevelSpec::new(vec![frame_task(&model, "A", FrameAxes::Full), frame_task(&model, "B", POSITION)]),
            LevelSpec::new(vec![Box::new(PostureTask { q_ref: vec![0.3; 7], gain: 2.0 })]),
        ];
        levels[1].weight = 0.01;
        let settings = QpSettings { mode, ..QpSettings::default() };
        let mut qp = QpResolver::with_world(&model, levels, settings, world).unwrap();
        if trial % 4 == 1 {
            qp.lock(JointId::new(2));
        }
        held +=
            usize::from(check(&model, &mut qp, &state, &targets, &format!("tree with a ball trial {trial}")).damper);
    }
    assert!(held >= 5, "a damper held in {held} of 30 trials");
}

#[test]
fn a_limp_joint_on_the_tree() {
    let model = tree();
    let mut rng = Lcg(5);
    for trial in 0..30 {
        let levels = vec![
            LevelSpec::new(vec![frame_task(&model, "A", POSITION), frame_task(&model, "B", POSITION)]),
            LevelSpec::new(vec![Box::new(MinVelocity)]),
        ];
        let mut qp = QpResolver::new(&model, levels, QpSettings::default()).unwrap();
        qp.release(&model, JointId::new([0, 2, 5][trial % 3]), 0.1).unwrap();
        let (state, targets) = random_state(&model, &mut rng, 1.0);
        check(&model, &mut qp, &state, &targets, &format!("limp joint trial {trial}"));
    }
}
