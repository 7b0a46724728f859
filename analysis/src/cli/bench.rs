//! `bench record` and `bench check`: the benchmark history of `benches/history.csv`.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use drifter_analysis::bench_check::{compare, report, Verdict, DEFAULT_THRESHOLD};
use drifter_analysis::io::bench_history::{
    append_history, latest, machine, read_criterion_medians, read_history, read_instruction_counts,
    HistoryRow,
};
use drifter_analysis::io::markdown;
use drifter_analysis::{Error, Result};

use super::output::{self, note, one_line};

/// What to do with the history.
#[derive(Subcommand)]
pub enum Action {
    /// Append one row per benchmark: instructions and, where it exists, the criterion median.
    Record(Record),
    /// Compare today's instruction counts with the latest row of each benchmark; fail on a rise
    /// above the threshold on the same machine.
    Check(Check),
    /// Validate the history and copy it into the data folder for the figure's draw stage.
    Export(Export),
}

/// Files both actions read.
#[derive(Args)]
pub struct Inputs {
    /// gungraun's JSON lines (`cargo bench --bench instructions -- --output-format=json`).
    #[arg(long)]
    instructions: PathBuf,
    /// The history table.
    #[arg(long, default_value = "benches/history.csv")]
    history: PathBuf,
    /// The cargo profile the instruction benchmarks were built with (`make` passes
    /// `BENCH_PROFILE`, by default `test`: the build that runs `make figures`).
    #[arg(long, default_value = "test")]
    profile: String,
}

impl Inputs {
    /// The profile, refused if it is not a cargo profile name.
    fn profile(&self) -> Result<&str> {
        let p = self.profile.as_str();
        let ok =
            !p.is_empty() && p.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if ok {
            Ok(p)
        } else {
            Err(Error::invalid(format!("--profile: `{p}` is not a cargo profile name")))
        }
    }
}

/// `bench record`.
#[derive(Args)]
pub struct Record {
    #[command(flatten)]
    inputs: Inputs,
    /// Criterion's output folder, for the wall-clock medians (missing: none recorded).
    #[arg(long, default_value = "target/criterion")]
    criterion: PathBuf,
    /// The commit recorded (e.g. `git rev-parse --short HEAD`).
    #[arg(long)]
    commit: String,
    /// UTC date recorded, YYYY-MM-DD.
    #[arg(long)]
    date: String,
}

/// `bench check`.
#[derive(Args)]
pub struct Check {
    #[command(flatten)]
    inputs: Inputs,
    /// Largest tolerated relative rise of a count.
    #[arg(long, default_value_t = DEFAULT_THRESHOLD)]
    threshold: f64,
}

/// `bench export`.
#[derive(Args)]
pub struct Export {
    /// The history table.
    #[arg(long, default_value = "benches/history.csv")]
    history: PathBuf,
    /// Where the draw stage reads it (e.g. `results/data/bench-history.csv`).
    #[arg(long)]
    out: PathBuf,
    /// Also write the latest row of every benchmark and profile, as a Markdown table, between
    /// the `bench` markers of this document (`docs/performance.md`).
    #[arg(long)]
    embed_into: Option<PathBuf>,
}

/// Runs `bench`.
pub fn exec(action: Action) -> Result<()> {
    match action {
        Action::Record(r) => record(r),
        Action::Check(c) => check(c),
        Action::Export(e) => export(e),
    }
}

fn record(r: Record) -> Result<()> {
    let date_ok = r.date.len() == 10
        && r.date.chars().enumerate().all(|(k, c)| {
            if k == 4 || k == 7 {
                c == '-'
            } else {
                c.is_ascii_digit()
            }
        });
    if !date_ok {
        return Err(Error::invalid(format!("--date: `{}` is not YYYY-MM-DD", r.date)));
    }
    if r.commit.trim().is_empty() {
        return Err(Error::invalid("--commit: empty"));
    }
    let profile = r.inputs.profile()?.to_string();
    let counts = read_instruction_counts(&r.inputs.instructions)?;
    let medians = read_criterion_medians(&r.criterion)?;
    let machine = machine();
    let rows: Vec<HistoryRow> = counts
        .iter()
        .map(|(bench, n)| {
            let crit = criterion_counterpart(bench);
            let ns = crit.as_ref().and_then(|id| medians.get(id).copied());
            HistoryRow {
                commit: r.commit.clone(),
                date: r.date.clone(),
                bench: bench.clone(),
                instructions: *n,
                criterion_id: if ns.is_some() { crit.unwrap_or_default() } else { String::new() },
                criterion_ns: ns,
                machine: machine.clone(),
                profile: profile.clone(),
            }
        })
        .collect();
    append_history(&r.inputs.history, &rows)?;
    let timed = rows.iter().filter(|r| r.criterion_ns.is_some()).count();
    one_line(&format!(
        "recorded {} benchmarks ({timed} with a criterion median) at {} ({profile} profile) in {}",
        rows.len(),
        r.commit,
        r.inputs.history.display()
    ));
    Ok(())
}

