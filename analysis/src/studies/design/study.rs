//! The experiment-design study behind `analysis/DESIGN.md`: the paper's two inputs against
//! designed schedules of each family, in both flows, for two sensors and three record lengths;
//! the record length each needs for `√tr CRLB ≤ 0.01`; a seeded Monte Carlo of the MLE, the EKF
//! and the best adaptation law on the designed schedule; and the paper's law's noise-free map
//! under it.

use crate::seeds::Stream;
use drifter::identify::design::{evaluate, Criterion, Evaluation, Family};
use drifter::identify::ekf::{self, EkfTuning};
use drifter::identify::EstimatorKind as Kind;
use drifter::identify::{crlb, fisher, Measured};
use drifter::identify::{mle, simulate_record};
use drifter::input::{Constant, InputConfig, Sinusoidal};
use drifter::measurement::{Measurement, Sampled};
use drifter::scenario::{Case, EstimatorConfig, Scenario};
use drifter::sweep::{sweep, Engine, Grid, Sweep};
use rayon::prelude::*;

pub use super::tables::{results_frame, schedules_frame};
use super::{design, design_from, Settings};
use crate::error::{Error, Result};
use crate::studies::identifiability::monte_carlo::{errors_at, rms, Rms};

/// Rudder limits of the study, rad: ±45° about the paper's neutral π/2 (eqs (26) and (28)
/// swing about it). The paper gives no limits; ±45° is the travel of a common hobby or marine
/// servo, and keeps the rudders from turning broadside to the water.
pub const DESIGN_LIMITS: [f64; 2] =
    [std::f64::consts::FRAC_PI_4, 3.0 * std::f64::consts::FRAC_PI_4];
/// Record lengths designed for, s.
pub const HORIZONS_S: [f64; 3] = [10.0, 30.0, 60.0];
/// Optimiser starts per design, their first seed and Nelder–Mead iterations per start.
pub const STARTS: usize = 4;
/// Seed of the first start.
pub const SEED: u64 = 1;
/// Nelder–Mead iterations per start, in the committed study.
pub const ITERATIONS: u64 = 250;
/// Monte Carlo seeds per (flow, sensor, input), in the committed study.
pub const MC_SEEDS: u64 = 100;

/// How large the study is: the committed one is [`Size::FULL`]; `drifter design-study --seeds
/// --iterations --grid` (the Makefile's `SEEDS` and `GRID`) make a smaller one for review.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Size {
    /// Monte Carlo seeds per (flow, sensor, input).
    pub mc_seeds: u64,
    /// Nelder–Mead iterations per start.
    pub iterations: u64,
    /// Points per side of the convergence maps under the designed schedule.
    pub grid: usize,
}

impl Size {
    /// The committed study.
    pub const FULL: Size = Size { mc_seeds: MC_SEEDS, iterations: ITERATIONS, grid: 101 };
}
/// The goal on the bound.
pub const GOAL: f64 = 0.01;
/// Longest record searched for the record length to [`GOAL`], s.
pub const LONGEST_S: f64 = 120.0;

/// The two flows, by the paper case whose flow, drifter and initial state they use (the input
/// is replaced).
pub const FLOWS: [Case; 2] = [Case::ParabolicConstant, Case::UniformConstant];

/// The families designed.
pub fn families() -> [Family; 2] {
    [
        Family::Piecewise { segments: 3 },
        Family::SumOfSinusoids { terms: 1, max_frequency_rad_s: 3.0 },
    ]
}

/// A sensor of the study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensor {
    /// Short name for tables.
    pub name: &'static str,
    /// Its noise and rate.
    pub noise: Sampled,
    /// What it measures.
    pub measured: Measured,
}

/// The full default GNSS/IMU set at 10 Hz, and a GNSS receiver alone (position at 1 Hz, the
/// default RTK-grade 2 cm).
pub fn sensors() -> [Sensor; 2] {
    let mut gnss = Sampled::gnss_imu(0);
    gnss.rate_hz = 1.0;
    [
        Sensor { name: "gnss-imu-10hz", noise: Sampled::gnss_imu(0), measured: Measured::ALL },
        Sensor {
            name: "gnss-position-1hz",
            noise: gnss,
            measured: Measured {
                position: true,
                velocity: false,
                heading: false,
                turn_rate: false,
            },
        },
    ]
}

/// The flow's scenario with the study's limits.
pub fn base(flow: Case) -> Scenario {
    let mut s = Scenario::paper(flow);
    s.name = format!("design/{}", flow_name(flow));
    s.rudder_limits_rad = DESIGN_LIMITS;
    s
}

