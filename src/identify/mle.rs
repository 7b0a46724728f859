//! Batch output-error maximum likelihood for `Θ` from a sampled, noisy record.
//!
//! With the measurement `z_k = H x(t_k; Θ) + v_k`, `v_k ~ N(0, R)` independent and `R`
//! diagonal, the likelihood is maximal where the weighted residuals
//!
//! ```text
//! r_k(Θ) = R^{-1/2} (z_k − H x(t_k; Θ))
//! ```
//!
//! have the least sum of squares. Their Jacobian is `−R^{-1/2} H S_k` with the forward
//! sensitivities `S_k = ∂x/∂Θ` of [`super::sensitivity`], so Levenberg–Marquardt (the
//! `levenberg-marquardt` crate) needs no finite differences of whole simulations. The model
//! output is integrated with fixed steps of at most 10 ms, shorter where the record's noise is so
//! low that the 10-ms error would show ([`super::record::integration_step`]), which keeps it a
//! smooth function of `Θ`: the optimum then depends smoothly on the data and not on where the optimiser started. At the
//! optimum, `JᵀJ` is the Fisher information of the record at `Θ̂` and its inverse the estimate's
//! covariance. The initial state is taken as known (the record starts at rest) unless
//! [`fit_with_nuisance`] frees the initial velocity or heading, or the flow's speed.
//!
//! References: Ljung, *System Identification* (1999), §7.3 (output-error models); Maine & Iliff,
//! *Identification of Dynamic Systems* (NASA RP-1138, 1985), ch. 5.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn, Matrix2};

use serde::{Deserialize, Serialize};

use super::error::IdentifyError;
use super::fisher::{crlb, schur_complement};
use super::plant::{Nuisance, WithInitialState};
use super::record::Record;
use super::sensitivity::sensitivities_at_step_from;
use crate::plane::V2;
use crate::scenario::Scenario;

/// How a fit ended, as a stable word in result files ([`Termination::word`]).
///
/// The optimiser's own reasons (`levenberg-marquardt`'s `TerminationReason`) are mapped onto
/// what a user must know: whether the fit converged and by which test, or why not. A fit that
/// converged but whose information at `Θ̂` is singular is [`Termination::SingularInformation`]:
/// without a covariance it says nothing about the truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Termination {
    /// The relative decrease of the sum of squares fell below its tolerance (`ftol`).
    ConvergedCost,
    /// The relative step fell below its tolerance (`xtol`).
    ConvergedStep,
    /// Both the cost's decrease and the step fell below their tolerances.
    ConvergedCostAndStep,
    /// The residuals are orthogonal to the Jacobian's columns (`gtol`): a stationary point.
    ConvergedGradient,
    /// The model reproduces the record exactly.
    ResidualsZero,
    /// A tolerance below machine precision stopped progress before any test passed.
    NoImprovement,
    /// The optimiser's limit on evaluations was reached.
    StepLimit,
    /// The optimiser stepped to parameters where the model does not exist (a non-positive rudder
    /// area, eq (7), or an integration that failed) and could not step back.
    NotPhysical,
    /// The cost or its Jacobian became NaN or infinite.
    NonFinite,
    /// The optimiser stopped at a point where the information about `Θ` is singular: the
    /// record does not determine `Θ` there, and there is no covariance.
    SingularInformation,
}

impl Termination {
    /// Every variant.
    pub const ALL: [Termination; 10] = [
        Termination::ConvergedCost,
        Termination::ConvergedStep,
        Termination::ConvergedCostAndStep,
        Termination::ConvergedGradient,
        Termination::ResidualsZero,
        Termination::NoImprovement,
        Termination::StepLimit,
        Termination::NotPhysical,
        Termination::NonFinite,
        Termination::SingularInformation,
    ];

    /// The optimiser's reason, and whether a covariance exists at its end point.
    pub fn from_optimiser(
        reason: &levenberg_marquardt::TerminationReason,
        has_covariance: bool,
    ) -> Termination {
        use levenberg_marquardt::TerminationReason as R;
        let t = match reason {
            R::Converged { ftol: true, xtol: true } => Termination::ConvergedCostAndStep,
            R::Converged { ftol: true, xtol: false } => Termination::ConvergedCost,
            R::Converged { .. } => Termination::ConvergedStep,
            R::Orthogonal => Termination::ConvergedGradient,
            R::ResidualsZero => Termination::ResidualsZero,
            R::NoImprovementPossible(_) => Termination::NoImprovement,
            R::LostPatience => Termination::StepLimit,
            R::User(_) => Termination::NotPhysical,
            R::Numerical(_) => Termination::NonFinite,
            // The problem's shape is fixed by the record, which `fit` checks first.
            R::NoParameters | R::NoResiduals | R::WrongDimensions(_) => Termination::NonFinite,
        };
        if t.is_converged() && !has_covariance {
            Termination::SingularInformation
        } else {
            t
        }
    }

    /// True if a convergence test passed and the estimate has a covariance.
    pub fn is_converged(self) -> bool {
        matches!(
            self,
            Termination::ConvergedCost
                | Termination::ConvergedStep
                | Termination::ConvergedCostAndStep
                | Termination::ConvergedGradient
                | Termination::ResidualsZero
        )
    }

