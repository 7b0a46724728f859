//! Batch output-error maximum likelihood for `Θ` from a sampled, noisy record.
//!
//! With the measurement `z_k = H x(t_k; Θ) + v_k`, `v_k ~ N(0, R)` independent and `R`
//! diagonal, the likelihood is maximal where the weighted residuals
//!
//! ```text
//! r_k(Θ) = R^{-1/2} (z_k − H x(t_k; Θ))
//! ```
//!
//! have the least sum of squares. Their Jacobian is `−R^{-1/2} H S_k` with the forward
//! sensitivities `S_k = ∂x/∂Θ` of [`crate::identifiability`], so Levenberg–Marquardt (the
//! `levenberg-marquardt` crate) needs no finite differences of whole simulations. The model
//! output is integrated with fixed steps of at most 10 ms
//! ([`crate::identifiability::sensitivities_at_fixed_step`]), which keeps it a smooth function of
//! `Θ`: the optimum then depends smoothly on the data and not on where the optimiser started. At the
//! optimum, `JᵀJ` is the Fisher information of the record at `Θ̂` and its inverse the estimate's
//! covariance. The initial state is taken as known (the record starts at rest) unless
//! [`fit_with_nuisance`] frees the initial velocity or heading, or the flow's speed.
//!
//! References: Ljung, *System Identification* (1999), §7.3 (output-error models); Maine & Iliff,
//! *Identification of Dynamic Systems* (NASA RP-1138, 1985), ch. 5.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn, Matrix2};

use crate::identifiability::{
    integrate_sensitivities, sensitivities_at, sensitivities_at_fixed_step, DrifterPlant,
    IdentifiabilityError, Measured, Nuisance, SensitivitySample, WithInitialState,
};
use crate::measurement::Sampled;
use crate::plane::V2;
use crate::scenario::Scenario;

/// A sampled, noisy record of the plant: the measured quantities at times `t_k > 0` after the
/// start (uniform `t_k = k / rate` from [`simulate_record`]; any increasing times otherwise).
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Measured `(p, ṗ, θ, ω)` at each sample (unmeasured entries are ignored).
    pub z: Vec<[f64; 6]>,
    /// Which quantities the record holds.
    pub measured: Measured,
    /// The noise the record was taken with (its rate and standard deviations).
    pub noise: Sampled,
}

/// A record of `scenario`'s plant at its own `Θ*`, with the noise of `noise` (seeded by its
/// `seed`), up to `horizon_s`.
pub fn simulate_record(
    scenario: &Scenario,
    noise: &Sampled,
    measured: Measured,
    horizon_s: f64,
) -> Result<Record, IdentifiabilityError> {
    let plant = DrifterPlant::new(scenario)?;
    let i = &scenario.integrator;
    let samples = integrate_sensitivities(
        &plant,
        &plant.initial_state(),
        noise.period_s(),
        horizon_s,
        i.rtol,
        i.atol,
    )?;
    Ok(measure(samples.iter().skip(1).map(|s| (s.t, s)), noise, measured))
}

/// A record of `scenario`'s plant at its own `Θ*` sampled at `times` (ascending, all after
/// the start at `t = 0`), with the noise of `noise` drawn in sample order. With the uniform
/// times of `noise`'s rate it is [`simulate_record`]; dropouts and clock jitter give other times.
pub fn simulate_record_at(
    scenario: &Scenario,
    noise: &Sampled,
    measured: Measured,
    times: &[f64],
) -> Result<Record, IdentifiabilityError> {
    let plant = DrifterPlant::new(scenario)?;
    let i = &scenario.integrator;
    let s0 = nalgebra::DMatrix::zeros(6, 2);
    let samples = sensitivities_at(&plant, &plant.initial_state(), &s0, times, i.rtol, i.atol)?;
    Ok(measure(times.iter().copied().zip(&samples), noise, measured))
}

/// The record of the true states `(t, x(t))`, with the noise of `noise` drawn in sample order.
fn measure<'a>(
    truth: impl Iterator<Item = (f64, &'a SensitivitySample)>,
    noise: &Sampled,
    measured: Measured,
) -> Record {
    let mut rng = noise.noise();
    let mut record = Record { t: vec![], z: vec![], measured, noise: *noise };
    for (t, s) in truth {
        let m = rng.measure(&DrifterPlant::state(s.x.as_slice()));
        record.t.push(t);
        record.z.push(m.to_array());
    }
    record
}

