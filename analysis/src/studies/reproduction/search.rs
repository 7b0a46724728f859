//! The joint search over every choice the paper leaves open: the space, as a study of the study
//! engine whose members are the points of a Sobol design (`make repro-search`).
//!
//! The space (every range a named choice; the paper states none of them):
//!
//! | dimension | field | range or levels | why this range |
//! |---|---|---|---|
//! | rudder spacing | `geometry.spacing_m` | 0.05–1.5 m | the calibration's range of section 3 |
//! | pair direction | `geometry.angle_deg` | 0–360° | every direction in the body frame |
//! | pair midpoint | `geometry.centre_body_m.0`, `.1` | ±0.3 m each | the pair offset from the centre of mass by up to about half the preset's spacing |
//! | initial heading `θ0` | `initial.heading_rad` | ±π | every heading |
//! | lateral start `p⁰₁(0)` | `initial.position_m.0` | ±1.5 m | within the 4-m river, 0.5 m from either bank |
//! | norm of `k²` | `estimator.norm` | Frobenius, spectral | the two norms the law knows |
//! | sign of `J` | `convention` | rigid-body, as printed | section 2 |
//! | angle reference | `input.angle_reference` | the four readings of [`AngleReference`] | Fig 1 only |
//!
//! Members are fitted on the two parabolic-flow means (the cases the study runs). The members
//! whose means lie within [`CANDIDATE_TOLERANCE_S`] of the paper's on the search's 41-point maps
//! are then measured again, on all four cases and on the report's 101-point maps, where every
//! other claim is judged (held out); those within [`FIT_TOLERANCE_S`] there form the fitting set.

use std::collections::BTreeMap;

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use drifter::scenario::{Case, Scenario};
use drifter::sweep::{Grid, Summary};
use rayon::prelude::*;

use super::claims::{judge, Status};
use super::evidence::evidence;
use super::scan::{objective, sweeps};
use crate::error::{Error, Result};
use crate::study::design::Levels;
use crate::study::{paper_bases, AngleReference, Axis, Design, Dimension, Field, Study};

/// Members of the search's Sobol design.
pub const SEARCH_MEMBERS: usize = 100_000;

/// Points per grid axis of every member's two maps. The paper's 101 would make the search
/// take about 40 min on 2 cores; on 41 points the preset's two means move by 0.036 s and
/// 0.029 s from their 101-point values, well inside the 0.2 s of the fit's tolerance.
pub const SEARCH_GRID: usize = 41;

/// The study's name (and the stem of its outputs).
pub const SEARCH_NAME: &str = "repro-search";

/// The cases the search fits on.
pub const FIT_CASES: [Case; 2] = [Case::ParabolicConstant, Case::ParabolicSinusoidal];

/// The dimensions of the search, in the order the design draws them.
pub fn dimensions() -> Vec<Dimension> {
    let pi = (std::f64::consts::PI * 1e4).ceil() / 1e4;
    vec![
        Dimension::range(Field::parse("geometry.spacing_m").expect("a field"), 0.05, 1.5, 4),
        Dimension::range(Field::parse("geometry.angle_deg").expect("a field"), 0.0, 360.0, 2),
        Dimension::range(Field::parse("geometry.centre_body_m.0").expect("a field"), -0.3, 0.3, 4),
        Dimension::range(Field::parse("geometry.centre_body_m.1").expect("a field"), -0.3, 0.3, 4),
        Dimension::range(Field::path("initial.heading_rad"), -pi, pi, 4),
        Dimension::range(Field::path("initial.position_m.0"), -1.5, 1.5, 4),
        Dimension::choice(
            Field::path("estimator.norm"),
            vec!["frobenius".into(), "spectral".into()],
        ),
        Dimension::choice(
            Field::path("convention"),
            vec!["rigid-body".into(), "as-printed".into()],
        ),
        Dimension::choice(
            Field::AngleReference,
            AngleReference::ALL.iter().map(|r| r.name().into()).collect(),
        ),
    ]
}

/// The search as a study on `cases` with `members` design points.
pub fn search_study_on(cases: &[Case], members: usize, grid: usize) -> Result<Study> {
    Study::new(
        SEARCH_NAME,
        paper_bases(cases),
        grid,
        0.1,
        vec![Axis::sobol("configuration", Design::new(members, dimensions())?)],
    )
}

