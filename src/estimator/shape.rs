//! The [`Estimator`] trait every law implements, and the helpers the laws share (eqs (17),
//! (19)).

use nalgebra::Matrix2;

use crate::plane::V2;

/// An adaptation law: signal state `s`, affine state `z`, estimate `Θ = C(s) z` (see the
/// module documentation).
pub trait Estimator {
    /// Length of the signal state `s` (functionals of `Φ`, `y` only).
    const SIGNAL_DIM: usize;
    /// Length of the affine state `z`.
    const AFFINE_DIM: usize;

    /// Short kebab-case name for tables and plots.
    fn name(&self) -> &'static str;

    /// Writes `s(0)`. The default is all zeros.
    fn initial_signal(&self, s: &mut [f64]) {
        s.fill(0.0);
    }

    /// Writes `z(0)` for the initial estimate `Θ0`; must be affine in `Θ0`. The default is for
    /// laws whose affine state is `Θ` itself, or starts with it: `Θ0`, then zeros.
    fn initial_affine(&self, theta0: &V2, z: &mut [f64]) {
        z.fill(0.0);
        z[0] = theta0.x;
        z[1] = theta0.y;
    }

    /// Writes `ṡ`. The default (for laws without signal state) writes nothing.
    fn signal_derivative(&self, _phi: &Matrix2<f64>, _y: &V2, _s: &[f64], _ds: &mut [f64]) {}

    /// Writes `−A(Φ, s) z` into `dz`.
    fn homogeneous_rate(&self, phi: &Matrix2<f64>, s: &[f64], z: &[f64], dz: &mut [f64]);

    /// Adds `b(Φ, y, s)` to `dz`.
    fn forcing(&self, phi: &Matrix2<f64>, y: &V2, s: &[f64], dz: &mut [f64]);

    /// `Θ = C(s) z`; linear in `z`. The default reads `Θ` from the first two entries of `z`.
    fn estimate(&self, _s: &[f64], z: &[f64]) -> V2 {
        V2::new(z[0], z[1])
    }

    /// `Θ̇` from the state and its rate. The default is right whenever `C` does not depend on
    /// `s`.
    fn estimate_rate(&self, s: &[f64], _ds: &[f64], _z: &[f64], dz: &[f64]) -> V2 {
        self.estimate(s, dz)
    }

    /// Period of the law's jumps, s, if it has any (see [`Estimator::jump`]).
    fn jump_period_s(&self) -> Option<f64> {
        None
    }

    /// Changes the signal state at a jump instant, from `Φ` and `y` at that instant.
    fn jump(&self, _phi: &Matrix2<f64>, _y: &V2, _s: &mut [f64]) {}

    /// True if the law has the affine shape of the module documentation. Sweep engines that
    /// reuse one integration for every initial estimate rely on this.
    fn is_affine_in_initial_estimate(&self) -> bool {
        true
    }

    /// True if `Θ = C(s) z` is as smooth in time as the state (no clip or switch in `C`): an
    /// engine that records `Θ` coarsely and interpolates between samples relies on this.
    fn estimate_is_smooth(&self) -> bool {
        true
    }

    /// True if, whenever `y = Φᵀ Θ*` exactly, `‖Θ − Θ*‖` (Euclidean) can never increase.
    /// Sweep engines may then find the first entry into the ball of eq (27) by bisection over
    /// the samples instead of a scan. The default is the safe `false`.
    fn euclidean_error_is_nonincreasing(&self) -> bool {
        false
    }

    /// Writes `ṡ` and `ż = −A z + b` for the state `(s, z)`.
    fn derivative(
        &self,
        phi: &Matrix2<f64>,
        y: &V2,
        s: &[f64],
        z: &[f64],
        ds: &mut [f64],
        dz: &mut [f64],
    ) {
        self.signal_derivative(phi, y, s, ds);
        self.homogeneous_rate(phi, s, z, dz);
        self.forcing(phi, y, s, dz);
    }
}

/// `k² = 1 + ‖Φ‖_F²`, eq (19) with the default norm.
#[inline]
pub fn normaliser(phi: &Matrix2<f64>) -> f64 {
    1.0 + phi.norm_squared()
}

/// `ε = Φᵀ Θ − y`, eqs (16)–(17).
#[inline]
pub fn prediction_error(phi: &Matrix2<f64>, y: &V2, theta: &V2) -> V2 {
    phi.transpose() * theta - y
}

/// Reads a 2×2 matrix stored row-major in `v[..4]`.
#[inline]
pub(crate) fn mat(v: &[f64]) -> Matrix2<f64> {
    Matrix2::new(v[0], v[1], v[2], v[3])
}

/// Writes a 2×2 matrix row-major into `v[..4]`.
#[inline]
pub(crate) fn put_mat(m: &Matrix2<f64>, v: &mut [f64]) {
    v[..4].copy_from_slice(&[m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]]);
}
