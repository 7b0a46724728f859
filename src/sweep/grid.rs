//! The grid of initial estimates `Θ0 = (β1_0, β2_0)` of eqs (22)–(23).

use serde::{Deserialize, Serialize};

use crate::plane::V2;
use crate::scenario::{Scenario, ScenarioError};

/// One axis of the grid: `n` evenly spaced values from `lo` to `hi` inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// First value.
    pub lo: f64,
    /// Last value.
    pub hi: f64,
    /// Number of values (≥ 1; with 1 only `lo` is used).
    pub n: usize,
}

impl Axis {
    /// Value `i` of the axis.
    pub fn value(&self, i: usize) -> f64 {
        if self.n <= 1 {
            self.lo
        } else {
            self.lo + (self.hi - self.lo) * i as f64 / (self.n - 1) as f64
        }
    }
}

/// A grid of initial estimates `(β1_0, β2_0)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    /// Values of `β1_0`.
    pub beta1: Axis,
    /// Values of `β2_0`.
    pub beta2: Axis,
}

impl Grid {
    /// `n × n` points over `β1 ∈ [−4.7, −3.7]`, `β2 ∈ [−4.3, −3.3]`, eqs (22)–(23); the paper
    /// uses `n = 101`.
    pub fn paper(n: usize) -> Grid {
        Grid { beta1: Axis { lo: -4.7, hi: -3.7, n }, beta2: Axis { lo: -4.3, hi: -3.3, n } }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.beta1.n * self.beta2.n
    }

    /// True if the grid has no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The grid of `scenario`'s maps with `n` points per axis: its `grid` bounds, or the
    /// paper's (eqs (22)–(23)) for the paper's `Θ*`, or a box around its own `Θ*` (see
    /// [`Scenario::grid`]).
    pub fn for_scenario(scenario: &Scenario, n: usize) -> Grid {
        let axis = |[lo, hi]: [f64; 2]| Axis { lo, hi, n };
        let b = scenario.initial_estimate_bounds();
        Grid { beta1: axis(b.beta1), beta2: axis(b.beta2) }
    }

    /// True if `theta` lies inside the grid's box.
    pub fn contains(&self, theta: &V2) -> bool {
        (self.beta1.lo..=self.beta1.hi).contains(&theta.x)
            && (self.beta2.lo..=self.beta2.hi).contains(&theta.y)
    }

    /// Indices `(i, j)` and `Θ0` of point `k`.
    pub fn point(&self, k: usize) -> (usize, usize, V2) {
        let (i, j) = (k / self.beta2.n, k % self.beta2.n);
        (i, j, V2::new(self.beta1.value(i), self.beta2.value(j)))
    }

    /// Checks the axes; the error names the field.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        for (name, a) in [("beta1", &self.beta1), ("beta2", &self.beta2)] {
            let bad = |message: String| {
                Err(ScenarioError::Invalid { field: format!("grid.{name}"), message })
            };
            if a.n == 0 {
                return bad("needs at least one point".into());
            }
            if !(a.lo.is_finite() && a.hi.is_finite()) {
                return bad(format!("bounds must be finite, got [{}, {}]", a.lo, a.hi));
            }
            if a.n > 1 && a.lo >= a.hi {
                return bad(format!("lo must be below hi, got [{}, {}]", a.lo, a.hi));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plane::V2;
    use crate::scenario::ScenarioError;

    #[test]
    fn paper_grid_spans_eqs_22_23_in_hundredths() {
        let g = Grid::paper(101);
        assert_eq!(g.len(), 10_201);
        let (i, j, first) = g.point(0);
        assert_eq!((i, j), (0, 0));
        assert_eq!(first, V2::new(-4.7, -4.3));
        let (i, j, last) = g.point(g.len() - 1);
        assert_eq!((i, j), (100, 100));
        approx::assert_relative_eq!(last, V2::new(-3.7, -3.3), epsilon = 1e-12);
        // Θ* = (−4.2, −3.8) is grid point (50, 50).
        approx::assert_relative_eq!(g.point(50 * 101 + 50).2, V2::new(-4.2, -3.8), epsilon = 1e-12);
    }

    #[test]
    fn grid_validation_names_the_axis() {
        let mut g = Grid::paper(3);
        g.beta2.n = 0;
        assert!(
            matches!(g.validate(), Err(ScenarioError::Invalid { field, .. }) if field == "grid.beta2")
        );
        let mut g = Grid::paper(3);
        g.beta1.hi = g.beta1.lo;
        assert!(
            matches!(g.validate(), Err(ScenarioError::Invalid { field, .. }) if field == "grid.beta1")
        );
    }
}
