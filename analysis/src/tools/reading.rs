//! What can be said of an MLE estimate beyond its fit: the bias that reading a track's rudder
//! angles between rows gives it ([`reading_error`]), and the goodness-of-fit verdict that holds
//! that bias to a limit of its own ([`verdict_of`]).

use drifter::identify::mle;
use drifter::identify::verdict::{self, Check};
use drifter::identify::{Nuisance, Record};
use drifter::input::InputConfig;
use drifter::plane::V2;
use drifter::scenario::Scenario;

use crate::io::track::Track;
use crate::tools::estimation::{End, Estimate, Method};
use crate::tools::rudders::{every_other_row, rudder_table, RudderInterpolation};

/// An estimate's bias from reading the rudder angles between rows is negligible below this
/// fraction of `√tr P`: the RMS error `√(tr P + ‖bias‖²)` is then within 0.5 % of `√tr P`.
pub const READING_TOLERANCE: f64 = 0.1;

/// The estimated effect on `Θ̂` of reading a track's rudder angles between rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadingError {
    /// Estimated bias of `Θ̂`, 1/m.
    pub bias: V2,
    /// `‖bias‖ / √tr P`.
    pub ratio: f64,
    /// The track's median row interval, s.
    pub interval_s: f64,
    /// The row interval at which the bias would be [`READING_TOLERANCE`] of `√tr P`, s, if
    /// the bias is above it.
    pub needed_interval_s: Option<f64>,
}

/// The bias of an MLE estimate from reading the track's angles between rows, by Richardson
/// extrapolation: the reading errs by `O(hᵖ)` in the row interval `h`
/// ([`RudderInterpolation::order`]), and so, to first order, does `Θ̂`. The record is fitted
/// again from `Θ̂` with the angles of every other row (interval `2h`), and
/// `bias ≈ (Θ̂₂ₕ − Θ̂ₕ) / (2ᵖ − 1)`; the noise is the same in both fits and cancels.
/// `None` where it does not apply: held angles, an estimate that is not an MLE with a
/// covariance, a track of fewer than five rows, or a second fit that does not converge.
pub fn reading_error(
    model_scenario: &Scenario,
    track: &Track,
    record: &Record,
    est: &Estimate,
    interpolation: RudderInterpolation,
    nuisance: Nuisance,
) -> Option<ReadingError> {
    let p = interpolation.order()?;
    let cov = est.covariance.filter(|_| est.method == Method::Mle && est.converged())?;
    if track.t.len() < 5 {
        return None;
    }
    let mut coarse = model_scenario.clone();
    coarse.input = InputConfig::Table(rudder_table(
        &every_other_row(track),
        interpolation,
        model_scenario.rudder_limits_rad,
    ));
    let f = mle::fit_with_nuisance(&coarse, record, &est.theta, nuisance).ok()?;
    if !f.converged() {
        return None;
    }
    let bias = (f.theta - est.theta) / (2f64.powi(p) - 1.0);
    let ratio = bias.norm() / cov.trace().sqrt();
    let mut gaps: Vec<f64> = track.t.windows(2).map(|w| w[1] - w[0]).collect();
    gaps.sort_by(f64::total_cmp);
    let interval_s = gaps[gaps.len() / 2];
    let needed_interval_s = (ratio > READING_TOLERANCE)
        .then(|| interval_s * (READING_TOLERANCE / ratio).powf(1.0 / f64::from(p)));
    Some(ReadingError { bias, ratio, interval_s, needed_interval_s })
}

/// What [`verdict_of`] calls the bias of [`reading_error`].
pub const READING_BIAS_SOURCE: &str = "reading the rudder angles between rows";

/// The goodness-of-fit verdict of an MLE estimate ([`verdict::check`]) on its whitened residuals,
/// with the nuisance values it estimated, and with the bias of reading the track's rudder
/// angles between rows ([`reading_error`], if it was estimated) held to
/// [`verdict::BIAS_D2_LIMIT`]: the residuals of a 1-Hz position log cannot show that bias, so
/// the verdict must be told. `None` for the recursive estimators (their last `Θ̂` is not a fit
/// of the record) or where `Θ̂` is no physical drag.
pub fn verdict_of(
    scenario: &Scenario,
    record: &Record,
    est: &Estimate,
    nuisance: Nuisance,
    reading: Option<&ReadingError>,
) -> Option<Check> {
    if !matches!(est.end, End::Fit(_)) {
        return None;
    }
    let mut s = scenario.clone();
    nuisance.apply(&mut s, &est.nuisance)?;
    let residuals = verdict::whitened_residuals(&s, record, &est.theta)?;
    let check = verdict::check(record, &residuals, 2 + nuisance.count(), est.second.map(|s| s.1));
    Some(match (reading, est.covariance) {
        (Some(r), Some(p)) => check.with_bias(READING_BIAS_SOURCE, r.bias, &p),
        _ => check,
    })
}
