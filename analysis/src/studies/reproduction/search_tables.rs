//! The joint search's tables: the committed summary (`results/repro-search/`) as frames, and
//! read back as a [`SearchRecord`] for the report and the figures.
//!
//! | file | rows |
//! |---|---|
//! | `held-out.csv` | the `paper` preset and every member within 0.5 s of both means on the search's maps, measured again on 101², each claim's status, and whether it fits (0.2 s) |
//! | `refined.csv` | the Nelder–Mead refinements (start, best point, means on 101², residual) |
//! | `sensitivity.csv` | one dimension moved at a time around the best refinement |
//! | `summary.csv` | members, feasible members, members within the tolerance |
//! | `check-rows.csv` | every 499th member's rows of the full table, verbatim (`drifter repro-search check`) |

use std::path::Path;

use polars::prelude::*;

use super::claims::{Status, CLAIMS};
use super::search::{
    dimensions, within, Origin, SearchSummary, CANDIDATE_TOLERANCE_S, FIT_TOLERANCE_S,
};
use crate::error::{Error, Result};
use crate::io::data::{read_study_table, Columns};

/// File names inside the search's summary folder.
pub const HELD_OUT_FILE: &str = "held-out.csv";
/// See [`HELD_OUT_FILE`].
pub const REFINED_FILE: &str = "refined.csv";
/// See [`HELD_OUT_FILE`].
pub const SENSITIVITY_FILE: &str = "sensitivity.csv";
/// See [`HELD_OUT_FILE`].
pub const SUMMARY_FILE: &str = "summary.csv";
/// See [`HELD_OUT_FILE`].
pub const CHECK_ROWS_FILE: &str = "check-rows.csv";

/// The held-out table as a figure input in the data folder.
pub const HELD_OUT_DATA_FILE: &str = "repro-search-held-out.csv";
/// The sensitivity table as a figure input in the data folder.
pub const SENSITIVITY_DATA_FILE: &str = "repro-search-sensitivity.csv";

/// Every how many members a row is kept for the check. Odd: the low bits of a Sobol index set
/// the leading bits of its first coordinates, so an even stride keeps members from part of the
/// space only (every 500th member has spacings below 0.775 m and directions below 180° only).
pub const CHECK_STRIDE: usize = 499;

fn text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn value_columns(values: &[&Vec<toml::Value>]) -> Vec<Column> {
    dimensions()
        .iter()
        .enumerate()
        .map(|(k, d)| {
            Column::new(
                d.field.text().into(),
                values.iter().map(|v| text(&v[k])).collect::<Vec<_>>(),
            )
        })
        .collect()
}

fn origin_columns(origins: &[Origin]) -> Vec<Column> {
    vec![
        Column::new("origin".into(), origins.iter().map(|o| o.label()).collect::<Vec<_>>()),
        Column::new(
            "member".into(),
            origins
                .iter()
                .map(|o| match o {
                    Origin::Member(m) => Some(*m as u64),
                    Origin::Preset => None,
                })
                .collect::<Vec<_>>(),
        ),
    ]
}

/// Column name of claim `n`'s status.
pub fn claim_column(n: usize) -> String {
    format!("claim_{n}")
}

/// The held-out table.
pub fn held_out_frame(s: &SearchSummary) -> PolarsResult<DataFrame> {
    let h = &s.held_out;
    let mut cols = origin_columns(&h.iter().map(|r| r.origin).collect::<Vec<_>>());
    cols.extend(value_columns(&h.iter().map(|r| &r.values).collect::<Vec<_>>()));
    cols.push(Column::new("mean_pc_s".into(), h.iter().map(|r| r.means_s[0]).collect::<Vec<_>>()));
    cols.push(Column::new("mean_ps_s".into(), h.iter().map(|r| r.means_s[1]).collect::<Vec<_>>()));
    cols.push(Column::new("residual_s".into(), h.iter().map(|r| r.residual_s).collect::<Vec<_>>()));
    cols.push(Column::new(
        "claim2_ratio".into(),
        h.iter().map(|r| r.claim2_ratio).collect::<Vec<_>>(),
    ));
    cols.push(Column::new("fits".into(), h.iter().map(|r| r.fits()).collect::<Vec<_>>()));
    for (i, c) in CLAIMS.iter().enumerate() {
        cols.push(Column::new(
            claim_column(c.number).into(),
            h.iter().map(|r| r.statuses[i].label()).collect::<Vec<_>>(),
        ));
    }
    DataFrame::new_infer_height(cols)
}

