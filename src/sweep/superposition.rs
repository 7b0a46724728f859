//! The superposition engine: `Θ(t) = M(t) Θ0 + c(t)` from one integration per case, and the
//! search for the first entry into the ball of eq (27) on the sampled basis.

use nalgebra::{Matrix2, SVector};

use crate::estimator::Estimator;
use crate::plane::V2;
use crate::scenario::{ConvergenceCriterion, Scenario};
use crate::simulate::{
    closed_loop, crossing_in_interval, estimator_parts, initial_state, integrate, IntegratorStats,
    Outcome, StopRule,
};

use super::error::SweepError;

/// An estimator run on the basis `[c | m_1 | m_2]` instead of on one initial estimate; see
/// the module documentation. The signal state is the law's own (it does not depend on `Θ0`);
/// the affine state is tripled. Its "estimate" is `c`'s, i.e. the estimate for `Θ0 = 0`.
#[derive(Debug, Clone, Copy)]
pub struct Superposed<E>(pub E);

impl<E: Estimator> Estimator for Superposed<E> {
    const SIGNAL_DIM: usize = E::SIGNAL_DIM;
    const AFFINE_DIM: usize = 3 * E::AFFINE_DIM;

    fn name(&self) -> &'static str {
        self.0.name()
    }

    fn initial_signal(&self, s: &mut [f64]) {
        self.0.initial_signal(s);
    }

    /// `c(0) = z0(0)`, `m_j(0) = z0(e_j) − z0(0)`; the argument is not used.
    fn initial_affine(&self, _theta0: &V2, z: &mut [f64]) {
        let n = E::AFFINE_DIM;
        let (c, m) = z.split_at_mut(n);
        self.0.initial_affine(&V2::zeros(), c);
        for (j, mj) in m.chunks_mut(n).enumerate() {
            let mut e = V2::zeros();
            e[j] = 1.0;
            self.0.initial_affine(&e, mj);
            for (x, x0) in mj.iter_mut().zip(c.iter()) {
                *x -= x0;
            }
        }
    }

    fn signal_derivative(&self, phi: &Matrix2<f64>, y: &V2, s: &[f64], ds: &mut [f64]) {
        self.0.signal_derivative(phi, y, s, ds);
    }

    fn homogeneous_rate(&self, phi: &Matrix2<f64>, s: &[f64], z: &[f64], dz: &mut [f64]) {
        for (zj, dzj) in z.chunks(E::AFFINE_DIM).zip(dz.chunks_mut(E::AFFINE_DIM)) {
            self.0.homogeneous_rate(phi, s, zj, dzj);
        }
    }

    /// Only `c` is forced; the columns of `M` follow the homogeneous law.
    fn forcing(&self, phi: &Matrix2<f64>, y: &V2, s: &[f64], dz: &mut [f64]) {
        self.0.forcing(phi, y, s, &mut dz[..E::AFFINE_DIM]);
    }

    fn estimate(&self, s: &[f64], z: &[f64]) -> V2 {
        self.0.estimate(s, &z[..E::AFFINE_DIM])
    }

    fn estimate_rate(&self, s: &[f64], ds: &[f64], z: &[f64], dz: &[f64]) -> V2 {
        self.0.estimate_rate(s, ds, &z[..E::AFFINE_DIM], &dz[..E::AFFINE_DIM])
    }

    fn jump_period_s(&self) -> Option<f64> {
        self.0.jump_period_s()
    }

    fn jump(&self, phi: &Matrix2<f64>, y: &V2, s: &mut [f64]) {
        self.0.jump(phi, y, s);
    }

    fn is_affine_in_initial_estimate(&self) -> bool {
        false
    }

    fn estimate_is_smooth(&self) -> bool {
        self.0.estimate_is_smooth()
    }
}

/// `M`, `c` and their rates at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BasisSample {
    /// Time, s.
    pub t: f64,
    /// `M(t)`: `Θ(t) = M(t) Θ0 + c(t)`.
    pub m: Matrix2<f64>,
    /// `c(t)`.
    pub c: V2,
    /// `Ṁ(t)`.
    pub m_rate: Matrix2<f64>,
    /// `ċ(t)`.
    pub c_rate: V2,
}

