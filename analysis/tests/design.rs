//! `drifter design` and schedules read from CSV, through the CLI: a design repeats bit for bit
//! with the same seed, its schedule reads back as a scenario input, and bad settings or
//! schedule files are refused with the field, row or column named and nothing written.

use std::path::Path;
use std::process::{Command, Output};

fn drifter(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_drifter")).args(args).output().expect("drifter runs")
}

fn design(out: &Path, csv: &Path, seed: &str) -> Output {
    drifter(&[
        "--quiet",
        "design",
        "--case",
        "parabolic-constant",
        "--family",
        "piecewise",
        "--segments",
        "2",
        "--criterion",
        "d",
        "--horizon",
        "5",
        "--limits",
        "0.7853981633974483,2.356194490192345",
        "--starts",
        "2",
        "--iterations",
        "40",
        "--seed",
        seed,
        "--out",
        out.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ])
}

#[test]
fn a_design_repeats_bit_for_bit_and_its_schedule_reads_back_as_an_input() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.toml"), dir.path().join("b.toml"));
    let (ca, cb) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
    for (o, c) in [(&a, &ca), (&b, &cb)] {
        let run = design(o, c, "3");
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    }
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert_eq!(std::fs::read(&ca).unwrap(), std::fs::read(&cb).unwrap());
    let text = std::fs::read_to_string(&a).unwrap();
    assert!(text.contains("kind = \"piecewise\""), "{text}");
    assert!(text.contains("[design.paper_input.eq26]"), "{text}");
    // D-optimal: the designed ln det F beats the paper's constant input's with the same sensor.
    let value = |section: &str| -> f64 {
        let at = text.find(section).unwrap_or(0);
        let line = text[at..].lines().find(|l| l.starts_with("log_det_information")).unwrap();
        line.split('=').nth(1).unwrap().trim().parse().unwrap()
    };
    assert!(value("[design]\n") > value("[design.paper_input.eq26]"));
    let read = drifter(&[
        "scenario",
        "--case",
        "parabolic-constant",
        "--name",
        "my-test",
        "--input-csv",
        ca.to_str().unwrap(),
    ]);
    assert!(read.status.success(), "{}", String::from_utf8_lossy(&read.stderr));
    assert!(String::from_utf8_lossy(&read.stdout).contains("kind = \"table\""));
}

/// The value of `key` in the first line that starts with it after `section`.
fn toml_value(text: &str, section: &str, key: &str) -> f64 {
    let at = text.find(section).unwrap_or(0);
    let line = text[at..].lines().find(|l| l.starts_with(key)).unwrap();
    line.split('=').nth(1).unwrap().trim().parse().unwrap()
}

