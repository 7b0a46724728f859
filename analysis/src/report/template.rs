//! Report templates: Markdown files with `{{name}}` placeholders, compiled into the binary
//! (`include_str!`), so that the prose can be edited without reading Rust while every number
//! still comes from the build.

use std::collections::BTreeMap;

use crate::error::{Error, Result};

/// `template` with every `{{name}}` replaced by its value. A placeholder without a value, or a
/// value without a placeholder, is an error, so a template and its filler cannot drift apart.
pub fn fill(template: &str, values: &[(&str, String)]) -> Result<String> {
    let map: BTreeMap<&str, &str> = values.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let mut used = std::collections::BTreeSet::new();
    let mut out = String::with_capacity(template.len());
    let mut rest = template;
    while let Some(i) = rest.find("{{") {
        out.push_str(&rest[..i]);
        let after = &rest[i + 2..];
        let j = after.find("}}").ok_or_else(|| {
            Error::invalid(format!(
                "template: unclosed placeholder at `{}`",
                &rest[i..(i + 20).min(rest.len())]
            ))
        })?;
        let key = &after[..j];
        let value = map
            .get(key)
            .ok_or_else(|| Error::invalid(format!("template: no value for `{{{{{key}}}}}`")))?;
        out.push_str(value);
        used.insert(key);
        rest = &after[j + 2..];
    }
    out.push_str(rest);
    if let Some(unused) = map.keys().find(|k| !used.contains(*k)) {
        return Err(Error::invalid(format!("template: `{unused}` has no placeholder")));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_are_replaced_and_mismatches_refused() {
        let t = "a {{x}} b {{y}}\n";
        assert_eq!(fill(t, &[("x", "1".into()), ("y", "2".into())]).unwrap(), "a 1 b 2\n");
        assert!(fill(t, &[("x", "1".into())]).is_err());
        assert!(fill(t, &[("x", "1".into()), ("y", "2".into()), ("z", "3".into())]).is_err());
    }
}
