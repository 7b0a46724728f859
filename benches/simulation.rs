//! Cost of the core: one right-hand-side evaluation, one recorded 30-s paper simulation, and one
//! convergence-time run that stops once the outcome is decided, and the Fisher information
//! along one 30-s trajectory. All inputs are the library's
//! own `paper` presets.

use drifter::identify::EstimatorKind as Kind;
use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, SamplingMode};
use drifter::scenario::{Case, Scenario};
use drifter::simulate::{convergence_time, simulate, PAPER_STATE_DIM};

mod common;
use common::PaperLoop;

fn rhs(c: &mut Criterion) {
    let paper = PaperLoop::new();
    let cl = paper.closed_loop();
    let x = paper.initial_state();
    let mut dx = [0.0; PAPER_STATE_DIM];
    c.bench_function("rhs/closed-loop (paper law)", |b| {
        b.iter(|| {
            cl.derivative(black_box(0.3), black_box(&x.as_slice()[..PAPER_STATE_DIM]), &mut dx)
        })
    });
}

fn trajectory(c: &mut Criterion) {
    let mut g = c.benchmark_group("simulate/30 s recorded at 1 kHz");
    g.sampling_mode(SamplingMode::Flat).sample_size(20).measurement_time(Duration::from_secs(4));
    for case in Case::ALL {
        let s = Scenario::paper(case);
        g.bench_with_input(BenchmarkId::from_parameter(case.name()), &s, |b, s| {
            b.iter(|| simulate(black_box(s)).unwrap())
        });
    }
    g.finish();
}

fn convergence(c: &mut Criterion) {
    let mut g = c.benchmark_group("convergence_time/stop when decided");
    g.sampling_mode(SamplingMode::Flat).sample_size(20).measurement_time(Duration::from_secs(4));
    for case in Case::ALL {
        let s = Scenario::paper(case);
        let theta0 = s.initial_estimate();
        g.bench_with_input(BenchmarkId::from_parameter(case.name()), &s, |b, s| {
            b.iter(|| convergence_time(black_box(s), &theta0).unwrap())
        });
    }
    g.finish();
}

fn information(c: &mut Criterion) {
    use drifter::identify::{fisher, Measured};
    use drifter::measurement::Sampled;
    let mut g = c.benchmark_group("fisher/30 s at 10 Hz, every quantity");
    g.sampling_mode(SamplingMode::Flat).sample_size(10).measurement_time(Duration::from_secs(4));
    for case in Case::ALL {
        let s = Scenario::paper(case);
        let noise = Sampled::gnss_imu(0);
        g.bench_with_input(BenchmarkId::from_parameter(case.name()), &s, |b, s| {
            b.iter(|| fisher(black_box(s), &noise, Measured::ALL, 30.0).unwrap())
        });
    }
    g.finish();
}

/// One MLE fit (from the grid corner) and one EKF run on a 30-s, 10-Hz record at the default
/// noise.
fn estimators(c: &mut Criterion) {
    use drifter::identify::ekf::{self, EkfTuning};
    use drifter::identify::mle::fit;
    use drifter::identify::simulate_record;
    use drifter::identify::Measured;
    use drifter::measurement::Sampled;
    let mut g = c.benchmark_group("estimate/30 s at 10 Hz");
    g.sampling_mode(SamplingMode::Flat).sample_size(10).measurement_time(Duration::from_secs(4));
    for case in Case::ALL {
        let s = Scenario::paper(case);
        let record = simulate_record(&s, &Sampled::gnss_imu(1), Measured::ALL, 30.0).unwrap();
        let start = s.initial_estimate();
        g.bench_with_input(BenchmarkId::new(Kind::Mle.name(), case.name()), &s, |b, s| {
            b.iter(|| fit(black_box(s), &record, &start).unwrap())
        });
        g.bench_with_input(BenchmarkId::new(Kind::Ekf.name(), case.name()), &s, |b, s| {
            b.iter(|| ekf::run(black_box(s), &record, &start, EkfTuning::rule(s)).unwrap())
        });
    }
    g.finish();
}

/// One update of each recursive estimator at 11 s of a 10-Hz record (the moving-horizon one
/// re-solving its window there), setup not timed.
fn online_update(c: &mut Criterion) {
    use criterion::BatchSize;
    use drifter::identify::OnlineKind;
    let mut g = c.benchmark_group("online/one update at 11 s");
    g.sampling_mode(SamplingMode::Flat).sample_size(20).measurement_time(Duration::from_secs(4));
    for kind in OnlineKind::ALL {
        g.bench_function(kind.name(), |b| {
            b.iter_batched(
                || common::warmed_estimator(kind),
                |(mut e, t, z)| black_box(e.update(t, &z).unwrap()),
                BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

/// One re-plan of the model-predictive controller (its default tuning, `Θ` known) 20 s into a
/// lane change of 1 m from the centreline, warm-started from the plan before it: what the
/// drifter's computer does once a second; and re-plans of the same controller to a deadline.
fn mpc_replan(c: &mut Criterion) {
    use criterion::BatchSize;
    let (mpc, point) = common::warmed_mpc();
    let mut g = c.benchmark_group("control/one MPC re-plan");
    g.sampling_mode(SamplingMode::Flat).sample_size(20).measurement_time(Duration::from_secs(4));
    g.bench_function("parabolic-constant, 10 x 1 s", |b| {
        b.iter_batched(
            || mpc.clone(),
            |mut m| black_box(m.plan(20.0, point)),
            BatchSize::PerIteration,
        )
    });
    // Planning to a 60-s deadline (`Mpc::to_deadline`): the first re-plan of a push (60 s to
    // go, its longest) and the median one (30 s to go).
    let (deadline, start) = common::deadline_mpc();
    for (name, t) in
        [("to a 60-s deadline, 60 s to go", 0.0), ("to a 60-s deadline, 30 s to go", 30.0)]
    {
        g.bench_function(name, |b| {
            b.iter_batched(
                || deadline.clone(),
                |mut m| black_box(m.plan(t, start)),
                BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

/// One criterion evaluation of the experiment design: `F(30 s)` of a piecewise schedule (three
/// segments, a slew between them) with the full sensor at 10 Hz, and its D-optimal cost.
fn design_criterion(c: &mut Criterion) {
    use drifter::identify::design::{evaluate_schedule, Criterion as Crit, Family};
    use drifter::identify::Measured;
    use drifter::measurement::Sampled;
    let mut g = c.benchmark_group("design/criterion, 30 s at 10 Hz");
    g.sampling_mode(SamplingMode::Flat).sample_size(20).measurement_time(Duration::from_secs(3));
    let family = Family::Piecewise { segments: 3 };
    let p = [0.2, 0.8, 0.5, 0.7, 0.3, 0.6];
    for case in [Case::ParabolicConstant, Case::UniformConstant] {
        let mut s = Scenario::paper(case);
        s.rudder_limits_rad = [std::f64::consts::FRAC_PI_4, 3.0 * std::f64::consts::FRAC_PI_4];
        g.bench_with_input(BenchmarkId::new("d-optimal", case.name()), &s, |b, s| {
            b.iter(|| {
                evaluate_schedule(
                    black_box(s),
                    &family,
                    &p,
                    &Sampled::gnss_imu(0),
                    Measured::ALL,
                    30.0,
                )
                .unwrap()
                .cost(Crit::D)
            })
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    rhs,
    trajectory,
    convergence,
    information,
    estimators,
    online_update,
    mpc_replan,
    design_criterion
);
criterion_main!(benches);
