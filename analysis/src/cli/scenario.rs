//! `drifter scenario`: print a complete scenario as TOML.

use clap::Args;
use drifter_analysis::{Error, Result};

use super::output::ScenarioArgs;

/// Print a complete scenario as TOML (every parameter, editable).
#[derive(Args)]
pub struct Cmd {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Give the printed scenario this name (required before editing a preset: the presets'
    /// names are reserved for the presets).
    #[arg(long)]
    name: Option<String>,
}

/// Runs the command.
pub fn exec(cmd: Cmd) -> Result<()> {
    let mut s = cmd.scenario.load()?;
    if let Some(name) = cmd.name {
        if name.trim().is_empty()
            || name
                .strip_prefix("paper/")
                .is_some_and(|c| c.parse::<drifter::scenario::Case>().is_ok())
        {
            return Err(Error::invalid(format!(
                "--name: `{name}` is empty or reserved for the presets"
            )));
        }
        s.name = name;
    }
    print!("{}", s.to_toml_string());
    Ok(())
}
