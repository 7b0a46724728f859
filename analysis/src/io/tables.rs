//! Tables of sweeps and trajectories as polars data frames, written as CSV with provenance.

use std::fs;
use std::io::Write;
use std::path::Path;

use drifter::flow::Flow;
use drifter::scenario::Scenario;
use drifter::simulate::{Outcome, Trajectory};
use drifter::sweep::Sweep;
use polars::prelude::*;

use crate::error::{Error, Result};

/// Outcome labels used in the `outcome` column.
pub fn outcome_label(o: &Outcome) -> &'static str {
    match o {
        Outcome::Converged { .. } => "converged",
        Outcome::NotConverged { .. } => "not-converged",
        Outcome::Failed { .. } => "failed",
    }
}

/// One row per grid point: indices, `Θ0`, outcome, convergence time (converged points only),
/// error at the horizon (not-converged points only), failure reason (failed points only).
pub fn sweep_frame(sweep: &Sweep) -> PolarsResult<DataFrame> {
    let p = &sweep.points;
    let col_f = |name: &str, f: &dyn Fn(&drifter::sweep::SweepPoint) -> f64| {
        Column::new(name.into(), p.iter().map(f).collect::<Vec<f64>>())
    };
    let opt_f = |name: &str, f: &dyn Fn(&Outcome) -> Option<f64>| {
        Column::new(name.into(), p.iter().map(|x| f(&x.outcome)).collect::<Vec<Option<f64>>>())
    };
    DataFrame::new_infer_height(vec![
        Column::new("i".into(), p.iter().map(|x| x.i as u32).collect::<Vec<u32>>()),
        Column::new("j".into(), p.iter().map(|x| x.j as u32).collect::<Vec<u32>>()),
        col_f("beta1_0", &|x| x.theta0.x),
        col_f("beta2_0", &|x| x.theta0.y),
        Column::new(
            "outcome".into(),
            p.iter().map(|x| outcome_label(&x.outcome)).collect::<Vec<&str>>(),
        ),
        opt_f("convergence_time_s", &|o| o.time_s()),
        opt_f("final_error", &|o| match o {
            Outcome::NotConverged { final_error } => Some(*final_error),
            _ => None,
        }),
        Column::new(
            "failure".into(),
            p.iter()
                .map(|x| match &x.outcome {
                    Outcome::Failed { time_s, reason } => Some(format!("t = {time_s} s: {reason}")),
                    _ => None,
                })
                .collect::<Vec<Option<String>>>(),
        ),
    ])
}

/// One row per recorded sample: time, plant state, rudder angles, `y`, `Φ`, `Θ`, `ε`,
/// `‖Θ − Θ*‖`, and the water speed at the centre of mass.
pub fn trajectory_frame(traj: &Trajectory, flow: &dyn Flow) -> PolarsResult<DataFrame> {
    let s = &traj.samples;
    let col = |name: &str, f: &dyn Fn(&drifter::simulate::Sample) -> f64| {
        Column::new(name.into(), s.iter().map(f).collect::<Vec<f64>>())
    };
    let star = traj.theta_star;
    DataFrame::new_infer_height(vec![
        col("t_s", &|x| x.t),
        col("p1_m", &|x| x.plant.position.x),
        col("p2_m", &|x| x.plant.position.y),
        col("v1_m_s", &|x| x.plant.velocity.x),
        col("v2_m_s", &|x| x.plant.velocity.y),
        col("heading_rad", &|x| x.plant.heading),
        col("angular_velocity_rad_s", &|x| x.plant.angular_velocity),
        col("phi1_rad", &|x| x.rudder_angles[0]),
        col("phi2_rad", &|x| x.rudder_angles[1]),
        col("y1", &|x| x.y.x),
        col("y2", &|x| x.y.y),
        col("Phi11", &|x| x.phi[(0, 0)]),
        col("Phi12", &|x| x.phi[(0, 1)]),
        col("Phi21", &|x| x.phi[(1, 0)]),
        col("Phi22", &|x| x.phi[(1, 1)]),
        col("theta1", &|x| x.theta.x),
        col("theta2", &|x| x.theta.y),
        col("eps1", &|x| x.epsilon.x),
        col("eps2", &|x| x.epsilon.y),
        col("error_norm", &|x| (x.theta - star).norm()),
        col("flow_speed_m_s", &|x| flow.velocity(&x.plant.position).norm()),
    ])
}

