//! The planar multi-rudder drifter, eqs (1)–(10).
//!
//! State: centre-of-mass position `p` and velocity `ṗ` in the inertial frame Σ0, heading `θ`
//! (angle of the body frame Σ1 against Σ0) and its rate `ω = θ̇`.
//!
//! For rudder `i`, with centre `r_i` fixed in Σ1 and `ρ_i = R(θ) r_i` its offset in Σ0:
//!
//! ```text
//! R(θ)     = [cos θ  −sin θ; sin θ  cos θ]                              (1)
//! v_{i,c}  = ṗ + ω K ρ_i,          v_{i,r} = v_{i,c} − u(p + ρ_i)       (2)
//! α_i      = ∠v¹_{i,r} − φ_i                                            (8)
//! β_i      = −c_d ρ_w A_i / (2 m)                                       (7)
//! p̈        = Σ_i β_i |sin α_i| ‖v_{i,r}‖ v_{i,r}                        (9), (10)
//! θ̈        = −(c_d ρ_w / 2I) Σ_i A_i |sin α_i| ‖v_{i,r}‖ v_{i,r}ᵀ K ρ_i  (6)
//! ```
//!
//! `K` is the 2×2 matrix that eqs (2) and (6) print as `J = [0 1; −1 0]`. The time derivative of
//! the rudder centre, d/dt (p + R(θ) r_i) = ṗ + ω R'(θ) r_i = ṗ + ω S ρ_i, has
//! `S = [0 −1; 1 0] = −J`, and the torque of a force `F` applied at `ρ_i` is
//! `ρ_i × F = Fᵀ S ρ_i`. So the printed `J` reverses the sign of the rotational term in both
//! equations. [`Convention`] makes this an explicit choice: [`Convention::AsPrinted`] uses `J`,
//! [`Convention::RigidBody`] uses `S`. Both dissipate the kinetic energy relative to a uniform
//! flow (the sign change appears in both equations and cancels in the power balance); only the
//! rigid-body form makes `v_{i,c}` the velocity of the rudder centre. The property test
//! `rigid_body_convention_matches_finite_difference_of_rudder_position` shows this on simulated
//! trajectories.
//!
//! `|sin α_i| ‖v‖` is computed without angles: with `d_i = (cos(θ+φ_i), sin(θ+φ_i))` the rudder
//! direction in Σ0, `|sin α_i| ‖v‖ = |d_i × v|` (2-D cross product). This is exact, is defined
//! at `v = 0` (where the drag vanishes) and needs no `atan2`.
//!
//! Reference: eqs (1)–(10) and Table 1 of *Adaptive Parameter Estimation of a Steerable Drifter*.

use nalgebra::{Matrix2, SMatrix};
use serde::{Deserialize, Serialize};

use crate::flow::Flow;

pub use crate::plane::{cross, rotation, V2};

/// `J` as printed in eqs (2) and (6).
pub const J_PRINTED: Matrix2<f64> = Matrix2::new(0.0, 1.0, -1.0, 0.0);

/// `S = dR/dθ · Rᵀ`, the rotation by +90° that rigid-body kinematics require.
pub const S_RIGID_BODY: Matrix2<f64> = Matrix2::new(0.0, -1.0, 1.0, 0.0);

/// Which matrix stands for `J` in eqs (2) and (6); see the module documentation.
///
/// The paper prints `J = [0 1; −1 0]` in both equations. The `paper` preset uses
/// [`Convention::RigidBody`]; the field documentation of `Scenario::convention` says why.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Convention {
    /// `J = [0 1; −1 0]` in eqs (2) and (6), exactly as printed.
    AsPrinted,
    /// `S = [0 −1; 1 0]`: `v_{i,c}` is the time derivative of the rudder centre and the torque is
    /// `ρ_i × F_i`.
    RigidBody,
}

impl Convention {
    /// The matrix used in place of `J` in eqs (2) and (6).
    pub fn matrix(self) -> Matrix2<f64> {
        match self {
            Convention::AsPrinted => J_PRINTED,
            Convention::RigidBody => S_RIGID_BODY,
        }
    }
}

