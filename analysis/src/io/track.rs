//! Recorded tracks: the log of a drifter's GNSS receiver, IMU and rudder servos, read from CSV
//! or Parquet and turned into the core's sampled record ([`drifter::identify::Record`]) in the flow's
//! frame; and the same format written from a simulation.
//!
//! # Columns
//!
//! | column | unit | required | meaning |
//! |---|---|---|---|
//! | `t_s` | s | yes | time, strictly increasing; irregular spacing and gaps allowed |
//! | `x_m`, `y_m` | m | one of the two position forms | position in the flow's frame (`y` downstream, `x` across) |
//! | `lat_deg`, `lon_deg` | degrees | one of the two position forms | WGS84 fix; converted to east/north metres about the first fix and rotated by the river bearing |
//! | `vx_m_s`, `vy_m_s` | m/s | no | velocity in the flow's frame (with lat/lon: `v_east_m_s`, `v_north_m_s`) |
//! | `heading_rad` or `heading_deg` | rad or degrees | no | heading in the convention of [`HeadingConvention`] |
//! | `turn_rate_rad_s` | rad/s | no | turn rate in the same convention |
//! | `phi1_rad`, `phi2_rad` | rad | yes | the two rudder angles, body frame (eq (8)) |
//!
//! The heading is unwrapped: a step of more than π between rows is taken as a wrap and 2π is
//! added or subtracted, so the record is continuous. A gap between rows longer than
//! [`TrackOptions::max_gap_s`] is refused (it is reported, never interpolated).

use std::f64::consts::PI;
use std::path::Path;

use geographiclib_rs::{DirectGeodesic, Geodesic, InverseGeodesic};
use polars::prelude::*;

use crate::error::{Error, Result};

/// How the log's heading is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum HeadingConvention {
    /// The model's angle: from the flow frame's first axis (across the river), counter-clockwise,
    /// turn rate counter-clockwise positive.
    Model,
    /// A compass bearing: clockwise from north, turn rate clockwise positive (as most IMUs).
    Compass,
}

/// Choices for reading a track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackOptions {
    /// Compass bearing of the flow frame's `+y` axis (downstream), degrees; with lat/lon fixes
    /// and with compass headings.
    pub river_bearing_deg: f64,
    /// Heading convention of the log.
    pub heading: HeadingConvention,
    /// Longest gap between rows accepted, s.
    pub max_gap_s: f64,
    /// Read the track's known columns and ignore the others (otherwise unknown columns are
    /// refused, so that a misnamed one is not dropped without a word).
    pub ignore_columns: bool,
}

/// A track in the flow's frame, times from the first row (which is `t = 0`).
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Times since the first row, s.
    pub t: Vec<f64>,
    /// Time of the first row in the file, s.
    pub t_first: f64,
    /// Position, m.
    pub position: Vec<[f64; 2]>,
    /// Velocity, m/s, if logged.
    pub velocity: Option<Vec<[f64; 2]>>,
    /// Heading (model convention, unwrapped), rad, if logged.
    pub heading: Option<Vec<f64>>,
    /// Turn rate (model convention), rad/s, if logged.
    pub turn_rate: Option<Vec<f64>>,
    /// Rudder angles, rad.
    pub rudders: [Vec<f64>; 2],
    /// The file gave lat/lon fixes: positions are relative to the first fix (or to an origin
    /// given with [`relocate`]).
    pub lat_lon: bool,
    /// The fixes as read, degrees (lat/lon tracks only).
    pub fixes: Option<Vec<[f64; 2]>>,
}

/// Re-expresses the positions of a lat/lon track about the geographic point `(lat0, lon0)`
/// (the flow frame's origin) instead of its first fix.
pub fn relocate(track: &mut Track, lat0: f64, lon0: f64, bearing_rad: f64) -> Result<()> {
    let Some(fixes) = &track.fixes else {
        return Err(Error::invalid("--origin applies to tracks with lat_deg/lon_deg fixes only"));
    };
    if !(-90.0..=90.0).contains(&lat0) || !lon0.is_finite() {
        return Err(Error::invalid(format!(
            "--origin: ({lat0}, {lon0}) is not a latitude and longitude"
        )));
    }
    track.position = local_positions(fixes, lat0, lon0, bearing_rad);
    Ok(())
}

