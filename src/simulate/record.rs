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

impl Sample {
    /// True if every recorded number is finite.
    pub fn is_finite(&self) -> bool {
        let phi = &self.phi;
        let rest = [
            self.rudder_angles[0],
            self.rudder_angles[1],
            self.y.x,
            self.y.y,
            phi[(0, 0)],
            phi[(1, 0)],
            phi[(0, 1)],
            phi[(1, 1)],
            self.theta.x,
            self.theta.y,
            self.theta_rate.x,
            self.theta_rate.y,
            self.epsilon.x,
            self.epsilon.y,
        ];
        // Flat arrays rather than a chain of iterators: this runs at every sample.
        let finite = |v: &f64| v.is_finite();
        self.plant.to_array().iter().all(finite)
            && rest.iter().all(finite)
            // Norms of the record (e.g. ‖Θ − Θ*‖) must be finite too.
            && self.theta.norm().is_finite()
            && self.theta_rate.norm().is_finite()
            && self.epsilon.norm().is_finite()
            && self.phi.norm().is_finite()
    }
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
    crate::with_estimator!(angular: scenario.regression.outputs.uses_angular(); &scenario.estimator, est, LIT, SUP, {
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
    let (samples, stats): (Vec<Sample>, _) =
        integrate(cl, x0, &scenario.integrator, horizon, StopRule::AtHorizon, |ts, xs| {
            ts.iter()
                .zip(xs)
                .map(|(&t, x)| {
                    let s = Signals::unpack(x.as_slice());
                    let y = cl.y(&s);
                    let phi = s.phi();
                    let (theta, theta_rate) = cl.estimate_and_rate_with(&s, x.as_slice());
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
    // The state can stay finite while a derived quantity overflows (e.g. Φᵀ Θ for a huge Θ0);
    // such a record is a failure, not a table of infinities.
    if let Some(bad) = samples.iter().find(|x: &&Sample| !x.is_finite()) {
        return Err(SimError::NonFinite {
            time_s: bad.t,
            state: format!(
                "Θ = ({:e}, {:e}), Θ̇ = ({:e}, {:e}), ε = ({:e}, {:e})",
                bad.theta.x,
                bad.theta.y,
                bad.theta_rate.x,
                bad.theta_rate.y,
                bad.epsilon.x,
                bad.epsilon.y
            ),
        });
    }
    Ok(Trajectory { samples, theta_star: cl.drifter.theta_star(), stats })
}
