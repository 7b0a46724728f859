//! Estimates you can trust: the global search finds the true basin where a local fit from the
//! scenario's initial estimate stops in a wrong minimum, and the verdict tells the two apart.

use drifter::flow::FlowConfig;
use drifter::identify::mle::fit;
use drifter::identify::plant::DrifterPlant;
use drifter::identify::sensitivity::{
    sensitivities_at_fixed_step, states_at_fixed_step, FIXED_STEP_S,
};
use drifter::identify::verdict::{
    check, fit_global, grid_cells, whitened_residuals, GlobalSearch, Verdict, BIAS_D2_LIMIT,
};
use drifter::identify::{simulate_record, Measured, Nuisance};
use drifter::measurement::Sampled;
use drifter::scenario::{Case, Scenario};

/// A drifter the project was not built on: rudder areas 0.13 and 0.07 m² (Θ* = (−5.2, −2.8)),
/// a parabolic flow of peak 0.55 m/s, the paper's sinusoidal input (eq (28)), 30 s at 10 Hz.
fn aged_drifter() -> Scenario {
    let mut s = Scenario::paper(Case::ParabolicSinusoidal);
    s.rudders[0].area_m2 = 0.13;
    s.rudders[1].area_m2 = 0.07;
    if let FlowConfig::Parabolic(p) = &mut s.flow {
        p.peak_speed_m_s = 0.55;
    }
    s
}

#[test]
fn a_local_fit_from_the_grid_corner_can_stop_in_a_wrong_minimum_that_the_verdict_rejects() {
    let s = aged_drifter();
    let star = s.theta_star();
    let record = simulate_record(&s, &Sampled::gnss_imu(11), Measured::ALL, 30.0).unwrap();
    let local = fit(&s, &record, &s.initial_estimate()).unwrap();
    let residuals = whitened_residuals(&s, &record, &local.theta).unwrap();
    let verdict = check(&record, &residuals, 2, None);
    if (local.theta - star).norm() > 0.1 {
        // The wrong minimum of the issue: converged, yet the residuals are not noise.
        assert_eq!(verdict.verdict, Verdict::Inconsistent, "{local:?}");
    } else {
        assert_eq!(verdict.verdict, Verdict::Consistent, "{local:?}");
    }
}

#[test]
fn the_global_search_finds_the_true_basin_and_its_residuals_are_noise() {
    let s = aged_drifter();
    let star = s.theta_star();
    for seed in [21, 22, 23] {
        let record = simulate_record(&s, &Sampled::gnss_imu(seed), Measured::ALL, 30.0).unwrap();
        let g = fit_global(&s, &record, &GlobalSearch::default(), Nuisance::NONE).unwrap();
        let f = &g.best.fit;
        assert!(f.converged(), "seed {seed}: {}", f.termination);
        let c = f.covariance.unwrap();
        let sigma = (c[(0, 0)] + c[(1, 1)]).sqrt();
        assert!(
            (f.theta - star).norm() < 5.0 * sigma,
            "seed {seed}: {:?} against {star:?}",
            f.theta
        );
        let residuals = whitened_residuals(&s, &record, &f.theta).unwrap();
        let v = check(&record, &residuals, 2, g.delta_chi2());
        assert_ne!(
            v.verdict,
            Verdict::Inconsistent,
            "seed {seed}: {:?}",
            v.failed().collect::<Vec<_>>()
        );
    }
}

#[test]
fn white_gaussian_residuals_pass_and_a_bias_of_one_sigma_fails() {
    let s = Scenario::paper(Case::ParabolicConstant);
    let record = simulate_record(&s, &Sampled::gnss_imu(5), Measured::ALL, 30.0).unwrap();
    let truth = whitened_residuals(&s, &record, &s.theta_star()).unwrap();
    assert_eq!(check(&record, &truth, 0, None).verdict, Verdict::Consistent);
    let biased: Vec<Vec<f64>> = truth.iter().map(|r| r.iter().map(|v| v + 1.0).collect()).collect();
    assert_eq!(check(&record, &biased, 0, None).verdict, Verdict::Inconsistent);
    // A second minimum as good as the first: ambiguous.
    assert_eq!(check(&record, &truth, 0, Some(1.0)).verdict, Verdict::Ambiguous);
}

#[test]
fn a_bias_the_residuals_cannot_show_makes_the_verdict_inconsistent_above_its_limit() {
    // Why: a bias absorbed into Θ̂ (angles read between log rows) leaves white residuals, so the
    // verdict must hold the estimated bias itself to BIAS_D2_LIMIT.
    let s = Scenario::paper(Case::ParabolicConstant);
    let record = simulate_record(&s, &Sampled::gnss_imu(5), Measured::ALL, 30.0).unwrap();
    let truth = whitened_residuals(&s, &record, &s.theta_star()).unwrap();
    let p = nalgebra::Matrix2::new(4e-4, 0.0, 0.0, 1e-4);
    let base = check(&record, &truth, 0, None);
    assert_eq!(base.verdict, Verdict::Consistent);
    // d² = (0.01)²/4e-4 = 0.25: within the limit.
    let small = base.clone().with_bias("reading", drifter::plane::V2::new(0.01, 0.0), &p);
    assert_eq!(small.verdict, Verdict::Consistent);
    assert!((small.bias.unwrap().d2 - 0.25).abs() < 1e-12);
    // d² = (0.01)²/1e-4 = 1: beyond it.
    let large = base.with_bias("reading", drifter::plane::V2::new(0.0, 0.01), &p);
    assert_eq!(large.verdict, Verdict::Inconsistent);
    assert!(large.bias.unwrap().fails() && BIAS_D2_LIMIT < 1.0);
}

#[test]
fn the_grid_has_more_cells_for_a_longer_record_and_stays_within_its_bounds() {
    // Why: a longer record's cost varies faster with Θ (errors of the trajectory accumulate), so
    // a grid chosen from the record's own nonlinearity must be finer, and never beyond its caps.
    let s = Scenario::paper(Case::ParabolicSinusoidal);
    let search = GlobalSearch::default();
    let corner = s.theta_star() * search.box_factor;
    let cells = |length: f64| {
        let record = simulate_record(&s, &Sampled::gnss_imu(3), Measured::ALL, length).unwrap();
        grid_cells(&s, &record, &corner, &search)
    };
    let (short, long) = (cells(10.0), cells(60.0));
    for c in short.iter().chain(&long) {
        assert!((search.min_cells..=search.max_cells).contains(c), "{short:?} {long:?}");
    }
    assert!(long[0] + long[1] > short[0] + short[1], "10 s: {short:?}, 60 s: {long:?}");
}

#[test]
fn the_plant_alone_integrates_to_the_same_states_as_with_its_sensitivities() {
    // Why: the grid's cheap integrator must be the same fourth-order method at the same steps,
    // or the grid would rank cells by a different model than the fits use.
    let s = Scenario::paper(Case::UniformSinusoidal);
    let plant = DrifterPlant::new(&s).unwrap();
    let x0 = plant.initial_state();
    let times: Vec<f64> = (1..=200).map(|k| 0.1 * k as f64).collect();
    let alone = states_at_fixed_step(&plant, &x0, &times, FIXED_STEP_S).unwrap();
    let with =
        sensitivities_at_fixed_step(&plant, &x0, &nalgebra::DMatrix::zeros(6, 2), &times).unwrap();
    for (a, w) in alone.iter().zip(&with) {
        for i in 0..6 {
            assert!((a[i] - w.x[i]).abs() <= 1e-9 * (1.0 + w.x[i].abs()), "{a:?} {:?}", w.x);
        }
    }
}
