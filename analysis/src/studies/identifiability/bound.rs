//! The bound side of the study: `√tr CRLB(t)` per case and noise level, the record length each
//! rate needs, which measured quantities carry the information, and the least-informed
//! direction of `Θ` beside the trench of Figs 3–6.

use drifter::identify::{
    accumulate, crlb, fisher_with_nuisance, plant_sensitivities, FisherRecord, Measured, Nuisance,
    SensitivitySample,
};
use drifter::measurement::Sampled;
use drifter::plane::V2;
use drifter::scenario::{Case, Scenario};
use drifter::sweep::superposition_basis;
use nalgebra::Matrix2;

use crate::error::{Error, Result};

/// Noise levels of the bound, as multiples of the default GNSS/IMU standard deviations: those
/// of the estimator comparison.
pub use crate::studies::estimators::law::NOISE_LEVELS;

/// The record of the paper's 30-s runs.
pub const HORIZON_S: f64 = 30.0;
/// How long the record-length search simulates, s: ten paper records.
pub const LONG_HORIZON_S: f64 = 300.0;
/// Sampling rates of the record-length search, Hz.
pub const RATES_HZ: [f64; 3] = [1.0, 10.0, 50.0];
/// The two accuracy goals of `√tr CRLB`, 1/m.
pub const GOALS: [f64; 2] = [0.1, 0.01];
/// Interval of the bound-against-time rows, s.
pub const ROW_INTERVAL_S: f64 = 0.5;

/// The bound at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundRow {
    /// Paper case.
    pub case: Case,
    /// Multiple of the default noise.
    pub noise_factor: f64,
    /// Samples per second.
    pub rate_hz: f64,
    /// Measured quantities ([`Measured::name`]).
    pub measured: String,
    /// Record length, s.
    pub time_s: f64,
    /// `(√tr F⁻¹, √(F⁻¹)_11, √(F⁻¹)_22)`, or `None` if `F` is singular or unbounded.
    pub bound: Option<(f64, f64, f64)>,
    /// Why there is no bound, if there is none.
    pub outcome: &'static str,
}

/// `(√tr F⁻¹, √(F⁻¹)_11, √(F⁻¹)_22)`.
pub type Bound = (f64, f64, f64);

/// The bound with some initial values unknown.
pub type NuisanceBound = (Nuisance, Option<Bound>);

/// `(√tr, √c11, √c22)` of `F⁻¹`.
pub fn bound_of(f: &Matrix2<f64>) -> Option<(f64, f64, f64)> {
    crlb(f).map(|c| (c.trace().sqrt(), c[(0, 0)].sqrt(), c[(1, 1)].sqrt()))
}

/// One integration of plant and sensitivities of the paper's `case` at `rate_hz` up to
/// `horizon_s`, without the `t = 0` sample.
pub fn sensitivities(case: Case, rate_hz: f64, horizon_s: f64) -> Result<Vec<SensitivitySample>> {
    let s = Scenario::paper(case);
    let tolerances = drifter::identify::ESTIMATION_TOLERANCES;
    plant_sensitivities(&s, 1.0 / rate_hz, horizon_s, tolerances).map_err(Error::of(s.name.clone()))
}

/// The default sensor at `factor` × its noise and `rate_hz`.
pub fn sensor(factor: f64, rate_hz: f64) -> Sampled {
    let mut n = Sampled::gnss_imu(0).scaled(factor);
    n.rate_hz = rate_hz;
    n
}

/// `F(t)` of `measured` from integrated sensitivities, or the reason there is none.
pub fn information(
    samples: &[SensitivitySample],
    noise: &Sampled,
    measured: Measured,
) -> std::result::Result<FisherRecord, &'static str> {
    match measured.checked_rows(noise) {
        Ok(rows) => Ok(accumulate(samples, &rows)),
        Err(drifter::identify::IdentifyError::ZeroNoise(_)) => {
            Err("zero noise: the information is unbounded")
        }
        Err(_) => Err("nothing measured"),
    }
}

/// Bound-against-time rows of one case at every noise level, every quantity measured at 10 Hz.
pub fn bound_rows(case: Case, samples: &[SensitivitySample]) -> Vec<BoundRow> {
    let mut rows = Vec::new();
    for &factor in &NOISE_LEVELS {
        let noise = sensor(factor, 10.0);
        let rec = information(samples, &noise, Measured::ALL);
        let every = (ROW_INTERVAL_S * noise.rate_hz).round() as usize;
        for k in (every - 1..samples.len()).step_by(every) {
            let (bound, outcome) = match &rec {
                Ok(r) => match bound_of(&r.information[k]) {
                    Some(b) => (Some(b), "bounded"),
                    None => (None, "singular information"),
                },
                Err(why) => (None, *why),
            };
            rows.push(BoundRow {
                case,
                noise_factor: factor,
                rate_hz: noise.rate_hz,
                measured: Measured::ALL.name(),
                time_s: samples[k].t,
                bound,
                outcome,
            });
        }
    }
    rows
}

