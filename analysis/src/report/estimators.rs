//! `analysis/ESTIMATORS.md` from the estimator comparison: the template
//! `templates/estimators.md` filled with tables and findings computed here.

use std::fmt::Write;

use drifter::measurement::Sampled;
use drifter::scenario::Case;

use super::template::fill;
use crate::error::Result;
use crate::io::markdown::table;
use crate::studies::estimators::law::{Law, BAND, NOISE_LEVELS, POST_PROCESSOR_GATE};
use crate::studies::estimators::{Comparison, Row};

const TEMPLATE: &str = include_str!("templates/estimators.md");

fn row<'a>(
    rows: &'a [Row],
    law: &str,
    case: Case,
    noise: Option<f64>,
    gain: f64,
) -> Option<&'a Row> {
    rows.iter()
        .find(|r| r.law == law && r.case == case && r.noise == noise && r.gain_factor == gain)
}

fn secs(x: Option<f64>) -> String {
    x.map_or("–".into(), |v| format!("{v:.2} s"))
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

/// The best law of a case at a setting: highest converged fraction, then lowest mean time.
fn winner<'a>(rows: &'a [Row], laws: &[Law], case: Case, noise: Option<f64>) -> Option<&'a Row> {
    laws.iter().filter_map(|l| row(rows, &l.name(), case, noise, 1.0)).max_by(|a, b| {
        let fa = a.summary.converged_fraction();
        let fb = b.summary.converged_fraction();
        fa.total_cmp(&fb).then_with(|| {
            b.summary
                .mean_s
                .unwrap_or(f64::INFINITY)
                .total_cmp(&a.summary.mean_s.unwrap_or(f64::INFINITY))
        })
    })
}

/// The law of a case that settles into the band from the most points, then soonest.
fn settling_winner<'a>(
    rows: &'a [Row],
    laws: &[Law],
    case: Case,
    noise: Option<f64>,
) -> Option<&'a Row> {
    laws.iter().filter_map(|l| row(rows, &l.name(), case, noise, 1.0)).max_by(|a, b| {
        a.settled_fraction.total_cmp(&b.settled_fraction).then_with(|| {
            let inf = f64::INFINITY;
            b.median_settling_s.unwrap_or(inf).total_cmp(&a.median_settling_s.unwrap_or(inf))
        })
    })
}

/// The most accurate law of a case at a noise level: lowest median final error.
fn most_accurate<'a>(rows: &'a [Row], laws: &[Law], case: Case, noise: f64) -> Option<&'a Row> {
    laws.iter()
        .filter_map(|l| row(rows, &l.name(), case, Some(noise), 1.0))
        .min_by(|a, b| a.median_final_error.total_cmp(&b.median_final_error))
}

/// `analysis/ESTIMATORS.md`.
pub fn report(study: &Comparison) -> Result<String> {
    let d = Sampled::gnss_imu(0);
    fill(
        TEMPLATE,
        &[
            ("grid", study.grid.to_string()),
            ("noise_grid", study.noise_grid.to_string()),
            ("seeds", study.seeds.to_string()),
            ("laws_table", laws_table(&study.laws)),
            ("conditioning_table", conditioning_table(study)),
            ("noise_free_table", noise_free_table(study)),
            ("winners", winners(study)),
            ("gain_table", gain_table(study)),
            ("rate_hz", d.rate_hz.to_string()),
            ("sigma_position", d.position_sigma_m.to_string()),
            ("sigma_velocity", d.velocity_sigma_m_s.to_string()),
            ("sigma_heading", d.heading_sigma_rad.to_string()),
            ("sigma_turn_rate", d.angular_velocity_sigma_rad_s.to_string()),
            ("band", BAND.to_string()),
            ("noise_tables", noise_tables(study)),
            ("verdicts", verdicts(study)),
        ],
    )
}

/// The readable name of the law called `name`.
fn labeller(laws: &[Law]) -> impl Fn(&str) -> String + '_ {
    |name: &str| laws.iter().find(|l| l.name() == name).map_or(name.to_string(), |l| l.label())
}

fn laws_table(laws: &[Law]) -> String {
    let rows: Vec<Vec<String>> = laws
        .iter()
        .map(|l| {
            let e = l.estimator();
            let (gain, value) = e.main_gain();
            let (others, checked) = match l {
                Law::PostProcessed(_) => (
                    format!("gate σ_min(I − M) ≥ {POST_PROCESSOR_GATE}"),
                    "derived: c = (I − M) Θ* when y = Φᵀ Θ*; Adetola & Guay 2008 for the idea",
                ),
                Law::Native(_) => (e.constants(), e.reference()),
            };
            vec![l.label(), gain.into(), format!("{value:e}"), others, checked.into()]
        })
        .collect();
    table(&["law", "main gain", "value", "other constants", "equations checked against"], &rows)
}

fn conditioning_table(study: &Comparison) -> String {
    let rows: Vec<Vec<String>> = study
        .conditioning
        .iter()
        .map(|c| {
            vec![
                c.case.name().into(),
                format!("{:.2e}", c.max_abs_det_phi),
                format!("{:.3}", c.max_singular_ratio),
                format!("{:.2e}", c.lambda_min_at(5.0)),
                format!("{:.2e}", c.lambda_min_at(10.0)),
                format!("{:.2e}", c.lambda_min_at(30.0)),
                format!("{:.2e}", c.lambda_max.last().copied().unwrap_or(f64::NAN)),
            ]
        })
        .collect();
    table(
        &[
            "case",
            "largest abs(det Φ)",
            "largest σ_min/σ_max of Φ",
            "λ_min at 5 s",
            "at 10 s",
            "at 30 s",
            "λ_max at 30 s",
        ],
        &rows,
    )
}

