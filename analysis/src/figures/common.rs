//! Shared plotting pieces: fonts, colour scale, colour bar, case titles.

use std::sync::Once;

use crate::error::{Error, Result};
use drifter::scenario::Case;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::register_font;

/// The one categorical palette of every figure (the ten colours of Tableau's `tab10`), in order:
/// blue, orange, green, red, purple, brown, pink, grey, olive, cyan.
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(0x1F, 0x77, 0xB4),
    RGBColor(0xFF, 0x7F, 0x0E),
    RGBColor(0x2C, 0xA0, 0x2C),
    RGBColor(0xD6, 0x27, 0x28),
    RGBColor(0x94, 0x67, 0xBD),
    RGBColor(0x8C, 0x56, 0x4B),
    RGBColor(0xE3, 0x77, 0xC2),
    RGBColor(0x7F, 0x7F, 0x7F),
    RGBColor(0xBC, 0xBD, 0x22),
    RGBColor(0x17, 0xBE, 0xCF),
];
/// [`PALETTE`]'s blue.
pub const BLUE: RGBColor = PALETTE[0];
/// [`PALETTE`]'s orange.
pub const ORANGE: RGBColor = PALETTE[1];
/// [`PALETTE`]'s green.
pub const GREEN: RGBColor = PALETTE[2];
/// [`PALETTE`]'s red.
pub const RED: RGBColor = PALETTE[3];
/// [`PALETTE`]'s purple.
pub const PURPLE: RGBColor = PALETTE[4];
/// [`PALETTE`]'s olive.
pub const OLIVE: RGBColor = PALETTE[8];
/// [`PALETTE`]'s cyan.
pub const CYAN: RGBColor = PALETTE[9];

/// Font family used everywhere. Text is laid out with DejaVu Sans metrics, embedded in the
/// binary, so the SVG bytes do not depend on the fonts a machine has installed.
pub const FONT: &str = "sans-serif";

static FONTS: Once = Once::new();

/// Registers the embedded DejaVu Sans for [`FONT`].
pub fn register_fonts() {
    FONTS.call_once(|| {
        let _ = register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Error text of a plotting failure.
pub fn plot_err<E: std::fmt::Debug>(e: E) -> Error {
    Error::invalid(format!("plotting: {e:?}"))
}

/// Viridis colour of `x ∈ [0, 1]` (perceptually uniform and monotone in lightness, so it reads
/// in greyscale too).
pub fn viridis(x: f64) -> RGBColor {
    let c = ViridisRGB::get_color(x.clamp(0.0, 1.0));
    RGBColor(c.0, c.1, c.2)
}

/// Human-readable description of a case.
pub fn case_title(case: Case) -> &'static str {
    match case {
        Case::ParabolicConstant => "parabolic flow, constant rudders (eq 26)",
        Case::ParabolicSinusoidal => "parabolic flow, sinusoidal rudders (eq 28)",
        Case::UniformConstant => "uniform flow, constant rudders (eq 26)",
        Case::UniformSinusoidal => "uniform flow, sinusoidal rudders (eq 28)",
    }
}

/// Draws a vertical colour bar for values `0..=vmax` with `label` along it.
pub fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    vmax: f64,
    label: &str,
) -> Result<()> {
    colour_bar_range(area, (0.0, vmax), label)
}

/// [`colour_bar`] from `lo` to `hi` (e.g. −60 to 0 dB).
pub fn colour_bar_range<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (lo, hi): (f64, f64),
    label: &str,
) -> Result<()> {
    let mut chart = ChartBuilder::on(area)
        .margin_top(40)
        .margin_bottom(60)
        .margin_right(10)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .disable_y_mesh()
        .disable_x_axis()
        .y_desc(label)
        .y_label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(plot_err)?;
    let steps = 256;
    draw_cells(&mut chart, (0.0, 1.0), (lo, hi), (1, steps), |_, iy, _, _| {
        viridis((iy as f64 + 0.5) / steps as f64)
    })
}

/// The colour-bar maximum for data whose largest value is `x`: the smallest of 1, 1.2, 1.5, 2,
/// 2.5, 3, 4, 5, 6, 7, 8, 9 and 10 times a power of ten at or above `x` (8.17 s → 9 s), so the
/// bar ends within 25 % of the data and on a round number.
pub fn nice_ceiling(x: f64) -> f64 {
    if x <= 0.0 || !x.is_finite() {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    for m in [1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0] {
        if m * p >= x {
            return m * p;
        }
    }
    10.0 * p
}

/// Fills the plotting area of `chart`, spanning `x` and `y` in data coordinates, with an
/// `nx × ny` grid of cells coloured by `colour(ix, iy, u, v)` (cell indices, then pixel
/// coordinates for patterns). The cells are drawn as one embedded PNG with one pixel per
/// screen pixel, not as thousands of SVG rectangles.
pub fn draw_cells<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    x: (f64, f64),
    y: (f64, f64),
    (nx, ny): (usize, usize),
    colour: impl Fn(usize, usize, u32, u32) -> RGBColor,
) -> Result<()> {
    let (px0, py0) = chart.backend_coord(&(x.0, y.1));
    let (px1, py1) = chart.backend_coord(&(x.1, y.0));
    let (w, h) = ((px1 - px0).max(1) as u32, (py1 - py0).max(1) as u32);
    let mut buf = Vec::with_capacity((w * h * 3) as usize);
    for v in 0..h {
        let iy = ny - 1 - ((((v as f64 + 0.5) / h as f64) * ny as f64) as usize).min(ny - 1);
        for u in 0..w {
            let ix = ((((u as f64 + 0.5) / w as f64) * nx as f64) as usize).min(nx - 1);
            let c = colour(ix, iy, u, v);
            buf.extend_from_slice(&[c.0, c.1, c.2]);
        }
    }
    let image = BitMapElement::with_owned_buffer((x.0, y.1), (w, h), buf)
        .ok_or_else(|| Error::invalid("heat-map buffer of the wrong size"))?;
    chart.plotting_area().draw(&image).map_err(plot_err)
}

/// Draws the series legend of `chart` at `position` in the project's style.
pub fn draw_legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font((FONT, 13))
        .draw()
        .map_err(plot_err)
}
