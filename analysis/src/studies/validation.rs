//! The held-out validation suite: `drifter estimate`'s path, run on a seeded family of drifters
//! the estimator was not developed on.
//!
//! Each member is drawn from ranges stated in [`Ranges`] (rudder areas, rudder centres, the
//! heading convention, the flow, the input, the record length and the sensor). Its records are
//! simulated at the default noise, written as track CSV files, read back and estimated exactly
//! as a user's file is (`simulate --measured` → CSV → `estimate`: the global search, then
//! Levenberg–Marquardt, then the goodness-of-fit verdict). The scenario the estimate is given
//! holds *nominal* rudder areas, each the true area times a factor drawn from
//! [`Ranges::nominal_factor`]: a user knows the drifter's build, not its drag today. Everything
//! is drawn from the `validation` seed stream ([`crate::seeds`]), so the family is the same on
//! every machine and independent of every other study's records.
//!
//! Per record it keeps the error, whether `Θ*` lies in the 95 % and 99.9 % ellipses, the verdict,
//! and whether the global search landed in the basin of `Θ*` (the fit started at `Θ*` itself ends
//! within 0.01 `√tr P` of it).

use std::f64::consts::FRAC_PI_2;

use drifter::flow::{FlowConfig, Parabolic, Uniform};
use drifter::identify::verdict::{GlobalSearch, Verdict};
use drifter::identify::{fisher, mle, sqrt_trace_crlb, Measured, Nuisance};
use drifter::input::{Constant, InputConfig, Piecewise, Sinusoidal};
use drifter::measurement::{Measurement, Sampled};
use drifter::model::Convention;
use drifter::scenario::{Case, Scenario};
use polars::prelude::{Column, DataFrame};
use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::io::track::{read_track, track_frame, write_track, PositionForm, Track, TrackOptions};
use crate::seeds::Stream;
use crate::tools::estimation::{
    estimate, reading_error, record_of, simulate_track, verdict_of, Estimate, Method,
    RudderInterpolation, RudderSource, Sampling, READING_TOLERANCE,
};

/// What a GNSS receiver alone measures.
const POSITION_ONLY: Measured =
    Measured { position: true, velocity: false, heading: false, turn_rate: false };

/// χ² with two degrees of freedom at 99.9 %: `−2 ln 0.001`.
pub const CHI2_2_999: f64 = 13.815_510_557_964_274;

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

/// What one record's estimate gave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// `‖Θ̂ − Θ*‖`, 1/m, or `None` if the estimate failed.
    pub error: Option<f64>,
    /// `Θ*` inside the reported 95 % ellipse.
    pub in_95: bool,
    /// `Θ*` inside the reported 99.9 % ellipse.
    pub in_999: bool,
    /// The verdict (`None` if the estimate failed).
    pub verdict: Option<Verdict>,
    /// The global search ended in the basin of `Θ*`.
    pub basin: bool,
    /// `drifter estimate` warned that reading the logged rudder angles between rows biases `Θ̂`
    /// by more than [`READING_TOLERANCE`] of `√tr P`.
    pub warned: bool,
    /// For a warned record: the estimate a user gets by following the warning's advice for a
    /// known program, `--input scenario`.
    pub remedied: Option<Remedy>,
}

/// The estimate of a warned record with the scenario's own input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Remedy {
    /// `Θ*` inside the reported 95 % ellipse.
    pub in_95: bool,
    /// `Θ*` inside the reported 99.9 % ellipse.
    pub in_999: bool,
    /// The verdict.
    pub verdict: Option<Verdict>,
}

impl Outcome {
    /// `Θ*` in the 95 % ellipse of the answer a user keeps: the remedied one if warned.
    pub fn kept_in_95(&self) -> bool {
        self.remedied.map_or(self.error.is_some() && self.in_95, |r| r.in_95)
    }
}

/// Records per member and members of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Size {
    /// Members of the family (the first `members` of the seeded sequence).
    pub members: usize,
    /// Records per member, each with its own noise seed.
    pub records: usize,
}

impl Size {
    /// `make validate`: 50 members × 4 records.
    pub const FULL: Size = Size { members: 50, records: 4 };
    /// The sample CI runs: the first 6 members × 2 records.
    pub const SAMPLE: Size = Size { members: 6, records: 2 };
}

