//! Estimates you can trust: the global search finds the true basin where a local fit from the
//! scenario's initial estimate stops in a wrong minimum, and the verdict tells the two apart.

use drifter::flow::FlowConfig;
use drifter::identify::mle::fit;
use drifter::identify::verdict::{check, fit_global, whitened_residuals, GlobalSearch, Verdict};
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
