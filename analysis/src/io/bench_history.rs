//! The benchmark history `benches/history.csv`, and the two measurements a row is made of: the
//! instruction counts of `benches/instructions.rs` (gungraun's JSON lines, one per benchmark)
//! and, where a wall-clock counterpart exists, criterion's median with its 95 % interval.
//!
//! # The history file
//!
//! One row per benchmark and recording, appended by `drifter bench record` (`make bench-record`):
//!
//! | column | meaning |
//! |---|---|
//! | `commit` | `git rev-parse --short HEAD` when recorded (`+dirty` if the tree had changes) |
//! | `date` | UTC date of the recording, `YYYY-MM-DD` |
//! | `bench` | gungraun's id, `group::function::bench` |
//! | `instructions` | instructions executed (callgrind's `Ir`) |
//! | `criterion_id` | the criterion benchmark timed with it, or empty |
//! | `criterion_median_ns`, `criterion_lo_ns`, `criterion_hi_ns` | its median and 95 % interval, ns |
//! | `machine` | CPU model, a hash of its feature flags, and the valgrind version |
//! | `profile` | the cargo profile the instruction benchmarks were built with (`test`, the build of `make figures`; rows recorded before this column existed are `bench`) |
//!
//! Instruction counts do not depend on the machine's load, but they do depend on the CPU's
//! features (the C library picks, for example, an FMA variant of `sin` when the CPU has one),
//! on the compiler and on valgrind; the `machine` column records the first and the last. They
//! also depend on the build profile: counts of different profiles are never compared.

use std::collections::BTreeMap;
use std::path::Path;

use polars::prelude::*;

use crate::error::{Error, Result};
use crate::io::tables::write;

/// The header of `benches/history.csv`.
pub const HISTORY_HEADER: &str = "commit,date,bench,instructions,criterion_id,criterion_median_ns,\
                                  criterion_lo_ns,criterion_hi_ns,machine,profile";

/// One row of the history.
#[derive(Debug, Clone, PartialEq)]
pub struct HistoryRow {
    /// Commit recorded (short hash).
    pub commit: String,
    /// UTC date, `YYYY-MM-DD`.
    pub date: String,
    /// Benchmark id.
    pub bench: String,
    /// Instructions executed.
    pub instructions: u64,
    /// The criterion benchmark timed with it (empty if none).
    pub criterion_id: String,
    /// Criterion's median and its 95 % interval, ns.
    pub criterion_ns: Option<[f64; 3]>,
    /// Machine description (see the module documentation).
    pub machine: String,
    /// Cargo profile of the instruction benchmarks' build.
    pub profile: String,
}

impl HistoryRow {
    fn csv_line(&self) -> String {
        let clean = |s: &str| s.replace([',', '\n', '"'], " ");
        let ns = match self.criterion_ns {
            Some([m, lo, hi]) => format!("{m:.1},{lo:.1},{hi:.1}"),
            None => ",,".into(),
        };
        format!(
            "{},{},{},{},{},{},{},{}",
            clean(&self.commit),
            clean(&self.date),
            clean(&self.bench),
            self.instructions,
            clean(&self.criterion_id),
            ns,
            clean(&self.machine),
            clean(&self.profile)
        )
    }
}

/// Reads the history; a file with only its header is an empty history.
pub fn read_history(path: &Path) -> Result<Vec<HistoryRow>> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
    let header = text.lines().next().unwrap_or("");
    if header != HISTORY_HEADER {
        return Err(Error::data(path, format!("the header should be `{HISTORY_HEADER}`")));
    }
    if text.lines().nth(1).is_none() {
        return Ok(Vec::new());
    }
    let schema = Schema::from_iter([
        Field::new("commit".into(), DataType::String),
        Field::new("date".into(), DataType::String),
        Field::new("bench".into(), DataType::String),
        Field::new("instructions".into(), DataType::UInt64),
        Field::new("criterion_id".into(), DataType::String),
        Field::new("criterion_median_ns".into(), DataType::Float64),
        Field::new("criterion_lo_ns".into(), DataType::Float64),
        Field::new("criterion_hi_ns".into(), DataType::Float64),
        Field::new("machine".into(), DataType::String),
        Field::new("profile".into(), DataType::String),
    ]);
    let frame = CsvReadOptions::default()
        .with_has_header(true)
        .with_schema(Some(Arc::new(schema)))
        .map_parse_options(|o| o.with_missing_is_null(true))
        .try_into_reader_with_file_path(Some(path.to_path_buf()))?
        .finish()
        .map_err(|e| Error::data(path, e.to_string()))?;
    let strings = |name: &str| -> Result<Vec<String>> {
        Ok(frame.column(name)?.str()?.iter().map(|v| v.unwrap_or("").to_string()).collect())
    };
    let floats = |name: &str| -> Result<Vec<Option<f64>>> {
        Ok(frame.column(name)?.f64()?.iter().collect())
    };
    let (commit, date, bench, crit, machine, profile) = (
        strings("commit")?,
        strings("date")?,
        strings("bench")?,
        strings("criterion_id")?,
        strings("machine")?,
        strings("profile")?,
    );
    let instructions: Vec<Option<u64>> = frame.column("instructions")?.u64()?.iter().collect();
    let (med, lo, hi) =
        (floats("criterion_median_ns")?, floats("criterion_lo_ns")?, floats("criterion_hi_ns")?);
    (0..frame.height())
        .map(|k| {
            let instructions = instructions[k].ok_or_else(|| {
                Error::data(path, format!("row {}: column `instructions` is empty", k + 2))
            })?;
            if profile[k].is_empty() {
                return Err(Error::data(path, format!("row {}: column `profile` is empty", k + 2)));
            }
            Ok(HistoryRow {
                commit: commit[k].clone(),
                date: date[k].clone(),
                bench: bench[k].clone(),
                instructions,
                criterion_id: crit[k].clone(),
                criterion_ns: match (med[k], lo[k], hi[k]) {
                    (Some(m), Some(l), Some(h)) => Some([m, l, h]),
                    _ => None,
                },
                machine: machine[k].clone(),
                profile: profile[k].clone(),
            })
        })
        .collect()
}

