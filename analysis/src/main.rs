//! `drifter`: command-line front end of the analysis pipeline.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use drifter::scenario::{Case, Scenario};

#[derive(Parser)]
#[command(
    name = "drifter",
    version,
    about = "Steerable-drifter adaptive estimation: scenarios, simulations, sweeps"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print a complete scenario as TOML (every parameter, editable).
    Scenario {
        /// Preset to print.
        #[arg(long, default_value = "paper")]
        preset: String,
        /// Which of the four cases (parabolic-constant, parabolic-sinusoidal, uniform-constant,
        /// uniform-sinusoidal).
        #[arg(long, default_value = "parabolic-constant")]
        case: String,
        /// Read this scenario file instead of a preset (it is validated, then printed).
        #[arg(long)]
        scenario: Option<std::path::PathBuf>,
    },
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Scenario { preset, case, scenario } => {
            let s = match scenario {
                Some(path) => {
                    let text = std::fs::read_to_string(&path)
                        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
                    Scenario::from_toml_str(&text)
                        .map_err(|e| format!("{}: {e}", path.display()))?
                }
                None => {
                    if preset != "paper" {
                        return Err(format!(
                            "unknown preset `{preset}`; the only preset is `paper`"
                        ));
                    }
                    Scenario::paper(case.parse::<Case>().map_err(|e| e.to_string())?)
                }
            };
            print!("{}", s.to_toml_string());
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("drifter: {}", msg.lines().next().unwrap_or(&msg));
            ExitCode::FAILURE
        }
    }
}
