//! The reachable set across the stream: with `Θ` known, the largest and the smallest
//! cross-stream displacement `x(T) − x₀` that any rudder schedule within the limits and the
//! servo's slew rate produces in `T` seconds from rest at `x₀`. It is the limit a lateral
//! controller is measured against.
//!
//! Each extreme is an open-loop optimal-control problem, solved by direct single shooting
//! ([`super::shooting`]) over a finite family of schedules ([`Family`]) from several seeded
//! random starts, run in parallel, and optionally from a given schedule (a coarser family's
//! best, so that a richer family cannot report less; or a closed-loop run's commands). The
//! best value is a lower bound on the extreme (any schedule found is feasible); it is trusted as
//! the envelope only where a richer family and more starts no longer move it, which a study
//! measures and states. The rudders start at the scenario's input at
//! `t = 0`, where the closed loop starts them. The paper is silent on control; the
//! families, starts and tolerances are named here.

use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::closed_loop::Servo;
use super::prediction::{Point, Predictor};
use super::shooting::{Objective, PiecewiseConstant, Schedule, Shooting, Sinusoids};
use crate::identify::IdentifyError;
use crate::input::RudderInput;
use crate::scenario::Scenario;

/// PANOC's tolerance on the fixed-point residual.
pub const TOLERANCE: f64 = 1e-7;
/// PANOC's default iteration budget per start ([`Search::new`]).
pub const MAX_ITERATIONS: usize = 300;
/// Half-width of a basin hop's uniform perturbation of every parameter, rad.
pub const HOP_RAD: f64 = 0.5;
/// Perturbations solved per round of basin hopping.
pub const HOP_BATCH: usize = 2;
/// Mixed into the seed for the hops' perturbations, so that they are independent of the starts.
const HOP_STREAM: u64 = 0x6b6f_7073;
/// The coarsest level of the continuation, segments per minute.
pub const COARSEST_PER_MINUTE: usize = 3;
/// Solutions carried from one level of the continuation to the next.
pub const KEEP: usize = 2;

/// A family of rudder schedules over the horizon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Family {
    /// Commands constant over `per_minute` segments a minute (at least one segment).
    PiecewiseConstant {
        /// Segments per minute.
        per_minute: usize,
    },
    /// Each command a mean and `harmonics` sine–cosine pairs of the horizon's fundamental.
    Sinusoids {
        /// Number of harmonics.
        harmonics: usize,
    },
}

impl Family {
    /// Its name in tables: `pc-12/min`, `sin-4`.
    pub fn word(&self) -> String {
        match self {
            Family::PiecewiseConstant { per_minute } => format!("pc-{per_minute}/min"),
            Family::Sinusoids { harmonics } => format!("sin-{harmonics}"),
        }
    }
}

/// How hard to search: seeded random starts, then rounds of basin hopping from the best.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Search {
    /// Seeded random starts.
    pub starts: usize,
    /// Rounds of basin hopping.
    pub hops: usize,
    /// Seed of the starts (the hops use a stream of their own).
    pub seed: u64,
    /// The planning model's step, s ([`Predictor::step_s`]): also the servo's step and the
    /// finest segment a schedule can have. PANOC exploits the model's integration error, so a
    /// schedule's value is checked on the closed loop's integration ([`Extreme::truth_m`]).
    pub step_s: f64,
    /// PANOC's iteration budget per start and per hop.
    pub max_iterations: usize,
}

impl Search {
    /// `starts` seeded starts and `hops` rounds of basin hopping on the default planning model
    /// ([`Predictor::DEFAULT_STEP_S`]) with [`MAX_ITERATIONS`].
    pub fn new(starts: usize, hops: usize, seed: u64) -> Search {
        Search {
            starts,
            hops,
            seed,
            step_s: Predictor::DEFAULT_STEP_S,
            max_iterations: MAX_ITERATIONS,
        }
    }
}

/// One extreme asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reach {
    /// Horizon `T`, s.
    pub horizon_s: f64,
    /// Cross-stream start `x₀`, m.
    pub x0_m: f64,
    /// `+1` for the largest displacement, `−1` for the smallest.
    pub direction: f64,
}

