//! The standard figures of any study table (`drifter study plot`): each metric against each
//! varied axis, one series per case. Every member's row is a point; the line joins the mean
//! over the members that share the axis value (the other axes vary among them).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use polars::prelude::DataType;

use super::common::{draw_legend, plot_err, FONT};
use crate::error::{Error, Result};
use crate::io::data::Columns;

/// The metrics plotted, with their axis labels.
pub const METRICS: [(&str, &str); 4] = [
    ("converged_fraction", "converged fraction (eq (27), 30-s rule)"),
    ("mean_time_s", "mean convergence time t₁ over converged points (s)"),
    ("settled_fraction", "fraction settled in the band to the horizon"),
    ("median_final_error", "median ‖Θ(T) − Θ*‖ at the horizon (1/m)"),
];

const COLOURS: [RGBColor; 6] = [
    super::common::PALETTE[0],
    super::common::PALETTE[1],
    super::common::PALETTE[2],
    super::common::PALETTE[3],
    super::common::PALETTE[4],
    super::common::PALETTE[5],
];

/// Draws every metric against every axis column of `table` (a study table read back) into
/// `dir` as `STUDY-AXIS-METRIC.svg`; `axes` names the axis columns. Returns the files written.
pub fn draw_all(table: &Columns, study: &str, axes: &[String], dir: &Path) -> Result<Vec<PathBuf>> {
    let cases = table.strings("case")?;
    if cases.is_empty() {
        // No rows: every axis range would fold to (+∞, −∞).
        return Err(Error::invalid(format!(
            "study {study}: the table has a header and no rows; there is nothing to plot"
        )));
    }
    let mut written = Vec::new();
    for axis in axes {
        let column = table.frame.column(axis)?;
        // A numeric axis is plotted against its values, a text axis against its categories.
        let (x, ticks): (Vec<f64>, Vec<String>) = if column.dtype() == &DataType::String {
            let text = table.strings(axis)?;
            let mut names: Vec<String> = text.clone();
            names.sort();
            names.dedup();
            (
                text.iter()
                    .map(|t| names.iter().position(|n| n == t).unwrap_or(0) as f64)
                    .collect(),
                names,
            )
        } else {
            (table.f64s_dense(axis)?, Vec::new())
        };
        if x.iter().any(|v| !v.is_finite()) {
            return Err(Error::invalid(format!(
                "study {study}: column `{axis}` holds a value that is not a finite number; it cannot be an axis"
            )));
        }
        for (metric, label) in METRICS {
            let y = table.f64s(metric)?;
            let file = dir
                .join(format!("{study}-{}-{metric}.svg", axis.replace(['.', '+', ' ', '/'], "_")));
            draw_one(
                &file,
                &format!("{study} · {metric} against {axis}"),
                axis,
                label,
                &x,
                &ticks,
                &y,
                &cases,
            )?;
            written.push(file);
        }
    }
    if written.is_empty() {
        return Err(Error::invalid(format!(
            "study {study} varies no axis; there is nothing to plot"
        )));
    }
    Ok(written)
}

#[allow(clippy::too_many_arguments)]
fn draw_one(
    out: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    x: &[f64],
    ticks: &[String],
    y: &[Option<f64>],
    cases: &[String],
) -> Result<()> {
    let (x0, x1) =
        x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let pad = if x1 > x0 { 0.05 * (x1 - x0) } else { 0.5 };
    let ys: Vec<f64> = y.iter().flatten().copied().collect();
    let y1 = ys.iter().copied().fold(0.0, f64::max).max(1e-9) * 1.08;
    let root = SVGBackend::new(out, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 18))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x0 - pad..x1 + pad, 0.0..y1)
        .map_err(plot_err)?;
    let tick_text = |v: &f64| {
        if ticks.is_empty() {
            format!("{}", (v * 1e6).round() / 1e6)
        } else {
            ticks
                .get(v.round() as usize)
                .filter(|_| (v - v.round()).abs() < 1e-9)
                .cloned()
                .unwrap_or_default()
        }
    };
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_label_formatter(&tick_text)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(plot_err)?;
    let mut names: Vec<&String> = cases.iter().collect();
    names.sort();
    names.dedup();
    for (k, case) in names.iter().enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        let points: Vec<(f64, f64)> = (0..x.len())
            .filter(|&i| &&cases[i] == case)
            .filter_map(|i| y[i].map(|v| (x[i], v)))
            .collect();
        let mut by_x: BTreeMap<u64, (f64, f64, usize)> = BTreeMap::new();
        for &(a, b) in &points {
            let e = by_x.entry(a.to_bits()).or_insert((a, 0.0, 0));
            e.1 += b;
            e.2 += 1;
        }
        let mut means: Vec<(f64, f64)> =
            by_x.values().map(|&(a, s, n)| (a, s / n as f64)).collect();
        means.sort_by(|p, q| p.0.total_cmp(&q.0));
        chart
            .draw_series(LineSeries::new(means, colour.stroke_width(2)))
            .map_err(plot_err)?
            .label(case.as_str())
            .legend(move |(a, b)| {
                PathElement::new(vec![(a, b), (a + 20, b)], colour.stroke_width(2))
            });
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 3, colour.mix(0.6).filled())))
            .map_err(plot_err)?;
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    root.present().map_err(plot_err)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A study table with a header and no rows is refused at once instead of folding its axis
    /// range to (+∞, −∞) and spinning.
    #[test]
    fn an_empty_study_table_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("empty.csv");
        std::fs::write(
            &path,
            "# a study table\ncase,speed,converged_fraction,mean_time_s,settled_fraction,median_final_error\n",
        )
        .unwrap();
        let table = crate::io::data::read_study_table(&path).unwrap();
        let err = draw_all(&table, "s", &["speed".to_string()], dir.path()).unwrap_err();
        assert!(err.to_string().contains("no rows"), "{err}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "nothing drawn");
    }
}
