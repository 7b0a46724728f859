//! Forward sensitivities `∂x/∂Θ` against central finite differences of whole simulations, and
//! the Fisher information's basic laws.

use drifter::identify::{fisher, integrate_sensitivities, sqrt_trace_crlb, DrifterPlant, Measured};
use drifter::measurement::Sampled;
use drifter::scenario::{Case, Scenario};

/// Relative agreement the forward sensitivities must reach against finite differences: the
/// difference quotient's own error (integration at rtol 1e-11 over a step of 1e-5 |β|) is
/// about 1e-7.
const SENSITIVITY_TOLERANCE: f64 = 1e-5;

/// The scenario with `β_i` moved by `d` (through the rudder area, eq (7)).
fn with_beta(s: &Scenario, i: usize, d: f64) -> Scenario {
    let mut s = s.clone();
    let p = s.physical;
    s.rudders[i].area_m2 +=
        -2.0 * p.added_mass_kg * d / (p.drag_coefficient * p.water_density_kg_m3);
    s
}

fn states(s: &Scenario, dt: f64, t_end: f64) -> Vec<Vec<f64>> {
    let plant = DrifterPlant::new(s).unwrap();
    integrate_sensitivities(&plant, &plant.initial_state(), dt, t_end, 1e-11, 1e-13)
        .unwrap()
        .into_iter()
        .map(|x| x.x.iter().copied().collect())
        .collect()
}

#[test]
fn sensitivities_match_central_differences_of_whole_simulations() {
    for case in Case::ALL {
        let s = Scenario::paper(case);
        let (dt, t_end) = (0.5, 5.0);
        let plant = DrifterPlant::new(&s).unwrap();
        let sens = integrate_sensitivities(&plant, &plant.initial_state(), dt, t_end, 1e-11, 1e-13)
            .unwrap();
        let star = s.theta_star();
        for (i, beta) in [star.x, star.y].into_iter().enumerate() {
            let d = 1e-5 * beta.abs();
            let (up, down) =
                (states(&with_beta(&s, i, d), dt, t_end), states(&with_beta(&s, i, -d), dt, t_end));
            for (k, sample) in sens.iter().enumerate().skip(1) {
                let fd: Vec<f64> = (0..6).map(|r| (up[k][r] - down[k][r]) / (2.0 * d)).collect();
                let col: Vec<f64> = (0..6).map(|r| sample.s[(r, i)]).collect();
                let norm = col.iter().map(|v| v * v).sum::<f64>().sqrt();
                let err = col.iter().zip(&fd).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
                assert!(
                    err <= SENSITIVITY_TOLERANCE * norm.max(1e-12),
                    "{case}, β{}, t = {}: |S − FD| = {err:e} against |S| = {norm:e}",
                    i + 1,
                    sample.t
                );
            }
        }
    }
}

#[test]
fn information_grows_with_time_and_falls_with_noise() {
    let s = Scenario::paper(Case::ParabolicConstant);
    let noise = Sampled::gnss_imu(0);
    let rec = fisher(&s, &noise, Measured::ALL, 30.0).unwrap();
    // Information only accumulates: every F(t_k) − F(t_{k−1}) is positive semi-definite.
    for w in rec.information.windows(2) {
        let d = w[1] - w[0];
        assert!(
            d[(0, 0)] >= -1e-9 * w[1][(0, 0)]
                && d.determinant() >= -1e-9 * w[1].determinant().abs()
        );
    }
    // Ten times the noise: a hundredth of the information, ten times the bound.
    let louder = fisher(&s, &noise.scaled(10.0), Measured::ALL, 30.0).unwrap();
    let (a, b) = (rec.information.last().unwrap(), louder.information.last().unwrap());
    approx::assert_relative_eq!(*a, *b * 100.0, max_relative = 1e-9);
    let (ba, bb) = (sqrt_trace_crlb(a).unwrap(), sqrt_trace_crlb(b).unwrap());
    approx::assert_relative_eq!(bb, 10.0 * ba, max_relative = 1e-9);
    // Zero noise is refused, not an infinite matrix.
    assert!(fisher(&s, &noise.scaled(0.0), Measured::ALL, 30.0).is_err());
}

/// Not knowing part of the initial state can only lose information about `Θ`: the Schur
/// complement is below the full-knowledge information in the Loewner order, so the bound grows.
#[test]
fn freeing_initial_values_never_lowers_the_bound() {
    use drifter::identify::{fisher_with_nuisance, sqrt_trace_crlb, Nuisance};
    for case in Case::ALL {
        let s = Scenario::paper(case);
        let noise = Sampled::gnss_imu(0);
        let known = fisher_with_nuisance(&s, &noise, Measured::ALL, 10.0, Nuisance::NONE).unwrap();
        let plain = drifter::identify::fisher(&s, &noise, Measured::ALL, 10.0).unwrap();
        approx::assert_relative_eq!(
            known.information.last().unwrap(),
            plain.information.last().unwrap(),
            max_relative = 1e-9
        );
        let free = Nuisance { initial_velocity: true, initial_heading: true, ..Nuisance::NONE };
        let freed = fisher_with_nuisance(&s, &noise, Measured::ALL, 10.0, free).unwrap();
        let (k, f) = (known.information.last().unwrap(), freed.information.last().unwrap());
        let (lo, _) = drifter::plane::symmetric_eigenvalues(&(k - f));
        assert!(lo >= -1e-9 * k.norm(), "{}: F − F_free has eigenvalue {lo}", case.name());
        let (bk, bf) = (sqrt_trace_crlb(k).unwrap(), sqrt_trace_crlb(f).unwrap());
        eprintln!(
            "{}: √tr CRLB(10 s) known {bk:.3e}, initial velocity and heading free {bf:.3e}",
            case.name()
        );
        assert!(bf >= bk);
    }
}

/// The flow speed's sensitivity column (a central difference over the speed) against a central
/// difference of whole simulations with the speed changed.
#[test]
fn flow_speed_sensitivity_matches_finite_differences_of_whole_simulations() {
    use drifter::identify::model_output;
    use drifter::identify::{sensitivities_at_fixed_step, Nuisance, WithInitialState};
    let s = Scenario::paper(Case::ParabolicSinusoidal);
    let times: Vec<f64> = (1..=100).map(|k| k as f64 * 0.1).collect();
    let sys = WithInitialState::new(&s, Nuisance { flow_speed: true, ..Nuisance::NONE }).unwrap();
    let sens = sensitivities_at_fixed_step(
        &sys,
        &sys.plant.initial_state(),
        &sys.initial_sensitivity(),
        &times,
    )
    .unwrap();
    let v = s.flow.speed_m_s();
    let h = 1e-5 * v;
    let at = |speed: f64| {
        let mut t = s.clone();
        t.flow = s.flow.with_speed(speed);
        model_output(&t, &times).unwrap()
    };
    let (up, down) = (at(v + h), at(v - h));
    let mut worst: f64 = 0.0;
    for k in (9..100).step_by(10) {
        for i in 0..6 {
            let fd = (up[k][i] - down[k][i]) / (2.0 * h);
            let col = sens[k].s[(i, 2)];
            worst = worst.max((fd - col).abs() / fd.abs().max(1e-3));
        }
    }
    eprintln!("flow-speed sensitivity against whole-simulation differences: worst {worst:e}");
    assert!(worst < 1e-5, "{worst}");
}