/// `parabolic` or `uniform`.
pub fn flow_name(flow: Case) -> &'static str {
    match flow {
        Case::ParabolicConstant | Case::ParabolicSinusoidal => "parabolic",
        _ => "uniform",
    }
}

/// One input on one flow with one sensor at one record length.
#[derive(Debug, Clone)]
pub struct Row {
    /// Flow (its paper case).
    pub flow: Case,
    /// Sensor name.
    pub sensor: &'static str,
    /// `eq26`, `eq28` or the family's name.
    pub input: String,
    /// Record length, s.
    pub horizon_s: f64,
    /// The schedule.
    pub schedule: InputConfig,
    /// Its parameters in the family's unit box (empty for the paper's inputs).
    pub p: Vec<f64>,
    /// Its information at the horizon and river check.
    pub evaluation: Evaluation,
    /// First record length at which `√tr CRLB ≤ GOAL` with this schedule (held beyond its
    /// horizon), up to [`LONGEST_S`].
    pub time_to_goal_s: Option<f64>,
}

impl Row {
    /// `(√tr, √c11, √c22)` of the bound.
    pub fn bound(&self) -> Option<(f64, f64, f64)> {
        crlb(&self.evaluation.information)
            .map(|c| (c.trace().sqrt(), c[(0, 0)].sqrt(), c[(1, 1)].sqrt()))
    }
}

/// An estimator's RMS error at 30 s on one input.
#[derive(Debug, Clone)]
pub struct McRow {
    /// Flow.
    pub flow: Case,
    /// Sensor name.
    pub sensor: &'static str,
    /// Input name.
    pub input: String,
    /// `mle`, `ekf` or the law's name.
    pub estimator: String,
    /// RMS error over [`MC_SEEDS`], or `None` if no seed gave one.
    pub rms: Option<Rms>,
    /// `√tr CRLB(30 s)` of the input.
    pub bound: Option<f64>,
}

/// The 30-s design of one flow and sensor under one criterion, with the family that won under
/// the A criterion there.
#[derive(Debug, Clone)]
pub struct CriterionRow {
    /// Flow.
    pub flow: Case,
    /// Sensor name.
    pub sensor: &'static str,
    /// The family's name.
    pub family: String,
    /// The criterion optimised.
    pub criterion: Criterion,
    /// The design's information at 30 s and river check.
    pub evaluation: Evaluation,
}

/// Everything the report and the figures need.
#[derive(Debug, Clone)]
pub struct DesignStudy {
    /// Every (flow, sensor, input, horizon).
    pub rows: Vec<Row>,
    /// The Monte Carlo at 30 s.
    pub monte_carlo: Vec<McRow>,
    /// Per (flow, sensor): the 30-s designs under D, A and E.
    pub criteria: Vec<CriterionRow>,
    /// Per flow: the paper's law's noise-free map under the best designed schedule (full
    /// sensor, 30 s), with its scenario.
    pub maps: Vec<(Case, Scenario, Sweep)>,
    /// Per flow: the same map under the paper's eq (26), for comparison.
    pub paper_maps: Vec<(Case, drifter::sweep::Summary)>,
    /// Wall time of the designs, the Monte Carlo and the maps, s (not in any committed output).
    pub wall_s: [f64; 3],
    /// The size it was run at.
    pub size: Size,
}

fn paper_inputs() -> [(&'static str, InputConfig); 2] {
    [
        ("eq26", InputConfig::Constant(Constant::eq26())),
        ("eq28", InputConfig::Sinusoidal(Sinusoidal::eq28())),
    ]
}

fn time_to_goal(s: &Scenario, sensor: &Sensor) -> Result<Option<f64>> {
    let rec =
        fisher(s, &sensor.noise, sensor.measured, LONGEST_S).map_err(Error::of(s.name.clone()))?;
    Ok(rec
        .t
        .iter()
        .zip(&rec.information)
        .find(|(_, f)| drifter::identify::sqrt_trace_crlb(f).is_some_and(|b| b <= GOAL))
        .map(|(t, _)| *t))
}

/// The best designed row of `flow` and `sensor` at `horizon_s` (lowest bound, staying in the
/// river).
pub fn best_design<'a>(
    rows: &'a [Row],
    flow: Case,
    sensor: &str,
    horizon_s: f64,
) -> Option<&'a Row> {
    rows.iter()
        .filter(|r| r.flow == flow && r.sensor == sensor && r.horizon_s == horizon_s)
        .filter(|r| !r.input.starts_with("eq") && r.evaluation.leaves_river_at_s.is_none())
        .filter(|r| r.evaluation.sqrt_trace_crlb.is_some())
        .min_by(|a, b| {
            a.evaluation.sqrt_trace_crlb.unwrap().total_cmp(&b.evaluation.sqrt_trace_crlb.unwrap())
        })
}

