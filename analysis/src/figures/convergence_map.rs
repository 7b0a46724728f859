//! Figs 3–6: convergence time of eq (27) over the initial estimates of eqs (22)–(23).

use std::path::Path;

use plotters::prelude::*;

use super::common::{case_title, colour_bar, draw_cells, nice_ceiling, plot_err, viridis, FONT};
use super::FigureSpec;
use crate::error::{Error, Result};
use crate::io::data::{read_table, Table};
use drifter::plane::V2;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;

/// Fill of points that did not converge within the horizon (hatched, so that it differs from
/// every colour of the scale in greyscale as well).
const NOT_CONVERGED_FILL: RGBColor = RGBColor(0xE0, 0xE0, 0xE0);
const NOT_CONVERGED_HATCH: RGBColor = RGBColor(0x60, 0x60, 0x60);
/// Fill of points whose integration failed.
const FAILED_FILL: RGBColor = RGBColor(0xD6, 0x27, 0x28);
/// Left edge of the legend in the header, pixels.
const LEGEND_X: i32 = 640;

/// Draws one convergence map.
pub fn draw(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    draw_map(spec, data, out, false)
}

/// The same map with the trench predicted from `M(30 s)` drawn through `Θ*`.
pub fn draw_with_trench(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    draw_map(spec, data, out, true)
}

fn draw_map(spec: &FigureSpec, data: &Path, out: &Path, trench: bool) -> Result<()> {
    let case = spec.case.ok_or_else(|| Error::invalid("convergence map without a case"))?;
    let t = read_table(&data.join(&spec.inputs[0]))?;
    // Maps of the estimator comparison name their law (provenance key `estimator`).
    let heading = match t.meta("estimator") {
        Some(law) => format!("{law} · {}", case.name()),
        None => format!(
            "Fig {}{} · {}",
            case.paper_figure(),
            if trench { " + trench" } else { "" },
            case_title(case)
        ),
    };
    draw_table(&t, &heading, out, trench)
}

/// The title of a map of any scenario: its name, flow and input.
pub fn scenario_title(s: &drifter::scenario::Scenario) -> String {
    use drifter::flow::FlowConfig;
    use drifter::input::InputConfig;
    let flow = match s.flow {
        FlowConfig::Parabolic(_) => "parabolic flow",
        FlowConfig::Uniform(_) => "uniform flow",
    };
    let input = match s.input {
        InputConfig::Constant(_) => "constant rudders",
        InputConfig::Sinusoidal(_) => "sinusoidal rudders",
        InputConfig::Table(_) => "tabulated rudders",
        InputConfig::Piecewise(_) => "piecewise-constant rudders",
        InputConfig::SumOfSinusoids(_) => "rudders by a sum of sinusoids",
    };
    format!("{} · {flow}, {input}", s.name)
}

/// The map's plotting area in `(β₁, β₂)` coordinates.
pub type MapArea<'a> = DrawingArea<SVGBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
/// The header above the map, where legends go.
pub type Header<'a> = DrawingArea<SVGBackend<'a>, Shift>;
/// Something drawn over a map after its cells: on the map, and its legend in the header.
pub type Overlay<'o> = &'o dyn Fn(&MapArea<'_>, &Header<'_>) -> Result<()>;

/// Draws the convergence map of sweep table `t` under `heading`, with the trench if `trench`.
pub fn draw_table(t: &Table, heading: &str, out: &Path, trench: bool) -> Result<()> {
    draw_table_with(t, heading, out, trench, &|_, _| Ok(()))
}

/// The colour scale's top (a round number above the slowest convergence time) and the map's
/// one-line statistics: the mean convergence time over converged points and their share.
fn scale_and_stats(time: &[Option<f64>], n: usize) -> (f64, String) {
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
    (vmax, stats)
}

/// Each cell's fill in grid order (β₁ index `i`, β₂ index `j`, the sweep table's own columns),
/// and whether it is hatched (did not converge).
fn cell_fills(
    t: &Table,
    outcome: &[String],
    time: &[Option<f64>],
    (n1, n2): (usize, usize),
    vmax: f64,
) -> Result<(Vec<RGBColor>, Vec<bool>)> {
    let n = outcome.len();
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
    Ok((fill, hatched))
}