    /// The word written to result files (kebab-case, stable).
    pub fn word(self) -> &'static str {
        match self {
            Termination::ConvergedCost => "converged-cost",
            Termination::ConvergedStep => "converged-step",
            Termination::ConvergedCostAndStep => "converged-cost-and-step",
            Termination::ConvergedGradient => "converged-gradient",
            Termination::ResidualsZero => "residuals-zero",
            Termination::NoImprovement => "no-improvement",
            Termination::StepLimit => "step-limit",
            Termination::NotPhysical => "not-physical",
            Termination::NonFinite => "non-finite",
            Termination::SingularInformation => "singular-information",
        }
    }
}

impl std::fmt::Display for Termination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.word())
    }
}

/// How a fit ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// `Θ̂`.
    pub theta: V2,
    /// The `Θ` block of `(JᵀJ)⁻¹` at the optimum: the estimate's covariance, with the nuisance
    /// parameters' uncertainty included (`None` if the information is singular).
    pub covariance: Option<Matrix2<f64>>,
    /// Estimated nuisance values: the initial values in the order of [`Nuisance::states`], then
    /// the flow speed (empty without any).
    pub nuisance: Vec<f64>,
    /// Why the optimiser stopped.
    pub termination: Termination,
    /// Residual evaluations (each one integration of plant and sensitivities).
    pub evaluations: usize,
    /// RMS of the whitened residuals at `Θ̂` (about 1 for a good fit).
    pub residual_rms: f64,
    /// Longest integration step the model took, s ([`Record::integration_step`]).
    pub step_s: f64,
}

impl Fit {
    /// True if the fit converged and has a covariance ([`Termination::is_converged`]).
    pub fn converged(&self) -> bool {
        self.termination.is_converged()
    }
}

/// The scenario with `Θ` set through the rudder areas (eq (7)), or `None` if an area would not
/// be positive.
pub fn with_theta(scenario: &Scenario, theta: &V2) -> Option<Scenario> {
    let mut s = scenario.clone();
    for (i, beta) in [theta.x, theta.y].into_iter().enumerate() {
        s.rudders[i].area_m2 = crate::model::Drifter::area_for_beta(&s.physical, beta)?;
    }
    Some(s)
}

/// The scenario with `Θ`, the freed initial values and the flow speed of the parameter vector
/// `(β_1, β_2, nuisance…)` set.
fn with_parameters(
    scenario: &Scenario,
    params: &DVector<f64>,
    nuisance: Nuisance,
) -> Option<Scenario> {
    let mut s = with_theta(scenario, &V2::new(params[0], params[1]))?;
    nuisance.apply(&mut s, &params.as_slice()[2..])?;
    Some(s)
}

struct Problem<'a> {
    scenario: &'a Scenario,
    record: &'a Record,
    rows: Vec<(usize, f64)>,
    nuisance: Nuisance,
    params: DVector<f64>,
    /// Longest integration step, s ([`Record::integration_step`]).
    step_s: f64,
    /// Residuals and Jacobian at `params`, or `None` if the model could not be integrated there.
    at: Option<(DVector<f64>, DMatrix<f64>)>,
    evaluations: usize,
}

impl Problem<'_> {
    fn evaluate(&mut self) {
        self.evaluations += 1;
        self.at = (|| {
            let s = with_parameters(self.scenario, &self.params, self.nuisance)?;
            let sys = WithInitialState::new(&s, self.nuisance).ok()?;
            let x0 = sys.plant.initial_state();
            let s0 = sys.initial_sensitivity();
            let samples =
                sensitivities_at_step_from(&sys, 0.0, &x0, &s0, &self.record.t, self.step_s)
                    .ok()?;
            let p = self.params.len();
            let m = self.record.t.len() * self.rows.len();
            let (mut r, mut j) = (DVector::zeros(m), DMatrix::zeros(m, p));
            let mut k = 0;
            for (z, s) in self.record.z.iter().zip(&samples) {
                for &(row, sigma) in &self.rows {
                    r[k] = (z[row] - s.x[row]) / sigma;
                    for c in 0..p {
                        j[(k, c)] = -s.s[(row, c)] / sigma;
                    }
                    k += 1;
                }
            }
            (k == m).then_some((r, j))
        })();
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.params = x.clone();
        self.evaluate();
    }

    fn params(&self) -> DVector<f64> {
        self.params.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.at.as_ref().map(|(r, _)| r.clone())
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.at.as_ref().map(|(_, j)| j.clone())
    }
}

/// Fits `Θ` to `record` by output-error maximum likelihood from `theta0`, the rest of
/// `scenario` (flow, input, initial state, other constants) taken as known.
pub fn fit(scenario: &Scenario, record: &Record, theta0: &V2) -> Result<Fit, IdentifyError> {
    fit_with_nuisance(scenario, record, theta0, Nuisance::NONE)
}

