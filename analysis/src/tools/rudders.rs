//! A track's rudder angles between its rows: held, linear or a natural cubic spline, as the
//! table of rudder angles the model of an estimate reads.

use drifter::input::{RudderInput, Table};

use crate::io::track::Track;

/// How the rudder angles are read between a track's rows. The model must feel the input the
/// drifter felt: a smooth schedule logged every `h` and read linearly errs by about `φ̈ h²/8`,
/// which biases Θ̂ (by about half the Cramér–Rao bound for eq (28) at 10 Hz); a cubic spline
/// errs by `O(h⁴)`. Commands that were held between rows (piecewise-constant schedules) are
/// exact only with `Hold`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RudderInterpolation {
    /// Each row's angles held until the next row.
    Hold,
    /// Straight lines between rows.
    Linear,
    /// A natural cubic spline through the rows (for smooth schedules; overshoots at steps).
    Cubic,
}

/// Where the model of an estimate takes its rudder angles from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RudderSource {
    /// The track's logged angles, read between rows as the interpolation says.
    Track(RudderInterpolation),
    /// The scenario's own `[input]`, for a log of a known program: the model then feels exactly
    /// the programmed schedule, and the logged angles are only compared with it
    /// ([`scenario_mismatch`]).
    Scenario,
}

impl RudderInterpolation {
    /// The order `p` of the reading's error in the row interval `h` for a smooth schedule
    /// (`O(hᵖ)`), or `None` for `Hold`, which is exact for held commands and not meant for
    /// smooth ones.
    pub fn order(self) -> Option<i32> {
        match self {
            RudderInterpolation::Hold => None,
            RudderInterpolation::Linear => Some(2),
            RudderInterpolation::Cubic => Some(4),
        }
    }
}

/// Largest difference between the track's logged angles and the scenario's `[input]` at the
/// track's rows: `(difference in rad, row (1-based, as the file counts data rows), rudder
/// (1 or 2))`.
pub fn scenario_mismatch(track: &Track, input: &impl RudderInput) -> (f64, usize, usize) {
    let mut worst = (0.0, 1, 1);
    for (i, angles) in track.rudders.iter().enumerate() {
        for (k, (&t, &a)) in track.t.iter().zip(angles).enumerate() {
            let d = (a - input.angle(i, t)).abs();
            if d > worst.0 {
                worst = (d, k + 1, i + 1);
            }
        }
    }
    worst
}

/// The track with every other row (its first and last kept): the same log at twice the
/// interval, for the reading's error estimate.
pub fn every_other_row(track: &Track) -> Track {
    let n = track.t.len();
    let keep: Vec<usize> = (0..n).filter(|&k| k % 2 == 0 || k + 1 == n).collect();
    let pick = |v: &[f64]| keep.iter().map(|&k| v[k]).collect::<Vec<_>>();
    Track {
        t: pick(&track.t),
        rudders: [pick(&track.rudders[0]), pick(&track.rudders[1])],
        position: keep.iter().map(|&k| track.position[k]).collect(),
        velocity: None,
        heading: None,
        turn_rate: None,
        fixes: None,
        t_first: track.t_first,
        lat_lon: track.lat_lon,
    }
}

/// Points per row interval at which the cubic spline is tabulated (linear between them): the
/// tabulation adds `φ̈ (h/16)²/8`, 1/256 of the linear reading's error.
const SPLINE_POINTS: usize = 16;

/// The track's rudder angles as a table the model reads linearly, for `interpolation`; angles
/// are clamped to `limits` (a spline may overshoot a step).
pub fn rudder_table(track: &Track, interpolation: RudderInterpolation, limits: [f64; 2]) -> Table {
    let t = &track.t;
    match interpolation {
        RudderInterpolation::Linear => Table { t_s: t.clone(), angles_rad: track.rudders.to_vec() },
        RudderInterpolation::Hold => {
            let mut t_s = Vec::with_capacity(2 * t.len());
            for k in 0..t.len() {
                t_s.push(t[k]);
                if k + 1 < t.len() {
                    t_s.push(t[k + 1] - 1e-9 * (t[k + 1] - t[k]));
                }
            }
            let angles_rad =
                track.rudders.iter().map(|a| (0..t_s.len()).map(|j| a[j / 2]).collect()).collect();
            Table { t_s, angles_rad }
        }
        RudderInterpolation::Cubic => {
            let mut t_s = Vec::with_capacity(SPLINE_POINTS * t.len());
            for k in 0..t.len() - 1 {
                for j in 0..SPLINE_POINTS {
                    t_s.push(t[k] + (t[k + 1] - t[k]) * j as f64 / SPLINE_POINTS as f64);
                }
            }
            t_s.push(t[t.len() - 1]);
            let angles_rad = track
                .rudders
                .iter()
                .map(|a| {
                    let m = natural_spline_second_derivatives(t, a);
                    let mut k = 0;
                    t_s.iter()
                        .map(|&x| {
                            while k + 2 < t.len() && x > t[k + 1] {
                                k += 1;
                            }
                            spline_at(t, a, &m, k, x).clamp(limits[0], limits[1])
                        })
                        .collect()
                })
                .collect();
            Table { t_s, angles_rad }
        }
    }
}

/// Second derivatives `M_k` of the natural cubic spline through `(t_k, y_k)` (`M_0 = M_n = 0`),
/// by the tridiagonal (Thomas) solve.
fn natural_spline_second_derivatives(t: &[f64], y: &[f64]) -> Vec<f64> {
    let n = t.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let (mut c, mut d) = (vec![0.0; n], vec![0.0; n]);
    for i in 1..n - 1 {
        let a = h[i - 1];
        let b = 2.0 * (h[i - 1] + h[i]);
        let r = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
        let den = b - a * c[i - 1];
        c[i] = h[i] / den;
        d[i] = (r - a * d[i - 1]) / den;
    }
    for i in (1..n - 1).rev() {
        m[i] = d[i] - c[i] * m[i + 1];
    }
    m
}

/// The natural cubic spline of [`natural_spline_second_derivatives`] at `x` in interval `k`.
fn spline_at(t: &[f64], y: &[f64], m: &[f64], k: usize, x: f64) -> f64 {
    let h = t[k + 1] - t[k];
    let (a, b) = ((t[k + 1] - x) / h, (x - t[k]) / h);
    a * y[k] + b * y[k + 1] + ((a * a * a - a) * m[k] + (b * b * b - b) * m[k + 1]) * h * h / 6.0
}
