//! River flows: the water velocity `v_{i,f}` of eq (2) as a function of position.
//!
//! The river is straight and flows along the second inertial axis (`+p^{0,2}`, the
//! longitudinal direction); the first axis is lateral (Section 4, Fig 2).
//!
//! * [`Parabolic`]: `u(x) = U_max (1 − (2 (x − x_c) / W)²)` for `|x − x_c| ≤ W/2`, with
//!   `U_max = 0.68 m/s` and `W = 4 m` in the paper.
//! * [`Uniform`]: `u = 0.34 m/s` everywhere (half the parabolic peak, Section 4.2).
//!
//! Outside the banks the paper says nothing. [`OutsideBanks::Still`] (the default) sets the flow
//! to zero there: the parabola would otherwise turn into an upstream current, which no river has.
//! [`OutsideBanks::Extrapolate`] keeps the parabola for comparison.

use serde::{Deserialize, Serialize};

use nalgebra::Matrix2;

use crate::plane::V2;

/// A steady planar flow field.
pub trait Flow {
    /// Water velocity at `position` (m, Σ0), in m/s.
    fn velocity(&self, position: &V2) -> V2;

    /// `∂u/∂p` at `position` (row = velocity component, column = coordinate), in 1/s. The
    /// default is a central difference of [`Flow::velocity`]; the flows of the paper override
    /// it with the closed form.
    fn velocity_gradient(&self, position: &V2) -> Matrix2<f64> {
        let h = 1e-6 * position.norm().max(1.0);
        let mut g = Matrix2::zeros();
        for c in 0..2 {
            let mut e = V2::zeros();
            e[c] = h;
            let d = (self.velocity(&(position + e)) - self.velocity(&(position - e))) / (2.0 * h);
            g.set_column(c, &d);
        }
        g
    }
}

/// What the parabolic profile does beyond its banks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum OutsideBanks {
    /// Zero velocity outside the banks.
    #[default]
    Still,
    /// The parabola continued (negative, upstream, outside the banks).
    Extrapolate,
}

/// Parabolic (Poiseuille-like) river profile across a straight channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Parabolic {
    /// Speed on the centreline, m/s (paper: 0.68).
    pub peak_speed_m_s: f64,
    /// Distance between the banks, m (paper: 4).
    pub width_m: f64,
    /// Lateral coordinate `x_c` of the centreline in Σ0, m.
    ///
    /// The paper starts every run at `p⁰ = [0, 0]` but does not say where that point lies across
    /// the river. `0` puts the start on the centreline: a start on a bank would be in still
    /// water, with no drag and no motion at all, so no estimate could converge there, against
    /// what Section 4.1 reports.
    pub centreline_x_m: f64,
    /// Flow beyond the banks; the paper is silent (see the module documentation).
    #[serde(default)]
    pub outside_banks: OutsideBanks,
}

impl Flow for Parabolic {
    fn velocity(&self, position: &V2) -> V2 {
        let half = 0.5 * self.width_m;
        let xi = (position.x - self.centreline_x_m) / half;
        if xi.abs() > 1.0 && self.outside_banks == OutsideBanks::Still {
            return V2::zeros();
        }
        V2::new(0.0, self.peak_speed_m_s * (1.0 - xi * xi))
    }

    /// `∂u_y/∂x = −2 U ξ / (W/2)` inside the banks; zero beyond them with still water.
    fn velocity_gradient(&self, position: &V2) -> Matrix2<f64> {
        let half = 0.5 * self.width_m;
        let xi = (position.x - self.centreline_x_m) / half;
        if xi.abs() > 1.0 && self.outside_banks == OutsideBanks::Still {
            return Matrix2::zeros();
        }
        Matrix2::new(0.0, 0.0, -2.0 * self.peak_speed_m_s * xi / half, 0.0)
    }
}

/// The same velocity everywhere, along the river.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Uniform {
    /// Speed along `+p^{0,2}`, m/s (paper: 0.34).
    pub speed_m_s: f64,
}

impl Flow for Uniform {
    fn velocity(&self, _position: &V2) -> V2 {
        V2::new(0.0, self.speed_m_s)
    }

    fn velocity_gradient(&self, _position: &V2) -> Matrix2<f64> {
        Matrix2::zeros()
    }
}

/// The flows a scenario can name.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "profile", rename_all = "kebab-case")]
pub enum FlowConfig {
    /// See [`Parabolic`].
    Parabolic(Parabolic),
    /// See [`Uniform`].
    Uniform(Uniform),
}

impl FlowConfig {
    /// The flow's speed parameter: the parabolic profile's peak speed or the uniform speed, m/s.
    pub fn speed_m_s(&self) -> f64 {
        match self {
            FlowConfig::Parabolic(p) => p.peak_speed_m_s,
            FlowConfig::Uniform(u) => u.speed_m_s,
        }
    }

    /// The same flow with its speed parameter set to `speed_m_s` (shape and width unchanged).
    pub fn with_speed(&self, speed_m_s: f64) -> FlowConfig {
        let mut f = *self;
        match &mut f {
            FlowConfig::Parabolic(p) => p.peak_speed_m_s = speed_m_s,
            FlowConfig::Uniform(u) => u.speed_m_s = speed_m_s,
        }
        f
    }
}

impl Flow for FlowConfig {
    #[inline]
    fn velocity(&self, position: &V2) -> V2 {
        match self {
            FlowConfig::Parabolic(f) => f.velocity(position),
            FlowConfig::Uniform(f) => f.velocity(position),
        }
    }

    fn velocity_gradient(&self, position: &V2) -> Matrix2<f64> {
        match self {
            FlowConfig::Parabolic(f) => f.velocity_gradient(position),
            FlowConfig::Uniform(f) => f.velocity_gradient(position),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn paper_parabola(outside: OutsideBanks) -> Parabolic {
        Parabolic {
            peak_speed_m_s: 0.68,
            width_m: 4.0,
            centreline_x_m: 0.0,
            outside_banks: outside,
        }
    }

    #[test]
    fn parabola_peaks_on_the_centreline_and_vanishes_at_the_banks() {
        let f = paper_parabola(OutsideBanks::Still);
        assert_relative_eq!(f.velocity(&V2::new(0.0, 3.0)).y, 0.68);
        assert_relative_eq!(f.velocity(&V2::new(2.0, 0.0)).y, 0.0, epsilon = 1e-15);
        assert_relative_eq!(f.velocity(&V2::new(-2.0, 0.0)).y, 0.0, epsilon = 1e-15);
        assert_relative_eq!(f.velocity(&V2::new(1.0, 0.0)).y, 0.68 * 0.75);
        assert_eq!(f.velocity(&V2::new(1.0, 0.0)).x, 0.0);
    }

    #[test]
    fn still_water_outside_the_banks_unless_extrapolated() {
        let p = V2::new(3.0, 0.0);
        assert_eq!(paper_parabola(OutsideBanks::Still).velocity(&p), V2::zeros());
        assert_relative_eq!(
            paper_parabola(OutsideBanks::Extrapolate).velocity(&p).y,
            0.68 * (1.0 - 2.25)
        );
    }

    #[test]
    fn uniform_mean_equals_half_the_parabolic_peak_in_the_paper() {
        let u = Uniform { speed_m_s: 0.34 };
        assert_relative_eq!(u.velocity(&V2::new(-7.0, 2.0)).y, 0.68 / 2.0);
    }
}