/// [`fit`] with the initial values of `nuisance` estimated too, starting from the scenario's.
/// The first record sample is the first residual: a measured initial velocity or heading
/// helps, but is not taken as the truth.
pub fn fit_with_nuisance(
    scenario: &Scenario,
    record: &Record,
    theta0: &V2,
    nuisance: Nuisance,
) -> Result<Fit, IdentifyError> {
    fit_with_optimiser(scenario, record, theta0, nuisance, LevenbergMarquardt::new())
}

/// [`fit_with_nuisance`] stopped at the relative tolerance `tol` on the step and on the
/// decrease of the sum of squares, instead of the crate's default of 30 ε. On a long record a
/// step of 10⁻¹⁰ relative is millions of times smaller than the estimate's standard deviation,
/// and the default's last iterations cost a whole integration each.
pub fn fit_with_tolerance(
    scenario: &Scenario,
    record: &Record,
    theta0: &V2,
    nuisance: Nuisance,
    tol: f64,
) -> Result<Fit, IdentifyError> {
    let lm = LevenbergMarquardt::new().with_ftol(tol).with_xtol(tol);
    fit_with_optimiser(scenario, record, theta0, nuisance, lm)
}

/// [`fit_with_nuisance`] with a configured optimiser (tolerances, patience).
pub fn fit_with_optimiser(
    scenario: &Scenario,
    record: &Record,
    theta0: &V2,
    nuisance: Nuisance,
    lm: LevenbergMarquardt<f64>,
) -> Result<Fit, IdentifyError> {
    record.measured.checked_rows(&record.noise)?;
    record.check()?;
    let step_s = record.integration_step(scenario);
    fit_at_step(scenario, record, theta0, nuisance, lm, step_s)
}

/// [`fit_with_optimiser`] with the model integrated in steps of at most `step_s` (the record's
/// [`Record::integration_step`], computed once by a caller that fits the same record several
/// times).
pub fn fit_at_step(
    scenario: &Scenario,
    record: &Record,
    theta0: &V2,
    nuisance: Nuisance,
    lm: LevenbergMarquardt<f64>,
    step_s: f64,
) -> Result<Fit, IdentifyError> {
    let rows = record.measured.checked_rows(&record.noise)?;
    record.check()?;
    let mut params = vec![theta0.x, theta0.y];
    params.extend(nuisance.values_of(scenario));
    let mut problem = Problem {
        scenario,
        record,
        rows,
        nuisance,
        params: DVector::from_vec(params),
        step_s,
        at: None,
        evaluations: 0,
    };
    problem.evaluate();
    let (problem, report) = lm.minimize(problem);
    let (r, j) = problem.at.clone().unzip();
    let covariance = j.as_ref().and_then(|j| crlb(&schur_complement(&(j.transpose() * j))));
    let residual_rms = r.map_or(f64::NAN, |r| (r.norm_squared() / r.len().max(1) as f64).sqrt());
    Ok(Fit {
        theta: V2::new(problem.params[0], problem.params[1]),
        covariance,
        nuisance: problem.params.iter().skip(2).copied().collect(),
        termination: Termination::from_optimiser(&report.termination, covariance.is_some()),
        evaluations: problem.evaluations,
        residual_rms,
        step_s,
    })
}

#[cfg(test)]
mod tests {
    use levenberg_marquardt::TerminationReason as R;

    use super::Termination;

    #[test]
    fn every_optimiser_reason_maps_to_its_termination() {
        let cases = [
            (R::Converged { ftol: true, xtol: false }, Termination::ConvergedCost),
            (R::Converged { ftol: false, xtol: true }, Termination::ConvergedStep),
            (R::Converged { ftol: true, xtol: true }, Termination::ConvergedCostAndStep),
            (R::Orthogonal, Termination::ConvergedGradient),
            (R::ResidualsZero, Termination::ResidualsZero),
            (R::NoImprovementPossible("ftol"), Termination::NoImprovement),
            (R::LostPatience, Termination::StepLimit),
            (R::User("residuals"), Termination::NotPhysical),
            (R::Numerical("residuals norm"), Termination::NonFinite),
        ];
        for (reason, want) in &cases {
            assert_eq!(Termination::from_optimiser(reason, true), *want, "{reason:?}");
        }
        // A converged end without a covariance says nothing about Θ.
        for (reason, want) in &cases {
            let got = Termination::from_optimiser(reason, false);
            let expected =
                if want.is_converged() { Termination::SingularInformation } else { *want };
            assert_eq!(got, expected, "{reason:?} without a covariance");
        }
        let mut seen: Vec<_> = cases.iter().map(|(_, t)| *t).collect();
        seen.push(Termination::SingularInformation);
        assert_eq!(seen, Termination::ALL, "every variant is produced by some reason");
    }

    #[test]
    fn termination_words_are_stable_and_match_serde() {
        for t in Termination::ALL {
            let via_serde = toml::Value::try_from(t).unwrap();
            assert_eq!(via_serde.as_str(), Some(t.word()));
            assert_eq!(t.to_string(), t.word());
        }
        assert_eq!(Termination::ConvergedCost.word(), "converged-cost");
        assert_eq!(Termination::SingularInformation.word(), "singular-information");
    }
}
