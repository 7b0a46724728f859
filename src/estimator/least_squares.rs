//! Normalized least squares with exponential forgetting and a bounded gain.
//!
//! ```text
//! Θ̇ = −P Φ ε / k²
//! Ṗ = β (1 − ‖P‖_F / R0) P − P Φ Φᵀ P / k²,      P(0) = P0,  ‖P0‖_F < R0
//! ```
//!
//! with the paper's `ε` and `k²` (eqs (17), (19)). The forgetting rate fades smoothly as `P`
//! approaches the bound (the bounded-gain forgetting of Slotine and Li), and the information
//! term `−P Φ Φᵀ P / k²` is negative semi-definite, so `‖P‖_F`, hence `λ_max(P)`, stays below
//! `R0` while the law keeps learning. The textbook alternative switches forgetting off when
//! `λ_max(P)` reaches `R0`; that makes the right-hand side discontinuous on the bound, and the
//! error-controlled integrator then chatters there (measured: more than 10⁶ steps in 15 s of
//! the paper's cases), so it is not used. `P` is a functional of `Φ` alone (signal state), so
//! `Θ̇ = −A Θ + b` with `A = P Φ Φᵀ / k²`, `b = P Φ y / k²`.
//!
//! Without forgetting (`β = 0`), `d/dt (P⁻¹ Θ̃) = 0`, hence `Θ̃(t) = P(t) P0⁻¹ Θ̃(0)` and
//! `M(t) = [I + P0 ∫ Φ Φᵀ / k² dt]⁻¹`; the tests check this closed form.
//!
//! The information term is written `P Φ Φᵀ P`; rounding makes it very slightly asymmetric, so
//! the rate is symmetrised before it is integrated.
//!
//! Reference: P. A. Ioannou and J. Sun, *Robust Adaptive Control*, Prentice Hall, 1996,
//! §4.3.6 (least squares with forgetting factor, eqs (4.3.78)–(4.3.80), and the modified law
//! with the bound `R0`); J.-J. E. Slotine, W. Li, *Applied Nonlinear Control*, Prentice Hall,
//! 1991, §8.7 (bounded-gain forgetting).

use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};

use super::registry::Law;
use super::shape::{mat, normaliser, put_mat, Estimator};
use crate::plane::V2;
use crate::validate::{invalid, non_negative, positive, FieldError};

/// Least squares with forgetting factor `β` and gain bound `R0`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeastSquares {
    /// `P(0) = p0 I`. Default `5·10⁵`, the paper's `Γ` (eq (24)), so that the law starts out
    /// identical to the baseline.
    pub initial_gain: f64,
    /// Forgetting factor `β`, 1/s. Default 1: the regressor's informative window is a few
    /// seconds long (Fig 7), so older data should fade on that scale.
    pub forgetting_1_s: f64,
    /// Bound `R0` on `‖P‖_F` (so on `λ_max(P)`). Default `10⁸`, 200 times `P(0)`: forgetting
    /// may raise the gain a long way in directions the regressor no longer excites.
    pub gain_bound: f64,
}

impl LeastSquares {
    /// The documented defaults (see the fields).
    pub fn defaults() -> Self {
        LeastSquares { initial_gain: 5.0e5, forgetting_1_s: 1.0, gain_bound: 1.0e8 }
    }
}

impl Estimator for LeastSquares {
    const SIGNAL_DIM: usize = 4;
    const AFFINE_DIM: usize = 2;

    fn name(&self) -> &'static str {
        "least-squares"
    }

    fn initial_signal(&self, s: &mut [f64]) {
        put_mat(&(Matrix2::identity() * self.initial_gain), s);
    }

    fn signal_derivative(&self, phi: &Matrix2<f64>, _y: &V2, s: &[f64], ds: &mut [f64]) {
        let p = mat(s);
        let pphi = p * phi;
        let info = pphi * pphi.transpose() / normaliser(phi);
        let forgetting = p * (self.forgetting_1_s * (1.0 - p.norm() / self.gain_bound));
        let rate = forgetting - info;
        put_mat(&(0.5 * (rate + rate.transpose())), ds);
    }

    fn homogeneous_rate(&self, phi: &Matrix2<f64>, s: &[f64], z: &[f64], dz: &mut [f64]) {
        let r = -(mat(s) * phi) * (phi.transpose() * V2::new(z[0], z[1])) / normaliser(phi);
        dz[0] = r.x;
        dz[1] = r.y;
    }

    fn forcing(&self, phi: &Matrix2<f64>, y: &V2, s: &[f64], dz: &mut [f64]) {
        let b = mat(s) * phi * y / normaliser(phi);
        dz[0] += b.x;
        dz[1] += b.y;
    }
}

impl Law for LeastSquares {
    const LABEL: &'static str = "least squares, forgetting";

    const REFERENCE: &'static str = "Ioannou & Sun §4.3.6; closed form for β = 0 checked by a test";

    fn constants(&self) -> String {
        format!("β = {} 1/s, R0 = {:e}, smooth bound", self.forgetting_1_s, self.gain_bound)
    }

    fn defaults() -> Self {
        Self::defaults()
    }

    const MAIN_GAIN: &'static str = "initial_gain";

    fn main_gain_mut(&mut self) -> &mut f64 {
        &mut self.initial_gain
    }

    fn validate(&self, _output_interval_s: f64) -> Result<(), FieldError> {
        positive("initial_gain", self.initial_gain)?;
        non_negative("forgetting_1_s", self.forgetting_1_s)?;
        positive("gain_bound", self.gain_bound)?;
        if self.initial_gain * std::f64::consts::SQRT_2 >= self.gain_bound {
            return invalid(
                "initial_gain",
                format!(
                    "‖P(0)‖_F = √2 · initial_gain must be below gain_bound ({})",
                    self.gain_bound
                ),
            );
        }
        Ok(())
    }
}