/// The extreme found.
#[derive(Debug, Clone, PartialEq)]
pub struct Extreme {
    /// The best displacement `x(T) − x₀` over the starts, m.
    pub displacement_m: f64,
    /// The displacement each start ended at, m: the seeded starts in order, then the given
    /// schedule if any.
    pub per_start_m: Vec<f64>,
    /// Starts whose PANOC run met its tolerance (a run that ends on its iteration budget still
    /// gives a feasible schedule).
    pub converged: usize,
    /// PANOC iterations over all starts.
    pub iterations: usize,
    /// The best schedule's commands at each predictor step, rad.
    pub commands: Vec<[f64; 2]>,
    /// The best schedule's displacement integrated as the closed loop integrates its plant
    /// ([`replay`]), m: the value that counts, since the planning model's single step per
    /// sample is not exact.
    pub truth_m: f64,
}

/// An extreme reached by feedback: the model-predictive controller with `Θ` known, noise-free,
/// aiming [`FAR_M`] beyond the start in the direction asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct FeedbackExtreme {
    /// `x(T) − x₀` of the run's true trajectory, m.
    pub displacement_m: f64,
    /// The commands in force over each sample interval, rad.
    pub commands: Vec<[f64; 2]>,
    /// `x(t_k) − x₀` of the true trajectory at each sample `t_k = k Δt`, m.
    pub trajectory_m: Vec<f64>,
    /// `|ṗ − u(p)|`, the drifter's speed through the water, at each sample, m/s.
    pub relative_speed_m_s: Vec<f64>,
}

/// How far beyond the start the feedback extreme aims, m: far enough that the target is never
/// reached, so the controller pushes for the whole horizon.
pub const FAR_M: f64 = 100.0;

/// The displacement `x(T) − x₀` of `commands` (one per sample interval of `dt`) from `start`,
/// with the servo stepped and the plant integrated as in the closed loop
/// ([`super::closed_loop::advance`]).
pub fn replay(
    scenario: &Scenario,
    servo: Servo,
    start: Point,
    commands: &[[f64; 2]],
    dt: f64,
) -> Result<f64, IdentifyError> {
    let drifter = scenario.drifter();
    let (mut x, mut phi) = start;
    for (k, c) in commands.iter().enumerate() {
        let t = k as f64 * dt;
        let next = servo.step(phi, *c, dt);
        x = super::closed_loop::advance(&drifter, &scenario.flow, &x, (t, t + dt), (phi, next))?;
        phi = next;
    }
    Ok(x[0] - start.0[0])
}

/// The extreme of `reach` reached by feedback ([`FeedbackExtreme`]), the controller tuned by
/// `tuning` (its re-plan cadence is the schedule's richness).
pub fn by_feedback(
    scenario: &Scenario,
    servo: Servo,
    reach: Reach,
    tuning: super::mpc::MpcTuning,
) -> Result<FeedbackExtreme, IdentifyError> {
    use super::closed_loop::{run, ThetaSource};
    let mut s = scenario.clone();
    s.initial.position_m[0] = reach.x0_m;
    let (_, angles) = start_of(&s, reach.x0_m);
    let star = s.drifter().theta_star();
    let target = reach.x0_m + reach.direction * FAR_M;
    let mut mpc = super::mpc::Mpc::new(&s, servo, &star, target, tuning)
        .ok_or(IdentifyError::RecordLength(reach.horizon_s))?;
    let r = run(&s, &mut mpc, servo, ThetaSource::Oracle, None, angles, reach.horizon_s)?;
    let end = r.truth.last().map_or(reach.x0_m, |x| x[0]);
    Ok(FeedbackExtreme {
        displacement_m: end - reach.x0_m,
        commands: r.commands[..r.commands.len() - 1].to_vec(),
        trajectory_m: r.truth.iter().map(|x| x[0] - reach.x0_m).collect(),
        relative_speed_m_s: r
            .truth
            .iter()
            .map(|x| {
                use crate::flow::Flow;
                let u = s.flow.velocity(&crate::plane::V2::new(x[0], x[1]));
                (x[2] - u.x).hypot(x[3] - u.y)
            })
            .collect(),
    })
}

