//! The Makefile follows the figure registry: every registered figure has a rule that draws it
//! with its own id, `make figures` builds exactly the paper's part of the registry and `make all`
//! every registered output.

use std::path::Path;
use std::process::Command;

use drifter_analysis::figures::Part;

/// `make` with `args`, its list of laws taken from this test's own binary (`drifter laws`), so
/// that the dry run neither builds nor writes anything.
fn make(args: &[&str]) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let laws =
        Command::new(env!("CARGO_BIN_EXE_drifter")).arg("laws").output().expect("drifter runs");
    let names =
        String::from_utf8(laws.stdout).unwrap().split_whitespace().collect::<Vec<_>>().join(" ");
    let scratch = tempfile::tempdir().unwrap();
    let mk = scratch.path().join("laws.mk");
    std::fs::write(&mk, format!("LAWS := {names}\n")).unwrap();
    let mk = mk.to_str().unwrap().to_string();
    let mut all = vec![format!("LAWS_MK={mk}"), "-o".into(), mk];
    all.extend(args.iter().map(|a| a.to_string()));
    let out = Command::new("make").current_dir(&root).args(&all).output().expect("make runs");
    assert!(out.status.success(), "make {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn every_registered_figure_has_a_make_rule_that_draws_it() {
    for spec in drifter_analysis::figures::registry() {
        let target = format!("/nonexistent-fig/{}", spec.output);
        let plan = make(&["-n", "-B", "FIG=/nonexistent-fig", "DATA=/nonexistent-data", &target]);
        let draw = format!("figure {} --data /nonexistent-data --out {target}", spec.id);
        assert!(plan.contains(&draw), "no rule draws {} as `{draw}`:\n{plan}", spec.output);
        for input in &spec.inputs {
            // Each input has a compute rule of its own, run by the figure's plan (a command
            // may write several inputs into the data folder, so look for the rule, not the name).
            let input_plan = make(&[
                "-n",
                "-B",
                "FIG=/nonexistent-fig",
                "DATA=/nonexistent-data",
                &format!("/nonexistent-data/{input}"),
            ]);
            let compute = input_plan
                .lines()
                .rfind(|l| l.starts_with("target/debug/drifter "))
                .unwrap_or_else(|| panic!("{}: no rule computes {input}", spec.id));
            assert!(plan.contains(compute), "{}: input {input} not made by its plan", spec.id);
        }
        assert!(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(spec.module).exists(),
            "{}",
            spec.module
        );
    }
}

/// The dry run of `make GOAL` with every output folder elsewhere.
fn plan(goal: &str) -> String {
    make(&[
        "-n",
        "-B",
        "FIG=/nonexistent-fig",
        "DATA=/nonexistent-data",
        "SUMMARY=/nonexistent-sum",
        "EMBED=",
        goal,
    ])
}

/// The figures the dry run of `make GOAL` draws, sorted.
fn planned_figures(goal: &str) -> Vec<String> {
    let plan = plan(goal);
    let mut planned: Vec<String> = plan
        .lines()
        .filter(|l| l.contains(" figure "))
        .filter_map(|l| l.split("--out /nonexistent-fig/").nth(1))
        .map(String::from)
        .collect();
    planned.sort();
    planned
}

/// The registered figures of `part` (all of them for `None`), sorted.
fn registered(part: Option<Part>) -> Vec<String> {
    let mut names: Vec<String> = drifter_analysis::figures::registry()
        .into_iter()
        .filter(|f| part.is_none_or(|p| f.part == p))
        .map(|f| f.output)
        .collect();
    names.sort();
    names
}

#[test]
fn make_figures_builds_exactly_the_papers_part_of_the_registry() {
    assert_eq!(planned_figures("figures"), registered(Some(Part::Paper)));
}

#[test]
fn make_all_builds_exactly_the_registry() {
    assert_eq!(planned_figures("all"), registered(None));
}

/// `make all` runs every study whose outputs CI checks byte for byte, and `make figures` only
/// the paper's.
#[test]
fn make_all_runs_every_study_and_make_figures_the_papers_only() {
    let all = plan("all");
    let figures = plan("figures");
    for study in ["reproduce", "summary"] {
        assert!(figures.contains(&format!("drifter {study} ")), "make figures lacks {study}");
    }
    for study in
        ["estimators", "identifiability", "design-study", "control-study", "steering-study"]
    {
        assert!(all.contains(&format!("drifter {study} ")), "make all lacks {study}");
        assert!(!figures.contains(&format!("drifter {study} ")), "make figures runs {study}");
    }
}
