//! Estimating `Θ` from a recorded track ([`crate::io::track`]): the track becomes the core's
//! sampled record in the flow's frame, the logged rudder angles replace the scenario's input,
//! and the MLE (`drifter::mle`) or the EKF (`drifter::ekf`) runs on it. Also the other way: a
//! simulated track with the sampled measurement's noise, dropouts and clock jitter, so that
//! every estimate can be checked against a known truth.
//!
//! The scenario supplies everything but `Θ`: flow, geometry, the noise levels of the sensors and
//! the initial state at the first row (unless freed as a nuisance parameter of the MLE). The
//! first row's time is `t = 0`; its measured values are not used as the initial state (they are
//! noisy), only its position places the track when the fixes are lat/lon without an origin.

use drifter::ekf::{self, EkfTuning};
use drifter::identifiability::{Measured, Nuisance};
use drifter::input::{InputConfig, RudderInput, Table};
use drifter::measurement::{Measurement, Sampled};
use drifter::mle::{self, Record};
use drifter::plane::V2;
use drifter::scenario::Scenario;
use nalgebra::Matrix2;
use rand_core::{Rng, SeedableRng};

use crate::error::{Error, Result};
use crate::io::track::Track;

/// Length of the first stage of a long record's MLE fit, s (see [`estimate`]).
pub const PREFIX_S: f64 = 60.0;

/// The estimators `drifter estimate` offers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Method {
    /// Output-error maximum likelihood (Levenberg–Marquardt on the forward sensitivities).
    Mle,
    /// The extended Kalman filter on `(p, ṗ, θ, ω, Θ)`.
    Ekf,
}

/// The sensor model of a scenario: its sampled measurement, or the GNSS/IMU defaults.
pub fn sensor_of(s: &Scenario) -> Sampled {
    match s.measurement {
        Measurement::Sampled(m) => m,
        Measurement::Exact => Sampled::gnss_imu(0),
    }
}

/// How a simulated track is sampled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampling {
    /// Record length, s.
    pub horizon_s: f64,
    /// Probability that a sample is lost.
    pub dropout: f64,
    /// Clock jitter: each sample time moves by a uniform amount within ± this, s (less than
    /// half the period, so the order is kept).
    pub jitter_s: f64,
}

/// A track of `scenario`'s plant at its own `Θ*`, measured by `noise` (its rate, standard
/// deviations and seed), with the t = 0 row the noisy initial state and the rudder angles of the
/// scenario's input.
pub fn simulate_track(scenario: &Scenario, noise: &Sampled, sampling: Sampling) -> Result<Track> {
    let dt = noise.period_s();
    if !(sampling.dropout >= 0.0 && sampling.dropout < 1.0) {
        return Err(Error::invalid(format!(
            "--dropout must be in [0, 1), got {}",
            sampling.dropout
        )));
    }
    if !(sampling.jitter_s >= 0.0 && sampling.jitter_s < 0.5 * dt) {
        return Err(Error::invalid(format!(
            "--jitter-s must be in [0, {}) (half the sampling period), got {}",
            0.5 * dt,
            sampling.jitter_s
        )));
    }
    let n = (sampling.horizon_s / dt + 1e-9).floor() as usize;
    // Dropouts and jitter have their own stream, so that the noise of the kept samples does not
    // depend on them.
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(noise.seed ^ 0x5eed_d20f);
    let mut unit = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    let mut times = Vec::with_capacity(n);
    for k in 1..=n {
        let (drop, shift) = (unit(), unit());
        if drop < sampling.dropout {
            continue;
        }
        times.push(k as f64 * dt + sampling.jitter_s * (2.0 * shift - 1.0));
    }
    let record = mle::simulate_record_at(scenario, noise, Measured::ALL, &times)
        .map_err(|e| Error::study(scenario.name.clone(), e.to_string()))?;
    // The t = 0 row: the initial state, measured with its own draw of the noise.
    let i = &scenario.initial;
    let mut first = drifter::measurement::Sampled { seed: noise.seed ^ 0x1, ..*noise }.noise();
    let z0 = first.measure(&drifter::model::PlantState {
        position: V2::new(i.position_m[0], i.position_m[1]),
        velocity: V2::new(i.velocity_m_s[0], i.velocity_m_s[1]),
        heading: i.heading_rad,
        angular_velocity: i.angular_velocity_rad_s,
    });
    let mut t = vec![0.0];
    t.extend(&record.t);
    let mut position = vec![[z0.position.x, z0.position.y]];
    let mut velocity = vec![[z0.velocity.x, z0.velocity.y]];
    let mut heading = vec![z0.heading];
    let mut turn_rate = vec![z0.angular_velocity];
    for z in &record.z {
        position.push([z[0], z[1]]);
        velocity.push([z[2], z[3]]);
        heading.push(z[4]);
        turn_rate.push(z[5]);
    }
    let rudders = [
        t.iter().map(|&t| scenario.input.angle(0, t)).collect(),
        t.iter().map(|&t| scenario.input.angle(1, t)).collect(),
    ];
    Ok(Track {
        t,
        t_first: 0.0,
        position,
        velocity: Some(velocity),
        heading: Some(heading),
        turn_rate: Some(turn_rate),
        rudders,
        lat_lon: false,
        fixes: None,
    })
}

