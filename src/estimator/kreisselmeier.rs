//! The integral adaptive law (Kreisselmeier's filter estimator).
//!
//! The information of eq (15) is accumulated by the same filters as DREM's extension with
//! `ρ = 1`, and the estimate follows the gradient of the accumulated squared error
//! `½ Θ̃ᵀ Ω Θ̃`:
//!
//! ```text
//! Ω̇ = −a Ω + Φ Φᵀ / k²,   Ẏ = −a Y + Φ y / k²,   Ω(0) = 0, Y(0) = 0
//! Θ̇ = −Γ_I (Ω Θ − Y)
//! ```
//!
//! So `A = Γ_I Ω`, `b = Γ_I Y`. With `V = Θ̃ᵀ Γ_I⁻¹ Θ̃`, `V̇ = −2 Θ̃ᵀ Ω Θ̃ ≤ 0`: with
//! `Γ_I = γ I` the Euclidean error never grows. With `a = 0` the memory is never lost: once
//! `∫ Φ Φᵀ / k²` has become positive definite (interval excitation), the error decays
//! exponentially even after the regressor has died out, which is exactly what the paper's
//! drifting regressor calls for.
//!
//! References: G. Kreisselmeier, "Adaptive observers with exponential rate of convergence",
//! IEEE TAC 22(1), 1977; P. A. Ioannou and J. Sun, *Robust Adaptive Control*, 1996, §4.3.5
//! (integral adaptive law, written there with `R = Ω`, `Q = −Y`).

use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};

use super::registry::Law;
use super::shape::{mat, normaliser, put_mat, Estimator};
use crate::plane::V2;
use crate::validate::{non_negative, positive, FieldError};

/// The integral adaptive law with scalar gain `Γ_I = γ I` and forgetting `a`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Kreisselmeier {
    /// `γ` in `Γ_I = γ I`. Default `5·10⁵`, the paper's `Γ` (eq (24)): at the first instant the
    /// law then moves exactly as fast as the baseline would after integrating the same data.
    pub gain: f64,
    /// Forgetting `a`, 1/s. Default 0 (keep all information).
    pub forgetting_1_s: f64,
}

impl Kreisselmeier {
    /// The documented defaults (see the fields).
    pub fn defaults() -> Self {
        Kreisselmeier { gain: 5.0e5, forgetting_1_s: 0.0 }
    }
}

impl Estimator for Kreisselmeier {
    /// `[Ω (row-major); Y]`.
    const SIGNAL_DIM: usize = 6;
    const AFFINE_DIM: usize = 2;

    fn name(&self) -> &'static str {
        "kreisselmeier"
    }

    fn signal_derivative(&self, phi: &Matrix2<f64>, y: &V2, s: &[f64], ds: &mut [f64]) {
        let k2 = normaliser(phi);
        let a = self.forgetting_1_s;
        put_mat(&(-mat(s) * a + phi * phi.transpose() / k2), ds);
        let d_y = -V2::new(s[4], s[5]) * a + phi * y / k2;
        ds[4] = d_y.x;
        ds[5] = d_y.y;
    }

    fn homogeneous_rate(&self, _phi: &Matrix2<f64>, s: &[f64], z: &[f64], dz: &mut [f64]) {
        let r = -mat(s) * V2::new(z[0], z[1]) * self.gain;
        dz[0] = r.x;
        dz[1] = r.y;
    }

    fn forcing(&self, _phi: &Matrix2<f64>, _y: &V2, s: &[f64], dz: &mut [f64]) {
        dz[0] += self.gain * s[4];
        dz[1] += self.gain * s[5];
    }

    /// `A = γ Ω` is symmetric positive semi-definite.
    fn euclidean_error_is_nonincreasing(&self) -> bool {
        true
    }
}

impl Law for Kreisselmeier {
    const LABEL: &'static str = "Kreisselmeier (integral)";

    const REFERENCE: &'static str = "Ioannou & Sun §4.3.5 (form); V̇ ≤ 0 checked along trajectories";

    fn constants(&self) -> String {
        format!("a = {} 1/s", self.forgetting_1_s)
    }

    fn defaults() -> Self {
        Self::defaults()
    }

    const MAIN_GAIN: &'static str = "gain";

    fn main_gain_mut(&mut self) -> &mut f64 {
        &mut self.gain
    }

    fn validate(&self, _output_interval_s: f64) -> Result<(), FieldError> {
        positive("gain", self.gain)?;
        non_negative("forgetting_1_s", self.forgetting_1_s)
    }
}
