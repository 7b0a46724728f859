//! Reports: Markdown documents written from a study's results. Prose lives in `templates/`;
//! every number comes from the study.

pub mod control;
pub mod design;
pub mod estimators;
pub mod identifiability;
pub mod online;
pub mod reproduction;
pub mod steering;
mod template;
pub mod validation;

/// Wilson's 95 % interval of a proportion `k` of `n`, in percent.
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 100.0);
    }
    let (z, n, p) = (1.96_f64, n as f64, k as f64 / n as f64);
    let centre = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / (1.0 + z * z / n);
    (100.0 * (centre - half).max(0.0), 100.0 * (centre + half).min(1.0))
}
