//! The steering study's first part: the reachable set across the stream, by feedback at every
//! cadence and with more effort per plan, by the open-loop search from random starts, and by
//! the open-loop refinement of the best feedback run (see the study's module documentation).

use drifter::control::mpc::MpcTuning;
use drifter::control::reachable::{by_feedback, extreme, resample, Family, Reach};
use drifter::scenario::{Case, Scenario};
use rayon::prelude::*;

use super::{servo, Size, SteeringStudy, FLOWS, SAMPLE_S, STARTS_M};
use crate::error::{Error, Result};

/// One feedback-envelope run.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvelopeRun {
    pub flow: &'static str,
    pub x0_m: f64,
    pub direction: f64,
    pub cadence_s: f64,
    /// PANOC iterations per re-plan.
    pub iterations: usize,
    /// `x(t) − x₀` at every whole second from 0.
    pub displacement_m: Vec<f64>,
    /// The speed through the water at every whole second, m/s.
    pub relative_speed_m_s: Vec<f64>,
    /// The commands in force over each sample interval (0.1 s), rad.
    pub commands: Vec<[f64; 2]>,
}

/// One level of the open-loop refinement of the best feedback run.
#[derive(Debug, Clone, PartialEq)]
pub struct RefinedRow {
    pub flow: &'static str,
    pub direction: f64,
    /// Segments a minute of the family.
    pub per_minute: usize,
    /// `x(T) − x₀` of its best schedule on the planning model and on the loop's integration, m.
    pub model_m: f64,
    pub truth_m: f64,
    /// Whether PANOC met its tolerance within its budget.
    pub converged: bool,
    /// The best schedule's commands at each planning step.
    pub commands: Vec<[f64; 2]>,
}

/// One open-loop search.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenLoopRow {
    pub flow: &'static str,
    pub direction: f64,
    pub model_m: f64,
    pub truth_m: f64,
    pub per_start_m: Vec<f64>,
    pub converged: usize,
}

