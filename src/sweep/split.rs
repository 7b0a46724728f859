//! The superposition basis by a split integration: the driver (plant, filters, the law's signal
//! state) by the explicit Runge–Kutta pair, the law's affine block `z` by an implicit
//! collocation on the driver's dense samples.
//!
//! The driver does not depend on `z`, and `z` is linear, `ż = H(t) z + f(t)`
//! ([`Estimator::homogeneous_rate`], [`Estimator::forcing`]). The large gain of the law puts all
//! the stiffness into `H`: integrated together, the explicit pair takes steps bounded by its
//! stability region along `H`'s spectrum; without `z` it takes the steps its accuracy needs.
//! Here the driver is integrated with `z` held, sampled every `δ`, and `z` is stepped over each
//! `2δ` by the three-stage Lobatto IIIA collocation (nodes 0, 1/2, 1; order 4, A-stable,
//! stiffly accurate, Simpson's rule for the quadrature), whose nodes are the driver's samples:
//! a method with other nodes (Radau IIA, Gauss) would need the driver between samples. Its
//! stage equations, linear in `z`, are solved directly. The basis is recorded at the steps
//! ([`RECORDING_S`]).
//!
//! A sampled measurement drives the filters by impulses at its instants ([`crate::measurement`]):
//! the filters' outputs, and with them `Φ`, `y`, `H` and `f`, stay continuous there and only
//! their rates jump. The driver's integration already restarts at those instants, and where each
//! instant is a step boundary (a sampling period that is a whole number of recording intervals)
//! the collocation sees smooth coefficients within every step and keeps its order. Such a basis is
//! read at chosen times ([`super::superposition_basis_for_reading`]); the maps keep the joint
//! integration under a sampled measurement ([`super::superposition_basis`] says why).
//!
//! Laws with jumps (concurrent learning), a sampled measurement whose instants fall inside a step,
//! and laws whose estimate is not smooth in time ([`Estimator::estimate_is_smooth`]) keep the
//! joint integration of [`super::superposition_basis_joint`].

use nalgebra::{Matrix2, SMatrix, SVector};

use crate::estimator::Estimator;
use crate::plane::V2;
use crate::scenario::{IntegratorConfig, Scenario};
use crate::simulate::{
    closed_loop, estimator_parts, initial_state, integrate, ClosedLoop, StopRule,
};

use super::error::SweepError;
use super::superposition::{Basis, BasisSample, Superposed};

/// The basis's recording interval, s: the smallest multiple of the scenario's output interval
/// of at least [`RECORDING_S`].
pub fn recording_interval(scenario: &Scenario) -> f64 {
    let dt = scenario.integrator.output_interval_s;
    (RECORDING_S / dt - 1e-9).ceil().max(1.0) * dt
}

/// The split basis's recording interval, s. Its samples are the steps of the collocation, and
/// the entry search interpolates between them by cubic Hermite, so the interval sets both
/// errors: the test `split_basis_locates_entries_within_a_microsecond` (`tests/sweep.rs`) holds
/// every entry time of the paper's four maps within 1e-6 s of a joint integration at a
/// hundredth of the tolerances, with no point changing between converged and not.
pub const RECORDING_S: f64 = 0.005;

/// The driver's tolerances relative to the scenario's. The driver takes the non-stiff step
/// count, so tighter tolerances cost it little; at the scenario's own, its error rather than the
/// collocation's sets the largest change of an entry time on the paper's maps.
pub const DRIVER_TOLERANCE_SCALE: f64 = 0.1;

/// A law with its affine state held: what the driver integration carries.
#[derive(Debug, Clone, Copy)]
struct AffineHeld<E>(E);

impl<E: Estimator> Estimator for AffineHeld<E> {
    const SIGNAL_DIM: usize = E::SIGNAL_DIM;
    const AFFINE_DIM: usize = E::AFFINE_DIM;

    fn name(&self) -> &'static str {
        self.0.name()
    }
    fn initial_signal(&self, s: &mut [f64]) {
        self.0.initial_signal(s);
    }
    fn initial_affine(&self, theta0: &V2, z: &mut [f64]) {
        self.0.initial_affine(theta0, z);
    }
    fn signal_derivative(&self, phi: &Matrix2<f64>, y: &V2, s: &[f64], ds: &mut [f64]) {
        self.0.signal_derivative(phi, y, s, ds);
    }
    fn homogeneous_rate(&self, _phi: &Matrix2<f64>, _s: &[f64], _z: &[f64], dz: &mut [f64]) {
        dz.fill(0.0);
    }
    fn forcing(&self, _phi: &Matrix2<f64>, _y: &V2, _s: &[f64], _dz: &mut [f64]) {}
    fn estimate(&self, s: &[f64], z: &[f64]) -> V2 {
        self.0.estimate(s, z)
    }
    fn jump_period_s(&self) -> Option<f64> {
        self.0.jump_period_s()
    }
    fn jump(&self, phi: &Matrix2<f64>, y: &V2, s: &mut [f64]) {
        self.0.jump(phi, y, s);
    }
}

