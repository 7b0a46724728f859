//! How much the sampled, noisy measurement says about `Θ`: forward sensitivities of the plant,
//! the Fisher information of the record and the Cramér–Rao bound.
//!
//! `Θ = (β_1, β_2)` stands for the rudder areas: by eq (7), `A_i = −2 m β_i / (c_d ρ)`. The
//! areas enter eq (9) through `β_i` and eq (6) directly, so both accelerations are linear in
//! `Θ`, with `g_i` the regressor column of eq (10) and `ρ_i = R(θ) r_i` the rudder's offset:
//!
//! ```text
//! p̈ = Σ_i β_i g_i                                   (9)
//! θ̈ = (m / I) Σ_i β_i g_iᵀ K ρ_i                     (6) with A_i from (7)
//! ```
//!
//! For the plant state `x = (p, ṗ, θ, ω)` with `ẋ = f(t, x; Θ)` and a known initial state, the
//! sensitivity `S = ∂x/∂Θ` (6 × 2) obeys the forward sensitivity equations
//!
//! ```text
//! Ṡ = (∂f/∂x) S + ∂f/∂Θ,     S(0) = 0
//! ```
//!
//! integrated together with the plant. `∂f/∂Θ` is the pair of columns above; `(∂f/∂x) S` is
//! taken as a central directional difference of `f` along each column of `S` (two extra pairs
//! of right-hand sides, no Jacobian of the `|sin α|` drag to write out).
//!
//! A measurement `z_k = H x(t_k) + v_k` at the instants `t_k = k/rate` (`H` picks the measured
//! quantities, `v_k ~ N(0, R)`, `R` diagonal with the [`Sampled`] standard deviations) has the
//! Fisher information `F(t) = Σ_{t_k ≤ t} S_kᵀ Hᵀ R⁻¹ H S_k` about `Θ`, and every unbiased
//! estimator's covariance is at least `F⁻¹` (the Cramér–Rao bound). `√tr F⁻¹` is the smallest
//! RMS error in `Θ` any unbiased estimator can reach from the record.
//!
//! References: Ljung, *System Identification* (1999), §7.4 and §9.3 (sensitivities, the
//! Cramér–Rao bound); Kay, *Fundamentals of Statistical Signal Processing: Estimation Theory*
//! (1993), ch. 3.

use nalgebra::{DMatrix, DVector, Matrix2, SVector};
use ode_solvers::{Dop853, OutputType, System};
use thiserror::Error;

use crate::input::RudderInput;
use crate::measurement::Sampled;
use crate::model::PlantState;
use crate::plane::V2;
use crate::scenario::{Scenario, ScenarioError};

/// `(rtol, atol)` of the integrations behind the bound ([`fisher`]) and the EKF's prediction
/// (the MLE integrates with fixed steps, [`sensitivities_at_fixed_step`]). Looser than the scenario's own (10⁻¹⁰, 10⁻¹²),
/// which the maps need for their convergence times: a bound or an estimate only needs its
/// model output well below the measurement noise (10⁻⁸ of a metre against centimetres), and
/// this makes one fit about ten times faster. Records themselves
/// ([`crate::mle::simulate_record`]) use the scenario's, so that the truth is the accurate one.
pub const ESTIMATION_TOLERANCES: (f64, f64) = (1e-8, 1e-10);

/// Which measured quantities the record holds (a subset of the sampled measurement).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Measured {
    /// Both position components.
    pub position: bool,
    /// Both velocity components.
    pub velocity: bool,
    /// The heading.
    pub heading: bool,
    /// The turn rate.
    pub turn_rate: bool,
}

impl Measured {
    /// Every quantity of [`Sampled`].
    pub const ALL: Measured =
        Measured { position: true, velocity: true, heading: true, turn_rate: true };

    /// Rows of the plant state that are measured, each with its noise standard deviation.
    pub fn rows(&self, noise: &Sampled) -> Vec<(usize, f64)> {
        let mut rows = Vec::new();
        if self.position {
            rows.extend([(0, noise.position_sigma_m), (1, noise.position_sigma_m)]);
        }
        if self.velocity {
            rows.extend([(2, noise.velocity_sigma_m_s), (3, noise.velocity_sigma_m_s)]);
        }
        if self.heading {
            rows.push((4, noise.heading_sigma_rad));
        }
        if self.turn_rate {
            rows.push((5, noise.angular_velocity_sigma_rad_s));
        }
        rows
    }

