//! A lateral baseline: move the drifter to a cross-stream position `x*` and hold it there.
//!
//! [`LaneRule`] is derived from the motion-modes map ([`super::modes`]): of the constant pairs,
//! the one that moved the drifter furthest toward `+x`, the one furthest toward `−x`, and one
//! that holds; the rule pushes with the first or second while the measured error is beyond a
//! band and holds with the third inside it. It reads the loop's filtered cross-stream position and
//! no `Θ`.

use super::closed_loop::{Controller, Observation};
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
    fn command(&mut self, _t: f64, observed: &Observation, _estimate: &Estimate) -> [f64; 2] {
        let e = self.target_x_m - observed.state[0];
        if e > self.band_m {
            self.push_plus
        } else if e < -self.band_m {
            self.push_minus
        } else {
            self.hold
        }
    }
}

impl LaneRule {
    /// The rule for `scenario`'s drifter and flow, its three pairs read off a `points × points`
    /// motion-modes map from the scenario's initial position ([`super::modes::response`]): the
    /// pair that moved the drifter furthest toward `+x`, the one furthest toward `−x`, and of the
    /// stable pairs (of all, if none is stable) the one that moved it least.
    pub fn from_map(
        scenario: &crate::scenario::Scenario,
        target_x_m: f64,
        band_m: f64,
        points: usize,
    ) -> Result<LaneRule, crate::identify::IdentifyError> {
        use super::modes::{response, Mode, Rules};
        let [lo, hi] = scenario.rudder_limits_rad;
        let n = points.max(2);
        let x0 = scenario.initial.position_m[0];
        let mut cells = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                let a = [
                    lo + (hi - lo) * i as f64 / (n - 1) as f64,
                    lo + (hi - lo) * j as f64 / (n - 1) as f64,
                ];
                cells.push((a, response(scenario, a, x0, &Rules::DEFAULT)?));
            }
        }
        let by = |f: &dyn Fn(&super::modes::Response) -> f64| {
            cells
                .iter()
                .min_by(|a, b| f(&a.1).total_cmp(&f(&b.1)))
                .map(|c| c.0)
                .expect("a map has cells")
        };
        let any_stable = cells.iter().any(|c| c.1.mode == Mode::Stable);
        Ok(LaneRule {
            target_x_m,
            band_m,
            push_plus: by(&|r| -r.lateral_m),
            push_minus: by(&|r| r.lateral_m),
            hold: by(&|r| {
                if any_stable && r.mode != Mode::Stable {
                    f64::INFINITY
                } else {
                    r.lateral_m.abs()
                }
            }),
            period_s: 1.0,
        })
    }
}