/// The search study of `make repro-search`.
pub fn search_study() -> Result<Study> {
    search_study_on(&FIT_CASES, SEARCH_MEMBERS, SEARCH_GRID)
}

/// The values the `paper` preset takes on the search's dimensions, in their order.
pub fn preset_values() -> Vec<toml::Value> {
    let s = drifter::scenario::Scenario::paper(Case::ParabolicConstant);
    let pair = crate::study::RudderPair::of(&s);
    let norm = match &s.estimator {
        drifter::scenario::EstimatorConfig::NormalizedGradient(g) => g.norm,
        _ => unreachable!("the preset's law is the normalised gradient"),
    };
    vec![
        pair.spacing_m.into(),
        pair.angle_deg.into(),
        pair.centre_body_m[0].into(),
        pair.centre_body_m[1].into(),
        s.initial.heading_rad.into(),
        s.initial.position_m[0].into(),
        toml::Value::try_from(norm).expect("a norm serialises"),
        toml::Value::try_from(s.convention).expect("a convention serialises"),
        AngleReference::FirstAxis.name().into(),
    ]
}

/// A member fits if both its parabolic-flow means lie within this distance of the paper's on
/// [`REPORT_GRID`]-point maps, s.
pub const FIT_TOLERANCE_S: f64 = 0.2;

/// Members whose means on the search's maps lie within this distance of the paper's are judged
/// on every claim, s: wider than [`FIT_TOLERANCE_S`] by far more than the 41-point maps' error
/// (0.036 s for the preset), so that no member of the fitting set is missed, and wide enough to
/// show the trade-off between the fit and claim 2.
pub const CANDIDATE_TOLERANCE_S: f64 = 0.5;

/// Points per grid axis where claims are judged and the refinement runs (the report's maps).
pub const REPORT_GRID: usize = 101;

/// Nelder–Mead starts: the best members of the design by residual (the `paper` preset is a
/// start as well).
pub const REFINE_STARTS: usize = 6;

/// Nelder–Mead iterations per start.
pub const REFINE_ITERATIONS: u64 = 120;

/// Values of each continuous dimension in the one-at-a-time sensitivity.
pub const SENSITIVITY_STEPS: usize = 11;

/// Residual given to a configuration under which some parabolic-flow estimate fails (claim 3
/// contradicted, so not a fit), s.
const REFUSED_RESIDUAL_S: f64 = 1e3;

/// One row of the search table: a member's result in one case.
#[derive(Debug, Clone, PartialEq)]
pub struct MemberResult {
    /// Member.
    pub member: usize,
    /// Case.
    pub case: Case,
    /// Grid points.
    pub points: usize,
    /// Converged points.
    pub converged: usize,
    /// Mean convergence time over converged points, s.
    pub mean_s: Option<f64>,
}

/// A member's fit on the two parabolic-flow means.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// Member.
    pub member: usize,
    /// Means (parabolic-constant, parabolic-sinusoidal), s.
    pub means_s: [f64; 2],
    /// Root of the summed squared distances from the paper's means, s.
    pub residual_s: f64,
}

/// Whether both means lie within `tolerance` of the paper's.
pub fn within(means_s: [f64; 2], tolerance: f64) -> bool {
    use crate::studies::summary::{
        PAPER_MEAN_PARABOLIC_CONSTANT_S as A, PAPER_MEAN_PARABOLIC_SINUSOIDAL_S as B,
    };
    (means_s[0] - A).abs() <= tolerance && (means_s[1] - B).abs() <= tolerance
}

impl Fit {
    /// Whether both means lie within [`CANDIDATE_TOLERANCE_S`] of the paper's.
    pub fn candidate(&self) -> bool {
        within(self.means_s, CANDIDATE_TOLERANCE_S)
    }
}

