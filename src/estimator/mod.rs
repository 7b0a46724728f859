//! Adaptation laws for `Θ` from the filtered signals `y` and `Φ` of eq (13).
//!
//! An [`Estimator`] never sees the plant: it gets `Φ` and `y` and owns a state of its own, so
//! laws can be added without touching the model or the filters. The paper's law is
//! [`NormalizedGradient`], eqs (16)–(20); the others answer the paper's closing remark that
//! the regressor dies out in finite time and that faster laws are the next step.
//!
//! # The shape every law here shares
//!
//! `Φ` and `y` do not depend on the estimate (the estimator is not in the plant's loop), so
//! every auxiliary quantity a law builds from them (a gain matrix `P`, filtered information
//! `Ω`, `Y`, a recorded data stack, a scalar `w`) is a functional of `(Φ, y)` alone. The state
//! therefore splits into
//!
//! * a **signal** part `s` with `ṡ = g(Φ, y, s)`, possibly nonlinear, independent of `Θ0`
//!   ([`Estimator::signal_derivative`]); and
//! * an **affine** part `z` (which holds `Θ`) with `ż = −A(Φ, s) z + b(Φ, y, s)` and
//!   `z(0) = E Θ0` ([`Estimator::homogeneous_rate`] gives `−A z`, [`Estimator::forcing`]
//!   gives `b`), read out linearly: `Θ = C(s) z` ([`Estimator::estimate`]).
//!
//! Then `Θ(t) = M(t) Θ0 + c(t)` for every `Θ0`, which the superposition sweep engine uses
//! (the sweep module). A law that does not fit this shape (projection, dead zones, resets
//! triggered by `ε`) must say so through [`Estimator::is_affine_in_initial_estimate`], and the
//! superposition engine refuses it.
//!
//! A law may also change its signal state at fixed instants ([`Estimator::jump_period_s`],
//! [`Estimator::jump`]), e.g. to record data; the integrator stops at those instants.
//!
//! # The laws
//!
//! | module | law | signal state | affine state |
//! |---|---|---|---|
//! | [`normalized_gradient`] | eqs (16)–(20) | – | `Θ` |
//! | [`least_squares`] | least squares, forgetting, bounded gain | `P` | `Θ` |
//! | [`high_order_tuner`] | high-order tuner | – | `Θ`, `ϑ` |
//! | [`drem`] | DREM, Kreisselmeier extension; finite-time variant | `Ω`, `Y` (, `w`) | `Θ` (, `Θ0`) |
//! | [`kreisselmeier`] | integral adaptive law | `Ω`, `Y` | `Θ` |
//! | [`concurrent`] | concurrent learning | data stack | `Θ` |
//! | [`longitudinal`] | gradient on the longitudinal output only | – | `Θ` |
//!
//! Prediction error and normaliser are the paper's throughout: `ε = Φᵀ Θ − y` (eq (17)) and
//! `k² = 1 + ‖Φ‖²` (eq (19)).

pub mod concurrent;
pub mod drem;
pub mod high_order_tuner;
pub mod kreisselmeier;
pub mod least_squares;
pub mod longitudinal;
pub mod normalized_gradient;
pub mod registry;
mod shape;

pub use concurrent::ConcurrentLearning;
pub use drem::{Drem, FiniteTimeDrem};
pub use high_order_tuner::HighOrderTuner;
pub use kreisselmeier::Kreisselmeier;
pub use least_squares::LeastSquares;
pub use longitudinal::Longitudinal;
pub use normalized_gradient::{NormalizedGradient, RegressorNorm};
pub use registry::{EstimatorConfig, Law};
pub use shape::{normaliser, prediction_error, Estimator};
