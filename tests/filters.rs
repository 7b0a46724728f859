//! Steady states of the Λ(s) filters, eqs (11)–(15).

mod common;

use common::{arb_uniform_scenario, config, integrate_small};
use drifter::filter::{FilterState, Lambda};
use proptest::prelude::*;

prop_compose! {
    fn arb_lambda()(lambda1 in 1.0..2.5f64, lambda2 in 1.0..3.0f64) -> Lambda {
        Lambda { lambda1, lambda2 }
    }
}

/// Runs one 1/Λ block on input `u(t)`; returns `(t, 1/Λ u, s²/Λ u)`.
fn run_block(lambda: Lambda, u: impl Fn(f64) -> f64, t_end: f64, dt: f64) -> Vec<(f64, f64, f64)> {
    integrate_small(
        |t, z| {
            let d = FilterState { z1: z[0], z2: z[1] }.derivative(&lambda, u(t));
            [d.z1, d.z2]
        },
        [0.0, 0.0],
        t_end,
        dt,
    )
    .into_iter()
    .map(|(t, z)| {
        let s = FilterState { z1: z[0], z2: z[1] };
        (t, s.output(), s.second_derivative_output(&lambda, u(t)))
    })
    .collect()
}

/// Long enough for the slowest pole in the generated range (decay rate ≥ min(λ1/2, λ2/λ1) ≥ 0.4 1/s) to
/// die out (e^−24), short enough that a growing input does not cost precision.
const SETTLE_S: f64 = 60.0;
/// Residual allowed after settling.
const SETTLED: f64 = 1e-8;

#[test]
fn paper_filter_has_unit_dc_gain() {
    let out = run_block(Lambda::eq25(), |_| 3.0, 60.0, 0.1);
    assert!((out.last().unwrap().1 - 3.0).abs() < SETTLED);
}

proptest! {
    #![proptest_config(config())]

    /// 1/Λ(0) = 1/λ2: the DC gain, which is one for Λ = s² + s + 1 of eq (25).
    #[test]
    fn inverse_lambda_settles_to_dc_gain(lambda in arb_lambda(), c in -2.0..2.0f64) {
        let out = run_block(lambda, |_| c, SETTLE_S, 1.0);
        let got = out.last().unwrap().1;
        prop_assert!((got - c / lambda.lambda2).abs() < SETTLED, "got {got}");
    }

    /// s²/Λ p for p = a t²/2 + b t + c tends to a/λ2 (the acceleration, scaled by the DC gain),
    /// with no acceleration measured.
    #[test]
    fn second_derivative_filter_of_a_parabola_settles_to_its_curvature(
        lambda in arb_lambda(), a in -1.0..1.0f64, b in -1.0..1.0f64, c in -1.0..1.0f64,
    ) {
        let out = run_block(lambda, |t| 0.5 * a * t * t + b * t + c, SETTLE_S, 1.0);
        let got = out.last().unwrap().2;
        prop_assert!((got - a / lambda.lambda2).abs() < 1e-6, "got {got}, want {}", a / lambda.lambda2);
    }

    /// A sinusoid's amplitude through 1/Λ settles to |1/Λ(jω)|.
    #[test]
    fn sinusoid_amplitude_settles_to_inverse_lambda_magnitude(
        lambda in arb_lambda(), omega in 0.2..5.0f64,
    ) {
        let period = 2.0 * std::f64::consts::PI / omega;
        let dt = period / 400.0;
        let out = run_block(lambda, |t| (omega * t).sin(), SETTLE_S + period, dt);
        let peak = out.iter().filter(|x| x.0 >= SETTLE_S).map(|x| x.1.abs()).fold(0.0, f64::max);
        let want = lambda.inverse_magnitude(omega);
        // Sampling 400 points per period can miss the peak by at most 1 − cos(π/400).
        prop_assert!((peak - want).abs() < 5e-5 * want, "peak {peak}, want {want}");
    }

    /// With zero filter states and the drifter starting at rest, y = Φᵀ Θ* (eq (15)) holds
    /// at every instant of a simulated run, not only in the limit.
    #[test]
    fn filtered_output_equals_regressor_times_true_parameters_along_trajectories(
        s in arb_uniform_scenario(3.0, 0.01),
    ) {
        let mut s = s;
        s.initial.velocity_m_s = [0.0, 0.0];
        let traj = drifter::simulate::simulate(&s).unwrap();
        let theta_star = traj.theta_star;
        for x in &traj.samples {
            let residual = (x.y - x.phi.transpose() * theta_star).norm();
            prop_assert!(residual < 1e-9 * (1.0 + x.y.norm()), "residual {residual} at t = {}", x.t);
        }
    }
}