/// A member's results.
#[derive(Debug, Clone)]
pub struct MemberResult {
    /// The member.
    pub member: Member,
    /// `√tr CRLB` at the member's record length and sensor, at `Θ*`.
    pub bound: Option<f64>,
    /// Per record.
    pub outcomes: Vec<Outcome>,
}

impl MemberResult {
    /// RMS error over the records that gave an estimate.
    pub fn rms(&self) -> Option<f64> {
        let e: Vec<f64> = self.outcomes.iter().filter_map(|o| o.error).collect();
        (!e.is_empty()).then(|| (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt())
    }
}

/// One record of `m`: simulated with noise seed `seed`, written as a track CSV into `dir`,
/// read back and estimated as `drifter estimate` does.
fn run_record(m: &Member, seed: u64, dir: &std::path::Path) -> Result<Outcome> {
    let Measurement::Sampled(mut noise) = m.truth.measurement else {
        return Err(Error::invalid("a validation member measures with noise"));
    };
    noise.seed = seed;
    let mut track = simulate_track(
        &m.truth,
        &noise,
        Sampling { horizon_s: m.length_s, dropout: 0.0, jitter_s: 0.0 },
    )?;
    if m.sensor == "gnss-1hz" {
        track = Track { velocity: None, heading: None, turn_rate: None, ..track };
    }
    let path = dir.join(format!("member-{}-seed-{seed}.csv", m.index));
    write_track(&path, &mut track_frame(&track, PositionForm::Metres)?)?;
    let options = TrackOptions {
        river_bearing_deg: 0.0,
        heading: crate::io::track::HeadingConvention::Model,
        max_gap_s: 1.5,
        ignore_columns: false,
    };
    let back = read_track(&path, &options)?;
    std::fs::remove_file(&path).ok();
    let noise = crate::tools::estimation::sensor_of(&m.nominal);
    let (model, record) =
        record_of(&m.nominal, &back, &noise, [0.0, 0.0], RudderSource::Track(m.interpolation))?;
    let star = m.truth.theta_star();
    let est = estimate(
        &model,
        &record,
        &model.initial_estimate(),
        Method::Mle,
        Nuisance::NONE,
        Some(&GlobalSearch::default()),
    )?;
    let failed = Outcome {
        error: None,
        in_95: false,
        in_999: false,
        verdict: None,
        basin: false,
        warned: false,
        remedied: None,
    };
    if !est.converged() {
        return Ok(failed);
    }
    let Some(cov) = est.covariance else {
        return Ok(failed);
    };
    let d2 = |est: &Estimate| {
        est.covariance.and_then(|c| c.try_inverse()).map(|info| {
            let e = est.theta - star;
            (e.transpose() * info * e)[(0, 0)]
        })
    };
    let from_truth = mle::fit(&model, &record, &star).ok().filter(|f| f.converged());
    let basin =
        from_truth.is_some_and(|f| (f.theta - est.theta).norm() <= 0.01 * cov.trace().sqrt());
    let warned = reading_error(&model, &back, &record, &est, m.interpolation, Nuisance::NONE)
        .is_some_and(|r| r.ratio > READING_TOLERANCE);
    let remedied = if warned {
        let (own, record) =
            record_of(&m.nominal, &back, &noise, [0.0, 0.0], RudderSource::Scenario)?;
        let again = estimate(
            &own,
            &record,
            &own.initial_estimate(),
            Method::Mle,
            Nuisance::NONE,
            Some(&GlobalSearch::default()),
        )?;
        let d = d2(&again).filter(|_| again.converged());
        Some(Remedy {
            in_95: d.is_some_and(|d| d <= drifter::identify::CHI2_2_95),
            in_999: d.is_some_and(|d| d <= CHI2_2_999),
            verdict: verdict_of(&own, &record, &again, Nuisance::NONE).map(|c| c.verdict),
        })
    } else {
        None
    };
    let d = d2(&est);
    Ok(Outcome {
        error: Some((est.theta - star).norm()),
        in_95: d.is_some_and(|d| d <= drifter::identify::CHI2_2_95),
        in_999: d.is_some_and(|d| d <= CHI2_2_999),
        verdict: verdict_of(&model, &record, &est, Nuisance::NONE).map(|c| c.verdict),
        basin,
        warned,
        remedied,
    })
}

/// Runs the suite of `size` drawn from `ranges`; `progress(done, total)` after each record.
pub fn run(
    size: Size,
    ranges: &Ranges,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<MemberResult>> {
    let members: Vec<Member> =
        (0..size.members).map(|k| member(k, ranges)).collect::<Result<_>>()?;
    let dir = tempfile::tempdir().map_err(|e| Error::invalid(format!("a scratch folder: {e}")))?;
    let jobs: Vec<(usize, usize)> =
        (0..size.members).flat_map(|m| (0..size.records).map(move |r| (m, r))).collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let outcomes: Vec<Outcome> = jobs
        .par_iter()
        .map(|&(m, r)| {
            let seed =
                Stream::new("validation").case("records").case(&m.to_string()).seed(r as u64);
            let o = run_record(&members[m], seed, dir.path())
                .map_err(Error::of(members[m].truth.name.clone()));
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, jobs.len());
            o
        })
        .collect::<Result<_>>()?;
    members
        .into_par_iter()
        .enumerate()
        .map(|(k, member)| {
            let Measurement::Sampled(noise) = member.truth.measurement else {
                unreachable!("members measure with noise")
            };
            let measured = if member.sensor == "gnss-1hz" { POSITION_ONLY } else { Measured::ALL };
            let bound = fisher(&member.truth, &noise, measured, member.length_s)
                .ok()
                .and_then(|f| f.information.last().and_then(sqrt_trace_crlb));
            let outcomes = outcomes[k * size.records..(k + 1) * size.records].to_vec();
            Ok(MemberResult { member, bound, outcomes })
        })
        .collect()
}

/// The suite's totals and the checks of the trustworthy-estimates issue.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Records run.
    pub records: usize,
    /// Records whose estimate failed (did not converge or had no covariance).
    pub failed: usize,
    /// Records with `Θ*` in the 95 % ellipse.
    pub covered_95: usize,
    /// Records with `Θ*` outside the 99.9 % ellipse.
    pub outside_999: usize,
    /// Of those, flagged `inconsistent` or `ambiguous`.
    pub outside_999_flagged: usize,
    /// Records called `consistent` with `Θ*` outside the 99.9 % ellipse.
    pub consistent_outside_999: usize,
    /// Records with the rudder-reading warning.
    pub warned: usize,
    /// Records neither flagged by the verdict nor warned, with `Θ*` outside the 99.9 % ellipse.
    pub unflagged_outside_999: usize,
    /// Records whose kept answer (remedied if warned) has `Θ*` in the 95 % ellipse.
    pub kept_covered_95: usize,
    /// Warned records whose remedied answer has `Θ*` outside the 99.9 % ellipse and is called
    /// `consistent`.
    pub remedied_unflagged_outside_999: usize,
    /// Verdict counts: consistent, inconsistent, ambiguous.
    pub verdicts: [usize; 3],
    /// Records whose global search ended in the basin of `Θ*`.
    pub basin: usize,
}

