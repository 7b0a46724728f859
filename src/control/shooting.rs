//! Direct single shooting: a rudder schedule from a finite family ([`Schedule`]), rolled out by
//! the [`Predictor`], scored by an [`Objective`] summed over the rollout, and minimised within
//! the rudder limits by PANOC (`optimization_engine`, a proximal quasi-Newton method for
//! box-constrained nonlinear programmes made for embedded model-predictive control).
//!
//! The gradient is the discrete adjoint of the rollout where the objective gives its own
//! gradients ([`Objective::stage_gradient`]): one rollout that keeps each step's linearisation
//! and one backward sweep ([`super::prediction::StepLinearisation::pullback`]), whatever the
//! number of parameters. Otherwise it is by forward differences (step [`DIFFERENCE_STEP_RAD`]):
//! a piecewise-constant command acts only from its segment on, so its difference is rolled out
//! from the stored point at its segment's start, and the gradient of `n` segments costs about
//! `n/2` rollouts, not `2n`. The servo's slew limit makes the rollout piecewise smooth in the
//! commands (a command the servo is still slewing toward moves only the instant the ramp ends);
//! the adjoint takes the derivative of the branch the servo is on, a difference is one-sided
//! where the ramp ends inside a step, and PANOC's line search tolerates either.

use optimization_engine::constraints::Rectangle;
use optimization_engine::core::ExitStatus;
use optimization_engine::panoc::{PANOCCache, PANOCOptimizer};
use optimization_engine::{Problem, SolverError};

use super::prediction::{Point, Predictor};

/// Forward-difference step of the gradient, rad.
pub const DIFFERENCE_STEP_RAD: f64 = 1e-6;
/// Memory of PANOC's L-BFGS directions.
const LBFGS_MEMORY: usize = 10;

/// A finite family of rudder schedules over `steps` predictor steps.
pub trait Schedule {
    /// Number of parameters.
    fn dimension(&self) -> usize;
    /// Box bounds of the parameters.
    fn bounds(&self) -> (Vec<f64>, Vec<f64>);
    /// The command at step `k`.
    fn command(&self, u: &[f64], k: usize) -> [f64; 2];
    /// The first step parameter `i` acts on.
    fn first_step(&self, i: usize) -> usize;
    /// Adds `c̄ᵀ ∂c_k/∂u` (the command at step `k` pulled back to the parameters) to `grad`.
    fn add_command_gradient(&self, u: &[f64], k: usize, c_bar: [f64; 2], grad: &mut [f64]);
}

/// Commands constant over `segments` segments of `steps_per_segment` steps each (the last one
/// extended to the end): parameters `(c_1, c_2)` of segment 0, then of segment 1, …
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiecewiseConstant {
    /// Number of segments.
    pub segments: usize,
    /// Predictor steps per segment.
    pub steps_per_segment: usize,
    /// Rudder limits `[lo, hi]`, rad.
    pub limits_rad: [f64; 2],
}

impl Schedule for PiecewiseConstant {
    fn dimension(&self) -> usize {
        2 * self.segments
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![self.limits_rad[0]; self.dimension()], vec![self.limits_rad[1]; self.dimension()])
    }
    fn command(&self, u: &[f64], k: usize) -> [f64; 2] {
        let j = (k / self.steps_per_segment).min(self.segments - 1);
        [u[2 * j], u[2 * j + 1]]
    }
    fn first_step(&self, i: usize) -> usize {
        (i / 2) * self.steps_per_segment
    }
    fn add_command_gradient(&self, _u: &[f64], k: usize, c_bar: [f64; 2], grad: &mut [f64]) {
        let j = (k / self.steps_per_segment).min(self.segments - 1);
        grad[2 * j] += c_bar[0];
        grad[2 * j + 1] += c_bar[1];
    }
}