/// Physical constants of Table 1 (the rudder areas live in [`Rudder`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Physical {
    /// Drag coefficient `c_d` of the rudders (dimensionless). Table 1: 1.2.
    pub drag_coefficient: f64,
    /// Water density `ρ` in kg/m³. Table 1: 1000.
    pub water_density_kg_m3: f64,
    /// Added mass `m` of the drifter in kg. Table 1: 15.
    pub added_mass_kg: f64,
    /// Added moment of inertia `I` about the vertical axis in kg m². Table 1: 2.5.
    pub added_inertia_kg_m2: f64,
}

impl Physical {
    /// Table 1 of the paper.
    pub fn table1() -> Self {
        Physical {
            drag_coefficient: 1.2,
            water_density_kg_m3: 1000.0,
            added_mass_kg: 15.0,
            added_inertia_kg_m2: 2.5,
        }
    }
}

/// One rudder: its wetted area and the position of its centre in the body frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rudder {
    /// Area `A_i` in m² (Table 1: 0.105 and 0.095).
    pub area_m2: f64,
    /// Centre `r_{i,c}^1` in the body frame Σ1, in metres. The paper does not give it.
    #[serde(deserialize_with = "crate::validate::exactly")]
    pub centre_body_m: [f64; 2],
}

impl Rudder {
    /// Centre `r_{i,c}^1` as a vector.
    pub fn centre(&self) -> V2 {
        V2::new(self.centre_body_m[0], self.centre_body_m[1])
    }
}

/// Position, velocity, heading and turn rate of the drifter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    /// `p⁰`, centre-of-mass position in Σ0 (m).
    pub position: V2,
    /// `ṗ⁰` (m/s).
    pub velocity: V2,
    /// `θ` (rad).
    pub heading: f64,
    /// `ω = θ̇` (rad/s).
    pub angular_velocity: f64,
}

/// Rows of the plant state `(p⁰, ṗ⁰, θ, ω)` in the order of [`PlantState::to_array`] (and of the
/// plant part of the closed-loop state, the sensitivities and a record's samples).
pub mod row {
    /// `p⁰_x`, the cross-stream position (m).
    pub const POSITION_X: usize = 0;
    /// `p⁰_y`, the along-stream position (m).
    pub const POSITION_Y: usize = 1;
    /// `ṗ⁰_x` (m/s).
    pub const VELOCITY_X: usize = 2;
    /// `ṗ⁰_y` (m/s).
    pub const VELOCITY_Y: usize = 3;
    /// `θ` (rad).
    pub const HEADING: usize = 4;
    /// `ω = θ̇` (rad/s).
    pub const TURN_RATE: usize = 5;
    /// Number of plant states.
    pub const COUNT: usize = 6;
}

impl PlantState {
    /// `(p⁰, ṗ⁰, θ, ω)` as six numbers, in the order of the closed-loop state ([`row`]).
    #[inline]
    pub fn to_array(&self) -> [f64; 6] {
        let (p, v) = (&self.position, &self.velocity);
        [p.x, p.y, v.x, v.y, self.heading, self.angular_velocity]
    }
}

/// What one rudder sees at one instant (all vectors in Σ0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RudderKinematics {
    /// Centre of the rudder, `p + R(θ) r_i` (m).
    pub centre: V2,
    /// `v_{i,c}` per eq (2) under the chosen convention (m/s).
    pub centre_velocity: V2,
    /// Water velocity at the centre, `v_{i,f}` (m/s).
    pub flow_velocity: V2,
    /// `v_{i,r} = v_{i,c} − v_{i,f}` (m/s).
    pub relative_velocity: V2,
    /// Unit vector along the rudder plane, `(cos(θ+φ_i), sin(θ+φ_i))`.
    pub direction: V2,
    /// Offset `ρ_i = R(θ) r_i` from the centre of mass (m).
    pub offset: V2,
}

impl RudderKinematics {
    /// `|sin α_i| ‖v_{i,r}‖ v_{i,r}`: rudder `i`'s column of the regressor in eq (10), m²/s².
    pub fn regressor_column(&self) -> V2 {
        cross(&self.direction, &self.relative_velocity).abs() * self.relative_velocity
    }

