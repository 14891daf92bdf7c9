//! `trident._trident`: the Python layer over trident-ik. It checks every
//! input (lengths, finiteness, names) before the core sees it, so that no
//! Python value reaches a panic, and holds per-resolver buffers so that a
//! step copies into them instead of allocating.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

use trident::dynamics::{bias_into, gravity_into, mass_matrix_into, DynData};
use trident::experiment::{default_variants, prepare, Sweep, SweepOptions};
use trident::geometry::Shape;
use trident::kinematics::{body_jacobian_into, manipulability, spatial_jacobian_into};
use trident::nalgebra::{DMatrix, Matrix3, Matrix6xX, Vector3};
use trident::problem::resolver::{
    FrameEntry, LevelEntry, ModeSpec, NullSpaceSpec, ObjectiveEntry, RelativeEntry, ResolverKind, ResolverSpec,
    ResolverTable, TaskEntry,
};
use trident::problem::{pose_from_rows, ProblemError};
use trident::resolve::qp::QpReport;
use trident::resolve::Failure;
use trident::{
    forward_kinematics, solve_pose, Body, FrameId, IkSettings, JointId, KinData, PoseTarget, Problem, QpResolver,
    QpSolver, Resolver, Se3, Shortfall, State, Status, Target, Twist, Unified, UrdfOptions, WristPartitioned,
};

create_exception!(_trident, TridentError, PyException, "Base class of every error trident raises.");
create_exception!(
    _trident,
    ProblemFileError,
    TridentError,
    "A problem file that cannot be read or is malformed; the message starts with file:line:col."
);
create_exception!(
    _trident,
    UrdfError,
    TridentError,
    "A URDF that cannot be imported, or an import option that does not fit it; the message names file and line."
);
create_exception!(
    _trident,
    InvalidArgument,
    TridentError,
    "A value from Python that trident refuses: a wrong length or shape, NaN or infinity, an unknown frame or joint."
);
create_exception!(
    _trident,
    ResolverError,
    TridentError,
    "A resolver that cannot be built as asked, or an operation its kind does not have (locking a joint of the unified resolver)."
);
create_exception!(_trident, RunError, TridentError, "A run or comparison that could not start or be written.");

fn invalid(msg: impl Into<String>) -> PyErr {
    InvalidArgument::new_err(msg.into())
}

fn problem_error(e: ProblemError) -> PyErr {
    match e {
        ProblemError::Urdf(u) => UrdfError::new_err(u.to_string()),
        other => ProblemFileError::new_err(other.to_string()),
    }
}

// --- reading numbers from Python ------------------------------------------------------------

/// Copies a 1-D sequence of `out.len()` finite numbers into `out`: a float64
/// array without a copy of its own, anything else through the sequence protocol.
fn read_into(obj: &Bound<'_, PyAny>, what: &str, out: &mut [f64]) -> PyResult<()> {
    let n = out.len();
    if let Ok(a) = obj.extract::<PyReadonlyArray1<'_, f64>>() {
        if a.len() != n {
            return Err(invalid(format!("{what} has {} values; expected {n}", a.len())));
        }
        match a.as_slice() {
            Ok(s) => out.copy_from_slice(s),
            Err(_) => out.iter_mut().zip(a.as_array().iter()).for_each(|(o, x)| *o = *x),
        }
    } else {
        let v: Vec<f64> =
            obj.extract().map_err(|_| invalid(format!("{what} must be a 1-D sequence of {n} numbers")))?;
        if v.len() != n {
            return Err(invalid(format!("{what} has {} values; expected {n}", v.len())));
        }
        out.copy_from_slice(&v);
    }
    if let Some((i, x)) = out.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(invalid(format!("{what}[{i}] is {x}; every value must be finite")));
    }
    Ok(())
}

fn read_vec(obj: &Bound<'_, PyAny>, what: &str, n: usize) -> PyResult<Vec<f64>> {
    let mut v = vec![0.0; n];
    read_into(obj, what, &mut v)?;
    Ok(v)
}

/// A 4×4 homogeneous pose, checked as problem files check theirs.
fn read_pose(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Se3> {
    let mut rows = [[0.0; 4]; 4];
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, f64>>() {
        if a.shape() != [4, 4] {
            return Err(invalid(format!("{what} must be a 4x4 matrix, got shape {:?}", a.shape())));
        }
        let v = a.as_array();
        for (i, row) in rows.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = v[(i, j)];
            }
        }
    } else {
        let v: Vec<Vec<f64>> = obj.extract().map_err(|_| invalid(format!("{what} must be a 4x4 matrix of numbers")))?;
        if v.len() != 4 || v.iter().any(|r| r.len() != 4) {
            return Err(invalid(format!("{what} must be a 4x4 matrix")));
        }
        for (row, r) in rows.iter_mut().zip(&v) {
            row.copy_from_slice(r);
        }
    }
    pose_from_rows(&rows).map_err(|e| invalid(format!("{what}: {e}")))
}

fn read_vector3(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vector3<f64>> {
    let v = read_vec(obj, what, 3)?;
    Ok(Vector3::new(v[0], v[1], v[2]))
}

/// A `floating_base` dict: speeds and the body added to the root link.
fn read_floating_base(d: &Bound<'_, PyDict>) -> PyResult<trident::FloatingOptions> {
    let mut out = trident::FloatingOptions::default();
    for (key, value) in d.iter() {
        let key: String = key.extract()?;
        match key.as_str() {
            "linear" => out.linear = value.extract()?,
            "angular" => out.angular = value.extract()?,
            "mass" => out.body.mass = value.extract()?,
            "com" => out.body.com = read_vector3(&value, "floating_base com")?,
            "inertia" => {
                let i = read_vec(&value, "floating_base inertia", 6)?;
                out.body.rotational = trident::Inertia::tensor(i.try_into().expect("`read_vec` read six"));
            }
            other => {
                let message =
                    format!("floating_base has no key {other:?}; its keys are linear, angular, mass, com, inertia");
                return Err(invalid(message));
            }
        }
    }
    Ok(out)
}

fn positive(x: f64, what: &str) -> PyResult<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(invalid(format!("{what} must be finite and positive, got {x}")))
    }
}

fn pose_array<'py>(py: Python<'py>, g: &Se3) -> Bound<'py, PyArray2<f64>> {
    let m = g.to_matrix();
    Array2::from_shape_fn((4, 4), |(i, j)| m[(i, j)]).into_pyarray(py)
}

