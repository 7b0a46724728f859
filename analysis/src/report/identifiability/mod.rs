//! `analysis/IDENTIFIABILITY.md` from the identifiability study: the template
//! `templates/identifiability.md` filled with tables and findings computed here.

use drifter::identify::EstimatorKind as Kind;
use drifter::measurement::Sampled;
use drifter::scenario::{Case, Scenario};

mod regression;

use super::template::fill;
use crate::error::Result;
use crate::io::markdown::table;
use crate::studies::identifiability::bound::{
    BoundRow, GOALS, LONG_HORIZON_S, NOISE_LEVELS, RATES_HZ, START_UNKNOWN,
};
use crate::studies::identifiability::monte_carlo::{estimator_names, REPORT_TIMES_S};
use crate::studies::identifiability::{Identifiability, McRow};

const TEMPLATE: &str = include_str!("../templates/identifiability.md");

/// The efficiency goal of the study.
pub const EFFICIENCY_GOAL: f64 = 1.5;

fn sci(x: f64) -> String {
    format!("{x:.2e}")
}

fn opt(x: Option<f64>, f: fn(f64) -> String) -> String {
    x.map_or("–".into(), f)
}

fn bound_cell(b: &BoundRow) -> [String; 3] {
    match b.bound {
        Some((t, b1, b2)) => [sci(t), sci(b1), sci(b2)],
        None => [b.outcome.to_string(), "–".into(), "–".into()],
    }
}

fn at_30(study: &Identifiability, case: Case, factor: f64) -> Option<&BoundRow> {
    study
        .bounds
        .iter()
        .filter(|b| b.case == case && b.noise_factor == factor)
        .min_by(|a, b| (a.time_s - 30.0).abs().total_cmp(&(b.time_s - 30.0).abs()))
}

fn mc<'a>(
    study: &'a Identifiability,
    case: Case,
    factor: f64,
    name: &str,
    t: f64,
) -> Option<&'a McRow> {
    study.monte_carlo.iter().find(|m| {
        m.case == case
            && m.noise_factor == factor
            && m.estimator == name
            && (m.time_s - t).abs() < 1e-9
    })
}

/// The estimator of `case` at `factor` with the lowest efficiency at 30 s, and its row.
fn best<'a>(
    study: &'a Identifiability,
    case: Case,
    factor: f64,
    among: &[String],
) -> Option<&'a McRow> {
    among
        .iter()
        .filter_map(|n| mc(study, case, factor, n, 30.0))
        .filter(|m| m.rms.is_some())
        .min_by(|a, b| {
            let k = |m: &McRow| {
                m.efficiency().unwrap_or(m.rms.as_ref().map_or(f64::INFINITY, |r| r.rms))
            };
            k(a).total_cmp(&k(b))
        })
}

fn eff(m: Option<&McRow>) -> String {
    m.and_then(McRow::efficiency).map_or("–".into(), |e| format!("{e:.2}"))
}

/// The efficiency and its 95 % interval (the RMS error's interval over the bound).
fn eff_interval(m: &McRow) -> Option<(f64, f64, f64)> {
    let (r, b) = (m.rms.as_ref()?, m.bound?);
    (b > 0.0).then(|| (r.rms / b, r.interval.0 / b, r.interval.1 / b))
}

/// The sentence after the Monte Carlo table: every (case, estimator, time) at the default noise
/// whose efficiency interval lies wholly below 1, which an estimator this close to unbiased
/// reaches only by chance.
fn below_bound_finding(study: &Identifiability) -> String {
    let mut below = Vec::new();
    let mut rows = 0;
    for case in Case::ALL {
        for name in estimator_names() {
            for t in REPORT_TIMES_S {
                if let Some((e, lo, hi)) = mc(study, case, 1.0, &name, t).and_then(eff_interval) {
                    rows += 1;
                    if hi < 1.0 {
                        below.push(format!(
                            "{name} in {} at {t} s ({e:.2} [{lo:.2}, {hi:.2}])",
                            case.name()
                        ));
                    }
                }
            }
        }
    }
    if below.is_empty() {
        format!("No efficiency's 95 % interval lies wholly below 1 ({rows} rows and times).\n")
    } else {
        format!(
            "**Below the bound.** Of {rows} rows and times, {} have a 95 % efficiency interval wholly below 1: {}. An unbiased estimator cannot beat the bound, so each is either chance (about one interval in 40 lies wholly below its true value by construction, and the times of one row share their records) or a bias toward Θ* of the estimator's start; the records are drawn from their own seed stream per case (`analysis/src/seeds.rs`), so the cases do not share a lucky draw.\n",
            below.len(),
            below.join("; ")
        )
    }
}

