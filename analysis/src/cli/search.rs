//! `drifter repro-search`: summarise the joint search's full table into the committed summary,
//! and check that a sample of its members still reproduces its committed rows.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Subcommand;
use drifter::scenario::{Case, Scenario};
use drifter_analysis::io::data::read_study_table;
use drifter_analysis::io::tables;
use drifter_analysis::studies::reproduction::search::{self, MemberResult};
use drifter_analysis::studies::reproduction::search_tables::{self as st, CHECK_STRIDE};
use drifter_analysis::study;
use drifter_analysis::{Error, Result};

use super::output::{emit_table, one_line, Progress};

/// What to do with the search.
#[derive(Subcommand)]
pub enum Action {
    /// Read the full table of `make repro-search` and write the summary tables: held-out
    /// claims, refinement, sensitivity, counts and the rows kept for `check`.
    Summarise {
        /// The full table (`study run` or `study merge` of analysis/studies/repro-search.toml).
        #[arg(long)]
        table: PathBuf,
        /// Folder of the summary tables (committed: results/repro-search).
        #[arg(long)]
        out_dir: PathBuf,
    },
    /// Copy the committed summary's figure inputs (held-out claims, sensitivity) into the data
    /// folder, after reading the whole summary back (so a broken summary fails here).
    Export {
        /// Folder of the committed summary (results/repro-search).
        #[arg(long)]
        from: PathBuf,
        /// The data folder of the figures.
        #[arg(long)]
        data: PathBuf,
    },
    /// Re-run the members of the committed check rows (every 499th member) and compare their
    /// rows byte for byte; fails on any difference.
    Check {
        /// The committed check rows.
        #[arg(long)]
        rows: PathBuf,
    },
}

/// Runs `repro-search`.
pub fn run(action: Action) -> Result<()> {
    match action {
        Action::Summarise { table, out_dir } => summarise(&table, &out_dir),
        Action::Check { rows } => check(&rows),
        Action::Export { from, data } => export(&from, &data),
    }
}

fn results(table: &Path) -> Result<Vec<MemberResult>> {
    let c = read_study_table(table)?;
    let (member, case, points, converged, mean) = (
        c.f64s_dense("member")?,
        c.strings("case")?,
        c.f64s_dense("points")?,
        c.f64s_dense("converged")?,
        c.f64s("mean_time_s")?,
    );
    (0..member.len())
        .map(|i| {
            Ok(MemberResult {
                member: member[i] as usize,
                case: case[i].parse::<Case>().map_err(|e| Error::data(table, e.to_string()))?,
                points: points[i] as usize,
                converged: converged[i] as usize,
                mean_s: mean[i],
            })
        })
        .collect()
}

/// The body of a study table (its column header and rows, without `#` lines).
fn body(text: &str) -> Vec<&str> {
    text.lines().filter(|l| !l.starts_with('#')).collect()
}

