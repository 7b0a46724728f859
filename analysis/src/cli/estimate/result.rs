//! What `drifter estimate` writes: the result file (TOML, with a leading comment that says what
//! `Θ` is or that the estimate failed) and the online track of `Θ̂(t)`.

use std::collections::BTreeMap;

use drifter::identify::verdict::{Check, Verdict};
use drifter::identify::Nuisance;
use drifter_analysis::tools::estimation::Method;
use drifter_analysis::tools::measured::{measured_coverage, MeasuredCoverage};
use drifter_analysis::{Error, Result};
use serde::Serialize;

use super::{Cmd, InputArg, InputWarnings};

/// A failed test in words: quantity, test, statistic over its degrees of freedom, p-value.
fn failure_text(t: &drifter::identify::verdict::Test) -> String {
    format!("{} {} {:.1}/{} (p = {:.1e})", t.quantity, t.test, t.statistic, t.dof, t.p_value)
}

/// Every reason the verdict is `inconsistent`: the failed tests, then a bias above
/// [`drifter::identify::verdict::BIAS_D2_LIMIT`].
pub(super) fn failures(c: &Check) -> Vec<String> {
    let mut out: Vec<String> = c.failed().map(failure_text).collect();
    if let Some(b) = c.bias.filter(|b| b.fails()) {
        out.push(format!(
            "{} bias d² = {:.2} (limit {})",
            b.source,
            b.d2,
            drifter::identify::verdict::BIAS_D2_LIMIT
        ));
    }
    out
}

/// The result file, as serde writes it (a leading comment line says what Θ is, or that the
/// estimate failed).
#[derive(Serialize)]
struct ResultFile {
    track: String,
    scenario: String,
    method: &'static str,
    converged: bool,
    termination: &'static str,
    samples: usize,
    measured: String,
    theta: [f64; 2],
    /// `consistent`, `inconsistent` or `ambiguous` (MLE only).
    #[serde(skip_serializing_if = "Option::is_none")]
    verdict: Option<&'static str>,
    /// The goodness-of-fit tests that failed, as `quantity test statistic/dof (p)`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    failed_tests: Vec<String>,
    /// The global search's second-best distinct minimum, and its Δχ² above the best.
    #[serde(skip_serializing_if = "Option::is_none")]
    second_minimum: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    second_delta_chi2: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    covariance: Option<[[f64; 2]; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    interval_95: Option<[[f64; 2]; 2]>,
    /// Θ of the scenario's rudder areas (the truth, if the track was simulated from it).
    scenario_theta: [f64; 2],
    #[serde(skip_serializing_if = "Option::is_none")]
    nuisance: Option<NuisanceValues>,
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    residual_rms: BTreeMap<&'static str, f64>,
    /// `track` or `scenario`: where the model's rudder angles came from.
    rudder_input: &'static str,
    /// The estimated bias of Θ̂ from reading the angles between rows, and its size over
    /// `√tr P` (MLE with the track's angles).
    #[serde(skip_serializing_if = "Option::is_none")]
    rudder_reading_bias: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    rudder_reading_bias_ratio: Option<f64>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    warnings: Vec<String>,
    /// For a recursive estimator: how often its 95 % ellipse covered the truth in the online
    /// study, percent, of how many records, and where the number comes from.
    #[serde(skip_serializing_if = "Option::is_none")]
    measured_coverage_percent: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    measured_coverage_records: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    measured_coverage_source: Option<&'static str>,
}

/// The estimated nuisance values.
#[derive(Serialize)]
struct NuisanceValues {
    #[serde(skip_serializing_if = "Option::is_none")]
    initial_velocity_m_s: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    initial_heading_rad: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    flow_speed_m_s: Option<f64>,
}

/// What the estimate was checked by: the residuals' RMS per quantity, the verdict and the
/// warnings about the rudder angles.
pub(super) struct Checks<'a> {
    pub(super) residual_rms: &'a [(&'static str, f64)],
    pub(super) verdict: Option<&'a Check>,
    pub(super) warnings: &'a InputWarnings,
}

