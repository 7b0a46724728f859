//! Dimensions of the closed-loop state vector, the per-law dispatch that fixes them at compile
//! time, and the error and work records every run returns.

use thiserror::Error;

use crate::estimator::{Estimator, NormalizedGradient};
use crate::scenario::ScenarioError;

/// Number of states in [`Signals`].
pub const SIGNALS_DIM: usize = 24;

/// Number of states of the angular regression ([`super::AngularSignals`]), present only when
/// the scenario's regression uses the angular output.
pub const ANGULAR_DIM: usize = 9;

/// Closed-loop dimension with the paper's normalized gradient.
pub const PAPER_STATE_DIM: usize = state_dim::<NormalizedGradient>();

/// Closed-loop dimension with estimator `E`: signals, the law's signal state, its affine state.
pub const fn state_dim<E: Estimator>() -> usize {
    SIGNALS_DIM + E::SIGNAL_DIM + E::AFFINE_DIM
}

/// Dimension of the integrated vector for a closed loop of dimension `n`: the closed loop plus
/// the clock state `τ` (see the module documentation).
pub const fn integrated_dim(closed_loop_dim: usize) -> usize {
    closed_loop_dim + 1
}

/// Calls `$body` with `$est` bound to the scenario's estimator and the const items `$lit` and
/// `$sup` set to the integrated dimensions of the literal closed loop and of its superposed
/// form (the sweep's `Superposed`). Stable Rust cannot compute these dimensions from a generic
/// type, so the dispatch is generated from the list of [`for_each_law!`](crate::for_each_law).
///
/// With `angular: FLAG;` first, both dimensions include the [`ANGULAR_DIM`] states of the
/// angular regression when `FLAG` is true (the body is instantiated for both); without it they
/// never do.
#[macro_export]
macro_rules! with_estimator {
    (angular: $angular:expr; $config:expr, $est:ident, $lit:ident, $sup:ident, $body:expr) => {
        $crate::for_each_law!(with_estimator_arms { $angular, $config, $est, $lit, $sup, $body })
    };
    ($config:expr, $est:ident, $lit:ident, $sup:ident, $body:expr) => {
        $crate::for_each_law!(with_estimator_arms { false, $config, $est, $lit, $sup, $body })
    };
}

#[macro_export]
#[doc(hidden)]
macro_rules! with_estimator_arms {
    ({ $angular:expr, $config:expr, $est:ident, $lit:ident, $sup:ident, $body:expr } $($variant:ident : $ty:ty),* $(,)?) => {{
        match $config {
            $(
                $crate::estimator::EstimatorConfig::$variant($est) => {
                    if $angular {
                        $crate::with_estimator_arms!(@dims $ty, $crate::simulate::ANGULAR_DIM, $lit, $sup, $body)
                    } else {
                        $crate::with_estimator_arms!(@dims $ty, 0, $lit, $sup, $body)
                    }
                }
            )*
        }
    }};
    (@dims $ty:ty, $extra:expr, $lit:ident, $sup:ident, $body:expr) => {{
        #[allow(dead_code)]
        const $lit: usize = $crate::simulate::integrated_dim(
            $crate::simulate::SIGNALS_DIM
                + <$ty as $crate::estimator::Estimator>::SIGNAL_DIM
                + <$ty as $crate::estimator::Estimator>::AFFINE_DIM
                + $extra,
        );
        #[allow(dead_code)]
        const $sup: usize = $crate::simulate::integrated_dim(
            $crate::simulate::SIGNALS_DIM
                + <$ty as $crate::estimator::Estimator>::SIGNAL_DIM
                + 3 * <$ty as $crate::estimator::Estimator>::AFFINE_DIM
                + $extra,
        );
        $body
    }};
}

/// Why a simulation could not be completed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// The right-hand side or the state became NaN or infinite.
    #[error("non-finite value at t = {time_s} s; state: {state}")]
    NonFinite {
        /// Time of the first non-finite value, s.
        time_s: f64,
        /// The state at that time.
        state: String,
    },
    /// The integrator gave up (step-size underflow, too many steps).
    #[error("integrator stopped at t = {time_s} s: {reason}; last recorded state: {state}")]
    Integrator {
        /// Time at which it stopped, s.
        time_s: f64,
        /// The integrator's message.
        reason: String,
        /// The last recorded state.
        state: String,
    },
    /// The scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
}

/// Work done by the integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct IntegratorStats {
    /// Right-hand-side evaluations.
    pub rhs_evaluations: u64,
    /// Accepted steps.
    pub accepted_steps: u64,
    /// Rejected steps.
    pub rejected_steps: u64,
}

impl std::ops::AddAssign for IntegratorStats {
    /// The work of two runs (or segments of one) together.
    fn add_assign(&mut self, other: IntegratorStats) {
        self.rhs_evaluations += other.rhs_evaluations;
        self.accepted_steps += other.accepted_steps;
        self.rejected_steps += other.rejected_steps;
    }
}
