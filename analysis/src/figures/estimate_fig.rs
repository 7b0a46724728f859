//! The figure of `drifter estimate`: the logged track over the fitted model's, the residuals
//! against time, `Θ̂(t)` of a recursive method, and the 95 % confidence ellipse beside the
//! scenario's own Θ (the truth for a simulated log). Drawn from the estimate's arrays; nothing
//! is integrated here.

use std::path::Path;

use drifter::plane::V2;
use nalgebra::Matrix2;
use plotters::prelude::*;

use super::common::{draw_legend, plot_err, FONT};
use crate::error::Result;

/// What the figure shows.
pub struct EstimateFigure<'a> {
    /// Title line.
    pub title: String,
    /// Record times, s.
    pub t: &'a [f64],
    /// Measured `(p, ṗ, θ, ω)` per sample.
    pub measured: &'a [[f64; 6]],
    /// The fitted model's output per sample.
    pub model: &'a [[f64; 6]],
    /// `(state index, σ)` of the measured quantities.
    pub rows: &'a [(usize, f64)],
    /// `Θ̂(t)` of a recursive method (empty for the MLE).
    pub theta_track: &'a [(f64, V2)],
    /// Half-widths of `Θ̂(t)`'s 95 % interval per component, at the same times (empty if none).
    pub band: &'a [(f64, V2)],
    /// The batch MLE of the same record, drawn beside a recursive estimate.
    pub batch: Option<V2>,
    /// `Θ̂` and its covariance.
    pub theta: V2,
    /// Covariance of `Θ̂`.
    pub covariance: Option<Matrix2<f64>>,
    /// The scenario's Θ.
    pub reference: V2,
}

use super::common::{BLUE, CYAN, GREEN, OLIVE, ORANGE, RED};

fn span(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-9);
    (lo - pad, hi + pad)
}

/// 95 % ellipse points of `c` about `centre` (χ²₂ = 5.99).
fn ellipse(centre: V2, c: &Matrix2<f64>) -> Vec<(f64, f64)> {
    let eig = c.symmetric_eigen();
    let k = drifter::identify::CHI2_2_95.sqrt();
    (0..=72)
        .map(|i| {
            let a = i as f64 * std::f64::consts::TAU / 72.0;
            let mut p = centre;
            for j in 0..2 {
                let r =
                    k * eig.eigenvalues[j].max(0.0).sqrt() * if j == 0 { a.cos() } else { a.sin() };
                p += eig.eigenvectors.column(j).into_owned() * r;
            }
            (p.x, p.y)
        })
        .collect()
}

/// Draws the figure into `out`.
pub fn draw(f: &EstimateFigure, out: &Path) -> Result<()> {
    super::register_fonts();
    let root = SVGBackend::new(out, (1200, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (head, body) = root.split_vertically(50);
    head.draw(&Text::new(f.title.clone(), (20, 12), (FONT, 18).into_font().style(FontStyle::Bold)))
        .map_err(plot_err)?;
    let panels = body.split_evenly((2, 2));
    let t_end = f.t.last().copied().unwrap_or(1.0);
    track_panel(f, &panels[0])?;
    residual_panel(f, &panels[1], t_end)?;
    theta_panel(f, &panels[2], t_end)?;
    ellipse_panel(f, &panels[3])?;
    root.present().map_err(plot_err)
}

/// A drawing area of the figure.
type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// Panel (a): the logged fixes over the model's track.
fn track_panel(f: &EstimateFigure, area: &Area) -> Result<()> {
    // (a) The track.
    let (x0, x1) = span(f.measured.iter().chain(f.model).map(|z| z[0]));
    let (y0, y1) = span(f.measured.iter().chain(f.model).map(|z| z[1]));
    let mut c = ChartBuilder::on(area)
        .caption("track in the flow frame", (FONT, 15))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(plot_err)?;
    c.configure_mesh()
        .x_desc("x, across the river (m)")
        .y_desc("y, downstream (m)")
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .draw()
        .map_err(plot_err)?;
    c.draw_series(f.measured.iter().map(|z| Circle::new((z[0], z[1]), 1, BLUE.filled())))
        .map_err(plot_err)?
        .label("logged fixes")
        .legend(|(x, y)| Circle::new((x + 9, y), 3, BLUE.filled()));
    c.draw_series(LineSeries::new(f.model.iter().map(|z| (z[0], z[1])), ORANGE.stroke_width(2)))
        .map_err(plot_err)?
        .label("model at Θ̂")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], ORANGE.stroke_width(2)));
    draw_legend(&mut c, SeriesLabelPosition::UpperLeft)?;
    Ok(())
}

/// Panel (b): the whitened residuals of every measured quantity.
fn residual_panel(f: &EstimateFigure, area: &Area, t_end: f64) -> Result<()> {
    // (b) Whitened residuals.
    let mut c = ChartBuilder::on(area)
        .caption("residuals, in units of each sensor's σ", (FONT, 15))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, -5.0..5.0)
        .map_err(plot_err)?;
    c.configure_mesh()
        .x_desc("time since the first row (s)")
        .y_desc("(logged − model) / σ (–)")
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .draw()
        .map_err(plot_err)?;
    let names = ["x", "y", "vx", "vy", "heading", "turn rate"];
    let colours = [BLUE, CYAN, ORANGE, OLIVE, GREEN, RED];
    for &(r, sigma) in f.rows {
        let col = colours[r];
        c.draw_series(f.t.iter().zip(f.measured.iter().zip(f.model)).map(|(&t, (z, m))| {
            Circle::new((t, ((z[r] - m[r]) / sigma).clamp(-5.0, 5.0)), 1, col.filled())
        }))
        .map_err(plot_err)?
        .label(names[r])
        .legend(move |(x, y)| Circle::new((x + 9, y), 3, col.filled()));
    }
    draw_legend(&mut c, SeriesLabelPosition::UpperRight)?;
    Ok(())
}

