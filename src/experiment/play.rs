//! From a problem to a run: the start configuration by position IK of the
//! start poses, the configured resolver, and the scenario played with it.

use serde_json::{json, Value};

use super::error::PrepareError;
use super::runner::{run_scenario_switching, run_scenario_with, RunLog};
use crate::model::FrameId;
use crate::model::Model;
use crate::problem::resolver::{FrameEntry, ResolverKind, ResolverSpec, TaskEntry};
use crate::problem::Problem;
use crate::resolve::{solve_pose, IkSettings, IkStatus, Resolver};
use crate::scenario::Scenario;

/// A problem ready to play: everything that can fail has been checked.
pub struct Prepared<'a> {
    /// The problem's scenario.
    pub scenario: &'a Scenario,
    /// The resolver spec the run plays with, as given to [`prepare`] (or the
    /// problem's, or the tracking-only QP's).
    pub spec: ResolverSpec,
    /// The resolver of the first phase, built from `spec` for the frames the
    /// scenario tracks from the start.
    pub resolver: Box<dyn Resolver>,
    /// The start configuration, reaching the start poses.
    pub q0: Vec<f64>,
}

/// The problem's start configuration: the IK of its start poses from its
/// seed (default zero).
pub(crate) fn start(problem: &Problem) -> Result<Vec<f64>, PrepareError> {
    let m = &problem.model;
    let seed = problem.start.seed.clone().unwrap_or_else(|| vec![0.0; m.nq()]);
    let ik = solve_pose(m, &problem.start.pose_targets(), &seed, &IkSettings::default());
    if ik.status != IkStatus::Converged {
        return Err(PrepareError::StartOutOfReach {
            file: problem.path.clone(),
            status: ik.status,
            residual: ik.residual,
        });
    }
    Ok(ik.q)
}

/// Checks that `problem` can run with `spec` (its own `[resolver]` when
/// `None`, else the QP tracking its scenario's frames): it has a scenario,
/// its start poses are in reach and the resolver builds. The error names the
/// file.
pub fn prepare<'a>(problem: &'a Problem, spec: Option<&ResolverSpec>) -> Result<Prepared<'a>, PrepareError> {
    let m = &problem.model;
    let file = || problem.path.clone();
    let scenario = problem.scenario.as_ref().ok_or_else(|| PrepareError::NoScenario { file: file() })?;
    let q_start = start(problem)?;
    let spec = match spec {
        Some(s) => s.clone(),
        None => problem.resolver.clone().unwrap_or_else(|| ResolverSpec::of_kind(ResolverKind::Qp)),
    };
    let frames: Vec<FrameId> = scenario.trajectories.iter().map(|&(f, _)| f).collect();
    let resolver = if scenario.switches.is_empty() {
        spec.build(m, &frames, &problem.world)
    } else {
        // Each phase's resolver is built at its switch; check now that they build.
        for sw in &scenario.switches {
            let tracked: Vec<FrameId> = sw.frames.iter().map(|&(f, _)| f).collect();
            phase_spec(&spec, m, &tracked)
                .build(m, &tracked, &problem.world)
                .map_err(|source| PrepareError::Phase { file: file(), at: sw.at, source })?;
        }
        phase_spec(&spec, m, &frames).build(m, &frames, &problem.world)
    }
    .map_err(|source| PrepareError::Resolver { file: file(), source })?;
    if !scenario.faults.is_empty() && spec.kind() != ResolverKind::Qp {
        return Err(PrepareError::FaultsNeedQp { file: file() });
    }
    Ok(Prepared { scenario, spec, resolver, q0: q_start })
}

impl Prepared<'_> {
    /// Plays the scenario; `on_step(k, total)` is called after each step.
    ///
    /// A scenario with base switches gets a resolver per phase, from the same
    /// spec with the tasks of frames not tracked in the phase left out; the
    /// run stops at a switch that fails, with the steps up to it and why in
    /// `RunLog::stopped`.
    pub fn play(&mut self, problem: &Problem, on_step: &mut dyn FnMut(usize, usize)) -> RunLog {
        if self.scenario.switches.is_empty() {
            return run_scenario_with(
                &problem.model,
                self.scenario,
                &problem.world,
                self.resolver.as_mut(),
                &self.q0,
                on_step,
            );
        }
        let spec = self.spec.clone();
        let mut build = |m: &Model, frames: &[FrameId], world: &_| {
            phase_spec(&spec, m, frames).build(m, frames, world).map_err(|e| e.to_string())
        };
        let (model, world) = (&problem.model, &problem.world);
        run_scenario_switching(model, self.scenario, world, self.resolver.as_mut(), &mut build, &self.q0, on_step)
    }

    /// The settings a run records in its `summary.json`.
    pub fn settings(&self, problem: &Problem) -> Value {
        json!({"problem": problem.path.display().to_string(), "resolver": self.spec.kind().as_str(),
               "dt": self.scenario.dt, "duration": self.scenario.duration(), "q0": self.q0})
    }
}

/// `spec` for a phase that tracks `frames` only: a task of another frame (one
/// that is the base now, or idle) is left out, and so is a level left empty.
/// Unchanged when the scenario never switches its base and tracks every frame
/// the spec names.
fn phase_spec(spec: &ResolverSpec, model: &Model, frames: &[FrameId]) -> ResolverSpec {
    let mut out = spec.clone();
    let keep = |t: &TaskEntry| match t {
        TaskEntry::Name(name) | TaskEntry::Frame(FrameEntry { frame: name, .. }) => {
            model.frame_id(name).is_none_or(|f| frames.contains(&f))
        }
        // Both of a relative task's frames must still be free ends.
        TaskEntry::Relative(r) => {
            [&r.relative, &r.to].iter().all(|n| model.frame_id(n).is_none_or(|f| frames.contains(&f)))
        }
        TaskEntry::Objective(_) => true,
    };
    if let ResolverSpec::Qp(qp) = &mut out {
        for level in &mut qp.levels {
            level.get_mut().tasks.retain(keep);
        }
        qp.levels.retain(|l| !l.get_ref().tasks.is_empty());
    }
    out
}
