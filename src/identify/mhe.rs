//! Moving-horizon estimation of `Θ`: the output-error maximum likelihood of [`super::mle`]
//! re-solved every [`Mhe::cadence_s`] on the samples of the last [`Mhe::window_s`] (and at least
//! [`MIN_WINDOW_SAMPLES`]), warm-started,
//! with what the older samples said about `Θ` carried as an arrival cost.
//!
//! The plant is deterministic from a known initial state, so the state at the window's start
//! `t_a` is a function of `Θ` alone; it is carried to first order about the anchor `Θ_a` at which
//! it was integrated, `x_a(Θ) ≈ x̂_a + S_a (Θ − Θ_a)` with `S_a = ∂x(t_a)/∂Θ`. A solve minimises
//!
//! ```text
//! ½ (Θ − m_a)ᵀ F_a (Θ − m_a) + ½ Σ_{t_a < t_k ≤ t} ‖R^{-1/2} (z_k − H x(t_k; Θ))‖²
//! ```
//!
//! by Levenberg–Marquardt, `x(t; Θ)` integrated from `(t_a, x_a(Θ))` with the sensitivity
//! `S(t_a) = S_a`, so that the Jacobian is the total derivative. A solve starts at the last
//! one's `Θ̂`, where the window is already integrated up to the new samples (only those are
//! integrated), and stops when the Gauss–Newton step left is below [`NEWTON_DECREMENT`] in the
//! window's information metric (or by the solver's own tolerances, [`SOLVE_TOLERANCE`]).
//!
//! A solve's evaluation near the last point `Θ_c` at which the window was integrated does not
//! integrate it again: it carries that integration to first order,
//! `x(t_k; Θ) ≈ x(t_k; Θ_c) + S_k (Θ − Θ_c)`, the sensitivities `S_k` unchanged, and integrates
//! (exactly, at `Θ_c`) only the samples that arrived since. Near means within a radius in
//! standard deviations of the last solve's covariance ([`Mhe::carry_sigmas`] at most), within
//! [`Mhe::carry_relative`] of `|Θ_c|`, and while the window has grown by less than
//! [`CARRY_GROWTH`] since `Θ_c` was integrated. Each fresh integration measures what the carry
//! would have got wrong over its move and shortens the radius so that the carry's shift of the
//! minimiser stays below [`CARRY_ERROR_SD`]; the relative bound keeps the first moves, before any
//! such measurement, small against the scale on which the plant's response bends (short for long
//! records of positions alone, whose response to `Θ` compounds over time). Without the carry
//! every solve would integrate the whole window at least once, and a window that holds the whole
//! record (the hold, below) would cost a solve in proportion to the record.
//!
//! When samples leave the window they are folded into the arrival cost at the current `Θ̂`
//! (Gauss–Newton):
//!
//! ```text
//! F_a ← F_a + Σ S_kᵀ Hᵀ R⁻¹ H S_k,     m_a ← Θ̂ − F_a⁻¹ g,   g = ∇ (old arrival + dropped samples) at Θ̂
//! ```
//!
//! exact for a model linear in `Θ`, and the anchor moves to the last dropped sample, its state
//! integrated over the dropped samples at `Θ̂`. That carry re-centres the first-order model of
//! the anchor's state at every fold, and its second-order errors add up: on a 3600-s track of
//! parabolic-sinusoidal (seed 7001 of `Sampled::gnss_imu`) the carried downstream position was
//! 7.6e-4 m from the plant's integrated from the start, a third of what a 10-s window of
//! 2-cm fixes resolves, and the end estimate was 11.7 (Mahalanobis distance²) from the batch MLE.
//! So at [`Mhe::reanchor_s`] and each doubling of it (60, 120, 240, … s) the anchor's state and
//! sensitivity are recomputed exactly, integrated from the start at `Θ̂`: the same track's
//! distance² became 0.00. These integrations cost at most twice one integration of the whole
//! record, a constant per sample. Nothing
//! leaves the window before [`Mhe::hold_s`] (30 s): folded in while `Θ̂` is still coarse, the
//! first samples' linearisation errors grow on long records. The cost of a solve is bounded by
//! the longer of the hold and the window, whatever the record's length; memory holds the window.
//! Until the record is [`Mhe::hold_s`] long, a solve is the MLE of the whole prefix with the prior
//! `N(Θ_0, σ²I)` of [`super::online::Tuning::rule`] (`m_a = Θ_0`, `F_a = I/σ²`), the one tuning
//! rule of every recursive estimator here. Between solves the estimate is the last solve's.
//!
//! The paper is silent on online estimation; the cadence (1 s), the window (10 s, at least 100
//! samples) and the hold (30 s) are this module's choices ([`Mhe::DEFAULT_CADENCE_S`], [`Mhe::DEFAULT_WINDOW_S`]): a window long
//! enough that `Θ̂` is already near the bound when a sample leaves it (so the linearisation of
//! the arrival cost is good), short enough that a solve stays cheap.
//!
//! References: Rao, Rawlings & Mayne, *Constrained state estimation for nonlinear discrete-time
//! systems: stability and moving horizon approximations*, IEEE TAC 48 (2003); Ljung (1999) §11
//! on recursive prediction-error methods.

