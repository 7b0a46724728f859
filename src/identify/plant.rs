//! The scenario's drifter as a [`ParametricSystem`] in `Θ`, and the nuisance parameters (the
//! initial velocity and heading, the flow's speed) that can be estimated with it.

use nalgebra::DMatrix;

use super::error::IdentifyError;
use super::sensitivity::{integrate_sensitivities, ParametricSystem, SensitivitySample};
use crate::input::RudderInput;
use crate::model::{row, PlantState};
use crate::plane::V2;
use crate::scenario::{Scenario, ScenarioError};

/// The scenario's plant as a [`ParametricSystem`] in `Θ` (the rudder areas through eq (7)).
pub struct DrifterPlant<'a> {
    scenario: &'a Scenario,
    drifter: crate::model::Drifter,
    /// The rudder angles at the last time asked for: a sensitivity step evaluates the
    /// right-hand side several times at one instant, and a long logged schedule's table
    /// lookup is the costliest part of it.
    angles: std::cell::Cell<(f64, [f64; 2])>,
    /// The angles a closed loop has applied so far, read in place of the scenario's input.
    live: Option<AngleLog>,
}

/// Rudder angles logged as they are applied (linear between rows), shared between a closed loop
/// that appends to it and the estimators that integrate the plant under it.
pub type AngleLog = std::rc::Rc<std::cell::RefCell<crate::input::Table>>;

impl<'a> DrifterPlant<'a> {
    /// The plant of `scenario` at its own `Θ*`.
    pub fn new(scenario: &'a Scenario) -> Result<Self, ScenarioError> {
        scenario.validate()?;
        Ok(DrifterPlant {
            scenario,
            drifter: scenario.drifter(),
            angles: std::cell::Cell::new((f64::NAN, [0.0; 2])),
            live: None,
        })
    }

    /// The same plant with `Θ` set through the rudder areas (eq (7)), without copying or
    /// checking the scenario again; `None` if an area would not be positive.
    pub fn with_theta(&self, theta: &V2) -> Option<DrifterPlant<'a>> {
        let mut drifter = self.drifter.clone();
        for (i, beta) in [theta.x, theta.y].into_iter().enumerate() {
            drifter.rudders[i].area_m2 =
                crate::model::Drifter::area_for_beta(&drifter.physical, beta)?;
        }
        Some(DrifterPlant {
            scenario: self.scenario,
            drifter,
            angles: std::cell::Cell::new((f64::NAN, [0.0; 2])),
            live: self.live.clone(),
        })
    }

    /// Reads the rudder angles from `log` from now on instead of the scenario's input.
    pub fn follow(&mut self, log: AngleLog) {
        self.live = Some(log);
        self.angles.set((f64::NAN, [0.0; 2]));
    }

    /// `φ(t)` of the scenario's input.
    #[inline]
    fn rudder_angles(&self, t: f64) -> [f64; 2] {
        if let Some(log) = &self.live {
            // Not cached: the log grows between two calls at the same instant.
            let log = log.borrow();
            return [log.angle(0, t), log.angle(1, t)];
        }
        let (at, phi) = self.angles.get();
        if at == t {
            return phi;
        }
        let input = &self.scenario.input;
        let phi = [input.angle(0, t), input.angle(1, t)];
        self.angles.set((t, phi));
        phi
    }

    /// The plant state stored as `(p, ṗ, θ, ω)` in `x`.
    pub fn state(x: &[f64]) -> PlantState {
        PlantState {
            position: V2::new(x[0], x[1]),
            velocity: V2::new(x[2], x[3]),
            heading: x[4],
            angular_velocity: x[5],
        }
    }

    /// `f(t, x)` with `flow` in place of the scenario's.
    pub fn rhs_with_flow(&self, t: f64, x: &[f64], dx: &mut [f64], flow: &crate::flow::FlowConfig) {
        let s = Self::state(x);
        let phi = self.rudder_angles(t);
        let (p_ddot, theta_ddot, _) = self.drifter.two_rudder_dynamics(&s, flow, &phi);
        dx.copy_from_slice(&[
            s.velocity.x,
            s.velocity.y,
            p_ddot.x,
            p_ddot.y,
            s.angular_velocity,
            theta_ddot,
        ]);
    }

    /// The known initial state `(p, ṗ, θ, ω)(0)`.
    pub fn initial_state(&self) -> [f64; 6] {
        let i = &self.scenario.initial;
        [
            i.position_m[0],
            i.position_m[1],
            i.velocity_m_s[0],
            i.velocity_m_s[1],
            i.heading_rad,
            i.angular_velocity_rad_s,
        ]
    }
}

