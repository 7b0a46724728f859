//! Invariants of the drag model, eqs (2), (5)–(9).

mod common;

use std::f64::consts::PI;

use approx::assert_relative_eq;
use common::{arb_drifter, arb_plant_state, arb_v2, config, Tilted};
use drifter::model::{cross, rotation, PlantState};
use proptest::prelude::*;

/// Relative tolerance for identities that hold to rounding.
const ROUNDING: f64 = 1e-10;

proptest! {
    #![proptest_config(config())]

    /// Drag acts against the motion through the water (Section 2).
    #[test]
    fn drag_is_antiparallel_to_relative_velocity(
        d in arb_drifter(), s in arb_plant_state(), u in arb_v2(1.0), phi in 0.0..PI, i in 0usize..2,
    ) {
        let kin = d.rudder_kinematics(&s, &Tilted(u), i, phi);
        let f = d.drag_force(&kin, i);
        let v = kin.relative_velocity;
        let scale = f.norm() * v.norm();
        prop_assume!(scale > 1e-12);
        prop_assert!((cross(&f, &v)).abs() <= ROUNDING * scale);
        prop_assert!(f.dot(&v) < 0.0);
    }

    /// |F_i| = (c_d ρ A_i / 2) |sin α_i| ‖v_{i,r}‖², eq (5), with α_i from eq (8) via atan2.
    #[test]
    fn drag_magnitude_is_half_cd_rho_area_sin_alpha_speed_squared(
        d in arb_drifter(), s in arb_plant_state(), u in arb_v2(1.0), phi in 0.0..PI, i in 0usize..2,
    ) {
        let kin = d.rudder_kinematics(&s, &Tilted(u), i, phi);
        let p = d.physical;
        // Angle of attack in the body frame, computed independently of the model.
        let v1 = rotation(s.heading).transpose() * kin.relative_velocity;
        let alpha = v1.y.atan2(v1.x) - phi;
        let expected = 0.5 * p.drag_coefficient * p.water_density_kg_m3 * d.rudders[i].area_m2
            * alpha.sin().abs() * v1.norm_squared();
        let got = d.drag_force(&kin, i).norm();
        prop_assert!((got - expected).abs() <= ROUNDING * expected.max(1e-12));
    }

    /// No relative motion, no drag.
    #[test]
    fn drag_vanishes_at_zero_relative_velocity(
        d in arb_drifter(), s in arb_plant_state(), phi in 0.0..PI, i in 0usize..2,
    ) {
        // Still body drifting with a uniform flow equal to its own velocity.
        let s = PlantState { angular_velocity: 0.0, ..s };
        let kin = d.rudder_kinematics(&s, &Tilted(s.velocity), i, phi);
        prop_assert_eq!(d.drag_force(&kin, i).norm(), 0.0);
        let (a, alpha) = d.accelerations(&s, &Tilted(s.velocity), &[phi, phi]);
        prop_assert_eq!(a.norm(), 0.0);
        prop_assert_eq!(alpha, 0.0);
    }

    /// Scaling every velocity by k scales the drag by k² (quadratic drag, eq (5)).
    #[test]
    fn drag_scales_with_square_of_relative_speed(
        d in arb_drifter(), s in arb_plant_state(), u in arb_v2(1.0), phi in 0.0..PI,
        i in 0usize..2, k in 0.01..10.0f64,
    ) {
        let f1 = d.drag_force(&d.rudder_kinematics(&s, &Tilted(u), i, phi), i);
        let sk = PlantState { velocity: s.velocity * k, angular_velocity: s.angular_velocity * k, ..s };
        let fk = d.drag_force(&d.rudder_kinematics(&sk, &Tilted(u * k), i, phi), i);
        assert_relative_eq!(fk, f1 * k * k, epsilon = 1e-12, max_relative = 1e-9);
    }

    /// A rudder turned half a revolution presents the same plate to the flow.
    #[test]
    fn drag_is_unchanged_by_turning_a_rudder_by_pi(
        d in arb_drifter(), s in arb_plant_state(), u in arb_v2(1.0), phi in 0.0..PI, i in 0usize..2,
    ) {
        let f = d.drag_force(&d.rudder_kinematics(&s, &Tilted(u), i, phi), i);
        let g = d.drag_force(&d.rudder_kinematics(&s, &Tilted(u), i, phi + PI), i);
        assert_relative_eq!(f, g, epsilon = 1e-12, max_relative = 1e-9);
    }

    /// The model has no preferred inertial direction: rotating position, velocity, heading and
    /// flow by ψ rotates p̈ by ψ and leaves θ̈ unchanged.
    #[test]
    fn rotating_the_whole_scene_rotates_the_acceleration(
        d in arb_drifter(), s in arb_plant_state(), u in arb_v2(1.0), phi in (0.0..PI, 0.0..PI),
        psi in -PI..PI,
    ) {
        let r = rotation(psi);
        let phi = [phi.0, phi.1];
        let (a, alpha) = d.accelerations(&s, &Tilted(u), &phi);
        let rotated = PlantState {
            position: r * s.position,
            velocity: r * s.velocity,
            heading: s.heading + psi,
            angular_velocity: s.angular_velocity,
        };
        let (ar, alphar) = d.accelerations(&rotated, &Tilted(r * u), &phi);
        assert_relative_eq!(ar, r * a, epsilon = 1e-12, max_relative = 1e-9);
        assert_relative_eq!(alphar, alpha, epsilon = 1e-12, max_relative = 1e-9);
    }
}