mod carry;
mod window;

pub use carry::{CARRY_ERROR_SD, CARRY_GROWTH};

use std::collections::VecDeque;

use levenberg_marquardt::LevenbergMarquardt;
use nalgebra::{DMatrix, DVector, Matrix2};

use super::error::IdentifyError;
use super::fisher::crlb;
use super::online::{Estimate, Recursive, Tuning};
use super::plant::{DrifterPlant, PlantOnly};
use super::record::Measured;
use super::sensitivity::{sensitivities_at_step_from, SensitivitySample};
use crate::measurement::Sampled;
use crate::plane::V2;
use crate::scenario::Scenario;

/// Relative tolerance of a solve on the step and on the decrease of the cost: a step of 10⁻⁶
/// of `|Θ|` (about 4·10⁻⁶ 1/m) is a thousandth of the bound's standard deviation on a 30-s record
/// at the default noise, and a relative decrease of 10⁻⁶ of a cost of thousands is far below
/// its statistical scale of 1.
pub const SOLVE_TOLERANCE: f64 = 1e-6;

/// Fewest samples the window keeps, whatever [`Mhe::window_s`]: at 1 Hz ten seconds of
/// fixes say too little about `Θ` for the arrival cost's linearisation to be good.
pub const MIN_WINDOW_SAMPLES: usize = 100;

/// The estimator between samples.
pub struct Mhe<'a> {
    scenario: &'a Scenario,
    measured: Measured,
    noise: Sampled,
    plant: DrifterPlant<'a>,
    rows: Vec<(usize, f64)>,
    tuning: Tuning,
    /// Seconds of record between solves.
    pub cadence_s: f64,
    /// Seconds of record in the window.
    pub window_s: f64,
    /// Seconds of record before anything leaves the window: the estimate is then the MLE of
    /// the whole prefix, and the first samples are folded into the arrival cost only once `Θ̂`
    /// is precise enough for its linearisation.
    pub hold_s: f64,
    /// The anchor's first exact recomputation, s; then at every doubling of it.
    pub reanchor_s: f64,
    /// Longest integration step, s: [`super::record::integration_step`] for a record of the
    /// scenario's horizon (`convergence.horizon_s`) at the sensor's rate, the step the batch
    /// MLE takes on such a record; at each exact recomputation of the anchor
    /// ([`Mhe::reanchor_s`]) shortened, if need be, to the step of a record twice as long as the
    /// one seen (an integration error that is hidden in 30 s of data shows in an hour of it).
    pub step_s: f64,
    /// Samples after the window's start `(t, z)`.
    window: VecDeque<(f64, [f64; 6])>,
    /// The window's start and the plant state and sensitivity there at the anchor.
    t_a: f64,
    x_a: [f64; 6],
    s_a: Matrix62,
    theta_a: V2,
    /// Arrival cost: information and centre.
    f_a: Matrix2<f64>,
    m_a: V2,
    /// The last solve.
    estimate: Estimate,
    next_solve: f64,
    /// The plant state at `Θ̂` at the last sample [`Recursive::state`] reached, with that
    /// sample's time: the next call integrates only the samples after it. Cleared whenever
    /// `Θ̂` or the anchor changes.
    tip: std::cell::Cell<Option<(f64, [f64; 6])>>,
    /// The window integrated from the anchor at a few `Θ` (the last solve's evaluations): an
    /// evaluation at one of them integrates only the samples after the ones it holds. The
    /// integration restarts at every sample, so the numbers are those of integrating the whole
    /// window again. Emptied when the anchor is recomputed or the input changes.
    integrated: std::cell::RefCell<Vec<Integrated>>,
    /// Residual evaluations of the last solve (0 when the update did not solve).
    pub evaluations: usize,
    /// The first-order carry's linearisation point and radius.
    carry: carry::Carry,
    /// How far from `Θ_c`, in standard deviations of the last solve's covariance, a solve's
    /// evaluation is carried to first order instead of integrated (see the module
    /// documentation); 0 integrates every evaluation. The paper is silent;
    /// [`Mhe::DEFAULT_CARRY_SIGMAS`].
    pub carry_sigmas: f64,
    /// Largest move from the linearisation point `Θ_c`, relative to `|Θ_c|`, that a solve's
    /// evaluation carries to first order: while the estimate is still far from the bound (its
    /// standard deviation a large part of `|Θ|`), the standard-deviation rule alone would carry
    /// moves across which the plant is not linear in `Θ`. [`Mhe::DEFAULT_CARRY_RELATIVE`].
    pub carry_relative: f64,
    /// Samples integrated with their sensitivities so far, every integration counted: the
    /// estimator's work.
    integrated_samples: std::cell::Cell<usize>,
}

