//! The closed loop as one right-hand side: plant (eqs (2), (6), (9)), the `Λ(s)` filters of
//! eq (13) and the adaptation law, over the state layout of [`super::layout`].

use nalgebra::{Matrix2, SVector};

use super::layout::{state_dim, ANGULAR_DIM, SIGNALS_DIM};
use crate::estimator::Estimator;
use crate::filter::{FilterState, Lambda};
use crate::flow::Flow;
use crate::input::RudderInput;
use crate::measurement::Measurement;
use crate::model::{Drifter, PlantState};
use crate::plane::V2;
use crate::regression::Regression;
use crate::scenario::Scenario;

/// The last measurement, kept until the next one (sampled measurement only).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Held {
    /// Measured velocity `ṗ̂`, m/s.
    pub velocity: V2,
    /// `G` of eq (10) at the measured state.
    pub regressor: Matrix2<f64>,
}

/// Everything in the closed loop that does not depend on the estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signals {
    /// `(p, ṗ, θ, ω)`.
    pub plant: PlantState,
    /// `1/Λ` blocks driven by `p_j − p_j(0)`, `j = 1, 2`; `y_j` is read from them.
    pub position_filter: [FilterState; 2],
    /// `1/Λ` blocks driven by the regressor entries; `[i][j]` gives `Φ_ij` (rudder `i`,
    /// position component `j`).
    pub regressor_filter: [[FilterState; 2]; 2],
    /// The last measurement (unused with exact measurement).
    pub held: Held,
}

impl Signals {
    /// Signals at rest with zero filter states.
    pub fn at_start(plant: PlantState) -> Signals {
        Signals {
            plant,
            position_filter: [FilterState::default(); 2],
            regressor_filter: [[FilterState::default(); 2]; 2],
            held: Held::default(),
        }
    }

    /// Reads the first [`SIGNALS_DIM`] entries of `x`.
    pub fn unpack(x: &[f64]) -> Signals {
        // One length check for the whole block, instead of one per entry.
        let x: &[f64; SIGNALS_DIM] = x[..SIGNALS_DIM].try_into().expect("SIGNALS_DIM entries");
        let f = |k: usize| FilterState { z1: x[k], z2: x[k + 1] };
        Signals {
            plant: PlantState {
                position: V2::new(x[0], x[1]),
                velocity: V2::new(x[2], x[3]),
                heading: x[4],
                angular_velocity: x[5],
            },
            position_filter: [f(6), f(8)],
            regressor_filter: [[f(10), f(12)], [f(14), f(16)]],
            held: Held {
                velocity: V2::new(x[18], x[19]),
                regressor: Matrix2::new(x[20], x[21], x[22], x[23]),
            },
        }
    }

    /// Writes the first [`SIGNALS_DIM`] entries of `x`.
    pub fn pack(&self, x: &mut [f64]) {
        let x: &mut [f64; SIGNALS_DIM] =
            (&mut x[..SIGNALS_DIM]).try_into().expect("SIGNALS_DIM entries");
        x[..6].copy_from_slice(&self.plant.to_array());
        let blocks = [
            self.position_filter[0],
            self.position_filter[1],
            self.regressor_filter[0][0],
            self.regressor_filter[0][1],
            self.regressor_filter[1][0],
            self.regressor_filter[1][1],
        ];
        for (k, b) in blocks.iter().enumerate() {
            x[6 + 2 * k] = b.z1;
            x[7 + 2 * k] = b.z2;
        }
        let (d, g) = (&self.held.velocity, &self.held.regressor);
        x[18..24].copy_from_slice(&[d.x, d.y, g[(0, 0)], g[(0, 1)], g[(1, 0)], g[(1, 1)]]);
    }

    /// `Φ` of eq (13), row `i` for `β_i`.
    pub fn phi(&self) -> Matrix2<f64> {
        let r = &self.regressor_filter;
        Matrix2::new(r[0][0].z1, r[0][1].z1, r[1][0].z1, r[1][1].z1)
    }

