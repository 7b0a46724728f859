//! Estimating Θ from a recorded track: simulated tracks round-trip through the file format and
//! the estimators with the coverage the MLE claims, lat/lon tracks agree with metre tracks, and
//! bad tracks are refused with the row and column named and nothing written.

use std::path::Path;
use std::process::Command;

use drifter::identify::Nuisance;
use drifter::measurement::Sampled;
use drifter::scenario::{Case, Scenario};
use drifter_analysis::io::track::{
    read_track, relocate, track_frame, write_track, HeadingConvention, PositionForm, TrackOptions,
};
use drifter_analysis::tools::estimation::{
    estimate, reading_error, record_of, simulate_track, Method, RudderInterpolation, RudderSource,
    Sampling, READING_TOLERANCE,
};
use rayon::prelude::*;

const OPTIONS: TrackOptions = TrackOptions {
    river_bearing_deg: 0.0,
    heading: HeadingConvention::Model,
    max_gap_s: 1.0,
    ignore_columns: false,
};

/// χ² quantile with 2 degrees of freedom at 95 %.
const CHI2_2_95: f64 = 5.991_464_547_107_979;

/// Seeds of the round trip, and the band its coverage must fall in (95 % ± 2.3 binomial
/// standard deviations of 400 seeds).
const SEEDS: u64 = 400;

fn sampling() -> Sampling {
    Sampling { horizon_s: 30.0, dropout: 0.0, jitter_s: 0.0 }
}

#[test]
fn round_trip_through_csv_covers_the_truth_in_92_5_to_97_5_percent_of_400_seeds() {
    let s = Scenario::paper(Case::UniformSinusoidal);
    let dir = tempfile::tempdir().unwrap();
    let covered: Vec<bool> = (0..SEEDS)
        .into_par_iter()
        .map(|seed| {
            let noise = Sampled::gnss_imu(seed);
            let track = simulate_track(&s, &noise, sampling()).unwrap();
            let path = dir.path().join(format!("track-{seed}.csv"));
            write_track(&path, &mut track_frame(&track, PositionForm::Metres).unwrap()).unwrap();
            let back = read_track(&path, &OPTIONS).unwrap();
            // The default reading of `drifter estimate`.
            let (m, record) = record_of(
                &s,
                &back,
                &noise,
                [0.0, 0.0],
                RudderSource::Track(RudderInterpolation::Cubic),
            )
            .unwrap();
            let est =
                estimate(&m, &record, &s.initial_estimate(), Method::Mle, Nuisance::NONE, None)
                    .unwrap();
            assert!(est.converged(), "seed {seed}: {}", est.end.word());
            let e = est.theta - s.theta_star();
            let info = est.covariance.unwrap().try_inverse().unwrap();
            (e.transpose() * info * e)[(0, 0)] <= CHI2_2_95
        })
        .collect();
    let c = covered.iter().filter(|&&c| c).count() as f64 / SEEDS as f64;
    eprintln!("round trip: coverage {c:.4} over {SEEDS} seeds");
    assert!((0.925..=0.975).contains(&c), "coverage {c}");
}

