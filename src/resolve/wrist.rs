//! The paper's simplified inverse kinematics (Eqs. 8–15) for branches that
//! end in a spherical wrist.
//!
//! 1. Wrist centres from the target poses (Eq. 8): the centre c is fixed in
//!    the end-effector frame, so c_d = g_d · c_E.
//! 2. The non-wrist joints move the centres: a 3-row point Jacobian per task,
//!    stacked, with its pseudo-inverse and null space (Eqs. 9–12).
//! 3. The wrist angles of each branch in closed form from the orientation
//!    left to them after the arm has moved (Eqs. 13–15), nearest solution.

use nalgebra::Vector3;
use thiserror::Error;

use super::pinv::{pinv_status, PseudoInverse};
use super::spherical::{SphericalWrist, WristError};
use super::{check_inputs, Failure, ResolvedRateSettings, Resolver, State, StepResult, Target};
use crate::kinematics::{forward_kinematics, KinData};
use crate::math::Se3;
use crate::model::{FrameId, JointId, JointKind, Model};

/// One task branch: its frame, wrist joints and wrist centre.
#[derive(Clone, Debug)]
struct Branch {
    frame: FrameId,
    wrist: [JointId; 3],
    /// The last joint before the wrist: its link carries the centre.
    carrier: Option<JointId>,
    /// Wrist centre at the zero configuration (space frame).
    centre0: Vector3<f64>,
    /// Wrist centre in the end-effector frame (constant).
    centre_in_frame: Vector3<f64>,
    solver: SphericalWrist,
}

/// The wrist-partitioned resolver (Eqs. 8–15): the non-wrist joints move
/// each wrist centre by pseudo-inverse, then each wrist's three angles are
/// solved in closed form. Every target needs a pose.
pub struct WristPartitioned {
    branches: Vec<Branch>,
    frames: Vec<FrameId>,
    is_wrist: Vec<bool>,
    settings: ResolvedRateSettings,
    data: KinData,
    moved: KinData,
    q_next: Vec<f64>,
    pinv: PseudoInverse,
    b: Vec<f64>,
    z: Vec<f64>,
    scratch: Vec<f64>,
    result: StepResult,
}

impl WristPartitioned {
    /// Set up for `frames`, each at the end of a branch whose last three
    /// joints form a spherical wrist. The error says which frame does not.
    pub fn new(model: &Model, frames: &[FrameId], settings: ResolvedRateSettings) -> Result<Self, NotAWrist> {
        let n = model.nq();
        let mut branches = Vec::new();
        let mut is_wrist = vec![false; n];
        for &f in frames {
            let b = wrist_branch(model, f)?;
            for &j in &b.wrist {
                is_wrist[j.index()] = true;
            }
            branches.push(b);
        }
        Ok(Self {
            branches,
            frames: frames.to_vec(),
            is_wrist,
            settings,
            data: KinData::new(model),
            moved: KinData::new(model),
            q_next: vec![0.0; n],
            pinv: PseudoInverse::new(3 * frames.len(), n),
            b: vec![0.0; 3 * frames.len()],
            z: vec![0.0; n],
            scratch: vec![0.0; n],
            result: StepResult::new(n),
        })
    }

    /// The wrist joints of `frame`'s branch, if it is a task of this resolver.
    pub fn wrist_joints(&self, frame: FrameId) -> Option<[JointId; 3]> {
        self.branches.iter().find(|b| b.frame == frame).map(|b| b.wrist)
    }

    /// The wrist decomposition of `frame`'s branch.
    pub fn wrist(&self, frame: FrameId) -> Option<&SphericalWrist> {
        self.branches.iter().find(|b| b.frame == frame).map(|b| &b.solver)
    }
}

