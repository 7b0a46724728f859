//! Dynamic regressor extension and mixing (DREM) with a Kreisselmeier-type extension, and its
//! finite-time variant.
//!
//! **Extension.** Filter the information of eq (15), `y = Φᵀ Θ*`, from zero initial conditions:
//!
//! ```text
//! Ω̇ = −a Ω + ρ Φ Φᵀ / k²,   Ω(0) = 0
//! Ẏ = −a Y + ρ Φ y / k²,    Y(0) = 0        ⇒   Y = Ω Θ*  at all times
//! ```
//!
//! **Mixing.** Multiplying by the adjugate `adj Ω = [Ω22, −Ω12; −Ω21, Ω11]` turns the matrix
//! regression into two scalar ones with the common regressor `Δ = det Ω`:
//! `𝒴 = adj(Ω) Y = Δ Θ*`.
//!
//! **Estimator**, normalized so that the fastest rate is at most `γ`:
//!
//! ```text
//! Θ̇ = −ν Δ (Δ Θ − 𝒴),    ν = γ / (1 + Δ²)
//! ```
//!
//! Every component of `Θ̃` decays at the same rate: `Θ̃(t) = w(t) Θ̃(0)` with
//! `w = exp(−∫ ν Δ²)`, so `M(t) = w(t) I` and the iso-time contours of a map are circles about
//! `Θ*`. The error converges iff `Δ ∉ L²`.
//!
//! **Finite-time variant.** Integrate `ẇ = −ν Δ² w`, `w(0) = 1`, alongside and report
//!
//! ```text
//! Θ_FT = (Θ − w_c Θ0) / (1 − w_c),    w_c = min(w, μ_c),  μ_c ∈ (0, 1)
//! ```
//!
//! Noise-free, `Θ − w Θ0 = (1 − w) Θ*`, so `Θ_FT = Θ*` exactly from the moment `w ≤ μ_c`, a
//! moment that does not depend on `Θ0`. `Θ0` is carried as a constant affine state so that the
//! read-out stays linear in the state.
//!
//! The raw regressor is not mixed: `Φ` is close to rank one at every instant (its determinant
//! stays below about `10⁻⁶`), so only the extension, which accumulates the rotation of `Φ` over
//! time, gives a usable `Δ`.
//!
//! References: S. Aranovskiy, A. Bobtsov, R. Ortega, A. Pyrkin, "Performance Enhancement of
//! Parameter Estimators via Dynamic Regressor Extension and Mixing", IEEE TAC 62(7), 2017,
//! arXiv:1509.02763; finite-time convergence under interval excitation: B. Yi, R. Ortega,
//! "Conditions for Convergence of DREM Parameter Estimators Using LTI Filters", IEEE TAC 2022,
//! arXiv:2007.15224. The normalization `ν = γ/(1 + Δ²)` is a choice of this project.

use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};

use super::registry::Law;
use super::shape::{mat, normaliser, put_mat, Estimator};
use crate::plane::V2;
use crate::validate::{invalid, non_negative, positive, FieldError};

/// The extension's parameters, shared by both variants.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drem {
    /// Forgetting `a` of the extension, 1/s. Default 0: with `a > 0`, `Δ` decays like
    /// `e^{−2at}` once the regressor dies out and learning stops.
    pub forgetting_1_s: f64,
    /// `ρ`, the gain on the information. Default `5·10⁵`, the paper's `Γ` (eq (24)).
    pub rho: f64,
    /// `γ`, 1/s: the largest rate of the mixed law. Default 10.
    pub gamma_1_s: f64,
}

impl Drem {
    /// The documented defaults (see the fields).
    pub fn defaults() -> Self {
        Drem { forgetting_1_s: 0.0, rho: 5.0e5, gamma_1_s: 10.0 }
    }

