//! The closed loop of `src/control/`: the servo, and the replay of a run from its logged angles.

use drifter::control::closed_loop::{run, Servo, ThetaSource};
use drifter::control::lateral::LaneRule;
use drifter::identify::{simulate_record_at, Measured, OnlineKind};
use drifter::measurement::Sampled;
use drifter::scenario::{Case, Scenario};
use proptest::prelude::*;

proptest! {
    /// The servo never leaves its limits and never moves faster than its slew rate: both are
    /// what a real servo enforces, so a controller must not be credited with more.
    #[test]
    fn the_servo_keeps_its_limits_and_its_slew_rate(
        phi in prop::array::uniform2(0.0..std::f64::consts::PI),
        command in prop::array::uniform2(-1.0..4.5f64),
        slew in 0.01..5.0f64,
        dt in 0.01..1.0f64,
    ) {
        let servo = Servo { limits_rad: [0.0, std::f64::consts::PI], slew_rad_s: slew };
        let next = servo.step(phi, command, dt);
        for i in 0..2 {
            prop_assert!((0.0..=std::f64::consts::PI).contains(&next[i]));
            prop_assert!((next[i] - phi[i]).abs() <= slew * dt + 1e-12);
        }
    }
}

/// A closed-loop run's logged angles, read back as a tabulated input (linear between rows) and
/// integrated by the adaptive integrator at the scenario's tolerances, reproduce its logged true
/// trajectory: the log holds exactly what the plant felt.
#[test]
fn a_closed_loop_run_replays_from_its_logged_angles_to_a_micrometre() {
    let s = Scenario::paper(Case::ParabolicConstant);
    let servo = Servo { limits_rad: s.rudder_limits_rad, slew_rad_s: 1.0 };
    let mut rule = LaneRule {
        target_x_m: 0.003,
        band_m: 0.001,
        push_plus: [1.41, 0.42],
        push_minus: [2.51, 1.83],
        hold: [0.0, 0.0],
        period_s: 1.0,
    };
    let theta = ThetaSource::Adaptive(OnlineKind::Ukf);
    let r = run(&s, &mut rule, servo, theta, Some(Sampled::gnss_imu(8)), [0.0, 0.0], 30.0).unwrap();
    assert_eq!(r.t.len(), 301);
    let switches = r.commands.windows(2).filter(|w| w[0] != w[1]).count();
    assert!(switches >= 2, "the rule switched {switches} times: the replay must cover corners");
    let mut replay = s.clone();
    replay.input = r.replay_input();
    let truth =
        simulate_record_at(&replay, &Sampled::gnss_imu(0).scaled(0.0), Measured::ALL, &r.t[1..])
            .unwrap();
    let worst = truth
        .z
        .iter()
        .zip(&r.truth[1..])
        .map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "replayed positions differ by {worst:e} m");
    // The estimator in the loop read the loop's measurement under the loop's angles: it moved
    // off its start to within four standard deviations of its own of Θ*.
    assert!((r.theta[300] - s.initial_estimate()).norm() > 0.1);
    let error = (r.theta[300] - s.drifter().theta_star()).norm();
    let sd = r.covariance[300].trace().sqrt();
    assert!(error < 4.0 * sd, "Θ̂ is {error} from Θ* against a standard deviation of {sd}");
    // The controller read a filtered state, closer to the truth than the measurement.
    let rms =
        |f: &dyn Fn(usize) -> f64| ((1..=300).map(|k| f(k).powi(2)).sum::<f64>() / 300.0).sqrt();
    let filtered = rms(&|k| r.state[k][0] - r.truth[k][0]);
    let measured = rms(&|k| r.z[k][0] - r.truth[k][0]);
    assert!(filtered < 0.5 * measured, "filtered {filtered} m against measured {measured} m");
}

