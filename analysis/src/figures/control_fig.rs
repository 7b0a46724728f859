//! `figures/control-modes-<flow>.svg`: per cross-stream start, the motion mode of every pair of
//! constant rudder angles and the cross-stream displacement it produces in 180 s. Drawn from the
//! control study's responses; nothing is integrated here.

use std::path::Path;

use drifter::control::modes::Mode;
use plotters::prelude::*;

use super::common::{colour_bar_range, draw_cells, plot_err, viridis, BLUE, FONT, GREEN, ORANGE};
use crate::error::Result;
use crate::studies::control::{starts, ControlStudy};

fn mode_colour(m: Mode) -> RGBColor {
    match m {
        Mode::Rotational => ORANGE,
        Mode::Oscillatory => BLUE,
        Mode::Stable => GREEN,
    }
}

/// Draws the map of `flow` to `out`.
pub fn draw(study: &ControlStudy, flow: &str, out: &Path) -> Result<()> {
    super::register_fonts();
    let starts = starts(flow);
    let n = study.points;
    let height = 60 + 380 * starts.len() as u32;
    let root = SVGBackend::new(out, (1280, height)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (title, body) = root.split_vertically(60);
    title
        .titled(
            &format!(
                "{flow} flow: motion modes and cross-stream displacement under constant rudder angles ({n} × {n}, {:.0} s from rest)",
                study.rules.horizon_s
            ),
            (FONT, 18),
        )
        .map_err(plot_err)?;
    let cells_of = |x0: f64| {
        let mut grid = vec![None; n * n];
        for (k, c) in study.cells.iter().filter(|c| c.flow == flow && c.x0_m == x0).enumerate() {
            grid[k] = Some(*c);
        }
        grid
    };
    let all: Vec<f64> =
        study.cells.iter().filter(|c| c.flow == flow).map(|c| c.response.lateral_m).collect();
    let m = all.iter().fold(1e-6f64, |a, v| a.max(v.abs()));
    let rows = body.split_evenly((starts.len(), 1));
    for (row, &x0) in rows.iter().zip(starts) {
        let grid = cells_of(x0);
        let (left, rest) = row.split_horizontally(520);
        let (mid, bar) = rest.split_horizontally(640);
        let limits = grid.iter().flatten().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), c| {
            (l.min(c.angles[0]), h.max(c.angles[0]))
        });
        for (area, lateral) in [(&left, false), (&mid, true)] {
            let mut chart = ChartBuilder::on(area)
                .caption(
                    if lateral {
                        format!("x(T) − x₀ from x₀ = {x0} m")
                    } else {
                        format!("mode from x₀ = {x0} m (orange rotational, blue oscillatory, green stable)")
                    },
                    (FONT, 14),
                )
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(limits.0..limits.1, limits.0..limits.1)
                .map_err(plot_err)?;
            chart
                .configure_mesh()
                .x_desc("φ₁ (rad)")
                .y_desc("φ₂ (rad)")
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 13))
                .draw()
                .map_err(plot_err)?;
            draw_cells(&mut chart, limits, limits, (n, n), |ix, iy, _, _| {
                // Cells are stored φ₁-major: index i·n + j for φ₁ = i, φ₂ = j.
                match grid[ix * n + iy] {
                    Some(c) if lateral => viridis(0.5 + 0.5 * c.response.lateral_m / m),
                    Some(c) => mode_colour(c.response.mode),
                    None => WHITE,
                }
            })?;
        }
        colour_bar_range(&bar, (-m, m), "x(T) − x₀ (m)")?;
    }
    root.present().map_err(plot_err)?;
    Ok(())
}