    /// [`Measured::rows`], refused if nothing is measured or a measured quantity has zero noise
    /// (its information would be unbounded).
    pub fn checked_rows(&self, noise: &Sampled) -> Result<Vec<(usize, f64)>, IdentifiabilityError> {
        let rows = self.rows(noise);
        if rows.is_empty() {
            return Err(IdentifiabilityError::NothingMeasured);
        }
        if let Some(&(r, _)) = rows.iter().find(|(_, sigma)| *sigma <= 0.0) {
            let name = ["position", "position", "velocity", "velocity", "heading", "turn rate"][r];
            return Err(IdentifiabilityError::ZeroNoise(name));
        }
        Ok(rows)
    }

    /// A short name, e.g. `position+velocity`.
    pub fn name(&self) -> String {
        let parts: Vec<&str> = [
            (self.position, "position"),
            (self.velocity, "velocity"),
            (self.heading, "heading"),
            (self.turn_rate, "turn-rate"),
        ]
        .iter()
        .filter(|(on, _)| *on)
        .map(|(_, n)| *n)
        .collect();
        parts.join("+")
    }
}

/// Why the information could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IdentifiabilityError {
    /// The scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A measured quantity has zero noise: its information is unbounded.
    #[error("the measured {0} has zero noise, so the information about Θ is unbounded; give it a positive standard deviation")]
    ZeroNoise(&'static str),
    /// No quantity is measured.
    #[error("no quantity is measured")]
    NothingMeasured,
    /// The sensitivity integration failed.
    #[error("sensitivity integration stopped at t = {time_s} s: {reason}")]
    Integration {
        /// When, s.
        time_s: f64,
        /// Why.
        reason: String,
    },
}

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
        let mut fx = vec![0.0; n];
        self.0.rhs(tau, x, &mut fx);
        dz.as_mut_slice()[..n].copy_from_slice(&fx);
        let d_theta = self.0.d_theta(tau, x);
        let (mut plus, mut minus) = (vec![0.0; n], vec![0.0; n]);
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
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
            self.0.rhs(tau, &plus, &mut fp);
            self.0.rhs(tau, &minus, &mut fm);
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

/// The scenario's plant as a [`ParametricSystem`] in `Θ` (the rudder areas through eq (7)).
pub struct DrifterPlant<'a> {
    scenario: &'a Scenario,
    drifter: crate::model::Drifter,
}

impl<'a> DrifterPlant<'a> {
    /// The plant of `scenario` at its own `Θ*`.
    pub fn new(scenario: &'a Scenario) -> Result<Self, ScenarioError> {
        scenario.validate()?;
        Ok(DrifterPlant { scenario, drifter: scenario.drifter() })
    }

    /// The plant state stored as `(p, ṗ, θ, ω)` in `x`.
    pub fn state(x: &[f64]) -> PlantState {
        PlantState {
            position: V2::new(x[0], x[1]),
            velocity: V2::new(x[2], x[3]),
            heading: x[4],
            angular_velocity: x[5],
        }
    }

    /// `f(t, x)` with `flow` in place of the scenario's.
    pub fn rhs_with_flow(&self, t: f64, x: &[f64], dx: &mut [f64], flow: &crate::flow::FlowConfig) {
        let s = Self::state(x);
        let input = &self.scenario.input;
        let phi = [input.angle(0, t), input.angle(1, t)];
        let (p_ddot, theta_ddot, _) = self.drifter.two_rudder_dynamics(&s, flow, &phi);
        dx.copy_from_slice(&[
            s.velocity.x,
            s.velocity.y,
            p_ddot.x,
            p_ddot.y,
            s.angular_velocity,
            theta_ddot,
        ]);
    }

    /// The known initial state `(p, ṗ, θ, ω)(0)`.
    pub fn initial_state(&self) -> [f64; 6] {
        let i = &self.scenario.initial;
        [
            i.position_m[0],
            i.position_m[1],
            i.velocity_m_s[0],
            i.velocity_m_s[1],
            i.heading_rad,
            i.angular_velocity_rad_s,
        ]
    }
}