/// The scenario with the track's rudder angles as its input, and the record of the rows after
/// the first, ready for the estimators. `offset` is added to every position (to place a track
/// whose positions are relative to its first fix).
pub fn record_of(
    scenario: &Scenario,
    track: &Track,
    noise: &Sampled,
    offset: [f64; 2],
) -> Result<(Scenario, Record)> {
    if track.t.len() < 3 {
        return Err(Error::invalid(format!(
            "the track has {} rows; an estimate needs at least 3",
            track.t.len()
        )));
    }
    let mut s = scenario.clone();
    if s.rudders.len() != 2 {
        return Err(Error::invalid(
            "the scenario must have two rudders for a track's phi1_rad, phi2_rad",
        ));
    }
    let [lo, hi] = s.rudder_limits_rad;
    for (i, angles) in track.rudders.iter().enumerate() {
        if let Some(k) = angles.iter().position(|a| !(lo..=hi).contains(a)) {
            return Err(Error::invalid(format!(
                "row {}, column `phi{}_rad`: {} rad lies outside the scenario's rudder_limits_rad = [{lo}, {hi}] rad",
                k + 1,
                i + 1,
                angles[k]
            )));
        }
    }
    s.input =
        InputConfig::Table(Table { t_s: track.t.clone(), angles_rad: track.rudders.to_vec() });
    s.measurement = Measurement::Sampled(*noise);
    s.validate().map_err(|e| Error::invalid(format!("the track's rudder angles: {e}")))?;
    let measured = Measured {
        position: true,
        velocity: track.velocity.is_some(),
        heading: track.heading.is_some(),
        turn_rate: track.turn_rate.is_some(),
    };
    let mut record = Record { t: vec![], z: vec![], measured, noise: *noise };
    for k in 1..track.t.len() {
        let p = track.position[k];
        let v = track.velocity.as_ref().map_or([0.0; 2], |v| v[k]);
        record.t.push(track.t[k]);
        record.z.push([
            p[0] + offset[0],
            p[1] + offset[1],
            v[0],
            v[1],
            track.heading.as_ref().map_or(0.0, |h| h[k]),
            track.turn_rate.as_ref().map_or(0.0, |r| r[k]),
        ]);
    }
    Ok((s, record))
}

/// An estimate of `Θ` from a track.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// The method.
    pub method: Method,
    /// `Θ̂`.
    pub theta: V2,
    /// Its covariance (`None` if the information is singular).
    pub covariance: Option<Matrix2<f64>>,
    /// Estimated nuisance values ([`Nuisance::states`] order).
    pub nuisance: Vec<f64>,
    /// Whether the method reports success, and its words.
    pub converged: bool,
    /// Why it stopped.
    pub termination: String,
    /// `Θ̂(t_k)` for the EKF (empty for the MLE).
    pub theta_track: Vec<(f64, V2)>,
}

impl Estimate {
    /// Half-widths of the 95 % interval of each parameter (1.96 σ).
    pub fn half_width_95(&self) -> Option<[f64; 2]> {
        self.covariance.map(|c| [1.96 * c[(0, 0)].sqrt(), 1.96 * c[(1, 1)].sqrt()])
    }
}

