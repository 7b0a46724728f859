//! The study table: one row per member × base, the varied values as columns, then the pooled
//! statistics of [`super::metrics`]; its schema and its provenance header.

use std::fmt::Write as _;

use polars::prelude::*;

use super::spec::Study;

/// One member × case result, before it is written.
#[derive(Debug, Clone, PartialEq)]
pub struct MemberRow {
    /// Member number.
    pub member: usize,
    /// Label of the base (the case name for a `paper` base).
    pub case: String,
    /// Points per grid axis.
    pub grid: usize,
    /// The pooled statistics of the member's grid.
    pub metrics: super::metrics::Metrics,
}

/// The value of axis field `f` of member `m` as table text.
fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Table columns after the axis columns.
const RESULT_COLUMNS: [&str; 14] = [
    "case",
    "grid",
    "points",
    "converged",
    "failed",
    "converged_fraction",
    "mean_time_s",
    "median_time_s",
    "min_time_s",
    "max_time_s",
    "settled_fraction",
    "median_settling_time_s",
    "median_final_error",
    "p90_final_error",
];

/// Axis columns: `(name, axis, field, numeric)`; numeric if every value of the field is.
fn axis_columns(study: &Study) -> Vec<(String, usize, usize, bool)> {
    let mut out = Vec::new();
    for (a_idx, a) in study.axes.iter().enumerate() {
        for (f_idx, f) in a.fields.iter().enumerate() {
            let name = if a.fields.len() == 1 {
                a.name.clone()
            } else {
                format!("{}.{}", a.name, f.text())
            };
            let numeric = a.values.iter().all(|v| v[f_idx].is_float() || v[f_idx].is_integer());
            out.push((name, a_idx, f_idx, numeric));
        }
    }
    out
}

/// The table's schema: member, axis columns, results (counts as u32, the rest f64).
pub(super) fn schema(study: &Study) -> Schema {
    let mut fields = vec![Field::new("member".into(), DataType::UInt32)];
    for (name, _, _, numeric) in axis_columns(study) {
        fields.push(Field::new(
            name.into(),
            if numeric { DataType::Float64 } else { DataType::String },
        ));
    }
    for name in RESULT_COLUMNS {
        let dtype = match name {
            "case" => DataType::String,
            "grid" | "points" | "converged" | "failed" => DataType::UInt32,
            _ => DataType::Float64,
        };
        fields.push(Field::new(name.into(), dtype));
    }
    Schema::from_iter(fields)
}

pub(super) fn rows_frame(study: &Study, rows: &[MemberRow]) -> PolarsResult<DataFrame> {
    let mut cols = vec![Column::new(
        "member".into(),
        rows.iter().map(|r| r.member as u32).collect::<Vec<_>>(),
    )];
    for (name, a_idx, f_idx, numeric) in axis_columns(study) {
        let a = &study.axes[a_idx];
        {
            let vals: Vec<&toml::Value> = rows
                .iter()
                .map(|r| &a.values[study.member_indices(r.member)[a_idx]][f_idx])
                .collect();
            cols.push(if numeric {
                Column::new(
                    name.into(),
                    vals.iter()
                        .map(|v| v.as_float().unwrap_or_else(|| v.as_integer().unwrap_or(0) as f64))
                        .collect::<Vec<f64>>(),
                )
            } else {
                Column::new(
                    name.into(),
                    vals.iter().map(|v| value_text(v)).collect::<Vec<String>>(),
                )
            });
        }
    }
    let m = |f: &dyn Fn(&crate::study::metrics::Metrics) -> Option<f64>| {
        rows.iter().map(|r| f(&r.metrics)).collect::<Vec<Option<f64>>>()
    };
    cols.extend([
        Column::new("case".into(), rows.iter().map(|r| r.case.clone()).collect::<Vec<_>>()),
        Column::new("grid".into(), rows.iter().map(|r| r.grid as u32).collect::<Vec<_>>()),
        Column::new(
            "points".into(),
            rows.iter().map(|r| r.metrics.summary.points as u32).collect::<Vec<_>>(),
        ),
        Column::new(
            "converged".into(),
            rows.iter().map(|r| r.metrics.summary.converged as u32).collect::<Vec<_>>(),
        ),
        Column::new(
            "failed".into(),
            rows.iter().map(|r| r.metrics.summary.failed as u32).collect::<Vec<_>>(),
        ),
        Column::new("converged_fraction".into(), m(&|x| Some(x.summary.converged_fraction()))),
        Column::new("mean_time_s".into(), m(&|x| x.summary.mean_s)),
        Column::new("median_time_s".into(), m(&|x| x.summary.median_s)),
        Column::new("min_time_s".into(), m(&|x| x.summary.min_s)),
        Column::new("max_time_s".into(), m(&|x| x.summary.max_s)),
        Column::new("settled_fraction".into(), m(&|x| Some(x.settled_fraction))),
        Column::new("median_settling_time_s".into(), m(&|x| x.median_settling_s)),
        Column::new("median_final_error".into(), m(&|x| Some(x.median_final_error))),
        Column::new("p90_final_error".into(), m(&|x| Some(x.p90_final_error))),
    ]);
    DataFrame::new_infer_height(cols)
}

pub(super) fn csv_text_header(study: &Study) -> String {
    let mut t = String::new();
    let _ =
        writeln!(t, "# drifter-analysis {} (core {})", env!("CARGO_PKG_VERSION"), drifter::VERSION);
    let _ = writeln!(t, "# study: {}", study.name);
    let _ = writeln!(t, "# fingerprint: {}", study.fingerprint);
    let _ = writeln!(t, "# members: {}, rows per member: {}", study.members(), study.bases.len());
    let _ = writeln!(t, "# engine: superposition; grid of eqs (22)-(23), {} points per axis unless an axis sets `grid`", study.grid);
    let _ = writeln!(t, "# settling band: {}", study.band);
    for a in &study.axes {
        let _ = writeln!(
            t,
            "# axis {}: {} ({} values)",
            a.name,
            a.fields.iter().map(|f| f.text()).collect::<Vec<_>>().join(", "),
            a.values.len()
        );
    }
    t
}
