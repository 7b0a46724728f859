//! The paper's numbers: per case, how many initial estimates converged and how fast, beside the
//! values the paper reports.

use std::path::Path;

use drifter::scenario::Case;
use drifter::sweep::Summary;
use polars::prelude::*;

use crate::error::Result;
use crate::io::data::read_table;
use crate::paths::sweep_file;

/// Mean convergence time the paper reports for parabolic flow with constant rudders
/// (Section 4.1), s. A reference for comparison, never a result.
pub const PAPER_MEAN_PARABOLIC_CONSTANT_S: f64 = 6.98;
/// Mean convergence time the paper reports for parabolic flow with sinusoidal rudders
/// (Section 4.1), s. A reference for comparison, never a result.
pub const PAPER_MEAN_PARABOLIC_SINUSOIDAL_S: f64 = 5.71;
/// The paper's stated speed-up of the sinusoid under parabolic flow (Section 4.2), s.
pub const PAPER_SINUSOID_SPEEDUP_S: f64 = 1.27;

/// The paper's reported mean for a case, if it gives one.
pub fn paper_mean_s(case: Case) -> Option<f64> {
    match case {
        Case::ParabolicConstant => Some(PAPER_MEAN_PARABOLIC_CONSTANT_S),
        Case::ParabolicSinusoidal => Some(PAPER_MEAN_PARABOLIC_SINUSOIDAL_S),
        _ => None,
    }
}

/// Statistics of one case's sweep file.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseSummary {
    /// The case.
    pub case: Case,
    /// Points per axis.
    pub grid: usize,
    /// Counts and convergence-time statistics.
    pub stats: Summary,
}

/// Reads the four sweep files and summarises each.
pub fn summarise(data: &Path) -> Result<Vec<CaseSummary>> {
    Case::ALL
        .iter()
        .map(|&case| {
            let t = read_table(&data.join(sweep_file(case)))?;
            let times: Vec<f64> = t.f64s("convergence_time_s")?.into_iter().flatten().collect();
            let failed = t.strings("outcome")?.iter().filter(|o| *o == "failed").count();
            let points = t.frame.height();
            let grid = (points as f64).sqrt().round() as usize;
            Ok(CaseSummary { case, grid, stats: Summary::from_times(points, failed, times) })
        })
        .collect()
}

/// The summary as a table, one row per case, with the paper's values beside ours.
pub fn frame(rows: &[CaseSummary]) -> PolarsResult<DataFrame> {
    let col_f = |name: &str, f: &dyn Fn(&CaseSummary) -> Option<f64>| {
        Column::new(name.into(), rows.iter().map(f).collect::<Vec<Option<f64>>>())
    };
    DataFrame::new_infer_height(vec![
        Column::new("case".into(), rows.iter().map(|r| r.case.name()).collect::<Vec<_>>()),
        Column::new(
            "paper_figure".into(),
            rows.iter().map(|r| r.case.paper_figure()).collect::<Vec<_>>(),
        ),
        Column::new("grid".into(), rows.iter().map(|r| r.grid as u32).collect::<Vec<_>>()),
        Column::new(
            "points".into(),
            rows.iter().map(|r| r.stats.points as u32).collect::<Vec<_>>(),
        ),
        Column::new(
            "converged".into(),
            rows.iter().map(|r| r.stats.converged as u32).collect::<Vec<_>>(),
        ),
        col_f("converged_fraction", &|r| Some(r.stats.converged_fraction())),
        col_f("mean_s", &|r| r.stats.mean_s),
        col_f("median_s", &|r| r.stats.median_s),
        col_f("min_s", &|r| r.stats.min_s),
        col_f("max_s", &|r| r.stats.max_s),
        col_f("paper_mean_s", &|r| paper_mean_s(r.case)),
    ])
}

/// Our sinusoid speed-up under parabolic flow: mean(constant) − mean(sinusoidal), s.
pub fn sinusoid_speedup_s(rows: &[CaseSummary]) -> Option<f64> {
    let mean = |c: Case| rows.iter().find(|r| r.case == c).and_then(|r| r.stats.mean_s);
    Some(mean(Case::ParabolicConstant)? - mean(Case::ParabolicSinusoidal)?)
}
