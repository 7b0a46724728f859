//! `analysis/REPRODUCTION.md` from the reproduction study: the template
//! `templates/reproduction.md` filled with tables and numbers computed here.

use drifter::flow::FlowConfig;
use drifter::model::Convention;
use drifter::scenario::{Case, Scenario};
use drifter::sweep::Summary;

use super::template::fill;
use crate::error::Result;
use crate::io::markdown::table;
use crate::spectra::SpectrogramConfig;
use crate::studies::reproduction::claims::{judge, CLAIMS};
use crate::studies::reproduction::scan::{convention_name, ScanPoint};
use crate::studies::reproduction::search::{
    self, dimensions, CANDIDATE_TOLERANCE_S, FIT_TOLERANCE_S, REPORT_GRID, SEARCH_GRID,
};
use crate::studies::reproduction::search_tables::{pareto_front, SearchRecord, CHECK_STRIDE};
use crate::studies::reproduction::Reproduction;
use crate::studies::summary::{PAPER_MEAN_PARABOLIC_CONSTANT_S, PAPER_MEAN_PARABOLIC_SINUSOIDAL_S};
use crate::study::design::Levels;
use crate::study::RudderPair;

const TEMPLATE: &str = include_str!("templates/reproduction.md");

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

fn pair_text(g: &RudderPair) -> String {
    format!(
        "spacing {:.2} m along {:.0}° in the body frame, midpoint ({:.2}, {:.2}) m",
        g.spacing_m, g.angle_deg, g.centre_body_m[0], g.centre_body_m[1]
    )
}

fn centres_text(s: &Scenario) -> String {
    let c = |k: usize| s.rudders[k].centre_body_m;
    format!("r₁ = ({:.3}, {:.3}) m, r₂ = ({:.3}, {:.3}) m", c(0)[0], c(0)[1], c(1)[0], c(1)[1])
}

/// The report as Markdown. Every number in it comes from `study` and, for section 7 and the
/// held-out column, from the joint search's committed summary `search`.
pub fn report(study: &Reproduction, search: Option<&SearchRecord>) -> Result<String> {
    let preset = Scenario::paper(Case::ParabolicConstant);
    let i = &preset.integrator;
    let sc = SpectrogramConfig::default();
    let half_width = match preset.flow {
        FlowConfig::Parabolic(f) => 0.5 * f.width_m,
        _ => f64::NAN,
    };
    let max_lateral = study.preset.values().map(|e| e.max_lateral_m).fold(0.0, f64::max);
    let count = |c: Convention| {
        let of: Vec<&ScanPoint> = study.scan.iter().filter(|p| p.convention == c).collect();
        (of.iter().filter(|p| p.keeps_parabolic()).count(), of.len())
    };
    let (printed_ok, printed_total) = count(Convention::AsPrinted);
    let (rigid_ok, rigid_total) = count(Convention::RigidBody);
    let printed_best = study
        .scan
        .iter()
        .filter(|p| p.convention == Convention::AsPrinted)
        .map(|p| {
            p.summaries[&Case::ParabolicConstant]
                .converged_fraction()
                .min(p.summaries[&Case::ParabolicSinusoidal].converged_fraction())
        })
        .fold(0.0, f64::max);
    fill(
        TEMPLATE,
        &[
            ("grid", study.grid.beta1.n.to_string()),
            ("centres", centres_text(&preset)),
            ("preset_pair", pair_text(&RudderPair::of(&preset))),
            ("heading", preset.initial.heading_rad.to_string()),
            ("max_lateral", format!("{max_lateral:.3}")),
            ("half_width", half_width.to_string()),
            (
                "integrator",
                format!(
                    "{:?}, rtol {:e}, atol {:e}, samples every {} s",
                    i.method, i.rtol, i.atol, i.output_interval_s
                ),
            ),
            (
                "spectrogram",
                format!(
                    "{} s window (paper), {:?} window, hop {} s, {} Hz, mean removed: {}, FFT {} points",
                    sc.window_s, sc.window, sc.hop_s, sc.sample_rate_hz, sc.remove_mean, sc.fft_len
                ),
            ),
            ("scan_table", scan_table(&study.scan)),
            ("printed_ok", printed_ok.to_string()),
            ("printed_total", printed_total.to_string()),
            ("printed_best", pct(printed_best)),
            ("rigid_ok", rigid_ok.to_string()),
            ("rigid_total", rigid_total.to_string()),
            ("paper_pc", PAPER_MEAN_PARABOLIC_CONSTANT_S.to_string()),
            ("paper_ps", PAPER_MEAN_PARABOLIC_SINUSOIDAL_S.to_string()),
            ("calibration_table", calibration_table(study)),
            ("claims", claims(study, &preset, search)),
            ("held_out_note", held_out_note(search)),
            ("search_section", search_section(study, search)),
            ("closest_claim2", closest_claim2(&study.scan)),
            ("trench_table", trench_table(study)),
            ("version", drifter::VERSION.to_string()),
            ("method", format!("{:?}", i.method)),
            ("rtol", format!("{:e}", i.rtol)),
            ("atol", format!("{:e}", i.atol)),
            ("interval", i.output_interval_s.to_string()),
        ],
    )
}

