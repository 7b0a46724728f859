//! The paper's twelve checked claims as data: each a sentence in our words, what the paper
//! reports, the evidence it cites, and a fixed rule over the measured [`Evidence`].

use drifter::scenario::Case::{
    ParabolicConstant as PC, ParabolicSinusoidal as PS, UniformConstant as UC,
    UniformSinusoidal as US,
};

use super::evidence::{CaseEvidence, Evidence};
use crate::studies::summary::{
    PAPER_MEAN_PARABOLIC_CONSTANT_S, PAPER_MEAN_PARABOLIC_SINUSOIDAL_S, PAPER_SINUSOID_SPEEDUP_S,
};

/// A claim's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Holds.
    Reproduced,
    /// Holds in part or only weakly.
    Partly,
    /// Does not hold.
    NotReproduced,
}

impl Status {
    /// Table text.
    pub fn label(self) -> &'static str {
        match self {
            Status::Reproduced => "reproduced",
            Status::Partly => "partly",
            Status::NotReproduced => "not reproduced",
        }
    }

    /// Reproduced if `full`, else partly if `part`, else not reproduced.
    fn of(full: bool, part: bool) -> Status {
        if full {
            Status::Reproduced
        } else if part {
            Status::Partly
        } else {
            Status::NotReproduced
        }
    }
}

/// What a rule finds: our measurement in words, and the verdict.
pub struct Finding {
    /// What we measure.
    pub ours: String,
    /// Verdict.
    pub status: Status,
}

/// One claim of the paper and the rule that judges it.
pub struct Claim {
    /// Number in the study's list.
    pub number: usize,
    /// The claim, in our words.
    pub claim: &'static str,
    /// What the paper reports.
    pub paper: fn() -> String,
    /// Where to look, and the rule in words.
    pub evidence: &'static str,
    /// The rule.
    pub rule: fn(&Evidence) -> Finding,
}

