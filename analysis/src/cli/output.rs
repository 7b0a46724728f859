//! Plumbing every command shares: where a scenario comes from, writing a table with its
//! provenance, Markdown files, progress bars and grid bounds.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use drifter::model::Convention;
use drifter::scenario::{Case, Scenario};
use drifter::sweep::Grid;
use drifter_analysis::io::tables;
use drifter_analysis::study::field::MAX_GRID;
use drifter_analysis::{Error, Result};
use indicatif::{ProgressBar, ProgressStyle};
use polars::prelude::DataFrame;

/// Where the scenario comes from.
#[derive(Args)]
pub struct ScenarioArgs {
    /// Preset family (only `paper`).
    #[arg(long, default_value = "paper")]
    pub preset: String,
    /// Case of the preset: parabolic-constant, parabolic-sinusoidal, uniform-constant,
    /// uniform-sinusoidal.
    #[arg(long, default_value = "parabolic-constant")]
    pub case: String,
    /// Read the scenario from this TOML file instead of a preset (not with --case or --preset).
    #[arg(long, conflicts_with_all = ["case", "preset"])]
    pub scenario: Option<PathBuf>,
    /// Override the sign convention of eqs (2) and (6).
    #[arg(long, value_enum)]
    pub convention: Option<ConventionArg>,
    /// Refuse to start if the run's memory estimate exceeds this many GiB.
    #[arg(long, default_value_t = DEFAULT_MAX_MEMORY_GB)]
    pub max_memory_gb: f64,
}

/// The sign convention of eqs (2) and (6).
#[derive(Clone, Copy, ValueEnum)]
pub enum ConventionArg {
    /// J = [0 1; -1 0] exactly as printed.
    AsPrinted,
    /// The rigid-body-consistent S = [0 -1; 1 0].
    RigidBody,
}

impl ConventionArg {
    /// Kebab-case name, as in scenario files.
    pub fn kebab(self) -> &'static str {
        match self {
            ConventionArg::AsPrinted => "as-printed",
            ConventionArg::RigidBody => "rigid-body",
        }
    }

    /// The core's convention.
    pub fn convention(self) -> Convention {
        match self {
            ConventionArg::AsPrinted => Convention::AsPrinted,
            ConventionArg::RigidBody => Convention::RigidBody,
        }
    }
}

impl ScenarioArgs {
    /// The scenario, validated; the error names the file and the field.
    pub fn load(&self) -> Result<Scenario> {
        let mut s = match &self.scenario {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .map_err(|source| Error::Read { path: path.clone(), source })?;
                Scenario::from_toml_str(&text).map_err(|e| Error::from(e).in_file(path))?
            }
            None => {
                if self.preset != "paper" {
                    return Err(Error::invalid(format!(
                        "unknown preset `{}`; the only preset is `paper`",
                        self.preset
                    )));
                }
                Scenario::paper(self.case.parse::<Case>()?)
            }
        };
        s.validate()?;
        if let Some(path) = &self.scenario {
            reserved_name(&s).map_err(|e| e.in_file(path))?;
        }
        if let Some(c) = self.convention {
            if s.convention != c.convention() && is_preset_name(&s.name) {
                // An edited preset says so in its name.
                s.name = format!("{}/{}", s.name, c.kebab());
            }
            s.convention = c.convention();
        }
        Ok(s)
    }
}

/// A scenario file may carry a preset's name (`paper/CASE`) only if it is that preset, so that
/// no output of an edited drifter is labelled as the paper's case.
fn reserved_name(s: &Scenario) -> Result<()> {
    if !is_preset_name(&s.name) {
        return Ok(());
    }
    let case = s.name.trim_start_matches("paper/");
    if case.parse::<Case>().is_ok_and(|c| Scenario::paper(c) == *s) {
        return Ok(());
    }
    Err(Error::invalid(format!(
        "`name = \"{}\"` is reserved for the unedited preset, and this scenario differs from it; give your drifter its own name (e.g. `drifter scenario --case {case} --name my-drifter`)",
        s.name
    )))
}

/// True for exactly the name of a preset, `paper/CASE`.
fn is_preset_name(name: &str) -> bool {
    name.strip_prefix("paper/").is_some_and(|c| c.parse::<Case>().is_ok())
}

/// Refuses a grid size outside `min..=MAX_GRID`, naming the flag.
pub fn check_grid(flag: &str, n: usize, min: usize) -> Result<()> {
    if (min..=MAX_GRID).contains(&n) {
        Ok(())
    } else {
        Err(Error::invalid(format!("{flag} must be between {min} and {MAX_GRID}, got {n}")))
    }
}

/// The grid's bounds as a provenance line.
pub fn grid_text(g: &Grid) -> String {
    format!(
        "beta1_0 in [{}, {}] x {}, beta2_0 in [{}, {}] x {}",
        g.beta1.lo, g.beta1.hi, g.beta1.n, g.beta2.lo, g.beta2.hi, g.beta2.n
    )
}

