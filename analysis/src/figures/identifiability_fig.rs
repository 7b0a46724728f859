//! Figures of the identifiability study, drawn from `identifiability.csv`: the Cramér–Rao
//! bound against time per case and noise level, every estimator's RMS error against time
//! beside it, and the efficiency (RMS error / bound) at 30 s per estimator.

use drifter::identify::EstimatorKind as Kind;
use drifter::identify::CHI2_2_95;
use std::path::Path;

use drifter::scenario::Case;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::common::{case_title, draw_legend, plot_err, FONT};
use super::FigureSpec;
use crate::error::Result;
use crate::io::data::{read_table, Table};
use crate::studies::identifiability::bound::NOISE_LEVELS;
use crate::studies::identifiability::monte_carlo::estimator_names;

/// The rows of the table as records.
struct Rows {
    case: Vec<String>,
    noise: Vec<f64>,
    measured: Vec<String>,
    nuisance: Vec<String>,
    estimator: Vec<String>,
    time: Vec<f64>,
    bound: Vec<Option<f64>>,
    beta: [Vec<Option<f64>>; 2],
    rms: Vec<Option<f64>>,
    efficiency: Vec<Option<f64>>,
}

impl Rows {
    fn read(t: &Table) -> Result<Rows> {
        Ok(Rows {
            case: t.strings("case")?,
            noise: t.f64s_dense("noise_factor")?,
            measured: t.strings("measured")?,
            nuisance: t.strings("nuisance")?,
            estimator: t.strings("estimator")?,
            time: t.f64s_dense("time_s")?,
            bound: t.f64s("sqrt_trace_crlb")?,
            beta: [t.f64s("crlb_beta1")?, t.f64s("crlb_beta2")?],
            rms: t.f64s("rms_error")?,
            efficiency: t.f64s("efficiency")?,
        })
    }

    /// `(time, value)` of the rows of `case`, `noise`, `estimator`, every quantity measured and
    /// the initial state known.
    fn series(
        &self,
        case: Case,
        noise: f64,
        estimator: &str,
        value: &[Option<f64>],
    ) -> Vec<(f64, f64)> {
        let all = drifter::identify::Measured::ALL.name();
        (0..self.case.len())
            .filter(|&i| {
                self.case[i] == case.name()
                    && self.noise[i] == noise
                    && self.estimator[i] == estimator
                    && self.measured[i] == all
                    && self.nuisance[i] == "none"
            })
            .filter_map(|i| value[i].map(|v| (self.time[i], v)))
            .collect()
    }
}

use super::common::PALETTE;

/// A drawing area of an SVG figure.
type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// A case's panel of a quantity in `1/m` over the record length (0–30 s), logarithmic in `y`.
fn log_time_chart<'a, 'b>(
    area: &'a Area<'b>,
    case: Case,
    y: std::ops::Range<f64>,
    y_desc: &str,
) -> Result<ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, LogCoord<f64>>>> {
    let mut chart = ChartBuilder::on(area)
        .caption(case_title(case), (FONT, 16))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..30.0, y.log_scale())
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("record length t (s)")
        .y_desc(y_desc)
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .draw()
        .map_err(plot_err)?;
    Ok(chart)
}

/// Title bar and a 2 × 2 grid of panels, one per case.
fn four_panels<'a>(out: &'a Path, title: &str) -> Result<(Area<'a>, Vec<Area<'a>>)> {
    let root = SVGBackend::new(out, (1200, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (head, body) = root.split_vertically(50);
    head.draw(&Text::new(
        title.to_string(),
        (20, 12),
        (FONT, 20).into_font().style(FontStyle::Bold),
    ))
    .map_err(plot_err)?;
    let panels = body.split_evenly((2, 2));
    Ok((root, panels))
}

fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| *v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return (1e-6, 1.0);
    }
    (10f64.powf(lo.log10().floor()), 10f64.powf(hi.log10().ceil()))
}

