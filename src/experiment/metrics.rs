//! The metrics of a run, as `summary.json` reports them (SI units, rad).

use serde::Serialize;

use super::RunLog;
use crate::model::Model;
use crate::resolve::Status;

/// How well one tracked frame followed its target over a run
/// (`metrics.frames.E2` in `summary.json`). The errors are those of
/// [`StepRecord`](super::StepRecord), taken over every step.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameMetrics {
    /// The largest distance of the frame's origin from its target's, m.
    pub max_position_error: f64,
    /// The root mean square of that distance over the steps, m.
    pub rms_position_error: f64,
    /// The largest angle of the rotation from the frame to its target, rad.
    pub max_orientation_error: f64,
    /// The root mean square of that angle over the steps, rad.
    pub rms_orientation_error: f64,
    /// The least manipulability of the frame over the steps that track it
    /// (∞ when none does, which `summary.json` writes as null).
    pub min_manipulability: f64,
}

/// How often and how far a limit was exceeded (worst: by how much).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Violation {
    /// The number of joint-steps (a joint in one step) with an excess beyond
    /// 1e-9.
    pub count: usize,
    /// The largest excess beyond the limit, in the limit's units (rad or m,
    /// rad/s or m/s, rad/s² or m/s²); 0 when none.
    pub worst: f64,
}

impl Violation {
    fn add(&mut self, excess: f64) {
        if excess > 1e-9 {
            self.count += 1;
            self.worst = self.worst.max(excess);
        }
    }
}

/// The joint limits a run exceeded, checked in every step for every joint.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Violations {
    /// The position limits, at the position the step leads to, q + q̇·dt.
    pub position: Violation,
    /// The velocity limits, |q̇| ≤ v_max.
    pub velocity: Violation,
    /// The acceleration limits of the joints that have one,
    /// |q̇ − q̇_prev|/dt ≤ a_max; the first step's q̇_prev is zero (at rest).
    pub acceleration: Violation,
}

/// The joint torques of a run ([`StepRecord::torque`](super::StepRecord::torque)),
/// N·m for a revolute joint and N for a prismatic one, over every joint and step.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Torque {
    /// The largest magnitude of one joint's torque in one step.
    pub peak: f64,
    /// The root mean square over every joint and step.
    pub rms: f64,
}

/// How the resolver's steps ended, counted over a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Steps {
    /// Steps played.
    pub total: usize,
    /// Steps whose status was [`Status::Degraded`].
    pub degraded: usize,
    /// Steps whose status was [`Status::Failed`] (zero velocities).
    pub failed: usize,
    /// Steps in which the QP needed clarabel, its last resort.
    pub clarabel: usize,
}

/// The resolver's wall-clock time per step, µs
/// ([`StepRecord::step_us`](super::StepRecord::step_us)); 0 for a run
/// without steps.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepTime {
    /// The median step time.
    pub median: f64,
    /// The 99th percentile (nearest rank).
    pub p99: f64,
}

/// The metrics of a run, the `metrics` of its `summary.json`, a column each
/// in a sweep's `sweep.csv` and a comparison's `compare.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// Per tracked frame, by name: its [`FrameMetrics`] as JSON, in the order
    /// of [`RunLog::frames`].
    pub frames: serde_json::Map<String, serde_json::Value>,
    /// Per grasp (`E3 in E2`): the largest position and orientation error
    /// of the carried frame in its carrier's frame; absent without grasps.
    #[serde(skip_serializing_if = "serde_json::Map::is_empty")]
    pub grasps: serde_json::Map<String, serde_json::Value>,
    /// Of the joints while driven (or locked).
    pub violations: Violations,
    /// How far joints let swing freely by a fault went past their limits
    /// (no actuator holds them; a hard stop would); absent without such.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub free_joints: Option<Violations>,
    /// The joint torques' peak and RMS.
    pub torque: Torque,
    /// Smallest distance between watched bodies (null with none).
    pub min_clearance: Option<f64>,
    /// How many steps were played, degraded, failed, or needed clarabel.
    pub steps: Steps,
    /// The resolver's step time, µs.
    pub step_time_us: StepTime,
}

