//! The first-order carry of a solve's evaluations near the last integration point (the
//! parent module's documentation gives the rule): its state, and the evaluation that uses it.

use std::cell::Cell;

use nalgebra::DVector;

use super::{same_bits, Mhe, WindowFit};
use crate::plane::V2;

/// How much the window may grow past the linearisation point's integration before an evaluation
/// is integrated afresh: the samples added since are integrated at `Θ_c` and carried, and the
/// carry's error in them grows with their distance in time from the samples that measured it.
pub const CARRY_GROWTH: f64 = 1.5;

/// The largest shift of the minimiser, in standard deviations, that the first-order carry may
/// cause: a hundredth, which adds at most 10⁻⁴ of the estimate's own variance. Each fresh
/// integration of the window near the linearisation point measures what the carry would have
/// got wrong there and sets the radius of the next carries so that their error stays below it.
pub const CARRY_ERROR_SD: f64 = 1e-2;

/// The carry's state between a solve's evaluations.
pub(super) struct Carry {
    /// The linearisation point `Θ_c` (the last `Θ` at which a solve integrated the window), with
    /// the samples in the window then: the carry ends when the window has grown by
    /// [`CARRY_GROWTH`] since. Cleared with the integrations.
    from: Cell<Option<(V2, usize)>>,
    /// The radius now, standard deviations: [`Mhe::carry_sigmas`] at most, shortened where the
    /// last fresh integration found the carry's error too large (see [`CARRY_ERROR_SD`]). Kept
    /// when the linearisation point is cleared.
    pub(super) radius: Cell<f64>,
}

impl Carry {
    /// No linearisation point yet, the radius `sigmas`.
    pub(super) fn new(sigmas: f64) -> Carry {
        Carry { from: Cell::new(None), radius: Cell::new(sigmas) }
    }

    /// `Θ_c`, if there is one.
    pub(super) fn point(&self) -> Option<V2> {
        self.from.get().map(|(theta, _)| theta)
    }

    /// Samples in the window when `Θ_c` was integrated (0 without one).
    fn len(&self) -> usize {
        self.from.get().map_or(0, |(_, len)| len)
    }

    /// `Θ_c` is now `theta`, integrated over `len` samples.
    fn set(&self, theta: &V2, len: usize) {
        self.from.set(Some((*theta, len)));
    }

    /// Drops `Θ_c` (its integration is gone).
    pub(super) fn clear(&self) {
        self.from.set(None);
    }
}

impl Mhe<'_> {
    /// A solve's evaluation at `theta`: the window's integration there if one is kept; else,
    /// near the linearisation point `Θ_c` (see the parent module's documentation), `Θ_c`'s carried to
    /// first order (`r ← r + J (Θ − Θ_c)`, the end state moved by `S (Θ − Θ_c)`); else a new
    /// integration at `theta`, which becomes `Θ_c`.
    pub(super) fn solve_residuals(
        &self,
        theta: &V2,
        samples: &[(f64, [f64; 6])],
    ) -> Option<WindowFit> {
        let kept = self.integrated.borrow().iter().any(|c| same_bits(&c.theta, theta));
        let Some(c) = self.carry.point().filter(|_| !kept) else {
            let fit = self.window_residuals(theta, samples)?;
            if !kept {
                self.carry.set(theta, samples.len());
            }
            return Some(fit);
        };
        let d = theta - c;
        let dv = DVector::from_column_slice(d.as_slice());
        let (r, j, x_end, s_end) = self.window_residuals(&c, samples)?;
        let sigmas = self.estimate.covariance.try_inverse().map(|i| (d.transpose() * i * d)[0]);
        let near = sigmas
            .is_some_and(|q| q <= self.carry.radius.get().min(self.carry_sigmas).powi(2))
            && d.norm() <= self.carry_relative * c.norm()
            && samples.len() as f64 <= CARRY_GROWTH * self.carry.len() as f64;
        if near {
            let dx = s_end * d;
            let mut x = x_end;
            for (xi, di) in x.iter_mut().zip(dx.iter()) {
                *xi += di;
            }
            return Some((r + &j * dv, j, x, s_end));
        }
        // Integrated afresh: what the carry would have got wrong over this move, `δ = r(Θ) −
        // r(Θ_c) − J_c (Θ − Θ_c)`, moves the minimiser by `‖δ‖` projected on `J`'s columns, in
        // standard deviations of the window's information. That error grows as the move's
        // square, so the largest move whose error stays [`CARRY_ERROR_SD`] sets the radius.
        let fit = self.window_residuals(theta, samples)?;
        let delta = &fit.0 - (r + &j * &dv);
        let (jt, info) = (fit.1.transpose(), fit.1.transpose() * &fit.1);
        let g = &jt * delta;
        let error = info.clone().try_inverse().map(|i| (g.transpose() * i * &g)[0].sqrt());
        let moved = (dv.transpose() * info * &dv)[0].sqrt();
        let radius = match error {
            Some(e) if e > 0.0 && moved.is_finite() => moved * (CARRY_ERROR_SD / e).sqrt(),
            _ => self.carry_sigmas,
        };
        self.carry.radius.set(radius.min(self.carry_sigmas));
        self.carry.set(theta, samples.len());
        Some(fit)
    }
}
