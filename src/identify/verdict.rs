//! Estimates you can trust: a global search over the physical box before the local fit, and a
//! goodness-of-fit verdict on the fit's residuals.
//!
//! **Global search.** The output-error cost `V(Θ) = ½ Σ_k r_kᵀ r_k` of [`super::mle`] can have
//! several minima: a drifter whose rudders differ from the scenario's can lead Levenberg–Marquardt
//! from the scenario's initial estimate into a wrong one that it reports as converged. With two
//! parameters the cost is cheap to map: [`fit_global`] evaluates it on a grid of cells over the
//! physical box `β_i ∈ [f·β_i⁰, 0)` (the rudder areas from zero to `f` times the scenario's, eq
//! (7)), starts the fit from the cells that are lowest among their neighbours, and keeps the best
//! minimum. The second-best distinct minimum is reported with `Δχ² = 2 (V₂ − V₁)`: below
//! [`AMBIGUITY_CHI2`] the record cannot tell the two apart.
//!
//! **Verdict.** If the model and the noise levels are right, the whitened residuals `r_k` of each
//! measured row are independent N(0, 1). [`check`] tests, per row, the sum of squares against
//! χ² with `n` degrees of freedom (the whole record's against `N·m − p`), and whiteness by the
//! Ljung–Box statistic `Q = n(n+2) Σ_{k=1}^{h} ρ̂_k² / (n − k)` against χ² with `h` degrees of
//! freedom (Box, Jenkins & Reinsel, *Time Series Analysis*, §8.2; Ljung, *System
//! Identification*, 1999, §16.6). The tests share the family-wise level [`SIGNIFICANCE`]
//! (Bonferroni). A fit that fails any is [`Verdict::Inconsistent`]: its covariance is not a
//! confidence region of the truth.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use statrs::distribution::{ChiSquared, ContinuousCDF};

use super::error::IdentifyError;
use super::mle::{fit_with_nuisance, with_theta, Fit};
use super::plant::{DrifterPlant, Nuisance};
use super::record::{quantity_name, Record};
use super::sensitivity::{sensitivities_at_fixed_step, ParametricSystem};
use crate::model::row;
use crate::plane::V2;
use crate::scenario::Scenario;

/// Family-wise level of the verdict's tests: a right model with right noise levels is called
/// inconsistent in about this share of records. The paper is silent (it has no noise); 1 % keeps
/// false alarms rare while a wrong minimum (residuals of several σ) fails by orders of magnitude.
pub const SIGNIFICANCE: f64 = 0.01;

/// Lags of the Ljung–Box statistic (20, the usual choice for a few hundred samples or more;
/// fewer when the record is short: at most a quarter of its samples).
pub const LJUNG_BOX_LAGS: usize = 20;

/// `Δχ² = 2 (V₂ − V₁)` below which two minima are not told apart: χ²₂ at 99.9 %, `−2 ln 0.001`.
pub const AMBIGUITY_CHI2: f64 = 13.815_510_557_964_274;

/// The global search's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GlobalSearch {
    /// The box reaches `box_factor` times the scenario's rudder areas (the paper is silent; 3
    /// covers rudders up to three times the size the scenario believes).
    pub box_factor: f64,
    /// Cells per axis of the grid over the box.
    pub cells: usize,
    /// Local fits started from the lowest cells that are minima among their neighbours.
    pub starts: usize,
}

impl Default for GlobalSearch {
    fn default() -> Self {
        GlobalSearch { box_factor: 3.0, cells: 24, starts: 4 }
    }
}

/// A minimum of the cost found by a local fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Minimum {
    /// The fit.
    pub fit: Fit,
    /// `V(Θ̂) = ½ Σ r²`.
    pub cost: f64,
}

/// What the global search found.
#[derive(Debug, Clone, PartialEq)]
pub struct GlobalFit {
    /// The best converged minimum (or the best fit if none converged).
    pub best: Minimum,
    /// The second-best distinct converged minimum, if any.
    pub second: Option<Minimum>,
    /// Cells evaluated.
    pub cells: usize,
    /// Residual evaluations of all local fits.
    pub evaluations: usize,
}

impl GlobalFit {
    /// `Δχ² = 2 (V₂ − V₁)` of the second-best minimum, if there is one.
    pub fn delta_chi2(&self) -> Option<f64> {
        self.second.as_ref().map(|s| 2.0 * (s.cost - self.best.cost))
    }
}

/// The plant alone (no sensitivities): the cheapest model output for the grid.
struct PlantOnly<'a>(DrifterPlant<'a>);

impl ParametricSystem for PlantOnly<'_> {
    fn states(&self) -> usize {
        row::COUNT
    }
    fn parameters(&self) -> usize {
        0
    }
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.0.rhs(t, x, dx);
    }
    fn d_theta(&self, _t: f64, _x: &[f64]) -> nalgebra::DMatrix<f64> {
        nalgebra::DMatrix::zeros(row::COUNT, 0)
    }
}

