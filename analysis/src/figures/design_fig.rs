//! Figures of the experiment-design study, drawn from `design.csv`, `design-schedules.csv`
//! and the maps under the designed schedules: the bound against record length per input, the
//! schedules with the drifter's path, and the paper's law's convergence map.

use std::path::Path;

use plotters::prelude::*;

use super::common::{draw_legend, plot_err, FONT};
use super::FigureSpec;
use crate::error::{Error, Result};
use crate::io::data::read_table;

/// The first four colours of the figures' palette, cycled through by panel entry.
const PALETTE: [RGBColor; 4] = [
    super::common::PALETTE[0],
    super::common::PALETTE[1],
    super::common::PALETTE[2],
    super::common::PALETTE[3],
];

/// `figures/design-bound.svg`: `√tr CRLB` at the designed record lengths, one panel per flow
/// and sensor, one line per input.
pub fn draw_bound(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    let t = read_table(&data.join(&spec.inputs[0]))?;
    let (flow, sensor, input, est) =
        (t.strings("flow")?, t.strings("sensor")?, t.strings("input")?, t.strings("estimator")?);
    let h = t.f64s_dense("horizon_s")?;
    let b = t.f64s("sqrt_trace_crlb")?;
    let root = SVGBackend::new(out, (1200, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (head, body) = root.split_vertically(50);
    head.draw(&Text::new(
        "Cramér–Rao bound under the paper's inputs and the designed schedules (A-optimal, ±45° rudders)",
        (20, 12),
        (FONT, 20).into_font().style(FontStyle::Bold),
    ))
    .map_err(plot_err)?;
    let panels = body.split_evenly((2, 2));
    let mut inputs: Vec<String> = Vec::new();
    for i in (0..input.len()).filter(|&i| est[i] == "crlb") {
        if !inputs.contains(&input[i]) {
            inputs.push(input[i].clone());
        }
    }
    let mut k = 0;
    for f in ["parabolic", "uniform"] {
        let mut sensors: Vec<String> = Vec::new();
        for i in (0..sensor.len()).filter(|&i| flow[i] == f) {
            if !sensors.contains(&sensor[i]) {
                sensors.push(sensor[i].clone());
            }
        }
        for s in &sensors {
            let area =
                panels.get(k).ok_or_else(|| Error::invalid("more than four design panels"))?;
            k += 1;
            let series = |name: &str| -> Vec<(f64, f64)> {
                (0..h.len())
                    .filter(|&i| {
                        flow[i] == f && &sensor[i] == s && input[i] == name && est[i] == "crlb"
                    })
                    .filter_map(|i| b[i].map(|v| (h[i], v)))
                    .collect()
            };
            let all: Vec<f64> = inputs.iter().flat_map(|n| series(n)).map(|p| p.1).collect();
            let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = all.iter().copied().fold(0.0, f64::max);
            let (lo, hi) = if lo.is_finite() && hi > 0.0 {
                (10f64.powf(lo.log10().floor()), 10f64.powf(hi.log10().ceil()))
            } else {
                (1e-4, 1.0)
            };
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{f} flow · {s}"), (FONT, 16))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..65.0, (lo..hi).log_scale())
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .x_desc("record length T (s)")
                .y_desc("√tr CRLB on Θ (1/m)")
                .y_label_formatter(&|v| format!("{v:.0e}"))
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 13))
                .draw()
                .map_err(plot_err)?;
            for (j, name) in inputs.iter().enumerate() {
                let c = PALETTE[j % PALETTE.len()];
                let pts = series(name);
                chart
                    .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                    .map_err(plot_err)?
                    .label(match name.as_str() {
                        "eq26" => "paper, constant (eq 26)".to_string(),
                        "eq28" => "paper, sinusoidal (eq 28)".to_string(),
                        other => format!("designed: {other}"),
                    })
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                    });
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
                    .map_err(plot_err)?;
            }
            draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
    }
    root.present().map_err(plot_err)
}

