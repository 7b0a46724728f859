//! What the angular regression of `drifter::regression` does for the adaptation laws: every
//! law on the translational (the paper's), the angular and the stacked regression, on the
//! noise-free convergence maps of Figs 3–6 and under the default noise.
//!
//! Maps: the exact measurement, the paper's 101² grid and eq (27), by the superposition engine
//! at the paper's tolerances. Noise: [`SEEDS`] records per case at the default GNSS/IMU noise
//! (the same seeds for every law and regression, so the comparison is paired), each law from the
//! grid corner as in the Monte Carlo ([`super::monte_carlo`]), RMS error at 30 s.

use crate::seeds::Stream;
use drifter::measurement::Measurement;
use drifter::regression::{Outputs, Regression};
use drifter::scenario::{Case, Scenario};
use drifter::sweep::{Grid, Summary};
use rayon::prelude::*;

use super::monte_carlo::{self, Rms};
use crate::studies::estimators::law::Law;

/// Seeds per case and regression under the default noise.
pub const SEEDS: u64 = 20;
/// Grid points per axis of the maps (the paper's).
pub const GRID: usize = 101;

/// One law on one case with one regression.
#[derive(Debug, Clone, PartialEq)]
pub struct RegressionRow {
    /// Paper case.
    pub case: Case,
    /// Law name ([`Law::name`]).
    pub law: String,
    /// Which outputs.
    pub outputs: Outputs,
    /// The noise-free map's summary, `None` if the law refuses the regression.
    pub map: Option<Summary>,
    /// RMS error at 30 s under the default noise over [`SEEDS`] seeds, `None` if refused.
    pub noisy: Option<Rms>,
}

/// One law's result in one job: its name, the map summary (noise-free job) and the error at
/// 30 s (seeded job; `None` if the law gave no basis).
type LawResult = (String, Option<Summary>, Option<Option<f64>>);

/// Number of (case, regression, seed) jobs of [`run`] with `seeds` seeds, for progress.
pub fn job_count(seeds: u64) -> usize {
    Case::ALL.len() * Outputs::ALL.len() * (seeds as usize + 1)
}

/// Runs the comparison with `seeds` seeded records per case and regression and maps of
/// `grid_points` a side (the committed study: [`SEEDS`], [`GRID`]); `progress()` is called
/// once per finished job.
pub fn run(seeds: u64, grid_points: usize, progress: &(dyn Fn() + Sync)) -> Vec<RegressionRow> {
    let grid = Grid::paper(grid_points);
    let jobs: Vec<(Case, Outputs, Option<u64>)> = Case::ALL
        .iter()
        .flat_map(|&c| {
            Outputs::ALL.iter().flat_map(move |&o| {
                std::iter::once((c, o, None)).chain((0..seeds).map(move |k| (c, o, Some(k))))
            })
        })
        .collect();
    // Per job: per law, the map summary (noise-free job) or the error at 30 s (seeded job).
    let results: Vec<Vec<LawResult>> = jobs
        .par_iter()
        .map(|&(case, outputs, seed)| {
            let regression = Regression::with_outputs(outputs);
            let r = match seed {
                None => map_summaries(case, regression, &grid),
                Some(k) => {
                    let seed = Stream::new("identifiability-regression").case(case.name()).seed(k);
                    let m = Measurement::Sampled(monte_carlo::noise(1.0, seed));
                    let s = Scenario::paper(case);
                    let (start, star) = (s.initial_estimate(), s.theta_star());
                    monte_carlo::law_bases(case, m, regression)
                        .into_iter()
                        .map(|(law, b)| {
                            let e =
                                b.map(|b| monte_carlo::errors_at(&b, &start, &star, &[30.0])[0]);
                            (law.name(), None, e)
                        })
                        .collect()
                }
            };
            progress();
            r
        })
        .collect();
    let mut rows = Vec::new();
    for case in Case::ALL {
        for outputs in Outputs::ALL {
            for law in Law::all() {
                let name = law.name();
                let of = jobs
                    .iter()
                    .zip(&results)
                    .filter(|((c, o, _), _)| *c == case && *o == outputs)
                    .filter_map(|((_, _, seed), r)| {
                        r.iter().find(|x| x.0 == name).map(|x| (seed.is_some(), x))
                    });
                let mut map = None;
                let mut errors = Vec::new();
                let mut refused = false;
                for (seeded, (_, summary, error)) in of {
                    if seeded {
                        match error {
                            Some(e) => errors.push(*e),
                            None => refused = true,
                        }
                    } else {
                        map = *summary;
                    }
                }
                let noisy = if refused { None } else { monte_carlo::rms(&errors) };
                rows.push(RegressionRow { case, law: name, outputs, map, noisy });
            }
        }
    }
    rows
}

/// The noise-free map summary of every law on `case` with `regression`.
fn map_summaries(case: Case, regression: Regression, grid: &Grid) -> Vec<LawResult> {
    Law::all()
        .into_iter()
        .map(|law| {
            let mut s = law.scenario(case, Measurement::Exact);
            s.regression = regression;
            let summary = law.basis(&s).ok().map(|b| {
                let (target, c) = (s.theta_star(), s.convergence);
                let times: Vec<f64> = (0..grid.len())
                    .filter_map(|k| b.outcome(&grid.point(k).2, &target, &c).time_s())
                    .collect();
                Summary::from_times(grid.len(), 0, times)
            });
            (law.name(), summary, None)
        })
        .collect()
}
