//! Experiment design: rudder schedules that make `Θ` identifiable from a sampled, noisy record.
//!
//! The paper compares two hand-picked inputs, eqs (26) and (28). Here the input is a point of a
//! parametrised [`Family`] and is scored by a [`Criterion`] of the Fisher information `F(T)` of
//! [`crate::identify`] at the record length `T`:
//!
//! | criterion | minimised cost | optimum |
//! |---|---|---|
//! | D | `−ln det F(T)` | smallest confidence-ellipse area |
//! | A | `tr F(T)⁻¹` | smallest `√tr CRLB`, the RMS error bound |
//! | E | `−λ_min F(T)` | best-determined worst direction |
//!
//! A family maps a parameter vector `p ∈ [0, 1]ⁿ` (values outside are clamped) to an input that
//! lies inside the scenario's rudder limits by construction, so that any optimiser can search
//! the unit box. A schedule that takes the drifter out of the river (parabolic flow:
//! `|x − x_c| > width/2` at any sample) is [`Evaluation::leaves_river_at_s`]: its information
//! would come from still water beyond the banks, so a design must refuse it rather than score
//! it. This module computes; choosing `p` (the optimiser, several starts) is the analysis
//! crate's.

use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};

use crate::flow::FlowConfig;
use crate::identify::{
    accumulate, plant_sensitivities, IdentifyError, Measured, ESTIMATION_TOLERANCES,
};
use crate::input::{InputConfig, Piecewise, SumOfSinusoids, DEFAULT_SLEW_S};
use crate::measurement::Sampled;
use crate::scenario::Scenario;

/// What a design optimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Criterion {
    /// `max ln det F`.
    D,
    /// `min tr F⁻¹`.
    A,
    /// `max λ_min F`.
    E,
}

impl Criterion {
    /// Every criterion.
    pub const ALL: [Criterion; 3] = [Criterion::D, Criterion::A, Criterion::E];

    /// One-letter name, as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Criterion::D => "d",
            Criterion::A => "a",
            Criterion::E => "e",
        }
    }

    /// The cost to minimise for information `f`; `+∞` where `f` is not positive definite (no
    /// bound exists, so the schedule identifies nothing).
    pub fn cost(self, f: &Matrix2<f64>) -> f64 {
        let sym = (f + f.transpose()) * 0.5;
        let (lo, hi) = crate::plane::symmetric_eigenvalues(&sym);
        if !(lo > 0.0 && hi.is_finite()) {
            return f64::INFINITY;
        }
        match self {
            Criterion::D => -(lo.ln() + hi.ln()),
            Criterion::A => 1.0 / lo + 1.0 / hi,
            Criterion::E => -lo,
        }
    }
}

/// A parametrised family of rudder schedules over a record of length `T`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "family", rename_all = "kebab-case")]
pub enum Family {
    /// `segments` equal segments over `T`, a pair of angles each ([`Piecewise`], with the
    /// default slew): `2 · segments` parameters, each angle `lo + (hi − lo) p`.
    Piecewise {
        /// Number of segments.
        segments: usize,
    },
    /// Per rudder a mean and `terms` sinusoids ([`SumOfSinusoids`]): `2 (1 + 3 terms)`
    /// parameters. The mean is `lo + (hi − lo) p`; the amplitudes share the room to the
    /// nearer limit (`a_j = room · p_j / terms`, so `Σ a_j ≤ room` and the swing stays inside
    /// the limits); frequencies are `p · max_frequency_rad_s`, phases `2π p`.
    SumOfSinusoids {
        /// Sinusoids per rudder.
        terms: usize,
        /// Highest frequency, rad/s.
        max_frequency_rad_s: f64,
    },
}

impl Family {
    /// Name, as on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Family::Piecewise { .. } => "piecewise",
            Family::SumOfSinusoids { .. } => "sum-of-sinusoids",
        }
    }

    /// Number of parameters.
    pub fn dimension(&self) -> usize {
        match *self {
            Family::Piecewise { segments } => 2 * segments,
            Family::SumOfSinusoids { terms, .. } => 2 * (1 + 3 * terms),
        }
    }

    /// The schedule of parameters `p` (clamped to `[0, 1]`) for a record of `horizon_s` within
    /// `limits` `[lo, hi]` (rad).
    ///
    /// # Panics
    /// If `p` does not have [`Family::dimension`] entries.
    pub fn schedule(&self, p: &[f64], limits: [f64; 2], horizon_s: f64) -> InputConfig {
        assert_eq!(p.len(), self.dimension(), "parameter count of {}", self.name());
        let u: Vec<f64> = p.iter().map(|x| x.clamp(0.0, 1.0)).collect();
        let [lo, hi] = limits;
        let angle = |x: f64| lo + (hi - lo) * x;
        match *self {
            Family::Piecewise { segments } => {
                let segment_s = horizon_s / segments as f64;
                InputConfig::Piecewise(Piecewise {
                    segment_s,
                    slew_s: DEFAULT_SLEW_S.min(segment_s),
                    angles_rad: (0..2)
                        .map(|i| (0..segments).map(|k| angle(u[i * segments + k])).collect())
                        .collect(),
                })
            }
            Family::SumOfSinusoids { terms, max_frequency_rad_s } => {
                let per = 1 + 3 * terms;
                let mut s = SumOfSinusoids {
                    mean_rad: vec![],
                    amplitude_rad: vec![],
                    angular_frequency_rad_s: vec![],
                    phase_rad: vec![],
                };
                for i in 0..2 {
                    let v = &u[i * per..(i + 1) * per];
                    let mean = angle(v[0]);
                    let room = (mean - lo).min(hi - mean).max(0.0);
                    let term = |j: usize, k: usize| v[1 + 3 * j + k];
                    s.mean_rad.push(mean);
                    s.amplitude_rad
                        .push((0..terms).map(|j| room * term(j, 0) / terms as f64).collect());
                    s.angular_frequency_rad_s
                        .push((0..terms).map(|j| max_frequency_rad_s * term(j, 1)).collect());
                    s.phase_rad
                        .push((0..terms).map(|j| std::f64::consts::TAU * term(j, 2)).collect());
                }
                InputConfig::SumOfSinusoids(s)
            }
        }
    }
}

