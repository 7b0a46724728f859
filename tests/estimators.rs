//! The adaptation laws beyond the paper's: their structure, their guarantees, and the two sweep
//! engines' agreement on each of them, noise-free and with a sampled noisy measurement.

mod common;

use drifter::estimator::{
    ConcurrentLearning, Drem, Estimator, FiniteTimeDrem, HighOrderTuner, Kreisselmeier,
    LeastSquares, Longitudinal, NormalizedGradient,
};
use drifter::measurement::{Measurement, Sampled};
use drifter::model::V2;
use drifter::scenario::{Case, EstimatorConfig, Scenario};
use drifter::simulate::{convergence_time, simulate_from, Outcome};
use drifter::sweep::{superposition_basis, superposition_basis_joint, Grid};
use nalgebra::Matrix2;
use proptest::prelude::*;

use common::{arb_v2, config};

/// Agreement demanded between engines, s (as for the paper's law).
const AGREEMENT_S: f64 = 1e-3;

fn class(o: &Outcome) -> &'static str {
    match o {
        Outcome::Converged { .. } => "converged",
        Outcome::NotConverged { .. } => "not converged",
        Outcome::Failed { .. } => "failed",
    }
}

fn scenario(case: Case, law: EstimatorConfig) -> Scenario {
    let mut s = Scenario::paper(case);
    s.estimator = law;
    s
}

/// Literal against superposition on `points` grid points spread over the 101² grid.
fn engines_agree(s: &Scenario, points: usize) {
    let grid = Grid::paper(101);
    let basis = superposition_basis(s).unwrap();
    let target = s.theta_star();
    for q in 0..points {
        // A fixed, well-spread set: a coprime stride through the grid.
        let k = (q * 3_643 + 1_234) % grid.len();
        let theta0 = grid.point(k).2;
        let lit = convergence_time(s, &theta0).unwrap().0;
        let sup = basis.outcome(&theta0, &target, &s.convergence);
        let name = s.estimator.name();
        assert_eq!(class(&lit), class(&sup), "{name} {} at {theta0:?}: {lit} vs {sup}", s.name);
        if let (Some(a), Some(b)) = (lit.time_s(), sup.time_s()) {
            assert!((a - b).abs() <= AGREEMENT_S, "{name} {} at {theta0:?}: {a} vs {b}", s.name);
        }
    }
}

#[test]
fn every_law_gives_the_same_outcomes_in_both_engines_in_every_case() {
    for law in EstimatorConfig::all_defaults() {
        for case in Case::ALL {
            engines_agree(&scenario(case, law), 6);
        }
    }
}

#[test]
fn every_law_gives_the_same_outcomes_in_both_engines_under_measurement_noise() {
    // Noise at a tenth of the default level, where some laws still converge and others do not.
    for law in EstimatorConfig::all_defaults() {
        let mut s = scenario(Case::ParabolicSinusoidal, law);
        s.measurement = Measurement::Sampled(Sampled::gnss_imu(3).scaled(0.1));
        engines_agree(&s, 4);
    }
}

#[test]
fn the_same_noise_seed_gives_the_same_run_and_another_seed_another() {
    let mut s = Scenario::paper(Case::UniformSinusoidal);
    let theta0 = s.initial_estimate();
    s.measurement = Measurement::Sampled(Sampled::gnss_imu(11));
    let a = simulate_from(&s, &theta0).unwrap();
    let b = simulate_from(&s, &theta0).unwrap();
    assert_eq!(a.samples.last().unwrap().theta, b.samples.last().unwrap().theta);
    s.measurement = Measurement::Sampled(Sampled::gnss_imu(12));
    let c = simulate_from(&s, &theta0).unwrap();
    assert_ne!(a.samples.last().unwrap().theta, c.samples.last().unwrap().theta);
}