/// Fixes as flow-frame metres about `(lat0, lon0)`: the geodesic distance and azimuth from the
/// origin give east/north (an azimuthal equidistant projection, exact in distance and bearing
/// from the origin), then the river's rotation.
fn local_positions(fixes: &[[f64; 2]], lat0: f64, lon0: f64, bearing_rad: f64) -> Vec<[f64; 2]> {
    let g = Geodesic::wgs84();
    fixes
        .iter()
        .map(|&[lat, lon]| {
            let (s12, azi1, _azi2, _a12): (f64, f64, f64, f64) = g.inverse(lat0, lon0, lat, lon);
            let az = azi1.to_radians();
            to_flow_frame([s12 * az.sin(), s12 * az.cos()], bearing_rad)
        })
        .collect()
}

fn bad(path: &Path, message: String) -> Error {
    Error::data(path, message)
}

/// The frame of a CSV or Parquet file, by extension.
fn read_frame(path: &Path) -> Result<DataFrame> {
    if path.is_dir() {
        return Err(bad(path, "it is a folder; give the track file (.csv or .parquet)".into()));
    }
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    // The table library pads a short row with empty cells; name it instead.
    if let Some(ragged) = (ext == "csv").then(|| ragged_row(path)).flatten() {
        return Err(bad(path, ragged));
    }
    let frame = match ext {
        "parquet" => {
            let f = std::fs::File::open(path)
                .map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
            ParquetReader::new(f).finish().map_err(|e| bad(path, e.to_string()))?
        }
        "csv" => CsvReadOptions::default()
            .with_has_header(true)
            // Every column as text, so that a bad cell can be named by row and column.
            .with_infer_schema_length(Some(0))
            .map_parse_options(|p| p.with_comment_prefix(Some("#")))
            .try_into_reader_with_file_path(Some(path.to_path_buf()))
            .and_then(|r| r.finish())
            .map_err(|e| bad(path, e.to_string()))?,
        other => {
            return Err(bad(path, format!("unknown track format `.{other}`; use .csv or .parquet")))
        }
    };
    if frame.width() == 1 {
        let header = frame.get_column_names()[0].to_string();
        for (delimiter, name) in [(';', "semicolons"), ('\t', "tabs"), ('|', "bars")] {
            if header.contains(delimiter) {
                return Err(bad(
                    path,
                    format!(
                        "the header `{}` is separated by {name}; a track is comma-separated (or Parquet)",
                        header.replace('\t', "\\t")
                    ),
                ));
            }
        }
    }
    if frame.height() == 0 {
        return Err(bad(path, "the track has no rows".into()));
    }
    Ok(frame)
}

/// The first data row of a CSV file whose number of fields differs from the header's, in words
/// (`None` if every row has the header's count, or the file cannot be read as text). Comment
/// lines (`#`) and blank lines are skipped; rows are counted from 1, the first data row.
fn ragged_row(path: &Path) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut lines = text.lines().filter(|l| !l.starts_with('#') && !l.trim().is_empty());
    let fields = |l: &str| l.split(',').count();
    let header = fields(lines.next()?);
    lines.enumerate().find(|(_, l)| fields(l) != header).map(|(k, l)| {
        format!(
            "row {} has {} fields where the header has {header} (a ragged line; quoted commas are not supported)",
            k + 1,
            fields(l)
        )
    })
}

/// Every column a track may have.
pub const TRACK_COLUMNS: [&str; 14] = [
    "t_s",
    "x_m",
    "y_m",
    "lat_deg",
    "lon_deg",
    "vx_m_s",
    "vy_m_s",
    "v_east_m_s",
    "v_north_m_s",
    "heading_rad",
    "heading_deg",
    "turn_rate_rad_s",
    "phi1_rad",
    "phi2_rad",
];