/// The fits of every member under which no parabolic-flow estimate fails, best first (ties by
/// member), and the number of members seen.
pub fn fits(results: &[MemberResult]) -> Result<(Vec<Fit>, usize)> {
    let mut by_member: BTreeMap<usize, BTreeMap<Case, Summary>> = BTreeMap::new();
    for r in results {
        let summary = Summary {
            points: r.points,
            converged: r.converged,
            not_converged: r.points - r.converged,
            failed: 0,
            mean_s: r.mean_s,
            median_s: None,
            min_s: None,
            max_s: None,
        };
        by_member.entry(r.member).or_default().insert(r.case, summary);
    }
    let seen = by_member.len();
    let mut out: Vec<Fit> = by_member
        .into_iter()
        .filter_map(|(member, sm)| {
            objective(&sm).map(|(a, b, r)| Fit { member, means_s: [a, b], residual_s: r })
        })
        .collect();
    out.sort_by(|x, y| x.residual_s.total_cmp(&y.residual_s).then(x.member.cmp(&y.member)));
    Ok((out, seen))
}

/// The scenarios of one point of the search space (values in [`dimensions`] order) for
/// `cases`, built by the study engine exactly as a member's are.
pub fn point_scenarios(values: &[toml::Value], cases: &[Case]) -> Result<BTreeMap<Case, Scenario>> {
    let fields = dimensions().into_iter().map(|d| d.field).collect();
    let st = Study::new(
        "repro-search-point",
        paper_bases(cases),
        SEARCH_GRID,
        0.1,
        vec![Axis::zipped("configuration", fields, vec![values.to_vec()])],
    )?;
    cases.iter().map(|&c| Ok((c, st.member_scenario(0, c.name())?.0))).collect()
}

/// Which configuration a row of the results is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// A member of the design.
    Member(usize),
    /// The `paper` preset.
    Preset,
}

impl Origin {
    /// Table text.
    pub fn label(self) -> String {
        match self {
            Origin::Member(m) => format!("member {m}"),
            Origin::Preset => "paper preset".into(),
        }
    }
}

/// A configuration judged on every claim.
#[derive(Debug, Clone, PartialEq)]
pub struct HeldOut {
    /// Which configuration.
    pub origin: Origin,
    /// Its values, in [`dimensions`] order.
    pub values: Vec<toml::Value>,
    /// Parabolic-flow means on the report's maps, s.
    pub means_s: [f64; 2],
    /// Residual against the paper's means, s.
    pub residual_s: f64,
    /// Status of every claim, in the report's order.
    pub statuses: Vec<Status>,
    /// Claim 2's ratio: uniform-flow converged fraction under eq (28) over that under eq (26).
    pub claim2_ratio: f64,
}

impl HeldOut {
    /// Whether it belongs to the fitting set (means within [`FIT_TOLERANCE_S`]).
    pub fn fits(&self) -> bool {
        within(self.means_s, FIT_TOLERANCE_S)
    }
}

/// Judges one configuration on every claim, on the report's maps.
pub fn judge_point(origin: Origin, values: &[toml::Value]) -> Result<HeldOut> {
    let ev = evidence(&point_scenarios(values, &Case::ALL)?, &Grid::paper(REPORT_GRID))?;
    let mean = |c: Case| ev[&c].summary.mean_s.unwrap_or(f64::NAN);
    let fit = objective(&ev.iter().map(|(c, e)| (*c, e.summary)).collect());
    let (a, b) = (mean(Case::ParabolicConstant), mean(Case::ParabolicSinusoidal));
    Ok(HeldOut {
        origin,
        values: values.to_vec(),
        means_s: [a, b],
        residual_s: fit.map_or(f64::NAN, |f| f.2),
        statuses: judge(&ev).iter().map(|v| v.finding.status).collect(),
        claim2_ratio: ev[&Case::UniformSinusoidal].summary.converged_fraction()
            / ev[&Case::UniformConstant].summary.converged_fraction(),
    })
}

/// Every candidate member (and the preset, first) judged on every claim; `done()` after each.
pub fn judge_fits(st: &Study, fits: &[Fit], done: &(dyn Fn() + Sync)) -> Result<Vec<HeldOut>> {
    let mut points: Vec<(Origin, Vec<toml::Value>)> = vec![(Origin::Preset, preset_values())];
    points.extend(
        fits.iter()
            .filter(|f| f.candidate())
            .map(|f| (Origin::Member(f.member), st.axes[0].values[f.member].clone())),
    );
    points
        .par_iter()
        .map(|(o, v)| {
            let h = judge_point(*o, v);
            done();
            h
        })
        .collect()
}

