//! The estimator comparison: every adaptation law of the core on the paper's four cases, on
//! the maps of Figs 3–6, with the gain sensitivity and under measurement noise. Everything is
//! computed with the superposition engine (the signals do not depend on `Θ`, with or without
//! noise); the core's tests check it against the literal engine for every law. The report
//! (`report::estimators`) and tables are written by `drifter estimators`.
//!
//! # Fair gains
//!
//! One rule sets every law's gains: the gain that multiplies the regressor information is the
//! paper's `Γ = 5·10⁵` (eq (24)) in every law (`Γ`, `P(0)`, the HOT's `γ`, DREM's `ρ`, the
//! Kreisselmeier `Γ_I`, concurrent learning's `Γ` and `Γ_c`); the remaining constants are the
//! defaults documented with each law. Nothing is tuned per case. The sensitivity multiplies
//! each law's main gain ([`EstimatorConfig::main_gain`]) by 0.1 and 10.

pub mod conditioning;
pub mod law;

use std::collections::BTreeMap;

use drifter::measurement::Measurement;
use drifter::scenario::{Case, Scenario};
use drifter::sweep::{Engine, Grid, Summary, Sweep};
use rayon::prelude::*;
use toml::Value;

use crate::error::{Error, Result};
use crate::study::metrics::{evaluate, Pool};
use crate::study::{paper_bases, Axis, Field, Study};
use conditioning::{conditioning, Conditioning};
use law::{measurement, Law, BAND, GAIN_FACTORS, NOISE_LEVELS, POST_PROCESSOR_GATE};

/// Noise seeds per noise level above 0 in the Monte Carlo.
pub const NOISE_SEEDS: u64 = 4;

/// One row of `results/estimators.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Law name ([`Law::name`]).
    pub law: String,
    /// Paper case.
    pub case: Case,
    /// `None` for the exact measurement, else the noise level ([`NOISE_LEVELS`]).
    pub noise: Option<f64>,
    /// Noise seeds pooled.
    pub seeds: usize,
    /// Points per grid axis.
    pub grid: usize,
    /// Factor on the main gain.
    pub gain_factor: f64,
    /// Eq (27) statistics over every pooled point.
    pub summary: Summary,
    /// Fraction of points inside the [`BAND`] from some time on to the horizon.
    pub settled_fraction: f64,
    /// Median of that time over the settled points, s.
    pub median_settling_s: Option<f64>,
    /// Median `‖Θ(30 s) − Θ*‖`.
    pub median_final_error: f64,
    /// 90th percentile of `‖Θ(30 s) − Θ*‖`.
    pub p90_final_error: f64,
}

impl Row {
    fn from_pool(
        law: &Law,
        case: Case,
        noise: Option<f64>,
        seeds: usize,
        grid: usize,
        gain_factor: f64,
        pool: Pool,
    ) -> Row {
        let m = pool.metrics();
        Row {
            law: law.name(),
            case,
            noise,
            seeds,
            grid,
            gain_factor,
            summary: m.summary,
            settled_fraction: m.settled_fraction,
            median_settling_s: m.median_settling_s,
            median_final_error: m.median_final_error,
            p90_final_error: m.p90_final_error,
        }
    }
}

/// A noise-free job: law, case and gain factor, on the full grid; factor 1 also keeps the map.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Job {
    law: usize,
    case: Case,
    gain_factor: f64,
}

/// A job's pooled points and, for the noise-free maps at gain ×1, the map itself.
type JobResult = (Job, Pool, Option<(Scenario, Sweep)>);

/// The whole comparison.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// Laws compared, in order.
    pub laws: Vec<Law>,
    /// Every row of the results table.
    pub rows: Vec<Row>,
    /// Noise-free maps at the full grid, law × case.
    pub maps: Vec<(Law, Case, Scenario, Sweep)>,
    /// Per case.
    pub conditioning: Vec<Conditioning>,
    /// Points per axis of the noise-free maps.
    pub grid: usize,
    /// Points per axis of the noisy runs.
    pub noise_grid: usize,
    /// Most noise seeds at any noise level.
    pub seeds: u64,
}

