//! Bad inputs as a careful user would try them: every one ends with a documented exit code, a
//! message that names the field, flag or file, and no output written or changed.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn drifter(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_drifter"))
        .args(args)
        .output()
        .expect("the drifter binary runs")
}

/// A fresh folder for one test, removed with everything in it when the test ends.
fn folder(test: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("drifter-bad-{test}-")).tempdir().unwrap()
}

/// A 10-s measured track of the parabolic-constant preset at `path`.
fn measured_track(path: &Path) {
    let sim = Command::new(env!("CARGO_BIN_EXE_drifter"))
        .args(["simulate", "--case", "parabolic-constant", "--measured", "--horizon", "10"])
        .arg("--out")
        .arg(path)
        .output()
        .unwrap();
    assert!(sim.status.success(), "{}", String::from_utf8_lossy(&sim.stderr));
}

fn paper_toml() -> String {
    let args = ["scenario", "--case", "parabolic-constant", "--name", "test-drifter"];
    String::from_utf8(drifter(&args).stdout).unwrap()
}

/// Runs `args`, expecting exit `code`, a message containing every one of `needles`, and no
/// file at `out`.
fn refused(args: &[&str], code: i32, needles: &[&str], out: &Path) {
    let o = drifter(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
    assert!(err.starts_with("drifter: "), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: message lacks `{n}`: {err}");
    }
    assert!(!out.exists(), "{args:?} wrote {}", out.display());
}

#[test]
fn bad_scenario_files_name_the_field_and_the_file_and_write_nothing() {
    let scratch = folder("scenario");
    let dir = scratch.path();
    let base = paper_toml();
    let out = dir.join("out.csv");
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "unknown-key",
            base.replace("[physical]\n", "[physical]\nadded_mas_kg = 3.0\n"),
            vec!["added_mas_kg"],
        ),
        (
            "wrong-type",
            base.replace("added_mass_kg = 15.0", "added_mass_kg = \"heavy\""),
            vec!["physical.added_mass_kg"],
        ),
        (
            "missing-section",
            base.replace("[filter]\nlambda1 = 1.0\nlambda2 = 1.0\n", ""),
            vec!["filter"],
        ),
        (
            "duplicate-key",
            base.replace("[physical]\n", "[physical]\nadded_mass_kg = 3.0\n"),
            vec!["added_mass_kg"],
        ),
        (
            "unknown-law",
            base.replace("law = \"normalized-gradient\"", "law = \"magic\""),
            vec!["magic"],
        ),
        (
            "unknown-profile",
            base.replace("profile = \"parabolic\"", "profile = \"tidal\""),
            vec!["tidal"],
        ),
        (
            "long-estimate",
            base.replace(
                "initial_estimate = [-4.7, -4.3]",
                "initial_estimate = [-4.7, -4.3, 99.0]",
            ),
            vec!["initial_estimate", "exactly 2"],
        ),
        (
            "long-position",
            base.replace("position_m = [0.0, 0.0]", "position_m = [0.0, 0.0, 7.0]"),
            vec!["position_m", "exactly 2"],
        ),
        (
            "short-centre",
            base.replace("centre_body_m = [-0.265, 0.0]", "centre_body_m = [-0.265]"),
            vec!["rudders[0].centre_body_m"],
        ),
        ("empty", String::new(), vec!["missing field"]),
        (
            "negative-mass",
            base.replace("added_mass_kg = 15.0", "added_mass_kg = -15.0"),
            vec!["physical.added_mass_kg"],
        ),
        (
            "huge-array",
            base.replace(
                "angles_rad = [1.4707963267948965, 1.6707963267948966]",
                &format!("angles_rad = [{}]", vec!["1.0"; 100_000].join(", ")),
            ),
            vec!["input.angles_rad"],
        ),
    ];
    for (name, text, needles) in cases {
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, &text).unwrap();
        let mut needles = needles;
        let file_text = file.display().to_string();
        needles.push(&file_text);
        let args = [
            "sweep",
            "--scenario",
            file.to_str().unwrap(),
            "--grid",
            "3",
            "--out",
            out.to_str().unwrap(),
        ];
        refused(&args, 1, &needles, &out);
    }
}

