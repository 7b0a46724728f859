//! Convergence maps: the convergence time of eq (27) over a grid of initial estimates
//! `Θ0 = (β1_0, β2_0)`, eqs (22)–(23), as in Figs 3–6.
//!
//! Two engines give the same map.
//!
//! * [`Engine::Literal`] runs one full closed-loop simulation per grid point (in parallel with
//!   rayon), stopping each once its outcome is decided. This is the paper's method.
//! * [`Engine::Superposition`] (the default) integrates once per case. The plant and filters do
//!   not depend on the estimate, and for an estimator whose state obeys
//!   `ż = −A(Φ) z + b(Φ, y)` with `b(Φ, 0) = 0` and an initial state affine in `Θ0`, the state
//!   at every time is `z(t) = c(t) + M_z(t) Θ0`, where `c` starts from the state for `Θ0 = 0`
//!   and follows the estimator's own law, and each column of `M_z` starts from the change of the
//!   initial state along one unit vector and follows the law with `y = 0`. The paper's
//!   normalized gradient, eq (18), is of this form (`A = ΓΦΦᵀ/k²`, `b = ΓΦy/k²`, `z0 = Θ0`),
//!   so `Θ(t) = M(t) Θ0 + c(t)` with `M(0) = I`, `c(0) = 0`. Every grid point then follows from
//!   the sampled `M`, `c` and their rates, without integrating again.
//!
//!   The engine is valid exactly for estimators whose
//!   [`Estimator::is_affine_in_initial_estimate`] is true, and refuses the others. Laws with
//!   projection, dead zones, saturation, or resets triggered by `ε` are not affine in `Θ0`.
//!
//! The literal engine samples at the scenario's output interval, the superposition engine's
//! split integration every [`RECORDING_S`] (its joint one at the output interval), and
//! both locate the entry into the ball of eq (27) between samples with the same cubic Hermite
//! bisection ([`crate::simulate::crossing_in_interval`]).
//!
//! # Grid order
//!
//! Point `k` of a grid has `β1` index `i = k / n2` and `β2` index `j = k % n2`; results are
//! stored in that order whatever the thread scheduling, so outputs are reproducible bit for bit.
//!
//! # Modules
//!
//! | module | role |
//! |---|---|
//! | [`grid`] | the grid of initial estimates, eqs (22)–(23) |
//! | [`summary`] | counts and rank statistics of a map's convergence times |
//! | [`literal`] | one simulation per grid point |
//! | [`superposition`] | one integration per case: `M(t)`, `c(t)` and the entry search |
//! | [`split`] | the same basis with the law's stiff affine block integrated apart from the rest |
//! | [`trench`] | the trench predicted from `M(t)`, and the finite-time post-processor |
//!
//! Each imports only the core modules and the ones above it in this table; this file ties them
//! together.

mod error;
mod grid;
mod literal;
mod split;
mod summary;
mod superposition;
mod trench;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use error::SweepError;
pub use grid::{Axis, Grid};
pub use split::{
    basis_for_split, recording_interval, superposition_basis_split, DRIVER_TOLERANCE_SCALE,
    RECORDING_S,
};
pub use summary::Summary;
pub use superposition::{
    basis_for, superposition_basis, superposition_basis_for_reading, superposition_basis_joint,
    Basis, BasisSample, Superposed,
};
pub use trench::Trench;

use crate::plane::V2;
use crate::scenario::Scenario;
use crate::simulate::{IntegratorStats, Outcome};

/// How a sweep is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Engine {
    /// One integration per case, `Θ(t) = M(t) Θ0 + c(t)` (see the module documentation).
    #[default]
    Superposition,
    /// One full simulation per grid point.
    Literal,
}

impl Engine {
    /// Kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            Engine::Superposition => "superposition",
            Engine::Literal => "literal",
        }
    }
}

/// One grid point's result.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// `β1` index.
    pub i: usize,
    /// `β2` index.
    pub j: usize,
    /// `Θ0`.
    pub theta0: V2,
    /// Eq (27) outcome.
    pub outcome: Outcome,
}

/// A finished sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// The grid.
    pub grid: Grid,
    /// The engine that produced it.
    pub engine: Engine,
    /// Points in grid order.
    pub points: Vec<SweepPoint>,
    /// Integrator work, summed over all integrations.
    pub stats: IntegratorStats,
}