/// The Monte Carlo over measurement noise as a study (laws × noise level × seed, on the
/// `noise_grid`-point grid), and the `(level, seed)` of each value of its noise axis. Level 0
/// (sampling without noise) has one seed.
pub fn noise_study(noise_grid: usize) -> Result<(Study, Vec<(f64, u64)>)> {
    let settings: Vec<(f64, u64)> = NOISE_LEVELS
        .iter()
        .flat_map(|&l| (0..if l == 0.0 { 1 } else { NOISE_SEEDS }).map(move |s| (l, s)))
        .collect();
    let laws = Law::all()
        .iter()
        .map(|l| {
            let gate = match l {
                Law::Native(_) => Value::Integer(0),
                Law::PostProcessed(_) => Value::Float(POST_PROCESSOR_GATE),
            };
            Ok(vec![Value::from(l.name()), to_value(&l.estimator())?, gate])
        })
        .collect::<Result<Vec<_>>>()?;
    // Each (level, seed) is a record index of the study's stream for each case (the
    // `measurement.seed_stream` field): every case draws its own noise.
    let noise = settings
        .iter()
        .enumerate()
        .map(|(k, &(level, seed))| {
            Ok(vec![
                Value::Float(level),
                Value::Integer(seed as i64),
                to_value(&measurement(level, 0))?,
                Value::Integer(k as i64),
            ])
        })
        .collect::<Result<Vec<_>>>()?;
    let study = Study::new(
        "estimators-noise",
        paper_bases(&Case::ALL),
        noise_grid,
        BAND,
        vec![
            Axis::zipped(
                "law",
                vec![
                    Field::Label("law".into()),
                    Field::path("estimator"),
                    Field::PostProcessorGate,
                ],
                laws,
            ),
            Axis::zipped(
                "noise",
                vec![
                    Field::Label("noise_factor".into()),
                    Field::Label("seed".into()),
                    Field::path("measurement"),
                    Field::NoiseStream,
                ],
                noise,
            ),
        ],
    )?;
    Ok((study, settings))
}

/// A serialisable value as a study value.
fn to_value<T: serde::Serialize>(x: &T) -> Result<Value> {
    Value::try_from(x).map_err(|e| Error::invalid(format!("study value: {e}")))
}

/// Number of jobs [`run`] does, for progress bars.
pub fn job_count(noise_grid: usize) -> Result<usize> {
    let (st, _) = noise_study(noise_grid)?;
    let exact = Law::all().len() * Case::ALL.len() * (1 + GAIN_FACTORS.len());
    Ok(exact + st.members() * st.bases.len())
}

