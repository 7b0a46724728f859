//! Particular studies, each built on the study engine ([`crate::study`]) or the core's engines:
//! the paper's summary, the reproduction, the estimator comparison, the limit under noise and the
//! experiment design.

pub mod control;
pub mod design;
pub mod estimators;
pub mod identifiability;
pub mod online;
pub mod reproduction;
pub mod steering;
pub mod summary;
pub mod validation;

use crate::error::{Error, Result};
use crate::study::Study;

/// The studies `make all` runs, by name, for writing out as study files (to run them on a
/// cluster): `repro-sensitivity`, `repro-calibration` (the coarse stage, rigid-body),
/// `estimators-noise`, each on its default grid, and `repro-search` (`make repro-search`).
pub fn builtin(name: &str) -> Result<Study> {
    match name {
        "repro-sensitivity" => reproduction::scan::sensitivity_study(101),
        "repro-calibration" => {
            reproduction::scan::coarse_calibration_study(101, drifter::model::Convention::RigidBody)
        }
        "estimators-noise" => Ok(estimators::noise_study(21)?.0),
        "repro-search" => reproduction::search::search_study(),
        other => Err(Error::invalid(format!(
            "unknown built-in study `{other}`; the built-in studies are {}",
            BUILTIN.join(", ")
        ))),
    }
}

/// Names of the built-in studies.
pub const BUILTIN: [&str; 4] =
    ["repro-sensitivity", "repro-calibration", "estimators-noise", "repro-search"];
