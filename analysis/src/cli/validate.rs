//! `drifter validate`: the held-out validation suite of `drifter estimate`.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use drifter::scenario::{Case, Scenario};
use drifter_analysis::io::tables;
use drifter_analysis::report;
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
    /// Output CSV: one row per member.
    #[arg(long)]
    csv: PathBuf,
    /// Output Markdown report.
    #[arg(long)]
    report: PathBuf,
    /// Exit with status 1 if a check of the suite fails (a `consistent` verdict without a
    /// rudder-reading warning, or after its remedy, with Θ* outside the 99.9 % ellipse in more
    /// than 0.5 % of records, or the global search missing the basin of Θ* in more than 1 %).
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
    let mut frame = validation::frame(&results)?;
    tables::write(&cmd.csv, &tables::csv_with_provenance(&mut frame, &prov)?)?;
    tables::write(
        &cmd.report,
        report::validation::report(&results, &Ranges::SUITE, size.records).as_bytes(),
    )?;
    let s = Summary::of(&results);
    let failures = s.failures();
    one_line(&format!(
        "validation: {} records of {} drifters; Θ* in the 95 % ellipse {} of {}; verdicts {}/{}/{} consistent/inconsistent/ambiguous; consistent with Θ* outside 99.9 %: {} ({} of them warned of the rudder reading); kept answers' coverage {} of {}; basin found {} of {}; {}; report {} ({:.1} s)",
        s.records,
        size.members,
        s.covered_95,
        s.records - s.failed,
        s.verdicts[0],
        s.verdicts[1],
        s.verdicts[2],
        s.consistent_outside_999,
        s.consistent_outside_999 - s.unflagged_outside_999,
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