/// Panel (c): `Θ̂(t)` of a filter, or the batch estimate, against the scenario's `Θ`.
fn theta_panel(f: &EstimateFigure, area: &Area, t_end: f64) -> Result<()> {
    // (c) Θ̂(t).
    let mut c = ChartBuilder::on(area)
        .caption(
            if f.theta_track.is_empty() {
                "Θ̂: one batch estimate (MLE)"
            } else {
                "Θ̂(t) of the filter"
            },
            (FONT, 15),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, {
            // The band from the second tenth of the record on: at the start it is the prior's.
            let late = f
                .theta_track
                .iter()
                .zip(f.band)
                .filter(|((t, _), _)| *t >= 0.1 * t_end)
                .flat_map(|((_, v), (_, h))| [v.x - h.x, v.x + h.x, v.y - h.y, v.y + h.y]);
            let (lo, hi) = span(
                f.theta_track
                    .iter()
                    .filter(|(t, _)| *t >= 0.1 * t_end || f.band.is_empty())
                    .flat_map(|(_, v)| [v.x, v.y])
                    .chain(late)
                    .chain(f.batch.iter().flat_map(|b| [b.x, b.y]))
                    .chain([f.theta.x, f.theta.y, f.reference.x, f.reference.y]),
            );
            lo..hi
        })
        .map_err(plot_err)?;
    c.configure_mesh()
        .x_desc("time since the first row (s)")
        .y_desc("β (1/m)")
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .draw()
        .map_err(plot_err)?;
    for (i, (col, name)) in [(BLUE, "β₁"), (ORANGE, "β₂")].into_iter().enumerate() {
        let pick = |v: &V2| if i == 0 { v.x } else { v.y };
        if !f.band.is_empty() {
            let upper =
                f.theta_track.iter().zip(f.band).map(|((t, v), (_, h))| (*t, pick(v) + pick(h)));
            let lower: Vec<(f64, f64)> = f
                .theta_track
                .iter()
                .zip(f.band)
                .map(|((t, v), (_, h))| (*t, pick(v) - pick(h)))
                .collect();
            let outline: Vec<(f64, f64)> = upper.chain(lower.into_iter().rev()).collect();
            c.draw_series([Polygon::new(outline, col.mix(0.2).filled())])
                .map_err(plot_err)?
                .label(format!("{name} 95 % band"))
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 4), (x + 18, y + 4)], col.mix(0.2).filled())
                });
        }
        if let Some(b) = f.batch {
            let v = pick(&b);
            c.draw_series(LineSeries::new([(0.0, v), (t_end, v)], col.mix(0.6).stroke_width(3)))
                .map_err(plot_err)?
                .label(format!("{name} batch MLE"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], col.mix(0.6).stroke_width(3))
                });
        }
        if !f.theta_track.is_empty() {
            c.draw_series(LineSeries::new(
                f.theta_track.iter().map(|(t, v)| (*t, pick(v))),
                col.stroke_width(2),
            ))
            .map_err(plot_err)?
            .label(format!("{name}(t)"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(2)));
        }
        let est = pick(&f.theta);
        c.draw_series(DashedLineSeries::new([(0.0, est), (t_end, est)], 6, 4, col.stroke_width(1)))
            .map_err(plot_err)?
            .label(format!("{name} estimate"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col));
        let r = pick(&f.reference);
        c.draw_series(LineSeries::new([(0.0, r), (t_end, r)], BLACK.stroke_width(1)))
            .map_err(plot_err)?;
    }
    draw_legend(&mut c, SeriesLabelPosition::UpperRight)?;
    Ok(())
}

/// Panel (d): the 95 % confidence ellipse of `Θ̂`.
fn ellipse_panel(f: &EstimateFigure, area: &Area) -> Result<()> {
    // (d) The ellipse.
    let pts = f.covariance.map(|cov| ellipse(f.theta, &cov)).unwrap_or_default();
    let (b10, b11) = span(pts.iter().map(|p| p.0).chain([f.theta.x, f.reference.x]));
    let (b20, b21) = span(pts.iter().map(|p| p.1).chain([f.theta.y, f.reference.y]));
    let mut c = ChartBuilder::on(area)
        .caption("95 % confidence ellipse", (FONT, 15))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(b10..b11, b20..b21)
        .map_err(plot_err)?;
    c.configure_mesh()
        .x_desc("β₁ (1/m)")
        .y_desc("β₂ (1/m)")
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 13))
        .draw()
        .map_err(plot_err)?;
    if !pts.is_empty() {
        c.draw_series(LineSeries::new(pts, BLUE.stroke_width(2)))
            .map_err(plot_err)?
            .label("95 % ellipse of Θ̂")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLUE.stroke_width(2)));
    }
    c.draw_series([Cross::new((f.theta.x, f.theta.y), 6, BLUE.stroke_width(2))])
        .map_err(plot_err)?
        .label("Θ̂")
        .legend(|(x, y)| Cross::new((x + 9, y), 5, BLUE.stroke_width(2)));
    c.draw_series([Circle::new((f.reference.x, f.reference.y), 5, RED.filled())])
        .map_err(plot_err)?
        .label("scenario's Θ (truth if simulated)")
        .legend(|(x, y)| Circle::new((x + 9, y), 5, RED.filled()));
    draw_legend(&mut c, SeriesLabelPosition::UpperLeft)?;
    Ok(())
}