fn bound_table(study: &Identifiability) -> String {
    let mut rows = Vec::new();
    for case in Case::ALL {
        for f in NOISE_LEVELS {
            if let Some(b) = at_30(study, case, f) {
                let [t, b1, b2] = bound_cell(b);
                rows.push(vec![case.name().into(), format!("{f}"), t, b1, b2]);
            }
        }
    }
    table(&["case", "noise ×", "√tr CRLB", "β₁", "β₂"], &rows)
}

fn record_table(study: &Identifiability) -> String {
    let mut rows = Vec::new();
    for case in Case::ALL {
        let mut row = vec![case.name().to_string()];
        for rate in RATES_HZ {
            for goal in GOALS {
                let r = study
                    .record_lengths
                    .iter()
                    .find(|r| r.case == case && r.rate_hz == rate && r.goal == goal);
                row.push(match r {
                    Some(r) => match r.time_s {
                        Some(t) => format!("{t:.1} s"),
                        None => format!("– ({})", opt(r.bound_at_end, sci)),
                    },
                    None => "–".into(),
                });
            }
        }
        rows.push(row);
    }
    let mut header = vec!["case".to_string()];
    for rate in RATES_HZ {
        for goal in GOALS {
            header.push(format!("{rate} Hz, < {goal}"));
        }
    }
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    table(&h, &rows)
}

fn leave_out(study: &Identifiability) -> (String, String) {
    let names: Vec<String> = {
        let mut v: Vec<String> = Vec::new();
        for b in &study.leave_out {
            if !v.contains(&b.measured) {
                v.push(b.measured.clone());
            }
        }
        v
    };
    let mut rows = Vec::new();
    for n in &names {
        let mut row = vec![n.replace('+', " + ")];
        for case in Case::ALL {
            let b = study.leave_out.iter().find(|b| b.case == case && &b.measured == n);
            row.push(b.map_or("–".into(), |b| bound_cell(b)[0].clone()));
        }
        rows.push(row);
    }
    let mut header = vec!["measured"];
    header.extend(Case::ALL.iter().map(|c| c.name()));
    // The single quantity whose loss raises the bound most, per case.
    let mut finding = String::from("Leaving out one quantity raises the bound most, per case: ");
    let parts: Vec<String> = Case::ALL
        .iter()
        .filter_map(|&case| {
            let of = |m: &str| {
                study
                    .leave_out
                    .iter()
                    .find(|b| b.case == case && b.measured == m)?
                    .bound
                    .map(|b| b.0)
            };
            let all = of(&names[0])?;
            let worst = names[1..5]
                .iter()
                .filter_map(|n| of(n).map(|b| (n, b)))
                .max_by(|a, b| a.1.total_cmp(&b.1))?;
            let missing = ["position", "velocity", "heading", "turn-rate"]
                .into_iter()
                .find(|q| !worst.0.contains(q))
                .unwrap_or("?");
            Some(format!("{} without {missing} ({:.1}× the full set)", case.name(), worst.1 / all))
        })
        .collect();
    finding.push_str(&parts.join("; "));
    finding.push('.');
    (table(&header, &rows), finding)
}