fn scan_table(scan: &[ScanPoint]) -> String {
    let fm = |s: &Summary| s.mean_s.map_or("–".to_string(), |m| format!("{m:.2}"));
    let ff = |s: &Summary| format!("{:.3}", s.converged_fraction());
    let rows: Vec<Vec<String>> = scan
        .iter()
        .map(|p| {
            let mut r = vec![
                convention_name(p.convention).to_string(),
                p.placement.clone(),
                format!("{:.1}", p.pair.spacing_m),
            ];
            for s in p.summaries.values() {
                r.extend([fm(s), ff(s)]);
            }
            r
        })
        .collect();
    table(
        &[
            "convention",
            "placement",
            "spacing (m)",
            "PC mean (s)",
            "PC conv.",
            "PS mean (s)",
            "PS conv.",
            "UC mean (s)",
            "UC conv.",
            "US mean (s)",
            "US conv.",
        ],
        &rows,
    )
}

fn calibration_table(study: &Reproduction) -> String {
    let rows: Vec<Vec<String>> = study
        .calibration
        .iter()
        .map(|(c, cal)| match cal {
            Some(cal) => vec![
                convention_name(*c).to_string(),
                pair_text(&cal.pair),
                format!("{:.3} (paper {PAPER_MEAN_PARABOLIC_CONSTANT_S})", cal.means_s.0),
                format!("{:.3} (paper {PAPER_MEAN_PARABOLIC_SINUSOIDAL_S})", cal.means_s.1),
                format!("{:.3}", cal.rms_residual_s),
                cal.evaluated.to_string(),
            ],
            None => vec![
                convention_name(*c).to_string(),
                "no geometry keeps every parabolic point converging".into(),
                "–".into(),
                "–".into(),
                "–".into(),
                "–".into(),
            ],
        })
        .collect();
    table(
        &[
            "convention",
            "geometry",
            "parabolic-constant mean (s)",
            "parabolic-sinusoidal mean (s)",
            "residual (s)",
            "geometries evaluated",
        ],
        &rows,
    )
}

/// The held-out column's entry for claim `i` (report order).
fn held_out_cell(search: &SearchRecord, i: usize) -> String {
    let w = search.within().count();
    let n = search.satisfying(i);
    if CLAIMS[i].number == 4 {
        format!("{n} of {w} (follows from the fit)")
    } else {
        format!("{n} of {w}")
    }
}

/// Adds the held-out column to a claims table's header and rows.
fn with_held_out(
    header: &mut Vec<&'static str>,
    rows: &mut [Vec<String>],
    search: Option<&SearchRecord>,
) {
    if let Some(sr) = search {
        header.insert(header.len() - 1, "held-out configurations satisfying it");
        for (i, r) in rows.iter_mut().enumerate() {
            let at = r.len() - 1;
            r.insert(at, held_out_cell(sr, i));
        }
    }
}