/// The fastest a drifter's fix may move between rows, m/s: no river current is this fast.
pub const MAX_SPEED_M_S: f64 = 10.0;
/// A jump between fixes is allowed this much beyond [`MAX_SPEED_M_S`], m (the error of a
/// consumer GNSS receiver, with room to spare).
pub const FIX_JUMP_ALLOWANCE_M: f64 = 1.0;

/// A number column: every cell must be a finite number. Rows are counted from 1 (the first
/// data row).
fn numbers(path: &Path, frame: &DataFrame, name: &str) -> Result<Option<Vec<f64>>> {
    let Ok(col) = frame.column(name) else { return Ok(None) };
    let text = col.cast(&DataType::String).map_err(|e| {
        bad(path, format!("column `{name}` is of type {}, not numbers ({e})", col.dtype()))
    })?;
    let text = text.str().map_err(|e| bad(path, e.to_string()))?;
    let mut out = Vec::with_capacity(text.len());
    for (k, cell) in text.iter().enumerate() {
        let v = cell.and_then(|s| s.trim().parse::<f64>().ok());
        match v {
            Some(v) if v.is_finite() => out.push(v),
            _ => {
                return Err(bad(
                    path,
                    format!(
                        "row {}, column `{name}`: `{}` is not a finite number",
                        k + 1,
                        cell.unwrap_or("")
                    ),
                ))
            }
        }
    }
    Ok(Some(out))
}

fn required(path: &Path, frame: &DataFrame, name: &str) -> Result<Vec<f64>> {
    numbers(path, frame, name)?
        .ok_or_else(|| bad(path, format!("missing required column `{name}`")))
}

fn pair(path: &Path, frame: &DataFrame, a: &str, b: &str) -> Result<Option<Vec<[f64; 2]>>> {
    match (numbers(path, frame, a)?, numbers(path, frame, b)?) {
        (Some(x), Some(y)) => Ok(Some(x.into_iter().zip(y).map(|(x, y)| [x, y]).collect())),
        (None, None) => Ok(None),
        (Some(_), None) => Err(bad(path, format!("column `{a}` needs column `{b}`"))),
        (None, Some(_)) => Err(bad(path, format!("column `{b}` needs column `{a}`"))),
    }
}

/// East/north metres about `(lat0, lon0)` to the flow frame, for a river whose downstream
/// direction has compass bearing `b` (rad): `x = e cos b − n sin b`, `y = e sin b + n cos b`.
fn to_flow_frame(en: [f64; 2], b: f64) -> [f64; 2] {
    let (s, c) = b.sin_cos();
    [en[0] * c - en[1] * s, en[0] * s + en[1] * c]
}

/// The inverse of [`to_flow_frame`].
fn from_flow_frame(xy: [f64; 2], b: f64) -> [f64; 2] {
    let (s, c) = b.sin_cos();
    [xy[0] * c + xy[1] * s, -xy[0] * s + xy[1] * c]
}

/// Reads a rudder schedule (CSV or Parquet with `t_s`, `phi1_rad`, `phi2_rad`, as `drifter
/// design --csv` writes it) as a tabulated input, and checks it against `limits` (rad). Errors
/// name the row and column.
pub fn read_schedule(path: &Path, limits: [f64; 2]) -> Result<drifter::input::Table> {
    let frame = read_frame(path)?;
    let t = required(path, &frame, "t_s")?;
    if let Some(k) = t.windows(2).position(|w| w[1] <= w[0]) {
        return Err(bad(
            path,
            format!(
                "row {}, column `t_s`: {} s does not come after {} s (times must increase strictly)",
                k + 2,
                t[k + 1],
                t[k]
            ),
        ));
    }
    let mut angles = Vec::new();
    for name in ["phi1_rad", "phi2_rad"] {
        let a = required(path, &frame, name)?;
        if let Some(k) = a.iter().position(|x| !(limits[0]..=limits[1]).contains(x)) {
            return Err(bad(
                path,
                format!(
                    "row {}, column `{name}`: {} rad lies outside the scenario's rudder_limits_rad = [{}, {}] rad",
                    k + 1,
                    a[k],
                    limits[0],
                    limits[1]
                ),
            ));
        }
        angles.push(a);
    }
    Ok(drifter::input::Table { t_s: t, angles_rad: angles })
}

