//! Checks of the sweep engines that are too long for the test suite at full resolution:
//! literal against superposition on every grid point, and the effect of tighter integrator
//! tolerances and finer sampling on each case's mean convergence time.

use drifter::scenario::Scenario;
use drifter::simulate::Outcome;
use drifter::sweep::{sweep, Engine, Grid, Summary, Sweep, SweepError};
use polars::prelude::*;

use crate::io::tables::outcome_label;

/// Literal against superposition for one case.
#[derive(Debug, Clone, PartialEq)]
pub struct EngineAgreement {
    /// Scenario name.
    pub scenario: String,
    /// Grid points compared.
    pub points: usize,
    /// Points where the engines disagree on converged / not converged / failed.
    pub class_mismatches: usize,
    /// Points both engines call converged.
    pub converged_both: usize,
    /// Largest |t_literal − t_superposition| over those, s.
    pub max_abs_difference_s: f64,
    /// Summary of the literal sweep.
    pub literal: Summary,
    /// Summary of the superposition sweep.
    pub superposition: Summary,
}

/// Compares the two engines point by point.
pub fn compare_engines(
    scenario: &Scenario,
    grid: &Grid,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<EngineAgreement, SweepError> {
    let sup = sweep(scenario, grid, Engine::Superposition, &|_| {})?;
    let lit = sweep(scenario, grid, Engine::Literal, progress)?;
    Ok(agreement(scenario, &lit, &sup))
}

fn agreement(scenario: &Scenario, lit: &Sweep, sup: &Sweep) -> EngineAgreement {
    let mut out = EngineAgreement {
        scenario: scenario.name.clone(),
        points: lit.points.len(),
        class_mismatches: 0,
        converged_both: 0,
        max_abs_difference_s: 0.0,
        literal: lit.summary(),
        superposition: sup.summary(),
    };
    for (a, b) in lit.points.iter().zip(&sup.points) {
        if outcome_label(&a.outcome) != outcome_label(&b.outcome) {
            out.class_mismatches += 1;
        }
        if let (Outcome::Converged { time_s: x }, Outcome::Converged { time_s: y }) =
            (&a.outcome, &b.outcome)
        {
            out.converged_both += 1;
            out.max_abs_difference_s = out.max_abs_difference_s.max((x - y).abs());
        }
    }
    out
}

/// One case's mean convergence time at the scenario's integrator settings and with rtol,
/// atol and the sampling interval all divided by `factor`.
#[derive(Debug, Clone, PartialEq)]
pub struct Refinement {
    /// Scenario name.
    pub scenario: String,
    /// The refinement factor.
    pub factor: f64,
    /// At the scenario's settings.
    pub base: Summary,
    /// Refined.
    pub refined: Summary,
}

/// Runs the superposition engine at the scenario's settings and refined by `factor`.
pub fn refine(scenario: &Scenario, grid: &Grid, factor: f64) -> Result<Refinement, SweepError> {
    let mut fine = scenario.clone();
    fine.integrator.rtol /= factor;
    fine.integrator.atol /= factor;
    fine.integrator.output_interval_s /= factor;
    Ok(Refinement {
        scenario: scenario.name.clone(),
        factor,
        base: sweep(scenario, grid, Engine::Superposition, &|_| {})?.summary(),
        refined: sweep(&fine, grid, Engine::Superposition, &|_| {})?.summary(),
    })
}

/// Engine agreement as a table.
pub fn agreement_frame(rows: &[EngineAgreement]) -> PolarsResult<DataFrame> {
    DataFrame::new_infer_height(vec![
        Column::new(
            "scenario".into(),
            rows.iter().map(|r| r.scenario.as_str()).collect::<Vec<_>>(),
        ),
        Column::new("points".into(), rows.iter().map(|r| r.points as u32).collect::<Vec<_>>()),
        Column::new(
            "class_mismatches".into(),
            rows.iter().map(|r| r.class_mismatches as u32).collect::<Vec<_>>(),
        ),
        Column::new(
            "converged_both".into(),
            rows.iter().map(|r| r.converged_both as u32).collect::<Vec<_>>(),
        ),
        Column::new(
            "max_abs_difference_s".into(),
            rows.iter().map(|r| r.max_abs_difference_s).collect::<Vec<_>>(),
        ),
        Column::new(
            "literal_mean_s".into(),
            rows.iter().map(|r| r.literal.mean_s).collect::<Vec<_>>(),
        ),
        Column::new(
            "superposition_mean_s".into(),
            rows.iter().map(|r| r.superposition.mean_s).collect::<Vec<_>>(),
        ),
    ])
}

/// Refinement study as a table.
pub fn refinement_frame(rows: &[Refinement]) -> PolarsResult<DataFrame> {
    let diff = |r: &Refinement| match (r.base.mean_s, r.refined.mean_s) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    DataFrame::new_infer_height(vec![
        Column::new(
            "scenario".into(),
            rows.iter().map(|r| r.scenario.as_str()).collect::<Vec<_>>(),
        ),
        Column::new("factor".into(), rows.iter().map(|r| r.factor).collect::<Vec<_>>()),
        Column::new(
            "converged_base".into(),
            rows.iter().map(|r| r.base.converged as u32).collect::<Vec<_>>(),
        ),
        Column::new(
            "converged_refined".into(),
            rows.iter().map(|r| r.refined.converged as u32).collect::<Vec<_>>(),
        ),
        Column::new("mean_base_s".into(), rows.iter().map(|r| r.base.mean_s).collect::<Vec<_>>()),
        Column::new(
            "mean_refined_s".into(),
            rows.iter().map(|r| r.refined.mean_s).collect::<Vec<_>>(),
        ),
        Column::new("mean_change_s".into(), rows.iter().map(diff).collect::<Vec<_>>()),
    ])
}
