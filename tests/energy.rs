//! Energy: drag can only remove kinetic energy relative to the water.

mod common;

use common::{arb_uniform_scenario, config};
use drifter::flow::{Flow, FlowConfig};
use drifter::simulate::simulate;
use proptest::prelude::*;

/// Allowed rise between samples, relative to the initial energy: integration error at
/// rtol 1e-10 is orders of magnitude below this.
const ENERGY_SLACK: f64 = 1e-8;

proptest! {
    #![proptest_config(config())]

    /// In a uniform flow u, d/dt (½ m ‖ṗ − u‖² + ½ I ω²) = Σ F_i · v_{i,r} ≤ 0 for both
    /// conventions (the printed sign appears in eqs (2) and (6) alike and cancels).
    #[test]
    fn relative_kinetic_energy_never_increases_in_uniform_flow(
        s in arb_uniform_scenario(4.0, 0.01),
    ) {
        let FlowConfig::Uniform(f) = s.flow else { unreachable!() };
        let u = f.velocity(&Default::default());
        let traj = simulate(&s).unwrap();
        let d = s.drifter();
        let e: Vec<f64> = traj.samples.iter().map(|x| d.relative_kinetic_energy(&x.plant, &u)).collect();
        let slack = ENERGY_SLACK * e[0] + 1e-15;
        for k in 1..e.len() {
            prop_assert!(e[k] <= e[k - 1] + slack,
                "energy rose from {} to {} at t = {} ({:?})", e[k - 1], e[k], traj.samples[k].t, s.convention);
        }
    }
}
