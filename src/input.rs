//! Rudder angle inputs `φ_i(t)`, the system inputs of Section 4.
//!
//! * [`Constant`]: `φ = [π/2 − 0.1, π/2 + 0.1]` in eq (26).
//! * [`Sinusoidal`]: `φ_i(t) = φ̄_i + a_i sin(ω_i t)`; eq (28) has `φ̄` of eq (26),
//!   `a = [0.1, 0.1]` rad and `ω = [1, 2]` rad/s.
//! * [`Table`]: angles logged or scheduled at given times, linear in between (not in the
//!   paper; a recorded track's rudder angles replay through it).
//! * [`Piecewise`]: a pair of angles held over each of N equal segments, with a smooth slew
//!   between segments (not in the paper; the experiment design's first family).
//! * [`SumOfSinusoids`]: per rudder, a mean plus any number of sinusoids with their own
//!   amplitude, frequency and phase (not in the paper; eq (28) is the one-term case with zero
//!   phase).
//!
//! Every schedule must stay within the scenario's rudder limits (`Scenario::rudder_limits_rad`),
//! which the scenario's validation checks with a bound that holds for all `t`.
//!
//! Angles are measured in the body frame from the first body axis, as `α_i = ∠v¹ − φ_i` of
//! eq (8) requires.

use std::f64::consts::FRAC_PI_2;

use serde::{Deserialize, Serialize};

use crate::validate::{all_finite, finite, invalid, non_negative, positive, same_len, FieldError};

/// A rudder angle schedule.
pub trait RudderInput {
    /// `φ_i(t)` in rad for rudder `i`.
    fn angle(&self, rudder: usize, t: f64) -> f64;
    /// Number of rudders the schedule drives.
    fn len(&self) -> usize;
    /// True if it drives no rudder.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Rudder angles held constant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Constant {
    /// `φ_i` in rad.
    pub angles_rad: Vec<f64>,
}

impl Constant {
    /// Eq (26).
    pub fn eq26() -> Self {
        Constant { angles_rad: vec![FRAC_PI_2 - 0.1, FRAC_PI_2 + 0.1] }
    }
}

impl RudderInput for Constant {
    #[inline]
    fn angle(&self, rudder: usize, _t: f64) -> f64 {
        self.angles_rad[rudder]
    }
    fn len(&self) -> usize {
        self.angles_rad.len()
    }
}

/// `φ_i(t) = φ̄_i + a_i sin(ω_i t)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sinusoidal {
    /// Mean angles `φ̄_i`, rad.
    pub mean_rad: Vec<f64>,
    /// Amplitudes `a_i`, rad.
    pub amplitude_rad: Vec<f64>,
    /// Angular frequencies `ω_i`, rad/s.
    pub angular_frequency_rad_s: Vec<f64>,
}

impl Sinusoidal {
    /// Eq (28).
    pub fn eq28() -> Self {
        Sinusoidal {
            mean_rad: vec![FRAC_PI_2 - 0.1, FRAC_PI_2 + 0.1],
            amplitude_rad: vec![0.1, 0.1],
            angular_frequency_rad_s: vec![1.0, 2.0],
        }
    }
}

impl RudderInput for Sinusoidal {
    #[inline]
    fn angle(&self, rudder: usize, t: f64) -> f64 {
        self.mean_rad[rudder]
            + self.amplitude_rad[rudder] * (self.angular_frequency_rad_s[rudder] * t).sin()
    }
    fn len(&self) -> usize {
        self.mean_rad.len()
    }
}

/// Rudder angles at given times, linear in between and held before the first and after the last
/// time. Linear interpolation is the choice for logged servo angles (a servo slews, it does not
/// jump); a schedule of held angles can be written with two rows per step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table {
    /// Times, s, strictly increasing.
    pub t_s: Vec<f64>,
    /// `angles_rad[i][k]`: `φ_i` at `t_s[k]`, rad.
    pub angles_rad: Vec<Vec<f64>>,
}

impl RudderInput for Table {
    #[inline]
    fn angle(&self, rudder: usize, t: f64) -> f64 {
        let a = &self.angles_rad[rudder];
        let k = self.t_s.partition_point(|&x| x <= t);
        if k == 0 {
            return a[0];
        }
        if k == self.t_s.len() {
            return a[k - 1];
        }
        let (t0, t1) = (self.t_s[k - 1], self.t_s[k]);
        a[k - 1] + (a[k] - a[k - 1]) * (t - t0) / (t1 - t0)
    }
    fn len(&self) -> usize {
        self.angles_rad.len()
    }
}

