//! Problem files: TOML read with serde, unknown fields refused, and every
//! error located by file, line and field.
//!
//! The robot is written as branches, the way the seed paper describes it: a
//! branch is a chain of joints, each mounted on the previous one, the first on
//! the branch's `parent` joint (or on the base). A joint may name another
//! `parent` to describe a general tree. Joint order in the file is joint order
//! in q. See `problems/trinal16.toml` for every key.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Matrix4, Vector3};
use serde::Deserialize;
use thiserror::Error;
use toml::Spanned;

use super::{FrameDef, FrameId, Inertia, JointDef, JointId, JointKind, Limits, Model, ModelBuilder, Screw};
use crate::math::{so3, Se3, Twist};

/// A problem file that could not be read, with its location.
#[derive(Debug, Error)]
pub enum ProblemError {
    #[error("{file}: cannot read: {source}")]
    Io { file: String, source: std::io::Error },
    #[error("{file}:{line}:{column}: {field}: {message}")]
    Invalid { file: String, line: usize, column: usize, field: String, message: String },
}

/// A loaded problem: the model and the start of the task.
#[derive(Clone, Debug)]
pub struct Problem {
    pub path: PathBuf,
    pub model: Model,
    /// The branches as the file gives them, with their joints.
    pub branches: Vec<Branch>,
    pub start: Start,
}

/// A named chain of joints, as written in the problem file.
#[derive(Clone, Debug, PartialEq)]
pub struct Branch {
    pub name: String,
    pub joints: Vec<JointId>,
}

