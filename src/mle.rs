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
//! `levenberg-marquardt` crate) needs no finite differences of whole simulations. At the
//! optimum, `JᵀJ` is the Fisher information of the record at `Θ̂` and its inverse the estimate's
//! covariance. The initial state is taken as known (the record starts at rest).
//!
//! References: Ljung, *System Identification* (1999), §7.3 (output-error models); Maine & Iliff,
//! *Identification of Dynamic Systems* (NASA RP-1138, 1985), ch. 5.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DVector, Dyn, Matrix2, OMatrix, Vector2, U2};

use crate::identifiability::{
    integrate_sensitivities, DrifterPlant, IdentifiabilityError, Measured, ESTIMATION_TOLERANCES,
};
use crate::measurement::Sampled;
use crate::plane::V2;
use crate::scenario::Scenario;

/// A sampled, noisy record of the plant: the measured quantities at `t_k = k / rate`, k ≥ 1.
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
    let mut rng = noise.noise();
    let mut record = Record { t: vec![], z: vec![], measured, noise: *noise };
    for s in samples.iter().skip(1) {
        let m = rng.measure(&DrifterPlant::state(s.x.as_slice()));
        record.t.push(s.t);
        record.z.push([
            m.position.x,
            m.position.y,
            m.velocity.x,
            m.velocity.y,
            m.heading,
            m.angular_velocity,
        ]);
    }
    Ok(record)
}

/// How a fit ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// `Θ̂`.
    pub theta: V2,
    /// `(JᵀJ)⁻¹` at `Θ̂`: the estimate's covariance (`None` if the information is singular).
    pub covariance: Option<Matrix2<f64>>,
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
    let p = s.physical;
    for (i, beta) in [theta.x, theta.y].into_iter().enumerate() {
        let area = -2.0 * p.added_mass_kg * beta / (p.drag_coefficient * p.water_density_kg_m3);
        if !(area.is_finite() && area > 0.0) {
            return None;
        }
        s.rudders[i].area_m2 = area;
    }
    Some(s)
}

struct Problem<'a> {
    scenario: &'a Scenario,
    record: &'a Record,
    rows: Vec<(usize, f64)>,
    theta: V2,
    /// Residuals and Jacobian at `theta`, or `None` if the model could not be integrated there.
    at: Option<(DVector<f64>, OMatrix<f64, Dyn, U2>)>,
    evaluations: usize,
}

impl Problem<'_> {
    fn evaluate(&mut self) {
        self.evaluations += 1;
        self.at = (|| {
            let s = with_theta(self.scenario, &self.theta)?;
            let plant = DrifterPlant::new(&s).ok()?;
            let (rtol, atol) = ESTIMATION_TOLERANCES;
            let horizon = *self.record.t.last()?;
            let dt = self.record.noise.period_s();
            let samples =
                integrate_sensitivities(&plant, &plant.initial_state(), dt, horizon, rtol, atol)
                    .ok()?;
            let m = self.record.t.len() * self.rows.len();
            let (mut r, mut j) =
                (DVector::zeros(m), OMatrix::<f64, Dyn, U2>::zeros_generic(Dyn(m), U2));
            let mut k = 0;
            for (z, s) in self.record.z.iter().zip(samples.iter().skip(1)) {
                for &(row, sigma) in &self.rows {
                    r[k] = (z[row] - s.x[row]) / sigma;
                    j[(k, 0)] = -s.s[(row, 0)] / sigma;
                    j[(k, 1)] = -s.s[(row, 1)] / sigma;
                    k += 1;
                }
            }
            (k == m).then_some((r, j))
        })();
    }
}

impl LeastSquaresProblem<f64, Dyn, U2> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U2>;
    type ParameterStorage = Owned<f64, U2>;

    fn set_params(&mut self, x: &Vector2<f64>) {
        self.theta = *x;
        self.evaluate();
    }

    fn params(&self) -> Vector2<f64> {
        self.theta
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.at.as_ref().map(|(r, _)| r.clone())
    }

    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U2>> {
        self.at.as_ref().map(|(_, j)| j.clone())
    }
}

/// Fits `Θ` to `record` by output-error maximum likelihood from `theta0`, the rest of
/// `scenario` (flow, input, initial state, other constants) taken as known.
pub fn fit(scenario: &Scenario, record: &Record, theta0: &V2) -> Result<Fit, IdentifiabilityError> {
    let rows = record.measured.checked_rows(&record.noise)?;
    let mut problem = Problem { scenario, record, rows, theta: *theta0, at: None, evaluations: 0 };
    problem.evaluate();
    let (problem, report) = LevenbergMarquardt::new().minimize(problem);
    let (r, j) = problem.at.clone().unzip();
    let covariance = j.as_ref().and_then(|j| {
        let f = j.transpose() * j;
        crate::identifiability::crlb(&Matrix2::new(f[(0, 0)], f[(0, 1)], f[(1, 0)], f[(1, 1)]))
    });
    let residual_rms = r.map_or(f64::NAN, |r| (r.norm_squared() / r.len().max(1) as f64).sqrt());
    Ok(Fit {
        theta: problem.theta,
        covariance,
        termination: format!("{:?}", report.termination),
        converged: report.termination.was_successful(),
        evaluations: problem.evaluations,
        residual_rms,
    })
}
