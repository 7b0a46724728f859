//! The iterated extended Kalman filter on the augmented state `a = (p, ṗ, θ, ω, β_1, β_2)`.
//!
//! The drifter's measurement is linear in `a` (`H` picks rows), so re-linearising the
//! measurement alone changes nothing: what is nonlinear is the transition `a_{k+1} = φ(a_k)`.
//! Each sample is therefore taken by Gauss–Newton on the one-step MAP cost over `a_k`,
//!
//! ```text
//! J(a_k) = ½ ‖a_k − â_k‖²_{P_k⁻¹} + ½ ‖z_{k+1} − H φ(a_k)‖²_{R⁻¹},
//! ```
//!
//! linearising `φ` at the current iterate `a⁽ⁱ⁾` (`Φ⁽ⁱ⁾ = ∂φ/∂a` from the forward sensitivities,
//! `G = H Φ⁽ⁱ⁾`):
//!
//! ```text
//! K = P_k Gᵀ (G P_k Gᵀ + R)⁻¹,     a⁽ⁱ⁺¹⁾ = â_k + K (z − H φ(a⁽ⁱ⁾) − G (â_k − a⁽ⁱ⁾))
//! ```
//!
//! until the step in `Θ` is below [`STEP_TOLERANCE`] of `Θ`'s standard deviation (at most
//! [`MAX_ITERATIONS`]). The first iterate is the EKF's update carried back to `t_k`. Then
//! `â_{k+1} = φ(a*)` and `P_{k+1} = Φ (I − K G) P_k Φᵀ` at the last linearisation, `φ(a*)`
//! taken to first order about that linearisation's point when the iteration converged (it is
//! within the tolerance of it). Tuning: the
//! one rule of [`super::online::Tuning::rule`].
//!
//! Reference: Bell & Cathey, *The iterated Kalman filter update as a Gauss–Newton method*, IEEE
//! TAC 38 (1993); the one-step smoothing form for a nonlinear transition is the iterated
//! extended Kalman smoother of one lag (Särkkä, *Bayesian Filtering and Smoothing*, 2013, §13.2).

use nalgebra::{DMatrix, DVector};

use super::error::IdentifyError;
use super::online::{
    self, theta_block, theta_of, Estimate, Measurement, Recursive, Tuning, AUGMENTED, BETA1, BETA2,
};
use super::plant::DrifterPlant;
use super::record::Measured;
use crate::measurement::Sampled;
use crate::plane::V2;
use crate::scenario::Scenario;

/// Stop iterating when the step in `Θ` is below this fraction of `Θ`'s standard deviation.
pub const STEP_TOLERANCE: f64 = 1e-3;

/// Most Gauss–Newton iterations per sample.
pub const MAX_ITERATIONS: usize = 5;

/// The filter between samples.
pub struct Iekf<'a> {
    plant: DrifterPlant<'a>,
    measurement: Measurement,
    tuning: Tuning,
    a: DVector<f64>,
    p: DMatrix<f64>,
    t: f64,
    /// Iterations taken at the last sample.
    pub iterations: usize,
}

impl<'a> Iekf<'a> {
    /// The filter at `t = 0` from `theta0`, for records of `measured` with `noise`.
    pub fn new(
        scenario: &'a Scenario,
        measured: Measured,
        noise: &Sampled,
        theta0: &V2,
        tuning: Tuning,
    ) -> Result<Iekf<'a>, IdentifyError> {
        let measurement = Measurement::new(measured, noise)?;
        let plant = DrifterPlant::new(scenario)?;
        let (a, p) = online::initial(&plant, theta0, tuning);
        Ok(Iekf { plant, measurement, tuning, a, p, t: 0.0, iterations: 0 })
    }
}

impl Recursive for Iekf<'_> {
    fn update(&mut self, t1: f64, z: &[f64; 6]) -> Result<Estimate, IdentifyError> {
        online::add_walk(&mut self.p, self.tuning, t1 - self.t);
        let zv = self.measurement.select(z);
        let h = &self.measurement.h;
        let sigma = (self.p[(BETA1, BETA1)] + self.p[(BETA2, BETA2)]).sqrt();
        let mut iterate = self.a.clone();
        let mut last = None;
        self.iterations = 0;
        for _ in 0..MAX_ITERATIONS {
            self.iterations += 1;
            let (next, phi) = online::transition(&self.plant, &iterate, self.t, t1)?;
            let g = h * &phi;
            let s_cov = &g * &self.p * g.transpose() + &self.measurement.r;
            let s_inv =
                s_cov.try_inverse().ok_or(IdentifyError::SingularInnovation { time_s: t1 })?;
            let gain = &self.p * g.transpose() * s_inv;
            let predicted = h * &next;
            let updated = &self.a + &gain * (&zv - predicted - &g * (&self.a - &iterate));
            let step = (theta_of(&updated) - theta_of(&iterate)).norm();
            let converged = step <= STEP_TOLERANCE * sigma;
            last = Some((gain, g, phi, next, iterate, converged));
            iterate = updated;
            if converged {
                break;
            }
        }
        let (gain, g, phi, next, at, converged) = last.expect("at least one iteration");
        // Covariance of a_k given z_{k+1} (Joseph form), carried to t_{k+1} at the last
        // linearisation.
        let i_kg = DMatrix::identity(AUGMENTED, AUGMENTED) - &gain * &g;
        let smoothed =
            &i_kg * &self.p * i_kg.transpose() + &gain * &self.measurement.r * gain.transpose();
        // Converged, the final iterate is within the tolerance of the last linearisation's
        // point, and `φ` there is taken to first order about it (an error of second order in a
        // step below 10⁻³ σ); otherwise it is integrated.
        let (next, phi) = if converged {
            (next + &phi * (&iterate - at), phi)
        } else {
            online::transition(&self.plant, &iterate, self.t, t1)?
        };
        self.a = next;
        self.p = &phi * smoothed * phi.transpose();
        self.t = t1;
        Ok(Estimate { theta: theta_of(&self.a), covariance: theta_block(&self.p) })
    }

    fn state(&self) -> [f64; 6] {
        online::plant_of(&self.a)
    }

    fn follow(&mut self, log: super::plant::AngleLog) {
        self.plant.follow(log);
    }
}