/// The measured subsets of the leave-one-out table: all, each left out, each alone.
pub fn subsets() -> Vec<Measured> {
    let all = Measured::ALL;
    let none = Measured { position: false, velocity: false, heading: false, turn_rate: false };
    let mut out = vec![all];
    out.push(Measured { position: false, ..all });
    out.push(Measured { velocity: false, ..all });
    out.push(Measured { heading: false, ..all });
    out.push(Measured { turn_rate: false, ..all });
    out.push(Measured { position: true, ..none });
    out.push(Measured { velocity: true, ..none });
    out.push(Measured { heading: true, ..none });
    out.push(Measured { turn_rate: true, ..none });
    out
}

/// The bound at [`HORIZON_S`] with each subset of [`subsets`] at the default noise and 10 Hz.
pub fn leave_out_rows(case: Case, samples: &[SensitivitySample]) -> Vec<BoundRow> {
    let noise = sensor(1.0, 10.0);
    subsets()
        .into_iter()
        .map(|m| {
            let rec = information(samples, &noise, m);
            let (bound, outcome) = match rec {
                Ok(r) => match r.information.last().and_then(bound_of) {
                    Some(b) => (Some(b), "bounded"),
                    None => (None, "singular information"),
                },
                Err(why) => (None, why),
            };
            BoundRow {
                case,
                noise_factor: 1.0,
                rate_hz: 10.0,
                measured: m.name(),
                time_s: samples.last().map_or(0.0, |s| s.t),
                bound,
                outcome,
            }
        })
        .collect()
}

/// The first record length at which `√tr CRLB` falls below a goal.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordLength {
    /// Paper case.
    pub case: Case,
    /// Samples per second.
    pub rate_hz: f64,
    /// The goal, 1/m.
    pub goal: f64,
    /// First sample time with the bound below the goal, or `None` if not within
    /// [`LONG_HORIZON_S`].
    pub time_s: Option<f64>,
    /// The bound at [`LONG_HORIZON_S`].
    pub bound_at_end: Option<f64>,
}

/// Record lengths of one case at `rate_hz` for both [`GOALS`], every quantity at the default
/// noise.
pub fn record_lengths(case: Case, rate_hz: f64) -> Result<Vec<RecordLength>> {
    let samples = sensitivities(case, rate_hz, LONG_HORIZON_S)?;
    let rec = information(&samples, &sensor(1.0, rate_hz), Measured::ALL)
        .map_err(|why| Error::study(case.name(), why))?;
    let traces: Vec<Option<f64>> =
        rec.information.iter().map(|f| bound_of(f).map(|b| b.0)).collect();
    Ok(GOALS
        .iter()
        .map(|&goal| RecordLength {
            case,
            rate_hz,
            goal,
            time_s: rec
                .t
                .iter()
                .zip(&traces)
                .find(|(_, b)| b.is_some_and(|b| b < goal))
                .map(|(t, _)| *t),
            bound_at_end: traces.last().copied().flatten(),
        })
        .collect())
}

/// The least-informed direction of `Θ` at 30 s beside the trench predicted from `M(30 s)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Directions {
    /// Paper case.
    pub case: Case,
    /// Unit eigenvector of `F(30 s)` with the smaller eigenvalue (the direction the record
    /// determines worst), oriented with a non-negative first component.
    pub weak: V2,
    /// `(λ_min, λ_max)` of `F(30 s)` at the default noise, (1/m)⁻².
    pub eigenvalues: (f64, f64),
    /// The trench's slow direction (the initial error that decays least, [`Trench::slow`]) of
    /// the paper's law with the exact measurement.
    ///
    /// [`Trench::slow`]: drifter::sweep::Trench
    pub slow: V2,
    /// Angle between the two lines, degrees in [0, 90].
    pub angle_deg: f64,
    /// The weakest direction of `F(30 s)` from position and velocity alone (what the
    /// translational regression of eqs (13)–(15) sees).
    pub weak_translational: V2,
    /// Its angle with [`Directions::slow`], degrees in [0, 90].
    pub angle_translational_deg: f64,
}