/// A pair of angles per segment: `φ_i(t) = angles_rad[i][k]` on segment `k`, i.e. for
/// `k·segment_s ≤ t < (k+1)·segment_s`, the last segment's angles held after the end. A
/// rudder servo cannot jump, so the first `slew_s` of each segment after the first blend from
/// the previous segment's angles by the smoothstep `3u² − 2u³` (continuous in angle and
/// rate). The paper has no such schedule; a slew of 0.2 s is the order of a hobby servo's
/// 60° in 0.15–0.2 s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Piecewise {
    /// Length of each segment, s.
    pub segment_s: f64,
    /// Duration of the blend at the start of each segment after the first, s (at most
    /// `segment_s`).
    #[serde(default = "default_slew")]
    pub slew_s: f64,
    /// `angles_rad[i][k]`: `φ_i` on segment `k`, rad.
    pub angles_rad: Vec<Vec<f64>>,
}

/// Slew of [`Piecewise`] when the key is absent, s.
pub const DEFAULT_SLEW_S: f64 = 0.2;

fn default_slew() -> f64 {
    DEFAULT_SLEW_S
}

impl Piecewise {
    /// Number of segments.
    pub fn segments(&self) -> usize {
        self.angles_rad.first().map_or(0, Vec::len)
    }
}

impl RudderInput for Piecewise {
    #[inline]
    fn angle(&self, rudder: usize, t: f64) -> f64 {
        let a = &self.angles_rad[rudder];
        let n = a.len();
        let k = ((t / self.segment_s).floor().max(0.0) as usize).min(n - 1);
        let into = t - k as f64 * self.segment_s;
        if k == 0 || into >= self.slew_s || self.slew_s <= 0.0 {
            return a[k];
        }
        let u = into / self.slew_s;
        a[k - 1] + (a[k] - a[k - 1]) * u * u * (3.0 - 2.0 * u)
    }
    fn len(&self) -> usize {
        self.angles_rad.len()
    }
}

/// `φ_i(t) = φ̄_i + Σ_j a_ij sin(ω_ij t + ψ_ij)`: any number of sinusoids per rudder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SumOfSinusoids {
    /// Mean angles `φ̄_i`, rad.
    pub mean_rad: Vec<f64>,
    /// `amplitude_rad[i][j]`: `a_ij`, rad.
    pub amplitude_rad: Vec<Vec<f64>>,
    /// `angular_frequency_rad_s[i][j]`: `ω_ij`, rad/s.
    pub angular_frequency_rad_s: Vec<Vec<f64>>,
    /// `phase_rad[i][j]`: `ψ_ij`, rad.
    pub phase_rad: Vec<Vec<f64>>,
}

impl RudderInput for SumOfSinusoids {
    #[inline]
    fn angle(&self, rudder: usize, t: f64) -> f64 {
        let (a, w, p) = (
            &self.amplitude_rad[rudder],
            &self.angular_frequency_rad_s[rudder],
            &self.phase_rad[rudder],
        );
        self.mean_rad[rudder]
            + a.iter().zip(w).zip(p).map(|((a, w), p)| a * (w * t + p).sin()).sum::<f64>()
    }
    fn len(&self) -> usize {
        self.mean_rad.len()
    }
}

/// The inputs a scenario can name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum InputConfig {
    /// See [`Constant`].
    Constant(Constant),
    /// See [`Sinusoidal`].
    Sinusoidal(Sinusoidal),
    /// See [`Table`].
    Table(Table),
    /// See [`Piecewise`].
    Piecewise(Piecewise),
    /// See [`SumOfSinusoids`].
    SumOfSinusoids(SumOfSinusoids),
}

impl InputConfig {
    /// For rudder `i`: a range `[lo, hi]` that holds `φ_i(t)` for every `t` (exact for every
    /// kind but the sums of sinusoids, whose bound `φ̄ ± Σ|a|` may not be reached).
    pub fn angle_range(&self, rudder: usize) -> (f64, f64) {
        let span = |v: &[f64]| {
            v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| (l.min(x), h.max(x)))
        };
        match self {
            InputConfig::Constant(c) => (c.angles_rad[rudder], c.angles_rad[rudder]),
            InputConfig::Sinusoidal(s) => {
                let a = s.amplitude_rad[rudder].abs();
                (s.mean_rad[rudder] - a, s.mean_rad[rudder] + a)
            }
            InputConfig::Table(t) => span(&t.angles_rad[rudder]),
            // The smoothstep blend stays between its end values.
            InputConfig::Piecewise(p) => span(&p.angles_rad[rudder]),
            InputConfig::SumOfSinusoids(s) => {
                let a: f64 = s.amplitude_rad[rudder].iter().map(|a| a.abs()).sum();
                (s.mean_rad[rudder] - a, s.mean_rad[rudder] + a)
            }
        }
    }
}