/// [`draw_table`] with `overlay` drawn over the cells (and Θ*), before the header legend.
pub fn draw_table_with(
    t: &Table,
    heading: &str,
    out: &Path,
    trench: bool,
    overlay: Overlay<'_>,
) -> Result<()> {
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
    let (vmax, stats) = scale_and_stats(&time, n);

    let star = t.scenario.theta_star();
    let root = SVGBackend::new(out, (900, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (title, body) = root.split_vertically(60);
    let title = title.margin(0, 0, 0, 0);
    title
        .draw(&Text::new(heading, (20, 8), (FONT, 20).into_font().style(FontStyle::Bold)))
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
    let (fill, hatched) = cell_fills(t, &outcome, &time, (n1, n2), vmax)?;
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
    // Θ* outside the map is said in the legend, never drawn on the edge.
    let inside = (lo1 - h1 / 2.0..=hi1 + h1 / 2.0).contains(&star.x)
        && (lo2 - h2 / 2.0..=hi2 + h2 / 2.0).contains(&star.y);
    if inside {
        chart
            .draw_series(std::iter::once(TriangleMarker::new((star.x, star.y), 14, WHITE.filled())))
            .map_err(plot_err)?;
        chart
            .draw_series(std::iter::once(TriangleMarker::new((star.x, star.y), 11, BLACK.filled())))
            .map_err(plot_err)?;
    }
    if trench {
        draw_trench(
            chart.plotting_area(),
            &title,
            t,
            &star,
            [lo1 - h1 / 2.0, hi1 + h1 / 2.0, lo2 - h2 / 2.0, hi2 + h2 / 2.0],
        )?;
    }
    overlay(chart.plotting_area(), &title)?;
    let paper = t.scenario.name.starts_with("paper/");
    header_legend(&title, &star, inside, paper, &outcome, horizon)?;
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

/// The trench line through `Θ*` from the table's provenance, clipped to the map's `bounds`
/// (`[β1 lo, β1 hi, β2 lo, β2 hi]`), and its legend entry in the header.
fn draw_trench(
    area: &DrawingArea<SVGBackend<'_>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    title: &DrawingArea<SVGBackend<'_>, Shift>,
    t: &Table,
    star: &V2,
    bounds: [f64; 4],
) -> Result<()> {
    let dir = t
        .meta("trench direction")
        .ok_or_else(|| Error::invalid("sweep table has no trench direction"))?;
    let v: Vec<f64> = dir.split(", ").filter_map(|x| x.parse().ok()).collect();
    if v.len() != 2 {
        return Err(Error::invalid(format!("bad trench direction `{dir}`")));
    }
    // Clip the line through Θ* to the map (plotters would clamp each end point to the
    // border separately, which turns the line).
    let [x0, x1, y0, y1] = bounds;
    let mut lo = f64::NEG_INFINITY;
    let mut hi = f64::INFINITY;
    for (p, d, a, b) in [(star.x, v[0], x0, x1), (star.y, v[1], y0, y1)] {
        if d.abs() > 1e-12 {
            let (ta, tb) = ((a - p) / d, (b - p) / d);
            lo = lo.max(ta.min(tb));
            hi = hi.min(ta.max(tb));
        }
    }
    let ends = [(star.x + lo * v[0], star.y + lo * v[1]), (star.x + hi * v[0], star.y + hi * v[1])];
    area.draw(&PathElement::new(ends.to_vec(), WHITE.stroke_width(4))).map_err(plot_err)?;
    area.draw(&PathElement::new(ends.to_vec(), RGBColor(0xD6, 0x27, 0x28).stroke_width(2)))
        .map_err(plot_err)?;
    title
        .draw(&PathElement::new(
            vec![(LEGEND_X - 6, 52), (LEGEND_X + 6, 52)],
            RGBColor(0xD6, 0x27, 0x28).stroke_width(2),
        ))
        .map_err(plot_err)?;
    title
        .draw(&Text::new("trench predicted from M(30 s)", (LEGEND_X + 12, 46), (FONT, 13)))
        .map_err(plot_err)?;
    Ok(())
}

/// The legend in the header, so that it covers no data.
fn header_legend(
    title: &DrawingArea<SVGBackend<'_>, Shift>,
    star: &V2,
    inside: bool,
    paper: bool,
    outcome: &[String],
    horizon: f64,
) -> Result<()> {
    let legend_font = (FONT, 13);
    let mut x = LEGEND_X;
    let text = match (inside, paper) {
        (true, true) => format!("true Θ* = ({:.1}, {:.1}), eq (21)", star.x, star.y),
        (true, false) => format!("true Θ* = ({:.2}, {:.2})", star.x, star.y),
        (false, _) => format!("Θ* = ({:.2}, {:.2}) lies outside this map", star.x, star.y),
    };
    if inside {
        title.draw(&TriangleMarker::new((x, 15), 6, BLACK.filled())).map_err(plot_err)?;
    }
    title.draw(&Text::new(text, (x + 12, 8), legend_font)).map_err(plot_err)?;
    x = LEGEND_X;
    let y = 27;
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
        x += 200;
    }
    if outcome.iter().any(|o| o == "failed") {
        title
            .draw(&Rectangle::new([(x - 6, y), (x + 6, y + 12)], FAILED_FILL.filled()))
            .map_err(plot_err)?;
        title.draw(&Text::new("integration failed", (x + 12, y), legend_font)).map_err(plot_err)?;
    }
    Ok(())
}
