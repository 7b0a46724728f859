//! The paper's own suggestion (Section 5): adapt on the longitudinal position component only.
//!
//! Column 2 of `Φ` (`φ₂`, the regressor of the along-river position `p⁰₂`) is much larger than
//! column 1 (claim 10 of the reproduction report). Dropping the lateral output leaves a scalar
//! regression `y₂ = φ₂ᵀ Θ*` and the scalar-output normalized gradient
//!
//! ```text
//! ε₂ = φ₂ᵀ Θ − y₂,    Θ̇ = −Γ φ₂ ε₂ / (1 + ‖φ₂‖²)
//! ```
//!
//! which halves the arithmetic of eq (18). `A = Γ φ₂ φ₂ᵀ / (1 + ‖φ₂‖²)` is rank one at every
//! instant, so the law can converge only through the rotation of `φ₂` over time. With
//! `Γ = γ I`, `V = ‖Θ̃‖²/γ` has `V̇ = −2 ε₂² / (1 + ‖φ₂‖²) ≤ 0`.
//!
//! Reference: Section 5 of the paper; the law is eq (18) with a scalar output.

use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};

use super::registry::Law;
use super::shape::Estimator;
use crate::plane::V2;
use crate::validate::{positive, FieldError};

/// Normalized gradient on `y₂` only, with scalar gain `Γ = γ I`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Longitudinal {
    /// `γ`. Default `5·10⁵`, the paper's `Γ` (eq (24)).
    pub gain: f64,
}

impl Longitudinal {
    /// The documented default.
    pub fn defaults() -> Self {
        Longitudinal { gain: 5.0e5 }
    }
}

impl Estimator for Longitudinal {
    const SIGNAL_DIM: usize = 0;
    const AFFINE_DIM: usize = 2;

    fn name(&self) -> &'static str {
        "longitudinal"
    }

    fn homogeneous_rate(&self, phi: &Matrix2<f64>, _s: &[f64], z: &[f64], dz: &mut [f64]) {
        let phi2 = phi.column(1).into_owned();
        let r = -phi2 * (phi2.dot(&V2::new(z[0], z[1])) * self.gain / (1.0 + phi2.norm_squared()));
        dz[0] = r.x;
        dz[1] = r.y;
    }

    fn forcing(&self, phi: &Matrix2<f64>, y: &V2, _s: &[f64], dz: &mut [f64]) {
        let phi2 = phi.column(1).into_owned();
        let b = phi2 * (y.y * self.gain / (1.0 + phi2.norm_squared()));
        dz[0] += b.x;
        dz[1] += b.y;
    }

    fn euclidean_error_is_nonincreasing(&self) -> bool {
        true
    }
}

impl Law for Longitudinal {
    const LABEL: &'static str = "longitudinal output only";

    const REFERENCE: &'static str = "the paper's Section 5 suggestion, eq (18) with one output";

    fn constants(&self) -> String {
        "output y₂ only".into()
    }

    fn defaults() -> Self {
        Self::defaults()
    }

    const MAIN_GAIN: &'static str = "gain";

    fn main_gain_mut(&mut self) -> &mut f64 {
        &mut self.gain
    }

    fn validate(&self, _output_interval_s: f64) -> Result<(), FieldError> {
        positive("gain", self.gain)
    }
}
