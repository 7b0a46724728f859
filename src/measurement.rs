//! What the estimator is told about the plant.
//!
//! The paper feeds the filters of eqs (12)–(13) the exact, continuous position, velocity,
//! heading and turn rate ([`Measurement::Exact`], the default). A drifter in a river has a
//! GNSS receiver and an IMU instead: [`Measurement::Sampled`] samples the true state at a fixed
//! rate `1/h` and adds independent Gaussian noise to each measured quantity.
//!
//! The filters cannot simply be driven by the held (staircase) position: `s²/Λ(s)` of a
//! staircase jumps by the position increment at every sample (about 7 cm at 0.68 m/s and
//! 10 Hz), far above `y` itself (of the order of the acceleration, 0.1 m/s²). So the sampled
//! model uses `y = s²/Λ p = 1/Λ (ṗ̇)` with the derivative of the measured velocity taken as a
//! train of increments: at sample `k` the `1/Λ` blocks of `y` receive the impulse
//! `v̂_k − v̂_{k−1}`, and those of `Φ` the impulse `h (Ĝ_k + Ĝ_{k−1})/2`, the trapezoidal
//! integral of eq (10)'s regressor `G` at the measured states (`p̂`, `ṗ̂`, `θ̂`, `ω̂`, with the
//! known rudder angles). Noise-free, `v_k − v_{k−1} = ∫ Gᵀ Θ* dt`, so `y ≈ Φᵀ Θ*` (eq (15))
//! holds up to the trapezoidal error `O(h³)` per interval; with noise, the velocity noise
//! enters `y` and all four measured quantities enter `Φ` through `G`. Between samples the
//! filters evolve freely.
//!
//! The plant itself always evolves with its true state. Neither filter depends on the
//! estimate, so the superposition sweep engine still applies; but `y ≠ Φᵀ Θ*` in general, and
//! the estimate may never settle inside the ball of eq (27).
//!
//! Noise is drawn from a PCG-64 generator seeded by [`Sampled::seed`], six standard normals per
//! sample instant in a fixed order (position 1, 2, velocity 1, 2, heading, turn rate), so a
//! run is reproducible bit for bit and two runs with the same seed see the same noise whatever
//! engine or estimator they use.

use rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use crate::model::PlantState;
use crate::plane::V2;

/// The measurement model of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "model", rename_all = "kebab-case")]
pub enum Measurement {
    /// Exact, continuous state, as in the paper.
    #[default]
    Exact,
    /// Sampled, noisy, held (see the module documentation).
    Sampled(Sampled),
}

/// Sampling rate and noise of [`Measurement::Sampled`].
///
/// The paper has no measurement model. The defaults ([`Sampled::gnss_imu`]) are what a small
/// drifter with an RTK-GNSS receiver and a MEMS IMU plausibly delivers at 10 Hz: RTK position
/// noise of about 2 cm, Doppler velocity noise of about 5 cm/s, heading from a dual-antenna
/// receiver or magnetometer-aided attitude filter to about 0.6° (0.01 rad), and gyro noise of
/// about 0.3°/s (0.005 rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sampled {
    /// Samples per second. The sampling period must be a multiple of the output interval.
    pub rate_hz: f64,
    /// Standard deviation of each position component, m.
    pub position_sigma_m: f64,
    /// Standard deviation of each velocity component, m/s.
    pub velocity_sigma_m_s: f64,
    /// Standard deviation of the heading, rad.
    pub heading_sigma_rad: f64,
    /// Standard deviation of the turn rate, rad/s.
    pub angular_velocity_sigma_rad_s: f64,
    /// Seed of the noise generator.
    pub seed: u64,
}

impl Sampled {
    /// The documented GNSS/IMU defaults with noise seed `seed`.
    pub fn gnss_imu(seed: u64) -> Sampled {
        Sampled {
            rate_hz: 10.0,
            position_sigma_m: 0.02,
            velocity_sigma_m_s: 0.05,
            heading_sigma_rad: 0.01,
            angular_velocity_sigma_rad_s: 0.005,
            seed,
        }
    }

    /// The same sampling with every standard deviation multiplied by `factor`.
    pub fn scaled(&self, factor: f64) -> Sampled {
        Sampled {
            position_sigma_m: self.position_sigma_m * factor,
            velocity_sigma_m_s: self.velocity_sigma_m_s * factor,
            heading_sigma_rad: self.heading_sigma_rad * factor,
            angular_velocity_sigma_rad_s: self.angular_velocity_sigma_rad_s * factor,
            ..*self
        }
    }

    /// Sampling period, s.
    pub fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// A fresh noise source for one run.
    pub fn noise(&self) -> Noise {
        Noise { config: *self, rng: Pcg64Mcg::seed_from_u64(self.seed) }
    }
}

/// The noise of one run, drawn in sample order.
#[derive(Debug, Clone)]
pub struct Noise {
    config: Sampled,
    rng: Pcg64Mcg,
}

impl Noise {
    /// The measured state at the next sample instant, given the true one.
    pub fn measure(&mut self, truth: &PlantState) -> PlantState {
        let c = self.config;
        let mut draw = |sigma: f64| -> f64 {
            let z: f64 = StandardNormal.sample(&mut self.rng);
            sigma * z
        };
        let dp = V2::new(draw(c.position_sigma_m), draw(c.position_sigma_m));
        let dv = V2::new(draw(c.velocity_sigma_m_s), draw(c.velocity_sigma_m_s));
        let dh = draw(c.heading_sigma_rad);
        let dw = draw(c.angular_velocity_sigma_rad_s);
        PlantState {
            position: truth.position + dp,
            velocity: truth.velocity + dv,
            heading: truth.heading + dh,
            angular_velocity: truth.angular_velocity + dw,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_noise_other_seed_other_noise() {
        let truth = PlantState {
            position: V2::new(1.0, 2.0),
            velocity: V2::zeros(),
            heading: 0.0,
            angular_velocity: 0.0,
        };
        let run = |seed| {
            let mut n = Sampled::gnss_imu(seed).noise();
            (0..5).map(|_| n.measure(&truth).position).collect::<Vec<_>>()
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }

    #[test]
    fn sample_standard_deviation_matches_the_configured_one() {
        let truth = PlantState {
            position: V2::zeros(),
            velocity: V2::zeros(),
            heading: 0.0,
            angular_velocity: 0.0,
        };
        let mut n = Sampled::gnss_imu(1).noise();
        let k = 20_000;
        let var = (0..k).map(|_| n.measure(&truth).heading.powi(2)).sum::<f64>() / k as f64;
        // Standard error of a variance estimate from 20 000 normals is about 1 %.
        approx::assert_relative_eq!(var.sqrt(), 0.01, max_relative = 0.03);
    }
}
