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
//! **To a deadline** ([`Mpc::to_deadline`]): for a push as far as possible by a given time, the
//! horizon shrinks to the deadline instead of receding, only the end error and the command
//! changes count (`J = w_T (x_N − x*)² + w_u Σ_j |c_j − c_{j−1}|²`, `x*` far beyond reach), and
//! the first plan is given: an open-loop plan computed before the start. A receding horizon
//! of 10 s cannot see what a turn now is worth a minute later; a shrinking one from a cold
//! start stays in the first basin PANOC finds. With segments shorter than the re-plan cadence
//! the plan's own commands apply between re-plans.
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
    /// For a heading target, the end error counts the turn rate left at the horizon's end as
    /// the heading it would add over this many seconds: a drifter that has spent its speed
    /// through the water cannot brake a turn later.
    pub heading_drift_s: f64,
}

impl MpcTuning {
    /// The defaults: re-plan every second over 10 s in ten 1-s segments, the end error weighted
    /// as much as the mean, a command change of a radian costing as much as a centimetre of
    /// error held over the horizon, 30 PANOC iterations on a 0.2-s planning step, and a heading's
    /// end error counting 60 s of the turn rate left. Chosen on the push to ±100 m from the
    /// centreline (60 s, `Θ` known, no noise) of both flows and on the study's tasks: 5-s
    /// segments over 30 s reached +0.71/−0.81 m in the parabolic flow; 1-s segments over 10,
    /// 15 or 20 s gain little from the longer horizons at up to twice the cost; what moves the
    /// push is the effort per plan (PANOC rarely meets its tolerance here, so a plan ends on its
    /// budget): 10 iterations reached +1.82/−1.60 m (parabolic) and +1.69/−1.66 m (uniform),
    /// 30 iterations +1.96/−2.23 and +2.09/−2.13 m, 40 to 100 iterations up to +2.63/−2.68 m
    /// in the parabolic flow but no more than +2.13/−2.22 m in the uniform one, at 1.3 to 3.5
    /// times the cost of 30; the steering study with 60 iterations (and 120 for its effort
    /// runs) set the parabolic envelope with the default itself but held the parabolic heading
    /// in none of its seeded runs, and 120 iterations pushed less far than 60. The study's five lane changes (one seeded run each, `Θ` known)
    /// reached their lanes 0.4 to 6.6 s sooner with 30 iterations than with 10. With 30 iterations and no drift term the heading
    /// hold of the uniform flow turned past its target at about 0.5°/s from 10 s on, the
    /// drifter too slow through the water to stop it; counting 10 s of the turn rate held it
    /// within 1° but let the parabolic flow's drift 19° after 90 s, 30 s held both within 3°
    /// from 30 s on (one noise-free run each). On 8 seeded runs of the parabolic heading hold at
    /// the default noise (seeds 6100–6107 of `Sampled::gnss_imu`, none of the study's), 30 s
    /// held the heading within 5° to the end of 180 s in 4 of 8 runs with `Θ̂` from the UKF
    /// (8 of 8 with `Θ*`); a longer horizon (20 s) 3 of 8, 60 iterations 0 of 8; 60 s held 8 of 8
    /// with either (median end error 0.7° adaptive, 1.3° oracle), and 8 of 8 of each in the
    /// uniform flow; 90 and 120 s held 8 of 8 adaptive runs too. 60 s is the shortest of these
    /// that held them all: a drifter that has spent its speed through the water in the sheared
    /// flow cannot stop a slow turn the shear starts late in the record.
    pub const DEFAULT: MpcTuning = MpcTuning {
        period_s: 1.0,
        segment_s: 1.0,
        segments: 10,
        terminal_weight: 1.0,
        change_weight: 1e-4,
        max_iterations: 30,
        tolerance: 1e-6,
        step_s: 0.2,
        heading_drift_s: 60.0,
    };
}

