//! The output-error maximum-likelihood fit: it recovers `Θ*` from noise-free records, and its
//! 95 % confidence ellipse covers the truth as often as it claims under noise.

use drifter::identify::mle::fit;
use drifter::identify::simulate_record;
use drifter::identify::Measured;
use drifter::measurement::Sampled;
use drifter::plane::V2;
use drifter::scenario::{Case, Scenario};

/// The default sensor with (almost) no noise: records that are the truth, to be weighted
/// afterwards with the default σ.
fn noise_free() -> Sampled {
    let mut noise = Sampled::gnss_imu(0);
    noise.position_sigma_m = 1e-9;
    noise.velocity_sigma_m_s = 1e-9;
    noise.heading_sigma_rad = 1e-9;
    noise.angular_velocity_sigma_rad_s = 1e-9;
    noise
}

#[test]
fn a_noise_free_record_gives_back_the_true_parameters() {
    let s = Scenario::paper(Case::ParabolicConstant);
    // Noise-free values, but a positive σ to weight the residuals.
    let noise = noise_free();
    let mut record = simulate_record(&s, &noise, Measured::ALL, 10.0).unwrap();
    record.noise = Sampled::gnss_imu(0);
    let f = fit(&s, &record, &V2::new(-4.7, -4.3)).unwrap();
    assert!(f.converged(), "{}", f.termination);
    approx::assert_relative_eq!(f.theta, s.theta_star(), epsilon = 1e-6);
}

/// χ² quantile with 2 degrees of freedom at 95 %: −2 ln 0.05.
const CHI2_2_95: f64 = 5.991_464_547_107_979;

/// Seeds of the coverage test, and the band the coverage must fall in: 95 % ± 2.3 binomial
/// standard deviations (√(0.95 · 0.05 / 400) = 1.09 %), i.e. 92.5 – 97.5 %.
const SEEDS: u64 = 400;

#[test]
fn the_95_percent_ellipse_covers_the_truth_in_92_5_to_97_5_percent_of_400_seeds() {
    // Uniform flow with the sinusoidal input integrates fastest; 30 s at 10 Hz, every quantity,
    // at the default GNSS/IMU noise, where the problem is close to linear (√tr CRLB ≈ 0.008).
    let s = Scenario::paper(Case::UniformSinusoidal);
    let star = s.theta_star();
    let mut covered = 0;
    let (mut sq_err, mut trace_bound) = (0.0, 0.0);
    for seed in 0..SEEDS {
        let record = simulate_record(&s, &Sampled::gnss_imu(seed), Measured::ALL, 30.0).unwrap();
        let f = fit(&s, &record, &star).unwrap();
        assert!(f.converged(), "seed {seed}: {}", f.termination);
        let c = f.covariance.expect("a regular information");
        let e = f.theta - star;
        sq_err += e.norm_squared();
        trace_bound += c.trace();
        let d2 = (e.transpose() * c.try_inverse().unwrap() * e)[(0, 0)];
        if d2 <= CHI2_2_95 {
            covered += 1;
        }
    }
    let coverage = covered as f64 / SEEDS as f64;
    // Efficiency: the Monte Carlo mean squared error against the mean bound. For a locally
    // linear problem their ratio is 1 with a standard deviation of about √(2/(2·400)) = 5 %;
    // the test allows three of them.
    let ratio = sq_err / trace_bound;
    eprintln!(
        "coverage {coverage:.4} over {SEEDS} seeds; RMS error {:.3e} against √tr CRLB {:.3e} (MSE / tr CRLB = {ratio:.3})",
        (sq_err / SEEDS as f64).sqrt(),
        (trace_bound / SEEDS as f64).sqrt()
    );
    assert!((0.925..=0.975).contains(&coverage), "coverage {coverage} over {SEEDS} seeds");
    assert!((0.85..=1.15).contains(&ratio), "MSE / tr CRLB = {ratio}");
}

