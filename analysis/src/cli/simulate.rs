//! `drifter simulate`: one initial estimate, the whole time series.

use std::path::PathBuf;

use clap::Args;
use drifter::plane::V2;
use drifter::simulate::simulate_from;
use drifter_analysis::io::tables;
use drifter_analysis::{Error, Result};

use super::output::{
    check_memory, emit_table, one_line, refuse_overwriting_inputs, run_memory, ScenarioArgs,
};

/// Simulate one initial estimate and write the time series (state, φ, y, Φ, Θ, ε) as CSV.
#[derive(Args)]
pub struct Cmd {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Initial estimate β1,β2 (default: the scenario's `initial_estimate`).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    theta0: Option<Vec<f64>>,
    /// Record every this many seconds instead of the scenario's output interval.
    #[arg(long)]
    sample_interval: Option<f64>,
    /// Output CSV file (`-` for standard output).
    #[arg(long)]
    out: PathBuf,
}

/// Runs the command.
pub fn exec(cmd: Cmd) -> Result<()> {
    let mut s = cmd.scenario.load()?;
    if let Some(dt) = cmd.sample_interval {
        s.integrator.output_interval_s = dt;
        s.validate().map_err(|e| Error::invalid(format!("--sample-interval: {e}")))?;
    }
    refuse_overwriting_inputs(&cmd.out, &cmd.scenario.scenario)?;
    check_memory(&run_memory(&s, 1), cmd.scenario.max_memory_gb)?;
    tables::check_writable(&cmd.out)?;
    let theta0 = match cmd.theta0.as_deref() {
        None => s.initial_estimate(),
        Some([b1, b2]) if b1.is_finite() && b2.is_finite() => V2::new(*b1, *b2),
        Some(_) => return Err(Error::invalid("--theta0 takes two finite numbers, e.g. -4.5,-3.5")),
    };
    let traj = simulate_from(&s, &theta0)?;
    let mut frame = tables::trajectory_frame(&traj, &s.flow)?;
    let outcome = traj.convergence(&s.convergence);
    emit_table(
        &cmd.out,
        &mut frame,
        &s,
        &[("theta0", format!("{}, {}", theta0.x, theta0.y)), ("outcome", outcome.to_string())],
    )?;
    let result = match &outcome {
        drifter::simulate::Outcome::Converged { .. } => outcome.to_string(),
        _ => {
            let last = traj.samples.last().map(|x| (x.theta - traj.theta_star).norm());
            format!(
                "{outcome}; ‖Θ − Θ*‖ at {} s: {:.3e}",
                s.convergence.horizon_s,
                last.unwrap_or(f64::NAN)
            )
        }
    };
    one_line(&format!(
        "{}: {result}; {} samples in {}",
        s.name,
        traj.samples.len(),
        cmd.out.display()
    ));
    Ok(())
}
