//! The analysis pipeline on top of the `drifter` core: studies, tables (polars), reports,
//! figures (plotters) and the `drifter` CLI.
//!
//! The core library computes; this crate turns its results into files. Every table carries its
//! provenance as leading `#` comment lines: the tool version, the engine and grid where they
//! apply, and the complete scenario as TOML, so any row can be recomputed from the file alone.
//!
//! # Layers
//!
//! Each layer imports only the layers below it:
//!
//! | layer | modules |
//! |---|---|
//! | command line | `cli` (the binary) |
//! | reports and figures | [`report`], [`figures`] |
//! | particular studies, and single-scenario tools beside them | [`studies`], [`tools`] |
//! | the study engine | [`study`] |
//! | files, names and computations on data | [`io`], [`paths`], [`seeds`], [`spectra`], [`bench_check`], [`error`] |
//! | the core | the `drifter` crate |

pub mod bench_check;
pub mod error;
pub mod figures;
pub mod io;
pub mod paths;
pub mod report;
pub mod seeds;
pub mod spectra;
pub mod studies;
pub mod study;
pub mod tools;

pub use error::{Error, Result};