fn noise_free_table(study: &Comparison) -> String {
    let rows: Vec<Vec<String>> = study
        .laws
        .iter()
        .map(|l| {
            let mut r = vec![l.label()];
            r.extend(Case::ALL.iter().map(|&c| match row(&study.rows, &l.name(), c, None, 1.0) {
                Some(r) => {
                    format!("{} · {}", secs(r.summary.mean_s), pct(r.summary.converged_fraction()))
                }
                None => "–".into(),
            }));
            r
        })
        .collect();
    let mut head = vec!["law"];
    head.extend(Case::ALL.iter().map(|c| c.name()));
    table(&head, &rows)
}

/// One bullet per case: the noise-free winner against the paper's law and the runner-up.
fn winners(study: &Comparison) -> String {
    let (rows, laws) = (&study.rows, &study.laws);
    let label = labeller(laws);
    let mut out = String::new();
    let w = &mut out;
    let base = laws[0].name();
    for case in Case::ALL {
        let (Some(win), Some(b)) =
            (winner(rows, laws, case, None), row(rows, &base, case, None, 1.0))
        else {
            continue;
        };
        let runner = laws
            .iter()
            .filter(|l| l.name() != win.law)
            .filter_map(|l| row(rows, &l.name(), case, None, 1.0))
            .filter(|r| r.summary.converged_fraction() >= win.summary.converged_fraction())
            .filter_map(|r| r.summary.mean_s.map(|m| (m, r)))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let vs_base = match (win.summary.mean_s, b.summary.mean_s) {
            (Some(m), Some(mb)) => format!(
                "{:.1}× faster than the paper's law on the points that law converges from ({} against {}, which converges from {})",
                mb / m,
                secs(Some(m)),
                secs(Some(mb)),
                pct(b.summary.converged_fraction())
            ),
            _ => "the paper's law converges nowhere".into(),
        };
        let vs_runner = match (runner, win.summary.mean_s) {
            (Some((m, r)), Some(mw)) => format!(
                "; runner-up {} at {} ({:.2}× the winner's time)",
                label(&r.law),
                secs(Some(m)),
                m / mw
            ),
            _ => String::new(),
        };
        let _ = writeln!(
            w,
            "- **{}**: {} converges from {} of the grid, mean {}; {vs_base}{vs_runner}.",
            case.name(),
            label(&win.law),
            pct(win.summary.converged_fraction()),
            secs(win.summary.mean_s)
        );
    }
    out
}

fn gain_table(study: &Comparison) -> String {
    let mut rows = Vec::new();
    for l in &study.laws {
        for case in Case::ALL {
            let cell = |g: f64| match row(&study.rows, &l.name(), case, None, g) {
                Some(r) => {
                    format!("{} ({})", secs(r.summary.mean_s), pct(r.summary.converged_fraction()))
                }
                None => "–".into(),
            };
            rows.push(vec![l.label(), case.name().into(), cell(0.1), cell(1.0), cell(10.0)]);
        }
    }
    table(&["law", "case", "×0.1", "×1", "×10"], &rows)
}

/// Per case, every law at every noise level.
fn noise_tables(study: &Comparison) -> String {
    let mut out = String::new();
    let levels: Vec<String> = NOISE_LEVELS.iter().map(|l| format!("level {l}")).collect();
    let mut head = vec!["law"];
    head.extend(levels.iter().map(String::as_str));
    for case in Case::ALL {
        let rows: Vec<Vec<String>> = study
            .laws
            .iter()
            .map(|l| {
                let mut r = vec![l.label()];
                r.extend(NOISE_LEVELS.iter().map(|&lv| {
                    match row(&study.rows, &l.name(), case, Some(lv), 1.0) {
                        Some(r) => format!(
                            "conv. {} · settled {} · err {:.3}",
                            pct(r.summary.converged_fraction()),
                            pct(r.settled_fraction),
                            r.median_final_error
                        ),
                        None => "–".into(),
                    }
                }));
                r
            })
            .collect();
        let _ = write!(out, "**{}**\n\n{}\n", case.name(), table(&head, &rows));
    }
    out
}

/// One bullet per case: where the noise-free winner stops winning.
fn verdicts(study: &Comparison) -> String {
    let (rows, laws) = (&study.rows, &study.laws);
    let label = labeller(laws);
    let mut out = String::new();
    let w = &mut out;
    for case in Case::ALL {
        let Some(win) = settling_winner(rows, laws, case, None) else { continue };
        let mut parts = Vec::new();
        let mut lost_at = None;
        for &lv in &NOISE_LEVELS {
            let (Some(best), Some(acc)) =
                (settling_winner(rows, laws, case, Some(lv)), most_accurate(rows, laws, case, lv))
            else {
                continue;
            };
            let accurate =
                format!("most accurate {}, {:.3}", label(&acc.law), acc.median_final_error);
            if best.settled_fraction == 0.0 {
                parts.push(format!("level {lv}: no law settles ({accurate})"));
            } else {
                parts.push(format!(
                    "level {lv}: {} ({} settled, median {}; {accurate})",
                    label(&best.law),
                    pct(best.settled_fraction),
                    secs(best.median_settling_s),
                ));
            }
            if (best.law != win.law || best.settled_fraction == 0.0) && lost_at.is_none() {
                lost_at = Some(lv);
            }
        }
        let verdict = match lost_at {
            Some(lv) => format!(
                "noise-free winner {} ({} settled, median {}); it stops winning at noise level {lv}",
                label(&win.law),
                pct(win.settled_fraction),
                secs(win.median_settling_s)
            ),
            None => format!("{} wins at every level", label(&win.law)),
        };
        let _ = writeln!(w, "- **{}**: {verdict}. {}.", case.name(), parts.join("; "));
    }
    out
}
