//! The closed loop's integration: dense output through the crate's one `ode_solvers` adapter
//! ([`super::ode`]), the clock state, the end-point guard and the jumps.
//!
//! `ode_solvers`' Dormand–Prince pairs (DOP853 by default) with per-component error control and
//! dense output at a fixed sampling interval. `Γ = 5·10⁵ I` makes the estimator block moderately
//! stiff: its fastest rate `λ_max(Γ Φ Φᵀ / k²)` reaches a few hundred 1/s while the plant and
//! filters evolve on a scale of seconds. An explicit method then takes steps bounded by its
//! stability region (about 5 ms for DOP853 at 400 1/s) rather than by accuracy; at 20 states
//! and tolerances of 1e-10 these steps cost less than an implicit method's Jacobian
//! factorizations would, so no stiff solver is used. The stiffness detector of `ode_solvers`
//! is switched off because it would report exactly this regime as an error.
//!
//! `ode_solvers` 0.6.2 evaluates stage 12 of DOP853 at the wrong time (its nodes `c₁₂`, `c₁₃`
//! are 0 instead of 1; upstream pull request srenevey/ode-solvers#42), which corrupts any
//! right-hand side that depends on `t` explicitly, as the sinusoidal input of eq (28) does. The
//! integrated system is therefore made autonomous: time is carried as one extra state `τ` with
//! `τ̇ = 1` at the end of the vector, and the right-hand side reads `τ` instead of the
//! integrator's `t`. Stage values of `τ` come from the tableau's rows, which are correct, so this
//! makes every stage time exact for both methods. The test
//! `sinusoidal_input_is_integrated_as_accurately_as_a_constant_one` guards it.
//!
//! The same crate adds an extra dense sample when the next sample time falls within rounding
//! of the end point, and computes that sample wrongly (seen: `Θ = (15.5, 482)` one sample after
//! `Θ = (−4.2, −3.8)`). [`integrate`] therefore integrates half a sampling interval past the
//! horizon and keeps only the samples up to the horizon, all of which come from the regular
//! dense-output path. The test `last_sample_is_as_accurate_as_the_others` guards it.
//!
//! # Jumps
//!
//! A sampled measurement model and laws that record data (concurrent learning) change part of
//! the state at fixed instants. [`integrate`] then integrates from one such instant to the
//! next, applies the jumps to the state sampled at the instant (measurement first, then the
//! law's jump), and restarts. The sample at a jump instant is the state just before the jump.
//! Jump periods must be multiples of the output interval, so every segment ends on a sample.
//!
//! A non-finite derivative or state stops the run with [`SimError::NonFinite`], naming the time
//! and the state.

use std::cell::Cell;

use nalgebra::SVector;
use ode_solvers::System;

use super::closed_loop::{ClosedLoop, Signals};
use super::layout::{integrated_dim, IntegratorStats, SimError, SIGNALS_DIM};
use super::ode::{self, DenseRun};
use crate::estimator::Estimator;
use crate::flow::Flow;
use crate::input::RudderInput;
use crate::measurement::{Measurement, Noise};
use crate::model::PlantState;
use crate::plane::V2;
use crate::scenario::IntegratorConfig;

/// When to stop before the horizon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StopRule {
    /// Integrate to the horizon.
    AtHorizon,
    /// Stop at the first recorded sample inside `‖Θ − target‖ < radius`.
    OnEntry {
        /// `Θ*`.
        target: V2,
        /// The threshold of eq (27).
        radius: f64,
    },
}

struct Integrand<'c, 'a, F, U, E, const D: usize> {
    cl: &'c ClosedLoop<'a, F, U, E>,
    stop: StopRule,
    stopped: &'c Cell<bool>,
    first_non_finite: &'c Cell<Option<(f64, SVector<f64, D>)>>,
}

impl<F: Flow, U: RudderInput, E: Estimator, const D: usize> System<f64, SVector<f64, D>>
    for Integrand<'_, '_, F, U, E, D>
{
    fn system(&self, _t: f64, x: &SVector<f64, D>, dx: &mut SVector<f64, D>) {
        // The clock τ stands in for the integrator's t (see the module documentation).
        let tau = x[D - 1];
        self.cl.derivative(tau, &x.as_slice()[..D - 1], &mut dx.as_mut_slice()[..D - 1]);
        dx[D - 1] = 1.0;
        if self.first_non_finite.get().is_none() && !dx.iter().all(|v| v.is_finite()) {
            self.first_non_finite.set(Some((tau, *x)));
        }
    }

    fn solout(&mut self, t: f64, x: &SVector<f64, D>, _dx: &SVector<f64, D>) -> bool {
        if self.first_non_finite.get().is_some() {
            return true;
        }
        if !x.iter().all(|v| v.is_finite()) {
            self.first_non_finite.set(Some((t, *x)));
            return true;
        }
        let stop = match self.stop {
            StopRule::AtHorizon => false,
            StopRule::OnEntry { target, radius } => {
                (self.cl.estimate(x.as_slice()) - target).norm() < radius
            }
        };
        if stop {
            self.stopped.set(true);
        }
        stop
    }
}

