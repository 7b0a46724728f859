//! The recursive estimators of `src/identify/` (EKF, iterated EKF, UKF, moving-horizon MLE),
//! each taking the record one sample at a time under the one tuning rule of
//! `online::Tuning::rule`.

use drifter::identify::mhe::{Mhe, MIN_WINDOW_SAMPLES};
use drifter::identify::online::{Recursive, Tuning};
use drifter::identify::{fisher, mle, simulate_record, sqrt_trace_crlb, Measured, OnlineKind};
use drifter::measurement::Sampled;
use drifter::plane::V2;
use drifter::scenario::{Case, Scenario};

/// Started at the truth on a record whose noise is a millionth of the default, every estimator
/// must stay at the truth: the record then says Θ = Θ* to within ~10⁻⁸, and an estimator that
/// moves away is biased by its own algebra, not by the data.
#[test]
fn every_recursive_estimator_started_at_the_truth_stays_there_on_a_near_noise_free_record() {
    let s = Scenario::paper(Case::ParabolicSinusoidal);
    let star = s.theta_star();
    let record =
        simulate_record(&s, &Sampled::gnss_imu(3).scaled(1e-6), Measured::ALL, 3.0).unwrap();
    for kind in OnlineKind::ALL {
        let track = kind.run(&s, &record, &star).unwrap();
        assert_eq!(track.t.len(), record.t.len(), "{}", kind.name());
        let err = (track.theta.last().unwrap() - star).norm();
        assert!(err < 1e-5, "{}: |Θ̂ − Θ*| = {err:e}", kind.name());
    }
}

/// On a record shorter than the window, the moving-horizon estimator maximises the whole
/// prefix's likelihood times the rule's prior `N(Θ_0, σ²I)`: it must be the batch MLE moved
/// toward `Θ_0` by the prior's share of the information, `(F + F_0)⁻¹ F_0 (Θ_0 − Θ̂_MLE)` (about
/// a fifth of the bound at 6 s), to within a twentieth of the bound.
#[test]
fn mhe_on_a_record_shorter_than_its_window_is_the_batch_mle_with_its_prior() {
    let s = Scenario::paper(Case::UniformSinusoidal);
    let record = simulate_record(&s, &Sampled::gnss_imu(11), Measured::ALL, 6.0).unwrap();
    let theta0 = s.initial_estimate();
    let track = OnlineKind::Mhe.run(&s, &record, &theta0).unwrap();
    let fit = mle::fit(&s, &record, &s.theta_star()).unwrap();
    let info = fit.covariance.unwrap().try_inverse().unwrap();
    let prior = nalgebra::Matrix2::identity() / Tuning::rule(&s).theta_sigma.powi(2);
    let map = fit.theta + (info + prior).try_inverse().unwrap() * prior * (theta0 - fit.theta);
    let bound = sqrt_trace_crlb(&info).unwrap();
    let gap = (track.theta.last().unwrap() - map).norm();
    assert!(gap < 0.05 * bound, "MHE − MAP = {gap:e}, bound {bound:e}");
    assert!((map - fit.theta).norm() > 0.05 * bound, "the prior's pull is visible at 6 s");
}

/// The window is the only memory that grows with the record: over 60 s at 10 Hz it holds at
/// most the hold and one cadence of samples, and one window and one cadence after the hold,
/// not the 600 taken.
#[test]
fn mhe_memory_is_bounded_by_its_window() {
    let s = Scenario::paper(Case::ParabolicConstant);
    let record = simulate_record(&s, &Sampled::gnss_imu(5), Measured::ALL, 60.0).unwrap();
    let mut m =
        Mhe::new(&s, record.measured, &record.noise, &s.initial_estimate(), Tuning::rule(&s))
            .unwrap();
    let (mut most, mut after) = (0, 0);
    for (t, z) in record.t.iter().zip(&record.z) {
        m.update(*t, z).unwrap();
        most = most.max(m.window_len());
        if *t > m.hold_s + m.cadence_s {
            after = after.max(m.window_len());
        }
    }
    let per_window = (m.window_s * 10.0).max(MIN_WINDOW_SAMPLES as f64) + m.cadence_s * 10.0;
    assert!(after as f64 <= per_window + 1.0, "window held {after} samples after the hold");
    assert!(most as f64 <= (m.hold_s + m.cadence_s) * 10.0 + 1.0, "window held {most} samples");
    assert!(most < record.t.len() / 2);
}

/// RMS error over 12 seeds at 10 s from the grid corner, as a multiple of `√tr CRLB(10 s)`:
/// the moving-horizon estimator must be near the bound (1.6 allows for 12 seeds), and the
/// check can fail: the EKF, whose early linearisation bias it removes, is not required to be.
#[test]
fn mhe_from_the_grid_corner_is_near_the_bound_at_ten_seconds() {
    let s = Scenario::paper(Case::ParabolicSinusoidal);
    let star = s.theta_star();
    let seeds = 12;
    let mut sq = 0.0;
    for k in 0..seeds {
        let record = simulate_record(&s, &Sampled::gnss_imu(700 + k), Measured::ALL, 10.0).unwrap();
        let track = OnlineKind::Mhe.run(&s, &record, &s.initial_estimate()).unwrap();
        sq += (track.theta.last().unwrap() - star).norm_squared();
    }
    let f = fisher(&s, &Sampled::gnss_imu(0), Measured::ALL, 10.0).unwrap();
    let e = (sq / seeds as f64).sqrt() / sqrt_trace_crlb(f.information.last().unwrap()).unwrap();
    eprintln!("MHE efficiency at 10 s over {seeds} seeds: {e:.2}");
    assert!(e <= 1.6, "efficiency {e}");
}

