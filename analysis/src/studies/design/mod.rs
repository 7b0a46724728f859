//! Optimal rudder schedules: a criterion of `drifter::design` minimised over a family's unit
//! box by Nelder–Mead (`argmin`), from several seeded starts run in parallel.
//!
//! The optimiser searches `z ∈ ℝⁿ` and scores `p = ½ + ½ sin z`, so every point it tries is a
//! schedule inside the rudder limits and the box needs no constraint handling. Start `k` draws
//! `p` uniformly with the PCG generator seeded by `seed + k`; the initial simplex adds 0.5 to
//! one coordinate of `z` at a time. A start stops when the standard deviation of the simplex's
//! costs falls below [`SD_TOLERANCE`] or after its iteration budget. The best start wins; ties go
//! to the lower start index, so a run is reproducible bit for bit whatever the thread count.

pub mod study;
mod tables;

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use drifter::identify::design::{evaluate_schedule, Criterion, Evaluation, Family};
use drifter::identify::Measured;
use drifter::input::InputConfig;
use drifter::measurement::Sampled;
use drifter::scenario::Scenario;
use rand_core::{Rng, SeedableRng};
use rayon::prelude::*;

use crate::error::{Error, Result};

/// Stop a start when the simplex's costs have this standard deviation.
pub const SD_TOLERANCE: f64 = 1e-9;
/// Cost given to a schedule that leaves the river or identifies nothing (finite, so that the
/// simplex arithmetic stays finite).
pub const REFUSED_COST: f64 = 1e30;
/// Size of the initial simplex in `z`.
const SIMPLEX_STEP: f64 = 0.5;

/// What to design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// The schedule family.
    pub family: Family,
    /// The criterion.
    pub criterion: Criterion,
    /// Record length `T`, s.
    pub horizon_s: f64,
    /// The sensor.
    pub noise: Sampled,
    /// What it measures.
    pub measured: Measured,
    /// Number of starts.
    pub starts: usize,
    /// Seed of the first start.
    pub seed: u64,
    /// Nelder–Mead iterations per start.
    pub iterations: u64,
}

/// The best schedule found.
#[derive(Debug, Clone)]
pub struct Design {
    /// Its parameters in the unit box.
    pub p: Vec<f64>,
    /// The schedule.
    pub input: InputConfig,
    /// Its information and river check.
    pub evaluation: Evaluation,
    /// The criterion's cost.
    pub cost: f64,
    /// Best cost of every start, in start order.
    pub start_costs: Vec<f64>,
    /// Criterion evaluations over all starts.
    pub evaluations: u64,
}

/// `p = ½ + ½ sin z`.
fn to_box(z: &[f64]) -> Vec<f64> {
    z.iter().map(|z| 0.5 + 0.5 * z.sin()).collect()
}

/// The minimum of `cost` over the unit box of dimension `dim` by multistart Nelder–Mead:
/// `(p, cost, per-start best costs, evaluations)`. The starts are `starts` seeded points, then
/// the box points of `warm` (e.g. another criterion's design). `done()` is called as each start
/// finishes.
pub fn minimise(
    dim: usize,
    starts: usize,
    seed: u64,
    iterations: u64,
    warm: &[Vec<f64>],
    cost: &(dyn Fn(&[f64]) -> f64 + Sync),
    done: &(dyn Fn() + Sync),
) -> Result<(Vec<f64>, f64, Vec<f64>, u64)> {
    if dim == 0 || starts + warm.len() == 0 {
        return Err(Error::invalid("a design needs at least one parameter and one start"));
    }
    if let Some(w) =
        warm.iter().find(|w| w.len() != dim || !w.iter().all(|p| (0.0..=1.0).contains(p)))
    {
        return Err(Error::invalid(format!(
            "a warm start must be a point of the {dim}-dimensional unit box, got {w:?}"
        )));
    }
    struct Problem<'c>(&'c (dyn Fn(&[f64]) -> f64 + Sync));
    impl CostFunction for Problem<'_> {
        type Param = Vec<f64>;
        type Output = f64;
        fn cost(&self, z: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
            let c = (self.0)(&to_box(z));
            Ok(if c.is_finite() { c.min(REFUSED_COST) } else { REFUSED_COST })
        }
    }
    let runs: Vec<(Vec<f64>, f64, u64)> = (0..starts + warm.len())
        .into_par_iter()
        .map(|k| {
            let z0: Vec<f64> = if k < starts {
                let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed.wrapping_add(k as u64));
                (0..dim)
                    .map(|_| {
                        let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                        (2.0 * u - 1.0).asin()
                    })
                    .collect()
            } else {
                warm[k - starts].iter().map(|p| (2.0 * p - 1.0).asin()).collect()
            };
            let mut simplex = vec![z0.clone()];
            for j in 0..dim {
                let mut v = z0.clone();
                v[j] += SIMPLEX_STEP;
                simplex.push(v);
            }
            let solver = NelderMead::new(simplex)
                .with_sd_tolerance(SD_TOLERANCE)
                .map_err(|e| Error::invalid(format!("Nelder–Mead: {e}")))?;
            let res = Executor::new(Problem(cost), solver)
                .configure(|s| s.max_iters(iterations))
                .run()
                .map_err(|e| Error::invalid(format!("Nelder–Mead, start {k}: {e}")))?;
            let state = res.state();
            let z = state.get_best_param().cloned().unwrap_or(z0);
            let evals = state.get_func_counts().get("cost_count").copied().unwrap_or(0);
            done();
            Ok((to_box(&z), state.get_best_cost(), evals))
        })
        .collect::<Result<_>>()?;
    let best = (0..runs.len())
        .min_by(|&a, &b| runs[a].1.total_cmp(&runs[b].1).then(a.cmp(&b)))
        .expect("at least one start");
    Ok((
        runs[best].0.clone(),
        runs[best].1,
        runs.iter().map(|r| r.1).collect(),
        runs.iter().map(|r| r.2).sum(),
    ))
}