/// Each command a mean plus `harmonics` sine–cosine pairs of the fundamental `2π / period`:
/// `c_i(t) = m_i + Σ_k a_ik sin(k ω t) + b_ik cos(k ω t)`, clipped to the limits by the servo.
/// Parameters per rudder: `m, a_1, b_1, …`; the amplitudes are bounded by the half-range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sinusoids {
    /// Number of harmonics.
    pub harmonics: usize,
    /// The fundamental period, s.
    pub period_s: f64,
    /// Seconds per predictor step.
    pub step_s: f64,
    /// Rudder limits `[lo, hi]`, rad.
    pub limits_rad: [f64; 2],
}

impl Schedule for Sinusoids {
    fn dimension(&self) -> usize {
        2 * (1 + 2 * self.harmonics)
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let [lo, hi] = self.limits_rad;
        let half = 0.5 * (hi - lo);
        let per = 1 + 2 * self.harmonics;
        let lower = (0..self.dimension()).map(|i| if i % per == 0 { lo } else { -half }).collect();
        let upper = (0..self.dimension()).map(|i| if i % per == 0 { hi } else { half }).collect();
        (lower, upper)
    }
    fn command(&self, u: &[f64], k: usize) -> [f64; 2] {
        let per = 1 + 2 * self.harmonics;
        let w = std::f64::consts::TAU / self.period_s * (k as f64 * self.step_s);
        std::array::from_fn(|r| {
            let p = &u[r * per..(r + 1) * per];
            p[0] + (1..=self.harmonics)
                .map(|h| {
                    let (s, c) = (h as f64 * w).sin_cos();
                    p[2 * h - 1] * s + p[2 * h] * c
                })
                .sum::<f64>()
        })
    }
    fn first_step(&self, _i: usize) -> usize {
        0
    }
    fn add_command_gradient(&self, _u: &[f64], k: usize, c_bar: [f64; 2], grad: &mut [f64]) {
        let per = 1 + 2 * self.harmonics;
        let w = std::f64::consts::TAU / self.period_s * (k as f64 * self.step_s);
        for (r, c) in c_bar.iter().enumerate() {
            grad[r * per] += c;
            for h in 1..=self.harmonics {
                let (s, co) = (h as f64 * w).sin_cos();
                grad[r * per + 2 * h - 1] += c * s;
                grad[r * per + 2 * h] += c * co;
            }
        }
    }
}

/// What a rollout is scored by: `Σ_k stage(k, point after step k) + terminal(last point)`.
pub trait Objective {
    /// The cost of the point after step `k`.
    fn stage(&self, k: usize, point: &Point) -> f64;
    /// The cost of the last point.
    fn terminal(&self, point: &Point) -> f64;
    /// `∂ stage(k, ·)/∂x` at `point` (the cost may not depend on the angles), if the objective
    /// has it in closed form; `None` (the default) makes the gradient one of differences.
    fn stage_gradient(&self, _k: usize, _point: &Point) -> Option<[f64; 6]> {
        None
    }
    /// `∂ terminal/∂x` at `point`, with [`Objective::stage_gradient`].
    fn terminal_gradient(&self, _point: &Point) -> Option<[f64; 6]> {
        None
    }
}

/// A cost on the parameters themselves, added to the rollout's (a command-change penalty).
pub trait Penalty: Sync {
    /// Its value at `u`.
    fn value(&self, u: &[f64]) -> f64;
    /// Adds its gradient at `u` to `grad`.
    fn gradient(&self, u: &[f64], grad: &mut [f64]);
}

/// No penalty.
pub struct NoPenalty;

impl Penalty for NoPenalty {
    fn value(&self, _u: &[f64]) -> f64 {
        0.0
    }
    fn gradient(&self, _u: &[f64], _grad: &mut [f64]) {}
}

/// One shooting problem: a model, a start, a family, an objective and a horizon in steps.
pub struct Shooting<'a, S: Schedule, O: Objective> {
    /// The planning model.
    pub predictor: &'a Predictor,
    /// The plant state and rudder angles at the start.
    pub start: Point,
    /// The family searched.
    pub schedule: S,
    /// The score.
    pub objective: O,
    /// Predictor steps of the horizon.
    pub steps: usize,
}

