//! The plane both the drifter and the river live in: 2-vectors, the rotation of eq (1) and the
//! planar cross product. The drifter model and the flows both import
//! these; neither imports the other for them.

use nalgebra::{Matrix2, Vector2};

/// A 2-vector in the plane.
pub type V2 = Vector2<f64>;

/// Rotation matrix `R_1^0(θ)` of eq (1), from the body frame Σ1 to the inertial frame Σ0.
pub fn rotation(theta: f64) -> Matrix2<f64> {
    let (s, c) = theta.sin_cos();
    Matrix2::new(c, -s, s, c)
}

/// Planar cross product `a × b = a_x b_y − a_y b_x`.
#[inline]
pub fn cross(a: &V2, b: &V2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// The sign of `x` with `sign(0) = 0`: the mean of the one-sided derivatives of `|x|` at its
/// corner, taken wherever a rudder is edge-on to its water (`q_i = 0` in eq (10)).
#[inline]
pub fn sign_or_zero(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// `(λ_min, λ_max)` of a symmetric 2×2 matrix, in closed form.
#[inline]
pub fn symmetric_eigenvalues(m: &Matrix2<f64>) -> (f64, f64) {
    let half_trace = 0.5 * (m[(0, 0)] + m[(1, 1)]);
    let off = 0.5 * (m[(0, 1)] + m[(1, 0)]);
    let half_diff = 0.5 * (m[(0, 0)] - m[(1, 1)]);
    let r = (half_diff * half_diff + off * off).sqrt();
    (half_trace - r, half_trace + r)
}

/// `angle` wrapped to `(−π, π]` (up to rounding at the ends): a heading a whole number of turns
/// away is the same heading.
pub fn wrap_angle(angle: f64) -> f64 {
    angle - std::f64::consts::TAU * (angle / std::f64::consts::TAU).round()
}