impl BasisSample {
    /// The sample at `t` of `law` with signal state `sig`, superposed affine state `z`
    /// (`[c | m_1 | m_2]`) and regression `(Φ, y)`; `rate` (`SIGNAL_DIM + 3 AFFINE_DIM` entries,
    /// all written by the law) holds the superposed rates.
    pub(super) fn of<E: Estimator + Copy>(
        law: &E,
        t: f64,
        phi: &Matrix2<f64>,
        y: &V2,
        sig: &[f64],
        z: &[f64],
        rate: &mut [f64],
    ) -> BasisSample {
        let n = E::AFFINE_DIM;
        let (ds, dz) = rate.split_at_mut(E::SIGNAL_DIM);
        Superposed(*law).derivative(phi, y, sig, z, ds, dz);
        let est = |j: usize| law.estimate(sig, &z[j * n..(j + 1) * n]);
        let est_rate = |j: usize| {
            let r = j * n..(j + 1) * n;
            law.estimate_rate(sig, ds, &z[r.clone()], &dz[r])
        };
        BasisSample {
            t,
            m: Matrix2::from_columns(&[est(1), est(2)]),
            c: est(0),
            m_rate: Matrix2::from_columns(&[est_rate(1), est_rate(2)]),
            c_rate: est_rate(0),
        }
    }

    /// `(Θ, Θ̇)` for initial estimate `theta0`.
    #[inline]
    pub fn at(&self, theta0: &V2) -> (V2, V2) {
        (self.m * theta0 + self.c, self.m_rate * theta0 + self.c_rate)
    }
}

/// `M` and `c` of one sample, without the rates: what the searches read at most samples, kept
/// apart so that a bisection's scattered reads touch one cache line each.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Affine {
    m: Matrix2<f64>,
    c: V2,
}

impl Affine {
    /// `Θ` for initial estimate `theta0`: the same operations as [`BasisSample::at`], so the
    /// same bits.
    #[inline]
    fn theta(&self, theta0: &V2) -> V2 {
        self.m * theta0 + self.c
    }
}

/// Samples per block of the entry search.
const BLOCK: usize = 32;
/// Blocks per super-block of an integrated basis: a super-block is tested with the same bound as
/// a block, over its longer span, before its blocks are (most points stay outside, or inside,
/// for many blocks). The bound holds for the super-block wherever it holds for each of its
/// blocks, since its rates are the largest of theirs. A post-processed basis jumps where its gate
/// opens: its blocks' rates also cover the samples' difference quotients, and it keeps
/// super-blocks of one block.
const SUPER: usize = 32;
/// Margin on the sampled bound of ‖Θ̇‖ within a block (the bound is taken over samples only).
const RATE_MARGIN: f64 = 1.5;

/// `M(t)`, `c(t)` of one case, sampled, with what the entry search needs to skip ahead.
#[derive(Debug, Clone, PartialEq)]
pub struct Basis {
    /// Samples at the scenario's output interval.
    pub samples: Vec<BasisSample>,
    /// `M`, `c` of every sample (a copy of theirs in [`Basis::samples`]).
    affine: Vec<Affine>,
    /// Integrator work of the single integration.
    pub stats: IntegratorStats,
    /// `Θ*` of the scenario.
    pub theta_star: V2,
    /// Per block of [`BLOCK`] samples: largest `‖Ṁ‖_F` and `‖Ṁ Θ* + ċ‖` over its samples (and
    /// over its difference quotients, for a basis that is not continuous in time).
    pub(super) block_rates: Vec<(f64, f64)>,
    /// Blocks per super-block: [`SUPER`], or 1 for a basis that is not continuous in time.
    super_len: usize,
    /// Per super-block: the largest of its blocks' rates.
    super_rates: Vec<(f64, f64)>,
    /// True if `‖Θ(t) − Θ*‖` cannot increase for any `Θ0`: the estimator says so when
    /// `y = Φᵀ Θ*`, and the basis confirms `c(t) = (I − M(t)) Θ*`, i.e. `Θ − Θ* = M (Θ0 − Θ*)`.
    /// The first entry is then found by bisection over the samples.
    pub monotone: bool,
}