impl ParametricSystem for DrifterPlant<'_> {
    fn states(&self) -> usize {
        6
    }

    fn parameters(&self) -> usize {
        2
    }

    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.rhs_with_flow(t, x, dx, &self.scenario.flow);
    }

    /// Columns `(0, g_i, 0, (m/I) g_iᵀ K ρ_i)`.
    fn d_theta(&self, t: f64, x: &[f64]) -> DMatrix<f64> {
        let s = Self::state(x);
        let input = &self.scenario.input;
        let k = self.drifter.convention.matrix();
        let p = &self.drifter.physical;
        let mut out = DMatrix::zeros(6, 2);
        for i in 0..2 {
            let kin = self.drifter.rudder_kinematics(&s, &self.scenario.flow, i, input.angle(i, t));
            let g = kin.regressor_column();
            out[(2, i)] = g.x;
            out[(3, i)] = g.y;
            out[(5, i)] = p.added_mass_kg / p.added_inertia_kg_m2 * g.dot(&(k * kin.offset));
        }
        out
    }
}

/// The speed parameter of a flow: the parabolic profile's peak speed or the uniform speed, m/s.
pub fn flow_speed(flow: &crate::flow::FlowConfig) -> f64 {
    match flow {
        crate::flow::FlowConfig::Parabolic(p) => p.peak_speed_m_s,
        crate::flow::FlowConfig::Uniform(u) => u.speed_m_s,
    }
}

/// `flow` with its speed parameter set to `speed`.
pub fn with_flow_speed(flow: &crate::flow::FlowConfig, speed: f64) -> crate::flow::FlowConfig {
    let mut f = *flow;
    match &mut f {
        crate::flow::FlowConfig::Parabolic(p) => p.peak_speed_m_s = speed,
        crate::flow::FlowConfig::Uniform(u) => u.speed_m_s = speed,
    }
    f
}

/// Which parts of the initial state are unknown and estimated with `Θ` (nuisance parameters).
/// The paper's setting, and the default everywhere, is [`Nuisance::NONE`]: the drifter starts at
/// rest with a known heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Nuisance {
    /// Both components of `ṗ(0)`.
    pub initial_velocity: bool,
    /// `θ(0)`.
    pub initial_heading: bool,
    /// The flow's speed: the parabolic profile's peak speed, or the uniform speed (its shape and
    /// the river's width stay known).
    pub flow_speed: bool,
}

impl Nuisance {
    /// Nothing but `Θ` is estimated.
    pub const NONE: Nuisance =
        Nuisance { initial_velocity: false, initial_heading: false, flow_speed: false };

    /// Number of nuisance parameters: the freed initial values, then the flow speed.
    pub fn count(&self) -> usize {
        self.states().len() + usize::from(self.flow_speed)
    }

    /// State indices of the freed initial values, in parameter order after `β_1, β_2` (the flow
    /// speed, if freed, comes after them).
    pub fn states(&self) -> Vec<usize> {
        let mut v = Vec::new();
        if self.initial_velocity {
            v.extend([2, 3]);
        }
        if self.initial_heading {
            v.push(4);
        }
        v
    }

    /// A short name, e.g. `initial-velocity+initial-heading` (`none` for [`Nuisance::NONE`]).
    pub fn name(&self) -> String {
        let mut parts = Vec::new();
        if self.initial_velocity {
            parts.push("initial-velocity");
        }
        if self.initial_heading {
            parts.push("initial-heading");
        }
        if self.flow_speed {
            parts.push("flow-speed");
        }
        if parts.is_empty() {
            "none".into()
        } else {
            parts.join("+")
        }
    }
}

/// The plant with parameters `(β_1, β_2, freed initial values…, [flow speed])`: the
/// sensitivities to the freed initial values start as unit columns and have `∂f/∂(initial
/// value)` zero; the flow speed's column starts at zero and has `∂f/∂(speed)` by a central
/// difference of the right-hand side over the speed (the flow is linear in it).
pub struct WithInitialState<'a> {
    /// The plant.
    pub plant: DrifterPlant<'a>,
    /// State indices freed ([`Nuisance::states`]).
    pub free: Vec<usize>,
    /// Whether the flow speed is a parameter (the last one).
    pub flow_speed: bool,
}

impl<'a> WithInitialState<'a> {
    /// The plant of `scenario` with the parameters of `nuisance`.
    pub fn new(scenario: &'a Scenario, nuisance: Nuisance) -> Result<Self, ScenarioError> {
        Ok(WithInitialState {
            plant: DrifterPlant::new(scenario)?,
            free: nuisance.states(),
            flow_speed: nuisance.flow_speed,
        })
    }
}

impl WithInitialState<'_> {
    /// `S(0)`: zero for `Θ`, a unit column for each freed initial value.
    pub fn initial_sensitivity(&self) -> DMatrix<f64> {
        let mut s0 = DMatrix::zeros(6, self.parameters());
        for (j, &r) in self.free.iter().enumerate() {
            s0[(r, 2 + j)] = 1.0;
        }
        s0
    }
}