fn matrix_array<'py>(py: Python<'py>, m: &Matrix6xX<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((6, m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

// --- models ----------------------------------------------------------------------------------

/// A robot: its joint tree, limits and frames, with what its problem file
/// adds (the start poses and seed, the `[resolver]`, link capsules and
/// obstacles, the scenario). Load with `Model.from_problem` or
/// `Model.from_urdf`. Every method takes q as a float64 array (or a
/// sequence) of `nq` finite values and returns new numpy arrays.
#[pyclass(module = "trident._trident")]
struct Model {
    problem: Arc<Problem>,
    kin: KinData,
    dynamics: DynData,
    q: Vec<f64>,
    qd: Vec<f64>,
    jacobian: Matrix6xX<f64>,
}

impl Model {
    fn of(problem: Problem) -> Self {
        let m = &problem.model;
        let (kin, dynamics, n) = (KinData::new(m), DynData::new(m), m.nq());
        Self {
            kin,
            dynamics,
            q: vec![0.0; n],
            qd: vec![0.0; n],
            jacobian: Matrix6xX::zeros(n),
            problem: Arc::new(problem),
        }
    }

    fn model(&self) -> &trident::Model {
        &self.problem.model
    }

    fn frame(&self, name: &str) -> PyResult<FrameId> {
        self.model().find_frame(name).map_err(|e| invalid(e.to_string()))
    }

    /// Reads q into the buffer and runs forward kinematics.
    fn at(&mut self, q: &Bound<'_, PyAny>) -> PyResult<()> {
        read_into(q, "q", &mut self.q)?;
        forward_kinematics(&self.problem.model, &mut self.kin, &self.q);
        Ok(())
    }
}

fn joint_id(model: &trident::Model, name: &str) -> PyResult<JointId> {
    model.joint_id(name).ok_or_else(|| {
        let known: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
        invalid(format!("no joint `{name}`; joints are {}", known.join(", ")))
    })
}

#[pymethods]
impl Model {
    /// Model.from_problem(path) -> Model
    ///
    /// Loads a problem file (TOML, or its robot from a URDF it names). A
    /// malformed file raises ProblemFileError naming file:line:col.
    #[staticmethod]
    fn from_problem(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let p = py.detach(|| trident::load_problem(&path)).map_err(problem_error)?;
        Ok(Self::of(p))
    }

    /// Model.from_urdf(path, joint_order=None, frames=None, gravity=None) -> Model
    ///
    /// Imports a URDF: `joint_order` the moving joints in q order (default
    /// depth first), `frames` the links kept as frames (default every link),
    /// `gravity` in the root link's frame (default zero), `mimic` what
    /// `<mimic>` does: "coupled" (default; a follower has no coordinate of
    /// its own) or "independent", `floating_base` a dict to let the root
    /// link float, as a problem file's `floating_base`: "linear" and
    /// "angular" speed limits (default 1), a body added to the root link,
    /// "mass", "com", "inertia" ([ixx, iyy, izz, ixy, ixz, iyz]; default
    /// none). Raises UrdfError.
    #[staticmethod]
    #[pyo3(signature = (path, joint_order=None, frames=None, gravity=None, mimic=None, floating_base=None))]
    fn from_urdf(
        py: Python<'_>,
        path: PathBuf,
        joint_order: Option<Vec<String>>,
        frames: Option<Vec<String>>,
        gravity: Option<&Bound<'_, PyAny>>,
        mimic: Option<&str>,
        floating_base: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let gravity = match gravity {
            Some(g) => read_vector3(g, "gravity")?,
            None => Vector3::zeros(),
        };
        let mimic = match mimic {
            None | Some("coupled") => trident::MimicMode::Coupled,
            Some("independent") => trident::MimicMode::Independent,
            Some(other) => {
                let message = format!("mimic must be \"coupled\" or \"independent\", got {other:?}");
                return Err(pyo3::exceptions::PyValueError::new_err(message));
            }
        };
        let floating_base = floating_base.map(read_floating_base).transpose()?;
        let options = UrdfOptions { joint_order, frames, gravity, mimic, floating_base };
        let p = py.detach(|| trident::load_urdf_problem(&path, &options)).map_err(problem_error)?;
        Ok(Self::of(p))
    }

    /// The robot's name.
    #[getter]
    fn name(&self) -> String {
        self.model().name().to_string()
    }

    /// The file the model was loaded from.
    #[getter]
    fn path(&self) -> PathBuf {
        self.problem.path.clone()
    }

    /// The number of joints, the length of q.
    #[getter]
    fn nq(&self) -> usize {
        self.model().nq()
    }

    /// The joints' names in q order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model().joints().iter().map(|j| j.name.clone()).collect()
    }

    /// The joints' kinds in q order: "revolute" or "prismatic".
    #[getter]
    fn joint_kinds(&self) -> Vec<&'static str> {
        self.model()
            .joints()
            .iter()
            .map(|j| match j.kind {
                trident::JointKind::Revolute => "revolute",
                trident::JointKind::Prismatic => "prismatic",
            })
            .collect()
    }

    /// Every frame's name.
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.model().frame_names().into_iter().map(String::from).collect()
    }

    /// The frames reports show by default (the CLI's `fk` without --frame).
    #[getter]
    fn tips(&self) -> Vec<String> {
        self.problem.tips.iter().map(|&f| self.model().frame(f).name.clone()).collect()
    }

    /// Lower position limits (rad or m; may be -inf), in q order.
    #[getter]
    fn lower<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.model().joints().iter().map(|j| j.limits.lower))
    }

    /// Upper position limits (rad or m; may be +inf), in q order.
    #[getter]
    fn upper<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.model().joints().iter().map(|j| j.limits.upper))
    }

    /// Velocity limits, bounds on |q̇| (rad/s or m/s).
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.model().joints().iter().map(|j| j.limits.velocity))
    }

    /// Acceleration limits, bounds on |q̈|; inf where a joint has none.
    #[getter]
    fn acceleration<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.model().joints().iter().map(|j| j.limits.acceleration.unwrap_or(f64::INFINITY)))
    }

    /// The problem file's start.seed, or None.
    #[getter]
    fn seed<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.problem.start.seed.as_deref().map(|s| PyArray1::from_slice(py, s))
    }

    /// The problem file's start poses: {frame: 4x4 pose}.
    #[getter]
    fn start_poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (f, g) in &self.problem.start.poses {
            d.set_item(&self.model().frame(*f).name, pose_array(py, g))?;
        }
        Ok(d)
    }

    /// fk(q, frame=None) -> 4x4 array, or {frame: 4x4} of every frame.
    ///
    /// World pose of a frame (rotation and translation, row-major), at any
    /// finite q (limits are not checked).
    #[pyo3(signature = (q, frame=None))]
    fn fk<'py>(&mut self, py: Python<'py>, q: &Bound<'py, PyAny>, frame: Option<&str>) -> PyResult<Bound<'py, PyAny>> {
        let f = frame.map(|f| self.frame(f)).transpose()?;
        self.at(q)?;
        match f {
            Some(f) => Ok(pose_array(py, self.kin.frame_pose(f)).into_any()),
            None => {
                let d = PyDict::new(py);
                for (i, fr) in self.model().frame_ids().zip(self.model().frames()) {
                    d.set_item(&fr.name, pose_array(py, self.kin.frame_pose(i)))?;
                }
                Ok(d.into_any())
            }
        }
    }

    /// spatial_jacobian(q, frame) -> 6 x nq array
    ///
    /// Rows (v_x, v_y, v_z, ω_x, ω_y, ω_z) of the spatial twist ġ g⁻¹ per
    /// unit q̇; the columns of joints not on the frame's path are zero.
    fn spatial_jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.frame(frame)?;
        self.at(q)?;
        spatial_jacobian_into(&self.problem.model, &self.kin, f, &mut self.jacobian);
        Ok(matrix_array(py, &self.jacobian))
    }

    /// body_jacobian(q, frame) -> 6 x nq array: the body twist g⁻¹ ġ per unit q̇.
    fn body_jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.frame(frame)?;
        self.at(q)?;
        body_jacobian_into(&self.problem.model, &self.kin, f, &mut self.jacobian);
        Ok(matrix_array(py, &self.jacobian))
    }

    /// manipulability(q, frame) -> float: sqrt(det(J Jᵀ)) of the frame's
    /// spatial Jacobian.
    fn manipulability(&mut self, q: &Bound<'_, PyAny>, frame: &str) -> PyResult<f64> {
        let f = self.frame(frame)?;
        self.at(q)?;
        Ok(manipulability(&self.problem.model, &self.kin, f))
    }

    /// mass_matrix(q) -> nq x nq array M(q), by the composite-rigid-body algorithm.
    fn mass_matrix<'py>(&mut self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        read_into(q, "q", &mut self.q)?;
        let n = self.q.len();
        let mut m = DMatrix::zeros(n, n);
        mass_matrix_into(&self.problem.model, &mut self.dynamics, &self.q, &mut m);
        Ok(Array2::from_shape_fn((n, n), |(i, j)| m[(i, j)]).into_pyarray(py))
    }

    /// bias(q, qd) -> array: C(q, q̇) q̇ + g(q), by recursive Newton–Euler.
    fn bias<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        read_into(q, "q", &mut self.q)?;
        read_into(qd, "qd", &mut self.qd)?;
        let mut out = vec![0.0; self.q.len()];
        bias_into(&self.problem.model, &mut self.dynamics, &self.q, &self.qd, &mut out);
        Ok(out.into_pyarray(py))
    }

    /// gravity(q) -> array: the joint torques g(q) that hold the robot still.
    fn gravity<'py>(&mut self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        read_into(q, "q", &mut self.q)?;
        let mut out = vec![0.0; self.q.len()];
        gravity_into(&self.problem.model, &mut self.dynamics, &self.q, &mut out);
        Ok(out.into_pyarray(py))
    }

    /// solve_pose(targets, seed=None, max_iterations=500, tolerance=1e-10) -> IkResult
    ///
    /// Position IK: q within the joint limits putting each frame at its
    /// pose, `targets` a {frame: 4x4 pose} dict (default: the problem's
    /// start poses), from `seed` (default: the problem's seed, else zero).
    #[pyo3(signature = (targets=None, seed=None, max_iterations=None, tolerance=None))]
    fn solve_pose(
        &self,
        py: Python<'_>,
        targets: Option<&Bound<'_, PyDict>>,
        seed: Option<&Bound<'_, PyAny>>,
        max_iterations: Option<usize>,
        tolerance: Option<f64>,
    ) -> PyResult<IkResult> {
        let m = self.model();
        let poses = match targets {
            Some(d) => {
                let mut poses = Vec::with_capacity(d.len());
                for (k, v) in d.iter() {
                    let name: String = k.extract().map_err(|_| invalid("a target's key must be a frame name"))?;
                    let frame = self.frame(&name)?;
                    poses.push(PoseTarget { frame, pose: read_pose(&v, &format!("target of {name}"))? });
                }
                poses
            }
            None => self.problem.start.pose_targets(),
        };
        if poses.is_empty() {
            return Err(invalid("solve_pose needs at least one target pose"));
        }
        let seed = match seed {
            Some(s) => read_vec(s, "seed", m.nq())?,
            None => self.problem.start.seed.clone().unwrap_or_else(|| vec![0.0; m.nq()]),
        };
        let mut settings = IkSettings::default();
        if let Some(k) = max_iterations {
            if k == 0 {
                return Err(invalid("max_iterations must be at least 1"));
            }
            settings.max_iterations = k;
        }
        if let Some(t) = tolerance {
            settings.tolerance = positive(t, "tolerance")?;
        }
        let problem = Arc::clone(&self.problem);
        let s = py.detach(move || solve_pose(&problem.model, &poses, &seed, &settings));
        Ok(IkResult { q: s.q, status: s.status.as_str(), residual: s.residual, iterations: s.iterations })
    }

    fn __repr__(&self) -> String {
        let m = self.model();
        format!("<trident.Model {} ({} joints, frames {})>", m.name(), m.nq(), m.frame_names().join(", "))
    }
}