/// Jump instants in `(0, horizon)`, each with whether the measurement and the law jump there.
fn jump_instants(
    measurement_period: Option<f64>,
    law_period: Option<f64>,
    horizon_s: f64,
    dx: f64,
) -> Vec<(f64, bool, bool)> {
    // Instants are counted in output samples, so that they fall exactly on the sample lattice.
    let steps = |p: Option<f64>| p.map(|p| ((p / dx).round() as u64).max(1));
    let (m, l) = (steps(measurement_period), steps(law_period));
    let last = (horizon_s / dx).round() as u64;
    (1..last)
        .filter_map(|k| {
            let (jm, jl) = (m.is_some_and(|m| k % m == 0), l.is_some_and(|l| k % l == 0));
            (jm || jl).then_some((k as f64 * dx, jm, jl))
        })
        .collect()
}

/// Integrates the closed loop from `x0` over `[0, horizon]` and hands the dense samples to
/// `consume` (times, states). `D` is [`integrated_dim`] of the closed loop: `x0` ends with the
/// clock `τ(0) = 0`. Jumps due at `t = 0` are applied to `x0` first. Errors name the time and
/// state.
pub fn integrate<F, U, E, R, const D: usize>(
    cl: &ClosedLoop<'_, F, U, E>,
    mut x0: SVector<f64, D>,
    config: &IntegratorConfig,
    horizon_s: f64,
    stop: StopRule,
    consume: impl FnOnce(&[f64], &[SVector<f64, D>]) -> R,
) -> Result<(R, IntegratorStats), SimError>
where
    F: Flow,
    U: RudderInput,
    E: Estimator,
{
    const { assert!(D > SIGNALS_DIM) };
    assert_eq!(D, integrated_dim(cl.dim()), "state dimension must match the estimator");
    let dx = config.output_interval_s;
    let (mut noise, measured) = match cl.measurement {
        Measurement::Exact => (None, None),
        Measurement::Sampled(m) => (Some(m.noise()), Some(m.period_s())),
    };
    let jumps = jump_instants(measured, cl.estimator.jump_period_s(), horizon_s, dx);
    let has_jumps = measured.is_some() || cl.estimator.jump_period_s().is_some();
    if has_jumps {
        let x = &mut x0.as_mut_slice()[..D - 1];
        let seen = measure(&mut noise, x);
        cl.jump(0.0, x, seen.as_ref().zip(measured), true);
    }
    if jumps.is_empty() {
        return segment(cl, x0, config, 0.0, horizon_s, horizon_s, stop, |ts, xs, _| {
            consume(ts, xs)
        })
        .map(|(r, stats, _)| (r, stats));
    }
    let mut times: Vec<f64> = Vec::new();
    let mut states: Vec<SVector<f64, D>> = Vec::new();
    let mut stats = IntegratorStats::default();
    let mut x = x0;
    let mut start = 0.0;
    let ends = jumps.iter().map(|j| Some(*j)).chain(std::iter::once(None));
    for next in ends {
        let end = next.map_or(horizon_s, |j| j.0);
        let ((), st, stopped) =
            segment(cl, x, config, start, end, horizon_s, stop, |ts, xs, _| {
                // The first sample of a later segment repeats the last one of the previous.
                let skip = usize::from(!times.is_empty());
                times.extend_from_slice(&ts[skip.min(ts.len())..]);
                states.extend_from_slice(&xs[skip.min(xs.len())..]);
            })?;
        stats += st;
        let Some((t, measure_here, law)) = next else { break };
        if stopped {
            break;
        }
        x = *states.last().expect("a segment records at least its first sample");
        let xj = &mut x.as_mut_slice()[..D - 1];
        let seen = if measure_here { measure(&mut noise, xj) } else { None };
        cl.jump(t, xj, seen.as_ref().zip(measured), law);
        start = t;
    }
    Ok((consume(&times, &states), stats))
}