/// [`Directions`] of one case.
pub fn directions(case: Case, samples: &[SensitivitySample]) -> Result<Directions> {
    let weakest = |m: Measured| -> Result<(V2, (f64, f64))> {
        let f = information(samples, &sensor(1.0, 10.0), m)
            .map_err(|why| Error::study(case.name(), why))?
            .at(HORIZON_S);
        let eig = f.symmetric_eigen();
        let small = if eig.eigenvalues[0] <= eig.eigenvalues[1] { 0 } else { 1 };
        let orient = |v: V2| if v.x < 0.0 || (v.x == 0.0 && v.y < 0.0) { -v } else { v };
        Ok((
            orient(eig.eigenvectors.column(small).into_owned()),
            (eig.eigenvalues[small], eig.eigenvalues[1 - small]),
        ))
    };
    let (weak, eigenvalues) = weakest(Measured::ALL)?;
    let translational = Measured { heading: false, turn_rate: false, ..Measured::ALL };
    let (weak_translational, _) = weakest(translational)?;
    let s = Scenario::paper(case);
    let basis = superposition_basis(&s).map_err(Error::of(s.name.clone()))?;
    let slow = basis.trench(HORIZON_S).slow;
    let angle = |v: &V2| v.dot(&slow).abs().min(1.0).acos().to_degrees();
    Ok(Directions {
        case,
        weak,
        eigenvalues,
        slow,
        angle_deg: angle(&weak),
        angle_translational_deg: angle(&weak_translational),
        weak_translational,
    })
}

/// Record lengths at which the ellipses over the convergence maps are drawn, s.
pub const ELLIPSE_TIMES_S: [f64; 4] = [1.0, 2.0, 5.0, 30.0];

/// The Cramér–Rao covariance `F(t)⁻¹` of one case, one measured set and one record length (the
/// default sensor at 10 Hz), for the ellipses over the convergence map.
#[derive(Debug, Clone, PartialEq)]
pub struct EllipseRow {
    /// Paper case.
    pub case: Case,
    /// Measured quantities ([`Measured::name`]).
    pub measured: String,
    /// Record length, s.
    pub time_s: f64,
    /// `F⁻¹` as `(c11, c12, c22)`, 1/m², or `None` where `F` is singular.
    pub covariance: Option<(f64, f64, f64)>,
}

/// [`EllipseRow`]s of one case: every quantity, and position and velocity only (what the
/// translational regression of eqs (13)–(15) sees), at [`ELLIPSE_TIMES_S`].
pub fn ellipse_rows(case: Case, samples: &[SensitivitySample]) -> Vec<EllipseRow> {
    let translational = Measured { heading: false, turn_rate: false, ..Measured::ALL };
    let mut rows = Vec::new();
    for m in [Measured::ALL, translational] {
        let rec = information(samples, &sensor(1.0, 10.0), m);
        for &t in &ELLIPSE_TIMES_S {
            let covariance = rec
                .as_ref()
                .ok()
                .and_then(|r| crlb(&r.at(t)))
                .map(|c| (c[(0, 0)], 0.5 * (c[(0, 1)] + c[(1, 0)]), c[(1, 1)]));
            rows.push(EllipseRow { case, measured: m.name(), time_s: t, covariance });
        }
    }
    rows
}

/// The initial velocity and heading unknown: the nuisance of the MLE's Monte Carlo.
pub const START_UNKNOWN: Nuisance =
    Nuisance { initial_velocity: true, initial_heading: true, flow_speed: false };

/// The unknowns of the nuisance table: none, the initial velocity, the initial heading, both,
/// the flow speed, and all three.
pub fn nuisances() -> [Nuisance; 6] {
    let v = Nuisance { initial_velocity: true, ..Nuisance::NONE };
    let h = Nuisance { initial_heading: true, ..Nuisance::NONE };
    let f = Nuisance { flow_speed: true, ..Nuisance::NONE };
    [Nuisance::NONE, v, h, START_UNKNOWN, f, Nuisance { flow_speed: true, ..START_UNKNOWN }]
}

/// `(√tr, √c11, √c22)` of the bound at [`HORIZON_S`] with each of [`nuisances`] unknown, the
/// default sensor at 10 Hz, every quantity.
pub fn nuisance_bounds(case: Case) -> Result<Vec<NuisanceBound>> {
    let s = Scenario::paper(case);
    nuisances()
        .into_iter()
        .map(|n| {
            let rec = fisher_with_nuisance(&s, &sensor(1.0, 10.0), Measured::ALL, HORIZON_S, n)
                .map_err(Error::of(s.name.clone()))?;
            Ok((n, rec.information.last().and_then(bound_of)))
        })
        .collect()
}