/// The answer of Model.solve_pose: q, status ("converged", "stalled" or
/// "max_iterations"), the residual (largest position m / orientation rad
/// error) and the iterations spent.
#[pyclass(module = "trident._trident", frozen, get_all)]
struct IkResult {
    q: Vec<f64>,
    status: &'static str,
    residual: f64,
    iterations: usize,
}

#[pymethods]
impl IkResult {
    /// True when every target is met within the tolerance.
    #[getter]
    fn converged(&self) -> bool {
        self.status == "converged"
    }

    fn __repr__(&self) -> String {
        format!("IkResult(status={:?}, residual={:.3e}, iterations={})", self.status, self.residual, self.iterations)
    }
}

// --- resolvers -------------------------------------------------------------------------------

enum Engine {
    Unified(Unified),
    Wrist(WristPartitioned),
    Qp(Box<QpResolver>),
}

/// The core's resolvers hold only numbers and buffers (their tasks are the
/// core's own task types: the binding builds no other), but `dyn Task` has
/// no `Send` bound, so the compiler cannot see it.
struct Owned(Engine);
// SAFETY: see above; and a pyclass is only ever borrowed by one thread at a
// time (pyo3's borrow flag), including while a step runs without the GIL.
unsafe impl Send for Owned {}
unsafe impl Sync for Owned {}

impl Owned {
    fn resolver(&mut self) -> &mut dyn Resolver {
        match &mut self.0 {
            Engine::Unified(r) => r,
            Engine::Wrist(r) => r,
            Engine::Qp(r) => r.as_mut(),
        }
    }
}

fn build_engine(
    problem: &Problem,
    spec: &ResolverSpec,
    frames: &[FrameId],
    world: &trident::World,
) -> PyResult<Engine> {
    let m = &problem.model;
    spec.check(m).map_err(|e| ResolverError::new_err(e.to_string()))?;
    let need_frames = || {
        if frames.is_empty() {
            Err(invalid(format!("the {} resolver needs the frames it tracks", spec.kind().as_str())))
        } else {
            Ok(())
        }
    };
    Ok(match spec {
        ResolverSpec::Unified(s) => {
            need_frames()?;
            Engine::Unified(Unified::new(m, frames, *s))
        }
        ResolverSpec::Wrist(s) => {
            need_frames()?;
            Engine::Wrist(WristPartitioned::new(m, frames, *s).map_err(|e| ResolverError::new_err(e.to_string()))?)
        }
        ResolverSpec::Qp(s) => {
            if s.levels.is_empty() {
                need_frames()?;
            }
            let qp = s.build(m, frames, world).map_err(|e| ResolverError::new_err(e.to_string()))?;
            Engine::Qp(Box::new(qp))
        }
    })
}

/// Two float64 arrays, as `bounds` returns them.
type ArrayPair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// The three members of the Python enum `trident.Status`, fetched once.
struct StatusMembers {
    solved: Py<PyAny>,
    degraded: Py<PyAny>,
    failed: Py<PyAny>,
}

impl StatusMembers {
    fn get(py: Python<'_>) -> PyResult<Self> {
        let e = py.import("trident")?.getattr("Status")?;
        Ok(Self {
            solved: e.getattr("SOLVED")?.unbind(),
            degraded: e.getattr("DEGRADED")?.unbind(),
            failed: e.getattr("FAILED")?.unbind(),
        })
    }

    fn of(&self, py: Python<'_>, s: &Status) -> Py<PyAny> {
        match s {
            Status::Solved => self.solved.clone_ref(py),
            Status::Degraded { .. } => self.degraded.clone_ref(py),
            Status::Failed(_) => self.failed.clone_ref(py),
        }
    }
}

/// One control step's joint velocities from frame targets. Build one of
/// its kinds (`UnifiedResolver`, `WristResolver`, `QpResolver`) or
/// `Resolver.from_problem(model)`, then call `step` every control period.
#[pyclass(module = "trident._trident", subclass, name = "Resolver")]
struct PyResolverBase {
    problem: Arc<Problem>,
    engine: Owned,
    kind: ResolverKind,
    /// The frames this resolver takes targets for, by name.
    frames: HashMap<String, FrameId>,
    state: State,
    targets: Vec<Target>,
    status: StatusMembers,
    /// The QP's levels' task names, fixed once it is built.
    level_names: Option<Arc<Vec<Vec<String>>>>,
}

impl PyResolverBase {
    fn new(py: Python<'_>, problem: Arc<Problem>, engine: Engine, kind: ResolverKind) -> PyResult<Self> {
        let m = &problem.model;
        let ids: Vec<FrameId> = match &engine {
            Engine::Qp(qp) => qp.frames().to_vec(),
            Engine::Unified(_) | Engine::Wrist(_) => Vec::new(),
        };
        let frames = ids.iter().map(|&f| (m.frame(f).name.clone(), f)).collect();
        let level_names = match &engine {
            Engine::Qp(qp) => Some(Arc::new(qp.level_names())),
            _ => None,
        };
        let n = m.nq();
        Ok(Self {
            level_names,
            engine: Owned(engine),
            kind,
            frames,
            state: State { q: vec![0.0; n], qd: vec![0.0; n] },
            targets: Vec::new(),
            status: StatusMembers::get(py)?,
            problem,
        })
    }

    fn with_frames(mut self, frames: &[FrameId]) -> Self {
        let m = &self.problem.model;
        self.frames.extend(frames.iter().map(|&f| (m.frame(f).name.clone(), f)));
        self
    }

    fn qp(&mut self, what: &'static str) -> PyResult<&mut QpResolver> {
        match &mut self.engine.0 {
            Engine::Qp(qp) => Ok(qp.as_mut()),
            _ => Err(ResolverError::new_err(format!(
                "the {} resolver cannot {what}; the QP resolver can",
                self.kind.as_str()
            ))),
        }
    }

    fn joint(&self, name: &str) -> PyResult<JointId> {
        joint_id(&self.problem.model, name)
    }

