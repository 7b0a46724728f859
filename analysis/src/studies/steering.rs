//! The steering study, second part: the reachable set across the stream and the drifter under
//! feedback with the estimate in the loop (`drifter::control::{reachable, mpc, lateral}`).
//! `drifter steering-study` runs it and writes `analysis/STEERING.md`, `results/control.csv`
//! (every closed-loop run), `results/control-envelope.csv` and `figures/control-*.svg`.
//!
//! - **Envelope.** For each flow, start `x₀` and direction, the model-predictive controller with
//!   `Θ*` known and no noise pushes toward a target `reachable::FAR_M` (100 m) away for the longest
//!   horizon; the controller is causal and does not know the horizon, so one run gives
//!   `x(T) − x₀` at every `T`. Its re-plan cadence is the richness of the schedule it realises;
//!   the run is repeated at each cadence of [`Size::cadences_s`], and the envelope is the best
//!   over them. Beside it, the open-loop search over 12 segments a minute (seeded starts and
//!   basin hops) at one horizon, replayed on the loop's integration.
//! - **To the deadline.** From the centreline, the MPC planning to the open-loop horizon's
//!   deadline (`MpcTuning::TO_DEADLINE`), `Θ*` known, its first plan the envelope's refinement
//!   at its own segments; noise-free and at [`Size::seeds`] seeds of the default noise.
//! - **Tasks.** Lane changes in the parabolic flow, each held to the end of the record, by the
//!   MPC and by the modes-map rule, each with `Θ` known, fixed at the grid corner, or estimated
//!   in the loop; seeded runs at the default noise and one noise-free run per variant.
//!
//! Seeds: stream `steering`, per task, controller and source, so no two rows share noise.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use drifter::control::closed_loop::{run, Controller, LoopRun, Servo, ThetaSource};
use drifter::control::lateral::LaneRule;
use drifter::control::mpc::{Mpc, MpcTuning};
use drifter::control::reachable::Search;
use drifter::identify::OnlineKind;
use drifter::input::RudderInput;
use drifter::measurement::Sampled;
use drifter::plane::V2;
use drifter::scenario::{Case, Scenario};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::seeds::Stream;

mod envelope;
mod tables;
pub use envelope::{
    envelope_at, feedback_envelope_at, EnvelopeRun, OpenLoopRow, PushRow, RefinedRow,
};
pub use tables::{envelope_frame, frame};

/// The servo of every run: the scenario's rudder limits and 1 rad/s (the paper is silent; a
/// hobby servo turns 60° in about 0.15 s unloaded, a sealed marine one under water load far
/// slower, and 1 rad/s lets a rudder cross its whole range in π s).
pub const SLEW_RAD_S: f64 = 1.0;

/// Within this of the target the drifter is in its lane, m (the 0.1 m).
pub const LANE_TOLERANCE_M: f64 = 0.1;

/// The estimator in the adaptive loop: the unscented Kalman filter. At the default noise it is
/// close to the bound and its interval close to its nominal coverage (`analysis/ONLINE.md`), at a
/// small fraction of the moving-horizon MLE's cost per update (`benches/instructions.rs`), which
/// keeps the study inside the pipeline's budget; `drifter control --estimator` runs any of them.
pub const ADAPTIVE: OnlineKind = OnlineKind::Ukf;

/// The loop's sample interval when it measures the truth (10 Hz; [`run`]), s.
const SAMPLE_S: f64 = 0.1;

/// Points per axis of the modes map the rule is read from.
pub const RULE_MAP_POINTS: usize = 11;

/// The rule's hold band, m: half the lane tolerance.
pub const RULE_BAND_M: f64 = 0.05;

/// The study's size.
#[derive(Debug, Clone, PartialEq)]
pub struct Size {
    /// Seeded runs per task and variant at the default noise.
    pub seeds: u64,
    /// Length of every task's record, s.
    pub horizon_s: f64,
    /// Horizons at which the envelope is reported, s.
    pub horizons_s: Vec<f64>,
    /// Re-plan cadences of the feedback envelope, s.
    pub cadences_s: Vec<f64>,
    /// The feedback envelope again from the centreline to [`Size::open_loop_horizon_s`] at these
    /// cadences, with [`Size::effort_iterations`] PANOC iterations per re-plan instead of the
    /// controller's own: what more effort per plan finds.
    pub effort_cadences_s: Vec<f64>,
    pub effort_iterations: usize,
    /// The open-loop search: its horizon, s, and effort.
    pub open_loop_horizon_s: f64,
    pub open_loop: Search,
    /// The open-loop refinement of the best feedback run from the centreline at
    /// [`Size::open_loop_horizon_s`]: its families, segments a minute, each a multiple of the one
    /// before (so that each level starts from the last one's schedule, exactly), and its effort.
    pub refine_per_minute: Vec<usize>,
    pub refine: Search,
}