/// A schedule's information and whether the drifter stays in the river.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// `F(T)`, (1/m)⁻².
    pub information: Matrix2<f64>,
    /// `√tr F(T)⁻¹`, 1/m, or `None` if `F` is singular.
    pub sqrt_trace_crlb: Option<f64>,
    /// First sample at which the drifter is beyond a bank (parabolic flow), s.
    pub leaves_river_at_s: Option<f64>,
    /// Largest distance from the centreline over the samples (parabolic flow; 0 otherwise), m.
    pub max_lateral_m: f64,
    /// Positions at the samples, m (for drawing the path).
    pub path: Vec<[f64; 2]>,
}

impl Evaluation {
    /// The criterion's cost, `+∞` if the schedule leaves the river or identifies nothing.
    pub fn cost(&self, criterion: Criterion) -> f64 {
        if self.leaves_river_at_s.is_some() {
            f64::INFINITY
        } else {
            criterion.cost(&self.information)
        }
    }
}

/// `F(T)` of `scenario` (with its own input) measured with `noise` in `measured` over
/// `horizon_s`, and the river check. The scenario is validated first, so an input outside the
/// rudder limits is an error naming its field.
pub fn evaluate(
    scenario: &Scenario,
    noise: &Sampled,
    measured: Measured,
    horizon_s: f64,
) -> Result<Evaluation, IdentifyError> {
    if !(horizon_s > 0.0 && horizon_s.is_finite()) {
        return Err(IdentifyError::RecordLength(horizon_s));
    }
    let rows = measured.checked_rows(noise)?;
    let samples =
        plant_sensitivities(scenario, noise.period_s(), horizon_s, ESTIMATION_TOLERANCES)?;
    let rec = accumulate(&samples, &rows);
    let information = rec.information.last().copied().unwrap_or_else(Matrix2::zeros);
    // The path from the known start at t = 0 on (the information has no sample there).
    let p0 = scenario.initial.position_m;
    let path: Vec<(f64, [f64; 2])> =
        std::iter::once((0.0, p0)).chain(samples.iter().map(|s| (s.t, [s.x[0], s.x[1]]))).collect();
    let (mut leaves, mut max_lateral) = (None, 0.0f64);
    if let FlowConfig::Parabolic(f) = &scenario.flow {
        for &(t, p) in &path {
            let d = (p[0] - f.centreline_x_m).abs();
            max_lateral = max_lateral.max(d);
            if leaves.is_none() && d > 0.5 * f.width_m {
                leaves = Some(t);
            }
        }
    }
    Ok(Evaluation {
        information,
        sqrt_trace_crlb: crate::identify::sqrt_trace_crlb(&information),
        leaves_river_at_s: leaves,
        max_lateral_m: max_lateral,
        path: path.into_iter().map(|(_, p)| p).collect(),
    })
}

/// [`evaluate`] for the schedule of `family` at `p`.
pub fn evaluate_schedule(
    scenario: &Scenario,
    family: &Family,
    p: &[f64],
    noise: &Sampled,
    measured: Measured,
    horizon_s: f64,
) -> Result<Evaluation, IdentifyError> {
    let mut s = scenario.clone();
    s.input = family.schedule(p, s.rudder_limits_rad, horizon_s);
    evaluate(&s, noise, measured, horizon_s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::RudderInput;

    #[test]
    fn costs_order_informations_as_their_criteria_say() {
        let small = Matrix2::new(1.0, 0.0, 0.0, 4.0);
        let big = Matrix2::new(2.0, 0.0, 0.0, 4.0);
        for c in Criterion::ALL {
            assert!(c.cost(&big) < c.cost(&small), "{c:?}");
        }
        assert_eq!(Criterion::A.cost(&Matrix2::new(1.0, 1.0, 1.0, 1.0)), f64::INFINITY);
        assert!((Criterion::A.cost(&small) - 1.25).abs() < 1e-12);
    }

    #[test]
    fn every_schedule_of_a_family_stays_within_the_limits() {
        let limits = [1.0, 2.0];
        for family in [
            Family::Piecewise { segments: 3 },
            Family::SumOfSinusoids { terms: 2, max_frequency_rad_s: 3.0 },
        ] {
            for seed in 0..20u64 {
                let p: Vec<f64> = (0..family.dimension())
                    .map(|k| ((seed * 7919 + k as u64 * 104_729) % 1000) as f64 / 999.0 * 1.4 - 0.2)
                    .collect();
                let input = family.schedule(&p, limits, 30.0);
                for i in 0..2 {
                    let (a, b) = input.angle_range(i);
                    assert!(a >= 1.0 - 1e-12 && b <= 2.0 + 1e-12, "{family:?}: [{a}, {b}]");
                    for k in 0..300 {
                        let phi = input.angle(i, k as f64 * 0.1);
                        assert!((1.0 - 1e-12..=2.0 + 1e-12).contains(&phi));
                    }
                }
            }
        }
    }
}