    /// One target from a dict entry: a 4x4 pose, or a `Target`.
    fn read_target(&self, name: &Bound<'_, PyAny>, value: &Bound<'_, PyAny>) -> PyResult<Target> {
        let name = name.cast::<PyString>().map_err(|_| invalid("a target's key must be a frame name"))?;
        let name = name.to_str()?;
        let frame = match self.frames.get(name) {
            Some(&f) => f,
            None => {
                let m = &self.problem.model;
                let f = m.find_frame(name).map_err(|e| invalid(e.to_string()))?;
                let mut tracked: Vec<&str> = self.frames.keys().map(String::as_str).collect();
                tracked.sort_unstable();
                return Err(invalid(format!(
                    "frame `{}` is not a task of this resolver; it tracks {}",
                    m.frame(f).name,
                    tracked.join(", ")
                )));
            }
        };
        if let Ok(t) = value.cast::<PyTarget>() {
            let t = t.get();
            return Ok(Target { frame, twist: t.twist, pose: t.pose });
        }
        Ok(Target { frame, twist: Twist::zeros(), pose: Some(read_pose(value, &format!("target of {name}"))?) })
    }
}

#[pymethods]
impl PyResolverBase {
    /// Resolver.from_problem(model, frames=None) -> Resolver
    ///
    /// The resolver of the problem file's `[resolver]` table (without one:
    /// the QP tracking its frames, as `trident run` does), with the file's
    /// capsules and obstacles. `frames` the tracked frames; default: the
    /// frames its QP levels name, else the scenario's.
    #[staticmethod]
    #[pyo3(signature = (model, frames=None))]
    fn from_problem(py: Python<'_>, model: &Model, frames: Option<Vec<String>>) -> PyResult<Self> {
        let p = Arc::clone(&model.problem);
        let spec = p.resolver.clone().unwrap_or_else(|| ResolverSpec::of_kind(ResolverKind::Qp));
        let ids: Vec<FrameId> = match frames {
            Some(f) => f.iter().map(|n| model.frame(n)).collect::<PyResult<_>>()?,
            None => match (&p.scenario, spec.as_qp()) {
                (_, Some(qp)) if !qp.levels.is_empty() => Vec::new(),
                (Some(s), _) => s.trajectories.iter().map(|&(f, _)| f).collect(),
                (None, _) => Vec::new(),
            },
        };
        let engine = build_engine(&p, &spec, &ids, &p.world)?;
        Ok(Self::new(py, Arc::clone(&p), engine, spec.kind())?.with_frames(&ids))
    }

    /// "unified", "wrist" or "qp".
    #[getter]
    fn kind(&self) -> &'static str {
        self.kind.as_str()
    }

    /// The frames this resolver takes targets for.
    #[getter]
    fn frames(&self) -> Vec<String> {
        let mut f: Vec<(FrameId, String)> = self.frames.iter().map(|(n, &i)| (i, n.clone())).collect();
        f.sort_unstable();
        f.into_iter().map(|(_, n)| n).collect()
    }

    /// step(q, qd_prev, targets, dt) -> (qd, StepResult)
    ///
    /// One control step: the joint velocities qd for the next dt seconds
    /// from configuration q, the previous step's velocities qd_prev (the
    /// QP's acceleration bounds and torque objective start from them), and
    /// `targets`, a dict {frame: pose} of 4x4 poses to reach at the end of
    /// the step, or {frame: Target(pose, twist)} with a feed-forward
    /// spatial twist (v, ω). The pose feedback is V = V_d + K log(g_d g⁻¹).
    /// The GIL is released while the step runs. Bad input raises
    /// InvalidArgument before the step; a step that cannot be solved says
    /// so in its status (qd is then zero).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd_prev: &Bound<'py, PyAny>,
        targets: &Bound<'py, PyDict>,
        dt: f64,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, StepResult)> {
        positive(dt, "dt")?;
        read_into(q, "q", &mut self.state.q)?;
        read_into(qd_prev, "qd_prev", &mut self.state.qd)?;
        let mut targets_buf = std::mem::take(&mut self.targets);
        targets_buf.clear();
        for (k, v) in targets.iter() {
            match self.read_target(&k, &v) {
                Ok(t) => targets_buf.push(t),
                Err(e) => {
                    self.targets = targets_buf;
                    return Err(e);
                }
            }
        }
        self.targets = targets_buf;
        if self.targets.is_empty() {
            return Err(invalid("targets is empty; give at least one frame's target"));
        }
        let (problem, engine, state, targets) = (&self.problem, &mut self.engine, &self.state, &self.targets);
        // The answer stays in the resolver's buffer; only the numpy array and
        // the QP's report (a few small vectors) are new each step.
        let result = py.detach(|| engine.resolver().step(&problem.model, state, targets, dt));
        let qd = PyArray1::from_slice(py, &result.qd);
        let (status, residual, info) = (result.status, result.residual, result.info);
        let report = match (&self.engine.0, &self.level_names) {
            (Engine::Qp(qp), Some(names)) => Some(Box::new(Report::of(qp, Arc::clone(names)))),
            _ => None,
        };
        let out = StepResult {
            status: self.status.of(py, &status),
            raw: status,
            residual,
            iterations: info.iterations,
            clarabel: info.clarabel,
            qd: qd.clone().unbind(),
            problem: Arc::clone(&self.problem),
            report,
        };
        Ok((qd, out))
    }

    /// lock(joint): hold the joint still (θ̇ = 0), as after a brake. QP only.
    fn lock(&mut self, joint: &str) -> PyResult<()> {
        let j = self.joint(joint)?;
        self.qp("lock a joint")?.lock(j);
        Ok(())
    }

    /// unlock(joint): undo lock.
    fn unlock(&mut self, joint: &str) -> PyResult<()> {
        let j = self.joint(joint)?;
        self.qp("unlock a joint")?.unlock(j);
        Ok(())
    }

    /// release(joint, damping=0.0): the joint's actuator goes limp; it
    /// swings with the dynamics (viscous damping in N·m·s/rad) and the
    /// other joints serve the tasks knowing how it moves. QP only.
    #[pyo3(signature = (joint, damping=0.0))]
    fn release(&mut self, joint: &str, damping: f64) -> PyResult<()> {
        let j = self.joint(joint)?;
        if !(damping.is_finite() && damping >= 0.0) {
            return Err(invalid(format!("damping must be finite and non-negative, got {damping}")));
        }
        let problem = Arc::clone(&self.problem);
        self.qp("let a joint swing freely")?
            .release(&problem.model, j, damping)
            .map_err(|e| ResolverError::new_err(e.to_string()))
    }

    /// The locked joints' names (QP only).
    #[getter]
    fn locked(&mut self) -> PyResult<Vec<String>> {
        let problem = Arc::clone(&self.problem);
        let qp = self.qp("lock joints")?;
        Ok(qp
            .locked()
            .iter()
            .zip(problem.model.joint_ids())
            .filter(|(&l, _)| l)
            .map(|(_, j)| problem.model.joint(j).name.clone())
            .collect())
    }

    /// Each level's task names, highest priority first (QP only).
    #[getter]
    fn levels(&mut self) -> PyResult<Vec<Vec<String>>> {
        Ok(self.qp("rank tasks in levels")?.level_names())
    }

    /// The joint box (lower, upper) of the last step: the velocity,
    /// position-after-integration and acceleration bounds together (QP only).
    fn bounds<'py>(&mut self, py: Python<'py>) -> PyResult<ArrayPair<'py>> {
        let (lo, hi) = self.qp("report a joint box")?.bounds();
        Ok((PyArray1::from_slice(py, lo), PyArray1::from_slice(py, hi)))
    }

    fn __repr__(&self) -> String {
        format!("<trident resolver {} tracking {}>", self.kind.as_str(), self.frames().join(", "))
    }
}

fn frames_of(model: &Model, frames: Vec<String>) -> PyResult<Vec<FrameId>> {
    if frames.is_empty() {
        return Err(invalid("frames is empty; give the frames the resolver tracks"));
    }
    let ids: Vec<FrameId> = frames.iter().map(|n| model.frame(n)).collect::<PyResult<_>>()?;
    for (k, f) in ids.iter().enumerate() {
        if ids[..k].contains(f) {
            return Err(invalid(format!("frame `{}` is given twice", frames[k])));
        }
    }
    Ok(ids)
}

