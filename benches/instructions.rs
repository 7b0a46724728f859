//! Instruction counts of the core's hot paths, under valgrind's callgrind (gungraun). Unlike the
//! criterion wall-clock medians of `simulation.rs` and `sweep.rs`, a count does not move with the
//! load of a shared machine, so `make bench-check` can compare it with the last row of
//! `benches/history.csv` and fail on a regression.
//!
//! Everything runs on one thread: the grid evaluation loops over the points itself instead of
//! going through rayon, whose worker start-up would add a count that varies from run to run.
//! What each benchmark's setup builds (scenario, basis, record) is not counted.
//!
//! Run with `make bench-check` (or `cargo bench --profile test --bench instructions`), which
//! needs valgrind and the `gungraun-runner` binary of the same version as the `gungraun`
//! dev-dependency. The counts are of the test profile, the build `make figures` runs; see
//! `docs/performance.md`.

use std::hint::black_box;

use drifter::identify::online::Recursive;
use drifter::identify::{fisher, Measured, OnlineKind};
use drifter::measurement::Sampled;
use drifter::scenario::{Case, Scenario};
use drifter::simulate::{convergence_time, simulate, Outcome, PAPER_STATE_DIM};
use drifter::sweep::{superposition_basis, Basis, Grid};
use gungraun::{library_benchmark, library_benchmark_group, main};

mod common;
use common::PaperLoop;

/// The paper's grid: 101 points per axis.
const PAPER_GRID: usize = 101;

fn paper(case: Case) -> Scenario {
    Scenario::paper(case)
}

// 1 000 evaluations of the closed loop's right-hand side (the paper's law, case 4, at
// `t = 0.3 s`, the initial state); the loop keeps the count well above the harness's own.
#[library_benchmark]
fn rhs_closed_loop_x1000() -> f64 {
    let paper = PaperLoop::new();
    let cl = paper.closed_loop();
    let x = paper.initial_state();
    let mut dx = [0.0; PAPER_STATE_DIM];
    let mut acc = 0.0;
    for k in 0..1000 {
        cl.derivative(black_box(0.3 + 1e-6 * k as f64), &x.as_slice()[..PAPER_STATE_DIM], &mut dx);
        acc += dx[0];
    }
    acc
}

// One recorded 30-s simulation of the paper's law (`simulate`, dense samples at 1 kHz).
#[library_benchmark]
#[bench::parabolic_constant(args = (Case::ParabolicConstant), setup = paper)]
#[bench::parabolic_sinusoidal(args = (Case::ParabolicSinusoidal), setup = paper)]
#[bench::uniform_constant(args = (Case::UniformConstant), setup = paper)]
#[bench::uniform_sinusoidal(args = (Case::UniformSinusoidal), setup = paper)]
fn simulate_30s(s: Scenario) -> usize {
    black_box(simulate(black_box(&s)).unwrap().samples.len())
}

// The superposition engine's one integration per case: `M(t)`, `c(t)` over 30 s.
#[library_benchmark]
#[bench::parabolic_constant(args = (Case::ParabolicConstant), setup = paper)]
#[bench::parabolic_sinusoidal(args = (Case::ParabolicSinusoidal), setup = paper)]
#[bench::uniform_constant(args = (Case::UniformConstant), setup = paper)]
#[bench::uniform_sinusoidal(args = (Case::UniformSinusoidal), setup = paper)]
fn superposition_basis_30s(s: Scenario) -> usize {
    black_box(superposition_basis(black_box(&s)).unwrap().samples.len())
}

fn basis_of(case: Case) -> (Scenario, Basis) {
    let s = Scenario::paper(case);
    let basis = superposition_basis(&s).unwrap();
    (s, basis)
}

// Eq (27) on the whole 101² grid from an integrated basis (the map without its integration).
#[library_benchmark]
#[bench::parabolic_constant(args = (Case::ParabolicConstant), setup = basis_of)]
#[bench::uniform_constant(args = (Case::UniformConstant), setup = basis_of)]
fn grid_evaluation_101x101((s, basis): (Scenario, Basis)) -> usize {
    let grid = Grid::paper(PAPER_GRID);
    let (target, c) = (s.theta_star(), s.convergence);
    (0..grid.len())
        .filter(|&k| {
            matches!(basis.outcome(&grid.point(k).2, &target, &c), Outcome::Converged { .. })
        })
        .count()
}

// The literal engine at one grid point (the grid corner), stopping once eq (27) is decided.
#[library_benchmark]
#[bench::parabolic_constant(args = (Case::ParabolicConstant), setup = paper)]
#[bench::uniform_constant(args = (Case::UniformConstant), setup = paper)]
fn literal_point(s: Scenario) -> Outcome {
    let theta0 = s.initial_estimate();
    black_box(convergence_time(black_box(&s), &theta0).unwrap().0)
}

// `F(30 s)` along one trajectory: 10 Hz, every measured quantity, the default noise.
#[library_benchmark]
#[bench::parabolic_constant(args = (Case::ParabolicConstant), setup = paper)]
#[bench::uniform_sinusoidal(args = (Case::UniformSinusoidal), setup = paper)]
fn fisher_30s(s: Scenario) -> f64 {
    let f = fisher(black_box(&s), &Sampled::gnss_imu(0), Measured::ALL, 30.0).unwrap();
    black_box(f.information.last().map_or(0.0, |m| m[(0, 0)]))
}

// One update of each recursive estimator at 11 s of a 10-Hz record (the moving-horizon one
// re-solving its window there): `common::warmed_estimator`.
#[library_benchmark]
#[bench::ekf(args = (OnlineKind::Ekf), setup = common::warmed_estimator)]
#[bench::iekf(args = (OnlineKind::Iekf), setup = common::warmed_estimator)]
#[bench::ukf(args = (OnlineKind::Ukf), setup = common::warmed_estimator)]
#[bench::mhe(args = (OnlineKind::Mhe), setup = common::warmed_estimator)]
fn online_update((mut e, t, z): (Box<dyn Recursive>, f64, [f64; 6])) -> f64 {
    black_box(e.update(black_box(t), &z).unwrap().theta.x)
}

// One re-plan of the model-predictive controller (`common::warmed_mpc`).
#[library_benchmark]
#[bench::parabolic_constant(setup = common::warmed_mpc)]
fn mpc_replan(
    (mut mpc, point): (drifter::control::mpc::Mpc, drifter::control::prediction::Point),
) -> f64 {
    black_box(mpc.plan(black_box(20.0), point).1)
}

// One re-plan of the controller to a 60-s deadline with 30 s to go (`common::deadline_mpc`).
#[library_benchmark]
#[bench::parabolic_constant(setup = common::deadline_mpc)]
fn mpc_deadline_replan(
    (mut mpc, point): (drifter::control::mpc::Mpc, drifter::control::prediction::Point),
) -> f64 {
    black_box(mpc.plan(black_box(30.0), point).1)
}

library_benchmark_group!(
    name = core;
    benchmarks = rhs_closed_loop_x1000, simulate_30s, superposition_basis_30s,
        grid_evaluation_101x101, literal_point, fisher_30s, online_update, mpc_replan,
        mpc_deadline_replan
);

main!(library_benchmark_groups = core);