/// Reads and checks a track.
pub fn read_track(path: &Path, options: &TrackOptions) -> Result<Track> {
    let frame = read_frame(path)?;
    let unknown: Vec<String> = frame
        .get_column_names()
        .iter()
        .map(|c| c.to_string())
        .filter(|c| !TRACK_COLUMNS.contains(&c.as_str()))
        .collect();
    if !unknown.is_empty() && !options.ignore_columns {
        return Err(bad(
            path,
            format!(
                "unknown column{} {}; a track's columns are {} (--ignore-columns reads the track without them)",
                if unknown.len() == 1 { "" } else { "s" },
                unknown.iter().map(|c| format!("`{c}`")).collect::<Vec<_>>().join(", "),
                TRACK_COLUMNS.join(", ")
            ),
        ));
    }
    let t_raw = required(path, &frame, "t_s")?;
    if let Some(k) = t_raw.windows(2).position(|w| w[1] <= w[0]) {
        return Err(bad(
            path,
            format!(
                "row {}, column `t_s`: {} s does not come after {} s (times must increase strictly; sort the log and drop duplicate rows)",
                k + 2,
                t_raw[k + 1],
                t_raw[k]
            ),
        ));
    }
    if let Some(k) = t_raw.windows(2).position(|w| w[1] - w[0] > options.max_gap_s) {
        return Err(bad(
            path,
            format!(
                "rows {}–{}: a gap of {:.3} s from t = {} s, longer than the {} s allowed (--max-gap-s); gaps are not interpolated",
                k + 1,
                k + 2,
                t_raw[k + 1] - t_raw[k],
                t_raw[k],
                options.max_gap_s
            ),
        ));
    }
    let bearing = options.river_bearing_deg.to_radians();
    if !bearing.is_finite() {
        return Err(bad(
            path,
            format!(
                "--river-bearing-deg must be a finite number of degrees, got {}",
                options.river_bearing_deg
            ),
        ));
    }
    let metres = pair(path, &frame, "x_m", "y_m")?;
    let mut fixes: Option<Vec<[f64; 2]>> = None;
    let read_fixes = pair(path, &frame, "lat_deg", "lon_deg")?;
    let (position, velocity) = match (metres, read_fixes) {
        (Some(p), None) => {
            if frame.column("v_east_m_s").is_ok() || frame.column("v_north_m_s").is_ok() {
                return Err(bad(path, "v_east_m_s/v_north_m_s go with lat_deg/lon_deg fixes; beside x_m/y_m give the velocity as vx_m_s/vy_m_s".into()));
            }
            (p, pair(path, &frame, "vx_m_s", "vy_m_s")?)
        }
        (None, Some(f)) => {
            if let Some(k) = f.iter().position(|[lat, _]| !(-90.0..=90.0).contains(lat)) {
                return Err(bad(
                    path,
                    format!("row {}, column `lat_deg`: {} is not a latitude", k + 1, f[k][0]),
                ));
            }
            if frame.column("vx_m_s").is_ok() || frame.column("vy_m_s").is_ok() {
                return Err(bad(path, "vx_m_s/vy_m_s go with x_m/y_m positions; beside lat_deg/lon_deg give the velocity as v_east_m_s/v_north_m_s".into()));
            }
            let p = local_positions(&f, f[0][0], f[0][1], bearing);
            let v = pair(path, &frame, "v_east_m_s", "v_north_m_s")?
                .map(|v| v.into_iter().map(|en| to_flow_frame(en, bearing)).collect());
            fixes = Some(f);
            (p, v)
        }
        (Some(_), Some(_)) => {
            return Err(bad(
                path,
                "give the position as x_m/y_m or as lat_deg/lon_deg, not both".into(),
            ))
        }
        (None, None) => {
            return Err(bad(
                path,
                "missing required position columns: `x_m` and `y_m`, or `lat_deg` and `lon_deg`"
                    .into(),
            ))
        }
    };
    let heading_raw =
        match (numbers(path, &frame, "heading_rad")?, numbers(path, &frame, "heading_deg")?) {
            (Some(h), None) => Some(h),
            (None, Some(h)) => Some(h.into_iter().map(f64::to_radians).collect()),
            (None, None) => None,
            (Some(_), Some(_)) => {
                return Err(bad(
                    path,
                    "give the heading as heading_rad or heading_deg, not both".into(),
                ))
            }
        };
    let heading = heading_raw.map(|h| {
        let model: Vec<f64> = match options.heading {
            HeadingConvention::Model => h,
            // θ = π/2 − h + b: a compass bearing h of the body axis, in the flow frame.
            HeadingConvention::Compass => h.into_iter().map(|h| PI / 2.0 - h + bearing).collect(),
        };
        unwrap(&model)
    });
    let turn_rate = numbers(path, &frame, "turn_rate_rad_s")?.map(|r| match options.heading {
        HeadingConvention::Model => r,
        HeadingConvention::Compass => r.into_iter().map(|r| -r).collect(),
    });
    let rudders = [required(path, &frame, "phi1_rad")?, required(path, &frame, "phi2_rad")?];
    let t_first = t_raw[0];
    for k in 1..position.len() {
        let (a, b) = (position[k - 1], position[k]);
        let jump = (b[0] - a[0]).hypot(b[1] - a[1]);
        let dt = t_raw[k] - t_raw[k - 1];
        if jump > MAX_SPEED_M_S * dt + FIX_JUMP_ALLOWANCE_M {
            return Err(bad(
                path,
                format!(
                    "row {}, column `{}`: the fix is {jump:.1} m from the row before, {:.3} s earlier ({:.1} m/s; a drifter moves with the water, at most {MAX_SPEED_M_S} m/s, with {FIX_JUMP_ALLOWANCE_M} m of GNSS error allowed); remove or correct the fix",
                    k + 1,
                    if fixes.is_some() { "lat_deg" } else { "x_m" },
                    dt,
                    jump / dt
                ),
            ));
        }
    }
    Ok(Track {
        t: t_raw.iter().map(|t| t - t_first).collect(),
        t_first,
        position,
        velocity,
        heading,
        turn_rate,
        rudders,
        lat_lon: fixes.is_some(),
        fixes,
    })
}

