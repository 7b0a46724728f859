//! `drifter design`: the rudder schedule of a family that makes the sampled, noisy record carry
//! the most information about `Θ` (D-, A- or E-optimal), written as a scenario input.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use drifter::identify::crlb;
use drifter::identify::design::{evaluate, Criterion, Evaluation, Family};
use drifter::input::{Constant, InputConfig, RudderInput, Sinusoidal};
use drifter_analysis::io::tables;
use drifter_analysis::studies::design::{design, Settings};
use drifter_analysis::{Error, Result};
use polars::prelude::{Column, DataFrame};
use serde::Serialize;
use std::collections::BTreeMap;

use super::output::{
    check_memory, one_line, record_memory, refuse_overwriting_inputs, Progress, ScenarioArgs,
    SensorArgs,
};

/// A schedule family on the command line.
#[derive(Clone, Copy, ValueEnum)]
pub enum FamilyArg {
    /// `--segments` equal segments, a pair of held angles each.
    Piecewise,
    /// Per rudder a mean and `--terms` sinusoids (amplitude, frequency, phase).
    SumOfSinusoids,
}

/// A criterion on the command line.
#[derive(Clone, Copy, ValueEnum)]
pub enum CriterionArg {
    /// Maximise ln det F(T).
    D,
    /// Minimise tr F(T)⁻¹.
    A,
    /// Maximise λ_min F(T).
    E,
}

/// Design a rudder schedule for identifying Θ.
#[derive(Args)]
pub struct Cmd {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Schedule family.
    #[arg(long, value_enum)]
    family: FamilyArg,
    /// Segments of the piecewise family.
    #[arg(long, default_value_t = 6)]
    segments: usize,
    /// Sinusoids per rudder of the sum-of-sinusoids family.
    #[arg(long, default_value_t = 2)]
    terms: usize,
    /// Highest frequency of the sum-of-sinusoids family, rad/s.
    #[arg(long, default_value_t = 3.0)]
    max_frequency: f64,
    /// Criterion: d (log det F), a (trace of the bound), e (smallest eigenvalue of F).
    #[arg(long, value_enum)]
    criterion: CriterionArg,
    /// Record length T, s.
    #[arg(long)]
    horizon: f64,
    /// Rudder limits LO,HI in rad (default: the scenario's `rudder_limits_rad`).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    limits: Option<Vec<f64>>,
    #[command(flatten)]
    sensor: SensorArgs,
    /// Optimiser starts.
    #[arg(long, default_value_t = 8)]
    starts: usize,
    /// Seed of the first start.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Nelder–Mead iterations per start.
    #[arg(long, default_value_t = 400)]
    iterations: u64,
    /// Output TOML: the schedule as a scenario `[input]` and its criterion values in `[design]`.
    #[arg(long)]
    out: PathBuf,
    /// Also write the schedule as CSV (t_s, phi1_rad, phi2_rad every 0.01 s, the model's step), for
    /// a drifter's controller.
    #[arg(long)]
    csv: Option<PathBuf>,
}

/// Criterion values of one evaluation (NaN where the information is singular).
#[derive(Serialize)]
struct Values {
    sqrt_trace_crlb: f64,
    crlb_beta1: f64,
    crlb_beta2: f64,
    log_det_information: f64,
    lambda_min_information: f64,
    leaves_river: bool,
    max_lateral_m: f64,
}

impl Values {
    fn of(e: &Evaluation) -> Values {
        let c = crlb(&e.information);
        let f = &e.information;
        let finite = |v: f64| if v.is_finite() { v } else { f64::NAN };
        Values {
            sqrt_trace_crlb: e.sqrt_trace_crlb.unwrap_or(f64::NAN),
            crlb_beta1: c.map_or(f64::NAN, |c| c[(0, 0)].sqrt()),
            crlb_beta2: c.map_or(f64::NAN, |c| c[(1, 1)].sqrt()),
            log_det_information: finite(-Criterion::D.cost(f)),
            lambda_min_information: finite(-Criterion::E.cost(f)),
            leaves_river: e.leaves_river_at_s.is_some(),
            max_lateral_m: e.max_lateral_m,
        }
    }
}

/// The design file: the schedule as a scenario's `[input]`, and how it was found.
#[derive(Serialize)]
struct DesignFile {
    input: InputConfig,
    design: DesignSection,
}

#[derive(Serialize)]
struct DesignSection {
    family: &'static str,
    criterion: &'static str,
    horizon_s: f64,
    seed: u64,
    starts: usize,
    parameters: Vec<f64>,
    #[serde(flatten)]
    values: Values,
    /// The paper's inputs (eqs (26), (28)) with the same sensor, where they fit the limits.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    paper_input: BTreeMap<&'static str, Values>,
}

/// Most segments of the piecewise family: Nelder–Mead searches 2 × segments dimensions, and its
/// cost grows faster than their square (48 segments, 96 dimensions, already take minutes per
/// start here).
const MAX_SEGMENTS: usize = 48;
/// Most sinusoids per rudder of the sum-of-sinusoids family (3 parameters each, two rudders).
const MAX_TERMS: usize = 16;

