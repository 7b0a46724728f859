//! Concurrent learning: the baseline gradient plus a gradient on a stack of recorded data.
//!
//! ```text
//! Θ̇ = −Γ Φ ε / k² − Γ_c Σ_j Φ_j (Φ_jᵀ Θ − y_j) / k_j²
//!   = −(Γ Φ Φᵀ / k² + Γ_c S) Θ + Γ Φ y / k² + Γ_c q
//! S = Σ_j Φ_j Φ_jᵀ / k_j²,   q = Σ_j Φ_j y_j / k_j²
//! ```
//!
//! The pairs `(Φ_j, y_j)` were recorded at earlier instants. Once the recorded `Φ_j` span both
//! directions (`S ≻ 0`, the rank condition), the error decays exponentially at rate at least
//! `γ_c λ_min(S)` whether or not the current `Φ` is still exciting, which is the point for a
//! regressor that dies out.
//!
//! **Recording rule** (a simple form of Chowdhary's novelty test), checked every
//! [`ConcurrentLearning::recording_period_s`]: record the current pair when
//! `‖Φ‖_F ≥ 10⁻⁴` and `‖Φ − Φ_last‖_F² ≥ ϵ ‖Φ‖_F²`, where `Φ_last` is the last recorded
//! regressor. While the stack has room the pair is appended; when it is full, it replaces the
//! stored pair whose replacement gives the largest `λ_min(S)`, if that is larger than the
//! current `λ_min(S)` (singular-value maximizing). Both decisions look at `Φ` only, never at
//! `ε`, so the stack is a functional of the regressor and the law stays affine in `Θ0`.
//!
//! Signal state layout: `[count, Φ_last (4), then per slot Φ_j/k_j (4), y_j/k_j (2)]`.
//!
//! References: G. Chowdhary, E. Johnson, "Concurrent learning for convergence in adaptive
//! control without persistency of excitation", 49th IEEE CDC, 2010; G. Chowdhary, T. Yucelen,
//! M. Mühlegg, E. Johnson, "Concurrent learning adaptive control of linear systems with
//! exponentially convergent bounds", Int. J. Adaptive Control and Signal Processing, 2013.

use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};

use super::registry::Law;
use super::shape::{mat, normaliser, put_mat, Estimator};
use crate::plane::symmetric_eigenvalues;
use crate::plane::V2;
use crate::validate::{invalid, multiple_of, non_negative, positive, FieldError};

/// Largest stack the signal state has room for.
pub const MAX_STACK: usize = 10;

/// Numbers per stack slot: `Φ_j/k_j` (4) and `y_j/k_j` (2).
const SLOT: usize = 6;
/// Offset of the first slot.
const STACK_START: usize = 5;

/// Concurrent learning with scalar gains `Γ = γ I`, `Γ_c = γ_c I`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConcurrentLearning {
    /// `γ` on the current data. Default `5·10⁵`, the paper's `Γ` (eq (24)).
    pub gain: f64,
    /// `γ_c` on the recorded data. Default `5·10⁵`, the same scale.
    pub stack_gain: f64,
    /// Stack size `p`, 1 to [`MAX_STACK`]. Default 10.
    pub capacity: usize,
    /// Novelty threshold `ϵ`. Default 0.1.
    pub novelty: f64,
    /// Interval between recording checks, s. Default 0.1: the regressor changes on a scale of
    /// seconds (Fig 7), so ten checks a second see every new direction. It must be a multiple
    /// of the output interval.
    pub recording_period_s: f64,
}

impl ConcurrentLearning {
    /// The documented defaults (see the fields).
    pub fn defaults() -> Self {
        ConcurrentLearning {
            gain: 5.0e5,
            stack_gain: 5.0e5,
            capacity: MAX_STACK,
            novelty: 0.1,
            recording_period_s: 0.1,
        }
    }

    /// Number of recorded pairs in signal state `s`.
    pub fn recorded(s: &[f64]) -> usize {
        s[0] as usize
    }

    /// `(S, q)` of the stack in `s`.
    pub fn stack_information(s: &[f64]) -> (Matrix2<f64>, V2) {
        let mut big_s = Matrix2::zeros();
        let mut q = V2::zeros();
        for j in 0..Self::recorded(s) {
            let slot = &s[STACK_START + SLOT * j..];
            let phi_j = mat(slot);
            big_s += phi_j * phi_j.transpose();
            q += phi_j * V2::new(slot[4], slot[5]);
        }
        (big_s, q)
    }
}

