//! What the reproduction measures for one set of four cases: map statistics, the trench, and
//! the regressor's spectra, keyed by case.

use std::collections::BTreeMap;

use drifter::plane::V2;
use drifter::scenario::{Case, Scenario};
use drifter::simulate::{simulate_from, Trajectory};
use drifter::sweep::{superposition_basis, Grid, Summary, Sweep};

use super::scan::sweeps;
use crate::error::Result;
use crate::spectra::{spectrogram, Spectrogram, SpectrogramConfig};

/// What the study measures in one case.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseEvidence {
    /// Eq (27) statistics of the map.
    pub summary: Summary,
    /// Spearman rank correlation between distance from the predicted trench and convergence
    /// time over the converged points.
    pub trench_rank_correlation: f64,
    /// Median convergence time within one grid step of the trench over the median elsewhere.
    pub trench_speed_ratio: f64,
    /// Percentile (0–100) of the slowest grid corner's time among the map's converged times
    /// (`None` if that corner did not converge).
    pub far_corner_percentile: Option<f64>,
    /// Predicted trench direction (fast decay).
    pub trench_direction: V2,
    /// Spectral energy of `Φ22` in windows centred after 15 s over that in windows centred
    /// before 10 s.
    pub late_to_early_energy: f64,
    /// Largest spectral amplitude of `Φ22`.
    pub peak_phi22: f64,
    /// Centre time of the first window after the peak whose energy is below 10 % of the
    /// largest window energy, s.
    pub decay_time_s: Option<f64>,
    /// Smallest ratio of a longitudinal entry's RMS (Φ12, Φ22) to a lateral one's (Φ11, Φ21).
    pub longitudinal_to_lateral: f64,
    /// Bands of the early spectrum of `Φ22` (the windows centred at or before 10 s, amplitudes
    /// averaged over them): local maxima within [`BAND_FLOOR_DB`] of its peak.
    pub bands_phi22: usize,
    /// Half-power (−3 dB) width of the early spectrum's main peak, Hz: the contiguous bins
    /// around the peak at or above `peak / √2`, times the bin spacing.
    pub peak_width_hz: f64,
    /// The early spectrum's peak over its median amplitude.
    pub peak_to_median: f64,
    /// Largest lateral distance of the centre of mass from its start over the horizon, m.
    pub max_lateral_m: f64,
}

/// Evidence of every case.
pub type Evidence = BTreeMap<Case, CaseEvidence>;

/// A band of the early `Φ22` spectrum is a local maximum at most this far below its peak, dB.
/// The paper gives no threshold; −20 dB stays above the first sidelobe of a Hann window
/// (−31.5 dB), so a window's leakage is not counted as a band.
pub const BAND_FLOOR_DB: f64 = -20.0;

/// Spearman's rank correlation with mid-ranks for ties.
pub fn spearman(x: &[f64], y: &[f64]) -> f64 {
    fn ranks(v: &[f64]) -> Vec<f64> {
        let mut idx: Vec<usize> = (0..v.len()).collect();
        idx.sort_by(|&a, &b| v[a].total_cmp(&v[b]));
        let mut r = vec![0.0; v.len()];
        let mut k = 0;
        while k < idx.len() {
            let mut m = k;
            while m + 1 < idx.len() && v[idx[m + 1]] == v[idx[k]] {
                m += 1;
            }
            let rank = 0.5 * (k + m) as f64;
            for &i in &idx[k..=m] {
                r[i] = rank;
            }
            k = m + 1;
        }
        r
    }
    let (rx, ry) = (ranks(x), ranks(y));
    let n = x.len() as f64;
    let (mx, my) = (rx.iter().sum::<f64>() / n, ry.iter().sum::<f64>() / n);
    let cov: f64 = rx.iter().zip(&ry).map(|(a, b)| (a - mx) * (b - my)).sum();
    let vx: f64 = rx.iter().map(|a| (a - mx).powi(2)).sum();
    let vy: f64 = ry.iter().map(|b| (b - my).powi(2)).sum();
    cov / (vx * vy).sqrt()
}

