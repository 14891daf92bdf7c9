//! Kinematics on a [`KinData`] workspace: forward kinematics, spatial, body
//! and point Jacobians, the stacked sparse Jacobian of several frames, and
//! manipulability with its analytic gradient.
//!
//! Call [`forward_kinematics`] once per configuration; every other function
//! reads what it stored. Nothing here allocates after `KinData::new`.

mod forward;
mod jacobian;
mod manipulability;
mod stacked;

pub use forward::{forward_kinematics, KinData};
pub use jacobian::{body_jacobian_into, point_jacobian_into, spatial_jacobian_into};
pub use manipulability::{manipulability, manipulability_gradient_into};
pub use stacked::StackedJacobian;
