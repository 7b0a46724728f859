//! A lateral baseline: move the drifter to a cross-stream position `x*` and hold it there.
//!
//! [`LaneRule`] is derived from the motion-modes map ([`super::modes`]): of the constant pairs,
//! the one that moved the drifter furthest toward `+x`, the one furthest toward `−x`, and one
//! that holds; the rule pushes with the first or second while the measured error is beyond a
//! band and holds with the third inside it. It reads no `Θ`.

use super::closed_loop::Controller;
use crate::identify::online::Estimate;

/// The baseline rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneRule {
    /// Target cross-stream position, m.
    pub target_x_m: f64,
    /// Half-width of the band inside which the rule holds, m.
    pub band_m: f64,
    /// The pair that pushes toward `+x`, rad.
    pub push_plus: [f64; 2],
    /// The pair that pushes toward `−x`, rad.
    pub push_minus: [f64; 2],
    /// The pair that holds, rad.
    pub hold: [f64; 2],
    /// Seconds between commands.
    pub period_s: f64,
}

impl Controller for LaneRule {
    fn period_s(&self) -> f64 {
        self.period_s
    }
    fn command(&mut self, _t: f64, z: &[f64; 6], _estimate: &Estimate) -> [f64; 2] {
        let e = self.target_x_m - z[0];
        if e > self.band_m {
            self.push_plus
        } else if e < -self.band_m {
            self.push_minus
        } else {
            self.hold
        }
    }
}
