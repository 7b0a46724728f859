//! The limit under noise: how much the sampled, noisy record says about `Θ` (the Cramér–Rao
//! bound of `drifter::identify`), and how close the project's estimators come to it (a
//! seeded Monte Carlo of the MLE, the EKF and every adaptation law). `drifter identifiability`
//! runs it and writes `analysis/IDENTIFIABILITY.md` ([`crate::report::identifiability`]) and the
//! tables its figures read.

pub mod bound;
pub mod monte_carlo;
pub mod regression;

use drifter::identify::EstimatorKind as Kind;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};

use drifter::identify::Nuisance;
use drifter::scenario::Case;
use polars::prelude::{Column, DataFrame};
use rayon::prelude::*;

use crate::error::Result;
use bound::{BoundRow, Directions, RecordLength, NOISE_LEVELS, RATES_HZ};
use monte_carlo::{Rms, Run, DEFAULT_SEEDS, NUISANCE_SEEDS, OTHER_SEEDS};

/// How large the study is: the committed one is [`Size::FULL`]; `drifter identifiability
/// --seeds --grid` (the Makefile's `SEEDS` and `GRID`) make a smaller one for review.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Size {
    /// Records per case at the default noise.
    pub default_seeds: u64,
    /// Records per case at every other noise level.
    pub other_seeds: u64,
    /// Records per case of the MLE with the initial velocity and heading unknown.
    pub nuisance_seeds: u64,
    /// Records per case and regression of the laws on the angular and stacked regressions.
    pub regression_seeds: u64,
    /// Points per side of the regression comparison's maps.
    pub grid: usize,
}

impl Size {
    /// The committed study.
    pub const FULL: Size = Size {
        default_seeds: DEFAULT_SEEDS,
        other_seeds: OTHER_SEEDS,
        nuisance_seeds: NUISANCE_SEEDS,
        regression_seeds: regression::SEEDS,
        grid: regression::GRID,
    };

    /// The committed study with every seed count capped at `seeds` and maps of `grid` points a
    /// side.
    pub fn capped(seeds: u64, grid: usize) -> Size {
        let f = Size::FULL;
        Size {
            default_seeds: f.default_seeds.min(seeds),
            other_seeds: f.other_seeds.min(seeds),
            nuisance_seeds: f.nuisance_seeds.min(seeds),
            regression_seeds: f.regression_seeds.min(seeds),
            grid,
        }
    }

    /// Seeds at noise level `factor`: one noise-free record at 0 (the laws only).
    pub fn seeds_at(&self, factor: f64) -> u64 {
        if factor == 0.0 {
            1
        } else if factor == 1.0 {
            self.default_seeds
        } else {
            self.other_seeds
        }
    }
}

/// One estimator's RMS error at one time, beside the bound.
#[derive(Debug, Clone, PartialEq)]
pub struct McRow {
    /// Paper case.
    pub case: Case,
    /// Multiple of the default noise.
    pub noise_factor: f64,
    /// Estimator name.
    pub estimator: String,
    /// Record length, s.
    pub time_s: f64,
    /// Seeds run.
    pub seeds: usize,
    /// The RMS error, or `None` if no seed gave an estimate.
    pub rms: Option<Rms>,
    /// `√tr CRLB` at the same time and noise (`None` at zero noise).
    pub bound: Option<f64>,
}

impl McRow {
    /// RMS error / `√tr CRLB`.
    pub fn efficiency(&self) -> Option<f64> {
        match (&self.rms, self.bound) {
            (Some(r), Some(b)) if b > 0.0 => Some(r.rms / b),
            _ => None,
        }
    }
}

/// Everything the report needs.
#[derive(Debug, Clone)]
pub struct Identifiability {
    /// `√tr CRLB(t)` per case and noise level.
    pub bounds: Vec<BoundRow>,
    /// The bound at 30 s with measured quantities left out.
    pub leave_out: Vec<BoundRow>,
    /// Record lengths per case, rate and goal.
    pub record_lengths: Vec<RecordLength>,
    /// Least-informed direction against the trench, per case.
    pub directions: Vec<Directions>,
    /// The Cramér–Rao covariances drawn over the convergence maps.
    pub ellipses: Vec<bound::EllipseRow>,
    /// The Monte Carlo's rows.
    pub monte_carlo: Vec<McRow>,
    /// Per case: the bound at 30 s with each of [`bound::nuisances`] unknown.
    pub nuisance_bounds: BTreeMap<Case, Vec<bound::NuisanceBound>>,
    /// Per case: the MLE with initial velocity and heading unknown, its RMS error at 30 s and
    /// (covered, converged seeds).
    pub nuisance_mle: BTreeMap<Case, (Option<Rms>, (usize, usize))>,
    /// MLE coverage of `Θ*` by its 95 % ellipse at 30 s and the default noise: (covered, seeds)
    /// per case.
    pub coverage: BTreeMap<Case, (usize, usize)>,
    /// Every law on the translational, angular and stacked regressions.
    pub regression: Vec<regression::RegressionRow>,
    /// Wall time of the Monte Carlo (the seeded records and the nuisance MLE), s; not part of
    /// any committed output.
    pub monte_carlo_wall_s: f64,
    /// The size it was run at.
    pub size: Size,
}

