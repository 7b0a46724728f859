//! Figs 3–6: convergence time of eq (27) over the initial estimates of eqs (22)–(23).

use std::path::Path;

use plotters::prelude::*;

use super::common::{case_title, colour_bar, draw_cells, nice_ceiling, plot_err, viridis, FONT};
use super::FigureSpec;
use crate::data::read_table;

/// Fill of points that did not converge within the horizon (hatched, so that it differs from
/// every colour of the scale in greyscale as well).
const NOT_CONVERGED_FILL: RGBColor = RGBColor(0xE0, 0xE0, 0xE0);
const NOT_CONVERGED_HATCH: RGBColor = RGBColor(0x60, 0x60, 0x60);
/// Fill of points whose integration failed.
const FAILED_FILL: RGBColor = RGBColor(0xD6, 0x27, 0x28);

/// Draws one convergence map.
pub fn draw(spec: &FigureSpec, data: &Path, out: &Path) -> Result<(), String> {
    let case = spec.case.ok_or("convergence map without a case")?;
    let t = read_table(&data.join(&spec.inputs[0]))?;
    let b1 = t.f64s_dense("beta1_0")?;
    let b2 = t.f64s_dense("beta2_0")?;
    let time = t.f64s("convergence_time_s")?;
    let outcome = t.strings("outcome")?;
    let n = b1.len();
    let horizon = t.scenario.convergence.horizon_s;
    let (lo1, hi1) = minmax(&b1);
    let (lo2, hi2) = minmax(&b2);
    let n1 = count_distinct(&b1);
    let n2 = count_distinct(&b2);
    let h1 = if n1 > 1 { (hi1 - lo1) / (n1 - 1) as f64 } else { 0.01 };
    let h2 = if n2 > 1 { (hi2 - lo2) / (n2 - 1) as f64 } else { 0.01 };
    let converged: Vec<f64> = time.iter().flatten().copied().collect();
    let vmax = nice_ceiling(converged.iter().copied().fold(0.0, f64::max));
    let mean = if converged.is_empty() {
        None
    } else {
        Some(converged.iter().sum::<f64>() / converged.len() as f64)
    };
    let fraction = converged.len() as f64 / n as f64;
    let stats = match mean {
        Some(m) => {
            format!("mean {m:.2} s over converged points, {:.1} % converged", 100.0 * fraction)
        }
        None => "no point converged".into(),
    };

    let root = SVGBackend::new(out, (900, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (title, body) = root.split_vertically(60);
    let title = title.margin(0, 0, 0, 0);
    title
        .draw(&Text::new(
            format!("Fig {} · {}", case.paper_figure(), case_title(case)),
            (20, 8),
            (FONT, 20).into_font().style(FontStyle::Bold),
        ))
        .map_err(plot_err)?;
    title
        .draw(&Text::new(format!("{stats}; {}×{} grid", n1, n2), (20, 36), (FONT, 14)))
        .map_err(plot_err)?;
    let (map_area, bar_area) = body.split_horizontally(780);
    let mut chart = ChartBuilder::on(&map_area)
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(lo1 - h1 / 2.0..hi1 + h1 / 2.0, lo2 - h2 / 2.0..hi2 + h2 / 2.0)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("initial estimate β₁,₀ (1/m)")
        .y_desc("initial estimate β₂,₀ (1/m)")
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .x_labels(11)
        .y_labels(11)
        .draw()
        .map_err(plot_err)?;
    // Cells in grid order: β1 index i, β2 index j (the sweep table's own i, j columns).
    let i_col = t.f64s_dense("i")?;
    let j_col = t.f64s_dense("j")?;
    let mut fill = vec![NOT_CONVERGED_FILL; n1 * n2];
    let mut hatched = vec![false; n1 * n2];
    for k in 0..n {
        let (i, j) = (i_col[k] as usize, j_col[k] as usize);
        let idx = i * n2 + j;
        match (outcome[k].as_str(), time[k]) {
            ("converged", Some(tc)) => fill[idx] = viridis(tc / vmax),
            ("failed", _) => fill[idx] = FAILED_FILL,
            _ => hatched[idx] = true,
        }
    }
    draw_cells(
        &mut chart,
        (lo1 - h1 / 2.0, hi1 + h1 / 2.0),
        (lo2 - h2 / 2.0, hi2 + h2 / 2.0),
        (n1, n2),
        |i, j, u, v| {
            let idx = i * n2 + j;
            // Diagonal hatching every 6 pixels on points that did not converge.
            if hatched[idx] && (u + v) % 6 < 2 {
                NOT_CONVERGED_HATCH
            } else {
                fill[idx]
            }
        },
    )?;
    let star = t.scenario.theta_star();
    chart
        .draw_series(std::iter::once(TriangleMarker::new((star.x, star.y), 9, WHITE.filled())))
        .map_err(plot_err)?;
    chart
        .draw_series(std::iter::once(TriangleMarker::new((star.x, star.y), 7, BLACK.filled())))
        .map_err(plot_err)?;
    // Legend, in the header so that it covers no data.
    let legend_font = (FONT, 14);
    let mut x = 500;
    title.draw(&TriangleMarker::new((x, 15), 6, BLACK.filled())).map_err(plot_err)?;
    title
        .draw(&Text::new(
            format!("true Θ* = ({:.1}, {:.1}), eq (21)", star.x, star.y),
            (x + 12, 8),
            legend_font,
        ))
        .map_err(plot_err)?;
    x = 500;
    let y = 32;
    if outcome.iter().any(|o| o == "not-converged") {
        title
            .draw(&Rectangle::new([(x - 6, y), (x + 6, y + 12)], NOT_CONVERGED_FILL.filled()))
            .map_err(plot_err)?;
        title
            .draw(&PathElement::new(vec![(x - 6, y + 12), (x + 6, y)], NOT_CONVERGED_HATCH))
            .map_err(plot_err)?;
        title
            .draw(&Text::new(
                format!("no convergence within {horizon} s"),
                (x + 12, y),
                legend_font,
            ))
            .map_err(plot_err)?;
        x += 220;
    }
    if outcome.iter().any(|o| o == "failed") {
        title
            .draw(&Rectangle::new([(x - 6, y), (x + 6, y + 12)], FAILED_FILL.filled()))
            .map_err(plot_err)?;
        title.draw(&Text::new("integration failed", (x + 12, y), legend_font)).map_err(plot_err)?;
    }
    colour_bar(&bar_area, vmax, "convergence time t₁ (s)")?;
    root.present().map_err(plot_err)
}

fn minmax(v: &[f64]) -> (f64, f64) {
    v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)))
}

fn count_distinct(v: &[f64]) -> usize {
    let mut s: Vec<f64> = v.to_vec();
    s.sort_by(f64::total_cmp);
    s.dedup();
    s.len()
}