/// Where a task starts: target poses of some frames (position IK reaches
/// them) and an optional seed configuration for that IK.
#[derive(Clone, Debug, Default)]
pub struct Start {
    pub seed: Option<Vec<f64>>,
    pub poses: Vec<(FrameId, Se3)>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ProblemSpec {
    robot: RobotSpec,
    start: Option<StartSpec>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotSpec {
    name: String,
    #[serde(default)]
    gravity: [f64; 3],
    branch: Vec<BranchSpec>,
    #[serde(default)]
    frame: Vec<Spanned<FrameSpec>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BranchSpec {
    name: String,
    parent: Option<String>,
    joint: Vec<Spanned<JointSpec>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JointSpec {
    name: String,
    kind: JointKind,
    parent: Option<String>,
    twist: Option<[f64; 6]>,
    axis: Option<[f64; 3]>,
    point: Option<[f64; 3]>,
    lower: f64,
    upper: f64,
    velocity: f64,
    acceleration: Option<f64>,
    #[serde(default)]
    mass: f64,
    #[serde(default)]
    com: [f64; 3],
    /// [ixx, iyy, izz, ixy, ixz, iyz] about the centre of mass.
    #[serde(default)]
    inertia: [f64; 6],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FrameSpec {
    name: String,
    joint: Option<String>,
    position: [f64; 3],
    /// Rows of the rotation; identity when absent.
    rotation: Option<[[f64; 3]; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StartSpec {
    seed: Option<Spanned<Vec<f64>>>,
    #[serde(default)]
    pose: BTreeMap<String, Spanned<[[f64; 4]; 4]>>,
}

/// Reads and validates a problem file.
pub fn load_problem(path: impl AsRef<Path>) -> Result<Problem, ProblemError> {
    let path = path.as_ref();
    let file = path.display().to_string();
    let src = std::fs::read_to_string(path).map_err(|source| ProblemError::Io { file: file.clone(), source })?;
    parse_problem(&src, path)
}

/// Parses and validates a problem file's text; `path` names it in errors.
pub fn parse_problem(src: &str, path: &Path) -> Result<Problem, ProblemError> {
    let at = Locator { file: path.display().to_string(), src };
    let spec: ProblemSpec = {
        let de = toml::Deserializer::parse(src).map_err(|e| at.toml(e, String::new()))?;
        serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            at.toml(e.into_inner(), field)
        })?
    };

    // Where each joint and frame was written, to place the builder's errors.
    let mut places: Vec<(String, String, Range<usize>)> = Vec::new();
    let mut builder = ModelBuilder::new(spec.robot.name.clone()).gravity(Vector3::from(spec.robot.gravity));
    let mut branches = Vec::new();
    for (b, branch) in spec.robot.branch.iter().enumerate() {
        let first = places.len();
        branches.push(Branch { name: branch.name.clone(), joints: (first..first + branch.joint.len()).collect() });
        let mut previous = branch.parent.clone();
        for (k, joint) in branch.joint.iter().enumerate() {
            let key = format!("robot.branch[{b}].joint[{k}]");
            let span = joint.span();
            let j = joint.get_ref();
            let def = joint_def(j, previous.clone())
                .map_err(|(field, message)| at.error(&span, format!("{key}.{field}"), message))?;
            places.push((j.name.clone(), key, span));
            previous = Some(j.name.clone());
            builder = builder.joint(def);
        }
    }
    for (k, frame) in spec.robot.frame.iter().enumerate() {
        let f = frame.get_ref();
        let key = format!("robot.frame[{k}]");
        let rotation = f.rotation.map(|r| Matrix3::from_fn(|i, j| r[i][j])).unwrap_or_else(Matrix3::identity);
        builder = builder.frame(FrameDef {
            name: f.name.clone(),
            joint: f.joint.clone(),
            pose0: Se3::new(rotation, Vector3::from(f.position)),
        });
        places.push((f.name.clone(), key, frame.span()));
    }
    let model = builder.build().map_err(|e| {
        let place = e.subject().and_then(|s| places.iter().find(|(name, _, _)| name == s));
        match place {
            Some((_, key, span)) => at.error(span, format!("{key}.{}", e.field()), e.to_string()),
            None => at.error(&(0..0), "robot".into(), e.to_string()),
        }
    })?;

    let mut start = Start::default();
    if let Some(s) = spec.start {
        if let Some(seed) = s.seed {
            let span = seed.span();
            let q = seed.into_inner();
            if q.len() != model.nq() {
                let msg = format!("has {} numbers; the model has {} joints", q.len(), model.nq());
                return Err(at.error(&span, "start.seed".into(), msg));
            }
            if !q.iter().all(|x| x.is_finite()) {
                return Err(at.error(&span, "start.seed".into(), "has a non-finite value".into()));
            }
            start.seed = Some(q);
        }
        for (name, pose) in &s.pose {
            let span = pose.span();
            let field = format!("start.pose.{name}");
            let frame = model.find_frame(name).map_err(|e| at.error(&span, field.clone(), e.to_string()))?;
            let m = pose.get_ref();
            let g = pose_from_rows(m).map_err(|msg| at.error(&span, field.clone(), msg))?;
            start.poses.push((frame, g));
        }
    }
    Ok(Problem { path: path.to_path_buf(), model, branches, start })
}

/// A homogeneous pose from its four rows, checked: a rotation block that is
/// orthonormal with determinant 1, a finite position, a bottom row 0 0 0 1.
pub fn pose_from_rows(m: &[[f64; 4]; 4]) -> Result<Se3, String> {
    let mat = Matrix4::from_fn(|i, j| m[i][j]);
    if !mat.iter().all(|x| x.is_finite()) {
        return Err("the pose has a non-finite value".into());
    }
    if (mat.row(3) - nalgebra::RowVector4::new(0.0, 0.0, 0.0, 1.0)).amax() > 1e-12 {
        return Err("the bottom row of a pose must be 0 0 0 1".into());
    }
    let g = Se3::from_matrix(&mat);
    if !so3::is_rotation(&g.rotation, 1e-6) {
        return Err("the rotation block is not orthonormal with determinant 1 (to 1e-6)".into());
    }
    Ok(g)
}

fn joint_def(j: &JointSpec, chained_parent: Option<String>) -> Result<JointDef, (&'static str, String)> {
    let screw = match (j.twist, j.axis) {
        (Some(t), None) => {
            if j.point.is_some() {
                return Err(("point", "give either `twist` or `axis` (+ `point`), not both".into()));
            }
            Screw::Twist(Twist::from_row_slice(&t))
        }
        (None, Some(axis)) => {
            let point = match (j.kind, j.point) {
                (JointKind::Revolute, Some(p)) => Vector3::from(p),
                (JointKind::Revolute, None) => return Err(("point", "a revolute `axis` needs a `point` on it".into())),
                (JointKind::Prismatic, None) => Vector3::zeros(),
                (JointKind::Prismatic, Some(_)) => {
                    return Err(("point", "a prismatic joint has only a direction; remove `point`".into()))
                }
            };
            Screw::Axis { axis: Vector3::from(axis), point }
        }
        (Some(_), Some(_)) => return Err(("axis", "give either `twist` or `axis`, not both".into())),
        (None, None) => return Err(("twist", "missing: give `twist` = [v, ω] or `axis` (+ `point`)".into())),
    };
    let i = j.inertia;
    Ok(JointDef {
        name: j.name.clone(),
        kind: j.kind,
        parent: j.parent.clone().or(chained_parent),
        screw,
        limits: Limits { lower: j.lower, upper: j.upper, velocity: j.velocity, acceleration: j.acceleration },
        inertia: Inertia {
            mass: j.mass,
            com: Vector3::from(j.com),
            rotational: Matrix3::new(i[0], i[3], i[4], i[3], i[1], i[5], i[4], i[5], i[2]),
        },
    })
}

struct Locator<'a> {
    file: String,
    src: &'a str,
}

impl Locator<'_> {
    fn line_col(&self, offset: usize) -> (usize, usize) {
        let before = &self.src[..offset.min(self.src.len())];
        let line = before.matches('\n').count() + 1;
        let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
        (line, column)
    }

    /// An error at `span`, or more precisely at the line where the field's
    /// own key is written, when it can be found: inside the span, or for a
    /// `[[table]]` (whose span is its header) in the lines up to the next header.
    fn error(&self, span: &Range<usize>, field: String, message: String) -> ProblemError {
        let key = field.rsplit('.').next().unwrap_or_default();
        let text = match self.src.get(span.clone()).unwrap_or_default() {
            header if header.starts_with('[') => {
                let body = &self.src[span.end..];
                let end = body.find("\n[").map_or(body.len(), |i| i + 1);
                &self.src[span.start..span.end + end]
            }
            inline => inline,
        };
        let mut offset = 0;
        let at_key = text.split_inclusive('\n').find_map(|line| {
            let here = offset;
            offset += line.len();
            let rest = line.trim_start().strip_prefix(key)?;
            rest.trim_start().starts_with('=').then(|| here + line.len() - line.trim_start().len())
        });
        let start = if key.is_empty() { span.start } else { span.start + at_key.unwrap_or(0) };
        let (line, column) = self.line_col(start);
        ProblemError::Invalid { file: self.file.clone(), line, column, field, message }
    }

    fn toml(&self, e: toml::de::Error, field: String) -> ProblemError {
        let span = e.span().unwrap_or(0..0);
        let field = if field.is_empty() || field == "." { "(document)".into() } else { field };
        self.error(&span, field, e.message().trim().to_string())
    }
}