/// Number of Monte Carlo records (case × noise level × seed) of [`run`].
pub fn record_count(size: &Size) -> usize {
    Case::ALL.len() * NOISE_LEVELS.iter().map(|&f| size.seeds_at(f) as usize).sum::<usize>()
}

/// Number of jobs [`run`] reports progress on: the Monte Carlo records, then the jobs of the
/// regression comparison ([`regression::job_count`]).
pub fn job_count(size: &Size) -> usize {
    record_count(size) + regression::job_count(size.regression_seeds)
}

/// Runs the study at `size`; `progress(done, total)` is called as Monte Carlo jobs finish.
pub fn run(size: &Size, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Identifiability> {
    type PerCase = (Vec<BoundRow>, Vec<BoundRow>, Directions, Vec<bound::EllipseRow>);
    let per_case: Vec<PerCase> = Case::ALL
        .par_iter()
        .map(|&case| {
            let samples = bound::sensitivities(case, 10.0, bound::HORIZON_S)?;
            Ok((
                bound::bound_rows(case, &samples),
                bound::leave_out_rows(case, &samples),
                bound::directions(case, &samples)?,
                bound::ellipse_rows(case, &samples),
            ))
        })
        .collect::<Result<_>>()?;
    let record_lengths: Vec<RecordLength> = Case::ALL
        .iter()
        .flat_map(|&c| RATES_HZ.iter().map(move |&r| (c, r)))
        .collect::<Vec<_>>()
        .par_iter()
        .map(|&(c, r)| bound::record_lengths(c, r))
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .collect();
    let mut bounds = Vec::new();
    let mut leave_out = Vec::new();
    let mut directions = Vec::new();
    let mut ellipses = Vec::new();
    for (b, l, d, e) in per_case {
        bounds.extend(b);
        leave_out.extend(l);
        directions.push(d);
        ellipses.extend(e);
    }
    let jobs: Vec<(Case, f64, u64)> = Case::ALL
        .iter()
        .flat_map(|&c| {
            NOISE_LEVELS.iter().flat_map(move |&f| (0..size.seeds_at(f)).map(move |k| (c, f, k)))
        })
        .collect();
    let done = AtomicUsize::new(0);
    let mc_start = std::time::Instant::now();
    let results: Vec<Vec<Run>> = jobs
        .par_iter()
        .map(|&(c, f, k)| {
            let r = monte_carlo::runs(c, f, monte_carlo::seed(c, f, k));
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, job_count(size));
            r
        })
        .collect::<Result<_>>()?;
    let (monte_carlo, coverage) = pool(&jobs, &results, &bounds);
    let nuisance_bounds = Case::ALL
        .par_iter()
        .map(|&c| Ok((c, bound::nuisance_bounds(c)?)))
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .collect();
    let nuisance_jobs: Vec<(Case, u64)> =
        Case::ALL.iter().flat_map(|&c| (0..size.nuisance_seeds).map(move |k| (c, k))).collect();
    let nuisance_runs: Vec<Option<(f64, bool)>> = nuisance_jobs
        .par_iter()
        .map(|&(c, k)| monte_carlo::nuisance_run(c, monte_carlo::nuisance_seed(c, k)))
        .collect::<Result<_>>()?;
    let monte_carlo_wall_s = mc_start.elapsed().as_secs_f64();
    let regression = regression::run(size.regression_seeds, size.grid, &|| {
        progress(done.fetch_add(1, Ordering::Relaxed) + 1, job_count(size));
    });
    let mut nuisance_mle = BTreeMap::new();
    for case in Case::ALL {
        let of: Vec<Option<(f64, bool)>> = nuisance_jobs
            .iter()
            .zip(&nuisance_runs)
            .filter(|((c, _), _)| *c == case)
            .map(|(_, r)| *r)
            .collect();
        let errors: Vec<Option<f64>> = of.iter().map(|r| r.map(|x| x.0)).collect();
        let covered = of.iter().flatten().filter(|x| x.1).count();
        let converged = of.iter().flatten().count();
        nuisance_mle.insert(case, (monte_carlo::rms(&errors), (covered, converged)));
    }
    Ok(Identifiability {
        bounds,
        leave_out,
        record_lengths,
        directions,
        ellipses,
        monte_carlo,
        nuisance_bounds,
        nuisance_mle,
        coverage,
        regression,
        monte_carlo_wall_s,
        size: *size,
    })
}