/// At most this fraction of the records may be called `consistent` with `Θ*` outside their
/// 99.9 % ellipse.
pub const CONSISTENT_OUTSIDE_LIMIT: f64 = 0.005;
/// At least this fraction of the global searches must end in the basin of `Θ*`.
pub const BASIN_GOAL: f64 = 0.99;

impl Summary {
    /// Totals over `results`.
    pub fn of(results: &[MemberResult]) -> Summary {
        let mut s = Summary {
            records: 0,
            failed: 0,
            covered_95: 0,
            outside_999: 0,
            outside_999_flagged: 0,
            consistent_outside_999: 0,
            warned: 0,
            unflagged_outside_999: 0,
            kept_covered_95: 0,
            remedied_unflagged_outside_999: 0,
            verdicts: [0; 3],
            basin: 0,
        };
        for o in results.iter().flat_map(|r| &r.outcomes) {
            s.records += 1;
            if o.error.is_none() {
                s.failed += 1;
                continue;
            }
            s.covered_95 += usize::from(o.in_95);
            s.warned += usize::from(o.warned);
            s.kept_covered_95 += usize::from(o.kept_in_95());
            if let Some(r) = o.remedied {
                s.remedied_unflagged_outside_999 +=
                    usize::from(!r.in_999 && r.verdict == Some(Verdict::Consistent));
            }
            s.basin += usize::from(o.basin);
            match o.verdict {
                Some(Verdict::Consistent) => s.verdicts[0] += 1,
                Some(Verdict::Inconsistent) => s.verdicts[1] += 1,
                Some(Verdict::Ambiguous) => s.verdicts[2] += 1,
                None => {}
            }
            if !o.in_999 {
                s.outside_999 += 1;
                if o.verdict == Some(Verdict::Consistent) {
                    s.consistent_outside_999 += 1;
                    s.unflagged_outside_999 += usize::from(!o.warned);
                } else {
                    s.outside_999_flagged += 1;
                }
            }
        }
        s
    }

