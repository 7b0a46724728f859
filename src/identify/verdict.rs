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
use levenberg_marquardt::LevenbergMarquardt;

use super::mle::{fit_at_step, with_theta, Fit};
use super::plant::{DrifterPlant, Nuisance};
use super::record::{quantity_name, Record};
use super::sensitivity::{sensitivities_at_fixed_step, states_at_fixed_step, FIXED_STEP_S};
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

/// Longest integration step of the grid's cost map, s: five times [`FIXED_STEP_S`]. The grid only
/// ranks cells to start local fits from (each fit then integrates at [`FIXED_STEP_S`]); on the
/// 30-s, 10-Hz records of the paper's cases this step moves a cell's cost by at most about
/// 10⁻³ of itself, far less than the cost differs between neighbouring cells, at a fifth of the
/// work. A cell whose model does not stay finite at this step is evaluated again at
/// [`FIXED_STEP_S`].
pub const GRID_STEP_S: f64 = 0.05;

/// Largest relative second-order remainder of the model's whitened output over one grid cell
/// (see [`grid_cells`]): the cost is within about 10 % of its quadratic model across a cell.
pub const CELL_NONLINEARITY: f64 = 0.1;

/// The global search's settings. The paper is silent on all of them (its estimates start from
/// one initial estimate; it has no search).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GlobalSearch {
    /// The box reaches `box_factor` times the scenario's rudder areas (3 covers rudders up to
    /// three times the size the scenario believes).
    pub box_factor: f64,
    /// Fewest cells per axis of the grid over the box, whatever the record.
    pub min_cells: usize,
    /// Most cells per axis: the grid's cost is bounded even where the record's model is
    /// strongly nonlinear (see [`grid_cells`]).
    pub max_cells: usize,
    /// Local fits started from the lowest cells that are minima among their neighbours.
    pub starts: usize,
    /// Patience of each start's local fit, in the optimiser's unit (at most `patience × (p + 1)`
    /// evaluations for `p` parameters): a start that has not converged by then is creeping along
    /// a valley of the cost and is not a minimum. A start from a cell in a basin converges in
    /// about ten evaluations on the paper's records. If no start converges, the lowest is
    /// continued at the optimiser's default patience.
    pub start_patience: usize,
}

