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

use drifter::estimator::EstimatorConfig;
use drifter::identify::mle::{self, Termination};
use drifter::identify::verdict::{self, GlobalSearch};
use drifter::identify::{model_output, simulate_record_at, Record};
use drifter::identify::{EstimatorKind, Measured, Nuisance, OnlineKind};
use drifter::input::{InputConfig, RudderInput};
use drifter::measurement::{Measurement, Sampled};
use drifter::plane::V2;
use drifter::scenario::Scenario;
use nalgebra::Matrix2;
use rand_core::{Rng, SeedableRng};

use crate::error::{Error, Result};
use crate::io::track::Track;
pub use crate::tools::reading::{
    reading_error, verdict_of, ReadingError, READING_BIAS_SOURCE, READING_TOLERANCE,
};
use crate::tools::rudders::rudder_table;
pub use crate::tools::rudders::{RudderInterpolation, RudderSource};

/// Length of the first stage of a long record's MLE fit, s; each later stage is ten times longer
/// (see [`estimate`]).
pub const PREFIX_S: f64 = 60.0;

/// Relative tolerance of a long record's MLE stages (`drifter::identify::mle::fit_with_tolerance`): on a
/// one-hour, 10-Hz record Θ̂'s standard deviation is about 4e-5 of |Θ|, so a step of 1e-10 of
/// it is 4e-6 σ. Records up to 2 PREFIX_S keep the crate's default.
pub const LONG_TOL: f64 = 1e-10;

/// The estimators `drifter estimate` offers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Output-error maximum likelihood (Levenberg–Marquardt on the forward sensitivities).
    Mle,
    /// A recursive estimator of `drifter::identify` on `(p, ṗ, θ, ω, Θ)`: the EKF, the
    /// iterated EKF, the unscented KF or the moving-horizon MLE.
    Online(OnlineKind),
    /// An adaptation law of `drifter::estimator`, replayed on the logged samples
    /// (`drifter::simulate::replay`).
    Law(EstimatorConfig),
}

impl Method {
    /// `mle`, a recursive estimator (`ekf`, `iekf`, `ukf`, `mhe`), `law` (the scenario's own
    /// `[estimator]`), or a law's kebab-case name (the scenario's gains if it names the same
    /// law, else the law's documented defaults).
    pub fn parse(name: &str, scenario: &Scenario) -> Result<Method> {
        if let Some(kind) = OnlineKind::parse(name) {
            return Ok(Method::Online(kind));
        }
        match (EstimatorKind::parse(name), name) {
            (Some(EstimatorKind::Mle), _) => Ok(Method::Mle),
            (Some(EstimatorKind::Ekf), _) => Ok(Method::Online(OnlineKind::Ekf)),
            (None, "law") => Ok(Method::Law(scenario.estimator)),
            (None, n) if n == scenario.estimator.name() => Ok(Method::Law(scenario.estimator)),
            (None, n) => EstimatorConfig::by_name(n).map(Method::Law).ok_or_else(|| {
                let laws: Vec<_> =
                    EstimatorConfig::all_defaults().iter().map(|e| e.name()).collect();
                Error::invalid(format!(
                    "--method: unknown estimator `{n}`; choose mle, ekf, iekf, ukf, mhe, law (the scenario's own) or one of {}",
                    laws.join(", ")
                ))
            }),
        }
    }

    /// The name, as `--method` takes it.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Mle => EstimatorKind::Mle.name(),
            Method::Online(kind) => kind.name(),
            Method::Law(e) => e.name(),
        }
    }
}

/// The 2 % settling time of `Λ(s)` of eq (11), s: the time its slowest mode takes to fall to
/// 2 % (`ln 50 / |Re p|` for the pole `p` nearest the imaginary axis); 7.8 s for eq (25). A law
/// replayed on a shorter track still carries its filters' start-up transient.
pub fn settling_time_s(lambda: &drifter::filter::Lambda) -> f64 {
    let (a, b) = (lambda.lambda1, lambda.lambda2);
    let disc = a * a - 4.0 * b;
    // Real part of the slower root of s² + a s + b.
    let slow = if disc >= 0.0 { 0.5 * (a - disc.sqrt()) } else { 0.5 * a };
    50f64.ln() / slow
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
    let record = simulate_record_at(scenario, noise, Measured::ALL, &times)
        .map_err(Error::of(scenario.name.clone()))?;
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

/// The scenario with the rudder angles `rudders` says as its input (the track's, read between
/// rows as its interpolation says, or the scenario's own), and the record of the rows after the
/// first, ready for the estimators.
/// `offset` is added to every position (to place a track whose positions are relative to its
/// first fix).
pub fn record_of(
    scenario: &Scenario,
    track: &Track,
    noise: &Sampled,
    offset: [f64; 2],
    rudders: RudderSource,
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
    if let RudderSource::Track(interpolation) = rudders {
        s.input = InputConfig::Table(rudder_table(track, interpolation, [lo, hi]));
    }
    s.measurement = Measurement::Sampled(*noise);
    s.validate().map_err(|e| Error::invalid(format!("the track's rudder angles: {e}")))?;
    let settle = settling_time_s(&s.filter);
    let length = track.t.last().copied().unwrap_or(0.0);
    if length < settle {
        return Err(Error::invalid(format!(
            "row {}, column `t_s`: the track lasts {length} s, shorter than the {settle:.2} s settling time of the scenario's filter Λ(s) (eq (11); [filter] lambda1, lambda2)",
            track.t.len()
        )));
    }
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
    /// How the method ended.
    pub end: End,
    /// `Θ̂(t_k)` for the recursive estimators and the laws (empty for the MLE).
    pub theta_track: Vec<(f64, V2)>,
    /// The covariance of `Θ̂(t_k)` for the recursive estimators (empty otherwise).
    pub covariance_track: Vec<Matrix2<f64>>,
    /// The global search's second-best distinct minimum and its `Δχ² = 2 (V₂ − V₁)` (MLE with
    /// the global search only).
    pub second: Option<(V2, f64)>,
}

/// How an estimate ended, written to result files as a stable word ([`End::word`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// The MLE's optimiser stopped, for this reason.
    Fit(Termination),
    /// A recursive estimator (the EKF, a law) consumed every sample; `finite` says whether its
    /// last `Θ̂` is a number.
    Filtered {
        /// The last estimate is finite.
        finite: bool,
    },
}

