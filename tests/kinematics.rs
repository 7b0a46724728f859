//! The sign question of eqs (2) and (6): which `J` makes v_{i,c} the velocity of the rudder?

mod common;

use common::{arb_uniform_scenario, config};
use drifter::model::{rotation, Convention, S_RIGID_BODY};
use drifter::simulate::simulate;
use proptest::prelude::*;

/// Sampling step of the finite differences, s.
const DT: f64 = 1e-3;
/// A fourth-order central difference errs by about h⁴ ‖q⁽⁵⁾‖ / 30, and ‖q⁽⁵⁾‖ has no useful bound
/// over the generated states (fast spins in a fast flow: a fixed 2e-5 m/s tolerance failed at
/// 2.5e-5 m/s). So each stencil's error is estimated from the same difference at step 2h, which
/// errs 16 times as much: |fd_h − fd_2h| ≈ 15 |fd_h − q̇|, and the check allows |fd_h − fd_2h|
/// (a fifteen-fold margin) plus FD_FLOOR for the integrator's error amplified by 1/DT.
/// The drag's |sin α| has a kink where a rudder is edge-on to the flow; a stencil across it has
/// no such error estimate and is skipped. The printed form's miss, 2|ω|‖r‖, is of order
/// 0.1–1 m/s for these states, far above both.
const FD_FLOOR: f64 = 1e-6;
/// Half-width of the wider stencil, in samples.
const REACH: usize = 4;

proptest! {
    #![proptest_config(config())]

    /// d/dt (p + R(θ) r_i), by fourth-order central differences on a simulated trajectory, equals
    /// v_{i,c} = ṗ + ω S R(θ) r_i of the rigid-body form; the printed form misses it by
    /// exactly 2 |ω| ‖r_i‖ (it reverses the rotational term). Checked wherever the trajectory is
    /// smooth over the stencil, to the stencil's own error estimate (see FD_FLOOR).
    #[test]
    fn rigid_body_convention_matches_finite_difference_of_rudder_position(
        s in arb_uniform_scenario(0.5, DT),
    ) {
        let mut s = s;
        // Tight tolerances: differentiating samples amplifies their error by about 1/DT.
        s.integrator.rtol = 1e-12;
        s.integrator.atol = 1e-14;
        let traj = simulate(&s).unwrap();
        let x = &traj.samples;
        let drifter = s.drifter();
        // sin α of each rudder at each sample; a sign change inside a stencil means a kink.
        let sin_alpha = |k: usize, i: usize| {
            let kin = drifter.rudder_kinematics(&x[k].plant, &s.flow, i, x[k].rudder_angles[i]);
            drifter::model::cross(&kin.direction, &kin.relative_velocity)
        };
        let smooth: Vec<bool> = (0..x.len())
            .map(|k| {
                k >= REACH && k + REACH < x.len() && (0..s.rudders.len()).all(|i| {
                    let signs: Vec<bool> =
                        (k - REACH..=k + REACH).map(|j| sin_alpha(j, i) > 0.0).collect();
                    signs.iter().all(|&b| b == signs[0])
                })
            })
            .collect();
        let stencils = x.len() - 2 * REACH;
        let kinked = (REACH..x.len() - REACH).filter(|&k| !smooth[k]).count();
        prop_assert!(kinked * 2 < stencils, "{kinked} of {stencils} stencils straddle a kink");
        for rudder in &s.rudders {
            let r = rudder.centre();
            let q = |k: usize| x[k].plant.position + rotation(x[k].plant.heading) * r;
            // Fourth-order central difference of q at sample k with a step of `m` samples.
            let fd_at = |k: usize, m: usize| {
                let h = 0.25 * (x[k + 2 * m].t - x[k - 2 * m].t);
                (q(k - 2 * m) - 8.0 * q(k - m) + 8.0 * q(k + m) - q(k + 2 * m)) / (12.0 * h)
            };
            for k in (REACH..x.len() - REACH).filter(|&k| smooth[k]) {
                let fd = fd_at(k, 1);
                let tolerance = FD_FLOOR + (fd - fd_at(k, 2)).norm();
                let p = &x[k].plant;
                let offset = rotation(p.heading) * r;
                let rigid = p.velocity + p.angular_velocity * (S_RIGID_BODY * offset);
                let printed = p.velocity + p.angular_velocity * (Convention::AsPrinted.matrix() * offset);
                prop_assert!((fd - rigid).norm() < tolerance,
                    "rigid-body form off by {} (allowed {tolerance}) at t = {}",
                    (fd - rigid).norm(), x[k].t);
                let gap = 2.0 * p.angular_velocity.abs() * r.norm();
                prop_assert!(((fd - printed).norm() - gap).abs() < tolerance,
                    "printed form should miss by 2|ω|‖r‖ = {gap}, missed by {}", (fd - printed).norm());
            }
        }
    }
}
