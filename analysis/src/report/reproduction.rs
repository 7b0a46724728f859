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
use crate::studies::reproduction::claims::judge;
use crate::studies::reproduction::scan::{convention_name, ScanPoint};
use crate::studies::reproduction::Reproduction;
use crate::studies::summary::{PAPER_MEAN_PARABOLIC_CONSTANT_S, PAPER_MEAN_PARABOLIC_SINUSOIDAL_S};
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

/// The report as Markdown. Every number in it comes from `study`.
pub fn report(study: &Reproduction) -> Result<String> {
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
            ("claims", claims(study, &preset)),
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

/// The claims table under the preset and, if there is one, the calibration.
fn claims(study: &Reproduction, preset: &Scenario) -> String {
    let under_preset = judge(&study.preset);
    let Some((pair, ev)) = &study.calibrated else {
        let rows: Vec<Vec<String>> = under_preset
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
        return table(
            &["#", "claim", "paper", "ours, `paper` preset", "status", "evidence"],
            &rows,
        );
    };
    let calibrated = judge(ev);
    let pg = RudderPair::of(preset);
    let same = (pg.spacing_m - pair.spacing_m).abs() < 1e-9
        && (pg.angle_deg - pair.angle_deg).abs() < 1e-9
        && pg.centre_body_m == pair.centre_body_m;
    let rows: Vec<Vec<String>> = under_preset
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
    format!(
        "Calibrated geometry: {}.{}\n\n{}",
        pair_text(pair),
        if same {
            " The `paper` preset uses this geometry, so the two columns coincide."
        } else {
            " The `paper` preset differs from it."
        },
        table(
            &[
                "#",
                "claim",
                "paper",
                "ours, `paper` preset",
                "status",
                "ours, calibrated",
                "status",
                "evidence"
            ],
            &rows
        )
    )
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
