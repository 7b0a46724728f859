//! The experiment-design study's tables: `results/design.csv` and the designed schedules.

use super::study::{best_design, flow_name, sensors, DesignStudy, FLOWS};
use crate::error::Result;

/// `results/design.csv`: one row per (flow, sensor, input, horizon) with the bound, then one
/// per Monte Carlo (flow, sensor, input, estimator) at 30 s.
pub fn results_frame(study: &DesignStudy) -> Result<polars::prelude::DataFrame> {
    use polars::prelude::{Column, DataFrame};
    let mut flow = Vec::new();
    let mut sensor = Vec::new();
    let mut input = Vec::new();
    let mut horizon = Vec::new();
    let mut estimator = Vec::new();
    let mut b = [Vec::new(), Vec::new(), Vec::new()];
    let mut leaves = Vec::new();
    let mut lateral = Vec::new();
    let mut to_goal = Vec::new();
    let mut rms_v = [Vec::new(), Vec::new(), Vec::new()];
    let mut seeds = Vec::new();
    let mut efficiency = Vec::new();
    for r in &study.rows {
        flow.push(flow_name(r.flow).to_string());
        sensor.push(r.sensor.to_string());
        input.push(r.input.clone());
        horizon.push(r.horizon_s);
        estimator.push("crlb".to_string());
        let bound = r.bound();
        b[0].push(bound.map(|x| x.0));
        b[1].push(bound.map(|x| x.1));
        b[2].push(bound.map(|x| x.2));
        leaves.push(Some(r.evaluation.leaves_river_at_s.is_some()));
        lateral.push(Some(r.evaluation.max_lateral_m));
        to_goal.push(r.time_to_goal_s);
        for v in &mut rms_v {
            v.push(None);
        }
        seeds.push(None);
        efficiency.push(None);
    }
    for m in &study.monte_carlo {
        flow.push(flow_name(m.flow).to_string());
        sensor.push(m.sensor.to_string());
        input.push(m.input.clone());
        horizon.push(30.0);
        estimator.push(m.estimator.clone());
        b[0].push(m.bound);
        b[1].push(None);
        b[2].push(None);
        leaves.push(None);
        lateral.push(None);
        to_goal.push(None);
        rms_v[0].push(m.rms.as_ref().map(|r| r.rms));
        rms_v[1].push(m.rms.as_ref().map(|r| r.interval.0));
        rms_v[2].push(m.rms.as_ref().map(|r| r.interval.1));
        seeds.push(m.rms.as_ref().map(|r| r.seeds as u32));
        efficiency.push(match (&m.rms, m.bound) {
            (Some(r), Some(b)) if b > 0.0 => Some(r.rms / b),
            _ => None,
        });
    }
    let [b0, b1, b2] = b;
    let [r0, r1, r2] = rms_v;
    Ok(DataFrame::new_infer_height(vec![
        Column::new("flow".into(), flow),
        Column::new("sensor".into(), sensor),
        Column::new("input".into(), input),
        Column::new("horizon_s".into(), horizon),
        Column::new("estimator".into(), estimator),
        Column::new("sqrt_trace_crlb".into(), b0),
        Column::new("crlb_beta1".into(), b1),
        Column::new("crlb_beta2".into(), b2),
        Column::new("leaves_river".into(), leaves),
        Column::new("max_lateral_m".into(), lateral),
        Column::new("time_to_goal_s".into(), to_goal),
        Column::new("seeds".into(), seeds),
        Column::new("rms_error".into(), r0),
        Column::new("rms_error_lo".into(), r1),
        Column::new("rms_error_hi".into(), r2),
        Column::new("efficiency".into(), efficiency),
    ])?)
}

/// The schedules drawn in the figures: per flow, the paper's eq (28) and the best design (full
/// sensor, 30 s), sampled at 10 Hz over 30 s with the drifter's path.
pub fn schedules_frame(study: &DesignStudy) -> Result<polars::prelude::DataFrame> {
    use drifter::input::RudderInput;
    use polars::prelude::{Column, DataFrame};
    let full = sensors()[0].name;
    let (mut flow, mut input, mut t, mut p1, mut p2, mut x, mut y) =
        (vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
    for f in FLOWS {
        let picks = [
            study.rows.iter().find(|r| {
                r.flow == f && r.sensor == full && r.horizon_s == 30.0 && r.input == "eq28"
            }),
            best_design(&study.rows, f, full, 30.0),
        ];
        for r in picks.into_iter().flatten() {
            for (k, pos) in r.evaluation.path.iter().enumerate() {
                let tk = k as f64 / sensors()[0].noise.rate_hz;
                flow.push(flow_name(f).to_string());
                input.push(r.input.clone());
                t.push(tk);
                p1.push(r.schedule.angle(0, tk));
                p2.push(r.schedule.angle(1, tk));
                x.push(pos[0]);
                y.push(pos[1]);
            }
        }
    }
    Ok(DataFrame::new_infer_height(vec![
        Column::new("flow".into(), flow),
        Column::new("input".into(), input),
        Column::new("t_s".into(), t),
        Column::new("phi1_rad".into(), p1),
        Column::new("phi2_rad".into(), p2),
        Column::new("x_m".into(), x),
        Column::new("y_m".into(), y),
    ])?)
}
