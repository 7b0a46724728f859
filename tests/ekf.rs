//! The extended Kalman filter of `src/identify/ekf.rs` on `(p, ṗ, θ, ω, Θ)`, with its one tuning rule.

use drifter::identify::ekf::{run, EkfTuning};
use drifter::identify::simulate_record;
use drifter::identify::{fisher, sqrt_trace_crlb, Measured};
use drifter::measurement::Sampled;
use drifter::plane::V2;
use drifter::scenario::{Case, Scenario};

/// Seeds of each Monte Carlo.
const SEEDS: u64 = 20;

/// RMS error at 30 s over [`SEEDS`] records, as a multiple of `√tr CRLB(30 s)`.
fn efficiency(s: &Scenario, start: &V2) -> f64 {
    let star = s.theta_star();
    let mut sq = 0.0;
    for seed in 0..SEEDS {
        let record = simulate_record(s, &Sampled::gnss_imu(seed), Measured::ALL, 30.0).unwrap();
        let track = run(s, &record, start, EkfTuning::rule(s)).unwrap();
        assert_eq!(track.t.len(), record.t.len());
        sq += (track.theta.last().unwrap() - star).norm_squared();
    }
    let rms = (sq / SEEDS as f64).sqrt();
    let f = fisher(s, &Sampled::gnss_imu(0), Measured::ALL, 30.0).unwrap();
    rms / sqrt_trace_crlb(f.information.last().unwrap()).unwrap()
}

/// Started at the truth the filter's linearisation is exact to first order, so its error must
/// be that of an efficient estimator (about 1× the bound; 1.5× allows for 20 seeds).
#[test]
fn ekf_started_at_the_truth_is_within_one_and_a_half_times_the_bound() {
    let s = Scenario::paper(Case::UniformSinusoidal);
    let e = efficiency(&s, &s.theta_star());
    eprintln!("EKF from Θ*: efficiency {e:.2} over {SEEDS} seeds");
    assert!(e <= 1.5, "efficiency {e}");
}

/// From the grid corner the early linearisation is poor and the filter keeps some of that
/// bias; it still ends within 3× the bound (about 2× measured), not at the laws' 10²–10³×.
#[test]
fn ekf_started_at_the_grid_corner_ends_within_three_times_the_bound() {
    for case in [Case::ParabolicConstant, Case::UniformSinusoidal] {
        let s = Scenario::paper(case);
        let e = efficiency(&s, &s.initial_estimate());
        eprintln!("{}: EKF from the corner: efficiency {e:.2} over {SEEDS} seeds", case.name());
        assert!(e <= 3.0, "{}: efficiency {e}", case.name());
    }
}
