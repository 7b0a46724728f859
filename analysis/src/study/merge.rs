//! Shards: their file names and headers, the checks of a merge, and where a study's outputs go.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::io::tables::{self, checksum};

use polars::prelude::*;

use super::spec::Study;
use super::table::{csv_text_header, schema};
use crate::error::{Error, Result};

/// The shard file name of shard `k` of `n`.
pub fn shard_file_name(study: &Study, k: usize, n: usize) -> String {
    format!("{}.shard-{k}-of-{n}.csv", study.name)
}

/// Header of a shard file.
#[derive(Debug, Clone, PartialEq)]
struct ShardHeader {
    checksum: Option<String>,
    study: String,
    fingerprint: String,
    k: usize,
    n: usize,
}

fn shard_header(text: &str, origin: &str) -> Result<ShardHeader> {
    let meta: BTreeMap<&str, &str> = text
        .lines()
        .take_while(|l| l.starts_with('#'))
        .filter_map(|l| l.trim_start_matches("# ").split_once(": "))
        .collect();
    let get = |k: &str| {
        meta.get(k)
            .copied()
            .ok_or_else(|| Error::invalid(format!("{origin}: not a study shard (no `{k}` line)")))
    };
    let (k, n) = get("shard")?
        .split_once('/')
        .and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?)))
        .ok_or_else(|| Error::invalid(format!("{origin}: bad `shard` line")))?;
    Ok(ShardHeader {
        checksum: meta.get("checksum").map(|c| c.to_string()),
        study: get("study")?.to_string(),
        fingerprint: get("fingerprint")?.to_string(),
        k,
        n,
    })
}

/// The final table (CSV text and Parquet bytes) from shard texts `(origin, text)`; refuses
/// missing, duplicate and foreign shards.
pub fn merge(study: &Study, shards: &[(String, String)]) -> Result<(Vec<u8>, Vec<u8>)> {
    if shards.is_empty() {
        return Err(Error::invalid("no shard files given"));
    }
    let headers = shards.iter().map(|(o, t)| shard_header(t, o)).collect::<Result<Vec<_>, _>>()?;
    let n = headers[0].n;
    let mut seen: BTreeMap<usize, &str> = BTreeMap::new();
    for ((origin, _), h) in shards.iter().zip(&headers) {
        if h.study != study.name || h.fingerprint != study.fingerprint {
            return Err(Error::invalid(format!(
                "{origin}: foreign shard (study `{}`, fingerprint {}; expected `{}`, {}): it was made from another study file, base scenario or version",
                h.study, h.fingerprint, study.name, study.fingerprint
            )));
        }
        if h.n != n {
            return Err(Error::invalid(format!(
                "{origin}: shard {}/{} does not belong to a split into {n}",
                h.k, h.n
            )));
        }
        if !(1..=n).contains(&h.k) {
            return Err(Error::invalid(format!("{origin}: shard number {} outside 1..{n}", h.k)));
        }
        if let Some(other) = seen.insert(h.k, origin) {
            return Err(Error::invalid(format!(
                "duplicate shard {}/{n}: {other} and {origin}",
                h.k
            )));
        }
    }
    let missing: Vec<String> =
        (1..=n).filter(|k| !seen.contains_key(k)).map(|k| format!("{k}/{n}")).collect();
    if !missing.is_empty() {
        return Err(Error::invalid(format!("missing shard(s) {}", missing.join(", "))));
    }
    let mut frames = Vec::new();
    for ((origin, text), h) in shards.iter().zip(&headers) {
        let body = body_of(text);
        let df = CsvReadOptions::default()
            .with_has_header(true)
            .with_schema(Some(std::sync::Arc::new(schema(study))))
            .into_reader_with_file_handle(std::io::Cursor::new(body.clone().into_bytes()))
            .finish()
            .map_err(|e| Error::invalid(format!("{origin}: {e}")))?;
        let expected = study.shard_members(h.k, n).len() * study.bases.len();
        if df.height() != expected {
            return Err(Error::invalid(format!(
                "{origin}: {} rows, expected {expected} (an incomplete shard)",
                df.height()
            )));
        }
        if h.checksum.as_deref() != Some(checksum(body.as_bytes()).as_str()) {
            return Err(Error::invalid(format!(
                "{origin}: its rows do not match the checksum in its header (edited or damaged; re-run the shard)"
            )));
        }
        frames.push(df);
    }
    let mut all = frames[0].clone();
    for f in &frames[1..] {
        all.vstack_mut(f)?;
    }
    let mut all = all.sort(["member"], SortMultipleOptions::default().with_maintain_order(true))?;
    // Rows within a member keep the study's case order (shards write them in that order).
    let mut csv = csv_text_header(study).into_bytes();
    CsvWriter::new(&mut csv).include_header(true).finish(&mut all)?;
    let mut parquet = Vec::new();
    ParquetWriter::new(&mut parquet).finish(&mut all)?;
    Ok((csv, parquet))
}

