//! Fig 2: longitudinal flow speed against lateral position, parabolic and uniform.

use std::path::Path;

use plotters::prelude::*;

use super::common::{draw_legend, plot_err, FONT};
use super::FigureSpec;
use crate::error::{Error, Result};
use crate::io::data::read_table;

/// Draws the two flow profiles.
pub fn draw(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    let t = read_table(&data.join(&spec.inputs[0]))?;
    let x = t.f64s_dense("lateral_position_m")?;
    let para = t.f64s_dense("parabolic_speed_m_s")?;
    let uni = t.f64s_dense("uniform_speed_m_s")?;
    let (x0, x1) = (x[0], x[x.len() - 1]);
    let width = match t.scenario.flow {
        drifter::flow::FlowConfig::Parabolic(f) => f.width_m,
        _ => {
            return Err(Error::invalid(
                "the flow-profile table should come from a parabolic scenario",
            ))
        }
    };
    let peak = para.iter().copied().fold(0.0, f64::max);
    let uniform = uni.iter().copied().fold(0.0, f64::max);
    let top = para.iter().chain(&uni).copied().fold(0.0, f64::max) * 1.15;
    let root = SVGBackend::new(out, (760, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption("Fig 2 · river flow profiles", (FONT, 20).into_font().style(FontStyle::Bold))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, 0.0..top)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("lateral position p⁰,₁ relative to the centreline (m)")
        .y_desc("longitudinal flow speed (m/s)")
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(plot_err)?;
    chart
        .draw_series(LineSeries::new(
            x.iter().copied().zip(para.iter().copied()),
            BLUE.stroke_width(3),
        ))
        .map_err(plot_err)?
        .label(format!("parabolic (peak {peak:.2} m/s, {width} m wide; still beyond the banks)"))
        .legend(|(a, b)| PathElement::new(vec![(a, b), (a + 20, b)], BLUE.stroke_width(3)));
    chart
        .draw_series(DashedLineSeries::new(
            x.iter().copied().zip(uni.iter().copied()),
            8,
            6,
            BLACK.stroke_width(2),
        ))
        .map_err(plot_err)?
        .label(format!("uniform ({uniform:.2} m/s)"))
        .legend(|(a, b)| {
            EmptyElement::at((a, b))
                + PathElement::new(vec![(0, 0), (8, 0)], BLACK.stroke_width(2))
                + PathElement::new(vec![(12, 0), (20, 0)], BLACK.stroke_width(2))
        });
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    root.present().map_err(plot_err)
}
