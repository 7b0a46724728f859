//! The closed loop, plant (eqs (1)–(9)) + `Λ(s)` filters (eqs (11)–(15)) + estimator
//! (eqs (16)–(20)), integrated as one ODE, and the convergence time of eq (27).
//!
//! # State layout
//!
//! [`Signals`] is the part that does not depend on the estimate (24 numbers): the plant
//! `(p, ṗ, θ, ω)`, two `1/Λ` blocks driven by the displacement `p − p(0)` (for `y`), four
//! blocks driven by the regressor entries (for `Φ`), and the six filter inputs held since the
//! last measurement, which only a sampled measurement model ([`crate::measurement`]) uses
//! (their derivative is zero; with exact measurement they stay zero and the filters are driven
//! by the continuous signals). The estimator's signal state and then its affine state follow
//! ([`crate::estimator`]); for the normalized gradient the latter is `Θ` itself, so the paper's
//! closed loop has 26 states, 20 of which it uses.
//!
//! The position filter is driven by the displacement from the start point rather than by the
//! coordinate itself, so that the result does not depend on where the origin of Σ0 lies; with
//! the paper's `p⁰(0) = 0` the two are the same.
//!
//!
//! # Modules
//!
//! | module | role |
//! |---|---|
//! | [`layout`] | dimensions of the state vector and the per-law dispatch |
//! | [`closed_loop`] | the right-hand side: plant, filters and law as one ODE |
//! | [`integrate`] | the adapter around `ode_solvers`, with its workarounds, and the jumps |
//! | [`record`] | dense recording of a run ([`Trajectory`]) |
//! | [`convergence`] | eq (27): entry time into the ball, and the stop-early run |
//! | [`replay`] | a law driven by a logged record instead of the simulated measurement |
//!
//! Each module imports only the ones above it in this table.

mod closed_loop;
mod convergence;
mod integrate;
mod layout;
pub mod ode;
mod record;
mod replay;

pub use closed_loop::{
    closed_loop, estimator_parts, initial_state, AngularSignals, ClosedLoop, Held, Signals,
};
pub use convergence::{convergence_time, crossing_in_interval, first_entry_time, Outcome};
pub use integrate::{integrate, integrate_logged, StopRule};
pub use layout::{
    integrated_dim, state_dim, IntegratorStats, SimError, ANGULAR_DIM, PAPER_STATE_DIM, SIGNALS_DIM,
};
pub use record::{simulate, simulate_from, Sample, Trajectory};
pub use replay::replay;

/// Index of the last of `items` (in time order, `time` giving each one's time, s) at or before
/// `t`, `None` before the first. Within a nanosecond, so that a time read back from a sample
/// finds that sample: the one lookup of a basis, a recursive estimator's track and a bound by
/// report time.
pub fn last_at_or_before<T>(items: &[T], time: impl Fn(&T) -> f64, t: f64) -> Option<usize> {
    items.partition_point(|x| time(x) <= t + 1e-9).checked_sub(1)
}
