//! Identification: what a sampled, noisy record of the drifter says about `Θ`, and how to get it
//! out. The paper estimates `Θ` with the adaptation laws of [`crate::estimator`], inside the
//! closed loop of [`crate::simulate`]; this layer sits on the same model and the same
//! integration adapter ([`crate::simulate::ode`]) and asks the statistician's questions: how well
//! can any estimator do (the Cramér–Rao bound), which estimator reaches it (output-error maximum
//! likelihood, an extended Kalman filter), and which rudder schedule makes the record most
//! informative (experiment design). The model and the simulation know nothing of this layer.
//!
//! `Θ = (β_1, β_2)` stands for the rudder areas: by eq (7), `A_i = −2 m β_i / (c_d ρ)`. The
//! areas enter eq (9) through `β_i` and eq (6) directly, so both accelerations are linear in
//! `Θ`, with `g_i` the regressor column of eq (10) and `ρ_i = R(θ) r_i` the rudder's offset:
//!
//! ```text
//! p̈ = Σ_i β_i g_i                                   (9)
//! θ̈ = (m / I) Σ_i β_i g_iᵀ K ρ_i                     (6) with A_i from (7)
//! ```
//!
//! For the plant state `x = (p, ṗ, θ, ω)` with `ẋ = f(t, x; Θ)` and a known initial state, the
//! sensitivity `S = ∂x/∂Θ` (6 × 2) obeys the forward sensitivity equations
//!
//! ```text
//! Ṡ = (∂f/∂x) S + ∂f/∂Θ,     S(0) = 0
//! ```
//!
//! integrated together with the plant. `∂f/∂Θ` is the pair of columns above; `(∂f/∂x) S` is
//! taken as a central directional difference of `f` along each column of `S` (two extra pairs
//! of right-hand sides, no Jacobian of the `|sin α|` drag to write out).
//!
//! A measurement `z_k = H x(t_k) + v_k` at the instants `t_k = k/rate` (`H` picks the measured
//! quantities, `v_k ~ N(0, R)`, `R` diagonal with the [`crate::measurement::Sampled`] standard deviations) has the
//! Fisher information `F(t) = Σ_{t_k ≤ t} S_kᵀ Hᵀ R⁻¹ H S_k` about `Θ`, and every unbiased
//! estimator's covariance is at least `F⁻¹` (the Cramér–Rao bound). `√tr F⁻¹` is the smallest
//! RMS error in `Θ` any unbiased estimator can reach from the record.
//!
//! References: Ljung, *System Identification* (1999), §7.4 and §9.3 (sensitivities, the
//! Cramér–Rao bound); Kay, *Fundamentals of Statistical Signal Processing: Estimation Theory*
//! (1993), ch. 3.

//!
//! # Modules
//!
//! | module | role | equations |
//! |---|---|---|
//! | [`error`] | why a computation could not answer | – |
//! | [`sensitivity`] | the [`ParametricSystem`] trait and the integration of `(x, S)`, adaptive or fixed-step | `Ṡ = f_x S + f_Θ` |
//! | [`plant`] | the drifter as a [`ParametricSystem`] in `Θ`, and the nuisance parameters | (6), (7), (9) |
//! | [`record`] | the measured quantities, the sampled record, records simulated at `Θ*` | sampled `z_k` |
//! | [`fisher`] | Fisher information, the Cramér–Rao bound, the bound with nuisance parameters | `F = Σ Jᵀ R⁻¹ J` |
//! | [`mle`] | batch output-error maximum likelihood, and how a fit ended ([`mle::Termination`]) | `min ½ Σ rᵀ R⁻¹ r` |
//! | [`verdict`] | the global search over the physical box, and the goodness-of-fit verdict | χ², Ljung–Box |
//! | [`online`] | what the recursive estimators share: one sample in, `(Θ̂, P)` out, one tuning rule | – |
//! | [`ekf`] | the extended Kalman filter on `(x, Θ)` | continuous–discrete EKF |
//! | [`iekf`] | the iterated EKF: Gauss–Newton on each sample's one-step MAP cost | Bell & Cathey (1993) |
//! | [`ukf`] | the unscented Kalman filter on `(x, Θ)` | Julier & Uhlmann (2004) |
//! | [`mhe`] | moving-horizon MLE with an arrival cost | Rao, Rawlings & Mayne (2003) |
//! | [`design`] | rudder schedules scored by D-, A- and E-criteria of `F(T)` | (26), (28) and beyond |
//!
//! Each module imports only the ones above it in this table.

