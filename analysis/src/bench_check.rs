//! The regression check of `make bench-check`: today's instruction counts against the latest row
//! of each benchmark in `benches/history.csv` built with the same cargo profile (counts of
//! different profiles are not comparable and are never compared).
//!
//! A benchmark fails when its count rises by more than the threshold (3 % by default) over a
//! baseline recorded on the same machine (see [`crate::io::bench_history`] for what "machine"
//! means). Against a baseline from another machine the change is shown but does not fail: a
//! different CPU can select other variants of the C library's routines and so change the count
//! without any change in the code. A benchmark without a baseline is listed as new.

use crate::io::bench_history::{latest, HistoryRow};
use crate::io::markdown::table;

/// The default threshold: a rise of more than 3 % in instructions fails.
pub const DEFAULT_THRESHOLD: f64 = 0.03;

/// One benchmark's comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// Benchmark id.
    pub bench: String,
    /// Today's instruction count.
    pub now: u64,
    /// The baseline: count, commit and whether it was recorded on this machine.
    pub baseline: Option<(u64, String, bool)>,
    /// Verdict.
    pub verdict: Verdict,
}

/// What the check says of one benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Within the threshold (or faster).
    Ok,
    /// Slower than the threshold allows, on the same machine.
    Regression,
    /// Beyond the threshold against another machine's baseline: shown, not failed.
    OtherMachine,
    /// No baseline.
    New,
}

impl Comparison {
    /// Relative change of the count against the baseline.
    pub fn change(&self) -> Option<f64> {
        self.baseline.as_ref().map(|(b, _, _)| self.now as f64 / *b as f64 - 1.0)
    }
}

/// Compares today's counts, built with `profile`, with the latest history row of each
/// benchmark built with the same profile.
pub fn compare(
    history: &[HistoryRow],
    now: &[(String, u64)],
    machine: &str,
    profile: &str,
    threshold: f64,
) -> Vec<Comparison> {
    let last = latest(history, profile);
    now.iter()
        .map(|(bench, count)| {
            let baseline = last
                .get(bench.as_str())
                .map(|r| (r.instructions, r.commit.clone(), r.machine == machine));
            let verdict = match &baseline {
                None => Verdict::New,
                Some((b, _, same)) => {
                    let rise = *count as f64 / *b as f64 - 1.0;
                    match (rise > threshold, same) {
                        (false, _) => Verdict::Ok,
                        (true, true) => Verdict::Regression,
                        (true, false) => Verdict::OtherMachine,
                    }
                }
            };
            Comparison { bench: bench.clone(), now: *count, baseline, verdict }
        })
        .collect()
}

/// The comparison as a Markdown table.
pub fn report(rows: &[Comparison], threshold: f64) -> String {
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|c| {
            let (base, commit) = match &c.baseline {
                Some((b, commit, same)) => (
                    b.to_string(),
                    if *same { commit.clone() } else { format!("{commit} (other machine)") },
                ),
                None => ("–".into(), "–".into()),
            };
            let change = c.change().map_or("–".into(), |x| format!("{:+.2} %", 100.0 * x));
            let verdict = match c.verdict {
                Verdict::Ok => "ok".to_string(),
                Verdict::Regression => format!("REGRESSION (> {:.0} %)", 100.0 * threshold),
                Verdict::OtherMachine => "changed, other machine: not failed".into(),
                Verdict::New => "new".into(),
            };
            vec![c.bench.clone(), base, commit, c.now.to_string(), change, verdict]
        })
        .collect();
    table(
        &["benchmark", "baseline instructions", "baseline commit", "now", "change", "verdict"],
        &body,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(bench: &str, n: u64, machine: &str) -> HistoryRow {
        profiled(bench, n, machine, "test")
    }

    fn profiled(bench: &str, n: u64, machine: &str, profile: &str) -> HistoryRow {
        HistoryRow {
            commit: "abc".into(),
            date: "2026-12-14".into(),
            bench: bench.into(),
            instructions: n,
            criterion_id: String::new(),
            criterion_ns: None,
            machine: machine.into(),
            profile: profile.into(),
        }
    }

    #[test]
    fn a_rise_beyond_the_threshold_fails_only_on_the_same_machine() {
        let history = [row("a", 100, "m"), row("a", 1000, "m"), row("b", 1000, "other")];
        let now = [("a".to_string(), 1031), ("b".to_string(), 1100), ("c".to_string(), 5)];
        let c = compare(&history, &now, "m", "test", DEFAULT_THRESHOLD);
        // The latest row of `a` (1000) is the baseline, not the first (100).
        assert_eq!(c[0].verdict, Verdict::Regression);
        assert!((c[0].change().unwrap() - 0.031).abs() < 1e-12);
        assert_eq!(c[1].verdict, Verdict::OtherMachine);
        assert_eq!(c[2].verdict, Verdict::New);
        let ok = compare(&history, &[("a".to_string(), 1029)], "m", "test", DEFAULT_THRESHOLD);
        assert_eq!(ok[0].verdict, Verdict::Ok);
        assert!(report(&c, DEFAULT_THRESHOLD).contains("REGRESSION (> 3 %)"));
    }

    #[test]
    fn counts_of_another_build_profile_are_not_a_baseline() {
        // The latest row of `a` is a release-profile count far below today's: it is ignored,
        // and the test-profile row before it is the baseline.
        let history = [profiled("a", 1000, "m", "test"), profiled("a", 10, "m", "bench")];
        let c = compare(&history, &[("a".to_string(), 1010)], "m", "test", DEFAULT_THRESHOLD);
        assert_eq!(c[0].verdict, Verdict::Ok);
        assert_eq!(c[0].baseline.as_ref().map(|b| b.0), Some(1000));
        let none = compare(&history[..1], &[("a".to_string(), 1)], "m", "bench", DEFAULT_THRESHOLD);
        assert_eq!(none[0].verdict, Verdict::New);
    }
}