/// The whitened residuals `(z − h(x(t_k; Θ)))/σ` of each measured row at `Θ` (the rest of
/// `scenario` as it is), in the order of [`super::Measured::rows`]; `None` where the model does
/// not exist (a non-positive area) or cannot be integrated.
pub fn whitened_residuals(
    scenario: &Scenario,
    record: &Record,
    theta: &V2,
) -> Option<Vec<Vec<f64>>> {
    let s = with_theta(scenario, theta)?;
    let plant = PlantOnly(DrifterPlant::new(&s).ok()?);
    let x0 = plant.0.initial_state();
    let s0 = nalgebra::DMatrix::zeros(row::COUNT, 0);
    let samples = sensitivities_at_fixed_step(&plant, &x0, &s0, &record.t).ok()?;
    let rows = record.measured.rows(&record.noise);
    Some(
        rows.iter()
            .map(|&(r, sigma)| {
                record.z.iter().zip(&samples).map(|(z, x)| (z[r] - x.x[r]) / sigma).collect()
            })
            .collect(),
    )
}

fn cost_of(residuals: &[Vec<f64>]) -> f64 {
    0.5 * residuals.iter().flatten().map(|r| r * r).sum::<f64>()
}

/// Maps the cost over the physical box, fits from the lowest local minima of the grid and keeps
/// the best (see the module documentation). `nuisance` is estimated in every local fit.
pub fn fit_global(
    scenario: &Scenario,
    record: &Record,
    search: &GlobalSearch,
    nuisance: Nuisance,
) -> Result<GlobalFit, IdentifyError> {
    record.measured.checked_rows(&record.noise)?;
    record.check()?;
    let n = search.cells.max(2);
    let corner = scenario.theta_star() * search.box_factor;
    let centre = |i: usize, j: usize| {
        V2::new(corner.x * (i as f64 + 0.5) / n as f64, corner.y * (j as f64 + 0.5) / n as f64)
    };
    let costs: Vec<f64> = (0..n * n)
        .into_par_iter()
        .map(|k| {
            whitened_residuals(scenario, record, &centre(k / n, k % n))
                .map_or(f64::INFINITY, |r| cost_of(&r))
        })
        .collect();
    let at = |i: usize, j: usize| costs[i * n + j];
    let mut starts: Vec<(f64, V2)> = (0..n * n)
        .filter(|&k| {
            let (i, j) = (k / n, k % n);
            let c = costs[k];
            c.is_finite()
                && (i.saturating_sub(1)..=(i + 1).min(n - 1))
                    .all(|a| (j.saturating_sub(1)..=(j + 1).min(n - 1)).all(|b| at(a, b) >= c))
        })
        .map(|k| (costs[k], centre(k / n, k % n)))
        .collect();
    starts.sort_by(|a, b| a.0.total_cmp(&b.0));
    starts.truncate(search.starts.max(1));
    // The scenario's own initial estimate is always one of the starts.
    starts.push((f64::NAN, scenario.initial_estimate()));
    let fits: Vec<Fit> = starts
        .par_iter()
        .filter_map(|(_, theta0)| fit_with_nuisance(scenario, record, theta0, nuisance).ok())
        .collect();
    let evaluations = fits.iter().map(|f| f.evaluations).sum();
    let mut minima: Vec<Minimum> = fits
        .into_iter()
        .map(|fit| {
            let cost = 0.5 * fit.residual_rms.powi(2) * residual_count(record) as f64;
            Minimum { fit, cost }
        })
        .filter(|m| m.cost.is_finite())
        .collect();
    minima
        .sort_by(|a, b| b.fit.converged().cmp(&a.fit.converged()).then(a.cost.total_cmp(&b.cost)));
    let mut distinct: Vec<Minimum> = Vec::new();
    for m in minima {
        if !distinct.iter().any(|d| same_minimum(&d.fit, &m.fit)) {
            distinct.push(m);
        }
    }
    let mut it = distinct.into_iter();
    let best = it.next().ok_or(IdentifyError::NotPhysical {
        theta: [scenario.initial_estimate().x, scenario.initial_estimate().y],
        time_s: 0.0,
    })?;
    let second = it.find(|m| m.fit.converged());
    Ok(GlobalFit { best, second, cells: n * n, evaluations })
}

/// Residuals in the record (samples × measured rows).
fn residual_count(record: &Record) -> usize {
    record.t.len() * record.measured.rows(&record.noise).len()
}

/// Two fits found the same minimum if each lies inside the other's 99.9 % ellipse (or, without
/// covariances, if they agree to 10⁻⁶ relative).
fn same_minimum(a: &Fit, b: &Fit) -> bool {
    let d = a.theta - b.theta;
    let inside = |c: Option<nalgebra::Matrix2<f64>>| {
        c.and_then(|c| c.try_inverse()).map(|i| (d.transpose() * i * d)[(0, 0)] <= AMBIGUITY_CHI2)
    };
    match (inside(a.covariance), inside(b.covariance)) {
        (Some(x), Some(y)) => x || y,
        _ => d.norm() <= 1e-6 * a.theta.norm().max(1.0),
    }
}

