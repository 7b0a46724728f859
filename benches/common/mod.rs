//! What the benchmark files share: the closed loop of the paper's law in case 4, at its initial
//! state, for the right-hand-side benchmarks.

use drifter::estimator::NormalizedGradient;
use drifter::flow::FlowConfig;
use drifter::input::InputConfig;
use drifter::model::Drifter;
use drifter::scenario::{Case, EstimatorConfig, Scenario};
use drifter::simulate::{initial_state, integrated_dim, ClosedLoop, PAPER_STATE_DIM};
use nalgebra::SVector;

/// The paper's closed loop of case 4 (parabolic flow, eq (28)) and its initial state.
pub struct PaperLoop {
    scenario: Scenario,
    drifter: Drifter,
    law: NormalizedGradient,
}

impl PaperLoop {
    pub fn new() -> PaperLoop {
        let scenario = Scenario::paper(Case::ParabolicSinusoidal);
        let drifter = scenario.drifter();
        let EstimatorConfig::NormalizedGradient(law) = scenario.estimator else {
            unreachable!("the paper preset uses the paper's law")
        };
        PaperLoop { scenario, drifter, law }
    }

    /// The closed loop of eqs (1)–(18) with the exact measurement.
    pub fn closed_loop(&self) -> ClosedLoop<'_, FlowConfig, InputConfig, NormalizedGradient> {
        let s = &self.scenario;
        ClosedLoop {
            drifter: &self.drifter,
            flow: &s.flow,
            input: &s.input,
            filter: s.filter,
            estimator: &self.law,
            origin: Default::default(),
            measurement: Default::default(),
            regression: Default::default(),
            heading0: 0.0,
        }
    }

    /// The initial state from the scenario's own initial estimate (with the clock state).
    pub fn initial_state(&self) -> SVector<f64, { integrated_dim(PAPER_STATE_DIM) }> {
        let s = &self.scenario;
        initial_state(s, &self.law, &s.initial_estimate())
    }
}

/// A recursive estimator of `kind` on the paper's case 2 (parabolic flow, eq (28)), from the
/// grid corner, fed the first 109 samples (10.9 s) of a default-noise, 10-Hz record, and the
/// sample at 11 s, whose update is timed: for `mhe` it is one that re-solves the window and
/// folds the oldest second into the arrival cost.
#[allow(dead_code)]
pub fn warmed_estimator(
    kind: drifter::identify::OnlineKind,
) -> (Box<dyn drifter::identify::online::Recursive>, f64, [f64; 6]) {
    use drifter::identify::{simulate_record, Measured};
    use drifter::measurement::Sampled;
    let s: &'static Scenario = Box::leak(Box::new(Scenario::paper(Case::ParabolicSinusoidal)));
    let record = simulate_record(s, &Sampled::gnss_imu(1), Measured::ALL, 11.0).unwrap();
    let mut e = kind.start(s, record.measured, &record.noise, &s.initial_estimate()).unwrap();
    let n = record.t.len() - 1;
    for (t, z) in record.t[..n].iter().zip(&record.z[..n]) {
        e.update(*t, z).unwrap();
    }
    (e, record.t[n], record.z[n])
}

/// The model-predictive controller (default tuning, Θ known) 20 s into a lane change of 1 m from
/// the centreline of the parabolic flow, and the point it re-plans from next: its warm start is
/// the plan before.
#[allow(dead_code)]
pub fn warmed_mpc() -> (drifter::control::mpc::Mpc, drifter::control::prediction::Point) {
    use drifter::control::closed_loop::{run, Servo, ThetaSource};
    use drifter::control::mpc::{Mpc, MpcTuning};
    use drifter::input::RudderInput;
    let s = Scenario::paper(Case::ParabolicConstant);
    let servo = Servo { limits_rad: s.rudder_limits_rad, slew_rad_s: 1.0 };
    let star = s.drifter().theta_star();
    let mut mpc = Mpc::new(&s, servo, &star, 1.0, MpcTuning::DEFAULT).unwrap();
    let start = [s.input.angle(0, 0.0), s.input.angle(1, 0.0)];
    let r = run(&s, &mut mpc, servo, ThetaSource::Oracle, None, start, 20.0).unwrap();
    (mpc, (*r.state.last().unwrap(), *r.angles.last().unwrap()))
}

/// The model-predictive controller planning to a 60-s deadline (`MpcTuning::TO_DEADLINE`, `Θ`
/// known) from the centreline of the parabolic flow, its plan the preset angles held, and the
/// start: each re-plan from it costs what one with as many seconds to go costs in a push.
pub fn deadline_mpc() -> (drifter::control::mpc::Mpc, drifter::control::prediction::Point) {
    use drifter::control::closed_loop::Servo;
    use drifter::control::mpc::{Mpc, MpcTuning};
    use drifter::control::reachable::start_of;
    let s = Scenario::paper(Case::ParabolicConstant);
    let servo = Servo { limits_rad: s.rudder_limits_rad, slew_rad_s: 1.0 };
    let star = s.drifter().theta_star();
    let mut mpc = Mpc::new(&s, servo, &star, 100.0, MpcTuning::TO_DEADLINE).unwrap();
    let start = start_of(&s, 0.0);
    mpc.to_deadline(60.0, 0.0, (0..120).flat_map(|_| start.1).collect());
    (mpc, start)
}