impl Size {
    /// The pipeline's size (`make all`).
    pub fn pipeline() -> Size {
        Size {
            seeds: 4,
            horizon_s: 180.0,
            horizons_s: vec![30.0, 60.0, 120.0, 180.0],
            cadences_s: vec![5.0, 2.0, 1.0, 0.5],
            effort_cadences_s: vec![1.0, 0.5],
            effort_iterations: 60,
            open_loop_horizon_s: 60.0,
            open_loop: Search::new(4, 2, Stream::new("steering-open-loop").seed(0)),
            // The last level, one segment per planning step, is the richest schedule the
            // planning model can express.
            refine_per_minute: vec![120, 240, 1200],
            // A 0.05-s planning model: at the default 0.1 s, PANOC found schedules worth 0.2 m
            // more in the model than on the loop's integration (parabolic flow, 120/min); at
            // 0.05 s the two agree within 0.005 m. 1000 iterations a level: with the adjoint
            // gradient the four refinements take seconds; PANOC still gains at 3000 (1-3 % on
            // the uniform flow's last level), so the envelope stays a lower bound.
            refine: Search { step_s: 0.05, max_iterations: 1000, ..Search::new(0, 0, 0) },
        }
    }
}

/// The flows, by the paper case whose drifter and flow they use.
pub const FLOWS: [(&str, Case); 2] =
    [("parabolic", Case::ParabolicConstant), ("uniform", Case::UniformConstant)];

/// Half the width of `flow`'s river, m; `None` for the uniform flow, which has no banks.
pub fn half_width_m(flow: &str) -> Option<f64> {
    let case = FLOWS.iter().find(|(f, _)| *f == flow)?.1;
    match Scenario::paper(case).flow {
        drifter::flow::FlowConfig::Parabolic(p) => Some(0.5 * p.width_m),
        drifter::flow::FlowConfig::Uniform(_) => None,
    }
}

/// Cross-stream starts of the envelope, m.
pub const STARTS_M: [f64; 3] = [0.0, 0.5, 1.0];

/// A task: a lane change from `x0_m` to `target_m`, or (with `heading_rad`) a heading to turn
/// to and hold from `x0_m`, each held to the end of the record, in the flow `flow`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Task {
    pub flow: &'static str,
    pub x0_m: f64,
    pub target_m: f64,
    pub heading_rad: Option<f64>,
}

impl Task {
    /// A lane change in the parabolic flow.
    pub const fn lane(x0_m: f64, target_m: f64) -> Task {
        Task { flow: "parabolic", x0_m, target_m, heading_rad: None }
    }

    /// Its name in tables: `0 → +0.5` for a lane, `heading 45° (uniform)` for a heading.
    pub fn name(&self) -> String {
        match self.heading_rad {
            None => format!("{} → {:+}", self.x0_m, self.target_m),
            Some(h) => format!("heading {:.0}° ({})", h.to_degrees(), self.flow),
        }
    }

    /// The tracked error at a state: `x − x*` in m, or the heading error wrapped to `(−π, π]`.
    pub fn error(&self, x: &[f64; 6]) -> f64 {
        match self.heading_rad {
            None => x[0] - self.target_m,
            Some(h) => drifter::plane::wrap_angle(x[4] - h),
        }
    }

    /// Within this of the target the task is met: [`LANE_TOLERANCE_M`] or
    /// [`HEADING_TOLERANCE_RAD`].
    pub fn tolerance(&self) -> f64 {
        if self.heading_rad.is_some() {
            HEADING_TOLERANCE_RAD
        } else {
            LANE_TOLERANCE_M
        }
    }
}

/// Within this of the heading asked for the heading is held, rad (the 5°).
pub const HEADING_TOLERANCE_RAD: f64 = 5.0 * std::f64::consts::PI / 180.0;