/// `figures/identifiability-bound.svg`.
pub fn draw_bound(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    let rows = Rows::read(&read_table(&data.join(&spec.inputs[0]))?)?;
    let (root, panels) =
        four_panels(out, "Cramér–Rao bound on Θ against record length (10 Hz, every quantity)")?;
    let levels: Vec<f64> = NOISE_LEVELS.iter().copied().filter(|&f| f > 0.0).collect();
    for (case, area) in Case::ALL.iter().zip(&panels) {
        let all: Vec<(f64, f64)> =
            levels.iter().flat_map(|&f| rows.series(*case, f, "crlb", &rows.bound)).collect();
        let (lo, hi) = log_range(all.iter().map(|p| p.1));
        let mut chart = log_time_chart(area, *case, lo..hi, "bound on ‖Θ̂ − Θ*‖ (1/m)")?;
        for (k, &f) in levels.iter().enumerate().rev() {
            let c = PALETTE[k];
            chart
                .draw_series(LineSeries::new(
                    rows.series(*case, f, "crlb", &rows.bound),
                    c.stroke_width(2),
                ))
                .map_err(plot_err)?
                .label(format!("√tr CRLB, noise × {f}"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
        for (i, name) in ["β₁", "β₂"].iter().enumerate() {
            let c = PALETTE[4 + i];
            chart
                .draw_series(DashedLineSeries::new(
                    rows.series(*case, 1.0, "crlb", &rows.beta[i]),
                    6,
                    4,
                    c.stroke_width(1),
                ))
                .map_err(plot_err)?
                .label(format!("bound on {name} alone, noise × 1"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c));
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    root.present().map_err(plot_err)
}

/// `figures/identifiability-rms.svg`.
pub fn draw_rms(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    let rows = Rows::read(&read_table(&data.join(&spec.inputs[0]))?)?;
    let (root, panels) = four_panels(
        out,
        "RMS error of every estimator against the bound (default noise, 200 seeds per case)",
    )?;
    let names = estimator_names();
    for (case, area) in Case::ALL.iter().zip(&panels) {
        let bound = rows.series(*case, 1.0, "crlb", &rows.bound);
        let all: Vec<f64> = names
            .iter()
            .flat_map(|n| rows.series(*case, 1.0, n, &rows.rms))
            .chain(bound.iter().copied())
            .map(|p| p.1)
            .collect();
        let (lo, hi) = log_range(all.into_iter());
        let mut chart = log_time_chart(area, *case, lo..hi, "RMS ‖Θ̂ − Θ*‖ (1/m)")?;
        let grey = RGBColor(0x99, 0x99, 0x99);
        for (k, name) in names.iter().enumerate().skip(2) {
            let s = chart
                .draw_series(LineSeries::new(
                    rows.series(*case, 1.0, name, &rows.rms),
                    grey.stroke_width(1),
                ))
                .map_err(plot_err)?;
            if k == 2 {
                s.label("adaptation laws (one line each)")
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], grey));
            }
        }
        let (blue, orange) = (PALETTE[0], PALETTE[1]);
        chart
            .draw_series(LineSeries::new(
                rows.series(*case, 1.0, Kind::Ekf.name(), &rows.rms),
                orange.stroke_width(2),
            ))
            .map_err(plot_err)?
            .label("EKF")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], orange.stroke_width(2))
            });
        let mle = rows.series(*case, 1.0, Kind::Mle.name(), &rows.rms);
        chart
            .draw_series(mle.iter().map(|&p| Circle::new(p, 5, blue.filled())))
            .map_err(plot_err)?
            .label("MLE (one fit per record length)")
            .legend(move |(x, y)| Circle::new((x + 9, y), 5, blue.filled()));
        chart
            .draw_series(LineSeries::new(bound, BLACK.stroke_width(2)))
            .map_err(plot_err)?
            .label("√tr CRLB")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(2)));
        draw_legend(&mut chart, SeriesLabelPosition::MiddleRight)?;
    }
    root.present().map_err(plot_err)
}

/// `figures/identifiability-efficiency.svg`.
pub fn draw_efficiency(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    let rows = Rows::read(&read_table(&data.join(&spec.inputs[0]))?)?;
    let names = estimator_names();
    let root = SVGBackend::new(out, (1100, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (head, body) = root.split_vertically(50);
    head.draw(&Text::new(
        "Efficiency at 30 s: RMS error / √tr CRLB (default noise, 200 seeds per case)".to_string(),
        (20, 12),
        (FONT, 20).into_font().style(FontStyle::Bold),
    ))
    .map_err(plot_err)?;
    let at_30 = |case: Case, name: &str| {
        rows.series(case, 1.0, name, &rows.efficiency)
            .into_iter()
            .find(|p| (p.0 - 30.0).abs() < 1e-9)
            .map(|p| p.1)
    };
    let values: Vec<f64> =
        Case::ALL.iter().flat_map(|&c| names.iter().filter_map(move |n| at_30(c, n))).collect();
    let (lo, hi) = log_range(values.into_iter().chain([1.0]));
    let n = names.len();
    // Estimators top to bottom on the vertical axis, efficiency on a log horizontal axis.
    let row = |i: usize| (n - 1 - i) as f64;
    let mut chart = ChartBuilder::on(&body)
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(260)
        .build_cartesian_2d((lo.min(0.5)..hi).log_scale(), -0.5..(n as f64 - 0.5))
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(n)
        .y_label_formatter(&|y| {
            let k = y.round();
            if (y - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < n {
                names[n - 1 - k as usize].clone()
            } else {
                String::new()
            }
        })
        .x_desc("RMS error / √tr CRLB at 30 s (–)")
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .draw()
        .map_err(plot_err)?;
    for (k, case) in Case::ALL.iter().enumerate() {
        let c = PALETTE[k];
        let dy = (1.5 - k as f64) * 0.15;
        let pts: Vec<(f64, f64)> = names
            .iter()
            .enumerate()
            .filter_map(|(i, nm)| at_30(*case, nm).map(|e| (e, row(i) + dy)))
            .collect();
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 5, c.filled())))
            .map_err(plot_err)?
            .label(case_title(*case))
            .legend(move |(x, y)| Circle::new((x + 9, y), 5, c.filled()));
    }
    for (level, label) in [(1.0, "1: the bound"), (1.5, "1.5: the goal")] {
        chart
            .draw_series(DashedLineSeries::new(
                [(level, -0.5), (level, n as f64 - 0.5)],
                6,
                4,
                BLACK.stroke_width(1),
            ))
            .map_err(plot_err)?
            .label(label)
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK));
    }
    draw_legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
    root.present().map_err(plot_err)
}