impl ParametricSystem for WithInitialState<'_> {
    fn states(&self) -> usize {
        6
    }
    fn parameters(&self) -> usize {
        2 + self.free.len() + usize::from(self.flow_speed)
    }
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.plant.rhs(t, x, dx);
    }
    fn d_theta(&self, t: f64, x: &[f64]) -> DMatrix<f64> {
        let p = self.parameters();
        let mut out = DMatrix::zeros(6, p);
        out.view_mut((0, 0), (6, 2)).copy_from(&self.plant.d_theta(t, x));
        if self.flow_speed {
            let speed = flow_speed(&self.plant.scenario.flow);
            let h = 1e-6 * speed.abs().max(1e-3);
            let (mut up, mut down) = ([0.0; 6], [0.0; 6]);
            self.plant.rhs_with_flow(
                t,
                x,
                &mut up,
                &with_flow_speed(&self.plant.scenario.flow, speed + h),
            );
            self.plant.rhs_with_flow(
                t,
                x,
                &mut down,
                &with_flow_speed(&self.plant.scenario.flow, speed - h),
            );
            for i in 0..6 {
                out[(i, p - 1)] = (up[i] - down[i]) / (2.0 * h);
            }
        }
        out
    }
}

/// The information about `Θ` when the initial values of `nuisance` are unknown too: the Schur
/// complement `F_ΘΘ − F_Θn F_nn⁻¹ F_nΘ` of the full information (its inverse is the `Θ` block of
/// the full bound). With [`Nuisance::NONE`] it is [`fisher`].
pub fn fisher_with_nuisance(
    scenario: &Scenario,
    noise: &Sampled,
    measured: Measured,
    horizon_s: f64,
    nuisance: Nuisance,
) -> Result<FisherRecord, IdentifiabilityError> {
    let rows = measured.checked_rows(noise)?;
    let sys = WithInitialState::new(scenario, nuisance)?;
    let (rtol, atol) = ESTIMATION_TOLERANCES;
    let x0 = sys.plant.initial_state();
    let s0 = sys.initial_sensitivity();
    let dt = noise.period_s();
    let samples = integrate_sensitivities_from(&sys, 0.0, &x0, &s0, dt, horizon_s, rtol, atol)?;
    let p = sys.parameters();
    let mut full = DMatrix::<f64>::zeros(p, p);
    let mut out = FisherRecord { t: vec![], information: vec![] };
    for s in samples.iter().skip(1) {
        for &(r, sigma) in &rows {
            let row = s.s.row(r);
            full += row.transpose() * row / (sigma * sigma);
        }
        out.t.push(s.t);
        out.information.push(schur_complement(&full));
    }
    Ok(out)
}

/// `F_ΘΘ − F_Θn F_nn⁻¹ F_nΘ` of a full information matrix whose first two parameters are `Θ`;
/// zero where `F_nn` is singular (the nuisance not yet determined, so `Θ` not either).
pub fn schur_complement(full: &DMatrix<f64>) -> Matrix2<f64> {
    let p = full.nrows();
    let ftt = Matrix2::new(full[(0, 0)], full[(0, 1)], full[(1, 0)], full[(1, 1)]);
    if p == 2 {
        return ftt;
    }
    let ftn = full.view((0, 2), (2, p - 2)).into_owned();
    let fnn = full.view((2, 2), (p - 2, p - 2)).into_owned();
    match fnn.clone().cholesky() {
        Some(c) => {
            let m = &ftn * c.solve(&ftn.transpose());
            ftt - Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)])
        }
        None => Matrix2::zeros(),
    }
}

/// Cumulative Fisher information about `Θ` at every measurement instant.
#[derive(Debug, Clone, PartialEq)]
pub struct FisherRecord {
    /// Measurement instants, s (from one period on).
    pub t: Vec<f64>,
    /// `F(t_k)`, the information of the samples up to and including `t_k`.
    pub information: Vec<Matrix2<f64>>,
}

impl FisherRecord {
    /// `F` at the last instant at or before `t` (zero before the first sample).
    pub fn at(&self, t: f64) -> Matrix2<f64> {
        let k = self.t.partition_point(|&x| x <= t + 1e-9);
        if k == 0 {
            Matrix2::zeros()
        } else {
            self.information[k - 1]
        }
    }
}