#[test]
fn noise_free_sampling_approaches_the_exact_measurement_as_the_rate_grows() {
    // Sampling without noise only discretises the filters' inputs, so the estimate must follow
    // the exact one ever closer as the period shrinks: at least in proportion to it.
    let s = Scenario::paper(Case::ParabolicSinusoidal);
    let theta0 = s.initial_estimate();
    let exact = simulate_from(&s, &theta0).unwrap();
    let deviation = |rate_hz: f64| {
        let mut t = s.clone();
        t.measurement =
            Measurement::Sampled(Sampled { rate_hz, ..Sampled::gnss_imu(0).scaled(0.0) });
        let run = simulate_from(&t, &theta0).unwrap();
        run.samples
            .iter()
            .zip(&exact.samples)
            .map(|(a, b)| (a.theta - b.theta).norm())
            .fold(0.0, f64::max)
    };
    let (d10, d100) = (deviation(10.0), deviation(100.0));
    eprintln!("largest |Θ_sampled − Θ_exact|: 10 Hz {d10:.3e}, 100 Hz {d100:.3e}");
    assert!(d100 < d10 / 10.0, "10 Hz: {d10:.3e}, 100 Hz: {d100:.3e}");
}

#[test]
fn least_squares_without_forgetting_matches_its_closed_form() {
    // β = 0: M(t) = [I + P0 ∫ Φ Φᵀ / k² dt]⁻¹ (least_squares module documentation). The
    // integral is taken from the recorded Φ by the trapezoidal rule.
    let law = LeastSquares { forgetting_1_s: 0.0, ..LeastSquares::defaults() };
    let s = scenario(Case::ParabolicConstant, EstimatorConfig::LeastSquares(law));
    let basis = superposition_basis(&s).unwrap();
    let traj = simulate_from(&s, &s.initial_estimate()).unwrap();
    let info = |phi: &Matrix2<f64>| phi * phi.transpose() / (1.0 + phi.norm_squared());
    let mut integral = Matrix2::zeros();
    let mut worst = 0.0f64;
    for (k, pair) in traj.samples.windows(2).enumerate() {
        integral += (info(&pair[0].phi) + info(&pair[1].phi)) * (0.5 * (pair[1].t - pair[0].t));
        if (k + 1) % 1000 == 0 {
            let closed = (Matrix2::identity() + integral * law.initial_gain).try_inverse().unwrap();
            // The basis may be recorded more coarsely than the trajectory: its sample at that time.
            let t = pair[1].t;
            let b = basis.sample_at(t);
            assert!((b.t - t).abs() < 1e-9, "no basis sample at {t} s");
            worst = worst.max((closed - b.m).norm());
        }
    }
    assert!(worst < 1e-4, "largest ‖M − closed form‖_F = {worst:.3e}");
}

#[test]
fn drem_shrinks_every_direction_of_the_error_alike() {
    // M(t) = w(t) I (drem module documentation).
    let s = scenario(Case::UniformConstant, EstimatorConfig::Drem(Drem::defaults()));
    let basis = superposition_basis(&s).unwrap();
    for b in basis.samples.iter().step_by(500) {
        let w = b.m[(0, 0)];
        assert!((b.m - Matrix2::identity() * w).norm() < 1e-9, "t = {}: M = {}", b.t, b.m);
        assert!((-1e-12..=1.0 + 1e-12).contains(&w), "t = {}: w = {w}", b.t);
    }
}

#[test]
fn finite_time_drem_is_exact_once_its_gate_opens() {
    let law = FiniteTimeDrem::defaults();
    let s = scenario(Case::ParabolicConstant, EstimatorConfig::FiniteTimeDrem(law));
    let basis = superposition_basis(&s).unwrap();
    let theta_star = s.theta_star();
    // w is the diagonal of the underlying DREM's M; the gate opens when it falls to the clip.
    let drem = superposition_basis(&scenario(
        Case::ParabolicConstant,
        EstimatorConfig::Drem(Drem {
            forgetting_1_s: law.forgetting_1_s,
            rho: law.rho,
            gamma_1_s: law.gamma_1_s,
        }),
    ))
    .unwrap();
    let open = drem.samples.iter().position(|b| b.m[(0, 0)] <= law.clip).expect("gate opens");
    assert!(open > 0);
    // The two bases may be recorded at different intervals: compare by time, from the first
    // sample after the one where the gate opened.
    let opened = drem.samples[open].t;
    for b in basis.samples.iter().filter(|b| b.t > opened + 1e-9) {
        assert!(b.m.norm() < 1e-6, "t = {}: M_FT = {}", b.t, b.m);
        assert!((b.c - theta_star).norm() < 1e-6, "t = {}: c = {:?}", b.t, b.c);
    }
}