fn directions(study: &Identifiability) -> (String, String) {
    let rows: Vec<Vec<String>> = study
        .directions
        .iter()
        .map(|d| {
            vec![
                d.case.name().into(),
                format!("({:.3}, {:.3})", d.slow.x, d.slow.y),
                format!("({:.3}, {:.3})", d.weak_translational.x, d.weak_translational.y),
                format!("{:.1}°", d.angle_translational_deg),
                format!("({:.3}, {:.3})", d.weak.x, d.weak.y),
                format!("{:.1}°", d.angle_deg),
                format!("{:.1}", d.eigenvalues.1 / d.eigenvalues.0),
            ]
        })
        .collect();
    let range = |f: fn(&crate::studies::identifiability::bound::Directions) -> f64| {
        let v: Vec<f64> = study.directions.iter().map(f).collect();
        (v.iter().copied().fold(f64::INFINITY, f64::min), v.iter().copied().fold(0.0, f64::max))
    };
    let (t_lo, t_hi) = range(|d| d.angle_translational_deg);
    let (a_lo, a_hi) = range(|d| d.angle_deg);
    let sum = nalgebra::Vector2::new(1.0, 1.0).normalize();
    let from_sum = study
        .directions
        .iter()
        .map(|d| d.weak.dot(&sum).abs().min(1.0).acos().to_degrees())
        .fold(0.0, f64::max);
    let finding = format!(
        "With heading and turn rate measured, the weakest direction lies within {from_sum:.1}° of (1, 1)/√2 in every case: what the full record determines worst is the sum β₁ + β₂, the total drag, and it lies {a_lo:.1}–{a_hi:.1}° from the trench's slow direction. The difference β₁ − β₂, which the torque of the two rudders exposes through the heading, is the best-determined direction, while it is close to the one the paper's law learns slowest. From position and velocity alone the weakest direction lies {t_lo:.1}–{t_hi:.1}° from the trench, so the trench is a property of the law's normalised regressor more than of the translational information alone."
    );
    (
        table(
            &[
                "case",
                "trench slow direction",
                "weakest, position + velocity",
                "angle",
                "weakest, all quantities",
                "angle",
                "λ_max / λ_min (all)",
            ],
            &rows,
        ),
        finding,
    )
}

fn mc_table(study: &Identifiability) -> String {
    let mut rows = Vec::new();
    for case in Case::ALL {
        for name in estimator_names() {
            let mut row = vec![case.name().to_string(), name.clone()];
            let last = mc(study, case, 1.0, &name, 30.0);
            row.push(match last.and_then(|m| m.rms.as_ref()) {
                Some(r) => format!("{} [{}, {}]", sci(r.rms), sci(r.interval.0), sci(r.interval.1)),
                None => "no estimate".into(),
            });
            for t in REPORT_TIMES_S {
                let m = mc(study, case, 1.0, &name, t);
                row.push(match m.and_then(eff_interval) {
                    Some((e, lo, hi)) if t == 30.0 => format!("{e:.2} [{lo:.2}, {hi:.2}]"),
                    _ => eff(m),
                });
            }
            row.push(
                last.and_then(|m| m.rms.as_ref()).map_or("–".into(), |r| r.failures.to_string()),
            );
            rows.push(row);
        }
    }
    table(
        &[
            "case",
            "estimator",
            "RMS error at 30 s [95 %]",
            "eff. 5 s",
            "eff. 10 s",
            "eff. 20 s",
            "eff. 30 s [95 %]",
            "failed seeds",
        ],
        &rows,
    )
}

fn mle_table(study: &Identifiability) -> String {
    let rows: Vec<Vec<String>> = Case::ALL
        .iter()
        .map(|&case| {
            let m = mc(study, case, 1.0, Kind::Mle.name(), 30.0);
            let ratio = match (m.and_then(|m| m.rms.as_ref()), m.and_then(|m| m.bound)) {
                (Some(r), Some(b)) => format!(
                    "{:.3} [{:.3}, {:.3}]",
                    (r.rms / b).powi(2),
                    (r.interval.0 / b).powi(2),
                    (r.interval.1 / b).powi(2)
                ),
                _ => "–".into(),
            };
            let cov = study.coverage.get(&case).map_or("–".into(), |&(c, n)| {
                let p = c as f64 / n as f64;
                format!(
                    "{:.1} % ± {:.1} % ({c} of {n})",
                    100.0 * p,
                    100.0 * (p * (1.0 - p) / n as f64).sqrt()
                )
            });
            vec![case.name().into(), ratio, cov]
        })
        .collect();
    table(&["case", "MSE / tr CRLB [95 %]", "coverage of the 95 % ellipse"], &rows)
}