/// Appends rows to the history (creating it with its header), replacing the file atomically.
pub fn append_history(path: &Path, rows: &[HistoryRow]) -> Result<()> {
    let mut text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => format!("{HISTORY_HEADER}\n"),
        Err(source) => return Err(Error::Read { path: path.to_path_buf(), source }),
    };
    if !text.ends_with('\n') {
        text.push('\n');
    }
    for r in rows {
        text.push_str(&r.csv_line());
        text.push('\n');
    }
    write(path, text.as_bytes())
}

/// The latest row of every benchmark built with `profile`, by id.
pub fn latest<'a>(history: &'a [HistoryRow], profile: &str) -> BTreeMap<&'a str, &'a HistoryRow> {
    history.iter().filter(|r| r.profile == profile).map(|r| (r.bench.as_str(), r)).collect()
}

/// Instruction counts from gungraun's `--output-format=json` output (one JSON object a line;
/// other lines are ignored), as `(id, instructions)` in the order run. The id is
/// `group::function::bench`.
pub fn read_instruction_counts(path: &Path) -> Result<Vec<(String, u64)>> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate().filter(|(_, l)| l.starts_with('{')) {
        let bad = |what: &str| Error::data(path, format!("line {}: {what}", k + 1));
        let v: serde_json::Value =
            serde_json::from_str(line).map_err(|e| bad(&format!("not JSON: {e}")))?;
        let id = bench_id(&v).ok_or_else(|| bad("no benchmark id"))?;
        let ir = instructions(&v).ok_or_else(|| bad("no instruction count (`Ir`)"))?;
        out.push((id, ir));
    }
    if out.is_empty() {
        return Err(Error::data(path, "no benchmark summaries (gungraun's JSON lines)"));
    }
    Ok(out)
}

/// `group::function::bench` of one summary: the module path after the bench file, then the id.
fn bench_id(v: &serde_json::Value) -> Option<String> {
    let path = v.get("module_path")?.as_str()?;
    let path = path.split_once("::").map_or(path, |(_, rest)| rest);
    Some(match v.get("id").and_then(|i| i.as_str()) {
        Some(id) => format!("{path}::{id}"),
        None => path.to_string(),
    })
}

/// Callgrind's `Ir` of one summary: `profiles[*].summaries.total.summary.Callgrind.Ir`, summed
/// over the profiles (one per valgrind tool run; a benchmark here has one). The metric holds the
/// new value alone (`Left`) or the new and the previous run's (`Both`).
fn instructions(v: &serde_json::Value) -> Option<u64> {
    let profiles = v.get("profiles")?.as_array()?;
    let mut total = None;
    for p in profiles {
        let ir = p
            .get("summaries")?
            .get("total")?
            .get("summary")?
            .get("Callgrind")?
            .get("Ir")?
            .get("metrics")?;
        let new = ir.get("Left").or_else(|| ir.get("Both").and_then(|b| b.get(0)))?;
        let n = new.get("Int").and_then(|i| i.as_u64())?;
        total = Some(total.unwrap_or(0) + n);
    }
    total
}

/// Criterion's medians and 95 % intervals (ns) under `target/criterion`, by full id (for example
/// `simulate/30 s recorded at 1 kHz/parabolic-constant`); empty if criterion has not run.
pub fn read_criterion_medians(dir: &Path) -> Result<BTreeMap<String, [f64; 3]>> {
    let mut out = BTreeMap::new();
    if !dir.is_dir() {
        return Ok(out);
    }
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let entries =
            std::fs::read_dir(&d).map_err(|source| Error::Read { path: d.clone(), source })?;
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                if p.file_name().is_some_and(|n| n == "new") {
                    if let Some((id, m)) = criterion_estimate(&p)? {
                        out.insert(id, m);
                    }
                } else if p.file_name().is_none_or(|n| n != "base" && n != "change") {
                    stack.push(p);
                }
            }
        }
    }
    Ok(out)
}