/// The same track written as lat/lon about an origin with the river running at 35° gives the
/// same estimate as in metres, to 1e-9 relative: the positions agree to a few nm (degrees
/// printed with 16 digits), and the fit's fixed-step model output is smooth in Θ, so nm in the
/// data move the estimate by about as little.
#[test]
fn a_lat_lon_track_with_a_river_bearing_gives_the_estimate_of_the_metre_track() {
    let s = Scenario::paper(Case::ParabolicSinusoidal);
    let noise = Sampled::gnss_imu(11);
    let track = simulate_track(&s, &noise, sampling()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (m_path, l_path) = (dir.path().join("m.csv"), dir.path().join("l.parquet"));
    write_track(&m_path, &mut track_frame(&track, PositionForm::Metres).unwrap()).unwrap();
    let form = PositionForm::LatLon { lat0: 52.2, lon0: 0.12, river_bearing_deg: 35.0 };
    write_track(&l_path, &mut track_frame(&track, form).unwrap()).unwrap();
    let a = read_track(&m_path, &OPTIONS).unwrap();
    let mut b = read_track(&l_path, &TrackOptions { river_bearing_deg: 35.0, ..OPTIONS }).unwrap();
    relocate(&mut b, 52.2, 0.12, 35f64.to_radians()).unwrap();
    for (p, q) in a.position.iter().zip(&b.position) {
        assert!((p[0] - q[0]).abs() < 1e-8 && (p[1] - q[1]).abs() < 1e-8, "{p:?} {q:?}");
    }
    let fit = |t| {
        let (m, r) =
            record_of(&s, t, &noise, [0.0, 0.0], RudderSource::Track(RudderInterpolation::Linear))
                .unwrap();
        estimate(&m, &r, &s.initial_estimate(), Method::Mle, Nuisance::NONE, None).unwrap().theta
    };
    let (ta, tb) = (fit(&a), fit(&b));
    let rel = (ta - tb).norm() / ta.norm();
    eprintln!("metres {ta:?}, lat/lon {tb:?}: relative difference {rel:e}");
    assert!(rel < 1e-9, "{rel}");
}

/// A heading that wraps at ±π in the log is unwrapped (a step of more than π is a wrap), so the
/// estimate is the one of the continuous heading.
#[test]
fn a_wrapped_heading_is_unwrapped_to_the_same_estimate() {
    let s = Scenario::paper(Case::UniformConstant);
    let noise = Sampled::gnss_imu(2);
    let track = simulate_track(&s, &noise, sampling()).unwrap();
    let mut wrapped = track.clone();
    for h in wrapped.heading.as_mut().unwrap() {
        *h = (*h + 3.0 + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
            - std::f64::consts::PI
            - 3.0;
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("w.csv");
    write_track(&path, &mut track_frame(&wrapped, PositionForm::Metres).unwrap()).unwrap();
    let back = read_track(&path, &OPTIONS).unwrap();
    let h0 = track.heading.as_ref().unwrap();
    for (a, b) in h0.iter().zip(back.heading.as_ref().unwrap()) {
        assert!((a - b).abs() < 1e-12, "{a} {b}");
    }
}

/// A bad track through the CLI: it must fail, name what is wrong, and write nothing.
fn refused(csv: &str, expect: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let track = dir.path().join("bad.csv");
    std::fs::write(&track, csv).unwrap();
    let out = dir.path().join("result.toml");
    let run = Command::new(env!("CARGO_BIN_EXE_drifter"))
        .args(["estimate", "--case", "uniform-constant", "--track"])
        .arg(&track)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "accepted: {csv}");
    for e in expect {
        assert!(err.contains(e), "`{e}` not in: {err}");
    }
    assert!(!Path::new(&out).exists(), "wrote a result for a bad track");
}

const HEADER: &str = "t_s,x_m,y_m,phi1_rad,phi2_rad\n";

/// Three rows 0.1 s apart, each `t_s` followed by `rest`.
fn timed(rest: &str) -> String {
    (0..3).map(|k| format!("{},{rest}", 0.1 * k as f64)).collect::<Vec<_>>().join("\n")
}

fn rows(r: &[&str]) -> String {
    format!("{HEADER}{}\n", r.join("\n"))
}

#[test]
fn bad_tracks_are_refused_with_row_and_column_and_nothing_written() {
    let ok = ["0,0,0,1.47,1.67", "0.1,0,0.01,1.47,1.67", "0.2,0,0.02,1.47,1.67"];
    refused(&rows(&[ok[0], ok[2], ok[1]]), &["row 3", "t_s", "increase"]);
    refused(&rows(&[ok[0], ok[1], ok[1]]), &["row 3", "t_s"]);
    refused(&rows(&[ok[0], "0.1,NaN,0.01,1.47,1.67", ok[2]]), &["row 2", "`x_m`", "NaN"]);
    refused(&rows(&[ok[0], "0.1,abc,0.01,1.47,1.67", ok[2]]), &["row 2", "`x_m`", "abc"]);
    refused("t_s,x_m,y_m,phi1_rad\n0,0,0,1.47\n0.1,0,0,1.47\n0.2,0,0,1.47\n", &["phi2_rad"]);
    refused(
        "t_s,phi1_rad,phi2_rad\n0,1.47,1.67\n0.1,1.47,1.67\n0.2,1.47,1.67\n",
        &["x_m", "lat_deg"],
    );
    refused(HEADER, &["no rows"]);
    refused("", &["bad.csv"]);
    refused(&rows(&[ok[0], ok[1], "5.0,0,0.02,1.47,1.67"]), &["gap", "--max-gap-s"]);
    refused(&rows(&[ok[0], ok[1]]), &["2 rows", "at least 3"]);
    refused(&rows(&ok), &["row 3", "`t_s`", "settling time", "lambda1"]);
    refused(
        &rows(&[ok[0], "0.1,0,0.01,1.47,3.5", ok[2]]),
        &["row 2", "`phi2_rad`", "rudder_limits_rad"],
    );
    // Another delimiter, a ragged row, misnamed or misplaced columns, a duplicate column and a
    // fix an impossible distance away: each refused by what and where.
    refused(&rows(&ok).replace(',', ";"), &["separated by semicolons", "comma-separated"]);
    refused(&rows(&ok).replace(',', "\t"), &["separated by tabs"]);
    refused(&rows(&[ok[0], "0.1,0,0.01,1.47", ok[2]]), &["row 2", "4 fields", "header has 5"]);
    refused(
        &format!("t_s,x_m,y_m,heading_degrees,phi1_rad,phi2_rad\n{}\n", timed("0,0,1,1.47,1.67")),
        &["unknown column `heading_degrees`", "--ignore-columns"],
    );
    refused(
        &format!(
            "t_s,x_m,y_m,v_east_m_s,v_north_m_s,phi1_rad,phi2_rad\n{}\n",
            timed("0,0,0,0,1.47,1.67")
        ),
        &["v_east_m_s", "vx_m_s"],
    );
    refused(
        &format!("t_s,x_m,y_m,x_m,phi1_rad,phi2_rad\n{}\n", timed("0,0,0,1.47,1.67")),
        &["x_m"],
    );
    refused(
        &rows(&[ok[0], "0.1,12000000,0.01,1.47,1.67", ok[2]]),
        &["row 2", "`x_m`", "m/s", "remove or correct the fix"],
    );
}

/// A law replayed on a simulated track with a thousandth of the default noise ends near `Θ*`
/// (the paper's law converges in about 6 s on exact data), and a track without the velocity,
/// heading or turn rate that its regressor needs is refused with the column named.
#[test]
fn a_law_replayed_on_a_quiet_track_ends_near_the_truth() {
    let s = Scenario::paper(Case::ParabolicSinusoidal);
    let noise = Sampled::gnss_imu(3).scaled(1e-3);
    let track = simulate_track(&s, &noise, sampling()).unwrap();
    let (m, record) =
        record_of(&s, &track, &noise, [0.0, 0.0], RudderSource::Track(RudderInterpolation::Linear))
            .unwrap();
    let est = estimate(
        &m,
        &record,
        &s.initial_estimate(),
        Method::Law(s.estimator),
        Nuisance::NONE,
        None,
    )
    .unwrap();
    let miss = (est.theta - s.theta_star()).norm();
    eprintln!("paper's law replayed at 1e-3 × noise: |Θ̂ − Θ*| = {miss:.2e}");
    assert!(miss < 0.05, "{miss}");
    assert_eq!(est.theta_track.len(), record.t.len());
    assert!(est.covariance.is_none());

    let bare = drifter_analysis::io::track::Track { velocity: None, ..track };
    let (m, record) =
        record_of(&s, &bare, &noise, [0.0, 0.0], RudderSource::Track(RudderInterpolation::Linear))
            .unwrap();
    let err = estimate(
        &m,
        &record,
        &s.initial_estimate(),
        Method::Law(s.estimator),
        Nuisance::NONE,
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("vx_m_s") && err.contains("normalized-gradient"), "{err}");
}

/// A noise-free record of a sinusoidal schedule (eq (28)) logged at 10 Hz, weighted with the
/// default σ: Θ̂ − Θ* is the bias the reading of the rudder angles between rows causes.
fn interpolation_bias(case: Case, interpolation: RudderInterpolation) -> f64 {
    let s = Scenario::paper(case);
    let dir = tempfile::tempdir().unwrap();
    let quiet = Sampled::gnss_imu(0).scaled(1e-6);
    let track = simulate_track(&s, &quiet, sampling()).unwrap();
    let path = dir.path().join("track.csv");
    write_track(&path, &mut track_frame(&track, PositionForm::Metres).unwrap()).unwrap();
    let back = read_track(&path, &OPTIONS).unwrap();
    let noise = Sampled::gnss_imu(0);
    let (m, record) =
        record_of(&s, &back, &noise, [0.0, 0.0], RudderSource::Track(interpolation)).unwrap();
    let est =
        estimate(&m, &record, &s.initial_estimate(), Method::Mle, Nuisance::NONE, None).unwrap();
    let bound = drifter::identify::fisher(&s, &noise, drifter::identify::Measured::ALL, 30.0)
        .unwrap()
        .information
        .last()
        .and_then(drifter::identify::sqrt_trace_crlb)
        .unwrap();
    (est.theta - s.theta_star()).norm() / bound
}

#[test]
fn cubic_rudder_angles_keep_the_bias_of_a_10_hz_sinusoidal_log_below_5_percent_of_the_bound() {
    for case in [Case::ParabolicSinusoidal, Case::UniformSinusoidal] {
        let linear = interpolation_bias(case, RudderInterpolation::Linear);
        let cubic = interpolation_bias(case, RudderInterpolation::Cubic);
        eprintln!("{}: bias / sqrt(tr CRLB) linear {linear:.4}, cubic {cubic:.5}", case.name());
        // The linear reading's bias is what the cubic one removes; the test can fail.
        assert!(linear > 0.2, "{}: linear {linear}", case.name());
        assert!(cubic <= 0.05, "{}: cubic {cubic}", case.name());
    }
}

/// The Richardson estimate of the reading's bias (`reading_error`) against the bias itself, on
/// noise-free sinusoidal logs (eq (28), 30 s) at `rate_hz`: (estimated, actual) bias over
/// √tr P and the cosine between the two bias vectors.
fn reading_error_against_truth(
    rate_hz: f64,
    interpolation: RudderInterpolation,
) -> (f64, f64, f64) {
    let s = Scenario::paper(Case::ParabolicSinusoidal);
    let dir = tempfile::tempdir().unwrap();
    let mut quiet = Sampled::gnss_imu(0).scaled(1e-6);
    quiet.rate_hz = rate_hz;
    let track = simulate_track(&s, &quiet, sampling()).unwrap();
    let path = dir.path().join("track.csv");
    write_track(&path, &mut track_frame(&track, PositionForm::Metres).unwrap()).unwrap();
    let back = read_track(&path, &OPTIONS).unwrap();
    let mut noise = Sampled::gnss_imu(0);
    noise.rate_hz = rate_hz;
    let (m, record) =
        record_of(&s, &back, &noise, [0.0, 0.0], RudderSource::Track(interpolation)).unwrap();
    let est =
        estimate(&m, &record, &s.initial_estimate(), Method::Mle, Nuisance::NONE, None).unwrap();
    let r = reading_error(&m, &back, &record, &est, interpolation, Nuisance::NONE).unwrap();
    let sigma = est.covariance.unwrap().trace().sqrt();
    let actual = est.theta - s.theta_star();
    (r.ratio, actual.norm() / sigma, r.bias.dot(&actual) / (r.bias.norm() * actual.norm()))
}

#[test]
fn reading_error_finds_the_bias_of_coarse_or_linear_logs_and_clears_a_fine_cubic_one() {
    for (rate, interpolation) in [
        (10.0, RudderInterpolation::Linear),
        (2.0, RudderInterpolation::Cubic),
        (5.0, RudderInterpolation::Cubic),
        (10.0, RudderInterpolation::Cubic),
    ] {
        let (estimated, actual, cosine) = reading_error_against_truth(rate, interpolation);
        eprintln!("{rate} Hz {interpolation:?}: estimated {estimated:.4}, actual {actual:.4} of √tr P, cos {cosine:.3}");
        if actual > READING_TOLERANCE {
            // Found, in the right direction: within a factor of two below, three above (before
            // the reading's error is asymptotic in h the estimate errs on the side of a warning).
            assert!(
                (0.5..3.0).contains(&(estimated / actual)),
                "{rate} Hz: {estimated} vs {actual}"
            );
            assert!(cosine > 0.9, "{rate} Hz: cos {cosine}");
        } else {
            assert!(estimated < READING_TOLERANCE, "{rate} Hz: {estimated} vs {actual}");
        }
    }
    // The cases above span both sides of the tolerance, so the test can fail either way.
    assert!(reading_error_against_truth(10.0, RudderInterpolation::Linear).1 > READING_TOLERANCE);
    assert!(reading_error_against_truth(10.0, RudderInterpolation::Cubic).1 < READING_TOLERANCE);
}
