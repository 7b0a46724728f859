//! The high-order tuner (HOT) of Gaudio, Annaswamy et al., in continuous time with
//! normalization.
//!
//! ```text
//! N_t = 1 + μ ‖Φ‖_F²
//! ϑ̇  = −(γ / N_t) Φ ε(Θ)                ε = Φᵀ Θ − y   (eq (17))
//! Θ̇  = −β N_t (Θ − ϑ)
//! ϑ(0) = Θ(0) = Θ0
//! ```
//!
//! The gradient step acts on the auxiliary `ϑ`, and `Θ` follows `ϑ` through a first-order
//! filter whose bandwidth `β N_t` grows with the regressor. Stacked, `z = [Θ; ϑ]` obeys
//! `ż = −A z + b` with `A = [β N_t I, −β N_t I; (γ/N_t) Φ Φᵀ, 0]` and `b = [0; (γ/N_t) Φ y]`,
//! and `z(0) = [Θ0; Θ0]` is linear in `Θ0`.
//!
//! With `V = (‖ϑ − Θ*‖² + ‖Θ − ϑ‖²)/γ`, completing the square gives
//! `V̇ ≤ −‖ε‖²/N_t` whenever `N_t² ≥ (2γ/β) ‖Φ‖₂²`, which `μ ≥ 2γ/β` guarantees; so `V` never
//! grows. This bound was derived here, not copied: the cited papers state the algorithm and the
//! condition `μ ≥ 2γ/β` in their own notation, and the placement of `N_t` above follows the
//! continuous-time form of the second reference; it was not checked verbatim against the
//! papers. The test `high_order_tuner_lyapunov_function_never_increases` checks `V̇ ≤ 0` on
//! random regressors.
//!
//! References: J. E. Gaudio, A. M. Annaswamy, M. A. Bolender, E. Lavretsky, T. E. Gibson, "A
//! Class of High Order Tuners for Adaptive Systems", IEEE Control Systems Letters 5(2), 2021;
//! J. E. Gaudio, T. E. Gibson, A. M. Annaswamy, M. A. Bolender, "Provably Correct Learning
//! Algorithms in the Presence of Time-Varying Features Using a Variational Perspective",
//! arXiv:1903.04666; the paper's own pointer, Gaudio et al. (2020), arXiv:2005.01529.

use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};

use super::registry::Law;
use super::shape::{prediction_error, Estimator};
use crate::plane::V2;
use crate::validate::{non_negative, positive, FieldError};

/// The high-order tuner with gains `γ`, `β`, `μ`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HighOrderTuner {
    /// `γ`, the gradient gain on `ϑ`. Default `5·10⁵`, the paper's `Γ` (eq (24)).
    pub gamma: f64,
    /// `β`, 1/s: bandwidth of `Θ` following `ϑ`. Default `10³`.
    pub beta_1_s: f64,
    /// `μ` in `N_t = 1 + μ ‖Φ‖_F²`. Default `2γ/β = 10³`, the smallest value for which the
    /// Lyapunov bound of the module documentation holds for every regressor.
    pub mu: f64,
}

impl HighOrderTuner {
    /// The documented defaults (see the fields).
    pub fn defaults() -> Self {
        HighOrderTuner { gamma: 5.0e5, beta_1_s: 1.0e3, mu: 1.0e3 }
    }

    /// `N_t`.
    #[inline]
    pub fn n_t(&self, phi: &Matrix2<f64>) -> f64 {
        1.0 + self.mu * phi.norm_squared()
    }

    /// `V = (‖ϑ − Θ*‖² + ‖Θ − ϑ‖²)/γ` for `z = [Θ; ϑ]`.
    pub fn lyapunov(&self, z: &[f64], theta_star: &V2) -> f64 {
        let (theta, vartheta) = (V2::new(z[0], z[1]), V2::new(z[2], z[3]));
        ((vartheta - theta_star).norm_squared() + (theta - vartheta).norm_squared()) / self.gamma
    }
}

impl Estimator for HighOrderTuner {
    const SIGNAL_DIM: usize = 0;
    const AFFINE_DIM: usize = 4;

    fn name(&self) -> &'static str {
        "high-order-tuner"
    }

    fn initial_affine(&self, theta0: &V2, z: &mut [f64]) {
        z[..4].copy_from_slice(&[theta0.x, theta0.y, theta0.x, theta0.y]);
    }

    fn homogeneous_rate(&self, phi: &Matrix2<f64>, _s: &[f64], z: &[f64], dz: &mut [f64]) {
        let (theta, vartheta) = (V2::new(z[0], z[1]), V2::new(z[2], z[3]));
        let n = self.n_t(phi);
        let d_theta = -(theta - vartheta) * (self.beta_1_s * n);
        let d_vartheta = -phi * prediction_error(phi, &V2::zeros(), &theta) * (self.gamma / n);
        dz[..4].copy_from_slice(&[d_theta.x, d_theta.y, d_vartheta.x, d_vartheta.y]);
    }

    fn forcing(&self, phi: &Matrix2<f64>, y: &V2, _s: &[f64], dz: &mut [f64]) {
        let b = phi * y * (self.gamma / self.n_t(phi));
        dz[2] += b.x;
        dz[3] += b.y;
    }
}

impl Law for HighOrderTuner {
    const LABEL: &'static str = "high-order tuner";

    const REFERENCE: &'static str =
        "reconstructed, not verbatim; Lyapunov bound checked by a property test";

    fn constants(&self) -> String {
        format!("β = {} 1/s, μ = {}", self.beta_1_s, self.mu)
    }

    fn defaults() -> Self {
        Self::defaults()
    }

    const MAIN_GAIN: &'static str = "gamma";

    fn main_gain_mut(&mut self) -> &mut f64 {
        &mut self.gamma
    }

    /// `μ = 2γ/β` follows `γ`, so that the stability condition keeps holding.
    fn scale_main_gain(&mut self, factor: f64) {
        self.gamma *= factor;
        self.mu = 2.0 * self.gamma / self.beta_1_s;
    }

    fn validate(&self, _output_interval_s: f64) -> Result<(), FieldError> {
        positive("gamma", self.gamma)?;
        positive("beta_1_s", self.beta_1_s)?;
        non_negative("mu", self.mu)
    }
}