#[test]
fn laws_that_claim_it_never_let_the_euclidean_error_grow() {
    let theta0 = V2::new(-4.7, -3.3);
    for law in EstimatorConfig::all_defaults() {
        let claims = drifter::with_estimator!(&law, e, L, S, e.euclidean_error_is_nonincreasing());
        if !claims {
            continue;
        }
        let s = scenario(Case::ParabolicSinusoidal, law);
        let traj = simulate_from(&s, &theta0).unwrap();
        let err: Vec<f64> =
            traj.samples.iter().map(|x| (x.theta - s.theta_star()).norm()).collect();
        let worst_rise = err.windows(2).map(|w| w[1] - w[0]).fold(f64::MIN, f64::max);
        // Integration error lets y − ΦᵀΘ* (and Y − ΩΘ*) differ from zero by about the
        // tolerance; a real violation would be of the order of the error itself (0.1–1).
        assert!(worst_rise < 1e-6, "{}: error rose by {worst_rise:.3e}", law.name());
    }
}

#[test]
fn concurrent_learning_records_a_stack_that_spans_both_directions() {
    let s = scenario(
        Case::UniformConstant,
        EstimatorConfig::ConcurrentLearning(ConcurrentLearning::defaults()),
    );
    // Rank condition S ≻ 0 shows as exponential decay in every direction: M(30 s) ≈ 0.
    let basis = superposition_basis(&s).unwrap();
    let m = basis.samples.last().unwrap().m;
    assert!(m.norm() < 1e-3, "‖M(30 s)‖ = {:.3e}", m.norm());
}

/// Every law's rates, in the shape of the trait: `(ds, dz)` for signal state `s`, state `z`.
fn rates<E: Estimator>(e: &E, phi: &Matrix2<f64>, y: &V2, s: &[f64], z: &[f64]) -> Vec<f64> {
    let mut ds = vec![0.0; E::SIGNAL_DIM];
    let mut dz = vec![0.0; E::AFFINE_DIM];
    e.derivative(phi, y, s, z, &mut ds, &mut dz);
    dz
}

fn initial_signal<E: Estimator>(e: &E) -> Vec<f64> {
    let mut s = vec![0.0; E::SIGNAL_DIM];
    e.initial_signal(&mut s);
    s
}

prop_compose! {
    fn arb_phi()(a in arb_v2(0.03), b in arb_v2(0.03)) -> Matrix2<f64> {
        Matrix2::from_columns(&[a, b])
    }
}

