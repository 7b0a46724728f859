//! What the recursive estimators share: one sample in, `(Θ̂, P_Θ)` out
//! ([`Recursive::update`]), one tuning rule for all of them ([`Tuning::rule`]), the augmented
//! state `a = (p, ṗ, θ, ω, β_1, β_2)` the filters carry, and its transition between samples.
//!
//! The plant has no process noise (it is the model the record came from) and a known initial
//! state, so every filter starts from `a(0) = (x(0), Θ_0)` with the state's variance 10⁻¹⁸ and
//! `Θ`'s the square of [`Tuning::theta_sigma`]; [`Tuning::theta_walk`] lets `Θ` drift as a
//! random walk between samples, zero by the rule. The moving-horizon estimator
//! ([`super::mhe`]) reads the same two numbers as its prior.

use nalgebra::{DMatrix, DVector, Matrix2};

use super::error::IdentifyError;
use super::plant::DrifterPlant;
use super::record::{Measured, Record};
use super::sensitivity::{integrate_sensitivities_from, ParametricSystem};
use super::ESTIMATION_TOLERANCES;
use crate::measurement::Sampled;
use crate::model::row;
use crate::plane::V2;
use crate::scenario::Scenario;

/// The tuning of every recursive estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tuning {
    /// Standard deviation of the initial `Θ`, 1/m.
    pub theta_sigma: f64,
    /// Random-walk intensity of `Θ`, (1/m)/√s.
    pub theta_walk: f64,
}

impl Tuning {
    /// The one rule: `Θ_0`'s standard deviation is the half-width of the scenario's grid of
    /// initial estimates (0.5 for the paper's, eqs (22)–(23)), and `Θ` does not walk: it is
    /// constant in the model the record came from. (A walk of intensity `w` would set an error
    /// floor of about `(w² / i)^{1/4}` for an information rate `i` per second: at `w = 10⁻⁴`
    /// (1/m)/√s it is below the bound at the default noise but 5 to 20 times above it at a
    /// hundredth and a thousandth of it.)
    pub fn rule(scenario: &Scenario) -> Tuning {
        let b = scenario.initial_estimate_bounds();
        let half = 0.5 * (b.beta1[1] - b.beta1[0]).max(b.beta2[1] - b.beta2[0]);
        Tuning { theta_sigma: half, theta_walk: 0.0 }
    }
}

/// `Θ̂` and the `Θ` block of its covariance after a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// `Θ̂`.
    pub theta: V2,
    /// Its covariance.
    pub covariance: Matrix2<f64>,
}

/// An estimator that takes the record one sample at a time.
pub trait Recursive {
    /// Takes the measurement `z` (the plant state's layout; unmeasured entries ignored) at time
    /// `t` (after the previous sample's) and returns the estimate after it.
    fn update(&mut self, t: f64, z: &[f64; 6]) -> Result<Estimate, IdentifyError>;
    /// The estimate of the plant state `(p, ṗ, θ, ω)` at the last sample.
    fn state(&self) -> [f64; 6];
    /// Integrates the plant under the angles of `log` from now on (a closed loop's, appended
    /// to as they are applied) instead of the scenario's input.
    fn follow(&mut self, log: super::plant::AngleLog);
}

/// The plant rows of an augmented mean.
pub(super) fn plant_of(a: &DVector<f64>) -> [f64; 6] {
    let mut x = [0.0; 6];
    x.copy_from_slice(&a.as_slice()[..PLANT]);
    x
}

/// `Θ̂` and its covariance after each sample of a record.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Track {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// `Θ̂(t_k)`.
    pub theta: Vec<V2>,
    /// The `Θ` block of `P(t_k)`.
    pub covariance: Vec<Matrix2<f64>>,
}

impl Track {
    /// Index of the last sample at or before `t` (within a nanosecond, so that a sample's own
    /// time finds it), `None` before the first.
    pub fn index_at(&self, t: f64) -> Option<usize> {
        crate::simulate::last_at_or_before(&self.t, |&tk| tk, t)
    }
}

/// Feeds `record` to `estimator` sample by sample.
pub fn drive(estimator: &mut dyn Recursive, record: &Record) -> Result<Track, IdentifyError> {
    record.check()?;
    let mut track = Track::default();
    for (t, z) in record.t.iter().zip(&record.z) {
        let e = estimator.update(*t, z)?;
        track.t.push(*t);
        track.theta.push(e.theta);
        track.covariance.push(e.covariance);
    }
    Ok(track)
}

/// Plant states of the augmented state.
pub(super) const PLANT: usize = row::COUNT;
/// Rows of `β_1`, `β_2` in the augmented state `a = (x, Θ)`.
pub(super) const BETA1: usize = PLANT;
pub(super) const BETA2: usize = PLANT + 1;
/// Size of the augmented state.
pub(super) const AUGMENTED: usize = PLANT + 2;

/// `Θ` of the augmented state.
pub(super) fn theta_of(a: &DVector<f64>) -> V2 {
    V2::new(a[BETA1], a[BETA2])
}

/// The `Θ` block of the augmented covariance.
pub(super) fn theta_block(p: &DMatrix<f64>) -> Matrix2<f64> {
    Matrix2::new(p[(BETA1, BETA1)], p[(BETA1, BETA2)], p[(BETA2, BETA1)], p[(BETA2, BETA2)])
}