    /// Angle of attack `α_i` of eq (8), in (−π, π]; zero when the relative velocity is zero.
    pub fn angle_of_attack(&self) -> f64 {
        let v = self.relative_velocity;
        if v.x == 0.0 && v.y == 0.0 {
            return 0.0;
        }
        let a = v.y.atan2(v.x) - self.direction.y.atan2(self.direction.x);
        a.sin().atan2(a.cos())
    }
}

/// The drifter: Table 1 constants, rudders and the convention for eqs (2), (6).
#[derive(Debug, Clone, PartialEq)]
pub struct Drifter {
    /// Table 1 constants.
    pub physical: Physical,
    /// Rudders, any number (the paper uses two).
    pub rudders: Vec<Rudder>,
    /// Matrix used for `J` in eqs (2) and (6).
    pub convention: Convention,
}

impl Drifter {
    /// The rudder area that gives `β` by eq (7), `A = −2 m β / (c_d ρ)`, in m², or `None` if it
    /// would not be positive.
    pub fn area_for_beta(physical: &Physical, beta: f64) -> Option<f64> {
        let p = physical;
        let area = -2.0 * p.added_mass_kg * beta / (p.drag_coefficient * p.water_density_kg_m3);
        (area.is_finite() && area > 0.0).then_some(area)
    }

    /// `β_i = −c_d ρ A_i / (2m)` of eq (7), in 1/m.
    pub fn beta(&self, i: usize) -> f64 {
        let p = &self.physical;
        -p.drag_coefficient * p.water_density_kg_m3 * self.rudders[i].area_m2
            / (2.0 * p.added_mass_kg)
    }

    /// `Θ* = [β_1, β_2]ᵀ` of eq (14) for a two-rudder drifter (eq (21)).
    ///
    /// # Panics
    /// If the drifter does not have exactly two rudders.
    pub fn theta_star(&self) -> V2 {
        assert_eq!(self.rudders.len(), 2, "Θ* of eq (14) is defined for two rudders");
        V2::new(self.beta(0), self.beta(1))
    }

    /// Kinematics of rudder `i` (eq (2)), with the flow evaluated at the rudder centre.
    pub fn rudder_kinematics<F: Flow + ?Sized>(
        &self,
        state: &PlantState,
        flow: &F,
        i: usize,
        rudder_angle: f64,
    ) -> RudderKinematics {
        self.rudder_kinematics_rotated(state, flow, i, rudder_angle, &rotation(state.heading))
    }

    /// Both rudders' kinematics of a two-rudder drifter, the heading's rotation computed once.
    #[inline]
    pub fn two_rudder_kinematics<F: Flow + ?Sized>(
        &self,
        state: &PlantState,
        flow: &F,
        phi: &[f64],
    ) -> [RudderKinematics; 2] {
        let rot = rotation(state.heading);
        [
            self.rudder_kinematics_rotated(state, flow, 0, phi[0], &rot),
            self.rudder_kinematics_rotated(state, flow, 1, phi[1], &rot),
        ]
    }

    /// [`Drifter::rudder_kinematics`] with the rotation `R(θ)` of the state's heading given.
    #[inline]
    fn rudder_kinematics_rotated<F: Flow + ?Sized>(
        &self,
        state: &PlantState,
        flow: &F,
        i: usize,
        rudder_angle: f64,
        rot: &nalgebra::Matrix2<f64>,
    ) -> RudderKinematics {
        let offset = rot * self.rudders[i].centre();
        let centre = state.position + offset;
        let centre_velocity =
            state.velocity + state.angular_velocity * (self.convention.matrix() * offset);
        let flow_velocity = flow.velocity(&centre);
        let (s, c) = (state.heading + rudder_angle).sin_cos();
        RudderKinematics {
            centre,
            centre_velocity,
            flow_velocity,
            relative_velocity: centre_velocity - flow_velocity,
            direction: V2::new(c, s),
            offset,
        }
    }