/// The claims table under the preset and, if there is one, the calibration.
fn claims(study: &Reproduction, preset: &Scenario, search: Option<&SearchRecord>) -> String {
    let under_preset = judge(&study.preset);
    let Some((pair, ev)) = &study.calibrated else {
        let mut rows: Vec<Vec<String>> = under_preset
            .iter()
            .map(|v| {
                vec![
                    v.claim.number.to_string(),
                    v.claim.claim.into(),
                    (v.claim.paper)(),
                    v.finding.ours.clone(),
                    v.finding.status.label().into(),
                    v.claim.evidence.into(),
                ]
            })
            .collect();
        let mut header = vec!["#", "claim", "paper", "ours, `paper` preset", "status", "evidence"];
        with_held_out(&mut header, &mut rows, search);
        return table(&header, &rows);
    };
    let calibrated = judge(ev);
    let pg = RudderPair::of(preset);
    let same = (pg.spacing_m - pair.spacing_m).abs() < 1e-9
        && (pg.angle_deg - pair.angle_deg).abs() < 1e-9
        && pg.centre_body_m == pair.centre_body_m;
    let mut rows: Vec<Vec<String>> = under_preset
        .iter()
        .zip(&calibrated)
        .map(|(a, b)| {
            vec![
                a.claim.number.to_string(),
                a.claim.claim.into(),
                (a.claim.paper)(),
                a.finding.ours.clone(),
                a.finding.status.label().into(),
                b.finding.ours.clone(),
                b.finding.status.label().into(),
                a.claim.evidence.into(),
            ]
        })
        .collect();
    let mut header = vec![
        "#",
        "claim",
        "paper",
        "ours, `paper` preset",
        "status",
        "ours, calibrated",
        "status",
        "evidence",
    ];
    with_held_out(&mut header, &mut rows, search);
    format!(
        "Calibrated geometry: {}.{}\n\n{}",
        pair_text(pair),
        if same {
            " The `paper` preset uses this geometry, so the two columns coincide."
        } else {
            " The `paper` preset differs from it."
        },
        table(&header, &rows)
    )
}

/// What the held-out column counts.
fn held_out_note(search: Option<&SearchRecord>) -> String {
    match search {
        Some(sr) => format!(
            "The column \"held-out configurations satisfying it\" counts, among the {} configurations of the joint search (section 7) whose two parabolic-flow means both lie within {FIT_TOLERANCE_S} s of the paper's, those under which the claim is reproduced by its rule, judged on {REPORT_GRID} × {REPORT_GRID} maps as in this table. Only the two means were fitted; claim 4, their difference, is not independent of the fit.\n\n",
            sr.within().count()
        ),
        None => String::new(),
    }
}

fn fmt_s(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3}")
    } else {
        "–".into()
    }
}

/// A residual, s: like [`fmt_s`], but one below a millisecond in scientific notation (a refined
/// fit's residual would otherwise print as 0.000).
fn fmt_residual(x: f64) -> String {
    if x.is_finite() && x.abs() < 5e-4 && x != 0.0 {
        format!("{x:.1e}")
    } else {
        fmt_s(x)
    }
}

