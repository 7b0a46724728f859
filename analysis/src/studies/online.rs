//! Online estimation against the bound: every recursive estimator of `drifter::identify`
//! (`ekf`, `iekf`, `ukf`, `mhe`) on the same seeded records, its RMS error at 5, 10, 20 and
//! 30 s against `√tr CRLB`, its bias against its spread, its normalised error `eᵀP⁻¹e` (2 on
//! average for a filter whose covariance is right) and how often its 95 % ellipse covers `Θ*`.
//! `drifter online-study` runs it and writes `analysis/ONLINE.md` and `results/online.csv`.
//!
//! One rule for every estimator: each starts at the scenario's initial estimate (the grid
//! corner of eqs (22)–(23)), knows everything but `Θ`, is tuned by
//! `drifter::identify::online::Tuning::rule`, and reads the same records. Records are drawn from
//! their own seed stream (`online`, per case, sensor and level), independent of the
//! identifiability study's. Two sensors: the full 10-Hz GNSS/IMU of the paper's measurement (30 s;
//! at 0.001, 0.01, 0.1 and 1 × the default noise) and a GNSS receiver alone at 1 Hz (60 s,
//! default noise).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use drifter::identify::online::Track;
use drifter::identify::{fisher, in_ellipse_95, simulate_record, sqrt_trace_crlb, Measured};
use drifter::identify::{mle, OnlineKind};
use drifter::measurement::Sampled;
use drifter::plane::V2;
use drifter::scenario::{Case, Scenario};
use polars::prelude::{Column, DataFrame};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::seeds::Stream;

/// Noise levels of the full sensor, multiples of the default.
pub const LEVELS: [f64; 4] = [0.001, 0.01, 0.1, 1.0];

/// The sensors of the study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Sensor {
    /// Every quantity at 10 Hz, 30 s.
    Full,
    /// Positions alone at 1 Hz, 60 s.
    Gnss1Hz,
}

impl Sensor {
    /// The name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Sensor::Full => "gnss-imu-10hz",
            Sensor::Gnss1Hz => "gnss-1hz",
        }
    }

    /// What is measured.
    pub fn measured(self) -> Measured {
        match self {
            Sensor::Full => Measured::ALL,
            Sensor::Gnss1Hz => {
                Measured { position: true, velocity: false, heading: false, turn_rate: false }
            }
        }
    }

    /// The sampling at `factor` × the default noise, seed 0.
    pub fn noise(self, factor: f64) -> Sampled {
        let base = Sampled::gnss_imu(0).scaled(factor);
        match self {
            Sensor::Full => base,
            Sensor::Gnss1Hz => Sampled { rate_hz: 1.0, ..base },
        }
    }

    /// Record length, s.
    pub fn horizon_s(self) -> f64 {
        match self {
            Sensor::Full => 30.0,
            Sensor::Gnss1Hz => 60.0,
        }
    }

    /// Times at which the errors are reported, s.
    pub fn times_s(self) -> Vec<f64> {
        match self {
            Sensor::Full => vec![5.0, 10.0, 20.0, 30.0],
            Sensor::Gnss1Hz => vec![10.0, 20.0, 30.0, 60.0],
        }
    }
}

/// How many records the study draws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Size {
    /// Records per case at the default noise, full sensor.
    pub default_seeds: u64,
    /// Records per case at the other levels, full sensor.
    pub other_seeds: u64,
    /// Records per case with the 1-Hz GNSS receiver alone.
    pub gnss_seeds: u64,
    /// Length of the one long track on which the online estimate is compared with the batch
    /// MLE, s (0: none).
    pub long_track_s: f64,
}

impl Size {
    /// The committed study: 400 records per case at the default noise, 100 at the others and
    /// with the receiver alone; one 1-h track.
    pub const FULL: Size =
        Size { default_seeds: 400, other_seeds: 100, gnss_seeds: 100, long_track_s: 3600.0 };
}

/// One group of records: case, sensor, noise level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Group {
    pub case: Case,
    pub sensor: Sensor,
    pub level: f64,
    pub seeds: u64,
}

