//! `drifter control`: the drifter under feedback in the closed loop of `drifter::control`, with
//! the estimator of the loop on the same measurement; writes the run in the track format of
//! `drifter estimate` plus the controller's columns.

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, ValueEnum};
use drifter::control::closed_loop::{run, Servo, ThetaSource};
use drifter::control::lateral::LaneRule;
use drifter::control::mpc::{Mpc, MpcTuning};
use drifter::identify::OnlineKind;
use drifter::input::RudderInput;
use drifter_analysis::io::tables;
use drifter_analysis::io::track::{track_frame, write_track, PositionForm, Track};
use drifter_analysis::tools::estimation::sensor_of;
use drifter_analysis::{Error, Result};
use polars::prelude::Column;

use super::output::{one_line, refuse_overwriting_inputs, refuse_shared_outputs, ScenarioArgs};

/// Steer the drifter to a cross-stream lane in the closed loop (controller, slew-limited servo,
/// sampled noisy measurement, the estimator of the loop); writes the run as a track CSV.
#[derive(Args)]
pub struct Cmd {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// The task: `lane` (move to --target-x and hold it).
    #[arg(long, value_enum, default_value = "lane")]
    task: Task,
    /// Target cross-stream position of the lane, m (the flow frame's x).
    #[arg(long, allow_hyphen_values = true)]
    target_x: f64,
    /// The controller: `mpc` (the model-predictive controller of `drifter::control::mpc`,
    /// re-planning every second over 10 s) or `rule` (push with the constant pairs of a
    /// motion-modes map, hold inside a band of --band m).
    #[arg(long, value_enum, default_value = "mpc")]
    controller: ControllerArg,
    /// Half-width of the rule's holding band, m (the rule only).
    #[arg(long, default_value_t = 0.05)]
    band: f64,
    /// Where the controller's Θ comes from: the truth, the grid corner of eqs (22)–(23), or the
    /// recursive estimator of --estimator on the loop's measurement (`cautious`: the MPC plans
    /// over the estimate's sigma points while it is uncertain).
    #[arg(long, value_enum, default_value = "adaptive")]
    theta: ThetaArg,
    /// The estimator of the loop with --theta adaptive or cautious.
    #[arg(long, default_value = "ukf", value_parser = ["ekf", "iekf", "ukf", "mhe"])]
    estimator: String,
    /// Length of the run, s.
    #[arg(long, default_value_t = 180.0)]
    horizon: f64,
    /// Largest rudder rate of the servo, rad/s (the paper gives none).
    #[arg(long, default_value_t = 1.0)]
    slew_rad_s: f64,
    /// Noise seed of the measurement (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// Output track CSV.
    #[arg(long)]
    out: PathBuf,
    /// Also draw the run (lateral position against time, the path, Θ̂(t)) into this SVG.
    #[arg(long)]
    figure: Option<PathBuf>,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Task {
    /// Move to a cross-stream position and hold it.
    Lane,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ControllerArg {
    /// The model-predictive controller.
    Mpc,
    /// The rule from the motion-modes map.
    Rule,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ThetaArg {
    /// The scenario's own Θ.
    Oracle,
    /// The grid corner, never updated.
    Fixed,
    /// The recursive estimator on the loop's measurement.
    Adaptive,
    /// As `adaptive`, the MPC planning for the mean cost over Θ̂'s sigma points while the
    /// estimate is uncertain (`studies::steering::CAUTIOUS_ABOVE`).
    Cautious,
}

/// Runs the command.
pub fn exec(cmd: Cmd) -> Result<()> {
    let start = Instant::now();
    let s = cmd.scenario.load()?;
    refuse_overwriting_inputs(&cmd.out, &cmd.scenario.scenario)?;
    tables::check_table_name(&cmd.out, "--out")?;
    tables::check_writable(&cmd.out)?;
    if let Some(f) = &cmd.figure {
        refuse_overwriting_inputs(f, &cmd.scenario.scenario)?;
        tables::check_writable(f)?;
        refuse_shared_outputs(&[("--out", &cmd.out), ("--figure", f)])?;
    }
    // One task so far.
    let Task::Lane = cmd.task;
    for (v, flag) in [(cmd.target_x, "--target-x"), (cmd.band, "--band")] {
        if !v.is_finite() {
            return Err(Error::invalid(format!("{flag} must be a finite number, got {v}")));
        }
    }
    if cmd.band <= 0.0 {
        return Err(Error::invalid(format!("--band must be positive, got {} m", cmd.band)));
    }
    if !(cmd.horizon > 0.0 && cmd.horizon <= 86_400.0) {
        return Err(Error::invalid(format!("--horizon: give 0 to 86400 s, got {}", cmd.horizon)));
    }
    if !(cmd.slew_rad_s > 0.0 && cmd.slew_rad_s.is_finite()) {
        return Err(Error::invalid(format!(
            "--slew-rad-s must be positive, got {}",
            cmd.slew_rad_s
        )));
    }
    let mut noise = sensor_of(&s);
    if let Some(seed) = cmd.seed {
        noise.seed = seed;
    }
    let theta = match cmd.theta {
        ThetaArg::Oracle => ThetaSource::Oracle,
        ThetaArg::Fixed => ThetaSource::Fixed(s.initial_estimate()),
        ThetaArg::Adaptive | ThetaArg::Cautious => ThetaSource::Adaptive(
            OnlineKind::parse(&cmd.estimator).expect("clap checked the estimator's name"),
        ),
    };
    let servo = Servo { limits_rad: s.rudder_limits_rad, slew_rad_s: cmd.slew_rad_s };
    // The rudders start where the scenario's input starts them.
    let start_angles = [s.input.angle(0, 0.0), s.input.angle(1, 0.0)];
    let r = match cmd.controller {
        ControllerArg::Rule => {
            let mut rule = LaneRule::from_map(&s, cmd.target_x, cmd.band, 21)
                .map_err(|e| Error::invalid(e.to_string()))?;
            run(&s, &mut rule, servo, theta, Some(noise), start_angles, cmd.horizon)
        }
        ControllerArg::Mpc => {
            let theta0 = match theta {
                ThetaSource::Oracle => s.drifter().theta_star(),
                _ => s.initial_estimate(),
            };
            let mut mpc = Mpc::new(&s, servo, &theta0, cmd.target_x, MpcTuning::DEFAULT)
                .ok_or_else(|| {
                    Error::invalid("the initial Θ gives a rudder area that is not positive")
                })?;
            if matches!(cmd.theta, ThetaArg::Cautious) {
                mpc.cautious_above = Some(drifter_analysis::studies::steering::CAUTIOUS_ABOVE);
            }
            run(&s, &mut mpc, servo, theta, Some(noise), start_angles, cmd.horizon)
        }
    }
    .map_err(|e| Error::invalid(e.to_string()))?;
    let track = Track {
        t: r.t.clone(),
        t_first: 0.0,
        position: r.z.iter().map(|z| [z[0], z[1]]).collect(),
        velocity: Some(r.z.iter().map(|z| [z[2], z[3]]).collect()),
        heading: Some(r.z.iter().map(|z| z[4]).collect()),
        turn_rate: Some(r.z.iter().map(|z| z[5]).collect()),
        rudders: [r.angles.iter().map(|a| a[0]).collect(), r.angles.iter().map(|a| a[1]).collect()],
        lat_lon: false,
        fixes: None,
    };
    let mut frame = track_frame(&track, PositionForm::Metres)?;
    let extra = |name: &str, v: Vec<f64>| Column::new(name.into(), v);
    for c in [
        extra("x_true_m", r.truth.iter().map(|x| x[0]).collect()),
        extra("y_true_m", r.truth.iter().map(|x| x[1]).collect()),
        extra("cmd1_rad", r.commands.iter().map(|c| c[0]).collect()),
        extra("cmd2_rad", r.commands.iter().map(|c| c[1]).collect()),
        extra("beta1_hat", r.theta.iter().map(|t| t.x).collect()),
        extra("beta2_hat", r.theta.iter().map(|t| t.y).collect()),
    ] {
        frame.with_column(c)?;
    }
    write_track(&cmd.out, &mut frame)?;
    let controller_name = match cmd.controller {
        ControllerArg::Mpc => "mpc",
        ControllerArg::Rule => "rule",
    };
    if let Some(f) = &cmd.figure {
        use drifter_analysis::studies::steering::{
            ControllerKind, Source, Task as LaneTask, Trace,
        };
        let trace = Trace {
            controller: match cmd.controller {
                ControllerArg::Mpc => ControllerKind::Mpc,
                ControllerArg::Rule => ControllerKind::Rule,
            },
            source: match cmd.theta {
                ThetaArg::Oracle => Source::Oracle,
                ThetaArg::Fixed => Source::Fixed,
                ThetaArg::Adaptive => Source::Adaptive,
                ThetaArg::Cautious => Source::Cautious,
            },
            theta_star: s.drifter().theta_star(),
            run: r.clone(),
        };
        let task = LaneTask::lane(s.initial.position_m[0], cmd.target_x);
        let title = format!("{}: lane {} m by {controller_name}", s.name, task.name());
        tables::draw_atomically(f, |tmp| {
            drifter_analysis::figures::steering_fig::draw_run(&trace, task, &title, tmp)
        })?;
    }
    let xs: Vec<f64> = r.truth.iter().map(|x| x[0]).collect();
    let inside = (0..xs.len()).find(|&k| xs[k..].iter().all(|x| (x - cmd.target_x).abs() <= 0.1));
    let end = xs.last().copied().unwrap_or(f64::NAN);
    one_line(&format!(
        "control ({}, Θ {}): x from {:.3} to {end:.3} m in {} s, target {} m: {}; {} ({:.1} s)",
        controller_name,
        match cmd.theta {
            ThetaArg::Oracle => "oracle".to_string(),
            ThetaArg::Fixed => "fixed at the grid corner".to_string(),
            ThetaArg::Adaptive => format!("from {}", cmd.estimator),
            ThetaArg::Cautious => format!("from {}, cautious plan", cmd.estimator),
        },
        xs[0],
        cmd.horizon,
        cmd.target_x,
        inside.map_or("never entered and stayed within 0.1 m".into(), |k| format!(
            "within 0.1 m from {:.1} s on",
            r.t[k]
        )),
        cmd.out.display(),
        start.elapsed().as_secs_f64()
    ));
    Ok(())
}
