//! Declarative studies: members, shards and merging.

use std::path::Path;

use drifter_analysis::study::{
    merge, run_rows, run_shard, run_summaries, shard_done, shard_file_name, Study,
};

const STUDY: &str = r#"
name = "test-study"
cases = ["parabolic-constant", "uniform-sinusoidal"]
grid = 9

[[axis]]
field = "convention"
values = ["rigid-body", "as-printed"]

[[axis]]
name = "pair"
fields = ["label.pair", "geometry.spacing_m", "geometry.angle_deg"]
values = [["narrow", 0.3, 0.0], ["paper", 0.53, 0.0], ["swapped", 0.53, 180.0]]

[[axis]]
field = "estimator"
values = [
    { law = "normalized-gradient", gain_diagonal = [5e5, 5e5] },
    { law = "drem", forgetting_1_s = 0.0, rho = 5e5, gamma_1_s = 10.0 },
]
"#;

fn study() -> Study {
    Study::from_toml(STUDY, Path::new(".")).unwrap()
}

fn shards(s: &Study, n: usize) -> Vec<(String, String)> {
    (1..=n).map(|k| (shard_file_name(s, k, n), run_shard(s, k, n, &|_, _| {}).unwrap())).collect()
}

#[test]
fn members_are_the_product_of_the_axes_with_the_last_axis_fastest() {
    let s = study();
    assert_eq!(s.members(), 12);
    assert_eq!(s.member_indices(0), vec![0, 0, 0]);
    assert_eq!(s.member_indices(1), vec![0, 0, 1]);
    assert_eq!(s.member_indices(11), vec![1, 2, 1]);
    let (sc, grid) = s.member_scenario(11, "uniform-sinusoidal").unwrap();
    assert_eq!(grid, 9);
    assert_eq!(sc.convention, drifter::model::Convention::AsPrinted);
    assert_eq!(sc.estimator.name(), "drem");
    // The swapped pair: rudder 1 on the +x side.
    assert!(sc.rudders[0].centre_body_m[0] > 0.2, "{:?}", sc.rudders[0].centre_body_m);
}

#[test]
fn a_sharded_run_merges_to_the_same_bytes_as_a_whole_run_whatever_the_split() {
    let s = study();
    let whole = merge(&s, &shards(&s, 1)).unwrap();
    // 5 shards of 12 members are uneven, and 13 leaves one shard empty.
    for n in [2, 5, 13] {
        let mut parts = shards(&s, n);
        parts.reverse(); // order of the files given must not matter
        let merged = merge(&s, &parts).unwrap();
        assert!(merged.0 == whole.0, "CSV differs for {n} shards");
        assert!(merged.1 == whole.1, "Parquet differs for {n} shards");
    }
    let text = String::from_utf8(whole.0).unwrap();
    assert_eq!(text.lines().filter(|l| !l.starts_with('#')).count(), 1 + 12 * 2);
    assert!(text.contains("member,convention,pair.label.pair,pair.geometry.spacing_m"), "{text}");
}

/// The summaries-only run skips the band and the horizon error, not the convergence times: its
/// statistics are those of the full run, bit for bit (the reproduction study's calibration
/// relies on it).
#[test]
fn summaries_alone_equal_the_full_runs_summaries_bit_for_bit() {
    let s = study();
    let rows = run_rows(&s, 2, 3, &|_, _| {}).unwrap();
    let summaries = run_summaries(&s, 2, 3, &|_, _| {}).unwrap();
    assert_eq!(rows.len(), summaries.len());
    for (r, (member, case, summary)) in rows.iter().zip(&summaries) {
        assert_eq!((r.member, &r.case), (*member, case));
        assert_eq!(format!("{:?}", r.metrics.summary), format!("{summary:?}"));
    }
    assert!(summaries.iter().any(|x| x.2.converged > 0), "no member converged: a weak test");
}