impl Estimator for ConcurrentLearning {
    const SIGNAL_DIM: usize = STACK_START + SLOT * MAX_STACK;
    const AFFINE_DIM: usize = 2;

    fn name(&self) -> &'static str {
        "concurrent-learning"
    }

    /// The stack is constant between recording instants.
    fn signal_derivative(&self, _phi: &Matrix2<f64>, _y: &V2, _s: &[f64], ds: &mut [f64]) {
        ds.fill(0.0);
    }

    fn homogeneous_rate(&self, phi: &Matrix2<f64>, s: &[f64], z: &[f64], dz: &mut [f64]) {
        let theta = V2::new(z[0], z[1]);
        let (big_s, _) = Self::stack_information(s);
        let r = -(phi * (phi.transpose() * theta)) * (self.gain / normaliser(phi))
            - big_s * theta * self.stack_gain;
        dz[0] = r.x;
        dz[1] = r.y;
    }

    fn forcing(&self, phi: &Matrix2<f64>, y: &V2, s: &[f64], dz: &mut [f64]) {
        let (_, q) = Self::stack_information(s);
        let b = phi * y * (self.gain / normaliser(phi)) + q * self.stack_gain;
        dz[0] += b.x;
        dz[1] += b.y;
    }

    fn jump_period_s(&self) -> Option<f64> {
        Some(self.recording_period_s)
    }

    fn jump(&self, phi: &Matrix2<f64>, y: &V2, s: &mut [f64]) {
        let norm2 = phi.norm_squared();
        if norm2.sqrt() < 1e-4 || (phi - mat(&s[1..5])).norm_squared() < self.novelty * norm2 {
            return;
        }
        let k = normaliser(phi).sqrt();
        let (x, yk) = (phi / k, y / k);
        let n = Self::recorded(s);
        let slot = if n < self.capacity {
            s[0] = (n + 1) as f64;
            n
        } else {
            let (big_s, _) = Self::stack_information(s);
            let xx = x * x.transpose();
            let mut best = (symmetric_eigenvalues(&big_s).0, None);
            for j in 0..n {
                let old = mat(&s[STACK_START + SLOT * j..]);
                let lam = symmetric_eigenvalues(&(big_s - old * old.transpose() + xx)).0;
                if lam > best.0 {
                    best = (lam, Some(j));
                }
            }
            match best.1 {
                Some(j) => j,
                None => return,
            }
        };
        put_mat(phi, &mut s[1..5]);
        let at = STACK_START + SLOT * slot;
        put_mat(&x, &mut s[at..at + 4]);
        s[at + 4] = yk.x;
        s[at + 5] = yk.y;
    }

    /// `A = γ Φ Φᵀ / k² + γ_c S` is symmetric positive semi-definite.
    fn euclidean_error_is_nonincreasing(&self) -> bool {
        true
    }
}

impl Law for ConcurrentLearning {
    const LABEL: &'static str = "concurrent learning";

    const REFERENCE: &'static str = "Chowdhary & Johnson 2010 (form); recording rule ours (Φ only)";

    fn constants(&self) -> String {
        format!(
            "p = {}, ϵ = {}, checks every {} s",
            self.capacity, self.novelty, self.recording_period_s
        )
    }

    fn defaults() -> Self {
        Self::defaults()
    }

    const MAIN_GAIN: &'static str = "gain, stack_gain";

    fn main_gain_mut(&mut self) -> &mut f64 {
        &mut self.stack_gain
    }

    /// Both gains scale.
    fn scale_main_gain(&mut self, factor: f64) {
        self.gain *= factor;
        self.stack_gain *= factor;
    }

    fn validate(&self, output_interval_s: f64) -> Result<(), FieldError> {
        non_negative("gain", self.gain)?;
        positive("stack_gain", self.stack_gain)?;
        non_negative("novelty", self.novelty)?;
        if self.capacity == 0 || self.capacity > MAX_STACK {
            return invalid("capacity", format!("must be 1 to {MAX_STACK}, got {}", self.capacity));
        }
        multiple_of("recording_period_s", self.recording_period_s, output_interval_s)
    }
}
