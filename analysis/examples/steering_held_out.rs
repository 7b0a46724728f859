//! Lane changes on drifters the controller was not tuned on: the held-out family of
//! `studies::validation::family` (its parabolic-flow members, each with its own rudders, river
//! speed and width), from the centreline to ±0.5 m, by the MPC with Θ known (oracle), fixed at
//! the member's nominal Θ (what its user writes, 0.6–1.5 × off per rudder), and estimated in the
//! loop from that nominal Θ (certainty equivalence and the cautious plan, the UKF as in the
//! steering study). `cargo run -p drifter-analysis --example steering_held_out -- MEMBERS SEEDS`
//! prints, per member and lane, the median time to stay within 0.1 m of the lane over SEEDS
//! seeded records (stream `steering-held-out`, per member, lane and source; 180 s, a run that
//! never enters counts as 180 s), and the ratio of each source's median to the oracle's.

use drifter::control::closed_loop::{run, ThetaSource};
use drifter::control::mpc::{Mpc, MpcTuning};
use drifter::identify::OnlineKind;
use drifter::input::RudderInput;
use drifter::measurement::Sampled;
use drifter_analysis::seeds::Stream;
use drifter_analysis::studies::steering::{CAUTIOUS_ABOVE, LANE_TOLERANCE_M, SLEW_RAD_S};
use drifter_analysis::studies::validation::family::{member, Ranges};
use rayon::prelude::*;

const HORIZON_S: f64 = 180.0;
const SOURCES: [&str; 4] = ["oracle", "fixed", "adaptive", "cautious"];

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().unwrap()).collect();
    let (members, seeds) = (args[0], args[1] as u64);
    let chosen: Vec<_> = (0..)
        .map(|i| member(i, &Ranges::SUITE).unwrap())
        .filter(|m| m.flow == "parabolic")
        .take(members)
        .collect();
    let mut jobs = Vec::new();
    for m in &chosen {
        for target in [0.5, -0.5] {
            for source in SOURCES {
                for k in 0..seeds {
                    jobs.push((m, target, source, k));
                }
            }
        }
    }
    let times: Vec<f64> = jobs
        .par_iter()
        .map(|&(m, target, source, k)| {
            let mut s = m.truth.clone();
            s.initial.position_m[0] = 0.0;
            s.initial_estimate = m.nominal.initial_estimate;
            let star = s.drifter().theta_star();
            let nominal = s.initial_estimate();
            let servo = drifter::control::closed_loop::Servo {
                limits_rad: s.rudder_limits_rad,
                slew_rad_s: SLEW_RAD_S,
            };
            let theta0 = if source == "oracle" { star } else { nominal };
            let mut mpc = Mpc::new(&s, servo, &theta0, target, MpcTuning::DEFAULT).unwrap();
            if source == "cautious" {
                mpc.cautious_above = Some(CAUTIOUS_ABOVE);
            }
            let theta = match source {
                "oracle" => ThetaSource::Oracle,
                "fixed" => ThetaSource::Fixed(nominal),
                _ => ThetaSource::Adaptive(OnlineKind::Ukf),
            };
            let seed = Stream::new("steering-held-out")
                .case(&m.index.to_string())
                .case(&target.to_string())
                .case(source)
                .seed(k);
            let angles = [s.input.angle(0, 0.0), s.input.angle(1, 0.0)];
            let r = match run(
                &s,
                &mut mpc,
                servo,
                theta,
                Some(Sampled::gnss_imu(seed)),
                angles,
                HORIZON_S,
            ) {
                Ok(r) => r,
                Err(e) => {
                    // A run that fails counts as one that never entered, and says why.
                    eprintln!("member {} {target:+} {source} seed {k}: {e}", m.index);
                    return HORIZON_S;
                }
            };
            let out = r.truth.iter().rposition(|x| (x[0] - target).abs() > LANE_TOLERANCE_M);
            match out {
                None => 0.0,
                Some(i) if i + 1 < r.t.len() => r.t[i + 1],
                _ => HORIZON_S,
            }
        })
        .collect();
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    println!("member | half-width (m) | Θ* (1/m) | nominal Θ | lane | oracle (s) | fixed | adaptive | cautious | fixed/oracle | adaptive/oracle | cautious/oracle");
    let per = (seeds as usize) * SOURCES.len();
    for (i, m) in chosen.iter().enumerate() {
        let hw = match m.truth.flow {
            drifter::flow::FlowConfig::Parabolic(p) => 0.5 * p.width_m,
            _ => f64::NAN,
        };
        let star = m.truth.drifter().theta_star();
        for (j, target) in [0.5, -0.5].iter().enumerate() {
            let base = (2 * i + j) * per;
            let med: Vec<f64> = (0..SOURCES.len())
                .map(|q| {
                    median(
                        times[base + q * seeds as usize..base + (q + 1) * seeds as usize].to_vec(),
                    )
                })
                .collect();
            println!(
                "{} | {hw:.2} | ({:.2}, {:.2}) | ({:.2}, {:.2}) | {target:+} | {:.1} | {:.1} | {:.1} | {:.1} | {:.2} | {:.2} | {:.2}",
                m.index, star.x, star.y, m.nominal.initial_estimate[0], m.nominal.initial_estimate[1],
                med[0], med[1], med[2], med[3], med[1] / med[0], med[2] / med[0], med[3] / med[0]
            );
        }
    }
}