/// Indices of the continuous dimensions (the ones the refinement moves).
fn continuous() -> Vec<(usize, f64, f64)> {
    dimensions()
        .iter()
        .enumerate()
        .filter_map(|(k, d)| match d.levels {
            Levels::Range { lo, hi, .. } => Some((k, lo, hi)),
            Levels::Choice(_) => None,
        })
        .collect()
}

/// The two parabolic-flow means and residual of a point on a `grid`-point map; `None` if a
/// parabolic-flow estimate fails.
pub fn fit_point(values: &[toml::Value], grid: usize) -> Result<Option<(f64, f64, f64)>> {
    let sc = point_scenarios(values, &FIT_CASES)?;
    let sw = sweeps(&sc, &Grid::paper(grid))?;
    Ok(objective(&sw.iter().map(|(c, s)| (*c, s.summary())).collect()))
}

/// A refined configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Refined {
    /// Where the refinement started.
    pub start: Origin,
    /// The start's residual on the refinement grid, s.
    pub start_residual_s: f64,
    /// The best point found, in [`dimensions`] order.
    pub values: Vec<toml::Value>,
    /// Its two means on the refinement grid, s.
    pub means_s: [f64; 2],
    /// Its residual, s.
    pub residual_s: f64,
    /// Cost evaluations spent.
    pub evaluations: u64,
    /// The best point judged on every claim, on the report's maps.
    pub judged: Option<HeldOut>,
}

/// `values` with the continuous dimensions set from `x`, clamped into their ranges and written
/// to 6 decimals.
fn with_continuous(values: &[toml::Value], x: &[f64]) -> Vec<toml::Value> {
    let mut v = values.to_vec();
    for ((k, lo, hi), &xi) in continuous().into_iter().zip(x) {
        let y = xi.clamp(lo, hi);
        v[k] = toml::Value::Float(format!("{y:.6}").parse().expect("a decimal"));
    }
    v
}

/// Nelder–Mead over the continuous dimensions from each start, the discrete ones held; the
/// residual on a [`REPORT_GRID`]-point map is minimised. `done()` after each start.
pub fn refine(
    starts: &[(Origin, Vec<toml::Value>)],
    done: &(dyn Fn() + Sync),
) -> Result<Vec<Refined>> {
    struct Problem<'a>(&'a [toml::Value]);
    impl CostFunction for Problem<'_> {
        type Param = Vec<f64>;
        type Output = f64;
        fn cost(&self, x: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
            let v = with_continuous(self.0, x);
            Ok(match fit_point(&v, REPORT_GRID) {
                Ok(Some((_, _, r))) if r.is_finite() => r,
                _ => REFUSED_RESIDUAL_S,
            })
        }
    }
    let cont = continuous();
    starts
        .par_iter()
        .map(|(origin, v0)| {
            let number = |x: &toml::Value| crate::study::field::number(x).unwrap_or(f64::NAN);
            let x0: Vec<f64> = cont.iter().map(|(k, _, _)| number(&v0[*k])).collect();
            let mut simplex = vec![x0.clone()];
            for (j, (_, lo, hi)) in cont.iter().enumerate() {
                let mut x = x0.clone();
                // A step of 2 % of the range, inward at the upper end.
                let step = 0.02 * (hi - lo);
                x[j] = if x[j] + step <= *hi { x[j] + step } else { x[j] - step };
                simplex.push(x);
            }
            let start_residual_s = Problem(v0).cost(&x0).unwrap_or(REFUSED_RESIDUAL_S);
            let solver = NelderMead::new(simplex)
                .with_sd_tolerance(1e-6)
                .map_err(|e| Error::invalid(format!("Nelder–Mead: {e}")))?;
            let res = Executor::new(Problem(v0), solver)
                .configure(|s| s.max_iters(REFINE_ITERATIONS))
                .run()
                .map_err(|e| Error::invalid(format!("Nelder–Mead from {}: {e}", origin.label())))?;
            let state = res.state();
            let x = state.get_best_param().cloned().unwrap_or(x0);
            let values = with_continuous(v0, &x);
            let (a, b, r) =
                fit_point(&values, REPORT_GRID)?.unwrap_or((f64::NAN, f64::NAN, f64::NAN));
            done();
            let judged = judge_point(*origin, &values)?;
            Ok(Refined {
                start: *origin,
                start_residual_s,
                values,
                means_s: [a, b],
                residual_s: r,
                evaluations: state.get_func_counts().get("cost_count").copied().unwrap_or(0),
                judged: Some(judged),
            })
        })
        .collect()
}