/// The search space as a table.
fn space_table() -> String {
    let rows: Vec<Vec<String>> = dimensions()
        .iter()
        .zip(search::preset_values())
        .map(|(d, p)| {
            let range = match &d.levels {
                Levels::Range { lo, hi, .. } => format!("{lo} to {hi}"),
                Levels::Choice(v) => v
                    .iter()
                    .map(|x| x.as_str().unwrap_or_default().to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
            };
            let p = match p {
                toml::Value::String(t) => t,
                other => other.to_string(),
            };
            vec![format!("`{}`", d.field.text()), range, p]
        })
        .collect();
    table(&["field", "range or levels", "`paper` preset"], &rows)
}

/// The numbers of the claims whose status label is "reproduced".
fn reproduced_list(statuses: &[String]) -> String {
    let v: Vec<String> = CLAIMS
        .iter()
        .zip(statuses)
        .filter(|(_, s)| *s == "reproduced")
        .map(|(c, _)| c.number.to_string())
        .collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

/// Section 7: the joint search's summary.
/// Section 7's Pareto front of the candidates (residual against claim 2) and the sensitivity of
/// claim 2 to each choice.
fn pareto_and_sensitivity(sr: &SearchRecord) -> String {
    let mut out = String::new();
    let names: Vec<String> = dimensions().iter().map(|d| d.field.text()).collect();
    let col = |n: &str| names.iter().position(|x| x == n).expect("a dimension");
    // Pareto front.
    let candidates: Vec<_> = sr.candidates().collect();
    let pts: Vec<(f64, f64)> = candidates.iter().map(|h| (h.residual_s, h.claim2_ratio)).collect();
    let front = pareto_front(&pts);
    let frows: Vec<Vec<String>> = front
        .iter()
        .map(|&i| {
            let h = candidates[i];
            vec![
                h.origin.clone(),
                fmt_residual(h.residual_s),
                format!("{:.2}", h.claim2_ratio),
                h.values[col("convention")].clone(),
                h.values[col("input.angle_reference")].clone(),
                h.values[col("estimator.norm")].clone(),
            ]
        })
        .collect();
    out.push_str(&format!(
        "**Pareto front** of the residual against claim 2's ratio among the {} candidates (`figures/repro-search-pareto.svg`):\n\n",
        candidates.len()
    ));
    out.push_str(&table(
        &["configuration", "residual (s)", "claim-2 ratio", "J", "angle reference", "norm"],
        &frows,
    ));
    // Sensitivity.
    let mut spans: Vec<(String, f64, f64, String, String, f64)> = Vec::new();
    for n in &names {
        let rows: Vec<&(String, String, f64, f64, f64)> =
            sr.sensitivity.iter().filter(|r| &r.0 == n && r.3.is_finite()).collect();
        if let (Some(lo), Some(hi)) = (
            rows.iter().min_by(|a, b| a.3.total_cmp(&b.3)),
            rows.iter().max_by(|a, b| a.3.total_cmp(&b.3)),
        ) {
            spans.push((n.clone(), lo.3, hi.3, lo.1.clone(), hi.1.clone(), lo.4));
        }
    }
    spans.sort_by(|a, b| (b.2 - b.1).total_cmp(&(a.2 - a.1)));
    let srows: Vec<Vec<String>> = spans
        .iter()
        .map(|(n, lo, hi, at_lo, at_hi, residual)| {
            vec![
                format!("`{n}`"),
                format!("{lo:.2} (at {at_lo})"),
                format!("{hi:.2} (at {at_hi})"),
                format!("{:.2}", hi - lo),
                fmt_residual(*residual),
            ]
        })
        .collect();
    out.push_str(&format!(
        "\n**Which single choice moves claim 2 most.** From the best refined configuration, one choice at a time over its range ({} values) or its levels, the others held (`figures/repro-search-sensitivity.svg`; {REPORT_GRID} × {REPORT_GRID} maps of the two uniform-flow cases):\n\n",
        search::SENSITIVITY_STEPS
    ));
    out.push_str(&table(
        &[
            "choice",
            "smallest ratio",
            "largest ratio",
            "span",
            "residual at the smallest ratio (s)",
        ],
        &srows,
    ));
    if let Some((n, ..)) = spans.first() {
        out.push_str(&format!("\nClaim 2 moves most with `{n}`.\n\n"));
    }
    out
}

/// Section 7's refinement: Nelder–Mead from the best configurations and from the preset.
/// `today` is the calibration's residual under the preset, s.
fn refinement(sr: &SearchRecord, names: &[String], today: f64) -> String {
    let mut out = String::new();
    // Refinement.
    out.push_str(&format!(
        "**Refinement.** Nelder–Mead over the six continuous choices, the discrete ones held, from the {} best configurations and from the `paper` preset, minimising the residual on 101 × 101 maps (the report's grid):\n\n",
        sr.refined.len().saturating_sub(1)
    ));
    let rrows: Vec<Vec<String>> = sr
        .refined
        .iter()
        .map(|r| {
            vec![
                r.origin.clone(),
                fmt_residual(r.start_residual_s),
                r.values.join(", "),
                fmt_s(r.means_s[0]),
                fmt_s(r.means_s[1]),
                fmt_residual(r.residual_s),
                r.evaluations.to_string(),
                format!("{:.2}", r.claim2_ratio),
                reproduced_list(&r.statuses),
            ]
        })
        .collect();
    out.push_str(&table(
        &[
            "start",
            "start residual (s)",
            &format!("best point ({})", names.join(", ")),
            "PC mean (s)",
            "PS mean (s)",
            "residual (s)",
            "evaluations",
            "claim-2 ratio",
            "claims reproduced there",
        ],
        &rrows,
    ));
    let best = sr
        .refined
        .iter()
        .filter(|r| r.residual_s.is_finite())
        .min_by(|a, b| a.residual_s.total_cmp(&b.residual_s));
    if let Some(b) = best {
        out.push_str(&format!(
            "\nBest fit: residual {} s on 101 × 101 (from {}), against {} s for today's preset in section 3{}.\n\n",
            fmt_residual(b.residual_s),
            b.origin,
            fmt_residual(today),
            if b.residual_s <= today { "; the search fits at least as well" } else { "; the search does not fit as well" }
        ));
    }
    out
}

fn search_section(study: &Reproduction, search: Option<&SearchRecord>) -> String {
    let Some(sr) = search else {
        return String::new();
    };
    let preset_row = sr.held_out.iter().find(|h| h.origin == search::Origin::Preset.label());
    let within: Vec<_> = sr.within().collect();
    let w = within.len();
    let names: Vec<String> = dimensions().iter().map(|d| d.field.text()).collect();
    let today = study.calibration[0].1.as_ref().map_or(f64::NAN, |c| c.rms_residual_s);
    let mut out = String::from("## 7. Joint search over every undisclosed choice\n\n");
    out.push_str(&format!(
        "`make repro-search` runs the study file `analysis/studies/repro-search.toml` through the study engine: {} configurations, the points of a Sobol design (Joe–Kuo direction numbers) over every choice of section 1 at once, each on the two parabolic-flow cases on a {SEARCH_GRID} × {SEARCH_GRID} grid (on that grid the preset's two means lie 0.036 s and 0.029 s from their 101-point values). Only the two reported means are fitted. The full table is not committed; the rows of every {CHECK_STRIDE}th configuration are (`results/repro-search/check-rows.csv`), and CI re-runs those configurations and compares their rows byte for byte (`make repro-search-check`).\n\n",
        sr.members
    ));
    out.push_str(&space_table());
    out.push_str(&format!(
        "\n{} of the {} configurations keep every parabolic-flow estimate converging (claim 3). The {} whose two means lie within {CANDIDATE_TOLERANCE_S} s of the paper's on the search's maps were measured again on all four cases on {REPORT_GRID} × {REPORT_GRID} maps and judged on every claim there (`results/repro-search/held-out.csv`); {w} of them have both means within {FIT_TOLERANCE_S} s of the paper's: the fitting set.\n\n",
        sr.feasible,
        sr.members,
        sr.candidates().count()
    ));
    out.push_str(&refinement(sr, &names, today));
    // Held-out claims.
    let nine: Vec<usize> = vec![1, 2, 3, 5, 6, 7, 8, 9, 10];
    let eleven: Vec<usize> = vec![1, 2, 3, 5, 6, 7, 8, 9, 10, 11, 12];
    let ratios: Vec<f64> =
        within.iter().map(|h| h.claim2_ratio).filter(|r| r.is_finite()).collect();
    let min_ratio = ratios.iter().copied().fold(f64::INFINITY, f64::min);
    out.push_str(&format!(
        "**Held-out claims.** Section 4's last column counts each claim among the {w} configurations within {FIT_TOLERANCE_S} s. The nine claims of the first round other than the fitted margin (claims 1–3, 5–10) all hold in {} of them; all eleven held-out claims (1–3, 5–12) in {}. Claim 2's ratio over the {w}: smallest {}, {} of them at or below the rule's 0.7.\n\n",
        sr.satisfying_all(&nine),
        sr.satisfying_all(&eleven),
        if min_ratio.is_finite() { format!("{min_ratio:.2}") } else { "–".into() },
        ratios.iter().filter(|&&r| r <= 0.7).count()
    ));
    out.push_str(&pareto_and_sensitivity(sr));
    // Proposal.
    let preset_residual = preset_row.map_or(f64::NAN, |p| p.residual_s);
    let all_hold = |st: &[String]| st.iter().all(|s| s == "reproduced");
    let candidate = within
        .iter()
        .filter(|h| all_hold(&h.statuses))
        .map(|h| (h.origin.clone(), h.residual_s, h.values.clone()))
        .chain(
            sr.refined
                .iter()
                .filter(|r| all_hold(&r.statuses))
                .map(|r| (format!("refined from {}", r.origin), r.residual_s, r.values.clone())),
        )
        .filter(|h| h.1 <= preset_residual)
        .min_by(|a, b| a.1.total_cmp(&b.1));
    out.push_str(&match candidate {
        Some((origin, residual, values)) => format!(
            "**Proposed preset.** {} reproduces every claim and fits the means at least as well as the preset (residual {} s against {} s on {REPORT_GRID} × {REPORT_GRID}): {}. The `paper` preset is not switched by this report; switching it changes every committed map.\n\n",
            origin,
            fmt_residual(residual),
            fmt_residual(preset_residual),
            names.iter().zip(&values).map(|(n, v)| format!("{n} = {v}")).collect::<Vec<_>>().join(", ")
        ),
        None => format!(
            "**No preset is proposed.** No configuration within {FIT_TOLERANCE_S} s of both means, and no refined one, reproduces every claim while fitting at least as well as the preset (residual {} s on {REPORT_GRID} × {REPORT_GRID}); the `paper` preset stays.\n\n",
            fmt_residual(preset_residual)
        ),
    });
    out
}

/// The closest the scan comes to claim 2 among pairs that keep claim 3.
fn closest_claim2(scan: &[ScanPoint]) -> String {
    let uniform = |p: &ScanPoint| {
        (
            p.summaries[&Case::UniformConstant].converged_fraction(),
            p.summaries[&Case::UniformSinusoidal].converged_fraction(),
        )
    };
    let ratio = |p: &ScanPoint| uniform(p).1 / uniform(p).0;
    let Some(best) =
        scan.iter().filter(|p| p.keeps_parabolic()).min_by(|a, b| ratio(a).total_cmp(&ratio(b)))
    else {
        return String::new();
    };
    format!(
        "Closest to claim 2 in the scan of section 2, among geometries under which no parabolic-flow estimate fails: {} J, {}, spacing {:.1} m, where the sinusoid changes the uniform-flow converged fraction from {} to {} (ratio {:.2}; the rule asks for at most 0.7).\n\n",
        convention_name(best.convention),
        best.placement,
        best.pair.spacing_m,
        pct(uniform(best).0),
        pct(uniform(best).1),
        ratio(best)
    )
}

fn trench_table(study: &Reproduction) -> String {
    let rows: Vec<Vec<String>> = study
        .preset
        .iter()
        .map(|(case, e)| {
            let d = e.trench_direction;
            vec![
                case.name().to_string(),
                format!("({:.3}, {:.3})", d.x, d.y),
                format!("{:.1}", d.y.atan2(d.x).to_degrees()),
                format!("{:.3}", e.trench_rank_correlation),
                format!("{:.3}", e.trench_speed_ratio),
            ]
        })
        .collect();
    table(
        &[
            "case",
            "trench direction (β1, β2)",
            "angle (°)",
            "Spearman ρ(distance, time)",
            "median time near / elsewhere",
        ],
        &rows,
    )
}
