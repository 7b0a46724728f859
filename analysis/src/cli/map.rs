//! `drifter map`: sweep a scenario and draw its convergence map in one command.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use drifter::scenario::GridBounds;
use drifter::sweep::{superposition_basis, sweep, Engine, Grid};
use drifter_analysis::figures;
use drifter_analysis::io::data::{Columns, Table};
use drifter_analysis::io::tables;
use drifter_analysis::{Error, Result};

use super::output::{
    check_grid, check_memory, emit_table, grid_text, one_line, refuse_overwriting_inputs,
    refuse_shared_outputs, run_memory, Progress, ScenarioArgs,
};
use super::sweep::EngineArg;

/// Sweep the grid of initial estimates and draw the convergence map (Figs 3–6 style) of any
/// scenario, titled from its name, flow and input.
#[derive(Args)]
pub struct Cmd {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Points per axis.
    #[arg(long, default_value_t = 101)]
    grid: usize,
    /// Grid bounds β1 lo, β1 hi, β2 lo, β2 hi (default: the scenario's `grid`, else the paper's
    /// box for the paper's Θ*, else a box around the scenario's own Θ*).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "B1LO,B1HI,B2LO,B2HI"
    )]
    bounds: Option<Vec<f64>>,
    /// Sweep engine.
    #[arg(long, value_enum, default_value = "superposition")]
    engine: EngineArg,
    /// Output SVG file.
    #[arg(long)]
    out: PathBuf,
    /// Also keep the sweep table (CSV) here.
    #[arg(long)]
    data: Option<PathBuf>,
}

/// Runs the command.
pub fn exec(cmd: Cmd) -> Result<()> {
    check_grid("--grid", cmd.grid, 2)?;
    let mut s = cmd.scenario.load()?;
    if let Some(b) = cmd.bounds.as_deref() {
        let [b1lo, b1hi, b2lo, b2hi] = b else {
            return Err(Error::invalid("--bounds takes four numbers: b1lo,b1hi,b2lo,b2hi"));
        };
        s.grid = Some(GridBounds { beta1: [*b1lo, *b1hi], beta2: [*b2lo, *b2hi] });
        s.validate().map_err(|e| Error::invalid(format!("--bounds: {e}")))?;
    }
    let g = Grid::for_scenario(&s, cmd.grid);
    if let Some(data) = &cmd.data {
        tables::check_table_name(data, "--data")?;
    }
    for out in std::iter::once(&cmd.out).chain(&cmd.data) {
        refuse_overwriting_inputs(out, &cmd.scenario.scenario)?;
        tables::check_writable(out)?;
    }
    if let Some(data) = &cmd.data {
        refuse_shared_outputs(&[("--out", &cmd.out), ("--data", data)])?;
    }
    let engine = cmd.engine.engine();
    let concurrent = if engine == Engine::Literal { rayon::current_num_threads() } else { 1 };
    check_memory(&run_memory(&s, concurrent), cmd.scenario.max_memory_gb)?;
    let bar = Progress::new(g.len(), "points", &s.name);
    let start = Instant::now();
    let result = sweep(&s, &g, engine, &|n| bar.set(n))?;
    bar.finish();
    let frame = tables::sweep_frame(&result)?;
    let mut provenance = vec![("engine", engine.name().to_string()), ("grid", grid_text(&g))];
    if let Ok(b) = superposition_basis(&s) {
        let t = b.trench(s.convergence.horizon_s);
        provenance.insert(0, ("trench direction", format!("{}, {}", t.fast.x, t.fast.y)));
    }
    if let Some(data) = &cmd.data {
        emit_table(data, &mut frame.clone(), &s, &provenance)?;
    }
    let table = Table {
        columns: Columns { frame },
        scenario: s.clone(),
        provenance: provenance.iter().map(|(k, v)| (k.to_string(), v.clone())).collect(),
    };
    figures::register_fonts();
    let title = figures::scenario_title(&s);
    tables::draw_atomically(&cmd.out, |tmp| figures::draw_map_table(&table, &title, tmp, false))?;
    let sm = result.summary();
    one_line(&format!(
        "{}: {} of {} points converged ({:.1} %), mean {}, median {}; Θ* = ({:.3}, {:.3}) {} the map; {} in {:.1} s",
        s.name,
        sm.converged,
        sm.points,
        100.0 * sm.converged_fraction(),
        sm.mean_s.map_or("–".into(), |m| format!("{m:.3} s")),
        sm.median_s.map_or("–".into(), |m| format!("{m:.3} s")),
        s.theta_star().x,
        s.theta_star().y,
        if g.contains(&s.theta_star()) { "inside" } else { "outside" },
        cmd.out.display(),
        start.elapsed().as_secs_f64()
    ));
    Ok(())
}
