//! The held-out family: drifters drawn from stated ranges, each with the nominal scenario a user
//! would write for it.

use std::f64::consts::FRAC_PI_2;

use drifter::flow::{FlowConfig, Parabolic, Uniform};
use drifter::input::{Constant, InputConfig, Piecewise, Sinusoidal};
use drifter::measurement::{Measurement, Sampled};
use drifter::model::Convention;
use drifter::scenario::{Case, Scenario};
use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::error::{Error, Result};
use crate::seeds::Stream;
use crate::tools::estimation::RudderInterpolation;

/// The ranges the family is drawn from (uniformly, unless said).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ranges {
    /// Each rudder's area, m².
    pub area_m2: (f64, f64),
    /// Each coordinate of each rudder's centre in the body frame, m.
    pub centre_m: f64,
    /// The parabolic flow's peak speed and the uniform flow's speed, m/s.
    pub speed_m_s: (f64, f64),
    /// The parabolic flow's half-width, m.
    pub half_width_m: (f64, f64),
    /// Record length, s.
    pub length_s: (f64, f64),
    /// Nominal area over true area, per rudder.
    pub nominal_factor: (f64, f64),
}

impl Ranges {
    /// The suite's ranges: those of the trustworthy-estimates issue; the nominal factor
    /// 0.6–1.5 (not given there) lets a rudder have lost or gained up to about half its drag.
    pub const SUITE: Ranges = Ranges {
        area_m2: (0.03, 0.2),
        centre_m: 0.4,
        speed_m_s: (0.3, 0.9),
        half_width_m: (1.5, 5.0),
        length_s: (30.0, 120.0),
        nominal_factor: (0.6, 1.5),
    };
}

/// One member of the family: the true scenario, the scenario the estimate is given, and what
/// it measures.
#[derive(Debug, Clone)]
pub struct Member {
    /// Index in the family.
    pub index: usize,
    /// The drifter as it is.
    pub truth: Scenario,
    /// What the user writes: nominal areas, the initial estimate at their `Θ`, and the sensor.
    pub nominal: Scenario,
    /// `parabolic` or `uniform`.
    pub flow: &'static str,
    /// `constant`, `sinusoidal` or `piecewise`.
    pub input: &'static str,
    /// `gnss-imu-10hz` (every quantity) or `gnss-1hz` (position alone).
    pub sensor: &'static str,
    /// How the track's angles are read: cubic for smooth inputs, linear for the piecewise one
    /// (its 0.2-s slews would make a spline overshoot).
    pub interpolation: RudderInterpolation,
    /// Record length, s.
    pub length_s: f64,
}

fn uniform(rng: &mut Pcg64Mcg, (lo, hi): (f64, f64)) -> f64 {
    let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    lo + (hi - lo) * u
}

