//! Figures of the estimator comparison: the summary (law × case tables of mean convergence
//! time, converged fraction and error at 30 s, noise-free and at the default noise level) and
//! the conditioning of each case (the accumulated information that decides who can converge).

use std::path::Path;

use drifter::scenario::Case;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::common::{case_title, draw_legend, plot_err, viridis, FONT};
use super::FigureSpec;
use crate::error::{Error, Result};
use crate::io::data::read_table;
use crate::studies::estimators::law::{law_names, Law, DEFAULT_NOISE, POST_PROCESSOR_GATE};

/// One panel: a table of coloured cells, rows = laws, columns = cases, with the value printed.
struct Panel<'a> {
    title: String,
    values: Vec<Vec<Option<f64>>>,
    /// Cells to grey out (value printed with a `*`), e.g. means over very few points.
    faint: Vec<Vec<bool>>,
    /// Colour-scale range and whether it is logarithmic.
    range: (f64, f64, bool),
    /// True if larger values are better (bright = good either way).
    larger_is_better: bool,
    format: &'a dyn Fn(f64) -> String,
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    row_labels: Option<&[String]>,
    col_labels: &[&str],
) -> Result<()> {
    let (w, _h) = area.dim_in_pixel();
    let left = if row_labels.is_some() { 210 } else { 10 };
    let top = 78;
    let cell_w = (w as i32 - left - 10) / col_labels.len() as i32;
    let cell_h = 34;
    area.draw(&Text::new(
        panel.title.clone(),
        (left, 30),
        (FONT, 15).into_font().style(FontStyle::Bold),
    ))
    .map_err(plot_err)?;
    for (c, label) in col_labels.iter().enumerate() {
        let x = left + c as i32 * cell_w + 4;
        for (line, part) in label.split('-').enumerate() {
            area.draw(&Text::new(part.to_string(), (x, 50 + 13 * line as i32), (FONT, 12)))
                .map_err(plot_err)?;
        }
    }
    let (lo, hi, log) = panel.range;
    let scale = |v: f64| {
        let x = if log {
            (v.max(lo).ln() - lo.ln()) / (hi.ln() - lo.ln())
        } else {
            (v - lo) / (hi - lo)
        };
        let x = x.clamp(0.0, 1.0);
        if panel.larger_is_better {
            x
        } else {
            1.0 - x
        }
    };
    for (r, row) in panel.values.iter().enumerate() {
        let y = top + r as i32 * cell_h;
        if let Some(labels) = row_labels {
            area.draw(&Text::new(labels[r].clone(), (8, y + 10), (FONT, 13))).map_err(plot_err)?;
        }
        for (c, v) in row.iter().enumerate() {
            let x = left + c as i32 * cell_w;
            let (fill, text, colour) = match v {
                Some(v) if panel.faint[r][c] => {
                    (RGBColor(0xEE, 0xEE, 0xEE), format!("{}*", (panel.format)(*v)), BLACK)
                }
                Some(v) => {
                    let s = scale(*v);
                    (viridis(s), (panel.format)(*v), if s < 0.55 { WHITE } else { BLACK })
                }
                None => (RGBColor(0xE0, 0xE0, 0xE0), "none".to_string(), BLACK),
            };
            area.draw(&Rectangle::new([(x, y), (x + cell_w - 2, y + cell_h - 2)], fill.filled()))
                .map_err(plot_err)?;
            area.draw(&Text::new(text, (x + 6, y + 9), (FONT, 13).into_font().color(&colour)))
                .map_err(plot_err)?;
        }
    }
    Ok(())
}

/// The columns of the results table that pick a summary row.
struct Rows {
    law: Vec<String>,
    case: Vec<String>,
    measurement: Vec<String>,
    noise: Vec<Option<f64>>,
    gain: Vec<f64>,
}

impl Rows {
    /// The row of law `l` in case `c` at the main gain, noise-free or at the default noise.
    fn find(&self, l: &str, c: Case, noisy: bool) -> Option<usize> {
        (0..self.law.len()).find(|&k| {
            self.law[k] == l
                && self.case[k] == c.name()
                && self.gain[k] == 1.0
                && if noisy {
                    self.measurement[k] == "sampled" && self.noise[k] == Some(DEFAULT_NOISE)
                } else {
                    self.measurement[k] == "exact"
                }
        })
    }