    /// `ṡ` of the extension `[Ω (row-major); Y]`.
    fn extension_rate(&self, phi: &Matrix2<f64>, y: &V2, s: &[f64], ds: &mut [f64]) {
        let k2 = normaliser(phi);
        let (omega, big_y) = (mat(s), V2::new(s[4], s[5]));
        let d_omega = -omega * self.forgetting_1_s + phi * phi.transpose() * (self.rho / k2);
        let d_y = -big_y * self.forgetting_1_s + phi * y * (self.rho / k2);
        put_mat(&d_omega, ds);
        ds[4] = d_y.x;
        ds[5] = d_y.y;
    }

    /// `(Δ, ν)` from the extension state.
    #[inline]
    fn delta_nu(&self, s: &[f64]) -> (f64, f64) {
        let delta = mat(s).determinant();
        (delta, self.gamma_1_s / (1.0 + delta * delta))
    }

    /// `ν Δ 𝒴`, the forcing of the mixed law.
    fn mixed_forcing(&self, s: &[f64]) -> V2 {
        let (delta, nu) = self.delta_nu(s);
        let o = mat(s);
        let adj = Matrix2::new(o[(1, 1)], -o[(0, 1)], -o[(1, 0)], o[(0, 0)]);
        adj * V2::new(s[4], s[5]) * (nu * delta)
    }
}

impl Estimator for Drem {
    const SIGNAL_DIM: usize = 6;
    const AFFINE_DIM: usize = 2;

    fn name(&self) -> &'static str {
        "drem"
    }

    fn signal_derivative(&self, phi: &Matrix2<f64>, y: &V2, s: &[f64], ds: &mut [f64]) {
        self.extension_rate(phi, y, s, ds);
    }

    fn homogeneous_rate(&self, _phi: &Matrix2<f64>, s: &[f64], z: &[f64], dz: &mut [f64]) {
        let (delta, nu) = self.delta_nu(s);
        dz[0] = -nu * delta * delta * z[0];
        dz[1] = -nu * delta * delta * z[1];
    }

    fn forcing(&self, _phi: &Matrix2<f64>, _y: &V2, s: &[f64], dz: &mut [f64]) {
        let b = self.mixed_forcing(s);
        dz[0] += b.x;
        dz[1] += b.y;
    }

    /// `M = w I` with `w` non-increasing.
    fn euclidean_error_is_nonincreasing(&self) -> bool {
        true
    }
}

/// DREM with the finite-time read-out of the module documentation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FiniteTimeDrem {
    /// Forgetting `a` of the extension, 1/s (default 0, see [`Drem`]).
    pub forgetting_1_s: f64,
    /// `ρ` (default `5·10⁵`, see [`Drem`]).
    pub rho: f64,
    /// `γ`, 1/s (default 10, see [`Drem`]).
    pub gamma_1_s: f64,
    /// `μ_c`: the read-out switches to the exact value once `w ≤ μ_c`. Default 0.9.
    pub clip: f64,
}

impl FiniteTimeDrem {
    /// The documented defaults (see the fields).
    pub fn defaults() -> Self {
        let d = Drem::defaults();
        FiniteTimeDrem {
            forgetting_1_s: d.forgetting_1_s,
            rho: d.rho,
            gamma_1_s: d.gamma_1_s,
            clip: 0.9,
        }
    }

    fn drem(&self) -> Drem {
        Drem { forgetting_1_s: self.forgetting_1_s, rho: self.rho, gamma_1_s: self.gamma_1_s }
    }

    /// `w_c = min(w, μ_c)` and its rate.
    fn clipped(&self, s: &[f64], ds: &[f64]) -> (f64, f64) {
        if s[6] < self.clip {
            (s[6], ds[6])
        } else {
            (self.clip, 0.0)
        }
    }
}

impl Estimator for FiniteTimeDrem {
    /// `[Ω; Y; w]`.
    const SIGNAL_DIM: usize = 7;
    /// `[Θ; Θ0]`.
    const AFFINE_DIM: usize = 4;

