//! Reading the pipeline's own CSV tables back, with the scenario recorded in their provenance.

use std::path::Path;

use drifter::scenario::Scenario;
use polars::prelude::*;

use crate::error::{Error, Result};

/// Columns of a table read back, by name.
pub struct Columns {
    /// The rows.
    pub frame: DataFrame,
}

/// A table written by the `drifter` CLI and the scenario its provenance records.
pub struct Table {
    /// The rows.
    pub columns: Columns,
    /// The scenario that produced them.
    pub scenario: Scenario,
    /// `key: value` provenance lines other than the scenario TOML.
    pub provenance: Vec<(String, String)>,
}

/// Reads a CSV table with `#` provenance lines (see [`super::tables::provenance`]).
pub fn read_table(path: &Path) -> Result<Table> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
    let mut toml = String::new();
    let mut provenance = Vec::new();
    let mut in_toml = false;
    for line in text.lines().take_while(|l| l.starts_with('#')) {
        let body = line.trim_start_matches('#');
        let body = body.strip_prefix(' ').unwrap_or(body);
        if in_toml {
            toml.push_str(body.strip_prefix("  ").unwrap_or(body));
            toml.push('\n');
        } else if body == "scenario TOML follows" {
            in_toml = true;
        } else if let Some((k, v)) = body.split_once(": ") {
            provenance.push((k.to_string(), v.to_string()));
        }
    }
    let scenario = Scenario::from_toml_str(&toml)
        .map_err(|e| Error::data(path, format!("provenance scenario: {e}")))?;
    Ok(Table { columns: read_study_table(path)?, scenario, provenance })
}

impl std::ops::Deref for Table {
    type Target = Columns;
    fn deref(&self) -> &Columns {
        &self.columns
    }
}

impl Table {
    /// A provenance value.
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.provenance.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }
}

impl Columns {
    /// A float column; nulls become `None`.
    pub fn f64s(&self, name: &str) -> Result<Vec<Option<f64>>> {
        let c = self.frame.column(name)?;
        let c = c.cast(&DataType::Float64)?;
        Ok(c.f64()?.iter().collect())
    }

    /// A float column without nulls.
    pub fn f64s_dense(&self, name: &str) -> Result<Vec<f64>> {
        self.f64s(name)?
            .into_iter()
            .map(|v| v.ok_or_else(|| Error::invalid(format!("column {name} has missing values"))))
            .collect()
    }

    /// A boolean column (`true`/`false`); nulls are false.
    pub fn bools(&self, name: &str) -> Result<Vec<bool>> {
        let c = self.frame.column(name)?.cast(&DataType::Boolean)?;
        Ok(c.bool()?.iter().map(|b| b.unwrap_or(false)).collect())
    }

    /// A string column.
    pub fn strings(&self, name: &str) -> Result<Vec<String>> {
        let c = self.frame.column(name)?;
        Ok(c.str()?.iter().map(|s| s.unwrap_or_default().to_string()).collect())
    }
}

/// Reads the rows of any table of the pipeline (`#` comment lines first), e.g. a study table
/// of `drifter study run` or `merge`.
pub fn read_study_table(path: &Path) -> Result<Columns> {
    let frame = CsvReadOptions::default()
        .with_has_header(true)
        .map_parse_options(|p| p.with_comment_prefix(Some("#")))
        .try_into_reader_with_file_path(Some(path.to_path_buf()))
        .and_then(|r| r.finish())
        .map_err(|e| Error::data(path, e.to_string()))?;
    Ok(Columns { frame })
}
