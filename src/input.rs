//! Rudder angle inputs `φ_i(t)`, the system inputs of Section 4.
//!
//! * [`Constant`]: `φ = [π/2 − 0.1, π/2 + 0.1]` in eq (26).
//! * [`Sinusoidal`]: `φ_i(t) = φ̄_i + a_i sin(ω_i t)`; eq (28) has `φ̄` of eq (26),
//!   `a = [0.1, 0.1]` rad and `ω = [1, 2]` rad/s.
//! * [`Table`]: angles logged or scheduled at given times, linear in between (not in the
//!   paper; a recorded track's rudder angles replay through it).
//!
//! Angles are measured in the body frame from the first body axis, as `α_i = ∠v¹ − φ_i` of
//! eq (8) requires.

use std::f64::consts::FRAC_PI_2;

use serde::{Deserialize, Serialize};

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
}

impl RudderInput for InputConfig {
    #[inline]
    fn angle(&self, rudder: usize, t: f64) -> f64 {
        match self {
            InputConfig::Constant(c) => c.angle(rudder, t),
            InputConfig::Sinusoidal(s) => s.angle(rudder, t),
            InputConfig::Table(s) => s.angle(rudder, t),
        }
    }
    fn len(&self) -> usize {
        match self {
            InputConfig::Constant(c) => c.len(),
            InputConfig::Sinusoidal(s) => s.len(),
            InputConfig::Table(s) => s.len(),
        }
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
