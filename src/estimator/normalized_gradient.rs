//! The paper's adaptation law: the normalized gradient, eqs (16)–(20).
//!
//!
//! ```text
//! ŷ = Φᵀ Θ                         (16)
//! ε = ŷ − y                        (17)
//! Θ̇ = −Γ Φ ε / k²                  (18)
//! k² = 1 + ‖Φ‖²                    (19)
//! Θ(t) = Θ0 + ∫ Θ̇ dt               (20)
//! ```
//!
//! `Φ` is 2×2 here (row `i` belongs to `β_i`, column `j` to position component `j`), so eq (19)
//! needs a matrix norm, which the paper does not name. The default is the Frobenius norm,
//! `‖Φ‖_F² = Σ Φ_ij²`: it is what the scalar normalisation `1 + φᵀφ` becomes when the two
//! regressor vectors of Section 3 are stacked into one, so each position component is normalised
//! exactly as a scalar-output gradient law would be. The spectral norm is available as
//! [`RegressorNorm::Spectral`]; it is never larger than the Frobenius norm, so it normalises less.
//!
//! With `Θ̃ = Θ − Θ*` and `y = ΦᵀΘ*`, `V = Θ̃ᵀ Γ⁻¹ Θ̃` has `V̇ = −2 ‖Φᵀ Θ̃‖² / k² ≤ 0` for any
//! symmetric positive-definite `Γ`: the weighted error can never grow.
//!
//! Reference: P. A. Ioannou and J. Sun, *Robust Adaptive Control*, Prentice Hall, 1996, Ch. 4;
//! eqs (16)–(20) and (24) of the paper.

use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};

use super::registry::Law;
use super::shape::Estimator;
use crate::plane::V2;
use crate::validate::{positive, FieldError};

/// Which matrix norm `‖Φ‖` eq (19) uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RegressorNorm {
    /// `‖Φ‖_F² = Σ Φ_ij²` (default; see the module documentation).
    #[default]
    Frobenius,
    /// Largest singular value of `Φ`.
    Spectral,
}

impl RegressorNorm {
    /// `‖Φ‖²` under this norm.
    pub fn squared(self, phi: &Matrix2<f64>) -> f64 {
        match self {
            RegressorNorm::Frobenius => phi.norm_squared(),
            RegressorNorm::Spectral => {
                // Largest eigenvalue of the symmetric 2×2 matrix ΦᵀΦ, in closed form.
                let g = phi.transpose() * phi;
                let half_trace = 0.5 * (g[(0, 0)] + g[(1, 1)]);
                let det = g[(0, 0)] * g[(1, 1)] - g[(0, 1)] * g[(1, 0)];
                half_trace + (half_trace * half_trace - det).max(0.0).sqrt()
            }
        }
    }
}

/// The paper's normalized gradient law, eqs (16)–(20), with a diagonal gain `Γ`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NormalizedGradient {
    /// Diagonal of `Γ` (eq (24): `5·10⁵ I₂`). Both entries must be positive.
    #[serde(deserialize_with = "crate::validate::exactly")]
    pub gain_diagonal: [f64; 2],
    /// Norm used in `k² = 1 + ‖Φ‖²`, eq (19).
    #[serde(default)]
    pub norm: RegressorNorm,
}

impl NormalizedGradient {
    /// `Γ = 5·10⁵ I₂` (eq (24)) with the Frobenius norm.
    pub fn eq24() -> Self {
        NormalizedGradient { gain_diagonal: [5.0e5, 5.0e5], norm: RegressorNorm::Frobenius }
    }

    /// `Γ` as a matrix.
    pub fn gain(&self) -> Matrix2<f64> {
        Matrix2::new(self.gain_diagonal[0], 0.0, 0.0, self.gain_diagonal[1])
    }

    /// `ε = Φᵀ Θ − y`, eqs (16)–(17).
    #[inline]
    pub fn prediction_error(phi: &Matrix2<f64>, y: &V2, theta: &V2) -> V2 {
        phi.transpose() * theta - y
    }