/// The heading to turn to and hold, rad: 45° from the presets' initial heading of 0 (the paper
/// is silent; a quarter of the way to crosswise, well inside what the modes map turns to).
pub const HEADING_TARGET_RAD: f64 = std::f64::consts::FRAC_PI_4;

/// The tasks: lane changes in the parabolic flow (half-width 2 m), then a heading hold in each
/// flow from the centreline.
pub const TASKS: [Task; 7] = [
    Task::lane(0.0, 0.5),
    Task::lane(0.0, -0.5),
    Task::lane(0.0, 1.0),
    Task::lane(0.0, -1.0),
    Task::lane(1.0, 0.0),
    Task { flow: "parabolic", x0_m: 0.0, target_m: 0.0, heading_rad: Some(HEADING_TARGET_RAD) },
    Task { flow: "uniform", x0_m: 0.0, target_m: 0.0, heading_rad: Some(HEADING_TARGET_RAD) },
];

/// The controllers that take `task`: the rule steers across the stream only.
pub fn controllers_of(task: &Task) -> &'static [ControllerKind] {
    if task.heading_rad.is_some() {
        &ControllerKind::ALL[..1]
    } else {
        &ControllerKind::ALL
    }
}

/// A controller of the study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ControllerKind {
    Mpc,
    Rule,
}

impl ControllerKind {
    pub const ALL: [ControllerKind; 2] = [ControllerKind::Mpc, ControllerKind::Rule];
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Mpc => "mpc",
            ControllerKind::Rule => "rule",
        }
    }
}

/// Where the controller's `Θ` comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Source {
    Oracle,
    Fixed,
    /// `Θ̂` of the loop's estimator, certainty equivalence.
    Adaptive,
    /// `Θ̂` of the loop's estimator, the MPC planning for the mean cost over its sigma points
    /// while `√tr P_Θ` exceeds [`CAUTIOUS_ABOVE`] (`control::mpc::Cautious`).
    Cautious,
    /// The cautious plan's sigma points centred on `Θ*` (the estimator's covariance kept): what
    /// the plan gains without the estimate's error.
    CautiousOracle,
}

impl Source {
    pub const ALL: [Source; 5] =
        [Source::Oracle, Source::Fixed, Source::Adaptive, Source::Cautious, Source::CautiousOracle];
    pub fn name(self) -> &'static str {
        match self {
            Source::Oracle => "oracle",
            Source::Fixed => "fixed",
            Source::Adaptive => "adaptive",
            Source::Cautious => "cautious",
            Source::CautiousOracle => "cautious-oracle",
        }
    }
    fn theta(self, s: &Scenario) -> ThetaSource {
        match self {
            Source::Oracle => ThetaSource::Oracle,
            Source::Fixed => ThetaSource::Fixed(s.initial_estimate()),
            Source::Adaptive | Source::Cautious | Source::CautiousOracle => {
                ThetaSource::Adaptive(ADAPTIVE)
            }
        }
    }
}

/// The `Θ` sources a controller takes: the cautious plan is the MPC's.
pub fn sources_of(controller: ControllerKind) -> &'static [Source] {
    match controller {
        ControllerKind::Mpc => &Source::ALL,
        ControllerKind::Rule => &Source::ALL[..3],
    }
}

/// The cautious MPC plans over `Θ̂`'s sigma points while `√tr P_Θ` is above this, 1/m. The
/// paper is silent; on 12 seeds of each lane change (seeds of their own) the median times to
/// the lane with thresholds of 0.1, 0.03 and 0.01 and with sigma points throughout agreed within
/// 0.4 s; 0.03 keeps the five-fold cost of a cautious re-plan to the first seconds.
pub const CAUTIOUS_ABOVE: f64 = 0.03;

/// One closed-loop run's metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRow {
    pub task: Task,
    pub controller: ControllerKind,
    pub source: Source,
    /// `None` for the noise-free run.
    pub seed: Option<u64>,
    /// First time after which the tracked error stays within the task's tolerance, s.
    pub time_to_lane_s: Option<f64>,
    /// RMS of the tracked error from that time on (m, or rad for a heading).
    pub rms_after_m: Option<f64>,
    /// Total rudder travel, rad.
    pub travel_rad: f64,
    /// `|Θ̂ − Θ*|` at the end, 1/m.
    pub theta_error: f64,
    /// The loop's state estimate minus the truth in `x` at the end, m.
    pub state_error_m: f64,
    /// The true cross-stream position at the end, m.
    pub end_x_m: f64,
    /// The tracked error at the end (m, or rad for a heading).
    pub end_error: f64,
    /// The loop's state estimate minus the truth in the heading at the end, rad.
    pub state_heading_error_rad: f64,
    /// Mean wall time per second of record, ms.
    pub cost_ms_per_s: f64,
}