/// The plant state and sensitivity at the window's first samples, integrated from the anchor
/// at `theta`.
struct Integrated {
    theta: V2,
    out: Vec<SensitivitySample>,
}

/// Most integrations [`Mhe`] keeps (a solve's accepted and rejected points).
const KEPT_INTEGRATIONS: usize = 4;

/// Whether two `Θ` are the same bits (an integration at one is the integration at the other).
fn same_bits(a: &V2, b: &V2) -> bool {
    a.iter().zip(b.iter()).all(|(x, y)| x.to_bits() == y.to_bits())
}

type Matrix62 = nalgebra::Matrix6x2<f64>;

/// Whitened residuals, their Jacobian in `Θ`, and the plant state and sensitivity at the last
/// sample, of a stretch of samples integrated from the anchor.
type WindowFit = (DVector<f64>, DMatrix<f64>, [f64; 6], Matrix62);

impl<'a> Mhe<'a> {
    /// Default cadence of the solves, s.
    pub const DEFAULT_CADENCE_S: f64 = 1.0;
    /// Default window, s.
    pub const DEFAULT_WINDOW_S: f64 = 10.0;
    /// Default hold before the first marginalisation, s.
    pub const DEFAULT_HOLD_S: f64 = 30.0;
    /// Default first exact recomputation of the anchor, s: twice the hold, so that records of
    /// the online study (30 and 60 s) never need one before their last estimate.
    pub const DEFAULT_REANCHOR_S: f64 = 60.0;
    /// Default [`Mhe::carry_sigmas`]: three standard deviations, about what `Θ̂` moves while the
    /// record's length doubles, so that the window is integrated a number of times that grows
    /// with the logarithm of the record's length rather than once per solve. The paper is
    /// silent on online estimation; both defaults are this module's choices.
    pub const DEFAULT_CARRY_SIGMAS: f64 = 3.0;
    /// Default [`Mhe::carry_relative`]: 3 × 10⁻³. With a GNSS receiver alone at 1 Hz over 60 s
    /// a relative radius of 10⁻² carried some records of parabolic-constant into another minimum;
    /// at 3 × 10⁻³ the test `mhe_carry_moves_the_estimate_by_a_small_part_of_its_deviation_for_less_work`
    /// (`tests/online.rs`) holds such records, and those of the full sensor, to a tenth of a
    /// standard deviation of the estimate that integrates every evaluation.
    pub const DEFAULT_CARRY_RELATIVE: f64 = 3e-3;