/// How a minimisation ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solution {
    /// The cost at the end (never above the cost of the schedule given).
    pub cost: f64,
    /// PANOC iterations.
    pub iterations: usize,
    /// True if PANOC's fixed-point residual fell below the tolerance.
    pub converged: bool,
}

impl<S: Schedule, O: Objective> Shooting<'_, S, O> {
    /// The cost of the parameters `u`, with every intermediate point (for the gradient): the
    /// points `[start, after step 0, …]` and the stage costs summed before each step.
    fn rollout(&self, u: &[f64], points: &mut Vec<Point>, prefix: &mut Vec<f64>) -> f64 {
        points.clear();
        prefix.clear();
        points.push(self.start);
        prefix.push(0.0);
        let mut sum = 0.0;
        let last = self.predictor.rollout(
            self.start,
            0,
            self.steps,
            |k| self.schedule.command(u, k),
            |k, p| {
                sum += self.objective.stage(k, p);
                points.push(*p);
                prefix.push(sum);
            },
        );
        sum + self.objective.terminal(&last)
    }

    /// The cost rolled out from step `first` (whose starting point and prior stage sum are
    /// given).
    fn tail(&self, u: &[f64], first: usize, from: Point, before: f64) -> f64 {
        let mut sum = before;
        let last = self.predictor.rollout(
            from,
            first,
            self.steps - first,
            |k| self.schedule.command(u, k),
            |k, p| sum += self.objective.stage(k, p),
        );
        sum + self.objective.terminal(&last)
    }

    /// The cost of `u`.
    pub fn cost(&self, u: &[f64]) -> f64 {
        self.rollout(u, &mut Vec::new(), &mut Vec::new())
    }

    /// The gradient of the cost at `u` into `grad`, by the adjoint where the objective has its
    /// own gradients and by differences otherwise; the cost.
    pub fn gradient(&self, u: &[f64], grad: &mut [f64]) -> f64 {
        self.gradient_by_adjoint(u, grad).unwrap_or_else(|| self.gradient_by_differences(u, grad))
    }

    /// The gradient by the discrete adjoint of the rollout into `grad`, and the cost; `None`
    /// (and `grad` untouched) if the objective gives no gradients.
    pub fn gradient_by_adjoint(&self, u: &[f64], grad: &mut [f64]) -> Option<f64> {
        let mut steps = Vec::with_capacity(self.steps);
        let mut points = Vec::with_capacity(self.steps);
        let mut p = self.start;
        let mut sum = 0.0;
        for k in 0..self.steps {
            let (next, lin) = self.predictor.step_linearised(p, self.schedule.command(u, k));
            p = next;
            sum += self.objective.stage(k, &p);
            steps.push(lin);
            points.push(p);
        }
        let cost = sum + self.objective.terminal(&p);
        let mut lambda = self.objective.terminal_gradient(&p)?;
        let mut mu = [0.0; 2];
        grad.fill(0.0);
        for k in (0..self.steps).rev() {
            let stage = self.objective.stage_gradient(k, &points[k])?;
            for (l, s) in lambda.iter_mut().zip(stage) {
                *l += s;
            }
            let (before, angles, command) = steps[k].pullback(&lambda, &mu);
            self.schedule.add_command_gradient(u, k, command, grad);
            (lambda, mu) = (before, angles);
        }
        Some(cost)
    }

    /// The forward-difference gradient of the cost at `u` into `grad`; the cost.
    pub fn gradient_by_differences(&self, u: &[f64], grad: &mut [f64]) -> f64 {
        let (mut points, mut prefix) = (Vec::new(), Vec::new());
        let f0 = self.rollout(u, &mut points, &mut prefix);
        let (_, upper) = self.schedule.bounds();
        let mut v = u.to_vec();
        for i in 0..u.len() {
            // Step inward at the upper bound, so the difference stays inside the family.
            let h = if u[i] + DIFFERENCE_STEP_RAD > upper[i] {
                -DIFFERENCE_STEP_RAD
            } else {
                DIFFERENCE_STEP_RAD
            };
            v[i] = u[i] + h;
            let first = self.schedule.first_step(i).min(self.steps);
            grad[i] = (self.tail(&v, first, points[first], prefix[first]) - f0) / h;
            v[i] = u[i];
        }
        f0
    }

    /// Minimises the cost from `u` (overwritten with the minimiser) by PANOC, stopping at a
    /// fixed-point residual below `tolerance` or after `max_iterations`.
    pub fn minimise(&self, u: &mut [f64], tolerance: f64, max_iterations: usize) -> Solution {
        self.minimise_with(u, tolerance, max_iterations, &NoPenalty)
    }

    /// [`Self::minimise`] with `penalty` added to the cost.
    pub fn minimise_with(
        &self,
        u: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
        penalty: &dyn Penalty,
    ) -> Solution {
        let (lower, upper) = self.schedule.bounds();
        for (x, (lo, hi)) in u.iter_mut().zip(lower.iter().zip(&upper)) {
            *x = x.clamp(*lo, *hi);
        }
        let bounds = Rectangle::new(Some(&lower), Some(&upper));
        let finite = |c: f64| {
            if c.is_finite() {
                Ok(c)
            } else {
                Err(SolverError::NotFiniteComputation("a rollout left the finite numbers"))
            }
        };
        let gradient = |x: &[f64], g: &mut [f64]| {
            finite(self.gradient(x, g))?;
            penalty.gradient(x, g);
            if g.iter().all(|v| v.is_finite()) {
                Ok(())
            } else {
                Err(SolverError::NotFiniteComputation("a difference left the finite numbers"))
            }
        };
        let cost = |x: &[f64], c: &mut f64| {
            *c = finite(self.cost(x) + penalty.value(x))?;
            Ok(())
        };
        let problem = Problem::new(&bounds, gradient, cost);
        let mut cache = PANOCCache::new(u.len(), tolerance, LBFGS_MEMORY);
        let mut optimiser = PANOCOptimizer::new(problem, &mut cache).with_max_iter(max_iterations);
        let (initial, initial_cost) = (u.to_vec(), self.cost(u) + penalty.value(u));
        let mut out = match optimiser.solve(u) {
            Ok(status) => Solution {
                cost: self.cost(u) + penalty.value(u),
                iterations: status.iterations(),
                converged: status.exit_status() == ExitStatus::Converged,
            },
            Err(_) => {
                Solution { cost: f64::INFINITY, iterations: max_iterations, converged: false }
            }
        };
        // PANOC descends on its forward–backward envelope, not on the cost itself: never hand
        // back a schedule worse than the one given.
        if out.cost.is_nan() || out.cost > initial_cost {
            u.copy_from_slice(&initial);
            out.cost = initial_cost;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::closed_loop::Servo;
    use crate::scenario::{Case, Scenario};

    struct Push;
    impl Objective for Push {
        fn stage(&self, _k: usize, _p: &Point) -> f64 {
            0.0
        }
        fn terminal(&self, p: &Point) -> f64 {
            -p.0[0]
        }
    }

    /// A cost on the lateral position and the heading, with its gradients.
    struct Quadratic;
    impl Objective for Quadratic {
        fn stage(&self, _k: usize, p: &Point) -> f64 {
            (p.0[0] - 0.3).powi(2) + 0.1 * (p.0[4] - 0.5).powi(2)
        }
        fn terminal(&self, p: &Point) -> f64 {
            3.0 * (p.0[0] - 0.3).powi(2) + (p.0[5] - 0.01).powi(2)
        }
        fn stage_gradient(&self, _k: usize, p: &Point) -> Option<[f64; 6]> {
            Some([2.0 * (p.0[0] - 0.3), 0.0, 0.0, 0.0, 0.2 * (p.0[4] - 0.5), 0.0])
        }
        fn terminal_gradient(&self, p: &Point) -> Option<[f64; 6]> {
            Some([6.0 * (p.0[0] - 0.3), 0.0, 0.0, 0.0, 0.0, 2.0 * (p.0[5] - 0.01)])
        }
    }

    /// The adjoint gradient is the derivative of the rollout's cost: it matches central
    /// differences of whole rollouts in both flows, for piecewise-constant and sinusoidal
    /// schedules whose commands make the servo both slew and follow (a wrong pull-back of a
    /// stage, of the servo or of the schedule moves some component by far more than 1e-5). The
    /// commands keep clear of the servo's one kink, a command exactly one step's slew from the
    /// angle, where the derivative has two sides.
    #[test]
    fn the_adjoint_gradient_is_the_derivative_of_the_rollouts_cost() {
        for case in [Case::ParabolicConstant, Case::UniformConstant] {
            let s = Scenario::paper(case);
            let servo = Servo { limits_rad: s.rudder_limits_rad, slew_rad_s: 1.0 };
            let p = Predictor::new(&s, &s.drifter().theta_star(), servo, 0.25).unwrap();
            let start = ([0.1, 0.0, 0.05, -0.2, 0.3, 0.02], [1.5, 1.5]);
            let pc =
                PiecewiseConstant { segments: 5, steps_per_segment: 8, limits_rad: [0.0, 3.0] };
            let sin =
                Sinusoids { harmonics: 2, period_s: 10.0, step_s: 0.25, limits_rad: [0.0, 3.0] };
            let u_pc = [1.4, 0.4, 2.5, 1.8, 0.3, 2.9, 1.03, 1.07, 1.9, 0.6];
            let u_sin = [1.2, 0.5, -0.3, 0.2, 0.1, 1.9, -0.4, 0.35, 0.6, -0.2];
            fn check<S: Schedule + Copy>(p: &Predictor, start: Point, schedule: S, u: &[f64]) {
                let shooting =
                    Shooting { predictor: p, start, schedule, objective: Quadratic, steps: 40 };
                let mut g = vec![0.0; u.len()];
                let cost = shooting.gradient_by_adjoint(u, &mut g).unwrap();
                assert_eq!(cost, shooting.cost(u));
                let h = 1e-6;
                for i in 0..u.len() {
                    let (mut a, mut b) = (u.to_vec(), u.to_vec());
                    a[i] += h;
                    b[i] -= h;
                    let whole = (shooting.cost(&a) - shooting.cost(&b)) / (2.0 * h);
                    assert!(
                        (whole - g[i]).abs() <= 1e-5 * whole.abs().max(1e-2),
                        "parameter {i}: differences {whole}, adjoint {}",
                        g[i]
                    );
                }
            }
            check(&p, start, pc, &u_pc);
            check(&p, start, sin, &u_sin);
        }
    }

    /// The restarted differences equal differences of whole rollouts.
    #[test]
    fn restarted_differences_equal_whole_rollouts() {
        let s = Scenario::paper(Case::ParabolicConstant);
        let servo = Servo { limits_rad: s.rudder_limits_rad, slew_rad_s: 1.0 };
        let p = Predictor::new(&s, &s.drifter().theta_star(), servo, 0.1).unwrap();
        let schedule =
            PiecewiseConstant { segments: 4, steps_per_segment: 50, limits_rad: [0.0, 3.0] };
        let shooting = Shooting {
            predictor: &p,
            start: ([0.0; 6], [1.5, 1.5]),
            schedule,
            objective: Push,
            steps: 200,
        };
        let u = [1.4, 0.4, 2.5, 1.8, 0.3, 2.9, 1.0, 1.0];
        let mut g = [0.0; 8];
        shooting.gradient(&u, &mut g);
        for i in 0..8 {
            let mut v = u;
            v[i] += DIFFERENCE_STEP_RAD;
            let whole = (shooting.cost(&v) - shooting.cost(&u)) / DIFFERENCE_STEP_RAD;
            assert!((whole - g[i]).abs() <= 1e-6 * whole.abs().max(1e-3), "{i}: {whole} {}", g[i]);
        }
    }
}
