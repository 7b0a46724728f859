//! Markdown output: tables from data frames or rows, and generated sections embedded in a
//! hand-written document.

use polars::prelude::*;

use crate::error::{Error, Result};

/// A Markdown table from a header and rows of cells.
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut out =
        format!("| {} |\n|{}|\n", header.join(" | "), vec!["---"; header.len()].join("|"));
    for r in rows {
        out.push_str(&format!("| {} |\n", r.join(" | ")));
    }
    out
}

/// A data frame as a GitHub-flavoured Markdown table; floats with `digits` significant
/// decimals after the point, missing values as `–`.
pub fn markdown(frame: &DataFrame, digits: usize) -> String {
    let names: Vec<String> = frame.get_column_names().iter().map(|n| n.to_string()).collect();
    let mut out = format!("| {} |\n|{}|\n", names.join(" | "), vec!["---"; names.len()].join("|"));
    for row in 0..frame.height() {
        let cells: Vec<String> = frame
            .columns()
            .iter()
            .map(|c| match c.get(row) {
                Ok(AnyValue::Null) | Err(_) => "–".to_string(),
                Ok(AnyValue::Float64(x)) => {
                    if x != 0.0 && x.abs() < 10f64.powi(-(digits as i32)) {
                        format!("{x:.2e}")
                    } else {
                        format!("{x:.digits$}")
                    }
                }
                Ok(AnyValue::String(s)) => s.to_string(),
                Ok(v) => v.to_string(),
            })
            .collect();
        out.push_str(&format!("| {} |\n", cells.join(" | ")));
    }
    out
}

/// Replaces the text between `<!-- begin NAME -->` and `<!-- end NAME -->` in `doc`.
pub fn embed(doc: &str, name: &str, content: &str) -> Result<String> {
    let (b, e) = (format!("<!-- begin {name} -->"), format!("<!-- end {name} -->"));
    let start =
        doc.find(&b).ok_or_else(|| Error::invalid(format!("marker `{b}` not found")))? + b.len();
    let end =
        doc[start..].find(&e).ok_or_else(|| Error::invalid(format!("marker `{e}` not found")))?
            + start;
    Ok(format!("{}\n{}{}", &doc[..start], content, &doc[end..]))
}
