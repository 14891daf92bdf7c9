//! The crate-level error: one enum per concern, chained with `#[from]`.

use thiserror::Error;

use crate::model::ModelError;
#[cfg(feature = "problem")]
use crate::problem::{urdf::UrdfError, ProblemError};
use crate::resolve::{QpError, ResolverError};

#[derive(Debug, Error)]
pub enum Error {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Qp(#[from] QpError),
    #[error(transparent)]
    Resolver(#[from] ResolverError),
    #[cfg(feature = "problem")]
    #[error(transparent)]
    Problem(#[from] ProblemError),
    #[cfg(feature = "problem")]
    #[error(transparent)]
    Urdf(#[from] UrdfError),
}
