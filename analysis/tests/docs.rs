//! The README and `docs/` stay true: short, every link resolving, every `make` target and
//! `drifter` command they name existing, and no measured number (a time, a size, a test count)
//! outside the blocks a run writes, unless it is a documented setting listed below.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// README.md and every page of docs/, with their text.
fn documents() -> Vec<(PathBuf, String)> {
    let mut paths = vec![root().join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    paths.extend(docs);
    paths
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p, text)
        })
        .collect()
}

/// `text` without the blocks between `<!-- begin NAME -->` and `<!-- end NAME -->` (what a run
/// writes) and without `docs/timings.md` as a whole (written by `make timings`).
fn authored(path: &Path, text: &str) -> String {
    if path.ends_with("docs/timings.md") {
        return String::new();
    }
    let mut out = String::new();
    let mut rest = text;
    while let Some(b) = rest.find("<!-- begin ") {
        out.push_str(&rest[..b]);
        let name_end = rest[b..].find(" -->").expect("a closed begin marker") + b;
        let name = &rest[b + "<!-- begin ".len()..name_end];
        let end = format!("<!-- end {name} -->");
        let e = rest[name_end..].find(&end).unwrap_or_else(|| panic!("no `{end}`")) + name_end;
        rest = &rest[e + end.len()..];
    }
    out.push_str(rest);
    out
}

#[test]
fn the_readme_is_at_most_150_lines() {
    let text = std::fs::read_to_string(root().join("README.md")).unwrap();
    let lines = text.lines().count();
    assert!(lines <= 150, "README.md has {lines} lines");
}

