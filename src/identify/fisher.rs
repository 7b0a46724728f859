//! The Fisher information of the sampled measurement, the Cramér–Rao bound, and the bound with
//! nuisance parameters.

use nalgebra::{DMatrix, Matrix2, SVector};

use super::error::IdentifyError;
use super::plant::{plant_sensitivities, Nuisance, WithInitialState};
use super::record::Measured;
use super::sensitivity::{integrate_sensitivities_from, ParametricSystem, SensitivitySample};
use super::ESTIMATION_TOLERANCES;
use crate::measurement::Sampled;
use crate::plane::V2;
use crate::scenario::Scenario;

/// χ² quantile with 2 degrees of freedom at 95 %, `−2 ln 0.05`: the 95 % confidence ellipse of
/// a two-parameter estimate is `(Θ − Θ̂)ᵀ Σ⁻¹ (Θ − Θ̂) ≤ CHI2_2_95`.
pub const CHI2_2_95: f64 = 5.991_464_547_107_979;

/// Whether `theta` lies inside the 95 % ellipse of an estimate `estimate` with covariance
/// `covariance` (`None` if the covariance cannot be inverted).
pub fn in_ellipse_95(estimate: &V2, covariance: &Matrix2<f64>, theta: &V2) -> Option<bool> {
    let e = estimate - theta;
    covariance.try_inverse().map(|info| (e.transpose() * info * e)[(0, 0)] <= CHI2_2_95)
}

/// The information about `Θ` when the initial values of `nuisance` are unknown too: the Schur
/// complement `F_ΘΘ − F_Θn F_nn⁻¹ F_nΘ` of the full information (its inverse is the `Θ` block of
/// the full bound). With [`Nuisance::NONE`] it is [`fisher()`].
pub fn fisher_with_nuisance(
    scenario: &Scenario,
    noise: &Sampled,
    measured: Measured,
    horizon_s: f64,
    nuisance: Nuisance,
) -> Result<FisherRecord, IdentifyError> {
    let rows = measured.checked_rows(noise)?;
    let sys = WithInitialState::new(scenario, nuisance)?;
    let (rtol, atol) = ESTIMATION_TOLERANCES;
    let x0 = sys.plant.initial_state();
    let s0 = sys.initial_sensitivity();
    let dt = noise.period_s();
    let samples = integrate_sensitivities_from(&sys, 0.0, &x0, &s0, dt, horizon_s, rtol, atol)?;
    let p = sys.parameters();
    let mut full = DMatrix::<f64>::zeros(p, p);
    let mut out = FisherRecord { t: vec![], information: vec![] };
    for s in samples.iter().skip(1) {
        for &(r, sigma) in &rows {
            let row = s.s.row(r);
            full += row.transpose() * row / (sigma * sigma);
        }
        out.t.push(s.t);
        out.information.push(schur_complement(&full));
    }
    Ok(out)
}

/// `F_ΘΘ − F_Θn F_nn⁻¹ F_nΘ` of a full information matrix whose first two parameters are `Θ`;
/// zero where `F_nn` is singular (the nuisance not yet determined, so `Θ` not either).
pub fn schur_complement(full: &DMatrix<f64>) -> Matrix2<f64> {
    let p = full.nrows();
    let ftt = Matrix2::new(full[(0, 0)], full[(0, 1)], full[(1, 0)], full[(1, 1)]);
    if p == 2 {
        return ftt;
    }
    let ftn = full.view((0, 2), (2, p - 2)).into_owned();
    let fnn = full.view((2, 2), (p - 2, p - 2)).into_owned();
    match fnn.clone().cholesky() {
        Some(c) => {
            let m = &ftn * c.solve(&ftn.transpose());
            ftt - Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)])
        }
        None => Matrix2::zeros(),
    }
}

/// Cumulative Fisher information about `Θ` at every measurement instant.
#[derive(Debug, Clone, PartialEq)]
pub struct FisherRecord {
    /// Measurement instants, s (from one period on).
    pub t: Vec<f64>,
    /// `F(t_k)`, the information of the samples up to and including `t_k`.
    pub information: Vec<Matrix2<f64>>,
}

impl FisherRecord {
    /// `F` at the last instant at or before `t` (zero before the first sample).
    pub fn at(&self, t: f64) -> Matrix2<f64> {
        crate::simulate::last_at_or_before(&self.t, |&x| x, t)
            .map_or_else(Matrix2::zeros, |k| self.information[k])
    }
}

/// The Cramér–Rao bound `F⁻¹`, or `None` if `F` is singular to working precision (its
/// condition number above 10¹⁴): then some direction of `Θ` is not identifiable at all.
pub fn crlb(f: &Matrix2<f64>) -> Option<Matrix2<f64>> {
    let (lo, hi) = crate::plane::symmetric_eigenvalues(f);
    if !(lo > 0.0 && hi.is_finite() && hi / lo < 1e14) {
        return None;
    }
    f.try_inverse()
}

/// `√tr F⁻¹`: the smallest RMS error of an unbiased estimate of `Θ` (`None` if singular).
pub fn sqrt_trace_crlb(f: &Matrix2<f64>) -> Option<f64> {
    crlb(f).map(|c| c.trace().sqrt())
}

/// The Fisher information about `Θ` of `scenario`'s plant measured with `noise` (its rate and
/// standard deviations) in the quantities `measured`, up to `horizon_s`.
pub fn fisher(
    scenario: &Scenario,
    noise: &Sampled,
    measured: Measured,
    horizon_s: f64,
) -> Result<FisherRecord, IdentifyError> {
    let rows = measured.checked_rows(noise)?;
    let samples =
        plant_sensitivities(scenario, noise.period_s(), horizon_s, ESTIMATION_TOLERANCES)?;
    Ok(accumulate(&samples, &rows))
}

/// `F(t_k) = Σ_{j ≤ k} S_jᵀ Hᵀ R⁻¹ H S_j` for the given rows `(state index, σ)`.
pub fn accumulate(samples: &[SensitivitySample], rows: &[(usize, f64)]) -> FisherRecord {
    let mut f = Matrix2::zeros();
    let mut out = FisherRecord {
        t: Vec::with_capacity(samples.len()),
        information: Vec::with_capacity(samples.len()),
    };
    for s in samples {
        for &(r, sigma) in rows {
            let row = SVector::<f64, 2>::new(s.s[(r, 0)], s.s[(r, 1)]);
            f += row * row.transpose() / (sigma * sigma);
        }
        out.t.push(s.t);
        out.information.push(f);
    }
    out
}
