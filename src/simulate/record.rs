//! A run recorded at every output sample.

use nalgebra::Matrix2;

use super::closed_loop::{closed_loop, initial_state, ClosedLoop, Signals};
use super::integrate::{integrate, StopRule};
use super::layout::{IntegratorStats, SimError};
use crate::estimator::Estimator;
use crate::model::PlantState;
use crate::plane::V2;
use crate::scenario::Scenario;

/// One recorded instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Plant state.
    pub plant: PlantState,
    /// `φ(t)`, rad.
    pub rudder_angles: [f64; 2],
    /// `y` of eq (13).
    pub y: V2,
    /// `Φ` of eq (13).
    pub phi: Matrix2<f64>,
    /// `Θ`.
    pub theta: V2,
    /// `Θ̇`.
    pub theta_rate: V2,
    /// `ε = Φᵀ Θ − y`, eq (17).
    pub epsilon: V2,
}

/// A recorded simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Samples at the scenario's output interval.
    pub samples: Vec<Sample>,
    /// `Θ*` of the scenario.
    pub theta_star: V2,
    /// Integrator work.
    pub stats: IntegratorStats,
}

/// Simulates the scenario from its own `initial_estimate` to the horizon and records every
/// output sample.
pub fn simulate(scenario: &Scenario) -> Result<Trajectory, SimError> {
    simulate_from(scenario, &scenario.initial_estimate())
}

/// Simulates the scenario from `Θ0 = theta0` to the horizon and records every output sample.
pub fn simulate_from(scenario: &Scenario, theta0: &V2) -> Result<Trajectory, SimError> {
    scenario.validate()?;
    let drifter = scenario.drifter();
    crate::with_estimator!(&scenario.estimator, est, LIT, SUP, {
        record::<_, LIT>(scenario, &closed_loop(scenario, &drifter, est), theta0)
    })
}

fn record<E: Estimator, const D: usize>(
    scenario: &Scenario,
    cl: &ClosedLoop<'_, crate::flow::FlowConfig, crate::input::InputConfig, E>,
    theta0: &V2,
) -> Result<Trajectory, SimError> {
    let x0 = initial_state::<E, D>(scenario, cl.estimator, theta0);
    let horizon = scenario.convergence.horizon_s;
    let (samples, stats) =
        integrate(cl, x0, &scenario.integrator, horizon, StopRule::AtHorizon, |ts, xs| {
            ts.iter()
                .zip(xs)
                .map(|(&t, x)| {
                    let s = Signals::unpack(x.as_slice());
                    let y = cl.y(&s);
                    let phi = s.phi();
                    let (theta, theta_rate) = cl.estimate_and_rate(x.as_slice());
                    Sample {
                        t,
                        plant: s.plant,
                        rudder_angles: cl.rudder_angles(t),
                        y,
                        phi,
                        theta,
                        theta_rate,
                        epsilon: phi.transpose() * theta - y,
                    }
                })
                .collect()
        })?;
    Ok(Trajectory { samples, theta_star: cl.drifter.theta_star(), stats })
}
