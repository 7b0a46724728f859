//! Forward sensitivities: the [`ParametricSystem`] trait and the integration of the state with
//! `S = ∂x/∂(parameters)`, by adaptive DOP853 with dense output or by fixed-step RK4, both
//! through the crate's one `ode_solvers` adapter ([`crate::simulate::ode`]).

use nalgebra::{DMatrix, DVector};
use ode_solvers::System;

use super::error::IdentifyError;
use crate::scenario::Method;
use crate::simulate::ode::{self, DenseRun};

/// Most steps of one adaptive sensitivity integration: far more than a one-hour record at 10 Hz
/// needs, a stop for a run that would not end.
pub const MAX_STEPS: u32 = 1_000_000;

/// A system `ẋ = f(t, x; Θ)` whose sensitivities can be integrated.
pub trait ParametricSystem {
    /// Number of states.
    fn states(&self) -> usize;
    /// Number of parameters.
    fn parameters(&self) -> usize;
    /// `f(t, x)` into `dx`.
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]);
    /// `∂f/∂Θ` (states × parameters) at `(t, x)`.
    fn d_theta(&self, t: f64, x: &[f64]) -> DMatrix<f64>;
    /// `∂f/∂x` (states × states, column-major) at `(t, x)` into `out`, if the system has it in
    /// closed form; `false` (the default) makes the sensitivity equations take directional
    /// central differences of [`ParametricSystem::rhs`] along each column of `S` instead.
    fn d_state(&self, _t: f64, _x: &[f64], _out: &mut [f64]) -> bool {
        false
    }
    /// [`ParametricSystem::rhs`] into `dx`, [`ParametricSystem::d_theta`] into `d_theta`
    /// (column-major) and [`ParametricSystem::d_state`] into `jac` at once, returning what
    /// `d_state` returns: one call per evaluation of the sensitivity equations. A system whose
    /// three share work (the drifter's rudder kinematics) does it once here.
    fn derivatives(
        &self,
        t: f64,
        x: &[f64],
        dx: &mut [f64],
        jac: &mut [f64],
        d_theta: &mut [f64],
    ) -> bool {
        self.rhs(t, x, dx);
        d_theta.copy_from_slice(self.d_theta(t, x).as_slice());
        self.d_state(t, x, jac)
    }
}

/// The state and its sensitivity at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct SensitivitySample {
    /// Time, s.
    pub t: f64,
    /// The state.
    pub x: DVector<f64>,
    /// `S = ∂x/∂Θ`.
    pub s: DMatrix<f64>,
}

/// The augmented system `(x, vec S, τ)`; `τ` carries time (see `crate::simulate` on why).
struct Augmented<'a, P: ParametricSystem>(&'a P);

