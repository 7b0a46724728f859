//! The sensitivity scan over rudder geometry and sign convention, and the calibration of the
//! rudder pair to the paper's two reported means, both run as studies built here as values.

use std::collections::BTreeMap;

use drifter::model::Convention;
use drifter::scenario::{Case, Scenario};
use drifter::sweep::{sweep_cases, Engine, Grid, Summary, Sweep, SweepError};
use toml::Value;

use crate::error::{Error, Result};
use crate::studies::summary::{PAPER_MEAN_PARABOLIC_CONSTANT_S, PAPER_MEAN_PARABOLIC_SINUSOIDAL_S};
use crate::study::{self, paper_bases, Axis, Field, PairField, RudderPair, Study};

/// The four paper cases with a given rudder pair and convention.
pub fn cases(pair: &RudderPair, convention: Convention) -> BTreeMap<Case, Scenario> {
    Case::ALL
        .iter()
        .map(|&c| {
            let mut s = pair.apply(&Scenario::paper(c));
            s.convention = convention;
            (c, s)
        })
        .collect()
}

/// The cases' sweeps.
pub fn sweeps(scenarios: &BTreeMap<Case, Scenario>, grid: &Grid) -> Result<BTreeMap<Case, Sweep>> {
    let list: Vec<Scenario> = scenarios.values().cloned().collect();
    let sw: Vec<Sweep> = sweep_cases(&list, grid, Engine::Superposition, &|_| {})
        .map_err(|e: SweepError| Error::from(e))?;
    Ok(scenarios.keys().copied().zip(sw).collect())
}

/// One point of the sensitivity scan.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanPoint {
    /// Named placement.
    pub placement: String,
    /// Convention.
    pub convention: Convention,
    /// The rudder pair.
    pub pair: RudderPair,
    /// Summaries per case.
    pub summaries: BTreeMap<Case, Summary>,
}

impl ScanPoint {
    /// True if every parabolic-flow point converges (claim 3).
    pub fn keeps_parabolic(&self) -> bool {
        [Case::ParabolicConstant, Case::ParabolicSinusoidal]
            .iter()
            .all(|c| self.summaries[c].converged == self.summaries[c].points)
    }
}

/// Kebab-case name of a convention, as in scenario files.
pub fn convention_name(c: Convention) -> &'static str {
    match c {
        Convention::AsPrinted => "as-printed",
        Convention::RigidBody => "rigid-body",
    }
}

fn numbers(v: &[f64]) -> Vec<Value> {
    v.iter().map(|&x| Value::Float(x)).collect()
}

/// Decimal steps `lo, lo + step, …, hi` as the decimals a study file would spell (so that
/// 0.15 is the double nearest 0.15, not 3 × 0.05).
fn decimal_steps(lo: f64, step: f64, count: usize, decimals: usize) -> Vec<f64> {
    (0..count)
        .map(|k| format!("{:.decimals$}", lo + step * k as f64).parse().expect("a decimal"))
        .collect()
}

/// The sensitivity scan as a study: both conventions × four placements × twelve spacings, on
/// the four paper cases.
pub fn sensitivity_study(grid: usize) -> Result<Study> {
    let placement = |name: &str, angle: f64, centre: [f64; 2]| {
        vec![Value::from(name), Value::Float(angle), Value::Array(numbers(&centre).to_vec())]
    };
    Study::new(
        "repro-sensitivity",
        paper_bases(&Case::ALL),
        grid,
        0.1,
        vec![
            Axis::single(Field::path("convention"), vec!["as-printed".into(), "rigid-body".into()]),
            Axis::zipped(
                "placement",
                vec![
                    Field::Label("placement".into()),
                    Field::RudderPair(PairField::Angle),
                    Field::RudderPair(PairField::Centre),
                ],
                vec![
                    placement("across", 0.0, [0.0, 0.0]),
                    placement("across, rudders swapped", 180.0, [0.0, 0.0]),
                    placement("fore-aft", 90.0, [0.0, 0.0]),
                    placement("across, 0.25 m aft", 0.0, [0.0, -0.25]),
                ],
            ),
            Axis::single(
                Field::RudderPair(PairField::Spacing),
                numbers(&decimal_steps(0.1, 0.1, 12, 1)),
            ),
        ],
    )
}