/// Every group of `size`.
pub fn groups(size: Size) -> Vec<Group> {
    let mut out = Vec::new();
    for case in Case::ALL {
        for level in LEVELS {
            let seeds = if level == 1.0 { size.default_seeds } else { size.other_seeds };
            out.push(Group { case, sensor: Sensor::Full, level, seeds });
        }
        out.push(Group { case, sensor: Sensor::Gnss1Hz, level: 1.0, seeds: size.gnss_seeds });
    }
    out.retain(|g| g.seeds > 0);
    out
}

/// The noise seed of record `k` of a group: the study's own stream.
pub fn seed(g: &Group, k: u64) -> u64 {
    Stream::new("online").case(g.case.name()).case(g.sensor.name()).level(g.level).seed(k)
}

/// One estimator on one record at the report times: the error vector and whether the 95 %
/// ellipse covered `Θ*` and its normalised error `eᵀP⁻¹e` (`None` where it failed).
type Outcome = Vec<Option<(V2, bool, f64)>>;

/// Every estimator on record `k` of `g`.
fn one_record(g: &Group, k: u64) -> Result<Vec<Outcome>> {
    let s = Scenario::paper(g.case);
    let star = s.theta_star();
    let mut noise = g.sensor.noise(g.level);
    noise.seed = seed(g, k);
    let record = simulate_record(&s, &noise, g.sensor.measured(), g.sensor.horizon_s())
        .map_err(|e| Error::invalid(format!("record {k} of {}: {e}", g.case.name())))?;
    let times = g.sensor.times_s();
    Ok(OnlineKind::ALL
        .iter()
        .map(|kind| match kind.run(&s, &record, &s.initial_estimate()) {
            Ok(track) => at_times(&track, &times, &star),
            Err(_) => vec![None; times.len()],
        })
        .collect())
}

fn at_times(track: &Track, times: &[f64], star: &V2) -> Outcome {
    times
        .iter()
        .map(|&t| {
            let k = track.index_at(t)?;
            let (theta, p) = (track.theta[k], track.covariance[k]);
            let e = theta - star;
            let nees = p.try_inverse().map(|i| (e.transpose() * i * e)[0])?;
            Some((e, in_ellipse_95(&theta, &p, star)?, nees))
        })
        .collect()
}

/// One estimator at one time of one group.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub case: Case,
    pub sensor: Sensor,
    pub level: f64,
    pub estimator: OnlineKind,
    pub time_s: f64,
    /// Records run, and of them those with an estimate.
    pub records: usize,
    pub estimated: usize,
    /// RMS error and its 95 % interval (from the standard error of the mean squared error).
    pub rms: f64,
    pub rms_interval: (f64, f64),
    /// `√tr CRLB` at the time.
    pub bound: f64,
    /// Share of the mean squared error that is bias, `‖mean e‖² / mean ‖e‖²`.
    pub bias_share: f64,
    /// Mean of `eᵀP⁻¹e` (2 if the covariance is right).
    pub nees: f64,
    /// Records whose 95 % ellipse covered `Θ*`.
    pub covered: usize,
}

impl Row {
    /// RMS / bound, with its interval.
    pub fn efficiency(&self) -> (f64, f64, f64) {
        (self.rms / self.bound, self.rms_interval.0 / self.bound, self.rms_interval.1 / self.bound)
    }
}

/// Cost of one update per estimator on one 120-s record at 10 Hz, ms (one thread, measured
/// after the Monte Carlo).
#[derive(Debug, Clone, PartialEq)]
pub struct Cost {
    pub estimator: OnlineKind,
    pub median_ms: f64,
    pub mean_ms: f64,
    pub p99_ms: f64,
    pub max_ms: f64,
}

/// The online estimate at the end of a long track beside the batch MLE.
#[derive(Debug, Clone, PartialEq)]
pub struct LongTrack {
    pub case: Case,
    pub length_s: f64,
    pub online: V2,
    pub online_sigma: V2,
    pub batch: V2,
    pub batch_sigma: V2,
    /// `(Θ̂_online − Θ̂_batch)ᵀ P_online⁻¹ (…)`: inside its 95 % ellipse below 5.99.
    pub distance: f64,
    pub online_wall_s: f64,
}

