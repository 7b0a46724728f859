//! A nonlinear model-predictive controller for a cross-stream target (or, with
//! [`Mpc::target_heading_rad`], a heading): at every re-plan it takes
//! the loop's state estimate and `Θ̂`, rolls the planning model ([`super::prediction`]) over a
//! receding horizon of piecewise-constant commands, minimises
//!
//! ```text
//! J = Σ_k (x_k − x*)² Δt / H  +  w_T (x_N − x*)²  +  w_u Σ_j |c_j − c_{j−1}|²
//! ```
//!
//! (the lateral error averaged over the horizon `H`, the error at its end, and the change
//! between consecutive commands, the first one against the rudders' present angles; for a
//! heading, `x − x*` is the heading error wrapped to `(−π, π]`, in rad) within the
//! rudder limits by PANOC ([`super::shooting`]), and applies the first segment's command until
//! the next re-plan. Each plan is warm-started from the previous one, read at the new segment
//! times (its last segment extended). With `Θ̂` from an online estimator this is
//! certainty-equivalence adaptive control; with `Θ*` it is the oracle.
//!
//! The paper is silent on control: the horizon, segment, cadence and weights are named fields
//! ([`MpcTuning`]) and the study states the values it uses.

use super::closed_loop::{Controller, Observation, Servo};
use super::prediction::{Point, Predictor};
use super::shooting::{Objective, PiecewiseConstant, Shooting};
use crate::identify::online::Estimate;
use crate::plane::V2;
use crate::scenario::Scenario;

/// The controller's tuning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcTuning {
    /// Seconds between re-plans.
    pub period_s: f64,
    /// Seconds per planned segment.
    pub segment_s: f64,
    /// Planned segments (the horizon is `segments × segment_s`).
    pub segments: usize,
    /// Weight of the squared error at the horizon's end, relative to the averaged error.
    pub terminal_weight: f64,
    /// Weight of a squared command change, 1/rad² (in m² of the error).
    pub change_weight: f64,
    /// PANOC iterations per re-plan.
    pub max_iterations: usize,
    /// PANOC's tolerance on the fixed-point residual.
    pub tolerance: f64,
    /// The planning model's step, s ([`Predictor::step_s`]).
    pub step_s: f64,
}

impl MpcTuning {
    /// The defaults: re-plan every second over 10 s in ten 1-s segments, the end error weighted
    /// as much as the mean, a command change of a radian costing as much as a centimetre of
    /// error held over the horizon, 10 PANOC iterations, a 0.2-s planning step. Chosen on the
    /// parabolic flow's push to ±100 m from the centreline (60 s, Θ known, default noise):
    /// 5-s segments over 30 s reached +0.71/−0.81 m, 1-s segments over 10, 15 or 20 s
    /// +1.6 to +1.7/−1.7 to −2.0 m, the shortest at a tenth of the cost.
    pub const DEFAULT: MpcTuning = MpcTuning {
        period_s: 1.0,
        segment_s: 1.0,
        segments: 10,
        terminal_weight: 1.0,
        change_weight: 1e-4,
        max_iterations: 10,
        tolerance: 1e-6,
        step_s: 0.2,
    };
}

/// The controller.
#[derive(Debug, Clone)]
pub struct Mpc {
    /// Target cross-stream position, m.
    pub target_x_m: f64,
    /// A heading to hold instead, rad (the lateral target is then ignored).
    pub target_heading_rad: Option<f64>,
    /// Its tuning.
    pub tuning: MpcTuning,
    predictor: Predictor,
    /// The last plan: its start time and its commands, one pair per segment.
    plan: Option<(f64, Vec<f64>)>,
    /// PANOC iterations of the last re-plan.
    pub iterations: usize,
}

/// `J` of one plan.
struct Tracking {
    target: f64,
    /// The tracked row of the plant state (`x` or the heading).
    row: usize,
    steps: usize,
    terminal_weight: f64,
}

impl Tracking {
    fn error(&self, p: &Point) -> f64 {
        let e = p.0[self.row] - self.target;
        if self.row == crate::model::row::HEADING {
            crate::plane::wrap_angle(e)
        } else {
            e
        }
    }
}

impl Objective for Tracking {
    fn stage(&self, _k: usize, p: &Point) -> f64 {
        self.error(p).powi(2) / self.steps as f64
    }
    fn terminal(&self, p: &Point) -> f64 {
        self.terminal_weight * self.error(p).powi(2)
    }
}