/// Where a study's outputs go.
pub struct Outputs {
    /// `DIR/NAME.csv`.
    pub csv: PathBuf,
    /// `DIR/NAME.parquet`.
    pub parquet: PathBuf,
    /// `DIR/NAME.manifest`: written last, commits the CSV and Parquet as one unit.
    pub manifest: PathBuf,
    /// `DIR/shards/`.
    pub shards: PathBuf,
}

impl Outputs {
    /// The outputs of `study` in `dir`.
    pub fn new(study: &Study, dir: &Path) -> Outputs {
        Outputs {
            csv: dir.join(format!("{}.csv", study.name)),
            parquet: dir.join(format!("{}.parquet", study.name)),
            manifest: dir.join(format!("{}.manifest", study.name)),
            shards: dir.join("shards"),
        }
    }
}

/// True if `path` holds a finished shard `k/n` of `study`.
pub fn shard_done(study: &Study, path: &Path, k: usize, n: usize) -> bool {
    std::fs::read_to_string(path).ok().is_some_and(|t| {
        shard_header(&t, "")
            .is_ok_and(|h| h.fingerprint == study.fingerprint && h.k == k && h.n == n)
            && merge_rows_ok(study, &t, k, n)
    })
}

fn merge_rows_ok(study: &Study, text: &str, k: usize, n: usize) -> bool {
    let rows = text.lines().filter(|l| !l.starts_with('#')).count().saturating_sub(1);
    let sum = shard_header(text, "").ok().and_then(|h| h.checksum);
    rows == study.shard_members(k, n).len() * study.bases.len()
        && sum.as_deref() == Some(checksum(body_of(text).as_bytes()).as_str())
}

/// The CSV part of a shard file (every line that is not a `#` comment).
fn body_of(text: &str) -> String {
    text.lines().filter(|l| !l.starts_with('#')).map(|l| format!("{l}\n")).collect()
}

/// Writes a whole run's CSV and Parquet, then the manifest that commits them as one unit: the
/// study's fingerprint and both files' checksums. A run counts as done only if the manifest
/// matches both files ([`whole_run_done`]).
pub fn write_outputs(study: &Study, out: &Outputs, csv: &[u8], parquet: &[u8]) -> Result<()> {
    let _ = std::fs::remove_file(&out.manifest);
    tables::write(&out.csv, csv)?;
    tables::write(&out.parquet, parquet)?;
    let manifest = format!(
        "fingerprint = \"{}\"\ncsv = \"{}\"\nparquet = \"{}\"\n",
        study.fingerprint,
        checksum(csv),
        checksum(parquet)
    );
    tables::write(&out.manifest, manifest.as_bytes())
}

/// True if the manifest of `out` names this study and matches its CSV and Parquet files.
pub fn whole_run_done(study: &Study, out: &Outputs) -> bool {
    let read = |p: &Path| std::fs::read(p).ok();
    let (Some(m), Some(csv), Some(pq)) = (read(&out.manifest), read(&out.csv), read(&out.parquet))
    else {
        return false;
    };
    let expected = format!(
        "fingerprint = \"{}\"\ncsv = \"{}\"\nparquet = \"{}\"\n",
        study.fingerprint,
        checksum(&csv),
        checksum(&pq)
    );
    m == expected.as_bytes()
}

/// Writes bytes atomically, naming the file in the error.
pub fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    tables::write(path, bytes)
}