/// Writes `frame` as CSV with the provenance of `scenario` and `extra` to `out`.
pub fn emit_table(
    out: &Path,
    frame: &mut DataFrame,
    scenario: &Scenario,
    extra: &[(&str, String)],
) -> Result<()> {
    let prov = tables::provenance(scenario, extra);
    let bytes = tables::csv_with_provenance(frame, &prov)?;
    tables::write(out, &bytes)
}

/// Writes a generated Markdown file: title, a bullet list of settings, then `table`.
pub fn write_markdown(out: &Path, title: &str, header: &[String], table: &str) -> Result<()> {
    let mut text = format!("<!-- generated by the drifter CLI; do not edit -->\n\n{title}\n\n");
    for line in header {
        text.push_str(&format!("- {line}\n"));
    }
    text.push('\n');
    text.push_str(table);
    tables::write(out, text.as_bytes())
}

/// A progress bar counting `len` items called `unit`, on a terminal only.
pub struct Progress(Option<ProgressBar>);

impl Progress {
    /// A bar titled `message`.
    pub fn new(len: usize, unit: &str, message: &str) -> Progress {
        if quiet() || !std::io::stderr().is_terminal() {
            return Progress(None);
        }
        let bar = ProgressBar::new(len as u64);
        bar.set_style(
            ProgressStyle::with_template(&format!(
                "{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{rate}}, ETA {{eta}}"
            ))
            .expect("valid template")
            .with_key("rate", |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                let r = s.per_sec();
                let _ = if r >= 10.0 { write!(w, "{r:.0}/s") } else { write!(w, "{r:.2}/s") };
            })
            .progress_chars("=> "),
        );
        bar.set_message(message.to_string());
        Progress(Some(bar))
    }

    /// No bar (for work that reports only once, at the end).
    pub fn none() -> Progress {
        Progress(None)
    }

    /// Sets the count done.
    pub fn set(&self, done: usize) {
        if let Some(b) = &self.0 {
            b.set_position(done as u64);
        }
    }

    /// Counts one more done.
    pub fn inc(&self) {
        if let Some(b) = &self.0 {
            b.inc(1);
        }
    }

    /// Sets the message.
    pub fn message(&self, message: &str) {
        if let Some(b) = &self.0 {
            b.set_message(message.to_string());
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}

/// Set by `--quiet`: no one-line results and no progress bars.
pub static QUIET: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn quiet() -> bool {
    QUIET.load(std::sync::atomic::Ordering::Relaxed)
}

/// A command's one-line result on standard error (always, unless `--quiet`).
pub fn one_line(text: &str) {
    if !quiet() {
        eprintln!("{text}");
    }
}

/// Writes `text` to standard output. A reader that closed the pipe early (`drifter laws | head -1`)
/// has what it wanted: the rest is dropped without an error. Any other failure names standard
/// output.
pub fn stdout(text: &str) -> Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(Error::Write { path: PathBuf::from("<standard output>"), source: e })
        }
        _ => Ok(()),
    }
}

/// A line on standard error, on a terminal only.
pub fn note(text: &str) {
    if !quiet() && std::io::stderr().is_terminal() {
        eprintln!("{text}");
    }
}

/// Default limit on a run's estimated memory, GiB (a third of a 24-GiB machine).
pub const DEFAULT_MAX_MEMORY_GB: f64 = 8.0;

/// Bytes one integration keeps per output sample, an upper bound: the integrator's dense output
/// (time and up to 160 states), the superposition basis sample and the recorded sample.
pub const BYTES_PER_SAMPLE: f64 = 1536.0;

/// Output samples of one integration of `s` (its horizon over its output interval).
pub fn samples(s: &Scenario) -> f64 {
    (s.convergence.horizon_s / s.integrator.output_interval_s).ceil() + 2.0
}

/// Estimated bytes of `concurrent` integrations of `s` at once.
pub fn run_memory(s: &Scenario, concurrent: usize) -> (f64, String) {
    let n = samples(s);
    (
        n * BYTES_PER_SAMPLE * concurrent as f64,
        format!(
            "{n:.0} samples per integration (horizon {} s / output interval {} s) × {BYTES_PER_SAMPLE} B × {concurrent} at once",
            s.convergence.horizon_s, s.integrator.output_interval_s
        ),
    )
}

/// The largest [`run_memory`] over a study's members (at most 4 096 of them, spread evenly), with
/// rayon's threads running at once.
pub fn study_memory(st: &drifter_analysis::study::Study) -> (f64, String) {
    let threads = rayon::current_num_threads();
    let mut worst = (0.0, String::new());
    for m in st.sample_members(drifter_analysis::study::CHECKED_MEMBERS) {
        for (label, _) in &st.bases {
            if let Ok((s, _)) = st.member_scenario(m, label) {
                let r = run_memory(&s, threads);
                if r.0 > worst.0 {
                    worst = (r.0, format!("member {m}, {label}: {}", r.1));
                }
            }
        }
    }
    worst
}