/// The feedback envelope, the open-loop search and the refinement of a study of `size`, the
/// controller tuned by `mpc`; `tick` as each job finishes.
pub(super) fn search(
    size: &Size,
    mpc: MpcTuning,
    tick: &(dyn Fn() + Sync),
) -> Result<(Vec<EnvelopeRun>, Vec<OpenLoopRow>, Vec<RefinedRow>)> {
    let longest = size.horizons_s.iter().copied().fold(0.0, f64::max);
    // The feedback envelope.
    let mut jobs = Vec::new();
    for (flow, case) in FLOWS {
        for x0 in STARTS_M {
            for direction in [1.0, -1.0] {
                for &cadence in &size.cadences_s {
                    jobs.push((flow, case, x0, direction, cadence, mpc.max_iterations, longest));
                }
            }
        }
        for direction in [1.0, -1.0] {
            for &cadence in &size.effort_cadences_s {
                let (its, t) = (size.effort_iterations, size.open_loop_horizon_s);
                jobs.push((flow, case, 0.0, direction, cadence, its, t));
            }
        }
    }
    let envelope = jobs
        .par_iter()
        .map(|&(flow, case, x0, direction, cadence, iterations, horizon_s)| {
            let s = Scenario::paper(case);
            let tuning = MpcTuning {
                period_s: cadence,
                segment_s: cadence,
                segments: ((10.0 / cadence).round() as usize).max(2),
                max_iterations: iterations,
                ..mpc
            };
            let reach = Reach { horizon_s, x0_m: x0, direction };
            let f = by_feedback(&s, servo(&s), reach, tuning)
                .map_err(|e| Error::invalid(format!("envelope, {flow} flow from {x0} m: {e}")))?;
            tick();
            // Every tenth sample is a whole second.
            let per_second = (1.0 / SAMPLE_S).round() as usize;
            let second = |v: &[f64]| v.iter().step_by(per_second).copied().collect();
            Ok(EnvelopeRun {
                flow,
                x0_m: x0,
                direction,
                cadence_s: cadence,
                iterations,
                displacement_m: second(&f.trajectory_m),
                relative_speed_m_s: second(&f.relative_speed_m_s),
                commands: f.commands,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    // The open-loop search, from the centreline, at one horizon (each search is parallel
    // inside).
    let mut open_loop = Vec::new();
    for (flow, case) in FLOWS {
        for direction in [1.0, -1.0] {
            let s = Scenario::paper(case);
            let reach = Reach { horizon_s: size.open_loop_horizon_s, x0_m: 0.0, direction };
            let e = extreme(
                &s,
                servo(&s),
                Family::PiecewiseConstant { per_minute: 12 },
                reach,
                size.open_loop,
                None,
            )
            .map_err(|e| Error::invalid(format!("open-loop search, {flow} flow: {e}")))?;
            open_loop.push(OpenLoopRow {
                flow,
                direction,
                model_m: e.displacement_m,
                truth_m: e.truth_m,
                per_start_m: e.per_start_m,
                converged: e.converged,
            });
            tick();
        }
    }
    // The open-loop refinement of the best feedback run from the centreline, each flow and
    // direction in parallel, each level from the last one's schedule.
    let t_ref = size.open_loop_horizon_s;
    let refinements: Vec<(&'static str, Case, f64)> =
        FLOWS.iter().flat_map(|&(flow, case)| [1.0, -1.0].map(|d| (flow, case, d))).collect();
    let refined = refinements
        .par_iter()
        .map(|&(flow, case, direction)| {
            let s = Scenario::paper(case);
            let k = (t_ref / SAMPLE_S).round() as usize;
            let best = envelope
                .iter()
                .filter(|e| e.flow == flow && e.x0_m == 0.0 && e.direction == direction)
                .max_by(|a, b| {
                    let v = |e: &EnvelopeRun| direction * e.displacement_m[t_ref.round() as usize];
                    v(a).total_cmp(&v(b))
                })
                .ok_or_else(|| {
                    Error::invalid(format!("no feedback run to refine ({flow} flow)"))
                })?;
            let mut warm = resample(
                &best.commands[..k.min(best.commands.len())],
                SAMPLE_S,
                size.refine.step_s,
                t_ref,
            );
            let reach = Reach { horizon_s: t_ref, x0_m: 0.0, direction };
            let mut rows = Vec::new();
            for &per_minute in &size.refine_per_minute {
                let family = Family::PiecewiseConstant { per_minute };
                let e = extreme(&s, servo(&s), family, reach, size.refine, Some(&warm))
                    .map_err(|e| Error::invalid(format!("refinement, {flow} flow: {e}")))?;
                tick();
                warm = e.commands.clone();
                rows.push(RefinedRow {
                    flow,
                    direction,
                    per_minute,
                    model_m: e.displacement_m,
                    truth_m: e.truth_m,
                    converged: e.converged > 0,
                    commands: e.commands,
                });
            }
            Ok(rows)
        })
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .collect();
    Ok((envelope, open_loop, refined))
}

/// The envelope: the best displacement in each direction, per flow, start and horizon `T`, over
/// the feedback runs at every cadence and, from the centreline at [`Size::open_loop_horizon_s`],
/// the open-loop refinements (on the loop's integration) and the noise-free push to that
/// deadline: `(largest, smallest)`, each with what found it (`0.5 s`, a cadence; `open loop
/// 240/min`; `MPC to the deadline`).
pub fn envelope_at(
    study: &SteeringStudy,
    flow: &str,
    x0: f64,
    t: f64,
) -> ((f64, String), (f64, String)) {
    envelope_with(study, flow, x0, t, x0 == 0.0 && t == study.size.open_loop_horizon_s)
}

/// [`envelope_at`] over the feedback runs alone: the same kind of search at every `T`, for
/// comparing one `T` with another.
pub fn feedback_envelope_at(
    study: &SteeringStudy,
    flow: &str,
    x0: f64,
    t: f64,
) -> ((f64, String), (f64, String)) {
    envelope_with(study, flow, x0, t, false)
}

fn envelope_with(
    study: &SteeringStudy,
    flow: &str,
    x0: f64,
    t: f64,
    refined: bool,
) -> ((f64, String), (f64, String)) {
    let k = t.round() as usize;
    let pick = |direction: f64| {
        let feedback = study
            .envelope
            .iter()
            .filter(|e| e.flow == flow && e.x0_m == x0 && e.direction == direction)
            .filter_map(|e| {
                let label = if e.iterations == study.mpc.max_iterations {
                    format!("{} s", e.cadence_s)
                } else {
                    format!("{} s, {} iterations", e.cadence_s, e.iterations)
                };
                e.displacement_m.get(k).map(|v| (*v, label))
            });
        let open_loop = study
            .refined
            .iter()
            .filter(|r| refined && r.flow == flow && r.direction == direction)
            .map(|r| (r.truth_m, format!("open loop {}/min", r.per_minute)));
        let to_deadline = study
            .pushes
            .iter()
            .filter(|p| refined && p.flow == flow && p.direction == direction && p.seed.is_none())
            .map(|p| (p.displacement_m, "MPC to the deadline".to_string()));
        feedback.chain(open_loop).chain(to_deadline).fold((f64::NAN, String::new()), |a, b| {
            if a.0.is_nan() || direction * b.0 > direction * a.0 {
                b
            } else {
                a
            }
        })
    };
    (pick(1.0), pick(-1.0))
}

/// One push to the deadline by [`MpcTuning::TO_DEADLINE`], `Θ` known.
#[derive(Debug, Clone, PartialEq)]
pub struct PushRow {
    pub flow: &'static str,
    pub direction: f64,
    /// `None` for the noise-free run.
    pub seed: Option<u64>,
    /// `x(T) − x₀` of the true trajectory at the deadline, m.
    pub displacement_m: f64,
    /// Its first plan's displacement on the loop's integration, flown open loop, m.
    pub plan_m: f64,
}

/// The pushes to the deadline [`Size::open_loop_horizon_s`] from the centreline, each flow and
/// direction noise-free and at `size.seeds` seeds of the default noise (seed stream
/// `steering-deadline`, per flow and direction): the MPC of [`MpcTuning::TO_DEADLINE`] with
/// `Θ*`, its first plan the open-loop refinement of the envelope at the MPC's own segments
/// (computed before the start; `refined` must hold that level).
pub(super) fn pushes(
    size: &Size,
    refined: &[RefinedRow],
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<PushRow>> {
    use drifter::control::closed_loop::{run, ThetaSource};
    use drifter::control::mpc::Mpc;
    use drifter::control::reachable::start_of;
    use drifter::measurement::Sampled;
    let tuning = MpcTuning::TO_DEADLINE;
    let deadline = size.open_loop_horizon_s;
    let segments = (deadline / tuning.segment_s).round() as usize;
    let per_minute = (60.0 / tuning.segment_s).round() as usize;
    let mut jobs = Vec::new();
    for (flow, case) in FLOWS {
        for direction in [1.0, -1.0] {
            for k in 0..=size.seeds {
                let seed = (k > 0).then(|| {
                    let d = if direction > 0.0 { "largest" } else { "smallest" };
                    crate::seeds::Stream::new("steering-deadline").case(flow).case(d).seed(k - 1)
                });
                jobs.push((flow, case, direction, seed));
            }
        }
    }
    jobs.par_iter()
        .map(|&(flow, case, direction, seed)| {
            let first = refined
                .iter()
                .find(|r| r.flow == flow && r.direction == direction && r.per_minute == per_minute)
                .ok_or_else(|| {
                    Error::invalid(format!(
                        "the push to the deadline needs the refinement at {per_minute}/min"
                    ))
                })?;
            let steps = first.commands.len() / segments;
            let plan: Vec<f64> = (0..segments)
                .flat_map(|j| first.commands[(j * steps).min(first.commands.len() - 1)])
                .collect();
            let s = Scenario::paper(case);
            let star = s.drifter().theta_star();
            let target = direction * drifter::control::reachable::FAR_M;
            let mut mpc = Mpc::new(&s, servo(&s), &star, target, tuning)
                .ok_or_else(|| Error::invalid("the MPC's Θ is not physical"))?;
            mpc.to_deadline(deadline, 0.0, plan);
            let (_, angles) = start_of(&s, 0.0);
            let noise = seed.map(Sampled::gnss_imu);
            let r = run(&s, &mut mpc, servo(&s), ThetaSource::Oracle, noise, angles, deadline)
                .map_err(|e| Error::invalid(format!("push to the deadline, {flow} flow: {e}")))?;
            tick();
            Ok(PushRow {
                flow,
                direction,
                seed,
                displacement_m: r.truth.last().map_or(0.0, |x| x[0]),
                plan_m: first.truth_m,
            })
        })
        .collect()
}
