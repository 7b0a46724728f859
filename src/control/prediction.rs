//! The model a planner rolls out: the plant at a given `Θ` (the rudder areas through eq (7)),
//! the slew-limited servo of [`super::closed_loop`], and one classical fourth-order Runge–Kutta
//! step per servo step, with the angles linear across the step as the servo moves them.
//!
//! The closed loop's truth integrates each sample interval with ten steps
//! ([`crate::identify::FIXED_STEP_S`]); a planner needs thousands of rollouts per decision, so it
//! takes one step per sample interval ([`Predictor::step_s`], 0.1 s at the loop's 10 Hz). The
//! paper is silent on control; the unit test below measures what the coarser step costs in
//! position over a minute.

use super::closed_loop::Servo;
use crate::flow::FlowConfig;
use crate::model::Drifter;
use crate::plane::V2;
use crate::scenario::Scenario;

/// A plant state `(p, ṗ, θ, ω)` and the rudder angles.
pub type Point = ([f64; 6], [f64; 2]);

/// The planning model.
#[derive(Debug, Clone)]
pub struct Predictor {
    drifter: Drifter,
    flow: FlowConfig,
    /// The servo the commands pass through.
    pub servo: Servo,
    /// Seconds per servo step and per Runge–Kutta step.
    pub step_s: f64,
}

impl Predictor {
    /// Default step: the loop's sample period at 10 Hz, s.
    pub const DEFAULT_STEP_S: f64 = 0.1;

    /// The model of `scenario`'s drifter and flow at `theta`; `None` if a rudder area would not
    /// be positive.
    pub fn new(scenario: &Scenario, theta: &V2, servo: Servo, step_s: f64) -> Option<Predictor> {
        let mut p = Predictor { drifter: scenario.drifter(), flow: scenario.flow, servo, step_s };
        p.set_theta(theta).then_some(p)
    }

    /// Sets `Θ`; false (and `Θ` unchanged) if a rudder area would not be positive.
    pub fn set_theta(&mut self, theta: &V2) -> bool {
        let physical = &self.drifter.physical;
        let areas = [theta.x, theta.y].map(|b| Drifter::area_for_beta(physical, b));
        match areas {
            [Some(a0), Some(a1)] => {
                self.drifter.rudders[0].area_m2 = a0;
                self.drifter.rudders[1].area_m2 = a1;
                true
            }
            _ => false,
        }
    }

    fn rhs(&self, x: &[f64; 6], phi: &[f64; 2]) -> [f64; 6] {
        super::closed_loop::plant_rhs(&self.drifter, &self.flow, x, phi)
    }

    /// One step toward `command`: the servo moves the angles, the plant is integrated with them
    /// linear across the step.
    pub fn step(&self, (x, phi): Point, command: [f64; 2]) -> Point {
        let next = self.servo.step(phi, command, self.step_s);
        let mid = [0.5 * (phi[0] + next[0]), 0.5 * (phi[1] + next[1])];
        let h = self.step_s;
        let add = |a: &[f64; 6], k: &[f64; 6], c: f64| std::array::from_fn(|i| a[i] + c * k[i]);
        let k1 = self.rhs(&x, &phi);
        let k2 = self.rhs(&add(&x, &k1, 0.5 * h), &mid);
        let k3 = self.rhs(&add(&x, &k2, 0.5 * h), &mid);
        let k4 = self.rhs(&add(&x, &k3, h), &next);
        let out =
            std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        (out, next)
    }

    /// `steps` steps from `start` under `command(k)` at step `k` (counted from `first`), every
    /// point after a step passed to `each(k, point)`; the last point.
    pub fn rollout(
        &self,
        start: Point,
        first: usize,
        steps: usize,
        command: impl Fn(usize) -> [f64; 2],
        mut each: impl FnMut(usize, &Point),
    ) -> Point {
        let mut p = start;
        for k in first..first + steps {
            p = self.step(p, command(k));
            each(k, &p);
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::closed_loop::advance;
    use crate::scenario::Case;

    /// Over a minute of switching commands the one-step model stays within a millimetre of the
    /// loop's ten-step integration in both flows.
    #[test]
    fn one_step_per_sample_is_within_a_millimetre_of_the_truth_over_a_minute() {
        for case in [Case::ParabolicConstant, Case::UniformConstant] {
            let s = Scenario::paper(case);
            let servo = Servo { limits_rad: s.rudder_limits_rad, slew_rad_s: 1.0 };
            let p = Predictor::new(&s, &s.drifter().theta_star(), servo, 0.1).unwrap();
            let command = |k: usize| if (k / 50) % 2 == 0 { [1.4, 0.4] } else { [2.5, 1.8] };
            let start = ([0.0; 6], [1.5, 1.6]);
            let mut truth = start;
            let mut worst: f64 = 0.0;
            p.rollout(start, 0, 600, command, |k, q| {
                let next = servo.step(truth.1, command(k), 0.1);
                let t = k as f64 * 0.1;
                let d = s.drifter();
                truth.0 = advance(&d, &s.flow, &truth.0, (t, t + 0.1), (truth.1, next)).unwrap();
                truth.1 = next;
                worst = worst.max((q.0[0] - truth.0[0]).hypot(q.0[1] - truth.0[1]));
            });
            assert!(worst < 1e-3, "{}: {worst:e} m", s.name);
        }
    }
}