    /// Drag force on rudder `i` in Σ0 (N): `m β_i |sin α_i| ‖v_{i,r}‖ v_{i,r}`, the summand of
    /// eq (5) before division by `m`.
    pub fn drag_force(&self, kin: &RudderKinematics, i: usize) -> V2 {
        self.physical.added_mass_kg * self.beta(i) * kin.regressor_column()
    }

    /// Translational and angular acceleration, eqs (9) and (6), for rudder angles `phi`.
    ///
    /// `phi.len()` must equal the number of rudders.
    pub fn accelerations<F: Flow + ?Sized>(
        &self,
        state: &PlantState,
        flow: &F,
        phi: &[f64],
    ) -> (V2, f64) {
        debug_assert_eq!(phi.len(), self.rudders.len());
        let columns: Vec<(V2, V2)> = phi
            .iter()
            .enumerate()
            .map(|(i, &angle)| {
                let kin = self.rudder_kinematics(state, flow, i, angle);
                (kin.offset, kin.regressor_column())
            })
            .collect();
        self.accelerations_from_columns(&columns)
    }

    /// Eqs (9) and (6) from each rudder's offset `ρ_i` and regressor column
    /// `g_i = |sin α_i| ‖v_{i,r}‖ v_{i,r}`, in rudder order.
    #[inline]
    pub fn accelerations_from_columns(&self, columns: &[(V2, V2)]) -> (V2, f64) {
        let k = self.convention.matrix();
        let mut p_ddot = V2::zeros();
        let mut torque_sum = 0.0;
        for (i, (offset, g)) in columns.iter().enumerate() {
            // eq (9): β_i |sin α_i| ‖v‖ v
            p_ddot += self.beta(i) * g;
            // eq (6): A_i |sin α_i| ‖v‖ vᵀ K ρ_i
            torque_sum += self.rudders[i].area_m2 * g.dot(&(k * offset));
        }
        let p = &self.physical;
        let theta_ddot = -p.drag_coefficient * p.water_density_kg_m3
            / (2.0 * p.added_inertia_kg_m2)
            * torque_sum;
        (p_ddot, theta_ddot)
    }

    /// For a two-rudder drifter: `p̈` (eq (9)), `θ̈` (eq (6)) and the unfiltered regressor `G`
    /// (row `i` = rudder `i`'s column of eq (10), so that `p̈ = Gᵀ Θ*`), from one evaluation of
    /// each rudder's kinematics.
    #[inline]
    pub fn two_rudder_dynamics<F: Flow + ?Sized>(
        &self,
        state: &PlantState,
        flow: &F,
        phi: &[f64; 2],
    ) -> (V2, f64, Matrix2<f64>) {
        let [k0, k1] = self.two_rudder_kinematics(state, flow, phi);
        let (g0, g1) = (k0.regressor_column(), k1.regressor_column());
        let (p_ddot, theta_ddot) =
            self.accelerations_from_columns(&[(k0.offset, g0), (k1.offset, g1)]);
        (p_ddot, theta_ddot, Matrix2::new(g0.x, g0.y, g1.x, g1.y))
    }

    /// [`Self::two_rudder_dynamics`] together with the angular regressor `h` of
    /// [`crate::regression`]: `h_i = (m/I) g_iᵀ K ρ_i`, so that `θ̈ = hᵀ Θ*` (eq (6) with
    /// `A_i` written through `β_i` of eq (7)).
    #[inline]
    pub fn two_rudder_dynamics_with_angular<F: Flow + ?Sized>(
        &self,
        state: &PlantState,
        flow: &F,
        phi: &[f64; 2],
    ) -> (V2, f64, Matrix2<f64>, V2) {
        let [k0, k1] = self.two_rudder_kinematics(state, flow, phi);
        let (g0, g1) = (k0.regressor_column(), k1.regressor_column());
        let (p_ddot, theta_ddot) =
            self.accelerations_from_columns(&[(k0.offset, g0), (k1.offset, g1)]);
        let k = self.convention.matrix();
        let scale = self.physical.added_mass_kg / self.physical.added_inertia_kg_m2;
        let h = V2::new(g0.dot(&(k * k0.offset)), g1.dot(&(k * k1.offset))) * scale;
        (p_ddot, theta_ddot, Matrix2::new(g0.x, g0.y, g1.x, g1.y), h)
    }