impl RudderInput for InputConfig {
    #[inline]
    fn angle(&self, rudder: usize, t: f64) -> f64 {
        match self {
            InputConfig::Constant(c) => c.angle(rudder, t),
            InputConfig::Sinusoidal(s) => s.angle(rudder, t),
            InputConfig::Table(s) => s.angle(rudder, t),
            InputConfig::Piecewise(s) => s.angle(rudder, t),
            InputConfig::SumOfSinusoids(s) => s.angle(rudder, t),
        }
    }
    fn len(&self) -> usize {
        match self {
            InputConfig::Constant(c) => c.len(),
            InputConfig::Sinusoidal(s) => s.len(),
            InputConfig::Table(s) => s.len(),
            InputConfig::Piecewise(s) => s.len(),
            InputConfig::SumOfSinusoids(s) => s.len(),
        }
    }
}

impl InputConfig {
    /// Checks the input for a drifter with `rudders` rudders and rudder limits `limits` (rad);
    /// the field is named relative to the scenario (`input.…`, `rudder_limits_rad`).
    pub fn validate(&self, rudders: usize, limits: [f64; 2]) -> Result<(), FieldError> {
        let n = rudders;
        match self {
            InputConfig::Constant(c) => {
                same_len("input.angles_rad", c.angles_rad.len(), n)?;
                all_finite("input.angles_rad", &c.angles_rad)?;
            }
            InputConfig::Sinusoidal(s) => {
                same_len("input.mean_rad", s.mean_rad.len(), n)?;
                same_len("input.amplitude_rad", s.amplitude_rad.len(), n)?;
                same_len("input.angular_frequency_rad_s", s.angular_frequency_rad_s.len(), n)?;
                all_finite("input.mean_rad", &s.mean_rad)?;
                all_finite("input.amplitude_rad", &s.amplitude_rad)?;
                all_finite("input.angular_frequency_rad_s", &s.angular_frequency_rad_s)?;
            }
            InputConfig::Table(tab) => {
                same_len("input.angles_rad", tab.angles_rad.len(), n)?;
                if tab.t_s.is_empty() {
                    return invalid("input.t_s", "the table has no rows".into());
                }
                all_finite("input.t_s", &tab.t_s)?;
                if let Some(k) = tab.t_s.windows(2).position(|w| w[1] <= w[0]) {
                    return invalid(
                        &format!("input.t_s[{}]", k + 1),
                        format!(
                            "times must increase strictly; {} s follows {} s",
                            tab.t_s[k + 1],
                            tab.t_s[k]
                        ),
                    );
                }
                for (i, a) in tab.angles_rad.iter().enumerate() {
                    same_len(&format!("input.angles_rad[{i}]"), a.len(), tab.t_s.len())?;
                    all_finite(&format!("input.angles_rad[{i}]"), a)?;
                }
            }
            InputConfig::Piecewise(p) => {
                positive("input.segment_s", p.segment_s)?;
                non_negative("input.slew_s", p.slew_s)?;
                if p.slew_s > p.segment_s {
                    return invalid(
                        "input.slew_s",
                        format!(
                            "the slew ({} s) must not exceed a segment ({} s)",
                            p.slew_s, p.segment_s
                        ),
                    );
                }
                same_len("input.angles_rad", p.angles_rad.len(), n)?;
                let k = p.segments();
                if k == 0 {
                    return invalid("input.angles_rad", "the schedule has no segments".into());
                }
                for (i, a) in p.angles_rad.iter().enumerate() {
                    if a.len() != k {
                        return invalid(
                            &format!("input.angles_rad[{i}]"),
                            format!(
                                "every rudder needs one angle per segment ({k}), got {}",
                                a.len()
                            ),
                        );
                    }
                    all_finite(&format!("input.angles_rad[{i}]"), a)?;
                }
            }
            InputConfig::SumOfSinusoids(q) => {
                same_len("input.mean_rad", q.mean_rad.len(), n)?;
                same_len("input.amplitude_rad", q.amplitude_rad.len(), n)?;
                same_len("input.angular_frequency_rad_s", q.angular_frequency_rad_s.len(), n)?;
                same_len("input.phase_rad", q.phase_rad.len(), n)?;
                all_finite("input.mean_rad", &q.mean_rad)?;
                for i in 0..n {
                    let terms = q.amplitude_rad[i].len();
                    for (name, v) in [
                        ("angular_frequency_rad_s", &q.angular_frequency_rad_s[i]),
                        ("phase_rad", &q.phase_rad[i]),
                    ] {
                        if v.len() != terms {
                            return invalid(
                                &format!("input.{name}[{i}]"),
                                format!("needs one entry per term of input.amplitude_rad[{i}] ({terms}), got {}", v.len()),
                            );
                        }
                        all_finite(&format!("input.{name}[{i}]"), v)?;
                    }
                    all_finite(&format!("input.amplitude_rad[{i}]"), &q.amplitude_rad[i])?;
                }
            }
        }
        self.check_limits(limits)
    }