#[test]
fn an_edited_preset_must_carry_its_own_name() {
    let scratch = folder("name");
    let dir = scratch.path();
    let preset =
        String::from_utf8(drifter(&["scenario", "--case", "uniform-constant"]).stdout).unwrap();
    let file = dir.join("edited.toml");
    std::fs::write(&file, preset.replace("area_m2 = 0.105", "area_m2 = 0.2")).unwrap();
    let out = dir.join("out.csv");
    let args = [
        "sweep",
        "--scenario",
        file.to_str().unwrap(),
        "--grid",
        "3",
        "--out",
        out.to_str().unwrap(),
    ];
    refused(&args, 1, &["paper/uniform-constant", "reserved", "edited.toml"], &out);
    // The same file as a study's base is refused too, before any member runs.
    let study = dir.join("study.toml");
    std::fs::write(
        &study,
        "name = \"edited\"\nbase = \"edited.toml\"\ngrid = 3\n\n[[axis]]\nfield = \"convention\"\nvalues = [\"rigid-body\", \"as-printed\"]\n",
    )
    .unwrap();
    let outputs = dir.join("study-out");
    let args = ["study", "run", study.to_str().unwrap(), "--out-dir", outputs.to_str().unwrap()];
    refused(&args, 1, &["paper/uniform-constant", "reserved", "edited.toml"], &outputs);
}

#[test]
fn bad_flags_are_refused_with_the_flag_named() {
    let scratch = folder("flags");
    let dir = scratch.path();
    let out = dir.join("out.csv");
    let o = out.to_str().unwrap();
    refused(&["sweep"], 2, &["--out"], &out);
    refused(
        &["sweep", "--case", "uniform-constant", "--scenario", "x.toml", "--out", o],
        2,
        &["--scenario", "--case"],
        &out,
    );
    refused(&["sweep", "--grid", "0", "--out", o], 1, &["--grid"], &out);
    refused(&["simulate", "--theta0", "1", "--out", o], 1, &["--theta0"], &out);
    refused(&["simulate", "--theta0", "1e300,1e300", "--out", o], 1, &["non-finite"], &out);
    refused(
        &["simulate", "--sample-interval", "1e-9", "--out", o],
        1,
        &["GiB", "--max-memory-gb"],
        &out,
    );
    refused(&["sweep", "--case", "parabolic", "--out", o], 1, &["parabolic"], &out);
}

#[test]
fn runs_too_large_for_memory_are_refused_before_they_start() {
    let scratch = folder("memory");
    let dir = scratch.path();
    let out = dir.join("out.csv");
    let base = paper_toml();
    for (name, text) in [
        ("long-horizon", base.replace("horizon_s = 30.0", "horizon_s = 100000.0")),
        ("fine-output", base.replace("output_interval_s = 0.001", "output_interval_s = 1e-12")),
    ] {
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, &text).unwrap();
        let args =
            ["simulate", "--scenario", file.to_str().unwrap(), "--out", out.to_str().unwrap()];
        refused(&args, 1, &["GiB", "--max-memory-gb"], &out);
    }
    // Through a study axis, too.
    let study = dir.join("long.toml");
    std::fs::write(
        &study,
        "name = \"long\"\ncases = [\"parabolic-constant\"]\ngrid = 3\n[[axis]]\nfield = \"convergence.horizon_s\"\nvalues = [30.0, 100000.0]\n",
    )
    .unwrap();
    let out_dir = dir.join("study-out");
    let args = ["study", "run", study.to_str().unwrap(), "--out-dir", out_dir.to_str().unwrap()];
    refused(&args, 1, &["GiB", "member 1"], &out_dir.join("long.csv"));
    // The commands that fit or bound a record count its rows: a limit far below one record's
    // needs is refused by the flag, before the work, with nothing written.
    let o = out.to_str().unwrap();
    let tiny = ["--max-memory-gb", "1e-9"];
    let crlb = [&["crlb", "--case", "parabolic-constant", "--out", o][..], &tiny].concat();
    refused(&crlb, 1, &["GiB", "record rows", "--max-memory-gb"], &out);
    let toml = dir.join("design.toml");
    let design = [
        &["design", "--case", "parabolic-constant", "--family", "piecewise", "--segments", "2"][..],
        &["--criterion", "a", "--horizon", "10", "--out", toml.to_str().unwrap()],
        &tiny,
    ]
    .concat();
    refused(&design, 1, &["GiB", "record rows", "--max-memory-gb"], &toml);
    let track = dir.join("t.csv");
    measured_track(&track);
    let result = dir.join("r.toml");
    let estimate = [
        &["estimate", "--track", track.to_str().unwrap(), "--case", "parabolic-constant"][..],
        &["--out", result.to_str().unwrap()],
        &tiny,
    ]
    .concat();
    refused(&estimate, 1, &["GiB", "record rows", "--max-memory-gb"], &result);
}