fn export(e: Export) -> Result<()> {
    let rows = read_history(&e.history)?;
    if e.out.exists() && e.out.canonicalize().ok() == e.history.canonicalize().ok() {
        return Err(Error::invalid("--out: the same file as --history"));
    }
    let bytes = std::fs::read(&e.history)
        .map_err(|source| Error::Read { path: e.history.clone(), source })?;
    drifter_analysis::io::tables::write(&e.out, &bytes)?;
    if let Some(doc) = &e.embed_into {
        let text = std::fs::read_to_string(doc)
            .map_err(|source| Error::Read { path: doc.clone(), source })?;
        let new = markdown::embed(&text, "bench", &latest_table(&rows))
            .map_err(|err| err.in_file(doc))?;
        drifter_analysis::io::tables::write(doc, new.as_bytes())?;
    }
    one_line(&format!("{} history rows → {}", rows.len(), e.out.display()));
    Ok(())
}

/// The latest row of every benchmark, per profile (profiles in the order they first appear):
/// its instruction count and, where one was timed with it, the criterion median.
fn latest_table(rows: &[HistoryRow]) -> String {
    let mut profiles: Vec<&str> = Vec::new();
    for r in rows {
        if !profiles.contains(&r.profile.as_str()) {
            profiles.push(&r.profile);
        }
    }
    let mut text = String::from(
        "| benchmark | profile | recorded | instructions | criterion benchmark | median |\n\
         |---|---|---|---|---|---|\n",
    );
    for profile in profiles.iter().rev() {
        for (bench, r) in latest(rows, profile) {
            let median = r.criterion_ns.map_or("–".to_string(), |[m, _, _]| duration(m));
            let crit = if r.criterion_id.is_empty() { "–" } else { &r.criterion_id };
            text.push_str(&format!(
                "| `{bench}` | {profile} | {} {} | {} | {crit} | {median} |\n",
                r.commit, r.date, r.instructions
            ));
        }
    }
    text
}

/// A duration in ns, in the unit that gives it three or four significant digits.
fn duration(ns: f64) -> String {
    if ns >= 1e6 {
        format!("{:.2} ms", ns / 1e6)
    } else if ns >= 1e3 {
        format!("{:.2} µs", ns / 1e3)
    } else {
        format!("{ns:.0} ns")
    }
}

fn check(c: Check) -> Result<()> {
    if !(c.threshold.is_finite() && c.threshold >= 0.0) {
        return Err(Error::invalid(format!(
            "--threshold: {} is not a non-negative number",
            c.threshold
        )));
    }
    let profile = c.inputs.profile()?;
    let history = read_history(&c.inputs.history)?;
    let now = read_instruction_counts(&c.inputs.instructions)?;
    let rows = compare(&history, &now, &machine(), profile, c.threshold);
    output::stdout(&format!("{}\n", report(&rows, c.threshold)))?;
    let failed: Vec<&str> = rows
        .iter()
        .filter(|r| r.verdict == Verdict::Regression)
        .map(|r| r.bench.as_str())
        .collect();
    let other = rows.iter().filter(|r| r.verdict == Verdict::OtherMachine).count();
    if other > 0 {
        note(&format!(
            "{other} benchmarks changed against a baseline from another machine (not failed)"
        ));
    }
    if !failed.is_empty() {
        return Err(Error::invalid(format!(
            "{} of {} benchmarks regressed by more than {:.1} %: {}",
            failed.len(),
            rows.len(),
            100.0 * c.threshold,
            failed.join(", ")
        )));
    }
    let worst = rows.iter().filter_map(|r| r.change()).fold(f64::NEG_INFINITY, f64::max);
    one_line(&format!(
        "bench-check: {} benchmarks ({profile} profile), none regressed (largest change {})",
        rows.len(),
        if worst.is_finite() { format!("{:+.2} %", 100.0 * worst) } else { "–".into() }
    ));
    Ok(())
}

/// The criterion benchmark (`benches/simulation.rs`, `benches/sweep.rs`) that times the same
/// work as an instruction benchmark `core::function::case`, if there is one.
fn criterion_counterpart(bench: &str) -> Option<String> {
    let mut parts = bench.split("::").skip(1);
    let (function, id) = (parts.next()?, parts.next().map(|c| c.replace('_', "-")));
    Some(match (function, id) {
        ("rhs_closed_loop_x1000", _) => "rhs/closed-loop (paper law)".into(),
        ("simulate_30s", Some(case)) => format!("simulate/30 s recorded at 1 kHz/{case}"),
        ("superposition_basis_30s", Some(case)) => {
            format!("superposition/basis integration/{case}")
        }
        ("literal_point", Some(case)) => format!("convergence_time/stop when decided/{case}"),
        ("fisher_30s", Some(case)) => format!("fisher/30 s at 10 Hz, every quantity/{case}"),
        _ => return None,
    })
}