    /// `y = s²/Λ(s) d` of eq (13) for the position filters' current input `d`.
    pub fn y_for_input(&self, lambda: &Lambda, d: &V2) -> V2 {
        V2::new(
            self.position_filter[0].second_derivative_output(lambda, d.x),
            self.position_filter[1].second_derivative_output(lambda, d.y),
        )
    }

    /// `y = s²/Λ(s) (p − p(0))` of eq (13), from the exact position.
    pub fn y(&self, lambda: &Lambda, origin: &V2) -> V2 {
        self.y_for_input(lambda, &(self.plant.position - origin))
    }
}

/// The filters of the angular regression ([`crate::regression`]) and the inputs held since the
/// last measurement: [`ANGULAR_DIM`] numbers, placed after the estimator's state and present
/// only when the scenario's regression uses the angular output.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AngularSignals {
    /// `1/Λ` block driven by `θ − θ(0)`; `y_θ` is read from it.
    pub heading_filter: FilterState,
    /// `1/Λ` blocks driven by `h_i`; `φ_θ,i` is `z1` of block `i`.
    pub regressor_filter: [FilterState; 2],
    /// Measured turn rate at the last sample, rad/s (sampled measurement only).
    pub held_turn_rate: f64,
    /// `h` at the measured state of the last sample (sampled measurement only).
    pub held_regressor: V2,
}

impl AngularSignals {
    /// Reads [`ANGULAR_DIM`] entries of `x` from `at`.
    pub fn unpack(x: &[f64], at: usize) -> AngularSignals {
        let x: &[f64; ANGULAR_DIM] =
            x[at..at + ANGULAR_DIM].try_into().expect("ANGULAR_DIM entries");
        let f = |k: usize| FilterState { z1: x[k], z2: x[k + 1] };
        AngularSignals {
            heading_filter: f(0),
            regressor_filter: [f(2), f(4)],
            held_turn_rate: x[6],
            held_regressor: V2::new(x[7], x[8]),
        }
    }

    /// Writes [`ANGULAR_DIM`] entries of `x` from `at`.
    pub fn pack(&self, x: &mut [f64], at: usize) {
        let (h, r) = (&self.heading_filter, &self.regressor_filter);
        x[at..at + ANGULAR_DIM].copy_from_slice(&[
            h.z1,
            h.z2,
            r[0].z1,
            r[0].z2,
            r[1].z1,
            r[1].z2,
            self.held_turn_rate,
            self.held_regressor.x,
            self.held_regressor.y,
        ]);
    }

    /// `φ_θ = 1/Λ(s) h`.
    pub fn phi(&self) -> V2 {
        V2::new(self.regressor_filter[0].z1, self.regressor_filter[1].z1)
    }
}

/// The closed loop as a right-hand side.
#[derive(Debug, Clone, Copy)]
pub struct ClosedLoop<'a, F, U, E> {
    /// The plant.
    pub drifter: &'a Drifter,
    /// The river.
    pub flow: &'a F,
    /// The rudder schedule.
    pub input: &'a U,
    /// `Λ(s)`.
    pub filter: Lambda,
    /// The adaptation law.
    pub estimator: &'a E,
    /// `p(0)`, the reference of the position filter.
    pub origin: V2,
    /// What the filters are driven by.
    pub measurement: Measurement,
    /// Which regressions the law learns from ([`crate::regression`]).
    pub regression: Regression,
    /// `θ(0)`, the reference of the angular regression's heading filter.
    pub heading0: f64,
}

