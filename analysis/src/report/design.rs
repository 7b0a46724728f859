//! `analysis/DESIGN.md` from the experiment-design study: the template `templates/design.md`
//! filled with tables and findings computed here.

use drifter::identify::EstimatorKind as Kind;
use drifter::scenario::Case;

use super::template::fill;
use crate::error::Result;
use crate::io::markdown::table;
use crate::studies::design::study::{
    best_design, families, flow_name, sensors, DesignStudy, Row, DESIGN_LIMITS, FLOWS, GOAL,
    HORIZONS_S, LONGEST_S, ORACLE, SEED, STARTS,
};

const TEMPLATE: &str = include_str!("templates/design.md");

fn row<'a>(s: &'a DesignStudy, flow: Case, sensor: &str, input: &str, h: f64) -> Option<&'a Row> {
    s.rows
        .iter()
        .find(|r| r.flow == flow && r.sensor == sensor && r.input == input && r.horizon_s == h)
}

fn bound(r: Option<&Row>) -> Option<f64> {
    r.and_then(|r| r.evaluation.sqrt_trace_crlb)
}

fn inputs() -> Vec<String> {
    let mut v = vec!["eq26".to_string(), "eq28".to_string()];
    v.extend(families().iter().map(|f| f.name().to_string()));
    v
}

/// The paper's better input at `h`: its bound.
fn paper_best(s: &DesignStudy, flow: Case, sensor: &str, h: f64) -> Option<f64> {
    ["eq26", "eq28"].iter().filter_map(|i| bound(row(s, flow, sensor, i, h))).min_by(f64::total_cmp)
}

fn bound_section(s: &DesignStudy) -> (String, String) {
    let mut rows = Vec::new();
    let mut gains = Vec::new();
    for flow in FLOWS {
        for sensor in sensors() {
            for input in inputs() {
                let mut r = vec![flow_name(flow).into(), sensor.name.into(), input.clone()];
                for h in HORIZONS_S {
                    let x = row(s, flow, sensor.name, &input, h);
                    let b = bound(x);
                    let mut cell = b.map_or("–".into(), |b| format!("{b:.2e}"));
                    if x.is_some_and(|x| x.evaluation.leaves_river_at_s.is_some()) {
                        cell.push_str(" (leaves the river)");
                    }
                    if !input.starts_with("eq") {
                        if let (Some(b), Some(p)) = (b, paper_best(s, flow, sensor.name, h)) {
                            cell.push_str(&format!(" ({:.1}×)", p / b));
                            if h == 30.0 {
                                gains.push((flow, sensor.name, input.clone(), p / b));
                            }
                        }
                    }
                    r.push(cell);
                }
                rows.push(r);
            }
        }
    }
    let mut header = vec!["flow", "sensor", "input"];
    let hs: Vec<String> = HORIZONS_S.iter().map(|h| format!("T = {h} s")).collect();
    header.extend(hs.iter().map(String::as_str));
    let best: Vec<String> = FLOWS
        .iter()
        .flat_map(|&f| sensors().into_iter().map(move |se| (f, se)))
        .filter_map(|(f, se)| {
            gains
                .iter()
                .filter(|g| g.0 == f && g.1 == se.name)
                .max_by(|a, b| a.3.total_cmp(&b.3))
                .map(|g| format!("{} with {}: {} ({:.1}×)", flow_name(f), se.name, g.2, g.3))
        })
        .collect();
    // How far the best designs turn the rudders from the paper's neutral π/2.
    let swing: Vec<String> = FLOWS
        .iter()
        .filter_map(|&f| {
            let r = best_design(&s.rows, f, sensors()[0].name, 30.0)?;
            let dev = (0..2)
                .map(|i| {
                    let (a, b) = r.schedule.angle_range(i);
                    (a - std::f64::consts::FRAC_PI_2)
                        .abs()
                        .max((b - std::f64::consts::FRAC_PI_2).abs())
                })
                .fold(0.0, f64::max);
            Some(format!("{} {dev:.2} rad", flow_name(f)))
        })
        .collect();
    let finding = format!(
        "**Finding.** At 30 s the best designed family improves on the paper's better input by, per flow and sensor: {}. The best designs for the full sensor at 30 s turn a rudder up to {} from π/2 (the limits allow {:.2} rad); eqs (26) and (28) stay within 0.2 rad of it.",
        best.join("; "),
        swing.join(", "),
        DESIGN_LIMITS[1] - std::f64::consts::FRAC_PI_2
    );
    (table(&header, &rows), finding)
}