/// `figures/design-schedule-FLOW.svg`: the rudder angles against time and the drifter's path,
/// under the paper's eq (28) and the best designed schedule (full sensor, 30 s).
pub fn draw_schedule(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    let flow_id = spec.id.trim_start_matches("design-schedule-").to_string();
    let t = read_table(&data.join(&spec.inputs[0]))?;
    let (flow, input) = (t.strings("flow")?, t.strings("input")?);
    let (ts, p1, p2) = (t.f64s_dense("t_s")?, t.f64s_dense("phi1_rad")?, t.f64s_dense("phi2_rad")?);
    let (x, y) = (t.f64s_dense("x_m")?, t.f64s_dense("y_m")?);
    let mut inputs: Vec<String> = Vec::new();
    for i in (0..input.len()).filter(|&i| flow[i] == flow_id) {
        if !inputs.contains(&input[i]) {
            inputs.push(input[i].clone());
        }
    }
    let root = SVGBackend::new(out, (1200, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (head, body) = root.split_vertically(50);
    head.draw(&Text::new(
        format!("{flow_id} flow: the paper's sinusoid (eq 28) and the designed schedule (full sensor, 30 s)"),
        (20, 12),
        (FONT, 20).into_font().style(FontStyle::Bold),
    ))
    .map_err(plot_err)?;
    let (left, right) = body.split_horizontally(700);
    let rows = |name: &str| -> Vec<usize> {
        (0..ts.len()).filter(|&i| flow[i] == flow_id && input[i] == name).collect()
    };
    let all_phi: Vec<f64> = p1.iter().chain(&p2).copied().collect();
    let lo = all_phi.iter().copied().fold(f64::INFINITY, f64::min) - 0.05;
    let hi = all_phi.iter().copied().fold(f64::NEG_INFINITY, f64::max) + 0.05;
    let mut chart = ChartBuilder::on(&left)
        .caption("rudder angles", (FONT, 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..30.0, lo..hi)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("time t (s)")
        .y_desc("rudder angle φᵢ (rad)")
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .draw()
        .map_err(plot_err)?;
    for (j, name) in inputs.iter().enumerate() {
        let c = PALETTE[(2 * j) % PALETTE.len()];
        let d = PALETTE[(2 * j + 1) % PALETTE.len()];
        let r = rows(name);
        chart
            .draw_series(LineSeries::new(r.iter().map(|&i| (ts[i], p1[i])), c.stroke_width(2)))
            .map_err(plot_err)?
            .label(format!("{name}: φ₁"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(r.iter().map(|&i| (ts[i], p2[i])), d.stroke_width(2)))
            .map_err(plot_err)?
            .label(format!("{name}: φ₂"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], d.stroke_width(2)));
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    let sel: Vec<usize> = (0..ts.len()).filter(|&i| flow[i] == flow_id).collect();
    let (xl, xh) = sel
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &i| (a.min(x[i]), b.max(x[i])));
    let (yl, yh) = sel
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &i| (a.min(y[i]), b.max(y[i])));
    let pad = |a: f64, b: f64| 0.05 * (b - a).max(0.1);
    let mut path = ChartBuilder::on(&right)
        .caption("drifter path", (FONT, 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(xl - pad(xl, xh)..xh + pad(xl, xh), yl - pad(yl, yh)..yh + pad(yl, yh))
        .map_err(plot_err)?;
    path.configure_mesh()
        .x_desc("across the river x (m)")
        .y_desc("along the river y (m)")
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .draw()
        .map_err(plot_err)?;
    for (j, name) in inputs.iter().enumerate() {
        let c = PALETTE[(2 * j) % PALETTE.len()];
        path.draw_series(LineSeries::new(
            rows(name).iter().map(|&i| (x[i], y[i])),
            c.stroke_width(2),
        ))
        .map_err(plot_err)?
        .label(name.clone())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    draw_legend(&mut path, SeriesLabelPosition::UpperLeft)?;
    root.present().map_err(plot_err)
}

/// `figures/design-map-FLOW.svg`: the paper's law's convergence map under the designed schedule.
pub fn draw_map(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    let t = read_table(&data.join(&spec.inputs[0]))?;
    let flow = spec.id.trim_start_matches("design-map-");
    super::convergence_map::draw_table(
        &t,
        &format!("paper's law under the designed schedule · {flow} flow"),
        out,
        false,
    )
}
