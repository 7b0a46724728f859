//! Running a study's members (or one shard of them) through the superposition engine.

use std::fmt::Write as _;

use drifter::scenario::Scenario;
use drifter::sweep::{Basis, Grid, Summary};
use polars::prelude::*;
use rayon::prelude::*;

use super::metrics::{evaluate, summarize, Pool};
use super::spec::Study;
use super::table::{rows_frame, MemberRow};
use crate::error::{Error, Result};
use crate::io::tables::checksum;

/// One member × base result with every grid point's data.
#[derive(Debug, Clone)]
pub struct MemberPool {
    /// Member number.
    pub member: usize,
    /// Label of the base.
    pub case: String,
    /// Points per grid axis.
    pub grid: usize,
    /// Per-point results.
    pub pool: Pool,
}

/// Runs the members of shard `k/n` (every member for `1/1`), calling `progress(done, total)`
/// after each member × base; results in member order, then base order.
pub fn run_pools(
    study: &Study,
    k: usize,
    n: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<MemberPool>> {
    run_jobs(study, k, n, progress, &|job| job.pool(study.band))
}

/// One member × base, integrated: what a study reduces it to is computed from this.
struct Job<'a> {
    member: usize,
    case: &'a str,
    grid: usize,
    scenario: Scenario,
    basis: Basis,
}

impl Job<'_> {
    fn pool(&self, band: f64) -> MemberPool {
        let g = Grid::for_scenario(&self.scenario, self.grid);
        let (pool, _) = evaluate(&self.basis, &self.scenario, &g, band);
        MemberPool { member: self.member, case: self.case.to_string(), grid: self.grid, pool }
    }
}

/// Each member × base of shard `k/n`, reduced by `reduce` as soon as it is integrated (so that
/// a large study never holds every grid point of every member).
fn run_jobs<T: Send>(
    study: &Study,
    k: usize,
    n: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
    reduce: &(dyn Fn(Job) -> T + Sync),
) -> Result<Vec<T>> {
    let members = study.shard_members(k, n);
    let jobs: Vec<(usize, &str)> = members
        .iter()
        .flat_map(|&m| study.bases.iter().map(move |(l, _)| (m, l.as_str())))
        .collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    jobs.par_iter()
        .map(|&(m, label)| {
            let (s, grid) = study.member_scenario(m, label)?;
            // The joint integration, as the joint search's committed rows were made (CI replays
            // them byte for byte), and the post-processor's gate needs its finer samples.
            let mut basis = drifter::sweep::superposition_basis_joint(&s)
                .map_err(|e| Error::invalid(format!("member {m}, {label}: {e}")))?;
            if let Some(eta) = study.post_processor_gate(m)? {
                basis = basis.finite_time_post_processed(eta);
            }
            let out = reduce(Job { member: m, case: label, grid, scenario: s, basis });
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, jobs.len());
            Ok(out)
        })
        .collect()
}

/// [`run_pools`] reduced to each member × base's statistics.
pub fn run_rows(
    study: &Study,
    k: usize,
    n: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<MemberRow>> {
    run_jobs(study, k, n, progress, &|job| {
        let p = job.pool(study.band);
        MemberRow { member: p.member, case: p.case, grid: p.grid, metrics: p.pool.metrics() }
    })
}

/// Eq (27)'s statistics alone of each member × base of shard `k/n`: `(member, base label,
/// summary)`, in the order of [`run_rows`], whose summaries they equal. The band and the horizon
/// error are not computed (for searches that read only the convergence times).
pub fn run_summaries(
    study: &Study,
    k: usize,
    n: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<(usize, String, Summary)>> {
    run_jobs(study, k, n, progress, &|job| {
        let g = Grid::for_scenario(&job.scenario, job.grid);
        (job.member, job.case.to_string(), summarize(&job.basis, &job.scenario, &g))
    })
}

/// Runs shard `k/n` (every member for `1/1`) and returns the shard file's text.
pub fn run_shard(
    study: &Study,
    k: usize,
    n: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<String> {
    let members = study.shard_members(k, n);
    let rows = run_rows(study, k, n, progress)?;
    let mut frame = rows_frame(study, &rows)?;
    let mut body = Vec::new();
    CsvWriter::new(&mut body).include_header(true).finish(&mut frame)?;
    let body = String::from_utf8(body).map_err(|e| Error::invalid(e.to_string()))?;
    let mut text = String::new();
    let _ = writeln!(text, "# drifter study shard");
    let _ = writeln!(text, "# study: {}", study.name);
    let _ = writeln!(text, "# fingerprint: {}", study.fingerprint);
    let _ = writeln!(text, "# shard: {k}/{n}");
    let _ = writeln!(text, "# members: {}", members.len());
    let _ = writeln!(text, "# checksum: {}", checksum(body.as_bytes()));
    text.push_str(&body);
    Ok(text)
}