/// Integrates the closed loop through a logged record instead of a simulated measurement: the
/// measurement at `t[k]` is `seen[k]` (`t[0] = 0`, strictly increasing, any spacing), applied
/// with the jumps of [`crate::measurement`] over the actual interval `t[k] − t[k−1]`, and the
/// law's own jumps fall on the first logged instant at or after each multiple of its period.
/// The plant part of the state still evolves (with the scenario's `Θ*`), but nothing reads it.
/// Returns the state just after the jumps at every logged instant.
pub fn integrate_logged<F, U, E, const D: usize>(
    cl: &ClosedLoop<'_, F, U, E>,
    mut x0: SVector<f64, D>,
    config: &IntegratorConfig,
    t: &[f64],
    seen: &[PlantState],
) -> Result<(Vec<SVector<f64, D>>, IntegratorStats), SimError>
where
    F: Flow,
    U: RudderInput,
    E: Estimator,
{
    const { assert!(D > SIGNALS_DIM) };
    assert_eq!(D, integrated_dim(cl.dim()), "state dimension must match the estimator");
    assert!(t.len() == seen.len() && t.first() == Some(&0.0), "a log starts at t = 0");
    let horizon_s = *t.last().expect("non-empty");
    let slot = |t: f64| cl.estimator.jump_period_s().map(|p| (t / p + 1e-9).floor() as i64);
    cl.jump(0.0, &mut x0.as_mut_slice()[..D - 1], Some((&seen[0], 0.0)), true);
    let mut out = Vec::with_capacity(t.len());
    out.push(x0);
    let mut stats = IntegratorStats::default();
    for k in 1..t.len() {
        // Four dense samples per interval, the last at t[k]; the half-sample overshoot of
        // `segment` is then an eighth of the interval.
        let cfg = IntegratorConfig { output_interval_s: 0.25 * (t[k] - t[k - 1]), ..*config };
        let x = *out.last().expect("pushed");
        let (mut x, st, _) =
            segment(cl, x, &cfg, t[k - 1], t[k], horizon_s, StopRule::AtHorizon, |_, xs, _| {
                *xs.last().expect("a segment records its first sample")
            })?;
        stats += st;
        let law = slot(t[k]) != slot(t[k - 1]);
        cl.jump(t[k], &mut x.as_mut_slice()[..D - 1], Some((&seen[k], t[k] - t[k - 1])), law);
        out.push(x);
    }
    Ok((out, stats))
}

/// The noisy measurement of the plant in closed-loop state `x`, if there is a noise source.
fn measure(noise: &mut Option<Noise>, x: &[f64]) -> Option<PlantState> {
    noise.as_mut().map(|n| n.measure(&Signals::unpack(x).plant))
}

/// One stretch of [`integrate`] from `x_start` (state `x0`) to `x_stop`, without jumps.
/// Returns what `consume` returns, the work done, and whether the stop rule fired.
#[allow(clippy::too_many_arguments)]
fn segment<F, U, E, R, const D: usize>(
    cl: &ClosedLoop<'_, F, U, E>,
    x0: SVector<f64, D>,
    config: &IntegratorConfig,
    x_start: f64,
    x_stop: f64,
    horizon_s: f64,
    stop: StopRule,
    consume: impl FnOnce(&[f64], &[SVector<f64, D>], bool) -> R,
) -> Result<(R, IntegratorStats, bool), SimError>
where
    F: Flow,
    U: RudderInput,
    E: Estimator,
{
    let bad = Cell::new(None);
    let stopped = Cell::new(false);
    let f = Integrand { cl, stop, stopped: &stopped, first_non_finite: &bad };
    let run = DenseRun {
        method: config.method,
        start: x_start,
        stop: x_stop,
        dt: config.output_interval_s,
        rtol: config.rtol,
        atol: config.atol,
        h_max: horizon_s + 0.5 * config.output_interval_s,
        max_steps: config.max_steps,
    };
    ode::dense(f, x0, &run, |times, states, outcome| {
        if let Some((t, x)) = bad.get() {
            return Err(SimError::NonFinite { time_s: t, state: cl.describe(x.as_slice()) });
        }
        let stats = outcome.map_err(|e| SimError::Integrator {
            time_s: e.time_s,
            reason: e.reason,
            state: cl.describe(states.last().copied().unwrap_or(x0).as_slice()),
        })?;
        let stopped = stopped.get();
        Ok((consume(times, states, stopped), stats, stopped))
    })
}