impl<F: Flow, U: RudderInput, E: Estimator> ClosedLoop<'_, F, U, E> {
    /// Rudder angles at `t`.
    #[inline]
    pub fn rudder_angles(&self, t: f64) -> [f64; 2] {
        [self.input.angle(0, t), self.input.angle(1, t)]
    }

    /// `y` as the estimator sees it: `s²/Λ (p − p(0))` from the exact position, or, with a
    /// sampled measurement, `1/Λ` of the measured velocity increments (see
    /// [`crate::measurement`]), which is `z1` of the position blocks.
    #[inline]
    pub fn y(&self, s: &Signals) -> V2 {
        match self.measurement {
            Measurement::Exact => s.y(&self.filter, &self.origin),
            Measurement::Sampled(_) => V2::new(s.position_filter[0].z1, s.position_filter[1].z1),
        }
    }

    /// Index of the angular block in the state vector (right after the estimator's state).
    #[inline]
    pub fn angular_at(&self) -> usize {
        state_dim::<E>()
    }

    /// Length of the closed-loop state: the signals, the law's state and, if the regression
    /// uses the angular output, [`ANGULAR_DIM`] more.
    pub fn dim(&self) -> usize {
        state_dim::<E>() + if self.regression.outputs.uses_angular() { ANGULAR_DIM } else { 0 }
    }

    /// `y_θ` as the estimator sees it (see [`ClosedLoop::y`]).
    #[inline]
    fn y_theta(&self, s: &Signals, a: &AngularSignals) -> f64 {
        match self.measurement {
            Measurement::Exact => a
                .heading_filter
                .second_derivative_output(&self.filter, s.plant.heading - self.heading0),
            Measurement::Sampled(_) => a.heading_filter.z1,
        }
    }

    /// The 2 × 2 regression `(Φ, y)` the law sees at state `x`: eq (13)'s, or its combination
    /// with the angular one ([`Regression::combine`]).
    #[inline]
    pub fn regression_at(&self, x: &[f64]) -> (Matrix2<f64>, V2) {
        self.regression_with(&Signals::unpack(x), x)
    }

    /// [`ClosedLoop::regression_at`] with the signals of `x` already unpacked.
    #[inline]
    fn regression_with(&self, s: &Signals, x: &[f64]) -> (Matrix2<f64>, V2) {
        let (phi, y) = (s.phi(), self.y(s));
        if !self.regression.outputs.uses_angular() {
            return (phi, y);
        }
        let a = AngularSignals::unpack(x, self.angular_at());
        self.regression.combine(&phi, &y, &a.phi(), self.y_theta(s, &a))
    }

    /// `ẋ = f(t, x)` for the whole closed loop.
    pub fn derivative(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        let s = Signals::unpack(x);
        let phi_in = self.rudder_angles(t);
        let angular = self.regression.outputs.uses_angular();
        // Plant, eqs (2), (6), (9): kinematics of both rudders once, then forces and torques.
        let (p_ddot, theta_ddot, g_true, h_true) = if angular {
            self.drifter.two_rudder_dynamics_with_angular(&s.plant, self.flow, &phi_in)
        } else {
            let (p, th, g) = self.drifter.two_rudder_dynamics(&s.plant, self.flow, &phi_in);
            (p, th, g, V2::zeros())
        };
        // With a sampled measurement the filters are driven only by the impulses applied at
        // the sample instants (`ClosedLoop::jump`).
        let (d, g) = match self.measurement {
            Measurement::Exact => (s.plant.position - self.origin, g_true),
            Measurement::Sampled(_) => (V2::zeros(), Matrix2::zeros()),
        };
        let lambda = &self.filter;
        let ds = Signals {
            plant: PlantState {
                position: s.plant.velocity,
                velocity: p_ddot,
                heading: s.plant.angular_velocity,
                angular_velocity: theta_ddot,
            },
            // y = s²/Λ p, eq (13).
            position_filter: [
                s.position_filter[0].derivative(lambda, d.x),
                s.position_filter[1].derivative(lambda, d.y),
            ],
            // Φ = 1/Λ [regressor], eq (13).
            regressor_filter: [
                [
                    s.regressor_filter[0][0].derivative(lambda, g[(0, 0)]),
                    s.regressor_filter[0][1].derivative(lambda, g[(0, 1)]),
                ],
                [
                    s.regressor_filter[1][0].derivative(lambda, g[(1, 0)]),
                    s.regressor_filter[1][1].derivative(lambda, g[(1, 1)]),
                ],
            ],
            held: Held { velocity: V2::zeros(), regressor: Matrix2::zeros() },
        };
        ds.pack(dx);
        if angular {
            // y_θ = s²/Λ (θ − θ(0)) and φ_θ = 1/Λ h, the angular counterpart of eq (13).
            let a = AngularSignals::unpack(x, self.angular_at());
            let (d_theta, h) = match self.measurement {
                Measurement::Exact => (s.plant.heading - self.heading0, h_true),
                Measurement::Sampled(_) => (0.0, V2::zeros()),
            };
            AngularSignals {
                heading_filter: a.heading_filter.derivative(lambda, d_theta),
                regressor_filter: [
                    a.regressor_filter[0].derivative(lambda, h.x),
                    a.regressor_filter[1].derivative(lambda, h.y),
                ],
                held_turn_rate: 0.0,
                held_regressor: V2::zeros(),
            }
            .pack(dx, self.angular_at());
        }
        // Estimator, eqs (16)–(20) or another law.
        let (phi, y) = self.regression_with(&s, x);
        let (sig, aff) = estimator_parts::<E>(x);
        let (dsig, daff) = dx[SIGNALS_DIM..state_dim::<E>()].split_at_mut(E::SIGNAL_DIM);
        self.estimator.derivative(&phi, &y, sig, aff, dsig, daff);
    }

    /// `(Θ, Θ̇)` at state `x`.
    pub fn estimate_and_rate(&self, x: &[f64]) -> (V2, V2) {
        self.estimate_and_rate_with(&Signals::unpack(x), x)
    }

    /// [`ClosedLoop::estimate_and_rate`] with the signals of `x` already unpacked.
    pub(super) fn estimate_and_rate_with(&self, s: &Signals, x: &[f64]) -> (V2, V2) {
        const { assert!(E::SIGNAL_DIM + E::AFFINE_DIM <= 128, "estimator state too large") };
        let n = E::SIGNAL_DIM + E::AFFINE_DIM;
        let mut rate = [0.0; 128];
        let rate = &mut rate[..n];
        let (phi, y) = self.regression_with(s, x);
        let (sig, aff) = estimator_parts::<E>(x);
        let (dsig, daff) = rate.split_at_mut(E::SIGNAL_DIM);
        self.estimator.derivative(&phi, &y, sig, aff, dsig, daff);
        (self.estimator.estimate(sig, aff), self.estimator.estimate_rate(sig, dsig, aff, daff))
    }

    /// `Θ` at state `x`.
    pub fn estimate(&self, x: &[f64]) -> V2 {
        let (sig, aff) = estimator_parts::<E>(x);
        self.estimator.estimate(sig, aff)
    }

    /// Applies the jumps due at `t` to state `x` (see the module documentation): the
    /// measurement `seen` taken at `t`, `interval_s` after the previous one, if any, then the
    /// law's own jump if `law`.
    pub(super) fn jump(&self, t: f64, x: &mut [f64], seen: Option<(&PlantState, f64)>, law: bool) {
        if let Some((seen, interval_s)) = seen {
            let mut s = Signals::unpack(x);
            let angles = self.rudder_angles(t);
            let (_, _, g_seen, h_seen) =
                self.drifter.two_rudder_dynamics_with_angular(seen, self.flow, &angles);
            let now = Held { velocity: seen.velocity, regressor: g_seen };
            if self.regression.outputs.uses_angular() {
                // The same impulses for the angular regression: the turn-rate increment,
                // and h integrated over the interval by the trapezoidal rule.
                let at = self.angular_at();
                let mut a = AngularSignals::unpack(x, at);
                if t > 0.0 {
                    a.heading_filter.z2 += seen.angular_velocity - a.held_turn_rate;
                    let hh = (h_seen + a.held_regressor) * (0.5 * interval_s);
                    a.regressor_filter[0].z2 += hh.x;
                    a.regressor_filter[1].z2 += hh.y;
                }
                a.held_turn_rate = seen.angular_velocity;
                a.held_regressor = h_seen;
                a.pack(x, at);
            }
            if t > 0.0 {
                // Velocity increment, and the regressor integrated over the interval by the
                // trapezoidal rule: Δv ≈ (h Ḡ)ᵀ Θ*, so y ≈ Φᵀ Θ* is kept (eq (15)).
                let dv = now.velocity - s.held.velocity;
                let hg = (now.regressor + s.held.regressor) * (0.5 * interval_s);
                for j in 0..2 {
                    s.position_filter[j].z2 += dv[j];
                    for i in 0..2 {
                        s.regressor_filter[i][j].z2 += hg[(i, j)];
                    }
                }
            }
            s.held = now;
            s.pack(x);
        }
        if law {
            let (phi, y) = self.regression_at(x);
            let sig = &mut x[SIGNALS_DIM..SIGNALS_DIM + E::SIGNAL_DIM];
            self.estimator.jump(&phi, &y, sig);
        }
    }

    /// A readable description of state `x`, for error messages.
    pub fn describe(&self, x: &[f64]) -> String {
        let s = Signals::unpack(x);
        let p = &s.plant;
        let theta = self.estimate(x);
        format!(
            "p = ({:.6e}, {:.6e}) m, ṗ = ({:.6e}, {:.6e}) m/s, θ = {:.6e} rad, ω = {:.6e} rad/s, Θ = ({:.6e}, {:.6e})",
            p.position.x, p.position.y, p.velocity.x, p.velocity.y, p.heading, p.angular_velocity,
            theta.x, theta.y
        )
    }
}