/// Largest `‖c − (I − M) Θ*‖` for which the basis counts as homogeneous.
const HOMOGENEITY_TOLERANCE: f64 = 1e-9;

impl Basis {
    pub(super) fn new(
        samples: Vec<BasisSample>,
        stats: IntegratorStats,
        theta_star: V2,
        estimator_monotone: bool,
        continuous: bool,
    ) -> Basis {
        let homogeneous = samples.iter().all(|s| {
            (s.c - (Matrix2::identity() - s.m) * theta_star).norm() < HOMOGENEITY_TOLERANCE
        });
        let block_rates = samples
            .chunks(BLOCK)
            .enumerate()
            .map(|(b, _)| {
                // Include the first sample of the next block: the block's span ends there.
                let end = ((b + 1) * BLOCK + 1).min(samples.len());
                let span = &samples[b * BLOCK..end];
                let rates = span.iter().fold((0.0f64, 0.0f64), |(a, w), s| {
                    (a.max(s.m_rate.norm()), w.max((s.m_rate * theta_star + s.c_rate).norm()))
                });
                if continuous {
                    return rates;
                }
                // A jump between samples is bounded by the difference quotients instead: with
                // `Θ − Θ* = M (Θ0 − Θ*) + (M Θ* + c − Θ*)` they bound the samples' steps as
                // the rates bound the flow's.
                span.windows(2).fold(rates, |(a, w), p| {
                    let (dm, dc, dt) = (p[1].m - p[0].m, p[1].c - p[0].c, p[1].t - p[0].t);
                    (a.max(dm.norm() / dt), w.max((dm * theta_star + dc).norm() / dt))
                })
            })
            .collect::<Vec<_>>();
        let super_len = if continuous { SUPER } else { 1 };
        let super_rates = block_rates
            .chunks(super_len)
            .map(|c| c.iter().fold((0.0f64, 0.0f64), |(a, w), r| (a.max(r.0), w.max(r.1))))
            .collect();
        Basis {
            affine: samples.iter().map(|s| Affine { m: s.m, c: s.c }).collect(),
            samples,
            stats,
            theta_star,
            block_rates,
            super_len,
            super_rates,
            monotone: estimator_monotone && homogeneous,
        }
    }

    /// Eq (27) for initial estimate `theta0`: the first sample inside the ball, then the
    /// Hermite crossing before it.
    ///
    /// If the basis is [`Basis::monotone`], the first sample inside is found by bisection.
    /// Otherwise samples are scanned in blocks, and a block is skipped when the estimate
    /// provably cannot reach the ball within it (by `‖Θ(t) − Θ(t_a)‖ ≤ (t − t_a) sup ‖Θ̇‖`);
    /// the same test on super-blocks of [`SUPER`] blocks skips many blocks at once.
    pub fn outcome(&self, theta0: &V2, target: &V2, criterion: &ConvergenceCriterion) -> Outcome {
        let s = &self.samples;
        let a = &self.affine;
        let r = criterion.threshold;
        if self.monotone {
            let outside = |k: usize| (a[k].theta(theta0) - target).norm() >= r;
            let k = first_inside(s.len(), outside);
            return if k < s.len() {
                self.entry(k, theta0, target, criterion)
            } else {
                self.not_converged(theta0, target)
            };
        }
        let d0 = (theta0 - self.theta_star).norm();
        // True if the estimate provably stays outside the ball over samples `a..end`, whose
        // rates are bounded by `(m_rate, w_rate)`.
        let stays_outside = |k: usize, end: usize, (m_rate, w_rate): (f64, f64)| {
            let span = s[end.min(s.len() - 1)].t - s[k].t;
            let err_a = (a[k].theta(theta0) - target).norm();
            err_a - RATE_MARGIN * span * (m_rate * d0 + w_rate) >= r
        };
        for (g, &rates) in self.super_rates.iter().enumerate() {
            let (first, end) =
                (g * self.super_len * BLOCK, ((g + 1) * self.super_len * BLOCK).min(s.len()));
            // A super-block of one block is that block: its test follows.
            if self.super_len > 1 && stays_outside(first, end, rates) {
                continue;
            }
            let blocks = g * self.super_len..((g + 1) * self.super_len).min(self.block_rates.len());
            for b in blocks {
                let (first, end) = (b * BLOCK, ((b + 1) * BLOCK).min(s.len()));
                if stays_outside(first, end, self.block_rates[b]) {
                    continue;
                }
                if let Some(k) = (first..end).find(|&k| (a[k].theta(theta0) - target).norm() < r) {
                    return self.entry(k, theta0, target, criterion);
                }
            }
        }
        self.not_converged(theta0, target)
    }

