//! Which linear regressions in `Θ` the adaptation laws learn from: the translational one of
//! eqs (13)–(15), the angular one built the same way from eq (6), or both.
//!
//! # The angular regression
//!
//! Eq (6) gives the angular acceleration as a sum over the rudders of each rudder's drag times
//! its lever arm, `θ̈ = −c_d ρ / (2 I) Σ_i A_i g_iᵀ K ρ_i`, with `g_i` rudder `i`'s column of the
//! regressor of eq (10), `ρ_i` its offset from the centre of mass and `K` the matrix standing for
//! `J` ([`crate::model::Convention`]). The areas `A_i` are the same ones that give
//! `β_i = −c_d ρ A_i / (2m)` in eq (7), so `−c_d ρ A_i / (2I) = (m/I) β_i` and
//!
//! ```text
//! θ̈ = hᵀ Θ*,    h_i = (m/I) g_iᵀ K ρ_i    (units: rad·m/s² per 1/m of β_i)
//! ```
//!
//! Filtering both sides with `1/Λ(s)` as in eq (13) gives the angular counterpart of eq (15),
//!
//! ```text
//! y_θ = s²/Λ(s) (θ − θ(0)) = φ_θᵀ Θ*,    φ_θ = 1/Λ(s) h,
//! ```
//!
//! exact at all times when `θ̇(0) = 0` (for the same reason as eq (15) with `ṗ(0) = 0`).
//!
//! # One 2 × 2 regression for every law
//!
//! Every law of [`crate::estimator`] takes a 2 × 2 `Φ` (one column per output) and `y`. With the
//! angular output the regression has one column (`w φ_θ`, `w y_θ`); with both it has three,
//! `Φ_a = [Φ | w φ_θ]` and `y_a = (y, w y_θ)`. The weight `w` (m/rad, [`Regression`]) puts the
//! angular residual on the scale of the position residual; the paper has no angular regression,
//! so it is silent on `w`.
//!
//! The three-column regression is handed to the laws as the 2 × 2 factor `L` of the thin LQ
//! decomposition `Φ_a = L Q` (`Q` with orthonormal rows, computed as the QR decomposition of
//! `Φ_aᵀ`), with `y' = Q y_a`. Then `L Lᵀ = Φ_a Φ_aᵀ`, `L y' = Φ_a y_a` and `‖L‖ = ‖Φ_a‖` in the
//! Frobenius and the spectral norm, so every law that depends on the regression only through
//! `Φ Φᵀ`, `Φ y` and `‖Φ‖` (the normalized gradient, least squares, the high-order tuner, DREM,
//! whose `Δ²` and `Δ 𝒴` are `det(ΦΦᵀ)` and `det(ΦΦᵀ)(ΦΦᵀ)⁻¹Φy`, the Kreisselmeier law) behaves
//! exactly as on the stacked regression. Concurrent learning's novelty test compares successive
//! `Φ`, which depends on the factor chosen; the longitudinal law adapts on one named output and
//! accepts the translational regression only.
//!
//! # Integration
//!
//! The angular block ([`crate::simulate::AngularSignals`], nine states) is part of the
//! simulated state only when the angular output is used, so the paper's runs keep their state
//! vector and step sequence. The stacked regression makes the law converge within about a second,
//! after which its estimator block is stiff (`Γ λ_max(Φ_a Φ_aᵀ)/k²` ≈ 1 400 1/s). DOP853 at the
//! paper's tolerances then lets the superposition basis drift from homogeneity by up to 1.2e-4
//! (far inside the ball of eq (27), so convergence times are unaffected); DOPRI5 keeps it at
//! 6e-13. The tests of exact identities therefore integrate the stacked regression with DOPRI5.

use nalgebra::{Matrix2, Matrix3x2, Vector3};
use serde::{Deserialize, Serialize};

use crate::plane::V2;
use crate::validate::{positive, FieldError};

/// The outputs the laws learn from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outputs {
    /// Position only, eqs (13)–(15): the paper's choice and the default.
    #[default]
    Translational,
    /// Heading only: `y_θ = φ_θᵀ Θ*`.
    Angular,
    /// Both, stacked (three scalar equations).
    Both,
}

impl Outputs {
    /// Every choice, the paper's first.
    pub const ALL: [Outputs; 3] = [Outputs::Translational, Outputs::Angular, Outputs::Both];