/// Minus the displacement in the direction asked for.
#[derive(Clone, Copy)]
struct Displacement {
    x0: f64,
    direction: f64,
}

impl Objective for Displacement {
    fn stage(&self, _k: usize, _p: &Point) -> f64 {
        0.0
    }
    fn terminal(&self, p: &Point) -> f64 {
        -self.direction * (p.0[0] - self.x0)
    }
    fn stage_gradient(&self, _k: usize, _p: &Point) -> Option<[f64; 6]> {
        Some([0.0; 6])
    }
    fn terminal_gradient(&self, _p: &Point) -> Option<[f64; 6]> {
        Some([-self.direction, 0.0, 0.0, 0.0, 0.0, 0.0])
    }
}

/// The start of a reachability problem: the scenario's initial state at `x₀`, the rudders at its
/// input's angles at `t = 0`.
pub fn start_of(scenario: &Scenario, x0_m: f64) -> Point {
    let i = &scenario.initial;
    let x = [
        x0_m,
        i.position_m[1],
        i.velocity_m_s[0],
        i.velocity_m_s[1],
        i.heading_rad,
        i.angular_velocity_rad_s,
    ];
    (x, [scenario.input.angle(0, 0.0), scenario.input.angle(1, 0.0)])
}

/// The extreme of `reach` over `family`, from `search_by.starts` seeded random starts
/// and, for a piecewise-constant family, from `warm` (commands at each predictor step, as in
/// [`Extreme::commands`]; its value at each segment's start is taken), then `search_by.hops` rounds of
/// basin hopping from the best.
pub fn extreme(
    scenario: &Scenario,
    servo: Servo,
    family: Family,
    reach: Reach,
    search_by: Search,
    warm: Option<&[[f64; 2]]>,
) -> Result<Extreme, IdentifyError> {
    let Search { starts, hops, seed, step_s, max_iterations } = search_by;
    scenario.validate()?;
    if !(step_s > 0.0 && step_s.is_finite()) {
        return Err(crate::scenario::ScenarioError::Invalid {
            field: "search.step_s".into(),
            message: format!(
                "the planning model's step must be positive and finite, got {step_s} s"
            ),
        }
        .into());
    }
    let predictor = Predictor::new(scenario, &scenario.drifter().theta_star(), servo, step_s)
        .ok_or(IdentifyError::RecordLength(reach.horizon_s))?;
    let steps = (reach.horizon_s / predictor.step_s).round() as usize;
    if steps == 0 || !reach.horizon_s.is_finite() {
        return Err(IdentifyError::RecordLength(reach.horizon_s));
    }
    let start = start_of(scenario, reach.x0_m);
    let objective = Displacement { x0: reach.x0_m, direction: reach.direction };
    let limits = servo.limits_rad;
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    match family {
        Family::PiecewiseConstant { per_minute } => {
            let segments = ((reach.horizon_s / 60.0 * per_minute as f64).round() as usize).max(1);
            let schedule = PiecewiseConstant {
                segments,
                steps_per_segment: steps.div_ceil(segments),
                limits_rad: limits,
            };
            let mut guesses: Vec<_> = (0..starts).map(|_| draw(&schedule, &mut rng)).collect();
            if let Some(w) = warm {
                guesses.push(
                    (0..segments)
                        .flat_map(|j| w[(j * schedule.steps_per_segment).min(w.len() - 1)])
                        .collect(),
                );
            }
            let shooting = Shooting { predictor: &predictor, start, schedule, objective, steps };
            let mut e = search(&shooting, guesses, hops, seed ^ HOP_STREAM, max_iterations);
            e.truth_m = replay(scenario, servo, start, &e.commands, predictor.step_s)?;
            Ok(e)
        }
        Family::Sinusoids { harmonics } => {
            let schedule = Sinusoids {
                harmonics,
                period_s: reach.horizon_s,
                step_s: predictor.step_s,
                limits_rad: limits,
            };
            let guesses = (0..starts).map(|_| draw(&schedule, &mut rng)).collect();
            let shooting = Shooting { predictor: &predictor, start, schedule, objective, steps };
            let mut e = search(&shooting, guesses, hops, seed ^ HOP_STREAM, max_iterations);
            e.truth_m = replay(scenario, servo, start, &e.commands, predictor.step_s)?;
            Ok(e)
        }
    }
}