impl Metrics {
    /// The metrics of `log`, a run of `model` (whose joint limits the
    /// violations are counted against).
    pub fn of(model: &Model, log: &RunLog) -> Self {
        let rms = |v: &mut dyn Iterator<Item = f64>| {
            let (sum, count) = v.fold((0.0, 0usize), |(s, c), x| (s + x * x, c + 1));
            if count == 0 {
                0.0
            } else {
                (sum / count as f64).sqrt()
            }
        };
        let max = |v: &mut dyn Iterator<Item = f64>| v.fold(0.0f64, f64::max);
        let mut frames = serde_json::Map::new();
        for (i, name) in log.frames.iter().enumerate() {
            let m = FrameMetrics {
                max_position_error: max(&mut log.steps.iter().map(|s| s.position_error[i])),
                rms_position_error: rms(&mut log.steps.iter().map(|s| s.position_error[i])),
                max_orientation_error: max(&mut log.steps.iter().map(|s| s.orientation_error[i])),
                rms_orientation_error: rms(&mut log.steps.iter().map(|s| s.orientation_error[i])),
                min_manipulability: log.steps.iter().map(|s| s.manipulability[i]).fold(f64::INFINITY, f64::min),
            };
            frames.insert(name.clone(), serde_json::to_value(m).expect("metrics serialise"));
        }
        let mut grasps = serde_json::Map::new();
        for (i, name) in log.grasps.iter().enumerate() {
            let worst = |v: &dyn Fn(&super::StepRecord) -> f64| log.steps.iter().map(v).fold(0.0f64, f64::max);
            let g = serde_json::json!({
                "max_position_error": worst(&|s| s.grasp_position_error[i]),
                "max_orientation_error": worst(&|s| s.grasp_orientation_error[i]),
            });
            grasps.insert(name.clone(), g);
        }
        let (mut violations, mut free_joints) = (Violations::default(), Violations::default());
        let mut prev: Option<&[f64]> = None;
        for s in &log.steps {
            for (id, joint) in model.joint_ids().zip(model.joints()) {
                let j = id.index();
                let violations = if log.is_free(id, s.t) { &mut free_joints } else { &mut violations };
                let l = &joint.limits;
                // The position the step leads to, after integration.
                let next = s.q[j] + s.qd[j] * log.dt;
                violations.position.add((l.lower - next).max(next - l.upper));
                violations.velocity.add(s.qd[j].abs() - l.velocity);
                if let Some(a) = l.acceleration {
                    let before = prev.map_or(0.0, |p| p[j]);
                    violations.acceleration.add((s.qd[j] - before).abs() / log.dt - a);
                }
            }
            prev = Some(&s.qd);
        }
        let torques = || log.steps.iter().flat_map(|s| s.torque.iter().copied());
        let mut times: Vec<f64> = log.steps.iter().map(|s| s.step_us).collect();
        times.sort_by(f64::total_cmp);
        let pick = |q: f64| times.get(((times.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(0.0);
        let min_clearance = log.steps.iter().map(|s| s.min_clearance).fold(f64::INFINITY, f64::min);
        Metrics {
            frames,
            grasps,
            violations,
            free_joints: (!log.free.is_empty()).then_some(free_joints),
            torque: Torque { peak: torques().map(f64::abs).fold(0.0, f64::max), rms: rms(&mut torques()) },
            min_clearance: min_clearance.is_finite().then_some(min_clearance),
            steps: Steps {
                total: log.steps.len(),
                degraded: log.steps.iter().filter(|s| matches!(s.status, Status::Degraded { .. })).count(),
                failed: log.steps.iter().filter(|s| matches!(s.status, Status::Failed(_))).count(),
                clarabel: log.steps.iter().filter(|s| s.clarabel).count(),
            },
            step_time_us: StepTime { median: pick(0.5), p99: pick(0.99) },
        }
    }
}