    /// The same as [`Basis::outcome`] by checking every sample (for tests of the skipping).
    pub fn outcome_exhaustive(
        &self,
        theta0: &V2,
        target: &V2,
        criterion: &ConvergenceCriterion,
    ) -> Outcome {
        let s = &self.samples;
        match (0..s.len()).find(|&k| (s[k].at(theta0).0 - target).norm() < criterion.threshold) {
            Some(k) => self.entry(k, theta0, target, criterion),
            None => self.not_converged(theta0, target),
        }
    }

    fn entry(&self, k: usize, theta0: &V2, target: &V2, c: &ConvergenceCriterion) -> Outcome {
        let s = &self.samples;
        let t = if k == 0 {
            s[0].t
        } else {
            let ((y0, m0), (y1, m1)) = (s[k - 1].at(theta0), s[k].at(theta0));
            crossing_in_interval(s[k - 1].t, s[k].t, &y0, &m0, &y1, &m1, target, c.threshold)
        };
        if t <= c.horizon_s {
            Outcome::Converged { time_s: t }
        } else {
            self.not_converged(theta0, target)
        }
    }

    fn not_converged(&self, theta0: &V2, target: &V2) -> Outcome {
        let last = self.samples.last().expect("at least the initial sample");
        Outcome::NotConverged { final_error: (last.at(theta0).0 - target).norm() }
    }
}

impl Basis {
    /// The last sample at or before `t` (within a nanosecond, so that a time read back from a
    /// sample finds that sample), or the first sample for an earlier `t`.
    pub fn sample_at(&self, t: f64) -> &BasisSample {
        let k = crate::simulate::last_at_or_before(&self.samples, |b| b.t, t);
        &self.samples[k.unwrap_or(0)]
    }

    /// `‖Θ(T) − target‖` at the last sample (the horizon) for initial estimate `theta0`.
    pub fn final_error(&self, theta0: &V2, target: &V2) -> f64 {
        let last = self.samples.last().expect("at least the initial sample");
        (last.at(theta0).0 - target).norm()
    }

    /// Time from which `‖Θ − target‖ < band` holds at every later sample up to the horizon
    /// ("enter and stay"), located between samples like eq (27)'s entry; `None` if the estimate
    /// is outside the band at the horizon. If the basis is [`Basis::monotone`] and `target` is
    /// `Θ*`, the last sample outside is found by bisection; otherwise samples are scanned
    /// backwards in blocks and super-blocks, skipping one when the estimate provably stays
    /// inside it (the bound of [`Basis::outcome`]).
    pub fn settling_time(&self, theta0: &V2, target: &V2, band: f64) -> Option<f64> {
        let s = &self.samples;
        let n = s.len();
        let err = |k: usize| (self.affine[k].theta(theta0) - target).norm();
        let d0 = (theta0 - self.theta_star).norm();
        let mut last_outside = None;
        if self.monotone && *target == self.theta_star {
            // The error cannot increase, so the samples outside the band are a prefix: the last
            // one is found by bisection, as the entry of `outcome` is.
            let k = first_inside(n, |k| err(k) >= band);
            last_outside = k.checked_sub(1);
        } else {
            self.last_outside(theta0, target, band, d0, &mut last_outside);
        }
        match last_outside {
            None => Some(s[0].t),
            Some(k) if k + 1 == n => None,
            Some(k) => {
                let ((y0, m0), (y1, m1)) = (s[k].at(theta0), s[k + 1].at(theta0));
                Some(crossing_in_interval(s[k].t, s[k + 1].t, &y0, &m0, &y1, &m1, target, band))
            }
        }
    }

