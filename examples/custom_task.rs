//! A task of your own: "keep a frame's height", one row
//! ż = K (z_ref − z), ranked below the tracking so it uses only the
//! freedom the tracking leaves. Runs on the core alone.
//!
//! Run: `cargo run --release --example custom_task`

use trident::faer::MatMut; // the Task trait writes into faer matrices, re-exported
use trident::kinematics::point_jacobian_into;
use trident::nalgebra::{Matrix3xX, Vector3};
use trident::resolve::qp::{FrameAxes, FrameTask, MinVelocity, Task, TaskContext};
use trident::{
    forward_kinematics, FrameDef, FrameId, Inertia, JointDef, JointId, JointKind, KinData, LevelSpec, Limits, Model,
    ModelBuilder, QpResolver, QpSettings, Resolver, Screw, Se3, State, Status, Target, Twist,
};

/// Holds `frame`'s origin at height `z_ref`.
struct KeepHeight {
    frame: FrameId,
    z_ref: f64,
    gain: f64,
    /// The frame's point Jacobian, made once: `write` runs every step.
    jacobian: Matrix3xX<f64>,
}

impl Task for KeepHeight {
    fn name(&self) -> &str {
        "keep height"
    }
    fn rows(&self, _model: &Model) -> usize {
        1
    }
    // Only the joints that carry the frame can move it: the QP's sparsity.
    fn pattern(&self, model: &Model, _row: usize, joint: JointId) -> bool {
        model.supports(self.frame).contains(&joint)
    }
    fn write(&mut self, ctx: &TaskContext<'_>, mut a: MatMut<'_, f64>, b: &mut [f64]) {
        // The z row of the frame origin's Jacobian (ṗ = J θ̇) is this task's
        // row; `a` arrives zeroed, and only the supporting joints are set.
        point_jacobian_into(ctx.model, ctx.kin, self.frame, &mut self.jacobian);
        for &j in ctx.model.supports(self.frame) {
            a[(0, j.index())] = self.jacobian[(2, j.index())];
        }
        b[0] = self.gain * (self.z_ref - ctx.kin.frame_pose(self.frame).translation.z);
    }
}

/// A planar-ish arm of four hinges (z, then three about y) ending in "tip":
/// one more joint than the tip's three coordinates need.
fn arm() -> Result<Model, trident::ModelError> {
    let hinge = |name: &str, parent: Option<&str>, axis: Vector3<f64>, z: f64| JointDef {
        name: name.into(),
        kind: JointKind::Revolute,
        parent: parent.map(Into::into),
        screw: Screw::Axis { axis, point: Vector3::new(0.0, 0.0, z) },
        limits: Limits { lower: -2.5, upper: 2.5, velocity: 1.0, acceleration: None },
        inertia: Inertia::zero(),
        armature: 0.0,
    };
    ModelBuilder::new("arm")
        .joint(hinge("yaw", None, Vector3::z(), 0.0))
        .joint(hinge("shoulder", Some("yaw"), Vector3::y(), 0.3))
        .joint(hinge("elbow", Some("shoulder"), Vector3::y(), 0.7))
        .joint(hinge("wrist", Some("elbow"), Vector3::y(), 1.0))
        .frame(FrameDef {
            name: "tip".into(),
            joint: Some("wrist".into()),
            pose0: Se3::from_translation(Vector3::new(0.0, 0.0, 1.2)),
        })
        .build()
}

/// Drives the tip 6 cm along x in 1.5 s at 100 Hz, tracking x and y only;
/// returns the largest height change seen, in metres.
fn run(model: &Model, keep_height: bool) -> Result<f64, Box<dyn std::error::Error>> {
    let tip = model.find_frame("tip")?;
    let q0 = vec![0.1, 0.4, 0.5, 0.4];
    let mut data = KinData::new(model);
    forward_kinematics(model, &mut data, &q0);
    let g0 = *data.frame_pose(tip);

    let xy = FrameAxes::Axes { position: [true, true, false], orientation: [false; 3] };
    let mut levels = vec![LevelSpec::new(vec![Box::new(FrameTask::new(model, tip, xy, 10.0))])];
    if keep_height {
        let jacobian = Matrix3xX::zeros(model.nq());
        let keep = KeepHeight { frame: tip, z_ref: g0.translation.z, gain: 10.0, jacobian };
        levels.push(LevelSpec::new(vec![Box::new(keep)]));
    }
    levels.push(LevelSpec::new(vec![Box::new(MinVelocity)]));
    let mut qp = QpResolver::new(model, levels, QpSettings::default())?;

    let (dt, speed) = (0.01, Vector3::new(0.04, 0.0, 0.0));
    let mut state = State::at_rest(q0);
    let mut drift: f64 = 0.0;
    for k in 1..=150 {
        let mut goal = g0;
        goal.translation += speed * (k as f64 * dt);
        let targets = [Target { frame: tip, twist: Twist::new(speed.x, 0.0, 0.0, 0.0, 0.0, 0.0), pose: Some(goal) }];
        let result = qp.step(model, &state, &targets, dt);
        // Two joints to spare for one row: both levels are met exactly.
        assert_eq!(result.status, Status::Solved, "step {k}");
        for (q, v) in state.q.iter_mut().zip(&result.qd) {
            *q += v * dt;
        }
        state.qd.copy_from_slice(&result.qd);
        // The status speaks for level 1 only; a lower level's shortfall is
        // in the report's task residuals (one per task, in level order).
        if keep_height {
            let residual = qp.report().task_residuals[1];
            assert!(residual < 1e-9, "step {k}: keep height not met, |a θ̇ − b| = {residual}");
        }
        forward_kinematics(model, &mut data, &state.q);
        let p = data.frame_pose(tip).translation;
        // Ranked below, the height task never costs the tracking anything.
        assert!((p.x - goal.translation.x).abs() < 1e-3 && (p.y - goal.translation.y).abs() < 1e-3, "step {k}");
        drift = drift.max((p.z - g0.translation.z).abs());
    }
    Ok(drift)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = arm()?;
    let (free, held) = (run(&model, false)?, run(&model, true)?);
    println!("tip height change over the line: {:.2} mm without the task, {:.4} mm with it", free * 1e3, held * 1e3);
    // Without it the least-speed answer lets the tip sink or rise; with it the
    // height holds to within the Euler integration's error.
    assert!(free > 5e-3, "the line alone should move the tip's height ({free} m)");
    assert!(held < 1e-4, "the height task should hold z ({held} m)");
    Ok(())
}
