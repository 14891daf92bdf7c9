//! The crate-level error: one enum per concern, chained with `#[from]`.

use thiserror::Error;

use crate::model::ModelError;
#[cfg(feature = "problem")]
use crate::problem::{urdf::UrdfError, ProblemError};
use crate::resolve::{QpError, ResolverError};

/// Any error of the crate.
#[derive(Debug, Error)]
pub enum Error {
    /// The model was refused.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A QP resolver could not be built or changed.
    #[error(transparent)]
    Qp(#[from] QpError),
    /// A resolver could not be built or changed.
    #[error(transparent)]
    Resolver(#[from] ResolverError),
    /// A problem file could not be read.
    #[cfg(feature = "problem")]
    #[error(transparent)]
    Problem(#[from] ProblemError),
    /// A URDF could not be imported.
    #[cfg(feature = "problem")]
    #[error(transparent)]
    Urdf(#[from] UrdfError),
}
