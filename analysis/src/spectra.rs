//! Sliding-window amplitude spectra of the regressor entries (Section 4.3, Fig 7), with rustfft.
//!
//! The paper gives only the window length (10 s). Everything else is a named parameter of
//! [`SpectrogramConfig`] with these defaults, chosen so that the 0–2 Hz band the filter
//! `1/Λ(s)` passes is resolved smoothly (the regressor's content lies below 0.5 Hz):
//!
//! * the record is resampled by taking every k-th sample, to 20 Hz (`sample_rate_hz`): `Φ` is
//!   the output of the low-pass `1/Λ(s)`, whose gain at 10 Hz is 2.5·10⁻⁴, so the resampling
//!   folds back no visible content;
//! * Hann window (`window`), which keeps the leakage of the large start-up transient out of
//!   neighbouring bins better than a rectangular one;
//! * hop 0.25 s between windows (`hop_s`), i.e. 97.5 % overlap;
//! * the window mean is removed before the transform (`remove_mean`), so the slowly varying
//!   level of `Φ` does not swamp the oscillations;
//! * zero-padding to 1024 points (`fft_len`), 0.0195 Hz between plotted frequencies, up to
//!   1 Hz (`max_frequency_hz`);
//! * the spectrum is the single-sided amplitude `2 |X(f)| / Σ w`, in the units of `Φ`
//!   (m²/s²), and is plotted against the window's centre time.

use rustfft::{num_complex::Complex, FftPlanner};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Window function.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Window {
    /// `w[n] = sin²(π n / (N − 1))`.
    Hann,
    /// `w[n] = 1`.
    Rectangular,
}

/// Parameters of the sliding-window spectrum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpectrogramConfig {
    /// Window length, s (paper: 10).
    pub window_s: f64,
    /// Time between window starts, s.
    pub hop_s: f64,
    /// Sample rate the record is reduced to before the transform, Hz.
    pub sample_rate_hz: f64,
    /// Window function.
    pub window: Window,
    /// Subtract each window's mean before the transform.
    pub remove_mean: bool,
    /// FFT length after zero-padding (≥ window samples).
    pub fft_len: usize,
    /// Highest frequency kept, Hz.
    pub max_frequency_hz: f64,
}

impl Default for SpectrogramConfig {
    fn default() -> Self {
        SpectrogramConfig {
            window_s: 10.0,
            hop_s: 0.25,
            sample_rate_hz: 20.0,
            window: Window::Hann,
            remove_mean: true,
            fft_len: 1024,
            max_frequency_hz: 1.0,
        }
    }
}

/// Amplitude spectra over time.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrogram {
    /// Centre time of each window, s.
    pub times_s: Vec<f64>,
    /// Frequencies, Hz.
    pub frequencies_hz: Vec<f64>,
    /// `amplitude[w][f]`.
    pub amplitude: Vec<Vec<f64>>,
}

impl Spectrogram {
    /// Largest amplitude.
    pub fn max(&self) -> f64 {
        self.amplitude.iter().flatten().copied().fold(0.0, f64::max)
    }
}

/// The spectrogram of `signal` sampled at times `t` (uniform spacing).
pub fn spectrogram(t: &[f64], signal: &[f64], cfg: &SpectrogramConfig) -> Result<Spectrogram> {
    if t.len() < 2 || t.len() != signal.len() {
        return Err(Error::invalid(
            "spectrogram needs a uniformly sampled record of at least two samples",
        ));
    }
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    let step = ((1.0 / cfg.sample_rate_hz) / dt).round().max(1.0) as usize;
    let fs = 1.0 / (dt * step as f64);
    let x: Vec<f64> = signal.iter().step_by(step).copied().collect();
    let n = (cfg.window_s * fs).round() as usize;
    let hop = ((cfg.hop_s * fs).round() as usize).max(1);
    if n < 2 || n > x.len() || cfg.fft_len < n {
        return Err(Error::invalid(format!(
            "window of {n} samples does not fit a record of {} samples / FFT length {}",
            x.len(),
            cfg.fft_len
        )));
    }
    let w: Vec<f64> = (0..n)
        .map(|k| match cfg.window {
            Window::Hann => (std::f64::consts::PI * k as f64 / (n - 1) as f64).sin().powi(2),
            Window::Rectangular => 1.0,
        })
        .collect();
    let w_sum: f64 = w.iter().sum();
    let fft = FftPlanner::new().plan_fft_forward(cfg.fft_len);
    let df = fs / cfg.fft_len as f64;
    let bins = ((cfg.max_frequency_hz / df).floor() as usize + 1).min(cfg.fft_len / 2 + 1);
    let t0 = t[0];
    let mut out = Spectrogram {
        times_s: Vec::new(),
        frequencies_hz: (0..bins).map(|k| k as f64 * df).collect(),
        amplitude: Vec::new(),
    };
    let mut buf = vec![Complex::new(0.0, 0.0); cfg.fft_len];
    let mut start = 0;
    while start + n <= x.len() {
        let seg = &x[start..start + n];
        let mean = if cfg.remove_mean { seg.iter().sum::<f64>() / n as f64 } else { 0.0 };
        for (k, b) in buf.iter_mut().enumerate() {
            *b = Complex::new(if k < n { (seg[k] - mean) * w[k] } else { 0.0 }, 0.0);
        }
        fft.process(&mut buf);
        out.amplitude.push(
            (0..bins)
                .map(|k| {
                    let one_sided = if k == 0 { 1.0 } else { 2.0 };
                    one_sided * buf[k].norm() / w_sum
                })
                .collect(),
        );
        out.times_s.push(t0 + (start as f64 + 0.5 * (n - 1) as f64) / fs);
        start += hop;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sinusoid_peaks_at_its_frequency_with_its_amplitude() {
        let t: Vec<f64> = (0..3001).map(|k| k as f64 * 0.01).collect();
        let x: Vec<f64> =
            t.iter().map(|t| 0.3 * (2.0 * std::f64::consts::PI * 0.5 * t).sin() + 2.0).collect();
        let s = spectrogram(&t, &x, &SpectrogramConfig::default()).unwrap();
        assert_eq!(s.times_s.len(), 81);
        assert!((s.times_s[0] - 4.975).abs() < 1e-9, "{}", s.times_s[0]);
        for row in &s.amplitude {
            let (k, &peak) = row.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap();
            assert!((s.frequencies_hz[k] - 0.5).abs() < 0.02, "peak at {}", s.frequencies_hz[k]);
            assert!((peak - 0.3).abs() < 0.01, "amplitude {peak}");
            // The mean (2.0) was removed.
            assert!(row[0] < 0.01);
        }
    }
}
