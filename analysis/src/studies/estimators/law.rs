//! The laws of the comparison: the core's, with their defaults, and the finite-time
//! post-processor on the paper's law; and the noise levels they are run at.

use drifter::measurement::{Measurement, Sampled};
use drifter::scenario::{Case, EstimatorConfig, Scenario};
use drifter::sweep::{
    superposition_basis, superposition_basis_for_reading, superposition_basis_joint, Basis,
};

use crate::error::{Error, Result};

/// Noise levels, as multiples of the default GNSS/IMU standard deviations
/// ([`Sampled::gnss_imu`]); 0 is the sampled measurement without noise.
pub const NOISE_LEVELS: [f64; 5] = [0.0, 0.001, 0.01, 0.1, 1.0];
/// The default noise level (1 × the GNSS/IMU defaults).
pub const DEFAULT_NOISE: f64 = 1.0;
/// Factors applied to each law's main gain in the sensitivity study.
pub const GAIN_FACTORS: [f64; 2] = [0.1, 10.0];
/// Half-width of the band for "enter and stay", as a distance from `Θ*` (ten times the ball of
/// eq (27)). The paper has no such criterion; with noise the ball may never be reached for good,
/// and 0.1 is still 2.5 % of `‖Θ*‖`.
pub const BAND: f64 = 0.1;
/// Gate `η` of the finite-time post-processor: `σ_min(I − M) ≥ η`.
pub const POST_PROCESSOR_GATE: f64 = 1e-2;

/// A law of the comparison: one of the core's, or the finite-time post-processor applied to
/// the paper's law (superposition engine only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Law {
    /// A core estimator.
    Native(EstimatorConfig),
    /// `(I − M)⁻¹ c` on top of this law ([`Basis::finite_time_post_processed`]).
    PostProcessed(EstimatorConfig),
}

impl Law {
    /// Every law with its defaults: the core's, then the post-processed baseline.
    pub fn all() -> Vec<Law> {
        let mut laws: Vec<Law> =
            EstimatorConfig::all_defaults().into_iter().map(Law::Native).collect();
        laws.push(Law::PostProcessed(EstimatorConfig::all_defaults()[0]));
        laws
    }

    /// Kebab-case name, used in file names.
    pub fn name(&self) -> String {
        match self {
            Law::Native(e) => e.name().to_string(),
            Law::PostProcessed(e) => format!("{}-post-processed", e.name()),
        }
    }

    /// Readable name for figures and tables.
    pub fn label(&self) -> String {
        match self {
            Law::Native(e) => e.label().to_string(),
            Law::PostProcessed(_) => "gradient + (I − M)⁻¹c".to_string(),
        }
    }

    /// The underlying core law.
    pub fn estimator(&self) -> EstimatorConfig {
        match self {
            Law::Native(e) | Law::PostProcessed(e) => *e,
        }
    }

    /// The same law with its main gain scaled.
    pub fn scaled(&self, factor: f64) -> Law {
        match self {
            Law::Native(e) => Law::Native(e.with_main_gain_scaled(factor)),
            Law::PostProcessed(e) => Law::PostProcessed(e.with_main_gain_scaled(factor)),
        }
    }

    /// The paper's scenario for `case` with this law and `measurement`.
    pub fn scenario(&self, case: Case, measurement: Measurement) -> Scenario {
        let mut s = Scenario::paper(case);
        s.estimator = self.estimator();
        s.measurement = measurement;
        s
    }

    /// The superposition basis of this law for `s` (whose estimator must be this law's).
    pub fn basis(&self, s: &Scenario) -> Result<Basis> {
        Ok(match self {
            Law::Native(_) => superposition_basis(s).map_err(Error::of(s.name.clone()))?,
            // The post-processed estimate jumps where its gate opens: located only to a sample,
            // so on the joint integration's finer ones.
            Law::PostProcessed(_) => superposition_basis_joint(s)
                .map_err(Error::of(s.name.clone()))?
                .finite_time_post_processed(POST_PROCESSOR_GATE),
        })
    }

    /// [`Law::basis`] for reading `Θ(t)` at chosen times only, never for an entry search: a
    /// native law through [`superposition_basis_for_reading`] (the split integration also under
    /// a sampled measurement).
    pub fn basis_for_reading(&self, s: &Scenario) -> Result<Basis> {
        match self {
            Law::Native(_) => superposition_basis_for_reading(s).map_err(Error::of(s.name.clone())),
            Law::PostProcessed(_) => self.basis(s),
        }
    }
}

/// The measurement at noise level `level` with seed `seed` ([`NOISE_LEVELS`]).
pub fn measurement(level: f64, seed: u64) -> Measurement {
    Measurement::Sampled(Sampled::gnss_imu(seed).scaled(level))
}

/// Names of every law, in the comparison's order.
pub fn law_names() -> Vec<String> {
    Law::all().iter().map(Law::name).collect()
}