/// The plant's output `(p, ṗ, θ, ω)` at `times` (ascending, after the start at `t = 0`), by the
/// same fixed-step integration as the fit's residuals.
pub fn model_output(
    scenario: &Scenario,
    times: &[f64],
) -> Result<Vec<[f64; 6]>, IdentifiabilityError> {
    let plant = DrifterPlant::new(scenario)?;
    let s0 = nalgebra::DMatrix::zeros(6, 2);
    let samples = sensitivities_at_fixed_step(&plant, &plant.initial_state(), &s0, times)?;
    Ok(samples.iter().map(|s| [s.x[0], s.x[1], s.x[2], s.x[3], s.x[4], s.x[5]]).collect())
}

/// How a fit ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// `Θ̂`.
    pub theta: V2,
    /// The `Θ` block of `(JᵀJ)⁻¹` at the optimum: the estimate's covariance, with the nuisance
    /// parameters' uncertainty included (`None` if the information is singular).
    pub covariance: Option<Matrix2<f64>>,
    /// Estimated nuisance values: the initial values in the order of [`Nuisance::states`], then
    /// the flow speed (empty without any).
    pub nuisance: Vec<f64>,
    /// Why the optimiser stopped, in the crate's words.
    pub termination: String,
    /// True if the optimiser reports convergence.
    pub converged: bool,
    /// Residual evaluations (each one integration of plant and sensitivities).
    pub evaluations: usize,
    /// RMS of the whitened residuals at `Θ̂` (about 1 for a good fit).
    pub residual_rms: f64,
}

/// The scenario with `Θ` set through the rudder areas (eq (7)), or `None` if an area would not
/// be positive.
pub fn with_theta(scenario: &Scenario, theta: &V2) -> Option<Scenario> {
    let mut s = scenario.clone();
    for (i, beta) in [theta.x, theta.y].into_iter().enumerate() {
        s.rudders[i].area_m2 = crate::model::Drifter::area_for_beta(&s.physical, beta)?;
    }
    Some(s)
}

/// The scenario with `Θ`, the freed initial values and the flow speed of the parameter vector
/// `(β_1, β_2, nuisance…)` set.
fn with_parameters(
    scenario: &Scenario,
    params: &DVector<f64>,
    nuisance: Nuisance,
) -> Option<Scenario> {
    let mut s = with_theta(scenario, &V2::new(params[0], params[1]))?;
    let free = nuisance.states();
    for (j, &r) in free.iter().enumerate() {
        let v = params[2 + j];
        if !v.is_finite() {
            return None;
        }
        match r {
            2 => s.initial.velocity_m_s[0] = v,
            3 => s.initial.velocity_m_s[1] = v,
            4 => s.initial.heading_rad = v,
            _ => unreachable!("only velocity and heading are nuisance initial values"),
        }
    }
    if nuisance.flow_speed {
        let v = params[2 + free.len()];
        if !v.is_finite() {
            return None;
        }
        s.flow = crate::identifiability::with_flow_speed(&s.flow, v);
    }
    Some(s)
}

struct Problem<'a> {
    scenario: &'a Scenario,
    record: &'a Record,
    rows: Vec<(usize, f64)>,
    nuisance: Nuisance,
    params: DVector<f64>,
    /// Residuals and Jacobian at `params`, or `None` if the model could not be integrated there.
    at: Option<(DVector<f64>, DMatrix<f64>)>,
    evaluations: usize,
}

