//! `drifter estimate`: `Θ` with its uncertainty from a recorded track.

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, ValueEnum};
use drifter::estimator::EstimatorConfig;
use drifter::identify::verdict::{GlobalSearch, Verdict};
use drifter::identify::{EstimatorKind, Nuisance, OnlineKind};
use drifter::plane::V2;
use drifter_analysis::io::tables;
use drifter_analysis::io::track::{read_track, HeadingConvention, TrackOptions};
use drifter_analysis::tools::estimation::{
    estimate_with_progress, reading_error, record_of, residuals, sensor_of, stage_count,
    verdict_of, Method, ReadingError, RudderInterpolation, RudderSource, READING_TOLERANCE,
};
use drifter_analysis::tools::rudders::scenario_mismatch;
use drifter_analysis::{Error, Result};

use super::output::{
    check_memory, one_line, record_memory, refuse_overwriting_inputs, refuse_shared_outputs,
    Progress, ScenarioArgs,
};

mod result;

use result::{failures, measured_of, online_csv, result_toml, Checks};

/// Rows above which a record gets a progress bar even when it is estimated in one stage.
const LONG_RECORD_ROWS: usize = 10_000;

/// Estimate Θ (the two rudders' drag parameters β1, β2 of eq (7)) with its covariance and 95 %
/// interval from a recorded track (CSV or Parquet; columns in docs/estimation.md) by maximum likelihood
/// or the EKF; writes a TOML result.
#[derive(Args)]
pub struct Cmd {
    /// The track file (.csv or .parquet).
    #[arg(long)]
    track: PathBuf,
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Estimator: mle (batch maximum likelihood); a recursive estimator: ekf, iekf (iterated
    /// EKF), ukf (unscented KF), mhe (moving-horizon MLE); law (the scenario's own adaptation
    /// law) or a law's name (see `drifter laws`; the scenario's gains if it names the same law,
    /// else the law's defaults).
    #[arg(long, default_value = "mle", value_parser = method_names())]
    method: String,
    /// Nuisance parameters estimated with Θ (MLE only), comma-separated: initial-velocity,
    /// initial-heading, flow-speed (the parabolic peak speed or the uniform speed).
    #[arg(long, value_delimiter = ',')]
    estimate: Vec<String>,
    /// Start of the estimate β1,β2 (default: the scenario's `initial_estimate`).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    theta0: Option<Vec<f64>>,
    /// Heading convention of the log.
    #[arg(long, value_enum, default_value = "model")]
    heading: HeadingConvention,
    /// Compass bearing of the river's downstream direction (the flow frame's +y), degrees, for
    /// lat/lon fixes and compass headings (default 0: the river flows north).
    #[arg(long)]
    river_bearing_deg: Option<f64>,
    /// Geographic point of the flow frame's origin LAT,LON for lat/lon tracks (default: the first
    /// fix, placed at the scenario's initial position).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    origin: Option<Vec<f64>>,
    /// Longest gap between rows accepted, s.
    #[arg(long, default_value_t = 1.0)]
    max_gap_s: f64,
    /// Read the track's known columns and ignore any others (without it, an unknown column is
    /// refused, so that a misnamed one is not dropped without a word).
    #[arg(long)]
    ignore_columns: bool,
    /// Where the MLE starts: `global` maps the cost over the physical box (rudder areas from 0 to
    /// 3 times the scenario's, a 24 × 24 grid) and fits from its lowest minima and from --theta0;
    /// `local` fits from --theta0 alone.
    #[arg(long, value_enum, default_value = "global")]
    search: SearchArg,
    /// How the logged rudder angles are read between rows: `cubic` (a natural spline, for smooth
    /// schedules such as eq (28)), `linear`, or `hold` (for commands held between rows, such as
    /// piecewise-constant schedules; a spline would overshoot their steps).
    #[arg(long, value_enum, default_value = "cubic")]
    rudder_interpolation: RudderInterpolation,
    /// Where the model's rudder angles come from: `track` (the logged phi1_rad, phi2_rad, read
    /// as --rudder-interpolation says) or `scenario` (the scenario's own [input], for a log of a
    /// known program; the logged angles are then only compared with it).
    #[arg(long, value_enum, default_value = "track")]
    input: InputArg,
    /// Output TOML.
    #[arg(long)]
    out: PathBuf,
    /// Also draw the estimate (track over the model, residuals, Θ̂(t), 95 % ellipse) as SVG;
    /// with a recursive estimator, Θ̂(t) with its 95 % band against the batch MLE.
    #[arg(long)]
    figure: Option<PathBuf>,
    /// With a recursive estimator: write Θ̂(t) and its covariance at every row to this CSV.
    #[arg(long)]
    online: Option<PathBuf>,
}

/// Where the model's rudder angles come from.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum InputArg {
    /// The track's logged angles.
    Track,
    /// The scenario's `[input]`.
    Scenario,
}

