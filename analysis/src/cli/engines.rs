//! `check-engines` and `refine`: full-resolution checks of the sweep engines.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use drifter::scenario::{Case, Scenario};
use drifter::sweep::Grid;
use drifter_analysis::io::markdown::markdown;
use drifter_analysis::tools::engines;
use drifter_analysis::{Error, Result};

use super::output::{check_grid, note, write_markdown, ConventionArg, Progress};

/// Options shared by the commands that run all four paper cases.
#[derive(Args)]
pub struct CasesArgs {
    /// Override the sign convention of eqs (2) and (6).
    #[arg(long, value_enum)]
    convention: Option<ConventionArg>,
    /// Points per axis.
    #[arg(long, default_value_t = 101)]
    grid: usize,
    /// Output Markdown file (`-` for standard output).
    #[arg(long)]
    out: PathBuf,
}

impl CasesArgs {
    fn cases(&self) -> Result<(Vec<Scenario>, Grid)> {
        check_grid("--grid", self.grid, 1)?;
        let scenarios = Case::ALL
            .iter()
            .map(|&c| {
                let mut s = Scenario::paper(c);
                if let Some(conv) = self.convention {
                    s.convention = conv.convention();
                }
                s
            })
            .collect();
        Ok((scenarios, Grid::paper(self.grid)))
    }
}

/// Run both engines on every grid point of the four paper cases and report agreement.
#[derive(Args)]
pub struct CheckEngines {
    #[command(flatten)]
    cases: CasesArgs,
}

/// Runs `check-engines`.
pub fn check_engines(cmd: CheckEngines) -> Result<()> {
    let (scenarios, grid) = cmd.cases.cases()?;
    let bar = Progress::new(scenarios.len() * grid.len(), "points", "");
    let start = Instant::now();
    let mut rows = Vec::new();
    for (k, s) in scenarios.iter().enumerate() {
        bar.message(&s.name);
        let offset = k * grid.len();
        rows.push(engines::compare_engines(s, &grid, &|n| bar.set(offset + n))?);
    }
    bar.finish();
    let frame = engines::agreement_frame(&rows)?;
    write_markdown(
        &cmd.cases.out,
        "## Literal against superposition engine",
        &[
            format!("grid: {0} × {0} points of eqs (22)–(23) per case", grid.beta1.n),
            format!("convention: {:?}", scenarios[0].convention),
            format!("integrator: {:?}", scenarios[0].integrator),
        ],
        &markdown(&frame, 6),
    )?;
    note(&format!(
        "checked {} points in {:.1} s",
        rows.len() * grid.len(),
        start.elapsed().as_secs_f64()
    ));
    Ok(())
}

/// Mean convergence time of the four paper cases with rtol, atol and sampling refined.
#[derive(Args)]
pub struct Refine {
    #[command(flatten)]
    cases: CasesArgs,
    /// Divide rtol, atol and the sampling interval by this.
    #[arg(long, default_value_t = 10.0)]
    factor: f64,
}

/// Runs `refine`.
pub fn refine(cmd: Refine) -> Result<()> {
    let factor = cmd.factor;
    if !(factor.is_finite() && factor >= 1.0) {
        return Err(Error::invalid(format!("--factor must be a finite number ≥ 1, got {factor}")));
    }
    let (scenarios, grid) = cmd.cases.cases()?;
    let bar = Progress::new(scenarios.len(), "cases", "refined tolerances");
    let rows = scenarios
        .iter()
        .enumerate()
        .map(|(k, s)| {
            bar.set(k);
            engines::refine(s, &grid, factor)
        })
        .collect::<std::result::Result<Vec<_>, _>>()?;
    bar.finish();
    let frame = engines::refinement_frame(&rows)?;
    let i = &scenarios[0].integrator;
    write_markdown(
        &cmd.cases.out,
        "## Numerical convergence of the mean convergence time",
        &[
            format!("grid: {0} × {0} points per case, superposition engine", grid.beta1.n),
            format!(
                "base: {:?}, rtol {:e}, atol {:e}, sampling {} s; refined: all three ÷ {factor}",
                i.method, i.rtol, i.atol, i.output_interval_s
            ),
            format!("convention: {:?}", scenarios[0].convention),
        ],
        &markdown(&frame, 6),
    )
}
