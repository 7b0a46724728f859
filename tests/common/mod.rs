//! Shared generators and fixtures for the property tests.
#![allow(dead_code)]

use std::f64::consts::PI;

use drifter::flow::{Flow, FlowConfig, Uniform};
use drifter::input::{Constant, InputConfig, Sinusoidal};
use drifter::model::{Convention, Drifter, PlantState, Rudder, V2};
use drifter::scenario::{Case, Scenario};
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};

/// 256 cases per property unless `PROPTEST_CASES` says otherwise.
pub fn config() -> Config {
    let mut c = Config {
        // Shrunk failures are kept next to the test file, e.g. tests/drag.proptest-regressions.
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource(
            "proptest-regressions",
        ))),
        ..Config::default()
    };
    if std::env::var("PROPTEST_CASES").is_err() {
        c.cases = 256;
    }
    c
}

/// A uniform flow in any direction (the paper's flows all point along the river).
#[derive(Debug, Clone, Copy)]
pub struct Tilted(pub V2);

impl Flow for Tilted {
    fn velocity(&self, _position: &V2) -> V2 {
        self.0
    }
}

prop_compose! {
    pub fn arb_v2(max: f64)(x in -max..max, y in -max..max) -> V2 { V2::new(x, y) }
}

prop_compose! {
    pub fn arb_plant_state()(
        position in arb_v2(1.5),
        velocity in arb_v2(1.0),
        heading in -PI..PI,
        angular_velocity in -2.0..2.0f64,
    ) -> PlantState {
        PlantState { position, velocity, heading, angular_velocity }
    }
}

pub fn arb_convention() -> impl Strategy<Value = Convention> {
    prop_oneof![Just(Convention::AsPrinted), Just(Convention::RigidBody)]
}

prop_compose! {
    /// Table 1 drifter with rudder centres anywhere within 0.6 m of the centre of mass.
    pub fn arb_drifter()(
        c1 in arb_v2(0.6),
        c2 in arb_v2(0.6),
        convention in arb_convention(),
    ) -> Drifter {
        let mut d = Scenario::paper(Case::ParabolicConstant).drifter();
        d.rudders = vec![
            Rudder { area_m2: 0.105, centre_body_m: [c1.x, c1.y] },
            Rudder { area_m2: 0.095, centre_body_m: [c2.x, c2.y] },
        ];
        d.convention = convention;
        d
    }
}

pub fn arb_input() -> impl Strategy<Value = InputConfig> {
    let constant = (0.0..PI, 0.0..PI)
        .prop_map(|(a, b)| InputConfig::Constant(Constant { angles_rad: vec![a, b] }));
    // Means kept 0.3 rad inside the default rudder limits [0, π], so that every swing is legal.
    let sinusoidal =
        (0.3..PI - 0.3, 0.3..PI - 0.3, 0.0..0.3f64, 0.0..0.3f64, 0.1..3.0f64, 0.1..3.0f64)
            .prop_map(|(m1, m2, a1, a2, w1, w2)| {
                InputConfig::Sinusoidal(Sinusoidal {
                    mean_rad: vec![m1, m2],
                    amplitude_rad: vec![a1, a2],
                    angular_frequency_rad_s: vec![w1, w2],
                })
            });
    prop_oneof![constant, sinusoidal]
}

prop_compose! {
    /// A paper scenario with random geometry, convention, input and initial motion, in a
    /// uniform flow, shortened to `horizon_s` and sampled every `dt_s`.
    pub fn arb_uniform_scenario(horizon_s: f64, dt_s: f64)(
        drifter in arb_drifter(),
        input in arb_input(),
        speed in 0.0..1.0f64,
        state in arb_plant_state(),
    ) -> Scenario {
        let mut s = Scenario::paper(Case::UniformConstant);
        s.rudders = drifter.rudders.clone();
        s.convention = drifter.convention;
        s.flow = FlowConfig::Uniform(Uniform { speed_m_s: speed });
        s.input = input;
        s.initial.position_m = [state.position.x, state.position.y];
        s.initial.velocity_m_s = [state.velocity.x, state.velocity.y];
        s.initial.heading_rad = state.heading;
        s.initial.angular_velocity_rad_s = state.angular_velocity;
        s.convergence.horizon_s = horizon_s;
        s.integrator.output_interval_s = dt_s;
        s
    }
}

/// Integrates `ż = f(τ, z)` with the clock as a state (autonomous form) by classical RK4 at a
/// fixed step of 1 ms, returning `(t, z)` every `dt`. For the small, non-stiff test systems
/// only: a fixed fine step keeps the error uniform even when the input grows (an adaptive
/// relative-tolerance controller lets the absolute error grow with the state, which ruins the
/// difference `u − λ2 z1 − λ1 z2` for an input like t²).
pub fn integrate_small<const N: usize>(
    f: impl Fn(f64, &[f64]) -> [f64; N],
    z0: [f64; N],
    t_end: f64,
    dt: f64,
) -> Vec<(f64, [f64; N])> {
    const H: f64 = 1e-3;
    let steps_per_sample = (dt / H).round().max(1.0) as usize;
    let h = dt / steps_per_sample as f64;
    let add = |z: &[f64; N], k: &[f64; N], c: f64| {
        let mut out = *z;
        for i in 0..N {
            out[i] += c * k[i];
        }
        out
    };
    let mut z = z0;
    let mut out = vec![(0.0, z)];
    let samples = (t_end / dt).round() as usize;
    for n in 0..samples {
        for m in 0..steps_per_sample {
            let t = (n * steps_per_sample + m) as f64 * h;
            let k1 = f(t, &z);
            let k2 = f(t + 0.5 * h, &add(&z, &k1, 0.5 * h));
            let k3 = f(t + 0.5 * h, &add(&z, &k2, 0.5 * h));
            let k4 = f(t + h, &add(&z, &k3, h));
            for i in 0..N {
                z[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        out.push(((n + 1) as f64 * dt, z));
    }
    out
}