/// Why a frame's branch does not end in a spherical wrist.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum NotAWrist {
    /// Fewer than three joints lie between the base and the frame.
    #[error("frame `{frame}`: fewer than three joints support it, so it has no wrist")]
    TooFewJoints {
        /// The frame at fault.
        frame: String,
    },
    /// One of the last three joints is prismatic.
    #[error("frame `{frame}`: wrist joint `{joint}` is not revolute")]
    NotRevolute {
        /// The frame at fault.
        frame: String,
        /// The prismatic joint.
        joint: String,
    },
    /// The three wrist axes are all parallel, so they have no common point.
    #[error("frame `{frame}`: the wrist axes are parallel")]
    ParallelAxes {
        /// The frame at fault.
        frame: String,
    },
    /// The three axes do not meet in one point (tolerance 1e-9 m).
    #[error("frame `{frame}`: the last three axes do not meet in one point (axis of `{joint}` is {offset:.3e} m off)")]
    AxesApart {
        /// The frame at fault.
        frame: String,
        /// The wrist joint whose axis misses the point nearest all three.
        joint: String,
        /// Distance of that axis from the point (m).
        offset: f64,
    },
    /// A mimic follower moves the frame: its wrist is not three free joints.
    #[error("frame `{frame}`: mimic joint `{joint}` moves it, and a coupled wrist is not partitioned")]
    Mimic {
        /// The frame at fault.
        frame: String,
        /// The follower.
        joint: String,
    },
    /// Two consecutive wrist axes are parallel.
    #[error("frame `{frame}`: adjacent wrist axes are parallel, not a spherical wrist")]
    AdjacentParallel {
        /// The frame at fault.
        frame: String,
    },
}

fn wrist_branch(model: &Model, frame: FrameId) -> Result<Branch, NotAWrist> {
    let name = || model.frame(frame).name.clone();
    if let Some(&f) = model.path(frame).iter().find(|&&j| j.index() >= model.nq()) {
        return Err(NotAWrist::Mimic { frame: name(), joint: model.joint(f).name.clone() });
    }
    let path = model.supports(frame);
    if path.len() < 3 {
        return Err(NotAWrist::TooFewJoints { frame: name() });
    }
    let wrist = [path[path.len() - 3], path[path.len() - 2], path[path.len() - 1]];
    let mut axes = [Vector3::zeros(); 3];
    let mut points = [Vector3::zeros(); 3];
    for (k, &j) in wrist.iter().enumerate() {
        let joint = model.joint(j);
        if joint.kind != JointKind::Revolute {
            return Err(NotAWrist::NotRevolute { frame: name(), joint: joint.name.clone() });
        }
        let v = joint.twist.fixed_rows::<3>(0).into_owned();
        let w = joint.twist.fixed_rows::<3>(3).into_owned();
        axes[k] = w;
        points[k] = w.cross(&v); // the point of the axis nearest the origin
    }
    // The point nearest all three axes: Σ (I − ωωᵀ)(c − p) = 0.
    let mut a = nalgebra::Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    for k in 0..3 {
        let proj = nalgebra::Matrix3::identity() - axes[k] * axes[k].transpose();
        a += proj;
        rhs += proj * points[k];
    }
    let centre0 = a.lu().solve(&rhs).ok_or_else(|| NotAWrist::ParallelAxes { frame: name() })?;
    for k in 0..3 {
        let d = (centre0 - points[k]).cross(&axes[k]).norm();
        if d > 1e-9 {
            return Err(NotAWrist::AxesApart { frame: name(), joint: model.joint(wrist[k]).name.clone(), offset: d });
        }
    }
    let solver = SphericalWrist::new(axes).ok_or_else(|| NotAWrist::AdjacentParallel { frame: name() })?;
    let g0 = &model.frame(frame).pose0;
    let carrier = model.joint(wrist[0]).parent;
    Ok(Branch { frame, wrist, carrier, centre0, centre_in_frame: g0.inverse().transform_point(&centre0), solver })
}

fn carried(data: &KinData, carrier: Option<JointId>) -> Se3 {
    carrier.map_or_else(Se3::identity, |j| *data.joint_prefix(j))
}