/// Everything the report needs.
#[derive(Debug, Clone)]
pub struct Online {
    pub size: Size,
    pub rows: Vec<Row>,
    pub costs: Vec<Cost>,
    pub long_track: Option<LongTrack>,
    pub wall_s: f64,
}

/// Number of records of `size` (for progress).
pub fn record_count(size: Size) -> usize {
    groups(size).iter().map(|g| g.seeds as usize).sum()
}

/// Runs the study; `progress(done)` as records finish.
pub fn run(size: Size, progress: &(dyn Fn(usize) + Sync)) -> Result<Online> {
    let start = Instant::now();
    let groups = groups(size);
    let jobs: Vec<(usize, u64)> =
        groups.iter().enumerate().flat_map(|(i, g)| (0..g.seeds).map(move |k| (i, k))).collect();
    let done = AtomicUsize::new(0);
    // The long track is one sequential run: it shares the cores with the Monte Carlo instead
    // of following it on one of them.
    let (outcomes, long_track) = rayon::join(
        || {
            jobs.par_iter()
                .map(|&(i, k)| {
                    let out = one_record(&groups[i], k)?;
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1);
                    Ok((i, out))
                })
                .collect::<Result<Vec<(usize, Vec<Outcome>)>>>()
        },
        || (size.long_track_s > 0.0).then(|| long_track(size.long_track_s)).transpose(),
    );
    let (outcomes, long_track) = (outcomes?, long_track?);
    let mut rows = Vec::new();
    for (i, g) in groups.iter().enumerate() {
        let s = Scenario::paper(g.case);
        let info = fisher(&s, &g.sensor.noise(g.level), g.sensor.measured(), g.sensor.horizon_s())
            .map_err(|e| Error::invalid(e.to_string()))?;
        for (e, kind) in OnlineKind::ALL.iter().enumerate() {
            for (t, &time_s) in g.sensor.times_s().iter().enumerate() {
                let got: Vec<(V2, bool, f64)> =
                    outcomes.iter().filter(|(j, _)| *j == i).filter_map(|(_, o)| o[e][t]).collect();
                let bound = sqrt_trace_crlb(&info.at(time_s)).unwrap_or(f64::NAN);
                rows.push(summarise(g, *kind, time_s, &got, bound));
            }
        }
    }
    let costs = OnlineKind::ALL.iter().map(|&k| cost(k)).collect::<Result<_>>()?;
    Ok(Online { size, rows, costs, long_track, wall_s: start.elapsed().as_secs_f64() })
}

fn summarise(
    g: &Group,
    estimator: OnlineKind,
    time_s: f64,
    got: &[(V2, bool, f64)],
    bound: f64,
) -> Row {
    let n = got.len().max(1) as f64;
    let sq: Vec<f64> = got.iter().map(|(e, _, _)| e.norm_squared()).collect();
    let mse = sq.iter().sum::<f64>() / n;
    let var = sq.iter().map(|v| (v - mse).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    let se = (var / n).sqrt();
    let mean = got.iter().fold(V2::zeros(), |a, (e, _, _)| a + e) / n;
    Row {
        case: g.case,
        sensor: g.sensor,
        level: g.level,
        estimator,
        time_s,
        records: g.seeds as usize,
        estimated: got.len(),
        rms: mse.sqrt(),
        rms_interval: ((mse - 1.96 * se).max(0.0).sqrt(), (mse + 1.96 * se).sqrt()),
        bound,
        bias_share: mean.norm_squared() / mse,
        nees: got.iter().map(|(_, _, q)| q).sum::<f64>() / n,
        covered: got.iter().filter(|(_, c, _)| *c).count(),
    }
}

/// Update costs on one 120-s record (parabolic-sinusoidal, default noise, seed of its own).
fn cost(kind: OnlineKind) -> Result<Cost> {
    let s = Scenario::paper(Case::ParabolicSinusoidal);
    let mut noise = Sampled::gnss_imu(0);
    noise.seed = Stream::new("online-cost").seed(0);
    let record = simulate_record(&s, &noise, Measured::ALL, 120.0)
        .map_err(|e| Error::invalid(e.to_string()))?;
    let mut est = kind
        .start(&s, record.measured, &record.noise, &s.initial_estimate())
        .map_err(|e| Error::invalid(e.to_string()))?;
    let mut ms = Vec::with_capacity(record.t.len());
    for (t, z) in record.t.iter().zip(&record.z) {
        let c = Instant::now();
        est.update(*t, z).map_err(|e| Error::invalid(e.to_string()))?;
        ms.push(c.elapsed().as_secs_f64() * 1e3);
    }
    let mean_ms = ms.iter().sum::<f64>() / ms.len() as f64;
    ms.sort_by(f64::total_cmp);
    let at = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize];
    Ok(Cost { estimator: kind, median_ms: at(0.5), mean_ms, p99_ms: at(0.99), max_ms: at(1.0) })
}

