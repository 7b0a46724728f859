//! The steering study's figures, drawn from its runs (nothing is integrated here):
//! `figures/control-envelope.svg` (the reachable set against time, per flow, by re-plan cadence)
//! and `figures/control-lanes.svg` (one lane change by every controller and Θ source: lateral
//! position against time, the paths in the river, and `Θ̂(t)` of the adaptive loop).

use std::path::Path;

use plotters::prelude::*;

use super::common::{
    draw_legend, plot_err, BLUE, CYAN, FONT, GREEN, OLIVE, ORANGE, PALETTE, PURPLE, RED,
};
use crate::error::Result;
use crate::studies::steering::{
    ControllerKind, Source, SteeringStudy, Task, Trace, FLOWS, LANE_TOLERANCE_M,
};

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// `figures/control-envelope.svg`.
pub fn draw_envelope(study: &SteeringStudy, out: &Path) -> Result<()> {
    super::register_fonts();
    let root = SVGBackend::new(out, (1200, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (head, body) = root.split_vertically(40);
    head.draw(&Text::new(
        "The reachable set across the stream from the centreline: x(T) − x₀ by feedback (Θ* known, no noise), by re-plan cadence, and refined open loop",
        (20, 10),
        (FONT, 16).into_font().style(FontStyle::Bold),
    ))
    .map_err(plot_err)?;
    let panels = body.split_evenly((1, 2));
    let t_end = study.size.horizons_s.iter().copied().fold(0.0, f64::max);
    let m = study
        .envelope
        .iter()
        .filter(|e| e.x0_m == 0.0)
        .flat_map(|e| e.displacement_m.iter().map(|v| v.abs()))
        .fold(0.1f64, f64::max)
        * 1.05;
    for ((flow, _), area) in FLOWS.iter().zip(panels.iter()) {
        let mut c = ChartBuilder::on(area)
            .caption(format!("{flow} flow"), (FONT, 15))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, -m..m)
            .map_err(plot_err)?;
        c.configure_mesh()
            .x_desc("T (s)")
            .y_desc("x(T) − x₀ (m)")
            .label_style((FONT, 12))
            .axis_desc_style((FONT, 13))
            .draw()
            .map_err(plot_err)?;
        if let Some(h) = crate::studies::steering::half_width_m(flow) {
            for bank in [h, -h] {
                c.draw_series(DashedLineSeries::new(
                    [(0.0, bank), (t_end, bank)],
                    6,
                    4,
                    BLACK.stroke_width(1),
                ))
                .map_err(plot_err)?;
            }
            c.draw_series(std::iter::once(Text::new(
                "banks (dashed): outside them the water is still",
                (0.02 * t_end, h - 0.06 * m),
                (FONT, 12),
            )))
            .map_err(plot_err)?;
        }
        // Every cadence with the controller's iterations a plan (solid), then the effort runs
        // from the centreline to the comparison horizon (dashed).
        let its = study.mpc.max_iterations;
        let effort = study.size.effort_iterations;
        let runs = study
            .size
            .cadences_s
            .iter()
            .map(|&c| (c, its))
            .chain(study.size.effort_cadences_s.iter().map(|&c| (c, effort)));
        for (i, (cadence, iterations)) in runs.enumerate() {
            let colour = PALETTE[i % PALETTE.len()];
            let dashed = iterations != its;
            for direction in [1.0, -1.0] {
                let Some(e) = study.envelope.iter().find(|e| {
                    e.flow == *flow
                        && e.x0_m == 0.0
                        && e.direction == direction
                        && e.cadence_s == cadence
                        && e.iterations == iterations
                }) else {
                    continue;
                };
                let points = e.displacement_m.iter().enumerate().map(|(k, v)| (k as f64, *v));
                let style = colour.stroke_width(2);
                let s = if dashed {
                    c.draw_series(DashedLineSeries::new(points, 5, 3, style))
                } else {
                    c.draw_series(LineSeries::new(points, style))
                }
                .map_err(plot_err)?;
                if direction > 0.0 {
                    let label = if dashed {
                        format!("every {cadence} s, {iterations} iterations a plan (dashed)")
                    } else {
                        format!("re-plan every {cadence} s")
                    };
                    s.label(label).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                    });
                }
            }
        }
        // The open-loop refinements at the comparison horizon.
        let t = study.size.open_loop_horizon_s;
        let points: Vec<(f64, f64)> =
            study.refined.iter().filter(|r| r.flow == *flow).map(|r| (t, r.truth_m)).collect();
        if !points.is_empty() {
            c.draw_series(points.iter().map(|&p| Cross::new(p, 6, BLACK.stroke_width(2))))
                .map_err(plot_err)?
                .label("open-loop refinements (crosses)")
                .legend(|(x, y)| Cross::new((x + 9, y), 5, BLACK.stroke_width(2)));
        }
        draw_legend(&mut c, SeriesLabelPosition::UpperLeft)?;
    }
    root.present().map_err(plot_err)
}

