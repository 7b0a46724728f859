//! Scenarios: every parameter of one simulation case, as data (serde, TOML).
//!
//! [`Scenario::paper`] gives the paper's four cases ([`Case`]). Values the paper states carry
//! their equation or table number; values it does not state are named fields whose doc comments
//! say so and why the chosen value is used. [`Scenario::from_toml_str`] rejects unknown keys,
//! and [`Scenario::validate`] rejects values outside their domain with an error naming the field.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use thiserror::Error;

pub use crate::estimator::EstimatorConfig;
use crate::estimator::NormalizedGradient;
use crate::filter::Lambda;
use crate::flow::{FlowConfig, OutsideBanks, Parabolic, Uniform};
use crate::input::{Constant, InputConfig, Sinusoidal};
use crate::measurement::Measurement;
use crate::model::{Convention, Drifter, Physical, Rudder};
use crate::plane::V2;
use crate::regression::{Outputs, Regression};
use crate::validate::{
    all_finite, finite, invalid, multiple_of, non_negative, positive, FieldError,
};

/// What went wrong with a scenario.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ScenarioError {
    /// The TOML text could not be read into a scenario (syntax, unknown key, wrong type).
    #[error("scenario TOML: {0}")]
    Parse(String),
    /// A field holds a value outside its domain.
    #[error("scenario field `{field}`: {message}")]
    Invalid {
        /// Dotted path of the field, e.g. `physical.added_mass_kg`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// An unknown case name.
    #[error("unknown case `{0}`; expected one of parabolic-constant, parabolic-sinusoidal, uniform-constant, uniform-sinusoidal")]
    UnknownCase(String),
}

impl From<FieldError> for ScenarioError {
    fn from(e: FieldError) -> Self {
        ScenarioError::Invalid { field: e.field, message: e.message }
    }
}

/// Position, velocity, heading and turn rate at `t = 0`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialState {
    /// `p⁰(0)`, m. Section 4: `[0, 0]`.
    #[serde(deserialize_with = "crate::validate::exactly")]
    pub position_m: [f64; 2],
    /// `ṗ⁰(0)`, m/s. Section 4: `[0, 0]`.
    #[serde(deserialize_with = "crate::validate::exactly")]
    pub velocity_m_s: [f64; 2],
    /// `θ(0)`, rad. The paper does not state it. `0` aligns the body's second axis with the
    /// river, so that the rudder angles of eq (26) (`π/2 ∓ 0.1` from the first body axis) meet
    /// the oncoming relative flow at the small angle of attack (0.1 rad) that Section 4
    /// describes.
    pub heading_rad: f64,
    /// `ω(0)`, rad/s. Section 4: `0`.
    pub angular_velocity_rad_s: f64,
}

/// Bounds of the grid of initial estimates for convergence maps (eqs (22)–(23) give the
/// paper's), `[lo, hi]` per parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridBounds {
    /// `β1_0` from `lo` to `hi`.
    #[serde(deserialize_with = "crate::validate::exactly")]
    pub beta1: [f64; 2],
    /// `β2_0` from `lo` to `hi`.
    #[serde(deserialize_with = "crate::validate::exactly")]
    pub beta2: [f64; 2],
}

/// The convergence test of eq (27) and the failure rule of Section 4.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConvergenceCriterion {
    /// Radius of the ball around `Θ*` in the Euclidean norm (eq (27): 0.01).
    pub threshold: f64,
    /// Time by which the estimate must have entered the ball, s (Section 4: 30).
    pub horizon_s: f64,
}

/// Explicit Runge–Kutta methods with error control and dense output (from `ode_solvers`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Dormand–Prince 8(5,3) with 7th-order dense output.
    Dop853,
    /// Dormand–Prince 5(4) with 4th-order dense output.
    Dopri5,
}

