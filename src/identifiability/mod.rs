//! How much the sampled, noisy measurement says about `Θ`: forward sensitivities of the plant,
//! the Fisher information of the record and the Cramér–Rao bound.
//!
//! `Θ = (β_1, β_2)` stands for the rudder areas: by eq (7), `A_i = −2 m β_i / (c_d ρ)`. The
//! areas enter eq (9) through `β_i` and eq (6) directly, so both accelerations are linear in
//! `Θ`, with `g_i` the regressor column of eq (10) and `ρ_i = R(θ) r_i` the rudder's offset:
//!
//! ```text
//! p̈ = Σ_i β_i g_i                                   (9)
//! θ̈ = (m / I) Σ_i β_i g_iᵀ K ρ_i                     (6) with A_i from (7)
//! ```
//!
//! For the plant state `x = (p, ṗ, θ, ω)` with `ẋ = f(t, x; Θ)` and a known initial state, the
//! sensitivity `S = ∂x/∂Θ` (6 × 2) obeys the forward sensitivity equations
//!
//! ```text
//! Ṡ = (∂f/∂x) S + ∂f/∂Θ,     S(0) = 0
//! ```
//!
//! integrated together with the plant. `∂f/∂Θ` is the pair of columns above; `(∂f/∂x) S` is
//! taken as a central directional difference of `f` along each column of `S` (two extra pairs
//! of right-hand sides, no Jacobian of the `|sin α|` drag to write out).
//!
//! A measurement `z_k = H x(t_k) + v_k` at the instants `t_k = k/rate` (`H` picks the measured
//! quantities, `v_k ~ N(0, R)`, `R` diagonal with the [`Sampled`] standard deviations) has the
//! Fisher information `F(t) = Σ_{t_k ≤ t} S_kᵀ Hᵀ R⁻¹ H S_k` about `Θ`, and every unbiased
//! estimator's covariance is at least `F⁻¹` (the Cramér–Rao bound). `√tr F⁻¹` is the smallest
//! RMS error in `Θ` any unbiased estimator can reach from the record.
//!
//! References: Ljung, *System Identification* (1999), §7.4 and §9.3 (sensitivities, the
//! Cramér–Rao bound); Kay, *Fundamentals of Statistical Signal Processing: Estimation Theory*
//! (1993), ch. 3.

//!
//! # Modules
//!
//! | module | role |
//! |---|---|
//! | [`sensitivity`] | the [`ParametricSystem`] trait and the integration of `(x, S)`, adaptive or fixed-step |
//! | [`plant`] | the drifter as a [`ParametricSystem`] in `Θ`, and the nuisance parameters |
//! | [`fisher`] | Fisher information, the Cramér–Rao bound, the bound with nuisance parameters |
//!
//! Each module imports only the ones above it in this table.

pub mod fisher;
pub mod plant;
pub mod sensitivity;

use thiserror::Error;

use crate::measurement::Sampled;
use crate::scenario::ScenarioError;

pub use fisher::{
    accumulate, crlb, fisher, fisher_with_nuisance, schur_complement, sqrt_trace_crlb, FisherRecord,
};
pub use plant::{flow_speed, with_flow_speed, DrifterPlant, Nuisance, WithInitialState};
pub use sensitivity::{
    integrate_sensitivities, integrate_sensitivities_from, sensitivities_at,
    sensitivities_at_fixed_step, ParametricSystem, SensitivitySample, FIXED_STEP_S,
};

/// `(rtol, atol)` of the integrations behind the bound ([`fisher()`]) and the EKF's prediction
/// (the MLE integrates with fixed steps, [`sensitivities_at_fixed_step`]). Looser than the scenario's own (10⁻¹⁰, 10⁻¹²),
/// which the maps need for their convergence times: a bound or an estimate only needs its
/// model output well below the measurement noise (10⁻⁸ of a metre against centimetres), and
/// this makes one fit about ten times faster. Records themselves
/// ([`crate::mle::simulate_record`]) use the scenario's, so that the truth is the accurate one.
pub const ESTIMATION_TOLERANCES: (f64, f64) = (1e-8, 1e-10);

/// Which measured quantities the record holds (a subset of the sampled measurement).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Measured {
    /// Both position components.
    pub position: bool,
    /// Both velocity components.
    pub velocity: bool,
    /// The heading.
    pub heading: bool,
    /// The turn rate.
    pub turn_rate: bool,
}

impl Measured {
    /// Every quantity of [`Sampled`].
    pub const ALL: Measured =
        Measured { position: true, velocity: true, heading: true, turn_rate: true };

