//! The stable filter `Λ(s) = s² + λ1 s + λ2` of eq (11) and the signals of eqs (12)–(15).
//!
//! One scalar block realizes `1/Λ(s)` in controllable canonical form, with input `u`:
//!
//! ```text
//! ż1 = z2
//! ż2 = u − λ2 z1 − λ1 z2
//! 1/Λ(s) u = z1,    s/Λ(s) u = z2,    s²/Λ(s) u = ż2 = u − λ2 z1 − λ1 z2
//! ```
//!
//! So `y = s²/Λ(s) p` (eq (13)) is read off a block driven by the measured position alone, with
//! no acceleration, and `Φ = 1/Λ(s) [...]` is `z1` of blocks driven by the regressor entries.
//! All blocks start from zero, which is what the transfer-function notation of eq (12) means.
//! With `p(0) = ṗ(0) = 0` (Section 4) the identity `y = Φᵀ Θ*` of eq (15) then holds at all
//! times, not only asymptotically.

use serde::{Deserialize, Serialize};

/// Coefficients of `Λ(s) = s² + λ1 s + λ2`, eq (11). Both must be positive (Hurwitz).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lambda {
    /// `λ1`, 1/s.
    pub lambda1: f64,
    /// `λ2`, 1/s².
    pub lambda2: f64,
}

impl Lambda {
    /// `Λ(s) = s² + s + 1`, eq (25).
    pub fn eq25() -> Self {
        Lambda { lambda1: 1.0, lambda2: 1.0 }
    }

    /// True iff both roots of `Λ` have negative real part: for a monic quadratic, iff
    /// `λ1 > 0` and `λ2 > 0`.
    pub fn is_hurwitz(&self) -> bool {
        self.lambda1 > 0.0 && self.lambda2 > 0.0
    }

    /// `|1/Λ(jω)|`.
    pub fn inverse_magnitude(&self, omega: f64) -> f64 {
        let re = self.lambda2 - omega * omega;
        let im = self.lambda1 * omega;
        1.0 / re.hypot(im)
    }
}

/// State `(z1, z2)` of one `1/Λ(s)` block.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FilterState {
    /// `z1 = 1/Λ(s) u`.
    pub z1: f64,
    /// `z2 = s/Λ(s) u`.
    pub z2: f64,
}

impl FilterState {
    /// `(ż1, ż2)` for input `u`.
    #[inline]
    pub fn derivative(&self, lambda: &Lambda, u: f64) -> FilterState {
        FilterState { z1: self.z2, z2: self.second_derivative_output(lambda, u) }
    }

    /// `1/Λ(s) u`.
    #[inline]
    pub fn output(&self) -> f64 {
        self.z1
    }

    /// `s²/Λ(s) u = u − λ2 z1 − λ1 z2`.
    #[inline]
    pub fn second_derivative_output(&self, lambda: &Lambda, u: f64) -> f64 {
        u - lambda.lambda2 * self.z1 - lambda.lambda1 * self.z2
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn eq25_filter_has_unit_dc_gain_and_known_resonance() {
        let l = Lambda::eq25();
        assert!(l.is_hurwitz());
        assert_relative_eq!(l.inverse_magnitude(0.0), 1.0);
        // |1/Λ(j)| = 1/|1 − 1 + j| = 1.
        assert_relative_eq!(l.inverse_magnitude(1.0), 1.0);
        assert_relative_eq!(l.inverse_magnitude(2.0), 1.0 / 13f64.sqrt());
    }

    #[test]
    fn non_positive_coefficients_are_not_hurwitz() {
        assert!(!Lambda { lambda1: 0.0, lambda2: 1.0 }.is_hurwitz());
        assert!(!Lambda { lambda1: 1.0, lambda2: -1.0 }.is_hurwitz());
    }
}
