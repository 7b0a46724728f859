//! What an axis of a study varies: a typed [`Field`], applied to a member's scenario by code.
//!
//! A field is either a plain scenario key, given as a dotted path and set in the scenario's
//! TOML (checked when the study is planned), or one of the concepts that are not plain keys: the
//! grid size, a label column, the rudder pair ([`RudderPair`]), the reference direction of the
//! rudder angles ([`AngleReference`]), the finite-time post-processor's gate and the noise seed's
//! stream ([`Field::NoiseStream`]).

use std::f64::consts::{FRAC_PI_2, PI};

use drifter::input::InputConfig;
use drifter::model::Rudder;
use drifter::plane::V2;
use drifter::scenario::Scenario;

use crate::error::{Error, Result};

/// Largest grid a member may ask for (1001² points is already 10⁶ grid points).
pub const MAX_GRID: usize = 1001;

/// One thing an axis sets.
#[derive(Debug, Clone, PartialEq)]
pub enum Field {
    /// Points per axis of the member's grid (`grid`).
    Grid,
    /// A named column only; sets nothing (`label.NAME`).
    Label(String),
    /// A plain scenario key by dotted path, array entries by index (`rudders.1.area_m2`).
    Path(String),
    /// One parameter of the rudder pair (`geometry.spacing_m|angle_deg|centre_body_m`).
    RudderPair(PairField),
    /// The finite-time post-processor's gate `η` (`post.finite_time_gate`; 0: off).
    PostProcessorGate,
    /// How the input's angles are read (`input.angle_reference`, see [`AngleReference`]).
    AngleReference,
    /// The measurement noise's seed drawn from the study's own stream for the member's base
    /// (`measurement.seed_stream`, an index `k ≥ 0`): `crate::seeds::Stream::new(study)
    /// .case(base).seed(k)`. An axis that sets the measurement crosses every base, so a seed in
    /// its value would give every case the same draw; this gives each case its own.
    NoiseStream,
}

/// The parameters of a [`RudderPair`] an axis can set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PairField {
    /// `spacing_m`.
    Spacing,
    /// `angle_deg`.
    Angle,
    /// `centre_body_m`.
    Centre,
    /// `centre_body_m.0`, the midpoint's first body coordinate.
    CentreX,
    /// `centre_body_m.1`, the midpoint's second body coordinate.
    CentreY,
}

impl Field {
    /// The field named by `text` as written in a study file.
    pub fn parse(text: &str) -> Result<Field> {
        Ok(match text {
            "grid" => Field::Grid,
            "post.finite_time_gate" => Field::PostProcessorGate,
            "geometry.spacing_m" => Field::RudderPair(PairField::Spacing),
            "geometry.angle_deg" => Field::RudderPair(PairField::Angle),
            "geometry.centre_body_m" => Field::RudderPair(PairField::Centre),
            "geometry.centre_body_m.0" => Field::RudderPair(PairField::CentreX),
            "geometry.centre_body_m.1" => Field::RudderPair(PairField::CentreY),
            "input.angle_reference" => Field::AngleReference,
            "measurement.seed_stream" => Field::NoiseStream,
            t if t.starts_with("geometry.") => {
                return Err(Error::invalid(format!(
                    "unknown field `{t}`; geometry fields are geometry.spacing_m, geometry.angle_deg, geometry.centre_body_m (or its entry .0 or .1)"
                )))
            }
            t if t.starts_with("label.") && t.len() > "label.".len() => {
                Field::Label(t["label.".len()..].to_string())
            }
            "" => return Err(Error::invalid("empty field path")),
            t => Field::Path(t.to_string()),
        })
    }

    /// A plain scenario key.
    pub fn path(path: &str) -> Field {
        Field::Path(path.to_string())
    }

    /// The field as written in a study file.
    pub fn text(&self) -> String {
        match self {
            Field::Grid => "grid".into(),
            Field::Label(n) => format!("label.{n}"),
            Field::Path(p) => p.clone(),
            Field::RudderPair(PairField::Spacing) => "geometry.spacing_m".into(),
            Field::RudderPair(PairField::Angle) => "geometry.angle_deg".into(),
            Field::RudderPair(PairField::Centre) => "geometry.centre_body_m".into(),
            Field::RudderPair(PairField::CentreX) => "geometry.centre_body_m.0".into(),
            Field::RudderPair(PairField::CentreY) => "geometry.centre_body_m.1".into(),
            Field::PostProcessorGate => "post.finite_time_gate".into(),
            Field::AngleReference => "input.angle_reference".into(),
            Field::NoiseStream => "measurement.seed_stream".into(),
        }
    }
}

