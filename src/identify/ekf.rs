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
//! (the Joseph form keeps `P` symmetric and positive). Its tuning is the one rule of every
//! recursive estimator here ([`Tuning::rule`]): the initial state is known (as in the bound it
//! is compared with), the initial `Θ` has the standard deviation of the half-width of the
//! scenario's grid of initial estimates (0.5 for the paper's, eqs (22)–(23)), and `Θ` is
//! constant, as the plant has no process noise (it is the model the record came from).
//!
//! Reference: Simon, *Optimal State Estimation* (2006), §13.2 (the continuous–discrete EKF) and
//! §5.2 (the Joseph form).

use nalgebra::{DMatrix, DVector};

use super::error::IdentifyError;
use super::online::{self, theta_block, theta_of, Estimate, Measurement, Recursive};
pub use super::online::{Track as EkfTrack, Tuning as EkfTuning};
use super::plant::DrifterPlant;
use super::record::Record;
use crate::plane::V2;
use crate::scenario::Scenario;

/// The filter between samples: the augmented mean and covariance at the last sample.
pub struct Ekf<'a> {
    plant: DrifterPlant<'a>,
    measurement: Measurement,
    tuning: EkfTuning,
    a: DVector<f64>,
    p: DMatrix<f64>,
    t: f64,
}

impl<'a> Ekf<'a> {
    /// The filter at `t = 0` from `theta0` (the rest of `scenario` known), for records of the
    /// quantities `measured` with the noise `noise`.
    pub fn new(
        scenario: &'a Scenario,
        measured: super::Measured,
        noise: &crate::measurement::Sampled,
        theta0: &V2,
        tuning: EkfTuning,
    ) -> Result<Ekf<'a>, IdentifyError> {
        let measurement = Measurement::new(measured, noise)?;
        let plant = DrifterPlant::new(scenario)?;
        let (a, p) = online::initial(&plant, theta0, tuning);
        Ok(Ekf { plant, measurement, tuning, a, p, t: 0.0 })
    }
}

impl Recursive for Ekf<'_> {
    fn update(&mut self, t1: f64, z: &[f64; 6]) -> Result<Estimate, IdentifyError> {
        // Prediction: the plant from a_k with Θ̂_k, and its transition matrix.
        let (a, phi) = online::transition(&self.plant, &self.a, self.t, t1)?;
        self.a = a;
        self.p = &phi * &self.p * phi.transpose();
        online::add_walk(&mut self.p, self.tuning, t1 - self.t);
        // Update with the measured rows.
        let zv = self.measurement.select(z);
        self.measurement.kalman_update(&mut self.a, &mut self.p, &zv, t1)?;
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

/// Runs the filter over `record` from `theta0` (the rest of `scenario` known).
pub fn run(
    scenario: &Scenario,
    record: &Record,
    theta0: &V2,
    tuning: EkfTuning,
) -> Result<EkfTrack, IdentifyError> {
    let mut filter = Ekf::new(scenario, record.measured, &record.noise, theta0, tuning)?;
    online::drive(&mut filter, record)
}
