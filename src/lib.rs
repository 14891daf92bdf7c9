#![doc = include_str!("../README.md")]

pub mod bench;
pub mod dynamics;
pub mod error;
pub mod experiment;
pub mod geometry;
pub mod kinematics;
pub mod math;
pub mod model;
pub mod resolve;
pub mod scenario;

pub use error::Error;
pub use kinematics::{forward_kinematics, KinData, StackedJacobian};
pub use math::{Se3, Twist};
pub use model::spec::{
    load_problem, load_problem_with, load_urdf_problem, load_urdf_problem_with, parse_problem, parse_problem_with,
    Problem, ProblemError,
};
pub use model::urdf::{load_urdf, load_urdf_with, parse_urdf, parse_urdf_with, UrdfError, UrdfOptions, UrdfRobot};
pub use model::{
    FrameDef, FrameId, Inertia, InputLimits, Joint, JointDef, JointId, JointKind, Limits, Model, ModelBuilder,
    ModelError, Screw,
};
pub use resolve::{
    solve_pose, IkSettings, IkSolution, IkStatus, LevelSpec, Mode, NamedStatus, NullSpace, PinvSettings, PoseTarget,
    QpError, QpResolver, QpSettings, QpSolver, Resolver, Shortfall, State, Status, StepInfo, StepResult, Target,
    Unified, UnifiedSettings, WristPartitioned, WristSettings,
};