    /// The estimator at `t = 0` from `theta0`, for records of `measured` with `noise`.
    pub fn new(
        scenario: &'a Scenario,
        measured: Measured,
        noise: &Sampled,
        theta0: &V2,
        tuning: Tuning,
    ) -> Result<Mhe<'a>, IdentifyError> {
        let rows = measured.checked_rows(noise)?;
        let plant = DrifterPlant::new(scenario)?;
        let x_a = plant.initial_state();
        let prior = Matrix2::identity() / tuning.theta_sigma.powi(2);
        let step_s = step_for(scenario, measured, noise, scenario.convergence.horizon_s);
        Ok(Mhe {
            scenario,
            measured,
            noise: *noise,
            plant,
            rows,
            tuning,
            cadence_s: Self::DEFAULT_CADENCE_S,
            window_s: Self::DEFAULT_WINDOW_S,
            hold_s: Self::DEFAULT_HOLD_S,
            reanchor_s: Self::DEFAULT_REANCHOR_S,
            step_s,
            window: VecDeque::new(),
            t_a: 0.0,
            x_a,
            s_a: Matrix62::zeros(),
            theta_a: *theta0,
            f_a: prior,
            m_a: *theta0,
            estimate: Estimate { theta: *theta0, covariance: Matrix2::identity() / prior[(0, 0)] },
            next_solve: Self::DEFAULT_CADENCE_S,
            tip: std::cell::Cell::new(None),
            integrated: std::cell::RefCell::new(Vec::new()),
            evaluations: 0,
            carry: carry::Carry::new(Self::DEFAULT_CARRY_SIGMAS),
            carry_sigmas: Self::DEFAULT_CARRY_SIGMAS,
            carry_relative: Self::DEFAULT_CARRY_RELATIVE,
            integrated_samples: std::cell::Cell::new(0),
        })
    }

    /// Samples held in the window (the estimator's only memory that grows with data).
    pub fn window_len(&self) -> usize {
        self.window.len()
    }

    /// Samples integrated with their sensitivities so far, over every integration of the
    /// window: the estimator's work, which the first-order carry of [`Mhe::carry_sigmas`] cuts.
    pub fn integrated_samples(&self) -> usize {
        self.integrated_samples.get()
    }

    /// Residuals and Jacobian of the window's samples `samples` at `theta`, from the anchor.
    fn window_residuals(&self, theta: &V2, samples: &[(f64, [f64; 6])]) -> Option<WindowFit> {
        let mut kept = self.integrated.borrow_mut();
        let found = kept.iter().position(|c| same_bits(&c.theta, theta));
        let reused = found.map_or(0, |i| {
            kept[i].out.iter().zip(samples).take_while(|(o, (t, _))| o.t == *t).count()
        });
        if reused < samples.len() {
            let plant = self.plant.with_theta(theta)?;
            let times: Vec<f64> = samples[reused..].iter().map(|(t, _)| *t).collect();
            self.integrated_samples.set(self.integrated_samples.get() + times.len());
            let fresh = match found.filter(|_| reused > 0) {
                Some(i) => {
                    let last = &kept[i].out[reused - 1];
                    let (t0, x0, s0) = (last.t, last.x.as_slice().to_vec(), last.s.clone());
                    sensitivities_at_step_from(&plant, t0, &x0, &s0, &times, self.step_s)
                }
                None => {
                    let dx = self.s_a * (theta - self.theta_a);
                    let start: Vec<f64> =
                        self.x_a.iter().zip(dx.iter()).map(|(x, d)| x + d).collect();
                    let s0 = DMatrix::from_column_slice(6, 2, self.s_a.as_slice());
                    sensitivities_at_step_from(&plant, self.t_a, &start, &s0, &times, self.step_s)
                }
            }
            .ok()?;
            match found {
                Some(i) => {
                    let mut entry = kept.remove(i);
                    entry.out.truncate(reused);
                    entry.out.extend(fresh);
                    kept.push(entry);
                }
                None => kept.push(Integrated { theta: *theta, out: fresh }),
            }
            if kept.len() > KEPT_INTEGRATIONS {
                // The oldest, unless it is the linearisation point's.
                let c = self.carry.point();
                let old = kept.iter().position(|e| c.is_none_or(|c| !same_bits(&e.theta, &c)));
                kept.remove(old.unwrap_or(0));
            }
        }
        let entry = kept.iter().find(|c| same_bits(&c.theta, theta))?;
        let out = &entry.out[..samples.len()];
        let m = samples.len() * self.rows.len();
        let (mut r, mut j) = (DVector::zeros(m), DMatrix::zeros(m, 2));
        let mut k = 0;
        for ((_, z), s) in samples.iter().zip(out) {
            for &(row, sigma) in &self.rows {
                r[k] = (z[row] - s.x[row]) / sigma;
                j[(k, 0)] = -s.s[(row, 0)] / sigma;
                j[(k, 1)] = -s.s[(row, 1)] / sigma;
                k += 1;
            }
        }
        let last = out.last()?;
        let mut x_end = [0.0; 6];
        x_end.copy_from_slice(last.x.as_slice());
        Some((r, j, x_end, Matrix62::from_column_slice(last.s.as_slice())))
    }

    /// Re-solves the window from the last estimate.
    fn solve(&mut self) -> Result<(), IdentifyError> {
        self.tip.set(None);
        let samples: Vec<_> = self.window.iter().copied().collect();
        let root = self.f_a.cholesky().ok_or(IdentifyError::SingularInnovation {
            time_s: samples.last().map_or(self.t_a, |s| s.0),
        })?;
        let mut problem = window::Window {
            mhe: self,
            samples: &samples,
            arrival: root.l().transpose(),
            theta: self.estimate.theta,
            at: None,
            evaluations: 0,
        };
        problem.evaluate();
        let gtol = problem.at.as_ref().map_or(0.0, |(r, j)| orthogonality_tolerance(r, j));
        let lm = LevenbergMarquardt::new()
            .with_ftol(SOLVE_TOLERANCE)
            .with_xtol(SOLVE_TOLERANCE)
            .with_gtol(gtol);
        let (problem, _report) = lm.minimize(problem);
        let evaluations = problem.evaluations;
        let theta = problem.theta;
        let Some((_, j)) = problem.at else {
            return Err(IdentifyError::NotPhysical {
                theta: [theta.x, theta.y],
                time_s: samples.last().map_or(self.t_a, |s| s.0),
            });
        };
        let info = j.transpose() * &j;
        let info = Matrix2::new(info[(0, 0)], info[(0, 1)], info[(1, 0)], info[(1, 1)]);
        let covariance = crlb(&info).ok_or(IdentifyError::SingularInnovation {
            time_s: samples.last().map_or(self.t_a, |s| s.0),
        })?;
        self.estimate = Estimate { theta, covariance };
        self.evaluations = evaluations;
        // The solution's integration and the linearisation point's, whichever are kept.
        let c = self.carry.point();
        self.integrated
            .borrow_mut()
            .retain(|e| same_bits(&e.theta, &theta) || c.is_some_and(|c| same_bits(&e.theta, &c)));
        Ok(())
    }

    /// Folds the samples older than the window into the arrival cost at the current `Θ̂`.
    fn marginalise(&mut self, t: f64) -> Result<(), IdentifyError> {
        self.tip.set(None);
        if t < self.hold_s {
            return Ok(());
        }
        let keep_after = t - self.window_s;
        let spare = self.window.len().saturating_sub(MIN_WINDOW_SAMPLES);
        let n_old = self.window.iter().take_while(|(tk, _)| *tk <= keep_after).count().min(spare);
        if n_old == 0 {
            return Ok(());
        }
        let old: Vec<_> = self.window.drain(..n_old).collect();
        let theta = self.estimate.theta;
        let (r, j, x_end, s_end) =
            self.window_residuals(&theta, &old).ok_or(IdentifyError::NotPhysical {
                theta: [theta.x, theta.y],
                time_s: old[n_old - 1].0,
            })?;
        let jt = j.transpose();
        let info = &jt * &j;
        let grad = &jt * &r;
        let f_new = self.f_a + Matrix2::new(info[(0, 0)], info[(0, 1)], info[(1, 0)], info[(1, 1)]);
        let g = self.f_a * (theta - self.m_a) + V2::new(grad[0], grad[1]);
        let inv = f_new
            .try_inverse()
            .ok_or(IdentifyError::SingularInnovation { time_s: old[n_old - 1].0 })?;
        self.m_a = theta - inv * g;
        // Θ's random walk (none by the rule) over the span the arrival cost moves.
        let spread = self.tuning.theta_walk.powi(2) * (old[n_old - 1].0 - self.t_a);
        self.f_a = (inv + Matrix2::identity() * spread)
            .try_inverse()
            .ok_or(IdentifyError::SingularInnovation { time_s: old[n_old - 1].0 })?;
        self.t_a = old[n_old - 1].0;
        self.x_a = x_end;
        self.s_a = s_end;
        self.theta_a = theta;
        // The window's integration at `Θ̂` from the new anchor is the old one's without the
        // dropped samples (the new anchor is its state there, `Θ_a = Θ̂`).
        {
            let mut kept = self.integrated.borrow_mut();
            kept.retain(|c| same_bits(&c.theta, &theta) && c.out.len() >= n_old);
            // Integrations from the old anchor at another `Θ` are gone, `Θ_c`'s with them
            // (unless it is `Θ̂`, whose integration is kept).
            if self.carry.point().is_some_and(|c| !same_bits(&c, &theta)) {
                self.carry.clear();
            }
            for c in kept.iter_mut() {
                c.out.drain(..n_old);
            }
        }
        if self.t_a >= self.reanchor_s {
            let longer = step_for(self.scenario, self.measured, &self.noise, 2.0 * self.t_a);
            self.step_s = self.step_s.min(longer);
            self.reanchor(&theta)?;
            while self.reanchor_s <= self.t_a {
                self.reanchor_s *= 2.0;
            }
        }
        Ok(())
    }

    /// The anchor's state and sensitivity at `theta`, integrated from the start (the plant's
    /// initial state does not depend on `Θ`) instead of carried from window to window.
    fn reanchor(&mut self, theta: &V2) -> Result<(), IdentifyError> {
        let plant = self
            .plant
            .with_theta(theta)
            .ok_or(IdentifyError::NotPhysical { theta: [theta.x, theta.y], time_s: self.t_a })?;
        let x0 = self.plant.initial_state();
        let s0 = DMatrix::zeros(6, 2);
        let out = sensitivities_at_step_from(&plant, 0.0, &x0, &s0, &[self.t_a], self.step_s)?;
        self.integrated.borrow_mut().clear();
        self.carry.clear();
        self.x_a.copy_from_slice(out[0].x.as_slice());
        self.s_a = Matrix62::from_column_slice(out[0].s.as_slice());
        Ok(())
    }
}

