//! The one list of adaptation laws, and what every law tells the rest of the project about
//! itself ([`Law`]).
//!
//! [`for_each_law!`](crate::for_each_law) holds the list. From it come the scenario's
//! [`EstimatorConfig`] (one variant per law, tagged by the law's name in TOML), its delegating
//! methods, and (in the simulation layer) the dispatch macro `with_estimator!` that fixes each
//! law's state dimension at compile time. Adding a law therefore touches three files: its own module (the equations,
//! `impl Estimator`, `impl Law`), the `pub mod` line of `estimator/mod.rs`, and one line of the
//! list below. Everything else (tables, figures, the `drifter laws` listing, the Makefile and
//! the estimator comparison) reads the list.

use serde::{Deserialize, Serialize};

use super::shape::Estimator;
use crate::validate::FieldError;

/// What the rest of the project needs to know of a law besides its equations.
pub trait Law: Estimator + Copy {
    /// Readable name for figures and tables, e.g. `DREM`.
    const LABEL: &'static str;
    /// What the equations were checked against (the literature, a closed form, a test).
    const REFERENCE: &'static str;
    /// The constants other than the main gain, in words, e.g. `β = 1 1/s`.
    fn constants(&self) -> String;
    /// The documented defaults (the gain that multiplies the regressor information is the
    /// paper's `Γ = 5·10⁵` of eq (24) in every law).
    fn defaults() -> Self;
    /// Field name(s) of the main gain (the one the gain sensitivity scales).
    const MAIN_GAIN: &'static str;
    /// The main gain's field.
    fn main_gain_mut(&mut self) -> &mut f64;
    /// Multiplies the main gain by `factor` in place; laws whose other constants are tied to
    /// it (or that have several such gains) scale those too.
    fn scale_main_gain(&mut self, factor: f64) {
        *self.main_gain_mut() *= factor;
    }
    /// The main gain: its field name(s) and value.
    fn main_gain(&self) -> (&'static str, f64) {
        let mut x = *self;
        (Self::MAIN_GAIN, *x.main_gain_mut())
    }
    /// The same law with its main gain multiplied by `factor`.
    fn with_main_gain_scaled(&self, factor: f64) -> Self {
        let mut x = *self;
        x.scale_main_gain(factor);
        x
    }
    /// Checks the parameters; the field is named relative to `estimator.` (e.g. `gain`).
    /// `output_interval_s` is the integrator's sampling interval, for laws with jumps.
    fn validate(&self, output_interval_s: f64) -> Result<(), FieldError>;
}

/// Calls the macro `$callback` with `{ args }` and then every law as `Variant: Type`, in the
/// order of the project's tables (the paper's law first).
#[macro_export]
#[doc(hidden)]
macro_rules! for_each_law {
    ($callback:ident { $($args:tt)* }) => {
        $crate::$callback! { { $($args)* }
            NormalizedGradient: $crate::estimator::NormalizedGradient,
            LeastSquares: $crate::estimator::LeastSquares,
            HighOrderTuner: $crate::estimator::HighOrderTuner,
            Drem: $crate::estimator::Drem,
            FiniteTimeDrem: $crate::estimator::FiniteTimeDrem,
            Kreisselmeier: $crate::estimator::Kreisselmeier,
            ConcurrentLearning: $crate::estimator::ConcurrentLearning,
            Longitudinal: $crate::estimator::Longitudinal,
        }
    };
}

#[macro_export]
#[doc(hidden)]
macro_rules! define_estimator_config {
    ({} $($variant:ident : $ty:ty),* $(,)?) => {
        /// The adaptation law and its gains (see [`crate::estimator`]); in TOML, the `law` key
        /// names the variant.
        #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
        #[serde(tag = "law", rename_all = "kebab-case")]
        pub enum EstimatorConfig {
            $(
                #[doc = concat!("See [`", stringify!($variant), "`](", stringify!($ty), ").")]
                $variant($ty),
            )*
        }

        impl EstimatorConfig {
            /// Every law with its documented defaults, the paper's first.
            pub fn all_defaults() -> Vec<EstimatorConfig> {
                vec![$(EstimatorConfig::$variant(<$ty as Law>::defaults())),*]
            }

            /// Name of the law (kebab-case, as in TOML and file names).
            pub fn name(&self) -> &'static str {
                match self { $(EstimatorConfig::$variant(e) => Estimator::name(e),)* }
            }

            /// Readable name for figures and tables.
            pub fn label(&self) -> &'static str {
                match self { $(EstimatorConfig::$variant(_) => <$ty as Law>::LABEL,)* }
            }

            /// What the law's equations were checked against ([`Law::REFERENCE`]).
            pub fn reference(&self) -> &'static str {
                match self { $(EstimatorConfig::$variant(_) => <$ty as Law>::REFERENCE,)* }
            }

            /// The constants other than the main gain ([`Law::constants`]).
            pub fn constants(&self) -> String {
                match self { $(EstimatorConfig::$variant(e) => e.constants(),)* }
            }

            /// The law's main gain ([`Law::main_gain`]).
            pub fn main_gain(&self) -> (&'static str, f64) {
                match self { $(EstimatorConfig::$variant(e) => e.main_gain(),)* }
            }

            /// The same law with its main gain scaled ([`Law::with_main_gain_scaled`]).
            pub fn with_main_gain_scaled(&self, factor: f64) -> EstimatorConfig {
                match self {
                    $(EstimatorConfig::$variant(e) => {
                        EstimatorConfig::$variant(e.with_main_gain_scaled(factor))
                    })*
                }
            }

            /// Checks the law's parameters; the error names the field (`estimator.…`).
            pub fn validate(&self, output_interval_s: f64) -> Result<(), FieldError> {
                let r = match self {
                    $(EstimatorConfig::$variant(e) => Law::validate(e, output_interval_s),)*
                };
                r.map_err(|e| FieldError { field: format!("estimator.{}", e.field), ..e })
            }
        }
    };
}

crate::for_each_law!(define_estimator_config {});

impl EstimatorConfig {
    /// The law with its defaults, by kebab-case name.
    pub fn by_name(name: &str) -> Option<EstimatorConfig> {
        Self::all_defaults().into_iter().find(|e| e.name() == name)
    }
}
