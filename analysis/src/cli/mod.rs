//! The command line: one module per command (or small family of commands), each declaring its
//! flags and running them; [`output`] holds what they share.

mod bench;
mod control;
mod crlb;
mod data;
mod design;
mod engines;
mod estimate;
mod map;
mod output;
mod scenario;
mod search;
mod simulate;
mod studies;
mod study;
mod sweep;
mod validate;

use clap::{Parser, Subcommand};
use drifter_analysis::Result;

/// The `drifter` command line.
#[derive(Parser)]
#[command(
    name = "drifter",
    version,
    about = "Steerable-drifter adaptive estimation: scenarios, convergence maps, simulated \
             logs, estimates from a track, experiment design and steering"
)]
pub struct Cli {
    /// No one-line results and no progress bars (for scripts); errors are still printed.
    #[arg(long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

/// The commands: the user's first, in the order of the README's story; then the pipeline's own
/// (what `make` runs), hidden from the main list and listed under a heading of their own by
/// [`command`] (`drifter help COMMAND` still describes each).
#[derive(Subcommand)]
enum Command {
    /// Print a complete scenario as TOML (every parameter, editable).
    Scenario(scenario::Cmd),
    /// Sweep and draw the convergence map of any scenario (your own drifter) in one command.
    Map(map::Cmd),
    /// Simulate one initial estimate and write the time series (state, φ, y, Φ, Θ, ε) as CSV,
    /// or with --measured a noisy track in the format `estimate` reads.
    Simulate(simulate::Cmd),
    /// Estimate Θ with its covariance from a recorded track (CSV or Parquet) by maximum
    /// likelihood, a recursive estimator or an adaptation law.
    Estimate(estimate::Cmd),
    /// The Cramér–Rao bound on Θ against record length for a scenario's sampled, noisy record.
    Crlb(crlb::Cmd),
    /// Design a rudder schedule (piecewise or sum of sinusoids) that makes Θ identifiable:
    /// D-, A- or E-optimal Fisher information over a record length, within the rudder limits.
    Design(design::Cmd),
    /// Steer the drifter to a cross-stream lane in the closed loop, the estimator of the loop
    /// on the same measurement; writes the run as a track.
    Control(control::Cmd),
    /// Convergence time over the grid of initial estimates of eqs (22)–(23), as CSV.
    Sweep(sweep::Cmd),
    /// Declarative parameter studies: run a study file (or one shard of it), merge shards.
    Study {
        #[command(subcommand)]
        action: study::Action,
    },
    /// Write the parabolic and uniform flow speeds across the river (data of Fig 2).
    #[command(hide = true)]
    FlowProfile(data::FlowProfile),
    /// Draw one figure of the registry from the data folder.
    #[command(hide = true)]
    Figure(data::Figure),
    /// List the figure registry: id, paper figure, part (`make figures` or `make all`), inputs,
    /// output, drawing module.
    #[command(hide = true)]
    Registry,
    /// List the adaptation laws of the estimator comparison, one name a line.
    #[command(hide = true)]
    Laws,
    /// Summarise the four sweeps beside the paper's values (CSV and Markdown).
    #[command(hide = true)]
    Summary(data::Summary),
    /// The reproduction study: sensitivity scan, calibration, claims, trench; writes the report
    /// and the scan table.
    #[command(hide = true)]
    Reproduce(studies::Reproduce),
    /// The joint search over every undisclosed choice (`make repro-search`): summarise its
    /// full table, or check a sample of its members against their committed rows.
    #[command(hide = true)]
    ReproSearch {
        #[command(subcommand)]
        action: search::Action,
    },
    /// The estimator comparison: every law on the four paper cases, noise-free maps, gain
    /// sensitivity and measurement noise; writes the data tables, the results table and the
    /// report.
    #[command(hide = true)]
    Estimators(studies::Estimators),
    /// The identifiability study: the Cramér–Rao bound per case, noise level, rate and measured
    /// quantities, and a seeded Monte Carlo of the MLE, the EKF and every law against it;
    /// writes the table, its copy in the data folder and the report.
    #[command(hide = true)]
    Identifiability(studies::Identifiability),
    /// The experiment-design study: designed rudder schedules against the paper's inputs
    /// (analysis/DESIGN.md).
    #[command(hide = true)]
    DesignStudy(studies::DesignStudy),
    /// The online-estimation study: the EKF, iterated EKF, unscented KF and moving-horizon MLE
    /// against the bound on seeded records at every noise level (analysis/ONLINE.md).
    #[command(hide = true)]
    OnlineStudy(studies::OnlineStudy),
    /// The motion-modes study: constant rudder angles over the rudder limits in both flows, and
    /// the cross-stream displacement of each (analysis/CONTROL.md).
    #[command(hide = true)]
    ControlStudy(studies::ControlStudy),
    /// The steering study: the reachable set across the stream and lane changes under feedback
    /// (analysis/STEERING.md).
    #[command(hide = true)]
    SteeringStudy(studies::SteeringStudy),
    /// The benchmark history (`benches/history.csv`): record a row per benchmark, or check
    /// today's instruction counts against the latest rows.
    #[command(hide = true)]
    Bench {
        #[command(subcommand)]
        action: bench::Action,
    },
    /// The validation suite of `estimate`: a seeded family of drifters, each record through the
    /// track path, against the truth (analysis/VALIDATION.md).
    #[command(hide = true)]
    Validate(validate::Cmd),
    /// The engine check: both engines on every grid point of the four paper cases, and their
    /// agreement.
    #[command(hide = true)]
    CheckEngines(engines::CheckEngines),
    /// The tolerance study: mean convergence time of the four paper cases with rtol, atol and
    /// sampling refined.
    #[command(hide = true)]
    Refine(engines::Refine),
}

/// The command line's definition, with the pipeline's commands listed after the user's under
/// their own heading, each by the words of its description before the first colon or full stop
/// that ends a clause.
pub fn command() -> clap::Command {
    use clap::CommandFactory;
    let cmd = Cli::command();
    let pipeline: Vec<(String, String)> = cmd
        .get_subcommands()
        .filter(|s| s.is_hide_set())
        .map(|s| {
            let about = s.get_about().map(|a| a.to_string()).unwrap_or_default();
            let cut = [": ", ". "].iter().filter_map(|p| about.find(p)).min();
            let short = about[..cut.unwrap_or(about.len())].trim_end_matches('.').to_string();
            (s.get_name().to_string(), short)
        })
        .collect();
    let width = pipeline.iter().map(|(n, _)| n.len()).max().unwrap_or(0);
    let mut text = String::from(
        "Pipeline commands (what `make figures`, `make all` and the studies run; `drifter help \
         COMMAND` for one):\n",
    );
    for (name, about) in pipeline {
        text.push_str(&format!("  {name:width$}  {about}\n"));
    }
    text.push('\n');
    text.push_str(EXIT_CODES);
    cmd.after_help(text)
}

/// Parses the process's arguments against [`command`].
pub fn try_parse() -> std::result::Result<Cli, clap::Error> {
    use clap::FromArgMatches;
    let matches = command().try_get_matches()?;
    Cli::from_arg_matches(&matches)
}

const EXIT_CODES: &str = "Exit codes: 0 success; 1 the command failed (the message names the \
    file, field or flag); 2 the command line itself is invalid; 3 `estimate` wrote an estimate \
    whose residuals fail the goodness-of-fit test (verdict `inconsistent`: its interval is not a \
    confidence region of the truth); 4 `estimate` found a second minimum that fits as well \
    (verdict `ambiguous`).";

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    output::QUIET.store(cli.quiet, std::sync::atomic::Ordering::Relaxed);
    match cli.command {
        Command::Map(c) => map::exec(c),
        Command::Crlb(c) => crlb::exec(c),
        Command::Design(c) => design::exec(c),
        Command::Scenario(c) => scenario::exec(c),
        Command::Simulate(c) => simulate::exec(c),
        Command::Estimate(c) => estimate::exec(c),
        Command::Control(c) => control::exec(c),
        Command::Sweep(c) => sweep::exec(c),
        Command::FlowProfile(c) => data::flow_profile(c),
        Command::Figure(c) => data::figure(c),
        Command::Registry => data::registry(),
        Command::Laws => {
            let names = drifter_analysis::studies::estimators::law::law_names();
            output::stdout(&names.iter().map(|n| format!("{n}\n")).collect::<String>())
        }
        Command::Summary(c) => data::summary(c),
        Command::Reproduce(c) => studies::reproduce(c),
        Command::ReproSearch { action } => search::run(action),
        Command::Estimators(c) => studies::estimators(c),
        Command::Identifiability(c) => studies::identifiability(c),
        Command::DesignStudy(c) => studies::design_study(c),
        Command::OnlineStudy(c) => studies::online_study(c),
        Command::ControlStudy(c) => studies::control_study(c),
        Command::SteeringStudy(c) => studies::steering_study(c),
        Command::Study { action } => study::exec(action),
        Command::Bench { action } => bench::exec(action),
        Command::Validate(c) => validate::exec(c),
        Command::CheckEngines(c) => engines::check_engines(c),
        Command::Refine(c) => engines::refine(c),
    }
}
