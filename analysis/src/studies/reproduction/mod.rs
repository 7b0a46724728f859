//! The reproduction study: which undisclosed choices reproduce the paper's numbers, and which of
//! its claims hold under them. Everything here calls the core's engines; the report
//! (`report::reproduction`) and its data tables are written by `drifter reproduce`.
//!
//! | module | role |
//! |---|---|
//! | [`scan`] | the sensitivity scan and the calibration, as studies built here |
//! | [`evidence`] | what the claims need, measured per case |
//! | [`claims`] | the paper's claims as data, each with its fixed rule |
//! | [`search`] | the joint search over every undisclosed choice (`make repro-search`) |
//! | [`search_tables`] | its committed summary tables, written and read back |

pub mod claims;
pub mod evidence;
pub mod scan;
pub mod search;
pub mod search_tables;

use drifter::model::Convention;
use drifter::scenario::{Case, Scenario};
use drifter::sweep::Grid;

use crate::error::Result;
use crate::study::RudderPair;
use evidence::{evidence, Evidence};
use scan::{calibrate, cases, sensitivity, Calibration, ScanPoint};

/// Everything the report needs.
pub struct Reproduction {
    /// Grid used throughout.
    pub grid: Grid,
    /// The sensitivity scan.
    pub scan: Vec<ScanPoint>,
    /// Calibration per convention (`None` if no pair keeps every parabolic point converging).
    pub calibration: Vec<(Convention, Option<Calibration>)>,
    /// Evidence under the `paper` preset.
    pub preset: Evidence,
    /// Evidence under the rigid-body calibration, if any.
    pub calibrated: Option<(RudderPair, Evidence)>,
}

/// The stages of [`run`], in order, for progress reports.
pub const STAGES: [&str; 5] = [
    "sensitivity scan",
    "calibration, rigid-body",
    "calibration, as printed",
    "evidence, paper preset",
    "evidence, calibrated pair",
];

/// Runs the whole study; `stage(k)` is called as stage `k` of [`STAGES`] begins.
pub fn run(grid: &Grid, stage: &dyn Fn(usize)) -> Result<Reproduction> {
    stage(0);
    let scan = sensitivity(grid)?;
    let calibration: Vec<(Convention, Option<Calibration>)> =
        [Convention::RigidBody, Convention::AsPrinted]
            .into_iter()
            .enumerate()
            .map(|(k, c)| {
                stage(1 + k);
                calibrate(grid, c).map(|cal| (c, cal))
            })
            .collect::<Result<_>>()?;
    stage(3);
    let preset_cases = Case::ALL.iter().map(|&c| (c, Scenario::paper(c))).collect();
    let preset = evidence(&preset_cases, grid)?;
    stage(4);
    let calibrated = match &calibration[0].1 {
        Some(cal) => Some((cal.pair, evidence(&cases(&cal.pair, Convention::RigidBody), grid)?)),
        None => None,
    };
    Ok(Reproduction { grid: *grid, scan, calibration, preset, calibrated })
}
