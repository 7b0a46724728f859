//! The closed-loop simulation and the convergence time of eq (27).

use approx::assert_relative_eq;
use drifter::flow::Flow;
use drifter::model::V2;
use drifter::scenario::{Case, Method, Scenario};
use drifter::simulate::{
    convergence_time, initial_state, integrate, integrated_dim, simulate, ClosedLoop, Outcome,
    SimError, StopRule, PAPER_STATE_DIM,
};

fn converged(o: &Outcome) -> f64 {
    o.time_s().unwrap_or_else(|| panic!("expected convergence, got {o}"))
}

#[test]
fn stopping_at_entry_gives_the_same_time_as_a_full_record() {
    for case in Case::ALL {
        let s = Scenario::paper(case);
        let theta0 = V2::new(-4.25, -3.75);
        let full = drifter::simulate::simulate_from(&s, &theta0).unwrap();
        let (early, _) = convergence_time(&s, &theta0).unwrap();
        match (full.convergence(&s.convergence), &early) {
            (Outcome::Converged { time_s: a }, Outcome::Converged { time_s: b }) => {
                assert!((a - b).abs() < 1e-9, "{case}: {a} vs {b}")
            }
            (Outcome::NotConverged { .. }, Outcome::NotConverged { .. }) => {}
            (a, b) => panic!("{case}: full record says {a}, early stop says {b}"),
        }
    }
}

#[test]
fn convergence_time_is_located_between_samples_not_rounded_to_them() {
    let mut s = Scenario::paper(Case::ParabolicSinusoidal);
    let theta0 = V2::new(-4.7, -4.3);
    let fine = converged(&convergence_time(&s, &theta0).unwrap().0);
    s.integrator.output_interval_s = 0.05;
    let coarse = converged(&convergence_time(&s, &theta0).unwrap().0);
    // Rounding up to a 50-ms grid would move t₁ by up to 50 ms; interpolation keeps it within
    // a fraction of a millisecond.
    assert!((fine - coarse).abs() < 2e-4, "1 ms: {fine}, 50 ms: {coarse}");
    assert!(
        ((coarse / 0.05).round() * 0.05 - coarse).abs() > 1e-9,
        "t₁ = {coarse} sits on the grid"
    );
}

#[test]
fn an_estimate_that_needs_longer_than_the_horizon_is_not_converged() {
    let mut s = Scenario::paper(Case::ParabolicConstant);
    let theta0 = V2::new(-4.7, -4.3);
    let t1 = converged(&convergence_time(&s, &theta0).unwrap().0);
    s.convergence.horizon_s = 0.5 * t1;
    match convergence_time(&s, &theta0).unwrap().0 {
        Outcome::NotConverged { final_error } => assert!(final_error >= s.convergence.threshold),
        other => {
            panic!("expected no convergence within {} s, got {other}", s.convergence.horizon_s)
        }
    }
}

#[test]
fn an_estimate_starting_inside_the_ball_converges_at_time_zero() {
    let s = Scenario::paper(Case::UniformConstant);
    let theta0 = s.theta_star() + V2::new(0.001, -0.002);
    assert_eq!(convergence_time(&s, &theta0).unwrap().0, Outcome::Converged { time_s: 0.0 });
}

#[test]
fn sinusoidal_input_is_integrated_as_accurately_as_a_constant_one() {
    // Guards the clock-state workaround for the DOP853 node bug: both Dormand–Prince pairs must
    // agree, and DOP853 must not need more work than a constant input costs by far.
    let mut s = Scenario::paper(Case::ParabolicSinusoidal);
    s.convergence.horizon_s = 10.0;
    s.integrator.rtol = 1e-11;
    s.integrator.atol = 1e-13;
    let a = simulate(&s).unwrap();
    s.integrator.method = Method::Dopri5;
    let b = simulate(&s).unwrap();
    let (xa, xb) = (a.samples.last().unwrap(), b.samples.last().unwrap());
    assert_relative_eq!(xa.theta, xb.theta, epsilon = 1e-7);
    assert_relative_eq!(xa.plant.position, xb.plant.position, epsilon = 1e-8);
    assert!(a.stats.rhs_evaluations < 50_000, "DOP853 needed {:?}", a.stats);
}

#[test]
fn last_sample_is_as_accurate_as_the_others() {
    // y = Φᵀ Θ* to rounding at every sample, the last included, across sampling intervals.
    for dt in [0.01, 0.003, 0.001, 0.007] {
        let mut s = Scenario::paper(Case::UniformSinusoidal);
        s.convergence.horizon_s = 3.0;
        s.integrator.output_interval_s = dt;
        s.initial.angular_velocity_rad_s = 1.9;
        let traj = simulate(&s).unwrap();
        let last = traj.samples.last().unwrap();
        assert!(last.t <= 3.0 + 1e-9 && last.t > 3.0 - dt, "dt = {dt}: last sample at {}", last.t);
        let res = (last.y - last.phi.transpose() * traj.theta_star).norm();
        assert!(res < 1e-12, "dt = {dt}: residual {res}");
    }
}

/// A river that turns to NaN half a metre downstream of the start.
struct Poisoned;
impl Flow for Poisoned {
    fn velocity(&self, position: &V2) -> V2 {
        if position.y > 0.5 {
            V2::new(f64::NAN, f64::NAN)
        } else {
            V2::new(0.0, 0.5)
        }
    }
}

#[test]
fn a_non_finite_value_is_reported_with_its_time_and_state() {
    let s = Scenario::paper(Case::UniformConstant);
    let drifter = s.drifter();
    let drifter::scenario::EstimatorConfig::NormalizedGradient(est) = s.estimator else {
        unreachable!("the paper preset uses the paper's law")
    };
    let cl = ClosedLoop {
        drifter: &drifter,
        flow: &Poisoned,
        input: &s.input,
        filter: s.filter,
        estimator: &est,
        origin: V2::zeros(),
        measurement: Default::default(),
        regression: Default::default(),
        heading0: 0.0,
    };
    let x0 =
        initial_state::<_, { integrated_dim(PAPER_STATE_DIM) }>(&s, &est, &s.initial_estimate());
    let err = integrate(&cl, x0, &s.integrator, 30.0, StopRule::AtHorizon, |_, _| ()).unwrap_err();
    match &err {
        SimError::NonFinite { time_s, state } => {
            assert!(*time_s > 0.5 && *time_s < 30.0, "t = {time_s}");
            assert!(state.contains("p = ("), "{state}");
        }
        other => panic!("expected NonFinite, got {other}"),
    }
    assert!(err.to_string().starts_with("non-finite value at t = "));
}

#[test]
fn invalid_scenarios_are_errors_not_panics() {
    let mut s = Scenario::paper(Case::ParabolicConstant);
    s.physical.added_mass_kg = -1.0;
    assert!(matches!(simulate(&s), Err(SimError::Scenario(_))));
    assert!(convergence_time(&s, &V2::zeros()).is_err());
}
