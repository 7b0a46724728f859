//! What a superposition basis says about every point of a grid, pooled: eq (27)'s statistics,
//! the "enter and stay" band, and the error at the horizon. Shared by the estimator comparison
//! and declarative studies.

use drifter::scenario::Scenario;
use drifter::simulate::Outcome;
use drifter::sweep::{Basis, Grid, Summary};
use rayon::prelude::*;

/// Per-point results of one or more bases, pooled.
#[derive(Debug, Clone, Default)]
pub struct Pool {
    /// Grid points pooled.
    pub points: usize,
    /// Points whose integration failed.
    pub failed: usize,
    /// Convergence times of eq (27), converged points only, s.
    pub times: Vec<f64>,
    /// Settling times into the band, settled points only, s.
    pub settling: Vec<f64>,
    /// `‖Θ(T) − Θ*‖` at the horizon, every point.
    pub final_errors: Vec<f64>,
}

/// Statistics of a [`Pool`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// Eq (27) statistics.
    pub summary: Summary,
    /// Fraction of points that entered the band and stayed in it to the horizon.
    pub settled_fraction: f64,
    /// Median settling time over the settled points, s.
    pub median_settling_s: Option<f64>,
    /// Median `‖Θ(T) − Θ*‖`.
    pub median_final_error: f64,
    /// 90th percentile of `‖Θ(T) − Θ*‖`.
    pub p90_final_error: f64,
}

impl Pool {
    /// Adds `other`'s points.
    pub fn absorb(&mut self, other: Pool) {
        self.points += other.points;
        self.failed += other.failed;
        self.times.extend(other.times);
        self.settling.extend(other.settling);
        self.final_errors.extend(other.final_errors);
    }

    /// The pool's statistics.
    pub fn metrics(mut self) -> Metrics {
        Metrics {
            settled_fraction: self.settling.len() as f64 / self.points.max(1) as f64,
            median_settling_s: quantile(&mut self.settling, 0.5),
            median_final_error: quantile(&mut self.final_errors, 0.5).unwrap_or(f64::NAN),
            p90_final_error: quantile(&mut self.final_errors, 0.9).unwrap_or(f64::NAN),
            summary: Summary::from_times(self.points, self.failed, self.times),
        }
    }
}

/// Nearest-rank quantile `q` of `v` (sorted in place); `None` if empty.
pub fn quantile(v: &mut [f64], q: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    // Values equal under `total_cmp` have the same bits: an unstable sort leaves the same
    // sequence as a stable one.
    v.sort_unstable_by(f64::total_cmp);
    Some(v[((v.len() - 1) as f64 * q).round() as usize])
}

/// Eq (27)'s statistics of every point of `grid` through `basis` (of scenario `s`): the
/// [`Metrics::summary`] of [`evaluate`]'s pool, the same bits, without the band and the horizon
/// error.
pub fn summarize(basis: &Basis, s: &Scenario, grid: &Grid) -> Summary {
    drifter::sweep::sweep_on_basis(s, grid, basis, &|_| {}).summary()
}

/// Every point of `grid` through `basis` (of scenario `s`), with settling band `band`: the
/// pooled results and each point's eq (27) outcome, in grid order.
pub fn evaluate(basis: &Basis, s: &Scenario, grid: &Grid, band: f64) -> (Pool, Vec<Outcome>) {
    let target = s.theta_star();
    let per_point: Vec<(Outcome, Option<f64>, f64)> = (0..grid.len())
        .into_par_iter()
        .map(|k| {
            let theta0 = grid.point(k).2;
            (
                basis.outcome(&theta0, &target, &s.convergence),
                basis.settling_time(&theta0, &target, band),
                basis.final_error(&theta0, &target),
            )
        })
        .collect();
    let mut pool = Pool { points: grid.len(), ..Pool::default() };
    let mut outcomes = Vec::with_capacity(grid.len());
    for (o, settle, err) in per_point {
        match &o {
            Outcome::Converged { time_s } => pool.times.push(*time_s),
            Outcome::Failed { .. } => pool.failed += 1,
            Outcome::NotConverged { .. } => {}
        }
        pool.settling.extend(settle);
        pool.final_errors.push(err);
        outcomes.push(o);
    }
    (pool, outcomes)
}