impl Resolver for WristPartitioned {
    fn name(&self) -> &'static str {
        "wrist"
    }

    fn step(&mut self, model: &Model, state: &State, targets: &[Target], dt: f64) -> &StepResult {
        if let Err(why) = check_inputs(model, state, targets, &self.frames, dt) {
            return self.result.fail(why);
        }
        if let Some(t) = targets.iter().find(|t| t.pose.is_none()) {
            return self.result.fail(Failure::MissingPose { frame: t.frame });
        }
        forward_kinematics(model, &mut self.data, &state.q);

        // Wrist centres: desired velocity with feedback, and their Jacobian.
        let rows = 3 * targets.len();
        let mut a = self.pinv.matrix_mut(rows);
        for (k, t) in targets.iter().enumerate() {
            let Some(branch) = self.branches.iter().find(|b| b.frame == t.frame) else {
                return self.result.fail(Failure::UnknownTarget { frame: t.frame });
            };
            let gd = t.pose.unwrap_or_default();
            let centre_d = gd.transform_point(&branch.centre_in_frame);
            let centre = carried(&self.data, branch.carrier).transform_point(&branch.centre0);
            let (v, w) = (t.twist.fixed_rows::<3>(0), t.twist.fixed_rows::<3>(3));
            let velocity = v + w.cross(&centre_d) + (centre_d - centre) * self.settings.gain;
            self.b[3 * k..3 * k + 3].copy_from_slice(velocity.as_slice());
            for &j in model.supports(t.frame) {
                if self.is_wrist[j.index()] {
                    continue;
                }
                let tw = self.data.joint_twist(j);
                let col = tw.fixed_rows::<3>(0) + tw.fixed_rows::<3>(3).cross(&centre);
                for r in 0..3 {
                    a[(3 * k + r, j.index())] = col[r];
                }
            }
        }
        self.settings.null_space.write(model, &self.data, &state.q, &self.frames, &mut self.z, &mut self.scratch);
        for (z, &w) in self.z.iter_mut().zip(&self.is_wrist) {
            if w {
                *z = 0.0;
            }
        }
        let b = &self.b[..rows];
        let Some(info) = self.pinv.solve(b, &self.z, &mut self.result.qd, &self.settings.pinv) else {
            return self.result.fail(Failure::Numerical);
        };
        let residual = self.pinv.residual(b, &self.result.qd);

        // Wrist angles: the orientation left to each wrist once the arm has
        // moved for dt, toward the target pose advanced by its twist.
        for (q, (&q0, &qd)) in self.q_next.iter_mut().zip(state.q.iter().zip(&self.result.qd)) {
            *q = q0 + qd * dt;
        }
        forward_kinematics(model, &mut self.moved, &self.q_next);
        for t in targets {
            let Some(branch) = self.branches.iter().find(|b| b.frame == t.frame) else {
                return self.result.fail(Failure::UnknownTarget { frame: t.frame });
            };
            let next: Se3 = Se3::exp(&(t.twist * dt)) * t.pose.unwrap_or_default();
            let pre = carried(&self.moved, branch.carrier).rotation;
            let r = pre.transpose() * next.rotation * model.frame(t.frame).pose0.rotation.transpose();
            let current = branch.wrist.map(|j| state.q[j.index()]);
            match branch.solver.solve_nearest(&r, current) {
                Ok(angles) => {
                    for (k, &j) in branch.wrist.iter().enumerate() {
                        self.result.qd[j.index()] = (angles[k] - current[k]) / dt;
                    }
                }
                Err(WristError::Singular) => return self.result.fail(Failure::WristSingular { frame: t.frame }),
                Err(WristError::Unreachable) => return self.result.fail(Failure::WristUnreachable { frame: t.frame }),
            }
        }
        if !self.result.qd.iter().all(|x| x.is_finite()) {
            return self.result.fail(Failure::Numerical);
        }
        self.result.residual = residual;
        self.result.status = pinv_status(&info, residual, b, self.settings.tolerance, self.settings.pinv.damping);
        &self.result
    }
}
