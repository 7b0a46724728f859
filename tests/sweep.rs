//! The two sweep engines give one result.

use drifter::estimator::Estimator;
use drifter::model::V2;
use drifter::scenario::{Case, Scenario};
use drifter::simulate::{convergence_time, integrated_dim, simulate_from, Outcome, SIGNALS_DIM};
use drifter::sweep::{
    basis_for, superposition_basis, superposition_basis_joint, sweep, sweep_on_basis, Engine, Grid,
    SweepError,
};
use nalgebra::Matrix2;

/// Agreement demanded between engines, s.
const AGREEMENT_S: f64 = 1e-3;
/// Random grid points per case for the agreement test.
const AGREEMENT_POINTS: usize = 200;

/// SplitMix64: a tiny seeded generator, so the chosen points are the same on every run.
struct SplitMix(u64);
impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

fn class(o: &Outcome) -> &'static str {
    match o {
        Outcome::Converged { .. } => "converged",
        Outcome::NotConverged { .. } => "not converged",
        Outcome::Failed { .. } => "failed",
    }
}

#[test]
fn superposition_and_literal_engines_agree_on_random_grid_points() {
    let grid = Grid::paper(101);
    let mut rng = SplitMix(20_261_213);
    for case in Case::ALL {
        let s = Scenario::paper(case);
        let basis = superposition_basis(&s).unwrap();
        let target = s.theta_star();
        let (mut worst, mut converged) = (0.0f64, 0);
        for _ in 0..AGREEMENT_POINTS {
            let k = (rng.next() % grid.len() as u64) as usize;
            let theta0 = grid.point(k).2;
            let lit = convergence_time(&s, &theta0).unwrap().0;
            let sup = basis.outcome(&theta0, &target, &s.convergence);
            assert_eq!(
                class(&lit),
                class(&sup),
                "{case} at {theta0:?}: literal {lit}, superposition {sup}"
            );
            if let (Some(a), Some(b)) = (lit.time_s(), sup.time_s()) {
                worst = worst.max((a - b).abs());
                converged += 1;
                assert!((a - b).abs() <= AGREEMENT_S, "{case} at {theta0:?}: {a} vs {b}");
            }
        }
        eprintln!(
            "{case}: {converged}/{AGREEMENT_POINTS} converged, largest difference {worst:.2e} s"
        );
    }
}

#[test]
fn superposed_estimate_equals_the_simulated_one_at_every_sample() {
    let s = Scenario::paper(Case::ParabolicSinusoidal);
    let theta0 = V2::new(-3.9, -4.1);
    let traj = simulate_from(&s, &theta0).unwrap();
    for (engine, basis) in [
        ("joint", superposition_basis_joint(&s).unwrap()),
        ("split", superposition_basis(&s).unwrap()),
    ] {
        // The split basis is recorded more coarsely than the trajectory: compare at its samples.
        let every = ((basis.samples[1].t - basis.samples[0].t) / s.integrator.output_interval_s)
            .round() as usize;
        assert_eq!((traj.samples.len() - 1) / every + 1, basis.samples.len(), "{engine}");
        let worst = traj
            .samples
            .iter()
            .step_by(every)
            .zip(&basis.samples)
            .map(|(x, b)| {
                assert!((x.t - b.t).abs() < 1e-9, "{engine}: sample at {} against {}", b.t, x.t);
                (x.theta - b.at(&theta0).0).norm()
            })
            .fold(0.0, f64::max);
        // The integrations have different state vectors, hence differently averaged error norms
        // and step sequences; 2e-7 is about 10⁻⁷ relative to ‖Θ‖.
        assert!(worst < 2e-7, "{engine}: largest |Θ − (MΘ0 + c)| = {worst}");
    }
}