    /// `f` of every law's row (rows of the table) in every case (columns).
    fn table(
        &self,
        laws: &[String],
        noisy: bool,
        f: &dyn Fn(usize) -> Option<f64>,
    ) -> Result<Vec<Vec<Option<f64>>>> {
        laws.iter()
            .map(|l| {
                Case::ALL
                    .iter()
                    .map(|&c| {
                        self.find(l, c, noisy)
                            .map(f)
                            .ok_or_else(|| Error::invalid(format!("no row for {l}, {}", c.name())))
                    })
                    .collect()
            })
            .collect()
    }
}

/// `figures/estimators-summary.svg`.
pub fn draw_summary(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    let t = read_table(&data.join(&spec.inputs[0]))?;
    let rows = Rows {
        law: t.strings("law")?,
        case: t.strings("case")?,
        measurement: t.strings("measurement")?,
        noise: t.f64s("noise_factor")?,
        gain: t.f64s_dense("gain_factor")?,
    };
    let conv = t.f64s_dense("converged_fraction")?;
    let mean = t.f64s("mean_time_s")?;
    let err = t.f64s_dense("median_final_error")?;
    let grid = t.f64s_dense("grid")?;
    let seeds = t.f64s_dense("seeds")?;
    let laws = law_names();
    let labels: Vec<String> = Law::all().iter().map(Law::label).collect();
    let find = |l: &str, c: Case, noisy: bool| rows.find(l, c, noisy);
    let table = |noisy: bool, f: &dyn Fn(usize) -> Option<f64>| rows.table(&laws, noisy, f);
    let noisy_k = find(&laws[0], Case::ParabolicConstant, true)
        .ok_or_else(|| Error::invalid("no noisy rows"))?;
    let exact_k = find(&laws[0], Case::ParabolicConstant, false)
        .ok_or_else(|| Error::invalid("no exact rows"))?;
    let secs = |v: f64| format!("{v:.2} s");
    let percent = |v: f64| format!("{:.1} %", 100.0 * v);
    let plain = |v: f64| if v < 0.01 { format!("{v:.1e}") } else { format!("{v:.3}") };
    let setting = |noisy: bool| setting_text(noisy, grid[noisy_k], seeds[noisy_k], grid[exact_k]);
    let cols: Vec<&str> = Case::ALL.iter().map(|c| c.name()).collect();
    let root = SVGBackend::new(out, (1560, 980)).into_drawing_area();
    let body = summary_frame(&root)?;
    let rows = body.split_evenly((2, 1));
    for (r, noisy) in [false, true].into_iter().enumerate() {
        rows[r]
            .draw(&Text::new(
                setting(noisy),
                (20, 6),
                (FONT, 17).into_font().style(FontStyle::Bold),
            ))
            .map_err(plot_err)?;
        let columns = rows[r].split_horizontally(620);
        let (a, rest) = columns;
        let (b, c) = rest.split_horizontally(470);
        let mean_t = table(noisy, &|k| mean[k])?;
        let conv_t = table(noisy, &|k| Some(conv[k]))?;
        let err_t = table(noisy, &|k| Some(err[k]))?;
        let none = vec![vec![false; Case::ALL.len()]; laws.len()];
        let few: Vec<Vec<bool>> =
            conv_t.iter().map(|r| r.iter().map(|v| v.is_some_and(|f| f < 0.1)).collect()).collect();
        draw_panel(
            &a,
            &Panel {
                title: "mean convergence time t₁ (s)".into(),
                values: mean_t,
                faint: few,
                range: (0.0, 15.0, false),
                larger_is_better: false,
                format: &secs,
            },
            Some(&labels),
            &cols,
        )?;
        draw_panel(
            &b,
            &Panel {
                title: "converged fraction (%)".into(),
                values: conv_t,
                faint: none.clone(),
                range: (0.0, 1.0, false),
                larger_is_better: true,
                format: &percent,
            },
            None,
            &cols,
        )?;
        draw_panel(
            &c,
            &Panel {
                title: "median ‖Θ(30 s) − Θ*‖ (1/m)".into(),
                values: err_t,
                faint: none,
                range: (1e-4, 10.0, true),
                larger_is_better: false,
                format: &plain,
            },
            None,
            &cols,
        )?;
    }
    root.present().map_err(plot_err)
}