/// A number from a TOML value (integer or float).
pub fn number(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// Placement of the two rudder centres: a pair `spacing_m` apart, symmetric about
/// `centre_body_m`, along the body-frame direction `angle_deg` (0° = across the body along the
/// first body axis, 90° = fore and aft). Rudder 1 sits at `centre − (d/2) u`, rudder 2 at
/// `centre + (d/2) u`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RudderPair {
    /// Distance between the rudder centres, m.
    pub spacing_m: f64,
    /// Direction of the pair in the body frame, degrees.
    pub angle_deg: f64,
    /// Midpoint of the pair in the body frame, m.
    pub centre_body_m: [f64; 2],
}

impl RudderPair {
    /// The pair of `s`'s two rudders.
    pub fn of(s: &Scenario) -> RudderPair {
        let (a, b) = (s.rudders[0].centre(), s.rudders[1].centre());
        let d = b - a;
        let mid = (a + b) / 2.0;
        RudderPair {
            spacing_m: d.norm(),
            angle_deg: d.y.atan2(d.x).to_degrees().rem_euclid(360.0),
            centre_body_m: [mid.x, mid.y],
        }
    }

    /// `s` with its rudder centres moved to this pair (areas unchanged).
    pub fn apply(&self, s: &Scenario) -> Scenario {
        let mut s = s.clone();
        let u = V2::new(self.angle_deg.to_radians().cos(), self.angle_deg.to_radians().sin());
        let c = V2::new(self.centre_body_m[0], self.centre_body_m[1]);
        let (r1, r2) = (c - u * (self.spacing_m / 2.0), c + u * (self.spacing_m / 2.0));
        s.rudders = vec![
            Rudder { area_m2: s.rudders[0].area_m2, centre_body_m: [r1.x, r1.y] },
            Rudder { area_m2: s.rudders[1].area_m2, centre_body_m: [r2.x, r2.y] },
        ];
        s
    }

    /// Sets one parameter from a study value.
    pub fn set(&mut self, which: PairField, x: &toml::Value) -> Result<()> {
        let f = Field::RudderPair(which).text();
        let bad = || Error::invalid(format!("field `{f}`: expected a number, got {x}"));
        match which {
            PairField::Spacing => self.spacing_m = number(x).ok_or_else(bad)?,
            PairField::Angle => self.angle_deg = number(x).ok_or_else(bad)?,
            PairField::CentreX => self.centre_body_m[0] = number(x).ok_or_else(bad)?,
            PairField::CentreY => self.centre_body_m[1] = number(x).ok_or_else(bad)?,
            PairField::Centre => {
                let v: Option<Vec<f64>> =
                    x.as_array().map(|a| a.iter().filter_map(number).collect());
                match v.as_deref() {
                    Some([a, b]) if x.as_array().is_some_and(|a| a.len() == 2) => {
                        self.centre_body_m = [*a, *b]
                    }
                    _ => {
                        return Err(Error::invalid(format!(
                            "field `{f}`: expected [x, y] in metres, got {x}"
                        )))
                    }
                }
            }
        }
        Ok(())
    }
}

/// The direction from which, and the sense in which, the input's rudder angles are measured.
///
/// The model measures `φ_i` counter-clockwise from the first body axis (the reading of eqs (26)
/// and (28) in the `paper` preset). Fig 1 of the paper is the only statement of the reference;
/// the other readings measure from the second body axis, clockwise, or both. In the model's
/// terms they are `φ' = φ + π/2`, `φ' = π − φ` and `φ' = π/2 − φ` (a rudder's plane at `φ` and at
/// `φ + π` is one plane, so a reflection is taken modulo `π`). A member read another way has
/// its rudder limits widened to `[−π, 2π]`, since the read angles may leave `[0, π]`; the
/// default limits restrict nothing physical, so nothing else changes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AngleReference {
    /// Counter-clockwise from the first body axis (`first-axis`, the preset's).
    FirstAxis,
    /// Counter-clockwise from the second body axis (`second-axis`).
    SecondAxis,
    /// Clockwise from the first body axis (`first-axis-clockwise`).
    FirstAxisClockwise,
    /// Clockwise from the second body axis (`second-axis-clockwise`).
    SecondAxisClockwise,
}

impl AngleReference {
    /// Every reading, the preset's first.
    pub const ALL: [AngleReference; 4] = [
        AngleReference::FirstAxis,
        AngleReference::SecondAxis,
        AngleReference::FirstAxisClockwise,
        AngleReference::SecondAxisClockwise,
    ];

