//! `drifter scenario`: print a complete scenario as TOML.

use clap::Args;
use drifter_analysis::Result;

use super::output::ScenarioArgs;

/// Print a complete scenario as TOML (every parameter, editable).
#[derive(Args)]
pub struct Cmd {
    #[command(flatten)]
    scenario: ScenarioArgs,
}

/// Runs the command.
pub fn exec(cmd: Cmd) -> Result<()> {
    print!("{}", cmd.scenario.load()?.to_toml_string());
    Ok(())
}