    /// Every rudder angle within `limits` (the scenario's `rudder_limits_rad`) at all times.
    fn check_limits(&self, limits: [f64; 2]) -> Result<(), FieldError> {
        let [lo, hi] = limits;
        finite("rudder_limits_rad[0]", lo)?;
        finite("rudder_limits_rad[1]", hi)?;
        if lo >= hi {
            return invalid(
                "rudder_limits_rad",
                format!("the lower limit {lo} rad must lie below the upper limit {hi} rad"),
            );
        }
        let inside = |x: f64| (lo - 1e-12..=hi + 1e-12).contains(&x);
        let outside = |field: String, what: String| {
            invalid(&field, format!("{what} lies outside rudder_limits_rad = [{lo}, {hi}] rad"))
        };
        for i in 0..RudderInput::len(self) {
            let (a, b) = self.angle_range(i);
            if inside(a) && inside(b) {
                continue;
            }
            return match self {
                InputConfig::Constant(_) => {
                    outside(format!("input.angles_rad[{i}]"), format!("φ = {a} rad"))
                }
                InputConfig::Table(t) => {
                    let k = t.angles_rad[i].iter().position(|&x| !inside(x)).unwrap_or(0);
                    outside(
                        format!("input.angles_rad[{i}][{k}]"),
                        format!("φ = {} rad at t = {} s", t.angles_rad[i][k], t.t_s[k]),
                    )
                }
                InputConfig::Piecewise(p) => {
                    let k = p.angles_rad[i].iter().position(|&x| !inside(x)).unwrap_or(0);
                    outside(
                        format!("input.angles_rad[{i}][{k}]"),
                        format!("φ = {} rad on segment {k}", p.angles_rad[i][k]),
                    )
                }
                InputConfig::Sinusoidal(_) | InputConfig::SumOfSinusoids(_) => outside(
                    format!("input.amplitude_rad[{i}]"),
                    format!("the swing of rudder {i}, [{a:.6}, {b:.6}] rad,"),
                ),
            };
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn table_interpolates_linearly_and_holds_its_ends() {
        let t = Table { t_s: vec![0.0, 1.0, 3.0], angles_rad: vec![vec![1.0, 2.0, 0.0]] };
        assert_relative_eq!(t.angle(0, -1.0), 1.0);
        assert_relative_eq!(t.angle(0, 0.5), 1.5);
        assert_relative_eq!(t.angle(0, 1.0), 2.0);
        assert_relative_eq!(t.angle(0, 2.0), 1.0);
        assert_relative_eq!(t.angle(0, 9.0), 0.0);
    }

    #[test]
    fn piecewise_holds_each_segment_and_slews_smoothly_between_them() {
        let p = Piecewise { segment_s: 10.0, slew_s: 0.2, angles_rad: vec![vec![1.0, 2.0, 0.5]] };
        assert_relative_eq!(p.angle(0, 0.0), 1.0);
        assert_relative_eq!(p.angle(0, 9.99), 1.0);
        assert_relative_eq!(p.angle(0, 10.1), 1.5, epsilon = 1e-9);
        assert_relative_eq!(p.angle(0, 10.2), 2.0);
        assert_relative_eq!(p.angle(0, 25.0), 0.5);
        assert_relative_eq!(p.angle(0, 99.0), 0.5);
        // No jump at a segment boundary.
        assert_relative_eq!(p.angle(0, 10.0), 1.0);
        assert_eq!(InputConfig::Piecewise(p).angle_range(0), (0.5, 2.0));
    }

    #[test]
    fn one_term_sum_of_sinusoids_without_phase_is_eq28() {
        let e = Sinusoidal::eq28();
        let s = SumOfSinusoids {
            mean_rad: e.mean_rad.clone(),
            amplitude_rad: e.amplitude_rad.iter().map(|&a| vec![a]).collect(),
            angular_frequency_rad_s: e.angular_frequency_rad_s.iter().map(|&w| vec![w]).collect(),
            phase_rad: vec![vec![0.0], vec![0.0]],
        };
        for t in [0.0, 0.7, 3.1, 29.0] {
            for i in 0..2 {
                assert_relative_eq!(s.angle(i, t), e.angle(i, t));
            }
        }
    }

    #[test]
    fn sinusoid_of_eq28_starts_at_eq26_and_swings_by_a_tenth_of_a_radian() {
        let s = Sinusoidal::eq28();
        let c = Constant::eq26();
        for i in 0..2 {
            assert_relative_eq!(s.angle(i, 0.0), c.angle(i, 0.0));
        }
        assert_relative_eq!(s.angle(0, FRAC_PI_2), FRAC_PI_2 - 0.1 + 0.1);
        assert_relative_eq!(s.angle(1, FRAC_PI_2 / 2.0), FRAC_PI_2 + 0.1 + 0.1);
    }
}