/// Integrator settings (the paper gives none).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorConfig {
    /// Runge–Kutta pair.
    pub method: Method,
    /// Relative tolerance per component.
    pub rtol: f64,
    /// Absolute tolerance per component.
    pub atol: f64,
    /// Spacing of the dense-output samples, s. Convergence times are located between samples
    /// by Hermite interpolation, so this sets the record's resolution, not the accuracy of `t₁`.
    pub output_interval_s: f64,
    /// Largest number of steps before the run is reported as failed.
    pub max_steps: u32,
}

/// One of the paper's four flow × input cases (Figs 3–6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Case {
    /// Fig 3: parabolic flow, eq (26).
    ParabolicConstant,
    /// Fig 4: parabolic flow, eq (28).
    ParabolicSinusoidal,
    /// Fig 5: uniform flow, eq (26).
    UniformConstant,
    /// Fig 6: uniform flow, eq (28).
    UniformSinusoidal,
}

impl Case {
    /// All four, in the paper's figure order.
    pub const ALL: [Case; 4] = [
        Case::ParabolicConstant,
        Case::ParabolicSinusoidal,
        Case::UniformConstant,
        Case::UniformSinusoidal,
    ];

    /// Kebab-case name, e.g. `parabolic-constant`.
    pub fn name(self) -> &'static str {
        match self {
            Case::ParabolicConstant => "parabolic-constant",
            Case::ParabolicSinusoidal => "parabolic-sinusoidal",
            Case::UniformConstant => "uniform-constant",
            Case::UniformSinusoidal => "uniform-sinusoidal",
        }
    }

    /// The paper figure that shows this case's convergence map.
    pub fn paper_figure(self) -> u32 {
        match self {
            Case::ParabolicConstant => 3,
            Case::ParabolicSinusoidal => 4,
            Case::UniformConstant => 5,
            Case::UniformSinusoidal => 6,
        }
    }
}

impl fmt::Display for Case {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Case {
    type Err = ScenarioError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Case::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| ScenarioError::UnknownCase(s.to_string()))
    }
}

/// Everything one simulation needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name used in provenance, e.g. `paper/parabolic-constant`.
    pub name: String,
    /// Table 1 constants.
    pub physical: Physical,
    /// The rudders: areas from Table 1; centres not given by the paper.
    ///
    /// The `paper` preset places the two rudder centres side by side across the body, on the
    /// first body axis at ∓0.265 m (0.53 m apart, symmetric about the centre of mass). The
    /// paper's text gives no positions. A lateral pair is the arrangement that lets the two
    /// rudders sample different water speeds in a sheared (parabolic) flow, which is how the
    /// drifter of Gaskell and Tan (2020) steers; the spacing and direction of the pair are the
    /// values that `drifter reproduce` finds by fitting the paper's two reported mean
    /// convergence times (section 3 of `analysis/REPRODUCTION.md`, which also scans the choice).
    pub rudders: Vec<Rudder>,
    /// Matrix used for `J` in eqs (2) and (6). The `paper` preset uses
    /// [`Convention::RigidBody`], for two reasons. It is the only form in which `v_{i,c}` is the
    /// velocity of the rudder centre (the printed `J` flips the sign of the rotational term, see
    /// [`crate::model`]). And with the printed form and the preset's geometry the drifter keeps
    /// its initial heading under parabolic flow, so both rudders see the same relative flow, the
    /// regressor stays rank one and most initial estimates never converge, which contradicts the
    /// paper's own report that no parabolic-flow estimate fails (Section 4.1). (The printed form
    /// behaves almost like the rigid-body one with the two rudders swapped; the reproduction
    /// report shows both.) Set `convention = "as-printed"` to simulate the equations exactly as
    /// printed.
    pub convention: Convention,
    /// River flow.
    pub flow: FlowConfig,
    /// Rudder angles.
    pub input: InputConfig,
    /// State at `t = 0`.
    pub initial: InitialState,
    /// `Λ(s)` of eq (11).
    pub filter: Lambda,
    /// The range `[lo, hi]` every rudder angle must stay in, rad (same reference as the angles:
    /// from the first body axis). The paper gives no limits, and its inputs swing by ±0.2 rad
    /// about π/2. The default `[0, π]` admits every orientation of the rudder's plane once
    /// (a plane at φ and at φ + π is the same plane), so it restricts nothing physical; a
    /// scenario for a real servo narrows it. Written to TOML only when it differs.
    #[serde(default = "full_turn", skip_serializing_if = "is_full_turn")]
    pub rudder_limits_rad: [f64; 2],
    /// Adaptation law.
    pub estimator: EstimatorConfig,
    /// What the filters are driven by. The paper assumes the exact state
    /// ([`Measurement::Exact`], the default when the key is absent).
    #[serde(default)]
    pub measurement: Measurement,
    /// Which regressions the law learns from: eq (13)'s translational one (the paper's, the
    /// default when the section is absent), the angular one of eq (6), or both
    /// ([`crate::regression`]). Written to TOML only when it differs from the paper's.
    #[serde(default, skip_serializing_if = "Regression::is_paper")]
    pub regression: Regression,
    /// `Θ0` for a single simulation (sweeps replace it). The paper does not show single runs;
    /// the default is the grid corner `(−4.7, −4.3)` of eqs (22)–(23), the farthest point from
    /// `Θ*` on the grid's diagonal.
    #[serde(deserialize_with = "crate::validate::exactly")]
    pub initial_estimate: [f64; 2],
    /// Eq (27) and the 30-s rule.
    pub convergence: ConvergenceCriterion,
    /// The grid of initial estimates of this scenario's maps. The paper gives eqs (22)–(23),
    /// a box of ±0.5 around its `Θ*`; when the key is absent (as in the presets) a scenario
    /// whose `Θ*` is the paper's uses exactly that box, and any other scenario the box
    /// `Θ*_i ± max(0.5, 0.125 |Θ*_i|)` around its own `Θ*` (the paper's half-width, widened in
    /// proportion for larger drag), so that `Θ*` always lies inside its map.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid: Option<GridBounds>,
    /// Numerical integration.
    pub integrator: IntegratorConfig,
}

