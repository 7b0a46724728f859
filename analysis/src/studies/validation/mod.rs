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
//!
//! The family is drawn in [`family`]; the totals, the checks and the table are in [`summary`];
//! the paper's own four cases, run through the same path with many records each, are in
//! [`paper`].

pub mod family;
pub mod paper;
pub mod summary;

use drifter::identify::verdict::{GlobalSearch, Verdict};
use drifter::identify::{fisher, mle, sqrt_trace_crlb, Measured, Nuisance};
use drifter::measurement::Measurement;
use rayon::prelude::*;

pub use family::{member, Member, Ranges};
pub use summary::{frame, Summary, BASIN_GOAL, CONSISTENT_OUTSIDE_LIMIT};

use crate::error::{Error, Result};
use crate::io::track::{read_track, track_frame, write_track, PositionForm, Track, TrackOptions};
use crate::seeds::Stream;
use crate::tools::estimation::{
    estimate, reading_error, record_of, simulate_track, verdict_of, Estimate, Method, RudderSource,
    Sampling, READING_TOLERANCE,
};

/// What a GNSS receiver alone measures.
const POSITION_ONLY: Measured =
    Measured { position: true, velocity: false, heading: false, turn_rate: false };

/// χ² with two degrees of freedom at 99.9 %: `−2 ln 0.001`.
pub const CHI2_2_999: f64 = 13.815_510_557_964_274;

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
        let errors: Vec<Option<f64>> = self.outcomes.iter().map(|o| o.error).collect();
        crate::studies::identifiability::monte_carlo::rms(&errors).map(|r| r.rms)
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
    let reading = reading_error(&model, &back, &record, &est, m.interpolation, Nuisance::NONE);
    let warned = reading.is_some_and(|r| r.ratio > READING_TOLERANCE);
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
            verdict: verdict_of(&own, &record, &again, Nuisance::NONE, None).map(|c| c.verdict),
        })
    } else {
        None
    };
    let d = d2(&est);
    Ok(Outcome {
        error: Some((est.theta - star).norm()),
        in_95: d.is_some_and(|d| d <= drifter::identify::CHI2_2_95),
        in_999: d.is_some_and(|d| d <= CHI2_2_999),
        verdict: verdict_of(&model, &record, &est, Nuisance::NONE, reading.as_ref())
            .map(|c| c.verdict),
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
    run_members(
        members,
        size.records,
        &|m, r| Stream::new("validation").case("records").case(&m.to_string()).seed(r as u64),
        progress,
    )
}

/// `records` records of each of `members`, record `r` of member `m` with noise seed
/// `seed(m, r)`, each through [`run_record`]; with each member's `√tr CRLB` at its length and
/// sensor. `progress(done, total)` after each record.
pub fn run_members(
    members: Vec<Member>,
    records: usize,
    seed: &(dyn Fn(usize, usize) -> u64 + Sync),
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<MemberResult>> {
    let dir = tempfile::tempdir().map_err(|e| Error::invalid(format!("a scratch folder: {e}")))?;
    let jobs: Vec<(usize, usize)> =
        (0..members.len()).flat_map(|m| (0..records).map(move |r| (m, r))).collect();
    // The records run on plain threads, each taking the next record, and each record's global
    // search runs its own parallel loops on rayon's pool. A rayon worker that waits for a nested
    // loop runs other jobs on its stack meanwhile, so records run as rayon jobs nest one above
    // the other and overflowed a worker's stack within the 1 800 records of a full run.
    use std::sync::atomic::{AtomicUsize, Ordering};
    let (next, done) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let workers = rayon::current_num_threads().clamp(1, jobs.len().max(1));
    let results: Vec<Vec<(usize, Result<Outcome>)>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let j = next.fetch_add(1, Ordering::Relaxed);
                        let Some(&(m, r)) = jobs.get(j) else { break mine };
                        let o = run_record(&members[m], seed(m, r), dir.path())
                            .map_err(Error::of(members[m].truth.name.clone()));
                        progress(done.fetch_add(1, Ordering::Relaxed) + 1, jobs.len());
                        mine.push((j, o));
                    }
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("a validation worker panicked")).collect()
    });
    let mut ordered: Vec<(usize, Result<Outcome>)> = results.into_iter().flatten().collect();
    ordered.sort_by_key(|(j, _)| *j);
    let outcomes: Vec<Outcome> = ordered.into_iter().map(|(_, o)| o).collect::<Result<_>>()?;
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
            let outcomes = outcomes[k * records..(k + 1) * records].to_vec();
            Ok(MemberResult { member, bound, outcomes })
        })
        .collect()
}