impl MpcTuning {
    /// The tuning of a push to a deadline ([`Mpc::to_deadline`]): re-plan every second over
    /// 0.5-s segments to the deadline, on a 0.1-s planning step (a segment must be a whole
    /// number of the loop's 0.1-s samples), 30 PANOC iterations, the command changes weighted
    /// as in [`MpcTuning::DEFAULT`]. Chosen on the steering study's 60-s push from the
    /// centreline (`Θ` known, warm-started from the open-loop refinement of the envelope):
    /// against the envelope found without it, 1-s segments on a 0.2-s step reached 83 to 99 %,
    /// 0.5-s segments 95 to 102 % (noise-free, one run each); 0.25-s segments cannot be applied
    /// between 0.1-s samples.
    pub const TO_DEADLINE: MpcTuning = MpcTuning {
        period_s: 1.0,
        segment_s: 0.5,
        segments: 20,
        terminal_weight: 1.0,
        change_weight: 1e-4,
        max_iterations: 30,
        tolerance: 1e-6,
        step_s: 0.1,
        heading_drift_s: 0.0,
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
    /// Plan for the mean cost over `Θ̂`'s sigma points while `√tr P_Θ` is above this, 1/m
    /// (`None`: certainty equivalence throughout). See [`Cautious`].
    pub cautious_above: Option<f64>,
    /// Plan around this `Θ` instead of the estimate's, its covariance kept (`None`: the
    /// estimate's): with `Θ*` it separates what a cautious plan gains from what the estimate
    /// costs.
    pub centred_on: Option<V2>,
    /// The other sigma points of the present plan, with their weights relative to `Θ̂`'s.
    others: Vec<(f64, Predictor)>,
    /// Plan to this time instead of over a receding horizon, s (`None`: receding): the horizon
    /// shrinks to the deadline, and only the error at its end counts (with the command
    /// changes). See [`Mpc::to_deadline`].
    pub deadline_s: Option<f64>,
    /// The time of the last re-plan, s (`None` before the first).
    replanned_at: Option<f64>,
}

/// The sigma points of a cautious plan: `Θ̂` and `Θ̂ ± √(n + κ) L e_i` (`L Lᵀ = P_Θ`, `n = 2`,
/// `κ = 1`), weighted `κ / (n + κ)` and `1 / (2 (n + κ))`: the unscented transform's mean of
/// the plan's cost over `N(Θ̂, P_Θ)`, exact for a cost quadratic in `Θ`. A plan for that mean
/// does not stake the first seconds, while the drifter still moves fastest through the water
/// and steers best, on a `Θ̂` that is still the grid's corner.
pub struct Cautious;

impl Cautious {
    /// `κ` of the sigma points.
    pub const KAPPA: f64 = 1.0;

