//! Coverage of `mhe` and the batch MLE at a thousandth of the default noise on records of their
//! own seeds (`Sampled::gnss_imu(20000 + k)`): `cargo run --release --example quiet_coverage --
//! CASE N`.
use drifter::identify::{mle, simulate_record, Measured, Nuisance, OnlineKind};
use drifter::measurement::Sampled;
use drifter::scenario::{Case, Scenario};
use rayon::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let case = Case::ALL.into_iter().find(|c| c.name() == args[0]).unwrap();
    let n: u64 = args[1].parse().unwrap();
    let s = Scenario::paper(case);
    let star = s.theta_star();
    let out: Vec<(f64, f64)> = (0..n)
        .into_par_iter()
        .map(|k| {
            let noise = Sampled::gnss_imu(20000 + k).scaled(1e-3);
            let record = simulate_record(&s, &noise, Measured::ALL, 30.0).unwrap();
            let tr = OnlineKind::Mhe.run(&s, &record, &s.initial_estimate()).unwrap();
            let (th, p) = (*tr.theta.last().unwrap(), *tr.covariance.last().unwrap());
            let e = th - star;
            let d2 = (e.transpose() * p.try_inverse().unwrap() * e)[0];
            let fit = mle::fit_with_tolerance(&s, &record, &th, Nuisance::NONE, 1e-12).unwrap();
            let em = fit.theta - star;
            let d2m = (em.transpose() * fit.covariance.unwrap().try_inverse().unwrap() * em)[0];
            (d2, d2m)
        })
        .collect();
    let m = out.len() as f64;
    let chi = drifter::identify::CHI2_2_95;
    let c1 = out.iter().filter(|o| o.0 <= chi).count();
    let c2 = out.iter().filter(|o| o.1 <= chi).count();
    println!(
        "{} at 0.001 x, {n} records: mhe covers {c1} (NEES {:.2}), mle covers {c2} (NEES {:.2})",
        case.name(),
        out.iter().map(|o| o.0).sum::<f64>() / m,
        out.iter().map(|o| o.1).sum::<f64>() / m
    );
}