fn summarise(table: &Path, out_dir: &Path) -> Result<()> {
    let start = Instant::now();
    let st = search::search_study()?;
    let text = std::fs::read_to_string(table)
        .map_err(|source| Error::Read { path: table.into(), source })?;
    if !text.lines().any(|l| l == format!("# fingerprint: {}", st.fingerprint)) {
        return Err(Error::data(
            table,
            format!(
                "not a table of the current search (fingerprint {}); re-run make repro-search",
                st.fingerprint
            ),
        ));
    }
    let rows = results(table)?;
    let bar = std::sync::Mutex::new(Progress::new(1, "jobs", "search summary"));
    let summary = search::summarise(
        &st,
        &rows,
        &|k, n| {
            let mut b = bar.lock().expect("progress lock");
            b.finish();
            *b = Progress::new(n, "jobs", search::SUMMARY_STAGES[k]);
        },
        &|| bar.lock().expect("progress lock").inc(),
    )?;
    bar.lock().expect("progress lock").finish();
    let preset = Scenario::paper(Case::ParabolicConstant);
    let about = [(
        "study",
        format!("joint search, {} members, fingerprint {}", st.members(), st.fingerprint),
    )];
    emit_table(
        &out_dir.join(st::HELD_OUT_FILE),
        &mut st::held_out_frame(&summary)?,
        &preset,
        &about,
    )?;
    emit_table(
        &out_dir.join(st::REFINED_FILE),
        &mut st::refined_frame(&summary)?,
        &preset,
        &about,
    )?;
    emit_table(
        &out_dir.join(st::SENSITIVITY_FILE),
        &mut st::sensitivity_frame(&summary)?,
        &preset,
        &about,
    )?;
    emit_table(
        &out_dir.join(st::SUMMARY_FILE),
        &mut st::summary_frame(&summary)?,
        &preset,
        &about,
    )?;
    // The rows kept for the check: every CHECK_STRIDE-th member, verbatim.
    let lines = body(&text);
    let mut kept = format!(
        "# rows of every {CHECK_STRIDE}th member of the joint search, verbatim from its full table\n# fingerprint: {}\n",
        st.fingerprint
    );
    kept.push_str(lines.first().copied().unwrap_or_default());
    kept.push('\n');
    for l in &lines[1..] {
        let m: usize = l.split(',').next().and_then(|m| m.parse().ok()).unwrap_or(1);
        if m % CHECK_STRIDE == 0 {
            kept.push_str(l);
            kept.push('\n');
        }
    }
    tables::write(&out_dir.join(st::CHECK_ROWS_FILE), kept.as_bytes())?;
    let member = |h: &&search::HeldOut| matches!(h.origin, search::Origin::Member(_));
    let candidates = summary.held_out.iter().filter(member).count();
    let fitting = summary.held_out.iter().filter(member).filter(|h| h.fits()).count();
    let best = summary
        .refined
        .iter()
        .map(|r| r.residual_s)
        .filter(|r| r.is_finite())
        .fold(f64::INFINITY, f64::min);
    one_line(&format!(
        "joint search: {} members, {} keep every parabolic estimate, {candidates} candidates within {} s on the search's maps, {fitting} within {} s of both means on 101²; best refined residual {best:.1e} s; summary in {} ({:.1} s)",
        summary.members,
        summary.feasible,
        search::CANDIDATE_TOLERANCE_S,
        search::FIT_TOLERANCE_S,
        out_dir.display(),
        start.elapsed().as_secs_f64()
    ));
    Ok(())
}

fn check(rows: &Path) -> Result<()> {
    let start = Instant::now();
    let st = search::search_study()?;
    let text = std::fs::read_to_string(rows)
        .map_err(|source| Error::Read { path: rows.into(), source })?;
    if !text.lines().any(|l| l == format!("# fingerprint: {}", st.fingerprint)) {
        return Err(Error::data(
            rows,
            format!(
                "the check rows belong to another search than the current one (fingerprint {}); re-run make repro-search",
                st.fingerprint
            ),
        ));
    }
    let bar = Progress::new(
        st.shard_members(1, CHECK_STRIDE).len() * st.bases.len(),
        "rows",
        "search check",
    );
    let shard = study::run_shard(&st, 1, CHECK_STRIDE, &|_, _| bar.inc())?;
    bar.finish();
    let (want, got) = (body(&text), body(&shard));
    if want.len() != got.len() {
        return Err(Error::data(
            rows,
            format!("{} rows committed, {} re-run", want.len() - 1, got.len() - 1),
        ));
    }
    if let Some(k) = (0..want.len()).find(|&k| want[k] != got[k]) {
        return Err(Error::data(
            rows,
            format!("row {k} differs:\n  committed {}\n  re-run    {}", want[k], got[k]),
        ));
    }
    one_line(&format!(
        "joint search check: {} rows of {} members reproduce their committed rows byte for byte ({:.1} s)",
        got.len() - 1,
        st.shard_members(1, CHECK_STRIDE).len(),
        start.elapsed().as_secs_f64()
    ));
    Ok(())
}

fn export(from: &Path, data: &Path) -> Result<()> {
    let record = st::read_search(from)?;
    for (file, name) in [
        (st::HELD_OUT_FILE, st::HELD_OUT_DATA_FILE),
        (st::SENSITIVITY_FILE, st::SENSITIVITY_DATA_FILE),
    ] {
        let src = from.join(file);
        let bytes =
            std::fs::read(&src).map_err(|source| Error::Read { path: src.clone(), source })?;
        tables::write(&data.join(name), &bytes)?;
    }
    one_line(&format!(
        "joint search summary: {} members, {} within tolerance; figure inputs in {}",
        record.members,
        record.within().count(),
        data.display()
    ));
    Ok(())
}