/// The schedule family of the command line, each count and frequency checked by its flag.
fn family_of(cmd: &Cmd) -> Result<Family> {
    Ok(match cmd.family {
        FamilyArg::Piecewise if !(1..=MAX_SEGMENTS).contains(&cmd.segments) => {
            return Err(Error::invalid(format!(
                "--segments must be 1 to {MAX_SEGMENTS}, got {}",
                cmd.segments
            )));
        }
        FamilyArg::Piecewise => Family::Piecewise { segments: cmd.segments },
        FamilyArg::SumOfSinusoids if !(1..=MAX_TERMS).contains(&cmd.terms) => {
            return Err(Error::invalid(format!(
                "--terms must be 1 to {MAX_TERMS}, got {}",
                cmd.terms
            )));
        }
        FamilyArg::SumOfSinusoids => {
            if !(cmd.max_frequency.is_finite() && cmd.max_frequency > 0.0) {
                return Err(Error::invalid(format!(
                    "--max-frequency must be positive, got {}",
                    cmd.max_frequency
                )));
            }
            Family::SumOfSinusoids { terms: cmd.terms, max_frequency_rad_s: cmd.max_frequency }
        }
    })
}

/// The paper's two inputs (eqs (26), (28)) scored with the same sensor, where they fit the limits.
fn paper_inputs(
    s: &drifter::scenario::Scenario,
    noise: &drifter::measurement::Sampled,
    measured: drifter::identify::Measured,
    horizon_s: f64,
) -> BTreeMap<&'static str, Values> {
    let mut paper = BTreeMap::new();
    for (name, input) in [
        ("eq26", InputConfig::Constant(Constant::eq26())),
        ("eq28", InputConfig::Sinusoidal(Sinusoidal::eq28())),
    ] {
        let mut ps = s.clone();
        ps.input = input;
        if ps.validate().is_ok() {
            if let Ok(e) = evaluate(&ps, noise, measured, horizon_s) {
                paper.insert(name, Values::of(&e));
            }
        }
    }
    paper
}

/// Row interval of the schedule CSV, s: the model's fixed integration step
/// (`drifter::identify::FIXED_STEP_S`), whatever the sensor's rate. Read back linearly by
/// `drifter scenario --input-csv`, the schedule then differs from the designed one by at most
/// `h²/8 · max|φ̈|` between rows, and not at all at the integrator's own step points; rows at
/// the sensor's rate (1 Hz, say) would cut the slews and sinusoids to straight lines a second
/// long (`analysis/tests/design.rs` measures the round trip's `√tr CRLB`).
pub const SCHEDULE_INTERVAL_S: f64 = drifter::identify::FIXED_STEP_S;

/// The designed schedule sampled every [`SCHEDULE_INTERVAL_S`] over the horizon, as a CSV
/// table that `drifter scenario --input-csv` reads back.
fn write_schedule(
    csv: &std::path::Path,
    s: &drifter::scenario::Scenario,
    input: &InputConfig,
    horizon_s: f64,
    label: String,
) -> Result<()> {
    let n = (horizon_s / SCHEDULE_INTERVAL_S).round() as usize;
    let t: Vec<f64> = (0..=n).map(|k| k as f64 * SCHEDULE_INTERVAL_S).collect();
    let phi = |i: usize| t.iter().map(|&x| input.angle(i, x)).collect::<Vec<_>>();
    let mut frame = DataFrame::new_infer_height(vec![
        Column::new("t_s".into(), t.clone()),
        Column::new("phi1_rad".into(), phi(0)),
        Column::new("phi2_rad".into(), phi(1)),
    ])?;
    let prov = tables::provenance(s, &[("schedule", label)]);
    tables::write(csv, &tables::csv_with_provenance(&mut frame, &prov)?)
}

/// The design file's text: a comment header (scenario, sensor, search), then the schedule as a
/// scenario's `[input]` and the design's `[design]` table, written by serde.
fn design_text(
    cmd: &Cmd,
    s: &drifter::scenario::Scenario,
    settings: &Settings,
    d: &drifter_analysis::studies::design::Design,
    paper: BTreeMap<&'static str, Values>,
) -> Result<String> {
    let file = DesignFile {
        input: d.input.clone(),
        design: DesignSection {
            family: settings.family.name(),
            criterion: settings.criterion.name(),
            horizon_s: cmd.horizon,
            seed: cmd.seed,
            starts: cmd.starts,
            parameters: d.p.clone(),
            values: Values::of(&d.evaluation),
            paper_input: paper,
        },
    };
    let body = toml::to_string(&file)
        .map_err(|e| Error::invalid(format!("the design could not be written as TOML: {e}")))?;
    // Comment lines hold one line each: a name with a line break would end the comment.
    let one_line_name = s.name.replace(['\n', '\r'], " ");
    Ok(format!(
        "# drifter design: {} schedule, {}-optimal over {} s, for scenario `{one_line_name}`\n# sensor: {} at {} Hz (σ {} m, {} m/s, {} rad, {} rad/s); rudder limits [{}, {}] rad\n# {} starts from seed {}, {} criterion evaluations\n# Paste [input] into a scenario to use the schedule.\n\n{body}",
        settings.family.name(),
        settings.criterion.name().to_uppercase(),
        cmd.horizon,
        settings.measured.name(),
        settings.noise.rate_hz,
        settings.noise.position_sigma_m,
        settings.noise.velocity_sigma_m_s,
        settings.noise.heading_sigma_rad,
        settings.noise.angular_velocity_sigma_rad_s,
        s.rudder_limits_rad[0],
        s.rudder_limits_rad[1],
        cmd.starts,
        cmd.seed,
        d.evaluations,
    ))
}