/// Refuses, before any allocation, a run whose estimate exceeds `limit_gb`.
pub fn check_memory(estimate: &(f64, String), limit_gb: f64) -> Result<()> {
    let gib = estimate.0 / f64::from(1u32 << 30);
    if !(limit_gb.is_finite() && limit_gb > 0.0) {
        return Err(Error::invalid(format!("--max-memory-gb must be positive, got {limit_gb}")));
    }
    if gib > limit_gb {
        return Err(Error::invalid(format!(
            "this run needs an estimated {gib:.1} GiB ({}), above the limit of {limit_gb} GiB; shorten convergence.horizon_s, coarsen integrator.output_interval_s, or raise the limit with --max-memory-gb",
            estimate.1
        )));
    }
    Ok(())
}

/// The sensor flags of the commands that score a record (`crlb`, `design`).
#[derive(Args)]
pub struct SensorArgs {
    /// Multiply the noise standard deviations by this (the scenario's sampled measurement, or
    /// the GNSS/IMU defaults of src/measurement.rs if it has none).
    #[arg(long, default_value_t = 1.0)]
    pub noise_factor: f64,
    /// Samples per second (default: the measurement's rate).
    #[arg(long)]
    pub rate_hz: Option<f64>,
    /// Measured quantities, comma-separated: position, velocity, heading, turn-rate.
    #[arg(long, value_delimiter = ',', default_value = "position,velocity,heading,turn-rate")]
    pub measured: Vec<String>,
}

impl SensorArgs {
    /// The scenario's sensor with these changes.
    pub fn sensor(
        &self,
        s: &Scenario,
    ) -> Result<(drifter::measurement::Sampled, drifter::identify::Measured)> {
        sensor(s, self.noise_factor, self.rate_hz, &self.measured)
    }
}

/// The scenario's sensor with the command line's changes.
fn sensor(
    s: &Scenario,
    noise_factor: f64,
    rate_hz: Option<f64>,
    measured: &[String],
) -> Result<(drifter::measurement::Sampled, drifter::identify::Measured)> {
    let mut noise = match s.measurement {
        drifter::measurement::Measurement::Sampled(m) => m,
        drifter::measurement::Measurement::Exact => drifter::measurement::Sampled::gnss_imu(0),
    };
    if !(noise_factor.is_finite() && noise_factor > 0.0) {
        return Err(Error::invalid(format!(
            "--noise-factor must be positive (noise-free measurements make the information unbounded), got {noise_factor}"
        )));
    }
    noise = noise.scaled(noise_factor);
    if let Some(r) = rate_hz {
        if !(r.is_finite() && r > 0.0 && r <= 1000.0) {
            return Err(Error::invalid(format!("--rate-hz must be in (0, 1000], got {r}")));
        }
        noise.rate_hz = r;
    }
    Ok((noise, parse_measured(measured)?))
}

/// `--measured` as a set of measured quantities: position, velocity, heading, turn-rate.
pub fn parse_measured(names: &[String]) -> Result<drifter::identify::Measured> {
    let mut m = drifter::identify::Measured {
        position: false,
        velocity: false,
        heading: false,
        turn_rate: false,
    };
    for n in names {
        match n.as_str() {
            "position" => m.position = true,
            "velocity" => m.velocity = true,
            "heading" => m.heading = true,
            "turn-rate" => m.turn_rate = true,
            other => {
                return Err(Error::invalid(format!(
                    "--measured: unknown quantity `{other}`; choose from position, velocity, heading, turn-rate"
                )))
            }
        }
    }
    Ok(m)
}

/// Refuses an output path that is one of the inputs (the same file, by canonical path).
pub fn refuse_overwriting_inputs<'a>(
    out: &Path,
    inputs: impl IntoIterator<Item = &'a PathBuf>,
) -> Result<()> {
    if out.as_os_str() == "-" {
        return Ok(());
    }
    for i in inputs {
        if same_file(out, i) {
            return Err(Error::invalid(format!(
                "the output {} is also an input; choose another output path",
                out.display()
            )));
        }
    }
    Ok(())
}

/// Whether `a` and `b` name the same file, however spelled: the same inode when both exist
/// (symlinks and hard links included), else the same canonical folder and file name.
pub fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
        return ma.dev() == mb.dev() && ma.ino() == mb.ino();
    }
    let resolved = |p: &Path| -> Option<PathBuf> {
        if let Ok(c) = p.canonicalize() {
            return Some(c);
        }
        let parent = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.canonicalize().ok()?,
            _ => std::env::current_dir().ok()?,
        };
        Some(parent.join(p.file_name()?))
    };
    matches!((resolved(a), resolved(b)), (Some(x), Some(y)) if x == y)
}
