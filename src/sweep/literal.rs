//! The literal engine: one closed-loop simulation per grid point, stopped once decided.

use rayon::prelude::*;

use super::grid::Grid;
use crate::scenario::Scenario;
use crate::simulate::{convergence_time, IntegratorStats, Outcome};

/// Every grid point's outcome and the summed integrator work; `progress` after each point.
pub(super) fn literal(
    scenario: &Scenario,
    grid: &Grid,
    progress: &(dyn Fn(usize) + Sync),
) -> (Vec<Outcome>, IntegratorStats) {
    let done = std::sync::atomic::AtomicUsize::new(0);
    let runs: Vec<(Outcome, IntegratorStats)> = (0..grid.len())
        .into_par_iter()
        .map(|k| {
            let r = convergence_time(scenario, &grid.point(k).2).expect("scenario validated");
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
            r
        })
        .collect();
    let mut total = IntegratorStats::default();
    for (_, s) in &runs {
        total += *s;
    }
    (runs.into_iter().map(|(o, _)| o).collect(), total)
}