#[test]
fn an_output_that_is_an_input_is_refused_and_the_input_kept() {
    let scratch = folder("same");
    let dir = scratch.path();
    let file = dir.join("in.toml");
    let text = paper_toml();
    std::fs::write(&file, &text).unwrap();
    let o = drifter(&[
        "sweep",
        "--scenario",
        file.to_str().unwrap(),
        "--grid",
        "3",
        "--out",
        file.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("also an input"), "{err}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), text);
}

#[test]
fn an_unwritable_output_is_found_before_the_work() {
    let scratch = folder("unwritable");
    let dir = scratch.path();
    let blocker = dir.join("not-a-folder");
    std::fs::write(&blocker, "x").unwrap();
    let out = blocker.join("out.csv");
    let start = std::time::Instant::now();
    let args = ["sweep", "--engine", "literal", "--grid", "41", "--out", out.to_str().unwrap()];
    refused(&args, 1, &["cannot write", "out.csv"], &out);
    // A 41² literal sweep takes seconds; the refusal comes first.
    assert!(start.elapsed().as_secs_f64() < 1.0, "{:?}", start.elapsed());
}

#[test]
fn an_edited_shard_is_refused_by_merge_and_rerun_by_run() {
    let scratch = folder("shard");
    let dir = scratch.path();
    let study = dir.join("small.toml");
    std::fs::write(
        &study,
        "name = \"small\"\ncases = [\"parabolic-constant\"]\ngrid = 5\n[[axis]]\nfield = \"geometry.spacing_m\"\nvalues = [0.4, 0.53, 0.7]\n",
    )
    .unwrap();
    let out = dir.join("out");
    let (s, o) = (study.to_str().unwrap(), out.to_str().unwrap());
    for k in ["1/2", "2/2"] {
        assert!(drifter(&["study", "run", s, "--out-dir", o, "--shard", k]).status.success());
    }
    let shard = out.join("shards/small.shard-1-of-2.csv");
    let text = std::fs::read_to_string(&shard).unwrap();
    let last = text.lines().last().unwrap();
    let edited_line = last.replacen(",1.0,", ",0.5,", 1);
    assert_ne!(edited_line, last, "the test expects a converged fraction of 1.0 to edit");
    std::fs::write(&shard, text.replace(last, &edited_line)).unwrap();
    let shards =
        [out.join("shards/small.shard-1-of-2.csv"), out.join("shards/small.shard-2-of-2.csv")];
    let mut args = vec!["study", "merge", s, "--out-dir", o];
    args.extend(shards.iter().map(|p| p.to_str().unwrap()));
    refused(&args, 1, &["small.shard-1-of-2.csv", "checksum"], &out.join("small.csv"));
    // `study run --shard` does not take the edited shard as done.
    let o2 = drifter(&["study", "run", s, "--out-dir", o, "--shard", "1/2"]);
    assert!(!String::from_utf8_lossy(&o2.stderr).contains("already done"));
    assert_eq!(std::fs::read_to_string(&shard).unwrap(), text);
}

#[test]
fn a_whole_run_counts_as_done_only_with_a_matching_manifest() {
    let scratch = folder("manifest");
    let dir = scratch.path();
    let study = dir.join("tiny.toml");
    std::fs::write(&study, "name = \"tiny\"\ncases = [\"uniform-constant\"]\ngrid = 3\n").unwrap();
    let out = dir.join("out");
    let (s, o) = (study.to_str().unwrap(), out.to_str().unwrap());
    assert!(drifter(&["study", "run", s, "--out-dir", o]).status.success());
    let again = drifter(&["study", "run", s, "--out-dir", o]);
    assert!(String::from_utf8_lossy(&again.stderr).contains("already done"));
    // A Parquet file from elsewhere (or half a commit) is not "done".
    std::fs::write(out.join("tiny.parquet"), b"not parquet").unwrap();
    let third = drifter(&["study", "run", s, "--out-dir", o]);
    assert!(!String::from_utf8_lossy(&third.stderr).contains("already done"));
    assert_ne!(std::fs::read(out.join("tiny.parquet")).unwrap(), b"not parquet");
}

/// Kills a literal sweep at spread-out instants 20 times: the target is always absent or the
/// previous complete file, and the next complete run leaves no temporary file behind.
#[test]
fn a_killed_run_never_leaves_a_partial_target_or_stale_temporaries() {
    let scratch = folder("kill");
    let dir = scratch.path();
    let out = dir.join("map.csv");
    let o = out.to_str().unwrap();
    let args =
        ["sweep", "--engine", "literal", "--case", "uniform-constant", "--grid", "9", "--out", o];
    let first = std::time::Instant::now();
    assert!(drifter(&args).status.success());
    let full = first.elapsed();
    let reference = std::fs::read(&out).unwrap();
    for k in 0..20u32 {
        let mut child = Command::new(env!("CARGO_BIN_EXE_drifter")).args(args).spawn().unwrap();
        // Spread the kills over the whole run, the write at its end included.
        std::thread::sleep(full.mul_f64(0.05 * f64::from(k) + 0.02 * f64::from(k % 3)));
        let _ = child.kill();
        let _ = child.wait();
        let now = std::fs::read(&out).unwrap();
        assert_eq!(now, reference, "kill {k}: the target changed");
    }
    assert!(drifter(&args).status.success());
    let left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

/// No spelling of an input as `--out` or `--figure` replaces it: `./t.csv`, its absolute path, a
/// symlink and a hard link to it are refused before any work, and both files stay as they were.
#[test]
fn estimate_refuses_every_spelling_of_an_input_as_an_output() {
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path();
    let track = dir.join("t.csv");
    measured_track(&track);
    let before = std::fs::read(&track).unwrap();
    std::os::unix::fs::symlink(&track, dir.join("link.csv")).unwrap();
    std::fs::hard_link(&track, dir.join("hard.csv")).unwrap();
    let absolute = track.canonicalize().unwrap();
    for (flag, spelling) in [
        ("--out", "./t.csv".into()),
        ("--out", absolute.to_str().unwrap().to_string()),
        ("--out", "link.csv".into()),
        ("--out", "hard.csv".into()),
        ("--figure", "./t.csv".into()),
        ("--figure", "link.csv".into()),
    ] {
        let mut c = Command::new(env!("CARGO_BIN_EXE_drifter"));
        c.current_dir(dir).args(["estimate", "--case", "parabolic-constant", "--track", "t.csv"]);
        if flag == "--out" {
            c.args(["--out", &spelling]);
        } else {
            c.args(["--out", "r.toml", "--figure", &spelling]);
        }
        let o = c.output().unwrap();
        assert!(!o.status.success(), "{flag} {spelling} was accepted");
        assert!(String::from_utf8_lossy(&o.stderr).contains("also an input"), "{flag} {spelling}");
        assert_eq!(std::fs::read(&track).unwrap(), before, "{flag} {spelling} changed the track");
        assert!(!dir.join("r.toml").exists(), "{flag} {spelling} wrote a result");
    }
}

/// Tables, result files and figures are created as a plain file would be, with 0666 less the
/// umask (colleagues on a shared cluster keep read access), and no temporary file stays behind.
#[test]
fn outputs_honour_the_umask_and_leave_no_temporary_behind() {
    use std::os::unix::fs::PermissionsExt;
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path();
    let bin = env!("CARGO_BIN_EXE_drifter");
    let script = format!(
        "umask 022 && {bin} sweep --case parabolic-constant --grid 3 --out table.csv && {bin} map --case parabolic-constant --grid 3 --out map.svg"
    );
    let o = Command::new("sh").current_dir(dir).args(["-c", &script]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in ["table.csv", "map.svg"] {
        let mode = std::fs::metadata(dir.join(name)).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o644, "{name}: mode {mode:o}");
    }
    let left: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporaries left: {left:?}");
}

/// A table under another format's name is refused before the work, `--noise-factor 0` is
/// refused by its flag, and `-` means standard output for a figure as for a table.
#[test]
fn tables_are_named_csv_noise_is_positive_and_a_figure_can_go_to_standard_output() {
    let scratch = folder("formats");
    let parquet = scratch.path().join("x.parquet");
    let p = parquet.to_str().unwrap();
    refused(&["crlb", "--case", "parabolic-constant", "--out", p], 1, &["--out", "CSV"], &parquet);
    refused(
        &["sweep", "--case", "parabolic-constant", "--grid", "3", "--out", p],
        1,
        &["--out", "CSV"],
        &parquet,
    );
    let toml = scratch.path().join("d.toml");
    let args = ["design", "--case", "parabolic-constant", "--family", "piecewise"];
    let more = ["--criterion", "a", "--horizon", "5", "--out", toml.to_str().unwrap()];
    let all: Vec<&str> = args.iter().chain(&more).chain(&["--csv", p]).copied().collect();
    refused(&all, 1, &["--csv", "CSV"], &toml);
    let csv = scratch.path().join("c.csv");
    refused(
        &[
            "crlb",
            "--case",
            "parabolic-constant",
            "--noise-factor",
            "0",
            "--out",
            csv.to_str().unwrap(),
        ],
        1,
        &["--noise-factor", "positive"],
        &csv,
    );
    let o = Command::new(env!("CARGO_BIN_EXE_drifter"))
        .args(["map", "--case", "parabolic-constant", "--grid", "3", "--out", "-"])
        .current_dir(scratch.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(o.stdout.starts_with(b"<svg"), "the figure went to standard output");
    assert!(!scratch.path().join("-").exists(), "no file named `-`");
}

/// One command's path flags for the spelling test: its fixed arguments and, per path flag,
/// whether it is read or written and the extension it takes.
struct PathCommand {
    args: &'static [&'static str],
    paths: &'static [(&'static str, bool, &'static str)],
}

/// Every command with two or more path arguments, and every pair of them: the second named as
/// any spelling of the first (the same name relative to the working folder, absolute, `./`,
/// through `sub/..`, a symlink, a hard link) is refused before any work, and every file is left
/// byte for byte as it was. The space is small enough to run whole (27 pairs × 6 spellings),
/// so every case of it runs rather than a random sample.
#[test]
fn no_command_writes_over_a_path_it_was_given_however_spelled() {
    const READ: bool = false;
    const WRITE: bool = true;
    let commands = [
        PathCommand {
            args: &["simulate"],
            paths: &[("--scenario", READ, "toml"), ("--out", WRITE, "csv")],
        },
        PathCommand {
            args: &["sweep", "--grid", "3"],
            paths: &[("--scenario", READ, "toml"), ("--out", WRITE, "csv")],
        },
        PathCommand {
            args: &["map", "--grid", "3"],
            paths: &[
                ("--scenario", READ, "toml"),
                ("--out", WRITE, "svg"),
                ("--data", WRITE, "csv"),
            ],
        },
        PathCommand {
            args: &["crlb"],
            paths: &[("--scenario", READ, "toml"), ("--out", WRITE, "csv")],
        },
        PathCommand {
            args: &["design", "--family", "piecewise", "--segments", "2", "--criterion", "a"],
            paths: &[
                ("--scenario", READ, "toml"),
                ("--out", WRITE, "toml"),
                ("--csv", WRITE, "csv"),
            ],
        },
        PathCommand {
            args: &["estimate", "--method", "ekf"],
            paths: &[
                ("--track", READ, "csv"),
                ("--scenario", READ, "toml"),
                ("--out", WRITE, "toml"),
                ("--figure", WRITE, "svg"),
                ("--online", WRITE, "csv"),
            ],
        },
        PathCommand {
            args: &["control", "--target-x", "0.2", "--horizon", "5"],
            paths: &[
                ("--scenario", READ, "toml"),
                ("--out", WRITE, "csv"),
                ("--figure", WRITE, "svg"),
            ],
        },
    ];
    let scratch = folder("spellings");
    let dir = scratch.path().canonicalize().unwrap();
    std::fs::create_dir(dir.join("sub")).unwrap();
    // Real inputs, so that a case the command failed to refuse would run and succeed.
    let track_file = dir.join("track.csv");
    measured_track(&track_file);
    let track = std::fs::read(&track_file).unwrap();
    let mut cases = 0;
    for (c, cmd) in commands.iter().enumerate() {
        for (i, &(_, _, ext_i)) in cmd.paths.iter().enumerate() {
            for (j, &(flag_j, writes_j, ext_j)) in cmd.paths.iter().enumerate() {
                if i == j || !writes_j {
                    continue;
                }
                for spelling in 0..6 {
                    // Fresh files for every case: the inputs as they should be, every output
                    // already there with content of its own, so that a write shows.
                    let files: Vec<PathBuf> = cmd
                        .paths
                        .iter()
                        .enumerate()
                        .map(|(k, (_, _, ext))| dir.join(format!("c{c}-p{k}.{ext}")))
                        .collect();
                    for (k, f) in files.iter().enumerate() {
                        let _ = std::fs::remove_file(f);
                        let text = match cmd.paths[k] {
                            (_, true, _) => format!("earlier output {k}\n").into_bytes(),
                            ("--track", _, _) => track.clone(),
                            _ => paper_toml().into_bytes(),
                        };
                        std::fs::write(f, text).unwrap();
                    }
                    let target = &files[i];
                    let name = target.file_name().unwrap().to_str().unwrap().to_string();
                    let link = dir.join(format!("link-{c}-{i}-{j}.{ext_j}"));
                    let _ = std::fs::remove_file(&link);
                    let spelled = match spelling {
                        0 => name.clone(),
                        1 => target.to_str().unwrap().to_string(),
                        2 => format!("./{name}"),
                        3 => format!("sub/../{name}"),
                        4 => {
                            std::os::unix::fs::symlink(target, &link).unwrap();
                            link.to_str().unwrap().to_string()
                        }
                        _ => {
                            std::fs::hard_link(target, &link).unwrap();
                            link.to_str().unwrap().to_string()
                        }
                    };
                    let mut args: Vec<String> = cmd.args.iter().map(|a| a.to_string()).collect();
                    for (k, (flag, _, _)) in cmd.paths.iter().enumerate() {
                        args.push(flag.to_string());
                        args.push(if k == j {
                            spelled.clone()
                        } else {
                            files[k].to_str().unwrap().to_string()
                        });
                    }
                    let before: Vec<Vec<u8>> =
                        files.iter().map(|f| std::fs::read(f).unwrap()).collect();
                    let o = Command::new(env!("CARGO_BIN_EXE_drifter"))
                        .current_dir(&dir)
                        .arg("--quiet")
                        .args(&args)
                        .output()
                        .unwrap();
                    let err = String::from_utf8_lossy(&o.stderr);
                    let what = format!("{args:?} ({flag_j} as {} of {}, .{ext_i})", spelling, name);
                    assert!(!o.status.success(), "{what}: accepted");
                    assert!(!err.contains("panicked"), "{what}: {err}");
                    for (f, b) in files.iter().zip(&before) {
                        assert_eq!(&std::fs::read(f).unwrap(), b, "{what} changed {}", f.display());
                    }
                    let _ = std::fs::remove_file(&link);
                    cases += 1;
                }
            }
        }
    }
    assert_eq!(cases, 27 * 6);
}