impl<P: ParametricSystem> Augmented<'_, P> {
    /// `d(x, vec S, τ)/dt` at `z` into `dz`.
    fn eval(&self, z: &[f64], dz: &mut [f64]) {
        let (n, p) = (self.0.states(), self.0.parameters());
        let tau = z[n + n * p];
        let x = &z[..n];
        // Work space on the stack for small systems (the drifter has 6 states and 2 parameters;
        // the EKF's transition 8 parameters): zeroing it is part of every evaluation's cost.
        let mut stack = [0.0; 5 * 8];
        let mut heap = Vec::new();
        let work: &mut [f64] = if 5 * n <= stack.len() {
            &mut stack[..5 * n]
        } else {
            heap.resize(5 * n, 0.0);
            &mut heap
        };
        let (fx, work) = work.split_at_mut(n);
        let (plus, work) = work.split_at_mut(n);
        let (minus, work) = work.split_at_mut(n);
        let (fp, fm) = work.split_at_mut(n);
        let mut jac_stack = [0.0; 8 * 8];
        let mut theta_stack = [0.0; 8 * 8];
        let (mut jac_heap, mut theta_heap) = (Vec::new(), Vec::new());
        let jac: &mut [f64] = if n * n <= jac_stack.len() {
            &mut jac_stack[..n * n]
        } else {
            jac_heap.resize(n * n, 0.0);
            &mut jac_heap
        };
        let d_theta: &mut [f64] = if n * p <= theta_stack.len() {
            &mut theta_stack[..n * p]
        } else {
            theta_heap.resize(n * p, 0.0);
            &mut theta_heap
        };
        let closed_form = self.0.derivatives(tau, x, fx, jac, d_theta);
        dz[..n].copy_from_slice(fx);
        if closed_form {
            // Ṡ = (∂f/∂x) S + ∂f/∂Θ, column by column.
            for j in 0..p {
                let col = &z[n + j * n..n + (j + 1) * n];
                let out = &mut dz[n + j * n..n + (j + 1) * n];
                for (r, o) in out.iter_mut().enumerate() {
                    // The order and the start (−0) of `Iterator::sum`, written out: the same
                    // bits, and a loop the test profile's build inlines.
                    let mut acc = -0.0;
                    for c in 0..n {
                        acc += jac[r + c * n] * col[c];
                    }
                    *o = d_theta[r + j * n] + acc;
                }
            }
            dz[n + n * p] = 1.0;
            return;
        }
        for j in 0..p {
            let col = &z[n + j * n..n + (j + 1) * n];
            let norm = col.iter().map(|v| v * v).sum::<f64>().sqrt();
            let out = &mut dz[n + j * n..n + (j + 1) * n];
            if norm == 0.0 {
                for (o, i) in out.iter_mut().zip(0..n) {
                    *o = d_theta[i + j * n];
                }
                continue;
            }
            // Directional difference along the column, with a step of √ε relative to the state.
            let scale = x.iter().fold(1.0f64, |a, v| a.max(v.abs()));
            let h = 1.5e-8 * scale / norm;
            for i in 0..n {
                plus[i] = x[i] + h * col[i];
                minus[i] = x[i] - h * col[i];
            }
            self.0.rhs(tau, plus, fp);
            self.0.rhs(tau, minus, fm);
            for i in 0..n {
                out[i] = (fp[i] - fm[i]) / (2.0 * h) + d_theta[i + j * n];
            }
        }
        dz[n + n * p] = 1.0;
    }

    /// `steps` classical fourth-order Runge–Kutta steps of `h` from `z`, in place, with the
    /// work space allocated once: the arithmetic of `ode_solvers::Rk4` operation for operation
    /// (so that results are bit for bit those of [`crate::simulate::ode::rk4_steps`]), without
    /// its per-step copies of the state.
    fn rk4_steps(&self, z: &mut [f64], steps: usize, h: f64) {
        let m = z.len();
        let mut work = vec![0.0; 5 * m];
        let (k0, rest) = work.split_at_mut(m);
        let (k1, rest) = rest.split_at_mut(m);
        let (k2, rest) = rest.split_at_mut(m);
        let (k3, buffer) = rest.split_at_mut(m);
        let half = h / 2.0;
        for _ in 0..steps {
            self.eval(z, k0);
            for i in 0..m {
                buffer[i] = z[i] + k0[i] * half;
            }
            self.eval(buffer, k1);
            for i in 0..m {
                buffer[i] = z[i] + k1[i] * half;
            }
            self.eval(buffer, k2);
            for i in 0..m {
                buffer[i] = z[i] + k2[i] * h;
            }
            self.eval(buffer, k3);
            for i in 0..m {
                z[i] += (k0[i] + k1[i] * 2.0 + k2[i] * 2.0 + k3[i]) * (h / 6.0);
            }
        }
    }
}

impl<P: ParametricSystem> System<f64, DVector<f64>> for Augmented<'_, P> {
    fn system(&self, _t: f64, z: &DVector<f64>, dz: &mut DVector<f64>) {
        self.eval(z.as_slice(), dz.as_mut_slice());
    }
}

/// Integrates `sys` from `x0` (with `S(0) = 0`) and samples `(x, S)` every `dt` up to `t_end`
/// (the first sample at `t = 0`). DOP853 with the given tolerances; the integration runs half a
/// sample past the end and keeps the samples up to it (see `crate::simulate`).
pub fn integrate_sensitivities<P: ParametricSystem>(
    sys: &P,
    x0: &[f64],
    dt: f64,
    t_end: f64,
    rtol: f64,
    atol: f64,
) -> Result<Vec<SensitivitySample>, IdentifyError> {
    let s0 = DMatrix::zeros(sys.states(), sys.parameters());
    integrate_sensitivities_from(sys, 0.0, x0, &s0, dt, t_end, rtol, atol)
}