fn length_section(s: &DesignStudy) -> (String, String) {
    let full = sensors()[0].name;
    let mut rows = Vec::new();
    let mut notes = Vec::new();
    for flow in FLOWS {
        for sensor in sensors() {
            let mut r = vec![flow_name(flow).to_string(), sensor.name.to_string()];
            for input in ["eq26", "eq28"] {
                let t = row(s, flow, sensor.name, input, 30.0).and_then(|x| x.time_to_goal_s);
                r.push(t.map_or(format!("> {LONGEST_S} s"), |t| format!("{t:.1} s")));
            }
            // The designed schedules: the shortest over families and design lengths.
            let best = s
                .rows
                .iter()
                .filter(|x| x.flow == flow && x.sensor == sensor.name && !x.input.starts_with("eq"))
                .filter(|x| x.evaluation.leaves_river_at_s.is_none())
                .filter_map(|x| x.time_to_goal_s.map(|t| (t, x)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            r.push(best.map_or(format!("> {LONGEST_S} s"), |(t, x)| {
                format!("{t:.1} s ({}, designed for {} s)", x.input, x.horizon_s)
            }));
            if sensor.name == full {
                let sine = row(s, flow, full, "eq28", 30.0).and_then(|x| x.time_to_goal_s);
                if let (Some(a), Some((b, _))) = (sine, best) {
                    notes.push(format!(
                        "{} {:.1} s → {:.1} s ({:.2}×)",
                        flow_name(flow),
                        a,
                        b,
                        b / a
                    ));
                }
            }
            rows.push(r);
        }
    }
    let finding = format!(
        "**Finding.** With the full sensor, the record needed for {GOAL} against the paper's sinusoid (eq (28)): {}.",
        notes.join("; ")
    );
    (table(&["flow", "sensor", "eq (26)", "eq (28)", "best designed"], &rows), finding)
}

fn mc_section(s: &DesignStudy) -> (String, String) {
    let mut rows = Vec::new();
    let mut best_eff: Vec<(Case, &str, f64, String)> = Vec::new();
    for m in &s.monte_carlo {
        let eff = match (&m.rms, m.bound) {
            (Some(r), Some(b)) if b > 0.0 => Some(r.rms / b),
            _ => None,
        };
        rows.push(vec![
            flow_name(m.flow).to_string(),
            m.sensor.to_string(),
            m.input.clone(),
            m.estimator.clone(),
            m.bound.map_or("–".into(), |b| format!("{b:.2e}")),
            m.rms.as_ref().map_or("no estimate".into(), |r| {
                format!(
                    "{:.2e} [{:.2e}, {:.2e}] ({} of {} seeds)",
                    r.rms, r.interval.0, r.interval.1, r.seeds, s.size.mc_seeds
                )
            }),
            eff.map_or("–".into(), |e| format!("{e:.2}")),
        ]);
        if m.input.starts_with("designed") && m.estimator != ORACLE {
            if let Some(e) = eff {
                best_eff.push((m.flow, m.sensor, e, m.estimator.clone()));
            }
        }
    }
    let mut notes = Vec::new();
    for flow in FLOWS {
        for sensor in sensors() {
            if let Some(b) = best_eff
                .iter()
                .filter(|x| x.0 == flow && x.1 == sensor.name)
                .min_by(|a, b| a.2.total_cmp(&b.2))
            {
                notes.push(format!("{} with {}: {} {:.2}", flow_name(flow), sensor.name, b.3, b.2));
            }
        }
    }
    let oracle: Vec<String> = s
        .monte_carlo
        .iter()
        .filter(|m| m.estimator == ORACLE)
        .filter_map(|m| {
            let e = m.rms.as_ref().zip(m.bound).map(|(r, b)| r.rms / b)?;
            let est = s.monte_carlo.iter().find(|x| {
                x.flow == m.flow
                    && x.sensor == m.sensor
                    && x.input == m.input
                    && x.estimator == Kind::Mle.name()
            })?;
            let e_mle = est.rms.as_ref().zip(est.bound).map(|(r, b)| r.rms / b)?;
            Some(format!("{} with {}: {e_mle:.2} → {e:.2}", flow_name(m.flow), m.sensor))
        })
        .collect();
    let finding = format!(
        "**Finding.** On the designed schedule the best estimator's efficiency at 30 s is, per flow and sensor: {}. The diagnostic row fits each record from Θ* itself, which no estimator can do; the MLE's efficiency against it (MLE → from Θ*): {}. Where the fit from Θ* is near 1 and the MLE is not, the record's likelihood has a second minimum, away from Θ* and with a residual as small, into which the MLE's starts fall: the Cramér–Rao bound is local, and a design that maximises it can leave such an ambiguity.",
        notes.join("; "),
        oracle.join("; ")
    );
    (
        table(
            &[
                "flow",
                "sensor",
                "input",
                "estimator",
                "√tr CRLB(30 s)",
                "RMS error at 30 s",
                "efficiency",
            ],
            &rows,
        ),
        finding,
    )
}

fn goal_section(s: &DesignStudy) -> (String, String) {
    let (full, gnss) = (sensors()[0].name, sensors()[1].name);
    let mut rows = Vec::new();
    let mut unmet = Vec::new();
    for flow in FLOWS {
        let f = flow_name(flow);
        // Goal 1: GNSS alone, √tr CRLB(30 s) ≤ 0.01 and ≥ 10× below the paper's inputs.
        let d = best_design(&s.rows, flow, gnss, 30.0);
        let db = bound(d);
        let p = paper_best(s, flow, gnss, 30.0);
        let met1 =
            db.is_some_and(|b| b <= GOAL) && matches!((db, p), (Some(b), Some(p)) if p / b >= 10.0);
        rows.push(vec![
            f.to_string(),
            "GNSS alone (1 Hz): √tr CRLB(30 s) ≤ 0.01 and ≥ 10× below the paper's inputs".into(),
            format!(
                "{} ({}), {:.1}× below",
                db.map_or("–".into(), |b| format!("{b:.2e}")),
                d.map_or("–", |d| d.input.as_str()),
                match (db, p) {
                    (Some(b), Some(p)) => p / b,
                    _ => f64::NAN,
                }
            ),
            if met1 { "met" } else { "not met" }.into(),
        ]);
        if !met1 {
            unmet.push(format!("{f}: GNSS alone"));
        }
        // Goal 2: full sensor, half the record length of eq (28) for 0.01.
        let sine = row(s, flow, full, "eq28", 30.0).and_then(|x| x.time_to_goal_s);
        let best = s
            .rows
            .iter()
            .filter(|x| x.flow == flow && x.sensor == full && !x.input.starts_with("eq"))
            .filter(|x| x.evaluation.leaves_river_at_s.is_none())
            .filter_map(|x| x.time_to_goal_s)
            .min_by(f64::total_cmp);
        let met2 = matches!((sine, best), (Some(a), Some(b)) if b <= 0.5 * a);
        rows.push(vec![
            f.to_string(),
            "full sensor (10 Hz): record for √tr CRLB ≤ 0.01 at most half of eq (28)'s".into(),
            match (sine, best) {
                (Some(a), Some(b)) => format!("{b:.1} s against {a:.1} s ({:.2}×)", b / a),
                _ => "–".into(),
            },
            if met2 { "met" } else { "not met" }.into(),
        ]);
        if !met2 {
            unmet.push(format!("{f}: record length"));
        }
        // Goal 3: an estimator within 1.5× of the bound on the designed schedule.
        let e = s
            .monte_carlo
            .iter()
            .filter(|m| m.flow == flow && m.input.starts_with("designed") && m.estimator != ORACLE)
            .filter_map(|m| match (&m.rms, m.bound) {
                (Some(r), Some(b)) if b > 0.0 => Some((r.rms / b, m)),
                _ => None,
            })
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let met3 = e.is_some_and(|e| e.0 <= 1.5);
        rows.push(vec![
            f.to_string(),
            "an estimator within 1.5× of the bound on the designed schedule".into(),
            e.map_or("–".into(), |(x, m)| format!("{} with {}: {x:.2}", m.estimator, m.sensor)),
            if met3 { "met" } else { "not met" }.into(),
        ]);
        if !met3 {
            unmet.push(format!("{f}: estimator"));
        }
    }
    let finding = if unmet.is_empty() {
        "**Finding.** Every goal is met in both flows.".to_string()
    } else {
        format!(
            "**Finding.** Not met: {}. These are the best schedules the seeded search found within the families and limits above; no bound says that no schedule could do better (section 8).",
            unmet.join("; ")
        )
    };
    (table(&["flow", "goal", "measured", "outcome"], &rows), finding)
}

fn criteria_section(s: &DesignStudy) -> (String, String) {
    let mut rows = Vec::new();
    for r in &s.criteria {
        let f = &r.evaluation.information;
        let sym = (f + f.transpose()) * 0.5;
        let (lo, hi) = drifter::plane::symmetric_eigenvalues(&sym);
        rows.push(vec![
            flow_name(r.flow).to_string(),
            r.sensor.to_string(),
            r.family.clone(),
            r.criterion.name().to_uppercase(),
            format!("{:.3}", lo.ln() + hi.ln()),
            format!("{:.3e}", 1.0 / lo + 1.0 / hi),
            format!("{:.3e}", lo),
            r.evaluation.sqrt_trace_crlb.map_or("–".into(), |b| format!("{b:.2e}")),
            format!("{:.2e}", (1.0 / lo).sqrt()),
        ]);
    }
    let table = table(
        &[
            "flow",
            "sensor",
            "family",
            "optimised for",
            "ln det F (F in m²)",
            "tr F⁻¹ (1/m²)",
            "λ_min F (m²)",
            "√tr CRLB (1/m)",
            "1/√λ_min F (1/m)",
        ],
        &rows,
    );
    // Per (flow, sensor): how much D and E raise √tr CRLB against A, and whether each
    // criterion's design is the best of the three on its own cost.
    use drifter::identify::design::Criterion;
    let (mut worst, mut pairs, mut own_best) = (1.0f64, 0, 0);
    // Pairs where another criterion's design has the lower √tr CRLB, and the lowest ratio.
    let (mut a_beaten, mut best_ratio) = (0, 1.0f64);
    for flow in FLOWS {
        for sensor in sensors() {
            let of = |c: Criterion| {
                s.criteria
                    .iter()
                    .find(|r| r.flow == flow && r.sensor == sensor.name && r.criterion == c)
            };
            let Some(a) = of(Criterion::A) else { continue };
            pairs += 1;
            let mut beaten = false;
            for c in [Criterion::D, Criterion::E] {
                if let (Some(x), Some(y)) =
                    (of(c).and_then(|r| r.evaluation.sqrt_trace_crlb), a.evaluation.sqrt_trace_crlb)
                {
                    worst = worst.max(x / y);
                    best_ratio = best_ratio.min(x / y);
                    beaten |= x < y;
                }
            }
            a_beaten += usize::from(beaten);
            let wins = Criterion::ALL.iter().all(|&c| {
                let Some(me) = of(c) else { return false };
                let mine = me.evaluation.cost(c);
                Criterion::ALL.iter().filter_map(|&o| of(o)).all(|o| mine <= o.evaluation.cost(c))
            });
            own_best += usize::from(wins);
        }
    }
    let finding = format!(
        "**Finding.** Over the {pairs} flow and sensor pairs, a D or E design has {best_ratio:.2}× to {worst:.2}× the A design's `√tr CRLB(30 s)`. In {own_best} of {pairs} pairs each of the three designs is the best of the three on its own criterion; where one is not, the seeded local search stopped short of that criterion's optimum. In {a_beaten} of {pairs} pairs the D or E design, started from the A design among others, ends with a lower `√tr CRLB` than the A design itself: the A designs of sections 1–4 are the best of their seeded starts, not the family's optimum, and every bound there is an upper bound on what the family can reach.\n"
    );
    (table, finding)
}

fn map_table(s: &DesignStudy) -> String {
    let cell = |sum: &drifter::sweep::Summary| {
        [
            format!("{:.1} %", 100.0 * sum.converged_fraction()),
            sum.mean_s.map_or("–".into(), |t| format!("{t:.2} s")),
        ]
    };
    let mut rows: Vec<Vec<String>> = Vec::new();
    for (flow, sum) in &s.paper_maps {
        let [a, b] = cell(sum);
        rows.push(vec![flow_name(*flow).to_string(), "eq (26), the paper's".into(), a, b]);
        if let Some((_, sc, m)) = s.maps.iter().find(|m| m.0 == *flow) {
            let [a, b] = cell(&m.summary());
            rows.push(vec![flow_name(*flow).to_string(), format!("designed ({})", sc.name), a, b]);
        }
    }
    let mut out =
        table(&["flow", "schedule", "converged within 30 s", "mean convergence time"], &rows);
    let pairs: Vec<String> = s
        .paper_maps
        .iter()
        .filter_map(|(flow, p)| {
            let d = s.maps.iter().find(|m| m.0 == *flow)?.2.summary();
            Some(format!(
                "{} {:.1} % → {:.1} %",
                flow_name(*flow),
                100.0 * p.converged_fraction(),
                100.0 * d.converged_fraction()
            ))
        })
        .collect();
    out.push_str(&format!(
        "\n**Finding.** The share of the grid on which the paper's law converges within 30 s, eq (26) against the designed schedule: {}. The design maximises the information of the whole sampled record, heading and turn rate included; the paper's law sees only the filtered translational regression of eqs (13)–(15), so the schedule is not made for it.\n",
        pairs.join("; ")
    ));
    out
}

fn limits_finding(s: &DesignStudy) -> String {
    let (full, gnss) = (sensors()[0].name, sensors()[1].name);
    let b = |f: Case, se: &str| bound(best_design(&s.rows, f, se, 30.0));
    let ratio = |a: Option<f64>, c: Option<f64>| match (a, c) {
        (Some(a), Some(c)) => format!("{:.1}×", a / c),
        _ => "–".into(),
    };
    let (p, u) = (Case::ParabolicConstant, Case::UniformConstant);
    format!(
        "Two things no schedule changes. **The sensor:** with a GNSS receiver alone the best designed bound at 30 s is {} (parabolic) and {} (uniform) above the full sensor's best; position at 1 Hz sees the drag only through the curvature of the track, and no manoeuvre makes up for the missing velocity, heading and turn rate. **The flow:** with the full sensor the best designed bound at 30 s is {} higher in uniform flow than in parabolic flow ({} with GNSS alone). In uniform water both rudders see the same stream: their relative velocities differ only through the body's rotation (`ω × ρ_i`), so their drag forces are nearly parallel and the translational record sees one combination of β₁ and β₂ at a time; a schedule separates them only by changing the ratio of the rudders' angles of attack over time, or through the torque. The shear of the parabolic river gives each rudder its own water all along. Every number here is for the drag of the paper's drifter (Θ*): the design is locally optimal, and a drifter with another drag needs its own.",
        ratio(b(p, gnss), b(p, full)),
        ratio(b(u, gnss), b(u, full)),
        ratio(b(u, full), b(p, full)),
        ratio(b(u, gnss), b(p, gnss)),
    )
}

/// `analysis/DESIGN.md`.
pub fn report(s: &DesignStudy) -> Result<String> {
    let (bound_table, bound_finding) = bound_section(s);
    let (length_table, length_finding) = length_section(s);
    let (mc_table, mc_finding) = mc_section(s);
    let (goal_table, goal_finding) = goal_section(s);
    let (criteria_table, criteria_finding) = criteria_section(s);
    let (segments, terms, max_frequency) = match families() {
        [drifter::identify::design::Family::Piecewise { segments }, drifter::identify::design::Family::SumOfSinusoids { terms, max_frequency_rad_s }] => {
            (segments, terms, max_frequency_rad_s)
        }
        _ => (0, 0, 0.0),
    };
    fill(
        TEMPLATE,
        &[
            ("limit_lo", format!("{:.4}", DESIGN_LIMITS[0])),
            ("limit_hi", format!("{:.4}", DESIGN_LIMITS[1])),
            ("segments", segments.to_string()),
            ("terms", terms.to_string()),
            ("max_frequency", format!("{max_frequency}")),
            ("starts", STARTS.to_string()),
            ("criteria_starts", crate::studies::design::study::CRITERIA_STARTS.to_string()),
            ("iterations", s.size.iterations.to_string()),
            ("seed", SEED.to_string()),
            ("goal", format!("{GOAL}")),
            ("longest", format!("{LONGEST_S}")),
            ("mc_seeds", s.size.mc_seeds.to_string()),
            ("grid", s.size.grid.to_string()),
            ("good_fit", format!("{}", crate::studies::design::study::GOOD_FIT_RESIDUAL)),
            ("bound_table", bound_table),
            ("bound_finding", bound_finding),
            ("length_table", length_table),
            ("length_finding", length_finding),
            ("mc_table", mc_table),
            ("mc_finding", mc_finding),
            ("goal_table", goal_table),
            ("goal_finding", goal_finding),
            ("criteria_table", criteria_table),
            ("criteria_finding", criteria_finding),
            ("map_table", map_table(s)),
            ("limits_finding", limits_finding(s)),
        ],
    )
}