    /// `∂f/∂x` of the two-rudder plant's right-hand side `f = (ṗ, p̈, ω, θ̈)` (eqs (2), (6),
    /// (8), (9)) for the state `x = (p, ṗ, θ, ω)`, in closed form. With `ρ_i = R(θ) r_i`,
    /// `∂ρ_i/∂θ = S ρ_i` and `∂d_i/∂θ = S d_i` (`S` the quarter turn, `d_i` the rudder's
    /// direction), the relative velocity `v_{i,r} = ṗ + ω K ρ_i − u(p + ρ_i)` has
    ///
    /// ```text
    /// ∂v_r/∂p = −∇u,   ∂v_r/∂ṗ = I,   ∂v_r/∂θ = ω K S ρ − ∇u S ρ,   ∂v_r/∂ω = K ρ,
    /// ```
    ///
    /// and the regressor column `g_i = |q_i| v_{i,r}` with `q_i = d_i × v_{i,r}` (eq (10)) has
    /// `∂g = sign(q) v_r ∂q + |q| ∂v_r`. Where `q_i = 0` (a rudder edge-on to its water) `|q|`
    /// has a corner and `sign(0) = 0` is taken, the mean of the two one-sided derivatives.
    pub fn two_rudder_state_jacobian<F: Flow + ?Sized>(
        &self,
        state: &PlantState,
        flow: &F,
        phi: &[f64; 2],
    ) -> SMatrix<f64, 6, 6> {
        let kin = self.two_rudder_kinematics(state, flow, phi);
        self.two_rudder_state_jacobian_of(state, flow, &kin)
    }

    /// [`Self::two_rudder_state_jacobian`] from each rudder's kinematics (at the same state, flow
    /// and rudder angles), for a caller that has them already.
    pub fn two_rudder_state_jacobian_of<F: Flow + ?Sized>(
        &self,
        state: &PlantState,
        flow: &F,
        kinematics: &[RudderKinematics; 2],
    ) -> SMatrix<f64, 6, 6> {
        let mut j = SMatrix::<f64, 6, 6>::zeros();
        j[(0, 2)] = 1.0;
        j[(1, 3)] = 1.0;
        j[(4, 5)] = 1.0;
        let k = self.convention.matrix();
        let quarter = S_RIGID_BODY;
        let p = &self.physical;
        let torque_scale =
            -p.drag_coefficient * p.water_density_kg_m3 / (2.0 * p.added_inertia_kg_m2);
        for (i, kin) in kinematics.iter().enumerate() {
            let (rho, d, vr) = (kin.offset, kin.direction, kin.relative_velocity);
            let grad = flow.velocity_gradient(&kin.centre);
            let s_rho = quarter * rho;
            let mut dv = SMatrix::<f64, 2, 6>::zeros();
            dv.fixed_view_mut::<2, 2>(0, 0).copy_from(&(-grad));
            dv.fixed_view_mut::<2, 2>(0, 2).copy_from(&Matrix2::identity());
            dv.set_column(4, &(state.angular_velocity * (k * s_rho) - grad * s_rho));
            dv.set_column(5, &(k * rho));
            let q = cross(&d, &vr);
            let mut dq = SMatrix::<f64, 1, 6>::zeros();
            for c in 0..6 {
                dq[c] = d.x * dv[(1, c)] - d.y * dv[(0, c)];
            }
            dq[4] += cross(&(quarter * d), &vr);
            let sign = crate::plane::sign_or_zero(q);
            let dg = vr * (dq * sign) + dv * q.abs();
            let mut rows = j.fixed_view_mut::<2, 6>(2, 0);
            rows += dg * self.beta(i);
            let g = kin.regressor_column();
            let k_rho = k * rho;
            let mut torque = k_rho.transpose() * dg;
            torque[4] += g.dot(&(k * s_rho));
            let mut row = j.fixed_view_mut::<1, 6>(5, 0);
            row += torque * (torque_scale * self.rudders[i].area_m2);
        }
        j
    }

