//! The commands that look at a robot: joints, fk, bodies, ik and dyn.

use std::process::ExitCode;

use nalgebra::Matrix6xX;
use serde_json::{json, Map, Value};

use nalgebra::DMatrix;
use trident::dynamics::{bias_into, center_of_mass, gravity_into, mass_matrix_into, DynData, Momentum};
use trident::kinematics::spatial_jacobian_into;
use trident::{
    forward_kinematics, solve_pose, FrameId, IkSettings, IkStatus, KinData, Model, PoseTarget, Problem, Se3,
};

use crate::input::{parse_numbers, parse_pose};
use crate::output::{finite_or_null, join, number, Bad, Output};

/// `trident joints`: the joints in q order, branch by branch, and the frames.
pub fn joints(stdout: &mut Output, p: &Problem, json: bool) -> Result<ExitCode, Bad> {
    let m = &p.model;
    if json {
        let joints: Vec<Value> = m
            .joints()
            .iter()
            .map(|j| {
                json!({"name": j.name, "kind": j.kind.as_str(), "lower": j.limits.lower,
                       "upper": j.limits.upper, "velocity": j.limits.velocity})
            })
            .collect();
        let followers = followers_json(m);
        stdout.json(&json!({"joints": joints, "followers": followers, "frames": m.frame_names()}));
    } else {
        let followers = m.followers().len();
        match followers {
            0 => say!(stdout, "{} — {} joints", m.name(), m.nq()),
            1 => say!(stdout, "{} — {} joints and 1 mimic follower", m.name(), m.nq()),
            _ => say!(stdout, "{} — {} joints and {followers} mimic followers", m.name(), m.nq()),
        }
        for b in &p.branches {
            say!(stdout, "{}:", b.name);
            for &i in &b.joints {
                let j = m.joint(i);
                let l = &j.limits;
                say!(
                    stdout,
                    "  q[{:>2}] {:<8} {:<9} [{:>7.3}, {:>7.3}]  |v| ≤ {}",
                    i.index(),
                    j.name,
                    j.kind.as_str(),
                    l.lower,
                    l.upper,
                    l.velocity
                );
            }
        }
        if followers > 0 {
            say!(stdout, "mimic followers (no coordinate of their own):");
        }
        for f in m.tree_joint_ids().skip(m.nq()) {
            let c = m.coordinate(f);
            let leader = &m.joint(c.variable).name;
            say!(stdout, "  {} = {} × {leader} + {}", m.joint(f).name, c.multiplier, c.offset);
        }
        say!(stdout, "frames: {}", m.frame_names().join(", "));
    }
    Ok(ExitCode::SUCCESS)
}

/// The names of the variables, in q order: the Jacobian's columns and the
/// mass matrix's rows.
fn variables_json(m: &Model) -> Value {
    json!(m.joints().iter().map(|j| j.name.as_str()).collect::<Vec<_>>())
}

/// The mimic followers, which have no coordinate: θ = multiplier · q[variable] + offset.
fn followers_json(m: &Model) -> Value {
    let followers: Vec<Value> = m
        .tree_joint_ids()
        .skip(m.nq())
        .map(|f| {
            let c = m.coordinate(f);
            json!({"name": m.joint(f).name, "variable": m.joint(c.variable).name,
                   "multiplier": c.multiplier, "offset": c.offset})
        })
        .collect();
    json!(followers)
}

/// `trident fk`: each shown frame's pose and spatial Jacobian at q.
pub fn fk(stdout: &mut Output, m: &Model, q: &[f64], shown: &[FrameId], json: bool) -> Result<ExitCode, Bad> {
    let mut data = KinData::new(m);
    forward_kinematics(m, &mut data, q);
    let finite = |g: &Se3| g.rotation.iter().chain(g.translation.iter()).all(|x| x.is_finite());
    if !m.frame_ids().all(|f| finite(data.frame_pose(f))) {
        return Err(Bad("--q is too large: forward kinematics overflowed".into()));
    }
    let mut jac = Matrix6xX::zeros(m.nq());
    let mut frames = Map::new();
    for &f in shown {
        let frame = m.frame(f);
        spatial_jacobian_into(m, &data, f, &mut jac);
        let pose = data.frame_pose(f).to_matrix();
        if json {
            let rows: Vec<Vec<f64>> = (0..4).map(|i| (0..4).map(|j| pose[(i, j)]).collect()).collect();
            let jrows: Vec<Vec<f64>> = (0..6).map(|i| jac.row(i).iter().copied().collect()).collect();
            frames.insert(frame.name.clone(), json!({"pose": rows, "jacobian": jrows}));
        } else {
            fk_text(stdout, m, f, &pose, &jac);
        }
    }
    if json {
        stdout.json(&json!({ "frames": frames, "variables": variables_json(m), "followers": followers_json(m) }));
    }
    Ok(ExitCode::SUCCESS)
}