pub(super) fn result_toml(
    cmd: &Cmd,
    est: &drifter_analysis::tools::estimation::Estimate,
    record: &drifter::identify::Record,
    s: &drifter::scenario::Scenario,
    free: Nuisance,
    checks: &Checks,
) -> Result<String> {
    let (rms, check, warnings) = (checks.residual_rms, checks.verdict, checks.warnings);
    let star = s.theta_star();
    let nuisance = (!est.nuisance.is_empty()).then(|| {
        // The estimated values in the order of the parameter vector (Nuisance::states, then the
        // flow speed).
        let mut values = est.nuisance.iter().copied();
        NuisanceValues {
            initial_velocity_m_s: free
                .initial_velocity
                .then(|| [values.next().unwrap_or(f64::NAN), values.next().unwrap_or(f64::NAN)]),
            initial_heading_rad: free.initial_heading.then(|| values.next().unwrap_or(f64::NAN)),
            flow_speed_m_s: free.flow_speed.then(|| values.next().unwrap_or(f64::NAN)),
        }
    });
    let file = ResultFile {
        track: cmd.track.display().to_string(),
        scenario: s.name.clone(),
        method: est.method.name(),
        converged: est.converged(),
        termination: est.end.word(),
        samples: record.t.len(),
        measured: record.measured.name(),
        theta: [est.theta.x, est.theta.y],
        verdict: check.map(|c| c.verdict.word()),
        failed_tests: check.map_or(vec![], failures),
        second_minimum: est.second.map(|(t, _)| [t.x, t.y]),
        second_delta_chi2: est.second.map(|(_, d)| d),
        covariance: est.covariance.map(|c| [[c[(0, 0)], c[(0, 1)]], [c[(1, 0)], c[(1, 1)]]]),
        interval_95: est.half_width_95().map(|h| {
            [[est.theta.x - h[0], est.theta.x + h[0]], [est.theta.y - h[1], est.theta.y + h[1]]]
        }),
        scenario_theta: [star.x, star.y],
        nuisance,
        residual_rms: rms.iter().copied().collect(),
        rudder_input: match cmd.input {
            InputArg::Track => "track",
            InputArg::Scenario => "scenario",
        },
        rudder_reading_bias: warnings.reading.map(|r| [r.bias.x, r.bias.y]),
        rudder_reading_bias_ratio: warnings.reading.map(|r| r.ratio),
        warnings: warnings.text.clone(),
        measured_coverage_percent: measured_of(est).map(|(c, _)| c.percent()),
        measured_coverage_records: measured_of(est).map(|(c, _)| c.records),
        measured_coverage_source: measured_of(est).map(|(_, s)| s),
    };
    let body = toml::to_string(&file)
        .map_err(|e| Error::invalid(format!("the result could not be written as TOML: {e}")))?;
    let verdict = check.map(|c| c.verdict);
    let head = if est.converged()
        && matches!(verdict, Some(Verdict::Inconsistent | Verdict::Ambiguous))
    {
        format!(
            "# drifter estimate {}: the residuals or a second minimum say the interval is not a confidence region of the truth; Θ = (β1, β2) of eq (7), 1/m",
            verdict.map_or("", |v| v.word()).to_uppercase()
        )
    } else if est.converged() {
        "# drifter estimate: Θ = (β1, β2) of eq (7), 1/m; scenario_theta is the scenario's own (the truth, if the track was simulated from it)".to_string()
    } else {
        format!(
            "# drifter estimate FAILED ({}): theta is where the method stopped, not an estimate of Θ",
            est.end.word()
        )
    };
    Ok(format!("{head}\n{body}"))
}

/// The online study's coverage of a recursive estimator ([`measured_coverage`]), with its source.
pub(super) fn measured_of(
    est: &drifter_analysis::tools::estimation::Estimate,
) -> Option<(MeasuredCoverage, &'static str)> {
    match est.method {
        Method::Online(kind) => measured_coverage(kind).map(|c| (c, MeasuredCoverage::SOURCE)),
        _ => None,
    }
}

/// `Θ̂(t)` and its covariance at every row, as CSV.
pub(super) fn online_csv(est: &drifter_analysis::tools::estimation::Estimate) -> String {
    let mut out = format!(
        "# drifter estimate --method {} --online: Θ̂(t) = (β1, β2) of eq (7) in 1/m after each row, and its covariance\n\
t_s,beta1,beta2,var_beta1,cov_beta12,var_beta2\n",
        est.method.name()
    );
    for ((t, v), c) in est.theta_track.iter().zip(&est.covariance_track) {
        out.push_str(&format!(
            "{t},{},{},{:e},{:e},{:e}\n",
            v.x,
            v.y,
            c[(0, 0)],
            c[(0, 1)],
            c[(1, 1)]
        ));
    }
    out
}
