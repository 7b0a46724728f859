//! The Monte Carlo side of the study: the MLE, the EKF and every adaptation law on the same
//! seeded records, their RMS error against time and its ratio to the bound.
//!
//! One rule for every estimator: each starts at the scenario's initial estimate, the grid
//! corner `(−4.7, −4.3)` of eqs (22)–(23) (`‖Θ0 − Θ*‖ = 0.71`), knows everything but `Θ`
//! (flow, input, initial state), and sees the same records: seed `k` of a noise level is
//! [`Sampled::gnss_imu`]`(k)` scaled to that level, 10 Hz, every quantity. The MLE fits each
//! prefix of the record (5, 10, 20, 30 s): the first from the corner, each longer one from the
//! estimate of the one before (as a user refitting a growing log would; each fit still uses
//! only the data up to its time); the EKF and the laws run once over the whole record. The laws keep the gains of the estimator comparison.
//!
//! The laws are integrated at the estimators' tolerances
//! ([`drifter::identify::ESTIMATION_TOLERANCES`]) rather than the paper's 1e-10 / 1e-12:
//! their errors under noise are 0.1–10, so the tighter tolerances change no digit of the tables
//! and cost a quarter more right-hand sides. The post-processed law reads the basis of the law it
//! post-processes instead of integrating it again.

use crate::seeds::Stream;
use drifter::identify::ekf::{self, EkfTuning};
use drifter::identify::mle;
use drifter::identify::EstimatorKind as Kind;
use drifter::identify::{in_ellipse_95, simulate_record, Record};
use drifter::identify::{Measured, ESTIMATION_TOLERANCES};
use drifter::measurement::{Measurement, Sampled};
use drifter::plane::V2;
use drifter::regression::Regression;
use drifter::scenario::{Case, Scenario};
use drifter::sweep::Basis;

use crate::error::{Error, Result};
use crate::studies::estimators::law::{Law, POST_PROCESSOR_GATE};

/// Times at which the efficiency is reported, s.
pub const REPORT_TIMES_S: [f64; 4] = [5.0, 10.0, 20.0, 30.0];
/// Seeds at the default noise.
pub const DEFAULT_SEEDS: u64 = 200;
/// Seeds at the other noise levels above 0.
pub const OTHER_SEEDS: u64 = 10;
/// Seeds of the MLE with the initial velocity and heading unknown (default noise, 30 s).
pub const NUISANCE_SEEDS: u64 = 50;

/// Every estimator of the Monte Carlo, by name: `mle`, `ekf`, then the laws.
pub fn estimator_names() -> Vec<String> {
    let mut names = vec![Kind::Mle.name().to_string(), Kind::Ekf.name().to_string()];
    names.extend(Law::all().iter().map(Law::name));
    names
}

/// Times at which an estimator's error is kept: every second for the recursive ones, the
/// report times for the MLE (one fit each).
pub fn times_of(estimator: &str) -> Vec<f64> {
    if estimator == Kind::Mle.name() {
        REPORT_TIMES_S.to_vec()
    } else {
        (1..=30).map(f64::from).collect()
    }
}

/// One estimator's errors on one record: `‖Θ̂(t) − Θ*‖` at [`times_of`], `None` where it gave
/// no estimate (a fit that did not converge, a filter that failed).
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Estimator name.
    pub estimator: String,
    /// Errors at [`times_of`].
    pub errors: Vec<Option<f64>>,
    /// For the MLE at 30 s: whether its 95 % ellipse covered `Θ*`.
    pub covered: Option<bool>,
}

/// The noise seed of record `k` of `case` at `factor` × the default noise: its own stream per
/// case and level ([`crate::seeds`]), shared by every estimator (the comparison is paired).
pub fn seed(case: Case, factor: f64, k: u64) -> u64 {
    Stream::new("identifiability").case(case.name()).level(factor).seed(k)
}

/// The noise seed of record `k` of `case` in the nuisance Monte Carlo.
pub fn nuisance_seed(case: Case, k: u64) -> u64 {
    Stream::new("identifiability-nuisance").case(case.name()).seed(k)
}

/// The record of seed `seed` at `factor` × the default noise.
pub fn noise(factor: f64, seed: u64) -> Sampled {
    Sampled::gnss_imu(seed).scaled(factor)
}

/// The samples of `record` up to `t_end` (s), a nanosecond of rounding included.
pub fn prefix(record: &Record, t_end: f64) -> Record {
    record.prefix(t_end + 1e-9)
}