/// The default rudder limits `[0, π]`.
pub fn full_turn() -> [f64; 2] {
    [0.0, std::f64::consts::PI]
}

fn is_full_turn(l: &[f64; 2]) -> bool {
    *l == full_turn()
}

impl Scenario {
    /// The paper's scenario for one of its four cases.
    pub fn paper(case: Case) -> Scenario {
        let flow = match case {
            Case::ParabolicConstant | Case::ParabolicSinusoidal => {
                FlowConfig::Parabolic(Parabolic {
                    peak_speed_m_s: 0.68,
                    width_m: 4.0,
                    centreline_x_m: 0.0,
                    outside_banks: OutsideBanks::Still,
                })
            }
            Case::UniformConstant | Case::UniformSinusoidal => {
                FlowConfig::Uniform(Uniform { speed_m_s: 0.34 })
            }
        };
        let input = match case {
            Case::ParabolicConstant | Case::UniformConstant => {
                InputConfig::Constant(Constant::eq26())
            }
            Case::ParabolicSinusoidal | Case::UniformSinusoidal => {
                InputConfig::Sinusoidal(Sinusoidal::eq28())
            }
        };
        Scenario {
            name: format!("paper/{}", case.name()),
            physical: Physical::table1(),
            rudders: vec![
                Rudder { area_m2: 0.105, centre_body_m: [-0.265, 0.0] },
                Rudder { area_m2: 0.095, centre_body_m: [0.265, 0.0] },
            ],
            convention: Convention::RigidBody,
            flow,
            input,
            initial: InitialState {
                position_m: [0.0, 0.0],
                velocity_m_s: [0.0, 0.0],
                heading_rad: 0.0,
                angular_velocity_rad_s: 0.0,
            },
            filter: Lambda::eq25(),
            rudder_limits_rad: full_turn(),
            estimator: EstimatorConfig::NormalizedGradient(NormalizedGradient::eq24()),
            measurement: Measurement::Exact,
            regression: Regression::default(),
            initial_estimate: [-4.7, -4.3],
            convergence: ConvergenceCriterion { threshold: 0.01, horizon_s: 30.0 },
            grid: None,
            integrator: IntegratorConfig {
                method: Method::Dop853,
                rtol: 1e-10,
                atol: 1e-12,
                output_interval_s: 1e-3,
                max_steps: 1_000_000,
            },
        }
    }