/// The linear measurement `z = H a + v`, `v ~ N(0, R)`, of the record's quantities.
pub(super) struct Measurement {
    /// Measured plant rows with their standard deviations.
    pub rows: Vec<(usize, f64)>,
    /// `H` (rows × [`AUGMENTED`]).
    pub h: DMatrix<f64>,
    /// `R` (diagonal).
    pub r: DMatrix<f64>,
}

impl Measurement {
    pub fn new(measured: Measured, noise: &Sampled) -> Result<Measurement, IdentifyError> {
        let rows = measured.checked_rows(noise)?;
        let h =
            DMatrix::from_fn(rows.len(), AUGMENTED, |r, c| if rows[r].0 == c { 1.0 } else { 0.0 });
        let r = DMatrix::from_diagonal(&DVector::from_iterator(
            rows.len(),
            rows.iter().map(|(_, s)| s * s),
        ));
        Ok(Measurement { rows, h, r })
    }

    /// The measured entries of `z`.
    pub fn select(&self, z: &[f64; 6]) -> DVector<f64> {
        DVector::from_iterator(self.rows.len(), self.rows.iter().map(|(r, _)| z[*r]))
    }

    /// The Kalman update of `(a, P)` with `z` (the Joseph form keeps `P` symmetric and positive).
    pub fn kalman_update(
        &self,
        a: &mut DVector<f64>,
        p: &mut DMatrix<f64>,
        z: &DVector<f64>,
        time_s: f64,
    ) -> Result<(), IdentifyError> {
        let innovation = z - &self.h * &*a;
        let s_cov = &self.h * &*p * self.h.transpose() + &self.r;
        let Some(s_inv) = s_cov.try_inverse() else {
            return Err(IdentifyError::SingularInnovation { time_s });
        };
        let gain = &*p * self.h.transpose() * s_inv;
        *a += &gain * innovation;
        let i_kh = DMatrix::identity(AUGMENTED, AUGMENTED) - &gain * &self.h;
        *p = &i_kh * &*p * i_kh.transpose() + &gain * &self.r * gain.transpose();
        Ok(())
    }
}

/// `a(0) = (x(0), Θ_0)`, `P(0)`: the state known (a variance of 10⁻¹⁸ keeps `P` positive
/// definite), `Θ` to [`Tuning::theta_sigma`].
pub(super) fn initial(
    plant: &DrifterPlant<'_>,
    theta0: &V2,
    tuning: Tuning,
) -> (DVector<f64>, DMatrix<f64>) {
    let mut a = DVector::zeros(AUGMENTED);
    a.as_mut_slice()[..PLANT].copy_from_slice(&plant.initial_state());
    a[BETA1] = theta0.x;
    a[BETA2] = theta0.y;
    let mut p = DMatrix::from_diagonal_element(AUGMENTED, AUGMENTED, 1e-18);
    p[(BETA1, BETA1)] = tuning.theta_sigma.powi(2);
    p[(BETA2, BETA2)] = tuning.theta_sigma.powi(2);
    (a, p)
}

/// Adds `Θ`'s random walk over `dt` to `P`.
pub(super) fn add_walk(p: &mut DMatrix<f64>, tuning: Tuning, dt: f64) {
    for k in BETA1..=BETA2 {
        p[(k, k)] += tuning.theta_walk.powi(2) * dt;
    }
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
    /// The plant's fused [`ParametricSystem::derivatives`], its `Θ` columns in place.
    fn derivatives(
        &self,
        t: f64,
        x: &[f64],
        dx: &mut [f64],
        jac: &mut [f64],
        d_theta: &mut [f64],
    ) -> bool {
        d_theta.fill(0.0);
        let theta_columns = &mut d_theta[PLANT * BETA1..PLANT * (BETA1 + 2)];
        self.0.derivatives(t, x, dx, jac, theta_columns)
    }
}

/// `a(t1)` from `a` at `t0` and the transition matrix `Φ = ∂a(t1)/∂a(t0)` (`Θ̇ = 0`), by the
/// adaptive integration of [`ESTIMATION_TOLERANCES`].
pub(super) fn transition(
    plant: &DrifterPlant<'_>,
    a: &DVector<f64>,
    t0: f64,
    t1: f64,
) -> Result<(DVector<f64>, DMatrix<f64>), IdentifyError> {
    let theta = theta_of(a);
    let sys = StateAndTheta(
        plant
            .with_theta(&theta)
            .ok_or(IdentifyError::NotPhysical { theta: [theta.x, theta.y], time_s: t0 })?,
    );
    let mut s0 = DMatrix::zeros(PLANT, AUGMENTED);
    s0.view_mut((0, 0), (PLANT, PLANT)).fill_with_identity();
    let step = integrate_sensitivities_from(
        &sys,
        t0,
        &a.as_slice()[..PLANT],
        &s0,
        t1 - t0,
        t1,
        ESTIMATION_TOLERANCES.0,
        ESTIMATION_TOLERANCES.1,
    )?;
    let end = step.last().expect("a step records its end");
    let mut phi = DMatrix::identity(AUGMENTED, AUGMENTED);
    phi.view_mut((0, 0), (PLANT, AUGMENTED)).copy_from(&end.s);
    let mut next = a.clone();
    next.as_mut_slice()[..PLANT].copy_from_slice(end.x.as_slice());
    Ok((next, phi))
}