proptest! {
    #![proptest_config(config())]

    /// With y = ΦᵀΘ* and Θ = ϑ = Θ*, the prediction error is zero, so no law may move.
    #[test]
    fn the_true_parameters_are_an_equilibrium_of_every_gradient_law(
        phi in arb_phi(), theta_star in arb_v2(5.0),
    ) {
        let y = phi.transpose() * theta_star;
        let ts = theta_star.as_slice();
        let z4 = [ts[0], ts[1], ts[0], ts[1]];
        let ng = NormalizedGradient::eq24();
        let ls = LeastSquares::defaults();
        let hot = HighOrderTuner::defaults();
        let lo = Longitudinal::defaults();
        for dz in [
            rates(&ng, &phi, &y, &[], ts),
            rates(&ls, &phi, &y, &initial_signal(&ls), ts),
            rates(&hot, &phi, &y, &[], &z4),
            rates(&lo, &phi, &y, &[], ts),
        ] {
            for v in dz {
                prop_assert!(v.abs() < 1e-6, "rate {v}");
            }
        }
    }

    /// The affine shape of the estimator module: the homogeneous rate is linear in z.
    #[test]
    fn the_homogeneous_rate_of_every_law_is_linear_in_the_affine_state(
        phi in arb_phi(), z1 in arb_v2(5.0), z2 in arb_v2(5.0), a in -2.0..2.0f64,
        omega in arb_v2(1.0e3), big_y in arb_v2(1.0e3),
    ) {
        fn check<E: Estimator>(e: &E, phi: &Matrix2<f64>, s: &[f64], z1: &[f64], z2: &[f64], a: f64)
            -> Result<(), TestCaseError>
        {
            let n = E::AFFINE_DIM;
            let combo: Vec<f64> = z1.iter().zip(z2).map(|(p, q)| a * p + q).collect();
            let (mut h1, mut h2, mut hc) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            e.homogeneous_rate(phi, s, z1, &mut h1);
            e.homogeneous_rate(phi, s, z2, &mut h2);
            e.homogeneous_rate(phi, s, &combo, &mut hc);
            for k in 0..n {
                let want = a * h1[k] + h2[k];
                prop_assert!((hc[k] - want).abs() <= 1e-9 * (1.0 + want.abs()), "{}: {} vs {want}", e.name(), hc[k]);
            }
            Ok(())
        }
        let (z1s, z2s) = (z1.as_slice(), z2.as_slice());
        let z1d = [z1.x, z1.y, z2.y, z1.x];
        let z2d = [z2.y, z2.x, z1.x, z2.x];
        // A symmetric Ω and some Y, as the extension would hold them.
        let ext = [omega.x.abs(), omega.y, omega.y, omega.x.abs() + 1.0, big_y.x, big_y.y, 0.5];
        check(&NormalizedGradient::eq24(), &phi, &[], z1s, z2s, a)?;
        check(&LeastSquares::defaults(), &phi, &[3e5, 1e4, 1e4, 7e5], z1s, z2s, a)?;
        check(&HighOrderTuner::defaults(), &phi, &[], &z1d, &z2d, a)?;
        check(&Drem::defaults(), &phi, &ext[..6], z1s, z2s, a)?;
        check(&FiniteTimeDrem::defaults(), &phi, &ext, &z1d, &z2d, a)?;
        check(&Kreisselmeier::defaults(), &phi, &ext[..6], z1s, z2s, a)?;
        check(&Longitudinal::defaults(), &phi, &[], z1s, z2s, a)?;
    }

    /// The high-order tuner's V = (‖ϑ − Θ*‖² + ‖Θ − ϑ‖²)/γ never grows when y = ΦᵀΘ* and
    /// μ ≥ 2γ/β (high_order_tuner module documentation).
    #[test]
    fn high_order_tuner_lyapunov_function_never_increases(
        phi in arb_phi(), theta_star in arb_v2(5.0), theta in arb_v2(5.0), vartheta in arb_v2(5.0),
    ) {
        let hot = HighOrderTuner::defaults();
        let y = phi.transpose() * theta_star;
        let z = [theta.x, theta.y, vartheta.x, vartheta.y];
        let dz = rates(&hot, &phi, &y, &[], &z);
        let (d_theta, d_vartheta) = (V2::new(dz[0], dz[1]), V2::new(dz[2], dz[3]));
        let v_dot = 2.0 / hot.gamma
            * ((vartheta - theta_star).dot(&d_vartheta) + (theta - vartheta).dot(&(d_theta - d_vartheta)));
        let eps = phi.transpose() * (theta - theta_star);
        let bound = -eps.norm_squared() / hot.n_t(&phi);
        prop_assert!(v_dot <= bound + 1e-9 * (1.0 + bound.abs()), "V̇ = {v_dot}, bound {bound}");
    }
}