/// Runs every estimator on seed `seed` of `case` at `factor` × the default noise.
pub fn runs(case: Case, factor: f64, seed: u64) -> Result<Vec<Run>> {
    let s = Scenario::paper(case);
    let star = s.theta_star();
    let start = s.initial_estimate();
    let n = noise(factor, seed);
    let mut out = Vec::new();
    let fail = |e: String| Error::study(format!("{} seed {seed}", s.name), e);
    if factor > 0.0 {
        let record =
            simulate_record(&s, &n, Measured::ALL, 30.0).map_err(|e| fail(e.to_string()))?;
        let mut covered = None;
        let mut from = start;
        let errors = REPORT_TIMES_S
            .iter()
            .map(|&t| {
                let fit = mle::fit(&s, &prefix(&record, t), &from).ok()?;
                if !fit.converged() {
                    return None;
                }
                from = fit.theta;
                if t == 30.0 {
                    covered = fit.covariance.and_then(|c| in_ellipse_95(&fit.theta, &c, &star));
                }
                Some((fit.theta - star).norm())
            })
            .collect();
        out.push(Run { estimator: Kind::Mle.name().into(), errors, covered });
        let errors = match ekf::run(&s, &record, &start, EkfTuning::rule(&s)) {
            Ok(track) => times_of(Kind::Ekf.name())
                .iter()
                .map(|&t| {
                    let k = track.index_at(t)?;
                    Some((track.theta[k] - star).norm()).filter(|e| e.is_finite())
                })
                .collect(),
            Err(_) => vec![None; 30],
        };
        out.push(Run { estimator: Kind::Ekf.name().into(), errors, covered: None });
    }
    for (law, basis) in law_bases(case, Measurement::Sampled(n), Regression::default()) {
        let errors = match basis {
            Some(basis) => errors_at(&basis, &start, &star, &times_of("law")),
            None => vec![None; 30],
        };
        out.push(Run { estimator: law.name(), errors, covered: None });
    }
    Ok(out)
}

/// The basis of every law of [`Law::all`] on `case` with `measurement` and `regression`, at
/// the estimators' tolerances; `None` where a law refuses the scenario or its integration fails.
/// The post-processed law reuses the basis of the law it post-processes.
pub fn law_bases(
    case: Case,
    measurement: Measurement,
    regression: Regression,
) -> Vec<(Law, Option<Basis>)> {
    let mut native: Vec<(String, Option<Basis>)> = Vec::new();
    Law::all()
        .into_iter()
        .map(|law| {
            let basis = match law {
                Law::Native(e) => {
                    let mut ls = law.scenario(case, measurement);
                    ls.regression = regression;
                    (ls.integrator.rtol, ls.integrator.atol) = ESTIMATION_TOLERANCES;
                    // Read at report times only: the split integration under the sampled
                    // measurement too (`superposition_basis_for_reading`).
                    let b = law.basis_for_reading(&ls).ok();
                    native.push((e.name().to_string(), b.clone()));
                    b
                }
                Law::PostProcessed(e) => native
                    .iter()
                    .find(|(name, _)| name == e.name())
                    .and_then(|(_, b)| b.as_ref())
                    .map(|b| b.finite_time_post_processed(POST_PROCESSOR_GATE)),
            };
            (law, basis)
        })
        .collect()
}

/// `‖Θ(t) − Θ*‖` from `start` at each of `times` (the last sample at or before each), `None`
/// where it is not finite.
pub fn errors_at(basis: &Basis, start: &V2, star: &V2, times: &[f64]) -> Vec<Option<f64>> {
    times
        .iter()
        .map(|&t| {
            let theta: V2 = basis.sample_at(t).at(start).0;
            Some((theta - star).norm()).filter(|e| e.is_finite())
        })
        .collect()
}

/// RMS error of one estimator at one time over the seeds, with its 95 % interval.
#[derive(Debug, Clone, PartialEq)]
pub struct Rms {
    /// Seeds that gave an estimate.
    pub seeds: usize,
    /// Seeds that gave none.
    pub failures: usize,
    /// `√(mean ‖Θ̂ − Θ*‖²)`.
    pub rms: f64,
    /// 95 % interval of the RMS: the normal interval of the mean squared error (its standard
    /// error from the seeds' spread), square-rooted; the lower end is clipped at 0.
    pub interval: (f64, f64),
}

/// [`Rms`] of `errors` (one per seed; `None` a failure), or `None` if no seed gave one.
pub fn rms(errors: &[Option<f64>]) -> Option<Rms> {
    let ok: Vec<f64> = errors.iter().flatten().map(|e| e * e).collect();
    if ok.is_empty() {
        return None;
    }
    let n = ok.len() as f64;
    let mean = ok.iter().sum::<f64>() / n;
    let var = if ok.len() > 1 {
        ok.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    let half = 1.96 * (var / n).sqrt();
    Some(Rms {
        seeds: ok.len(),
        failures: errors.len() - ok.len(),
        rms: mean.sqrt(),
        interval: ((mean - half).max(0.0).sqrt(), (mean + half).sqrt()),
    })
}

/// The MLE with the initial velocity and heading unknown, on seed `seed` of `case` at the
/// default noise over 30 s, from the grid corner and a scenario that believes the drifter
/// starts at rest with heading 0 (the truth, here). Returns the error and whether the 95 %
/// ellipse covered `Θ*`, or `None` if the fit did not converge.
pub fn nuisance_run(case: Case, seed: u64) -> Result<Option<(f64, bool)>> {
    let s = Scenario::paper(case);
    let record = simulate_record(&s, &noise(1.0, seed), Measured::ALL, 30.0)
        .map_err(Error::of(format!("{} seed {seed}", s.name)))?;
    let free = super::bound::START_UNKNOWN;
    let Ok(fit) = mle::fit_with_nuisance(&s, &record, &s.initial_estimate(), free) else {
        return Ok(None);
    };
    if !fit.converged() {
        return Ok(None);
    }
    let star = s.theta_star();
    let covered =
        fit.covariance.and_then(|c| in_ellipse_95(&fit.theta, &c, &star)).unwrap_or(false);
    Ok(Some(((fit.theta - star).norm(), covered)))
}
