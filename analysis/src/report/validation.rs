//! `analysis/VALIDATION.md`: the held-out validation suite (`studies::validation`).

use super::wilson;
use crate::io::markdown::table;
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

/// The report of a suite run of `results` drawn from `ranges`.
pub fn report(results: &[MemberResult], ranges: &Ranges, records_per_member: usize) -> String {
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
                "consistent, not warned, Θ* outside the 99.9 % ellipse".into(),
                share(s.unflagged_outside_999, s.records),
            ],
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
        "\nA record is flagged when its verdict is not `consistent` or when `drifter estimate` warns that reading the logged rudder angles between rows biases Θ̂ by more than a tenth of `√tr P`; a warned record is estimated again as the warning advises for a known program, with `--input scenario`, and that is the answer kept.\n\n**Checks.** Θ* outside the 99.9 % ellipse of an answer called `consistent` and not warned (or warned and, after the remedy, called `consistent`) in at most {:.1} % of records, and the basin of Θ* found in at least {:.0} %: {}.\n\n",
        100.0 * CONSISTENT_OUTSIDE_LIMIT,
        100.0 * BASIN_GOAL,
        if failures.is_empty() { "both hold".to_string() } else { format!("**not met**: {}", failures.join("; ")) }
    ));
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
