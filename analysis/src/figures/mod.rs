//! The figure registry: every figure the pipeline draws, listed once.
//!
//! Each entry names the paper figure it reproduces (if any), the data files it reads (relative
//! to the data folder, all written by the CLI's compute stages), the SVG it writes, and the
//! module that draws it, and the part of the pipeline it belongs to ([`Part`]: `make figures`
//! draws the paper's, `make all` every one). The Makefile's figure rules follow this list; a test
//! checks that they agree. Drawing code reads data only: it never integrates anything.

mod bench_fig;
mod common;
pub mod control_fig;
mod convergence_map;
mod design_fig;
pub mod estimate_fig;
mod estimators_fig;
mod flow_profile;
mod identifiability_fig;
mod search_fig;
mod sensitivity_fig;
mod spectra_fig;
pub mod steering_fig;
pub mod study_plot;
mod trajectory_fig;

use std::path::Path;

use drifter::scenario::Case;

use crate::error::{Error, Result};
use crate::paths::{self, sweep_file, trajectory_file, FLOW_PROFILE_FILE, SENSITIVITY_FILE};
use crate::studies::reproduction::search_tables;

pub use common::register_fonts;
pub use convergence_map::{draw_table as draw_map_table, scenario_title};

/// How a figure is drawn: from the data folder to the output file.
pub type Draw = fn(&FigureSpec, &Path, &Path) -> Result<()>;

/// The two parts of the pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// The paper's results and their reproduction (`make figures`): Figs 2–7, the trajectories
    /// behind Fig 7, and the reproduction report's figures, the joint search's included.
    Paper,
    /// The studies beyond the paper (`make all` adds them): the estimator comparison, the
    /// identifiability study, the experiment design, the benchmark history.
    Beyond,
}

impl Part {
    /// The name `drifter registry` prints.
    pub fn name(self) -> &'static str {
        match self {
            Part::Paper => "paper",
            Part::Beyond => "beyond",
        }
    }
}

/// One figure of the pipeline.
#[derive(Clone)]
pub struct FigureSpec {
    /// Identifier used on the command line (`drifter figure ID`).
    pub id: String,
    /// The paper's figure it reproduces, if any.
    pub paper_figure: Option<&'static str>,
    /// Which part of the pipeline draws it: `make figures` (the paper) or `make all`.
    pub part: Part,
    /// Data files read, relative to the data folder.
    pub inputs: Vec<String>,
    /// SVG file written, relative to the figures folder.
    pub output: String,
    /// Source file of the drawing module, relative to the repository root.
    pub module: &'static str,
    /// The paper case, for per-case figures.
    pub case: Option<Case>,
    /// Drawing function.
    pub draw: Draw,
}

