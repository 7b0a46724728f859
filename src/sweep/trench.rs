//! The trench of Figs 3–6 predicted from `M(t)`.

use super::superposition::Basis;
use crate::plane::V2;

/// The trench predicted from `M(t)`: with `Θ − Θ* = M (Θ0 − Θ*)`, the right singular vectors
/// of `M(t)` are the directions of initial error that have decayed least (`slow`, singular value
/// `sigma_slow`) and most (`fast`, `sigma_fast`) by time `t`. Initial estimates on the line
/// `Θ* + s·fast` lose their error quickly; the distance from that line, `|slow · (Θ0 − Θ*)|`, is
/// the component that still has to decay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trench {
    /// Time at which `M` was taken, s.
    pub t: f64,
    /// Unit direction of the trench line through `Θ*` (fast decay).
    pub fast: V2,
    /// Unit direction across the trench (slow decay).
    pub slow: V2,
    /// Largest singular value of `M(t)`.
    pub sigma_slow: f64,
    /// Smallest singular value of `M(t)`.
    pub sigma_fast: f64,
}

impl Trench {
    /// Distance of `theta0` from the trench line through `theta_star`.
    pub fn distance(&self, theta0: &V2, theta_star: &V2) -> f64 {
        self.slow.dot(&(theta0 - theta_star)).abs()
    }
}

impl Basis {
    /// [`Trench`] from `M` at the last sample at or before `t`.
    pub fn trench(&self, t: f64) -> Trench {
        let k = self.samples.partition_point(|s| s.t <= t).max(1) - 1;
        let m = self.samples[k].m;
        // Right singular vectors of M are the eigenvectors of the symmetric MᵀM.
        let eig = (m.transpose() * m).symmetric_eigen();
        let (big, small) = if eig.eigenvalues[0] >= eig.eigenvalues[1] { (0, 1) } else { (1, 0) };
        let orient = |v: V2| if v.x < 0.0 || (v.x == 0.0 && v.y < 0.0) { -v } else { v };
        Trench {
            t: self.samples[k].t,
            fast: orient(eig.eigenvectors.column(small).into_owned()),
            slow: orient(eig.eigenvectors.column(big).into_owned()),
            sigma_slow: eig.eigenvalues[big].max(0.0).sqrt(),
            sigma_fast: eig.eigenvalues[small].max(0.0).sqrt(),
        }
    }
}