fn null_space_spec(kind: Option<&str>, gain: f64) -> PyResult<Option<NullSpaceSpec>> {
    Ok(match kind {
        None | Some("zero") => None,
        Some("joint_centering") => Some(NullSpaceSpec::JointCentering { gain: positive(gain, "null_space_gain")? }),
        Some("manipulability") => Some(NullSpaceSpec::Manipulability { gain: positive(gain, "null_space_gain")? }),
        Some(other) => {
            return Err(invalid(format!(
                "unknown null_space `{other}`; it is one of zero, joint_centering, manipulability"
            )))
        }
    })
}

fn pinv_resolver(
    py: Python<'_>,
    kind: ResolverKind,
    model: &Model,
    frames: Vec<String>,
    options: (Option<f64>, Option<f64>, Option<f64>, Option<&str>, f64),
) -> PyResult<PyResolverBase> {
    let (gain, rcond, damping, null_space, null_space_gain) = options;
    let ids = frames_of(model, frames)?;
    let mut spec = ResolverTable::of_kind(kind);
    spec.gain = gain;
    spec.rcond = rcond;
    if let Some(d) = damping {
        if !(d.is_finite() && d >= 0.0) {
            return Err(invalid(format!("damping must be finite and non-negative, got {d}")));
        }
        spec.damping = Some(d);
    }
    spec.null_space = null_space_spec(null_space, null_space_gain)?;
    let spec = ResolverSpec::try_from(spec).map_err(|e| ResolverError::new_err(e.to_string()))?;
    let engine = build_engine(&model.problem, &spec, &ids, &model.problem.world)?;
    Ok(PyResolverBase::new(py, Arc::clone(&model.problem), engine, kind)?.with_frames(&ids))
}

/// The paper's unified pseudo-inverse (Eq. 7): θ̇ = J⁺ V_ref over the
/// stacked Jacobian of `frames`, plus a null-space term (`null_space`
/// "joint_centering" or "manipulability", with its gain). `gain` is the
/// pose feedback K (1/s, default 10), `damping` the pseudo-inverse's
/// (default 0). No hard limits.
#[pyclass(module = "trident._trident", extends = PyResolverBase)]
struct UnifiedResolver;

#[pymethods]
impl UnifiedResolver {
    #[new]
    #[pyo3(signature = (model, frames, *, gain=None, rcond=None, damping=None, null_space=None, null_space_gain=1.0))]
    #[allow(clippy::too_many_arguments)] // the Python keyword arguments
    fn new(
        py: Python<'_>,
        model: &Model,
        frames: Vec<String>,
        gain: Option<f64>,
        rcond: Option<f64>,
        damping: Option<f64>,
        null_space: Option<&str>,
        null_space_gain: f64,
    ) -> PyResult<(Self, PyResolverBase)> {
        let base = pinv_resolver(
            py,
            ResolverKind::Unified,
            model,
            frames,
            (gain, rcond, damping, null_space, null_space_gain),
        )?;
        Ok((UnifiedResolver, base))
    }
}

/// The paper's simplified wrist-partitioned method (Eqs. 8–15): each
/// frame's wrist centre by the pseudo-inverse of the arm, the orientation
/// by its spherical wrist in closed form. Every target needs a pose.
#[pyclass(module = "trident._trident", extends = PyResolverBase)]
struct WristResolver;

#[pymethods]
impl WristResolver {
    #[new]
    #[pyo3(signature = (model, frames, *, gain=None, rcond=None, damping=None, null_space=None, null_space_gain=1.0))]
    #[allow(clippy::too_many_arguments)] // the Python keyword arguments
    fn new(
        py: Python<'_>,
        model: &Model,
        frames: Vec<String>,
        gain: Option<f64>,
        rcond: Option<f64>,
        damping: Option<f64>,
        null_space: Option<&str>,
        null_space_gain: f64,
    ) -> PyResult<(Self, PyResolverBase)> {
        let base =
            pinv_resolver(py, ResolverKind::Wrist, model, frames, (gain, rcond, damping, null_space, null_space_gain))?;
        Ok((WristResolver, base))
    }
}

// --- the QP's levels from Python --------------------------------------------------------------

fn get_opt<'py, T: for<'a> FromPyObject<'a, 'py>>(
    d: &Bound<'py, PyDict>,
    key: &str,
    what: &str,
) -> PyResult<Option<T>> {
    match d.get_item(key)? {
        None => Ok(None),
        Some(v) if v.is_none() => Ok(None),
        Some(v) => v.extract().map(Some).map_err(|_| invalid(format!("{what}.{key} has the wrong type"))),
    }
}

fn bools3(d: &Bound<'_, PyDict>, key: &str, what: &str) -> PyResult<Option<[bool; 3]>> {
    let v: Option<Vec<bool>> = get_opt(d, key, what)?;
    match v {
        None => Ok(None),
        Some(v) if v.len() == 3 => Ok(Some([v[0], v[1], v[2]])),
        Some(v) => Err(invalid(format!("{what}.{key} needs 3 booleans (x, y, z), got {}", v.len()))),
    }
}

fn form(d: &Bound<'_, PyDict>, what: &str) -> PyResult<Option<trident::problem::resolver::Form>> {
    use trident::problem::resolver::Form;
    let f: Option<String> = get_opt(d, "form", what)?;
    match f.as_deref() {
        None => Ok(None),
        Some("directional") => Ok(Some(Form::Directional)),
        Some("full") => Ok(Some(Form::Full)),
        Some(o) => Err(invalid(format!("{what}.form is `{o}`; it is \"directional\" or \"full\""))),
    }
}

/// A task as a problem file writes it: a name, or a table (here a dict, or
/// an object whose `entry()` gives one: FrameTask, RelativeTask, …).
fn task_entry(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<TaskEntry> {
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(TaskEntry::Name(s.to_str()?.to_string()));
    }
    let entry;
    let d = match obj.cast::<PyDict>() {
        Ok(d) => d,
        Err(_) => {
            entry = obj
                .call_method0("entry")
                .map_err(|_| invalid(format!("{what} must be a frame or objective name, a dict, or a task object")))?;
            if let Ok(s) = entry.cast::<PyString>() {
                return Ok(TaskEntry::Name(s.to_str()?.to_string()));
            }
            entry.cast::<PyDict>().map_err(|_| invalid(format!("{what}.entry() must give a dict")))?
        }
    };
    let keys: Vec<String> = d.keys().iter().map(|k| k.extract::<String>()).collect::<PyResult<_>>()?;
    let allowed: &[&str] = if d.contains("frame")? {
        &["frame", "position", "orientation", "gain"]
    } else if d.contains("relative")? {
        &["relative", "to", "gain"]
    } else if d.contains("objective")? {
        &["objective", "gain", "form", "q"]
    } else {
        return Err(invalid(format!("{what} needs a `frame`, `relative` or `objective` key")));
    };
    if let Some(k) = keys.iter().find(|k| !allowed.contains(&k.as_str())) {
        return Err(invalid(format!("{what}: unknown key `{k}`; it takes {}", allowed.join(", "))));
    }
    let gain: Option<f64> = get_opt(d, "gain", what)?;
    Ok(match allowed[0] {
        "frame" => TaskEntry::Frame(FrameEntry {
            frame: get_opt(d, "frame", what)?.unwrap_or_default(),
            position: bools3(d, "position", what)?,
            orientation: bools3(d, "orientation", what)?,
            gain,
        }),
        "relative" => TaskEntry::Relative(RelativeEntry {
            relative: get_opt(d, "relative", what)?.unwrap_or_default(),
            to: get_opt::<String>(d, "to", what)?.ok_or_else(|| invalid(format!("{what} needs `to`")))?,
            gain,
        }),
        _ => {
            let q = match d.get_item("q")? {
                Some(v) if !v.is_none() => {
                    let v: Vec<f64> = v.extract().map_err(|_| invalid(format!("{what}.q must be numbers")))?;
                    Some(v)
                }
                _ => None,
            };
            TaskEntry::Objective(ObjectiveEntry {
                objective: get_opt(d, "objective", what)?.unwrap_or_default(),
                gain,
                form: form(d, what)?,
                q,
            })
        }
    })
}

