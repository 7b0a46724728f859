//! The steering study's tables: every closed-loop run, and the reachable envelope's runs at
//! every reported horizon (`results/control.csv`, `results/control-envelope.csv`).

use polars::prelude::{Column, DataFrame};

use super::{RunRow, SteeringStudy};
use crate::error::Result;

/// The table of every closed-loop run.
pub fn frame(study: &SteeringStudy) -> Result<DataFrame> {
    let r = &study.rows;
    let f = |name: &str, g: &dyn Fn(&RunRow) -> f64| {
        Column::new(name.into(), r.iter().map(g).collect::<Vec<f64>>())
    };
    let s = |name: &str, g: &dyn Fn(&RunRow) -> String| {
        Column::new(name.into(), r.iter().map(g).collect::<Vec<String>>())
    };
    Ok(DataFrame::new_infer_height(vec![
        s("task", &|x| x.task.name()),
        s("flow", &|x| x.task.flow.to_string()),
        f("x0_m", &|x| x.task.x0_m),
        f("target_m", &|x| if x.task.heading_rad.is_some() { f64::NAN } else { x.task.target_m }),
        f("target_heading_rad", &|x| x.task.heading_rad.unwrap_or(f64::NAN)),
        s("controller", &|x| x.controller.name().into()),
        s("theta", &|x| x.source.name().into()),
        s("seed", &|x| x.seed.map_or("noise-free".into(), |v| v.to_string())),
        f("time_to_lane_s", &|x| x.time_to_lane_s.unwrap_or(f64::NAN)),
        f("rms_after_m", &|x| x.rms_after_m.unwrap_or(f64::NAN)),
        f("travel_rad", &|x| x.travel_rad),
        f("theta_error_per_m", &|x| x.theta_error),
        f("state_error_m", &|x| x.state_error_m),
        f("end_x_m", &|x| x.end_x_m),
        f("end_error", &|x| x.end_error),
        f("state_heading_error_rad", &|x| x.state_heading_error_rad),
    ])?)
}

/// The envelope table: every feedback run at every reported horizon.
pub fn envelope_frame(study: &SteeringStudy) -> Result<DataFrame> {
    let mut rows = Vec::new();
    for e in &study.envelope {
        for &t in &study.size.horizons_s {
            if let Some(v) = e.displacement_m.get(t.round() as usize) {
                rows.push((e.flow, e.x0_m, e.direction, e.cadence_s, e.iterations as u32, t, *v));
            }
        }
    }
    Ok(DataFrame::new_infer_height(vec![
        Column::new("flow".into(), rows.iter().map(|r| r.0.to_string()).collect::<Vec<_>>()),
        Column::new("x0_m".into(), rows.iter().map(|r| r.1).collect::<Vec<_>>()),
        Column::new("direction".into(), rows.iter().map(|r| r.2).collect::<Vec<_>>()),
        Column::new("cadence_s".into(), rows.iter().map(|r| r.3).collect::<Vec<_>>()),
        Column::new("iterations".into(), rows.iter().map(|r| r.4).collect::<Vec<_>>()),
        Column::new("horizon_s".into(), rows.iter().map(|r| r.5).collect::<Vec<_>>()),
        Column::new("displacement_m".into(), rows.iter().map(|r| r.6).collect::<Vec<_>>()),
    ])?)
}