/// Longitudinal flow speed across the river for two flows, at `n` lateral positions from
/// `−half_span_m` to `half_span_m` (relative to the centreline of the first flow).
pub fn flow_profile_frame(
    parabolic: &dyn Flow,
    uniform: &dyn Flow,
    half_span_m: f64,
    n: usize,
) -> PolarsResult<DataFrame> {
    let x: Vec<f64> =
        (0..n).map(|k| -half_span_m + 2.0 * half_span_m * k as f64 / (n - 1) as f64).collect();
    let speed = |f: &dyn Flow| -> Vec<f64> {
        x.iter().map(|&x| f.velocity(&drifter::plane::V2::new(x, 0.0)).y).collect()
    };
    DataFrame::new_infer_height(vec![
        Column::new("lateral_position_m".into(), x.clone()),
        Column::new("parabolic_speed_m_s".into(), speed(parabolic)),
        Column::new("uniform_speed_m_s".into(), speed(uniform)),
    ])
}

/// Provenance lines (without the leading `# `) for a table computed from `scenario`.
pub fn provenance(scenario: &Scenario, extra: &[(&str, String)]) -> Vec<String> {
    let mut lines = vec![
        format!("drifter-analysis {} (core {})", env!("CARGO_PKG_VERSION"), drifter::VERSION),
        format!("scenario: {}", scenario.name),
    ];
    lines.extend(extra.iter().map(|(k, v)| format!("{k}: {v}")));
    lines.push("scenario TOML follows".into());
    lines.extend(scenario.to_toml_string().lines().map(|l| format!("  {l}")));
    lines
}

/// CSV text: provenance as `# ` comment lines, then the frame with a header row.
pub fn csv_with_provenance(frame: &mut DataFrame, provenance: &[String]) -> PolarsResult<Vec<u8>> {
    let mut out = Vec::new();
    for line in provenance {
        writeln!(out, "# {line}").expect("writing to memory");
    }
    CsvWriter::new(&mut out).include_header(true).finish(frame)?;
    Ok(out)
}

/// Writes `bytes` to `path` atomically, or to standard output if `path` is `-`.
///
/// The bytes go to a temporary file named `.drifter-NAME.XXXXXX.tmp` in the target folder
/// (`tempfile`), which is renamed over the target only once complete; on any error the
/// temporary file is removed, so the target is either absent, the previous complete file, or
/// the new one.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if path.as_os_str() == "-" {
        return std::io::stdout().write_all(bytes);
    }
    refuse_special(path)?;
    let dir = match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(d) => {
            fs::create_dir_all(d)?;
            d
        }
        None => Path::new("."),
    };
    remove_stale_temporaries(dir);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let mut tmp = temporary_beside(dir, &name)?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// A temporary file in `dir` named after the output `name`, created with mode 0666 less the
/// umask (as a plain file would be; `tempfile`'s default is 0600).
pub fn temporary_beside(dir: &Path, name: &str) -> std::io::Result<tempfile::NamedTempFile> {
    use std::os::unix::fs::PermissionsExt;
    tempfile::Builder::new()
        .prefix(&format!(".drifter-{name}.{}.{}.", host(), std::process::id()))
        .suffix(".tmp")
        .permissions(fs::Permissions::from_mode(0o666))
        .tempfile_in(dir)
}

/// Draws a figure with `draw` into a temporary file beside `path` and renames it over `path`
/// when complete, so that a kill or a full disk leaves any earlier figure whole.
pub fn draw_atomically(path: &Path, draw: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let err = |source| Error::Write { path: path.to_path_buf(), source };
    if path.as_os_str() == "-" {
        // Standard output, as for tables: drawn into a scratch file, then copied out whole.
        let scratch = tempfile::Builder::new().suffix(".svg").tempfile().map_err(err)?;
        draw(scratch.path())?;
        let bytes = fs::read(scratch.path()).map_err(err)?;
        check_whole_svg(&bytes).map_err(err)?;
        return std::io::stdout().write_all(&bytes).map_err(err);
    }
    refuse_special(path).map_err(err)?;
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    fs::create_dir_all(dir).map_err(err)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = temporary_beside(dir, &name).map_err(err)?;
    draw(tmp.path())?;
    let bytes = fs::read(tmp.path()).map_err(err)?;
    check_whole_svg(&bytes).map_err(err)?;
    tmp.as_file().sync_all().map_err(err)?;
    tmp.persist(path).map_err(|e| err(e.error))?;
    Ok(())
}

/// Refuses to write over a folder, a device, a socket or a pipe: renaming a file over it would
/// replace the node (every write goes through here, whatever a command checked before).
fn refuse_special(path: &Path) -> std::io::Result<()> {
    match fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(std::io::Error::other("it is a folder")),
        Ok(m) if !m.is_file() => Err(std::io::Error::other(
            "it is a device, socket or pipe, which an atomic write would replace by a file",
        )),
        _ => Ok(()),
    }
}