/// Number of jobs [`run`] reports on: designs (the A designs, then the D and E ones at 30 s),
/// then Monte Carlo seeds.
pub fn job_count(size: &Size) -> usize {
    let designs = FLOWS.len() * sensors().len() * (families().len() * HORIZONS_S.len() + 2);
    designs + FLOWS.len() * sensors().len() * 3 * size.mc_seeds as usize
}

/// The paper's inputs (eqs (26), (28)) scored like the designs, per flow, sensor and horizon.
fn paper_rows() -> Result<Vec<Row>> {
    let mut rows = Vec::new();
    for flow in FLOWS {
        for sensor in sensors() {
            for (name, input) in paper_inputs() {
                let mut s = base(flow);
                s.input = input.clone();
                let time_to_goal_s = time_to_goal(&s, &sensor)?;
                for h in HORIZONS_S {
                    let evaluation = evaluate(&s, &sensor.noise, sensor.measured, h)
                        .map_err(Error::of(s.name.clone()))?;
                    rows.push(Row {
                        flow,
                        sensor: sensor.name,
                        input: name.to_string(),
                        horizon_s: h,
                        schedule: input.clone(),
                        p: vec![],
                        evaluation,
                        time_to_goal_s,
                    });
                }
            }
        }
    }
    Ok(rows)
}

/// Runs the study at `size`; `progress()` once per finished job.
pub fn run(size: &Size, progress: &(dyn Fn() + Sync)) -> Result<DesignStudy> {
    let mut jobs = Vec::new();
    for flow in FLOWS {
        for sensor in sensors() {
            for family in families() {
                for h in HORIZONS_S {
                    jobs.push((flow, sensor, family, h));
                }
            }
        }
    }
    let clock = std::time::Instant::now();
    let designed: Vec<Row> = jobs
        .par_iter()
        .map(|&(flow, sensor, family, h)| {
            let s = base(flow);
            let settings = Settings {
                family,
                criterion: Criterion::A,
                horizon_s: h,
                noise: sensor.noise,
                measured: sensor.measured,
                starts: STARTS,
                seed: SEED,
                iterations: size.iterations,
            };
            let d = design(&s, &settings, &|| ())?;
            let mut ds = s.clone();
            ds.input = d.input.clone();
            let row = Row {
                flow,
                sensor: sensor.name,
                input: family.name().to_string(),
                horizon_s: h,
                schedule: d.input,
                p: d.p,
                evaluation: d.evaluation,
                time_to_goal_s: time_to_goal(&ds, &sensor)?,
            };
            progress();
            Ok(row)
        })
        .collect::<Result<_>>()?;
    let mut rows = paper_rows()?;
    rows.extend(designed);
    let criteria = criteria(&rows, size, progress)?;
    let t_designs = clock.elapsed().as_secs_f64();
    let monte_carlo = monte_carlo(&rows, size, progress)?;
    let t_mc = clock.elapsed().as_secs_f64() - t_designs;
    let maps = FLOWS
        .iter()
        .filter_map(|&flow| {
            best_design(&rows, flow, sensors()[0].name, 30.0).map(|r| (flow, r.schedule.clone()))
        })
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|(flow, schedule)| {
            let mut s = base(flow);
            s.name = format!("design/{}-designed", flow_name(flow));
            s.input = schedule;
            let m = sweep(&s, &Grid::paper(size.grid), Engine::Superposition, &|_| ())
                .map_err(Error::of(s.name.clone()))?;
            Ok((flow, s, m))
        })
        .collect::<Result<_>>()?;
    let paper_maps = FLOWS
        .par_iter()
        .map(|&flow| {
            let s = base(flow);
            let m = sweep(&s, &Grid::paper(size.grid), Engine::Superposition, &|_| ())
                .map_err(Error::of(s.name.clone()))?;
            Ok((flow, m.summary()))
        })
        .collect::<Result<_>>()?;
    let t_maps = clock.elapsed().as_secs_f64() - t_designs - t_mc;
    Ok(DesignStudy {
        rows,
        monte_carlo,
        criteria,
        maps,
        paper_maps,
        wall_s: [t_designs, t_mc, t_maps],
        size: *size,
    })
}

/// Seeded starts of each D and E design; the A design is one more start (see [`criteria`]).
pub const CRITERIA_STARTS: usize = 2;

