//! Faults at a write: a full disk and a kill, at every write of every command that writes files.
//!
//! A full disk is made with the file-size limit (`ulimit -f`, in KiB blocks under bash) and
//! SIGXFSZ ignored: a write past the limit then fails with `EFBIG`, as a write to a full disk
//! fails with `ENOSPC`, without needing a small file system. Left at its default, SIGXFSZ kills
//! the process at that write instead. The limit is set inside each output in turn, so that the
//! fault falls in every output (figures, tables, TOML, Parquet) with the smaller ones written.
//!
//! What must hold after each faulted run: every output is byte for byte either the earlier run's
//! file or the new run's complete file, never a part of one; a run that did not write all its
//! outputs does not exit 0; a run that failed (rather than was killed) leaves no temporary file;
//! and the next run cleans up after a killed one.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Output};

/// One command: its arguments for the earlier run and for the new run (the same output names,
/// different content), and the outputs both write, relative to the working folder.
struct Writer {
    name: &'static str,
    earlier: Vec<String>,
    new: Vec<String>,
    outputs: Vec<&'static str>,
}

fn args(list: &[&str]) -> Vec<String> {
    list.iter().map(|a| a.to_string()).collect()
}

fn run(dir: &Path, args: &[String], limit_kib: Option<u64>, kill: bool) -> Output {
    let bin = env!("CARGO_BIN_EXE_drifter");
    let mut script = String::new();
    if let Some(l) = limit_kib {
        if !kill {
            script.push_str("trap '' XFSZ; ");
        }
        script.push_str(&format!("ulimit -f {l}; "));
    }
    script.push_str("exec \"$0\" --quiet \"$@\"");
    Command::new("bash")
        .current_dir(dir)
        .arg("-c")
        .arg(script)
        .arg(bin)
        .args(args)
        .output()
        .expect("bash runs")
}

/// Every file below `dir`, relative to it, with its bytes.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

fn temporaries(dir: &Path) -> Vec<String> {
    files(dir).into_keys().filter(|n| n.ends_with(".tmp")).collect()
}

/// Sets `dir`'s outputs to `state` (removing those `state` lacks).
fn restore(dir: &Path, outputs: &[&str], state: &BTreeMap<String, Vec<u8>>) {
    for o in outputs {
        let p = dir.join(o);
        let _ = std::fs::remove_file(&p);
        if let Some(bytes) = state.get(*o) {
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(&p, bytes).unwrap();
        }
    }
}

const STUDY: &str = r#"
name = "fault-study"
cases = ["parabolic-constant"]
grid = GRID

[[axis]]
field = "convention"
values = ["rigid-body", "as-printed"]
"#;

fn writers(dir: &Path) -> Vec<Writer> {
    let track = dir.join("t.csv");
    let sim = run(
        dir,
        &args(&["simulate", "--case", "parabolic-constant", "--measured", "--horizon", "10"])
            .into_iter()
            .chain(["--out".into(), track.to_str().unwrap().into()])
            .collect::<Vec<_>>(),
        None,
        false,
    );
    assert!(sim.status.success(), "{}", String::from_utf8_lossy(&sim.stderr));
    std::fs::write(dir.join("a.toml"), STUDY.replace("GRID", "3")).unwrap();
    std::fs::write(dir.join("b.toml"), STUDY.replace("GRID", "4")).unwrap();
    let estimate = |method: &str| {
        args(&[
            "estimate", "--track", "t.csv", "--method", method, "--out", "r.toml", "--figure",
            "r.svg", "--online", "o.csv",
        ])
    };
    let design = |horizon: &str| {
        let fixed = ["design", "--family", "piecewise", "--segments", "2", "--criterion", "a"];
        let fast = ["--starts", "1", "--iterations", "20", "--horizon", horizon];
        let mut a = args(&fixed);
        a.extend(args(&fast));
        a.extend(args(&["--out", "d.toml", "--csv", "d.csv"]));
        a
    };
    let control = |target: &str| {
        let mut a = args(&["control", "--target-x", target, "--horizon", "5"]);
        a.extend(args(&["--out", "c.csv", "--figure", "c.svg"]));
        a
    };
    vec![
        Writer {
            name: "map",
            earlier: args(&["map", "--grid", "3", "--out", "m.svg", "--data", "m.csv"]),
            new: args(&["map", "--grid", "4", "--out", "m.svg", "--data", "m.csv"]),
            outputs: vec!["m.svg", "m.csv"],
        },
        Writer {
            name: "estimate",
            earlier: estimate("ekf"),
            new: estimate("iekf"),
            outputs: vec!["r.toml", "r.svg", "o.csv"],
        },
        Writer {
            name: "design",
            earlier: design("3"),
            new: design("4"),
            outputs: vec!["d.toml", "d.csv"],
        },
        Writer {
            name: "control",
            earlier: control("0.2"),
            new: control("0.3"),
            outputs: vec!["c.csv", "c.svg"],
        },
        Writer {
            name: "simulate",
            earlier: args(&["simulate", "--measured", "--horizon", "5", "--out", "x.parquet"]),
            new: args(&["simulate", "--measured", "--horizon", "6", "--out", "x.parquet"]),
            outputs: vec!["x.parquet"],
        },
        Writer {
            name: "crlb",
            earlier: args(&["crlb", "--horizon", "5", "--out", "b.csv"]),
            new: args(&["crlb", "--horizon", "6", "--out", "b.csv"]),
            outputs: vec!["b.csv"],
        },
        Writer {
            name: "study run",
            earlier: args(&["study", "run", "a.toml", "--out-dir", "s"]),
            new: args(&["study", "run", "b.toml", "--out-dir", "s", "--force"]),
            outputs: vec!["s/fault-study.csv", "s/fault-study.parquet"],
        },
        Writer {
            name: "study run --shard",
            earlier: args(&["study", "run", "a.toml", "--out-dir", "s", "--shard", "1/2"]),
            new: args(&["study", "run", "b.toml", "--out-dir", "s", "--shard", "1/2", "--force"]),
            outputs: vec!["s/shards/fault-study.shard-1-of-2.csv"],
        },
    ]
}

