//! `trident step`: one step of a resolver from a given state.

use std::process::ExitCode;

use serde_json::{json, Map, Value};

use trident::problem::resolver::{ResolverKind, ResolverSpec};
use trident::{FrameId, JointId, Model, Problem, QpResolver, State, Status, StepResult, Target, Twist};

use crate::input::{parse_numbers, parse_pose, split_frame, target_entry};
use crate::output::{finite_or_null, join, number, Bad, Output};

/// The raw text of a `step` command's inputs.
pub struct StepInput<'a> {
    pub q: &'a str,
    pub qd: Option<&'a str>,
    pub twists: &'a [String],
    pub poses: &'a [String],
    pub dt: &'a str,
}

/// `trident step`: one step of the problem's resolver (or `kind`) from
/// (q, q̇) towards the given twists and poses; exit status 1 when it fails.
pub fn step(
    stdout: &mut Output,
    p: &Problem,
    input: StepInput<'_>,
    kind: Option<ResolverKind>,
    json: bool,
) -> Result<ExitCode, Bad> {
    let m = &p.model;
    let q = parse_numbers("--q", input.q, Some(m.nq()))?;
    let qd = match input.qd {
        Some(s) => parse_numbers("--qd", s, Some(m.nq()))?,
        None => vec![0.0; m.nq()],
    };
    let dt = parse_numbers("--dt", input.dt, Some(1))?[0];
    if dt <= 0.0 {
        return Err(Bad(format!("--dt must be positive, got {dt}")));
    }
    let mut targets: Vec<Target> = Vec::new();
    for t in input.twists {
        let (name, values) = split_frame("--twist", t)?;
        let frame = m.find_frame(name)?;
        let v = parse_numbers(&format!("--twist {name}"), values, Some(6))?;
        let i = target_entry(&mut targets, frame);
        targets[i].twist = Twist::from_row_slice(&v);
    }
    for t in input.poses {
        let (frame, pose) = parse_pose(m, "--target", t)?;
        let i = target_entry(&mut targets, frame);
        targets[i].pose = Some(pose);
    }
    if targets.is_empty() {
        return Err(Bad("give at least one --twist or --target".into()));
    }
    let mut spec = p.resolver.clone().unwrap_or_else(|| ResolverSpec::of_kind(ResolverKind::Unified));
    if let Some(kind) = kind.filter(|&k| k != spec.kind()) {
        spec = ResolverSpec::of_kind(kind);
    }
    if spec.kind() == ResolverKind::Wrist {
        if let Some(t) = targets.iter().find(|t| t.pose.is_none()) {
            let name = &m.frame(t.frame).name;
            return Err(Bad(format!("the wrist resolver needs --target {name}=POSE as well as its twist")));
        }
    }
    let frames: Vec<FrameId> = targets.iter().map(|t| t.frame).collect();
    let state = State { q, qd };
    let mut resolver = spec.build(m, &frames, &p.world).map_err(|e| Bad(format!("{}: {e}", p.path.display())))?;
    let result = resolver.step(m, &state, &targets, dt).clone();
    if json {
        let mut out = step_json(m, resolver.name(), &result);
        if let Some(qp) = resolver.as_qp() {
            qp_json(m, qp, &mut out);
        }
        stdout.json(&Value::Object(out));
    } else {
        say!(stdout, "status   {}", result.status.named(m));
        say!(stdout, "qd       {}", join(&result.qd));
        if let Some(qp) = resolver.as_qp() {
            for (k, (tasks, l)) in qp.level_names().into_iter().zip(&qp.report().levels).enumerate() {
                let (tasks, residual, solver) = (json!(tasks), number(l.residual), l.outcome.describe());
                say!(stdout, "level {} {tasks} residual {residual} ({solver})", k + 1);
            }
        }
    }
    Ok(if matches!(result.status, Status::Failed(_)) { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

/// The step's result as `--json` prints it.
fn step_json(m: &Model, resolver: &str, result: &StepResult) -> Map<String, Value> {
    let mut out = Map::new();
    out.insert("qd".into(), json!(result.qd));
    out.insert("status".into(), json!(result.status.as_str()));
    out.insert("detail".into(), json!(result.status.named(m).to_string()));
    out.insert("residual".into(), finite_or_null(result.residual));
    out.insert("resolver".into(), json!(resolver));
    out
}

/// The QP's levels and active bounds.
fn qp_json(m: &Model, qp: &QpResolver, out: &mut Map<String, Value>) {
    let report = qp.report();
    let mut residuals = report.task_residuals.iter();
    let levels: Vec<Value> = qp
        .level_names()
        .into_iter()
        .zip(&report.levels)
        .map(|(tasks, l)| {
            let per_task: Map<String, Value> =
                tasks.iter().map(|t| (t.clone(), finite_or_null(*residuals.next().unwrap_or(&f64::NAN)))).collect();
            let solver = l.outcome.describe();
            json!({"tasks": tasks, "residual": finite_or_null(l.residual), "task_residuals": per_task,
                   "iterations": l.iterations, "solver": solver, "micros": l.micros})
        })
        .collect();
    let active: Vec<Value> = report
        .active
        .iter()
        .map(|a| json!({"joint": m.joint(a.joint).name, "bound": if a.upper { "upper" } else { "lower" }}))
        .collect();
    out.insert("levels".into(), json!(levels));
    out.insert("active".into(), json!(active));
    let conflicts = &report.conflicts;
    let names = |joints: &[JointId]| joints.iter().map(|&j| m.joint(j).name.clone()).collect::<Vec<_>>();
    let dampers: Vec<Value> = conflicts
        .dampers
        .iter()
        .map(|&(p, excess)| {
            let (a, b) = qp.clearance().pair_names(p);
            json!({"pair": [a, b], "excess": excess})
        })
        .collect();
    out.insert(
        "conflicts".into(),
        json!({"braking": names(&conflicts.braking), "outside": names(&conflicts.outside),
               "released": names(&conflicts.released),
               "dampers": dampers, "free_residual": conflicts.free_residual}),
    );
    out.insert("used_qp".into(), json!(report.used_qp));
    out.insert("failed_level".into(), json!(report.failed_level.map(|k| k + 1)));
    out.insert("min_clearance".into(), finite_or_null(report.min_clearance));
    out.insert("micros".into(), json!(report.micros));
}
