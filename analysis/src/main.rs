//! `drifter`: command-line front end of the analysis pipeline.
//!
//! Every subcommand takes its scenario from `--case` (a `paper` preset) or `--scenario FILE.toml`
//! and may override the sign convention with `--convention`. Errors end the program with a
//! one-line message on standard error and a non-zero exit code.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Parser, Subcommand, ValueEnum};
use drifter::model::{Convention, V2};
use drifter::scenario::{Case, Scenario};
use drifter::simulate::simulate_from;
use drifter::sweep::{sweep, Engine, Grid};
use drifter_analysis::tables;
use indicatif::{ProgressBar, ProgressStyle};

#[derive(Parser)]
#[command(
    name = "drifter",
    version,
    about = "Steerable-drifter adaptive estimation: scenarios, simulations and convergence-map sweeps"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Where the scenario comes from.
#[derive(Args)]
struct ScenarioArgs {
    /// Preset family (only `paper`).
    #[arg(long, default_value = "paper")]
    preset: String,
    /// Case of the preset: parabolic-constant, parabolic-sinusoidal, uniform-constant,
    /// uniform-sinusoidal.
    #[arg(long, default_value = "parabolic-constant")]
    case: String,
    /// Read the scenario from this TOML file instead of a preset.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Override the sign convention of eqs (2) and (6).
    #[arg(long, value_enum)]
    convention: Option<ConventionArg>,
}

#[derive(Clone, Copy, ValueEnum)]
enum ConventionArg {
    /// J = [0 1; -1 0] exactly as printed.
    AsPrinted,
    /// The rigid-body-consistent S = [0 -1; 1 0].
    RigidBody,
}

#[derive(Clone, Copy, ValueEnum)]
enum EngineArg {
    /// One integration per case: Θ(t) = M(t) Θ0 + c(t).
    Superposition,
    /// One full simulation per grid point.
    Literal,
}

#[derive(Subcommand)]
enum Command {
    /// Print a complete scenario as TOML (every parameter, editable).
    Scenario {
        #[command(flatten)]
        scenario: ScenarioArgs,
    },
    /// Simulate one initial estimate and write the time series (state, φ, y, Φ, Θ, ε) as CSV.
    Simulate {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Initial estimate β1,β2 (default: the scenario's `initial_estimate`).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        theta0: Option<Vec<f64>>,
        /// Output CSV file (`-` for standard output).
        #[arg(long)]
        out: PathBuf,
    },
    /// Convergence time over the grid of initial estimates of eqs (22)–(23), as CSV.
    Sweep {
        #[command(flatten)]
        scenario: ScenarioArgs,
        /// Points per axis (the paper uses 101).
        #[arg(long, default_value_t = 101)]
        grid: usize,
        /// Sweep engine.
        #[arg(long, value_enum, default_value = "superposition")]
        engine: EngineArg,
        /// Output CSV file (`-` for standard output).
        #[arg(long)]
        out: PathBuf,
    },
}

/// Largest grid accepted per axis (1001² points is already 10⁶ integrations literally).
const MAX_GRID: usize = 1001;

fn load(args: &ScenarioArgs) -> Result<Scenario, String> {
    let mut s = match &args.scenario {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read scenario {}: {e}", path.display()))?;
            Scenario::from_toml_str(&text).map_err(|e| format!("{}: {e}", path.display()))?
        }
        None => {
            if args.preset != "paper" {
                return Err(format!(
                    "unknown preset `{}`; the only preset is `paper`",
                    args.preset
                ));
            }
            Scenario::paper(args.case.parse::<Case>().map_err(|e| e.to_string())?)
        }
    };
    if let Some(c) = args.convention {
        s.convention = match c {
            ConventionArg::AsPrinted => Convention::AsPrinted,
            ConventionArg::RigidBody => Convention::RigidBody,
        };
    }
    s.validate().map_err(|e| e.to_string())?;
    Ok(s)
}

