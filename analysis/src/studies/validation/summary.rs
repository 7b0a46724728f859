//! The suite's totals, its checks and its per-member table.

use drifter::identify::verdict::Verdict;
use polars::prelude::{Column, DataFrame};

use super::{Member, MemberResult, Outcome};
use crate::error::Result;

/// The suite's totals and the checks of the trustworthy-estimates issue.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Records run.
    pub records: usize,
    /// Records whose estimate failed (did not converge or had no covariance).
    pub failed: usize,
    /// Records with `Θ*` in the 95 % ellipse.
    pub covered_95: usize,
    /// Records called `consistent` with `Θ*` in the 95 % ellipse: the coverage of the answers a
    /// user is told to trust.
    pub consistent_covered_95: usize,
    /// Records with `Θ*` outside the 99.9 % ellipse.
    pub outside_999: usize,
    /// Of those, flagged `inconsistent` or `ambiguous`.
    pub outside_999_flagged: usize,
    /// Records called `consistent` with `Θ*` outside the 99.9 % ellipse.
    pub consistent_outside_999: usize,
    /// Records with the rudder-reading warning.
    pub warned: usize,
    /// Records whose kept answer (remedied if warned) has `Θ*` in the 95 % ellipse.
    pub kept_covered_95: usize,
    /// Warned records whose remedied answer has `Θ*` outside the 99.9 % ellipse and is called
    /// `consistent`.
    pub remedied_unflagged_outside_999: usize,
    /// Verdict counts: consistent, inconsistent, ambiguous.
    pub verdicts: [usize; 3],
    /// Records whose global search ended in the basin of `Θ*`.
    pub basin: usize,
}

/// At most this fraction of the records may be called `consistent` with `Θ*` outside their
/// 99.9 % ellipse.
pub const CONSISTENT_OUTSIDE_LIMIT: f64 = 0.005;
/// At least this fraction of the global searches must end in the basin of `Θ*`.
pub const BASIN_GOAL: f64 = 0.99;

impl Summary {
    /// Totals over `results`.
    pub fn of(results: &[MemberResult]) -> Summary {
        let mut s = Summary {
            records: 0,
            failed: 0,
            covered_95: 0,
            consistent_covered_95: 0,
            outside_999: 0,
            outside_999_flagged: 0,
            consistent_outside_999: 0,
            warned: 0,
            kept_covered_95: 0,
            remedied_unflagged_outside_999: 0,
            verdicts: [0; 3],
            basin: 0,
        };
        for o in results.iter().flat_map(|r| &r.outcomes) {
            s.records += 1;
            if o.error.is_none() {
                s.failed += 1;
                continue;
            }
            s.covered_95 += usize::from(o.in_95);
            s.warned += usize::from(o.warned);
            s.kept_covered_95 += usize::from(o.kept_in_95());
            if let Some(r) = o.remedied {
                s.remedied_unflagged_outside_999 +=
                    usize::from(!r.in_999 && r.verdict == Some(Verdict::Consistent));
            }
            s.basin += usize::from(o.basin);
            match o.verdict {
                Some(Verdict::Consistent) => {
                    s.verdicts[0] += 1;
                    s.consistent_covered_95 += usize::from(o.in_95);
                }
                Some(Verdict::Inconsistent) => s.verdicts[1] += 1,
                Some(Verdict::Ambiguous) => s.verdicts[2] += 1,
                None => {}
            }
            if !o.in_999 {
                s.outside_999 += 1;
                if o.verdict == Some(Verdict::Consistent) {
                    s.consistent_outside_999 += 1;
                } else {
                    s.outside_999_flagged += 1;
                }
            }
        }
        s
    }

    /// The checks that fail, in words (empty if both hold).
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        let n = self.records as f64;
        if (self.consistent_outside_999 + self.remedied_unflagged_outside_999) as f64
            > CONSISTENT_OUTSIDE_LIMIT * n
        {
            out.push(format!(
                "{} of {} records are called consistent, as estimated or after the remedy of a rudder-reading warning, with Θ* outside their 99.9 % ellipse (at most {:.1} % allowed)",
                self.consistent_outside_999 + self.remedied_unflagged_outside_999,
                self.records,
                100.0 * CONSISTENT_OUTSIDE_LIMIT
            ));
        }
        if (self.basin as f64) < BASIN_GOAL * n {
            out.push(format!(
                "the global search found the basin of Θ* in {} of {} records (at least {:.0} % required)",
                self.basin,
                self.records,
                100.0 * BASIN_GOAL
            ));
        }
        out
    }
}

/// The per-member table: what was drawn, the bound, the RMS error, the efficiency and the
/// counts of coverage, verdicts and basins.
pub fn frame(results: &[MemberResult]) -> Result<DataFrame> {
    let col = |name: &str, f: &dyn Fn(&MemberResult) -> f64| {
        Column::new(name.into(), results.iter().map(f).collect::<Vec<f64>>())
    };
    let count = |name: &str, f: &dyn Fn(&Outcome) -> bool| {
        Column::new(
            name.into(),
            results
                .iter()
                .map(|r| r.outcomes.iter().filter(|o| f(o)).count() as u32)
                .collect::<Vec<u32>>(),
        )
    };
    let text = |name: &str, f: &dyn Fn(&Member) -> String| {
        Column::new(name.into(), results.iter().map(|r| f(&r.member)).collect::<Vec<String>>())
    };
    let nan = f64::NAN;
    Ok(DataFrame::new_infer_height(vec![
        text("name", &|m| m.truth.name.clone()),
        Column::new(
            "member".into(),
            results.iter().map(|r| r.member.index as u32).collect::<Vec<_>>(),
        ),
        text("flow", &|m| m.flow.into()),
        text("input", &|m| m.input.into()),
        text("sensor", &|m| m.sensor.into()),
        text("convention", &|m| format!("{:?}", m.truth.convention)),
        col("length_s", &|r| r.member.length_s),
        col("area1_m2", &|r| r.member.truth.rudders[0].area_m2),
        col("area2_m2", &|r| r.member.truth.rudders[1].area_m2),
        col("beta1", &|r| r.member.truth.theta_star().x),
        col("beta2", &|r| r.member.truth.theta_star().y),
        col("sqrt_tr_crlb", &|r| r.bound.unwrap_or(nan)),
        col("rms", &|r| r.rms().unwrap_or(nan)),
        col("efficiency", &|r| match (r.rms(), r.bound) {
            (Some(e), Some(b)) if b > 0.0 => e / b,
            _ => nan,
        }),
        Column::new(
            "records".into(),
            results.iter().map(|r| r.outcomes.len() as u32).collect::<Vec<_>>(),
        ),
        count("failed", &|o| o.error.is_none()),
        count("covered_95", &|o| o.error.is_some() && o.in_95),
        count("outside_999", &|o| o.error.is_some() && !o.in_999),
        count("consistent", &|o| o.verdict == Some(Verdict::Consistent)),
        count("inconsistent", &|o| o.verdict == Some(Verdict::Inconsistent)),
        count("ambiguous", &|o| o.verdict == Some(Verdict::Ambiguous)),
        count("basin", &|o| o.basin),
        count("warned", &|o| o.warned),
        count("kept_covered_95", &|o| o.kept_in_95()),
    ])?)
}