/// A level: a Level object (its `entry()` gives {"tasks": [...], "weight": w,
/// "required": r}), such a dict, a list of tasks, or one task.
fn level_entry(obj: &Bound<'_, PyAny>, k: usize) -> PyResult<LevelEntry> {
    let what = format!("levels[{k}]");
    let as_dict = if obj.hasattr("entry")? && !obj.is_instance_of::<PyString>() {
        let e = obj.call_method0("entry")?;
        e.cast::<PyDict>().ok().cloned()
    } else {
        obj.cast::<PyDict>().ok().filter(|d| d.contains("tasks").unwrap_or(false)).cloned()
    };
    let (tasks, weight, required) = match &as_dict {
        Some(d) if d.contains("tasks")? => {
            if let Some(key) = d
                .keys()
                .iter()
                .filter_map(|k| k.extract::<String>().ok())
                .find(|k| !["tasks", "weight", "required"].contains(&k.as_str()))
            {
                return Err(invalid(format!("{what}: unknown key `{key}`; a level takes tasks, weight, required")));
            }
            (
                d.get_item("tasks")?.ok_or_else(|| invalid(format!("{what} needs `tasks`")))?,
                get_opt::<f64>(d, "weight", &what)?,
                get_opt::<bool>(d, "required", &what)?,
            )
        }
        _ => (obj.clone(), None, None),
    };
    let list: Vec<Bound<'_, PyAny>> = if tasks.is_instance_of::<PyList>() || tasks.is_instance_of::<PyTuple>() {
        tasks.try_iter()?.collect::<PyResult<_>>()?
    } else {
        vec![tasks]
    };
    let tasks = list
        .iter()
        .enumerate()
        .map(|(i, t)| task_entry(t, &format!("{what}.tasks[{i}]")))
        .collect::<PyResult<Vec<_>>>()?;
    Ok(LevelEntry { weight, required, tasks })
}

/// A body from Python: Sphere, Capsule or Box (their `entry()`), or a dict
/// {"name", "sphere" | "capsule" | "box": {...}, "joint": optional}.
fn body(obj: &Bound<'_, PyAny>, model: &trident::Model, k: usize) -> PyResult<Body> {
    let what = format!("obstacles[{k}]");
    let entry;
    let d = match obj.cast::<PyDict>() {
        Ok(d) => d,
        Err(_) => {
            entry =
                obj.call_method0("entry").map_err(|_| invalid(format!("{what} must be a Sphere, Capsule or Box")))?;
            entry.cast::<PyDict>().map_err(|_| invalid(format!("{what}.entry() must give a dict")))?
        }
    };
    let name: String = get_opt(d, "name", &what)?.unwrap_or_else(|| format!("obstacle{k}"));
    // Carried by any joint's link, a mimic follower's too.
    let joint = match get_opt::<String>(d, "joint", &what)? {
        Some(j) => Some(model.tree_joint_id(&j).ok_or_else(|| {
            let known: Vec<&str> = model.tree_joints().iter().map(|j| j.name.as_str()).collect();
            invalid(format!("{what}: no joint `{j}`; joints are {}", known.join(", ")))
        })?),
        None => None,
    };
    let radius = |d: &Bound<'_, PyDict>| -> PyResult<f64> {
        let r: f64 = get_opt(d, "radius", &what)?.ok_or_else(|| invalid(format!("{what} needs a radius")))?;
        if r.is_finite() && r >= 0.0 {
            Ok(r)
        } else {
            Err(invalid(format!("{what}: radius must be finite and non-negative, got {r}")))
        }
    };
    let point = |d: &Bound<'_, PyDict>, key: &str| -> PyResult<Vector3<f64>> {
        let v = d.get_item(key)?.ok_or_else(|| invalid(format!("{what} needs `{key}`")))?;
        read_vector3(&v, &format!("{what}.{key}"))
    };
    let shape = match (d.get_item("sphere")?, d.get_item("capsule")?, d.get_item("box")?) {
        (Some(s), None, None) => {
            let s = s.cast::<PyDict>().map_err(|_| invalid(format!("{what}.sphere must be a dict")))?;
            Shape::Sphere { center: point(s, "center")?, radius: radius(s)? }
        }
        (None, Some(c), None) => {
            let c = c.cast::<PyDict>().map_err(|_| invalid(format!("{what}.capsule must be a dict")))?;
            Shape::Capsule { a: point(c, "a")?, b: point(c, "b")?, radius: radius(c)? }
        }
        (None, None, Some(b)) => {
            let b = b.cast::<PyDict>().map_err(|_| invalid(format!("{what}.box must be a dict")))?;
            let h = point(b, "half_extents")?;
            if h.iter().any(|x| *x < 0.0) {
                return Err(invalid(format!("{what}: half_extents must be non-negative")));
            }
            let rotation = match b.get_item("rotation")? {
                Some(r) if !r.is_none() => {
                    let rows: Vec<Vec<f64>> =
                        r.extract().map_err(|_| invalid(format!("{what}.rotation must be a 3x3 matrix")))?;
                    if rows.len() != 3 || rows.iter().any(|x| x.len() != 3) {
                        return Err(invalid(format!("{what}.rotation must be a 3x3 matrix")));
                    }
                    Matrix3::from_row_slice(&rows.concat())
                }
                _ => Matrix3::identity(),
            };
            let mut rows = [[0.0; 4]; 4];
            let c = point(b, "center")?;
            for i in 0..3 {
                for j in 0..3 {
                    rows[i][j] = rotation[(i, j)];
                }
                rows[i][3] = c[i];
            }
            rows[3][3] = 1.0;
            let pose = pose_from_rows(&rows).map_err(|e| invalid(format!("{what}: {e}")))?;
            Shape::Box { pose, half_extents: h }
        }
        _ => return Err(invalid(format!("{what} needs exactly one of sphere, capsule, box"))),
    };
    Ok(Body { name, joint, shape })
}

/// trident's strict-hierarchy QP: every step, joint velocities that meet
/// the levels' tasks in priority order (each level optimal exactly, the
/// levels above held with no band; or one weighted QP with mode="weighted")
/// while the hard limits hold: velocity limits, position limits after
/// integration (with a damping zone), acceleration bounds, locked joints,
/// and clearance dampers between the model's capsules and the obstacles.
///
/// `levels` is a list, highest priority first, each a Level, a list of
/// tasks, or one task; a task is a frame name ("E2"), an objective name
/// ("torque", "kinetic_energy", "manipulability", "clearance",
/// "joint_centering", "posture", "min_velocity", "min_acceleration"), or a
/// FrameTask, RelativeTask, PostureTask or Objective (or the problem file's
/// table as a dict). Without levels, level 1 tracks `frames` fully.
/// `gain` is the frame tasks' pose feedback K (1/s, default 10); the other
/// settings default as in `QpSettings` (see the README's QP section).
/// `released` maps joints to the viscous damping of a limp actuator.
/// `obstacles` (Sphere, Capsule, Box; with joint= a body on that link) are
/// added to the problem file's. Solved by trident's active-set method
/// (clarabel as the last resort, or for every level with solver="clarabel").
#[pyclass(module = "trident._trident", extends = PyResolverBase, name = "QpResolver")]
struct PyQpResolver;