/// Both searches of `settling_time` (blocks skipped on a noisy, non-monotone basis; bisection
/// on the exact measurement's monotone one) must find the sample-by-sample answer.
#[test]
fn settling_time_with_block_skipping_or_bisection_equals_the_sample_by_sample_answer() {
    let mut noisy = Scenario::paper(Case::ParabolicConstant);
    noisy.measurement = Measurement::Sampled(Sampled::gnss_imu(5).scaled(0.01));
    for (s, monotone) in [(noisy, false), (Scenario::paper(Case::ParabolicConstant), true)] {
        settling_time_matches_samples(&s, monotone);
    }
}

fn settling_time_matches_samples(s: &Scenario, monotone: bool) {
    let basis = superposition_basis(s).unwrap();
    assert_eq!(basis.monotone, monotone);
    let target = s.theta_star();
    let band = 0.1;
    let grid = Grid::paper(21);
    let (mut settled, mut compared) = (0, 0);
    for k in 0..grid.len() {
        let theta0 = grid.point(k).2;
        let fast = basis.settling_time(&theta0, &target, band);
        // Sample by sample: the last sample outside the band decides.
        let err = |b: &drifter::sweep::BasisSample| (b.at(&theta0).0 - target).norm();
        let last_out = basis.samples.iter().rposition(|b| err(b) >= band);
        match (last_out, fast) {
            (None, Some(t)) => assert_eq!(t, 0.0),
            (Some(j), None) => assert_eq!(j + 1, basis.samples.len()),
            (Some(j), Some(t)) => {
                assert!(
                    t >= basis.samples[j].t && t <= basis.samples[j + 1].t,
                    "{t} vs sample {j}"
                );
                settled += 1;
            }
            (None, None) => panic!("inside everywhere but not settled"),
        }
        compared += 1;
    }
    eprintln!("{settled} of {compared} settled into the band");
    assert!(settled > 0 && settled < compared, "the case must exercise both answers");
}

#[test]
fn the_finite_time_post_processor_gives_a_flat_map_without_noise() {
    let s = Scenario::paper(Case::ParabolicConstant);
    let post = superposition_basis_joint(&s).unwrap().finite_time_post_processed(1e-2);
    let target = s.theta_star();
    let grid = Grid::paper(11);
    let times: Vec<f64> = (0..grid.len())
        .filter_map(|k| post.outcome(&grid.point(k).2, &target, &s.convergence).time_s())
        .collect();
    assert_eq!(times.len(), grid.len(), "every point converges");
    // Points far from Θ* all enter when the gate opens; only those already near Θ* enter earlier.
    let latest = times.iter().copied().fold(0.0, f64::max);
    let at_gate = times.iter().filter(|&&t| (t - latest).abs() < 2e-3).count();
    assert!(at_gate * 10 >= grid.len() * 9, "{at_gate} of {} enter at the gate", grid.len());
}

/// The entry search skips blocks by a rate bound; a post-processed basis jumps where its gate
/// opens, which no rate bounds, so the skipping must still find the sample-by-sample entry there.
#[test]
fn post_processed_entry_with_block_skipping_equals_the_sample_by_sample_entry() {
    let s = Scenario::paper(Case::ParabolicConstant);
    let post = superposition_basis_joint(&s).unwrap().finite_time_post_processed(1e-2);
    let target = s.theta_star();
    let grid = Grid::paper(11);
    let differ: Vec<_> = (0..grid.len())
        .filter_map(|k| {
            let theta0 = grid.point(k).2;
            let fast = post.outcome(&theta0, &target, &s.convergence);
            let slow = post.outcome_exhaustive(&theta0, &target, &s.convergence);
            (fast != slow).then_some((k, fast, slow))
        })
        .collect();
    assert!(
        differ.is_empty(),
        "{} of {} differ, first {:?}",
        differ.len(),
        grid.len(),
        differ.first()
    );
}
