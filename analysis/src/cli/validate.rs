//! `drifter validate`: the held-out validation suite of `drifter estimate`.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use drifter::scenario::{Case, Scenario};
use drifter_analysis::io::tables;
use drifter_analysis::report;
use drifter_analysis::studies::validation::paper::{self, CaseSummary};
use drifter_analysis::studies::validation::{self, Ranges, Size, Summary};
use drifter_analysis::{Error, Result};

use super::output::{one_line, refuse_overwriting_inputs, same_file, Progress};

/// The held-out validation suite: a seeded family of drifters the estimator was not developed
/// on, each record through the track path of `drifter estimate`.
#[derive(Args)]
pub struct Cmd {
    /// Members of the family (the first N of the seeded sequence).
    #[arg(long, default_value_t = Size::FULL.members)]
    members: usize,
    /// Records per member, each with its own noise.
    #[arg(long, default_value_t = Size::FULL.records)]
    records: usize,
    /// Records of each of the paper's four cases through the same path (`0`: none). The goals
    /// of efficiency 0.9–1.1 and coverage 92.5–97.5 % are held only from 400 records on; with
    /// fewer the report gives the numbers alone.
    #[arg(long, default_value_t = paper::RECORDS)]
    paper_records: usize,
    /// Output CSV: one row per member (the family's, then the paper cases').
    #[arg(long)]
    csv: PathBuf,
    /// Output Markdown report.
    #[arg(long)]
    report: PathBuf,
    /// Exit with status 1 if a check of the suite fails (a `consistent` verdict, as estimated
    /// or after the remedy of a rudder-reading warning, with Θ* outside the 99.9 % ellipse in
    /// more than 0.5 % of records, or the global search missing the basin of Θ* in more than
    /// 1 %), or, from 400 paper records on, a paper case's efficiency or coverage misses its goal.
    #[arg(long)]
    check: bool,
}

/// Runs the command.
pub fn exec(cmd: Cmd) -> Result<()> {
    if cmd.members == 0 || cmd.records == 0 {
        return Err(Error::invalid("--members and --records must be at least 1"));
    }
    refuse_overwriting_inputs(&cmd.csv, std::iter::empty())?;
    if same_file(&cmd.csv, &cmd.report) {
        return Err(Error::invalid("--csv and --report name the same file"));
    }
    tables::check_writable(&cmd.csv)?;
    tables::check_writable(&cmd.report)?;
    let size = Size { members: cmd.members, records: cmd.records };
    let start = Instant::now();
    let bar = Progress::new(size.members * size.records, "records", "validation suite");
    let results = validation::run(size, &Ranges::SUITE, &|done, _| bar.set(done))?;
    bar.finish();
    let bar = Progress::new(4 * cmd.paper_records, "records", "the paper's four cases");
    let cases = paper::run(cmd.paper_records, &|done, _| bar.set(done))?;
    bar.finish();
    let case_summaries: Vec<CaseSummary> =
        cases.iter().map(CaseSummary::of).collect::<Result<_>>()?;
    let prov = tables::provenance(
        &Scenario::paper(Case::ParabolicConstant),
        &[(
            "study",
            format!(
                "held-out validation: {} members × {} records from the `validation` seed stream; the scenario below is the template each member is drawn into",
                size.members, size.records
            ),
        )],
    );
    let mut frame = validation::frame(&[results.as_slice(), cases.as_slice()].concat())?;
    tables::write(&cmd.csv, &tables::csv_with_provenance(&mut frame, &prov)?)?;
    tables::write(
        &cmd.report,
        report::validation::report(&results, &Ranges::SUITE, size.records, &case_summaries)
            .as_bytes(),
    )?;
    let s = Summary::of(&results);
    let mut failures = s.failures();
    if cmd.paper_records >= paper::RECORDS {
        failures.extend(case_summaries.iter().flat_map(CaseSummary::failures));
    }
    let paper_line = if case_summaries.is_empty() {
        String::new()
    } else {
        format!(
            "; the paper's cases ({} records each): efficiency {}, coverage {} %",
            cmd.paper_records,
            case_summaries
                .iter()
                .map(|c| format!("{:.2}", c.efficiency().0))
                .collect::<Vec<_>>()
                .join("/"),
            case_summaries
                .iter()
                .map(|c| format!("{:.1}", 100.0 * c.coverage()))
                .collect::<Vec<_>>()
                .join("/"),
        )
    };
    one_line(&format!(
        "validation: {} records of {} drifters; Θ* in the 95 % ellipse {} of {}; verdicts {}/{}/{} consistent/inconsistent/ambiguous; consistent with Θ* outside 99.9 %: {}; warned of the rudder reading {}; kept answers' coverage {} of {}; basin found {} of {}{paper_line}; {}; report {} ({:.1} s)",
        s.records,
        size.members,
        s.covered_95,
        s.records - s.failed,
        s.verdicts[0],
        s.verdicts[1],
        s.verdicts[2],
        s.consistent_outside_999,
        s.warned,
        s.kept_covered_95,
        s.records - s.failed,
        s.basin,
        s.records,
        if failures.is_empty() { "checks hold".to_string() } else { format!("CHECKS FAIL: {}", failures.join("; ")) },
        cmd.report.display(),
        start.elapsed().as_secs_f64()
    ));
    if cmd.check && !failures.is_empty() {
        return Err(Error::invalid(format!("validation: {}", failures.join("; "))));
    }
    Ok(())
}
