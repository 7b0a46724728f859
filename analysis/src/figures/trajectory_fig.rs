//! Extra: one run per case: path in the river, heading, speed against the water, and Θ(t).

use std::path::Path;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::common::{case_title, draw_legend, plot_err, FONT};
use super::FigureSpec;
use crate::error::{Error, Result};
use crate::io::data::read_table;

type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn build<'a, 'b>(
    area: &'a DrawingArea<SVGBackend<'b>, Shift>,
    cap: &str,
    x: (f64, f64),
    y: (f64, f64),
) -> Result<Chart<'a, 'b>> {
    ChartBuilder::on(area)
        .caption(cap, (FONT, 15))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(65)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(plot_err)
}

fn label(c: &mut Chart<'_, '_>, x: &str, y: &str) -> Result<()> {
    c.configure_mesh()
        .x_desc(x)
        .y_desc(y)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .draw()
        .map_err(plot_err)
}

fn range(v: &[f64]) -> (f64, f64) {
    let (a, b) =
        v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    let pad = if b > a { 0.05 * (b - a) } else { 0.5 };
    (a - pad, b + pad)
}

/// Panel (d): the estimates of `β₁`, `β₂` against their true values.
fn estimates_panel(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    time: &[f64],
    th: [&[f64]; 2],
    star: &drifter::plane::V2,
    tmax: f64,
) -> Result<()> {
    // (d) estimates against the true values.
    let all: Vec<f64> = th[0].iter().chain(th[1]).copied().chain([star.x, star.y]).collect();
    let mut c = build(area, "parameter estimates", (0.0, tmax), range(&all))?;
    label(&mut c, "time (s)", "estimate (1/m)")?;
    let red = super::common::RED;
    for (series, truth, colour, name) in [(th[0], star.x, BLUE, "β₁"), (th[1], star.y, red, "β₂")]
    {
        c.draw_series(LineSeries::new(
            time.iter().copied().zip(series.iter().copied()),
            colour.stroke_width(2),
        ))
        .map_err(plot_err)?
        .label(format!("estimate of {name}"))
        .legend(move |(a, b)| PathElement::new(vec![(a, b), (a + 20, b)], colour.stroke_width(2)));
        c.draw_series(DashedLineSeries::new(
            [(0.0, truth), (tmax, truth)],
            6,
            4,
            colour.stroke_width(1),
        ))
        .map_err(plot_err)?
        .label(format!("true {name} = {truth:.1}"))
        .legend(move |(a, b)| {
            EmptyElement::at((a, b))
                + PathElement::new(vec![(0, 0), (8, 0)], colour.stroke_width(1))
                + PathElement::new(vec![(12, 0), (20, 0)], colour.stroke_width(1))
        });
    }
    draw_legend(&mut c, SeriesLabelPosition::UpperRight)?;
    Ok(())
}

/// Draws the 2 × 2 panel for one case.
pub fn draw(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    let case = spec.case.ok_or_else(|| Error::invalid("trajectory figure without a case"))?;
    let t = read_table(&data.join(&spec.inputs[0]))?;
    let time = t.f64s_dense("t_s")?;
    let p1 = t.f64s_dense("p1_m")?;
    let p2 = t.f64s_dense("p2_m")?;
    let v1 = t.f64s_dense("v1_m_s")?;
    let v2 = t.f64s_dense("v2_m_s")?;
    let heading = t.f64s_dense("heading_rad")?;
    let flow = t.f64s_dense("flow_speed_m_s")?;
    let th1 = t.f64s_dense("theta1")?;
    let th2 = t.f64s_dense("theta2")?;
    let speed: Vec<f64> = v1.iter().zip(&v2).map(|(a, b)| a.hypot(*b)).collect();
    let star = t.scenario.theta_star();
    let theta0 = t.meta("theta0").unwrap_or("?");
    let outcome = t.meta("outcome").unwrap_or("?");
    let tmax = time[time.len() - 1];

    let root = SVGBackend::new(out, (1200, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (title, body) = root.split_vertically(60);
    title
        .draw(&Text::new(
            format!("One run · {}", case_title(case)),
            (20, 8),
            (FONT, 20).into_font().style(FontStyle::Bold),
        ))
        .map_err(plot_err)?;
    title
        .draw(&Text::new(
            format!("Θ0 = ({theta0}); {outcome}; {}", t.scenario.name),
            (20, 36),
            (FONT, 15),
        ))
        .map_err(plot_err)?;
    let areas = body.split_evenly((2, 2));
    // (a) path: lateral against longitudinal position.
    let mut c = build(&areas[0], "path of the centre of mass", range(&p1), range(&p2))?;
    label(&mut c, "lateral position p⁰,₁ (m)", "longitudinal position p⁰,₂ (m)")?;
    c.draw_series(LineSeries::new(
        p1.iter().copied().zip(p2.iter().copied()),
        BLUE.stroke_width(2),
    ))
    .map_err(plot_err)?;

    // (b) heading.
    let mut c = build(&areas[1], "heading", (0.0, tmax), range(&heading))?;
    label(&mut c, "time (s)", "heading θ (rad)")?;
    c.draw_series(LineSeries::new(
        time.iter().copied().zip(heading.iter().copied()),
        BLUE.stroke_width(2),
    ))
    .map_err(plot_err)?;

    // (c) speed against the flow speed at the centre of mass.
    let both: Vec<f64> = speed.iter().chain(&flow).copied().collect();
    let mut c = build(
        &areas[2],
        "speed over ground and flow speed at the drifter",
        (0.0, tmax),
        range(&both),
    )?;
    label(&mut c, "time (s)", "speed (m/s)")?;
    c.draw_series(LineSeries::new(
        time.iter().copied().zip(speed.iter().copied()),
        BLUE.stroke_width(2),
    ))
    .map_err(plot_err)?
    .label("drifter ‖ṗ‖")
    .legend(|(a, b)| PathElement::new(vec![(a, b), (a + 20, b)], BLUE.stroke_width(2)));
    c.draw_series(DashedLineSeries::new(
        time.iter().copied().zip(flow.iter().copied()),
        8,
        5,
        BLACK.stroke_width(2),
    ))
    .map_err(plot_err)?
    .label("water at p⁰")
    .legend(|(a, b)| {
        EmptyElement::at((a, b))
            + PathElement::new(vec![(0, 0), (8, 0)], BLACK.stroke_width(2))
            + PathElement::new(vec![(12, 0), (20, 0)], BLACK.stroke_width(2))
    });
    draw_legend(&mut c, SeriesLabelPosition::LowerRight)?;

    estimates_panel(&areas[3], &time, [&th1, &th2], &star, tmax)?;
    root.present().map_err(plot_err)
}