/// Runs the comparison; `progress(done)` after each job.
pub fn run(
    grid: usize,
    noise_grid: usize,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Comparison> {
    let laws = Law::all();
    let mut jobs = Vec::new();
    for (l, _) in laws.iter().enumerate() {
        for case in Case::ALL {
            for gain_factor in std::iter::once(1.0).chain(GAIN_FACTORS) {
                jobs.push(Job { law: l, case, gain_factor });
            }
        }
    }
    let g_full = Grid::paper(grid);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let tick = || progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
    let results: Vec<JobResult> = jobs
        .par_iter()
        .map(|&job| {
            let Job { law, case, gain_factor } = job;
            let l = laws[law].scaled(gain_factor);
            let s = l.scenario(case, Measurement::Exact);
            let basis = l.basis(&s)?;
            let (pool, outcomes) = evaluate(&basis, &s, &g_full, BAND);
            let map = (gain_factor == 1.0).then(|| {
                let sweep =
                    Sweep::from_outcomes(g_full, Engine::Superposition, outcomes, basis.stats);
                (s.clone(), sweep)
            });
            tick();
            Ok((job, pool, map))
        })
        .collect::<Result<_>>()?;
    // The Monte Carlo over noise runs through the study engine.
    let (st, settings) = noise_study(noise_grid)?;
    let noisy = crate::study::run_pools(&st, 1, 1, &|_, _| tick())?;
    let mut seeds_per_level: BTreeMap<u64, std::collections::BTreeSet<u64>> = BTreeMap::new();

    // Rows in a fixed order: law, case, then exact gains, then noise levels.
    enum Acc {
        Exact(Row),
        Noisy { law: usize, case: Case, level: f64, pool: Pool, seeds: usize },
    }
    let mut grouped: BTreeMap<(usize, usize, usize), Acc> = BTreeMap::new();
    let mut maps = Vec::new();
    let case_index = |c: Case| Case::ALL.iter().position(|&x| x == c).expect("a paper case");
    for (Job { law, case, gain_factor }, pool, map) in results {
        let slot = GAIN_FACTORS.iter().position(|&f| f == gain_factor).map_or(0, |p| p + 1);
        let row = Row::from_pool(&laws[law], case, None, 0, grid, gain_factor, pool);
        grouped.insert((law, case_index(case), slot), Acc::Exact(row));
        if let Some((s, sweep)) = map {
            maps.push((laws[law], case, s, sweep));
        }
    }
    for mp in noisy {
        let idx = st.member_indices(mp.member);
        let (law, (level, seed)) = (idx[0], settings[idx[1]]);
        let case: Case = mp.case.parse()?;
        let Some(level_slot) = NOISE_LEVELS.iter().position(|&x| x == level) else {
            return Err(Error::invalid(format!(
                "noise study: level {level} is not one of {NOISE_LEVELS:?}"
            )));
        };
        seeds_per_level.entry(level.to_bits()).or_default().insert(seed);
        let slot = 1 + GAIN_FACTORS.len() + level_slot;
        let acc = grouped.entry((law, case_index(case), slot)).or_insert(Acc::Noisy {
            law,
            case,
            level,
            pool: Pool::default(),
            seeds: 0,
        });
        if let Acc::Noisy { pool: p, seeds, .. } = acc {
            p.absorb(mp.pool);
            *seeds += 1;
        }
    }
    let rows = grouped
        .into_values()
        .map(|acc| match acc {
            Acc::Exact(row) => row,
            Acc::Noisy { law, case, level, pool, seeds } => {
                Row::from_pool(&laws[law], case, Some(level), seeds, noise_grid, 1.0, pool)
            }
        })
        .collect();
    let conditioning =
        Case::ALL.par_iter().map(|&c| conditioning(c)).collect::<Result<Vec<_>>>()?;
    let seeds = seeds_per_level.values().map(|s| s.len() as u64).max().unwrap_or(0);
    Ok(Comparison { laws, rows, maps, conditioning, grid, noise_grid, seeds })
}

/// The results table, one row per law × case × setting.
pub fn frame(rows: &[Row]) -> polars::prelude::PolarsResult<polars::prelude::DataFrame> {
    use polars::prelude::*;
    let f = |name: &str, v: Vec<f64>| Column::new(name.into(), v);
    let o = |name: &str, v: Vec<Option<f64>>| Column::new(name.into(), v);
    DataFrame::new_infer_height(vec![
        Column::new("law".into(), rows.iter().map(|r| r.law.clone()).collect::<Vec<_>>()),
        Column::new("case".into(), rows.iter().map(|r| r.case.name()).collect::<Vec<_>>()),
        Column::new(
            "measurement".into(),
            rows.iter()
                .map(|r| if r.noise.is_some() { "sampled" } else { "exact" })
                .collect::<Vec<_>>(),
        ),
        o("noise_factor", rows.iter().map(|r| r.noise).collect()),
        Column::new("seeds".into(), rows.iter().map(|r| r.seeds as u32).collect::<Vec<_>>()),
        Column::new("grid".into(), rows.iter().map(|r| r.grid as u32).collect::<Vec<_>>()),
        f("gain_factor", rows.iter().map(|r| r.gain_factor).collect()),
        Column::new(
            "points".into(),
            rows.iter().map(|r| r.summary.points as u32).collect::<Vec<_>>(),
        ),
        f("converged_fraction", rows.iter().map(|r| r.summary.converged_fraction()).collect()),
        o("mean_time_s", rows.iter().map(|r| r.summary.mean_s).collect()),
        o("median_time_s", rows.iter().map(|r| r.summary.median_s).collect()),
        f("settled_fraction", rows.iter().map(|r| r.settled_fraction).collect()),
        o("median_settling_time_s", rows.iter().map(|r| r.median_settling_s).collect()),
        f("median_final_error", rows.iter().map(|r| r.median_final_error).collect()),
        f("p90_final_error", rows.iter().map(|r| r.p90_final_error).collect()),
    ])
}
