//! The joint search (`results/repro-search/`): the Pareto front of the fit's residual against
//! claim 2's ratio among the members that fit, and the one-at-a-time sensitivity of claim 2.

use std::path::Path;

use plotters::prelude::*;

use super::common::{plot_err, FONT};
use super::FigureSpec;
use crate::error::{Error, Result};
use crate::io::data::read_table;
use crate::studies::reproduction::search_tables::pareto_front;

/// Claim 2's rule: the sinusoid's uniform-flow converged fraction at most this share of the
/// constant input's.
const CLAIM2_LIMIT: f64 = 0.7;

const RIGID: RGBColor = super::common::BLUE;
const PRINTED: RGBColor = super::common::ORANGE;

/// The axes' upper ends: 5 % (and a millisecond) beyond the largest finite residual, 10 %
/// beyond the largest finite claim-2 ratio or the claim's limit.
fn pareto_extent(pts: &[(f64, f64)]) -> (f64, f64) {
    let finite = |v: f64| v.is_finite();
    let xmax = pts.iter().map(|p| p.0).filter(|&x| finite(x)).fold(0.0, f64::max) * 1.05 + 1e-3;
    let ymax = pts.iter().map(|p| p.1).filter(|&y| finite(y)).fold(CLAIM2_LIMIT, f64::max) * 1.1;
    (xmax, ymax)
}

/// Residual against claim-2 ratio, one point per member within the tolerance, the front
/// joined, the preset marked and claim 2's limit drawn.
pub fn draw_pareto(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    let path = data.join(&spec.inputs[0]);
    let t = read_table(&path)?;
    let origin = t.strings("origin")?;
    let conv = t.strings("convention")?;
    let res = t.f64s("residual_s")?;
    let ratio = t.f64s("claim2_ratio")?;
    let pts: Vec<(f64, f64)> = (0..origin.len())
        .map(|i| (res[i].unwrap_or(f64::NAN), ratio[i].unwrap_or(f64::NAN)))
        .collect();
    let fits = t.bools("fits")?;
    let members: Vec<usize> = (0..pts.len()).filter(|&i| origin[i] != "paper preset").collect();
    if members.is_empty() {
        return Err(Error::data(&path, "no candidate member; nothing to draw"));
    }
    let fitting = members.iter().filter(|&&i| fits[i]).count();
    let sub: Vec<(f64, f64)> = members.iter().map(|&i| pts[i]).collect();
    let front: Vec<usize> = pareto_front(&sub).into_iter().map(|k| members[k]).collect();
    let (xmax, ymax) = pareto_extent(&pts);
    let root = SVGBackend::new(out, (900, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Joint search · {} candidates (0.5 s on 41²), {fitting} within 0.2 s on 101²: fit against claim 2",
                members.len()
            ),
            (FONT, 18),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..xmax, 0.0..ymax)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("residual against the paper's two means (s), 101 × 101 maps")
        .y_desc("claim 2: converged fraction, eq (28) / eq (26), uniform flow")
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .draw()
        .map_err(plot_err)?;
    chart
        .draw_series(DashedLineSeries::new(
            [(0.0, CLAIM2_LIMIT), (xmax, CLAIM2_LIMIT)],
            8,
            5,
            RGBColor(0x80, 0x80, 0x80).stroke_width(2),
        ))
        .map_err(plot_err)?
        .label(format!("claim 2 holds below {CLAIM2_LIMIT}"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(0x80, 0x80, 0x80)));
    // Filled: the fitting set (both means within 0.2 s); open: the other candidates.
    for (name, colour) in [("rigid-body", RIGID), ("as-printed", PRINTED)] {
        let of = |fit: bool| {
            members
                .iter()
                .filter(|&&i| conv[i] == name && fits[i] == fit)
                .filter(|&&i| pts[i].0.is_finite() && pts[i].1.is_finite())
                .copied()
                .collect::<Vec<usize>>()
        };
        chart
            .draw_series(of(true).into_iter().map(|i| Circle::new(pts[i], 4, colour.filled())))
            .map_err(plot_err)?
            .label(format!("fits (0.2 s), J {name}"))
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, colour.filled()));
        chart
            .draw_series(
                of(false).into_iter().map(|i| Circle::new(pts[i], 3, colour.stroke_width(1))),
            )
            .map_err(plot_err)?
            .label(format!("other candidate, J {name}"))
            .legend(move |(x, y)| Circle::new((x + 10, y), 3, colour.stroke_width(1)));
    }
    chart
        .draw_series(LineSeries::new(front.iter().map(|&i| pts[i]), BLACK.stroke_width(2)))
        .map_err(plot_err)?
        .label("Pareto front")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    if let Some(p) = (0..pts.len()).find(|&i| origin[i] == "paper preset") {
        if pts[p].0.is_finite() && pts[p].1.is_finite() {
            chart
                .draw_series([TriangleMarker::new(pts[p], 8, RED.filled())])
                .map_err(plot_err)?
                .label("paper preset")
                .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, RED.filled()));
        }
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.9))
        .label_font((FONT, 13))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(plot_err)?;
    root.present().map_err(plot_err)
}

