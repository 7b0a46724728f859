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
    /// Output CSV file (`-` for standard output); with --measured a track, .csv or .parquet.
    #[arg(long)]
    out: PathBuf,
    /// Write what a drifter's sensors would log instead (the track format of `drifter
    /// estimate`): the sampled measurement of the scenario (or the GNSS/IMU defaults) at the
    /// scenario's own Θ, with the rudder angles of its input.
    #[arg(long)]
    measured: bool,
    /// With --measured: record length, s (default: the scenario's horizon).
    #[arg(long, requires = "measured")]
    horizon: Option<f64>,
    /// With --measured: noise seed (default: the scenario's measurement seed).
    #[arg(long, requires = "measured")]
    seed: Option<u64>,
    /// With --measured: probability that a sample is lost.
    #[arg(long, default_value_t = 0.0, requires = "measured")]
    dropout: f64,
    /// With --measured: clock jitter, s (each sample time moves uniformly within ±this).
    #[arg(long, default_value_t = 0.0, requires = "measured")]
    jitter_s: f64,
    /// With --measured: write lat_deg/lon_deg with the flow frame's origin at LAT,LON instead
    /// of x_m/y_m.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, requires = "measured")]
    lat_lon_origin: Option<Vec<f64>>,
    /// With --lat-lon-origin: compass bearing of the river's downstream direction, degrees.
    #[arg(long, default_value_t = 0.0, requires = "lat_lon_origin")]
    river_bearing_deg: f64,
}

/// Runs the command.
pub fn exec(cmd: Cmd) -> Result<()> {
    if cmd.measured {
        return measured(cmd);
    }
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

/// `--measured`: a simulated track.
fn measured(cmd: Cmd) -> Result<()> {
    use drifter_analysis::io::track::{track_frame, write_track, PositionForm};
    use drifter_analysis::tools::estimation::{sensor_of, simulate_track, Sampling};
    let s = cmd.scenario.load()?;
    refuse_overwriting_inputs(&cmd.out, &cmd.scenario.scenario)?;
    tables::check_writable(&cmd.out)?;
    let mut noise = sensor_of(&s);
    if let Some(seed) = cmd.seed {
        noise.seed = seed;
    }
    let horizon = cmd.horizon.unwrap_or(s.convergence.horizon_s);
    if !(horizon.is_finite() && horizon > 0.0 && horizon * noise.rate_hz <= 1e7) {
        return Err(Error::invalid(format!(
            "--horizon must be positive with at most 10⁷ samples, got {horizon} s at {} Hz",
            noise.rate_hz
        )));
    }
    if !cmd.river_bearing_deg.is_finite() {
        return Err(Error::invalid(format!(
            "--river-bearing-deg must be a finite number of degrees, got {}",
            cmd.river_bearing_deg
        )));
    }
    let form = match cmd.lat_lon_origin.as_deref() {
        None => PositionForm::Metres,
        Some([lat0, lon0]) if (-90.0..=90.0).contains(lat0) && lon0.is_finite() => {
            PositionForm::LatLon {
                lat0: *lat0,
                lon0: *lon0,
                river_bearing_deg: cmd.river_bearing_deg,
            }
        }
        Some(_) => {
            return Err(Error::invalid(
                "--lat-lon-origin takes a latitude and a longitude in degrees, e.g. 52.2,0.12",
            ))
        }
    };
    let sampling = Sampling { horizon_s: horizon, dropout: cmd.dropout, jitter_s: cmd.jitter_s };
    let track = simulate_track(&s, &noise, sampling)?;
    let mut frame = track_frame(&track, form)?;
    write_track(&cmd.out, &mut frame)?;
    let star = s.theta_star();
    one_line(&format!(
        "{}: measured track of {} rows over {horizon} s at {} Hz (dropout {}, jitter ±{} s, seed {}), Θ* = ({:.6}, {:.6}), in {}",
        s.name,
        track.t.len(),
        noise.rate_hz,
        cmd.dropout,
        cmd.jitter_s,
        noise.seed,
        star.x,
        star.y,
        cmd.out.display()
    ));
    Ok(())
}
