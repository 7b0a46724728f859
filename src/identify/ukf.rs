//! The unscented Kalman filter on the augmented state `a = (p, ṗ, θ, ω, β_1, β_2)` (joint state
//! and parameter estimation): no Jacobians, the full nonlinear transition for every sigma point.
//!
//! With `n = 8` and the scaled unscented transform at `α = 1`, `β = 0`, `κ = 0` (so `λ = 0`):
//! the `2n` sigma points `χ_{±i} = â ± √n · col_i(√P)` with weights `1/(2n)` and none on the
//! mean, so that every weight is positive and the predicted covariance
//!
//! ```text
//! a⁻ = Σ w_i φ(χ_i),     P⁻ = Σ w_i (φ(χ_i) − a⁻)(φ(χ_i) − a⁻)ᵀ + Q Δt
//! ```
//!
//! stays positive semi-definite. `√P` is the symmetric square root from the eigen-decomposition
//! (the plant block of `P` is nearly singular: the initial state is known, and what uncertainty it
//! gets comes from `Θ`'s two directions). The measurement is linear, so the update is the Kalman
//! update, exact for the predicted mean and covariance. Each `φ(χ_i)` integrates the plant alone
//! by fixed-step fourth-order Runge–Kutta ([`super::sensitivity::FIXED_STEP_S`]), so that the
//! points see the same discretisation. Tuning: the one rule of [`super::online::Tuning::rule`].
//!
//! A sigma point whose `β_i` would leave the physical half-line `β < 0` (a rudder of no area or
//! less: a wide prior on a drifter with a small rudder) is moved onto it, to
//! [`PHYSICAL_MARGIN`] × the mean's `β_i`, before it is propagated: the projection of sigma
//! points onto the constraint set (Kandepu, Foss & Imsland, *Applying the unscented Kalman
//! filter for nonlinear state estimation*, J. Process Control 18, 2008). It only moves points
//! the plant could not integrate at all; a mean outside the physical set is still an error.
//!
//! No crate was used: `kalmanfilt` 0.3 and `adskalman` 0.18 hold linear filters only, and `ukf`
//! 0.1.2 builds on `ndarray` 0.14 and a single example's interfaces.
//!
//! References: Julier & Uhlmann, *Unscented filtering and nonlinear estimation*, Proc. IEEE 92
//! (2004); Wan & van der Merwe, *The unscented Kalman filter for nonlinear estimation* (2000),
//! for the joint state–parameter form.

use nalgebra::{DMatrix, DVector};

use super::error::IdentifyError;
use super::online::{
    self, theta_block, theta_of, Estimate, Measurement, Recursive, Tuning, AUGMENTED, PLANT,
};
use super::plant::{DrifterPlant, PlantOnly};
use super::record::Measured;
use super::sensitivity::sensitivities_at_fixed_step_from;
use crate::measurement::Sampled;
use crate::plane::V2;
use crate::scenario::Scenario;

/// Where a sigma point outside the physical set is put, as a fraction of the mean's `β_i`: a
/// rudder of a hundredth of the estimate's area.
pub const PHYSICAL_MARGIN: f64 = 0.01;

/// The filter between samples.
pub struct Ukf<'a> {
    plant: DrifterPlant<'a>,
    measurement: Measurement,
    tuning: Tuning,
    a: DVector<f64>,
    p: DMatrix<f64>,
    t: f64,
}

impl<'a> Ukf<'a> {
    /// The filter at `t = 0` from `theta0`, for records of `measured` with `noise`.
    pub fn new(
        scenario: &'a Scenario,
        measured: Measured,
        noise: &Sampled,
        theta0: &V2,
        tuning: Tuning,
    ) -> Result<Ukf<'a>, IdentifyError> {
        let measurement = Measurement::new(measured, noise)?;
        let plant = DrifterPlant::new(scenario)?;
        let (a, p) = online::initial(&plant, theta0, tuning);
        Ok(Ukf { plant, measurement, tuning, a, p, t: 0.0 })
    }

    /// `φ(χ)`: the sigma point carried from the last sample to `t1`.
    fn propagate(&self, chi: &DVector<f64>, t1: f64) -> Result<DVector<f64>, IdentifyError> {
        let theta = theta_of(chi);
        let plant = self
            .plant
            .with_theta(&theta)
            .ok_or(IdentifyError::NotPhysical { theta: [theta.x, theta.y], time_s: self.t })?;
        let s0 = DMatrix::zeros(PLANT, 0);
        let end = sensitivities_at_fixed_step_from(
            &PlantOnly(plant),
            self.t,
            &chi.as_slice()[..PLANT],
            &s0,
            &[t1],
        )?;
        let mut out = chi.clone();
        out.as_mut_slice()[..PLANT].copy_from_slice(end[0].x.as_slice());
        Ok(out)
    }
}

impl Ukf<'_> {
    /// Moves a sigma point's `β_i ≥ 0` to [`PHYSICAL_MARGIN`] × the mean's `β_i` when the mean's
    /// is physical (see the module documentation); other points are left as they are.
    fn project(&self, chi: &mut DVector<f64>) {
        if self.plant.with_theta(&theta_of(chi)).is_some() {
            return;
        }
        let mean = theta_of(&self.a);
        for i in 0..2 {
            if chi[PLANT + i] >= 0.0 && mean[i] < 0.0 {
                chi[PLANT + i] = PHYSICAL_MARGIN * mean[i];
            }
        }
    }
}

/// The symmetric square root of a positive semi-definite matrix (negative rounding clipped).
fn sqrt_psd(p: &DMatrix<f64>) -> DMatrix<f64> {
    let sym = 0.5 * (p + p.transpose());
    let eig = sym.symmetric_eigen();
    let roots = eig.eigenvalues.map(|l| l.max(0.0).sqrt());
    &eig.eigenvectors * DMatrix::from_diagonal(&roots) * eig.eigenvectors.transpose()
}

impl Recursive for Ukf<'_> {
    fn update(&mut self, t1: f64, z: &[f64; 6]) -> Result<Estimate, IdentifyError> {
        let n = AUGMENTED;
        let spread = sqrt_psd(&self.p) * (n as f64).sqrt();
        let w = 1.0 / (2 * n) as f64;
        let mut points = Vec::with_capacity(2 * n);
        for i in 0..n {
            for sign in [1.0, -1.0] {
                let mut chi = &self.a + sign * spread.column(i);
                self.project(&mut chi);
                points.push(self.propagate(&chi, t1)?);
            }
        }
        let mean = points.iter().fold(DVector::zeros(n), |acc, x| acc + x * w);
        let mut p = DMatrix::zeros(n, n);
        for x in &points {
            let d = x - &mean;
            p += w * &d * d.transpose();
        }
        online::add_walk(&mut p, self.tuning, t1 - self.t);
        self.a = mean;
        self.p = p;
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