/// One panel per dimension: claim 2's ratio as that dimension alone moves from the best
/// refined configuration.
pub fn draw_sensitivity(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    let path = data.join(&spec.inputs[0]);
    let t = read_table(&path)?;
    let dim = t.strings("dimension")?;
    let value = t.strings("value")?;
    let x = t.f64s_dense("x")?;
    let ratio = t.f64s("claim2_ratio")?;
    let mut dims: Vec<String> = Vec::new();
    for d in &dim {
        if !dims.contains(d) {
            dims.push(d.clone());
        }
    }
    if dims.is_empty() {
        return Err(Error::data(&path, "the sensitivity table has no rows"));
    }
    let ymax =
        ratio.iter().flatten().copied().filter(|y| y.is_finite()).fold(CLAIM2_LIMIT, f64::max)
            * 1.1;
    let root = SVGBackend::new(out, (1500, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (title, body) = root.split_vertically(50);
    title
        .draw(&Text::new(
            "Joint search · claim 2's ratio (uniform flow, eq (28) / eq (26)) as one choice moves from the best fit; dashes: the rule's 0.7",
            (20, 15),
            (FONT, 17).into_font().style(FontStyle::Bold),
        ))
        .map_err(plot_err)?;
    let cols = 3;
    let rows = dims.len().div_ceil(cols);
    let areas = body.split_evenly((rows, cols));
    for (k, d) in dims.iter().enumerate() {
        let idx: Vec<usize> = (0..dim.len()).filter(|&i| dim[i] == *d).collect();
        let numeric = idx.iter().all(|&i| value[i].parse::<f64>().is_ok());
        let (x0, x1) = idx
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &i| (a.min(x[i]), b.max(x[i])));
        let (x0, x1) = if numeric { (x0, x1.max(x0 + 1e-9)) } else { (x0 - 0.5, x1 + 0.5) };
        let labels: Vec<(f64, String)> = idx.iter().map(|&i| (x[i], value[i].clone())).collect();
        let mut chart = ChartBuilder::on(&areas[k])
            .caption(d.clone(), (FONT, 14))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(x0..x1, 0.0..ymax)
            .map_err(plot_err)?;
        let fmt = move |v: &f64| {
            if numeric {
                format!("{v:.2}")
            } else {
                labels
                    .iter()
                    .find(|(x, _)| (x - v).abs() < 1e-9)
                    .map(|l| l.1.clone())
                    .unwrap_or_default()
            }
        };
        let n_labels = if numeric { 6 } else { idx.len() };
        chart
            .configure_mesh()
            .x_labels(n_labels)
            .x_label_formatter(&fmt)
            .y_desc("claim-2 ratio")
            .label_style((FONT, 11))
            .axis_desc_style((FONT, 12))
            .draw()
            .map_err(plot_err)?;
        chart
            .draw_series(DashedLineSeries::new(
                [(x0, CLAIM2_LIMIT), (x1, CLAIM2_LIMIT)],
                6,
                4,
                RGBColor(0x80, 0x80, 0x80).stroke_width(2),
            ))
            .map_err(plot_err)?;
        let pts: Vec<(f64, f64)> = idx
            .iter()
            .filter_map(|&i| ratio[i].filter(|y| y.is_finite()).map(|y| (x[i], y)))
            .collect();
        if numeric {
            chart
                .draw_series(LineSeries::new(pts.clone(), RIGID.stroke_width(2)))
                .map_err(plot_err)?;
        }
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, RIGID.filled())))
            .map_err(plot_err)?;
    }
    root.present().map_err(plot_err)
}
