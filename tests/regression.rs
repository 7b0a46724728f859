//! The angular regression of `crate::regression`: its identity along noise-free runs, the laws
//! on it, and the scenario field that selects it.

use drifter::measurement::{Measurement, Sampled};
use drifter::model::V2;
use drifter::regression::{Outputs, Regression};
use drifter::scenario::{Case, EstimatorConfig, Method, Scenario};
use drifter::simulate::{convergence_time, simulate_from, Outcome};
use drifter::sweep::superposition_basis;

fn scenario(case: Case, outputs: Outputs) -> Scenario {
    let mut s = Scenario::paper(case);
    s.regression = Regression::with_outputs(outputs);
    s
}

/// The same integrated with DOPRI5: once the stacked regression has converged (within 1 s),
/// its estimator block is stiff (rate ≈ 1 400 1/s) and DOP853 at the paper's tolerances lets
/// the basis drift by up to 1.2e-4 from homogeneity, DOPRI5 by 6e-13 (see `crate::regression`).
fn scenario_dopri5(case: Case, outputs: Outputs) -> Scenario {
    let mut s = scenario(case, outputs);
    s.integrator.method = Method::Dopri5;
    s
}

/// With the exact state and `θ̇(0) = 0`, `y_θ = φ_θᵀ Θ*` at all times (the angular eq (15)), so
/// every basis of an angular or stacked regression is homogeneous, `c = (I − M) Θ*`, to within
/// the integration error. A wrong lever arm, sign convention or `m/I` factor in `h` breaks it.
#[test]
fn angular_regression_is_exact_along_noise_free_runs_so_the_basis_is_homogeneous() {
    for case in Case::ALL {
        for outputs in [Outputs::Angular, Outputs::Both] {
            let s = scenario_dopri5(case, outputs);
            let b = superposition_basis(&s).unwrap();
            let star = s.theta_star();
            let worst = b
                .samples
                .iter()
                .map(|x| (x.c - (nalgebra::Matrix2::identity() - x.m) * star).norm())
                .fold(0.0, f64::max);
            assert!(worst < 1e-9, "{case:?} {outputs:?}: ‖c − (I − M)Θ*‖ up to {worst:.2e}");
            assert!(b.monotone, "{case:?} {outputs:?}: the gradient basis should be monotone");
        }
    }
}

/// The same identity seen from the other side: a drag different from the scenario's own
/// makes the angular regression inconsistent with the scenario's `Θ*`, so the check above can
/// fail.
#[test]
fn angular_basis_is_not_homogeneous_about_a_wrong_theta_star() {
    let s = scenario(Case::ParabolicSinusoidal, Outputs::Angular);
    let b = superposition_basis(&s).unwrap();
    let wrong = s.theta_star() * 1.1;
    let worst = b
        .samples
        .iter()
        .map(|x| (x.c - (nalgebra::Matrix2::identity() - x.m) * wrong).norm())
        .fold(0.0, f64::max);
    assert!(worst > 1e-3, "the check cannot tell a 10 % error in Θ*: {worst:.2e}");
}

/// The paper's law never lets `‖Θ − Θ*‖` grow on an exact regression (`V = ‖Θ̃‖²/γ`,
/// `V̇ = −2‖ε‖²/k² ≤ 0`), whichever outputs it is built from.
#[test]
fn gradient_error_never_grows_on_the_angular_or_stacked_regression() {
    for outputs in [Outputs::Angular, Outputs::Both] {
        let s = scenario_dopri5(Case::UniformSinusoidal, outputs);
        let traj = simulate_from(&s, &V2::new(-4.7, -3.3)).unwrap();
        let err: Vec<f64> =
            traj.samples.iter().map(|x| (x.theta - s.theta_star()).norm()).collect();
        let rise = err.windows(2).map(|w| w[1] - w[0]).fold(f64::MIN, f64::max);
        assert!(rise < 1e-6, "{outputs:?}: error rose by {rise:.3e}");
        assert!(err.last().unwrap() < &err[0], "{outputs:?}: no progress at all");
    }
}

/// Both engines agree on the angular regression as on the paper's (literal integration against
/// superposition, the agreement of the sweep tests).
#[test]
fn literal_and_superposition_engines_agree_on_the_stacked_regression() {
    let s = scenario(Case::ParabolicConstant, Outputs::Both);
    let b = superposition_basis(&s).unwrap();
    for theta0 in [V2::new(-4.7, -4.3), V2::new(-3.7, -3.3), V2::new(-4.2, -3.6)] {
        let (lit, _) = convergence_time(&s, &theta0).unwrap();
        let sup = b.outcome(&theta0, &s.theta_star(), &s.convergence);
        match (lit, sup) {
            (Outcome::Converged { time_s: a }, Outcome::Converged { time_s: c }) => {
                assert!((a - c).abs() < 1e-3, "{theta0:?}: {a} s against {c} s")
            }
            (Outcome::NotConverged { .. }, Outcome::NotConverged { .. }) => {}
            (a, c) => panic!("{theta0:?}: literal {a}, superposition {c}"),
        }
    }
}

/// With a noise-free sampled measurement the angular impulses (turn-rate increments and the
/// trapezoidal `∫h`) keep the angular regression consistent to the trapezoid's error, so the
/// stacked regression still brings the paper's law close to `Θ*`.
#[test]
fn stacked_regression_from_noise_free_samples_still_reaches_theta_star() {
    let mut s = scenario(Case::ParabolicSinusoidal, Outputs::Both);
    s.measurement = Measurement::Sampled(Sampled::gnss_imu(1).scaled(0.0));
    let traj = simulate_from(&s, &s.initial_estimate()).unwrap();
    let last = traj.samples.last().unwrap();
    let err = (last.theta - s.theta_star()).norm();
    assert!(err < 0.05, "error at 30 s: {err}");
}

#[test]
fn longitudinal_law_refuses_the_angular_regression_naming_the_field() {
    let mut s = scenario(Case::ParabolicConstant, Outputs::Both);
    s.estimator =
        EstimatorConfig::all_defaults().into_iter().find(|e| e.name() == "longitudinal").unwrap();
    let err = s.validate().unwrap_err().to_string();
    assert!(err.contains("regression.outputs"), "{err}");
}

#[test]
fn regression_section_round_trips_through_toml_and_is_absent_for_the_paper() {
    let paper = Scenario::paper(Case::UniformConstant).to_toml_string();
    assert!(!paper.contains("regression"), "{paper}");
    let mut s = scenario(Case::UniformConstant, Outputs::Angular);
    s.regression.angular_weight_m_per_rad = 0.5;
    let back = Scenario::from_toml_str(&s.to_toml_string()).unwrap();
    assert_eq!(back.regression, s.regression);
    let bad = s.to_toml_string().replace("0.5", "-1.0");
    let err = Scenario::from_toml_str(&bad).unwrap_err().to_string();
    assert!(err.contains("regression.angular_weight_m_per_rad"), "{err}");
}