/// Pools the runs of each (case, level) into rows.
fn pool(
    jobs: &[(Case, f64, u64)],
    results: &[Vec<Run>],
    bounds: &[BoundRow],
) -> (Vec<McRow>, BTreeMap<Case, (usize, usize)>) {
    let mut rows = Vec::new();
    let mut coverage = BTreeMap::new();
    for case in Case::ALL {
        for factor in NOISE_LEVELS {
            let runs: Vec<&Vec<Run>> = jobs
                .iter()
                .zip(results)
                .filter(|((c, f, _), _)| *c == case && *f == factor)
                .map(|(_, r)| r)
                .collect();
            for name in monte_carlo::estimator_names() {
                let of: Vec<&Run> =
                    runs.iter().filter_map(|r| r.iter().find(|x| x.estimator == name)).collect();
                if of.is_empty() {
                    continue;
                }
                if name == Kind::Mle.name() && factor == 1.0 {
                    let c = of.iter().filter(|r| r.covered == Some(true)).count();
                    coverage.insert(case, (c, of.len()));
                }
                for (i, &t) in monte_carlo::times_of(&name).iter().enumerate() {
                    let errors: Vec<Option<f64>> = of.iter().map(|r| r.errors[i]).collect();
                    let bound = bounds
                        .iter()
                        .find(|b| {
                            b.case == case
                                && b.noise_factor == factor
                                && (b.time_s - t).abs() < 1e-6
                        })
                        .and_then(|b| b.bound.map(|b| b.0));
                    rows.push(McRow {
                        case,
                        noise_factor: factor,
                        estimator: name.clone(),
                        time_s: t,
                        seeds: of.len(),
                        rms: monte_carlo::rms(&errors),
                        bound,
                    });
                }
            }
        }
    }
    (rows, coverage)
}

/// The ellipses' table (`identifiability-ellipses.csv` in the data folder): case, measured
/// set, record length and the covariance `F⁻¹`.
pub fn ellipses_frame(study: &Identifiability) -> Result<DataFrame> {
    let e = &study.ellipses;
    let c = |k: usize| -> Vec<Option<f64>> {
        e.iter().map(|r| r.covariance.map(|c| [c.0, c.1, c.2][k])).collect()
    };
    Ok(DataFrame::new_infer_height(vec![
        Column::new("case".into(), e.iter().map(|r| r.case.name()).collect::<Vec<_>>()),
        Column::new("measured".into(), e.iter().map(|r| r.measured.clone()).collect::<Vec<_>>()),
        Column::new("time_s".into(), e.iter().map(|r| r.time_s).collect::<Vec<_>>()),
        Column::new("crlb_11".into(), c(0)),
        Column::new("crlb_12".into(), c(1)),
        Column::new("crlb_22".into(), c(2)),
    ])?)
}

/// `results/identifiability.csv`: the bound rows (estimator `crlb`), the leave-out rows and the
/// Monte Carlo rows, one table.
pub fn results_frame(study: &Identifiability) -> Result<DataFrame> {
    let mut c = Cols::default();
    for b in study.bounds.iter().chain(&study.leave_out) {
        c.push_bound(b);
    }
    for m in &study.monte_carlo {
        c.push_mc(m);
    }
    for (case, bounds) in &study.nuisance_bounds {
        for (n, b) in bounds.iter().skip(1) {
            let row = BoundRow {
                case: *case,
                noise_factor: 1.0,
                rate_hz: 10.0,
                measured: drifter::identify::Measured::ALL.name(),
                time_s: bound::HORIZON_S,
                bound: *b,
                outcome: if b.is_some() { "bounded" } else { "singular information" },
            };
            c.push_bound(&row);
            *c.nuisance.last_mut().expect("just pushed") = n.name();
        }
        if let Some((rms, _)) = study.nuisance_mle.get(case) {
            let both = bounds
                .iter()
                .find(|(n, _)| *n == bound::START_UNKNOWN)
                .and_then(|x| x.1.map(|v| v.0));
            c.push_mc(&McRow {
                case: *case,
                noise_factor: 1.0,
                estimator: Kind::Mle.name().into(),
                time_s: bound::HORIZON_S,
                seeds: study.size.nuisance_seeds as usize,
                rms: rms.clone(),
                bound: both,
            });
            *c.nuisance.last_mut().expect("just pushed") = bound::START_UNKNOWN.name();
        }
    }
    c.frame()
}