/// The refinement table.
pub fn refined_frame(s: &SearchSummary) -> PolarsResult<DataFrame> {
    let r = &s.refined;
    let mut cols = origin_columns(&r.iter().map(|x| x.start).collect::<Vec<_>>());
    cols.push(Column::new(
        "start_residual_s".into(),
        r.iter().map(|x| x.start_residual_s).collect::<Vec<_>>(),
    ));
    cols.extend(value_columns(&r.iter().map(|x| &x.values).collect::<Vec<_>>()));
    cols.push(Column::new("mean_pc_s".into(), r.iter().map(|x| x.means_s[0]).collect::<Vec<_>>()));
    cols.push(Column::new("mean_ps_s".into(), r.iter().map(|x| x.means_s[1]).collect::<Vec<_>>()));
    cols.push(Column::new("residual_s".into(), r.iter().map(|x| x.residual_s).collect::<Vec<_>>()));
    cols.push(Column::new(
        "evaluations".into(),
        r.iter().map(|x| x.evaluations).collect::<Vec<_>>(),
    ));
    cols.push(Column::new(
        "claim2_ratio".into(),
        r.iter().map(|x| x.judged.as_ref().map(|h| h.claim2_ratio)).collect::<Vec<_>>(),
    ));
    for (i, c) in CLAIMS.iter().enumerate() {
        cols.push(Column::new(
            claim_column(c.number).into(),
            r.iter().map(|x| x.judged.as_ref().map(|h| h.statuses[i].label())).collect::<Vec<_>>(),
        ));
    }
    DataFrame::new_infer_height(cols)
}

/// The sensitivity table.
pub fn sensitivity_frame(s: &SearchSummary) -> PolarsResult<DataFrame> {
    let r = &s.sensitivity;
    DataFrame::new_infer_height(vec![
        Column::new("dimension".into(), r.iter().map(|x| x.dimension.clone()).collect::<Vec<_>>()),
        Column::new("value".into(), r.iter().map(|x| x.value.clone()).collect::<Vec<_>>()),
        Column::new("x".into(), r.iter().map(|x| x.x).collect::<Vec<_>>()),
        Column::new("claim2_ratio".into(), r.iter().map(|x| x.claim2_ratio).collect::<Vec<_>>()),
        Column::new("residual_s".into(), r.iter().map(|x| x.residual_s).collect::<Vec<_>>()),
    ])
}

/// The counts table.
pub fn summary_frame(s: &SearchSummary) -> PolarsResult<DataFrame> {
    let member = |h: &&super::search::HeldOut| matches!(h.origin, Origin::Member(_));
    let candidates = s.held_out.iter().filter(member).count();
    let fitting = s.held_out.iter().filter(member).filter(|h| h.fits()).count();
    DataFrame::new_infer_height(vec![
        Column::new("members".into(), [s.members as u64]),
        Column::new("feasible".into(), [s.feasible as u64]),
        Column::new("candidates".into(), [candidates as u64]),
        Column::new("candidate_tolerance_s".into(), [CANDIDATE_TOLERANCE_S]),
        Column::new("fitting".into(), [fitting as u64]),
        Column::new("tolerance_s".into(), [FIT_TOLERANCE_S]),
        Column::new("best_member".into(), [s.best.first().map(|f| f.member as u64)]),
        Column::new("best_member_residual_s".into(), [s.best.first().map(|f| f.residual_s)]),
    ])
}