fn progress_bar(len: usize) -> Option<ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} points, {per_sec}, ETA {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    Some(bar)
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Scenario { scenario } => {
            print!("{}", load(&scenario)?.to_toml_string());
            Ok(())
        }
        Command::Simulate { scenario, theta0, out } => {
            let s = load(&scenario)?;
            let theta0 = match theta0.as_deref() {
                None => s.initial_estimate(),
                Some([b1, b2]) if b1.is_finite() && b2.is_finite() => V2::new(*b1, *b2),
                Some(_) => return Err("--theta0 takes two finite numbers, e.g. -4.5,-3.5".into()),
            };
            let traj = simulate_from(&s, &theta0).map_err(|e| e.to_string())?;
            let mut frame = tables::trajectory_frame(&traj).map_err(|e| e.to_string())?;
            let outcome = traj.convergence(&s.convergence);
            let prov = tables::provenance(
                &s,
                &[
                    ("theta0", format!("{}, {}", theta0.x, theta0.y)),
                    ("outcome", outcome.to_string()),
                ],
            );
            let bytes =
                tables::csv_with_provenance(&mut frame, &prov).map_err(|e| e.to_string())?;
            tables::write_atomically(&out, &bytes)
                .map_err(|e| format!("cannot write {}: {e}", out.display()))?;
            if std::io::stderr().is_terminal() {
                eprintln!("{}: {outcome}; {} samples", s.name, traj.samples.len());
            }
            Ok(())
        }
        Command::Sweep { scenario, grid, engine, out } => {
            if grid == 0 || grid > MAX_GRID {
                return Err(format!("--grid must be between 1 and {MAX_GRID}, got {grid}"));
            }
            let s = load(&scenario)?;
            let g = Grid::paper(grid);
            let engine = match engine {
                EngineArg::Superposition => Engine::Superposition,
                EngineArg::Literal => Engine::Literal,
            };
            let bar = (engine == Engine::Literal).then(|| progress_bar(g.len())).flatten();
            if let Some(b) = &bar {
                b.set_message(s.name.clone());
            }
            let start = Instant::now();
            let result = sweep(&s, &g, engine, &|n| {
                if let Some(b) = &bar {
                    b.set_position(n as u64);
                }
            })
            .map_err(|e| e.to_string())?;
            if let Some(b) = &bar {
                b.finish_and_clear();
            }
            let elapsed = start.elapsed();
            let mut frame = tables::sweep_frame(&result).map_err(|e| e.to_string())?;
            let prov = tables::provenance(
                &s,
                &[
                    ("engine", engine.name().to_string()),
                    (
                        "grid",
                        format!(
                            "beta1_0 in [{}, {}] x {}, beta2_0 in [{}, {}] x {}",
                            g.beta1.lo, g.beta1.hi, g.beta1.n, g.beta2.lo, g.beta2.hi, g.beta2.n
                        ),
                    ),
                ],
            );
            let bytes =
                tables::csv_with_provenance(&mut frame, &prov).map_err(|e| e.to_string())?;
            tables::write_atomically(&out, &bytes)
                .map_err(|e| format!("cannot write {}: {e}", out.display()))?;
            if std::io::stderr().is_terminal() {
                let sm = result.summary();
                eprintln!(
                    "{}: {} of {} points converged, mean {} ({} engine, {:.3} s)",
                    s.name,
                    sm.converged,
                    sm.points,
                    sm.mean_s.map_or("n/a".into(), |m| format!("{m:.3} s")),
                    engine.name(),
                    elapsed.as_secs_f64()
                );
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                print!("{e}");
                return ExitCode::SUCCESS;
            }
            let text = e.to_string();
            let first = text.lines().next().unwrap_or("invalid arguments");
            eprintln!("drifter: {}", first.trim_start_matches("error: "));
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("drifter: {}", msg.lines().next().unwrap_or(&msg));
            ExitCode::FAILURE
        }
    }
}