#[test]
fn merge_refuses_missing_duplicate_foreign_and_incomplete_shards() {
    let s = study();
    let parts = shards(&s, 3);
    let err = merge(&s, &parts[..2]).unwrap_err().to_string();
    assert!(err.contains("missing shard(s) 3/3"), "{err}");
    let mut dup = parts.clone();
    dup[2] = (String::from("copy-of-1.csv"), parts[0].1.clone());
    let err = merge(&s, &dup).unwrap_err().to_string();
    assert!(err.contains("duplicate shard 1/3"), "{err}");
    let other = Study::from_toml(&STUDY.replace("grid = 9", "grid = 7"), Path::new(".")).unwrap();
    let mut foreign = parts.clone();
    foreign[1] = ("other.csv".into(), run_shard(&other, 2, 3, &|_, _| {}).unwrap());
    let err = merge(&s, &foreign).unwrap_err().to_string();
    assert!(err.contains("other.csv: foreign shard"), "{err}");
    let mut mixed = parts.clone();
    mixed[1] = ("split-in-2.csv".into(), run_shard(&s, 2, 2, &|_, _| {}).unwrap());
    let err = merge(&s, &mixed).unwrap_err().to_string();
    assert!(err.contains("does not belong to a split into 3"), "{err}");
    let mut cut = parts.clone();
    let lines: Vec<&str> = parts[0].1.lines().collect();
    cut[0].1 = lines[..lines.len() - 1].join("\n") + "\n";
    let err = merge(&s, &cut).unwrap_err().to_string();
    assert!(err.contains("incomplete shard"), "{err}");
}

#[test]
fn a_finished_shard_is_recognised_and_a_truncated_or_foreign_one_is_not() {
    let s = study();
    let scratch = tempfile::tempdir().unwrap();
    let path = scratch.path().join(shard_file_name(&s, 2, 3));
    assert!(!shard_done(&s, &path, 2, 3), "nothing written yet");
    let text = run_shard(&s, 2, 3, &|_, _| {}).unwrap();
    std::fs::write(&path, &text).unwrap();
    assert!(shard_done(&s, &path, 2, 3));
    assert!(!shard_done(&s, &path, 1, 3), "another shard's number");
    std::fs::write(&path, &text[..text.len() / 2]).unwrap();
    assert!(!shard_done(&s, &path, 2, 3), "truncated");
    let other = Study::from_toml(&STUDY.replace("grid = 9", "grid = 7"), Path::new(".")).unwrap();
    std::fs::write(&path, run_shard(&other, 2, 3, &|_, _| {}).unwrap()).unwrap();
    assert!(!shard_done(&s, &path, 2, 3), "foreign");
}