/// The D and E designs at 30 s beside the A design, per (flow, sensor), each in the family that
/// won under A there, with [`CRITERIA_STARTS`] seeded starts (seed [`SEED`], [`ITERATIONS`]
/// iterations) and the A design itself as a further start, so that neither can end worse than
/// the A design on its own criterion. Without that start, the E criterion (a minimum of two
/// eigenvalues, with a ridge where they cross) stalled at a fifth of the A design's `λ_min` in
/// every flow and sensor.
fn criteria(rows: &[Row], size: &Size, progress: &(dyn Fn() + Sync)) -> Result<Vec<CriterionRow>> {
    let mut jobs = Vec::new();
    for flow in FLOWS {
        for sensor in sensors() {
            let Some(best) = best_design(rows, flow, sensor.name, 30.0) else { continue };
            let family = families()
                .into_iter()
                .find(|f| f.name() == best.input)
                .expect("a designed row names its family");
            for criterion in Criterion::ALL {
                jobs.push((flow, sensor, family, criterion, best));
            }
        }
    }
    jobs.par_iter()
        .map(|&(flow, sensor, family, criterion, best)| {
            let evaluation = if criterion == Criterion::A {
                best.evaluation.clone()
            } else {
                let settings = Settings {
                    family,
                    criterion,
                    horizon_s: 30.0,
                    noise: sensor.noise,
                    measured: sensor.measured,
                    starts: CRITERIA_STARTS,
                    seed: SEED,
                    iterations: size.iterations,
                };
                let d = design_from(&base(flow), &settings, std::slice::from_ref(&best.p), &|| ())?;
                progress();
                d.evaluation
            };
            Ok(CriterionRow {
                flow,
                sensor: sensor.name,
                family: family.name().to_string(),
                criterion,
                evaluation,
            })
        })
        .collect()
}

/// The MLE as the identifiability study runs it: fits of the first 5, 10, 20 and 30 s, each
/// from the estimate of the one before (the first from `start`); the 30-s fit, or `None` if a
/// fit does not converge.
fn mle_by_prefixes(
    s: &Scenario,
    record: &drifter::identify::Record,
    start: &drifter::plane::V2,
) -> Option<mle::Fit> {
    let mut from = *start;
    let mut last = None;
    for t_end in crate::studies::identifiability::monte_carlo::REPORT_TIMES_S {
        let prefix = crate::studies::identifiability::monte_carlo::prefix(record, t_end);
        let fit = mle::fit(s, &prefix, &from).ok().filter(|f| f.converged())?;
        from = fit.theta;
        last = Some(fit);
    }
    last
}

/// Whitened residual RMS below which the MLE's first fit is accepted (1 for a fit at the
/// truth; the residual of a record of `n` samples scatters by about `1/√(2n)` around it).
pub const GOOD_FIT_RESIDUAL: f64 = 1.1;

/// The MLE of this study, one rule for every input: the whole record fitted from the EKF's
/// final estimate; if that fit does not converge or its whitened residual RMS exceeds
/// [`GOOD_FIT_RESIDUAL`], also from the grid corner and by growing prefixes from the corner
/// ([`mle_by_prefixes`]), and of the fits that converge the one with the smallest residual
/// wins. A highly informative schedule makes the likelihood steep and its local minima deep,
/// and with a 1-Hz record the 5-s prefix may hold too few samples to converge, so no single
/// start serves every input.
fn mle_multistart(
    s: &Scenario,
    record: &drifter::identify::Record,
    start: &drifter::plane::V2,
    ekf_end: Option<drifter::plane::V2>,
) -> Option<drifter::plane::V2> {
    let mut fits: Vec<mle::Fit> = Vec::new();
    if let Some(e) = ekf_end {
        fits.extend(mle::fit(s, record, &e).ok().filter(|f| f.converged()));
    }
    if !fits.iter().any(|f| f.residual_rms <= GOOD_FIT_RESIDUAL) {
        fits.extend(mle::fit(s, record, start).ok().filter(|f| f.converged()));
        fits.extend(mle_by_prefixes(s, record, start));
    }
    fits.into_iter().min_by(|a, b| a.residual_rms.total_cmp(&b.residual_rms)).map(|f| f.theta)
}

/// The diagnostic row of the Monte Carlo: the MLE started at `Θ*` itself (not an estimator:
/// it knows the answer). Where it reaches the bound and the MLE of [`mle_multistart`] does
/// not, the likelihood has a second minimum that the starts fall into.
pub const ORACLE: &str = "mle-from-truth (diagnostic)";