#[pymethods]
impl PyQpResolver {
    #[new]
    #[pyo3(signature = (model, levels=None, *, frames=None, gain=None, mode=None, solver=None, locked=None,
        released=None, obstacles=None, limit_zone=None, rcond=None, task_tolerance=None, warm_start=None,
        level_tolerance=None, regularization=None, max_iterations=None, tolerance=None, iterative_refinement=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        model: &Model,
        levels: Option<&Bound<'_, PyAny>>,
        frames: Option<Vec<String>>,
        gain: Option<f64>,
        mode: Option<&str>,
        solver: Option<&str>,
        locked: Option<Vec<String>>,
        released: Option<&Bound<'_, PyAny>>,
        obstacles: Option<&Bound<'_, PyAny>>,
        limit_zone: Option<f64>,
        rcond: Option<f64>,
        task_tolerance: Option<f64>,
        warm_start: Option<bool>,
        level_tolerance: Option<f64>,
        regularization: Option<f64>,
        max_iterations: Option<u32>,
        tolerance: Option<f64>,
        iterative_refinement: Option<bool>,
    ) -> PyResult<(Self, PyResolverBase)> {
        let problem = &model.problem;
        let m = &problem.model;
        let mut spec = ResolverTable::of_kind(ResolverKind::Qp);
        spec.gain = gain;
        spec.mode = match mode {
            None | Some("strict") => None,
            Some("weighted") => Some(ModeSpec::Weighted),
            Some(o) => return Err(invalid(format!("mode is `{o}`; it is \"strict\" or \"weighted\""))),
        };
        spec.solver = match solver {
            None | Some("active_set") => None,
            Some("clarabel") => Some(QpSolver::Clarabel),
            Some(o) => return Err(invalid(format!("solver is `{o}`; it is \"active_set\" or \"clarabel\""))),
        };
        (spec.limit_zone, spec.rcond, spec.task_tolerance, spec.warm_start) =
            (limit_zone, rcond, task_tolerance, warm_start);
        (spec.level_tolerance, spec.regularization, spec.max_iterations) =
            (level_tolerance, regularization, max_iterations);
        (spec.tolerance, spec.iterative_refinement) = (tolerance, iterative_refinement);
        spec.locked = locked.unwrap_or_default();
        for name in &spec.locked {
            joint_id(m, name)?;
        }
        if let Some(levels) = levels {
            let list: Vec<Bound<'_, PyAny>> =
                levels.try_iter().map_err(|_| invalid("levels must be a list of levels"))?.collect::<PyResult<_>>()?;
            for (k, l) in list.iter().enumerate() {
                spec.level.push(toml::Spanned::new(0..0, level_entry(l, k)?));
            }
            if spec.level.is_empty() {
                return Err(invalid("levels is empty; give at least one level, or frames alone"));
            }
        }
        let ids = match frames {
            Some(f) => frames_of(model, f)?,
            None => Vec::new(),
        };
        let mut world = problem.world.clone();
        if let Some(obstacles) = obstacles {
            for (k, o) in obstacles.try_iter()?.enumerate() {
                world.bodies.push(body(&o?, m, k)?);
            }
        }
        let spec = ResolverSpec::try_from(spec).map_err(|e| ResolverError::new_err(e.to_string()))?;
        let mut engine = build_engine(problem, &spec, &ids, &world)?;
        if let (Some(released), Engine::Qp(qp)) = (released, &mut engine) {
            let pairs: Vec<(String, f64)> = if let Ok(d) = released.cast::<PyDict>() {
                d.iter().map(|(k, v)| Ok((k.extract()?, v.extract()?))).collect::<PyResult<_>>()
            } else {
                released.extract::<Vec<String>>().map(|v| v.into_iter().map(|n| (n, 0.0)).collect())
            }
            .map_err(|_| invalid("released must be a list of joint names or a {joint: damping} dict"))?;
            for (name, damping) in pairs {
                let j = joint_id(m, &name)?;
                if !(damping.is_finite() && damping >= 0.0) {
                    return Err(invalid(format!("released[{name}]: damping must be finite and non-negative")));
                }
                qp.release(m, j, damping).map_err(|e| ResolverError::new_err(e.to_string()))?;
            }
        }
        let base = PyResolverBase::new(py, Arc::clone(problem), engine, ResolverKind::Qp)?;
        Ok((PyQpResolver, base))
    }

    /// The report of the last step, as StepResult.report gives it.
    fn report<'py>(slf: PyRefMut<'py, Self>, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let mut base = slf.into_super();
        let problem = Arc::clone(&base.problem);
        let names = Arc::new(base.qp("report")?.level_names());
        let r = Report::of(base.qp("report")?, names);
        r.to_dict(py, &problem.model)
    }
}

/// A frame target with a feed-forward spatial twist. `pose` a 4x4 matrix to reach at the end of the step (None:
/// track the twist alone), `twist` (v_x, v_y, v_z, ω_x, ω_y, ω_z), default zero.
#[pyclass(module = "trident._trident", frozen, name = "Target")]
struct PyTarget {
    pose: Option<Se3>,
    twist: Twist,
}

#[pymethods]
impl PyTarget {
    #[new]
    #[pyo3(signature = (pose=None, twist=None))]
    fn new(pose: Option<&Bound<'_, PyAny>>, twist: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let pose = pose.filter(|p| !p.is_none()).map(|p| read_pose(p, "pose")).transpose()?;
        let twist = match twist.filter(|t| !t.is_none()) {
            Some(t) => Twist::from_row_slice(&read_vec(t, "twist", 6)?),
            None => Twist::zeros(),
        };
        Ok(Self { pose, twist })
    }

    #[getter]
    fn pose<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.pose.as_ref().map(|g| pose_array(py, g))
    }

    #[getter]
    fn twist<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.twist.as_slice())
    }
}

// --- step results ----------------------------------------------------------------------------

/// What the QP found out in a step, copied from its report (names are
/// looked up only when asked for).
struct Report {
    report: QpReport,
    levels: Arc<Vec<Vec<String>>>,
    clearance_pairs: Vec<(String, String)>,
    damper_pairs: Vec<(String, String)>,
}

impl Report {
    fn of(qp: &QpResolver, levels: Arc<Vec<Vec<String>>>) -> Self {
        let report = qp.report().clone();
        let name = |p: usize| {
            let (a, b) = qp.clearance().pair_names(p);
            (a.to_string(), b.to_string())
        };
        Self {
            clearance_pairs: report.active_clearance.iter().map(|a| name(a.pair)).collect(),
            damper_pairs: report.conflicts.dampers.iter().map(|&(p, _)| name(p)).collect(),
            levels,
            report,
        }
    }

    fn to_dict<'py>(&self, py: Python<'py>, m: &trident::Model) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.report;
        let d = PyDict::new(py);
        let levels = PyList::empty(py);
        let mut residuals = r.task_residuals.iter();
        for (tasks, l) in self.levels.iter().zip(&r.levels) {
            let e = PyDict::new(py);
            let per_task = PyDict::new(py);
            for t in tasks {
                per_task.set_item(t, residuals.next().copied().unwrap_or(f64::NAN))?;
            }
            e.set_item("tasks", tasks)?;
            e.set_item("residual", l.residual)?;
            e.set_item("task_residuals", per_task)?;
            e.set_item("iterations", l.iterations)?;
            e.set_item("solver", l.outcome.describe())?;
            e.set_item("micros", l.micros)?;
            levels.append(e)?;
        }
        d.set_item("levels", levels)?;
        let active = PyList::empty(py);
        for a in &r.active {
            let e = PyDict::new(py);
            e.set_item("joint", &m.joint(a.joint).name)?;
            e.set_item("bound", if a.upper { "upper" } else { "lower" })?;
            active.append(e)?;
        }
        d.set_item("active", active)?;
        let pairs = |v: &[(String, String)]| v.iter().map(|(a, b)| vec![a.clone(), b.clone()]).collect::<Vec<_>>();
        d.set_item("active_dampers", pairs(&self.clearance_pairs))?;
        let joints = |v: &[JointId]| v.iter().map(|&j| m.joint(j).name.clone()).collect::<Vec<_>>();
        let c = &r.conflicts;
        let conflicts = PyDict::new(py);
        conflicts.set_item("braking", joints(&c.braking))?;
        conflicts.set_item("outside", joints(&c.outside))?;
        conflicts.set_item("released", joints(&c.released))?;
        let dampers = PyList::empty(py);
        for ((a, b), (_, excess)) in self.damper_pairs.iter().zip(&c.dampers) {
            let e = PyDict::new(py);
            e.set_item("pair", vec![a, b])?;
            e.set_item("excess", excess)?;
            dampers.append(e)?;
        }
        conflicts.set_item("dampers", dampers)?;
        conflicts.set_item("free_residual", c.free_residual)?;
        d.set_item("conflicts", conflicts)?;
        d.set_item("min_clearance", r.min_clearance)?;
        d.set_item("dampers_dropped", r.dampers_dropped)?;
        d.set_item("used_qp", r.used_qp)?;
        d.set_item("failed_level", r.failed_level.map(|k| k + 1))?;
        d.set_item("micros", r.micros)?;
        Ok(d)
    }
}