    /// Kebab-case name, as in TOML.
    pub fn name(self) -> &'static str {
        match self {
            Outputs::Translational => "translational",
            Outputs::Angular => "angular",
            Outputs::Both => "both",
        }
    }

    /// True if the angular regression is built (its filters are then part of the simulated
    /// state).
    pub fn uses_angular(self) -> bool {
        self != Outputs::Translational
    }
}

/// The regression section of a scenario. Absent in TOML, it is the paper's: translational only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Regression {
    /// Which outputs the laws learn from.
    #[serde(default)]
    pub outputs: Outputs,
    /// `w`, m/rad: the weight of the angular equation against the translational ones. The
    /// paper has no angular regression and so no weight; 1 m/rad counts one radian of filtered
    /// heading as one metre of filtered position, the order of the body's size (the rudders
    /// of the `paper` preset sit 0.265 m from the centre of mass).
    #[serde(default = "default_weight")]
    pub angular_weight_m_per_rad: f64,
}

fn default_weight() -> f64 {
    1.0
}

impl Default for Regression {
    fn default() -> Self {
        Regression { outputs: Outputs::Translational, angular_weight_m_per_rad: default_weight() }
    }
}

impl Regression {
    /// The same with other outputs.
    pub fn with_outputs(outputs: Outputs) -> Self {
        Regression { outputs, ..Regression::default() }
    }

    /// True for the paper's regression (what a scenario without the section means).
    pub fn is_paper(&self) -> bool {
        *self == Regression::default()
    }

    /// Checks the weight; the field is named relative to the scenario.
    pub fn validate(&self) -> Result<(), FieldError> {
        positive("regression.angular_weight_m_per_rad", self.angular_weight_m_per_rad)
    }

    /// The 2 × 2 regression the laws see, from the translational `(Φ, y)` of eq (13) and the
    /// angular `(φ_θ, y_θ)` (see the module documentation).
    #[inline]
    pub fn combine(
        &self,
        phi: &Matrix2<f64>,
        y: &V2,
        phi_theta: &V2,
        y_theta: f64,
    ) -> (Matrix2<f64>, V2) {
        let w = self.angular_weight_m_per_rad;
        match self.outputs {
            Outputs::Translational => (*phi, *y),
            Outputs::Angular => {
                (Matrix2::from_columns(&[phi_theta * w, V2::zeros()]), V2::new(w * y_theta, 0.0))
            }
            Outputs::Both => {
                // Φ_aᵀ = Q̃ R  ⇒  Φ_a = Rᵀ Q̃ᵀ: L = Rᵀ, y' = Q̃ᵀ y_a.
                let a = Matrix3x2::new(
                    phi[(0, 0)],
                    phi[(1, 0)],
                    phi[(0, 1)],
                    phi[(1, 1)],
                    w * phi_theta.x,
                    w * phi_theta.y,
                );
                let ya = Vector3::new(y.x, y.y, w * y_theta);
                let qr = a.qr();
                (qr.r().transpose(), qr.q().transpose() * ya)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn translational_regression_is_passed_through_unchanged() {
        let phi = Matrix2::new(1.0, 2.0, 3.0, 4.0);
        let y = V2::new(5.0, 6.0);
        let r = Regression::default();
        assert_eq!(r.combine(&phi, &y, &V2::new(7.0, 8.0), 9.0), (phi, y));
    }

    #[test]
    fn stacked_regression_keeps_its_normal_equations() {
        let phi = Matrix2::new(0.3, -1.2, 0.7, 2.5);
        let y = V2::new(-0.4, 1.1);
        let (pt, yt) = (V2::new(0.9, -0.2), 0.35);
        let r = Regression { outputs: Outputs::Both, angular_weight_m_per_rad: 2.0 };
        let (l, yl) = r.combine(&phi, &y, &pt, yt);
        let gram = phi * phi.transpose() + pt * pt.transpose() * 4.0;
        let proj = phi * y + pt * (4.0 * yt);
        assert_relative_eq!(l * l.transpose(), gram, epsilon = 1e-12);
        assert_relative_eq!(l * yl, proj, epsilon = 1e-12);
        assert_relative_eq!(l.norm(), gram.trace().sqrt(), epsilon = 1e-12);
    }
}