/// One configuration of the one-at-a-time sensitivity.
#[derive(Debug, Clone, PartialEq)]
pub struct SensitivityRow {
    /// The dimension moved.
    pub dimension: String,
    /// Its value, as table text.
    pub value: String,
    /// The value as a number (the level's index for a choice).
    pub x: f64,
    /// Claim 2's ratio there.
    pub claim2_ratio: f64,
    /// Residual on the parabolic-flow means there (NaN if a parabolic estimate fails), s.
    pub residual_s: f64,
}

/// Claim 2's ratio and the fit's residual of one point, on the report's maps.
fn claim2_and_fit(values: &[toml::Value]) -> Result<(f64, f64)> {
    let sc = point_scenarios(values, &Case::ALL)?;
    let sw = sweeps(&sc, &Grid::paper(REPORT_GRID))?;
    let sm: BTreeMap<Case, Summary> = sw.iter().map(|(c, s)| (*c, s.summary())).collect();
    let ratio = sm[&Case::UniformSinusoidal].converged_fraction()
        / sm[&Case::UniformConstant].converged_fraction();
    Ok((ratio, objective(&sm).map_or(f64::NAN, |f| f.2)))
}

/// Moves one dimension at a time over its range (or its levels) from `centre`, the others held.
pub fn sensitivity(
    centre: &[toml::Value],
    done: &(dyn Fn() + Sync),
) -> Result<Vec<SensitivityRow>> {
    let mut points: Vec<(String, String, f64, Vec<toml::Value>)> = Vec::new();
    for (k, d) in dimensions().iter().enumerate() {
        let name = d.field.text();
        let values: Vec<(toml::Value, f64)> = match &d.levels {
            Levels::Range { lo, hi, decimals } => (0..SENSITIVITY_STEPS)
                .map(|i| {
                    let x = lo + (hi - lo) * i as f64 / (SENSITIVITY_STEPS - 1) as f64;
                    let x: f64 = format!("{x:.decimals$}").parse().expect("a decimal");
                    (toml::Value::Float(x), x)
                })
                .collect(),
            Levels::Choice(v) => v.iter().enumerate().map(|(i, x)| (x.clone(), i as f64)).collect(),
        };
        for (x, xf) in values {
            let mut v = centre.to_vec();
            v[k] = x.clone();
            let text = match &x {
                toml::Value::String(t) => t.clone(),
                other => other.to_string(),
            };
            points.push((name.clone(), text, xf, v));
        }
    }
    points
        .par_iter()
        .map(|(dim, text, x, v)| {
            let (claim2_ratio, residual_s) = claim2_and_fit(v)?;
            done();
            Ok(SensitivityRow {
                dimension: dim.clone(),
                value: text.clone(),
                x: *x,
                claim2_ratio,
                residual_s,
            })
        })
        .collect()
}

/// Everything the search's summary holds.
pub struct SearchSummary {
    /// Members of the design.
    pub members: usize,
    /// Members under which no parabolic-flow estimate fails.
    pub feasible: usize,
    /// The best members by residual (at most [`REFINE_STARTS`]).
    pub best: Vec<Fit>,
    /// The preset and every candidate member, judged on every claim.
    pub held_out: Vec<HeldOut>,
    /// The refinements.
    pub refined: Vec<Refined>,
    /// One-at-a-time sensitivity around the best refined configuration.
    pub sensitivity: Vec<SensitivityRow>,
}

/// The stages of [`summarise`], for progress reports.
pub const SUMMARY_STAGES: [&str; 3] = ["held-out claims", "refinement", "sensitivity"];