/// The law of the Monte Carlo: the one with the lowest efficiency at 30 s in the
/// identifiability study (Kreisselmeier's, in every case there).
pub fn mc_law() -> EstimatorConfig {
    EstimatorConfig::all_defaults()
        .into_iter()
        .find(|e| e.name() == "kreisselmeier")
        .expect("the Kreisselmeier law is in the list")
}

fn monte_carlo(rows: &[Row], size: &Size, progress: &(dyn Fn() + Sync)) -> Result<Vec<McRow>> {
    // Per (flow, sensor): eq26, eq28 and the best design at 30 s.
    let mut inputs = Vec::new();
    for flow in FLOWS {
        for sensor in sensors() {
            for (name, input) in paper_inputs() {
                inputs.push((flow, sensor, name.to_string(), input));
            }
            if let Some(r) = best_design(rows, flow, sensor.name, 30.0) {
                inputs.push((flow, sensor, format!("designed ({})", r.input), r.schedule.clone()));
            }
        }
    }
    let jobs: Vec<(usize, u64)> =
        (0..inputs.len()).flat_map(|i| (0..size.mc_seeds).map(move |k| (i, k))).collect();
    let law = mc_law();
    // Per job: errors of mle, ekf, law (law only with the full sensor).
    let results: Vec<[Option<f64>; 4]> = jobs
        .par_iter()
        .map(|&(i, k)| {
            let (flow, sensor, input_name, input) = &inputs[i];
            let mut s = base(*flow);
            s.input = input.clone();
            // One stream per (flow, sensor, input), shared by the estimators (paired).
            let stream = Stream::new("design").case(&format!(
                "{}/{}/{input_name}",
                flow.name(),
                sensor.name
            ));
            let mut noise = Sampled::gnss_imu(stream.seed(k));
            noise.rate_hz = sensor.noise.rate_hz;
            let (start, star) = (s.initial_estimate(), s.theta_star());
            let mut out = [None; 4];
            if let Ok(record) = simulate_record(&s, &noise, sensor.measured, 30.0) {
                let ekf_end = ekf::run(&s, &record, &start, EkfTuning::rule(&s))
                    .ok()
                    .and_then(|t| t.theta.last().copied())
                    .filter(|th| th.iter().all(|v| v.is_finite()));
                out[1] = ekf_end.map(|th| (th - star).norm());
                out[0] = mle_multistart(&s, &record, &start, ekf_end).map(|th| (th - star).norm());
                if inputs[i].2.starts_with("designed") {
                    // Diagnostic, not an estimator: the fit started at the truth tells a
                    // likelihood with a second minimum apart from a bound that cannot be met.
                    out[3] = mle::fit(&s, &record, &star)
                        .ok()
                        .filter(|f| f.converged())
                        .map(|f| (f.theta - star).norm());
                }
            }
            if sensor.measured == Measured::ALL {
                let mut ls = s.clone();
                ls.estimator = law;
                ls.measurement = Measurement::Sampled(noise);
                (ls.integrator.rtol, ls.integrator.atol) = drifter::identify::ESTIMATION_TOLERANCES;
                out[2] = drifter::sweep::superposition_basis_for_reading(&ls)
                    .ok()
                    .and_then(|b| errors_at(&b, &start, &star, &[30.0])[0]);
            }
            progress();
            out
        })
        .collect();
    let mut mc = Vec::new();
    for (i, (flow, sensor, name, _)) in inputs.iter().enumerate() {
        let bound = rows
            .iter()
            .find(|r| {
                r.flow == *flow
                    && r.sensor == sensor.name
                    && r.horizon_s == 30.0
                    && (r.input == *name
                        || name.strip_prefix("designed (").and_then(|n| n.strip_suffix(')'))
                            == Some(r.input.as_str()))
            })
            .and_then(|r| r.evaluation.sqrt_trace_crlb);
        for (j, est) in [Kind::Mle.name(), Kind::Ekf.name(), law.name(), ORACLE].iter().enumerate()
        {
            if j == 2 && sensor.measured != Measured::ALL {
                continue;
            }
            if j == 3 && !name.starts_with("designed") {
                continue;
            }
            let errors: Vec<Option<f64>> = jobs
                .iter()
                .zip(&results)
                .filter(|((ii, _), _)| *ii == i)
                .map(|(_, r)| r[j])
                .collect();
            mc.push(McRow {
                flow: *flow,
                sensor: sensor.name,
                input: name.clone(),
                estimator: est.to_string(),
                rms: rms(&errors),
                bound,
            });
        }
    }
    Ok(mc)
}