pub mod design;
pub mod ekf;
pub mod error;
pub mod fisher;
pub mod iekf;
pub mod mhe;
pub mod mle;
pub mod online;
pub mod plant;
pub mod record;
pub mod sensitivity;
pub mod ukf;
pub mod verdict;

pub use error::IdentifyError;
pub use fisher::{
    accumulate, crlb, fisher, fisher_with_nuisance, in_ellipse_95, schur_complement,
    sqrt_trace_crlb, FisherRecord, CHI2_2_95,
};
pub use plant::{
    plant_sensitivities, AngleLog, DrifterPlant, Nuisance, PlantOnly, WithInitialState,
};
pub use record::{
    model_output, plant_output, simulate_record, simulate_record_at, Measured, Record,
};
pub use sensitivity::{
    integrate_sensitivities, integrate_sensitivities_from, sensitivities_at,
    sensitivities_at_fixed_step, sensitivities_at_fixed_step_from, ParametricSystem,
    SensitivitySample, FIXED_STEP_S,
};

/// The estimators of this layer, by the names that result files, tables and the command line
/// use for them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum EstimatorKind {
    /// Batch output-error maximum likelihood ([`mle`]).
    Mle,
    /// The extended Kalman filter on `(x, Θ)` ([`ekf`]).
    Ekf,
}

impl EstimatorKind {
    /// Every estimator of this layer.
    pub const ALL: [EstimatorKind; 2] = [EstimatorKind::Mle, EstimatorKind::Ekf];

    /// The name: `mle`, `ekf`.
    pub const fn name(self) -> &'static str {
        match self {
            EstimatorKind::Mle => "mle",
            EstimatorKind::Ekf => "ekf",
        }
    }

    /// The estimator of `name`, if any.
    pub fn parse(name: &str) -> Option<EstimatorKind> {
        EstimatorKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// The recursive estimators of this layer, by the names the command line and tables use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum OnlineKind {
    /// The extended Kalman filter ([`ekf`]).
    Ekf,
    /// The iterated extended Kalman filter ([`iekf`]).
    Iekf,
    /// The unscented Kalman filter ([`ukf`]).
    Ukf,
    /// Moving-horizon maximum likelihood ([`mhe`]).
    Mhe,
}

impl OnlineKind {
    /// Every recursive estimator.
    pub const ALL: [OnlineKind; 4] =
        [OnlineKind::Ekf, OnlineKind::Iekf, OnlineKind::Ukf, OnlineKind::Mhe];