    /// The points other than `Θ̂`, with their weights relative to `Θ̂`'s.
    pub fn others(estimate: &Estimate) -> Vec<(f64, V2)> {
        let Some(l) = estimate.covariance.cholesky().map(|c| c.l()) else { return Vec::new() };
        let spread = (2.0 + Self::KAPPA).sqrt();
        let relative = 1.0 / (2.0 * Self::KAPPA);
        (0..2)
            .flat_map(|i| {
                let d = l.column(i) * spread;
                [estimate.theta + d, estimate.theta - d]
            })
            .map(|theta| (relative, theta))
            .collect()
    }
}

/// `J` of one plan.
struct Tracking {
    target: f64,
    /// The tracked row of the plant state (`x` or the heading).
    row: usize,
    steps: usize,
    terminal_weight: f64,
    /// Seconds over which the turn rate left at the horizon's end is counted into a heading's
    /// end error (zero for a lateral target).
    drift_s: f64,
    /// Weight of the averaged error (zero when planning to a deadline).
    stage_weight: f64,
}

impl Tracking {
    /// The end error: the tracked error, for a heading plus the turn it is still making over
    /// [`Tracking::drift_s`].
    fn end_error(&self, p: &Point) -> f64 {
        self.error(p) + self.drift_s * p.0[crate::model::row::TURN_RATE]
    }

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
        self.stage_weight * self.error(p).powi(2) / self.steps as f64
    }
    fn terminal(&self, p: &Point) -> f64 {
        self.terminal_weight * self.end_error(p).powi(2)
    }
    fn stage_gradient(&self, _k: usize, p: &Point) -> Option<[f64; 6]> {
        let mut g = [0.0; 6];
        g[self.row] = 2.0 * self.stage_weight * self.error(p) / self.steps as f64;
        Some(g)
    }
    fn terminal_gradient(&self, p: &Point) -> Option<[f64; 6]> {
        let mut g = [0.0; 6];
        let e = 2.0 * self.terminal_weight * self.end_error(p);
        g[self.row] = e;
        g[crate::model::row::TURN_RATE] += self.drift_s * e;
        Some(g)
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
            cautious_above: None,
            centred_on: None,
            others: Vec::new(),
            deadline_s: None,
            replanned_at: None,
        })
    }

    /// Plans to `deadline_s` from now on, warm-started from `plan`: the commands of each of
    /// the tuning's segments from `t0`, as [`Mpc::plan`] returns them (an open-loop plan
    /// computed before the start, [`super::reachable::extreme`]; or the angles held).
    pub fn to_deadline(&mut self, deadline_s: f64, t0: f64, plan: Vec<f64>) {
        self.deadline_s = Some(deadline_s);
        self.plan = Some((t0, plan));
    }

    /// Drops the last plan: the next re-plan starts cold, from the present angles held, instead
    /// of warm from the last plan.
    pub fn forget_plan(&mut self) {
        self.plan = None;
        self.replanned_at = None;
    }

    /// The plan at `t` from `(x, φ)`: the commands of each segment, and the cost.
    pub fn plan(&mut self, t: f64, start: Point) -> (Vec<f64>, f64) {
        let tuning = self.tuning;
        let steps_per_segment =
            (tuning.segment_s / self.predictor.step_s).round().max(1.0) as usize;
        let segments = match self.deadline_s {
            Some(d) => (((d - t) / tuning.segment_s - 1e-9).ceil().max(1.0)) as usize,
            None => tuning.segments,
        };
        let steps = steps_per_segment * segments;
        let schedule = PiecewiseConstant {
            segments,
            steps_per_segment,
            limits_rad: self.predictor.servo.limits_rad,
        };
        let mut u: Vec<f64> = match &self.plan {
            Some((t0, old)) => (0..segments)
                .flat_map(|j| {
                    command_at(old, t + j as f64 * tuning.segment_s - t0, tuning.segment_s)
                })
                .collect(),
            None => (0..segments).flat_map(|_| start.1).collect(),
        };
        let (target, row) = match self.target_heading_rad {
            Some(h) => (h, crate::model::row::HEADING),
            None => (self.target_x_m, crate::model::row::POSITION_X),
        };
        let drift_s = if row == crate::model::row::HEADING { tuning.heading_drift_s } else { 0.0 };
        let terminal_weight = tuning.terminal_weight;
        let stage_weight = if self.deadline_s.is_some() { 0.0 } else { 1.0 };
        let objective = Tracking { target, row, steps, terminal_weight, drift_s, stage_weight };
        let shooting = Shooting { predictor: &self.predictor, start, schedule, objective, steps };
        let changes = Changes { weight: tuning.change_weight, angles: start.1 };
        let others: Vec<(f64, Shooting<'_, PiecewiseConstant, Tracking>)> = self
            .others
            .iter()
            .map(|(w, predictor)| {
                let objective =
                    Tracking { target, row, steps, terminal_weight, drift_s, stage_weight };
                (*w, Shooting { predictor, start, schedule, objective, steps })
            })
            .collect();
        let penalty = Spread { changes, others };
        let solution =
            shooting.minimise_with(&mut u, tuning.tolerance, tuning.max_iterations, &penalty);
        self.iterations = solution.iterations;
        self.plan = Some((t, u.clone()));
        (u, solution.cost)
    }
}

/// The command of `plan` (a pair per segment of `segment_s`) in force `at` seconds after its
/// start, its last segment extended.
fn command_at(plan: &[f64], at: f64, segment_s: f64) -> [f64; 2] {
    let i = ((at / segment_s + 1e-9).floor().max(0.0) as usize).min(plan.len() / 2 - 1);
    [plan[2 * i], plan[2 * i + 1]]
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

/// The command-change penalty and the weighted cost of a cautious plan's other sigma points.
struct Spread<'a> {
    changes: Changes,
    others: Vec<(f64, Shooting<'a, PiecewiseConstant, Tracking>)>,
}

impl super::shooting::Penalty for Spread<'_> {
    fn value(&self, u: &[f64]) -> f64 {
        self.changes.value(u) + self.others.iter().map(|(w, s)| w * s.cost(u)).sum::<f64>()
    }
    fn gradient(&self, u: &[f64], grad: &mut [f64]) {
        self.changes.gradient(u, grad);
        let mut g = vec![0.0; u.len()];
        for (w, s) in &self.others {
            s.gradient(u, &mut g);
            for (a, b) in grad.iter_mut().zip(&g) {
                *a += w * b;
            }
        }
    }
}

impl Controller for Mpc {
    fn period_s(&self) -> f64 {
        self.tuning.period_s.min(self.tuning.segment_s)
    }