fn style(controller: ControllerKind, source: Source) -> (RGBColor, &'static str) {
    let colour = match source {
        Source::Oracle => BLUE,
        Source::Fixed => RED,
        Source::Adaptive => GREEN,
        Source::Cautious => PURPLE,
        Source::CautiousOracle => PALETTE[5],
    };
    let colour = if controller == ControllerKind::Rule {
        match source {
            Source::Oracle => CYAN,
            Source::Fixed => ORANGE,
            Source::Adaptive | Source::Cautious | Source::CautiousOracle => OLIVE,
        }
    } else {
        colour
    };
    (colour, source.name())
}

/// `figures/control-lanes.svg`.
pub fn draw_lanes(study: &SteeringStudy, out: &Path) -> Result<()> {
    super::register_fonts();
    let root = SVGBackend::new(out, (1200, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let task = study.figure_task;
    let (head, body) = root.split_vertically(40);
    head.draw(&Text::new(
        format!(
            "Lane change {} m in the parabolic flow, first seed at the default noise: MPC and rule with Θ known, fixed or estimated",
            task.name()
        ),
        (20, 10),
        (FONT, 16).into_font().style(FontStyle::Bold),
    ))
    .map_err(plot_err)?;
    let (top, bottom) = body.split_vertically(430);
    let (a, b) = top.split_horizontally(760);
    lateral_panel(&study.traces, task, study.size.horizon_s, &a)?;
    path_panel(&study.traces, &b)?;
    let adaptive = study
        .traces
        .iter()
        .find(|t| t.controller == ControllerKind::Mpc && t.source == Source::Adaptive);
    if let Some(trace) = adaptive {
        theta_panel(trace, study.size.horizon_s, "the adaptive MPC's loop", &bottom)?;
    }
    root.present().map_err(plot_err)
}

/// The figure of one `drifter control` run: lateral position, path, and `Θ̂(t)`.
pub fn draw_run(trace: &Trace, task: Task, title: &str, out: &Path) -> Result<()> {
    super::register_fonts();
    let root = SVGBackend::new(out, (1200, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (head, body) = root.split_vertically(40);
    head.draw(&Text::new(
        title.to_string(),
        (20, 10),
        (FONT, 16).into_font().style(FontStyle::Bold),
    ))
    .map_err(plot_err)?;
    let horizon = trace.run.t.last().copied().unwrap_or(1.0);
    let (top, bottom) = body.split_vertically(430);
    let (a, b) = top.split_horizontally(760);
    let traces = std::slice::from_ref(trace);
    lateral_panel(traces, task, horizon, &a)?;
    path_panel(traces, &b)?;
    theta_panel(trace, horizon, "the loop", &bottom)?;
    root.present().map_err(plot_err)
}

fn lateral_panel(traces: &[Trace], task: Task, t_end: f64, area: &Area) -> Result<()> {
    let lo = task.x0_m.min(task.target_m) - 0.4;
    let hi = task.x0_m.max(task.target_m) + 0.4;
    let mut c = ChartBuilder::on(area)
        .caption("true cross-stream position (lane ± 0.1 m shaded)", (FONT, 15))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, lo..hi)
        .map_err(plot_err)?;
    c.configure_mesh()
        .x_desc("time (s)")
        .y_desc("x, across the river (m)")
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .draw()
        .map_err(plot_err)?;
    c.draw_series(std::iter::once(Rectangle::new(
        [(0.0, task.target_m - LANE_TOLERANCE_M), (t_end, task.target_m + LANE_TOLERANCE_M)],
        PURPLE.mix(0.12).filled(),
    )))
    .map_err(plot_err)?;
    for trace in traces {
        let (colour, name) = style(trace.controller, trace.source);
        let dash = trace.controller == ControllerKind::Rule;
        let points: Vec<(f64, f64)> =
            trace.run.t.iter().zip(&trace.run.truth).map(|(t, x)| (*t, x[0])).collect();
        let width = if dash { 1 } else { 2 };
        c.draw_series(LineSeries::new(points, colour.stroke_width(width)))
            .map_err(plot_err)?
            .label(format!("{} {name}", trace.controller.name()))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(width))
            });
    }
    draw_legend(&mut c, SeriesLabelPosition::LowerRight)?;
    Ok(())
}