/// The moving-horizon estimate at the end of a long parabolic-sinusoidal track against the
/// batch MLE of the whole track (started at the online estimate).
fn long_track(length_s: f64) -> Result<LongTrack> {
    let s = Scenario::paper(Case::ParabolicSinusoidal);
    let mut noise = Sampled::gnss_imu(0);
    noise.seed = Stream::new("online-long-track").seed(0);
    let fail = |e: drifter::identify::IdentifyError| Error::invalid(e.to_string());
    let record = simulate_record(&s, &noise, Measured::ALL, length_s).map_err(fail)?;
    let c = Instant::now();
    let track = OnlineKind::Mhe.run(&s, &record, &s.initial_estimate()).map_err(fail)?;
    let online_wall_s = c.elapsed().as_secs_f64();
    let online = *track.theta.last().expect("a long track has samples");
    let p = *track.covariance.last().expect("a long track has samples");
    let fit =
        mle::fit_with_tolerance(&s, &record, &online, drifter::identify::Nuisance::NONE, 1e-10)
            .map_err(fail)?;
    let q = fit.covariance.ok_or_else(|| Error::invalid("long track: singular information"))?;
    let d = online - fit.theta;
    let distance = p.try_inverse().map_or(f64::NAN, |i| (d.transpose() * i * d)[0]);
    let sd = |m: &nalgebra::Matrix2<f64>| V2::new(m[(0, 0)].sqrt(), m[(1, 1)].sqrt());
    Ok(LongTrack {
        case: Case::ParabolicSinusoidal,
        length_s,
        online,
        online_sigma: sd(&p),
        batch: fit.theta,
        batch_sigma: sd(&q),
        distance,
        online_wall_s,
    })
}

/// The results table.
pub fn frame(study: &Online) -> Result<DataFrame> {
    let r = &study.rows;
    let f = |name: &str, g: &dyn Fn(&Row) -> f64| {
        Column::new(name.into(), r.iter().map(g).collect::<Vec<f64>>())
    };
    let u = |name: &str, g: &dyn Fn(&Row) -> usize| {
        Column::new(name.into(), r.iter().map(|x| g(x) as u32).collect::<Vec<u32>>())
    };
    let s = |name: &str, g: &dyn Fn(&Row) -> String| {
        Column::new(name.into(), r.iter().map(g).collect::<Vec<String>>())
    };
    Ok(DataFrame::new_infer_height(vec![
        s("case", &|x| x.case.name().into()),
        s("sensor", &|x| x.sensor.name().into()),
        f("noise_factor", &|x| x.level),
        s("estimator", &|x| x.estimator.name().into()),
        f("time_s", &|x| x.time_s),
        u("records", &|x| x.records),
        u("estimated", &|x| x.estimated),
        f("rms", &|x| x.rms),
        f("rms_lo", &|x| x.rms_interval.0),
        f("rms_hi", &|x| x.rms_interval.1),
        f("sqrt_tr_crlb", &|x| x.bound),
        f("efficiency", &|x| x.efficiency().0),
        f("bias_share", &|x| x.bias_share),
        f("nees", &|x| x.nees),
        u("covered", &|x| x.covered),
    ])?)
}