/// A logged angle further than this from the scenario's `[input]` (with `--input scenario`) is
/// worth a warning: about the resolution of a hobby servo's position feedback.
const MISMATCH_WARNING_RAD: f64 = 0.01;

/// How the MLE looks for the minimum.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum SearchArg {
    /// The global search over the physical box, then Levenberg–Marquardt from its best cells.
    Global,
    /// Levenberg–Marquardt from --theta0 alone.
    Local,
}

/// The values `--method` takes: the identification layer's estimators, `law`, and every law.
fn method_names() -> clap::builder::PossibleValuesParser {
    let mut names = vec![EstimatorKind::Mle.name()];
    names.extend(OnlineKind::ALL.iter().map(|k| k.name()));
    names.push("law");
    names.extend(EstimatorConfig::all_defaults().iter().map(|e| e.name()));
    clap::builder::PossibleValuesParser::new(names)
}

fn nuisance(names: &[String]) -> Result<Nuisance> {
    let mut n = Nuisance::NONE;
    for name in names {
        match name.as_str() {
            "initial-velocity" => n.initial_velocity = true,
            "initial-heading" => n.initial_heading = true,
            "flow-speed" => n.flow_speed = true,
            other => {
                return Err(Error::invalid(format!(
                    "--estimate: unknown parameter `{other}`; choose from initial-velocity, initial-heading, flow-speed"
                )))
            }
        }
    }
    Ok(n)
}

/// Where the track sits in the flow frame: the offset added to its positions, m. Lat/lon fixes
/// are relocated about `--origin`, or placed with their first fix at the scenario's initial
/// position.
fn place(
    cmd: &Cmd,
    s: &drifter::scenario::Scenario,
    track: &mut drifter_analysis::io::track::Track,
) -> Result<[f64; 2]> {
    Ok(match cmd.origin.as_deref() {
        None => {
            // Positions relative to the first fix (lat/lon) or absolute (metres).
            if track.position.first().is_some_and(|_| track.lat_lon) {
                s.initial.position_m
            } else {
                [0.0, 0.0]
            }
        }
        Some([lat0, lon0]) => {
            drifter_analysis::io::track::relocate(
                track,
                *lat0,
                *lon0,
                cmd.river_bearing_deg.unwrap_or(0.0).to_radians(),
            )?;
            [0.0, 0.0]
        }
        Some(_) => {
            return Err(Error::invalid("--origin takes a latitude and a longitude in degrees"))
        }
    })
}

/// Every output checked before any work: none is an input or names another output however
/// spelled, each can be written, and the river bearing is a number.
fn check_paths(cmd: &Cmd) -> Result<()> {
    let inputs: Vec<&PathBuf> =
        cmd.scenario.scenario.iter().chain(std::iter::once(&cmd.track)).collect();
    refuse_overwriting_inputs(&cmd.out, inputs.iter().copied())?;
    tables::check_writable(&cmd.out)?;
    if let Some(figure) = &cmd.figure {
        refuse_overwriting_inputs(figure, inputs.iter().copied())?;
        refuse_shared_outputs(&[("--out", &cmd.out), ("--figure", figure)])?;
        tables::check_writable(figure)?;
    }
    if let Some(online) = &cmd.online {
        tables::check_table_name(online, "--online")?;
        refuse_overwriting_inputs(online, inputs.iter().copied())?;
        refuse_shared_outputs(&[("--out", &cmd.out), ("--online", online)])?;
        if let Some(figure) = &cmd.figure {
            refuse_shared_outputs(&[("--figure", figure), ("--online", online)])?;
        }
        tables::check_writable(online)?;
    }
    if let Some(b) = cmd.river_bearing_deg.filter(|b| !b.is_finite()) {
        return Err(Error::invalid(format!(
            "--river-bearing-deg must be a finite number of degrees, got {b}"
        )));
    }
    Ok(())
}