/// The model-predictive controller with Θ known moves the drifter 0.3 m across the parabolic
/// flow and holds it there: noise-free, within 0.1 m from 20 s to the end of a 40-s record.
/// (The reachable set from the centreline is wider than a metre a minute; a controller that
/// did not plan, or planned with a wrong model of the servo, would not hold the lane.)
#[test]
fn the_model_predictive_controller_changes_lane_and_holds_it() {
    use drifter::control::mpc::{Mpc, MpcTuning};
    use drifter::input::RudderInput;
    let s = Scenario::paper(Case::ParabolicConstant);
    let servo = Servo { limits_rad: s.rudder_limits_rad, slew_rad_s: 1.0 };
    let star = s.drifter().theta_star();
    let mut mpc = Mpc::new(&s, servo, &star, 0.3, MpcTuning::DEFAULT).unwrap();
    let start = [s.input.angle(0, 0.0), s.input.angle(1, 0.0)];
    let r = run(&s, &mut mpc, servo, ThetaSource::Oracle, None, start, 40.0).unwrap();
    let worst = r.truth[200..].iter().map(|x| (x[0] - 0.3).abs()).fold(0.0, f64::max);
    assert!(worst < 0.1, "the drifter strayed {worst} m from the lane after 20 s");
    // Every command is inside the limits and every angle moved no faster than the servo allows.
    for w in r.angles.windows(2) {
        for (a, b) in w[0].iter().zip(&w[1]) {
            assert!((b - a).abs() <= 0.1 * servo.slew_rad_s + 1e-12);
            assert!(*b >= s.rudder_limits_rad[0] && *b <= s.rudder_limits_rad[1]);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]
    /// PANOC descends on its forward–backward envelope, not on the cost: a shooting solve must
    /// still never hand back a schedule that costs more than the one it was given, or a warm
    /// start could be made worse by re-planning.
    #[test]
    fn a_shooting_solve_never_returns_a_worse_schedule(
        u in prop::collection::vec(0.0..std::f64::consts::PI, 8),
        target in -1.0..1.0f64,
    ) {
        use drifter::control::prediction::{Point, Predictor};
        use drifter::control::shooting::{Objective, PiecewiseConstant, Shooting};
        struct Track(f64);
        impl Objective for Track {
            fn stage(&self, _k: usize, p: &Point) -> f64 { (p.0[0] - self.0).powi(2) }
            fn terminal(&self, _p: &Point) -> f64 { 0.0 }
        }
        let s = Scenario::paper(Case::ParabolicConstant);
        let servo = Servo { limits_rad: s.rudder_limits_rad, slew_rad_s: 1.0 };
        let p = Predictor::new(&s, &s.drifter().theta_star(), servo, 0.2).unwrap();
        let schedule = PiecewiseConstant { segments: 4, steps_per_segment: 10, limits_rad: s.rudder_limits_rad };
        let shooting = Shooting { predictor: &p, start: ([0.0; 6], [1.5, 1.6]), schedule, objective: Track(target), steps: 40 };
        let before = shooting.cost(&u);
        let mut v = u.clone();
        let solution = shooting.minimise(&mut v, 1e-6, 5);
        prop_assert!(solution.cost <= before, "{} > {}", solution.cost, before);
        prop_assert!((shooting.cost(&v) - solution.cost).abs() <= 1e-12 * before.max(1.0));
    }
}

/// The same controller turns the drifter to a heading of 45° and holds it within 5° from 30 s to
/// the end of a 90-s record, noise-free, in both flows (in the uniform flow it settles by about
/// 21 s: its end cost counts the turn rate left, so it turns no faster than it can stop while the
/// drifter still moves through the water, and then holds long after that speed is spent).
#[test]
fn the_model_predictive_controller_turns_to_a_heading_and_holds_it() {
    use drifter::control::mpc::{Mpc, MpcTuning};
    use drifter::input::RudderInput;
    for case in [Case::ParabolicConstant, Case::UniformConstant] {
        let s = Scenario::paper(case);
        let servo = Servo { limits_rad: s.rudder_limits_rad, slew_rad_s: 1.0 };
        let star = s.drifter().theta_star();
        let mut mpc = Mpc::new(&s, servo, &star, 0.0, MpcTuning::DEFAULT).unwrap();
        let target = std::f64::consts::FRAC_PI_4;
        mpc.target_heading_rad = Some(target);
        let start = [s.input.angle(0, 0.0), s.input.angle(1, 0.0)];
        let r = run(&s, &mut mpc, servo, ThetaSource::Oracle, None, start, 90.0).unwrap();
        let worst = r.truth[300..].iter().map(|x| (x[4] - target).abs()).fold(0.0, f64::max);
        assert!(worst < 5f64.to_radians(), "{}: {worst} rad off after 30 s", s.name);
    }
}

/// A refinement warm-started from a schedule can only report that schedule or a better one: the
/// search keeps its start when PANOC ends worse, and the warm start, resampled onto the planning
/// model's finer step, is the same schedule.
#[test]
fn a_refinement_from_a_schedule_is_at_least_as_good_as_the_schedule() {
    use drifter::control::reachable::{extreme, resample, start_of, Family, Reach, Search};
    let s = Scenario::paper(Case::UniformConstant);
    let servo = Servo { limits_rad: s.rudder_limits_rad, slew_rad_s: 1.0 };
    let horizon_s = 10.0;
    // One command a second (the loop's 0.1-s intervals), alternating between two pairs.
    let commands: Vec<[f64; 2]> =
        (0..100).map(|k| if (k / 10) % 2 == 0 { [0.5, 2.5] } else { [2.0, 1.0] }).collect();
    let fine = resample(&commands, 0.1, 0.05, horizon_s);
    assert_eq!(fine.len(), 200);
    assert!(fine.chunks(2).zip(&commands).all(|(pair, c)| pair[0] == *c && pair[1] == *c));
    let reach = Reach { horizon_s, x0_m: 0.0, direction: 1.0 };
    let given =
        drifter::control::reachable::replay(&s, servo, start_of(&s, 0.0), &fine, 0.05).unwrap();
    let search = Search { step_s: 0.05, max_iterations: 5, ..Search::new(0, 0, 0) };
    let family = Family::PiecewiseConstant { per_minute: 60 };
    let e = extreme(&s, servo, family, reach, search, Some(&fine)).unwrap();
    assert!(e.displacement_m >= given - 0.01, "{} against {given}", e.displacement_m);
    assert_eq!(e.commands.len(), 200);
    // A planning step that is not positive is refused, by name.
    let bad = Search { step_s: 0.0, ..search };
    let err = extreme(&s, servo, family, reach, bad, Some(&fine)).unwrap_err().to_string();
    assert!(err.contains("search.step_s"), "{err}");
}
