//! Paths, names and flags a user would not expect to matter: a pipe named as an output, a folder
//! named as a track, file and scenario names with combining accents or control characters,
//! flags that mean something only beside another, a study table without rows and a record
//! without information. Each is refused by what it is, or carried through whole.

use std::path::Path;
use std::process::{Command, Output};

fn drifter(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_drifter"))
        .current_dir(dir)
        .arg("--quiet")
        .args(args)
        .output()
        .expect("the drifter binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn track(dir: &Path, name: &str) {
    let o = drifter(dir, &["simulate", "--measured", "--horizon", "10", "--out", name]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// An atomic write replaces the node it renames over: a pipe (as a device) named as `--out` is
/// refused before the work and stays a pipe.
#[test]
fn a_pipe_named_as_an_output_is_refused_and_kept() {
    use std::os::unix::fs::FileTypeExt;
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path();
    track(dir, "t.csv");
    for name in ["pipe.toml", "pipe.csv", "pipe.svg"] {
        assert!(Command::new("mkfifo").arg(dir.join(name)).status().unwrap().success());
    }
    for (args, name) in [
        (
            &["estimate", "--track", "t.csv", "--method", "ekf", "--out", "./pipe.toml"][..],
            "pipe.toml",
        ),
        (&["crlb", "--horizon", "2", "--out", "pipe.csv"], "pipe.csv"),
        (&["map", "--grid", "3", "--out", "pipe.svg"], "pipe.svg"),
    ] {
        let o = drifter(dir, args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("device, socket or pipe"), "{args:?}: {}", stderr(&o));
        let kind = std::fs::symlink_metadata(dir.join(name)).unwrap().file_type();
        assert!(kind.is_fifo(), "{args:?} replaced the pipe");
    }
}

/// A folder given as the track is named as a folder, not as a track of an unknown format.
#[test]
fn a_folder_as_the_track_is_named_as_a_folder() {
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path();
    std::fs::create_dir(dir.join("logs")).unwrap();
    let o = drifter(dir, &["estimate", "--track", "logs", "--out", "r.toml"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("logs") && stderr(&o).contains("folder"), "{}", stderr(&o));
    assert!(!dir.join("r.toml").exists());
}

/// A track whose name holds a combining accent or an escape character gives a result file that
/// parses as TOML and names the track exactly (the name is written through serde, not by hand).
#[test]
fn odd_file_names_are_written_into_result_toml_that_reads_back() {
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path();
    for name in ["cafe\u{301}.csv", "a\u{1b}b.csv", "quote\"and\\slash.csv"] {
        track(dir, name);
        let o = drifter(dir, &["estimate", "--track", name, "--method", "ekf", "--out", "r.toml"]);
        assert!(o.status.success(), "{name:?}: {}", stderr(&o));
        let text = std::fs::read_to_string(dir.join("r.toml")).unwrap();
        let value: toml::Table =
            toml::from_str(&text).unwrap_or_else(|e| panic!("{name:?}: {e}\n{text}"));
        assert_eq!(value["track"].as_str(), Some(name), "{name:?}");
    }
}

/// A river bearing turns lat/lon fixes and compass headings into the flow frame; given where
/// there is nothing to turn (a metre track, or `simulate` without `--lat-lon-origin`) it is
/// refused rather than ignored, and a bearing that is not a number is refused by its flag.
#[test]
fn a_river_bearing_is_refused_where_it_would_be_ignored_or_is_not_a_number() {
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path();
    track(dir, "t.csv");
    let cases: [(&[&str], &[&str]); 4] = [
        (
            &[
                "simulate",
                "--measured",
                "--horizon",
                "5",
                "--river-bearing-deg",
                "10",
                "--out",
                "s.csv",
            ],
            &["--lat-lon-origin"],
        ),
        (
            &[
                "simulate",
                "--measured",
                "--horizon",
                "5",
                "--lat-lon-origin",
                "52.2,0.12",
                "--river-bearing-deg",
                "nan",
                "--out",
                "s.csv",
            ],
            &["--river-bearing-deg", "finite"],
        ),
        (
            &["estimate", "--track", "t.csv", "--river-bearing-deg", "10", "--out", "s.toml"],
            &["--river-bearing-deg", "t.csv", "lat_deg/lon_deg", "--heading compass"],
        ),
        (
            &["estimate", "--track", "t.csv", "--river-bearing-deg", "inf", "--out", "s.toml"],
            &["--river-bearing-deg", "finite"],
        ),
    ];
    for (args, needles) in cases {
        let o = drifter(dir, args);
        assert!(!o.status.success(), "{args:?} was accepted");
        for n in needles {
            assert!(stderr(&o).contains(n), "{args:?}: lacks `{n}`: {}", stderr(&o));
        }
        assert!(!dir.join("s.csv").exists() && !dir.join("s.toml").exists(), "{args:?} wrote");
    }
    // With lat/lon fixes the bearing is taken.
    let o = drifter(
        dir,
        &[
            "simulate",
            "--measured",
            "--horizon",
            "10",
            "--lat-lon-origin",
            "52.2,0.12",
            "--river-bearing-deg",
            "35",
            "--out",
            "g.csv",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let args = ["estimate", "--track", "g.csv", "--method", "ekf", "--river-bearing-deg", "35"];
    let o = drifter(dir, &[&args[..], &["--out", "g.toml"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
}

/// A study table with its header and no rows (an interrupted export, an edited file) is refused by
/// `study plot` at once, rather than drawn over an empty axis range.
#[test]
fn a_study_table_without_rows_is_refused_by_plot() {
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path();
    std::fs::write(
        dir.join("e.toml"),
        "name = \"e\"\ncases = [\"parabolic-constant\"]\ngrid = 3\n",
    )
    .unwrap();
    let o = drifter(dir, &["study", "run", "e.toml", "--out-dir", "s"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = std::fs::read_to_string(dir.join("s/e.csv")).unwrap();
    let header_only: String = table
        .lines()
        .take_while(|l| l.starts_with('#'))
        .chain(table.lines().find(|l| !l.starts_with('#')))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.join("s/e.csv"), header_only).unwrap();
    let start = std::time::Instant::now();
    let o = drifter(dir, &["study", "plot", "e.toml", "--out-dir", "s"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("no rows"), "{}", stderr(&o));
    assert!(start.elapsed().as_secs_f64() < 5.0, "{:?}", start.elapsed());
    assert!(
        !dir.join("s/plots").exists()
            || std::fs::read_dir(dir.join("s/plots")).unwrap().count() == 0
    );
}

/// A scenario name is one line of printable text: a newline would break the design TOML, every
/// CSV provenance header and the schedule round trip, so it is refused naming the field.
#[test]
fn a_scenario_name_with_a_newline_is_refused_naming_the_field() {
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path();
    let o = drifter(dir, &["scenario", "--case", "parabolic-constant", "--name", "mine"]);
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("name = \"mine\""), "{text}");
    std::fs::write(dir.join("n.toml"), text.replace("name = \"mine\"", "name = \"mi\\nne\""))
        .unwrap();
    for args in [
        &["design", "--scenario", "n.toml", "--family", "piecewise", "--segments", "2"][..],
        &["crlb", "--scenario", "n.toml", "--out", "c.csv"],
    ] {
        let mut all = args.to_vec();
        if args[0] == "design" {
            all.extend(["--criterion", "a", "--horizon", "3", "--out", "d.toml"]);
        }
        let o = drifter(dir, &all);
        assert_eq!(o.status.code(), Some(1), "{all:?}: {}", stderr(&o));
        for n in ["n.toml", "`name`", "control character"] {
            assert!(stderr(&o).contains(n), "{all:?}: lacks `{n}`: {}", stderr(&o));
        }
        assert!(!dir.join("d.toml").exists() && !dir.join("c.csv").exists());
    }
}

/// A record that carries no information about Θ (rudders of 1e-300 m width: no drag moment) is
/// not reported as a converged estimate: the fit ends `singular-information` with exit 1, and
/// the result file says in its first line that it did not converge.
#[test]
fn a_record_without_information_does_not_exit_0() {
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path();
    track(dir, "t.csv");
    let o = drifter(dir, &["scenario", "--case", "parabolic-constant", "--name", "thin"]);
    let text = String::from_utf8(o.stdout).unwrap();
    let thin: String = text
        .lines()
        .map(|l| if l.starts_with("width_m") { "width_m = 1e-300".into() } else { l.to_string() })
        .map(|l| l + "\n")
        .collect();
    assert_ne!(thin, text, "the preset names width_m");
    std::fs::write(dir.join("w.toml"), thin).unwrap();
    let o =
        drifter(dir, &["estimate", "--track", "t.csv", "--scenario", "w.toml", "--out", "r.toml"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("did not converge"), "{}", stderr(&o));
    let result = std::fs::read_to_string(dir.join("r.toml")).unwrap();
    let first = result.lines().next().unwrap();
    assert!(first.contains("FAILED") && first.contains("singular-information"), "{first}");
}

/// A Parquet track whose position column holds something other than numbers (flags, text) is
/// refused with the column named, as a CSV cell would be.
#[test]
fn a_parquet_column_of_the_wrong_type_is_refused_by_name() {
    use polars::prelude::*;
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path();
    let n = 120;
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.1).collect();
    let zeros = vec![0.0; n];
    let flags: Vec<bool> = (0..n).map(|k| k % 2 == 0).collect();
    let mut frame = df!(
        "t_s" => &t,
        "x_m" => &flags,
        "y_m" => &zeros,
        "phi1_rad" => vec![1.47; n],
        "phi2_rad" => vec![1.67; n],
    )
    .unwrap();
    let file = std::fs::File::create(dir.join("t.parquet")).unwrap();
    ParquetWriter::new(file).finish(&mut frame).unwrap();
    let o = drifter(dir, &["estimate", "--track", "t.parquet", "--out", "r.toml"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    for n in ["t.parquet", "`x_m`"] {
        assert!(stderr(&o).contains(n), "lacks `{n}`: {}", stderr(&o));
    }
    assert!(!dir.join("r.toml").exists());
}

/// A horizon that holds no sample gives a bound or a design of nothing: refused by its flag
/// before any work (it wrote an empty table and NaN criteria).
#[test]
fn a_horizon_without_a_sample_is_refused_by_its_flag() {
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path();
    let design = ["design", "--family", "piecewise", "--segments", "2", "--criterion", "a"];
    for args in [
        &["crlb", "--horizon", "0.05", "--out", "c.csv"][..],
        &[&design[..], &["--horizon", "0.001", "--out", "d.toml", "--csv", "d.csv"]].concat(),
    ] {
        let o = drifter(dir, args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        for n in ["--horizon", "holds no sample"] {
            assert!(stderr(&o).contains(n), "{args:?}: lacks `{n}`: {}", stderr(&o));
        }
        let written: Vec<_> = std::fs::read_dir(dir).unwrap().flatten().collect();
        assert!(written.is_empty(), "{args:?} wrote {written:?}");
    }
}