    /// Reads a scenario from TOML and validates it.
    pub fn from_toml_str(text: &str) -> Result<Scenario, ScenarioError> {
        let de =
            toml::Deserializer::parse(text).map_err(|e| ScenarioError::Parse(e.to_string()))?;
        // The dotted path of the offending field (e.g. `rudders[1].area_m2`) leads the message.
        let s: Scenario = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            ScenarioError::Parse(match path.as_str() {
                "" | "." => e.inner().to_string(),
                p => format!("field `{p}`: {}", e.inner()),
            })
        })?;
        s.validate()?;
        Ok(s)
    }

    /// The scenario as TOML, every field written out.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// The drifter model of this scenario.
    pub fn drifter(&self) -> Drifter {
        Drifter {
            physical: self.physical,
            rudders: self.rudders.clone(),
            convention: self.convention,
        }
    }

    /// `Θ*` of eq (14), derived from the physical parameters (eq (7)).
    pub fn theta_star(&self) -> V2 {
        self.drifter().theta_star()
    }

    /// `Θ0` as a vector.
    pub fn initial_estimate(&self) -> V2 {
        V2::new(self.initial_estimate[0], self.initial_estimate[1])
    }

    /// The box of initial estimates of this scenario's maps: its own [`Scenario::grid`], the
    /// paper's eqs (22)–(23) when its `Θ*` is the paper's, and otherwise `Θ*` ± max(0.5, |Θ*|/8)
    /// per parameter.
    pub fn initial_estimate_bounds(&self) -> GridBounds {
        if let Some(b) = self.grid {
            return b;
        }
        let star = self.theta_star();
        let paper = Scenario::paper(Case::ParabolicConstant).theta_star();
        if (star - paper).norm() < 1e-9 {
            return GridBounds { beta1: [-4.7, -3.7], beta2: [-4.3, -3.3] };
        }
        let half = |x: f64| 0.5f64.max(0.125 * x.abs());
        GridBounds {
            beta1: [star.x - half(star.x), star.x + half(star.x)],
            beta2: [star.y - half(star.y), star.y + half(star.y)],
        }
    }

    /// True for exactly the name of a preset, `paper/CASE`.
    pub fn has_preset_name(&self) -> bool {
        self.name.strip_prefix("paper/").is_some_and(|c| c.parse::<Case>().is_ok())
    }

    /// A scenario may carry a preset's name (`paper/CASE`) only if it is that preset, so that
    /// no output of an edited drifter is labelled as the paper's case.
    pub fn check_reserved_name(&self) -> Result<(), ScenarioError> {
        if !self.has_preset_name() {
            return Ok(());
        }
        let case = self.name.trim_start_matches("paper/");
        if case.parse::<Case>().is_ok_and(|c| Scenario::paper(c) == *self) {
            return Ok(());
        }
        Err(ScenarioError::Invalid {
            field: "name".into(),
            message: format!(
                "`name = \"{}\"` is reserved for the unedited preset, and this scenario differs from it; give your drifter its own name (e.g. `drifter scenario --case {case} --name my-drifter`)",
                self.name
            ),
        })
    }

    /// Checks every field's domain; the error names the first offending field.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        Ok(self.check_fields()?)
    }

    fn check_fields(&self) -> Result<(), FieldError> {
        // The name labels every table's provenance comment and every result file: a control
        // character (a line break above all) would end a comment line or break its TOML.
        if let Some(c) = self.name.chars().find(|c| c.is_control()) {
            return invalid(
                "name",
                format!("must be one line of printable text, got the control character {c:?}"),
            );
        }
        let p = &self.physical;
        positive("physical.drag_coefficient", p.drag_coefficient)?;
        positive("physical.water_density_kg_m3", p.water_density_kg_m3)?;
        positive("physical.added_mass_kg", p.added_mass_kg)?;
        positive("physical.added_inertia_kg_m2", p.added_inertia_kg_m2)?;
        if self.rudders.len() != 2 {
            return invalid(
                "rudders",
                format!(
                    "the estimator of eqs (13)–(20) has one parameter per rudder and is built for two rudders, got {}",
                    self.rudders.len()
                ),
            );
        }
        for (i, r) in self.rudders.iter().enumerate() {
            positive(&format!("rudders[{i}].area_m2"), r.area_m2)?;
            for (k, c) in r.centre_body_m.iter().enumerate() {
                finite(&format!("rudders[{i}].centre_body_m[{k}]"), *c)?;
            }
        }
        match &self.flow {
            FlowConfig::Parabolic(f) => {
                non_negative("flow.peak_speed_m_s", f.peak_speed_m_s)?;
                positive("flow.width_m", f.width_m)?;
                finite("flow.centreline_x_m", f.centreline_x_m)?;
            }
            FlowConfig::Uniform(f) => finite("flow.speed_m_s", f.speed_m_s)?,
        }
        self.input.validate(self.rudders.len(), self.rudder_limits_rad)?;
        let i = &self.initial;
        all_finite("initial.position_m", &i.position_m)?;
        all_finite("initial.velocity_m_s", &i.velocity_m_s)?;
        finite("initial.heading_rad", i.heading_rad)?;
        finite("initial.angular_velocity_rad_s", i.angular_velocity_rad_s)?;
        finite("filter.lambda1", self.filter.lambda1)?;
        finite("filter.lambda2", self.filter.lambda2)?;
        if !self.filter.is_hurwitz() {
            return invalid(
                "filter",
                format!(
                    "Λ(s) = s² + {} s + {} has a root with non-negative real part; λ1 and λ2 must both be positive (eq (11))",
                    self.filter.lambda1, self.filter.lambda2
                ),
            );
        }
        positive("integrator.output_interval_s", self.integrator.output_interval_s)?;
        self.estimator.validate(self.integrator.output_interval_s)?;
        self.regression.validate()?;
        if self.regression.outputs != Outputs::Translational
            && matches!(self.estimator, EstimatorConfig::Longitudinal(_))
        {
            return invalid(
                "regression.outputs",
                format!(
                    "the longitudinal law adapts on the along-river position only; it needs outputs = \"translational\", got \"{}\"",
                    self.regression.outputs.name()
                ),
            );
        }
        if let Measurement::Sampled(m) = &self.measurement {
            positive("measurement.rate_hz", m.rate_hz)?;
            non_negative("measurement.position_sigma_m", m.position_sigma_m)?;
            non_negative("measurement.velocity_sigma_m_s", m.velocity_sigma_m_s)?;
            non_negative("measurement.heading_sigma_rad", m.heading_sigma_rad)?;
            non_negative(
                "measurement.angular_velocity_sigma_rad_s",
                m.angular_velocity_sigma_rad_s,
            )?;
            multiple_of("measurement.rate_hz", m.period_s(), self.integrator.output_interval_s)?;
        }
        all_finite("initial_estimate", &self.initial_estimate)?;
        if let Some(g) = &self.grid {
            for (name, [lo, hi]) in [("grid.beta1", g.beta1), ("grid.beta2", g.beta2)] {
                all_finite(name, &[lo, hi])?;
                if lo >= hi {
                    return invalid(name, format!("lo must be below hi, got [{lo}, {hi}]"));
                }
            }
        }
        positive("convergence.threshold", self.convergence.threshold)?;
        positive("convergence.horizon_s", self.convergence.horizon_s)?;
        let g = &self.integrator;
        positive("integrator.rtol", g.rtol)?;
        positive("integrator.atol", g.atol)?;
        positive("integrator.output_interval_s", g.output_interval_s)?;
        if g.output_interval_s > self.convergence.horizon_s {
            return invalid(
                "integrator.output_interval_s",
                format!("must not exceed the horizon ({} s)", self.convergence.horizon_s),
            );
        }
        if g.max_steps == 0 {
            return invalid("integrator.max_steps", "must be at least 1".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