/// Unwraps an angle series: steps of more than π are taken as wraps.
pub fn unwrap(h: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(h.len());
    let mut offset: f64 = 0.0;
    for (k, &v) in h.iter().enumerate() {
        if k > 0 {
            let step = v + offset - out[k - 1];
            if step > PI {
                offset -= 2.0 * PI * ((step + PI) / (2.0 * PI)).floor();
            } else if step < -PI {
                offset += 2.0 * PI * ((-step + PI) / (2.0 * PI)).floor();
            }
        }
        out.push(v + offset);
    }
    out
}

/// Where a written track's position goes: flow-frame metres, or lat/lon about an origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PositionForm {
    /// `x_m`, `y_m` (and `vx_m_s`, `vy_m_s`).
    Metres,
    /// `lat_deg`, `lon_deg` with the flow frame's origin at this point (and `v_east_m_s`,
    /// `v_north_m_s`), with the river's downstream bearing, degrees.
    LatLon {
        /// Origin latitude, degrees.
        lat0: f64,
        /// Origin longitude, degrees.
        lon0: f64,
        /// Compass bearing of the flow's `+y` axis, degrees.
        river_bearing_deg: f64,
    },
}

/// The track as a frame in the documented format (model heading convention, `heading_rad`).
pub fn track_frame(track: &Track, form: PositionForm) -> Result<DataFrame> {
    let mut cols = vec![Column::new(
        "t_s".into(),
        track.t.iter().map(|t| t + track.t_first).collect::<Vec<_>>(),
    )];
    match form {
        PositionForm::Metres => {
            cols.push(Column::new(
                "x_m".into(),
                track.position.iter().map(|p| p[0]).collect::<Vec<_>>(),
            ));
            cols.push(Column::new(
                "y_m".into(),
                track.position.iter().map(|p| p[1]).collect::<Vec<_>>(),
            ));
            if let Some(v) = &track.velocity {
                cols.push(Column::new("vx_m_s".into(), v.iter().map(|p| p[0]).collect::<Vec<_>>()));
                cols.push(Column::new("vy_m_s".into(), v.iter().map(|p| p[1]).collect::<Vec<_>>()));
            }
        }
        PositionForm::LatLon { lat0, lon0, river_bearing_deg } => {
            let g = Geodesic::wgs84();
            let b = river_bearing_deg.to_radians();
            let (mut lat, mut lon) = (Vec::new(), Vec::new());
            for p in &track.position {
                let en = from_flow_frame(*p, b);
                let s = en[0].hypot(en[1]);
                let az = en[0].atan2(en[1]).to_degrees();
                let (la, lo, _az2): (f64, f64, f64) = g.direct(lat0, lon0, az, s);
                lat.push(la);
                lon.push(lo);
            }
            cols.push(Column::new("lat_deg".into(), lat));
            cols.push(Column::new("lon_deg".into(), lon));
            if let Some(v) = &track.velocity {
                let en: Vec<[f64; 2]> = v.iter().map(|&v| from_flow_frame(v, b)).collect();
                cols.push(Column::new(
                    "v_east_m_s".into(),
                    en.iter().map(|p| p[0]).collect::<Vec<_>>(),
                ));
                cols.push(Column::new(
                    "v_north_m_s".into(),
                    en.iter().map(|p| p[1]).collect::<Vec<_>>(),
                ));
            }
        }
    }
    if let Some(h) = &track.heading {
        cols.push(Column::new("heading_rad".into(), h.clone()));
    }
    if let Some(r) = &track.turn_rate {
        cols.push(Column::new("turn_rate_rad_s".into(), r.clone()));
    }
    cols.push(Column::new("phi1_rad".into(), track.rudders[0].clone()));
    cols.push(Column::new("phi2_rad".into(), track.rudders[1].clone()));
    Ok(DataFrame::new_infer_height(cols)?)
}