/// All figures, in the paper's order, then the extras.
pub fn registry() -> Vec<FigureSpec> {
    let mut figs = vec![FigureSpec {
        id: "fig2".into(),
        paper_figure: Some("2"),
        part: Part::Paper,
        inputs: vec![FLOW_PROFILE_FILE.into()],
        output: "fig2-flow-profile.svg".into(),
        module: "analysis/src/figures/flow_profile.rs",
        case: None,
        draw: flow_profile::draw,
    }];
    for case in Case::ALL {
        figs.push(FigureSpec {
            id: format!("fig{}", case.paper_figure()),
            paper_figure: Some(["3", "4", "5", "6"][case.paper_figure() as usize - 3]),
            part: Part::Paper,
            inputs: vec![sweep_file(case)],
            output: format!("fig{}-{}.svg", case.paper_figure(), case.name()),
            module: "analysis/src/figures/convergence_map.rs",
            case: Some(case),
            draw: convergence_map::draw,
        });
    }
    let trajectories: Vec<String> = Case::ALL.iter().map(|&c| trajectory_file(c)).collect();
    figs.push(FigureSpec {
        id: "fig7".into(),
        paper_figure: Some("7"),
        part: Part::Paper,
        inputs: trajectories.clone(),
        output: "fig7-spectra-phi22.svg".into(),
        module: "analysis/src/figures/spectra_fig.rs",
        case: None,
        draw: spectra_fig::draw_phi22,
    });
    figs.push(FigureSpec {
        id: "fig7-db".into(),
        paper_figure: Some("7 (dB)"),
        part: Part::Paper,
        inputs: trajectories.clone(),
        output: "fig7-spectra-phi22-db.svg".into(),
        module: "analysis/src/figures/spectra_fig.rs",
        case: None,
        draw: spectra_fig::draw_phi22_db,
    });
    figs.push(FigureSpec {
        id: "fig7-all".into(),
        paper_figure: Some("7 (all elements)"),
        part: Part::Paper,
        inputs: trajectories,
        output: "fig7-spectra-all.svg".into(),
        module: "analysis/src/figures/spectra_fig.rs",
        case: None,
        draw: spectra_fig::draw_all,
    });
    for case in Case::ALL {
        figs.push(FigureSpec {
            id: format!("trajectory-{}", case.name()),
            paper_figure: None,
            part: Part::Paper,
            inputs: vec![trajectory_file(case)],
            output: format!("extra-trajectory-{}.svg", case.name()),
            module: "analysis/src/figures/trajectory_fig.rs",
            case: Some(case),
            draw: trajectory_fig::draw,
        });
    }
    figs.push(FigureSpec {
        id: "repro-sensitivity".into(),
        paper_figure: None,
        part: Part::Paper,
        inputs: vec![SENSITIVITY_FILE.into()],
        output: "repro-sensitivity.svg".into(),
        module: "analysis/src/figures/sensitivity_fig.rs",
        case: None,
        draw: sensitivity_fig::draw,
    });
    for case in Case::ALL {
        figs.push(FigureSpec {
            id: format!("repro-trench-{}", case.name()),
            paper_figure: Some(["3", "4", "5", "6"][case.paper_figure() as usize - 3]),
            part: Part::Paper,
            inputs: vec![sweep_file(case)],
            output: format!("repro-trench-{}.svg", case.name()),
            module: "analysis/src/figures/convergence_map.rs",
            case: Some(case),
            draw: convergence_map::draw_with_trench,
        });
    }
    estimator_figures(&mut figs);
    identification_figures(&mut figs);
    pipeline_figures(&mut figs);
    figs
}

/// The estimator comparison's figures.
fn estimator_figures(figs: &mut Vec<FigureSpec>) {
    for law in crate::studies::estimators::law::law_names() {
        for case in Case::ALL {
            figs.push(FigureSpec {
                id: format!("estimators-{law}-{}", case.name()),
                paper_figure: None,
                part: Part::Beyond,
                inputs: vec![paths::estimator_map_file(&law, case)],
                output: format!("estimators-{law}-{}.svg", case.name()),
                module: "analysis/src/figures/convergence_map.rs",
                case: Some(case),
                draw: convergence_map::draw,
            });
        }
    }
    figs.push(FigureSpec {
        id: "estimators-summary".into(),
        paper_figure: None,
        part: Part::Beyond,
        inputs: vec![paths::ESTIMATORS_SUMMARY_FILE.into()],
        output: "estimators-summary.svg".into(),
        module: "analysis/src/figures/estimators_fig.rs",
        case: None,
        draw: estimators_fig::draw_summary,
    });
    for case in Case::ALL {
        figs.push(FigureSpec {
            id: format!("estimators-conditioning-{}", case.name()),
            paper_figure: None,
            part: Part::Beyond,
            inputs: vec![paths::conditioning_file(case)],
            output: format!("estimators-conditioning-{}.svg", case.name()),
            module: "analysis/src/figures/estimators_fig.rs",
            case: Some(case),
            draw: estimators_fig::draw_conditioning,
        });
    }
}