    /// The last sample outside `‖Θ − target‖ < band`, scanning super-blocks and their blocks
    /// backwards and skipping one when the estimate provably stays inside it (the bound of
    /// [`Basis::outcome`]).
    fn last_outside(
        &self,
        theta0: &V2,
        target: &V2,
        band: f64,
        d0: f64,
        last_outside: &mut Option<usize>,
    ) {
        let s = &self.samples;
        let n = s.len();
        let err = |k: usize| (self.affine[k].theta(theta0) - target).norm();
        // True if the estimate provably stays inside the band over samples `a..=end`, whose
        // rates are bounded by `(m_rate, w_rate)`.
        let stays_inside = |a: usize, end: usize, (m_rate, w_rate): (f64, f64)| {
            err(end) + RATE_MARGIN * (s[end].t - s[a].t) * (m_rate * d0 + w_rate) < band
        };
        for (g, &rates) in self.super_rates.iter().enumerate().rev() {
            let (a, end) =
                (g * self.super_len * BLOCK, ((g + 1) * self.super_len * BLOCK).min(n - 1));
            if self.super_len > 1 && stays_inside(a, end, rates) {
                continue;
            }
            let blocks = g * self.super_len..((g + 1) * self.super_len).min(self.block_rates.len());
            for b in blocks.rev() {
                let (a, end) = (b * BLOCK, ((b + 1) * BLOCK).min(n - 1));
                if stays_inside(a, end, self.block_rates[b]) {
                    continue;
                }
                if let Some(k) = (a..=end).rev().find(|&k| err(k) >= band) {
                    *last_outside = Some(k);
                    return;
                }
            }
        }
    }

    /// The finite-time post-processor: wherever `σ_min(I − M(t)) ≥ eta`, the estimate is
    /// replaced by `(I − M(t))⁻¹ c(t)`, which equals `Θ*` exactly when the basis is homogeneous
    /// (`c = (I − M) Θ*`, noise-free) and does not depend on `Θ0`. Elsewhere the estimate is the
    /// law's own. This needs `M` and `c`, so it exists only in the superposition engine.
    ///
    /// Reference: V. Adetola, M. Guay, "Finite-time parameter estimation in adaptive control of
    /// nonlinear systems", IEEE TAC 53(3), 2008 (the finite-time identifier idea).
    pub fn finite_time_post_processed(&self, eta: f64) -> Basis {
        let samples = self
            .samples
            .iter()
            .map(|b| {
                let i_m = Matrix2::identity() - b.m;
                let sigma_min = i_m.singular_values().min();
                match i_m.try_inverse() {
                    Some(inv) if sigma_min >= eta => {
                        let c = inv * b.c;
                        // d/dt (I − M)⁻¹ = (I − M)⁻¹ Ṁ (I − M)⁻¹.
                        let c_rate = inv * (b.c_rate + b.m_rate * c);
                        BasisSample {
                            t: b.t,
                            m: Matrix2::zeros(),
                            c,
                            m_rate: Matrix2::zeros(),
                            c_rate,
                        }
                    }
                    _ => *b,
                }
            })
            .collect();
        Basis::new(samples, self.stats, self.theta_star, false, false)
    }

    /// `σ_min(I − M(t))` at every sample (the post-processor's gate quantity).
    pub fn post_processor_margin(&self) -> Vec<(f64, f64)> {
        self.samples
            .iter()
            .map(|b| (b.t, (Matrix2::identity() - b.m).singular_values().min()))
            .collect()
    }
}

