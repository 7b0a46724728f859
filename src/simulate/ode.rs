//! The one adapter around `ode_solvers` that every integration of the crate goes through: the
//! closed loop of the maps and simulations ([`super::integrate`]), the plant with its forward
//! sensitivities of the identification layer built on top of it, and through them every estimator.
//!
//! It names `from_param`'s sixteen positional arguments once, and it holds the end-point guard:
//! `ode_solvers` 0.6.2 adds an extra dense sample when the next sample time falls within rounding
//! of the end point and computes that sample wrongly, so every run is integrated half a sampling
//! interval past its stop time and only the samples up to the stop time are kept (see
//! [`super::integrate`] for the evidence and the test that guards it). The time-as-a-state fix for
//! the crate's stage-12 node is the caller's, since it changes the state vector.

use nalgebra::{allocator::Allocator, DefaultAllocator, Dim, OVector};
use ode_solvers::{Dop853, Dopri5, OutputType, Rk4, System};

use super::layout::IntegratorStats;
use crate::scenario::Method;

/// Samples beyond the stop time by at most this fraction of the sampling interval are kept (they
/// are the stop time itself, up to rounding).
const KEEP_SLACK: f64 = 1e-6;

/// The stiffness test of `ode_solvers` switched off: the estimator block's moderate stiffness is
/// exactly the regime it would report as an error (see [`super::integrate`]).
const NO_STIFFNESS_TEST: u32 = u32::MAX;

/// One dense-output run: from `start` to `stop`, a sample every `dt` (the first at `start`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DenseRun {
    /// The embedded Dormand–Prince pair.
    pub method: Method,
    /// Start time, s.
    pub start: f64,
    /// Stop time, s: the last sample kept is the last one at or before it.
    pub stop: f64,
    /// Sampling interval of the dense output, s.
    pub dt: f64,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Longest step, s.
    pub h_max: f64,
    /// Most steps before the run is given up.
    pub max_steps: u32,
}

/// Why a run stopped early, in the integrator's words, and when.
#[derive(Debug, Clone, PartialEq)]
pub struct RunFailure {
    /// Time of the last kept sample (the start if none), s.
    pub time_s: f64,
    /// The integrator's message.
    pub reason: String,
}

/// Integrates `system` from `y0` as `run` says and hands `consume` the kept samples (times,
/// states) with the run's statistics or its failure.
pub fn dense<D, F, R>(
    system: F,
    y0: OVector<f64, D>,
    run: &DenseRun,
    consume: impl FnOnce(&[f64], &[OVector<f64, D>], Result<IntegratorStats, RunFailure>) -> R,
) -> R
where
    D: Dim,
    F: System<f64, OVector<f64, D>>,
    OVector<f64, D>: std::ops::Mul<f64, Output = OVector<f64, D>>,
    DefaultAllocator: Allocator<D>,
{
    // Half a sample past the stop, so that no kept sample comes from the faulty end-point branch.
    let x_end = run.stop + 0.5 * run.dt;
    let last_kept = run.stop + KEEP_SLACK * run.dt;
    let h_initial = 0.0; // the crate's own first-step estimate
    macro_rules! finish {
        ($stepper:expr) => {{
            let mut s = $stepper;
            let result = s.integrate();
            let keep = s.x_out().partition_point(|&t| t <= last_kept);
            let (times, states) = (&s.x_out()[..keep], &s.y_out()[..keep]);
            let outcome = match result {
                Ok(st) => Ok(IntegratorStats {
                    rhs_evaluations: st.num_eval as u64,
                    accepted_steps: st.accepted_steps as u64,
                    rejected_steps: st.rejected_steps as u64,
                }),
                Err(e) => Err(RunFailure {
                    time_s: times.last().copied().unwrap_or(run.start),
                    reason: e.to_string(),
                }),
            };
            consume(times, states, outcome)
        }};
    }
    // Each pair with the crate's own step-control defaults: safety, β, fac_min, fac_max.
    macro_rules! with {
        ($pair:ident, ($safety:expr, $beta:expr, $fac_min:expr, $fac_max:expr)) => {
            finish!($pair::from_param(
                system,
                run.start,
                x_end,
                run.dt,
                y0,
                run.rtol,
                run.atol,
                $safety,
                $beta,
                $fac_min,
                $fac_max,
                run.h_max,
                h_initial,
                run.max_steps,
                NO_STIFFNESS_TEST,
                OutputType::Dense,
            ))
        };
    }
    match run.method {
        Method::Dop853 => with!(Dop853, (0.9, 0.0, 0.333, 6.0)),
        Method::Dopri5 => with!(Dopri5, (0.9, 0.04, 0.2, 10.0)),
    }
}

/// `steps` classical fourth-order Runge–Kutta steps of length `h` from `(t0, y0)`; the state at
/// `t0 + steps·h`.
pub fn rk4_steps<D, F>(
    system: F,
    t0: f64,
    y0: OVector<f64, D>,
    steps: f64,
    h: f64,
) -> Result<OVector<f64, D>, RunFailure>
where
    D: Dim,
    F: System<f64, OVector<f64, D>>,
    OVector<f64, D>: std::ops::Mul<f64, Output = OVector<f64, D>>,
    DefaultAllocator: Allocator<D>,
{
    // `Rk4` takes ⌈(end − start)/h⌉ steps: half a step short of the end makes that exact.
    let mut rk = Rk4::new(system, t0, y0, t0 + (steps - 0.5) * h, h);
    rk.integrate().map_err(|e| RunFailure { time_s: t0, reason: e.to_string() })?;
    Ok(rk.y_out().last().expect("a step records its end").clone())
}