/// The split integration (explicit driver, collocated affine block, 5-ms recording) locates
/// every entry and settling time of the paper's four maps within a microsecond of a joint integration at a
/// hundredth of the tolerances, and changes no point between converged and not: the rule under
/// which a numerical refinement may replace the joint integration.
#[test]
fn split_basis_locates_entries_within_a_microsecond() {
    let grid = Grid::paper(51);
    for case in Case::ALL {
        let s = Scenario::paper(case);
        let mut fine = s.clone();
        fine.integrator.rtol *= 1e-2;
        fine.integrator.atol *= 1e-2;
        let fine_basis = superposition_basis_joint(&fine).unwrap();
        let reference = sweep_on_basis(&s, &grid, &fine_basis, &|_| {});
        let split = superposition_basis(&s).unwrap();
        assert!(split.stats.accepted_steps < 300, "{case}: {} steps", split.stats.accepted_steps);
        let map = sweep_on_basis(&s, &grid, &split, &|_| {});
        let mut worst: f64 = 0.0;
        for (a, b) in reference.points.iter().zip(&map.points) {
            match (a.outcome.time_s(), b.outcome.time_s()) {
                (Some(x), Some(y)) => worst = worst.max((x - y).abs()),
                (None, None) => {}
                _ => {
                    panic!("{case}: {:?} changed from {:?} to {:?}", a.theta0, a.outcome, b.outcome)
                }
            }
        }
        assert!(worst < 1e-6, "{case}: largest change of an entry time {worst:.2e} s");
        // Settling into a band of 0.1 ("enter and stay", the studies' metric) likewise, except
        // from a start on the band's edge (a Pythagorean offset of the grid, ‖Θ0 − Θ*‖ = 0.1 to
        // rounding): the estimate barely moves in its first milliseconds, so it lingers within
        // rounding of the edge and its settling time is set by where the samples fall, not by
        // the integration; the joint integration sampled every 0.5 ms instead of 1 ms moves
        // those by up to 2e-3 s.
        let target = s.theta_star();
        let mut settling: f64 = 0.0;
        for k in 0..grid.len() {
            let theta0 = grid.point(k).2;
            if ((theta0 - target).norm() - 0.1).abs() < 1e-9 {
                continue;
            }
            match (
                fine_basis.settling_time(&theta0, &target, 0.1),
                split.settling_time(&theta0, &target, 0.1),
            ) {
                (Some(x), Some(y)) => settling = settling.max((x - y).abs()),
                (None, None) => {}
                (a, b) => panic!("{case}: settling at {theta0:?} changed from {a:?} to {b:?}"),
            }
        }
        assert!(settling < 1e-6, "{case}: largest change of a settling time {settling:.2e} s");
        eprintln!("{case}: largest change of an entry time {worst:.2e} s, of a settling time {settling:.2e} s");
    }
}

#[test]
fn bisection_and_block_skipping_never_change_an_outcome() {
    let grid = Grid::paper(41);
    for case in Case::ALL {
        let s = Scenario::paper(case);
        let bisect = superposition_basis(&s).unwrap();
        assert!(bisect.monotone, "{case}: the paper's Γ = γI basis should be monotone");
        let mut scan = bisect.clone();
        scan.monotone = false;
        let target = s.theta_star();
        for k in 0..grid.len() {
            let theta0 = grid.point(k).2;
            let slow = bisect.outcome_exhaustive(&theta0, &target, &s.convergence);
            assert_eq!(
                bisect.outcome(&theta0, &target, &s.convergence),
                slow,
                "{case} at {theta0:?}"
            );
            assert_eq!(
                scan.outcome(&theta0, &target, &s.convergence),
                slow,
                "{case} at {theta0:?}"
            );
        }
    }
}

#[test]
fn a_moving_start_breaks_homogeneity_and_falls_back_to_scanning() {
    // With ṗ(0) ≠ 0, y carries a filter transient and is not Φᵀ Θ*: no monotonicity claim.
    let mut s = Scenario::paper(Case::ParabolicConstant);
    s.initial.velocity_m_s = [0.0, 0.3];
    assert!(!superposition_basis(&s).unwrap().monotone);
}

#[test]
fn sweeps_are_identical_across_runs_and_thread_counts() {
    let grid = Grid::paper(31);
    let s = Scenario::paper(Case::UniformSinusoidal);
    let run = |threads: usize, engine: Engine| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let sw = pool.install(|| sweep(&s, &grid, engine, &|_| {}).unwrap());
        format!("{:?}", sw.points)
    };
    let one = run(1, Engine::Superposition);
    assert_eq!(one, run(2, Engine::Superposition));
    assert_eq!(one, run(2, Engine::Superposition));
    let small = Grid::paper(7);
    let lit = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        format!(
            "{:?}",
            pool.install(|| sweep(&s, &small, Engine::Literal, &|_| {}).unwrap().points)
        )
    };
    assert_eq!(lit(1), lit(2));
}