    fn command(&mut self, t: f64, observed: &Observation, estimate: &Estimate) -> [f64; 2] {
        // Between re-plans (segments shorter than the cadence), the plan's own commands.
        if let (Some(at), Some((t0, u))) = (self.replanned_at, &self.plan) {
            if t - at < self.tuning.period_s - 1e-9 {
                return command_at(u, t - t0, self.tuning.segment_s);
            }
        }
        self.replanned_at = Some(t);
        // Certainty equivalence: plan with Θ̂ (kept as it was if it is not physical).
        let estimate = &Estimate {
            theta: self.centred_on.unwrap_or(estimate.theta),
            covariance: estimate.covariance,
        };
        self.predictor.set_theta(&estimate.theta);
        self.others.clear();
        if self.cautious_above.is_some_and(|sd| estimate.covariance.trace().sqrt() > sd) {
            for (w, theta) in Cautious::others(estimate) {
                let mut p = self.predictor.clone();
                if p.set_theta(&theta) {
                    self.others.push((w, p));
                }
            }
        }
        let (u, _) = self.plan(t, (observed.state, observed.angles));
        [u[0], u[1]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix2;

    /// The cautious plan's sigma points, weighted with `Θ̂` (weight 1 relative), have `Θ̂` for
    /// mean and `P_Θ` for covariance: the unscented transform's first two moments, which is what
    /// makes their mean cost the expected cost to second order.
    #[test]
    fn the_sigma_points_have_the_estimates_mean_and_covariance() {
        let p = Matrix2::new(0.04, 0.013, 0.013, 0.09);
        let e = Estimate { theta: V2::new(-4.7, -4.3), covariance: p };
        let others = Cautious::others(&e);
        assert_eq!(others.len(), 4);
        let total: f64 = 1.0 + others.iter().map(|(w, _)| w).sum::<f64>();
        let mean = (e.theta + others.iter().fold(V2::zeros(), |a, (w, t)| a + *w * t)) / total;
        let cov = others
            .iter()
            .fold(Matrix2::zeros(), |a, (w, t)| a + *w * (t - e.theta) * (t - e.theta).transpose())
            / total;
        assert!((mean - e.theta).norm() < 1e-12, "mean {mean:?}");
        assert!((cov - p).norm() < 1e-12, "covariance {cov:?} against {p:?}");
    }

    /// To a deadline, the horizon shrinks to it (a re-plan at 55 s of a 60-s push has ten
    /// 0.5-s segments), and between re-plans the plan's own next segment applies: what lets a
    /// plan finer than the re-plan cadence be flown as planned.
    #[test]
    fn to_a_deadline_the_horizon_shrinks_and_the_plan_is_flown_between_re_plans() {
        use crate::input::RudderInput;
        use crate::scenario::{Case, Scenario};
        let s = Scenario::paper(Case::ParabolicConstant);
        let servo = Servo { limits_rad: s.rudder_limits_rad, slew_rad_s: 1.0 };
        let star = s.drifter().theta_star();
        let tuning = MpcTuning::TO_DEADLINE;
        let mut mpc = Mpc::new(&s, servo, &star, 100.0, tuning).unwrap();
        let angles = [s.input.angle(0, 0.0), s.input.angle(1, 0.0)];
        let x = [0.0, 0.0, s.initial.velocity_m_s[0], s.initial.velocity_m_s[1], 0.0, 0.0];
        mpc.to_deadline(60.0, 0.0, (0..120).flat_map(|_| angles).collect());
        assert_eq!(mpc.period_s(), 0.5, "a command every segment");
        let estimate = Estimate { theta: star, covariance: Matrix2::zeros() };
        let observed = Observation { z: x, state: x, angles };
        let first = mpc.command(0.0, &observed, &estimate);
        let planned = mpc.plan.clone().unwrap().1;
        assert_eq!(planned.len(), 240, "120 segments to the deadline at 0 s");
        assert_eq!(first, [planned[0], planned[1]]);
        let between = mpc.command(0.5, &observed, &estimate);
        assert_eq!(between, [planned[2], planned[3]], "the second segment, not a re-plan");
        assert_eq!(mpc.plan.as_ref().unwrap().1, planned, "no re-plan at 0.5 s");
        let (late, _) = mpc.plan(55.0, (x, angles));
        assert_eq!(late.len(), 20, "ten segments left at 55 s");
    }
}
