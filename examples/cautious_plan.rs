//! Where the cautious plan's gain comes from (`cargo run --release --example cautious_plan --
//! SEEDS`): on the same seeded records (`Sampled::gnss_imu(600..600 + SEEDS)`, 12 by default)
//! of each lane change in the parabolic flow (180 s), the MPC with Θ*, with the UKF's Θ̂
//! (certainty equivalence), with Θ̂ and a plan over its sigma points while √tr P_Θ > 0.03 1/m
//! (`Mpc::cautious_above`), and with the same sigma points but centred on Θ* (the UKF's
//! covariance kept). Prints each variant's median time to enter and stay within 0.1 m of the
//! lane and its ratio to Θ*'s.
use drifter::control::closed_loop::{run, Controller, Observation, Servo, ThetaSource};
use drifter::control::mpc::{Mpc, MpcTuning};
use drifter::identify::online::Estimate;
use drifter::identify::OnlineKind;
use drifter::input::RudderInput;
use drifter::measurement::Sampled;
use drifter::scenario::{Case, Scenario};
use rayon::prelude::*;

/// Plans with Θ* but the loop estimator's covariance (the cautious plan around the truth).
struct AroundTruth {
    inner: Mpc,
    star: drifter::plane::V2,
}

impl Controller for AroundTruth {
    fn period_s(&self) -> f64 {
        self.inner.period_s()
    }
    fn command(&mut self, t: f64, observed: &Observation, estimate: &Estimate) -> [f64; 2] {
        let e = Estimate { theta: self.star, covariance: estimate.covariance };
        self.inner.command(t, observed, &e)
    }
}

fn main() {
    let seeds: u64 = std::env::args().nth(1).map_or(12, |a| a.parse().unwrap());
    let tasks = [(0.0, 0.5), (0.0, -0.5), (0.0, 1.0), (0.0, -1.0), (1.0, 0.0)];
    // (name, gate on sqrt tr P, hold s); gate < 0: oracle
    // (name, cautious above √tr P (∞: never; < 0: the oracle), 1: centred on Θ*)
    let variants: [(&str, f64, f64); 4] = [
        ("oracle", -1.0, 0.0),
        ("adaptive", f64::INFINITY, 0.0),
        ("cautious>0.03", 0.03, 0.0),
        ("cautious around truth", 0.03, 1.0),
    ];
    let jobs: Vec<(usize, usize, u64)> = (0..tasks.len())
        .flat_map(|a| {
            (0..variants.len()).flat_map(move |v| (0..seeds).map(move |k| (a, v, 600 + k)))
        })
        .collect();
    let out: Vec<(usize, usize, f64)> = jobs
        .par_iter()
        .map(|&(a, v, seed)| {
            let (x0, target) = tasks[a];
            let mut s = Scenario::paper(Case::ParabolicConstant);
            s.initial.position_m[0] = x0;
            let star = s.drifter().theta_star();
            let servo = Servo { limits_rad: s.rudder_limits_rad, slew_rad_s: 1.0 };
            let start = [s.input.angle(0, 0.0), s.input.angle(1, 0.0)];
            let noise = Some(Sampled::gnss_imu(seed));
            let (_, gate, hold) = variants[v];
            let (r, opened) = if gate < 0.0 {
                let mut mpc = Mpc::new(&s, servo, &star, target, MpcTuning::DEFAULT).unwrap();
                (run(&s, &mut mpc, servo, ThetaSource::Oracle, noise, start, 180.0).unwrap(), 0.0)
            } else {
                let mut inner =
                    Mpc::new(&s, servo, &s.initial_estimate(), target, MpcTuning::DEFAULT).unwrap();
                if gate.is_finite() {
                    inner.cautious_above = Some(gate);
                }
                let r = if hold > 0.0 {
                    let mut c = AroundTruth { inner, star };
                    run(
                        &s,
                        &mut c,
                        servo,
                        ThetaSource::Adaptive(OnlineKind::Ukf),
                        noise,
                        start,
                        180.0,
                    )
                    .unwrap()
                } else {
                    run(
                        &s,
                        &mut inner,
                        servo,
                        ThetaSource::Adaptive(OnlineKind::Ukf),
                        noise,
                        start,
                        180.0,
                    )
                    .unwrap()
                };
                (r, 0.0)
            };
            let mut enter = f64::NAN;
            for (t, x) in r.t.iter().zip(&r.truth) {
                if (x[0] - target).abs() <= 0.1 {
                    if enter.is_nan() {
                        enter = *t;
                    }
                } else {
                    enter = f64::NAN;
                }
            }
            if enter.is_nan() {
                enter = 180.0;
            }
            let _ = opened;
            (a, v, enter)
        })
        .collect();
    let med = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    for (a, (x0, target)) in tasks.iter().enumerate() {
        let oracle = med(out.iter().filter(|o| o.0 == a && o.1 == 0).map(|o| o.2).collect());
        let mut line = format!("{x0} -> {target:+}: oracle {oracle:.1}");
        for (v, variant) in variants.iter().enumerate().skip(1) {
            let m = med(out.iter().filter(|o| o.0 == a && o.1 == v).map(|o| o.2).collect());
            line += &format!(" | {} {m:.1} ({:.2}x)", variant.0, m / oracle);
        }
        println!("{line}");
    }
}
