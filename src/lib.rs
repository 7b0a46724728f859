//! # drifter
//!
//! The steerable-drifter model, its `Λ(s)` filters and the normalized-gradient parameter
//! estimator of *Adaptive Parameter Estimation of a Steerable Drifter*, as a library for
//! reproducing and extending that paper's simulations.
//!
//! Two layers: the paper's (model, flows, inputs, filters, adaptation laws, the closed-loop
//! simulation and the convergence maps) and, on top of it, identification ([`identify`]: how
//! much a sampled, noisy record says about `Θ`, and the estimators that get it out). The
//! paper's layer knows nothing of identification. Steering ([`control`]) sits on both.
//!
//! The library does no I/O: it knows nothing of files, tables or plots. The `analysis` crate of
//! this workspace builds the figures and tables on top of it.
//!
//! ## Where each equation lives
//!
//! | paper | what | here |
//! |---|---|---|
//! | (1) | rotation `R_1^0(θ)` | [`model::rotation`] |
//! | (2) | rudder relative velocity, flow at the rudder centre | [`model::Drifter::rudder_kinematics`] |
//! | (2), (6) | the printed `J` and the rigid-body `S` | [`model::Convention`] |
//! | (5), (9), (10) | translational dynamics | [`model::Drifter::accelerations`] |
//! | (6) | rotational dynamics | [`model::Drifter::accelerations_from_columns`] |
//! | (7) | `β_i` from Table 1 | [`model::Drifter::beta`] |
//! | (8) | angle of attack | [`model::RudderKinematics::angle_of_attack`] |
//! | (11), (25) | `Λ(s)` | [`filter::Lambda`] |
//! | (12)–(15) | `y`, `Φ` as state-space filters | [`filter::FilterState`], [`simulate::Signals`] |
//! | (14), (21) | `Θ*` | [`model::Drifter::theta_star`] |
//! | (16)–(20), (24) | normalized gradient | [`estimator::NormalizedGradient`] |
//! | (6), (13) | the angular regression, alone or stacked with eq (13)'s | [`regression`] |
//! | Section 5 | faster laws (least squares, HOT, DREM, Kreisselmeier, concurrent learning, longitudinal only) | [`estimator`] |
//! | – | sampled, noisy measurement | [`measurement::Measurement`] |
//! | (7), (9), (6) in `Θ` | forward sensitivities `S = ∂x/∂Θ` of the plant | [`identify::sensitivity`], [`identify::DrifterPlant`] |
//! | – | the sampled record an estimator reads | [`identify::Record`], [`identify::Measured`] |
//! | – | Fisher information and the Cramér–Rao bound | [`identify::fisher()`](identify::fisher::fisher), [`identify::crlb`] |
//! | – | output-error maximum likelihood and how it ended | [`identify::mle::fit`], [`identify::mle::Termination`] |
//! | – | extended Kalman filter on `(x, Θ)` | [`identify::ekf::run`] |
//! | – | recursive estimators, one sample at a time: EKF, iterated EKF, unscented KF, moving-horizon MLE | [`identify::online::Recursive`], [`identify::OnlineKind`] |
//! | (26) with any angles | motion modes under constant rudder angles | [`control::modes`] |
//! | (26), (28) and beyond | rudder schedules designed for information | [`identify::design`] |
//! | (22)–(23) | grid of initial estimates | [`sweep::Grid::paper`] |
//! | Figs 3–6 | convergence maps, literal and superposition engines | [`sweep::sweep`] |
//! | (26), (28) | rudder inputs | [`input::Constant`], [`input::Sinusoidal`] |
//! | (27) | convergence time, 30-s rule | [`simulate::convergence_time`], [`simulate::first_entry_time`] |
//! | Table 1, Section 4 | parameters of the four cases | [`scenario::Scenario::paper`] |
//! | Fig 2 | parabolic and uniform flows | [`flow::Parabolic`], [`flow::Uniform`] |
//!
//! ## A first run
//!
//! ```
//! use drifter::scenario::{Case, Scenario};
//! use drifter::simulate::convergence_time;
//!
//! let mut scenario = Scenario::paper(Case::ParabolicConstant);
//! scenario.convergence.horizon_s = 2.0; // keep the doctest short
//! let (outcome, stats) = convergence_time(&scenario, &scenario.initial_estimate()).unwrap();
//! println!("{outcome} after {} right-hand-side evaluations", stats.rhs_evaluations);
//! ```

#![warn(missing_docs)]

pub mod control;
pub mod estimator;
pub mod filter;
pub mod flow;
pub mod identify;
pub mod input;
pub mod measurement;
pub mod model;
pub mod plane;
pub mod regression;
pub mod scenario;
pub mod simulate;
pub mod sweep;
pub mod validate;

/// Version of the core library, for provenance records.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
