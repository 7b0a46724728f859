//! Forward sensitivities: the [`ParametricSystem`] trait and the integration of the state with
//! `S = ∂x/∂(parameters)`, by adaptive DOP853 with dense output or by fixed-step RK4.

use nalgebra::{DMatrix, DVector};
use ode_solvers::{Dop853, OutputType, System};

use super::IdentifiabilityError;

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

impl<P: ParametricSystem> System<f64, DVector<f64>> for Augmented<'_, P> {
    fn system(&self, _t: f64, z: &DVector<f64>, dz: &mut DVector<f64>) {
        let (n, p) = (self.0.states(), self.0.parameters());
        let tau = z[n + n * p];
        let x = &z.as_slice()[..n];
        // Work space on the stack for small systems (the drifter has 6 states).
        let mut stack = [0.0; 5 * 16];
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
        self.0.rhs(tau, x, fx);
        dz.as_mut_slice()[..n].copy_from_slice(fx);
        let d_theta = self.0.d_theta(tau, x);
        let mut jac_stack = [0.0; 16 * 16];
        let mut jac_heap = Vec::new();
        let jac: &mut [f64] = if n * n <= jac_stack.len() {
            &mut jac_stack[..n * n]
        } else {
            jac_heap.resize(n * n, 0.0);
            &mut jac_heap
        };
        if self.0.d_state(tau, x, jac) {
            // Ṡ = (∂f/∂x) S + ∂f/∂Θ, column by column.
            for j in 0..p {
                let col = &z.as_slice()[n + j * n..n + (j + 1) * n];
                let out = &mut dz.as_mut_slice()[n + j * n..n + (j + 1) * n];
                for (r, o) in out.iter_mut().enumerate() {
                    *o = d_theta[(r, j)] + (0..n).map(|c| jac[r + c * n] * col[c]).sum::<f64>();
                }
            }
            dz[n + n * p] = 1.0;
            return;
        }
        for j in 0..p {
            let col = &z.as_slice()[n + j * n..n + (j + 1) * n];
            let norm = col.iter().map(|v| v * v).sum::<f64>().sqrt();
            let out = &mut dz.as_mut_slice()[n + j * n..n + (j + 1) * n];
            if norm == 0.0 {
                for (o, i) in out.iter_mut().zip(0..n) {
                    *o = d_theta[(i, j)];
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
                out[i] = (fp[i] - fm[i]) / (2.0 * h) + d_theta[(i, j)];
            }
        }
        dz[n + n * p] = 1.0;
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
) -> Result<Vec<SensitivitySample>, IdentifiabilityError> {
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
) -> Result<Vec<SensitivitySample>, IdentifiabilityError> {
    let (n, p) = (sys.states(), sys.parameters());
    let mut z0 = DVector::zeros(n + n * p + 1);
    z0.as_mut_slice()[..n].copy_from_slice(x0);
    z0.as_mut_slice()[n..n + n * p].copy_from_slice(s0.as_slice());
    z0[n + n * p] = t0;
    let x_end = t_end + 0.5 * dt;
    let mut stepper = Dop853::from_param(
        Augmented(sys),
        t0,
        x_end,
        dt,
        z0,
        rtol,
        atol,
        0.9,
        0.0,
        0.333,
        6.0, // safety, β, fac_min, fac_max: the crate's DOP853 defaults
        x_end - t0,
        0.0,
        1_000_000,
        u32::MAX,
        OutputType::Dense,
    );
    let result = stepper.integrate();
    let keep = stepper.x_out().partition_point(|&t| t <= t_end + 1e-9 * dt);
    if let Err(e) = result {
        return Err(IdentifiabilityError::Integration {
            time_s: stepper.x_out().last().copied().unwrap_or(t0),
            reason: e.to_string(),
        });
    }
    let samples: Vec<SensitivitySample> = stepper.x_out()[..keep]
        .iter()
        .zip(&stepper.y_out()[..keep])
        .map(|(&t, z)| SensitivitySample {
            t,
            x: DVector::from_column_slice(&z.as_slice()[..n]),
            s: DMatrix::from_column_slice(n, p, &z.as_slice()[n..n + n * p]),
        })
        .collect();
    if let Some(bad) =
        samples.iter().find(|s| !(s.x.iter().chain(s.s.iter()).all(|v| v.is_finite())))
    {
        return Err(IdentifiabilityError::Integration {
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
) -> Result<Vec<SensitivitySample>, IdentifiabilityError> {
    let Some(&dt) = times.first() else { return Ok(Vec::new()) };
    if dt.is_nan() || dt <= 0.0 {
        return Err(IdentifiabilityError::Integration {
            time_s: dt,
            reason: "record times must come after the start at t = 0".into(),
        });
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
) -> Result<Vec<SensitivitySample>, IdentifiabilityError> {
    let (n, p) = (sys.states(), sys.parameters());
    let mut z = DVector::zeros(n + n * p + 1);
    z.as_mut_slice()[..n].copy_from_slice(x0);
    z.as_mut_slice()[n..n + n * p].copy_from_slice(s0.as_slice());
    let mut out = Vec::with_capacity(times.len());
    let mut t0 = 0.0;
    for &t1 in times {
        let span = t1 - t0;
        if span.is_nan() || span <= 0.0 {
            return Err(IdentifiabilityError::Integration {
                time_s: t1,
                reason: format!("sample times must increase from 0; {t1} s follows {t0} s"),
            });
        }
        let steps = (span / FIXED_STEP_S).ceil().max(1.0);
        let h = span / steps;
        z[n + n * p] = t0;
        // `Rk4` takes ⌈(end − start)/h⌉ steps: half a step short of the end makes that exact.
        let mut rk =
            ode_solvers::Rk4::new(Augmented(sys), t0, z.clone(), t0 + (steps - 0.5) * h, h);
        rk.integrate()
            .map_err(|e| IdentifiabilityError::Integration { time_s: t0, reason: e.to_string() })?;
        z = rk.y_out().last().expect("a step records its end").clone();
        let x = DVector::from_column_slice(&z.as_slice()[..n]);
        let s = DMatrix::from_column_slice(n, p, &z.as_slice()[n..n + n * p]);
        if !(x.iter().chain(s.iter()).all(|v| v.is_finite())) {
            return Err(IdentifiabilityError::Integration {
                time_s: t1,
                reason: "non-finite value".into(),
            });
        }
        out.push(SensitivitySample { t: t1, x, s });
        t0 = t1;
    }
    Ok(out)
}