/// Designs a schedule for `scenario` (its flow, drifter, initial state and rudder limits; its
/// own input is replaced).
pub fn design(
    scenario: &Scenario,
    settings: &Settings,
    done: &(dyn Fn() + Sync),
) -> Result<Design> {
    design_from(scenario, settings, &[], done)
}

/// [`design`] with the box points `warm` as further starts after the seeded ones.
pub fn design_from(
    scenario: &Scenario,
    settings: &Settings,
    warm: &[Vec<f64>],
    done: &(dyn Fn() + Sync),
) -> Result<Design> {
    scenario.validate().map_err(|e| Error::invalid(e.to_string()))?;
    if !(settings.horizon_s > 0.0 && settings.horizon_s.is_finite()) {
        return Err(Error::invalid(format!(
            "--horizon: the record length must be positive and finite, got {} s",
            settings.horizon_s
        )));
    }
    let f = &settings.family;
    let eval = |p: &[f64]| {
        evaluate_schedule(scenario, f, p, &settings.noise, settings.measured, settings.horizon_s)
    };
    // A first evaluation outside the optimiser, so that a bad setting is an error, not a
    // refused cost at every point.
    eval(&vec![0.5; f.dimension()]).map_err(|e| Error::invalid(e.to_string()))?;
    let cost = |p: &[f64]| eval(p).map_or(f64::INFINITY, |e| e.cost(settings.criterion));
    let (p, cost, start_costs, evaluations) = minimise(
        f.dimension(),
        settings.starts,
        settings.seed,
        settings.iterations,
        warm,
        &cost,
        done,
    )?;
    let evaluation = eval(&p).map_err(|e| Error::invalid(e.to_string()))?;
    let input = f.schedule(&p, scenario.rudder_limits_rad, settings.horizon_s);
    Ok(Design { p, input, evaluation, cost, start_costs, evaluations })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bowl with its minimum at a known interior point of the box: the optimiser must find it
    /// from every seed, and the same seed must give the same bits.
    #[test]
    fn minimise_finds_a_known_optimum_and_repeats_bit_for_bit() {
        let target = [0.2, 0.7, 0.45, 0.9];
        let bowl = |p: &[f64]| -> f64 {
            p.iter()
                .zip(&target)
                .enumerate()
                .map(|(i, (x, t))| (i + 1) as f64 * (x - t).powi(2))
                .sum()
        };
        for seed in [1, 7] {
            let (p, c, _, _) = minimise(4, 3, seed, 2000, &[], &bowl, &|| ()).unwrap();
            for (x, t) in p.iter().zip(&target) {
                assert!((x - t).abs() < 1e-3, "seed {seed}: {p:?}");
            }
            assert!(c < 1e-6, "{c}");
            let again = minimise(4, 3, seed, 2000, &[], &bowl, &|| ()).unwrap();
            assert_eq!(again.0, p);
            assert_eq!(again.1.to_bits(), c.to_bits());
        }
    }

    #[test]
    fn a_zero_dimensional_or_startless_design_is_refused() {
        assert!(minimise(0, 3, 1, 10, &[], &|_| 0.0, &|| ()).is_err());
        assert!(minimise(2, 0, 1, 10, &[], &|_| 0.0, &|| ()).is_err());
        assert!(minimise(2, 1, 1, 10, &[vec![0.5]], &|_| 0.0, &|| ()).is_err());
        assert!(minimise(2, 1, 1, 10, &[vec![0.5, 1.5]], &|_| 0.0, &|| ()).is_err());
    }

    /// A warm start is a start: the result is never worse than the cost at the warm point, and
    /// one placed at the optimum needs no seeded start at all.
    #[test]
    fn a_warm_start_is_never_lost() {
        let ridge = |p: &[f64]| -> f64 { -(p[0].min(1.0 - p[1])) };
        let warm = vec![0.5, 0.5];
        let (_, c, per_start, _) =
            minimise(2, 2, 3, 5, std::slice::from_ref(&warm), &ridge, &|| ()).unwrap();
        assert_eq!(per_start.len(), 3);
        assert!(c <= ridge(&warm) && per_start[2] <= ridge(&warm), "{c} {per_start:?}");
        let bowl = |p: &[f64]| (p[0] - 0.3).powi(2) + (p[1] - 0.6).powi(2);
        let (p, c, _, _) = minimise(2, 0, 1, 100, &[vec![0.3, 0.6]], &bowl, &|| ()).unwrap();
        assert!(c < 1e-20 && (p[0] - 0.3).abs() < 1e-9, "{p:?} {c}");
    }
}
