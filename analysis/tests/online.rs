//! `drifter estimate` with the recursive estimators, `--online`, and the two new studies'
//! refusals of bad sizes.

use std::path::PathBuf;
use std::process::{Command, Output};

fn drifter(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_drifter"))
        .args(args)
        .output()
        .expect("the drifter binary runs")
}

fn tmp(scratch: &tempfile::TempDir, name: &str) -> PathBuf {
    scratch.path().join(name)
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

#[test]
fn each_recursive_estimator_writes_its_estimate_at_every_row_and_the_coverage_measured_for_it() {
    let scratch = tempfile::tempdir().unwrap();
    let track = tmp(&scratch, "track.csv");
    let o = drifter(&[
        "simulate",
        "--measured",
        "--case",
        "uniform-sinusoidal",
        "--seed",
        "3",
        "--horizon",
        "12",
        "--out",
        track.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    for method in ["ekf", "iekf", "ukf", "mhe"] {
        let (out, online) =
            (tmp(&scratch, &format!("{method}.toml")), tmp(&scratch, &format!("{method}.csv")));
        let o = drifter(&[
            "estimate",
            "--track",
            track.to_str().unwrap(),
            "--case",
            "uniform-sinusoidal",
            "--method",
            method,
            "--out",
            out.to_str().unwrap(),
            "--online",
            online.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{method}: {}", text(&o));
        assert!(
            text(&o).contains("simulated records"),
            "{method}: the one-line result names the measured coverage"
        );
        let rows: Vec<String> = std::fs::read_to_string(&online)
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with('#'))
            .map(String::from)
            .collect();
        assert_eq!(rows[0], "t_s,beta1,beta2,var_beta1,cov_beta12,var_beta2");
        assert_eq!(rows.len(), 1 + 120, "{method}: one row per sample");
        let last: Vec<f64> = rows.last().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
        assert!((last[1] + 4.2).abs() < 0.1 && (last[2] + 3.8).abs() < 0.1, "{method}: {last:?}");
        assert!(last[3] > 0.0 && last[5] > 0.0);
        let result = std::fs::read_to_string(&out).unwrap();
        assert!(result.contains("measured_coverage_percent"), "{method}");
    }
    // --online needs a recursive estimator.
    let o = drifter(&[
        "estimate",
        "--track",
        track.to_str().unwrap(),
        "--case",
        "uniform-sinusoidal",
        "--method",
        "mle",
        "--out",
        tmp(&scratch, "m.toml").to_str().unwrap(),
        "--online",
        tmp(&scratch, "m.csv").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("--online"), "{}", text(&o));
    assert!(!tmp(&scratch, "m.toml").exists(), "nothing is written when refused");
}

#[test]
fn the_studies_refuse_sizes_that_measure_nothing() {
    let scratch = tempfile::tempdir().unwrap();
    let csv = tmp(&scratch, "x.csv");
    let report = tmp(&scratch, "x.md");
    let o = drifter(&[
        "online-study",
        "--default-seeds",
        "0",
        "--other-seeds",
        "0",
        "--gnss-seeds",
        "0",
        "--csv",
        csv.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("--default-seeds"), "{}", text(&o));
    let o = drifter(&[
        "control-study",
        "--points",
        "1",
        "--csv",
        csv.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--figures",
        scratch.path().to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("--points"), "{}", text(&o));
    for (flag, value) in [("--seeds", "0"), ("--horizon", "5")] {
        let o = drifter(&[
            "steering-study",
            flag,
            value,
            "--csv",
            csv.to_str().unwrap(),
            "--envelope-csv",
            tmp(&scratch, "e.csv").to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
            "--figures",
            scratch.path().to_str().unwrap(),
        ]);
        assert!(!o.status.success());
        assert!(text(&o).contains(flag), "{}", text(&o));
    }
    assert!(!csv.exists() && !report.exists() && !tmp(&scratch, "e.csv").exists());
}

#[test]
fn a_closed_loop_run_is_a_track_that_estimate_reads_back() {
    let scratch = tempfile::tempdir().unwrap();
    let run = tmp(&scratch, "run.csv");
    let o = drifter(&[
        "control",
        "--case",
        "parabolic-constant",
        "--target-x",
        "0.3",
        "--theta",
        "adaptive",
        "--estimator",
        "ukf",
        "--horizon",
        "20",
        "--seed",
        "2",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("target 0.3 m"), "{}", text(&o));
    let head = std::fs::read_to_string(&run).unwrap();
    assert!(head.starts_with(
        "t_s,x_m,y_m,vx_m_s,vy_m_s,heading_rad,turn_rate_rad_s,phi1_rad,phi2_rad,x_true_m"
    ));
    let out = tmp(&scratch, "est.toml");
    let o = drifter(&[
        "estimate",
        "--track",
        run.to_str().unwrap(),
        "--case",
        "parabolic-constant",
        "--ignore-columns",
        "--rudder-interpolation",
        "linear",
        "--search",
        "local",
        "--out",
        out.to_str().unwrap(),
    ]);
    // The servo slews towards each command and stops between rows, so angles read linearly
    // between 10-Hz rows bias Θ̂ by several √tr P: the verdict says so (exit 3), by the reading.
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    let v: toml::Value = toml::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["samples"].as_integer(), Some(200), "{v}");
    assert!(text(&o).contains("reading the rudder angles between rows bias"), "{}", text(&o));
    let o = drifter(&[
        "control",
        "--case",
        "parabolic-constant",
        "--target-x",
        "0.3",
        "--band",
        "0",
        "--out",
        tmp(&scratch, "bad.csv").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(text(&o).contains("--band"), "{}", text(&o));
}