/// A drifter that starts moving and turned: with its initial velocity and heading freed as
/// nuisance parameters, a noise-free record gives back `Θ*` and those initial values, starting
/// from a scenario that believes it starts at rest, heading 0.
#[test]
fn nuisance_initial_velocity_and_heading_are_recovered_with_theta() {
    use drifter::identify::mle::fit_with_nuisance;
    use drifter::identify::Nuisance;
    let mut truth = Scenario::paper(Case::ParabolicSinusoidal);
    truth.initial.velocity_m_s = [0.1, -0.05];
    truth.initial.heading_rad = 0.3;
    let noise = noise_free();
    let mut record = simulate_record(&truth, &noise, Measured::ALL, 10.0).unwrap();
    record.noise = Sampled::gnss_imu(0);
    let believed = Scenario::paper(Case::ParabolicSinusoidal);
    let free = Nuisance { initial_velocity: true, initial_heading: true, ..Nuisance::NONE };
    let f = fit_with_nuisance(&believed, &record, &V2::new(-4.7, -4.3), free).unwrap();
    assert!(f.converged(), "{}", f.termination);
    approx::assert_relative_eq!(f.theta, truth.theta_star(), epsilon = 1e-6);
    for (got, want) in f.nuisance.iter().zip([0.1, -0.05, 0.3]) {
        approx::assert_relative_eq!(*got, want, epsilon = 1e-7);
    }
    // Believing the wrong initial state instead biases Θ̂ far beyond the bound.
    let wrong = fit(&believed, &record, &V2::new(-4.7, -4.3)).unwrap();
    assert!((wrong.theta - truth.theta_star()).norm() > 1e-3, "{:?}", wrong.theta);
}

/// The river runs faster than the scenario believes: with the flow speed freed, a noise-free
/// record gives back the true speed and `Θ*`, in both flows.
#[test]
fn a_nuisance_flow_speed_is_recovered_with_theta() {
    use drifter::identify::mle::fit_with_nuisance;
    use drifter::identify::Nuisance;
    for case in [Case::ParabolicConstant, Case::UniformSinusoidal] {
        let believed = Scenario::paper(case);
        let mut truth = believed.clone();
        let speed = 1.2 * believed.flow.speed_m_s();
        truth.flow = believed.flow.with_speed(speed);
        let noise = noise_free();
        let mut record = simulate_record(&truth, &noise, Measured::ALL, 10.0).unwrap();
        record.noise = Sampled::gnss_imu(0);
        let free = Nuisance { flow_speed: true, ..Nuisance::NONE };
        let f = fit_with_nuisance(&believed, &record, &V2::new(-4.7, -4.3), free).unwrap();
        assert!(f.converged(), "{}: {}", case.name(), f.termination);
        // 1e-5: the fit's fixed 10-ms steps against the record's adaptive 1e-10 integration
        // differ by a few 1e-6 in Θ at this faster flow (the bound at the default noise is 6e-3).
        approx::assert_relative_eq!(f.theta, truth.theta_star(), epsilon = 1e-5);
        approx::assert_relative_eq!(f.nuisance[0], speed, epsilon = 1e-6);
    }
}

/// Each way a real fit can end, from the fit itself (the mapping of every optimiser reason is
/// a unit test of `drifter::identify::mle`).
mod termination {
    use drifter::flow::FlowConfig;
    use drifter::identify::mle::{fit, fit_with_optimiser, Termination};
    use drifter::identify::{simulate_record, Measured, Nuisance};
    use drifter::measurement::Sampled;
    use drifter::plane::V2;
    use drifter::scenario::{Case, Scenario};
    use levenberg_marquardt::LevenbergMarquardt;

    #[test]
    fn a_fit_of_an_informative_record_converges() {
        let s = Scenario::paper(Case::ParabolicConstant);
        let record = simulate_record(&s, &Sampled::gnss_imu(3), Measured::ALL, 10.0).unwrap();
        let f = fit(&s, &record, &V2::new(-4.7, -4.3)).unwrap();
        assert!(f.termination.is_converged(), "{}", f.termination);
        assert!(f.covariance.is_some());
    }

    #[test]
    fn a_record_of_a_drifter_at_rest_in_still_water_has_singular_information() {
        // No flow: the drifter never moves, its drag is zero and the record says nothing of Θ.
        let mut s = Scenario::paper(Case::UniformConstant);
        if let FlowConfig::Uniform(u) = &mut s.flow {
            u.speed_m_s = 1e-300;
        }
        let record = simulate_record(&s, &Sampled::gnss_imu(5), Measured::ALL, 5.0).unwrap();
        let f = fit(&s, &record, &V2::new(-4.7, -4.3)).unwrap();
        assert_eq!(f.termination, Termination::SingularInformation, "{f:?}");
        assert!(!f.converged());
        assert!(f.covariance.is_none());
    }