fn path_panel(traces: &[Trace], area: &Area) -> Result<()> {
    let y_end = traces.iter().flat_map(|t| t.run.truth.iter().map(|x| x[1])).fold(1.0f64, f64::max);
    let mut c = ChartBuilder::on(area)
        .caption("paths in the river (banks at ±2 m)", (FONT, 15))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(-2.0..2.0, 0.0..y_end * 1.02)
        .map_err(plot_err)?;
    c.configure_mesh()
        .x_desc("x, across the river (m)")
        .y_desc("y, downstream (m)")
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .draw()
        .map_err(plot_err)?;
    for trace in traces {
        let (colour, _) = style(trace.controller, trace.source);
        let width = if trace.controller == ControllerKind::Rule { 1 } else { 2 };
        c.draw_series(LineSeries::new(
            trace.run.truth.iter().map(|x| (x[0], x[1])),
            colour.stroke_width(width),
        ))
        .map_err(plot_err)?;
    }
    Ok(())
}

fn theta_panel(trace: &Trace, t_end: f64, whose: &str, area: &Area) -> Result<()> {
    let r = &trace.run;
    let star = trace.theta_star;
    let panels = area.split_evenly((1, 2));
    for (i, panel) in panels.iter().enumerate() {
        let value = |k: usize| if i == 0 { r.theta[k].x } else { r.theta[k].y };
        let sd = |k: usize| r.covariance[k][(i, i)].max(0.0).sqrt();
        let truth = if i == 0 { star.x } else { star.y };
        let (lo, hi) = (0..r.t.len()).fold((truth, truth), |(a, b), k| {
            (a.min(value(k) - 2.0 * sd(k)), b.max(value(k) + 2.0 * sd(k)))
        });
        let pad = 0.05 * (hi - lo).max(1e-6);
        let mut c = ChartBuilder::on(panel)
            .caption(format!("β{} of {whose}, ±1.96 σ", i + 1), (FONT, 15))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
            .map_err(plot_err)?;
        c.configure_mesh()
            .x_desc("time (s)")
            .y_desc(format!("β{} (1/m)", i + 1))
            .label_style((FONT, 12))
            .axis_desc_style((FONT, 13))
            .draw()
            .map_err(plot_err)?;
        let band: Vec<(f64, f64)> = (0..r.t.len())
            .map(|k| (r.t[k], value(k) + 1.96 * sd(k)))
            .chain((0..r.t.len()).rev().map(|k| (r.t[k], value(k) - 1.96 * sd(k))))
            .collect();
        c.draw_series(std::iter::once(Polygon::new(band, GREEN.mix(0.2).filled())))
            .map_err(plot_err)?;
        c.draw_series(LineSeries::new(
            (0..r.t.len()).map(|k| (r.t[k], value(k))),
            GREEN.stroke_width(2),
        ))
        .map_err(plot_err)?
        .label("Θ̂(t)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], GREEN.stroke_width(2)));
        c.draw_series(LineSeries::new([(0.0, truth), (t_end, truth)], BLACK.stroke_width(1)))
            .map_err(plot_err)?
            .label("Θ*")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(1)));
        draw_legend(&mut c, SeriesLabelPosition::UpperRight)?;
    }
    Ok(())
}
