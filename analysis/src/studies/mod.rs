//! Particular studies, each built on the study engine ([`crate::study`]) or the core's engines:
//! the paper's summary, the reproduction, the estimator comparison and the engine checks.

pub mod engines;
pub mod estimators;
pub mod reproduction;
pub mod summary;