    #[test]
    fn a_fit_out_of_patience_stops_at_its_step_limit() {
        let s = Scenario::paper(Case::ParabolicConstant);
        let record = simulate_record(&s, &Sampled::gnss_imu(4), Measured::ALL, 10.0).unwrap();
        let lm = LevenbergMarquardt::new().with_patience(1);
        let f = fit_with_optimiser(&s, &record, &V2::new(-4.7, -4.3), Nuisance::NONE, lm).unwrap();
        assert_eq!(f.termination, Termination::StepLimit, "{f:?}");
        assert!(!f.converged());
    }

    #[test]
    fn a_start_with_a_non_positive_rudder_area_is_not_physical() {
        let s = Scenario::paper(Case::ParabolicConstant);
        let record = simulate_record(&s, &Sampled::gnss_imu(6), Measured::ALL, 5.0).unwrap();
        // β > 0 means a negative area (eq (7)): the model does not exist there.
        let f = fit(&s, &record, &V2::new(4.2, -3.8)).unwrap();
        assert_eq!(f.termination, Termination::NotPhysical, "{f:?}");
        assert!(!f.converged());
    }

    #[test]
    fn an_empty_record_is_refused_by_name() {
        let s = Scenario::paper(Case::ParabolicConstant);
        let mut record = simulate_record(&s, &Sampled::gnss_imu(6), Measured::ALL, 1.0).unwrap();
        record.t.clear();
        record.z.clear();
        let e = fit(&s, &record, &V2::new(-4.7, -4.3)).unwrap_err();
        assert_eq!(e, drifter::identify::IdentifyError::EmptyRecord);
    }
}

/// The model's integration step follows the record's noise: 10 ms wherever the paper's noise
/// hides its error, shorter for a record a thousand times quieter, whose 10-ms error would be
/// seen (the estimate's `eᵀP⁻¹e` grew from 2 to 7.5 in parabolic-sinusoidal before).
#[test]
fn the_integration_step_is_as_fine_as_the_noise_needs() {
    use drifter::identify::sensitivity::{FIXED_STEP_S, STEP_ERROR_CHI2};
    for case in Case::ALL {
        let s = Scenario::paper(case);
        let record = simulate_record(&s, &Sampled::gnss_imu(3), Measured::ALL, 30.0).unwrap();
        assert_eq!(record.integration_step(&s), FIXED_STEP_S, "{case:?} at the default noise");
    }
    let s = Scenario::paper(Case::ParabolicSinusoidal);
    let quiet = simulate_record(&s, &Sampled::gnss_imu(3).scaled(1e-3), Measured::ALL, 30.0);
    let quiet = quiet.unwrap();
    let step = quiet.integration_step(&s);
    assert!(step < FIXED_STEP_S / 2.0, "step {step} s at 0.001 x noise");
    // Its output is within the stated error of one at a quarter of the step.
    let at = |h: f64| {
        let plant = drifter::identify::DrifterPlant::new(&s).unwrap();
        let x0 = plant.initial_state();
        drifter::identify::sensitivity::states_at_fixed_step(&plant, &x0, &quiet.t, h).unwrap()
    };
    let rows = quiet.measured.rows(&quiet.noise);
    let (coarse, fine) = (at(step), at(step / 4.0));
    let error: f64 = coarse
        .iter()
        .zip(&fine)
        .flat_map(|(a, b)| rows.iter().map(move |&(r, sigma)| ((a[r] - b[r]) / sigma).powi(2)))
        .sum();
    assert!(error <= 2.0 * STEP_ERROR_CHI2, "whitened error² {error} at {step} s");
}

/// At a thousandth of the paper's noise the fit's mean `eᵀP⁻¹e` over seeded records is near its
/// expected 2 (16 seeds: its standard error is 0.5), which the 10-ms model's bias broke.
#[test]
fn a_quiet_records_fit_is_not_biased_by_the_integration() {
    let s = Scenario::paper(Case::ParabolicSinusoidal);
    let star = s.theta_star();
    let seeds = 16;
    let nees: f64 = (0..seeds)
        .map(|k| {
            let noise = Sampled::gnss_imu(9100 + k).scaled(1e-3);
            let record = simulate_record(&s, &noise, Measured::ALL, 30.0).unwrap();
            let f = fit(&s, &record, &star).unwrap();
            let e = f.theta - star;
            (e.transpose() * f.covariance.unwrap().try_inverse().unwrap() * e)[0]
        })
        .sum::<f64>()
        / seeds as f64;
    assert!(nees < 3.5, "mean eᵀP⁻¹e {nees} over {seeds} records");
}
