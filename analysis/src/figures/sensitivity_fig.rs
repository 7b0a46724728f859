//! Reproduction study: mean convergence time and converged fraction against rudder spacing,
//! per case, for each placement and both sign conventions.

use std::path::Path;

use drifter::scenario::{Case, Scenario};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::common::{case_title, plot_err, FONT};
use super::FigureSpec;
use crate::error::Result;
use crate::io::data::read_table;
use crate::studies::summary::paper_mean_s;

const PLACEMENT_COLOURS: [RGBColor; 4] =
    [super::common::BLUE, super::common::ORANGE, super::common::GREEN, super::common::PURPLE];

/// Placement `k`'s marker at `(x, y)`: circle, triangle, cross and square in turn.
fn marker(
    area: &DrawingArea<SVGBackend<'_>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    k: usize,
    (x, y): (f64, f64),
    colour: RGBColor,
) -> Result<()> {
    match k % 4 {
        0 => area.draw(&Circle::new((x, y), 3, colour.filled())),
        1 => area.draw(&TriangleMarker::new((x, y), 5, colour.filled())),
        2 => area.draw(&Cross::new((x, y), 4, colour.stroke_width(2))),
        _ => area.draw(
            &(EmptyElement::at((x, y)) + Rectangle::new([(-3, -3), (3, 3)], colour.filled())),
        ),
    }
    .map_err(plot_err)
}

/// Draws the 2 × 4 panel (rows: mean, converged fraction; columns: cases).
pub fn draw(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    let t = read_table(&data.join(&spec.inputs[0]))?;
    let conv = t.strings("convention")?;
    let place = t.strings("placement")?;
    let case = t.strings("case")?;
    let spacing = t.f64s_dense("spacing_m")?;
    let frac = t.f64s_dense("converged_fraction")?;
    let mean = t.f64s("mean_s")?;
    let mut placements: Vec<String> = place.clone();
    placements.dedup();
    placements.sort();
    placements.dedup();
    let (s0, s1) = spacing.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    let tmax = mean.iter().flatten().copied().fold(0.0, f64::max) * 1.1;

    let root = SVGBackend::new(out, (1600, 820)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (title, body) = root.split_vertically(70);
    let preset_spacing = {
        let p = Scenario::paper(Case::ParabolicConstant);
        (p.rudders[1].centre() - p.rudders[0].centre()).norm()
    };
    header(&title, &placements, preset_spacing)?;
    let areas = body.split_evenly((2, 4));
    for (ci, c) in Case::ALL.iter().enumerate() {
        for row in 0..2 {
            let area = &areas[row * 4 + ci];
            let (ylo, yhi, ydesc) = if row == 0 {
                (0.0, tmax.max(1.0), "mean convergence time (s)")
            } else {
                (0.0, 1.05, "converged fraction")
            };
            let mut chart = ChartBuilder::on(area)
                .caption(case_title(*c), (FONT, 14))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(55)
                .build_cartesian_2d(s0..s1, ylo..yhi)
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .x_desc("rudder spacing (m)")
                .y_desc(ydesc)
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 13))
                .draw()
                .map_err(plot_err)?;
            // The preset's spacing, and the paper's reported means where it gives one.
            let dotted = BLACK.mix(0.6).stroke_width(1);
            chart
                .draw_series(DashedLineSeries::new(
                    [(preset_spacing, ylo), (preset_spacing, yhi)],
                    2,
                    3,
                    dotted,
                ))
                .map_err(plot_err)?;
            if let (0, Some(m)) = (row, paper_mean_s(*c)) {
                let grey = RGBColor(0x80, 0x80, 0x80).stroke_width(2);
                chart
                    .draw_series(DashedLineSeries::new([(s0, m), (s1, m)], 8, 5, grey))
                    .map_err(plot_err)?;
            }
            // Later placements first, with wider lines, so that coinciding curves stay visible.
            for (k, p) in placements.iter().enumerate().rev() {
                for convention in ["rigid-body", "as-printed"] {
                    let pts: Vec<(f64, f64)> = (0..spacing.len())
                        .filter(|&i| case[i] == c.name() && place[i] == *p && conv[i] == convention)
                        .filter_map(|i| {
                            let y = if row == 0 { mean[i]? } else { frac[i] };
                            Some((spacing[i], y))
                        })
                        .collect();
                    let colour = PLACEMENT_COLOURS[k % 4];
                    let width = 2 + 2 * (k as u32 % 2);
                    if convention == "rigid-body" {
                        chart
                            .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(width)))
                            .map_err(plot_err)?;
                    } else {
                        chart
                            .draw_series(DashedLineSeries::new(
                                pts.clone(),
                                6,
                                4,
                                colour.stroke_width(width),
                            ))
                            .map_err(plot_err)?;
                    }
                    // A marker shape per placement, too.
                    for &(x, y) in &pts {
                        marker(chart.plotting_area(), k, (x, y), colour)?;
                    }
                }
            }
        }
    }
    root.present().map_err(plot_err)
}

/// The title and the legend in the header: colour = placement, line style = convention, and
/// the reference lines.
fn header(
    title: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    placements: &[String],
    preset_spacing: f64,
) -> Result<()> {
    title
        .draw(&Text::new(
            "Reproduction study · sensitivity to rudder spacing, placement and the sign of J",
            (20, 8),
            (FONT, 20).into_font().style(FontStyle::Bold),
        ))
        .map_err(plot_err)?;
    // Legend in the header: colour = placement, line style = convention.
    let mut x = 20;
    for (k, p) in placements.iter().enumerate() {
        let c = PLACEMENT_COLOURS[k % 4];
        title
            .draw(&PathElement::new(vec![(x, 48), (x + 24, 48)], c.stroke_width(3)))
            .map_err(plot_err)?;
        title.draw(&Text::new(p.clone(), (x + 30, 41), (FONT, 14))).map_err(plot_err)?;
        x += 60 + 9 * p.len() as i32;
    }
    // Line style = convention, drawn as the series draw them.
    let grey = BLACK.stroke_width(2);
    title.draw(&PathElement::new(vec![(x + 20, 48), (x + 44, 48)], grey)).map_err(plot_err)?;
    title.draw(&Text::new("rigid-body J", (x + 50, 41), (FONT, 14))).map_err(plot_err)?;
    for (a, b) in [(x + 150, x + 156), (x + 160, x + 166), (x + 170, x + 174)] {
        title.draw(&PathElement::new(vec![(a, 48), (b, 48)], grey)).map_err(plot_err)?;
    }
    title.draw(&Text::new("J as printed", (x + 180, 41), (FONT, 14))).map_err(plot_err)?;
    title
        .draw(&Text::new(
            format!(
                "dotted: the preset's {preset_spacing:.2}-m spacing; grey dashes: the paper's mean (Figs 3, 4)"
            ),
            (x + 290, 41),
            (FONT, 14),
        ))
        .map_err(plot_err)?;
    Ok(())
}