/// A run kept for the figures: the first seed of each variant on the figure's task.
#[derive(Debug, Clone)]
pub struct Trace {
    pub controller: ControllerKind,
    pub source: Source,
    pub run: LoopRun,
    /// The plant's own Θ, drawn beside Θ̂(t).
    pub theta_star: V2,
}

/// The study.
#[derive(Debug, Clone)]
pub struct SteeringStudy {
    pub size: Size,
    pub envelope: Vec<EnvelopeRun>,
    pub open_loop: Vec<OpenLoopRow>,
    pub refined: Vec<RefinedRow>,
    /// The pushes to the deadline ([`MpcTuning::TO_DEADLINE`]).
    pub pushes: Vec<PushRow>,
    pub rows: Vec<RunRow>,
    /// The figure's task and its traces.
    pub figure_task: Task,
    pub traces: Vec<Trace>,
    pub mpc: MpcTuning,
    pub wall_s: f64,
}

/// The figure's task: the widest lane change from the centreline.
pub const FIGURE_TASK: Task = TASKS[2];

fn servo(s: &Scenario) -> Servo {
    Servo { limits_rad: s.rudder_limits_rad, slew_rad_s: SLEW_RAD_S }
}

/// The paper scenario of `case` started at `x0`.
fn scenario_at(case: Case, x0: f64) -> Scenario {
    let mut s = Scenario::paper(case);
    s.initial.position_m[0] = x0;
    s
}

/// Jobs of a study of `size` (for the progress bar).
pub fn job_count(size: &Size) -> usize {
    let envelope =
        FLOWS.len() * 2 * (STARTS_M.len() * size.cadences_s.len() + size.effort_cadences_s.len());
    let open_loop = FLOWS.len() * 2 * (2 + size.refine_per_minute.len() + size.seeds as usize);
    let runs: usize = TASKS
        .iter()
        .flat_map(controllers_of)
        .map(|&c| sources_of(c).len() * (size.seeds as usize + 1))
        .sum();
    envelope + open_loop + runs
}

/// What [`metrics`] measures of a run, in [`RunRow`]'s units.
struct Metrics {
    time: Option<f64>,
    rms: Option<f64>,
    travel: f64,
    theta_error: f64,
    state_error: f64,
    end_x: f64,
    end_error: f64,
    state_heading_error: f64,
}

/// The metrics of one run of `task`.
fn metrics(r: &LoopRun, task: &Task, star: V2) -> Metrics {
    let n = r.t.len();
    let mut last_out = None;
    for k in 0..n {
        if task.error(&r.truth[k]).abs() > task.tolerance() {
            last_out = Some(k);
        }
    }
    let entered = match last_out {
        None => Some(0),
        Some(k) if k + 1 < n => Some(k + 1),
        Some(_) => None,
    };
    let time = entered.map(|k| r.t[k]);
    let rms = entered.map(|k| {
        let e: f64 = r.truth[k..].iter().map(|x| task.error(x).powi(2)).sum();
        (e / (n - k) as f64).sqrt()
    });
    let travel =
        r.angles.windows(2).map(|w| (w[1][0] - w[0][0]).abs() + (w[1][1] - w[0][1]).abs()).sum();
    let theta_error = (r.theta[n - 1] - star).norm();
    let state_error = r.state[n - 1][0] - r.truth[n - 1][0];
    let state_heading_error = drifter::plane::wrap_angle(r.state[n - 1][4] - r.truth[n - 1][4]);
    Metrics {
        time,
        rms,
        travel,
        theta_error,
        state_error,
        end_x: r.truth[n - 1][0],
        end_error: task.error(&r.truth[n - 1]),
        state_heading_error,
    }
}