impl Default for GlobalSearch {
    fn default() -> Self {
        GlobalSearch {
            box_factor: 3.0,
            min_cells: 16,
            max_cells: 48,
            starts: 4,
            start_patience: 10,
        }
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

/// The whitened residuals `(z − h(x(t_k; Θ)))/σ` of each measured row at `Θ` (the rest of
/// `scenario` as it is), in the order of [`super::Measured::rows`], integrated at the step the
/// fit takes ([`Record::integration_step`]); `None` where the model does not exist (a
/// non-positive area) or cannot be integrated.
pub fn whitened_residuals(
    scenario: &Scenario,
    record: &Record,
    theta: &V2,
) -> Option<Vec<Vec<f64>>> {
    whitened_residuals_at_step(scenario, record, theta, record.integration_step(scenario))
}

/// [`whitened_residuals`] with the model integrated in steps of at most `max_step` s.
pub fn whitened_residuals_at_step(
    scenario: &Scenario,
    record: &Record,
    theta: &V2,
    max_step: f64,
) -> Option<Vec<Vec<f64>>> {
    let s = with_theta(scenario, theta)?;
    let plant = DrifterPlant::new(&s).ok()?;
    let samples = states_at_fixed_step(&plant, &plant.initial_state(), &record.t, max_step).ok()?;
    let rows = record.measured.rows(&record.noise);
    Some(
        rows.iter()
            .map(|&(r, sigma)| {
                record.z.iter().zip(&samples).map(|(z, x)| (z[r] - x[r]) / sigma).collect()
            })
            .collect(),
    )
}

fn cost_of(residuals: &[Vec<f64>]) -> f64 {
    0.5 * residuals.iter().flatten().map(|r| r * r).sum::<f64>()
}

/// Cells per axis of the grid over the box `corner` (one corner at `Θ = 0`), chosen from the
/// record's own model: at the scenario's initial estimate `Θ₀` (or the box's centre, if `Θ₀` is
/// no physical drag), a step of one cell `h` along each axis is taken both ways, and the
/// remainder of the whitened output's change beyond its first-order part `S h` (the
/// sensitivities of [`super::sensitivity`]) is compared with that part. The remainder grows
/// about as `h`, so the cells are as many as make it [`CELL_NONLINEARITY`] of the first-order
/// change: over one cell the cost is close to its quadratic model, and a basin, which needs a
/// ridge to end, spans several cells. Longer records and faster dynamics give more cells;
/// the count is clamped to `[min_cells, max_cells]`, and is `max_cells` where the probe fails.
pub fn grid_cells(
    scenario: &Scenario,
    record: &Record,
    corner: &V2,
    search: &GlobalSearch,
) -> [usize; 2] {
    let (lo, hi) = (search.min_cells.max(2), search.max_cells.max(search.min_cells.max(2)));
    let theta0 = Some(scenario.initial_estimate())
        .filter(|t| t.iter().zip(corner.iter()).all(|(v, c)| v / c > 0.0 && v / c < 1.0))
        .unwrap_or(*corner * 0.5);
    // The model's sensitivities and residuals at Θ₀, shared by both axes' probes.
    let at_theta0 = || -> Option<_> {
        let s = with_theta(scenario, &theta0)?;
        let plant = DrifterPlant::new(&s).ok()?;
        let s0 = nalgebra::DMatrix::zeros(row::COUNT, 2);
        let sens = sensitivities_at_fixed_step(&plant, &plant.initial_state(), &s0, &record.t);
        Some((sens.ok()?, whitened_residuals_at_step(scenario, record, &theta0, FIXED_STEP_S)?))
    };
    let Some((sens, r0)) = at_theta0() else { return [hi, hi] };
    let rows = record.measured.rows(&record.noise);
    let n_probe = lo as f64;
    let probe = |axis: usize| -> Option<usize> {
        let h = corner[axis] / n_probe;
        let mut worst = 0.0_f64;
        for sign in [1.0, -1.0] {
            let mut theta = theta0;
            theta[axis] += sign * h;
            let r1 = whitened_residuals_at_step(scenario, record, &theta, FIXED_STEP_S)?;
            let (mut remainder, mut first) = (0.0, 0.0);
            for (q, &(r, sigma)) in rows.iter().enumerate() {
                for (k, x) in sens.iter().enumerate() {
                    // The residual falls as the output rises.
                    let linear = -x.s[(r, axis)] * sign * h / sigma;
                    remainder += (r1[q][k] - r0[q][k] - linear).powi(2);
                    first += linear * linear;
                }
            }
            worst = worst.max((remainder / first).sqrt());
        }
        let cells = (n_probe * worst / CELL_NONLINEARITY).ceil();
        cells.is_finite().then(|| (cells as usize).clamp(lo, hi))
    };
    [probe(0).unwrap_or(hi), probe(1).unwrap_or(hi)]
}

/// The cost of one grid cell: at [`GRID_STEP_S`], or at [`FIXED_STEP_S`] where the coarser step
/// does not stay finite; infinite where the model does not exist.
fn cell_cost(scenario: &Scenario, record: &Record, theta: &V2) -> f64 {
    [GRID_STEP_S, FIXED_STEP_S]
        .iter()
        .find_map(|&step| whitened_residuals_at_step(scenario, record, theta, step))
        .map_or(f64::INFINITY, |r| cost_of(&r))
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
    // One step for every local fit: it belongs to the record.
    let step_s = record.integration_step(scenario);
    let corner = scenario.theta_star() * search.box_factor;
    let [ni, nj] = grid_cells(scenario, record, &corner, search);
    let centre = |i: usize, j: usize| {
        V2::new(corner.x * (i as f64 + 0.5) / ni as f64, corner.y * (j as f64 + 0.5) / nj as f64)
    };
    let costs: Vec<f64> = (0..ni * nj)
        .into_par_iter()
        .map(|k| cell_cost(scenario, record, &centre(k / nj, k % nj)))
        .collect();
    let at = |i: usize, j: usize| costs[i * nj + j];
    let mut starts: Vec<(f64, V2)> = (0..ni * nj)
        .filter(|&k| {
            let (i, j) = (k / nj, k % nj);
            let c = costs[k];
            c.is_finite()
                && (i.saturating_sub(1)..=(i + 1).min(ni - 1))
                    .all(|a| (j.saturating_sub(1)..=(j + 1).min(nj - 1)).all(|b| at(a, b) >= c))
        })
        .map(|k| (costs[k], centre(k / nj, k % nj)))
        .collect();
    starts.sort_by(|a, b| a.0.total_cmp(&b.0));
    starts.truncate(search.starts.max(1));
    // The scenario's own initial estimate is always one of the starts.
    starts.push((f64::NAN, scenario.initial_estimate()));
    let patient = LevenbergMarquardt::new().with_patience(search.start_patience.max(1));
    let mut fits: Vec<Fit> = starts
        .par_iter()
        .filter_map(|(_, theta0)| {
            fit_at_step(scenario, record, theta0, nuisance, patient, step_s).ok()
        })
        .collect();
    if !fits.iter().any(Fit::converged) {
        // No start converged within its patience: the lowest goes on at the default patience.
        if let Some(lowest) = fits
            .iter()
            .filter(|f| f.residual_rms.is_finite())
            .min_by(|a, b| a.residual_rms.total_cmp(&b.residual_rms))
        {
            let from = lowest.theta;
            let before = lowest.evaluations;
            let lm = LevenbergMarquardt::new();
            if let Ok(mut f) = fit_at_step(scenario, record, &from, nuisance, lm, step_s) {
                f.evaluations += before;
                fits.push(f);
            }
        }
    }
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
    Ok(GlobalFit { best, second, cells: ni * nj, evaluations })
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
    /// A bias of `Θ̂` estimated outside the fit, if one was given ([`Check::with_bias`]).
    pub bias: Option<Bias>,
}

/// `d² = bᵀ P⁻¹ b` of a bias `b` of `Θ̂` above which the fit is inconsistent. A bias leaves the
/// residuals white when the model errs in a way the fit absorbs into `Θ̂` (angles read between
/// the rows of a log, say), so the residual tests cannot see it; the 95 % ellipse of a fit
/// biased by `d²` covers the truth with the probability of the noncentral χ²₂ with
/// noncentrality `d²` below 5.99: 94.2 % at `d²` = 0.1, 92.7 % at 0.3, 91.0 % at 0.5 and
/// 86.7 % at 1. At 0.3 it is still within the 92.5–97.5 % a 95 % interval is held to.
pub const BIAS_D2_LIMIT: f64 = 0.3;

/// A bias of `Θ̂` estimated outside the fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bias {
    /// What biases the fit, in words (e.g. `reading the rudder angles between rows`).
    pub source: &'static str,
    /// The bias, 1/m.
    pub bias: V2,
    /// `bᵀ P⁻¹ b` with the fit's covariance `P`.
    pub d2: f64,
}

impl Bias {
    /// Whether the bias is large enough to make the fit inconsistent ([`BIAS_D2_LIMIT`]).
    pub fn fails(&self) -> bool {
        self.d2.is_nan() || self.d2 > BIAS_D2_LIMIT
    }
}

impl Check {
    /// The tests that failed.
    pub fn failed(&self) -> impl Iterator<Item = &Test> {
        self.tests.iter().filter(|t| t.p_value < self.level)
    }

    /// The check with a bias `bias` of `Θ̂` from `source`, estimated outside the fit, whose
    /// covariance is `covariance`: above [`BIAS_D2_LIMIT`] the verdict is
    /// [`Verdict::Inconsistent`] whatever the residuals say.
    pub fn with_bias(
        mut self,
        source: &'static str,
        bias: V2,
        covariance: &nalgebra::Matrix2<f64>,
    ) -> Check {
        let d2 = covariance
            .try_inverse()
            .map_or(f64::INFINITY, |info| (bias.transpose() * info * bias)[(0, 0)]);
        let b = Bias { source, bias, d2 };
        if b.fails() {
            self.verdict = Verdict::Inconsistent;
        }
        self.bias = Some(b);
        self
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
    Check { verdict, tests, level, bias: None }
}
