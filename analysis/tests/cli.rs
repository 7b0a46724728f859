//! The `drifter` command line: outputs, determinism, errors.

use std::path::PathBuf;
use std::process::{Command, Output};

fn drifter(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_drifter"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("the drifter binary runs")
}

/// A file `name` in the test's own scratch folder, removed with it when the test ends.
fn tmp(scratch: &tempfile::TempDir, name: &str) -> PathBuf {
    scratch.path().join(name)
}

#[test]
fn sweep_csv_is_byte_identical_across_runs_thread_counts_and_engines_classes() {
    let scratch = tempfile::tempdir().unwrap();
    for engine in ["superposition", "literal"] {
        let mut outputs = Vec::new();
        for threads in ["1", "2", "2"] {
            let out = tmp(&scratch, &format!("sweep-{engine}-{threads}-{}.csv", outputs.len()));
            let o = drifter(
                &[
                    "sweep",
                    "--case",
                    "uniform-sinusoidal",
                    "--grid",
                    "9",
                    "--engine",
                    engine,
                    "--out",
                    out.to_str().unwrap(),
                ],
                &[("RAYON_NUM_THREADS", threads)],
            );
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            outputs.push(std::fs::read(&out).unwrap());
        }
        assert!(outputs.windows(2).all(|w| w[0] == w[1]), "{engine}: outputs differ");
        let text = String::from_utf8(outputs.pop().unwrap()).unwrap();
        assert!(text.starts_with("# drifter-analysis"));
        assert!(text.contains(&format!("# engine: {engine}")));
        let rows: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(rows[0], "i,j,beta1_0,beta2_0,outcome,convergence_time_s,final_error,failure");
        assert_eq!(rows.len(), 1 + 81);
        assert!(rows[1..]
            .iter()
            .all(|r| r.contains(",converged,") || r.contains(",not-converged,")));
    }
}

