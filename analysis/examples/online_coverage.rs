//! A larger coverage check of the moving-horizon estimator than the online study's 400 records
//! per case: `cargo run --release -p drifter-analysis --example online_coverage -- N CASE...`
//! runs `mhe` on N records of each case (GNSS/IMU at 10 Hz, default noise, 30 s, from the grid
//! corner) and prints how often its 95 % ellipse covered Θ* at 30 s, with Wilson's 95 % interval,
//! and the mean normalised error. The records come from their own seed stream
//! (`online-coverage-check`, per case), independent of the online study's.

use drifter::identify::{simulate_record, OnlineKind};
use drifter::scenario::{Case, Scenario};
use drifter_analysis::seeds::Stream;
use drifter_analysis::studies::online::Sensor;
use rayon::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n: u64 = args[0].parse().unwrap();
    let cases: Vec<Case> = args[1..].iter().map(|c| c.parse().unwrap()).collect();
    for case in cases {
        let s = Scenario::paper(case);
        let star = s.theta_star();
        let t0 = std::time::Instant::now();
        let out: Vec<(bool, f64)> = (0..n)
            .into_par_iter()
            .filter_map(|k| {
                let mut noise = Sensor::Full.noise(1.0);
                noise.seed = Stream::new("online-coverage-check").case(case.name()).seed(k);
                let record = simulate_record(&s, &noise, Sensor::Full.measured(), 30.0).ok()?;
                let tr = OnlineKind::Mhe.run(&s, &record, &s.initial_estimate()).ok()?;
                let (th, p) = (*tr.theta.last()?, *tr.covariance.last()?);
                let e = th - star;
                let d2 = (e.transpose() * p.try_inverse()? * e)[0];
                Some((d2 <= 5.991464547107979, d2))
            })
            .collect();
        let m = out.len() as f64;
        let c = out.iter().filter(|o| o.0).count() as f64;
        let nees = out.iter().map(|o| o.1).sum::<f64>() / m;
        let p = c / m;
        let z = 1.959964f64;
        let centre = (p + z * z / (2.0 * m)) / (1.0 + z * z / m);
        let half = z * (p * (1.0 - p) / m + z * z / (4.0 * m * m)).sqrt() / (1.0 + z * z / m);
        println!(
            "{}: {} of {} covered = {:.1} % [{:.1}, {:.1}], NEES {:.3}, {:.0} s",
            case.name(),
            c,
            m,
            100.0 * p,
            100.0 * (centre - half),
            100.0 * (centre + half),
            nees,
            t0.elapsed().as_secs_f64()
        );
    }
}