/// Runs `method` on `record` of `scenario` from `theta0`.
pub fn estimate(
    scenario: &Scenario,
    record: &Record,
    theta0: &V2,
    method: Method,
    nuisance: Nuisance,
) -> Result<Estimate> {
    let fail = |e: drifter::identifiability::IdentifiabilityError| {
        Error::study(scenario.name.clone(), e.to_string())
    };
    match method {
        Method::Mle => {
            // A long record is fitted in two stages: its first PREFIX_S from `theta0`, then the
            // whole record from that estimate, which takes a few iterations instead of about
            // ten over the whole record.
            let mut start = *theta0;
            if record.t.last().is_some_and(|&t| t > 2.0 * PREFIX_S) {
                let k = record.t.partition_point(|&t| t <= PREFIX_S);
                let head = Record {
                    t: record.t[..k].to_vec(),
                    z: record.z[..k].to_vec(),
                    ..record.clone()
                };
                let f = mle::fit_with_nuisance(scenario, &head, theta0, nuisance).map_err(fail)?;
                if f.converged {
                    start = f.theta;
                }
            }
            let f = mle::fit_with_nuisance(scenario, record, &start, nuisance).map_err(fail)?;
            Ok(Estimate {
                method,
                theta: f.theta,
                covariance: f.covariance,
                nuisance: f.nuisance,
                converged: f.converged,
                termination: f.termination,
                theta_track: vec![],
            })
        }
        Method::Ekf => {
            if nuisance != Nuisance::NONE {
                return Err(Error::invalid("--estimate: the EKF takes the initial state as known; nuisance parameters are an option of --method mle"));
            }
            let tr = ekf::run(scenario, record, theta0, EkfTuning::rule(scenario)).map_err(fail)?;
            let theta = *tr.theta.last().ok_or_else(|| Error::invalid("empty record"))?;
            Ok(Estimate {
                method,
                theta,
                covariance: tr.covariance.last().copied(),
                nuisance: vec![],
                converged: theta.iter().all(|v| v.is_finite()),
                termination: "filtered every sample".into(),
                theta_track: tr.t.iter().copied().zip(tr.theta.iter().copied()).collect(),
            })
        }
    }
}

/// The RMS of one measured quantity's residuals, with its name and unit (e.g. `position_m`).
pub type ResidualRms = (&'static str, f64);

/// The model's output at the record's times for `Θ̂` (and its nuisance values), and the RMS of
/// the raw residuals per measured quantity: position (m), velocity (m/s), heading (rad), turn
/// rate (rad/s).
pub fn residuals(
    scenario: &Scenario,
    record: &Record,
    est: &Estimate,
    nuisance: Nuisance,
) -> Result<(Vec<[f64; 6]>, Vec<ResidualRms>)> {
    let mut s = mle::with_theta(scenario, &est.theta)
        .ok_or_else(|| Error::invalid("Θ̂ gives a non-positive rudder area"))?;
    let free = nuisance.states();
    for (j, &r) in free.iter().enumerate() {
        match r {
            2 | 3 => s.initial.velocity_m_s[r - 2] = est.nuisance[j],
            _ => s.initial.heading_rad = est.nuisance[j],
        }
    }
    if nuisance.flow_speed {
        s.flow = drifter::identifiability::with_flow_speed(&s.flow, est.nuisance[free.len()]);
    }
    let model = mle::model_output(&s, &record.t)
        .map_err(|e| Error::study(s.name.clone(), e.to_string()))?;
    let m = record.measured;
    let mut out = Vec::new();
    let rms = |rows: &[usize]| {
        let n = record.t.len() * rows.len();
        let sq: f64 = record
            .z
            .iter()
            .zip(&model)
            .map(|(z, y)| rows.iter().map(|&r| (z[r] - y[r]).powi(2)).sum::<f64>())
            .sum();
        (sq / n as f64).sqrt()
    };
    if m.position {
        out.push(("position_m", rms(&[0, 1])));
    }
    if m.velocity {
        out.push(("velocity_m_s", rms(&[2, 3])));
    }
    if m.heading {
        out.push(("heading_rad", rms(&[4])));
    }
    if m.turn_rate {
        out.push(("turn_rate_rad_s", rms(&[5])));
    }
    Ok((model, out))
}