/// One test of the verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Test {
    /// The measured row (`position`, `velocity`, `heading`, `turn rate`, with its axis for the
    /// vectors) or `all` for the whole record.
    pub quantity: String,
    /// `chi2` (sum of squares) or `ljung-box` (whiteness).
    pub test: &'static str,
    /// The statistic.
    pub statistic: f64,
    /// Its degrees of freedom.
    pub dof: f64,
    /// The p-value (upper tail).
    pub p_value: f64,
}

/// How far an estimate can be trusted, as a stable word in result files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// The residuals pass every test and no other minimum competes: the covariance is a
    /// confidence region of the truth, as far as the record can tell.
    Consistent,
    /// A test failed: the model, the noise levels or the minimum is wrong.
    Inconsistent,
    /// The residuals pass, but a second minimum fits within [`AMBIGUITY_CHI2`].
    Ambiguous,
}

impl Verdict {
    /// The word of result files.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Consistent => "consistent",
            Verdict::Inconsistent => "inconsistent",
            Verdict::Ambiguous => "ambiguous",
        }
    }
}

/// The verdict and the tests behind it.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    /// The verdict.
    pub verdict: Verdict,
    /// Every test, the whole record's χ² first.
    pub tests: Vec<Test>,
    /// The level each test is held to (Bonferroni: [`SIGNIFICANCE`] over the number of tests).
    pub level: f64,
}

impl Check {
    /// The tests that failed.
    pub fn failed(&self) -> impl Iterator<Item = &Test> {
        self.tests.iter().filter(|t| t.p_value < self.level)
    }
}

fn upper_tail(statistic: f64, dof: f64) -> f64 {
    if !(statistic.is_finite() && dof > 0.0) {
        return 0.0;
    }
    ChiSquared::new(dof).map_or(0.0, |d| d.sf(statistic))
}

/// The Ljung–Box statistic of `r` over `lags` lags.
pub fn ljung_box(r: &[f64], lags: usize) -> f64 {
    let n = r.len();
    let mean = r.iter().sum::<f64>() / n.max(1) as f64;
    let c0: f64 = r.iter().map(|v| (v - mean).powi(2)).sum();
    if c0 == 0.0 {
        return 0.0;
    }
    (1..=lags.min(n.saturating_sub(1)))
        .map(|k| {
            let ck: f64 = (k..n).map(|t| (r[t] - mean) * (r[t - k] - mean)).sum();
            let rho = ck / c0;
            rho * rho / (n - k) as f64
        })
        .sum::<f64>()
        * (n * (n + 2)) as f64
}

/// The verdict on whitened residuals `residuals` (one sequence per measured row, as
/// [`whitened_residuals`] gives them) of a fit of `parameters` parameters, with the second-best
/// minimum's `Δχ²` if there is one.
pub fn check(
    record: &Record,
    residuals: &[Vec<f64>],
    parameters: usize,
    delta_chi2: Option<f64>,
) -> Check {
    let rows = record.measured.rows(&record.noise);
    let total: f64 = residuals.iter().flatten().map(|r| r * r).sum();
    let count = residuals.iter().map(Vec::len).sum::<usize>();
    let dof = count.saturating_sub(parameters).max(1) as f64;
    let mut tests =
        vec![Test { quantity: "all".into(), test: "chi2", statistic: total, dof, p_value: 0.0 }];
    for (&(r, _), res) in rows.iter().zip(residuals) {
        let quantity = match r {
            row::POSITION_X | row::VELOCITY_X => format!("{} x", quantity_name(r)),
            row::POSITION_Y | row::VELOCITY_Y => format!("{} y", quantity_name(r)),
            _ => quantity_name(r).to_string(),
        };
        let n = res.len();
        let ss: f64 = res.iter().map(|v| v * v).sum();
        tests.push(Test {
            quantity: quantity.clone(),
            test: "chi2",
            statistic: ss,
            dof: n as f64,
            p_value: 0.0,
        });
        let lags = LJUNG_BOX_LAGS.min(n / 4);
        if lags > 0 {
            tests.push(Test {
                quantity,
                test: "ljung-box",
                statistic: ljung_box(res, lags),
                dof: lags as f64,
                p_value: 0.0,
            });
        }
    }
    // The sum of squares is too large if the fit is wrong; too small only if σ is overstated,
    // which does not make the covariance too small: the χ² tests are upper-tailed.
    for t in &mut tests {
        t.p_value = upper_tail(t.statistic, t.dof);
    }
    let level = SIGNIFICANCE / tests.len() as f64;
    let failed = tests.iter().any(|t| t.p_value < level);
    let verdict = if failed {
        Verdict::Inconsistent
    } else if delta_chi2.is_some_and(|d| d < AMBIGUITY_CHI2) {
        Verdict::Ambiguous
    } else {
        Verdict::Consistent
    };
    Check { verdict, tests, level }
}