/// One configuration of the held-out table, read back.
#[derive(Debug, Clone, PartialEq)]
pub struct HeldOutRecord {
    /// `paper preset` or `member N`.
    pub origin: String,
    /// Dimension values as text, in [`dimensions`] order.
    pub values: Vec<String>,
    /// Means (parabolic-constant, parabolic-sinusoidal), s.
    pub means_s: [f64; 2],
    /// Residual, s.
    pub residual_s: f64,
    /// Claim 2's ratio.
    pub claim2_ratio: f64,
    /// Each claim's status label, in the report's order.
    pub statuses: Vec<String>,
}

/// One refinement, read back.
#[derive(Debug, Clone, PartialEq)]
pub struct RefinedRecord {
    /// The start.
    pub origin: String,
    /// The start's residual on 101², s.
    pub start_residual_s: f64,
    /// Values as text.
    pub values: Vec<String>,
    /// Means on 101², s.
    pub means_s: [f64; 2],
    /// Residual on 101², s.
    pub residual_s: f64,
    /// Cost evaluations.
    pub evaluations: u64,
    /// Claim 2's ratio at the best point.
    pub claim2_ratio: f64,
    /// Each claim's status label at the best point, in the report's order.
    pub statuses: Vec<String>,
}

/// The committed summary, read back.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchRecord {
    /// Members of the design.
    pub members: u64,
    /// Members under which no parabolic-flow estimate fails.
    pub feasible: u64,
    /// The preset (first) and the members within the tolerance.
    pub held_out: Vec<HeldOutRecord>,
    /// The refinements.
    pub refined: Vec<RefinedRecord>,
    /// `(dimension, value, x, claim-2 ratio, residual)`.
    pub sensitivity: Vec<(String, String, f64, f64, f64)>,
}

/// A dimension's column as text: a choice's levels as written, a range's numbers in Rust's
/// shortest form (the CSV reader types the column by its content).
fn texts(c: &Columns, name: &str) -> Result<Vec<String>> {
    c.strings(name).or_else(|_| {
        Ok(c.f64s(name)?.into_iter().map(|x| x.map_or(String::new(), |x| x.to_string())).collect())
    })
}

fn values_of(c: &Columns) -> Result<Vec<Vec<String>>> {
    let cols: Vec<Vec<String>> =
        dimensions().iter().map(|d| texts(c, &d.field.text())).collect::<Result<_>>()?;
    let n = cols.first().map_or(0, |v| v.len());
    Ok((0..n).map(|i| cols.iter().map(|v| v[i].clone()).collect()).collect())
}

fn first_u64(c: &Columns, name: &str, path: &Path) -> Result<u64> {
    c.f64s_dense(name)?
        .first()
        .map(|&x| x as u64)
        .ok_or_else(|| Error::data(path, format!("column {name} is empty")))
}