fn median(v: Vec<f64>) -> f64 {
    Summary::from_times(v.len(), 0, v).median_s.unwrap_or(f64::NAN)
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// Measures every quantity the claims need, for the given cases.
pub fn evidence(scenarios: &BTreeMap<Case, Scenario>, grid: &Grid) -> Result<Evidence> {
    let sw = sweeps(scenarios, grid)?;
    scenarios.iter().map(|(&c, s)| Ok((c, case_evidence(s, &sw[&c], grid)?))).collect()
}

/// The map and trench part of one case's evidence, then the spectral part.
fn case_evidence(s: &Scenario, sweep: &Sweep, grid: &Grid) -> Result<CaseEvidence> {
    let step = (grid.beta1.hi - grid.beta1.lo) / (grid.beta1.n.max(2) - 1) as f64;
    let basis = superposition_basis(s)?;
    let trench = basis.trench(s.convergence.horizon_s);
    let star = s.theta_star();
    let (mut d, mut t, mut near, mut far) = (vec![], vec![], vec![], vec![]);
    for p in &sweep.points {
        if let Some(tc) = p.outcome.time_s() {
            let dist = trench.distance(&p.theta0, &star);
            d.push(dist);
            t.push(tc);
            if dist <= step {
                near.push(tc);
            } else {
                far.push(tc);
            }
        }
    }
    // The grid corner farthest from the trench.
    let corner = sweep
        .points
        .iter()
        .filter(|p| (p.i == 0 || p.i == grid.beta1.n - 1) && (p.j == 0 || p.j == grid.beta2.n - 1))
        .max_by(|a, b| {
            trench.distance(&a.theta0, &star).total_cmp(&trench.distance(&b.theta0, &star))
        })
        .expect("a grid has corners");
    let far_corner_percentile = corner
        .outcome
        .time_s()
        .map(|tc| 100.0 * t.iter().filter(|&&x| x < tc).count() as f64 / t.len() as f64);
    // Spectra of one recorded run from the scenario's own initial estimate.
    let mut rec = s.clone();
    rec.integrator.output_interval_s = 0.01;
    let traj = simulate_from(&rec, &rec.initial_estimate())?;
    let (spectral, early) = spectral_evidence(&traj)?;
    Ok(CaseEvidence {
        summary: sweep.summary(),
        trench_rank_correlation: if d.len() > 2 { spearman(&d, &t) } else { f64::NAN },
        trench_speed_ratio: median(near) / median(far),
        far_corner_percentile,
        trench_direction: trench.fast,
        late_to_early_energy: spectral.0,
        peak_phi22: spectral.1,
        decay_time_s: spectral.2,
        longitudinal_to_lateral: spectral.3,
        bands_phi22: early.0,
        peak_width_hz: early.1,
        peak_to_median: early.2,
        max_lateral_m: spectral.4,
    })
}

/// Bands, main-peak width (Hz) and peak-to-median ratio of the early part of the `Φ22`
/// spectrogram `sp` (windows centred at or before 10 s, amplitudes averaged over them).
fn early_spectrum_shape(sp: &Spectrogram) -> (usize, f64, f64) {
    let early: Vec<&Vec<f64>> =
        sp.times_s.iter().zip(&sp.amplitude).filter(|(t, _)| **t <= 10.0).map(|(_, a)| a).collect();
    let nf = sp.frequencies_hz.len();
    let avg: Vec<f64> = (0..nf)
        .map(|k| early.iter().map(|w| w[k]).sum::<f64>() / early.len().max(1) as f64)
        .collect();
    let (kmax, peak) =
        avg.iter().enumerate().fold((0, 0.0), |acc, (k, &a)| if a > acc.1 { (k, a) } else { acc });
    if peak <= 0.0 || nf < 3 {
        return (0, f64::NAN, f64::NAN);
    }
    let floor = peak * 10f64.powf(BAND_FLOOR_DB / 20.0);
    let bands = (0..nf)
        .filter(|&k| {
            let left = k == 0 || avg[k] > avg[k - 1];
            let right = k + 1 == nf || avg[k] > avg[k + 1];
            left && right && avg[k] >= floor
        })
        .count();
    let half = peak / std::f64::consts::SQRT_2;
    let lo = (0..=kmax).rev().take_while(|&k| avg[k] >= half).last().unwrap_or(kmax);
    let hi = (kmax..nf).take_while(|&k| avg[k] >= half).last().unwrap_or(kmax);
    let df = sp.frequencies_hz[1] - sp.frequencies_hz[0];
    let mut sorted = avg.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[nf / 2];
    (bands, (hi - lo + 1) as f64 * df, peak / median)
}

/// Late/early energy, peak, decay time, longitudinal/lateral ratio and lateral excursion; and
/// the early spectrum's shape ([`early_spectrum_shape`]).
#[allow(clippy::type_complexity)]
fn spectral_evidence(
    traj: &Trajectory,
) -> Result<((f64, f64, Option<f64>, f64, f64), (usize, f64, f64))> {
    let cfg = SpectrogramConfig::default();
    let time: Vec<f64> = traj.samples.iter().map(|x| x.t).collect();
    let x0 = traj.samples[0].plant.position.x;
    let max_lateral =
        traj.samples.iter().map(|x| (x.plant.position.x - x0).abs()).fold(0.0, f64::max);
    let entry =
        |i: usize, j: usize| -> Vec<f64> { traj.samples.iter().map(|x| x.phi[(i, j)]).collect() };
    let sp = spectrogram(&time, &entry(1, 1), &cfg)?;
    let energy: Vec<f64> = sp.amplitude.iter().map(|w| w.iter().map(|a| a * a).sum()).collect();
    let sum_where = |f: &dyn Fn(f64) -> bool| -> f64 {
        sp.times_s.iter().zip(&energy).filter(|(t, _)| f(**t)).map(|(_, e)| e).sum()
    };
    let late_to_early = sum_where(&|t| t >= 15.0) / sum_where(&|t| t <= 10.0);
    let (kmax, emax) =
        energy
            .iter()
            .enumerate()
            .fold((0, 0.0), |acc, (k, &e)| if e > acc.1 { (k, e) } else { acc });
    let decay = (kmax..energy.len()).find(|&k| energy[k] < 0.1 * emax).map(|k| sp.times_s[k]);
    let (l11, l21) = (rms(&entry(0, 0)), rms(&entry(1, 0)));
    let (g12, g22) = (rms(&entry(0, 1)), rms(&entry(1, 1)));
    Ok((
        (late_to_early, sp.max(), decay, g12.min(g22) / l11.max(l21), max_lateral),
        early_spectrum_shape(&sp),
    ))
}