/// `commands` held over intervals of `from_s` seconds, read at every step of `to_s` seconds
/// over `horizon_s` (the last one held beyond its end): a closed-loop run's commands (one per
/// sample interval) as the warm start of a search on a planning model of another step.
pub fn resample(commands: &[[f64; 2]], from_s: f64, to_s: f64, horizon_s: f64) -> Vec<[f64; 2]> {
    let steps = (horizon_s / to_s).round() as usize;
    (0..steps)
        .filter_map(|k| {
            // The interval holding the step's start; the small margin keeps a start that falls
            // on an interval's boundary in the interval it opens.
            let j = ((k as f64 * to_s + 1e-9 * to_s) / from_s).floor() as usize;
            commands.get(j.min(commands.len().saturating_sub(1))).copied()
        })
        .collect()
}

/// Uniform in the family's box.
fn draw<S: Schedule>(schedule: &S, rng: &mut Pcg64Mcg) -> Vec<f64> {
    let (lower, upper) = schedule.bounds();
    lower
        .iter()
        .zip(&upper)
        .map(|(lo, hi)| lo + (hi - lo) * (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
        .collect()
}

/// PANOC from each guess, in parallel; the best.
fn search<S: Schedule + Sync>(
    shooting: &Shooting<'_, S, Displacement>,
    guesses: Vec<Vec<f64>>,
    hops: usize,
    hop_seed: u64,
    max_iterations: usize,
) -> Extreme {
    use rayon::prelude::*;
    let direction = shooting.objective.direction;
    let solved: Vec<_> = guesses
        .into_par_iter()
        .map(|mut u| {
            let solution = shooting.minimise(&mut u, TOLERANCE, max_iterations);
            (-shooting.cost(&u), solution, u)
        })
        .collect();
    let best = solved.iter().max_by(|a, b| a.0.total_cmp(&b.0)).expect("at least one start");
    // Monotonic basin hopping from the best start: perturb every parameter, re-solve, keep the
    // better; `HOP_BATCH` perturbations per round, in parallel.
    let (lower, upper) = shooting.schedule.bounds();
    let mut rng = Pcg64Mcg::seed_from_u64(hop_seed);
    let mut current = (best.0, best.2.clone());
    let mut iterations: usize = solved.iter().map(|s| s.1.iterations).sum();
    for _ in 0..hops {
        let batch: Vec<Vec<f64>> = (0..HOP_BATCH)
            .map(|_| {
                current
                    .1
                    .iter()
                    .zip(lower.iter().zip(&upper))
                    .map(|(x, (lo, hi))| {
                        let r = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                        (x + HOP_RAD * (2.0 * r - 1.0)).clamp(*lo, *hi)
                    })
                    .collect()
            })
            .collect();
        let hopped: Vec<_> = batch
            .into_par_iter()
            .map(|mut u| {
                let solution = shooting.minimise(&mut u, TOLERANCE, max_iterations);
                (-shooting.cost(&u), solution.iterations, u)
            })
            .collect();
        for (value, its, u) in hopped {
            iterations += its;
            if value > current.0 {
                current = (value, u);
            }
        }
    }
    Extreme {
        displacement_m: direction * current.0,
        per_start_m: solved.iter().map(|s| direction * s.0).collect(),
        converged: solved.iter().filter(|s| s.1.converged).count(),
        iterations,
        commands: (0..shooting.steps).map(|k| shooting.schedule.command(&current.1, k)).collect(),
        truth_m: f64::NAN,
    }
}