/// Each body placed at q, then each watched pair's distance, then the notes.
pub fn bodies(stdout: &mut Output, p: &Problem, q: &[f64], json: bool) -> Result<ExitCode, Bad> {
    use trident::geometry::{Clearance, Shape};
    let m = &p.model;
    let mut data = KinData::new(m);
    forward_kinematics(m, &mut data, q);
    // Every joint of the tree, the mimic followers too.
    if !m.tree_joint_ids().all(|j| data.joint_prefix(j).translation.iter().all(|x| x.is_finite())) {
        return Err(Bad("--q is too large: forward kinematics overflowed".into()));
    }
    let mut clearance = Clearance::new(m, p.world.clone());
    clearance.update(m, &data);
    let placed = |i: usize| {
        let body = &p.world.bodies[i];
        body.joint.map_or(body.shape, |j| body.shape.transformed(data.joint_prefix(j)))
    };
    let v = |x: &nalgebra::Vector3<f64>| vec![x[0], x[1], x[2]];
    let mut listed = Vec::new();
    for (i, b) in p.world.bodies.iter().enumerate() {
        let shape = placed(i);
        let kind = if i < p.robot_bodies { "robot" } else { "obstacle" };
        let joint = b.joint.map(|j| m.joint(j).name.as_str());
        if json {
            let shape = match shape {
                Shape::Sphere { center, radius } => json!({"sphere": {"center": v(&center), "radius": radius}}),
                Shape::Capsule { a, b, radius } => json!({"capsule": {"a": v(&a), "b": v(&b), "radius": radius}}),
                Shape::Box { pose, half_extents } => {
                    let g = pose.to_matrix();
                    let rows: Vec<Vec<f64>> = (0..4).map(|i| (0..4).map(|j| g[(i, j)]).collect()).collect();
                    json!({"box": {"pose": rows, "half_extents": v(&half_extents)}})
                }
            };
            listed.push(json!({"name": b.name, "kind": kind, "joint": joint, "shape": shape}));
        } else {
            let on = joint.map_or("fixed".to_string(), |j| format!("on {j}"));
            let shape = match shape {
                Shape::Sphere { center: c, radius } => {
                    format!("sphere centre [{:.6}, {:.6}, {:.6}] radius {radius}", c[0], c[1], c[2])
                }
                Shape::Capsule { a, b, radius } => format!(
                    "capsule [{:.6}, {:.6}, {:.6}] to [{:.6}, {:.6}, {:.6}] radius {radius}",
                    a[0], a[1], a[2], b[0], b[1], b[2]
                ),
                Shape::Box { pose, half_extents: h } => {
                    let c = pose.translation;
                    format!(
                        "box centre [{:.6}, {:.6}, {:.6}] half extents [{}, {}, {}]",
                        c[0], c[1], c[2], h[0], h[1], h[2]
                    )
                }
            };
            say!(stdout, "{} ({kind}, {on}): {shape}", b.name);
        }
    }
    let pairs: Vec<(&str, &str, f64)> = clearance
        .watched()
        .map(|k| {
            let ((a, b), (i, j)) = (clearance.pair_names(k), clearance.pair_bodies(k));
            (a, b, trident::geometry::proximity(&placed(i), &placed(j)).distance)
        })
        .collect();
    if json {
        let pairs: Vec<Value> = pairs.iter().map(|(a, b, d)| json!({"a": a, "b": b, "distance": d})).collect();
        stdout.json(&json!({"bodies": listed, "pairs": pairs, "skipped": p.notes}));
    } else {
        say!(stdout, "{} watched pairs (distance at q, m):", pairs.len());
        for (a, b, d) in &pairs {
            say!(stdout, "  {a} – {b}: {d:.6}");
        }
        for note in &p.notes {
            say!(stdout, "note: {note}");
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// A frame's pose, then its spatial Jacobian: a column per joint that moves
/// the frame (the others are zero), rows v then ω.
pub fn fk_text(stdout: &mut Output, m: &Model, f: FrameId, pose: &nalgebra::Matrix4<f64>, jac: &Matrix6xX<f64>) {
    let name = &m.frame(f).name;
    let pad = " ".repeat(name.chars().count());
    let p = pose.fixed_view::<3, 1>(0, 3);
    say!(stdout, "{name} position [{:.6}, {:.6}, {:.6}] m", p[0], p[1], p[2]);
    for i in 0..3 {
        let label = if i == 0 { "rotation" } else { "" };
        say!(stdout, "{pad} {label:<8} [{:>9.6} {:>9.6} {:>9.6}]", pose[(i, 0)], pose[(i, 1)], pose[(i, 2)]);
    }
    let joints = m.supports(f);
    let names: Vec<&str> = joints.iter().map(|&j| m.joint(j).name.as_str()).collect();
    let width = names.iter().map(|n| n.chars().count()).max().unwrap_or(0).max(8);
    let others = m.nq() - joints.len();
    say!(stdout, "{pad} spatial Jacobian (rows v, ω per unit q̇; the columns of the {others} other joints are zero):");
    say!(stdout, "{pad}     {}", names.iter().map(|n| format!("{n:>width$}")).collect::<Vec<_>>().join(" "));
    for (i, row) in ["v_x", "v_y", "v_z", "ω_x", "ω_y", "ω_z"].iter().enumerate() {
        let cells: Vec<String> = joints.iter().map(|&j| format!("{:>width$.4}", jac[(i, j.index())])).collect();
        say!(stdout, "{pad} {row} {}", cells.join(" "));
    }
}

/// `trident ik`: joint positions that reach the target poses (default: the
/// problem's start poses); exit status 1 when the IK does not converge.
pub fn ik(
    stdout: &mut Output,
    p: &Problem,
    targets: &[String],
    seed: Option<&str>,
    json: bool,
) -> Result<ExitCode, Bad> {
    let m = &p.model;
    let targets: Vec<PoseTarget> = if targets.is_empty() {
        if p.start.poses.is_empty() {
            return Err(Bad(format!("{}: no --target given and the problem has no [start] poses", p.path.display())));
        }
        p.start.pose_targets()
    } else {
        targets
            .iter()
            .map(|t| {
                let (frame, pose) = parse_pose(m, "--target", t)?;
                Ok(PoseTarget { frame, pose })
            })
            .collect::<Result<_, Bad>>()?
    };
    let seed = match seed {
        Some(s) => parse_numbers("--q", s, Some(m.nq()))?,
        None => p.start.seed.clone().unwrap_or_else(|| vec![0.0; m.nq()]),
    };
    let sol = solve_pose(m, &targets, &seed, &IkSettings::default());
    if json {
        stdout.json(&json!({"q": sol.q, "status": sol.status.as_str(), "residual": finite_or_null(sol.residual),
                           "iterations": sol.iterations}));
    } else {
        say!(stdout, "status   {} after {} iterations", sol.status.as_str(), sol.iterations);
        say!(stdout, "residual {} (largest position m / orientation rad error)", number(sol.residual));
        say!(stdout, "q        {}", join(&sol.q));
    }
    Ok(if sol.status == IkStatus::Converged { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// `trident dyn`: the mass matrix, bias and gravity torques at (q, q̇).
pub fn dynamics(stdout: &mut Output, m: &Model, q: &[f64], qd: &[f64], json: bool) -> Result<ExitCode, Bad> {
    let n = m.nq();
    let mut data = DynData::new(m);
    let mut mass = DMatrix::zeros(n, n);
    let mut bias = vec![0.0; n];
    let mut gravity = vec![0.0; n];
    mass_matrix_into(m, &mut data, q, &mut mass);
    bias_into(m, &mut data, q, qd, &mut bias);
    gravity_into(m, &mut data, q, &mut gravity);
    let mut momentum = Momentum::new(m);
    momentum.update(m, data.kinematics());
    let com = center_of_mass(m, data.kinematics());
    if !mass.iter().chain(&bias).chain(&gravity).chain(momentum.matrix().iter()).all(|x| x.is_finite()) {
        return Err(Bad("q or qd is too large: the dynamics overflowed".into()));
    }
    if json {
        let rows: Vec<Vec<f64>> = (0..n).map(|i| mass.row(i).iter().copied().collect()).collect();
        let a = momentum.matrix();
        let momentum_rows: Vec<Vec<f64>> = (0..6).map(|i| a.row(i).iter().copied().collect()).collect();
        stdout.json(&json!({"mass_matrix": rows, "bias": bias, "gravity": gravity,
                            "momentum_matrix": momentum_rows, "center_of_mass": com.map(|c| [c.x, c.y, c.z]),
                            "mass": momentum.mass(),
                            "variables": variables_json(m), "followers": followers_json(m)}));
    } else {
        say!(stdout, "mass matrix (kg m^2, kg m, kg):");
        for i in 0..n {
            say!(stdout, "  {}", (0..n).map(|j| format!("{:>9.4}", mass[(i, j)])).collect::<Vec<_>>().join(" "));
        }
        say!(stdout, "bias    {}", join(&bias));
        say!(stdout, "gravity {}", join(&gravity));
        if let Some(c) = com {
            say!(stdout, "centre of mass {} m, of {} kg", join(c.as_slice()), momentum.mass());
        }
    }
    Ok(ExitCode::SUCCESS)
}
