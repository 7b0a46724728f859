//! Feedback in the loop: a [`Controller`] sets the rudder commands at its own rate from the
//! sampled, noisy measurement and the current `(Θ̂, P)`; a slew-limited servo moves each rudder
//! toward its command; the plant (the scenario's drifter at its own `Θ*`) is integrated between
//! samples; and the estimator of the loop reads the same measurement.
//!
//! The servo: between two samples `t_k`, `t_{k+1}` each angle moves linearly from `φ_k` to
//! `φ_{k+1} = φ_k + clamp(c − φ_k, ±ω_max Δt)`, inside the rudder limits, so that the angle the
//! plant feels is piecewise linear with its corners at the samples. A run's logged angles, read
//! back as a tabulated input (linear between rows), are then exactly what the plant felt, and
//! [`LoopRun::replay_input`] reproduces the logged trajectory (a test holds it to 1e-6 m).
//!
//! Where `Θ` comes from ([`ThetaSource`]): the truth (oracle), a fixed value (the grid corner of
//! eqs (22)–(23): non-adaptive), or a recursive estimator of [`crate::identify::online`] on the
//! loop's own measurement (certainty-equivalence adaptive). Whatever the source, the controller
//! reads the plant state from a filter on that measurement ([`Observation::state`]): the
//! adaptive estimator's own, or, with `Θ` known or fixed, an extended Kalman filter with `Θ`
//! pinned (its prior standard deviation [`PINNED_SIGMA`]). Every estimator integrates the plant
//! under the angles the loop has applied ([`crate::identify::AngleLog`]), not the scenario's
//! input. The paper is silent on all of this; the servo's slew rate is a named field
//! ([`Servo::slew_rad_s`]).

use nalgebra::{DMatrix, Matrix2};

use crate::identify::ekf::Ekf;
use crate::identify::online::{Estimate, Recursive};
use crate::identify::{sensitivities_at_fixed_step_from, IdentifyError, Measured, OnlineKind};
use crate::identify::{AngleLog, DrifterPlant, ParametricSystem};
use crate::input::{InputConfig, Table};
use crate::measurement::Sampled;
use crate::model::Drifter;
use crate::plane::V2;
use crate::scenario::Scenario;

/// A rudder servo: the limits and the largest rate of each rudder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Servo {
    /// `[lo, hi]`, rad.
    pub limits_rad: [f64; 2],
    /// Largest angular rate, rad/s.
    pub slew_rad_s: f64,
}

impl Servo {
    /// The angles one sample interval `dt` after `phi` toward `command`.
    pub fn step(&self, phi: [f64; 2], command: [f64; 2], dt: f64) -> [f64; 2] {
        let reach = self.slew_rad_s * dt;
        let mut out = phi;
        for i in 0..2 {
            let c = command[i].clamp(self.limits_rad[0], self.limits_rad[1]);
            out[i] = (phi[i] + (c - phi[i]).clamp(-reach, reach))
                .clamp(self.limits_rad[0], self.limits_rad[1]);
        }
        out
    }
}

/// What a controller knows at a command instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// The measurement (the plant state's layout).
    pub z: [f64; 6],
    /// The loop's filtered estimate of the plant state `(p, ṗ, θ, ω)`.
    pub state: [f64; 6],
    /// The rudder angles now (the servo's own encoders), rad.
    pub angles: [f64; 2],
}

/// A feedback law for the rudders.
pub trait Controller {
    /// Seconds between commands (a multiple of the sampling period).
    fn period_s(&self) -> f64;
    /// The command at `t` from what is observed and the estimate of `Θ`.
    fn command(&mut self, t: f64, observed: &Observation, estimate: &Estimate) -> [f64; 2];
}

/// Prior standard deviation of `Θ`, 1/m, in the state filter of a loop whose `Θ` is known or
/// fixed: small enough that the filter never moves it.
pub const PINNED_SIGMA: f64 = 1e-9;

/// Where the controller's `Θ` comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ThetaSource {
    /// The truth `Θ*`, with zero covariance.
    Oracle,
    /// A fixed value, with the tuning rule's prior covariance.
    Fixed(V2),
    /// A recursive estimator on the loop's measurement, from the scenario's initial estimate.
    Adaptive(OnlineKind),
}

