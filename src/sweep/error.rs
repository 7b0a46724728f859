//! Why a sweep could not be run.

use thiserror::Error;

use crate::scenario::ScenarioError;
use crate::simulate::SimError;

/// Why a sweep could not be run.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SweepError {
    /// Invalid scenario or grid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The superposition engine was asked to handle an estimator that is not affine in `Θ0`.
    #[error("the superposition engine needs an estimator whose state is affine in the initial estimate; `{0}` is not (use the literal engine)")]
    NotAffine(&'static str),
    /// The single integration of the superposition engine failed.
    #[error("superposition basis: {0}")]
    Integration(#[from] SimError),
}
