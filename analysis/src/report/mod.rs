//! Reports: Markdown documents written from a study's results. Prose lives in `templates/`;
//! every number comes from the study.

pub mod design;
pub mod estimators;
pub mod identifiability;
pub mod reproduction;
mod template;
pub mod validation;