/// Reads the committed summary from `dir`.
pub fn read_search(dir: &Path) -> Result<SearchRecord> {
    let sp = dir.join(SUMMARY_FILE);
    let s = read_study_table(&sp)?;
    let h = read_study_table(&dir.join(HELD_OUT_FILE))?;
    let hv = values_of(&h)?;
    let (ho, ha, hb, hr, hc) = (
        h.strings("origin")?,
        h.f64s_dense("mean_pc_s")?,
        h.f64s_dense("mean_ps_s")?,
        h.f64s("residual_s")?,
        h.f64s("claim2_ratio")?,
    );
    let statuses: Vec<Vec<String>> =
        CLAIMS.iter().map(|c| h.strings(&claim_column(c.number))).collect::<Result<_>>()?;
    let held_out = (0..ho.len())
        .map(|i| HeldOutRecord {
            origin: ho[i].clone(),
            values: hv[i].clone(),
            means_s: [ha[i], hb[i]],
            residual_s: hr[i].unwrap_or(f64::NAN),
            claim2_ratio: hc[i].unwrap_or(f64::NAN),
            statuses: statuses.iter().map(|s| s[i].clone()).collect(),
        })
        .collect();
    let r = read_study_table(&dir.join(REFINED_FILE))?;
    let rv = values_of(&r)?;
    let (ro, rs, ra, rb, rr, re) = (
        r.strings("origin")?,
        r.f64s("start_residual_s")?,
        r.f64s("mean_pc_s")?,
        r.f64s("mean_ps_s")?,
        r.f64s("residual_s")?,
        r.f64s_dense("evaluations")?,
    );
    let nan = |x: Option<f64>| x.unwrap_or(f64::NAN);
    let rc = r.f64s("claim2_ratio")?;
    let rst: Vec<Vec<String>> =
        CLAIMS.iter().map(|c| r.strings(&claim_column(c.number))).collect::<Result<_>>()?;
    let refined = (0..ro.len())
        .map(|i| RefinedRecord {
            origin: ro[i].clone(),
            start_residual_s: nan(rs[i]),
            values: rv[i].clone(),
            means_s: [nan(ra[i]), nan(rb[i])],
            residual_s: nan(rr[i]),
            evaluations: re[i] as u64,
            claim2_ratio: nan(rc[i]),
            statuses: rst.iter().map(|s| s[i].clone()).collect(),
        })
        .collect();
    let t = read_study_table(&dir.join(SENSITIVITY_FILE))?;
    let (td, tv, tx, tc, tr) = (
        t.strings("dimension")?,
        t.strings("value")?,
        t.f64s_dense("x")?,
        t.f64s("claim2_ratio")?,
        t.f64s("residual_s")?,
    );
    let sensitivity = (0..td.len())
        .map(|i| (td[i].clone(), tv[i].clone(), tx[i], nan(tc[i]), nan(tr[i])))
        .collect();
    Ok(SearchRecord {
        members: first_u64(&s, "members", &sp)?,
        feasible: first_u64(&s, "feasible", &sp)?,
        held_out,
        refined,
        sensitivity,
    })
}

impl SearchRecord {
    /// The candidate members (the preset's row left out).
    pub fn candidates(&self) -> impl Iterator<Item = &HeldOutRecord> {
        self.held_out.iter().filter(|h| h.origin != Origin::Preset.label())
    }

    /// The fitting set: candidates whose means on the report's maps lie within the tolerance.
    pub fn within(&self) -> impl Iterator<Item = &HeldOutRecord> {
        self.candidates().filter(|h| within(h.means_s, FIT_TOLERANCE_S))
    }

    /// How many members within the tolerance satisfy claim `i` (index in the report's order).
    pub fn satisfying(&self, i: usize) -> usize {
        self.within().filter(|h| h.statuses[i] == Status::Reproduced.label()).count()
    }

    /// How many members within the tolerance satisfy every claim whose number is in `claims`.
    pub fn satisfying_all(&self, claims: &[usize]) -> usize {
        self.within()
            .filter(|h| {
                CLAIMS
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| claims.contains(&c.number))
                    .all(|(i, _)| h.statuses[i] == Status::Reproduced.label())
            })
            .count()
    }
}

/// Indices of the points on the lower-left Pareto front of `(x, y)` (both minimised), by `x`.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut idx: Vec<usize> =
        (0..points.len()).filter(|&i| points[i].0.is_finite() && points[i].1.is_finite()).collect();
    idx.sort_by(|&a, &b| {
        points[a].0.total_cmp(&points[b].0).then(points[a].1.total_cmp(&points[b].1))
    });
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for i in idx {
        if points[i].1 < best {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

#[cfg(test)]
mod tests {
    use super::pareto_front;

    #[test]
    fn the_pareto_front_keeps_exactly_the_points_nothing_beats_on_both_axes() {
        let p = [(0.1, 2.0), (0.2, 1.0), (0.15, 3.0), (0.3, 1.5), (0.05, 4.0), (0.4, 0.5)];
        assert_eq!(pareto_front(&p), vec![4, 0, 1, 5]);
    }
}