/// Refuses a drawn figure that does not end with its closing tag. `plotters` writes an SVG through
/// a `BufWriter` it drops without flushing, so a write that fails in the last buffer (a full disk
/// with a figure under 8 KiB) is lost without an error; the closing tag is the last thing written.
fn check_whole_svg(bytes: &[u8]) -> std::io::Result<()> {
    let tail = &bytes[bytes.len().saturating_sub(16)..];
    if tail.windows(6).any(|w| w == b"</svg>") {
        Ok(())
    } else {
        Err(std::io::Error::other(format!(
            "the figure was not written whole ({} bytes, no closing </svg>; is the disk full?)",
            bytes.len()
        )))
    }
}

/// Temporary files of this tool's pattern older than this are left-overs of a killed run
/// whatever machine wrote them: a write takes milliseconds (every table is complete in memory
/// before it is written), so no live run keeps one this long.
pub const STALE_TEMPORARY: std::time::Duration = std::time::Duration::from_secs(600);

/// This machine's host name (for the temporary files' names), or `host`.
fn host() -> String {
    fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().replace(['.', '/'], "_"))
        .ok()
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "host".into())
}

/// Removes the temporary files of killed runs from `dir`: `.drifter-NAME.HOST.PID.*.tmp` files
/// written on this host by a process that no longer runs, and any of the pattern last modified
/// more than [`STALE_TEMPORARY`] ago (a run on another machine sharing the folder). Live runs'
/// files, here or elsewhere, are left alone.
pub fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = fs::read_dir(dir) else { return };
    let here = host();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !(name.starts_with(".drifter-") && name.ends_with(".tmp")) {
            continue;
        }
        let old = e
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age > STALE_TEMPORARY);
        // NAME may hold dots; HOST and PID are the two fields before the random part.
        let parts: Vec<&str> = name.trim_end_matches(".tmp").rsplitn(4, '.').collect();
        let dead_here = match parts.as_slice() {
            [_, pid, h, _] => {
                *h == here
                    && pid.parse::<u32>().is_ok_and(|p| {
                        p != std::process::id() && !Path::new(&format!("/proc/{p}")).exists()
                    })
            }
            _ => false,
        };
        if old || dead_here {
            let _ = fs::remove_file(e.path());
        }
    }
}

/// Checks, before any work, that `path` names a CSV table (`.csv`, or `-` for standard output):
/// the tables the CLI writes are CSV with provenance comments, and a table written under another
/// format's name would not be read back as that format.
pub fn check_table_name(path: &Path, flag: &str) -> Result<()> {
    let ext = path.extension().and_then(|e| e.to_str());
    if path.as_os_str() == "-" || ext.is_some_and(|e| e.eq_ignore_ascii_case("csv")) {
        return Ok(());
    }
    Err(Error::invalid(format!(
        "{flag} {}: tables are written as CSV; name the file .csv (or `-` for standard output)",
        path.display()
    )))
}

/// Checks, before any work, that `path` can be written: its folder exists or can be made, and a
/// temporary file can be created in it (and is removed again). `-` (standard output) passes.
pub fn check_writable(path: &Path) -> Result<()> {
    if path.as_os_str() == "-" {
        return Ok(());
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let err = |source| Error::Write { path: path.to_path_buf(), source };
    fs::create_dir_all(dir).map_err(err)?;
    tempfile::Builder::new()
        .prefix(".drifter-check.")
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(err)?;
    // An atomic write replaces the node by a regular file: a device or socket would be lost.
    refuse_special(path).map_err(err)
}

/// A content checksum (FNV-1a 64 of the bytes), as 16 hex digits.
pub fn checksum(bytes: &[u8]) -> String {
    use std::hash::Hasher;
    let mut h = fnv::FnvHasher::default();
    h.write(bytes);
    format!("{:016x}", h.finish())
}

/// [`write_atomically`], naming the file in the error.
pub fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomically(path, bytes)
        .map_err(|source| Error::Write { path: path.to_path_buf(), source })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A figure whose drawing stopped short (as a lost final buffer leaves it) is not renamed
    /// over the earlier figure, and its temporary file is removed.
    #[test]
    fn a_figure_cut_short_leaves_the_earlier_one() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("f.svg");
        draw_atomically(&out, |p| {
            fs::write(p, "<svg>\n</svg>\n").unwrap();
            Ok(())
        })
        .unwrap();
        let earlier = fs::read(&out).unwrap();
        let cut = draw_atomically(&out, |p| {
            fs::write(p, "<svg>\n<line/>").unwrap();
            Ok(())
        });
        assert!(cut.unwrap_err().to_string().contains("not written whole"));
        assert_eq!(fs::read(&out).unwrap(), earlier);
        let left = fs::read_dir(dir.path()).unwrap().count();
        assert_eq!(left, 1, "the temporary file was removed");
    }
}