#[derive(Default)]
struct Cols {
    case: Vec<String>,
    noise_factor: Vec<f64>,
    rate_hz: Vec<f64>,
    measured: Vec<String>,
    nuisance: Vec<String>,
    time_s: Vec<f64>,
    estimator: Vec<String>,
    seeds: Vec<Option<u32>>,
    failures: Vec<Option<u32>>,
    sqrt_trace_crlb: Vec<Option<f64>>,
    crlb_beta1: Vec<Option<f64>>,
    crlb_beta2: Vec<Option<f64>>,
    rms_error: Vec<Option<f64>>,
    rms_error_lo: Vec<Option<f64>>,
    rms_error_hi: Vec<Option<f64>>,
    efficiency: Vec<Option<f64>>,
    outcome: Vec<String>,
}

impl Cols {
    fn push_bound(&mut self, b: &BoundRow) {
        self.case.push(b.case.name().into());
        self.noise_factor.push(b.noise_factor);
        self.rate_hz.push(b.rate_hz);
        self.measured.push(b.measured.clone());
        self.nuisance.push(Nuisance::NONE.name());
        self.time_s.push(b.time_s);
        self.estimator.push("crlb".into());
        self.seeds.push(None);
        self.failures.push(None);
        self.sqrt_trace_crlb.push(b.bound.map(|x| x.0));
        self.crlb_beta1.push(b.bound.map(|x| x.1));
        self.crlb_beta2.push(b.bound.map(|x| x.2));
        self.rms_error.push(None);
        self.rms_error_lo.push(None);
        self.rms_error_hi.push(None);
        self.efficiency.push(None);
        self.outcome.push(b.outcome.into());
    }

    fn push_mc(&mut self, m: &McRow) {
        self.case.push(m.case.name().into());
        self.noise_factor.push(m.noise_factor);
        self.rate_hz.push(10.0);
        self.measured.push(drifter::identify::Measured::ALL.name());
        self.nuisance.push(Nuisance::NONE.name());
        self.time_s.push(m.time_s);
        self.estimator.push(m.estimator.clone());
        self.seeds.push(Some(m.seeds as u32));
        self.failures.push(m.rms.as_ref().map(|r| r.failures as u32).or(Some(m.seeds as u32)));
        self.sqrt_trace_crlb.push(m.bound);
        self.crlb_beta1.push(None);
        self.crlb_beta2.push(None);
        self.rms_error.push(m.rms.as_ref().map(|r| r.rms));
        self.rms_error_lo.push(m.rms.as_ref().map(|r| r.interval.0));
        self.rms_error_hi.push(m.rms.as_ref().map(|r| r.interval.1));
        self.efficiency.push(m.efficiency());
        self.outcome.push(
            match (&m.rms, m.bound) {
                (None, _) => "no estimate",
                (Some(_), None) => "no bound (zero noise)",
                _ => "estimated",
            }
            .into(),
        );
    }

    fn frame(self) -> Result<DataFrame> {
        Ok(DataFrame::new_infer_height(vec![
            Column::new("case".into(), self.case),
            Column::new("noise_factor".into(), self.noise_factor),
            Column::new("rate_hz".into(), self.rate_hz),
            Column::new("measured".into(), self.measured),
            Column::new("nuisance".into(), self.nuisance),
            Column::new("time_s".into(), self.time_s),
            Column::new("estimator".into(), self.estimator),
            Column::new("seeds".into(), self.seeds),
            Column::new("failures".into(), self.failures),
            Column::new("sqrt_trace_crlb".into(), self.sqrt_trace_crlb),
            Column::new("crlb_beta1".into(), self.crlb_beta1),
            Column::new("crlb_beta2".into(), self.crlb_beta2),
            Column::new("rms_error".into(), self.rms_error),
            Column::new("rms_error_lo".into(), self.rms_error_lo),
            Column::new("rms_error_hi".into(), self.rms_error_hi),
            Column::new("efficiency".into(), self.efficiency),
            Column::new("outcome".into(), self.outcome),
        ])?)
    }
}