/// `figures/estimators-conditioning-<case>.svg`.
pub fn draw_conditioning(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    let case = spec.case.ok_or_else(|| Error::invalid("conditioning figure without a case"))?;
    let t = read_table(&data.join(&spec.inputs[0]))?;
    let time = t.f64s_dense("t_s")?;
    let lmin = t.f64s_dense("lambda_min")?;
    let lmax = t.f64s_dense("lambda_max")?;
    let gate = t.f64s_dense("gate_margin")?;
    let horizon = time.last().copied().unwrap_or(30.0);
    let floor = 1e-8;
    let top = lmax.iter().copied().fold(floor, f64::max) * 3.0;
    let root = SVGBackend::new(out, (900, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (head, body) = root.split_vertically(50);
    head.draw(&Text::new(
        format!("Accumulated information · {}", case_title(case)),
        (20, 12),
        (FONT, 20).into_font().style(FontStyle::Bold),
    ))
    .map_err(plot_err)?;
    let (upper, lower) = body.split_vertically(400);
    let mut chart = ChartBuilder::on(&upper)
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..horizon, (floor..top).log_scale())
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("time t (s)")
        .y_desc("eigenvalue of ∫₀ᵗ ΦΦᵀ/k² dt (m⁴·s)")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(plot_err)?;
    let series = |v: &[f64]| -> Vec<(f64, f64)> {
        time.iter().zip(v).map(|(&t, &x)| (t, x.max(floor))).collect()
    };
    let (blue, orange) = (super::common::BLUE, super::common::ORANGE);
    chart
        .draw_series(LineSeries::new(series(&lmax), blue.stroke_width(2)))
        .map_err(plot_err)?
        .label("λ_max: the dominant direction")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], blue.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(series(&lmin), orange.stroke_width(2)))
        .map_err(plot_err)?
        .label("λ_min: the weak direction, which decides convergence")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], orange.stroke_width(2)));
    draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    let mut chart = ChartBuilder::on(&lower)
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..horizon, 0.0..1.05)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("time t (s)")
        .y_desc("σ_min(I − M(t)) (–)")
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(plot_err)?;
    let green = super::common::GREEN;
    chart
        .draw_series(LineSeries::new(
            time.iter().copied().zip(gate.iter().copied()),
            green.stroke_width(2),
        ))
        .map_err(plot_err)?
        .label("paper's law: σ_min(I − M), the post-processor's gate quantity")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], green.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            [(0.0, POST_PROCESSOR_GATE), (horizon, POST_PROCESSOR_GATE)],
            BLACK.stroke_width(1),
        ))
        .map_err(plot_err)?
        .label(format!("gate η = {POST_PROCESSOR_GATE}"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK));
    draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    root.present().map_err(plot_err)
}

/// The summary figure's title and footnote; returns the area between them.
fn summary_frame<'a>(
    root: &DrawingArea<SVGBackend<'a>, Shift>,
) -> Result<DrawingArea<SVGBackend<'a>, Shift>> {
    root.fill(&WHITE).map_err(plot_err)?;
    let (head, body) = root.split_vertically(50);
    head.draw(&Text::new(
        "Estimator comparison on the paper's four cases (eq (27), 30-s rule)",
        (20, 12),
        (FONT, 20).into_font().style(FontStyle::Bold),
    ))
    .map_err(plot_err)?;
    let (body, foot) = body.split_vertically(840);
    foot.draw(&Text::new(
        "* fewer than 10 % of the points entered the ball; the mean is over those points only. \
         Noisy: sampled at 10 Hz with the GNSS/IMU noise of src/measurement.rs.",
        (20, 4),
        (FONT, 13),
    ))
    .map_err(plot_err)?;
    Ok(body)
}

/// The caption of a row of the summary: the noise setting and its grid.
fn setting_text(noisy: bool, noisy_grid: f64, seeds: f64, exact_grid: f64) -> String {
    if noisy {
        format!(
            "default noise (level {DEFAULT_NOISE}), {g}×{g} grid × {seeds} seeds",
            g = noisy_grid
        )
    } else {
        format!("noise-free, {g}×{g} grid", g = exact_grid)
    }
}
