//! Why an identification computation could not give an answer: each variant names the cause, so
//! that a caller can tell bad input (an empty record, nothing measured) from a model that could
//! not be evaluated (a non-physical `Θ̂`, a failed integration) and from a singular problem.

use thiserror::Error;

use crate::scenario::ScenarioError;

/// Why a bound, a fit, a filter or a design could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IdentifyError {
    /// The scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A measured quantity has zero noise: its information is unbounded.
    #[error("the measured {0} has zero noise, so the information about Θ is unbounded; give it a positive standard deviation")]
    ZeroNoise(&'static str),
    /// No quantity is measured.
    #[error("no quantity is measured")]
    NothingMeasured,
    /// The record length is not a positive, finite number of seconds.
    #[error("horizon: the record length must be positive and finite, got {0} s")]
    RecordLength(f64),
    /// The record holds no sample.
    #[error("the record has no samples")]
    EmptyRecord,
    /// Sample times do not increase from the start at `t = 0`.
    #[error(
        "sample times must increase from the start at t = 0; {time_s} s follows {previous_s} s"
    )]
    SampleTimes {
        /// The offending time, s.
        time_s: f64,
        /// The time before it, s.
        previous_s: f64,
    },
    /// A `Θ` whose rudder areas (eq (7)) are not positive: the model does not exist there.
    #[error("Θ̂ = ({:.3}, {:.3}) gives a non-positive rudder area (at t = {time_s} s)", theta[0], theta[1])]
    NotPhysical {
        /// The offending `Θ`.
        theta: [f64; 2],
        /// When, s.
        time_s: f64,
    },
    /// A recursive estimator's innovation covariance could not be inverted.
    #[error("singular innovation covariance at t = {time_s} s")]
    SingularInnovation {
        /// When, s.
        time_s: f64,
    },
    /// The integration of the plant and its sensitivities failed.
    #[error("sensitivity integration stopped at t = {time_s} s: {reason}")]
    Integration {
        /// When, s.
        time_s: f64,
        /// Why, in the integrator's words.
        reason: String,
    },
}
