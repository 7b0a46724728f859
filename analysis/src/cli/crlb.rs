//! `drifter crlb`: how well the sampled, noisy record of a scenario can determine `Θ` at all.

use std::path::PathBuf;

use clap::Args;
use drifter::identify::{crlb, fisher, sqrt_trace_crlb};
use drifter_analysis::io::tables;
use drifter_analysis::{Error, Result};
use polars::prelude::{Column, DataFrame};

use super::output::{
    check_memory, emit_table, one_line, record_memory, refuse_overwriting_inputs, ScenarioArgs,
    SensorArgs,
};

/// The Cramér–Rao bound on Θ against record length: Fisher information of the sampled, noisy
/// measurement from the forward sensitivities of the plant (src/identify/).
#[derive(Args)]
pub struct Cmd {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    sensor: SensorArgs,
    /// Record length, s (default: the scenario's horizon).
    #[arg(long)]
    horizon: Option<f64>,
    /// Output CSV: t_s, the information's entries, the bound per parameter and √tr CRLB.
    #[arg(long)]
    out: PathBuf,
}

/// Runs the command.
pub fn exec(cmd: Cmd) -> Result<()> {
    let s = cmd.scenario.load()?;
    refuse_overwriting_inputs(&cmd.out, &cmd.scenario.scenario)?;
    tables::check_table_name(&cmd.out, "--out")?;
    tables::check_writable(&cmd.out)?;
    let (noise, which) = cmd.sensor.sensor(&s)?;
    let horizon = cmd.horizon.unwrap_or(s.convergence.horizon_s);
    if !(horizon.is_finite() && horizon > 0.0 && horizon * noise.rate_hz <= 1e7) {
        return Err(Error::invalid(format!(
            "--horizon must be positive with at most 10⁷ samples, got {horizon} s at {} Hz",
            noise.rate_hz
        )));
    }
    if horizon * noise.rate_hz < 1.0 {
        return Err(Error::invalid(format!(
            "--horizon: {horizon} s at {} Hz holds no sample (the first is at {} s)",
            noise.rate_hz,
            1.0 / noise.rate_hz
        )));
    }
    check_memory(&record_memory((horizon * noise.rate_hz).ceil(), 1), cmd.scenario.max_memory_gb)?;
    let rec = fisher(&s, &noise, which, horizon).map_err(Error::of(s.name.clone()))?;
    if rec.information.last().and_then(sqrt_trace_crlb).is_none() {
        return Err(Error::invalid(format!(
            "{}: the record carries no information on both parameters by {horizon} s (the Fisher information is singular: {} measured at {} Hz); nothing written. Lengthen --horizon or measure more (--sensor)",
            s.name,
            which.name(),
            noise.rate_hz
        )));
    }
    let bound = |k: usize, i: usize| crlb(&rec.information[k]).map(|c| c[(i, i)].sqrt());
    let n = rec.t.len();
    let mut frame = DataFrame::new_infer_height(vec![
        Column::new("t_s".into(), rec.t.clone()),
        Column::new(
            "fisher_11".into(),
            rec.information.iter().map(|f| f[(0, 0)]).collect::<Vec<_>>(),
        ),
        Column::new(
            "fisher_12".into(),
            rec.information.iter().map(|f| f[(0, 1)]).collect::<Vec<_>>(),
        ),
        Column::new(
            "fisher_22".into(),
            rec.information.iter().map(|f| f[(1, 1)]).collect::<Vec<_>>(),
        ),
        Column::new("crlb_beta1".into(), (0..n).map(|k| bound(k, 0)).collect::<Vec<_>>()),
        Column::new("crlb_beta2".into(), (0..n).map(|k| bound(k, 1)).collect::<Vec<_>>()),
        Column::new(
            "sqrt_trace_crlb".into(),
            rec.information.iter().map(sqrt_trace_crlb).collect::<Vec<_>>(),
        ),
    ])?;
    let setting = format!(
        "{} at {} Hz, noise × {} (σ {} m, {} m/s, {} rad, {} rad/s)",
        which.name(),
        noise.rate_hz,
        cmd.sensor.noise_factor,
        noise.position_sigma_m,
        noise.velocity_sigma_m_s,
        noise.heading_sigma_rad,
        noise.angular_velocity_sigma_rad_s
    );
    emit_table(&cmd.out, &mut frame, &s, &[("measurement", setting.clone())])?;
    let first_below = |x: f64| {
        rec.t
            .iter()
            .zip(&rec.information)
            .find(|(_, f)| sqrt_trace_crlb(f).is_some_and(|b| b < x))
            .map_or("never".to_string(), |(t, _)| format!("{t:.1} s"))
    };
    let last = rec.information.last().copied().unwrap_or_default();
    one_line(&format!(
        "{}: √tr CRLB = {} at {horizon} s ({setting}); below 0.1 from {}, below 0.01 from {}",
        s.name,
        sqrt_trace_crlb(&last).map_or("–".into(), |b| format!("{b:.3e}")),
        first_below(0.1),
        first_below(0.01)
    ));
    Ok(())
}