    /// The name used in study files.
    pub fn name(self) -> &'static str {
        match self {
            AngleReference::FirstAxis => "first-axis",
            AngleReference::SecondAxis => "second-axis",
            AngleReference::FirstAxisClockwise => "first-axis-clockwise",
            AngleReference::SecondAxisClockwise => "second-axis-clockwise",
        }
    }

    /// The reading named by a study value.
    pub fn parse(x: &toml::Value) -> Result<AngleReference> {
        let names: Vec<&str> = AngleReference::ALL.iter().map(|r| r.name()).collect();
        x.as_str().and_then(|t| AngleReference::ALL.into_iter().find(|r| r.name() == t)).ok_or_else(
            || {
                Error::invalid(format!(
                    "field `input.angle_reference`: expected one of {names:?}, got {x}"
                ))
            },
        )
    }

    /// `(sign, offset)` of `φ' = sign φ + offset`.
    fn map(self) -> (f64, f64) {
        match self {
            AngleReference::FirstAxis => (1.0, 0.0),
            AngleReference::SecondAxis => (1.0, FRAC_PI_2),
            AngleReference::FirstAxisClockwise => (-1.0, PI),
            AngleReference::SecondAxisClockwise => (-1.0, FRAC_PI_2),
        }
    }

    /// `s` with its input's angles read this way.
    pub fn apply(self, s: &Scenario) -> Scenario {
        if self == AngleReference::FirstAxis {
            return s.clone();
        }
        let (k, c) = self.map();
        let angle = |v: &mut Vec<f64>| v.iter_mut().for_each(|x| *x = k * *x + c);
        let scale = |v: &mut Vec<f64>| v.iter_mut().for_each(|x| *x *= k);
        let mut s = s.clone();
        match &mut s.input {
            InputConfig::Constant(i) => angle(&mut i.angles_rad),
            InputConfig::Sinusoidal(i) => {
                angle(&mut i.mean_rad);
                scale(&mut i.amplitude_rad);
            }
            InputConfig::Table(i) => i.angles_rad.iter_mut().for_each(angle),
            InputConfig::Piecewise(i) => i.angles_rad.iter_mut().for_each(angle),
            InputConfig::SumOfSinusoids(i) => {
                angle(&mut i.mean_rad);
                i.amplitude_rad.iter_mut().for_each(scale);
            }
        }
        s.rudder_limits_rad = [-PI, 2.0 * PI];
        s
    }
}

/// The post-processor gate of a study value: 0 is off, otherwise a gate in (0, 1).
pub fn gate(v: &toml::Value) -> Result<Option<f64>> {
    match number(v) {
        Some(0.0) => Ok(None),
        Some(x) if x > 0.0 && x < 1.0 => Ok(Some(x)),
        _ => Err(Error::invalid(format!(
            "field `post.finite_time_gate`: expected 0 (off) or a gate in (0, 1), got {v}"
        ))),
    }
}

/// The grid size of a study value.
pub fn grid_size(x: &toml::Value) -> Result<usize> {
    x.as_integer()
        .and_then(|n| usize::try_from(n).ok())
        .filter(|n| (2..=MAX_GRID).contains(n))
        .ok_or_else(|| Error::invalid(format!("must be an integer from 2 to {MAX_GRID}, got {x}")))
}

/// Sets the dotted `path` of `root` to `x`; the path must exist.
pub fn set_path(root: &mut toml::Value, path: &str, x: toml::Value) -> Result<()> {
    let bad = |m: String| Err(Error::invalid(m));
    let mut cur = root;
    let parts: Vec<&str> = path.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        let here = parts[..=i].join(".");
        let next = match cur {
            toml::Value::Table(t) => {
                if last && (t.contains_key(*part) || part_is_optional(&here)) {
                    t.insert((*part).to_string(), x);
                    return Ok(());
                }
                let keys: Vec<String> = t.keys().cloned().collect();
                match t.get_mut(*part) {
                    Some(v) => v,
                    None => {
                        return bad(format!(
                            "no such field `{here}`; here the scenario has {keys:?}"
                        ))
                    }
                }
            }
            toml::Value::Array(a) => {
                let len = a.len();
                let Ok(k) = part.parse::<usize>() else {
                    return bad(format!("`{here}`: an index is needed here (0 to {})", len - 1));
                };
                if k >= len {
                    return bad(format!("`{here}`: index {k} out of range (0 to {})", len - 1));
                }
                if last {
                    a[k] = x;
                    return Ok(());
                }
                &mut a[k]
            }
            _ => return bad(format!("`{here}`: the field above it is not a table or list")),
        };
        cur = next;
    }
    bad("empty field path".into())
}

/// Keys that may be absent from a scenario's TOML and still be set.
fn part_is_optional(path: &str) -> bool {
    path == "measurement"
}
