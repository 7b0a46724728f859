//! Every data and figure file name of the pipeline, in one place.
//!
//! Data files are relative to the data folder (`results/data/` by default), figures to the
//! figures folder. The compute stage writes the data files, the figure registry reads them, and
//! the Makefile's rules follow the registry; nothing else spells a file name.

use drifter::scenario::Case;

/// A case's sweep (Figs 3–6).
pub fn sweep_file(case: Case) -> String {
    format!("sweep-{}.csv", case.name())
}

/// A case's recorded trajectory (Fig 7 and the trajectory extras).
pub fn trajectory_file(case: Case) -> String {
    format!("trajectory-{}.csv", case.name())
}

/// The reproduction study's sensitivity scan.
pub const SENSITIVITY_FILE: &str = "repro-sensitivity.csv";

/// The flow profiles (Fig 2).
pub const FLOW_PROFILE_FILE: &str = "flow-profile.csv";

/// A law's noise-free map in one case (`law` is the law's kebab-case name).
pub fn estimator_map_file(law: &str, case: Case) -> String {
    format!("estimators-{law}-{}.csv", case.name())
}

/// A case's conditioning record of the estimator comparison.
pub fn conditioning_file(case: Case) -> String {
    format!("estimators-conditioning-{}.csv", case.name())
}

/// The estimator comparison's table (the same bytes as `results/estimators.csv`).
pub const ESTIMATORS_SUMMARY_FILE: &str = "estimators-summary.csv";

/// The identifiability study's table (the same bytes as `results/identifiability.csv`).
pub const IDENTIFIABILITY_FILE: &str = "identifiability.csv";
/// Data file of the experiment-design study's bounds and Monte Carlo.
pub const DESIGN_FILE: &str = "design.csv";
/// Data file of the designed and the paper's schedules with the drifter's paths.
pub const DESIGN_SCHEDULES_FILE: &str = "design-schedules.csv";

/// Data file of the paper's law's map under the designed schedule of `flow` (`parabolic`,
/// `uniform`).
pub fn design_map_file(flow: &str) -> String {
    format!("design-map-{flow}.csv")
}

/// Data file of the Cramér–Rao ellipses drawn over the convergence maps.
pub const IDENTIFIABILITY_ELLIPSES_FILE: &str = "identifiability-ellipses.csv";

/// The SVG of a data file's figure: `stem.csv` → `stem.svg` with an optional prefix.
pub fn figure_file(prefix: &str, stem: &str) -> String {
    format!("{prefix}{stem}.svg")
}

/// The benchmark history as the draw stage reads it (a copy of `benches/history.csv`).
pub const BENCH_HISTORY_FILE: &str = "bench-history.csv";