/// Runs the command.
pub fn exec(cmd: Cmd) -> Result<()> {
    let mut s = cmd.scenario.load()?;
    refuse_overwriting_inputs(&cmd.out, &cmd.scenario.scenario)?;
    tables::check_writable(&cmd.out)?;
    if let Some(csv) = &cmd.csv {
        tables::check_table_name(csv, "--csv")?;
        refuse_overwriting_inputs(csv, &cmd.scenario.scenario)?;
        super::output::refuse_shared_outputs(&[("--out", &cmd.out), ("--csv", csv)])?;
        tables::check_writable(csv)?;
    }
    if let Some(l) = &cmd.limits {
        if l.len() != 2 {
            return Err(Error::invalid(format!(
                "--limits takes LO,HI (two numbers), got {}",
                l.len()
            )));
        }
        s.rudder_limits_rad = [l[0], l[1]];
        // The scenario's own input need not fit the new limits; it is replaced anyway.
        s.input = InputConfig::Constant(Constant {
            angles_rad: vec![0.5 * (l[0] + l[1]); s.rudders.len()],
        });
        s.validate().map_err(|e| Error::invalid(format!("--limits: {e}")))?;
    }
    let family = family_of(&cmd)?;
    let criterion = match cmd.criterion {
        CriterionArg::D => Criterion::D,
        CriterionArg::A => Criterion::A,
        CriterionArg::E => Criterion::E,
    };
    if !(cmd.horizon.is_finite() && cmd.horizon > 0.0) {
        return Err(Error::invalid(format!("--horizon must be positive, got {}", cmd.horizon)));
    }
    if cmd.starts == 0 {
        return Err(Error::invalid("--starts must be at least 1"));
    }
    let (noise, measured) = cmd.sensor.sensor(&s)?;
    if cmd.horizon * noise.rate_hz > 1e6 {
        return Err(Error::invalid(format!(
            "--horizon: {} s at {} Hz is more than 10⁶ samples",
            cmd.horizon, noise.rate_hz
        )));
    }
    if cmd.horizon * noise.rate_hz < 1.0 {
        return Err(Error::invalid(format!(
            "--horizon: {} s at {} Hz holds no sample (the first is at {} s), so no schedule carries information",
            cmd.horizon,
            noise.rate_hz,
            1.0 / noise.rate_hz
        )));
    }
    // The starts are scored in parallel, one record each.
    check_memory(
        &record_memory((cmd.horizon * noise.rate_hz).ceil(), rayon::current_num_threads()),
        cmd.scenario.max_memory_gb,
    )?;
    let settings = Settings {
        family,
        criterion,
        horizon_s: cmd.horizon,
        noise,
        measured,
        starts: cmd.starts,
        seed: cmd.seed,
        iterations: cmd.iterations,
    };
    let bar = Progress::new(cmd.starts, "starts", "design");
    let done = std::sync::atomic::AtomicUsize::new(0);
    let start = std::time::Instant::now();
    let d = design(&s, &settings, &|| {
        bar.set(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1)
    })?;
    bar.finish();
    let paper = paper_inputs(&s, &noise, measured, cmd.horizon);
    if let Some(t) = d.evaluation.leaves_river_at_s {
        return Err(Error::invalid(format!(
            "no schedule the design tried keeps the drifter in the river (the best leaves it at t = {t:.2} s); nothing written. Shorten --horizon or narrow --limits"
        )));
    }
    if d.evaluation.sqrt_trace_crlb.is_none() {
        return Err(Error::invalid(format!(
            "no schedule the design tried makes Θ identifiable over {} s (the Fisher information of every one is singular); nothing written. Lengthen --horizon or measure more (--sensor)",
            cmd.horizon
        )));
    }
    let text = design_text(&cmd, &s, &settings, &d, paper)?;
    tables::write(&cmd.out, text.as_bytes())?;
    if let Some(csv) = &cmd.csv {
        let label = format!(
            "{} {}-optimal over {} s",
            family.name(),
            criterion.name().to_uppercase(),
            cmd.horizon
        );
        write_schedule(csv, &s, &d.input, cmd.horizon, label)?;
    }
    one_line(&format!(
        "design: {} {}-optimal over {} s: √tr CRLB {} (cost {:.4e}); {} ({:.1} s, {} evaluations)",
        family.name(),
        criterion.name().to_uppercase(),
        cmd.horizon,
        d.evaluation.sqrt_trace_crlb.map_or("–".into(), |b| format!("{b:.3e}")),
        d.cost,
        cmd.out.display(),
        start.elapsed().as_secs_f64(),
        d.evaluations
    ));
    Ok(())
}