fn goal(study: &Identifiability) -> (String, String) {
    let names = estimator_names();
    let laws: Vec<String> = names[2..].to_vec();
    let mut met = Vec::new();
    let mut rows = Vec::new();
    for case in Case::ALL {
        let bound = at_30(study, case, 1.0).and_then(|b| b.bound.map(|b| b.0));
        let best_any = best(study, case, 1.0, &names);
        let best_law = best(study, case, 1.0, &laws);
        let applies = bound.is_some_and(|b| b < 0.1);
        let ok =
            applies && best_any.and_then(McRow::efficiency).is_some_and(|e| e <= EFFICIENCY_GOAL);
        if applies {
            met.push((case, ok, best_any.map(|m| m.estimator.clone())));
        }
        rows.push(vec![
            case.name().into(),
            opt(bound, sci),
            if applies { "yes".into() } else { "no: the bound forbids it".into() },
            best_any.map_or("–".into(), |m| format!("{} ({})", m.estimator, eff(Some(m)))),
            eff(mc(study, case, 1.0, Kind::Ekf.name(), 30.0)),
            best_law.map_or("–".into(), |m| format!("{} ({})", m.estimator, eff(Some(m)))),
            if !applies {
                "–".into()
            } else if ok {
                "met".into()
            } else {
                "not met".into()
            },
        ]);
    }
    let n_ok = met.iter().filter(|m| m.1).count();
    let finding = format!(
        "The bound at 30 s is below 0.1 in {} of 4 cases; the goal (some estimator within {EFFICIENCY_GOAL}× the bound) is met in {n_ok} of them. No adaptation law comes within a factor of {} of the bound in any case: their error at 30 s is the convergence of Figs 3–6 still under way, not noise.",
        met.len(),
        {
            let worst_best = Case::ALL
                .iter()
                .filter_map(|&c| best(study, c, 1.0, &laws).and_then(McRow::efficiency))
                .fold(f64::INFINITY, f64::min);
            format!("{:.0}", worst_best.max(1.0).floor())
        }
    );
    (
        table(
            &[
                "case",
                "√tr CRLB(30 s)",
                "bound < 0.1",
                "best estimator (eff.)",
                "EKF eff.",
                "best law (eff.)",
                "goal",
            ],
            &rows,
        ),
        finding,
    )
}

fn levels_table(study: &Identifiability) -> String {
    let names = estimator_names();
    let laws: Vec<String> = names[2..].to_vec();
    let mut rows = Vec::new();
    for case in Case::ALL {
        for f in NOISE_LEVELS {
            let law = best(study, case, f, &laws);
            let law_cell = law.map_or("–".into(), |m| {
                if f == 0.0 {
                    format!("{} (error {})", m.estimator, opt(m.rms.as_ref().map(|r| r.rms), sci))
                } else {
                    format!("{} ({})", m.estimator, eff(Some(m)))
                }
            });
            rows.push(vec![
                case.name().into(),
                format!("{f}"),
                opt(at_30(study, case, f).and_then(|b| b.bound.map(|b| b.0)), sci),
                eff(mc(study, case, f, Kind::Mle.name(), 30.0)),
                eff(mc(study, case, f, Kind::Ekf.name(), 30.0)),
                law_cell,
            ]);
        }
    }
    let range = |name: &str, f: f64| {
        let v: Vec<f64> = Case::ALL
            .iter()
            .filter_map(|&c| mc(study, c, f, name, 30.0).and_then(McRow::efficiency))
            .collect();
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(0.0, f64::max);
        format!("{lo:.2}–{hi:.2}")
    };
    let mle: Vec<String> =
        NOISE_LEVELS.iter().filter(|&&f| f > 0.0).map(|&f| range(Kind::Mle.name(), f)).collect();
    let finding = format!(
        "The MLE's efficiency stays at {} over the noise levels 0.001, 0.01, 0.1 and 1 × (in that order): the problem is locally linear at every level. The EKF's is {} at 1 × but {} at 0.001 ×: the bias it picks up while its linearisation is poor, in the first seconds from the grid corner, does not shrink with the noise, while the bound does.",
        mle.join(", "),
        range(Kind::Ekf.name(), 1.0),
        range(Kind::Ekf.name(), 0.001)
    );
    format!(
        "{}\n{finding}\n",
        table(&["case", "noise ×", "√tr CRLB(30 s)", "MLE", "EKF", "best law"], &rows)
    )
}