impl End {
    /// The word of result files: the fit's termination, `filtered` or `diverged`.
    pub fn word(self) -> &'static str {
        match self {
            End::Fit(t) => t.word(),
            End::Filtered { finite: true } => "filtered",
            End::Filtered { finite: false } => "diverged",
        }
    }

    /// True for a converged fit or a recursive estimate that stayed finite.
    pub fn succeeded(self) -> bool {
        match self {
            End::Fit(t) => t.is_converged(),
            End::Filtered { finite } => finite,
        }
    }
}

impl Estimate {
    /// True if the method succeeded ([`End::succeeded`]).
    pub fn converged(&self) -> bool {
        self.end.succeeded()
    }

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
    search: Option<&GlobalSearch>,
) -> Result<Estimate> {
    estimate_with_progress(scenario, record, theta0, method, nuisance, search, &|_| ())
}

/// The stages [`estimate_with_progress`] reports for `method` on `record`: for the MLE the
/// global search (when there is one), each prefix of a long record and the whole record; one
/// for any other method.
pub fn stage_count(record: &Record, method: Method, search: Option<&GlobalSearch>) -> usize {
    if method != Method::Mle {
        return 1;
    }
    let end = record.t.last().copied().unwrap_or(0.0);
    let mut n = usize::from(search.is_some()) + 1;
    let mut prefix = PREFIX_S;
    while end > 2.0 * prefix {
        n += 1;
        prefix *= 10.0;
    }
    n
}

/// [`estimate`], calling `progress(done)` as each of its [`stage_count`] stages ends.
pub fn estimate_with_progress(
    scenario: &Scenario,
    record: &Record,
    theta0: &V2,
    method: Method,
    nuisance: Nuisance,
    search: Option<&GlobalSearch>,
    progress: &dyn Fn(usize),
) -> Result<Estimate> {
    let mut done = 0;
    let mut stage_done = || {
        done += 1;
        progress(done);
    };
    let fail =
        |e: drifter::identify::IdentifyError| Error::study(scenario.name.clone(), e.to_string());
    match method {
        Method::Mle => {
            // A long record is fitted in stages: its first PREFIX_S from `theta0`, then prefixes
            // ten times longer, each from the last estimate, then the whole record. Each stage
            // starts within a few standard deviations of its optimum and takes a few
            // iterations, instead of about ten over the whole record.
            let end = record.t.last().copied().unwrap_or(0.0);
            // The global search maps the cost over the physical box of the record (or of its
            // first PREFIX_S, for a long one) and starts from its best minimum.
            let mut second = None;
            let mut start = *theta0;
            if let Some(g) = search {
                let long_head;
                let head = if end > 2.0 * PREFIX_S {
                    long_head = record.prefix(PREFIX_S);
                    &long_head
                } else {
                    record
                };
                // The start the caller gave is one of the global search's starts.
                let mut from = scenario.clone();
                from.initial_estimate = [theta0.x, theta0.y];
                let found = verdict::fit_global(&from, head, g, nuisance).map_err(fail)?;
                second = found.second.as_ref().map(|m| m.fit.theta).zip(found.delta_chi2());
                start = found.best.fit.theta;
                stage_done();
            }
            let mut prefix = PREFIX_S;
            while end > 2.0 * prefix {
                let head = record.prefix(prefix);
                let f = mle::fit_with_tolerance(scenario, &head, &start, nuisance, LONG_TOL)
                    .map_err(fail)?;
                if f.converged() {
                    start = f.theta;
                }
                prefix *= 10.0;
                stage_done();
            }
            let f = if end > 2.0 * PREFIX_S {
                mle::fit_with_tolerance(scenario, record, &start, nuisance, LONG_TOL)
            } else {
                mle::fit_with_nuisance(scenario, record, &start, nuisance)
            }
            .map_err(fail)?;
            stage_done();
            Ok(Estimate {
                method,
                theta: f.theta,
                covariance: f.covariance,
                nuisance: f.nuisance,
                end: End::Fit(f.termination),
                theta_track: vec![],
                covariance_track: vec![],
                second,
            })
        }
        Method::Online(kind) => {
            if nuisance != Nuisance::NONE {
                return Err(Error::invalid(format!("--estimate: the {} takes the initial state as known; nuisance parameters are an option of --method mle", kind.name())));
            }
            let tr = kind.run(scenario, record, theta0).map_err(fail)?;
            stage_done();
            let theta = *tr.theta.last().ok_or_else(|| Error::invalid("empty record"))?;
            Ok(Estimate {
                method,
                theta,
                covariance: tr.covariance.last().copied(),
                nuisance: vec![],
                end: End::Filtered { finite: theta.iter().all(|v| v.is_finite()) },
                theta_track: tr.t.iter().copied().zip(tr.theta.iter().copied()).collect(),
                covariance_track: tr.covariance,
                second: None,
            })
        }
        Method::Law(law) => {
            let e = replay_law(scenario, record, theta0, law, nuisance, method);
            stage_done();
            e
        }
    }
}