/// The Cramér–Rao bound `F⁻¹`, or `None` if `F` is singular to working precision (its
/// condition number above 10¹⁴): then some direction of `Θ` is not identifiable at all.
pub fn crlb(f: &Matrix2<f64>) -> Option<Matrix2<f64>> {
    let (lo, hi) = crate::estimator::symmetric_eigenvalues(f);
    if !(lo > 0.0 && hi.is_finite() && hi / lo < 1e14) {
        return None;
    }
    f.try_inverse()
}

/// `√tr F⁻¹`: the smallest RMS error of an unbiased estimate of `Θ` (`None` if singular).
pub fn sqrt_trace_crlb(f: &Matrix2<f64>) -> Option<f64> {
    crlb(f).map(|c| c.trace().sqrt())
}

/// The Fisher information about `Θ` of `scenario`'s plant measured with `noise` (its rate and
/// standard deviations) in the quantities `measured`, up to `horizon_s`.
pub fn fisher(
    scenario: &Scenario,
    noise: &Sampled,
    measured: Measured,
    horizon_s: f64,
) -> Result<FisherRecord, IdentifiabilityError> {
    let rows = measured.checked_rows(noise)?;
    let plant = DrifterPlant::new(scenario)?;
    let dt = noise.period_s();
    let (rtol, atol) = ESTIMATION_TOLERANCES;
    let samples =
        integrate_sensitivities(&plant, &plant.initial_state(), dt, horizon_s, rtol, atol)?;
    Ok(accumulate(&samples[1.min(samples.len())..], &rows))
}

/// `F(t_k) = Σ_{j ≤ k} S_jᵀ Hᵀ R⁻¹ H S_j` for the given rows `(state index, σ)`.
pub fn accumulate(samples: &[SensitivitySample], rows: &[(usize, f64)]) -> FisherRecord {
    let mut f = Matrix2::zeros();
    let mut out = FisherRecord {
        t: Vec::with_capacity(samples.len()),
        information: Vec::with_capacity(samples.len()),
    };
    for s in samples {
        for &(r, sigma) in rows {
            let row = SVector::<f64, 2>::new(s.s[(r, 0)], s.s[(r, 1)]);
            f += row * row.transpose() / (sigma * sigma);
        }
        out.t.push(s.t);
        out.information.push(f);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `ẋ = −a x`: `S = ∂x/∂a = −t x0 e^{−a t}` in closed form.
    struct Decay {
        a: f64,
    }

    impl ParametricSystem for Decay {
        fn states(&self) -> usize {
            1
        }
        fn parameters(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, x: &[f64], dx: &mut [f64]) {
            dx[0] = -self.a * x[0];
        }
        fn d_theta(&self, _t: f64, x: &[f64]) -> DMatrix<f64> {
            DMatrix::from_element(1, 1, -x[0])
        }
    }

    #[test]
    fn sensitivity_and_information_of_exponential_decay_match_their_closed_forms() {
        let (a, x0, sigma) = (0.7, 2.0, 0.05);
        let samples = integrate_sensitivities(&Decay { a }, &[x0], 0.1, 5.0, 1e-12, 1e-14).unwrap();
        assert_eq!(samples.len(), 51);
        let mut f = 0.0;
        for s in &samples[1..] {
            let exact = -s.t * x0 * (-a * s.t).exp();
            approx::assert_relative_eq!(s.s[(0, 0)], exact, max_relative = 1e-8);
            f += exact * exact / (sigma * sigma);
        }
        let last = samples.last().unwrap();
        approx::assert_relative_eq!(last.t, 5.0, epsilon = 1e-12);
        // The one-parameter Fisher information and its bound.
        let mut padded = samples.clone();
        for s in &mut padded {
            s.s = DMatrix::from_row_slice(1, 2, &[s.s[(0, 0)], 0.0]);
        }
        let rec = accumulate(&padded[1..], &[(0, sigma)]);
        approx::assert_relative_eq!(
            rec.information.last().unwrap()[(0, 0)],
            f,
            max_relative = 1e-8
        );
    }

    #[test]
    fn a_singular_information_has_no_bound() {
        assert!(crlb(&Matrix2::new(1.0, 1.0, 1.0, 1.0)).is_none());
        assert!(crlb(&Matrix2::zeros()).is_none());
        let c = crlb(&Matrix2::new(4.0, 0.0, 0.0, 1.0)).unwrap();
        approx::assert_relative_eq!(c, Matrix2::new(0.25, 0.0, 0.0, 1.0));
    }
}