#[test]
fn every_relative_link_resolves() {
    let mut broken = Vec::new();
    for (path, text) in documents() {
        let dir = path.parent().unwrap();
        for (k, _) in text.match_indices("](") {
            let target = &text[k + 2..];
            let Some(end) = target.find(')') else { continue };
            let target = target[..end].split('#').next().unwrap();
            if target.is_empty() || target.contains("://") || target.contains(' ') {
                continue;
            }
            if !dir.join(target).exists() {
                broken.push(format!("{}: {target}", path.display()));
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

/// Settings the documents state with a unit of time or size: they are chosen, not measured.
/// Each phrase must still occur, so that a stale entry fails too.
const SETTINGS: [(&str, &str); 6] = [
    ("docs/choices.md", "samples every 1 ms"), // the scenario's output interval
    ("docs/engines.md", "`RECORDING_S` = 5 ms"), // the split basis's recording interval
    ("docs/tests.md", "≤ 1 ms"),               // a tolerance of the engine-agreement test
    ("docs/layout.md", "exceeds\n8 GiB"),      // the default of --max-memory-gb
    ("docs/figures.md", "at or below 1 MB"),   // checked by figures_are_at_most_1_mb below
    ("docs/tests.md", "at most 1 MB"),         // the same check, described
];

/// Measured-looking numbers in `text`: a number followed by a unit of time or size, a count of
/// tests, or a number after "took".
fn measured_numbers(text: &str) -> Vec<(usize, String)> {
    const UNITS: [&str; 9] = ["min", "ms", "µs", "ns", "MB", "GB", "GiB", "kB", "tests"];
    let bytes = text.as_bytes();
    let mut found = Vec::new();
    let mut k = 0;
    while k < bytes.len() {
        let starts_number =
            bytes[k].is_ascii_digit() && (k == 0 || !(bytes[k - 1].is_ascii_alphanumeric()));
        if !starts_number {
            k += 1;
            continue;
        }
        let mut e = k;
        while e < bytes.len() && (bytes[e].is_ascii_digit() || bytes[e] == b'.') {
            e += 1;
        }
        let after = text[e..].trim_start_matches(' ');
        let unit = UNITS.iter().find(|u| {
            after.starts_with(*u)
                && !after[u.len()..].chars().next().is_some_and(|c| c.is_alphanumeric())
        });
        let took = text[..k].trim_end().ends_with("took");
        match unit {
            Some(u) => found.push((k, format!("{} {u}", &text[k..e]))),
            None if took => found.push((k, text[k..e].to_string())),
            None => {}
        }
        k = e;
    }
    found
}

#[test]
fn no_measured_number_is_stated_outside_what_a_run_writes() {
    let mut unsourced = Vec::new();
    let mut used = BTreeSet::new();
    for (path, text) in documents() {
        let rel = path.strip_prefix(root()).unwrap().to_string_lossy().replace('\\', "/");
        let text = authored(&path, &text);
        for (at, number) in measured_numbers(&text) {
            let setting = SETTINGS.iter().position(|(file, phrase)| {
                *file == rel
                    && text.match_indices(phrase).any(|(p, _)| p <= at && at < p + phrase.len())
            });
            match setting {
                Some(i) => {
                    used.insert(i);
                }
                None => {
                    let line = text[..at].lines().count();
                    unsourced.push(format!("{rel}:{line}: `{number}`"));
                }
            }
        }
    }
    assert!(
        unsourced.is_empty(),
        "measured numbers with no run that writes them (put them in a generated block or drop \
         them):\n{}",
        unsourced.join("\n")
    );
    let stale: Vec<_> =
        (0..SETTINGS.len()).filter(|i| !used.contains(i)).map(|i| SETTINGS[i]).collect();
    assert!(stale.is_empty(), "settings no longer stated: {stale:?}");
}

#[test]
fn the_detector_finds_what_it_should() {
    let hits: Vec<String> = measured_numbers(
        "a run took 73 s; 152 tests; 5.7 GB under target/; 42 ms of CPU; 3 × 3 grid; eq (27); v2 ms",
    )
    .into_iter()
    .map(|(_, n)| n)
    .collect();
    assert_eq!(hits, ["73", "152 tests", "5.7 GB", "42 ms"]);
}

#[test]
fn figures_are_at_most_1_mb() {
    for entry in std::fs::read_dir(root().join("figures")).unwrap() {
        let path = entry.unwrap().path();
        let size = std::fs::metadata(&path).unwrap().len();
        assert!(size <= 1_000_000, "{}: {size} bytes", path.display());
    }
}

/// The targets the Makefile defines (rule names at the start of a line).
fn make_targets() -> BTreeSet<String> {
    let text = std::fs::read_to_string(root().join("Makefile")).unwrap();
    text.lines()
        .filter(|l| !l.starts_with(['\t', '#', ' ', '$', '.']))
        .filter_map(|l| l.split_once(':').map(|(t, _)| t))
        .filter(|t| !t.contains(['=', '%', '(']))
        .flat_map(|t| t.split_whitespace().map(String::from).collect::<Vec<_>>())
        .collect()
}

#[test]
fn every_make_target_the_documents_name_exists() {
    let targets = make_targets();
    assert!(targets.contains("figures") && targets.contains("test"), "{targets:?}");
    let mut missing = Vec::new();
    for (path, text) in documents() {
        for (k, _) in text.match_indices("make ") {
            if k > 0 && text.as_bytes()[k - 1].is_ascii_alphanumeric() {
                continue;
            }
            let name: String = text[k + 5..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
                .collect();
            let quoted = k > 0 && text.as_bytes()[k - 1] == b'`';
            if quoted && !name.is_empty() && !targets.contains(&name) {
                missing.push(format!("{}: make {name}", path.display()));
            }
        }
    }
    assert!(missing.is_empty(), "targets the Makefile lacks:\n{}", missing.join("\n"));
}

#[test]
fn every_drifter_command_in_the_readme_exists() {
    let help = Command::new(env!("CARGO_BIN_EXE_drifter")).arg("--help").output().unwrap();
    let help = String::from_utf8(help.stdout).unwrap();
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let mut named = BTreeSet::new();
    for line in readme.lines() {
        if let Some(rest) = line.trim_start().strip_prefix("drifter ") {
            named.insert(rest.split_whitespace().next().unwrap().to_string());
        }
    }
    assert!(named.len() >= 6, "{named:?}");
    for cmd in named {
        let listed = help.lines().any(|l| l.trim_start().starts_with(&format!("{cmd} ")));
        assert!(listed, "README runs `drifter {cmd}`, which `drifter --help` does not list");
    }
}