#[test]
fn mean_convergence_time_is_converged_in_tolerance_and_sampling() {
    // Tightening rtol/atol and the sampling interval 10× moves each case's mean by < 5 ms.
    let grid = Grid::paper(41);
    for case in Case::ALL {
        let s = Scenario::paper(case);
        let mut fine = s.clone();
        fine.integrator.rtol /= 10.0;
        fine.integrator.atol /= 10.0;
        fine.integrator.output_interval_s /= 10.0;
        let a = sweep(&s, &grid, Engine::Superposition, &|_| {}).unwrap().summary();
        let b = sweep(&fine, &grid, Engine::Superposition, &|_| {}).unwrap().summary();
        assert_eq!(a.converged, b.converged, "{case}");
        if let (Some(ma), Some(mb)) = (a.mean_s, b.mean_s) {
            assert!((ma - mb).abs() < 0.005, "{case}: mean {ma} vs {mb}");
        }
    }
}

/// A law with a dead zone: Θ̇ = 0 while ‖ε‖ < 0.1, not affine in Θ0. Its "homogeneous rate"
/// is the whole law (with y = 0), which is exactly what makes it unfit for superposition.
#[derive(Debug, Clone, Copy)]
struct DeadZone;
impl Estimator for DeadZone {
    const SIGNAL_DIM: usize = 0;
    const AFFINE_DIM: usize = 2;
    fn name(&self) -> &'static str {
        "dead-zone"
    }
    fn initial_affine(&self, theta0: &V2, z: &mut [f64]) {
        z.copy_from_slice(theta0.as_slice());
    }
    fn estimate(&self, _s: &[f64], z: &[f64]) -> V2 {
        V2::new(z[0], z[1])
    }
    fn homogeneous_rate(&self, phi: &Matrix2<f64>, _s: &[f64], z: &[f64], dz: &mut [f64]) {
        let eps = phi.transpose() * V2::new(z[0], z[1]);
        let rate = if eps.norm() < 0.1 { V2::zeros() } else { -phi * eps };
        dz.copy_from_slice(rate.as_slice());
    }
    fn forcing(&self, _phi: &Matrix2<f64>, _y: &V2, _s: &[f64], _dz: &mut [f64]) {}
    fn is_affine_in_initial_estimate(&self) -> bool {
        false
    }
}

#[test]
fn superposition_refuses_an_estimator_that_is_not_affine() {
    let s = Scenario::paper(Case::ParabolicConstant);
    let err =
        basis_for::<_, { integrated_dim(SIGNALS_DIM + 3 * DeadZone::AFFINE_DIM) }>(&s, &DeadZone)
            .unwrap_err();
    assert_eq!(err, SweepError::NotAffine("dead-zone"));
    assert!(err.to_string().contains("literal engine"));
}

/// `Ṁ`, `ċ` of a basis (which bound its blocks and shape every Hermite crossing) are the time
/// derivatives of its samples `M`, `c`: they are the law's own rates at the recorded state, which
/// a central difference of the samples must match.
#[test]
fn basis_rates_are_the_derivative_of_its_samples_for_every_affine_law() {
    let mut checked = 0;
    for law in drifter::scenario::EstimatorConfig::all_defaults() {
        let mut s = Scenario::paper(Case::ParabolicSinusoidal);
        s.estimator = law;
        let basis = match superposition_basis(&s) {
            Ok(b) => b,
            Err(SweepError::NotAffine(_)) => continue,
            Err(e) => panic!("{}: {e}", law.name()),
        };
        let b = &basis.samples;
        for k in (1..b.len() - 1).step_by(1499) {
            let dt = b[k + 1].t - b[k - 1].t;
            let (dm, dc) = ((b[k + 1].m - b[k - 1].m) / dt, (b[k + 1].c - b[k - 1].c) / dt);
            let (m_rate, c_rate) = (b[k].m_rate, b[k].c_rate);
            // The difference's own error is O(dt²); concurrent learning's stack updates make the
            // largest miss (1.7e-5 of the scale); every other law's is below 1e-5.
            let scale = 1.0 + m_rate.norm() + c_rate.norm();
            let miss = (dm - m_rate).norm() + (dc - c_rate).norm();
            assert!(miss < 1e-3 * scale, "{} at t = {}: miss {miss:.3e}", law.name(), b[k].t);
        }
        checked += 1;
    }
    assert!(checked >= 5, "only {checked} affine laws checked");
}