/// The `gtol` of a solve (the largest cosine between the residual and a column of the
/// Jacobian, as `levenberg_marquardt` defines it) below which the Gauss–Newton step left is
/// shorter than [`NEWTON_DECREMENT`]`^{1/2}` in the metric of the window's information, so
/// that a solve stops at the first point where one more step would move `Θ̂` by a few
/// hundredths of its standard deviation or less, without evaluating that step.
///
/// With the cosines `c`, the columns' correlation `ρ` and the residual `r`, the step's squared
/// length in that metric (its predicted decrease of `‖r‖²`) is `‖r‖² cᵀ G⁻¹ c ≤ 2 ‖r‖² max c² /
/// (1 − |ρ|)`, `G` the columns' Gram matrix of unit norm; `ρ` and `‖r‖` are taken at the solve's
/// start, where they are already known and barely differ from the optimum's.
fn orthogonality_tolerance(r: &DVector<f64>, j: &DMatrix<f64>) -> f64 {
    let (a, b) = (j.column(0), j.column(1));
    let rho = a.dot(&b) / (a.norm() * b.norm());
    let tol = (NEWTON_DECREMENT * (1.0 - rho.abs()) / 2.0).sqrt() / r.norm();
    if tol.is_finite() {
        tol
    } else {
        0.0
    }
}