/// One ellipse: its outline in `(β₁, β₂)`, solid (every quantity) or dashed, and its label.
type Ellipse = (Vec<(f64, f64)>, bool, String);

/// The Cramér–Rao 95 % ellipses of one case at [`ELLIPSE_TIMES_S`] drawn over its convergence
/// map (Figs 3–6): solid for every quantity measured, dashed for position and velocity only.
/// Ellipses that would leave the map are left out; each is labelled with its record length and
/// sensor (`all`, `p+v`).
///
/// [`ELLIPSE_TIMES_S`]: crate::studies::identifiability::bound::ELLIPSE_TIMES_S
pub fn draw_ellipses(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    use super::convergence_map::{draw_table_with, Header, MapArea};
    let case = spec.case.ok_or_else(|| crate::error::Error::invalid("ellipses without a case"))?;
    let map = read_table(&data.join(&spec.inputs[0]))?;
    let e = read_table(&data.join(&spec.inputs[1]))?;
    let (cases, measured, times) =
        (e.strings("case")?, e.strings("measured")?, e.f64s_dense("time_s")?);
    let c = [e.f64s("crlb_11")?, e.f64s("crlb_12")?, e.f64s("crlb_22")?];
    let all = drifter::identify::Measured::ALL.name();
    let star = map.scenario.theta_star();
    // (points, solid, label) per ellipse of this case.
    let mut ellipses = Vec::new();
    for k in (0..cases.len()).filter(|&k| cases[k] == case.name()) {
        let (Some(c11), Some(c12), Some(c22)) = (c[0][k], c[1][k], c[2][k]) else { continue };
        let eig = nalgebra::Matrix2::new(c11, c12, c12, c22).symmetric_eigen();
        if eig.eigenvalues.iter().any(|&l| l <= 0.0) {
            continue;
        }
        let axes: Vec<nalgebra::Vector2<f64>> = (0..2)
            .map(|j| eig.eigenvectors.column(j) * (CHI2_2_95 * eig.eigenvalues[j]).sqrt())
            .collect();
        let points: Vec<(f64, f64)> = (0..=96)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / 96.0;
                let p = star + axes[0] * a.cos() + axes[1] * a.sin();
                (p.x, p.y)
            })
            .collect();
        let solid = measured[k] == all;
        let label =
            if solid { format!("{} s, all", times[k]) } else { format!("{} s, p+v", times[k]) };
        ellipses.push((points, solid, label));
    }
    let b1 = map.f64s_dense("beta1_0")?;
    let b2 = map.f64s_dense("beta2_0")?;
    let fits = |pts: &[(f64, f64)]| {
        let (lo1, hi1) =
            b1.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        let (lo2, hi2) =
            b2.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        pts.iter().all(|&(x, y)| (lo1..=hi1).contains(&x) && (lo2..=hi2).contains(&y))
    };
    let drawn: Vec<&Ellipse> = ellipses.iter().filter(|e| fits(&e.0)).collect();
    let overlay = |area: &MapArea<'_>, _header: &Header<'_>| -> Result<()> {
        let ink = RGBColor(0xD6, 0x27, 0x28);
        for (pts, solid, label) in &drawn {
            if *solid {
                area.draw(&PathElement::new(pts.clone(), WHITE.stroke_width(4)))
                    .map_err(plot_err)?;
                area.draw(&PathElement::new(pts.clone(), ink.stroke_width(2))).map_err(plot_err)?;
            } else {
                area.draw(&plotters::element::DashedPathElement::new(
                    pts.clone(),
                    6,
                    4,
                    WHITE.stroke_width(4),
                ))
                .map_err(plot_err)?;
                area.draw(&plotters::element::DashedPathElement::new(
                    pts.clone(),
                    6,
                    4,
                    ink.stroke_width(2),
                ))
                .map_err(plot_err)?;
            }
            // The label at the ellipse's rightmost point.
            let right =
                pts.iter()
                    .copied()
                    .fold((f64::NEG_INFINITY, 0.0), |m, p| if p.0 > m.0 { p } else { m });
            area.draw(&Text::new(label.clone(), right, (FONT, 13).into_font().color(&BLACK)))
                .map_err(plot_err)?;
        }
        Ok(())
    };
    // The header's right half holds the map's legend, so the heading stays short; the labels
    // say which sensor each ellipse is for.
    let heading = format!("Fig {} + Cramér–Rao 95 % ellipses (10 Hz)", case.paper_figure());
    draw_table_with(&map, &heading, out, false, &overlay)
}