impl ParametricSystem for DrifterPlant<'_> {
    fn states(&self) -> usize {
        6
    }

    fn parameters(&self) -> usize {
        2
    }

    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.rhs_with_flow(t, x, dx, &self.scenario.flow);
    }

    /// [`crate::model::Drifter::two_rudder_state_jacobian`].
    fn d_state(&self, t: f64, x: &[f64], out: &mut [f64]) -> bool {
        let s = Self::state(x);
        let j =
            self.drifter.two_rudder_state_jacobian(&s, &self.scenario.flow, &self.rudder_angles(t));
        out.copy_from_slice(j.as_slice());
        true
    }

    /// Columns `(0, g_i, 0, (m/I) g_iᵀ K ρ_i)`.
    fn d_theta(&self, t: f64, x: &[f64]) -> DMatrix<f64> {
        let s = Self::state(x);
        let phi = self.rudder_angles(t);
        let mut out = DMatrix::zeros(6, 2);
        for (i, &angle) in phi.iter().enumerate() {
            let kin = self.drifter.rudder_kinematics(&s, &self.scenario.flow, i, angle);
            self.d_theta_column(&kin, out.column_mut(i).as_mut_slice());
        }
        out
    }

    /// `f`, `∂f/∂x` and `∂f/∂Θ` from one evaluation of each rudder's kinematics: the same
    /// numbers as [`Self::rhs`], [`Self::d_state`] and [`Self::d_theta`], which evaluate them
    /// once each (their sines and cosines were most of the work of a sensitivity step).
    fn derivatives(
        &self,
        t: f64,
        x: &[f64],
        dx: &mut [f64],
        jac: &mut [f64],
        d_theta: &mut [f64],
    ) -> bool {
        let s = Self::state(x);
        let phi = self.rudder_angles(t);
        let flow = &self.scenario.flow;
        let kin = self.drifter.two_rudder_kinematics(&s, flow, &phi);
        let (g0, g1) = (kin[0].regressor_column(), kin[1].regressor_column());
        let (p_ddot, theta_ddot) =
            self.drifter.accelerations_from_columns(&[(kin[0].offset, g0), (kin[1].offset, g1)]);
        dx.copy_from_slice(&[
            s.velocity.x,
            s.velocity.y,
            p_ddot.x,
            p_ddot.y,
            s.angular_velocity,
            theta_ddot,
        ]);
        d_theta.fill(0.0);
        for (i, k) in kin.iter().enumerate() {
            self.d_theta_column(k, &mut d_theta[6 * i..6 * (i + 1)]);
        }
        jac.copy_from_slice(self.drifter.two_rudder_state_jacobian_of(&s, flow, &kin).as_slice());
        true
    }
}

impl DrifterPlant<'_> {
    /// Rudder `i`'s column of `∂f/∂Θ`, `(0, g_i, 0, (m/I) g_iᵀ K ρ_i)`, into `out` (zeroed).
    fn d_theta_column(&self, kin: &crate::model::RudderKinematics, out: &mut [f64]) {
        let k = self.drifter.convention.matrix();
        let p = &self.drifter.physical;
        let g = kin.regressor_column();
        out[row::VELOCITY_X] = g.x;
        out[row::VELOCITY_Y] = g.y;
        out[row::TURN_RATE] = p.added_mass_kg / p.added_inertia_kg_m2 * g.dot(&(k * kin.offset));
    }
}

/// `(x, S)` of `scenario`'s plant at its own `Θ*` every `dt` from `dt` to `horizon_s` (the known
/// start at `t = 0` left out), integrated with `tolerances = (rtol, atol)`: the one integration
/// behind a bound, a design's score and a simulated record.
pub fn plant_sensitivities(
    scenario: &Scenario,
    dt: f64,
    horizon_s: f64,
    tolerances: (f64, f64),
) -> Result<Vec<SensitivitySample>, IdentifyError> {
    let plant = DrifterPlant::new(scenario)?;
    let (rtol, atol) = tolerances;
    let samples =
        integrate_sensitivities(&plant, &plant.initial_state(), dt, horizon_s, rtol, atol)?;
    Ok(samples.into_iter().skip(1).collect())
}

/// Which parts of the initial state are unknown and estimated with `Θ` (nuisance parameters).
/// The paper's setting, and the default everywhere, is [`Nuisance::NONE`]: the drifter starts at
/// rest with a known heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Nuisance {
    /// Both components of `ṗ(0)`.
    pub initial_velocity: bool,
    /// `θ(0)`.
    pub initial_heading: bool,
    /// The flow's speed: the parabolic profile's peak speed, or the uniform speed (its shape and
    /// the river's width stay known).
    pub flow_speed: bool,
}