#[test]
fn a_schedule_designed_for_a_1_hz_sensor_reads_back_with_the_bound_it_was_designed_for() {
    // Why: the CSV is what a controller and `scenario --input-csv` take; written at the sensor's
    // rate, a 1-Hz design's slews became second-long ramps and its √tr CRLB moved by 7 %.
    let dir = tempfile::tempdir().unwrap();
    let (out, csv) = (dir.path().join("d.toml"), dir.path().join("d.csv"));
    let run = drifter(&[
        "--quiet",
        "design",
        "--case",
        "uniform-constant",
        "--family",
        "piecewise",
        "--segments",
        "3",
        "--criterion",
        "d",
        "--horizon",
        "20",
        "--rate-hz",
        "1",
        "--starts",
        "2",
        "--iterations",
        "30",
        "--seed",
        "5",
        "--out",
        out.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let designed =
        toml_value(&std::fs::read_to_string(&out).unwrap(), "[design.values]", "sqrt_trace_crlb");
    let scenario = dir.path().join("s.toml");
    let read = drifter(&[
        "scenario",
        "--case",
        "uniform-constant",
        "--name",
        "round-trip",
        "--input-csv",
        csv.to_str().unwrap(),
    ]);
    assert!(read.status.success(), "{}", String::from_utf8_lossy(&read.stderr));
    std::fs::write(&scenario, &read.stdout).unwrap();
    let table = dir.path().join("c.csv");
    let bound = drifter(&[
        "--quiet",
        "crlb",
        "--scenario",
        scenario.to_str().unwrap(),
        "--rate-hz",
        "1",
        "--horizon",
        "20",
        "--out",
        table.to_str().unwrap(),
    ]);
    assert!(bound.status.success(), "{}", String::from_utf8_lossy(&bound.stderr));
    let text = std::fs::read_to_string(&table).unwrap();
    let mut rows = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    let col =
        header.iter().position(|h| *h == "sqrt_trace_crlb").expect("a sqrt_trace_crlb column");
    let last: Vec<&str> = rows.next_back().unwrap().split(',').collect();
    let read_back: f64 = last[col].parse().unwrap();
    let rel = (read_back - designed).abs() / designed;
    assert!(rel < 1e-4, "designed √tr CRLB {designed}, read back {read_back} ({rel:.1e} apart)");
}

fn refused(args: &[&str], expect: &[&str], out: &Path) {
    let run = drifter(args);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "accepted: {args:?}");
    for e in expect {
        assert!(err.contains(e), "`{e}` not in: {err}");
    }
    assert!(!out.exists(), "wrote {} for a refused run", out.display());
}

#[test]
fn bad_design_settings_are_refused_naming_the_flag_or_field() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.toml");
    let o = out.to_str().unwrap();
    let base =
        ["design", "--case", "uniform-constant", "--family", "piecewise", "--criterion", "a"];
    let with = |extra: &[&str]| -> Vec<String> {
        base.iter().chain(extra).map(|s| s.to_string()).collect()
    };
    let run = |extra: &[&str], expect: &[&str]| {
        let args = with(extra);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        refused(&args, expect, &out);
    };
    run(&["--horizon", "0", "--out", o], &["--horizon"]);
    run(
        &["--horizon", "30", "--limits", "2.0,1.0", "--out", o],
        &["--limits", "rudder_limits_rad"],
    );
    run(&["--horizon", "30", "--limits", "1.0", "--out", o], &["--limits", "two numbers"]);
    run(&["--horizon", "30", "--segments", "0", "--out", o], &["--segments"]);
    // A cap instead of a search of ten minutes or more with no end in sight.
    run(&["--horizon", "30", "--segments", "1000", "--out", o], &["--segments", "48"]);
    // A horizon before the first sample carries no information: no NaN criteria, no file.
    run(&["--horizon", "0.05", "--out", o], &["--horizon", "no sample"]);
    let table = out.with_extension("csv");
    refused(
        &[
            "crlb",
            "--case",
            "uniform-constant",
            "--horizon",
            "0.05",
            "--out",
            table.to_str().unwrap(),
        ],
        &["--horizon", "no sample"],
        &table,
    );
    run(&["--horizon", "30", "--starts", "0", "--out", o], &["--starts"]);
    run(&["--horizon", "30", "--measured", "sonar", "--out", o], &["--measured", "sonar"]);
}

#[test]
fn bad_schedule_files_are_refused_with_row_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let never = dir.path().join("never-written");
    for (csv, expect) in [
        ("t_s,phi1_rad,phi2_rad\n0,1.5,1.6\n1,1.5,1.6\n1,1.5,1.6\n", vec!["row 3", "`t_s`"]),
        ("t_s,phi1_rad,phi2_rad\n0,1.5,1.6\n1,NaN,1.6\n", vec!["row 2", "`phi1_rad`"]),
        (
            "t_s,phi1_rad,phi2_rad\n0,1.5,1.6\n1,1.5,3.5\n",
            vec!["row 2", "`phi2_rad`", "rudder_limits_rad"],
        ),
        ("t_s,phi1_rad\n0,1.5\n", vec!["phi2_rad"]),
    ] {
        let path = dir.path().join("s.csv");
        std::fs::write(&path, csv).unwrap();
        let run = drifter(&[
            "scenario",
            "--case",
            "parabolic-constant",
            "--name",
            "mine",
            "--input-csv",
            path.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "accepted: {csv}");
        assert!(run.stdout.is_empty(), "printed a scenario for a bad schedule");
        for e in expect {
            assert!(err.contains(e), "`{e}` not in: {err}");
        }
    }
    assert!(!never.exists());
}
