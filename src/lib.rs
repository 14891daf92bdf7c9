#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod dynamics;
pub mod error;
#[cfg(feature = "experiment")]
pub mod experiment;
pub mod geometry;
pub mod kinematics;
pub mod math;
pub mod model;
#[cfg(feature = "problem")]
pub mod problem;
pub mod resolve;
pub mod scenario;

// The linear-algebra crates of the public API (poses are nalgebra's, tasks
// write into faer matrices): a user's crate needs neither as a dependency of
// its own pinned to the same versions.
pub use faer;
pub use nalgebra;

pub use error::Error;
pub use geometry::{Body, ClearanceSettings, World};
pub use kinematics::{forward_kinematics, KinData, StackedJacobian};
pub use math::{Se3, Twist};
pub use model::{
    Coordinate, FloatingBase, FrameDef, FrameId, Inertia, Joint, JointDef, JointId, JointKind, Limits, MimicDef, Model,
    ModelBuilder, ModelError, Screw,
};
#[cfg(feature = "problem")]
pub use problem::mjcf::{load_mjcf, load_mjcf_problem, load_mjcf_with, MjcfError, MjcfOptions, MjcfRobot};
#[cfg(feature = "problem")]
pub use problem::urdf::{
    load_urdf, load_urdf_with, parse_urdf, parse_urdf_with, FloatingOptions, MimicMode, UrdfError, UrdfOptions,
    UrdfRobot,
};
#[cfg(feature = "problem")]
pub use problem::{
    load_problem, load_problem_with, load_urdf_problem, load_urdf_problem_with, parse_problem, parse_problem_with,
    InputLimits, Problem, ProblemError,
};
pub use resolve::{
    solve_pose, IkSettings, IkSolution, IkStatus, LevelSpec, Mode, NamedStatus, NotAWrist, NullSpace, PinvSettings,
    PoseTarget, QpError, QpResolver, QpSettings, QpSolver, ResolvedRateSettings, Resolver, ResolverError, Shortfall,
    State, Status, StepInfo, StepResult, Target, Unified, WristPartitioned,
};