impl Nuisance {
    /// Nothing but `Θ` is estimated.
    pub const NONE: Nuisance =
        Nuisance { initial_velocity: false, initial_heading: false, flow_speed: false };

    /// Number of nuisance parameters: the freed initial values, then the flow speed.
    pub fn count(&self) -> usize {
        self.states().len() + usize::from(self.flow_speed)
    }

    /// State indices of the freed initial values, in parameter order after `β_1, β_2` (the flow
    /// speed, if freed, comes after them).
    pub fn states(&self) -> Vec<usize> {
        let mut v = Vec::new();
        if self.initial_velocity {
            v.extend([row::VELOCITY_X, row::VELOCITY_Y]);
        }
        if self.initial_heading {
            v.push(row::HEADING);
        }
        v
    }

    /// The scenario's own values of the nuisance parameters, in parameter order: the freed
    /// initial values ([`Nuisance::states`]), then the flow speed.
    pub fn values_of(&self, scenario: &Scenario) -> Vec<f64> {
        let i = &scenario.initial;
        let mut v: Vec<f64> = self
            .states()
            .into_iter()
            .map(|r| match r {
                row::VELOCITY_X => i.velocity_m_s[0],
                row::VELOCITY_Y => i.velocity_m_s[1],
                _ => i.heading_rad,
            })
            .collect();
        if self.flow_speed {
            v.push(scenario.flow.speed_m_s());
        }
        v
    }

    /// `scenario` with the nuisance parameters set to `values` (parameter order, as
    /// [`Nuisance::values_of`] gives them); `None` if a value is not finite or missing.
    pub fn apply(&self, scenario: &mut Scenario, values: &[f64]) -> Option<()> {
        let free = self.states();
        if values.len() != self.count() || !values.iter().all(|v| v.is_finite()) {
            return None;
        }
        for (&r, &v) in free.iter().zip(values) {
            match r {
                row::VELOCITY_X => scenario.initial.velocity_m_s[0] = v,
                row::VELOCITY_Y => scenario.initial.velocity_m_s[1] = v,
                _ => scenario.initial.heading_rad = v,
            }
        }
        if self.flow_speed {
            scenario.flow = scenario.flow.with_speed(values[free.len()]);
        }
        Some(())
    }

    /// A short name, e.g. `initial-velocity+initial-heading` (`none` for [`Nuisance::NONE`]).
    pub fn name(&self) -> String {
        let mut parts = Vec::new();
        if self.initial_velocity {
            parts.push("initial-velocity");
        }
        if self.initial_heading {
            parts.push("initial-heading");
        }
        if self.flow_speed {
            parts.push("flow-speed");
        }
        if parts.is_empty() {
            "none".into()
        } else {
            parts.join("+")
        }
    }
}

/// The plant with parameters `(β_1, β_2, freed initial values…, [flow speed])`: the
/// sensitivities to the freed initial values start as unit columns and have `∂f/∂(initial
/// value)` zero; the flow speed's column starts at zero and has `∂f/∂(speed)` by a central
/// difference of the right-hand side over the speed (the flow is linear in it).
pub struct WithInitialState<'a> {
    /// The plant.
    pub plant: DrifterPlant<'a>,
    /// State indices freed ([`Nuisance::states`]).
    pub free: Vec<usize>,
    /// Whether the flow speed is a parameter (the last one).
    pub flow_speed: bool,
}

impl<'a> WithInitialState<'a> {
    /// The plant of `scenario` with the parameters of `nuisance`.
    pub fn new(scenario: &'a Scenario, nuisance: Nuisance) -> Result<Self, ScenarioError> {
        Ok(WithInitialState {
            plant: DrifterPlant::new(scenario)?,
            free: nuisance.states(),
            flow_speed: nuisance.flow_speed,
        })
    }
}

impl WithInitialState<'_> {
    /// `S(0)`: zero for `Θ`, a unit column for each freed initial value.
    pub fn initial_sensitivity(&self) -> DMatrix<f64> {
        let mut s0 = DMatrix::zeros(6, self.parameters());
        for (j, &r) in self.free.iter().enumerate() {
            s0[(r, 2 + j)] = 1.0;
        }
        s0
    }
}