/// Runs the command.
pub fn exec(cmd: Cmd) -> Result<()> {
    let start = Instant::now();
    let s = cmd.scenario.load()?;
    check_paths(&cmd)?;
    let free = nuisance(&cmd.estimate)?;
    let method = Method::parse(&cmd.method, &s)?;
    if cmd.online.is_some() && !matches!(method, Method::Online(_)) {
        return Err(Error::invalid(format!(
            "--online: `{}` is not a recursive estimator; choose --method ekf, iekf, ukf or mhe",
            cmd.method
        )));
    }
    if !(cmd.max_gap_s.is_finite() && cmd.max_gap_s > 0.0) {
        return Err(Error::invalid(format!("--max-gap-s must be positive, got {}", cmd.max_gap_s)));
    }
    let options = TrackOptions {
        river_bearing_deg: cmd.river_bearing_deg.unwrap_or(0.0),
        heading: cmd.heading,
        max_gap_s: cmd.max_gap_s,
        ignore_columns: cmd.ignore_columns,
    };
    let mut track = read_track(&cmd.track, &options)?;
    if cmd.river_bearing_deg.is_some()
        && !track.lat_lon
        && matches!(cmd.heading, HeadingConvention::Model)
    {
        return Err(Error::invalid(format!(
            "--river-bearing-deg: {} is in the flow frame already (x_m/y_m, and headings in the model's convention), so there is nothing to turn; the bearing applies to lat_deg/lon_deg fixes and --heading compass",
            cmd.track.display()
        )));
    }
    // The global search fits its starts one after another; the recursive estimators keep one
    // window. One fit of the whole record at a time is the peak.
    check_memory(&record_memory(track.t.len() as f64, 1), cmd.scenario.max_memory_gb)?;
    let offset = place(&cmd, &s, &mut track)?;
    let theta0 = match cmd.theta0.as_deref() {
        None => s.initial_estimate(),
        Some([b1, b2]) if b1.is_finite() && b2.is_finite() => V2::new(*b1, *b2),
        Some(_) => return Err(Error::invalid("--theta0 takes two finite numbers, e.g. -4.5,-3.5")),
    };
    let noise = sensor_of(&s);
    let source = match cmd.input {
        InputArg::Track => RudderSource::Track(cmd.rudder_interpolation),
        InputArg::Scenario => RudderSource::Scenario,
    };
    let (model_scenario, record) = record_of(&s, &track, &noise, offset, source)?;
    let global = GlobalSearch::default();
    let search = (cmd.search == SearchArg::Global).then_some(&global);
    let stages = stage_count(&record, method, search);
    let bar = if stages > 1 || record.t.len() > LONG_RECORD_ROWS {
        Progress::new(stages, "stages", &format!("{} on {} rows", cmd.method, record.t.len()))
    } else {
        Progress::none()
    };
    let est =
        estimate_with_progress(&model_scenario, &record, &theta0, method, free, search, &|done| {
            bar.set(done)
        });
    bar.finish();
    let est = est?;
    let (model, rms) = residuals(&model_scenario, &record, &est, free)?.unwrap_or_default();
    let warnings = input_warnings(&cmd, &model_scenario, &track, &record, &est, free);
    let check = verdict_of(&model_scenario, &record, &est, free, warnings.reading.as_ref());
    let checks = Checks { residual_rms: &rms, verdict: check.as_ref(), warnings: &warnings };
    let text = result_toml(&cmd, &est, &record, &s, free, &checks)?;
    tables::write(&cmd.out, text.as_bytes())?;
    if let Some(path) = &cmd.online {
        tables::write(path, online_csv(&est).as_bytes())?;
    }
    if let Some(path) = &cmd.figure {
        // A recursive estimate is drawn against the batch MLE of the same record, fitted from
        // where the recursive one ended.
        let batch = match est.method {
            Method::Online(_) => drifter::identify::mle::fit(&model_scenario, &record, &est.theta)
                .ok()
                .filter(|f| f.converged())
                .map(|f| f.theta),
            _ => None,
        };
        let band: Vec<(f64, V2)> = est
            .theta_track
            .iter()
            .zip(&est.covariance_track)
            .map(|((t, _), c)| {
                (*t, 1.96 * V2::new(c[(0, 0)].max(0.0).sqrt(), c[(1, 1)].max(0.0).sqrt()))
            })
            .collect();
        let rows = record.measured.rows(&record.noise);
        let figure = drifter_analysis::figures::estimate_fig::EstimateFigure {
            title: format!(
                "{} estimate from {} · {}",
                est.method.name(),
                cmd.track.display(),
                s.name
            ),
            t: &record.t,
            measured: &record.z,
            model: &model,
            rows: &rows,
            theta_track: &est.theta_track,
            band: &band,
            batch,
            theta: est.theta,
            covariance: est.covariance,
            reference: s.theta_star(),
        };
        tables::draw_atomically(path, |tmp| {
            drifter_analysis::figures::estimate_fig::draw(&figure, tmp)
        })?;
    }
    let none = if matches!(est.method, Method::Law(_)) {
        "no interval (a law gives no covariance)"
    } else {
        "no interval (singular information)"
    };
    let verdict = check.as_ref().map(|c| c.verdict);
    // An interval is a 95 % region of the truth only if the fit passed its own tests.
    let label = match verdict {
        Some(Verdict::Inconsistent | Verdict::Ambiguous) => "(not a 95 % interval of the truth)",
        _ => "(95 %)",
    };
    let interval = est
        .half_width_95()
        .map_or(none.into(), |h| format!("± ({:.2e}, {:.2e}) {label}", h[0], h[1]));
    let measured = measured_of(&est).map_or(String::new(), |(c, _)| {
        format!(
            "; its 95 % ellipse covered Θ* in {:.1} % of {} simulated records{}",
            c.percent(),
            c.records,
            if c.holds() {
                ""
            } else if c.percent() < 92.5 {
                " (the interval is narrower than a 95 % one)"
            } else {
                " (the interval is wider than a 95 % one)"
            }
        )
    });
    one_line(&format!(
        "{} from {} rows ({:.1} s): Θ̂ = ({:.5}, {:.5}) {interval}{measured}; {}; {} ({:.2} s)",
        est.method.name(),
        track.t.len(),
        track.t.last().copied().unwrap_or(0.0),
        est.theta.x,
        est.theta.y,
        if est.converged() {
            // The verdict, never `converged` alone; a recursive estimate has no test.
            verdict
                .map_or("no verdict (only an MLE fit is tested)".to_string(), |v| v.word().into())
        } else {
            format!("NOT converged ({})", est.end.word())
        },
        cmd.out.display(),
        start.elapsed().as_secs_f64()
    ));
    for w in &warnings.text {
        eprintln!("warning: {w}");
    }
    if !est.converged() {
        return Err(Error::NoEstimate { method: est.method.name(), end: est.end.word() });
    }
    match check.as_ref().map(|c| c.verdict) {
        Some(Verdict::Inconsistent) => {
            let c = check.as_ref().expect("a verdict");
            let reason = failures(c);
            Err(Error::Untrusted { verdict: "inconsistent", reason: reason.join(", ") })
        }
        Some(Verdict::Ambiguous) => Err(Error::Untrusted {
            verdict: "ambiguous",
            reason: est.second.map_or(String::new(), |(t, d)| {
                format!("a second minimum at ({:.4}, {:.4}) fits within Δχ² = {d:.2}", t.x, t.y)
            }),
        }),
        _ => Ok(()),
    }
}