/// Summarises the search's table (`results`, for the design `st`): fits, held-out claims,
/// refinement and sensitivity. `stage(k, total)` is called as stage `k` begins with its job
/// count, `done()` after each job.
pub fn summarise(
    st: &Study,
    results: &[MemberResult],
    stage: &dyn Fn(usize, usize),
    done: &(dyn Fn() + Sync),
) -> Result<SearchSummary> {
    let (fits, seen) = fits(results)?;
    if seen != st.members() {
        return Err(Error::invalid(format!(
            "the search table holds {seen} members, the study {}; run the whole search (make repro-search)",
            st.members()
        )));
    }
    let candidates = fits.iter().filter(|f| f.candidate()).count();
    stage(0, candidates + 1);
    let held_out = judge_fits(st, &fits, done)?;
    let best: Vec<Fit> = fits.iter().take(REFINE_STARTS).cloned().collect();
    let mut starts: Vec<(Origin, Vec<toml::Value>)> = vec![(Origin::Preset, preset_values())];
    starts.extend(
        best.iter().map(|f| (Origin::Member(f.member), st.axes[0].values[f.member].clone())),
    );
    stage(1, starts.len());
    let refined = refine(&starts, done)?;
    let top = refined
        .iter()
        .filter(|r| r.residual_s.is_finite())
        .min_by(|a, b| a.residual_s.total_cmp(&b.residual_s))
        .ok_or_else(|| Error::invalid("no refinement found a configuration that fits"))?;
    stage(2, dimensions().len() * SENSITIVITY_STEPS);
    let sensitivity = sensitivity(&top.values, done)?;
    Ok(SearchSummary { members: seen, feasible: fits.len(), best, held_out, refined, sensitivity })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_search_space_contains_the_paper_preset() {
        let (dims, preset) = (dimensions(), preset_values());
        assert_eq!(dims.len(), preset.len());
        for (d, x) in dims.iter().zip(&preset) {
            assert!(d.contains(x), "{} = {x} lies outside the search", d.field.text());
        }
    }

    fn row(member: usize, case: Case, converged: usize, mean: f64) -> MemberResult {
        MemberResult { member, case, points: 4, converged, mean_s: Some(mean) }
    }

    #[test]
    fn fits_rank_members_by_residual_and_drop_any_whose_parabolic_estimates_fail() {
        use crate::studies::summary::{
            PAPER_MEAN_PARABOLIC_CONSTANT_S as PAPER_PC,
            PAPER_MEAN_PARABOLIC_SINUSOIDAL_S as PAPER_PS,
        };
        let (pc, ps) = (Case::ParabolicConstant, Case::ParabolicSinusoidal);
        let rows = [
            row(0, pc, 4, PAPER_PC + 0.42),
            row(0, ps, 4, PAPER_PS),
            row(1, pc, 4, PAPER_PC),
            row(1, ps, 4, PAPER_PS + 0.1),
            row(2, pc, 3, PAPER_PC),
            row(2, ps, 4, PAPER_PS),
        ];
        let (f, seen) = fits(&rows).unwrap();
        assert_eq!(seen, 3);
        assert_eq!(f.iter().map(|f| f.member).collect::<Vec<_>>(), vec![1, 0]);
        assert!((f[0].residual_s - 0.1).abs() < 1e-9 && within(f[0].means_s, FIT_TOLERANCE_S));
        assert!(!within(f[1].means_s, FIT_TOLERANCE_S) && f[1].candidate());
    }

    #[test]
    fn a_member_of_the_search_sets_every_dimension_of_its_scenario() {
        let st = search_study_on(&FIT_CASES, 8, 5).unwrap();
        let (s, _) = st.member_scenario(5, "parabolic-sinusoidal").unwrap();
        let v = &st.axes[0].values[5];
        let pair = crate::study::RudderPair::of(&s);
        let num = |k: usize| v[k].as_float().unwrap();
        assert!((pair.spacing_m - num(0)).abs() < 1e-12);
        assert!((s.initial.heading_rad - num(4)).abs() < 1e-15);
        assert!((s.initial.position_m[0] - num(5)).abs() < 1e-15);
        assert_eq!(toml::Value::try_from(s.convention).unwrap(), v[7]);
    }
}
