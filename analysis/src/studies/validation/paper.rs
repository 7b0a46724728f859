//! The paper's four cases through the track path: many records of each preset, simulated at the
//! default noise, written as a track CSV, read back and estimated with the preset as the
//! scenario, exactly as a user's file of a known drifter is. Where the family ([`super::family`])
//! asks whether the estimate can be trusted on drifters it was not developed on, this asks
//! whether it is efficient and its interval a 95 % one when everything but the noise is known:
//! efficiency (RMS error over `√tr CRLB`) within [`EFFICIENCY_GOAL`] and the 95 % ellipse's
//! coverage within [`COVERAGE_GOAL`], each with its own 95 % interval. The records come from the
//! `validation` seed stream's `paper` case, one stream per preset, independent of every other
//! study's and of the family's.

use drifter::identify::verdict::Verdict;
use drifter::measurement::{Measurement, Sampled};
use drifter::scenario::{Case, Scenario};

use super::{run_members, Member, MemberResult};
use crate::error::{Error, Result};
use crate::seeds::Stream;
use crate::studies::identifiability::monte_carlo::{rms, Rms};
use crate::tools::estimation::RudderInterpolation;

/// Record length, s. The paper is silent on the length of a batch estimate's record; 30 s is the
/// horizon by which its adaptation laws must converge (Section 4, eq (27)) and the length the
/// identifiability study reports its efficiencies at.
pub const LENGTH_S: f64 = 30.0;

/// Records per case in `make validate` (the trustworthy-estimates issue asks for at least 400).
pub const RECORDS: usize = 400;

/// The range an efficiency must lie in.
pub const EFFICIENCY_GOAL: (f64, f64) = (0.9, 1.1);

/// The range the 95 % ellipse's coverage must lie in.
pub const COVERAGE_GOAL: (f64, f64) = (0.925, 0.975);

/// The member of `case`: the preset as the truth and as the scenario the estimate is given
/// (whose initial estimate is the paper's grid corner, eq (22)–(23)), every quantity at 10 Hz.
/// Its angles are read by cubic splines between rows, the default of `drifter estimate`.
pub fn member(case: Case) -> Member {
    let mut truth = Scenario::paper(case);
    truth.name = format!("validation/{}", case.name());
    // The paper has no measurement model; a track is logged by the GNSS/IMU defaults, as
    // `drifter simulate --measured` logs a preset.
    truth.measurement = Measurement::Sampled(Sampled::gnss_imu(0));
    let (flow, input) = match case {
        Case::ParabolicConstant => ("parabolic", "constant"),
        Case::ParabolicSinusoidal => ("parabolic", "sinusoidal"),
        Case::UniformConstant => ("uniform", "constant"),
        Case::UniformSinusoidal => ("uniform", "sinusoidal"),
    };
    Member {
        index: Case::ALL.iter().position(|&c| c == case).expect("one of the four"),
        nominal: truth.clone(),
        truth,
        flow,
        input,
        sensor: "gnss-imu-10hz",
        interpolation: RudderInterpolation::Cubic,
        length_s: LENGTH_S,
    }
}

/// `records` records of each of the four cases; `progress(done, total)` after each.
pub fn run(records: usize, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<Vec<MemberResult>> {
    if records == 0 {
        return Ok(Vec::new());
    }
    let members: Vec<Member> = Case::ALL.iter().map(|&c| member(c)).collect();
    run_members(
        members,
        records,
        &|m, r| Stream::new("validation").case("paper").case(Case::ALL[m].name()).seed(r as u64),
        progress,
    )
}

/// One case's totals.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseSummary {
    /// The case's name.
    pub case: &'static str,
    /// Records run.
    pub records: usize,
    /// `√tr CRLB` at [`LENGTH_S`].
    pub bound: f64,
    /// RMS error with its 95 % interval, over the records that gave an estimate.
    pub rms: Rms,
    /// Records with `Θ*` in the reported 95 % ellipse.
    pub covered_95: usize,
    /// Verdict counts: consistent, inconsistent, ambiguous.
    pub verdicts: [usize; 3],
}

impl CaseSummary {
    /// Totals of one case's results.
    pub fn of(r: &MemberResult) -> Result<CaseSummary> {
        let name = Case::ALL[r.member.index].name();
        let errors: Vec<Option<f64>> = r.outcomes.iter().map(|o| o.error).collect();
        let fail = || Error::study(name, "no record gave an estimate or a bound");
        let count = |v: Verdict| r.outcomes.iter().filter(|o| o.verdict == Some(v)).count();
        Ok(CaseSummary {
            case: name,
            records: r.outcomes.len(),
            bound: r.bound.filter(|b| *b > 0.0).ok_or_else(fail)?,
            rms: rms(&errors).ok_or_else(fail)?,
            covered_95: r.outcomes.iter().filter(|o| o.error.is_some() && o.in_95).count(),
            verdicts: [
                count(Verdict::Consistent),
                count(Verdict::Inconsistent),
                count(Verdict::Ambiguous),
            ],
        })
    }

    /// RMS over `√tr CRLB`, with the interval of the RMS over the same bound.
    pub fn efficiency(&self) -> (f64, (f64, f64)) {
        let b = self.bound;
        (self.rms.rms / b, (self.rms.interval.0 / b, self.rms.interval.1 / b))
    }

    /// The 95 % ellipse's coverage, as a fraction of the records that gave an estimate.
    pub fn coverage(&self) -> f64 {
        self.covered_95 as f64 / self.rms.seeds.max(1) as f64
    }

    /// The goals this case misses, in words (empty if both hold). The goals are held to the
    /// point estimates; the intervals say how sure each is.
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        let (e, _) = self.efficiency();
        if !(EFFICIENCY_GOAL.0..=EFFICIENCY_GOAL.1).contains(&e) {
            out.push(format!(
                "{}: efficiency {e:.3} outside {}–{}",
                self.case, EFFICIENCY_GOAL.0, EFFICIENCY_GOAL.1
            ));
        }
        let c = self.coverage();
        if !(COVERAGE_GOAL.0..=COVERAGE_GOAL.1).contains(&c) {
            out.push(format!(
                "{}: coverage {:.1} % outside {:.1}–{:.1} %",
                self.case,
                100.0 * c,
                100.0 * COVERAGE_GOAL.0,
                100.0 * COVERAGE_GOAL.1
            ));
        }
        out
    }
}
