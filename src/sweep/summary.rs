//! Counts and rank statistics of a map's convergence times (eq (27)).

/// Counts and statistics of a sweep's convergence times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Grid points.
    pub points: usize,
    /// Points that converged within the horizon.
    pub converged: usize,
    /// Points still outside the ball at the horizon.
    pub not_converged: usize,
    /// Points whose integration failed.
    pub failed: usize,
    /// Mean convergence time of the converged points, s (`None` if none converged).
    pub mean_s: Option<f64>,
    /// Median, s.
    pub median_s: Option<f64>,
    /// Minimum, s.
    pub min_s: Option<f64>,
    /// Maximum, s.
    pub max_s: Option<f64>,
}

impl Summary {
    /// Fraction of points that converged.
    pub fn converged_fraction(&self) -> f64 {
        self.converged as f64 / self.points as f64
    }
}

impl Summary {
    /// Statistics of `times` (the convergence times of the converged points) out of `points`
    /// grid points, `failed` of which failed to integrate.
    pub fn from_times(points: usize, failed: usize, mut times: Vec<f64>) -> Summary {
        // Values equal under `total_cmp` have the same bits: an unstable sort gives the stable one's
        // order, so the sum below (taken in sorted order) is unchanged.
        times.sort_unstable_by(f64::total_cmp);
        let n = times.len();
        let median = match n {
            0 => None,
            _ if n % 2 == 1 => Some(times[n / 2]),
            _ => Some(0.5 * (times[n / 2 - 1] + times[n / 2])),
        };
        Summary {
            points,
            converged: n,
            not_converged: points - n - failed,
            failed,
            mean_s: (n > 0).then(|| times.iter().sum::<f64>() / n as f64),
            median_s: median,
            min_s: times.first().copied(),
            max_s: times.last().copied(),
        }
    }
}