/// [`integrate_sensitivities`] from time `t0`, state `x0` and sensitivity `s0` (states ×
/// parameters), sampling every `dt` from `t0` on up to `t_end`.
#[allow(clippy::too_many_arguments)]
pub fn integrate_sensitivities_from<P: ParametricSystem>(
    sys: &P,
    t0: f64,
    x0: &[f64],
    s0: &DMatrix<f64>,
    dt: f64,
    t_end: f64,
    rtol: f64,
    atol: f64,
) -> Result<Vec<SensitivitySample>, IdentifyError> {
    let (n, p) = (sys.states(), sys.parameters());
    let mut z0 = DVector::zeros(n + n * p + 1);
    z0.as_mut_slice()[..n].copy_from_slice(x0);
    z0.as_mut_slice()[n..n + n * p].copy_from_slice(s0.as_slice());
    z0[n + n * p] = t0;
    let run = DenseRun {
        method: Method::Dop853,
        start: t0,
        stop: t_end,
        dt,
        rtol,
        atol,
        h_max: t_end + 0.5 * dt - t0,
        max_steps: MAX_STEPS,
    };
    let samples = ode::dense(Augmented(sys), z0, &run, |times, states, outcome| {
        outcome.map_err(|e| IdentifyError::Integration { time_s: e.time_s, reason: e.reason })?;
        Ok::<_, IdentifyError>(
            times
                .iter()
                .zip(states)
                .map(|(&t, z)| SensitivitySample {
                    t,
                    x: DVector::from_column_slice(&z.as_slice()[..n]),
                    s: DMatrix::from_column_slice(n, p, &z.as_slice()[n..n + n * p]),
                })
                .collect::<Vec<_>>(),
        )
    })?;
    if let Some(bad) =
        samples.iter().find(|s| !(s.x.iter().chain(s.s.iter()).all(|v| v.is_finite())))
    {
        return Err(IdentifyError::Integration {
            time_s: bad.t,
            reason: "non-finite value".into(),
        });
    }
    Ok(samples)
}

/// `(x, S)` at each of `times` (ascending, all after the start at `t = 0` with `x0`, `s0`): one
/// integration with dense output when the times are the multiples `k·Δt` of their first value
/// (to 10⁻⁹ relative), else one integration per interval, restarted from the last sample (for
/// records with dropouts or jittered clocks).
pub fn sensitivities_at<P: ParametricSystem>(
    sys: &P,
    x0: &[f64],
    s0: &DMatrix<f64>,
    times: &[f64],
    rtol: f64,
    atol: f64,
) -> Result<Vec<SensitivitySample>, IdentifyError> {
    let Some(&dt) = times.first() else { return Ok(Vec::new()) };
    if dt.is_nan() || dt <= 0.0 {
        return Err(IdentifyError::SampleTimes { time_s: dt, previous_s: 0.0 });
    }
    let uniform = times
        .iter()
        .enumerate()
        .all(|(k, &t)| (t - (k + 1) as f64 * dt).abs() <= 1e-9 * (k + 1) as f64 * dt);
    if uniform {
        let t_end = *times.last().expect("not empty");
        let samples = integrate_sensitivities_from(sys, 0.0, x0, s0, dt, t_end, rtol, atol)?;
        return Ok(samples.into_iter().skip(1).take(times.len()).collect());
    }
    let mut out = Vec::with_capacity(times.len());
    let (mut t0, mut x, mut s) = (0.0, x0.to_vec(), s0.clone());
    for &t1 in times {
        let step = integrate_sensitivities_from(sys, t0, &x, &s, t1 - t0, t1, rtol, atol)?;
        let mut end = step.into_iter().last().expect("a step records its end");
        end.t = t1;
        x = end.x.as_slice().to_vec();
        s = end.s.clone();
        out.push(end);
        t0 = t1;
    }
    Ok(out)
}

/// Longest step of [`sensitivities_at_fixed_step`], s.
pub const FIXED_STEP_S: f64 = 0.01;

/// Shortest step [`super::record::integration_step`] halves down to, s: a sixteenth of
/// [`FIXED_STEP_S`].
pub const MIN_STEP_S: f64 = FIXED_STEP_S / 16.0;

/// Largest whitened sum of squares, over a record's measured rows and samples, of the change in
/// the model's output when the integration step is halved ([`super::record::integration_step`]).
/// The integration error `e` (whitened) can move an estimate's `eᵀP⁻¹e` by at most `‖e‖²`; 0.1
/// is 5 % of that statistic's expected value of 2, and moves the coverage of a 95 % ellipse by
/// less than a point (94.2 % for a shift of 0.1, by Monte Carlo). The paper does not say how it
/// integrates; the 10-ms step serves every record at the default noise, and only far quieter
/// records need a shorter one.
pub const STEP_ERROR_CHI2: f64 = 0.1;