/// A bad record is refused by every estimator before it runs.
#[test]
fn recursive_estimators_refuse_a_record_with_nothing_measured() {
    let s = Scenario::paper(Case::ParabolicConstant);
    let none = Measured { position: false, velocity: false, heading: false, turn_rate: false };
    for kind in OnlineKind::ALL {
        assert!(kind.start(&s, none, &Sampled::gnss_imu(0), &V2::new(-4.0, -4.0)).is_err());
        assert_eq!(OnlineKind::parse(kind.name()), Some(kind));
    }
}

/// A prior wide against a small rudder puts some of the UKF's sigma points at `β ≥ 0`, a rudder
/// of no area, which the plant cannot integrate: the filter must move them onto the physical
/// set and go on, not give up at the first sample (it did, on a held-out drifter whose nominal
/// `β_2` was −1.5 1/m under a prior of σ ≈ 0.9).
#[test]
fn the_ukf_keeps_its_sigma_points_physical_under_a_wide_prior() {
    let s = Scenario::paper(Case::ParabolicConstant);
    let star = s.theta_star();
    // β_2 = −1 with the paper's σ = 0.5: the sigma points reach β_2 ≈ −1 + √8 · 0.5 > 0.
    let start = V2::new(star.x, -1.0);
    let record = simulate_record(&s, &Sampled::gnss_imu(11), Measured::ALL, 10.0).unwrap();
    let track = OnlineKind::Ukf.run(&s, &record, &start).unwrap();
    assert_eq!(track.t.len(), record.t.len());
    let end = track.theta.last().unwrap();
    assert!(end.iter().all(|b| b.is_finite() && *b < 0.0), "Θ̂ = {end:?}");
}

/// `Track::index_at` is the last update at or before a time (`None` before the first): the
/// online study and the identifiability study read a recursive estimate at their report times
/// through it, so an off-by-one there would shift every row by a sample.
#[test]
fn track_index_at_is_the_last_update_at_or_before_a_time() {
    let track = drifter::identify::online::Track {
        t: vec![0.1, 0.2, 0.30000000000000004],
        theta: vec![V2::zeros(); 3],
        covariance: vec![nalgebra::Matrix2::zeros(); 3],
    };
    assert_eq!(track.index_at(0.05), None);
    assert_eq!(track.index_at(0.1), Some(0));
    assert_eq!(track.index_at(0.15), Some(0));
    assert_eq!(track.index_at(0.3), Some(2), "a report time a rounding below its sample");
    assert_eq!(track.index_at(5.0), Some(2));
}

/// The first-order carry of the moving-horizon solves (evaluations near the last integration
/// point reuse it) must not move the estimate: at every update of one record per case (30 s,
/// default noise) and of twelve records of a GNSS receiver alone (1 Hz, 60 s,
/// parabolic-constant, where the response to `Θ` bends most over the record) the carried `Θ̂` is
/// within a tenth of a standard deviation of the one that integrates every evaluation (in that
/// one's covariance; such a shift adds at most 1 % to the mean squared error), while integrating
/// at most half as many samples in each group. With ten times the default relative radius the
/// receiver-alone records move by more, so the check can fail.
#[test]
fn mhe_carry_moves_the_estimate_by_a_small_part_of_its_deviation_for_less_work() {
    let gnss = Sampled { rate_hz: 1.0, ..Sampled::gnss_imu(0) };
    let position = Measured { position: true, velocity: false, heading: false, turn_rate: false };
    /// Records of one case: noise, what is measured, length (s).
    type Records = Vec<(Sampled, Measured, f64)>;
    let mut groups: Vec<(Case, Records)> = Case::ALL
        .into_iter()
        .enumerate()
        .map(|(k, case)| (case, vec![(Sampled::gnss_imu(9100 + k as u64), Measured::ALL, 30.0)]))
        .collect();
    groups.push((
        Case::ParabolicConstant,
        (0..12).map(|k| (Sampled { seed: 9200 + k, ..gnss }, position, 60.0)).collect(),
    ));
    for (case, records) in groups {
        let s = Scenario::paper(case);
        let (mut worst, mut work, mut full): (f64, usize, usize) = (0.0, 0, 0);
        for (noise, measured, length) in records {
            let record = simulate_record(&s, &noise, measured, length).unwrap();
            let start = |sigmas: f64| {
                let theta0 = s.initial_estimate();
                let mut m = Mhe::new(&s, record.measured, &record.noise, &theta0, Tuning::rule(&s))
                    .unwrap();
                m.carry_sigmas = sigmas;
                m
            };
            let (mut carried, mut exact) = (start(Mhe::DEFAULT_CARRY_SIGMAS), start(0.0));
            for (t, z) in record.t.iter().zip(&record.z) {
                let a = carried.update(*t, z).unwrap();
                let b = exact.update(*t, z).unwrap();
                let d = a.theta - b.theta;
                let q = (d.transpose() * b.covariance.try_inverse().unwrap() * d)[0];
                worst = worst.max(q.sqrt());
            }
            work += carried.integrated_samples();
            full += exact.integrated_samples();
        }
        eprintln!("{case}: largest move {worst:.2e} sd, {work} samples integrated against {full}");
        assert!(worst < 0.1, "{case}: the carry moved Θ̂ by {worst:.3} standard deviations");
        assert!(2 * work <= full, "{case}: {work} samples integrated against {full}");
    }
}