/// Largest affine dimension of a law (the stack arrays below).
const MAX_AFFINE: usize = 4;

/// `H` (`n × n`, row `i` in `h[i]`) and `f` of a law at one driver sample.
#[derive(Debug, Clone, Copy, Default)]
struct Coefficients {
    h: [[f64; MAX_AFFINE]; MAX_AFFINE],
    f: [f64; MAX_AFFINE],
    /// The regression `(Φ, y)` they came from.
    phi: Matrix2<f64>,
    y: V2,
}

/// The superposed affine state as `n × 3`: row `i` holds entry `i` of `c`, `m_1`, `m_2`.
type Columns = [[f64; 3]; MAX_AFFINE];

fn coefficients<E: Estimator + Copy, F, U>(
    cl: &ClosedLoop<'_, F, U, AffineHeld<E>>,
    law: &E,
    x: &[f64],
) -> Coefficients
where
    F: crate::flow::Flow,
    U: crate::input::RudderInput,
{
    let n = E::AFFINE_DIM;
    let (phi, y) = cl.regression_at(x);
    let (sig, _) = estimator_parts::<AffineHeld<E>>(x);
    let mut out = Coefficients { phi, y, ..Coefficients::default() };
    let mut e = [0.0; MAX_AFFINE];
    let mut col = [0.0; MAX_AFFINE];
    for j in 0..n {
        e[..n].fill(0.0);
        e[j] = 1.0;
        law.homogeneous_rate(&phi, sig, &e[..n], &mut col[..n]);
        for (i, c) in col[..n].iter().enumerate() {
            out.h[i][j] = *c;
        }
    }
    law.forcing(&phi, &y, sig, &mut out.f[..n]);
    out
}

/// [`super::basis_for`] by the split integration, recorded every `2 δ` (`δ = recording / 2`);
/// `None` (the joint integration's case) for a law whose estimate is not smooth in time, for a
/// law that records data (its jumps), for a sampled measurement whose period is not a whole
/// number of recording intervals, and for a horizon that is not a whole number of them.
pub fn basis_for_split<E: Estimator + Copy, const D: usize>(
    scenario: &Scenario,
    law: &E,
    recording_s: f64,
) -> Result<Option<Basis>, SweepError> {
    if !law.is_affine_in_initial_estimate() {
        return Err(SweepError::NotAffine(law.name()));
    }
    let horizon = scenario.convergence.horizon_s;
    let intervals = (horizon / recording_s).round();
    // The instants of a sampled measurement on step boundaries: see the module documentation.
    let instants_on_steps = match scenario.measurement {
        crate::measurement::Measurement::Exact => true,
        crate::measurement::Measurement::Sampled(m) => {
            let steps = m.period_s() / recording_s;
            steps.round() >= 1.0 && (steps - steps.round()).abs() < 1e-9 * steps
        }
    };
    if !instants_on_steps
        || law.jump_period_s().is_some()
        || !law.estimate_is_smooth()
        || (intervals * recording_s - horizon).abs() > 1e-9 * horizon
    {
        return Ok(None);
    }
    let drifter = scenario.drifter();
    // The driver carries the literal law's layout (its affine state held): the smallest
    // vector whose dimension the dispatch knows.
    let held = AffineHeld(*law);
    let driver = closed_loop(scenario, &drifter, &held);
    let x0: SVector<f64, D> = initial_state(scenario, &held, &V2::zeros());
    let mut z0 = [0.0; 3 * MAX_AFFINE];
    Superposed(*law).initial_affine(&V2::zeros(), &mut z0[..3 * E::AFFINE_DIM]);
    let n = E::AFFINE_DIM;
    let step = match n {
        2 => lobatto_step::<2>,
        4 => lobatto_step::<4>,
        _ => unreachable!("affine dimensions are 2 or 4"),
    };
    let config = IntegratorConfig {
        output_interval_s: 0.5 * recording_s,
        rtol: DRIVER_TOLERANCE_SCALE * scenario.integrator.rtol,
        atol: DRIVER_TOLERANCE_SCALE * scenario.integrator.atol,
        ..scenario.integrator
    };
    let (samples, stats) =
        integrate(&driver, x0, &config, horizon, StopRule::AtHorizon, |ts, xs| {
            // z as n × 3: the columns c, m_1, m_2 of the superposed state.
            let mut z: Columns = [[0.0; 3]; MAX_AFFINE];
            for (c, col) in z0[..3 * n].chunks(n).enumerate() {
                for (i, v) in col.iter().enumerate() {
                    z[i][c] = *v;
                }
            }
            let at = crate::simulate::SIGNALS_DIM + E::SIGNAL_DIM;
            let sig = |k: usize| &xs[k].as_slice()[crate::simulate::SIGNALS_DIM..at];
            let mut rate = vec![0.0; E::SIGNAL_DIM + 3 * n];
            let mut samples = Vec::with_capacity(xs.len() / 2 + 1);
            let mut prev = coefficients(&driver, law, xs[0].as_slice());
            samples.push(BasisSample::of(
                law,
                ts[0],
                &prev.phi,
                &prev.y,
                sig(0),
                &flat(&z, n)[..3 * n],
                &mut rate,
            ));
            // One step over each pair of the driver's intervals.
            for k in (0..xs.len().saturating_sub(2)).step_by(2) {
                let mid = coefficients(&driver, law, xs[k + 1].as_slice());
                let end = coefficients(&driver, law, xs[k + 2].as_slice());
                z = step(&z, recording_s, &prev, &mid, &end);
                let zf = flat(&z, n);
                samples.push(BasisSample::of(
                    law,
                    ts[k + 2],
                    &end.phi,
                    &end.y,
                    sig(k + 2),
                    &zf[..3 * n],
                    &mut rate,
                ));
                prev = end;
            }
            samples
        })?;
    Ok(Some(Basis::new(
        samples,
        stats,
        scenario.theta_star(),
        law.euclidean_error_is_nonincreasing(),
        true,
    )))
}