/// The estimator's signal and affine blocks of a closed-loop (or integrated) state vector.
#[inline]
pub fn estimator_parts<E: Estimator>(x: &[f64]) -> (&[f64], &[f64]) {
    x[SIGNALS_DIM..state_dim::<E>()].split_at(E::SIGNAL_DIM)
}

/// The initial integrated state for `Θ0` (closed loop, then the clock at 0).
pub fn initial_state<E: Estimator, const D: usize>(
    scenario: &Scenario,
    estimator: &E,
    theta0: &V2,
) -> SVector<f64, D> {
    let i = &scenario.initial;
    let plant = PlantState {
        position: V2::new(i.position_m[0], i.position_m[1]),
        velocity: V2::new(i.velocity_m_s[0], i.velocity_m_s[1]),
        heading: i.heading_rad,
        angular_velocity: i.angular_velocity_rad_s,
    };
    let mut x = SVector::<f64, D>::zeros();
    Signals::at_start(plant).pack(x.as_mut_slice());
    let (sig, aff) = x.as_mut_slice()[SIGNALS_DIM..state_dim::<E>()].split_at_mut(E::SIGNAL_DIM);
    estimator.initial_signal(sig);
    estimator.initial_affine(theta0, aff);
    x
}

/// The closed loop of `scenario` with `drifter` (its model) and any estimator.
pub fn closed_loop<'a, E>(
    scenario: &'a Scenario,
    drifter: &'a Drifter,
    estimator: &'a E,
) -> ClosedLoop<'a, crate::flow::FlowConfig, crate::input::InputConfig, E> {
    ClosedLoop {
        drifter,
        flow: &scenario.flow,
        input: &scenario.input,
        filter: scenario.filter,
        estimator,
        origin: V2::new(scenario.initial.position_m[0], scenario.initial.position_m[1]),
        measurement: scenario.measurement,
        regression: scenario.regression,
        heading0: scenario.initial.heading_rad,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signals_pack_unpack_round_trip() {
        let x: Vec<f64> = (0..SIGNALS_DIM).map(|k| k as f64 * 0.5 - 3.0).collect();
        let s = Signals::unpack(&x);
        let mut back = vec![0.0; SIGNALS_DIM];
        s.pack(&mut back);
        assert_eq!(back, x);
        assert_eq!(s.phi()[(1, 0)], x[14]);
        assert_eq!(s.plant.angular_velocity, x[5]);
    }
}