/// The two-rudder plant's right-hand side `f = (ṗ, p̈, ω, θ̈)` at `x = (p, ṗ, θ, ω)`.
fn plant_rhs(
    d: &drifter::model::Drifter,
    flow: &drifter::flow::FlowConfig,
    phi: &[f64; 2],
    x: &[f64; 6],
) -> [f64; 6] {
    let s = PlantState {
        position: drifter::model::V2::new(x[0], x[1]),
        velocity: drifter::model::V2::new(x[2], x[3]),
        heading: x[4],
        angular_velocity: x[5],
    };
    let (a, th, _) = d.two_rudder_dynamics(&s, flow, phi);
    [x[2], x[3], a.x, a.y, x[5], th]
}

proptest! {
    #![proptest_config(config())]

    /// The closed-form `∂f/∂x` of eqs (2), (6), (8), (9) equals central differences of the
    /// right-hand side, in both conventions and both of the paper's flows: the sensitivity
    /// equations (and so the Cramér–Rao bound, the MLE and the EKF) rest on it. States where a
    /// rudder is nearly edge-on to its water (the corner of `|sin α|`) or near a bank (the
    /// corner of the still-water profile) are left out; there the two differ by design.
    #[test]
    fn state_jacobian_matches_central_differences_of_the_right_hand_side(
        d in arb_drifter(), s in arb_plant_state(), phi1 in 0.0..PI, phi2 in 0.0..PI, parabolic in any::<bool>(),
    ) {
        let case = if parabolic { drifter::scenario::Case::ParabolicConstant } else { drifter::scenario::Case::UniformConstant };
        let flow = drifter::scenario::Scenario::paper(case).flow;
        let phi = [phi1, phi2];
        for (i, &angle) in phi.iter().enumerate() {
            let kin = d.rudder_kinematics(&s, &flow, i, angle);
            prop_assume!(cross(&kin.direction, &kin.relative_velocity).abs() > 1e-3);
            prop_assume!((kin.centre.x.abs() - 2.0).abs() > 1e-3);
        }
        let x = [s.position.x, s.position.y, s.velocity.x, s.velocity.y, s.heading, s.angular_velocity];
        let j = d.two_rudder_state_jacobian(&s, &flow, &phi);
        let h = 1e-6;
        for c in 0..6 {
            let (mut up, mut down) = (x, x);
            up[c] += h;
            down[c] -= h;
            let (fu, fd) = (plant_rhs(&d, &flow, &phi, &up), plant_rhs(&d, &flow, &phi, &down));
            for r in 0..6 {
                let fdiff = (fu[r] - fd[r]) / (2.0 * h);
                prop_assert!((j[(r, c)] - fdiff).abs() <= 1e-6 * (1.0 + fdiff.abs()), "∂f{r}/∂x{c}: {} vs {fdiff}", j[(r, c)]);
            }
        }
    }
}
