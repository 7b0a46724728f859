//! An adaptation law run on a logged record: the filters of eqs (12)–(13) are driven by the
//! logged measurements, sample by sample, as [`crate::measurement`] drives them by simulated
//! ones, and the law (eqs (16)–(20) or another of [`crate::estimator`]) follows. The plant is
//! not needed; the scenario supplies the flow and the geometry for the regressor `G` of
//! eq (10) at the measured states, the filter `Λ`, the law and `Θ(0)`; its input must be the
//! logged rudder angles.

use super::closed_loop::{closed_loop, initial_state, ClosedLoop};
use super::integrate::integrate_logged;
use super::layout::{IntegratorStats, SimError};
use crate::estimator::Estimator;
use crate::measurement::{Measurement, Sampled};
use crate::model::PlantState;
use crate::plane::V2;
use crate::scenario::Scenario;

/// `Θ̂(t_k)` of the scenario's law at every logged instant, just after the sample at `t_k`.
///
/// `t` starts at 0 and increases strictly; `seen[k]` is the measured state at `t[k]` (all four
/// quantities: the regressor of eq (10) needs the velocity, heading and turn rate). The
/// scenario's measurement section plays no part: its noise levels describe a simulated
/// sensor, and the interval of each trapezoidal step is the logged one.
pub fn replay(
    scenario: &Scenario,
    theta0: &V2,
    t: &[f64],
    seen: &[PlantState],
) -> Result<(Vec<V2>, IntegratorStats), SimError> {
    let mut s = scenario.clone();
    // Sampled, so that the filters see only the impulses of the samples.
    s.measurement = Measurement::Sampled(Sampled::gnss_imu(0));
    s.validate()?;
    let drifter = s.drifter();
    crate::with_estimator!(angular: s.regression.outputs.uses_angular(); &s.estimator, est, LIT, SUP, {
        run::<_, LIT>(&s, &closed_loop(&s, &drifter, est), theta0, t, seen)
    })
}

fn run<E: Estimator, const D: usize>(
    scenario: &Scenario,
    cl: &ClosedLoop<'_, crate::flow::FlowConfig, crate::input::InputConfig, E>,
    theta0: &V2,
    t: &[f64],
    seen: &[PlantState],
) -> Result<(Vec<V2>, IntegratorStats), SimError> {
    let x0 = initial_state::<E, D>(scenario, cl.estimator, theta0);
    let (states, stats) = integrate_logged(cl, x0, &scenario.integrator, t, seen)?;
    Ok((states.iter().map(|x| cl.estimate(x.as_slice())).collect(), stats))
}
