//! `drifter sweep`: the convergence map of one scenario.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, ValueEnum};
use drifter::scenario::{Case, Scenario};
use drifter::sweep::{superposition_basis, sweep, sweep_on_basis, Engine, Grid};
use drifter_analysis::io::tables;
use drifter_analysis::Result;

use super::output::{
    check_grid, check_memory, emit_table, grid_text, one_line, refuse_overwriting_inputs,
    run_memory, Progress, ScenarioArgs,
};

/// How the map is computed.
#[derive(Clone, Copy, ValueEnum)]
pub enum EngineArg {
    /// One integration per case: Θ(t) = M(t) Θ0 + c(t).
    Superposition,
    /// One full simulation per grid point.
    Literal,
}

impl EngineArg {
    /// The core's engine.
    pub fn engine(self) -> Engine {
        match self {
            EngineArg::Superposition => Engine::Superposition,
            EngineArg::Literal => Engine::Literal,
        }
    }
}

/// Convergence time over the grid of initial estimates of eqs (22)–(23), as CSV.
#[derive(Args)]
pub struct Cmd {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Points per axis (the paper uses 101).
    #[arg(long, default_value_t = 101)]
    grid: usize,
    /// Sweep engine.
    #[arg(long, value_enum, default_value = "superposition")]
    engine: EngineArg,
    /// Output CSV file (`-` for standard output).
    #[arg(long, required_unless_present = "all_cases")]
    out: Option<PathBuf>,
    /// Sweep the paper's four cases in one run into OUT_DIR/sweep-CASE.csv (the maps of Figs
    /// 3–6), instead of one scenario into --out.
    #[arg(long, requires = "out_dir", conflicts_with_all = ["out", "scenario", "case"])]
    all_cases: bool,
    /// The folder of --all-cases.
    #[arg(long, requires = "all_cases")]
    out_dir: Option<PathBuf>,
}

/// Runs the command.
pub fn exec(cmd: Cmd) -> Result<()> {
    check_grid("--grid", cmd.grid, 1)?;
    match (&cmd.out, &cmd.out_dir) {
        (Some(out), _) => one(&cmd, cmd.scenario.load()?, out),
        (None, Some(dir)) => {
            // Every output checked before the first sweep.
            let outs: Vec<PathBuf> = Case::ALL
                .iter()
                .map(|&c| dir.join(drifter_analysis::paths::sweep_file(c)))
                .collect();
            for out in &outs {
                tables::check_writable(out)?;
            }
            for (&case, out) in Case::ALL.iter().zip(&outs) {
                one(&cmd, cmd.scenario.load_case(case)?, out)?;
            }
            Ok(())
        }
        (None, None) => unreachable!("clap requires --out or --all-cases with --out-dir"),
    }
}

/// The map of `s` into `out`.
fn one(cmd: &Cmd, s: Scenario, out: &Path) -> Result<()> {
    let g = Grid::for_scenario(&s, cmd.grid);
    let engine = cmd.engine.engine();
    refuse_overwriting_inputs(out, &cmd.scenario.scenario)?;
    drifter_analysis::io::tables::check_table_name(out, "--out")?;
    let concurrent = if engine == Engine::Literal { rayon::current_num_threads() } else { 1 };
    check_memory(&run_memory(&s, concurrent), cmd.scenario.max_memory_gb)?;
    tables::check_writable(out)?;
    let bar = match engine {
        Engine::Literal => Progress::new(g.len(), "points", &s.name),
        Engine::Superposition => Progress::none(),
    };
    let start = Instant::now();
    // The superposition engine's map and the trench (predicted from M at the horizon, for
    // overlays) come from one basis; a literal map integrates the basis only for the trench,
    // and is kept even if that fails (the file then says why it has no trench).
    let (result, basis) = match engine {
        Engine::Superposition => {
            s.validate()?;
            g.validate()?;
            let basis = superposition_basis(&s)?;
            (sweep_on_basis(&s, &g, &basis, &|n| bar.set(n)), Ok(basis))
        }
        Engine::Literal => (sweep(&s, &g, engine, &|n| bar.set(n))?, superposition_basis(&s)),
    };
    bar.finish();
    let elapsed = start.elapsed();
    let mut frame = tables::sweep_frame(&result)?;
    let trench = match basis {
        Ok(b) => {
            let t = b.trench(s.convergence.horizon_s);
            ("trench direction", format!("{}, {}", t.fast.x, t.fast.y))
        }
        Err(e) => ("trench", format!("not available: {e}")),
    };
    emit_table(
        out,
        &mut frame,
        &s,
        &[trench, ("engine", engine.name().to_string()), ("grid", grid_text(&g))],
    )?;
    let sm = result.summary();
    one_line(&format!(
        "{}: {} of {} points converged ({:.1} %), mean {}, median {} ({} engine, {:.1} s)",
        s.name,
        sm.converged,
        sm.points,
        100.0 * sm.converged_fraction(),
        sm.mean_s.map_or("–".into(), |m| format!("{m:.3} s")),
        sm.median_s.map_or("–".into(), |m| format!("{m:.3} s")),
        engine.name(),
        elapsed.as_secs_f64()
    ));
    Ok(())
}
