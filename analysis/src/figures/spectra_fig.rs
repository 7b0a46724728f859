//! Fig 7: sliding-window amplitude spectra of the regressor entries against time.

use std::path::Path;

use drifter::scenario::Case;
use plotters::prelude::*;

use super::common::{
    case_title, colour_bar, colour_bar_range, draw_cells, nice_ceiling, plot_err, viridis, FONT,
};
use super::FigureSpec;
use crate::error::Result;
use crate::io::data::read_table;
use crate::spectra::{spectrogram, Spectrogram, SpectrogramConfig};

/// Regressor entries, as (column in the trajectory table, label).
const ELEMENTS: [(&str, &str); 4] =
    [("Phi11", "Φ₁₁"), ("Phi12", "Φ₁₂"), ("Phi21", "Φ₂₁"), ("Phi22", "Φ₂₂")];

fn spectra_of(data: &Path, spec: &FigureSpec, column: &str) -> Result<Vec<(Case, Spectrogram)>> {
    let cfg = SpectrogramConfig::default();
    Case::ALL
        .iter()
        .zip(&spec.inputs)
        .map(|(&case, input)| {
            let t = read_table(&data.join(input))?;
            let s = spectrogram(&t.f64s_dense("t_s")?, &t.f64s_dense(column)?, &cfg)?;
            Ok((case, s))
        })
        .collect()
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    s: &Spectrogram,
    colour: &dyn Fn(f64) -> RGBColor,
    title: &str,
    font: u32,
) -> Result<()> {
    let (t0, t1) = (s.times_s[0], s.times_s[s.times_s.len() - 1]);
    let f1 = s.frequencies_hz[s.frequencies_hz.len() - 1];
    let dt = if s.times_s.len() > 1 { s.times_s[1] - s.times_s[0] } else { 1.0 };
    let df = s.frequencies_hz[1] - s.frequencies_hz[0];
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, font + 2))
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(t0 - dt / 2.0..t1 + dt / 2.0, -df / 2.0..f1 + df / 2.0)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("window centre time (s)")
        .y_desc("frequency (Hz)")
        .label_style((FONT, font))
        .axis_desc_style((FONT, font + 1))
        .draw()
        .map_err(plot_err)?;
    draw_cells(
        &mut chart,
        (t0 - dt / 2.0, t1 + dt / 2.0),
        (-df / 2.0, f1 + df / 2.0),
        (s.times_s.len(), s.frequencies_hz.len()),
        |w, k, _, _| colour(s.amplitude[w][k]),
    )
}

/// Lower end of the decibel scale of `fig7-spectra-phi22-db`, dB below each panel's peak.
pub const DB_FLOOR: f64 = -60.0;

/// How one panel of a `Φ₂₂` figure is coloured: the panel's colour of an amplitude, and its
/// colour bar.
trait PanelScale {
    fn colour(&self, amplitude: f64) -> RGBColor;
    fn bar<DB: DrawingBackend>(&self, area: &DrawingArea<DB, plotters::coord::Shift>)
        -> Result<()>;
}

/// Linear from 0 to a rounded-up peak, in m²/s².
struct Linear(f64);

impl PanelScale for Linear {
    fn colour(&self, a: f64) -> RGBColor {
        viridis(a / self.0)
    }
    fn bar<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<()> {
        colour_bar(area, self.0, "amplitude of Φ₂₂ (m²/s²)")
    }
}

/// Decibels below the panel's peak, from [`DB_FLOOR`] to 0 dB.
struct Decibels(f64);

impl PanelScale for Decibels {
    fn colour(&self, a: f64) -> RGBColor {
        let peak = self.0;
        let db = if a > 0.0 && peak > 0.0 { 20.0 * (a / peak).log10() } else { DB_FLOOR };
        viridis((db.max(DB_FLOOR) - DB_FLOOR) / -DB_FLOOR)
    }
    fn bar<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<()> {
        colour_bar_range(area, (DB_FLOOR, 0.0), "amplitude of Φ₂₂ (dB re panel peak)")
    }
}

/// The four cases' `Φ₂₂` spectra, 2 × 2 under `heading`, each panel on its own scale.
fn draw_phi22_panels<S: PanelScale>(
    spec: &FigureSpec,
    data: &Path,
    out: &Path,
    heading: &str,
    scale: impl Fn(&Spectrogram) -> S,
) -> Result<()> {
    let spectra = spectra_of(data, spec, "Phi22")?;
    let root = SVGBackend::new(out, (1200, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (title, body) = root.split_vertically(50);
    title
        .draw(&Text::new(heading, (20, 12), (FONT, 20).into_font().style(FontStyle::Bold)))
        .map_err(plot_err)?;
    for ((case, s), area) in spectra.iter().zip(body.split_evenly((2, 2))) {
        let sc = scale(s);
        let (plot, bar) = area.split_horizontally(500);
        panel(&plot, s, &|a| sc.colour(a), case_title(*case), 14)?;
        sc.bar(&bar)?;
    }
    root.present().map_err(plot_err)
}

/// `Φ₂₂` for the four cases, 2 × 2, each panel on its own colour scale (the peaks differ by a
/// factor of five between cases, so a shared scale leaves three panels nearly uniform);
/// `fig7-spectra-all` compares sizes on one scale.
pub fn draw_phi22(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    draw_phi22_panels(
        spec,
        data,
        out,
        "Fig 7 · amplitude spectrum of Φ₂₂ in sliding 10-s windows (each panel on its own scale)",
        |s| Linear(nice_ceiling(s.max())),
    )
}

/// [`draw_phi22`] in decibels, `20 log₁₀(a / a_max)` of each panel's own peak, from
/// [`DB_FLOOR`] to 0 dB: weak bands that the linear scale leaves dark become visible, so the
/// "banded structure" and the "sharper peaks" the paper reads off its Fig 7 can be judged.
pub fn draw_phi22_db(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    draw_phi22_panels(
        spec,
        data,
        out,
        "Fig 7 in dB · amplitude spectrum of Φ₂₂ in sliding 10-s windows, dB below each panel's peak",
        |s| Decibels(s.max()),
    )
}

/// All four entries of `Φ` for the four cases (rows: cases, columns: entries), one colour
/// scale, so the sizes of the entries can be compared.
pub fn draw_all(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    let mut rows = Vec::new();
    for (col, _) in ELEMENTS {
        rows.push(spectra_of(data, spec, col)?);
    }
    let vmax = nice_ceiling(rows.iter().flatten().map(|(_, s)| s.max()).fold(0.0, f64::max));
    let root = SVGBackend::new(out, (1600, 1300)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (title, body) = root.split_vertically(50);
    title
        .draw(&Text::new(
            "Fig 7, all entries · amplitude spectra of Φᵢⱼ in sliding 10-s windows (rows: cases; columns: entries)",
            (20, 12),
            (FONT, 20).into_font().style(FontStyle::Bold),
        ))
        .map_err(plot_err)?;
    let (grid, bar) = body.split_horizontally(1480);
    let areas = grid.split_evenly((4, 4));
    for (c, case) in Case::ALL.iter().enumerate() {
        for (e, (_, label)) in ELEMENTS.iter().enumerate() {
            let s = &rows[e][c].1;
            let colour = |a: f64| viridis(a / vmax);
            panel(&areas[c * 4 + e], s, &colour, &format!("{label} · {}", case.name()), 12)?;
        }
    }
    colour_bar(&bar, vmax, "amplitude (m²/s²)")?;
    root.present().map_err(plot_err)
}
