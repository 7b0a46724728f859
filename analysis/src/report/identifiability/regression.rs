//! Section 10 of `analysis/IDENTIFIABILITY.md`: every law on the translational, angular and
//! stacked regressions, noise-free maps and the error under noise.

use drifter::regression::Outputs;
use drifter::scenario::Case;

use super::at_30;
use crate::io::markdown::table;
use crate::studies::estimators::law::Law;
use crate::studies::identifiability::regression::RegressionRow;
use crate::studies::identifiability::Identifiability;

fn regression_row<'a>(
    study: &'a Identifiability,
    case: Case,
    law: &str,
    outputs: Outputs,
) -> Option<&'a RegressionRow> {
    study.regression.iter().find(|r| r.case == case && r.law == law && r.outputs == outputs)
}

/// Section 10: the maps and the error under noise of every law on each regression, and what
/// changes.
pub(super) fn section(study: &Identifiability) -> (String, String, String) {
    let laws = Law::all();
    let mut map_rows = Vec::new();
    let mut noise_rows = Vec::new();
    for law in &laws {
        for outputs in Outputs::ALL {
            let mut map_row = vec![law.label(), outputs.name().to_string()];
            let mut noise_row = vec![law.label(), outputs.name().to_string()];
            for case in Case::ALL {
                let r = regression_row(study, case, &law.name(), outputs);
                map_row.push(match r.and_then(|r| r.map) {
                    Some(m) => format!(
                        "{:.1} % · {}",
                        100.0 * m.converged_fraction(),
                        m.mean_s.map_or("–".into(), |t| format!("{t:.2} s"))
                    ),
                    None => "refused".into(),
                });
                let bound = at_30(study, case, 1.0).and_then(|b| b.bound.map(|b| b.0));
                noise_row.push(match r.and_then(|r| r.noisy.as_ref()) {
                    Some(rms) => format!(
                        "{:.3} [{:.3}, {:.3}]{}",
                        rms.rms,
                        rms.interval.0,
                        rms.interval.1,
                        bound.map_or(String::new(), |b| format!(" ({:.0}×)", rms.rms / b))
                    ),
                    None => "refused".into(),
                });
            }
            map_rows.push(map_row);
            noise_rows.push(noise_row);
        }
    }
    let mut header = vec!["law", "regression"];
    let names: Vec<&str> = Case::ALL.iter().map(|c| c.name()).collect();
    header.extend(names.iter());
    // Findings: how many maps converge everywhere on each regression, the paper's law on its
    // own, and the best law's error under noise.
    let map_of =
        |case: Case, law: &str, o: Outputs| regression_row(study, case, law, o).and_then(|r| r.map);
    let mut full = [0usize; 3];
    let mut runnable = 0usize;
    for law in &laws {
        for case in Case::ALL {
            let maps: Vec<_> = Outputs::ALL.iter().map(|&o| map_of(case, &law.name(), o)).collect();
            if maps.iter().all(Option::is_some) {
                runnable += 1;
                for (k, m) in maps.iter().enumerate() {
                    if m.is_some_and(|m| m.converged == m.points) {
                        full[k] += 1;
                    }
                }
            }
        }
    }
    let paper_law = laws[0].name();
    let paper_maps: Vec<String> = Case::ALL
        .iter()
        .map(|&case| {
            let cell = |o: Outputs| {
                map_of(case, &paper_law, o).map_or("–".to_string(), |m| {
                    format!(
                        "{:.1} % in {}",
                        100.0 * m.converged_fraction(),
                        m.mean_s.map_or("–".into(), |t| format!("{t:.2} s"))
                    )
                })
            };
            format!(
                "{} {} → {} (angular alone {})",
                case.name(),
                cell(Outputs::Translational),
                cell(Outputs::Both),
                cell(Outputs::Angular)
            )
        })
        .collect();
    let best_noisy = |case: Case, o: Outputs| {
        study
            .regression
            .iter()
            .filter(|r| r.case == case && r.outputs == o)
            .filter_map(|r| r.noisy.as_ref().map(|n| (r, n.rms)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    };
    let label =
        |name: &str| laws.iter().find(|l| l.name() == name).map_or(name.to_string(), Law::label);
    let mut gains = Vec::new();
    let mut ratios = Vec::new();
    let noisy: Vec<String> = Case::ALL
        .iter()
        .map(|&case| {
            let (t, b) =
                (best_noisy(case, Outputs::Translational), best_noisy(case, Outputs::Both));
            let bound = at_30(study, case, 1.0).and_then(|b| b.bound.map(|b| b.0));
            match (t, b, bound) {
                (Some((rt, et)), Some((rb, eb)), Some(bd)) => {
                    gains.push(et / eb);
                    ratios.push(eb / bd);
                    format!(
                        "{} {} {:.2} → {} {:.2}",
                        case.name(),
                        label(&rt.law),
                        et,
                        label(&rb.law),
                        eb
                    )
                }
                _ => format!("{} –", case.name()),
            }
        })
        .collect();
    let range = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(0.0, f64::max);
        (lo, hi)
    };
    let (g_lo, g_hi) = range(&gains);
    let (r_lo, r_hi) = range(&ratios);
    let finding = format!(
        "**Finding.** Noise-free, the stacked regression makes the laws converge everywhere: {} of the {runnable} (law, case) maps that every regression can be run on converge on the whole grid, against {} on the translational regression and {} on the angular one. The paper's law (share of the grid · mean time): {}. Alone, the angular regression is one scalar equation, its regressor has rank one at each instant, and the gradient-type laws then converge as rarely as the longitudinal law does; laws that accumulate information (least squares, DREM, Kreisselmeier, concurrent learning) converge on it everywhere. Under the default noise the stacked regression lowers the best law's RMS error at 30 s by {g_lo:.2}–{g_hi:.2}× ({}), but it stays {r_lo:.0}–{r_hi:.0}× above the bound: the laws follow the noisy filtered signals with the gain they were given instead of weighting them by their noise, which the MLE of section 6 does.",
        full[2],
        full[0],
        full[1],
        paper_maps.join("; "),
        noisy.join("; "),
    );
    (table(&header, &map_rows), table(&header, &noise_rows), finding)
}
