//! An extended Kalman filter on the augmented state `a = (p, ṗ, θ, ω, β_1, β_2)` with the
//! sampled measurement: the recursive estimator a marine roboticist reaches for first.
//!
//! Between samples the mean follows the plant with `Θ̇ = 0`, and the covariance the state
//! transition matrix `Φ = ∂a(t_{k+1})/∂a(t_k)`, whose plant rows are the forward sensitivities of
//! [`super::sensitivity`] with respect to the state at `t_k` and to `Θ`:
//!
//! ```text
//! a⁻_{k+1} = a(t_{k+1}; a_k),      P⁻_{k+1} = Φ P_k Φᵀ + Q Δt
//! K = P⁻ Hᵀ (H P⁻ Hᵀ + R)⁻¹,      a_{k+1} = a⁻ + K (z − H a⁻),      P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ
//! ```
//!
//! (the Joseph form keeps `P` symmetric and positive). One rule sets the tuning in every case
//! ([`EkfTuning::rule`]): the initial state is known (as in the bound it is compared with), the
//! initial `Θ` has the standard deviation of the half-width of the scenario's grid of initial
//! estimates (0.5 for the paper's, eqs (22)–(23)), and `Θ` may drift as a random walk of 10⁻⁴ (1/m)/√s so that the filter does not
//! stop learning; the plant itself has no process noise (it is the model the record came from).
//!
//! Reference: Simon, *Optimal State Estimation* (2006), §13.2 (the continuous–discrete EKF) and
//! §5.2 (the Joseph form).

use nalgebra::{DMatrix, DVector};

use super::error::IdentifyError;
use super::plant::DrifterPlant;
use super::record::Record;
use super::sensitivity::{integrate_sensitivities_from, ParametricSystem};
use super::ESTIMATION_TOLERANCES;
use crate::model::row;
use crate::plane::V2;
use crate::scenario::Scenario;

/// The filter's tuning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfTuning {
    /// Standard deviation of the initial `Θ`, 1/m.
    pub theta_sigma: f64,
    /// Random-walk intensity of `Θ`, (1/m)/√s.
    pub theta_walk: f64,
}

impl EkfTuning {
    /// The one rule of the module documentation, for `scenario`'s grid of initial estimates.
    pub fn rule(scenario: &Scenario) -> EkfTuning {
        let b = scenario.initial_estimate_bounds();
        let half = 0.5 * (b.beta1[1] - b.beta1[0]).max(b.beta2[1] - b.beta2[0]);
        EkfTuning { theta_sigma: half, theta_walk: 1e-4 }
    }
}

/// `Θ̂` and its covariance after each sample.
#[derive(Debug, Clone, PartialEq)]
pub struct EkfTrack {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// `Θ̂(t_k)`.
    pub theta: Vec<V2>,
    /// The `Θ` block of `P(t_k)`.
    pub covariance: Vec<nalgebra::Matrix2<f64>>,
}

/// Plant states of the augmented state.
const PLANT: usize = row::COUNT;
/// Rows of `β_1`, `β_2` in the augmented state `a = (x, Θ)`.
const BETA1: usize = PLANT;
const BETA2: usize = PLANT + 1;
/// Size of the augmented state.
const AUGMENTED: usize = PLANT + 2;

/// The `Θ` block of the augmented covariance.
fn theta_block(p: &DMatrix<f64>) -> nalgebra::Matrix2<f64> {
    nalgebra::Matrix2::new(
        p[(BETA1, BETA1)],
        p[(BETA1, BETA2)],
        p[(BETA2, BETA1)],
        p[(BETA2, BETA2)],
    )
}

/// The plant with the initial state and `Θ` as the eight parameters of the sensitivities, so
/// that `S(t) = ∂x(t)/∂(x_k, Θ)` when `S(t_k) = [I | 0]`.
struct StateAndTheta<'a>(DrifterPlant<'a>);

impl ParametricSystem for StateAndTheta<'_> {
    fn states(&self) -> usize {
        PLANT
    }
    fn parameters(&self) -> usize {
        AUGMENTED
    }
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.0.rhs(t, x, dx);
    }
    fn d_state(&self, t: f64, x: &[f64], out: &mut [f64]) -> bool {
        self.0.d_state(t, x, out)
    }
    fn d_theta(&self, t: f64, x: &[f64]) -> DMatrix<f64> {
        let mut out = DMatrix::zeros(PLANT, AUGMENTED);
        out.view_mut((0, BETA1), (PLANT, 2)).copy_from(&self.0.d_theta(t, x));
        out
    }
}