/// A judged claim.
pub struct Verdict {
    /// The claim.
    pub claim: &'static Claim,
    /// What the rule found.
    pub finding: Finding,
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

fn frac(ev: &Evidence, c: drifter::scenario::Case) -> f64 {
    ev[&c].summary.converged_fraction()
}

fn mean(ev: &Evidence, c: drifter::scenario::Case) -> f64 {
    ev[&c].summary.mean_s.unwrap_or(f64::NAN)
}

/// Every case's value of `f`, two decimals, in case order.
fn list(ev: &Evidence, digits: usize, f: fn(&CaseEvidence) -> f64) -> String {
    ev.values().map(|e| format!("{:.digits$}", f(e))).collect::<Vec<_>>().join(", ")
}

fn all(ev: &Evidence, f: impl Fn(&CaseEvidence) -> bool) -> bool {
    ev.values().all(f)
}

/// The twelve claims, in the report's order.
pub static CLAIMS: [Claim; 12] = [
    Claim {
        number: 1,
        claim: "under uniform flow many initial estimates do not converge within 30 s",
        paper: || "many fail (Figs 5, 6)".into(),
        evidence: "figures/fig5-*, fig6-*; rule: ≥ 20 % fail in both",
        rule: |ev| {
            let (fc, fs) = (1.0 - frac(ev, UC), 1.0 - frac(ev, US));
            Finding {
                ours: format!("not converged: {} (constant), {} (sinusoidal)", pct(fc), pct(fs)),
                status: Status::of(fc >= 0.2 && fs >= 0.2, fc > 0.0 || fs > 0.0),
            }
        },
    },
    Claim {
        number: 2,
        claim: "under uniform flow the sinusoid shrinks the converging region markedly",
        paper: || "dramatically reduced (Fig 6 against Fig 5)".into(),
        evidence: "figures/fig5-*, fig6-*; rule: sinusoidal ≤ 0.7 × constant",
        rule: |ev| {
            let shrink = frac(ev, US) / frac(ev, UC);
            Finding {
                ours: format!("converged fraction {} → {}", pct(frac(ev, UC)), pct(frac(ev, US))),
                status: Status::of(shrink <= 0.7, shrink < 1.0),
            }
        },
    },
    Claim {
        number: 3,
        claim: "under parabolic flow no initial estimate fails",
        paper: || "none fails".into(),
        evidence: "results/summary.csv; figures/fig3-*, fig4-*",
        rule: |ev| {
            let (a, b) = (&ev[&PC].summary, &ev[&PS].summary);
            let failed = (a.points - a.converged) + (b.points - b.converged);
            Finding {
                ours: format!("{failed} of {} points fail", a.points + b.points),
                status: Status::of(failed == 0, false),
            }
        },
    },
    Claim {
        number: 4,
        claim: "the sinusoid speeds up parabolic convergence on average by the margin the paper states",
        paper: || {
            format!("{PAPER_SINUSOID_SPEEDUP_S:.2} s (paper: {PAPER_MEAN_PARABOLIC_CONSTANT_S} − {PAPER_MEAN_PARABOLIC_SINUSOIDAL_S})")
        },
        evidence: "results/summary.csv; rule: within 0.25 s of the paper's value, partly if faster at all",
        rule: |ev| {
            let speedup = mean(ev, PC) - mean(ev, PS);
            Finding {
                ours: format!("{speedup:.2} s ({:.2} − {:.2})", mean(ev, PC), mean(ev, PS)),
                status: Status::of((speedup - PAPER_SINUSOID_SPEEDUP_S).abs() <= 0.25, speedup > 0.0),
            }
        },
    },
    Claim {
        number: 5,
        claim: "each map has a trench through Θ* where convergence is much faster",
        paper: || "a clear trench in every case".into(),
        evidence: "figures/repro-trench-*; rule: ratio ≤ 0.5 in every case",
        rule: |ev| Finding {
            ours: format!(
                "median time near the predicted trench / elsewhere: {}",
                list(ev, 2, |e| e.trench_speed_ratio)
            ),
            status: Status::of(
                all(ev, |e| e.trench_speed_ratio <= 0.5),
                ev.values().any(|e| e.trench_speed_ratio <= 0.5),
            ),
        },
    },
    Claim {
        number: 6,
        claim: "convergence time depends mostly on the distance from that trench",
        paper: || "mostly on the distance".into(),
        evidence: "figures/repro-trench-*; rule: ρ ≥ 0.8 in every case, partly if ≥ 0.5",
        rule: |ev| Finding {
            ours: format!("Spearman ρ(distance, time): {}", list(ev, 2, |e| e.trench_rank_correlation)),
            status: Status::of(
                all(ev, |e| e.trench_rank_correlation >= 0.8),
                all(ev, |e| e.trench_rank_correlation >= 0.5),
            ),
        },
    },
    Claim {
        number: 7,
        claim: "parabolic-constant has very slow regions in the corners farthest from the trench",
        paper: || "extremely slow corners (Fig 3)".into(),
        evidence: "figures/fig3-parabolic-constant.svg; rule: ≥ 95th percentile",
        rule: |ev| {
            let corner = ev[&PC].far_corner_percentile;
            Finding {
                ours: match corner {
                    Some(p) => format!("farthest corner is slower than {p:.1} % of converged points"),
                    None => "farthest corner does not converge".into(),
                },
                status: match corner {
                    Some(p) => Status::of(p >= 95.0, p >= 75.0),
                    None => Status::Reproduced,
                },
            }
        },
    },
    Claim {
        number: 8,
        claim: "the regressor spectrum is rich early and fades by about t = 10 s",
        paper: || "fades by about 10 s (Fig 7)".into(),
        evidence: "figures/fig7-spectra-phi22.svg; rule: ratio ≤ 0.1 in every case",
        rule: |ev| Finding {
            ours: format!(
                "Φ22 energy in windows centred ≥ 15 s / ≤ 10 s: {}",
                list(ev, 3, |e| e.late_to_early_energy)
            ),
            status: Status::of(
                all(ev, |e| e.late_to_early_energy <= 0.1),
                all(ev, |e| e.late_to_early_energy < 1.0),
            ),
        },
    },
    Claim {
        number: 9,
        claim: "spectral peaks are higher under parabolic flow; the sinusoid sharpens them under parabolic flow and makes them decay faster under uniform flow",
        paper: || "all three (Fig 7)".into(),
        evidence: "figures/fig7-spectra-phi22.svg; rule: all three comparisons hold",
        rule: |ev| {
            let p = |c| ev[&c].peak_phi22;
            let higher = p(PC) > p(UC) && p(PS) > p(US);
            let sharper = p(PS) > p(PC);
            let faster_decay = match (ev[&US].decay_time_s, ev[&UC].decay_time_s) {
                (Some(a), Some(b)) => a < b,
                _ => false,
            };
            let held = [higher, sharper, faster_decay].iter().filter(|x| **x).count();
            let fmt_t = |t: Option<f64>| t.map_or("–".into(), |t| format!("{t:.1} s"));
            Finding {
                ours: format!(
                    "peak amplitude of Φ22: PC {:.4}, PS {:.4}, UC {:.4}, US {:.4} m²/s²; energy below 10 % of its peak from: UC {}, US {}",
                    p(PC), p(PS), p(UC), p(US), fmt_t(ev[&UC].decay_time_s), fmt_t(ev[&US].decay_time_s)
                ),
                status: Status::of(held == 3, held > 0),
            }
        },
    },
    Claim {
        number: 10,
        claim: "the longitudinal entries Φ12, Φ22 are much larger than Φ11, Φ21",
        paper: || "much larger (Section 4.3)".into(),
        evidence: "figures/fig7-spectra-all.svg; rule: ratio ≥ 3 in every case",
        rule: |ev| Finding {
            ours: format!(
                "smallest longitudinal RMS / largest lateral RMS: {}",
                list(ev, 1, |e| e.longitudinal_to_lateral)
            ),
            status: Status::of(
                all(ev, |e| e.longitudinal_to_lateral >= 3.0),
                all(ev, |e| e.longitudinal_to_lateral > 1.0),
            ),
        },
    },
    Claim {
        number: 11,
        claim: "every case's regressor spectrum has a similar banded structure",
        paper: || "similarly banded (Fig 7)".into(),
        evidence: "figures/fig7-spectra-phi22-db.svg; rule: ≥ 2 bands within 20 dB of the early spectrum's peak in every case, partly in some",
        rule: |ev| Finding {
            ours: format!(
                "bands of the early Φ22 spectrum (local maxima within 20 dB of its peak): {}",
                list(ev, 0, |e| e.bands_phi22 as f64)
            ),
            status: Status::of(
                all(ev, |e| e.bands_phi22 >= 2),
                ev.values().any(|e| e.bands_phi22 >= 2),
            ),
        },
    },
    Claim {
        number: 12,
        claim: "under parabolic flow the sinusoid sharpens the spectral peaks",
        paper: || "sharper peaks (Fig 7)".into(),
        evidence: "figures/fig7-spectra-phi22-db.svg; rule: main peak of the early spectrum narrower (−3 dB width) under eq (28) than eq (26), partly if as wide but higher over the median",
        rule: |ev| {
            let (pc, ps) = (&ev[&PC], &ev[&PS]);
            let narrower = ps.peak_width_hz < pc.peak_width_hz;
            let same = ps.peak_width_hz == pc.peak_width_hz;
            let prominent = ps.peak_to_median > pc.peak_to_median;
            Finding {
                ours: format!(
                    "−3 dB width of the early Φ22 peak: PC {:.2} Hz, PS {:.2} Hz; peak over median: PC {:.1}, PS {:.1}",
                    pc.peak_width_hz, ps.peak_width_hz, pc.peak_to_median, ps.peak_to_median
                ),
                status: Status::of(narrower, same && prominent),
            }
        },
    },
];

/// Every claim judged on `ev`.
pub fn judge(ev: &Evidence) -> Vec<Verdict> {
    CLAIMS.iter().map(|claim| Verdict { claim, finding: (claim.rule)(ev) }).collect()
}
