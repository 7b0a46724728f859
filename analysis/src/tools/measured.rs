//! What the online study measured for each recursive estimator, as `drifter estimate` reports
//! it: how often its 95 % ellipse covered the truth. Read at build time from the committed
//! `results/online.csv` (written by `drifter online-study`, `make online`), pooled over the four
//! paper cases at 30 s, the default noise and the full 10-Hz sensor; a rebuild after the study
//! reports the new numbers.

use drifter::identify::OnlineKind;

/// The committed results table of the online study.
const ONLINE_CSV: &str = include_str!("../../../results/online.csv");

/// Coverage of an estimator's 95 % ellipse on the study's simulated records.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasuredCoverage {
    /// Records whose ellipse covered `Θ*`.
    pub covered: usize,
    /// Records with an estimate.
    pub records: usize,
}

impl MeasuredCoverage {
    /// The share, percent.
    pub fn percent(&self) -> f64 {
        100.0 * self.covered as f64 / self.records.max(1) as f64
    }

    /// True if the share is within 92.5–97.5 %, where a 95 % ellipse may honestly claim 95 %.
    pub fn holds(&self) -> bool {
        (92.5..=97.5).contains(&self.percent())
    }

    /// Where the number comes from, in words.
    pub const SOURCE: &'static str =
        "results/online.csv: the paper's four cases, 30 s, default noise, GNSS/IMU at 10 Hz";
}

/// The measured coverage of `kind`, if the committed table has it.
pub fn measured_coverage(kind: OnlineKind) -> Option<MeasuredCoverage> {
    coverage_in(ONLINE_CSV, kind)
}

/// [`measured_coverage`] from the text of a results table.
pub fn coverage_in(csv: &str, kind: OnlineKind) -> Option<MeasuredCoverage> {
    let mut lines = csv.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next()?.split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (sensor, level, est, time, estimated, covered) = (
        col("sensor")?,
        col("noise_factor")?,
        col("estimator")?,
        col("time_s")?,
        col("estimated")?,
        col("covered")?,
    );
    let mut out = MeasuredCoverage { covered: 0, records: 0 };
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let num = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok());
        if f.get(sensor) == Some(&"gnss-imu-10hz")
            && num(level) == Some(1.0)
            && f.get(est) == Some(&kind.name())
            && num(time) == Some(30.0)
        {
            out.covered += num(covered)? as usize;
            out.records += num(estimated)? as usize;
        }
    }
    (out.records > 0).then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coverage_is_pooled_over_the_cases_at_thirty_seconds_and_the_default_noise() {
        let csv = "# provenance\ncase,sensor,noise_factor,estimator,time_s,estimated,covered\n\
a,gnss-imu-10hz,1.0,ekf,30.0,100,50\nb,gnss-imu-10hz,1.0,ekf,30.0,100,40\n\
b,gnss-imu-10hz,1.0,ekf,20.0,100,99\nb,gnss-imu-10hz,0.1,ekf,30.0,100,99\n\
b,gnss-1hz,1.0,ekf,30.0,100,99\nb,gnss-imu-10hz,1.0,mhe,30.0,100,95\n";
        let c = coverage_in(csv, OnlineKind::Ekf).unwrap();
        assert_eq!((c.covered, c.records), (90, 200));
        assert!(!c.holds());
        assert!(coverage_in(csv, OnlineKind::Mhe).unwrap().holds());
        assert!(coverage_in(csv, OnlineKind::Ukf).is_none());
    }

    #[test]
    fn the_committed_table_has_every_recursive_estimator() {
        for kind in OnlineKind::ALL {
            let c = measured_coverage(kind).unwrap();
            assert!(c.records >= 400, "{}: {} records", kind.name(), c.records);
        }
    }
}