/// Spacing × direction of a centred pair on the two parabolic-flow cases, with `convention`.
fn calibration_study(
    name: &str,
    spacings: &[f64],
    angles: &[f64],
    grid: usize,
    convention: Convention,
) -> Result<Study> {
    Study::new(
        name,
        paper_bases(&[Case::ParabolicConstant, Case::ParabolicSinusoidal]),
        grid,
        0.1,
        vec![
            Axis::single(Field::RudderPair(PairField::Spacing), numbers(spacings)),
            Axis::single(Field::RudderPair(PairField::Angle), numbers(angles)),
            Axis::single(Field::path("convention"), vec![convention_name(convention).into()]),
        ],
    )
}

/// The coarse calibration: spacing 0.05–1.5 m in 5-cm steps, direction 0–355° in 5° steps.
pub fn coarse_calibration_study(grid: usize, convention: Convention) -> Result<Study> {
    let angles: Vec<f64> = (0..72).map(|k| 5.0 * k as f64).collect();
    calibration_study(
        "repro-calibration",
        &decimal_steps(0.05, 0.05, 30, 2),
        &angles,
        grid,
        convention,
    )
}

/// The rudder pair and convention a study member sets (fields the member leaves alone keep the
/// centred pair and `default`).
fn member_setting(st: &Study, m: usize, default: Convention) -> Result<(RudderPair, Convention)> {
    let here = |msg: &str| Error::study(format!("study {}, member {m}", st.name), msg);
    let convention = match st.value(m, &Field::path("convention")) {
        Some(v) => v.clone().try_into().map_err(|e| here(&format!("convention: {e}")))?,
        None => default,
    };
    let num = |f: PairField| st.value(m, &Field::RudderPair(f)).and_then(study::field::number);
    let centre = match st.value(m, &Field::RudderPair(PairField::Centre)).and_then(|v| v.as_array())
    {
        Some(a) if a.len() == 2 => [
            study::field::number(&a[0]).ok_or_else(|| here("centre must be numbers"))?,
            study::field::number(&a[1]).ok_or_else(|| here("centre must be numbers"))?,
        ],
        _ => [0.0, 0.0],
    };
    let pair = RudderPair {
        spacing_m: num(PairField::Spacing).ok_or_else(|| here("the study sets no spacing"))?,
        angle_deg: num(PairField::Angle).unwrap_or(0.0),
        centre_body_m: centre,
    };
    Ok((pair, convention))
}

/// Summaries of a study ([`study::run_summaries`]) grouped by member, in member order, keyed by
/// case.
fn by_member(rows: Vec<(usize, String, Summary)>) -> Result<Vec<(usize, BTreeMap<Case, Summary>)>> {
    let mut out: Vec<(usize, BTreeMap<Case, Summary>)> = Vec::new();
    for (member, case, summary) in rows {
        let case: Case = case.parse()?;
        match out.last_mut() {
            Some((m, v)) if *m == member => {
                v.insert(case, summary);
            }
            _ => out.push((member, BTreeMap::from([(case, summary)]))),
        }
    }
    Ok(out)
}

/// Mean convergence time and converged fraction of all four cases against rudder spacing, for
/// each placement and both conventions.
pub fn sensitivity(grid: &Grid) -> Result<Vec<ScanPoint>> {
    let st = sensitivity_study(grid.beta1.n)?;
    let rows = study::run_summaries(&st, 1, 1, &|_, _| {})?;
    by_member(rows)?
        .into_iter()
        .map(|(m, summaries)| {
            let (pair, convention) = member_setting(&st, m, Convention::RigidBody)?;
            let placement = st
                .value(m, &Field::Label("placement".into()))
                .and_then(|v| v.as_str())
                .ok_or_else(|| Error::invalid("the sensitivity study names no placement"))?
                .to_string();
            Ok(ScanPoint { placement, convention, pair, summaries })
        })
        .collect()
}

/// Result of fitting spacing and direction to the paper's two means.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Best pair found.
    pub pair: RudderPair,
    /// Our means there (parabolic-constant, parabolic-sinusoidal), s.
    pub means_s: (f64, f64),
    /// Root of the summed squared residuals against the paper's means, s.
    pub rms_residual_s: f64,
    /// Pairs evaluated.
    pub evaluated: usize,
}