impl ParametricSystem for WithInitialState<'_> {
    fn states(&self) -> usize {
        6
    }
    fn parameters(&self) -> usize {
        2 + self.free.len() + usize::from(self.flow_speed)
    }
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.plant.rhs(t, x, dx);
    }
    fn d_state(&self, t: f64, x: &[f64], out: &mut [f64]) -> bool {
        self.plant.d_state(t, x, out)
    }
    fn d_theta(&self, t: f64, x: &[f64]) -> DMatrix<f64> {
        let p = self.parameters();
        let mut out = DMatrix::zeros(6, p);
        out.view_mut((0, 0), (6, 2)).copy_from(&self.plant.d_theta(t, x));
        if self.flow_speed {
            self.flow_speed_column(t, x, out.column_mut(p - 1).as_mut_slice());
        }
        out
    }
    /// The plant's fused [`ParametricSystem::derivatives`], with the nuisance columns.
    fn derivatives(
        &self,
        t: f64,
        x: &[f64],
        dx: &mut [f64],
        jac: &mut [f64],
        d_theta: &mut [f64],
    ) -> bool {
        let closed_form = self.plant.derivatives(t, x, dx, jac, &mut d_theta[..12]);
        d_theta[12..].fill(0.0);
        if self.flow_speed {
            let p = self.parameters();
            self.flow_speed_column(t, x, &mut d_theta[6 * (p - 1)..]);
        }
        closed_form
    }
}

impl WithInitialState<'_> {
    /// `∂f/∂(flow speed)` by a central difference over the speed, into `out`.
    fn flow_speed_column(&self, t: f64, x: &[f64], out: &mut [f64]) {
        let speed = self.plant.scenario.flow.speed_m_s();
        let h = 1e-6 * speed.abs().max(1e-3);
        let (mut up, mut down) = ([0.0; 6], [0.0; 6]);
        let flow = &self.plant.scenario.flow;
        self.plant.rhs_with_flow(t, x, &mut up, &flow.with_speed(speed + h));
        self.plant.rhs_with_flow(t, x, &mut down, &flow.with_speed(speed - h));
        for i in 0..6 {
            out[i] = (up[i] - down[i]) / (2.0 * h);
        }
    }
}

/// The plant alone, with no parameters: its sensitivity integration is the plant's own (a
/// sigma point of the unscented filter, a response of the motion-modes map).
pub struct PlantOnly<'a>(pub DrifterPlant<'a>);

impl ParametricSystem for PlantOnly<'_> {
    fn states(&self) -> usize {
        6
    }
    fn parameters(&self) -> usize {
        0
    }
    fn rhs(&self, t: f64, x: &[f64], dx: &mut [f64]) {
        self.0.rhs(t, x, dx);
    }
    fn d_theta(&self, _t: f64, _x: &[f64]) -> DMatrix<f64> {
        DMatrix::zeros(6, 0)
    }
    /// `f` alone: without parameters the sensitivity equations are empty.
    fn derivatives(&self, t: f64, x: &[f64], dx: &mut [f64], _: &mut [f64], _: &mut [f64]) -> bool {
        self.0.rhs(t, x, dx);
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Case;

    /// The fused evaluation gives exactly the numbers of the three separate ones, for the plant
    /// and with every nuisance parameter freed, at states away from rest in both flows (so
    /// that the sensitivities, the estimators and every committed result do not depend on
    /// which path computed them).
    #[test]
    fn fused_derivatives_are_the_separate_ones_bit_for_bit() {
        let nuisance = Nuisance { initial_velocity: true, initial_heading: true, flow_speed: true };
        for case in Case::ALL {
            let s = Scenario::paper(case);
            let plant = DrifterPlant::new(&s).unwrap();
            let full = WithInitialState::new(&s, nuisance).unwrap();
            let x = [0.3, -1.2, 0.05, 0.21, 0.7, -0.03];
            for t in [0.0, 1.7, 12.25] {
                for sys in [&plant as &dyn ParametricSystem, &full] {
                    let (n, p) = (sys.states(), sys.parameters());
                    let (mut dx, mut jac, mut dth) =
                        (vec![0.0; n], vec![0.0; n * n], vec![1.0; n * p]);
                    let closed = sys.derivatives(t, &x, &mut dx, &mut jac, &mut dth);
                    let (mut dx1, mut jac1) = (vec![0.0; n], vec![0.0; n * n]);
                    sys.rhs(t, &x, &mut dx1);
                    assert_eq!(closed, sys.d_state(t, &x, &mut jac1));
                    assert_eq!(dx, dx1, "{case:?} f at t = {t}");
                    assert_eq!(jac, jac1, "{case:?} ∂f/∂x at t = {t}");
                    assert_eq!(dth, sys.d_theta(t, &x).as_slice(), "{case:?} ∂f/∂Θ at t = {t}");
                }
            }
        }
    }
}
