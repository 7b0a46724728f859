//! The moving-horizon estimator against the batch MLE on long tracks:
//! `cargo run --release --example mhe_long_track -- LENGTH_S...` simulates four
//! parabolic-sinusoidal tracks of each length (default noise, seeds 7000–7003 of
//! `Sampled::gnss_imu`), runs `mhe` over each from the grid corner, fits the batch MLE of the
//! whole track from the MHE's end (tolerance 1e-10), and prints the Mahalanobis distance² of
//! their difference in the MHE's covariance, each one's distance² from Θ*, the ratio of their
//! standard deviations and the MHE's wall time.

use drifter::identify::{mle, simulate_record, Measured, Nuisance, OnlineKind};
use drifter::measurement::Sampled;
use drifter::scenario::{Case, Scenario};
use rayon::prelude::*;

fn main() {
    let s = Scenario::paper(Case::ParabolicSinusoidal);
    let star = s.theta_star();
    let lengths: Vec<f64> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let jobs: Vec<(f64, u64)> =
        lengths.iter().flat_map(|&l| (0..4u64).map(move |k| (l, 7000 + k))).collect();
    let out: Vec<String> = jobs
        .par_iter()
        .map(|&(len, seed)| {
            let noise = Sampled::gnss_imu(seed);
            let record = simulate_record(&s, &noise, Measured::ALL, len).unwrap();
            let t = std::time::Instant::now();
            let tr = OnlineKind::Mhe.run(&s, &record, &s.initial_estimate()).unwrap();
            let wall = t.elapsed().as_secs_f64();
            let on = *tr.theta.last().unwrap();
            let p = *tr.covariance.last().unwrap();
            let fit = mle::fit_with_tolerance(&s, &record, &on, Nuisance::NONE, 1e-10).unwrap();
            let q = fit.covariance.unwrap();
            let m = |d: drifter::plane::V2, c: nalgebra::Matrix2<f64>| {
                (d.transpose() * c.try_inverse().unwrap() * d)[0]
            };
            format!(
                "len {len:6.0} seed {seed}: d2(mhe-mle|P) {:8.2}  d2(mhe-truth|P) {:8.2}  d2(mle-truth|Q) {:8.2}  sqrt(trP)/sqrt(trQ) {:.3}  mhe {wall:.1} s",
                m(on - fit.theta, p),
                m(on - star, p),
                m(fit.theta - star, q),
                p.trace().sqrt() / q.trace().sqrt()
            )
        })
        .collect();
    for l in out {
        println!("{l}");
    }
}
