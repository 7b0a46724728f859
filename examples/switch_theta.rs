//! How much of the adaptive lane change's delay the first seconds cause
//! (`cargo run --release --example switch_theta`): on the same eight seeded records
//! (`Sampled::gnss_imu(11..19)`, 0 → −1 m in the parabolic flow, 180 s), the MPC plans with the
//! UKF's Θ̂ until τ and with Θ* after it (τ = 0, 1 s, never), or holds the rudders for the first
//! 1 or 2 s and then plans with Θ̂ (printed as τ = −1, −2), or plans with Θ̂ throughout but
//! starts a re-plan cold whenever Θ̂ has moved by more than 3 standard deviations since the last
//! one (printed as τ = 103); the oracle loop for reference. Prints the median time to enter and
//! stay within 0.1 m of the lane, and every run's.
use drifter::control::closed_loop::{run, Controller, Observation, Servo, ThetaSource};
use drifter::control::mpc::{Mpc, MpcTuning};
use drifter::identify::online::Estimate;
use drifter::identify::OnlineKind;
use drifter::input::RudderInput;
use drifter::measurement::Sampled;
use drifter::scenario::{Case, Scenario};
use rayon::prelude::*;

struct SwitchAt {
    inner: Mpc,
    tau: f64,
    star: drifter::plane::V2,
    /// Re-plan cold when Θ̂ has moved by more than this (Mahalanobis distance in the present P)
    /// since the last plan (0: never).
    cold_above: f64,
    last: Option<drifter::plane::V2>,
}

impl Controller for SwitchAt {
    fn period_s(&self) -> f64 {
        self.inner.period_s()
    }
    fn command(&mut self, t: f64, observed: &Observation, estimate: &Estimate) -> [f64; 2] {
        if self.cold_above > 0.0 {
            if let Some(last) = self.last {
                let d = estimate.theta - last;
                let inv = estimate.covariance.try_inverse().unwrap_or(nalgebra::Matrix2::zeros());
                if (d.transpose() * inv * d)[0].sqrt() > self.cold_above {
                    self.inner.forget_plan();
                }
            }
            self.last = Some(estimate.theta);
            return self.inner.command(t, observed, estimate);
        }
        if self.tau < 0.0 {
            // Hold the rudders for the first -tau s, then plan with the estimate.
            if t < -self.tau {
                return observed.angles;
            }
            return self.inner.command(t, observed, estimate);
        }
        if t >= self.tau {
            let e = Estimate { theta: self.star, covariance: nalgebra::Matrix2::zeros() };
            self.inner.command(t, observed, &e)
        } else {
            self.inner.command(t, observed, estimate)
        }
    }
}

fn main() {
    let s = Scenario::paper(Case::ParabolicConstant);
    let star = s.theta_star();
    let target = -1.0;
    let servo = Servo { limits_rad: s.rudder_limits_rad, slew_rad_s: 1.0 };
    let start = [s.input.angle(0, 0.0), s.input.angle(1, 0.0)];
    let taus = [0.0, 1.0, f64::INFINITY, -1.0, -2.0, 103.0];
    let jobs: Vec<(usize, u64)> =
        (0..=taus.len()).flat_map(|i| (11..19u64).map(move |k| (i, k))).collect();
    let out: Vec<(usize, u64, f64)> = jobs
        .par_iter()
        .map(|&(i, seed)| {
            let noise = Sampled::gnss_imu(seed);
            let r = if i == taus.len() {
                let mut mpc = Mpc::new(&s, servo, &star, target, MpcTuning::DEFAULT).unwrap();
                run(&s, &mut mpc, servo, ThetaSource::Oracle, Some(noise), start, 180.0)
            } else {
                let inner =
                    Mpc::new(&s, servo, &s.initial_estimate(), target, MpcTuning::DEFAULT).unwrap();
                let (tau, cold_above) = if taus[i] > 100.0 && taus[i].is_finite() {
                    (f64::INFINITY, taus[i] - 100.0)
                } else {
                    (taus[i], 0.0)
                };
                let mut c = SwitchAt { inner, tau, star, cold_above, last: None };
                let theta = ThetaSource::Adaptive(OnlineKind::Ukf);
                run(&s, &mut c, servo, theta, Some(noise), start, 180.0)
            }
            .unwrap();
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
            (i, seed, enter)
        })
        .collect();
    for i in 0..=taus.len() {
        let mut v: Vec<f64> = out.iter().filter(|o| o.0 == i).map(|o| o.2).collect();
        v.sort_by(f64::total_cmp);
        let name = if i == taus.len() { "oracle".to_string() } else { format!("tau {}", taus[i]) };
        let med = 0.5 * (v[3] + v[4]);
        println!("{name}: median {med:.1} s; {:?}", v);
    }
}
