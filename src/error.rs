//! The crate-level error: one enum per concern, chained with `#[from]`.

use thiserror::Error;

use crate::model::spec::ProblemError;
use crate::model::urdf::UrdfError;
use crate::model::ModelError;

#[derive(Debug, Error)]
pub enum Error {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Problem(#[from] ProblemError),
    #[error(transparent)]
    Urdf(#[from] UrdfError),
}
