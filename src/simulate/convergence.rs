//! Eq (27): the first entry of `Θ` into the ball around `Θ*`, located between samples, and a
//! run that stops as soon as the outcome is decided.

use std::fmt;

use super::closed_loop::{closed_loop, initial_state, ClosedLoop};
use super::integrate::{integrate, StopRule};
use super::layout::{IntegratorStats, SimError};
use super::record::Trajectory;
use crate::estimator::Estimator;
use crate::plane::V2;
use crate::scenario::{ConvergenceCriterion, Scenario, ScenarioError};

/// The outcome of one run against eq (27).
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// `‖Θ* − Θ‖` fell below the threshold at `time_s`.
    Converged {
        /// Convergence time `t₁` of eq (27), s.
        time_s: f64,
    },
    /// Still outside the ball at the horizon.
    NotConverged {
        /// `‖Θ* − Θ‖` at the horizon.
        final_error: f64,
    },
    /// The integration failed.
    Failed {
        /// When, s.
        time_s: f64,
        /// Why.
        reason: String,
    },
}

impl Outcome {
    /// `Some(t₁)` if converged.
    pub fn time_s(&self) -> Option<f64> {
        match self {
            Outcome::Converged { time_s } => Some(*time_s),
            _ => None,
        }
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Outcome::Converged { time_s } => write!(f, "converged at t = {time_s:.6} s"),
            Outcome::NotConverged { final_error } => {
                write!(f, "not converged within the horizon (final error {final_error:.3e})")
            }
            Outcome::Failed { time_s, reason } => write!(f, "failed at t = {time_s} s: {reason}"),
        }
    }
}

impl Trajectory {
    /// Eq (27) on the record.
    pub fn convergence(&self, criterion: &ConvergenceCriterion) -> Outcome {
        let s = &self.samples;
        match first_entry_time(
            s.len(),
            |k| s[k].t,
            |k| (s[k].theta, s[k].theta_rate),
            &self.theta_star,
            criterion.threshold,
        ) {
            Some(t) if t <= criterion.horizon_s => Outcome::Converged { time_s: t },
            _ => Outcome::NotConverged {
                final_error: s.last().map_or(f64::NAN, |x| (x.theta - self.theta_star).norm()),
            },
        }
    }
}

/// First time the estimate enters the open ball `‖Θ − target‖ < radius`, located between
/// samples `k−1` and `k` by bisection on the cubic Hermite interpolant of `(Θ, Θ̇)`.
///
/// `at(k)` gives `(Θ, Θ̇)` at sample `k`, `time(k)` its time. Returns `None` if no sample lies
/// inside the ball.
pub fn first_entry_time(
    n: usize,
    time: impl Fn(usize) -> f64,
    at: impl Fn(usize) -> (V2, V2),
    target: &V2,
    radius: f64,
) -> Option<f64> {
    let inside = |theta: &V2| (theta - target).norm() < radius;
    let k = (0..n).find(|&k| inside(&at(k).0))?;
    if k == 0 {
        return Some(time(0));
    }
    let (t0, t1) = (time(k - 1), time(k));
    let ((y0, m0), (y1, m1)) = (at(k - 1), at(k));
    Some(crossing_in_interval(t0, t1, &y0, &m0, &y1, &m1, target, radius))
}

/// Solves `‖H(t) − target‖ = radius` on `[t0, t1]`, where `H` is the cubic Hermite interpolant
/// with values `y0, y1` and slopes `m0, m1`; `y0` is outside the ball, `y1` inside.
///
/// Regula falsi with the Illinois modification on `‖H − target‖² − radius²`, which keeps the
/// bracket (like bisection) and converges superlinearly; it stops when the bracket is below
/// 1e-12 of the interval, the residual below 1e-14 `radius²`, or after 100 iterations.
#[allow(clippy::too_many_arguments)]
pub fn crossing_in_interval(
    t0: f64,
    t1: f64,
    y0: &V2,
    m0: &V2,
    y1: &V2,
    m1: &V2,
    target: &V2,
    radius: f64,
) -> f64 {
    let h = t1 - t0;
    // H(s) − target = a0 + s (a1 + s (a2 + s a3)) for s ∈ [0, 1].
    let a0 = y0 - target;
    let a1 = m0 * h;
    let a2 = (y1 - y0) * 3.0 - m0 * (2.0 * h) - m1 * h;
    let a3 = (y0 - y1) * 2.0 + (m0 + m1) * h;
    let r2 = radius * radius;
    let g = |s: f64| (a0 + (a1 + (a2 + a3 * s) * s) * s).norm_squared() - r2;
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    let (mut g_lo, mut g_hi) = (g(lo), g(hi));
    if g_lo < 0.0 {
        return t0;
    }
    if g_hi >= 0.0 {
        return t1;
    }
    let mut side = 0i8;
    for _ in 0..100 {
        if hi - lo < 1e-12 {
            break;
        }
        let mut s = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
        if !(s > lo && s < hi) {
            s = 0.5 * (lo + hi);
        }
        let gs = g(s);
        if gs < 0.0 {
            hi = s;
            g_hi = gs;
            if side == -1 {
                g_lo *= 0.5;
            }
            side = -1;
        } else {
            lo = s;
            g_lo = gs;
            if side == 1 {
                g_hi *= 0.5;
            }
            side = 1;
        }
        if gs.abs() <= 1e-14 * r2 {
            // s is the root to within rounding, on whichever side of the ball it landed.
            return t0 + s * h;
        }
    }
    t0 + hi * h
}