impl Problem<'_> {
    fn evaluate(&mut self) {
        self.evaluations += 1;
        self.at = (|| {
            let s = with_parameters(self.scenario, &self.params, self.nuisance)?;
            let sys = WithInitialState::new(&s, self.nuisance).ok()?;
            let x0 = sys.plant.initial_state();
            let s0 = sys.initial_sensitivity();
            let samples = sensitivities_at_fixed_step(&sys, &x0, &s0, &self.record.t).ok()?;
            let p = self.params.len();
            let m = self.record.t.len() * self.rows.len();
            let (mut r, mut j) = (DVector::zeros(m), DMatrix::zeros(m, p));
            let mut k = 0;
            for (z, s) in self.record.z.iter().zip(&samples) {
                for &(row, sigma) in &self.rows {
                    r[k] = (z[row] - s.x[row]) / sigma;
                    for c in 0..p {
                        j[(k, c)] = -s.s[(row, c)] / sigma;
                    }
                    k += 1;
                }
            }
            (k == m).then_some((r, j))
        })();
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.params = x.clone();
        self.evaluate();
    }

    fn params(&self) -> DVector<f64> {
        self.params.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.at.as_ref().map(|(r, _)| r.clone())
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.at.as_ref().map(|(_, j)| j.clone())
    }
}

/// Fits `Θ` to `record` by output-error maximum likelihood from `theta0`, the rest of
/// `scenario` (flow, input, initial state, other constants) taken as known.
pub fn fit(scenario: &Scenario, record: &Record, theta0: &V2) -> Result<Fit, IdentifiabilityError> {
    fit_with_nuisance(scenario, record, theta0, Nuisance::NONE)
}

/// [`fit`] with the initial values of `nuisance` estimated too, starting from the scenario's.
/// The first record sample is the first residual: a measured initial velocity or heading
/// helps, but is not taken as the truth.
pub fn fit_with_nuisance(
    scenario: &Scenario,
    record: &Record,
    theta0: &V2,
    nuisance: Nuisance,
) -> Result<Fit, IdentifiabilityError> {
    fit_with_solver(scenario, record, theta0, nuisance, LevenbergMarquardt::new())
}

/// [`fit_with_nuisance`] stopped at the relative tolerance `tol` on the step and on the
/// decrease of the sum of squares, instead of the crate's default of 30 ε. On a long record a
/// step of 10⁻¹⁰ relative is millions of times smaller than the estimate's standard deviation,
/// and the default's last iterations cost a whole integration each.
pub fn fit_with_tolerance(
    scenario: &Scenario,
    record: &Record,
    theta0: &V2,
    nuisance: Nuisance,
    tol: f64,
) -> Result<Fit, IdentifiabilityError> {
    let lm = LevenbergMarquardt::new().with_ftol(tol).with_xtol(tol);
    fit_with_solver(scenario, record, theta0, nuisance, lm)
}

fn fit_with_solver(
    scenario: &Scenario,
    record: &Record,
    theta0: &V2,
    nuisance: Nuisance,
    lm: LevenbergMarquardt<f64>,
) -> Result<Fit, IdentifiabilityError> {
    let rows = record.measured.checked_rows(&record.noise)?;
    if record.t.is_empty() {
        return Err(IdentifiabilityError::Integration {
            time_s: 0.0,
            reason: "the record has no samples".into(),
        });
    }
    let free = nuisance.states();
    let i = &scenario.initial;
    let mut params = vec![theta0.x, theta0.y];
    for &r in &free {
        params.push(match r {
            2 => i.velocity_m_s[0],
            3 => i.velocity_m_s[1],
            _ => i.heading_rad,
        });
    }
    if nuisance.flow_speed {
        params.push(crate::identifiability::flow_speed(&scenario.flow));
    }
    let mut problem = Problem {
        scenario,
        record,
        rows,
        nuisance,
        params: DVector::from_vec(params),
        at: None,
        evaluations: 0,
    };
    problem.evaluate();
    let (problem, report) = lm.minimize(problem);
    let (r, j) = problem.at.clone().unzip();
    let covariance = j.as_ref().and_then(|j| {
        crate::identifiability::crlb(&crate::identifiability::schur_complement(
            &(j.transpose() * j),
        ))
    });
    let residual_rms = r.map_or(f64::NAN, |r| (r.norm_squared() / r.len().max(1) as f64).sqrt());
    Ok(Fit {
        theta: V2::new(problem.params[0], problem.params[1]),
        covariance,
        nuisance: problem.params.iter().skip(2).copied().collect(),
        termination: format!("{:?}", report.termination),
        converged: report.termination.was_successful(),
        evaluations: problem.evaluations,
        residual_rms,
    })
}