/// The identifiability and experiment-design figures.
fn identification_figures(figs: &mut Vec<FigureSpec>) {
    for (id, draw) in [
        ("bound", identifiability_fig::draw_bound as Draw),
        ("rms", identifiability_fig::draw_rms),
        ("efficiency", identifiability_fig::draw_efficiency),
    ] {
        figs.push(FigureSpec {
            id: format!("identifiability-{id}"),
            paper_figure: None,
            part: Part::Beyond,
            inputs: vec![paths::IDENTIFIABILITY_FILE.into()],
            output: format!("identifiability-{id}.svg"),
            module: "analysis/src/figures/identifiability_fig.rs",
            case: None,
            draw,
        });
    }
    for case in Case::ALL {
        figs.push(FigureSpec {
            id: format!("identifiability-ellipses-{}", case.name()),
            paper_figure: Some(["3", "4", "5", "6"][case.paper_figure() as usize - 3]),
            part: Part::Beyond,
            inputs: vec![sweep_file(case), paths::IDENTIFIABILITY_ELLIPSES_FILE.into()],
            output: format!("identifiability-ellipses-{}.svg", case.name()),
            module: "analysis/src/figures/identifiability_fig.rs",
            case: Some(case),
            draw: identifiability_fig::draw_ellipses,
        });
    }
    figs.push(FigureSpec {
        id: "design-bound".into(),
        paper_figure: None,
        part: Part::Beyond,
        inputs: vec![paths::DESIGN_FILE.into()],
        output: "design-bound.svg".into(),
        module: "analysis/src/figures/design_fig.rs",
        case: None,
        draw: design_fig::draw_bound,
    });
    for flow in ["parabolic", "uniform"] {
        figs.push(FigureSpec {
            id: format!("design-schedule-{flow}"),
            paper_figure: None,
            part: Part::Beyond,
            inputs: vec![paths::DESIGN_SCHEDULES_FILE.into()],
            output: format!("design-schedule-{flow}.svg"),
            module: "analysis/src/figures/design_fig.rs",
            case: None,
            draw: design_fig::draw_schedule,
        });
        figs.push(FigureSpec {
            id: format!("design-map-{flow}"),
            paper_figure: None,
            part: Part::Beyond,
            inputs: vec![paths::design_map_file(flow)],
            output: format!("design-map-{flow}.svg"),
            module: "analysis/src/figures/design_fig.rs",
            case: None,
            draw: design_fig::draw_map,
        });
    }
}

/// The joint search's and the benchmark history's figures.
fn pipeline_figures(figs: &mut Vec<FigureSpec>) {
    // The joint search's figures read its committed summary, copied by `repro-search export`.
    figs.push(FigureSpec {
        id: "repro-search-pareto".into(),
        paper_figure: None,
        part: Part::Paper,
        inputs: vec![search_tables::HELD_OUT_DATA_FILE.into()],
        output: "repro-search-pareto.svg".into(),
        module: "analysis/src/figures/search_fig.rs",
        case: None,
        draw: search_fig::draw_pareto,
    });
    figs.push(FigureSpec {
        id: "repro-search-sensitivity".into(),
        paper_figure: None,
        part: Part::Paper,
        inputs: vec![search_tables::SENSITIVITY_DATA_FILE.into()],
        output: "repro-search-sensitivity.svg".into(),
        module: "analysis/src/figures/search_fig.rs",
        case: None,
        draw: search_fig::draw_sensitivity,
    });
    figs.push(FigureSpec {
        id: "bench-history".into(),
        paper_figure: None,
        part: Part::Beyond,
        inputs: vec![paths::BENCH_HISTORY_FILE.into()],
        output: "bench-history.svg".into(),
        module: "analysis/src/figures/bench_fig.rs",
        case: None,
        draw: bench_fig::draw,
    });
}

/// Draws figure `id` from `data_dir` into `out`.
pub fn draw(id: &str, data_dir: &Path, out: &Path) -> Result<()> {
    let spec = registry().into_iter().find(|f| f.id == id).ok_or_else(|| {
        let ids: Vec<String> = registry().into_iter().map(|f| f.id).collect();
        Error::invalid(format!("unknown figure `{id}`; the registry has {}", ids.join(", ")))
    })?;
    for input in &spec.inputs {
        let p = data_dir.join(input);
        if !p.exists() {
            return Err(Error::invalid(format!(
                "figure {id} needs {} (run its data stage first)",
                p.display()
            )));
        }
    }
    register_fonts();
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|source| Error::Write { path: dir.to_path_buf(), source })?;
    }
    crate::io::tables::draw_atomically(out, |tmp| (spec.draw)(&spec, data_dir, tmp))
}