/// `Basis::sample_at` is the last sample at or before a time: a sample's own time finds that
/// sample (even off by rounding), a time between two finds the earlier, and times outside the
/// record clamp to its ends; the studies read estimates at report times through it.
#[test]
fn sample_at_finds_the_last_sample_at_or_before_a_time() {
    let basis = superposition_basis(&Scenario::paper(Case::UniformConstant)).unwrap();
    let s = &basis.samples;
    for k in 0..s.len() {
        assert_eq!(basis.sample_at(s[k].t).t, s[k].t, "own time of sample {k}");
        assert_eq!(basis.sample_at(s[k].t - 1e-12).t, s[k].t, "sample {k} off by rounding");
        if k + 1 < s.len() {
            let mid = 0.5 * (s[k].t + s[k + 1].t);
            assert_eq!(basis.sample_at(mid).t, s[k].t, "between samples {k} and {}", k + 1);
        }
    }
    assert_eq!(basis.sample_at(-1.0).t, s[0].t);
    assert_eq!(basis.sample_at(1e6).t, s[s.len() - 1].t);
}

/// Under the paper's sampled measurement (GNSS/IMU at 10 Hz: the filters move by impulses at
/// the sample instants, which fall on the split's 5-ms steps) the basis for reading `Θ(t)`
/// follows a joint integration at a hundredth of the tolerances, for every law at the estimation
/// tolerances of the identifiability and design studies: from the grid corner, at every second,
/// within 1e-5 of the initial error. The laws the split does not take (jumps, a clip) are
/// joint integrations, and the maps' basis keeps the joint integration under this measurement,
/// sampled at the output interval.
#[test]
fn split_basis_under_a_sampled_measurement_reads_as_a_fine_joint_integration() {
    use drifter::estimator::EstimatorConfig;
    use drifter::measurement::{Measurement, Sampled};
    use drifter::sweep::superposition_basis_for_reading;
    let mut split_laws = 0;
    for (k, case) in Case::ALL.into_iter().enumerate() {
        for law in EstimatorConfig::all_defaults() {
            let mut s = Scenario::paper(case);
            s.estimator = law;
            s.measurement = Measurement::Sampled(Sampled::gnss_imu(4100 + k as u64));
            (s.integrator.rtol, s.integrator.atol) = drifter::identify::ESTIMATION_TOLERANCES;
            let basis = superposition_basis_for_reading(&s).unwrap();
            let mut fine = s.clone();
            fine.integrator.rtol *= 1e-2;
            fine.integrator.atol *= 1e-2;
            let reference = superposition_basis_joint(&fine).unwrap();
            let spacing = |b: &drifter::sweep::Basis| b.samples[1].t - b.samples[0].t;
            let split = spacing(&basis) > 2.0 * s.integrator.output_interval_s;
            split_laws += usize::from(split);
            if !split {
                continue;
            }
            let maps = superposition_basis(&s).unwrap();
            assert!((spacing(&maps) - s.integrator.output_interval_s).abs() < 1e-12, "maps' basis");
            let (start, star) = (s.initial_estimate(), s.theta_star());
            let scale = (start - star).norm();
            let mut worst: f64 = 0.0;
            for t in 1..=30 {
                let at = |b: &drifter::sweep::Basis| b.sample_at(t as f64).at(&start).0;
                worst = worst.max((at(&basis) - at(&reference)).norm() / scale);
            }
            eprintln!("{case} {}: Θ(t) within {worst:.2e} of the initial error", law.name());
            assert!(worst < 1e-5, "{case} {}: Θ(t) off by {worst:.2e}", law.name());
        }
    }
    // Six of the eight laws in each case: all but concurrent learning and finite-time DREM.
    assert_eq!(split_laws, 24, "laws integrated by the split");
}