    /// The name: `ekf`, `iekf`, `ukf`, `mhe`.
    pub const fn name(self) -> &'static str {
        match self {
            OnlineKind::Ekf => "ekf",
            OnlineKind::Iekf => "iekf",
            OnlineKind::Ukf => "ukf",
            OnlineKind::Mhe => "mhe",
        }
    }

    /// The estimator of `name`, if any.
    pub fn parse(name: &str) -> Option<OnlineKind> {
        OnlineKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The estimator at `t = 0` from `theta0` (the rest of `scenario` known), for records of
    /// `measured` with `noise`, tuned by [`online::Tuning::rule`].
    pub fn start<'a>(
        self,
        scenario: &'a crate::scenario::Scenario,
        measured: Measured,
        noise: &crate::measurement::Sampled,
        theta0: &crate::plane::V2,
    ) -> Result<Box<dyn online::Recursive + 'a>, IdentifyError> {
        let tuning = online::Tuning::rule(scenario);
        Ok(match self {
            OnlineKind::Ekf => Box::new(ekf::Ekf::new(scenario, measured, noise, theta0, tuning)?),
            OnlineKind::Iekf => {
                Box::new(iekf::Iekf::new(scenario, measured, noise, theta0, tuning)?)
            }
            OnlineKind::Ukf => Box::new(ukf::Ukf::new(scenario, measured, noise, theta0, tuning)?),
            OnlineKind::Mhe => Box::new(mhe::Mhe::new(scenario, measured, noise, theta0, tuning)?),
        })
    }

    /// Runs the estimator over `record` from `theta0`.
    pub fn run(
        self,
        scenario: &crate::scenario::Scenario,
        record: &Record,
        theta0: &crate::plane::V2,
    ) -> Result<online::Track, IdentifyError> {
        let mut e = self.start(scenario, record.measured, &record.noise, theta0)?;
        online::drive(e.as_mut(), record)
    }
}

/// `(rtol, atol)` of the integrations behind the bound ([`fisher()`]) and the EKF's prediction
/// (the MLE integrates with fixed steps, [`sensitivities_at_fixed_step`]). Looser than the scenario's own (10⁻¹⁰, 10⁻¹²),
/// which the maps need for their convergence times: a bound or an estimate only needs its
/// model output well below the measurement noise (10⁻⁸ of a metre against centimetres), and
/// this makes one fit about ten times faster. Records themselves
/// ([`simulate_record`]) use the scenario's, so that the truth is the accurate one.
pub const ESTIMATION_TOLERANCES: (f64, f64) = (1e-8, 1e-10);

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, Matrix2};

    use super::*;

    /// `ẋ = −a x`: `S = ∂x/∂a = −t x0 e^{−a t}` in closed form.
    struct Decay {
        a: f64,
    }

    impl ParametricSystem for Decay {
        fn states(&self) -> usize {
            1
        }
        fn parameters(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, x: &[f64], dx: &mut [f64]) {
            dx[0] = -self.a * x[0];
        }
        fn d_theta(&self, _t: f64, x: &[f64]) -> DMatrix<f64> {
            DMatrix::from_element(1, 1, -x[0])
        }
    }

    #[test]
    fn sensitivity_and_information_of_exponential_decay_match_their_closed_forms() {
        let (a, x0, sigma) = (0.7, 2.0, 0.05);
        let samples = integrate_sensitivities(&Decay { a }, &[x0], 0.1, 5.0, 1e-12, 1e-14).unwrap();
        assert_eq!(samples.len(), 51);
        let mut f = 0.0;
        for s in &samples[1..] {
            let exact = -s.t * x0 * (-a * s.t).exp();
            approx::assert_relative_eq!(s.s[(0, 0)], exact, max_relative = 1e-8);
            f += exact * exact / (sigma * sigma);
        }
        let last = samples.last().unwrap();
        approx::assert_relative_eq!(last.t, 5.0, epsilon = 1e-12);
        // The one-parameter Fisher information and its bound.
        let mut padded = samples.clone();
        for s in &mut padded {
            s.s = DMatrix::from_row_slice(1, 2, &[s.s[(0, 0)], 0.0]);
        }
        let rec = accumulate(&padded[1..], &[(0, sigma)]);
        approx::assert_relative_eq!(
            rec.information.last().unwrap()[(0, 0)],
            f,
            max_relative = 1e-8
        );
    }

    #[test]
    fn a_singular_information_has_no_bound() {
        assert!(crlb(&Matrix2::new(1.0, 1.0, 1.0, 1.0)).is_none());
        assert!(crlb(&Matrix2::zeros()).is_none());
        let c = crlb(&Matrix2::new(4.0, 0.0, 0.0, 1.0)).unwrap();
        approx::assert_relative_eq!(c, Matrix2::new(0.25, 0.0, 0.0, 1.0));
    }
}