/// The state alone at each of `times` (ascending, all after the start at `t = 0` with `x0`), by
/// the classical fourth-order Runge–Kutta method with each interval between samples cut into
/// the fewest equal steps of at most `max_step` s, as [`sensitivities_at_fixed_step`] does
/// with [`FIXED_STEP_S`], but without the sensitivities and with the state on the stack: the
/// cheapest model output, for mapping a cost over many `Θ` (the global search's grid). `N` is
/// the system's number of states.
pub fn states_at_fixed_step<P: ParametricSystem, const N: usize>(
    sys: &P,
    x0: &[f64; N],
    times: &[f64],
    max_step: f64,
) -> Result<Vec<[f64; N]>, IdentifyError> {
    assert_eq!(sys.states(), N, "states_at_fixed_step: N must be the system's state count");
    let mut out = Vec::with_capacity(times.len());
    let (mut t0, mut x) = (0.0, *x0);
    let (mut k1, mut k2, mut k3, mut k4, mut y) =
        ([0.0; N], [0.0; N], [0.0; N], [0.0; N], [0.0; N]);
    for &t1 in times {
        let span = t1 - t0;
        if span.is_nan() || span <= 0.0 {
            return Err(IdentifyError::SampleTimes { time_s: t1, previous_s: t0 });
        }
        let steps = (span / max_step).ceil().max(1.0);
        let h = span / steps;
        for k in 0..steps as usize {
            let t = t0 + k as f64 * h;
            sys.rhs(t, &x, &mut k1);
            for i in 0..N {
                y[i] = x[i] + 0.5 * h * k1[i];
            }
            sys.rhs(t + 0.5 * h, &y, &mut k2);
            for i in 0..N {
                y[i] = x[i] + 0.5 * h * k2[i];
            }
            sys.rhs(t + 0.5 * h, &y, &mut k3);
            for i in 0..N {
                y[i] = x[i] + h * k3[i];
            }
            sys.rhs(t + h, &y, &mut k4);
            for i in 0..N {
                x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
            }
        }
        if !x.iter().all(|v| v.is_finite()) {
            return Err(IdentifyError::Integration {
                time_s: t1,
                reason: "non-finite value".into(),
            });
        }
        out.push(x);
        t0 = t1;
    }
    Ok(out)
}

/// `(x, S)` at each of `times` by the classical fourth-order Runge–Kutta method with fixed
/// steps: each interval between samples is cut into the fewest equal steps of at most
/// [`FIXED_STEP_S`]. Unlike adaptive step control, whose step sequence changes with `Θ`, this
/// makes the model output a smooth function of `Θ`, so that an optimiser's result depends
/// smoothly on the data (two records that differ by nanometres give estimates that differ by
/// about as little). Sample instants are step boundaries, so a tabulated input's corners at
/// the samples cost no accuracy.
pub fn sensitivities_at_fixed_step<P: ParametricSystem>(
    sys: &P,
    x0: &[f64],
    s0: &DMatrix<f64>,
    times: &[f64],
) -> Result<Vec<SensitivitySample>, IdentifyError> {
    sensitivities_at_fixed_step_from(sys, 0.0, x0, s0, times)
}

/// [`sensitivities_at_fixed_step`] from time `start` (every time in `times` after it): the
/// window of a moving-horizon estimator, or one sample interval of a filter.
pub fn sensitivities_at_fixed_step_from<P: ParametricSystem>(
    sys: &P,
    start: f64,
    x0: &[f64],
    s0: &DMatrix<f64>,
    times: &[f64],
) -> Result<Vec<SensitivitySample>, IdentifyError> {
    sensitivities_at_step_from(sys, start, x0, s0, times, FIXED_STEP_S)
}

/// [`sensitivities_at_fixed_step_from`] with steps of at most `max_step` s instead of
/// [`FIXED_STEP_S`]: the step a record's noise asks for ([`super::record::integration_step`]).
pub fn sensitivities_at_step_from<P: ParametricSystem>(
    sys: &P,
    start: f64,
    x0: &[f64],
    s0: &DMatrix<f64>,
    times: &[f64],
    max_step: f64,
) -> Result<Vec<SensitivitySample>, IdentifyError> {
    let (n, p) = (sys.states(), sys.parameters());
    let mut z = DVector::zeros(n + n * p + 1);
    z.as_mut_slice()[..n].copy_from_slice(x0);
    z.as_mut_slice()[n..n + n * p].copy_from_slice(s0.as_slice());
    let mut out = Vec::with_capacity(times.len());
    let mut t0 = start;
    for &t1 in times {
        let span = t1 - t0;
        if span.is_nan() || span <= 0.0 {
            return Err(IdentifyError::SampleTimes { time_s: t1, previous_s: t0 });
        }
        let steps = (span / max_step).ceil().max(1.0);
        let h = span / steps;
        z[n + n * p] = t0;
        Augmented(sys).rk4_steps(z.as_mut_slice(), steps as usize, h);
        let x = DVector::from_column_slice(&z.as_slice()[..n]);
        let s = DMatrix::from_column_slice(n, p, &z.as_slice()[n..n + n * p]);
        if !(x.iter().chain(s.iter()).all(|v| v.is_finite())) {
            return Err(IdentifyError::Integration {
                time_s: t1,
                reason: "non-finite value".into(),
            });
        }
        out.push(SensitivitySample { t: t1, x, s });
        t0 = t1;
    }
    Ok(out)
}
