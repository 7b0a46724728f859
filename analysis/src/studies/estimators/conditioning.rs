//! How much information the regressor accumulates in each case (it does not depend on the law).

use drifter::plane::symmetric_eigenvalues;
use drifter::plane::V2;
use drifter::scenario::{Case, Scenario};
use drifter::simulate::simulate;
use drifter::sweep::superposition_basis;
use nalgebra::Matrix2;

use crate::error::Result;

/// Information accumulated by the regressor in one case (it does not depend on the law).
#[derive(Debug, Clone, PartialEq)]
pub struct Conditioning {
    /// The case.
    pub case: Case,
    /// Sample times, s (every 10 ms).
    pub t: Vec<f64>,
    /// `λ_min(∫₀ᵗ Φ Φᵀ / k² dt)`.
    pub lambda_min: Vec<f64>,
    /// `λ_max(∫₀ᵗ Φ Φᵀ / k² dt)`.
    pub lambda_max: Vec<f64>,
    /// `σ_min(I − M(t))` of the paper's law: the post-processor's gate quantity.
    pub gate_margin: Vec<f64>,
    /// Largest `|det Φ|` over the run.
    pub max_abs_det_phi: f64,
    /// Largest `σ_min(Φ)/σ_max(Φ)` over the run.
    pub max_singular_ratio: f64,
}

impl Conditioning {
    /// `λ_min` at the last sample at or before `t`.
    pub fn lambda_min_at(&self, t: f64) -> f64 {
        let k = drifter::simulate::last_at_or_before(&self.t, |&x| x, t);
        self.lambda_min[k.unwrap_or(0)]
    }
}

/// The conditioning record of `case`.
pub fn conditioning(case: Case) -> Result<Conditioning> {
    let s = Scenario::paper(case);
    let traj = simulate(&s)?;
    let basis = superposition_basis(&s)?;
    let info = |phi: &Matrix2<f64>| phi * phi.transpose() / (1.0 + phi.norm_squared());
    let mut integral = Matrix2::zeros();
    let mut out = Conditioning {
        case,
        t: vec![],
        lambda_min: vec![],
        lambda_max: vec![],
        gate_margin: vec![],
        max_abs_det_phi: 0.0,
        max_singular_ratio: 0.0,
    };
    let every = (0.01 / s.integrator.output_interval_s).round().max(1.0) as usize;
    for (k, x) in traj.samples.iter().enumerate() {
        if k > 0 {
            let prev = &traj.samples[k - 1];
            integral += (info(&prev.phi) + info(&x.phi)) * (0.5 * (x.t - prev.t));
        }
        out.max_abs_det_phi = out.max_abs_det_phi.max(x.phi.determinant().abs());
        let sv = x.phi.singular_values();
        if sv.max() > 0.0 {
            out.max_singular_ratio = out.max_singular_ratio.max(sv.min() / sv.max());
        }
        if k % every == 0 {
            let (lo, hi) = symmetric_eigenvalues(&integral);
            out.t.push(x.t);
            out.lambda_min.push(lo.max(0.0));
            out.lambda_max.push(hi);
            // The basis may be recorded more coarsely than the trajectory: its sample at x.t.
            let b = basis.sample_at(x.t);
            out.gate_margin.push((Matrix2::identity() - b.m).singular_values().min());
        }
    }
    Ok(out)
}

/// The initial estimate of the conditioning runs (the scenario default; signals do not depend
/// on it).
pub fn conditioning_theta0() -> V2 {
    Scenario::paper(Case::ParabolicConstant).initial_estimate()
}

/// A case's conditioning record as a table.
pub fn conditioning_frame(
    c: &Conditioning,
) -> polars::prelude::PolarsResult<polars::prelude::DataFrame> {
    use polars::prelude::*;
    DataFrame::new_infer_height(vec![
        Column::new("t_s".into(), c.t.clone()),
        Column::new("lambda_min".into(), c.lambda_min.clone()),
        Column::new("lambda_max".into(), c.lambda_max.clone()),
        Column::new("gate_margin".into(), c.gate_margin.clone()),
    ])
}
