//! Motion modes under constant rudder angles (eq (26) with any pair `(φ_1, φ_2)`): the drifter
//! starts at rest at a cross-stream position `x_0` and drifts for [`Rules::horizon_s`]; the
//! heading over the last [`Rules::window_s`] decides the mode.
//!
//! The rules, fixed before any map was drawn:
//! - **rotational**: the heading advances by more than a full turn (2π) over the window;
//! - **oscillatory**: otherwise, if the heading's range over the window exceeds
//!   [`Rules::oscillation_rad`] (0.1 rad, about 6°: well above the fixed-step integration's
//!   error and below any swing a compass would call a wobble);
//! - **stable**: otherwise (the heading settles).
//!
//! The paper is silent on these rules (they follow the three modes of Gaskell & Tan, 2020); the
//! horizon (180 s) and the window (the last 60 s) are named fields so that a study can change
//! them.

use serde::{Deserialize, Serialize};

use crate::identify::{plant_output, IdentifyError};
use crate::input::{Constant, InputConfig};
use crate::model::row;
use crate::scenario::Scenario;

/// The mode of a response.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// The heading keeps turning: more than a full turn over the window.
    Rotational,
    /// The heading swings without a full turn.
    Oscillatory,
    /// The heading settles.
    Stable,
}

impl Mode {
    /// Every mode.
    pub const ALL: [Mode; 3] = [Mode::Rotational, Mode::Oscillatory, Mode::Stable];

    /// The word of tables: `rotational`, `oscillatory`, `stable`.
    pub fn word(self) -> &'static str {
        match self {
            Mode::Rotational => "rotational",
            Mode::Oscillatory => "oscillatory",
            Mode::Stable => "stable",
        }
    }
}

/// The classification rules and the length of the response.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rules {
    /// Length of the response, s.
    pub horizon_s: f64,
    /// The final stretch the heading is judged on, s.
    pub window_s: f64,
    /// Least range of the heading over the window that makes it oscillatory, rad.
    pub oscillation_rad: f64,
    /// Sampling rate of the response, Hz.
    pub rate_hz: f64,
}

impl Rules {
    /// 180 s at 10 Hz, judged on the last 60 s, oscillatory above 0.1 rad.
    pub const DEFAULT: Rules =
        Rules { horizon_s: 180.0, window_s: 60.0, oscillation_rad: 0.1, rate_hz: 10.0 };

    /// The mode of a heading sampled over the window.
    pub fn classify(&self, heading: &[f64]) -> Mode {
        let (Some(first), Some(last)) = (heading.first(), heading.last()) else {
            return Mode::Stable;
        };
        let (lo, hi) = heading
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
        if (last - first).abs() > std::f64::consts::TAU {
            Mode::Rotational
        } else if hi - lo > self.oscillation_rad {
            Mode::Oscillatory
        } else {
            Mode::Stable
        }
    }
}

/// The response to one pair of constant angles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Response {
    /// Its mode.
    pub mode: Mode,
    /// Cross-stream displacement at the end, `x(T) − x_0`, m.
    pub lateral_m: f64,
    /// Downstream distance at the end, `y(T) − y_0`, m.
    pub downstream_m: f64,
    /// Heading advance over the window, rad.
    pub heading_advance_rad: f64,
    /// Heading range over the window, rad.
    pub heading_range_rad: f64,
}

/// The response of `scenario`'s drifter (its flow, its `Θ*`) to the constant angles `angles`
/// from rest at cross-stream position `x0_m` (heading and downstream position of the scenario).
pub fn response(
    scenario: &Scenario,
    angles: [f64; 2],
    x0_m: f64,
    rules: &Rules,
) -> Result<Response, IdentifyError> {
    let mut s = scenario.clone();
    s.input = InputConfig::Constant(Constant { angles_rad: angles.to_vec() });
    s.initial.position_m[0] = x0_m;
    s.initial.velocity_m_s = [0.0, 0.0];
    s.initial.angular_velocity_rad_s = 0.0;
    let n = (rules.horizon_s * rules.rate_hz).round() as usize;
    if n == 0 || !(rules.window_s > 0.0 && rules.window_s <= rules.horizon_s) {
        return Err(IdentifyError::RecordLength(rules.horizon_s));
    }
    let times: Vec<f64> = (1..=n).map(|k| k as f64 / rules.rate_hz).collect();
    let x = plant_output(&s, &times)?;
    let from = times.partition_point(|&t| t < rules.horizon_s - rules.window_s);
    let heading: Vec<f64> = x[from..].iter().map(|v| v[row::HEADING]).collect();
    let (lo, hi) =
        heading.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
    let end = x[n - 1];
    Ok(Response {
        mode: rules.classify(&heading),
        lateral_m: end[row::POSITION_X] - x0_m,
        downstream_m: end[row::POSITION_Y] - s.initial.position_m[1],
        heading_advance_rad: heading.last().copied().unwrap_or(0.0)
            - heading.first().copied().unwrap_or(0.0),
        heading_range_rad: hi - lo,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat rudder at `φ` and at `φ + π` is the same plate (its drag goes with `|sin α|`, eq
    /// (8)), so the drifter must respond the same to integration accuracy.
    #[test]
    fn a_rudder_turned_by_half_a_turn_is_the_same_rudder() {
        let s = Scenario::paper(crate::scenario::Case::ParabolicConstant);
        let rules = Rules { horizon_s: 40.0, window_s: 20.0, ..Rules::DEFAULT };
        let a = response(&s, [0.0, 1.9], 0.3, &rules).unwrap();
        let b = response(&s, [std::f64::consts::PI, 1.9], 0.3, &rules).unwrap();
        assert!((a.lateral_m - b.lateral_m).abs() < 1e-9, "{a:?} vs {b:?}");
        assert!((a.downstream_m - b.downstream_m).abs() < 1e-9);
        assert_eq!(a.mode, b.mode);
    }

    #[test]
    fn the_rules_tell_a_turn_from_a_swing_from_a_settled_heading() {
        let r = Rules::DEFAULT;
        let turn: Vec<f64> = (0..600).map(|k| k as f64 * 0.012).collect();
        let swing: Vec<f64> = (0..600).map(|k| 0.3 * (k as f64 * 0.05).sin()).collect();
        let settled: Vec<f64> = (0..600).map(|k| 1.0 + 1e-3 * (k as f64 * 0.05).sin()).collect();
        assert_eq!(r.classify(&turn), Mode::Rotational);
        assert_eq!(r.classify(&swing), Mode::Oscillatory);
        assert_eq!(r.classify(&settled), Mode::Stable);
        // A turn backwards is a turn too.
        let back: Vec<f64> = turn.iter().map(|v| -v).collect();
        assert_eq!(r.classify(&back), Mode::Rotational);
    }
}