fn nuisance(study: &Identifiability) -> (String, String) {
    let mut rows = Vec::new();
    let mut ratios = Vec::new();
    for case in Case::ALL {
        let Some(b) = study.nuisance_bounds.get(&case) else { continue };
        let mut row = vec![case.name().to_string()];
        row.extend(b.iter().map(|(_, v)| opt(v.map(|v| v.0), sci)));
        let both = b.iter().find(|(n, _)| *n == START_UNKNOWN).and_then(|x| x.1.map(|v| v.0));
        if let (Some(none), Some(both)) = (b[0].1.map(|v| v.0), both) {
            ratios.push(both / none);
        }
        let (rms, (covered, n)) = study.nuisance_mle.get(&case).cloned().unwrap_or((None, (0, 0)));
        row.push(match (&rms, both) {
            (Some(r), Some(b)) => format!("{} ({:.2})", sci(r.rms), r.rms / b),
            _ => "–".into(),
        });
        row.push(if n > 0 {
            format!("{:.0} % ({covered} of {n})", 100.0 * covered as f64 / n as f64)
        } else {
            "–".into()
        });
        rows.push(row);
    }
    let lo = ratios.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = ratios.iter().copied().fold(0.0, f64::max);
    let effs: Vec<f64> = Case::ALL
        .iter()
        .filter_map(|c| {
            let (rms, _) = study.nuisance_mle.get(c)?;
            let both =
                study.nuisance_bounds.get(c)?.iter().find(|(n, _)| *n == START_UNKNOWN)?.1?.0;
            Some(rms.as_ref()?.rms / both)
        })
        .collect();
    let e_hi = effs.iter().copied().fold(0.0, f64::max);
    let e_lo = effs.iter().copied().fold(f64::INFINITY, f64::min);
    let flow_ratio: Vec<f64> = Case::ALL
        .iter()
        .filter_map(|c| {
            let b = study.nuisance_bounds.get(c)?;
            let none = b[0].1?.0;
            let flow = b.iter().find(|(n, _)| n.flow_speed && n.states().is_empty())?.1?.0;
            Some(flow / none)
        })
        .collect();
    let f_lo = flow_ratio.iter().copied().fold(f64::INFINITY, f64::min);
    let f_hi = flow_ratio.iter().copied().fold(0.0, f64::max);
    let finding = format!(
        "Not knowing the initial velocity and heading raises the bound at 30 s by {lo:.1}–{hi:.1}×. The MLE that estimates them with Θ has an efficiency of {e_lo:.2}–{e_hi:.2} against that larger bound, so a record that starts in motion costs information, not the estimator's accuracy. Not knowing the flow's speed raises it by {f_lo:.1}–{f_hi:.1}×: the drag and the speed of the water both set how fast the drifter takes up the flow, so a current meter beside the drifter is worth having."
    );
    (
        table(
            &[
                "case",
                "known",
                "velocity unknown",
                "heading unknown",
                "both unknown",
                "flow speed unknown",
                "all three unknown",
                "MLE, both unknown: RMS (eff.)",
                "its 95 % ellipse covers",
            ],
            &rows,
        ),
        finding,
    )
}

/// `analysis/IDENTIFIABILITY.md`.
pub fn report(study: &Identifiability) -> Result<String> {
    let d = Sampled::gnss_imu(0);
    let (leave_out_table, leave_out_finding) = leave_out(study);
    let (directions_table, directions_finding) = directions(study);
    let (goal_table, goal_finding) = goal(study);
    let (nuisance_table, nuisance_finding) = nuisance(study);
    let (regression_maps, regression_noise, regression_finding) = regression::section(study);
    fill(
        TEMPLATE,
        &[
            ("rate_hz", format!("{}", d.rate_hz)),
            ("sigma_position", format!("{}", d.position_sigma_m)),
            ("sigma_velocity", format!("{}", d.velocity_sigma_m_s)),
            ("sigma_heading", format!("{}", d.heading_sigma_rad)),
            ("sigma_turn_rate", format!("{}", d.angular_velocity_sigma_rad_s)),
            (
                "theta_star_norm",
                format!("{:.2}", Scenario::paper(Case::ParabolicConstant).theta_star().norm()),
            ),
            ("default_seeds", study.size.default_seeds.to_string()),
            ("other_seeds", study.size.other_seeds.to_string()),
            ("long_horizon", format!("{LONG_HORIZON_S}")),
            ("bound_table", bound_table(study)),
            ("record_table", record_table(study)),
            ("leave_out_table", leave_out_table),
            ("leave_out_finding", leave_out_finding),
            ("directions_table", directions_table),
            ("directions_finding", directions_finding),
            ("mc_table", mc_table(study)),
            ("below_bound_finding", below_bound_finding(study)),
            ("mle_table", mle_table(study)),
            ("goal_table", goal_table),
            ("goal_finding", goal_finding),
            ("levels_table", levels_table(study)),
            ("nuisance_seeds", study.size.nuisance_seeds.to_string()),
            ("nuisance_table", nuisance_table),
            ("nuisance_finding", nuisance_finding),
            ("regression_grid", study.size.grid.to_string()),
            ("regression_seeds", study.size.regression_seeds.to_string()),
            ("regression_maps", regression_maps),
            ("regression_noise", regression_noise),
            ("regression_finding", regression_finding),
        ],
    )
}
