//! An MJCF robot in a problem: a `[robot]` table naming one (`mjcf`, with
//! `frames`, `gravity`, `velocity`, `collision`, `disable_collisions`), or
//! the file itself (`trident fk robot.xml`).

use std::ops::Range;
use std::path::Path;

use nalgebra::Vector3;

use super::{load_mjcf_with, MjcfError, MjcfOptions, MjcfRobot};
use crate::geometry::LinkPairs;
use crate::model::FrameId;
use crate::problem::collision::CollisionModel;
use crate::problem::{InputLimits, Locator, Problem, ProblemError, RobotBodies, RobotParts, RobotSpec};

/// An MJCF as a problem: its robot, no start, resolver, obstacles or scenario.
pub fn load_mjcf_problem(path: impl AsRef<Path>, options: &MjcfOptions) -> Result<Problem, ProblemError> {
    load_mjcf_problem_with(path, options, &InputLimits::default())
}

/// [`load_mjcf_problem`] within `limits`.
pub fn load_mjcf_problem_with(
    path: impl AsRef<Path>,
    options: &MjcfOptions,
    limits: &InputLimits,
) -> Result<Problem, ProblemError> {
    let path = path.as_ref();
    let robot = load_mjcf_with(path, options, limits).map_err(ProblemError::Mjcf)?;
    let tips = tips(&robot, options);
    let parts = bodies(robot.collision.clone(), &[]);
    Ok(parts.into_problem(path, robot.model, robot.branches, tips, robot.notes))
}

/// Every frame when `frames` chose them, else the sites, else the leaf bodies.
fn tips(robot: &MjcfRobot, options: &MjcfOptions) -> Vec<FrameId> {
    let model = &robot.model;
    match options.frames {
        Some(_) => model.frame_ids().collect(),
        None if !robot.sites.is_empty() => robot.sites.iter().filter_map(|s| model.frame_id(s)).collect(),
        None => robot
            .bodies
            .iter()
            .filter(|b| b.leaf && b.name != "world")
            .filter_map(|b| model.frame_id(&b.name))
            .collect(),
    }
}

/// The robot's collision bodies, every two paired but those it ignores and
/// those between the bodies `disabled` names.
fn bodies(mut c: CollisionModel, disabled: &[(String, String)]) -> RobotBodies {
    // A collision body is named after its MuJoCo body, or `body[k]`.
    let owner = |name: &str| name.split('[').next().unwrap_or(name).to_string();
    for (a, b) in disabled {
        for x in &c.bodies {
            for y in &c.bodies {
                if x.joint != y.joint && owner(&x.name) == *a && owner(&y.name) == *b {
                    c.ignored.push((x.name.clone(), y.name.clone()));
                }
            }
        }
    }
    // The skipped geoms' notes are the robot's already.
    RobotBodies { bodies: c.bodies, link_pairs: LinkPairs::AllLinks, ignored: c.ignored, notes: Vec::new() }
}

/// The robot of a `[robot]` table that names an MJCF.
pub(crate) fn mjcf_robot(
    at: &Locator<'_>,
    path: &Path,
    span: &Range<usize>,
    robot: RobotSpec,
    limits: &InputLimits,
) -> Result<RobotParts, ProblemError> {
    let mjcf = robot.mjcf.clone().expect("called for an MJCF robot");
    let written = [
        ("name", robot.name.is_some()),
        ("branch", !robot.branch.is_empty()),
        ("frame", !robot.frame.is_empty()),
        ("urdf", robot.urdf.is_some()),
        ("joint_order", robot.joint_order.is_some()),
        ("srdf", robot.srdf.is_some()),
        ("mimic", robot.mimic.is_some()),
        ("floating_base", robot.floating_base.is_some()),
    ];
    if let Some((key, _)) = written.iter().find(|(_, given)| *given) {
        let msg = match *key {
            "joint_order" => "an MJCF robot's joints are in MuJoCo's qpos order; remove `joint_order`".to_string(),
            "srdf" => {
                "an MJCF robot's pairs are filtered by its <contact><exclude> and `disable_collisions`; remove `srdf`"
                    .to_string()
            }
            "mimic" => "MJCF couplings (<equality>) are not read; remove `mimic`".to_string(),
            "floating_base" => "an MJCF robot's base floats by a free joint on its first body; remove \
                                `floating_base`"
                .to_string(),
            _ => format!("a [robot] with `mjcf` takes its name, joints and frames from the MJCF; remove `{key}`"),
        };
        return Err(at.error(span, format!("robot.{key}"), msg));
    }
    let file = path.parent().unwrap_or(Path::new(".")).join(mjcf);
    let options =
        MjcfOptions { frames: robot.frames, gravity: robot.gravity.map(Vector3::from), velocity: robot.velocity };
    let imported = load_mjcf_with(&file, &options, limits).map_err(|e| match e {
        MjcfError::Option { option, message, .. } => at.error(span, format!("robot.{option}"), message),
        other => at.error(span, "robot.mjcf".into(), other.to_string()),
    })?;
    let tips = tips(&imported, &options);
    let mut parts = if robot.collision == Some(false) {
        if robot.disable_collisions.is_some() {
            let msg = "`disable_collisions` filters collision pairs, and `collision = false` leaves none; remove one";
            return Err(at.error(span, "robot.disable_collisions".into(), msg.into()));
        }
        RobotBodies::default()
    } else {
        let names: Vec<&str> = imported.bodies.iter().map(|b| b.name.as_str()).collect();
        let mut disabled = Vec::new();
        for (k, [a, b]) in robot.disable_collisions.iter().flatten().enumerate() {
            if let Some(unknown) = [a, b].into_iter().find(|n| !names.contains(&n.as_str())) {
                let msg = format!("unknown body `{unknown}`; bodies are {}", names.join(", "));
                return Err(at.error(span, format!("robot.disable_collisions[{k}]"), msg));
            }
            disabled.push((a.clone(), b.clone()));
        }
        bodies(imported.collision.clone(), &disabled)
    };
    parts.notes = imported.notes;
    Ok((imported.model, imported.branches, parts, tips))
}
