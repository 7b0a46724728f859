//! The steering report's push to the deadline against the envelope
//! (`MpcTuning::TO_DEADLINE`, `studies::steering::PushRow`).

use crate::io::markdown::table;
use crate::studies::steering::{envelope_at, SteeringStudy, FLOWS};

/// The pushes to the deadline against the envelope.
pub(super) fn to_deadline(out: &mut String, s: &SteeringStudy, t_cmp: f64) {
    if s.pushes.is_empty() {
        return;
    }
    let tuning = drifter::control::mpc::MpcTuning::TO_DEADLINE;
    let per_minute = (60.0 / tuning.segment_s).round();
    let seeds = s.pushes.iter().filter(|p| p.seed.is_some()).count() / (2 * FLOWS.len());
    out.push_str(&format!(
        "\n**To the deadline.** The same controller planning to the {t_cmp:.0}-s deadline instead of over a receding horizon (`MpcTuning::TO_DEADLINE`: re-planned every {} s over {}-s segments to the deadline, {} PANOC iterations a plan on a {}-s planning step, only the end position and the command changes counted; `Θ` known). Its first plan is the open-loop refinement above at its own segments ({per_minute:.0}/min), computed before the start (PANOC's 1000 iterations, not a re-plan's budget); from then on it re-plans on the loop's filtered state, warm-started from its last plan. So the ratio measures what feedback keeps of that plan (noise-free, and at the default noise: {seeds} seeded run{plural} per direction, seed stream `steering-deadline`), and what its 0.5-s segments give up against the finer refinements. The envelope includes its noise-free run.\n\n",
        tuning.period_s, tuning.segment_s, tuning.max_iterations, tuning.step_s,
        plural = if seeds == 1 { "" } else { "s" }
    ));
    let mut rows = Vec::new();
    let (mut met, mut met_worst, mut beyond, mut short) = (0, 0, 0, Vec::new());
    for (flow, _) in FLOWS {
        let (hi, lo) = envelope_at(s, flow, 0.0, t_cmp);
        for (direction, (edge, _), side) in [(1.0, hi, "largest"), (-1.0, lo, "smallest")] {
            let of =
                |p: &&crate::studies::steering::PushRow| p.flow == flow && p.direction == direction;
            let Some(free) = s.pushes.iter().filter(of).find(|p| p.seed.is_none()) else {
                continue;
            };
            let mut seeded: Vec<f64> = s
                .pushes
                .iter()
                .filter(of)
                .filter(|p| p.seed.is_some())
                .map(|p| direction * p.displacement_m)
                .collect();
            seeded.sort_by(f64::total_cmp);
            let ratio = free.displacement_m / edge;
            met += usize::from(ratio >= 0.9);
            if ratio < 0.9 {
                short.push(format!("{flow} {side}"));
            }
            let seeded_cell = match (seeded.first(), seeded.last()) {
                (Some(&worst), Some(&best)) => {
                    let worst_ratio = worst / (direction * edge);
                    met_worst += usize::from(worst_ratio >= 0.9);
                    beyond += seeded.iter().filter(|v| **v > direction * edge).count();
                    let median = seeded[seeded.len() / 2];
                    vec![
                        format!(
                            "{:+.3} ({:+.3} to {:+.3})",
                            direction * median,
                            direction * worst,
                            direction * best
                        ),
                        format!("{:.0} %", 100.0 * worst_ratio),
                    ]
                }
                _ => vec!["—".into(), "—".into()],
            };
            let mut row = vec![
                flow.to_string(),
                side.to_string(),
                format!("{:+.3}", free.plan_m),
                format!("{:+.3}", free.displacement_m),
                format!("{:+.3}", edge),
                format!("{:.0} %", 100.0 * ratio),
            ];
            row.extend(seeded_cell);
            rows.push(row);
        }
    }
    let header = [
        "flow",
        "direction",
        "first plan, flown open loop (m)",
        "noise-free (m)",
        "envelope (m)",
        "noise-free / envelope",
        "seeded: median (worst to best) (m)",
        "worst seeded / envelope",
    ];
    out.push_str(&table(&header, &rows));
    let pairs = 2 * FLOWS.len();
    let shortfall = if short.is_empty() {
        String::new()
    } else {
        format!(" Short of it noise-free: {}.", short.join(", "))
    };
    let above = if beyond > 0 {
        format!(" {beyond} seeded runs end beyond the envelope: their schedules are feasible ones the noise-free searches did not find, more evidence that the envelope is a lower bound.")
    } else {
        String::new()
    };
    out.push_str(&format!(
        "\nTo the deadline, the MPC reaches 90 % of the envelope in {met} of {pairs} directions noise-free and in {met_worst} of {pairs} in its worst seeded run.{shortfall}{above}\n"
    ));
}