    fn name(&self) -> &'static str {
        "finite-time-drem"
    }

    fn initial_signal(&self, s: &mut [f64]) {
        s.fill(0.0);
        s[6] = 1.0;
    }

    fn initial_affine(&self, theta0: &V2, z: &mut [f64]) {
        z[..4].copy_from_slice(&[theta0.x, theta0.y, theta0.x, theta0.y]);
    }

    fn signal_derivative(&self, phi: &Matrix2<f64>, y: &V2, s: &[f64], ds: &mut [f64]) {
        let d = self.drem();
        d.extension_rate(phi, y, s, ds);
        let (delta, nu) = d.delta_nu(s);
        ds[6] = -nu * delta * delta * s[6];
    }

    fn homogeneous_rate(&self, phi: &Matrix2<f64>, s: &[f64], z: &[f64], dz: &mut [f64]) {
        self.drem().homogeneous_rate(phi, s, z, dz);
        dz[2] = 0.0;
        dz[3] = 0.0;
    }

    fn forcing(&self, phi: &Matrix2<f64>, y: &V2, s: &[f64], dz: &mut [f64]) {
        self.drem().forcing(phi, y, s, dz);
    }

    fn estimate(&self, s: &[f64], z: &[f64]) -> V2 {
        let (wc, _) = self.clipped(s, &[0.0; 7]);
        (V2::new(z[0], z[1]) - V2::new(z[2], z[3]) * wc) / (1.0 - wc)
    }

    fn estimate_rate(&self, s: &[f64], ds: &[f64], z: &[f64], dz: &[f64]) -> V2 {
        let (wc, dwc) = self.clipped(s, ds);
        let (theta, theta0) = (V2::new(z[0], z[1]), V2::new(z[2], z[3]));
        let (d_theta, d_theta0) = (V2::new(dz[0], dz[1]), V2::new(dz[2], dz[3]));
        (d_theta - theta0 * dwc - d_theta0 * wc) / (1.0 - wc)
            + (theta - theta0 * wc) * (dwc / ((1.0 - wc) * (1.0 - wc)))
    }

    /// The clip of `w` at `μ_c` kinks `Θ̂` where `w` crosses it.
    fn estimate_is_smooth(&self) -> bool {
        false
    }

    /// `M = (w − w_c)/(1 − w_c) I`, non-increasing.
    fn euclidean_error_is_nonincreasing(&self) -> bool {
        true
    }
}

impl Law for Drem {
    const LABEL: &'static str = "DREM";

    const REFERENCE: &'static str =
        "Aranovskiy et al. 2017 (form); normalisation ours; M = w I checked by a test";

    fn constants(&self) -> String {
        format!("ρ = {:e}, a = {} 1/s", self.rho, self.forgetting_1_s)
    }

    fn defaults() -> Self {
        Drem::defaults()
    }

    /// `ρ` only rescales `Δ`, so the rate `γ` plays the role of the paper's gain.
    const MAIN_GAIN: &'static str = "gamma_1_s";

    fn main_gain_mut(&mut self) -> &mut f64 {
        &mut self.gamma_1_s
    }

    fn validate(&self, _output_interval_s: f64) -> Result<(), FieldError> {
        non_negative("forgetting_1_s", self.forgetting_1_s)?;
        positive("rho", self.rho)?;
        positive("gamma_1_s", self.gamma_1_s)
    }
}

impl Law for FiniteTimeDrem {
    const LABEL: &'static str = "finite-time DREM";

    const REFERENCE: &'static str =
        "Yi & Ortega 2022 (form); exactness after the gate checked by a test";

    fn constants(&self) -> String {
        format!("ρ = {:e}, μ_c = {}", self.rho, self.clip)
    }

    fn defaults() -> Self {
        FiniteTimeDrem::defaults()
    }

    const MAIN_GAIN: &'static str = "gamma_1_s";

    fn main_gain_mut(&mut self) -> &mut f64 {
        &mut self.gamma_1_s
    }

    fn validate(&self, _output_interval_s: f64) -> Result<(), FieldError> {
        non_negative("forgetting_1_s", self.forgetting_1_s)?;
        positive("rho", self.rho)?;
        positive("gamma_1_s", self.gamma_1_s)?;
        positive("clip", self.clip)?;
        if self.clip >= 1.0 {
            return invalid("clip", format!("must be below 1, got {}", self.clip));
        }
        Ok(())
    }
}