/// `sweep --all-cases` (the four maps of `make figures` in one process) writes each case's file
/// byte for byte as `sweep --case` does, and refuses to be mixed with one scenario's flags.
#[test]
fn all_four_maps_in_one_run_are_the_maps_of_four_runs() {
    let scratch = tempfile::tempdir().unwrap();
    let dir = tmp(&scratch, "all");
    let o =
        drifter(&["sweep", "--all-cases", "--grid", "7", "--out-dir", dir.to_str().unwrap()], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for case in
        ["parabolic-constant", "parabolic-sinusoidal", "uniform-constant", "uniform-sinusoidal"]
    {
        let one = tmp(&scratch, &format!("{case}.csv"));
        let args = ["sweep", "--case", case, "--grid", "7", "--out", one.to_str().unwrap()];
        assert!(drifter(&args, &[]).status.success());
        let all = std::fs::read(dir.join(format!("sweep-{case}.csv"))).unwrap();
        assert_eq!(all, std::fs::read(&one).unwrap(), "{case}");
    }
    for mixed in [
        &["sweep", "--all-cases", "--out-dir", "x", "--case", "uniform-constant"][..],
        &["sweep", "--all-cases", "--out-dir", "x", "--out", "y.csv"],
        &["sweep", "--all-cases"],
    ] {
        let o = drifter(mixed, &[]);
        assert_eq!(o.status.code(), Some(2), "{mixed:?}");
    }
}

#[test]
fn errors_give_the_whole_message_and_a_non_zero_exit() {
    let scratch = tempfile::tempdir().unwrap();
    let out = tmp(&scratch, "never-written.csv");
    let out = out.to_str().unwrap();
    let cases: &[&[&str]] = &[
        &["sweep", "--case", "parabolic", "--out", out],
        &["sweep", "--grid", "0", "--out", out],
        &["sweep", "--grid", "abc", "--out", out],
        &["sweep", "--engine", "fast", "--out", out],
        &["sweep", "--scenario", "/nonexistent/scenario.toml", "--out", out],
        &["simulate", "--theta0", "1", "--out", out],
        &["frobnicate"],
    ];
    for args in cases {
        let o = drifter(args, &[]);
        let err = String::from_utf8(o.stderr).unwrap();
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.starts_with("drifter: "), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(!std::path::Path::new(out).exists());
    // clap's whole message, not only its first line: the missing flag is named.
    let o = drifter(&["sweep"], &[]);
    let err = String::from_utf8(o.stderr).unwrap();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--out"), "{err}");
    // --case and --scenario together are refused, not silently resolved.
    let o = drifter(
        &["sweep", "--case", "uniform-constant", "--scenario", "x.toml", "--out", out],
        &[],
    );
    let err = String::from_utf8(o.stderr).unwrap();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--scenario") && err.contains("--case"), "{err}");
}

#[test]
fn an_invalid_scenario_file_names_the_field() {
    let scratch = tempfile::tempdir().unwrap();
    let text = String::from_utf8(drifter(&["scenario", "--case", "uniform-constant"], &[]).stdout)
        .unwrap();
    let bad = tmp(&scratch, "bad.toml");
    std::fs::write(&bad, text.replace("added_mass_kg = 15.0", "added_mass_kg = -15.0")).unwrap();
    let o = drifter(&["sweep", "--scenario", bad.to_str().unwrap(), "--out", "-"], &[]);
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(!o.status.success());
    assert!(err.contains("physical.added_mass_kg"), "{err}");
}

#[test]
fn printed_scenario_reads_back_unchanged() {
    let scratch = tempfile::tempdir().unwrap();
    for case in ["parabolic-constant", "uniform-sinusoidal"] {
        let text = drifter(&["scenario", "--case", case, "--convention", "as-printed"], &[]).stdout;
        let file = tmp(&scratch, &format!("{case}.toml"));
        std::fs::write(&file, &text).unwrap();
        let again = drifter(&["scenario", "--scenario", file.to_str().unwrap()], &[]).stdout;
        assert_eq!(text, again);
        assert!(String::from_utf8(text).unwrap().contains("convention = \"as-printed\""));
    }
}

#[test]
fn simulate_writes_every_sample_with_units_in_the_header() {
    let scratch = tempfile::tempdir().unwrap();
    let out = tmp(&scratch, "traj.csv");
    let o = drifter(
        &[
            "simulate",
            "--case",
            "parabolic-sinusoidal",
            "--theta0",
            "-4.5,-3.5",
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("# theta0: -4.5, -3.5"));
    let rows: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    assert!(rows[0].starts_with("t_s,p1_m,p2_m,v1_m_s,v2_m_s,heading_rad"));
    assert_eq!(rows.len(), 1 + 30_001);
}

#[test]
fn map_of_an_edited_drifter_contains_its_own_theta_star() {
    let scratch = tempfile::tempdir().unwrap();
    let args = ["scenario", "--case", "parabolic-constant", "--name", "big-rudder"];
    let text = String::from_utf8(drifter(&args, &[]).stdout).unwrap();
    let file = tmp(&scratch, "big-rudder.toml");
    // A first rudder of 0.2 m² gives Θ* = (−8.0, −3.8), outside the paper's box of eqs (22)–(23).
    std::fs::write(&file, text.replacen("area_m2 = 0.105", "area_m2 = 0.2", 1)).unwrap();
    let (svg, csv) = (tmp(&scratch, "big-rudder.svg"), tmp(&scratch, "big-rudder.csv"));
    let o = drifter(
        &[
            "map",
            "--scenario",
            file.to_str().unwrap(),
            "--grid",
            "5",
            "--out",
            svg.to_str().unwrap(),
            "--data",
            csv.to_str().unwrap(),
        ],
        &[],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("big-rudder") && err.contains("inside the map"), "{err}");
    let table = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<f64>> = table
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').skip(2).take(2).map(|x| x.parse().unwrap()).collect())
        .collect();
    let (lo1, hi1) = rows.iter().fold((f64::MAX, f64::MIN), |(a, b), r| (a.min(r[0]), b.max(r[0])));
    let (lo2, hi2) = rows.iter().fold((f64::MAX, f64::MIN), |(a, b), r| (a.min(r[1]), b.max(r[1])));
    assert!(lo1 < -8.0 && -8.0 < hi1, "β1 box [{lo1}, {hi1}]");
    assert!(lo2 < -3.8 && -3.8 < hi2, "β2 box [{lo2}, {hi2}]");
    let drawing = std::fs::read_to_string(&svg).unwrap();
    assert!(drawing.contains("big-rudder"), "the map is titled from the scenario's name");
    assert!(!drawing.contains("outside this map"));
}

/// A reader that closes standard output early (`drifter laws | head -1`) has what it asked for:
/// the command ends with success and no panic, for every command that prints to standard output.
#[test]
fn a_closed_standard_output_is_not_a_failure() {
    for args in [&["laws"][..], &["registry"], &["scenario"], &["--help"], &["sweep", "--help"]] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_drifter"))
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Close the read end before the command writes anything.
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{args:?}: {:?}, stderr: {err}", out.status);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}

/// The drifter of the trustworthy-estimates issue: rudder areas 0.13 and 0.07 m², a parabolic
/// flow of 0.55 m/s, the paper's sinusoidal input; the scenario holds the nominal areas.
#[test]
fn estimate_finds_the_true_minimum_globally_and_flags_the_wrong_one_with_exit_code_3() {
    let scratch = tempfile::tempdir().unwrap();
    let printed = drifter(&["scenario", "--case", "parabolic-sinusoidal", "--name", "aged"], &[]);
    assert!(printed.status.success());
    let nominal = String::from_utf8(printed.stdout).unwrap().replace("0.68", "0.55");
    let truth = nominal.replacen("0.105", "0.13", 1).replacen("0.095", "0.07", 1);
    assert_ne!(truth, nominal, "the printed scenario holds the paper's areas");
    let (nominal_path, truth_path) = (tmp(&scratch, "nominal.toml"), tmp(&scratch, "truth.toml"));
    std::fs::write(&nominal_path, nominal).unwrap();
    std::fs::write(&truth_path, truth).unwrap();
    let track = tmp(&scratch, "t.csv");
    let sim = drifter(
        &[
            "simulate",
            "--scenario",
            truth_path.to_str().unwrap(),
            "--measured",
            "--out",
            track.to_str().unwrap(),
        ],
        &[],
    );
    assert!(sim.status.success(), "{}", String::from_utf8_lossy(&sim.stderr));
    let run = |search: &str, out: &str| {
        let out = tmp(&scratch, out);
        let o = drifter(
            &[
                "estimate",
                "--track",
                track.to_str().unwrap(),
                "--scenario",
                nominal_path.to_str().unwrap(),
                "--search",
                search,
                "--out",
                out.to_str().unwrap(),
            ],
            &[],
        );
        (o, std::fs::read_to_string(out).unwrap())
    };
    let (o, text) = run("global", "global.toml");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("verdict = \"consistent\""), "{text}");
    let v: toml::Value = toml::from_str(&text).unwrap();
    let theta: Vec<f64> =
        v["theta"].as_array().unwrap().iter().map(|x| x.as_float().unwrap()).collect();
    assert!((theta[0] + 5.2).abs() < 0.1 && (theta[1] + 2.8).abs() < 0.05, "{theta:?}");
    let (o, text) = run("local", "local.toml");
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.starts_with("# drifter estimate INCONSISTENT"), "{text}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("inconsistent"));
}

/// A 10-Hz log of the paper's sinusoidal schedule (eq (28)): read linearly between rows it
/// biases Θ̂ by about 0.6 √tr P, and `estimate` says so with the row interval that would not,
/// and calls the fit inconsistent (exit 3) for a bias its residuals cannot show; read by the
/// default cubic spline it does not warn; with `--input scenario` the model feels the programmed
/// schedule and the logged angles agree with it.
#[test]
fn estimate_warns_of_a_biasing_rudder_reading_and_reads_the_scenario_input_on_request() {
    let scratch = tempfile::tempdir().unwrap();
    let track = tmp(&scratch, "t.csv");
    let sim = drifter(
        &[
            "simulate",
            "--case",
            "parabolic-sinusoidal",
            "--measured",
            "--out",
            track.to_str().unwrap(),
        ],
        &[],
    );
    assert!(sim.status.success(), "{}", String::from_utf8_lossy(&sim.stderr));
    let run = |extra: &[&str], out: &str, code: i32| {
        let out = tmp(&scratch, out);
        let mut args = vec![
            "estimate",
            "--track",
            track.to_str().unwrap(),
            "--case",
            "parabolic-sinusoidal",
            "--search",
            "local",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = drifter(&args, &[]);
        assert_eq!(
            o.status.code(),
            Some(code),
            "{extra:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let v: toml::Value = toml::from_str(&std::fs::read_to_string(out).unwrap()).unwrap();
        (String::from_utf8_lossy(&o.stderr).into_owned(), v)
    };
    let (err, v) = run(&["--rudder-interpolation", "linear"], "linear.toml", 3);
    assert_eq!(v["verdict"].as_str(), Some("inconsistent"), "{v}");
    let failed = v["failed_tests"].as_array().unwrap();
    assert!(
        failed.iter().any(|t| t.as_str().unwrap().starts_with("reading the rudder angles")),
        "{v}"
    );
    let ratio = v["rudder_reading_bias_ratio"].as_float().unwrap();
    assert!(ratio > 0.3, "{ratio}");
    assert!(
        err.contains("warning: reading the rudder angles") && err.contains("or finer"),
        "{err}"
    );
    assert!(v["warnings"].as_array().is_some_and(|w| w.len() == 1), "{v}");
    let (err, v) = run(&[], "cubic.toml", 0);
    assert!(v["rudder_reading_bias_ratio"].as_float().unwrap() < 0.1, "{v}");
    assert!(!err.contains("warning"), "{err}");
    let (err, v) = run(&["--input", "scenario"], "scenario.toml", 0);
    assert_eq!(v["rudder_input"].as_str(), Some("scenario"));
    assert!(v.get("rudder_reading_bias").is_none() && !err.contains("warning"), "{err}");
}

/// `drifter --help` lists the user's commands first, in the README's order, and the pipeline's
/// own after them under their own heading; `drifter help COMMAND` still describes a hidden one.
#[test]
fn help_lists_the_users_commands_before_the_pipelines() {
    let out = drifter(&["--help"], &[]);
    assert!(out.status.success());
    let help = String::from_utf8(out.stdout).unwrap();
    let (users, pipeline) = help.split_once("Pipeline commands").expect("a pipeline heading");
    let listed = |text: &str, name: &str| {
        text.lines().any(|l| l.trim_start().starts_with(&format!("{name} ")))
    };
    let story = ["scenario", "map", "simulate", "estimate", "crlb", "design", "control"];
    let at: Vec<usize> = story
        .iter()
        .map(|c| users.find(&format!("\n  {c} ")).unwrap_or_else(|| panic!("{c} not listed")))
        .collect();
    assert!(at.windows(2).all(|w| w[0] < w[1]), "not in the story's order:\n{users}");
    for c in ["reproduce", "registry", "summary", "bench", "design-study", "steering-study"] {
        assert!(!listed(users, c), "{c} among the user's commands");
        assert!(listed(pipeline, c), "{c} not under the pipeline heading:\n{pipeline}");
    }
    let one = drifter(&["help", "reproduce"], &[]);
    assert!(one.status.success());
    assert!(String::from_utf8(one.stdout).unwrap().contains("--scan-out"));
}