/// Runs the filter over `record` from `theta0` (the rest of `scenario` known).
pub fn run(
    scenario: &Scenario,
    record: &Record,
    theta0: &V2,
    tuning: EkfTuning,
) -> Result<EkfTrack, IdentifyError> {
    let rows = record.measured.checked_rows(&record.noise)?;
    record.check()?;
    let plant0 = DrifterPlant::new(scenario)?;
    let mut a = DVector::zeros(AUGMENTED);
    a.as_mut_slice()[..PLANT].copy_from_slice(&plant0.initial_state());
    a[BETA1] = theta0.x;
    a[BETA2] = theta0.y;
    let mut p = initial_covariance(tuning);
    let h = DMatrix::from_fn(rows.len(), AUGMENTED, |r, c| if rows[r].0 == c { 1.0 } else { 0.0 });
    let r_noise = DMatrix::from_diagonal(&DVector::from_iterator(
        rows.len(),
        rows.iter().map(|(_, s)| s * s),
    ));
    let mut track = EkfTrack { t: vec![], theta: vec![], covariance: vec![] };
    let mut t0 = 0.0;
    for (t1, z) in record.t.iter().zip(&record.z) {
        // Prediction: the plant from a_k with Θ̂_k, and its transition matrix.
        let theta = V2::new(a[BETA1], a[BETA2]);
        let sys = StateAndTheta(
            plant0
                .with_theta(&theta)
                .ok_or(IdentifyError::NotPhysical { theta: [theta.x, theta.y], time_s: t0 })?,
        );
        let mut s0 = DMatrix::zeros(PLANT, AUGMENTED);
        s0.view_mut((0, 0), (PLANT, PLANT)).fill_with_identity();
        let dt = t1 - t0;
        let step = integrate_sensitivities_from(
            &sys,
            t0,
            &a.as_slice()[..PLANT],
            &s0,
            dt,
            *t1,
            ESTIMATION_TOLERANCES.0,
            ESTIMATION_TOLERANCES.1,
        )?;
        let end = step.last().expect("a step records its end");
        let mut phi = DMatrix::identity(AUGMENTED, AUGMENTED);
        phi.view_mut((0, 0), (PLANT, AUGMENTED)).copy_from(&end.s);
        a.as_mut_slice()[..PLANT].copy_from_slice(end.x.as_slice());
        p = &phi * &p * phi.transpose();
        for k in BETA1..=BETA2 {
            p[(k, k)] += tuning.theta_walk.powi(2) * dt;
        }
        // Update with the measured rows.
        let zv = DVector::from_iterator(rows.len(), rows.iter().map(|(r, _)| z[*r]));
        let innovation = &zv - &h * &a;
        let s_cov = &h * &p * h.transpose() + &r_noise;
        let Some(s_inv) = s_cov.try_inverse() else {
            return Err(IdentifyError::SingularInnovation { time_s: *t1 });
        };
        let gain = &p * h.transpose() * s_inv;
        a += &gain * innovation;
        let i_kh = DMatrix::identity(AUGMENTED, AUGMENTED) - &gain * &h;
        p = &i_kh * &p * i_kh.transpose() + &gain * &r_noise * gain.transpose();
        track.t.push(*t1);
        track.theta.push(V2::new(a[BETA1], a[BETA2]));
        track.covariance.push(theta_block(&p));
        t0 = *t1;
    }
    Ok(track)
}

/// `P(0)`: the state known (a variance of 10⁻¹⁸ keeps `P` positive definite), `Θ` to
/// [`EkfTuning::theta_sigma`].
fn initial_covariance(tuning: EkfTuning) -> DMatrix<f64> {
    let mut p = DMatrix::from_diagonal_element(AUGMENTED, AUGMENTED, 1e-18);
    p[(BETA1, BETA1)] = tuning.theta_sigma.powi(2);
    p[(BETA2, BETA2)] = tuning.theta_sigma.powi(2);
    p
}