/// A closed-loop run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LoopRun {
    /// Sample times, s (the first is 0).
    pub t: Vec<f64>,
    /// True plant states `(p, ṗ, θ, ω)` at the samples.
    pub truth: Vec<[f64; 6]>,
    /// Measurements at the samples (the truth at 0).
    pub z: Vec<[f64; 6]>,
    /// Rudder angles the plant felt at the samples, rad.
    pub angles: Vec<[f64; 2]>,
    /// Commands in force from each sample on, rad.
    pub commands: Vec<[f64; 2]>,
    /// The loop's estimate of the plant state at each sample.
    pub state: Vec<[f64; 6]>,
    /// `Θ̂` the controller used at each sample.
    pub theta: Vec<V2>,
    /// Its covariance.
    pub covariance: Vec<Matrix2<f64>>,
}

impl LoopRun {
    /// The logged angles as a tabulated input (linear between rows): what the plant felt.
    pub fn replay_input(&self) -> InputConfig {
        InputConfig::Table(Table {
            t_s: self.t.clone(),
            angles_rad: (0..2).map(|i| self.angles.iter().map(|a| a[i]).collect()).collect(),
        })
    }
}

/// The plant over one sample interval with the angles linear between its ends.
struct ServoPlant<'a> {
    drifter: &'a Drifter,
    flow: &'a crate::flow::FlowConfig,
    span: (f64, f64),
    angles: ([f64; 2], [f64; 2]),
}

impl ParametricSystem for ServoPlant<'_> {
    fn states(&self) -> usize {
        6
    }
    fn parameters(&self) -> usize {
        0
    }
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        let w = ((t - self.span.0) / (self.span.1 - self.span.0)).clamp(0.0, 1.0);
        let (a, b) = self.angles;
        let phi = [a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1])];
        dx.copy_from_slice(&plant_rhs(self.drifter, self.flow, x, &phi));
    }
    fn d_theta(&self, _t: f64, _x: &[f64]) -> DMatrix<f64> {
        DMatrix::zeros(6, 0)
    }
    /// `f` alone: without parameters the sensitivity equations are empty.
    fn derivatives(&self, t: f64, x: &[f64], dx: &mut [f64], _: &mut [f64], _: &mut [f64]) -> bool {
        self.rhs(t, x, dx);
        false
    }
}

/// `ẋ = (ṗ, p̈, ω, θ̈)` of the two-rudder plant (eqs (2), (6), (9)) at the state `x = (p, ṗ, θ, ω)`
/// and the angles `phi`: the right-hand side of the loop's truth and of the planning model.
pub fn plant_rhs(
    drifter: &Drifter,
    flow: &crate::flow::FlowConfig,
    x: &[f64],
    phi: &[f64; 2],
) -> [f64; 6] {
    let s = DrifterPlant::state(x);
    let (p_ddot, theta_ddot, _) = drifter.two_rudder_dynamics(&s, flow, phi);
    [s.velocity.x, s.velocity.y, p_ddot.x, p_ddot.y, s.angular_velocity, theta_ddot]
}

/// The state one interval on, by the fixed-step integration of the estimators
/// ([`crate::identify::FIXED_STEP_S`]).
pub fn advance(
    drifter: &Drifter,
    flow: &crate::flow::FlowConfig,
    x: &[f64; 6],
    span: (f64, f64),
    angles: ([f64; 2], [f64; 2]),
) -> Result<[f64; 6], IdentifyError> {
    let sys = ServoPlant { drifter, flow, span, angles };
    let out = sensitivities_at_fixed_step_from(&sys, span.0, x, &DMatrix::zeros(6, 0), &[span.1])?;
    let mut next = [0.0; 6];
    next.copy_from_slice(out[0].x.as_slice());
    Ok(next)
}