    /// `Θ̇` of eq (18).
    #[inline]
    pub fn theta_rate(&self, phi: &Matrix2<f64>, y: &V2, theta: &V2) -> V2 {
        let eps = Self::prediction_error(phi, y, theta);
        let k2 = 1.0 + self.norm.squared(phi);
        let g = phi * eps / k2;
        V2::new(-self.gain_diagonal[0] * g.x, -self.gain_diagonal[1] * g.y)
    }
}

impl Estimator for NormalizedGradient {
    const SIGNAL_DIM: usize = 0;
    const AFFINE_DIM: usize = 2;

    fn name(&self) -> &'static str {
        "normalized-gradient"
    }

    /// `−Γ Φ Φᵀ Θ / k²`.
    #[inline]
    fn homogeneous_rate(&self, phi: &Matrix2<f64>, _s: &[f64], z: &[f64], dz: &mut [f64]) {
        let rate = self.theta_rate(phi, &V2::zeros(), &V2::new(z[0], z[1]));
        dz[0] = rate.x;
        dz[1] = rate.y;
    }

    /// `Γ Φ y / k²`.
    #[inline]
    fn forcing(&self, phi: &Matrix2<f64>, y: &V2, _s: &[f64], dz: &mut [f64]) {
        let k2 = 1.0 + self.norm.squared(phi);
        let b = phi * y / k2;
        dz[0] += self.gain_diagonal[0] * b.x;
        dz[1] += self.gain_diagonal[1] * b.y;
    }

    /// With `Γ = γ I`, `‖Θ̃‖² = γ V` and `V̇ ≤ 0` (module documentation).
    fn euclidean_error_is_nonincreasing(&self) -> bool {
        self.gain_diagonal[0] == self.gain_diagonal[1]
    }
}

impl Law for NormalizedGradient {
    const LABEL: &'static str = "normalized gradient (paper)";

    const REFERENCE: &'static str = "the paper, eqs (16)–(20)";

    fn constants(&self) -> String {
        "Frobenius norm in k²".into()
    }

    fn defaults() -> Self {
        Self::eq24()
    }

    const MAIN_GAIN: &'static str = "gain_diagonal";

    /// The first diagonal entry of `Γ` (eq (24) makes both equal).
    fn main_gain_mut(&mut self) -> &mut f64 {
        &mut self.gain_diagonal[0]
    }

    /// Both diagonal entries of `Γ` scale.
    fn scale_main_gain(&mut self, factor: f64) {
        self.gain_diagonal = self.gain_diagonal.map(|g| g * factor);
    }

    fn validate(&self, _output_interval_s: f64) -> Result<(), FieldError> {
        positive("gain_diagonal[0]", self.gain_diagonal[0])?;
        positive("gain_diagonal[1]", self.gain_diagonal[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn true_parameters_are_an_equilibrium() {
        let phi = Matrix2::new(0.3, -0.1, 0.2, 0.5);
        let theta_star = V2::new(-4.2, -3.8);
        let y = phi.transpose() * theta_star;
        let rate = NormalizedGradient::eq24().theta_rate(&phi, &y, &theta_star);
        assert_relative_eq!(rate, V2::zeros(), epsilon = 1e-9);
    }

    #[test]
    fn hand_computed_rate() {
        // Φ = diag(1, 2), y = 0, Θ = (1, 1): ε = (1, 2), ΦΦᵀ... Φε = (1, 4), k² = 1 + 5 = 6.
        let est = NormalizedGradient { gain_diagonal: [6.0, 12.0], norm: RegressorNorm::Frobenius };
        let rate =
            est.theta_rate(&Matrix2::new(1.0, 0.0, 0.0, 2.0), &V2::zeros(), &V2::new(1.0, 1.0));
        assert_relative_eq!(rate, V2::new(-1.0, -8.0), epsilon = 1e-12);
    }

    #[test]
    fn spectral_norm_is_largest_singular_value_and_below_frobenius() {
        let phi = Matrix2::new(3.0, 0.0, 4.0, 5.0);
        let sv: nalgebra::Vector2<f64> = phi.singular_values();
        let largest = sv[0].max(sv[1]);
        assert_relative_eq!(
            RegressorNorm::Spectral.squared(&phi),
            largest * largest,
            epsilon = 1e-10
        );
        assert!(RegressorNorm::Spectral.squared(&phi) <= RegressorNorm::Frobenius.squared(&phi));
    }
}