fn criterion_estimate(new: &Path) -> Result<Option<(String, [f64; 3])>> {
    let read = |name: &str| -> Result<Option<serde_json::Value>> {
        let p = new.join(name);
        match std::fs::read_to_string(&p) {
            Ok(t) => serde_json::from_str(&t)
                .map(Some)
                .map_err(|e| Error::data(&p, format!("not JSON: {e}"))),
            Err(_) => Ok(None),
        }
    };
    let (Some(b), Some(e)) = (read("benchmark.json")?, read("estimates.json")?) else {
        return Ok(None);
    };
    let id = b.get("full_id").and_then(|v| v.as_str()).map(str::to_string);
    let m = e.get("median");
    let num = |v: Option<&serde_json::Value>| v.and_then(|x| x.as_f64());
    let median = num(m.and_then(|m| m.get("point_estimate")));
    let ci = m.and_then(|m| m.get("confidence_interval"));
    let lo = num(ci.and_then(|c| c.get("lower_bound")));
    let hi = num(ci.and_then(|c| c.get("upper_bound")));
    Ok(match (id, median, lo, hi) {
        (Some(id), Some(m), Some(l), Some(h)) => Some((id, [m, l, h])),
        _ => None,
    })
}

/// This machine as the history records it: CPU model, an FNV-1a hash of its feature flags and
/// the valgrind version (`unknown` where a part cannot be read).
pub fn machine() -> String {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |key: &str| {
        cpuinfo
            .lines()
            .find(|l| l.starts_with(key))
            .and_then(|l| l.split_once(':'))
            .map(|(_, v)| v.trim().to_string())
    };
    let model = field("model name").unwrap_or_else(|| "unknown CPU".into());
    let flags = field("flags").unwrap_or_default();
    let hash = crate::io::tables::checksum(flags.as_bytes());
    let valgrind = std::process::Command::new("valgrind")
        .arg("--version")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "valgrind unknown".into());
    format!("{model} (flags {}) {valgrind}", &hash[..hash.len().min(8)])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two summaries as gungraun 0.18 writes them: a first run (`Left`) and a run compared with
    /// the previous one (`Both`: new, old); a text line in between is ignored.
    const SUMMARIES: &str = concat!(
        r#"{"module_path":"instructions::core::rhs","id":null,"profiles":[{"summaries":{"total":{"summary":{"Callgrind":{"Ir":{"diffs":null,"metrics":{"Left":{"Int":1544412}}}}}}}}]}"#,
        "\n  some progress text\n",
        r#"{"module_path":"instructions::core::simulate_30s","id":"parabolic_constant","profiles":[{"summaries":{"total":{"summary":{"Callgrind":{"Ir":{"diffs":{"diff_pct":1.0},"metrics":{"Both":[{"Int":101},{"Int":100}]}}}}}}}]}"#,
        "\n"
    );

    #[test]
    fn instruction_counts_are_read_from_gungraun_json_lines() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("instructions.jsonl");
        std::fs::write(&p, SUMMARIES).unwrap();
        let counts = read_instruction_counts(&p).unwrap();
        assert_eq!(
            counts,
            vec![
                ("core::rhs".to_string(), 1544412),
                ("core::simulate_30s::parabolic_constant".to_string(), 101)
            ]
        );
        std::fs::write(&p, "no json here\n").unwrap();
        assert!(read_instruction_counts(&p).is_err());
    }

    #[test]
    fn appended_rows_read_back_unchanged() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("history.csv");
        let row = |bench: &str, ns: Option<[f64; 3]>| HistoryRow {
            commit: "abc1234".into(),
            date: "2026-12-14".into(),
            bench: bench.into(),
            instructions: 76947625,
            criterion_id: if ns.is_some() {
                "superposition/basis integration/x".into()
            } else {
                String::new()
            },
            criterion_ns: ns,
            machine: "cpu, with a comma (flags 0123abcd) valgrind-3.19.0".into(),
            profile: "test".into(),
        };
        let rows = [row("core::a::x", Some([4.0e6, 3.9e6, 4.2e6])), row("core::b", None)];
        append_history(&p, &rows[..1]).unwrap();
        append_history(&p, &rows[1..]).unwrap();
        let back = read_history(&p).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0].criterion_ns, Some([4.0e6, 3.9e6, 4.2e6]));
        assert_eq!(back[1].criterion_ns, None);
        assert_eq!(back[1].instructions, 76947625);
        // Commas in free text are replaced, so the row keeps its columns.
        assert_eq!(back[0].machine, "cpu  with a comma (flags 0123abcd) valgrind-3.19.0");
        assert_eq!(latest(&back, "test").len(), 2);
        assert!(latest(&back, "bench").is_empty());
    }
}