    /// The checks that fail, in words (empty if both hold).
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        let n = self.records as f64;
        if (self.unflagged_outside_999 + self.remedied_unflagged_outside_999) as f64
            > CONSISTENT_OUTSIDE_LIMIT * n
        {
            out.push(format!(
                "{} of {} records are called consistent, without a rudder-reading warning or after its remedy, with Θ* outside their 99.9 % ellipse (at most {:.1} % allowed)",
                self.unflagged_outside_999 + self.remedied_unflagged_outside_999,
                self.records,
                100.0 * CONSISTENT_OUTSIDE_LIMIT
            ));
        }
        if (self.basin as f64) < BASIN_GOAL * n {
            out.push(format!(
                "the global search found the basin of Θ* in {} of {} records (at least {:.0} % required)",
                self.basin,
                self.records,
                100.0 * BASIN_GOAL
            ));
        }
        out
    }
}

/// The per-member table: what was drawn, the bound, the RMS error, the efficiency and the
/// counts of coverage, verdicts and basins.
pub fn frame(results: &[MemberResult]) -> Result<DataFrame> {
    let col = |name: &str, f: &dyn Fn(&MemberResult) -> f64| {
        Column::new(name.into(), results.iter().map(f).collect::<Vec<f64>>())
    };
    let count = |name: &str, f: &dyn Fn(&Outcome) -> bool| {
        Column::new(
            name.into(),
            results
                .iter()
                .map(|r| r.outcomes.iter().filter(|o| f(o)).count() as u32)
                .collect::<Vec<u32>>(),
        )
    };
    let text = |name: &str, f: &dyn Fn(&Member) -> String| {
        Column::new(name.into(), results.iter().map(|r| f(&r.member)).collect::<Vec<String>>())
    };
    let nan = f64::NAN;
    Ok(DataFrame::new_infer_height(vec![
        Column::new(
            "member".into(),
            results.iter().map(|r| r.member.index as u32).collect::<Vec<_>>(),
        ),
        text("flow", &|m| m.flow.into()),
        text("input", &|m| m.input.into()),
        text("sensor", &|m| m.sensor.into()),
        text("convention", &|m| format!("{:?}", m.truth.convention)),
        col("length_s", &|r| r.member.length_s),
        col("area1_m2", &|r| r.member.truth.rudders[0].area_m2),
        col("area2_m2", &|r| r.member.truth.rudders[1].area_m2),
        col("beta1", &|r| r.member.truth.theta_star().x),
        col("beta2", &|r| r.member.truth.theta_star().y),
        col("sqrt_tr_crlb", &|r| r.bound.unwrap_or(nan)),
        col("rms", &|r| r.rms().unwrap_or(nan)),
        col("efficiency", &|r| match (r.rms(), r.bound) {
            (Some(e), Some(b)) if b > 0.0 => e / b,
            _ => nan,
        }),
        Column::new(
            "records".into(),
            results.iter().map(|r| r.outcomes.len() as u32).collect::<Vec<_>>(),
        ),
        count("failed", &|o| o.error.is_none()),
        count("covered_95", &|o| o.error.is_some() && o.in_95),
        count("outside_999", &|o| o.error.is_some() && !o.in_999),
        count("consistent", &|o| o.verdict == Some(Verdict::Consistent)),
        count("inconsistent", &|o| o.verdict == Some(Verdict::Inconsistent)),
        count("ambiguous", &|o| o.verdict == Some(Verdict::Ambiguous)),
        count("basin", &|o| o.basin),
        count("warned", &|o| o.warned),
        count("kept_covered_95", &|o| o.kept_in_95()),
    ])?)
}

#[cfg(test)]
mod tests {
    use super::*;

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