#[test]
fn bad_study_files_are_rejected_naming_the_axis_and_field() {
    let bad = |from: &str, to: &str| {
        Study::from_toml(&STUDY.replace(from, to), Path::new("."))
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    let e = bad("field = \"convention\"", "field = \"convention_typo\"");
    assert!(e.contains("convention_typo") && e.contains("no such field"), "{e}");
    let e = bad("\"as-printed\"", "\"upside-down\"");
    assert!(e.contains("upside-down"), "{e}");
    let e = bad("[\"narrow\", 0.3, 0.0]", "[\"narrow\", 0.3]");
    assert!(e.contains("axis 2") && e.contains("3 entries"), "{e}");
    let e = bad("gain_diagonal = [5e5, 5e5]", "gain_diagonal = [5e5, -1.0]");
    assert!(e.contains("estimator.gain_diagonal[1]"), "{e}");
    let e = bad("name = \"test-study\"", "name = \"a/b\"");
    assert!(e.contains("name"), "{e}");
}

/// The study files of `analysis/studies/` that mirror built-in studies must hold the same
/// content (same fingerprint), so that running them on a cluster reproduces `make all`.
#[test]
fn committed_study_files_match_the_studies_the_pipeline_builds() {
    use drifter::model::Convention;
    use drifter_analysis::studies::{estimators, reproduction::scan};
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies");
    let load = |f: &str| Study::load(&dir.join(f)).unwrap().fingerprint;
    assert_eq!(load("repro-sensitivity.toml"), scan::sensitivity_study(101).unwrap().fingerprint);
    assert_eq!(
        load("repro-calibration.toml"),
        scan::coarse_calibration_study(101, Convention::RigidBody).unwrap().fingerprint
    );
    assert_eq!(load("estimators-noise.toml"), estimators::noise_study(21).unwrap().0.fingerprint);
    use drifter_analysis::studies::reproduction::search;
    assert_eq!(load("repro-search.toml"), search::search_study().unwrap().fingerprint);
}

const DESIGN: &str = r#"
name = "design-study"
cases = ["parabolic-constant"]
grid = 5

[[axis]]
name = "configuration"
design = "sobol"
members = 16

[[axis.dimension]]
field = "geometry.spacing_m"
range = [0.3, 0.9]

[[axis.dimension]]
field = "input.angle_reference"
levels = ["first-axis", "second-axis"]
"#;

/// A design axis draws its members, any shard split merges to the whole run's bytes, and the
/// study file written back is the same study.
#[test]
fn a_sobol_design_axis_runs_sharded_to_the_same_bytes_and_writes_back_to_the_same_study() {
    let s = Study::from_toml(DESIGN, Path::new(".")).unwrap();
    assert_eq!(s.members(), 16);
    let (whole, _) = merge(&s, &shards(&s, 1)).unwrap();
    let (three, _) = merge(&s, &shards(&s, 3)).unwrap();
    assert_eq!(whole, three);
    let back = Study::from_toml(&s.to_toml().unwrap(), Path::new(".")).unwrap();
    assert_eq!(back.fingerprint, s.fingerprint);
    // The second reading turns the rudder angles of eq (26) by π/2.
    let (a, _) = s.member_scenario(1, "parabolic-constant").unwrap();
    let read = s.value(1, &drifter_analysis::study::Field::AngleReference).unwrap();
    let angles = match &a.input {
        drifter::input::InputConfig::Constant(c) => c.angles_rad.clone(),
        _ => unreachable!(),
    };
    let want = if read.as_str() == Some("second-axis") {
        std::f64::consts::PI
    } else {
        std::f64::consts::FRAC_PI_2
    };
    assert!((angles[0] + 0.1 - want).abs() < 1e-12, "{read}: {angles:?}");
}

#[test]
fn bad_design_axes_are_rejected_naming_the_axis() {
    let bad = |from: &str, to: &str| {
        Study::from_toml(&DESIGN.replace(from, to), Path::new("."))
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    let e = bad("design = \"sobol\"", "design = \"halton\"");
    assert!(e.contains("axis 1") && e.contains("halton"), "{e}");
    let e = bad("members = 16", "");
    assert!(e.contains("axis 1") && e.contains("members"), "{e}");
    let e = bad("range = [0.3, 0.9]", "range = [0.9, 0.3]");
    assert!(e.contains("geometry.spacing_m") && e.contains("lo < hi"), "{e}");
    let e = bad("\"second-axis\"]", "\"upside-down\"]");
    assert!(e.contains("input.angle_reference") && e.contains("upside-down"), "{e}");
}

#[test]
fn a_noise_stream_gives_each_case_its_own_draws_and_each_index_its_own() {
    // Why: a noise axis crossed with several cases would otherwise give every case the same
    // records, and one lucky draw would move every case's row together.
    let text = r#"
name = "stream-study"
cases = ["parabolic-constant", "uniform-sinusoidal"]
grid = 3

[[axis]]
name = "noise"
fields = ["measurement", "measurement.seed_stream"]
values = [
    [{ model = "sampled", rate_hz = 10.0, position_sigma_m = 0.02, velocity_sigma_m_s = 0.05, heading_sigma_rad = 0.01, angular_velocity_sigma_rad_s = 0.005, seed = 0 }, 0],
    [{ model = "sampled", rate_hz = 10.0, position_sigma_m = 0.02, velocity_sigma_m_s = 0.05, heading_sigma_rad = 0.01, angular_velocity_sigma_rad_s = 0.005, seed = 0 }, 1],
]
"#;
    let s = Study::from_toml(text, Path::new(".")).unwrap();
    let seed = |m: usize, case: &str| match s.member_scenario(m, case).unwrap().0.measurement {
        drifter::measurement::Measurement::Sampled(n) => n.seed,
        other => panic!("{other:?}"),
    };
    let (a0, b0) = (seed(0, "parabolic-constant"), seed(0, "uniform-sinusoidal"));
    let a1 = seed(1, "parabolic-constant");
    assert_ne!(a0, b0, "two cases share a draw");
    assert_ne!(a0, a1, "two indices share a draw");
    assert_eq!(
        a0,
        drifter_analysis::seeds::Stream::new("stream-study").case("parabolic-constant").seed(0)
    );
    let bad = text.replace("}, 1]", "}, -1]");
    let err = Study::from_toml(&bad, Path::new("."))
        .and_then(|s| s.member_scenario(1, "parabolic-constant").map(|_| ()));
    assert!(err.unwrap_err().to_string().contains("measurement.seed_stream"));
}