/// Writes `frame` as CSV or Parquet by the extension of `path` (atomically).
pub fn write_track(path: &Path, frame: &mut DataFrame) -> Result<()> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let mut bytes = Vec::new();
    match ext {
        "csv" => CsvWriter::new(&mut bytes).include_header(true).finish(frame)?,
        "parquet" => {
            ParquetWriter::new(&mut bytes).finish(frame)?;
        }
        other => {
            return Err(Error::invalid(format!(
                "--out: unknown track format `.{other}`; use .csv or .parquet"
            )))
        }
    }
    super::tables::write(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwrapping_removes_jumps_of_two_pi() {
        let h = [3.0, -3.1, -2.9, 3.1, 0.0];
        let u = unwrap(&h);
        assert!((u[1] - (-3.1 + 2.0 * PI)).abs() < 1e-12);
        assert!((u[3] - 3.1).abs() < 1e-12, "{u:?}");
        for w in u.windows(2) {
            assert!((w[1] - w[0]).abs() <= PI, "{u:?}");
        }
    }

    #[test]
    fn flow_frame_rotation_is_inverted_exactly() {
        for b in [0.0, 0.3, -2.0, 4.0] {
            let xy = to_flow_frame(from_flow_frame([1.5, -0.25], b), b);
            assert!((xy[0] - 1.5).abs() < 1e-15 && (xy[1] + 0.25).abs() < 1e-15);
        }
        // A river flowing east (bearing 90°): downstream +y is east.
        let xy = to_flow_frame([1.0, 0.0], std::f64::consts::FRAC_PI_2);
        assert!(xy[0].abs() < 1e-15 && (xy[1] - 1.0).abs() < 1e-15);
    }
}