/// What the command warns of about the model's rudder angles, and the reading's estimated bias.
#[derive(Default)]
struct InputWarnings {
    reading: Option<ReadingError>,
    text: Vec<String>,
}

/// The warnings about the rudder angles: with the track's angles, the bias their reading
/// between rows gives Θ̂ ([`reading_error`]) if it is above [`READING_TOLERANCE`] of `√tr P`,
/// with the row interval that would make it negligible; with the scenario's, a logged angle far
/// from it.
fn input_warnings(
    cmd: &Cmd,
    model_scenario: &drifter::scenario::Scenario,
    track: &drifter_analysis::io::track::Track,
    record: &drifter::identify::Record,
    est: &drifter_analysis::tools::estimation::Estimate,
    free: Nuisance,
) -> InputWarnings {
    let mut w = InputWarnings::default();
    match cmd.input {
        InputArg::Scenario => {
            let (d, row, rudder) = scenario_mismatch(track, &model_scenario.input);
            if d > MISMATCH_WARNING_RAD {
                w.text.push(format!(
                    "row {row}, column `phi{rudder}_rad`: the logged angle is {d:.3} rad from the scenario's [input]; the model uses the scenario's (--input scenario)"
                ));
            }
        }
        InputArg::Track => {
            w.reading =
                reading_error(model_scenario, track, record, est, cmd.rudder_interpolation, free);
            if let Some(r) = w.reading.filter(|r| r.ratio > READING_TOLERANCE) {
                w.text.push(format!(
                    "reading the rudder angles between rows ({}, every {:.3} s) biases Θ̂ by about ({:.2e}, {:.2e}), {:.2} of √tr P; a log every {:.3} s or finer would make it negligible{}",
                    interpolation_word(cmd.rudder_interpolation),
                    r.interval_s,
                    r.bias.x,
                    r.bias.y,
                    r.ratio,
                    r.needed_interval_s.unwrap_or(r.interval_s),
                    if cmd.rudder_interpolation == RudderInterpolation::Linear {
                        ", as would --rudder-interpolation cubic for a smooth schedule; for a known program, --input scenario reads no angles from the log"
                    } else {
                        "; for a known program, --input scenario reads no angles from the log"
                    }
                ));
            }
        }
    }
    w
}

/// The interpolation's value as `--rudder-interpolation` spells it.
fn interpolation_word(i: RudderInterpolation) -> String {
    i.to_possible_value().map_or_else(String::new, |v| v.get_name().to_string())
}