/// Runs the loop for `horizon_s` from the scenario's initial state with the rudders at
/// `start_angles`: measurement `noise` (its rate is the loop's; `None` measures the truth,
/// noise-free, at 10 Hz), every quantity measured.
pub fn run(
    scenario: &Scenario,
    controller: &mut dyn Controller,
    servo: Servo,
    theta: ThetaSource,
    noise: Option<Sampled>,
    start_angles: [f64; 2],
    horizon_s: f64,
) -> Result<LoopRun, IdentifyError> {
    scenario.validate()?;
    let rate = noise.map_or(10.0, |n| n.rate_hz);
    let dt = 1.0 / rate;
    let n = (horizon_s * rate).round() as usize;
    if n == 0 || !horizon_s.is_finite() {
        return Err(IdentifyError::RecordLength(horizon_s));
    }
    let every = ((controller.period_s() / dt).round() as usize).max(1);
    let drifter = scenario.drifter();
    let star = drifter.theta_star();
    let tuning = crate::identify::online::Tuning::rule(scenario);
    let prior = Matrix2::identity() * tuning.theta_sigma.powi(2);
    // The estimator reads the noisy measurement; noise-free runs give it a millionth of the
    // default noise, since a filter needs a positive R.
    let sensor = noise.unwrap_or_else(|| Sampled::gnss_imu(0).scaled(1e-6));
    let theta0 = scenario.initial_estimate();
    let pinned = crate::identify::online::Tuning { theta_sigma: PINNED_SIGMA, theta_walk: 0.0 };
    let mut estimator: Box<dyn Recursive + '_> = match theta {
        ThetaSource::Adaptive(kind) => kind.start(scenario, Measured::ALL, &sensor, &theta0)?,
        ThetaSource::Oracle => Box::new(Ekf::new(scenario, Measured::ALL, &sensor, &star, pinned)?),
        ThetaSource::Fixed(v) => Box::new(Ekf::new(scenario, Measured::ALL, &sensor, &v, pinned)?),
    };
    let mut estimate = match theta {
        ThetaSource::Oracle => Estimate { theta: star, covariance: Matrix2::zeros() },
        ThetaSource::Fixed(v) => Estimate { theta: v, covariance: prior },
        ThetaSource::Adaptive(_) => Estimate { theta: theta0, covariance: prior },
    };
    let adaptive = matches!(theta, ThetaSource::Adaptive(_));
    let mut rng = noise.map(|n| n.noise());
    let i = &scenario.initial;
    let mut x = [
        i.position_m[0],
        i.position_m[1],
        i.velocity_m_s[0],
        i.velocity_m_s[1],
        i.heading_rad,
        i.angular_velocity_rad_s,
    ];
    let mut phi = servo.step(start_angles, start_angles, 0.0);
    let log: AngleLog = std::rc::Rc::new(std::cell::RefCell::new(Table {
        t_s: vec![0.0],
        angles_rad: vec![vec![phi[0]], vec![phi[1]]],
    }));
    estimator.follow(log.clone());
    let mut out = LoopRun::default();
    let mut z = x;
    let mut observed = Observation { z, state: x, angles: phi };
    let mut command = controller.command(0.0, &observed, &estimate);
    for k in 0..=n {
        let t = k as f64 * dt;
        if k > 0 {
            let next = servo.step(phi, command, dt);
            x = advance(&drifter, &scenario.flow, &x, (t - dt, t), (phi, next))?;
            phi = next;
            {
                let mut log = log.borrow_mut();
                log.t_s.push(t);
                log.angles_rad[0].push(phi[0]);
                log.angles_rad[1].push(phi[1]);
            }
            z = match rng.as_mut() {
                Some(r) => r.measure(&DrifterPlant::state(&x)).to_array(),
                None => x,
            };
            let e = estimator.update(t, &z)?;
            if adaptive {
                estimate = e;
            }
            observed = Observation { z, state: estimator.state(), angles: phi };
            if k % every == 0 {
                command = controller.command(t, &observed, &estimate);
            }
        }
        out.t.push(t);
        out.truth.push(x);
        out.z.push(z);
        out.angles.push(phi);
        out.commands.push(command);
        out.state.push(observed.state);
        out.theta.push(estimate.theta);
        out.covariance.push(estimate.covariance);
    }
    Ok(out)
}