/// A law of `drifter::estimator` replayed on the record's samples (`drifter::simulate::replay`),
/// from the scenario's known initial state.
fn replay_law(
    scenario: &Scenario,
    record: &Record,
    theta0: &V2,
    law: EstimatorConfig,
    nuisance: Nuisance,
    method: Method,
) -> Result<Estimate> {
    if nuisance != Nuisance::NONE {
        return Err(Error::invalid("--estimate: a law takes the initial state as known; nuisance parameters are an option of --method mle"));
    }
    let m = record.measured;
    for (have, column) in [
        (m.velocity, "vx_m_s/vy_m_s (or v_east_m_s/v_north_m_s)"),
        (m.heading, "heading_rad (or heading_deg)"),
        (m.turn_rate, "turn_rate_rad_s"),
    ] {
        if !have {
            return Err(Error::invalid(format!(
                "--method {}: the track has no column {column}; a law's regressor (eq (10)) needs velocity, heading and turn rate at every sample",
                law.name()
            )));
        }
    }
    let mut s = scenario.clone();
    s.estimator = law;
    // The t = 0 sample is the scenario's initial state, known as for the MLE and EKF.
    let i = &s.initial;
    let mut t = vec![0.0];
    let mut seen = vec![drifter::model::PlantState {
        position: V2::new(i.position_m[0], i.position_m[1]),
        velocity: V2::new(i.velocity_m_s[0], i.velocity_m_s[1]),
        heading: i.heading_rad,
        angular_velocity: i.angular_velocity_rad_s,
    }];
    for (tk, z) in record.t.iter().zip(&record.z) {
        t.push(*tk);
        seen.push(drifter::model::PlantState {
            position: V2::new(z[0], z[1]),
            velocity: V2::new(z[2], z[3]),
            heading: z[4],
            angular_velocity: z[5],
        });
    }
    let (theta, _) =
        drifter::simulate::replay(&s, theta0, &t, &seen).map_err(Error::of(s.name.clone()))?;
    let last = *theta.last().expect("at least the t = 0 sample");
    Ok(Estimate {
        method,
        theta: last,
        covariance: None,
        nuisance: vec![],
        end: End::Filtered { finite: last.iter().all(|v| v.is_finite()) },
        theta_track: t.into_iter().zip(theta).skip(1).collect(),
        covariance_track: vec![],
        second: None,
    })
}

/// The RMS of one measured quantity's residuals, with its name and unit (e.g. `position_m`).
pub type ResidualRms = (&'static str, f64);

/// The fitted model's output per sample, and the residual RMS per measured quantity.
pub type Fitted = (Vec<[f64; 6]>, Vec<ResidualRms>);

/// The model's output at the record's times for `Θ̂` (and its nuisance values), and the RMS of
/// the raw residuals per measured quantity: position (m), velocity (m/s), heading (rad), turn
/// rate (rad/s). `None` if `Θ̂` is no physical drag (a non-positive rudder area), as a law's
/// estimate under noise can be: there is then no model to compare with.
pub fn residuals(
    scenario: &Scenario,
    record: &Record,
    est: &Estimate,
    nuisance: Nuisance,
) -> Result<Option<Fitted>> {
    let Some(mut s) = mle::with_theta(scenario, &est.theta) else { return Ok(None) };
    if nuisance.apply(&mut s, &est.nuisance).is_none() {
        return Ok(None);
    }
    let model = model_output(&s, &record.t).map_err(Error::of(s.name.clone()))?;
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
    Ok(Some((model, out)))
}
