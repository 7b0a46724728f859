//! `analysis/VALIDATION.md`: the held-out validation suite (`studies::validation`).

use super::wilson;
use crate::io::markdown::table;
use crate::studies::validation::paper::{self, CaseSummary};
use crate::studies::validation::{
    MemberResult, Ranges, Summary, BASIN_GOAL, CONSISTENT_OUTSIDE_LIMIT,
};

fn share(k: usize, n: usize) -> String {
    let (lo, hi) = wilson(k, n);
    format!(
        "{k} of {n} ({:.1} %, 95 % interval {lo:.1}–{hi:.1} %)",
        100.0 * k as f64 / n.max(1) as f64
    )
}

/// The report of a suite run of `results` drawn from `ranges`, and of the paper's cases `cases`
/// (none, if they were not run).
pub fn report(
    results: &[MemberResult],
    ranges: &Ranges,
    records_per_member: usize,
    cases: &[CaseSummary],
) -> String {
    let s = Summary::of(results);
    let r = ranges;
    let mut out = String::from("# Held-out validation of `drifter estimate`\n\n");
    out.push_str(&format!(
        "Written by `drifter validate` (`make validate`). {} drifters drawn from the `validation` seed stream, {records_per_member} records each at the default noise, every record through the path a user's file takes: simulated, written as a track CSV, read back, estimated by the global search and Levenberg–Marquardt (`--search global`, the default), then checked by the goodness-of-fit verdict. The estimator was not tuned on any of them.\n\n",
        results.len()
    ));
    out.push_str(&format!(
        "Ranges (uniform): rudder areas {}–{} m²; each centre coordinate within ±{} m of the body origin; either heading convention; a parabolic flow of peak {}–{} m/s and half-width {}–{} m, or a uniform flow of {}–{} m/s; constant angles within π/2 ± 0.5 rad, eq-(28)-like sinusoids (mean π/2 ± 0.3 rad, amplitude 0.05–0.2 rad, 0.2–2 rad/s per rudder; cubic reading), or piecewise-constant angles within π/2 ± 0.5 rad held 5–15 s with 0.2-s slews (linear reading); {}–{} s records; every quantity at 10 Hz or GNSS position alone at 1 Hz. The scenario the estimate is given holds nominal areas, each the true one times {}–{} (a drifter whose drag has changed since it was built), and starts at the nominal Θ.\n\n",
        r.area_m2.0, r.area_m2.1, r.centre_m, r.speed_m_s.0, r.speed_m_s.1, r.half_width_m.0,
        r.half_width_m.1, r.speed_m_s.0, r.speed_m_s.1, r.length_s.0, r.length_s.1,
        r.nominal_factor.0, r.nominal_factor.1
    ));
    let ok = s.records - s.failed;
    out.push_str("## Totals\n\n");
    out.push_str(&table(
        &["quantity", "records"],
        &[
            vec!["records".into(), s.records.to_string()],
            vec!["estimate failed".into(), s.failed.to_string()],
            vec!["Θ* in the 95 % ellipse".into(), share(s.covered_95, ok)],
            vec!["verdict consistent".into(), share(s.verdicts[0], ok)],
            vec!["verdict inconsistent".into(), share(s.verdicts[1], ok)],
            vec!["verdict ambiguous".into(), share(s.verdicts[2], ok)],
            vec![
                "Θ* in the 95 % ellipse of a record called consistent".into(),
                share(s.consistent_covered_95, s.verdicts[0]),
            ],
            vec!["Θ* outside the 99.9 % ellipse".into(), share(s.outside_999, ok)],
            vec![
                "… of which flagged inconsistent or ambiguous".into(),
                s.outside_999_flagged.to_string(),
            ],
            vec![
                "consistent with Θ* outside the 99.9 % ellipse".into(),
                share(s.consistent_outside_999, s.records),
            ],
            vec!["rudder-reading warning (bias > 0.1 √tr P)".into(), share(s.warned, ok)],
            vec![
                "warned, then `--input scenario`: consistent with Θ* outside 99.9 %".into(),
                share(s.remedied_unflagged_outside_999, s.warned),
            ],
            vec![
                "Θ* in the 95 % ellipse of the answer kept (remedied if warned)".into(),
                share(s.kept_covered_95, ok),
            ],
            vec!["global search in the basin of Θ*".into(), share(s.basin, s.records)],
        ],
    ));
    let failures = s.failures();
    out.push_str(&format!(
        "\nA record is flagged when its verdict is not `consistent`. The verdict is `inconsistent` when a residual test fails, or when the bias that reading the logged rudder angles between rows gives Θ̂ (estimated by `drifter estimate` from a second fit with every other row's angles) has `d² = bᵀ P⁻¹ b` above {}, where the 95 % ellipse would cover Θ* in less than about 92.7 % of records; a 1-Hz position log cannot show that bias in its residuals. `drifter estimate` warns of the reading above a tenth of `√tr P`; a warned record is estimated again as the warning advises for a known program, with `--input scenario`, and that is the answer kept.\n\n**Checks.** Θ* outside the 99.9 % ellipse of an answer called `consistent` (as estimated, or after the remedy of a warned record) in at most {:.1} % of records, and the basin of Θ* found in at least {:.0} %: {}.\n\n",
        drifter::identify::verdict::BIAS_D2_LIMIT,
        100.0 * CONSISTENT_OUTSIDE_LIMIT,
        100.0 * BASIN_GOAL,
        if failures.is_empty() { "both hold".to_string() } else { format!("**not met**: {}", failures.join("; ")) }
    ));
    if !cases.is_empty() {
        out.push_str(&paper_section(cases));
    }
    out.push_str("## Per member\n\n`√tr CRLB` at the member's length and sensor, RMS error over its records, efficiency RMS / `√tr CRLB` (with a few records per member, a member's efficiency is itself uncertain by tens of percent), and the counts.\n\n");
    let rows: Vec<Vec<String>> = results
        .iter()
        .map(|m| {
            let c = |f: &dyn Fn(&crate::studies::validation::Outcome) -> bool| {
                m.outcomes.iter().filter(|o| f(o)).count().to_string()
            };
            use drifter::identify::verdict::Verdict as V;
            vec![
                m.member.index.to_string(),
                format!("{} / {} / {}", m.member.flow, m.member.input, m.member.sensor),
                format!("{:.0} s", m.member.length_s),
                format!(
                    "({:.2}, {:.2})",
                    m.member.truth.theta_star().x,
                    m.member.truth.theta_star().y
                ),
                m.bound.map_or("–".into(), |b| format!("{b:.2e}")),
                m.rms().map_or("–".into(), |e| format!("{e:.2e}")),
                match (m.rms(), m.bound) {
                    (Some(e), Some(b)) if b > 0.0 => format!("{:.2}", e / b),
                    _ => "–".into(),
                },
                format!("{} of {}", c(&|o| o.error.is_some() && o.in_95), m.outcomes.len()),
                format!(
                    "{}/{}/{}",
                    c(&|o| o.verdict == Some(V::Consistent)),
                    c(&|o| o.verdict == Some(V::Inconsistent)),
                    c(&|o| o.verdict == Some(V::Ambiguous))
                ),
                c(&|o| o.basin),
                c(&|o| o.warned),
                format!("{} of {}", c(&|o| o.kept_in_95()), m.outcomes.len()),
            ]
        })
        .collect();
    out.push_str(&table(
        &[
            "member",
            "flow / input / sensor",
            "length",
            "Θ*",
            "√tr CRLB",
            "RMS",
            "efficiency",
            "in 95 %",
            "verdicts c/i/a",
            "basin",
            "warned",
            "kept in 95 %",
        ],
        &rows,
    ));
    out
}

