//! The model a planner rolls out: the plant at a given `Θ` (the rudder areas through eq (7)),
//! the slew-limited servo of [`super::closed_loop`], and one classical fourth-order Runge–Kutta
//! step per servo step, with the angles linear across the step as the servo moves them.
//!
//! The closed loop's truth integrates each sample interval with ten steps
//! ([`crate::identify::FIXED_STEP_S`]); a planner needs thousands of rollouts per decision, so it
//! takes one step per [`Predictor::step_s`] (by default the sample interval, 0.1 s at the loop's
//! 10 Hz). The paper is silent on control; the unit test below measures what the coarser step
//! costs in position over a minute.
//!
//! [`Predictor::step_linearised`] is the same step with what its pull-back needs: the stage
//! Jacobians `∂f/∂x` (closed form, [`Drifter::two_rudder_state_jacobian_of`]) and `∂f/∂φ`, so
//! that a planner gets the gradient of a rollout's cost by one backward sweep
//! ([`StepLinearisation::pullback`], the discrete adjoint of the Runge–Kutta step and the servo)
//! instead of one rollout per parameter.

use nalgebra::{SMatrix, SVector};

use super::closed_loop::Servo;
use crate::flow::FlowConfig;
use crate::identify::DrifterPlant;
use crate::model::Drifter;
use crate::plane::{cross, V2};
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
    pub fn step(&self, point: Point, command: [f64; 2]) -> Point {
        self.runge_kutta(point, command, |x, phi| self.rhs(x, phi))
    }

    /// One classical Runge–Kutta step toward `command` with `f` evaluated by `stage` at
    /// `(x, φ)`, in stage order: the servo moves the angles, and the stages see them linear
    /// across the step (`φ` at the start, their mean at the middle, `φ'` at the end).
    fn runge_kutta(
        &self,
        (x, phi): Point,
        command: [f64; 2],
        mut stage: impl FnMut(&[f64; 6], &[f64; 2]) -> [f64; 6],
    ) -> Point {
        let next = self.servo.step(phi, command, self.step_s);
        let mid = [0.5 * (phi[0] + next[0]), 0.5 * (phi[1] + next[1])];
        let h = self.step_s;
        let add = |a: &[f64; 6], k: &[f64; 6], c: f64| std::array::from_fn(|i| a[i] + c * k[i]);
        let k1 = stage(&x, &phi);
        let k2 = stage(&add(&x, &k1, 0.5 * h), &mid);
        let k3 = stage(&add(&x, &k2, 0.5 * h), &mid);
        let k4 = stage(&add(&x, &k3, h), &next);
        let out =
            std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        (out, next)
    }

    /// `f` at one Runge–Kutta stage with `∂f/∂x` and `∂f/∂φ`, from one evaluation of each
    /// rudder's kinematics: the same `f` as [`Self::step`]'s. Rudder `i`'s angle turns its plane
    /// `d_i`, so with `q_i = d_i × v_{i,r}` (eq (10)) `∂q_i/∂φ_i = −d_i · v_{i,r}` and
    /// `∂g_i/∂φ_i = sign(q_i) (−d_i · v_{i,r}) v_{i,r}` (`sign(0) = 0`, as in the state
    /// Jacobian), which eqs (9) and (6) carry linearly into the accelerations.
    fn stage(&self, x: &[f64; 6], phi: &[f64; 2]) -> Stage {
        let s = DrifterPlant::state(x);
        let kin = self.drifter.two_rudder_kinematics(&s, &self.flow, phi);
        let (g0, g1) = (kin[0].regressor_column(), kin[1].regressor_column());
        let (p_ddot, theta_ddot) =
            self.drifter.accelerations_from_columns(&[(kin[0].offset, g0), (kin[1].offset, g1)]);
        let f = [s.velocity.x, s.velocity.y, p_ddot.x, p_ddot.y, s.angular_velocity, theta_ddot];
        let a = self.drifter.two_rudder_state_jacobian_of(&s, &self.flow, &kin);
        let mut b = SMatrix::<f64, 6, 2>::zeros();
        for (i, k) in kin.iter().enumerate() {
            let (d, v) = (k.direction, k.relative_velocity);
            let q = cross(&d, &v);
            let sign = crate::plane::sign_or_zero(q);
            let mut columns = [(kin[0].offset, V2::zeros()), (kin[1].offset, V2::zeros())];
            columns[i].1 = -sign * d.dot(&v) * v;
            let (dp, dtheta) = self.drifter.accelerations_from_columns(&columns);
            b[(2, i)] = dp.x;
            b[(3, i)] = dp.y;
            b[(5, i)] = dtheta;
        }
        Stage { f, a, b }
    }

    /// [`Self::step`] (the same arithmetic, the same point) with its linearisation.
    pub fn step_linearised(&self, point: Point, command: [f64; 2]) -> (Point, StepLinearisation) {
        let mut stages = [(SMatrix::<f64, 6, 6>::zeros(), SMatrix::<f64, 6, 2>::zeros()); 4];
        let mut k = 0;
        let next = self.runge_kutta(point, command, |x, phi| {
            let s = self.stage(x, phi);
            stages[k] = (s.a, s.b);
            k += 1;
            s.f
        });
        let (step_s, servo, angles) = (self.step_s, self.servo, point.1);
        (next, StepLinearisation { step_s, servo, angles, command, stages })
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

/// `f`, `∂f/∂x` and `∂f/∂φ` at one stage.
struct Stage {
    f: [f64; 6],
    a: SMatrix<f64, 6, 6>,
    b: SMatrix<f64, 6, 2>,
}

/// What one step's pull-back needs: the stage Jacobians, the angles at its start and the
/// command it stepped toward.
#[derive(Debug, Clone)]
pub struct StepLinearisation {
    step_s: f64,
    servo: Servo,
    angles: [f64; 2],
    command: [f64; 2],
    /// `(∂f/∂x, ∂f/∂φ)` at the four stages.
    stages: [(SMatrix<f64, 6, 6>, SMatrix<f64, 6, 2>); 4],
}

impl StepLinearisation {
    /// The discrete adjoint of the step: from the cost's gradients `λ'` with respect to the
    /// state and `μ'` with respect to the angles after the step, the gradients with respect to
    /// the state and the angles before it and to the command, `(λ, μ, c̄)`.
    ///
    /// The stages `k_1 = f(x, φ)`, `k_{2,3} = f(x + (h/2) k_{1,2}, φ_m)`, `k_4 = f(x + h k_3, φ')`
    /// with `φ_m` the mean of the angles `φ`, `φ'` before and after, are pulled back in reverse
    /// order. The servo moves an angle to the command if it is within a step's slew, where the
    /// angle after depends on the command alone; otherwise by the step's slew, where it depends
    /// on the angle before alone (and on neither where a rudder limit stops it). At a command on
    /// a rudder limit the derivative is the one from inside the limits, where a box-constrained
    /// optimiser keeps its parameters.
    pub fn pullback(&self, lambda: &[f64; 6], mu: &[f64; 2]) -> ([f64; 6], [f64; 2], [f64; 2]) {
        let h = self.step_s;
        let lam = SVector::<f64, 6>::from_column_slice(lambda);
        let [(a1, b1), (a2, b2), (a3, b3), (a4, b4)] = &self.stages;
        let g4 = lam * (h / 6.0);
        let x4 = a4.transpose() * g4;
        let mut after = b4.transpose() * g4;
        let g3 = lam * (h / 3.0) + x4 * h;
        let x3 = a3.transpose() * g3;
        let mut middle = b3.transpose() * g3;
        let g2 = lam * (h / 3.0) + x3 * (0.5 * h);
        let x2 = a2.transpose() * g2;
        middle += b2.transpose() * g2;
        let g1 = lam * (h / 6.0) + x2 * (0.5 * h);
        let x_bar = lam + x4 + x3 + x2 + a1.transpose() * g1;
        let mut before = b1.transpose() * g1 + middle * 0.5;
        after += middle * 0.5;
        let [lo, hi] = self.servo.limits_rad;
        let reach = self.servo.slew_rad_s * h;
        let mut command = [0.0; 2];
        for r in 0..2 {
            let through = after[r] + mu[r];
            let c = self.command[r].clamp(lo, hi);
            let d = c - self.angles[r];
            if d.abs() < reach {
                if (lo..=hi).contains(&self.command[r]) {
                    command[r] = through;
                }
            } else if (lo..=hi).contains(&(self.angles[r] + d.clamp(-reach, reach))) {
                before[r] += through;
            }
        }
        (std::array::from_fn(|i| x_bar[i]), [before[0], before[1]], command)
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