/// Every command's outputs, earlier and new, and a full disk and a kill with the limit inside each
/// output in turn: each output is the earlier file or the new one whole.
#[test]
fn a_full_disk_or_a_kill_at_any_write_leaves_every_output_whole() {
    let scratch = tempfile::Builder::new().prefix("drifter-faults-").tempdir().unwrap();
    let dir = scratch.path();
    let mut faulted = 0;
    for w in writers(dir) {
        let o = run(dir, &w.new, None, false);
        assert!(o.status.success(), "{}: {}", w.name, String::from_utf8_lossy(&o.stderr));
        let new = files(dir);
        let o = run(dir, &w.earlier, None, false);
        assert!(o.status.success(), "{}: {}", w.name, String::from_utf8_lossy(&o.stderr));
        let earlier = files(dir);
        for out in &w.outputs {
            assert_ne!(earlier[*out], new[*out], "{}: {out} must differ between the runs", w.name);
        }
        // The limit holds for each file on its own, so what a limit faults changes only at the
        // outputs' sizes: 0, and for each output half its size and the last whole KiB below it,
        // fault every output in turn with the smaller ones written whole.
        let mut limits = vec![0];
        for out in &w.outputs {
            let kib = new[*out].len() as u64 / 1024;
            limits.extend([kib / 2, kib.saturating_sub(1)]);
        }
        limits.sort_unstable();
        limits.dedup();
        let started = std::time::Instant::now();
        for &limit in &limits {
            for kill in [false, true] {
                restore(dir, &w.outputs, &earlier);
                let o = run(dir, &w.new, Some(limit), kill);
                let err = String::from_utf8_lossy(&o.stderr);
                let what =
                    format!("{} with {limit} KiB ({})", w.name, ["full", "kill"][kill as usize]);
                assert!(!err.contains("panicked"), "{what}: {err}");
                let now = files(dir);
                let mut complete = true;
                for out in &w.outputs {
                    let b = now.get(*out).unwrap_or_else(|| panic!("{what}: {out} was removed"));
                    assert!(
                        b == &earlier[*out] || b == &new[*out],
                        "{what}: {out} is neither the earlier file nor the new one ({} bytes)",
                        b.len()
                    );
                    complete &= b == &new[*out];
                }
                if !complete {
                    assert!(!o.status.success(), "{what}: exit 0 with an output not written");
                    faulted += 1;
                }
                if !kill {
                    assert!(temporaries(dir).is_empty(), "{what}: left {:?}", temporaries(dir));
                    if !complete {
                        assert!(err.starts_with("drifter: "), "{what}: {err}");
                    }
                }
            }
        }
        eprintln!("{}: limits {limits:?} KiB in {:.1} s", w.name, started.elapsed().as_secs_f64());
        // After the kills: the next complete run leaves no temporary file.
        let o = run(dir, &w.new, None, false);
        assert!(o.status.success(), "{}", w.name);
        assert!(temporaries(dir).is_empty(), "{}: left {:?}", w.name, temporaries(dir));
    }
    eprintln!("{faulted} faulted runs");
    assert!(faulted > 20, "only {faulted} runs were faulted");
}