impl Mpc {
    /// The controller of `scenario`'s drifter and flow with the servo `servo`, planning with `Θ`
    /// at `theta` until an estimate says otherwise; `None` if a rudder area would not be
    /// positive at `theta`.
    pub fn new(
        scenario: &Scenario,
        servo: Servo,
        theta: &V2,
        target_x_m: f64,
        tuning: MpcTuning,
    ) -> Option<Mpc> {
        let predictor = Predictor::new(scenario, theta, servo, tuning.step_s)?;
        Some(Mpc {
            target_x_m,
            tuning,
            predictor,
            plan: None,
            iterations: 0,
            target_heading_rad: None,
        })
    }

    /// Drops the last plan: the next re-plan starts cold, from the present angles held, instead
    /// of warm from the last plan.
    pub fn forget_plan(&mut self) {
        self.plan = None;
    }

    /// The plan at `t` from `(x, φ)`: the commands of each segment, and the cost.
    pub fn plan(&mut self, t: f64, start: Point) -> (Vec<f64>, f64) {
        let tuning = self.tuning;
        let steps_per_segment =
            (tuning.segment_s / self.predictor.step_s).round().max(1.0) as usize;
        let steps = steps_per_segment * tuning.segments;
        let schedule = PiecewiseConstant {
            segments: tuning.segments,
            steps_per_segment,
            limits_rad: self.predictor.servo.limits_rad,
        };
        let mut u: Vec<f64> = match &self.plan {
            Some((t0, old)) => (0..tuning.segments)
                .flat_map(|j| {
                    let at = t + j as f64 * tuning.segment_s - t0;
                    let i = ((at / tuning.segment_s + 1e-9).floor().max(0.0) as usize)
                        .min(old.len() / 2 - 1);
                    [old[2 * i], old[2 * i + 1]]
                })
                .collect(),
            None => (0..tuning.segments).flat_map(|_| start.1).collect(),
        };
        let (target, row) = match self.target_heading_rad {
            Some(h) => (h, crate::model::row::HEADING),
            None => (self.target_x_m, crate::model::row::POSITION_X),
        };
        let objective = Tracking { target, row, steps, terminal_weight: tuning.terminal_weight };
        let shooting = Shooting { predictor: &self.predictor, start, schedule, objective, steps };
        let changes = Changes { weight: tuning.change_weight, angles: start.1 };
        let solution =
            shooting.minimise_with(&mut u, tuning.tolerance, tuning.max_iterations, &changes);
        self.iterations = solution.iterations;
        self.plan = Some((t, u.clone()));
        (u, solution.cost)
    }
}

/// The command-change penalty of a plan: `w Σ_j |c_j − c_{j−1}|²`, `c_{−1}` the present angles.
pub struct Changes {
    /// The weight, 1/rad².
    pub weight: f64,
    /// The rudders' present angles, rad.
    pub angles: [f64; 2],
}

impl super::shooting::Penalty for Changes {
    fn value(&self, u: &[f64]) -> f64 {
        let mut prev = self.angles;
        let mut sum = 0.0;
        for c in u.chunks(2) {
            sum += (c[0] - prev[0]).powi(2) + (c[1] - prev[1]).powi(2);
            prev = [c[0], c[1]];
        }
        self.weight * sum
    }
    fn gradient(&self, u: &[f64], grad: &mut [f64]) {
        let n = u.len() / 2;
        for j in 0..n {
            for r in 0..2 {
                let prev = if j == 0 { self.angles[r] } else { u[2 * (j - 1) + r] };
                let mut g = 2.0 * (u[2 * j + r] - prev);
                if j + 1 < n {
                    g -= 2.0 * (u[2 * (j + 1) + r] - u[2 * j + r]);
                }
                grad[2 * j + r] += self.weight * g;
            }
        }
    }
}

impl Controller for Mpc {
    fn period_s(&self) -> f64 {
        self.tuning.period_s
    }

    fn command(&mut self, t: f64, observed: &Observation, estimate: &Estimate) -> [f64; 2] {
        // Certainty equivalence: plan with Θ̂ (kept as it was if it is not physical).
        self.predictor.set_theta(&estimate.theta);
        let (u, _) = self.plan(t, (observed.state, observed.angles));
        [u[0], u[1]]
    }
}