impl Sweep {
    /// A sweep from the outcomes of every grid point, in grid order.
    pub fn from_outcomes(
        grid: Grid,
        engine: Engine,
        outcomes: Vec<Outcome>,
        stats: IntegratorStats,
    ) -> Sweep {
        let points = outcomes
            .into_iter()
            .enumerate()
            .map(|(k, outcome)| {
                let (i, j, theta0) = grid.point(k);
                SweepPoint { i, j, theta0, outcome }
            })
            .collect();
        Sweep { grid, engine, points, stats }
    }

    /// Summary statistics over the converged points.
    pub fn summary(&self) -> Summary {
        let times = self.points.iter().filter_map(|p| p.outcome.time_s()).collect();
        let failed =
            self.points.iter().filter(|p| matches!(p.outcome, Outcome::Failed { .. })).count();
        Summary::from_times(self.points.len(), failed, times)
    }
}

/// Runs a sweep. `progress` is called with the number of points finished so far, from any
/// thread (the literal engine calls it once per point, the superposition engine once at the
/// end).
pub fn sweep(
    scenario: &Scenario,
    grid: &Grid,
    engine: Engine,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Sweep, SweepError> {
    scenario.validate()?;
    grid.validate()?;
    let (outcomes, stats) = match engine {
        Engine::Literal => literal::literal(scenario, grid, progress),
        Engine::Superposition => {
            let basis = superposition_basis(scenario)?;
            return Ok(sweep_on_basis(scenario, grid, &basis, progress));
        }
    };
    Ok(Sweep::from_outcomes(*grid, engine, outcomes, stats))
}

/// The superposition engine's map from a basis already integrated (for example to read the
/// trench from the same basis, [`Basis::trench`], without integrating twice). `basis` must be
/// [`superposition_basis`] of `scenario`, and the scenario and grid already validated.
pub fn sweep_on_basis(
    scenario: &Scenario,
    grid: &Grid,
    basis: &Basis,
    progress: &(dyn Fn(usize) + Sync),
) -> Sweep {
    let target = scenario.theta_star();
    let c = scenario.convergence;
    let outcomes: Vec<Outcome> = (0..grid.len())
        .into_par_iter()
        .map(|k| basis.outcome(&grid.point(k).2, &target, &c))
        .collect();
    progress(grid.len());
    Sweep::from_outcomes(*grid, Engine::Superposition, outcomes, basis.stats)
}

/// [`sweep`] for several scenarios at once (e.g. the paper's four cases), in parallel; results
/// in the order given. `progress` receives the number of points finished over all scenarios.
pub fn sweep_cases(
    scenarios: &[Scenario],
    grid: &Grid,
    engine: Engine,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<Sweep>, SweepError> {
    let done: Vec<std::sync::atomic::AtomicUsize> =
        scenarios.iter().map(|_| std::sync::atomic::AtomicUsize::new(0)).collect();
    let report = |case: usize, n: usize| {
        done[case].store(n, std::sync::atomic::Ordering::Relaxed);
        progress(done.iter().map(|d| d.load(std::sync::atomic::Ordering::Relaxed)).sum());
    };
    scenarios
        .par_iter()
        .enumerate()
        .map(|(c, s)| sweep(s, grid, engine, &|n| report(c, n)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_an_even_count_is_the_midpoint() {
        let pts = [1.0, 4.0, 2.0, 3.0]
            .iter()
            .map(|&t| SweepPoint {
                i: 0,
                j: 0,
                theta0: V2::zeros(),
                outcome: Outcome::Converged { time_s: t },
            })
            .chain(std::iter::once(SweepPoint {
                i: 0,
                j: 0,
                theta0: V2::zeros(),
                outcome: Outcome::NotConverged { final_error: 1.0 },
            }))
            .collect();
        let s = Sweep {
            grid: Grid::paper(1),
            engine: Engine::Literal,
            points: pts,
            stats: Default::default(),
        }
        .summary();
        assert_eq!((s.points, s.converged, s.not_converged, s.failed), (5, 4, 1, 0));
        assert_eq!(s.median_s, Some(2.5));
        assert_eq!(s.mean_s, Some(2.5));
        assert_eq!((s.min_s, s.max_s), (Some(1.0), Some(4.0)));
    }
}