    /// Rows of the plant state that are measured, each with its noise standard deviation.
    pub fn rows(&self, noise: &Sampled) -> Vec<(usize, f64)> {
        let mut rows = Vec::new();
        if self.position {
            rows.extend([(0, noise.position_sigma_m), (1, noise.position_sigma_m)]);
        }
        if self.velocity {
            rows.extend([(2, noise.velocity_sigma_m_s), (3, noise.velocity_sigma_m_s)]);
        }
        if self.heading {
            rows.push((4, noise.heading_sigma_rad));
        }
        if self.turn_rate {
            rows.push((5, noise.angular_velocity_sigma_rad_s));
        }
        rows
    }

    /// [`Measured::rows`], refused if nothing is measured or a measured quantity has zero noise
    /// (its information would be unbounded).
    pub fn checked_rows(&self, noise: &Sampled) -> Result<Vec<(usize, f64)>, IdentifiabilityError> {
        let rows = self.rows(noise);
        if rows.is_empty() {
            return Err(IdentifiabilityError::NothingMeasured);
        }
        if let Some(&(r, _)) = rows.iter().find(|(_, sigma)| *sigma <= 0.0) {
            let name = ["position", "position", "velocity", "velocity", "heading", "turn rate"][r];
            return Err(IdentifiabilityError::ZeroNoise(name));
        }
        Ok(rows)
    }

    /// A short name, e.g. `position+velocity`.
    pub fn name(&self) -> String {
        let parts: Vec<&str> = [
            (self.position, "position"),
            (self.velocity, "velocity"),
            (self.heading, "heading"),
            (self.turn_rate, "turn-rate"),
        ]
        .iter()
        .filter(|(on, _)| *on)
        .map(|(_, n)| *n)
        .collect();
        parts.join("+")
    }
}

/// Why the information could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IdentifiabilityError {
    /// The scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A measured quantity has zero noise: its information is unbounded.
    #[error("the measured {0} has zero noise, so the information about Θ is unbounded; give it a positive standard deviation")]
    ZeroNoise(&'static str),
    /// No quantity is measured.
    #[error("no quantity is measured")]
    NothingMeasured,
    /// The record length is not a positive, finite number of seconds.
    #[error("horizon: the record length must be positive and finite, got {0} s")]
    RecordLength(f64),
    /// The sensitivity integration failed.
    #[error("sensitivity integration stopped at t = {time_s} s: {reason}")]
    Integration {
        /// When, s.
        time_s: f64,
        /// Why.
        reason: String,
    },
}

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, Matrix2};

    use super::*;

    /// `ẋ = −a x`: `S = ∂x/∂a = −t x0 e^{−a t}` in closed form.
    struct Decay {
        a: f64,
    }

    impl ParametricSystem for Decay {
        fn states(&self) -> usize {
            1
        }
        fn parameters(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, x: &[f64], dx: &mut [f64]) {
            dx[0] = -self.a * x[0];
        }
        fn d_theta(&self, _t: f64, x: &[f64]) -> DMatrix<f64> {
            DMatrix::from_element(1, 1, -x[0])
        }
    }

    #[test]
    fn sensitivity_and_information_of_exponential_decay_match_their_closed_forms() {
        let (a, x0, sigma) = (0.7, 2.0, 0.05);
        let samples = integrate_sensitivities(&Decay { a }, &[x0], 0.1, 5.0, 1e-12, 1e-14).unwrap();
        assert_eq!(samples.len(), 51);
        let mut f = 0.0;
        for s in &samples[1..] {
            let exact = -s.t * x0 * (-a * s.t).exp();
            approx::assert_relative_eq!(s.s[(0, 0)], exact, max_relative = 1e-8);
            f += exact * exact / (sigma * sigma);
        }
        let last = samples.last().unwrap();
        approx::assert_relative_eq!(last.t, 5.0, epsilon = 1e-12);
        // The one-parameter Fisher information and its bound.
        let mut padded = samples.clone();
        for s in &mut padded {
            s.s = DMatrix::from_row_slice(1, 2, &[s.s[(0, 0)], 0.0]);
        }
        let rec = accumulate(&padded[1..], &[(0, sigma)]);
        approx::assert_relative_eq!(
            rec.information.last().unwrap()[(0, 0)],
            f,
            max_relative = 1e-8
        );
    }

    #[test]
    fn a_singular_information_has_no_bound() {
        assert!(crlb(&Matrix2::new(1.0, 1.0, 1.0, 1.0)).is_none());
        assert!(crlb(&Matrix2::zeros()).is_none());
        let c = crlb(&Matrix2::new(4.0, 0.0, 0.0, 1.0)).unwrap();
        approx::assert_relative_eq!(c, Matrix2::new(0.25, 0.0, 0.0, 1.0));
    }
}