/// One Lobatto IIIA step of `Z' = H Z + [f | 0 | 0]` over `h` from `z` with the coefficients at
/// the step's start, middle and end. `Z₁ = z`; `Z₂`, `Z₃` solve
/// `Z₂ = z + h (5/24 F₁ + 1/3 F₂ − 1/24 F₃)`, `Z₃ = z + h (1/6 F₁ + 2/3 F₂ + 1/6 F₃)`, and
/// `Z₃` is the state at the end. `N` is the law's affine dimension.
fn lobatto_step<const N: usize>(
    z: &Columns,
    h: f64,
    c1: &Coefficients,
    c2: &Coefficients,
    c3: &Coefficients,
) -> Columns {
    type Square<const N: usize> = SMatrix<f64, N, N>;
    type Block<const N: usize> = SMatrix<f64, N, 3>;
    let hm = |c: &Coefficients| Square::<N>::from_fn(|i, j| c.h[i][j]);
    // `[f | 0 | 0]`: the forcing drives `c` only.
    let fm = |c: &Coefficients| Block::<N>::from_fn(|i, k| if k == 0 { c.f[i] } else { 0.0 });
    let (h2, h3) = (hm(c2), hm(c3));
    let z1 = Block::<N>::from_fn(|i, k| z[i][k]);
    let f1 = hm(c1) * z1 + fm(c1);
    // The stages in block form, `[A B; C D] [Z₂; Z₃] = [r₂; r₃]`, solved through the Schur
    // complement of `A`. `A = I − h/3 H₂` is regular wherever `H₂`'s spectrum lies in the
    // closed left half-plane, and the complement wherever the A-stable step is.
    let id = Square::<N>::identity();
    let a = id - h / 3.0 * h2;
    let b = h / 24.0 * h3;
    let c = -2.0 * h / 3.0 * h2;
    let d = id - h / 6.0 * h3;
    let r2 = z1 + h * (5.0 / 24.0 * f1 + fm(c2) / 3.0 - fm(c3) / 24.0);
    let r3 = z1 + h * (f1 / 6.0 + 2.0 / 3.0 * fm(c2) + fm(c3) / 6.0);
    let a_inv = a.try_inverse().expect("I − h/3 H is regular for a stable H");
    let schur = d - c * a_inv * b;
    let z3 =
        schur.try_inverse().expect("the collocation system is regular") * (r3 - c * (a_inv * r2));
    let mut end: Columns = [[0.0; 3]; MAX_AFFINE];
    for (i, row) in end[..N].iter_mut().enumerate() {
        for (k, v) in row.iter_mut().enumerate() {
            *v = z3[(i, k)];
        }
    }
    end
}

/// `z` flattened as the superposed state: `[c | m_1 | m_2]`, `n` entries each.
fn flat(z: &Columns, n: usize) -> [f64; 3 * MAX_AFFINE] {
    let mut out = [0.0; 3 * MAX_AFFINE];
    for (c, col) in out[..3 * n].chunks_mut(n).enumerate() {
        for (i, v) in col.iter_mut().enumerate() {
            *v = z[i][c];
        }
    }
    out
}

/// [`basis_for_split`] of the scenario's law.
pub fn superposition_basis_split(
    scenario: &Scenario,
    recording_s: f64,
) -> Result<Option<Basis>, SweepError> {
    scenario.validate()?;
    let angular = scenario.regression.outputs.uses_angular();
    crate::with_estimator!(angular: angular; &scenario.estimator, est, LIT, SUP, {
        basis_for_split::<_, LIT>(scenario, est, recording_s)
    })
}