/// The outcome of Resolver.step: `status` (a trident.Status), `level` and
/// `cause` of a degraded step, `reason` of a failed one, `detail` (the
/// one-line message the CLI prints), `residual`, `iterations`, whether
/// clarabel ran, `qd`, and for the QP `report` (levels, active bounds and
/// dampers, conflicts, clearance, timings in µs).
#[pyclass(module = "trident._trident", frozen)]
struct StepResult {
    #[pyo3(get)]
    status: Py<PyAny>,
    raw: Status,
    #[pyo3(get)]
    residual: f64,
    #[pyo3(get)]
    iterations: u32,
    #[pyo3(get)]
    clarabel: bool,
    #[pyo3(get)]
    qd: Py<PyArray1<f64>>,
    problem: Arc<Problem>,
    report: Option<Box<Report>>,
}

#[pymethods]
impl StepResult {
    /// The degraded level, counted from 1 (None unless degraded).
    #[getter]
    fn level(&self) -> Option<usize> {
        match self.raw {
            Status::Degraded { level, .. } => Some(level + 1),
            _ => None,
        }
    }

    /// Why a step is degraded: "limits", "priority", "rank", "damped",
    /// "conflict", "outside_limits" or "unsolved" (None unless degraded).
    #[getter]
    fn cause(&self) -> Option<&'static str> {
        match self.raw {
            Status::Degraded { cause, .. } => Some(match cause {
                Shortfall::Limits => "limits",
                Shortfall::Priority => "priority",
                Shortfall::Rank { .. } => "rank",
                Shortfall::Damped { .. } => "damped",
                Shortfall::Conflict => "conflict",
                Shortfall::OutsideLimits => "outside_limits",
                Shortfall::Unsolved => "unsolved",
            }),
            _ => None,
        }
    }

    /// Why a step failed: "non_positive_dt", "state_length",
    /// "duplicate_target", "non_finite_state", "non_finite_target",
    /// "unknown_target", "missing_pose", "wrist_singular",
    /// "wrist_unreachable", "numerical" or "solver" (None unless failed).
    #[getter]
    fn reason(&self) -> Option<&'static str> {
        match self.raw {
            Status::Failed(why) => Some(match why {
                Failure::NonPositiveDt(_) => "non_positive_dt",
                Failure::StateLength { .. } => "state_length",
                Failure::DuplicateTarget { .. } => "duplicate_target",
                Failure::NonFiniteState => "non_finite_state",
                Failure::NonFiniteTarget { .. } => "non_finite_target",
                Failure::UnknownTarget { .. } => "unknown_target",
                Failure::MissingPose { .. } => "missing_pose",
                Failure::WristSingular { .. } => "wrist_singular",
                Failure::WristUnreachable { .. } => "wrist_unreachable",
                Failure::Numerical => "numerical",
                Failure::Solver => "solver",
            }),
            _ => None,
        }
    }

    /// The status as the CLI prints it, e.g. "degraded: level 1 cannot be
    /// met within the hard limits, residual 3.919e-2".
    #[getter]
    fn detail(&self) -> String {
        self.raw.named(&self.problem.model).to_string()
    }

    /// The QP's report of this step as a dict (None for unified and wrist).
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.report.as_ref().map(|r| r.to_dict(py, &self.problem.model)).transpose()
    }

    fn __repr__(&self) -> String {
        format!("StepResult({}, residual={:.3e})", self.detail(), self.residual)
    }
}

// --- runs ------------------------------------------------------------------------------------

fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (v.to_string(),))
}

fn default_out(problem: &Path) -> PathBuf {
    let stem = problem.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into());
    PathBuf::from("runs").join(stem)
}

/// run(problem, out=None, jobs=None) -> dict
///
/// Plays a problem file's scenario as `trident run` does and writes the run
/// folder `out` (default runs/<name>); returns summary.json as a dict. On a
/// file with a [sweep], runs its cases (`jobs` at a time) and returns
/// {"cases", "ran", "skipped", "failed", "indexed", "sweep_csv"}.
#[pyfunction]
#[pyo3(signature = (problem, out=None, jobs=None))]
fn run<'py>(
    py: Python<'py>,
    problem: PathBuf,
    out: Option<PathBuf>,
    jobs: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    if jobs == Some(0) {
        return Err(invalid("jobs must be at least 1"));
    }
    let out = out.unwrap_or_else(|| default_out(&problem));
    let p = py.detach(|| trident::load_problem(&problem)).map_err(problem_error)?;
    let sweep = Sweep::load(&problem).map_err(problem_error)?;
    if let Some(sweep) = sweep {
        let done = py
            .detach(|| trident::experiment::run_sweep(&sweep, &out, SweepOptions { shard: None, jobs }))
            .map_err(|e| RunError::new_err(e.to_string()))?;
        let failed: Vec<serde_json::Value> =
            done.failed.iter().map(|(k, why)| serde_json::json!({"case": k, "why": why})).collect();
        let v = serde_json::json!({"cases": done.cases, "ran": done.ran, "skipped": done.skipped,
            "failed": failed, "indexed": done.indexed, "sweep_csv": out.join("sweep.csv")});
        return json_to_py(py, &v);
    }
    let summary = py
        .detach(|| -> Result<String, String> {
            let mut prepared = prepare(&p, None).map_err(|e| e.to_string())?;
            let log = prepared.play(&p, &mut |_, _| {});
            trident::experiment::write_run(&out, &p.model, &log, &p.world, prepared.settings(&p))
                .map_err(|e| format!("cannot write the run: {e}"))?;
            if let Some(why) = &log.stopped {
                return Err(format!("the run stopped early: {why}"));
            }
            std::fs::read_to_string(out.join("summary.json")).map_err(|e| format!("cannot read summary.json: {e}"))
        })
        .map_err(RunError::new_err)?;
    py.import("json")?.call_method1("loads", (summary,))
}

/// compare(problem, out=None) -> dict
///
/// Plays the scenario once per [[compare]] variant (default: unified,
/// wrist, the QP tracking only and with each goal ranked first, the
/// weighted QP) as `trident compare` does, writing compare.md, compare.csv
/// and the plots into `out`; returns {"variants": [{"name", "metrics"}],
/// "markdown": the table, "out": the folder}.
#[pyfunction]
#[pyo3(signature = (problem, out=None))]
fn compare<'py>(py: Python<'py>, problem: PathBuf, out: Option<PathBuf>) -> PyResult<Bound<'py, PyAny>> {
    let out = out.unwrap_or_else(|| default_out(&problem));
    let p = py.detach(|| trident::load_problem(&problem)).map_err(problem_error)?;
    let variants = if p.compare.is_empty() { default_variants(&p) } else { p.compare.clone() };
    let runs = py
        .detach(|| trident::experiment::compare(&p, &variants, &out))
        .map_err(|e| RunError::new_err(e.to_string()))?;
    let list: Vec<serde_json::Value> =
        runs.iter().map(|r| serde_json::json!({"name": r.name, "metrics": r.metrics})).collect();
    let v = serde_json::json!({"variants": list, "markdown": trident::experiment::markdown(&runs), "out": out});
    json_to_py(py, &v)
}

#[pymodule]
fn _trident(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<Model>()?;
    m.add_class::<IkResult>()?;
    m.add_class::<PyResolverBase>()?;
    m.add_class::<UnifiedResolver>()?;
    m.add_class::<WristResolver>()?;
    m.add_class::<PyQpResolver>()?;
    m.add_class::<PyTarget>()?;
    m.add_class::<StepResult>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add("TridentError", py.get_type::<TridentError>())?;
    m.add("ProblemFileError", py.get_type::<ProblemFileError>())?;
    m.add("UrdfError", py.get_type::<UrdfError>())?;
    m.add("InvalidArgument", py.get_type::<InvalidArgument>())?;
    m.add("ResolverError", py.get_type::<ResolverError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