/// Member `index` of the family drawn from `ranges`.
pub fn member(index: usize, ranges: &Ranges) -> Result<Member> {
    let mut rng =
        Pcg64Mcg::seed_from_u64(Stream::new("validation").case("family").seed(index as u64));
    let mut truth = Scenario::paper(Case::ParabolicConstant);
    truth.name = format!("validation/{index}");
    for r in &mut truth.rudders {
        r.area_m2 = uniform(&mut rng, ranges.area_m2);
        let c = ranges.centre_m;
        r.centre_body_m = [uniform(&mut rng, (-c, c)), uniform(&mut rng, (-c, c))];
    }
    truth.convention =
        if rng.next_u64() % 2 == 0 { Convention::RigidBody } else { Convention::AsPrinted };
    let speed = uniform(&mut rng, ranges.speed_m_s);
    let flow = if rng.next_u64() % 2 == 0 {
        let half = uniform(&mut rng, ranges.half_width_m);
        truth.flow = FlowConfig::Parabolic(Parabolic {
            peak_speed_m_s: speed,
            width_m: 2.0 * half,
            ..match &truth.flow {
                FlowConfig::Parabolic(p) => *p,
                FlowConfig::Uniform(_) => unreachable!("the parabolic preset"),
            }
        });
        "parabolic"
    } else {
        truth.flow = FlowConfig::Uniform(Uniform { speed_m_s: speed });
        "uniform"
    };
    // Angles about π/2, where the rudders face the flow along the river.
    let around = |rng: &mut Pcg64Mcg, spread: f64| FRAC_PI_2 + uniform(rng, (-spread, spread));
    let (input, interpolation) = match rng.next_u64() % 3 {
        0 => {
            truth.input = InputConfig::Constant(Constant {
                angles_rad: vec![around(&mut rng, 0.5), around(&mut rng, 0.5)],
            });
            ("constant", RudderInterpolation::Cubic)
        }
        1 => {
            let mut one = || {
                (
                    around(&mut rng, 0.3),
                    uniform(&mut rng, (0.05, 0.2)),
                    uniform(&mut rng, (0.2, 2.0)),
                )
            };
            let (a, b) = (one(), one());
            truth.input = InputConfig::Sinusoidal(Sinusoidal {
                mean_rad: vec![a.0, b.0],
                amplitude_rad: vec![a.1, b.1],
                angular_frequency_rad_s: vec![a.2, b.2],
            });
            ("sinusoidal", RudderInterpolation::Cubic)
        }
        _ => {
            let segment_s = uniform(&mut rng, (5.0, 15.0));
            let n = (ranges.length_s.1 / segment_s).ceil() as usize + 1;
            let angles_rad =
                (0..2).map(|_| (0..n).map(|_| around(&mut rng, 0.5)).collect()).collect();
            truth.input = InputConfig::Piecewise(Piecewise {
                segment_s,
                slew_s: drifter::input::DEFAULT_SLEW_S,
                angles_rad,
            });
            ("piecewise", RudderInterpolation::Linear)
        }
    };
    let length_s = uniform(&mut rng, ranges.length_s).round();
    let full = rng.next_u64() % 2 == 0;
    let mut noise = Sampled::gnss_imu(0);
    if !full {
        noise.rate_hz = 1.0;
    }
    truth.measurement = Measurement::Sampled(noise);
    let mut nominal = truth.clone();
    for r in &mut nominal.rudders {
        r.area_m2 *= uniform(&mut rng, ranges.nominal_factor);
    }
    let theta = nominal.theta_star();
    nominal.initial_estimate = [theta.x, theta.y];
    truth.validate().map_err(Error::of(truth.name.clone()))?;
    nominal.validate().map_err(Error::of(nominal.name.clone()))?;
    Ok(Member {
        index,
        truth,
        nominal,
        flow,
        input,
        sensor: if full { "gnss-imu-10hz" } else { "gnss-1hz" },
        interpolation,
        length_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::validation::Size;

    /// The family is a fixed draw within its ranges, and the suite's members cover every flow,
    /// input, sensor and convention it names.
    #[test]
    fn members_are_seeded_within_their_ranges_and_cover_every_kind() {
        let r = Ranges::SUITE;
        let family: Vec<Member> = (0..Size::FULL.members).map(|k| member(k, &r).unwrap()).collect();
        for m in &family {
            for rudder in &m.truth.rudders {
                assert!((r.area_m2.0..=r.area_m2.1).contains(&rudder.area_m2), "{}", m.index);
                assert!(rudder.centre_body_m.iter().all(|c| c.abs() <= r.centre_m));
            }
            assert!((r.length_s.0..=r.length_s.1).contains(&m.length_s));
            for (t, n) in m.truth.rudders.iter().zip(&m.nominal.rudders) {
                let f = n.area_m2 / t.area_m2;
                assert!((r.nominal_factor.0..=r.nominal_factor.1).contains(&f), "{f}");
            }
            assert_eq!(m.nominal.initial_estimate(), m.nominal.theta_star());
        }
        let has = |f: &dyn Fn(&Member) -> bool| family.iter().any(f);
        for kind in ["constant", "sinusoidal", "piecewise"] {
            assert!(has(&|m| m.input == kind), "{kind}");
        }
        assert!(has(&|m| m.flow == "uniform") && has(&|m| m.flow == "parabolic"));
        assert!(has(&|m| m.sensor == "gnss-1hz") && has(&|m| m.sensor == "gnss-imu-10hz"));
        assert!(has(&|m| m.truth.convention == Convention::AsPrinted));
        assert!(has(&|m| m.truth.convention == Convention::RigidBody));
        assert_eq!(member(7, &r).unwrap().truth, family[7].truth, "the draw is seeded");
    }
}