/// First index in `0..n` where `outside` is false, for a predicate that is true on a prefix.
fn first_inside(n: usize, outside: impl Fn(usize) -> bool) -> usize {
    let (mut lo, mut hi) = (0, n);
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if outside(mid) {
            lo = mid + 1;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Integrates plant, filters and the superposed estimator once and samples `M`, `c`: by the
/// split integration of [`super::basis_for_split`] where it applies (every law without jumps whose
/// estimate is smooth in time, under an exact measurement), recorded every
/// [`super::recording_interval`]; otherwise by [`superposition_basis_joint`].
///
/// Under a sampled measurement the maps keep the joint integration's samples at the output
/// interval: the noisy estimate can cross the ball of eq (27) between two samples of the split's
/// 5-ms recording and leave it again (seen on the paper's parabolic-constant flow with the
/// normalised gradient law from `(−4.3, −4.2)`: it enters at 0.2378 s and is out again at the
/// next 5-ms sample, 0.240 s), which the entry search, reading the samples, would miss. [`superposition_basis_for_reading`] takes the split there too.
pub fn superposition_basis(scenario: &Scenario) -> Result<Basis, SweepError> {
    if !matches!(scenario.measurement, crate::measurement::Measurement::Exact) {
        return superposition_basis_joint(scenario);
    }
    let recording = super::split::recording_interval(scenario);
    match super::split::superposition_basis_split(scenario, recording)? {
        Some(basis) => Ok(basis),
        None => superposition_basis_joint(scenario),
    }
}

/// The basis for reading `Θ(t)` at chosen times ([`Basis::sample_at`]), never for locating an
/// entry of eq (27): [`superposition_basis`], except that a sampled measurement whose period is
/// a whole number of recording intervals also goes through the split integration (the filters
/// move by impulses at the sample instants, which then fall on the collocation's steps). The
/// identifiability, regression and design studies read their laws' errors this way; the test
/// `split_basis_under_a_sampled_measurement_reads_as_a_fine_joint_integration` holds it to the
/// joint integration at a hundredth of the tolerances.
pub fn superposition_basis_for_reading(scenario: &Scenario) -> Result<Basis, SweepError> {
    let recording = super::split::recording_interval(scenario);
    match super::split::superposition_basis_split(scenario, recording)? {
        Some(basis) => Ok(basis),
        None => superposition_basis_joint(scenario),
    }
}

/// The basis by one joint integration of plant, filters and the superposed law, sampled at the
/// scenario's output interval: the reference of the split integration, and the basis of a
/// post-processed estimate, whose jump where its gate opens is located only to a sample.
pub fn superposition_basis_joint(scenario: &Scenario) -> Result<Basis, SweepError> {
    scenario.validate()?;
    let angular = scenario.regression.outputs.uses_angular();
    crate::with_estimator!(angular: angular; &scenario.estimator, est, LIT, SUP, {
        basis_for::<_, SUP>(scenario, est)
    })
}

/// [`superposition_basis`] for any estimator; `D` is the integrated dimension
/// `integrated_dim(SIGNALS_DIM + E::SIGNAL_DIM + 3 · E::AFFINE_DIM)`, plus [`ANGULAR_DIM`](crate::simulate::ANGULAR_DIM)
/// if the scenario's regression uses the angular output. Refuses estimators that
/// are not affine in `Θ0`.
pub fn basis_for<E: Estimator + Copy, const D: usize>(
    scenario: &Scenario,
    estimator: &E,
) -> Result<Basis, SweepError> {
    const { assert!(E::SIGNAL_DIM + 3 * E::AFFINE_DIM <= 128, "estimator state too large") };
    if !estimator.is_affine_in_initial_estimate() {
        return Err(SweepError::NotAffine(estimator.name()));
    }
    let drifter = scenario.drifter();
    let sup = Superposed(*estimator);
    let cl = closed_loop(scenario, &drifter, &sup);
    let x0: SVector<f64, D> = initial_state(scenario, &sup, &V2::zeros());
    let n = E::AFFINE_DIM;
    let (samples, stats) = integrate(
        &cl,
        x0,
        &scenario.integrator,
        scenario.convergence.horizon_s,
        StopRule::AtHorizon,
        |ts, xs| {
            // One buffer for every sample's rates: the law writes all of them each time.
            let mut rate = [0.0; 128];
            ts.iter()
                .zip(xs)
                .map(|(&t, x)| {
                    let x = x.as_slice();
                    let (phi, y) = cl.regression_at(x);
                    let (sig, z) = estimator_parts::<Superposed<E>>(x);
                    BasisSample::of(
                        estimator,
                        t,
                        &phi,
                        &y,
                        sig,
                        z,
                        &mut rate[..E::SIGNAL_DIM + 3 * n],
                    )
                })
                .collect()
        },
    )?;
    Ok(Basis::new(
        samples,
        stats,
        scenario.theta_star(),
        estimator.euclidean_error_is_nonincreasing(),
        true,
    ))
}
