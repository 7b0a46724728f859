//! A law replayed on a logged record (`drifter::simulate::replay`) is the law run by the
//! simulation on the same measurements: the filters of eqs (12)–(13) see the same impulses, so
//! `Θ̂(t_k)` must agree to the integration tolerance.

use drifter::estimator::EstimatorConfig;
use drifter::measurement::{Measurement, Sampled};
use drifter::model::PlantState;
use drifter::regression::{Outputs, Regression};
use drifter::scenario::{Case, Scenario};
use drifter::simulate::{replay, simulate};

/// The noisy samples the simulation's own measurement drew: the same generator, applied to the
/// true plant at the sample instants in the same order.
fn log_of(s: &Scenario, m: &Sampled) -> (Vec<f64>, Vec<PlantState>, Vec<drifter::plane::V2>) {
    let run = simulate(s).unwrap();
    let every = (m.period_s() / s.integrator.output_interval_s).round() as usize;
    let mut noise = m.noise();
    let (mut t, mut seen, mut theta) = (vec![], vec![], vec![]);
    for x in run.samples.iter().step_by(every) {
        t.push(x.t);
        seen.push(noise.measure(&x.plant));
        theta.push(x.theta);
    }
    (t, seen, theta)
}

fn worst_gap(s: &Scenario) -> f64 {
    let Measurement::Sampled(m) = s.measurement else { unreachable!() };
    let (t, seen, theta) = log_of(s, &m);
    let (replayed, _) = replay(s, &s.initial_estimate(), &t, &seen).unwrap();
    assert_eq!(replayed.len(), theta.len());
    replayed.iter().zip(&theta).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max)
}

fn noisy(case: Case, law: EstimatorConfig, outputs: Outputs) -> Scenario {
    let mut s = Scenario::paper(case);
    s.convergence.horizon_s = 10.0;
    s.measurement = Measurement::Sampled(Sampled::gnss_imu(7));
    s.estimator = law;
    s.regression = Regression::with_outputs(outputs);
    // The two runs stop their integrations at the same instants but with other dense-output
    // grids, so they agree to the tolerance, not bit for bit: at rtol 1e-10 the gap is up to
    // 5e-7 (concurrent learning), at 1e-12 below 1e-8.
    s.integrator.rtol = 1e-12;
    s.integrator.atol = 1e-14;
    s
}

/// The paper's law, a law with its own jumps (concurrent learning records at every sample)
/// and the stacked regression: a wrong interval in the trapezoidal step, a missed or doubled
/// sample, or a law jump at the wrong instant moves `Θ̂` by far more than 1e-7.
#[test]
fn a_law_replayed_on_its_own_measurements_gives_the_simulated_estimate() {
    let cg = EstimatorConfig::by_name("concurrent-learning").unwrap();
    for (case, law, outputs) in [
        (
            Case::ParabolicSinusoidal,
            Scenario::paper(Case::ParabolicSinusoidal).estimator,
            Outputs::Translational,
        ),
        (Case::UniformConstant, cg, Outputs::Translational),
        (
            Case::ParabolicConstant,
            EstimatorConfig::by_name("kreisselmeier").unwrap(),
            Outputs::Both,
        ),
    ] {
        let s = noisy(case, law, outputs);
        let gap = worst_gap(&s);
        eprintln!("{} {}: worst |Θ̂_replay − Θ̂_sim| = {gap:.2e}", case.name(), law.name());
        assert!(gap < 1e-7, "{} {}: {gap}", case.name(), law.name());
    }
}

/// Dropping every other sample changes the log, and so the estimate: the replay uses the
/// logged instants, not the scenario's rate.
#[test]
fn a_thinned_log_gives_another_estimate() {
    let s = noisy(
        Case::ParabolicSinusoidal,
        Scenario::paper(Case::ParabolicSinusoidal).estimator,
        Outputs::Translational,
    );
    let Measurement::Sampled(m) = s.measurement else { unreachable!() };
    let (t, seen, _) = log_of(&s, &m);
    let (full, _) = replay(&s, &s.initial_estimate(), &t, &seen).unwrap();
    let t2: Vec<f64> = t.iter().step_by(2).copied().collect();
    let seen2: Vec<PlantState> = seen.iter().step_by(2).copied().collect();
    let (thin, _) = replay(&s, &s.initial_estimate(), &t2, &seen2).unwrap();
    let gap = (full.last().unwrap() - thin.last().unwrap()).norm();
    assert!(gap > 1e-3 && thin.iter().all(|v| v.iter().all(|x| x.is_finite())), "{gap}");
}