/// Convergence time of eq (27) from `Θ0 = theta0`, stopping the integration as soon as the
/// outcome is decided. Integration failures become [`Outcome::Failed`].
pub fn convergence_time(
    scenario: &Scenario,
    theta0: &V2,
) -> Result<(Outcome, IntegratorStats), ScenarioError> {
    scenario.validate()?;
    let drifter = scenario.drifter();
    Ok(
        crate::with_estimator!(angular: scenario.regression.outputs.uses_angular(); &scenario.estimator, est, LIT, SUP, {
            decide::<_, LIT>(scenario, &closed_loop(scenario, &drifter, est), theta0)
        }),
    )
}

fn decide<E: Estimator, const D: usize>(
    scenario: &Scenario,
    cl: &ClosedLoop<'_, crate::flow::FlowConfig, crate::input::InputConfig, E>,
    theta0: &V2,
) -> (Outcome, IntegratorStats) {
    let x0 = initial_state::<E, D>(scenario, cl.estimator, theta0);
    let c = &scenario.convergence;
    let target = cl.drifter.theta_star();
    let stop = StopRule::OnEntry { target, radius: c.threshold };
    let run = integrate(cl, x0, &scenario.integrator, c.horizon_s, stop, |ts, xs| {
        let at = |k: usize| cl.estimate_and_rate(xs[k].as_slice());
        match first_entry_time(ts.len(), |k| ts[k], at, &target, c.threshold) {
            Some(t) if t <= c.horizon_s => Outcome::Converged { time_s: t },
            _ => Outcome::NotConverged {
                final_error: xs
                    .last()
                    .map_or(f64::NAN, |x| (cl.estimate(x.as_slice()) - target).norm()),
            },
        }
    });
    match run {
        Ok(r) => r,
        Err(SimError::NonFinite { time_s, state }) => (
            Outcome::Failed { time_s, reason: format!("non-finite value; state: {state}") },
            IntegratorStats::default(),
        ),
        Err(SimError::Integrator { time_s, reason, .. }) => {
            (Outcome::Failed { time_s, reason }, IntegratorStats::default())
        }
        Err(SimError::Scenario(e)) => unreachable!("validated above: {e}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plane::V2;

    #[test]
    fn hermite_crossing_of_a_straight_line_is_exact() {
        // Θ(t) = (1 − t, 0) on [0, 1], target 0, radius 0.25: enters at t = 0.75.
        let t = crossing_in_interval(
            0.0,
            1.0,
            &V2::new(1.0, 0.0),
            &V2::new(-1.0, 0.0),
            &V2::new(0.0, 0.0),
            &V2::new(-1.0, 0.0),
            &V2::zeros(),
            0.25,
        );
        approx::assert_relative_eq!(t, 0.75, epsilon = 1e-9);
    }

    #[test]
    fn a_crossing_just_after_the_first_sample_is_not_pushed_to_the_second() {
        // Θ(t) = (r + 1e-10 − 5 t, 0) on [0, 1] ms: enters the ball 2e-11 s after t0. Regula
        // falsi approaches this root from outside; stopping on the residual there must report
        // the root, not the far end of the bracket.
        let r = 0.01;
        let (y0, y1) = (V2::new(r + 1e-10, 0.0), V2::new(r + 1e-10 - 5e-3, 0.0));
        let m = V2::new(-5.0, 0.0);
        let t = crossing_in_interval(0.0, 1e-3, &y0, &m, &y1, &m, &V2::zeros(), r);
        approx::assert_relative_eq!(t, 2e-11, epsilon = 1e-15);
    }

    #[test]
    fn entry_is_located_between_samples_not_rounded_up() {
        // Θ(t) = e^{−t} on samples every 0.1 s; radius 0.5 is entered at ln 2 ≈ 0.6931.
        let ts: Vec<f64> = (0..20).map(|k| k as f64 * 0.1).collect();
        let t = first_entry_time(
            ts.len(),
            |k| ts[k],
            |k| (V2::new((-ts[k]).exp(), 0.0), V2::new(-(-ts[k]).exp(), 0.0)),
            &V2::zeros(),
            0.5,
        )
        .unwrap();
        approx::assert_relative_eq!(t, 2f64.ln(), epsilon = 1e-5);
    }
}