/// Runs the study; `progress(done)` as jobs finish.
pub fn run_study(size: &Size, progress: &(dyn Fn(usize) + Sync)) -> Result<SteeringStudy> {
    let start = Instant::now();
    let done = AtomicUsize::new(0);
    let tick = || progress(done.fetch_add(1, Ordering::Relaxed) + 1);
    let mpc = MpcTuning::DEFAULT;
    let (envelope, open_loop, refined) = envelope::search(size, mpc, &tick)?;
    let pushes = envelope::pushes(size, &refined, &tick)?;
    // The tasks.
    let rules: Vec<(f64, LaneRule)> = [0.0, 1.0]
        .into_par_iter()
        .map(|x0| {
            let s = scenario_at(Case::ParabolicConstant, x0);
            LaneRule::from_map(&s, 0.0, RULE_BAND_M, RULE_MAP_POINTS)
                .map(|r| (x0, r))
                .map_err(|e| Error::invalid(format!("the lane rule from {x0} m: {e}")))
        })
        .collect::<Result<Vec<_>>>()?;
    let mut jobs = Vec::new();
    for task in TASKS {
        for &controller in controllers_of(&task) {
            for &source in sources_of(controller) {
                for k in 0..=size.seeds {
                    let seed = (k < size.seeds).then(|| {
                        Stream::new("steering")
                            .case(&task.name())
                            .case(controller.name())
                            .case(source.name())
                            .seed(k)
                    });
                    jobs.push((task, controller, source, seed, k == 0));
                }
            }
        }
    }
    let results = jobs
        .par_iter()
        .map(|&(task, controller, source, seed, first)| {
            let case = FLOWS.iter().find(|(f, _)| *f == task.flow).expect("a flow of the study").1;
            let s = scenario_at(case, task.x0_m);
            let star = s.drifter().theta_star();
            let start_angles = [s.input.angle(0, 0.0), s.input.angle(1, 0.0)];
            let noise = seed.map(Sampled::gnss_imu);
            let began = Instant::now();
            let mut controller_box: Box<dyn Controller> = match controller {
                ControllerKind::Mpc => {
                    let theta0 = match source {
                        Source::Oracle => star,
                        _ => s.initial_estimate(),
                    };
                    let mut c = Mpc::new(&s, servo(&s), &theta0, task.target_m, mpc)
                        .ok_or_else(|| Error::invalid("the MPC's Θ is not physical"))?;
                    c.target_heading_rad = task.heading_rad;
                    if matches!(source, Source::Cautious | Source::CautiousOracle) {
                        c.cautious_above = Some(CAUTIOUS_ABOVE);
                    }
                    if source == Source::CautiousOracle {
                        c.centred_on = Some(star);
                    }
                    Box::new(c)
                }
                ControllerKind::Rule => {
                    let mut c = rules
                        .iter()
                        .find(|(x0, _)| *x0 == task.x0_m)
                        .map(|(_, r)| *r)
                        .expect("a rule per start");
                    c.target_x_m = task.target_m;
                    Box::new(c)
                }
            };
            let theta = source.theta(&s);
            let horizon = size.horizon_s;
            let r =
                run(&s, controller_box.as_mut(), servo(&s), theta, noise, start_angles, horizon)
                    .map_err(|e| {
                        Error::invalid(format!(
                            "{} by {} ({}): {e}",
                            task.name(),
                            controller.name(),
                            source.name()
                        ))
                    })?;
            let cost = began.elapsed().as_secs_f64() * 1e3 / size.horizon_s;
            let m = metrics(&r, &task, star);
            tick();
            let row = RunRow {
                task,
                controller,
                source,
                seed,
                time_to_lane_s: m.time,
                rms_after_m: m.rms,
                travel_rad: m.travel,
                theta_error: m.theta_error,
                state_error_m: m.state_error,
                end_x_m: m.end_x,
                end_error: m.end_error,
                state_heading_error_rad: m.state_heading_error,
                cost_ms_per_s: cost,
            };
            let trace = (first && seed.is_some() && task == FIGURE_TASK).then_some(Trace {
                controller,
                source,
                run: r,
                theta_star: star,
            });
            Ok((row, trace))
        })
        .collect::<Result<Vec<_>>>()?;
    let mut rows = Vec::with_capacity(results.len());
    let mut traces = Vec::new();
    for (row, trace) in results {
        rows.push(row);
        traces.extend(trace);
    }
    Ok(SteeringStudy {
        size: size.clone(),
        envelope,
        open_loop,
        refined,
        pushes,
        rows,
        figure_task: FIGURE_TASK,
        traces,
        mpc,
        wall_s: start.elapsed().as_secs_f64(),
    })
}
