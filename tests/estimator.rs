//! The normalized gradient of eqs (16)–(20) on synthetic regressors.

mod common;

use common::{arb_v2, config, integrate_small};
use drifter::estimator::{NormalizedGradient, RegressorNorm};
use drifter::model::{rotation, V2};
use nalgebra::Matrix2;
use proptest::prelude::*;

/// A bounded regressor: each entry a sum of two sinusoids of amplitude ≤ 1.
#[derive(Debug, Clone)]
struct Wiggle {
    amp: [[f64; 2]; 4],
    freq: [[f64; 2]; 4],
    phase: [[f64; 2]; 4],
}

impl Wiggle {
    fn at(&self, t: f64) -> Matrix2<f64> {
        let e = |k: usize| {
            (0..2)
                .map(|m| self.amp[k][m] * (self.freq[k][m] * t + self.phase[k][m]).sin())
                .sum::<f64>()
        };
        Matrix2::new(e(0), e(1), e(2), e(3))
    }
}

fn arb_wiggle() -> impl Strategy<Value = Wiggle> {
    let pair = |lo: f64, hi: f64| [lo..hi, lo..hi];
    (
        [pair(0.0, 0.5), pair(0.0, 0.5), pair(0.0, 0.5), pair(0.0, 0.5)],
        [pair(0.0, 3.0), pair(0.0, 3.0), pair(0.0, 3.0), pair(0.0, 3.0)],
        [pair(0.0, 6.3), pair(0.0, 6.3), pair(0.0, 6.3), pair(0.0, 6.3)],
    )
        .prop_map(|(amp, freq, phase)| Wiggle { amp, freq, phase })
}

fn arb_estimator() -> impl Strategy<Value = NormalizedGradient> {
    (
        0.1..50.0f64,
        0.1..50.0f64,
        prop_oneof![Just(RegressorNorm::Frobenius), Just(RegressorNorm::Spectral)],
    )
        .prop_map(|(g1, g2, norm)| NormalizedGradient { gain_diagonal: [g1, g2], norm })
}

/// Integrates eq (18) with y = Φᵀ Θ*; returns (t, Θ).
fn run(
    est: &NormalizedGradient,
    phi: impl Fn(f64) -> Matrix2<f64>,
    theta_star: V2,
    theta0: V2,
    t_end: f64,
) -> Vec<(f64, V2)> {
    integrate_small(
        |t, z| {
            let p = phi(t);
            let r = est.theta_rate(&p, &(p.transpose() * theta_star), &V2::new(z[0], z[1]));
            [r.x, r.y]
        },
        [theta0.x, theta0.y],
        t_end,
        0.05,
    )
    .into_iter()
    .map(|(t, z)| (t, V2::new(z[0], z[1])))
    .collect()
}

proptest! {
    #![proptest_config(config())]

    /// V = Θ̃ᵀ Γ⁻¹ Θ̃ has V̇ = −2 ‖Φᵀ Θ̃‖² / k² ≤ 0 for any regressor, so it never grows.
    #[test]
    fn weighted_parameter_error_never_increases_for_bounded_regressors(
        est in arb_estimator(), phi in arb_wiggle(), theta_star in arb_v2(5.0), theta0 in arb_v2(5.0),
    ) {
        let g = est.gain_diagonal;
        let v = |th: &V2| {
            let e = th - theta_star;
            e.x * e.x / g[0] + e.y * e.y / g[1]
        };
        let out = run(&est, |t| phi.at(t), theta_star, theta0, 20.0);
        let v0 = v(&out[0].1);
        for w in out.windows(2) {
            prop_assert!(v(&w[1].1) <= v(&w[0].1) + 1e-10 * v0 + 1e-15,
                "V rose from {} to {} at t = {}", v(&w[0].1), v(&w[1].1), w[1].0);
        }
    }

    /// With a persistently exciting regressor (Φ = a R(ωt + φ0), so Φ Φᵀ = a² I at every
    /// instant) the error decays at least like exp(−min Γ · a² t / (1 + 2a²)).
    #[test]
    fn parameter_error_vanishes_with_persistently_exciting_regressor(
        a in 0.3..1.0f64, omega in 0.5..3.0f64, phase in 0.0..6.3f64,
        theta_star in arb_v2(5.0), theta0 in arb_v2(5.0), gain in 20.0..50.0f64,
    ) {
        let est = NormalizedGradient { gain_diagonal: [gain, gain], norm: RegressorNorm::Frobenius };
        let t_end = 40.0;
        let out = run(&est, |t| rotation(omega * t + phase) * a, theta_star, theta0, t_end);
        let e0 = (theta0 - theta_star).norm();
        let e_end = (out.last().unwrap().1 - theta_star).norm();
        let bound = e0 * (-gain * a * a / (1.0 + 2.0 * a * a) * t_end).exp();
        prop_assert!(e_end <= bound * (1.0 + 1e-6) + 1e-9, "error {e_end} above bound {bound}");
        prop_assert!(e_end < 1e-6 * (1.0 + e0));
    }
}
