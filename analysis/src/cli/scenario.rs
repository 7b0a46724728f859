//! `drifter scenario`: print a complete scenario as TOML.

use clap::Args;
use drifter_analysis::{Error, Result};

use super::output::{self, ScenarioArgs};

/// Print a complete scenario as TOML (every parameter, editable).
#[derive(Args)]
pub struct Cmd {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Give the printed scenario this name (required before editing a preset: the presets'
    /// names are reserved for the presets).
    #[arg(long)]
    name: Option<String>,
    /// Replace the input by the rudder schedule in this CSV or Parquet file (`t_s`,
    /// `phi1_rad`, `phi2_rad`; e.g. from `drifter design --csv` or a controller), linear
    /// between rows and checked against the scenario's rudder limits.
    #[arg(long)]
    input_csv: Option<std::path::PathBuf>,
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
    if let Some(path) = &cmd.input_csv {
        if s.name
            .strip_prefix("paper/")
            .is_some_and(|c| c.parse::<drifter::scenario::Case>().is_ok())
        {
            return Err(Error::invalid(
                "--input-csv changes the preset's input, so the result needs a name of its own: add --name",
            ));
        }
        let table = drifter_analysis::io::track::read_schedule(path, s.rudder_limits_rad)?;
        s.input = drifter::input::InputConfig::Table(table);
        s.validate().map_err(|e| Error::from(e).in_file(path))?;
    }
    output::stdout(&s.to_toml_string())?;
    Ok(())
}
