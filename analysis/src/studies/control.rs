//! The steering study, first part: the motion modes of the drifter under constant rudder angles
//! (`drifter::control::modes`) over the rudder limits, in both flows, from rest at several
//! cross-stream starts, with the cross-stream displacement each pair produces. `drifter
//! control-study` runs it and writes `analysis/CONTROL.md`, `results/control-modes.csv` and
//! `figures/control-modes-<flow>.svg`.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use drifter::control::modes::{response, Mode, Response, Rules};
use drifter::scenario::{Case, Scenario};
use polars::prelude::{Column, DataFrame};
use rayon::prelude::*;

use crate::error::{Error, Result};

/// The flows of the study, by the paper case whose drifter and flow they use.
pub const FLOWS: [(&str, Case); 2] =
    [("parabolic", Case::ParabolicConstant), ("uniform", Case::UniformConstant)];

/// Cross-stream starts, m: the centreline, a quarter and half of the half-width (2 m) of the
/// parabolic flow. The uniform flow is the same everywhere, so it is started on the centreline
/// only.
pub const STARTS_M: [f64; 3] = [0.0, 0.5, 1.0];

/// The starts of a flow.
pub fn starts(flow: &str) -> &'static [f64] {
    if flow == "uniform" {
        &STARTS_M[..1]
    } else {
        &STARTS_M
    }
}

/// One response of the map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// Flow name.
    pub flow: &'static str,
    /// Cross-stream start, m.
    pub x0_m: f64,
    /// Rudder angles, rad.
    pub angles: [f64; 2],
    /// Its response.
    pub response: Response,
}

/// The maps.
#[derive(Debug, Clone)]
pub struct ControlStudy {
    /// Points per rudder axis.
    pub points: usize,
    /// The rules of the classification.
    pub rules: Rules,
    /// Every response.
    pub cells: Vec<Cell>,
    /// Wall time, s.
    pub wall_s: f64,
}

/// The angles of point `k` of `points` over the scenario's rudder limits.
fn angle(limits: [f64; 2], k: usize, points: usize) -> f64 {
    limits[0] + (limits[1] - limits[0]) * k as f64 / (points - 1) as f64
}

/// Number of responses of a map with `points` per axis.
pub fn job_count(points: usize) -> usize {
    FLOWS.iter().map(|(f, _)| starts(f).len()).sum::<usize>() * points * points
}

/// Runs the maps; `progress(done)` as responses finish.
pub fn run(points: usize, progress: &(dyn Fn(usize) + Sync)) -> Result<ControlStudy> {
    if points < 2 {
        return Err(Error::invalid(format!("--points: at least 2 per axis, got {points}")));
    }
    let start = Instant::now();
    let rules = Rules::DEFAULT;
    let mut jobs = Vec::new();
    for (flow, case) in FLOWS {
        for &x0 in starts(flow) {
            for i in 0..points {
                for j in 0..points {
                    jobs.push((flow, case, x0, i, j));
                }
            }
        }
    }
    let done = AtomicUsize::new(0);
    let cells = jobs
        .par_iter()
        .map(|&(flow, case, x0, i, j)| {
            let s = Scenario::paper(case);
            let limits = s.rudder_limits_rad;
            let angles = [angle(limits, i, points), angle(limits, j, points)];
            let r = response(&s, angles, x0, &rules).map_err(|e| {
                Error::invalid(format!(
                    "{flow} flow, φ = ({:.3}, {:.3}) rad: {e}",
                    angles[0], angles[1]
                ))
            })?;
            progress(done.fetch_add(1, Ordering::Relaxed) + 1);
            Ok(Cell { flow, x0_m: x0, angles, response: r })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(ControlStudy { points, rules, cells, wall_s: start.elapsed().as_secs_f64() })
}

/// Per flow and start: how many pairs fall in each mode, and the largest displacements either
/// way with the pairs that give them.
#[derive(Debug, Clone, PartialEq)]
pub struct MapSummary {
    pub flow: &'static str,
    pub x0_m: f64,
    pub counts: [(Mode, usize); 3],
    pub most_positive: (f64, [f64; 2], Mode),
    pub most_negative: (f64, [f64; 2], Mode),
}

/// The summaries of every map.
pub fn summaries(study: &ControlStudy) -> Vec<MapSummary> {
    let mut out = Vec::new();
    for (flow, _) in FLOWS {
        for &x0 in starts(flow) {
            let cells: Vec<&Cell> =
                study.cells.iter().filter(|c| c.flow == flow && c.x0_m == x0).collect();
            let count = |m: Mode| cells.iter().filter(|c| c.response.mode == m).count();
            let pick = |better: &dyn Fn(f64, f64) -> bool| {
                cells.iter().fold((f64::NAN, [0.0; 2], Mode::Stable), |acc, c| {
                    if acc.0.is_nan() || better(c.response.lateral_m, acc.0) {
                        (c.response.lateral_m, c.angles, c.response.mode)
                    } else {
                        acc
                    }
                })
            };
            out.push(MapSummary {
                flow,
                x0_m: x0,
                counts: Mode::ALL.map(|m| (m, count(m))),
                most_positive: pick(&|a, b| a > b),
                most_negative: pick(&|a, b| a < b),
            });
        }
    }
    out
}

/// The table of every response.
pub fn frame(study: &ControlStudy) -> Result<DataFrame> {
    let c = &study.cells;
    let f = |name: &str, g: &dyn Fn(&Cell) -> f64| {
        Column::new(name.into(), c.iter().map(g).collect::<Vec<f64>>())
    };
    Ok(DataFrame::new_infer_height(vec![
        Column::new("flow".into(), c.iter().map(|x| x.flow.to_string()).collect::<Vec<_>>()),
        f("x0_m", &|x| x.x0_m),
        f("phi1_rad", &|x| x.angles[0]),
        f("phi2_rad", &|x| x.angles[1]),
        Column::new(
            "mode".into(),
            c.iter().map(|x| x.response.mode.word().to_string()).collect::<Vec<_>>(),
        ),
        f("lateral_m", &|x| x.response.lateral_m),
        f("downstream_m", &|x| x.response.downstream_m),
        f("heading_advance_rad", &|x| x.response.heading_advance_rad),
        f("heading_range_rad", &|x| x.response.heading_range_rad),
    ])?)
}