/// Distance of the two parabolic-flow means from the paper's; `None` if a parabolic estimate
/// fails, which contradicts claim 3 and so is not a fit.
pub fn objective(summaries: &BTreeMap<Case, Summary>) -> Option<(f64, f64, f64)> {
    let (a, b) =
        (summaries.get(&Case::ParabolicConstant)?, summaries.get(&Case::ParabolicSinusoidal)?);
    if a.converged < a.points || b.converged < b.points {
        return None;
    }
    let (ma, mb) = (a.mean_s?, b.mean_s?);
    let r = ((ma - PAPER_MEAN_PARABOLIC_CONSTANT_S).powi(2)
        + (mb - PAPER_MEAN_PARABOLIC_SINUSOIDAL_S).powi(2))
    .sqrt();
    Some((ma, mb, r))
}

/// A pair with its two means and residual ([`objective`]).
type Fit = (RudderPair, (f64, f64, f64));

/// The best member of a calibration study, and the number of members evaluated.
fn best_member(st: &Study, convention: Convention) -> Result<(Option<Fit>, usize)> {
    let rows = by_member(study::run_summaries(st, 1, 1, &|_, _| {})?)?;
    let evaluated = rows.len();
    let mut best: Option<Fit> = None;
    for (m, summaries) in rows {
        if let Some(o) = objective(&summaries) {
            if best.as_ref().is_none_or(|b| o.2 < b.1 .2) {
                best = Some((member_setting(st, m, convention)?.0, o));
            }
        }
    }
    Ok((best, evaluated))
}

/// Grid search over spacing (0.05–1.5 m, 5-cm steps) and direction (0–355°, 5° steps) of a pair
/// centred on the centre of mass, then a finer search (1 cm, 1°) around the best, minimising the
/// distance of the two parabolic-flow means from the paper's.
pub fn calibrate(grid: &Grid, convention: Convention) -> Result<Option<Calibration>> {
    let n = grid.beta1.n;
    let (Some((g0, _)), n_coarse) =
        best_member(&coarse_calibration_study(n, convention)?, convention)?
    else {
        return Ok(None);
    };
    let spacings: Vec<f64> =
        (-5..=5).map(|i| g0.spacing_m + 0.01 * i as f64).filter(|&d| d > 0.0).collect();
    let angles: Vec<f64> = (-5..=5).map(|j| (g0.angle_deg + j as f64).rem_euclid(360.0)).collect();
    let fine = calibration_study("repro-calibration-fine", &spacings, &angles, n, convention)?;
    let (best, n_fine) = best_member(&fine, convention)?;
    Ok(best.map(|(pair, (ma, mb, r))| Calibration {
        pair,
        means_s: (ma, mb),
        rms_residual_s: r,
        evaluated: n_coarse + n_fine,
    }))
}

/// The sensitivity scan as a tidy table: one row per pair × convention × case.
pub fn sensitivity_frame(
    scan: &[ScanPoint],
) -> polars::prelude::PolarsResult<polars::prelude::DataFrame> {
    use polars::prelude::*;
    let rows: Vec<(&ScanPoint, Case)> =
        scan.iter().flat_map(|p| p.summaries.keys().map(move |&k| (p, k))).collect();
    DataFrame::new_infer_height(vec![
        Column::new(
            "convention".into(),
            rows.iter().map(|(p, _)| convention_name(p.convention)).collect::<Vec<_>>(),
        ),
        Column::new(
            "placement".into(),
            rows.iter().map(|(p, _)| p.placement.as_str()).collect::<Vec<_>>(),
        ),
        Column::new(
            "spacing_m".into(),
            rows.iter().map(|(p, _)| (p.pair.spacing_m * 1e6).round() / 1e6).collect::<Vec<_>>(),
        ),
        Column::new("case".into(), rows.iter().map(|(_, k)| k.name()).collect::<Vec<_>>()),
        Column::new(
            "converged_fraction".into(),
            rows.iter().map(|(p, k)| p.summaries[k].converged_fraction()).collect::<Vec<_>>(),
        ),
        Column::new(
            "mean_s".into(),
            rows.iter().map(|(p, k)| p.summaries[k].mean_s).collect::<Vec<_>>(),
        ),
    ])
}