/// The paper's four cases through the track path.
fn paper_section(cases: &[CaseSummary]) -> String {
    let n = cases[0].records;
    let held = n >= paper::RECORDS;
    let mut out = format!(
        "## The paper's four cases through the track path\n\n{n} records of each preset, {} s at the default noise with every quantity at 10 Hz, from the `validation` stream's `paper` seeds (one stream per case): each simulated, written as a track CSV, read back with cubic rudder angles and estimated with the preset as the scenario, from its initial estimate, by the global search. Efficiency is RMS error over `√tr CRLB` at {} s; its interval is the RMS's (the normal interval of the mean squared error, square-rooted) over the same bound. Coverage is the share of records with Θ* in the reported 95 % ellipse, with Wilson's interval.\n\n",
        paper::LENGTH_S,
        paper::LENGTH_S
    );
    let rows: Vec<Vec<String>> = cases
        .iter()
        .map(|c| {
            let (e, (lo, hi)) = c.efficiency();
            let (clo, chi) = wilson(c.covered_95, c.rms.seeds);
            vec![
                c.case.to_string(),
                c.records.to_string(),
                c.rms.failures.to_string(),
                format!("{:.3e}", c.bound),
                format!("{:.3e}", c.rms.rms),
                format!("{e:.3} [{lo:.3}, {hi:.3}]"),
                format!("{:.1} % [{clo:.1}, {chi:.1}]", 100.0 * c.coverage()),
                format!("{}/{}/{}", c.verdicts[0], c.verdicts[1], c.verdicts[2]),
            ]
        })
        .collect();
    out.push_str(&table(
        &[
            "case",
            "records",
            "failed",
            "√tr CRLB",
            "RMS",
            "efficiency [95 %]",
            "coverage [95 %]",
            "verdicts c/i/a",
        ],
        &rows,
    ));
    let below: Vec<&str> =
        cases.iter().filter(|c| c.efficiency().1 .1 < 1.0).map(|c| c.case).collect();
    if !below.is_empty() {
        out.push_str(&format!(
            "\nThe efficiency's interval lies wholly below 1 in {}: an estimator this close to unbiased cannot beat the bound except by chance, so the records are a lucky draw or the bound is computed for a different record.\n",
            below.join(", ")
        ));
    }
    let failures: Vec<String> = cases.iter().flat_map(CaseSummary::failures).collect();
    out.push_str(&format!(
        "\n**Goals.** Efficiency {}–{} and coverage {:.1}–{:.1} % in every case, from {} records per case on: {}.\n\n",
        paper::EFFICIENCY_GOAL.0,
        paper::EFFICIENCY_GOAL.1,
        100.0 * paper::COVERAGE_GOAL.0,
        100.0 * paper::COVERAGE_GOAL.1,
        paper::RECORDS,
        if !held {
            format!("not assessed at {n} records")
        } else if failures.is_empty() {
            "they hold".to_string()
        } else {
            format!("**not met**: {}", failures.join("; "))
        }
    ));
    out
}