    /// The unfiltered regressor `G` of eq (10) for two rudders; see [`Self::two_rudder_dynamics`].
    pub fn regressor<F: Flow + ?Sized>(
        &self,
        state: &PlantState,
        flow: &F,
        phi: &[f64; 2],
    ) -> Matrix2<f64> {
        self.two_rudder_dynamics(state, flow, phi).2
    }

    /// Kinetic energy relative to a water velocity `u`: `½ m ‖ṗ − u‖² + ½ I ω²` (J).
    pub fn relative_kinetic_energy(&self, state: &PlantState, u: &V2) -> f64 {
        let p = &self.physical;
        0.5 * p.added_mass_kg * (state.velocity - u).norm_squared()
            + 0.5 * p.added_inertia_kg_m2 * state.angular_velocity.powi(2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flow::Uniform;
    use approx::assert_relative_eq;

    fn paper_drifter(convention: Convention) -> Drifter {
        Drifter {
            physical: Physical::table1(),
            rudders: vec![
                Rudder { area_m2: 0.105, centre_body_m: [-0.25, 0.0] },
                Rudder { area_m2: 0.095, centre_body_m: [0.25, 0.0] },
            ],
            convention,
        }
    }

    #[test]
    fn theta_star_follows_from_table1_as_in_eq21() {
        let theta = paper_drifter(Convention::AsPrinted).theta_star();
        assert_relative_eq!(theta.x, -4.2, max_relative = 1e-12);
        assert_relative_eq!(theta.y, -3.8, max_relative = 1e-12);
    }

    #[test]
    fn printed_j_is_minus_the_rigid_body_rotation() {
        assert_eq!(J_PRINTED, -S_RIGID_BODY);
        // dR/dθ = S R for every θ.
        let th = 0.7;
        let h = 1e-6;
        let d_r = (rotation(th + h) - rotation(th - h)) / (2.0 * h);
        assert_relative_eq!(d_r, S_RIGID_BODY * rotation(th), epsilon = 1e-9);
    }

    #[test]
    fn cross_product_form_equals_sine_of_angle_of_attack() {
        let d = paper_drifter(Convention::RigidBody);
        let state = PlantState {
            position: V2::zeros(),
            velocity: V2::new(0.1, -0.2),
            heading: 0.3,
            angular_velocity: 0.4,
        };
        let flow = Uniform { speed_m_s: 0.34 };
        let kin = d.rudder_kinematics(&state, &flow, 0, 1.2);
        let v = kin.relative_velocity;
        // eq (8) in the body frame, then |sin α| ‖v‖ v.
        let v1 = rotation(state.heading).transpose() * v;
        let alpha = v1.y.atan2(v1.x) - 1.2;
        let expected = alpha.sin().abs() * v.norm() * v;
        assert_relative_eq!(kin.regressor_column(), expected, epsilon = 1e-14);
        assert_relative_eq!(kin.angle_of_attack().sin().abs(), alpha.sin().abs(), epsilon = 1e-14);
    }

    #[test]
    fn small_initial_angle_of_attack_under_eq26_with_zero_heading() {
        // At rest in a 0.34 m/s flow along +y, the relative velocity points along −y; with
        // φ = π/2 ∓ 0.1 and θ = 0 the rudders meet it at |α| = 0.1 rad (Section 4).
        let d = paper_drifter(Convention::AsPrinted);
        let state = PlantState {
            position: V2::zeros(),
            velocity: V2::zeros(),
            heading: 0.0,
            angular_velocity: 0.0,
        };
        let flow = Uniform { speed_m_s: 0.34 };
        for (i, phi) in [std::f64::consts::FRAC_PI_2 - 0.1, std::f64::consts::FRAC_PI_2 + 0.1]
            .into_iter()
            .enumerate()
        {
            let kin = d.rudder_kinematics(&state, &flow, i, phi);
            assert_relative_eq!(kin.angle_of_attack().sin().abs(), 0.1f64.sin(), epsilon = 1e-12);
        }
    }
}