/// Squared length, in the window's information metric, of the Gauss–Newton step at which a
/// solve stops ([`orthogonality_tolerance`]): about `(0.03 σ)²`, a lag behind the optimum that
/// adds at most 10⁻³ of the estimate's own variance, the same at every noise level (the
/// bound of [`orthogonality_tolerance`] is conservative, so most solves stop well below it).
pub const NEWTON_DECREMENT: f64 = 1e-3;

/// [`super::record::integration_step`] for a record of `span_s` at the sensor's rate.
fn step_for(scenario: &Scenario, measured: Measured, noise: &Sampled, span_s: f64) -> f64 {
    let period = noise.period_s();
    let samples = (span_s / period).round().max(1.0) as usize;
    let times: Vec<f64> = (1..=samples).map(|k| k as f64 * period).collect();
    super::record::integration_step(scenario, measured, noise, &times)
}

impl Recursive for Mhe<'_> {
    fn update(&mut self, t: f64, z: &[f64; 6]) -> Result<Estimate, IdentifyError> {
        self.window.push_back((t, *z));
        self.evaluations = 0;
        if t >= self.next_solve - 1e-9 {
            self.solve()?;
            while self.next_solve <= t + 1e-9 {
                self.next_solve += self.cadence_s;
            }
            self.marginalise(t)?;
        }
        Ok(self.estimate)
    }

    /// The window integrated from its anchor at `Θ̂` to its last sample; between solves only
    /// the samples since the last call are integrated (the same steps, so the same numbers).
    fn state(&self) -> [f64; 6] {
        let Some(&(t_last, _)) = self.window.back() else { return self.x_a };
        if let Some((t_tip, x_tip)) = self.tip.get() {
            if t_tip == t_last {
                return x_tip;
            }
            let plant = self.plant.with_theta(&self.estimate.theta);
            let times: Vec<f64> =
                self.window.iter().map(|(t, _)| *t).filter(|&t| t > t_tip).collect();
            let s0 = DMatrix::zeros(6, 0);
            let end = plant.and_then(|p| {
                sensitivities_at_step_from(&PlantOnly(p), t_tip, &x_tip, &s0, &times, self.step_s)
                    .ok()
            });
            if let Some(last) = end.as_ref().and_then(|out| out.last()) {
                let mut x = [0.0; 6];
                x.copy_from_slice(last.x.as_slice());
                self.tip.set(Some((t_last, x)));
                return x;
            }
        }
        let samples: Vec<_> = self.window.iter().copied().collect();
        match self.window_residuals(&self.estimate.theta, &samples) {
            Some(w) => {
                self.tip.set(Some((t_last, w.2)));
                w.2
            }
            None => self.x_a,
        }
    }

    fn follow(&mut self, log: super::plant::AngleLog) {
        self.integrated.borrow_mut().clear();
        self.carry.clear();
        self.tip.set(None);
        self.plant.follow(log);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identify::online::drive;
    use crate::identify::simulate_record;
    use crate::scenario::Case;

    /// Largest difference of the anchor's state from the plant integrated from the start at the
    /// anchor's `Θ`, after `len` seconds, with or without the exact recomputations.
    fn anchor_error(len: f64, reanchor: bool) -> f64 {
        let s = Scenario::paper(Case::ParabolicSinusoidal);
        let noise = Sampled::gnss_imu(7001);
        let record = simulate_record(&s, &noise, Measured::ALL, len).unwrap();
        let tuning = Tuning::rule(&s);
        let mut mhe = Mhe::new(&s, Measured::ALL, &noise, &s.initial_estimate(), tuning).unwrap();
        if !reanchor {
            mhe.reanchor_s = f64::INFINITY;
        }
        drive(&mut mhe, &record).unwrap();
        let plant = mhe.plant.with_theta(&mhe.theta_a).unwrap();
        let x0 = mhe.plant.initial_state();
        let s0 = DMatrix::zeros(6, 2);
        let exact =
            sensitivities_at_step_from(&plant, 0.0, &x0, &s0, &[mhe.t_a], mhe.step_s).unwrap();
        mhe.x_a.iter().zip(exact[0].x.iter()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
    }

    /// The state between solves, integrated only over the samples since the last call, is bit
    /// for bit the state integrated over the whole window (a closed loop reads it every sample).
    #[test]
    fn the_state_between_solves_is_the_whole_windows() {
        let s = Scenario::paper(Case::ParabolicConstant);
        let noise = Sampled::gnss_imu(7002);
        let record = simulate_record(&s, &noise, Measured::ALL, 45.0).unwrap();
        let tuning = Tuning::rule(&s);
        let mut mhe = Mhe::new(&s, Measured::ALL, &noise, &s.initial_estimate(), tuning).unwrap();
        let mut incremental = 0;
        for (t, z) in record.t.iter().zip(&record.z) {
            mhe.update(*t, z).unwrap();
            incremental += usize::from(mhe.tip.get().is_some());
            let fast = mhe.state();
            mhe.tip.set(None);
            assert_eq!(fast, mhe.state(), "at t = {t}");
        }
        assert!(incremental > 300, "only {incremental} calls found a cached state");
    }

    /// The anchor's state, carried from window to window to first order in `Θ`, drifts from the
    /// plant's; the exact recomputations at 60, 120 and 240 s hold it within 1e-6 over a 300-s
    /// record (1.2e-7 here; without them it is 5.9e-6, so the check can fail).
    #[test]
    fn the_anchor_stays_on_the_plants_trajectory() {
        let with = anchor_error(300.0, true);
        let without = anchor_error(300.0, false);
        assert!(with < 1e-6, "anchor off the trajectory by {with:e} with recomputation");
        assert!(without > 10.0 * with, "without: {without:e}, with: {with:e}");
    }
}
