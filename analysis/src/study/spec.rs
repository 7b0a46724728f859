//! A study as a value: its bases, grid, band and axes, checked when it is built, and the
//! scenario of every member.

use std::hash::Hasher;
use std::path::Path;

use drifter::scenario::{Case, Scenario};
use serde::{Deserialize, Serialize};

use super::design::{Design, DimensionSpec};
use super::field::{gate, grid_size, set_path, AngleReference, Field, RudderPair, MAX_GRID};
use crate::error::{Error, Result};

/// One axis of a study file, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct AxisSpec {
    name: Option<String>,
    field: Option<String>,
    fields: Option<Vec<String>>,
    #[serde(default)]
    values: Vec<toml::Value>,
    /// `"sobol"`: the values are drawn ([`super::design`]), not listed.
    design: Option<String>,
    members: Option<usize>,
    #[serde(default)]
    dimension: Vec<DimensionSpec>,
}

/// A study file, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudySpec {
    name: String,
    #[serde(default = "paper_base")]
    base: String,
    #[serde(default)]
    cases: Vec<Case>,
    #[serde(default = "default_grid")]
    grid: usize,
    #[serde(default = "default_band")]
    band: f64,
    #[serde(default, rename = "axis")]
    axes: Vec<AxisSpec>,
}

fn paper_base() -> String {
    "paper".into()
}
fn default_grid() -> usize {
    41
}
fn default_band() -> f64 {
    0.1
}

/// An axis: the fields it sets together and, per value, one TOML value per field.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Column name.
    pub name: String,
    /// Fields set together.
    pub fields: Vec<Field>,
    /// Values: `values[v][f]` for field `f`.
    pub values: Vec<Vec<toml::Value>>,
    /// The design that drew the values, if they were drawn rather than listed.
    pub design: Option<Design>,
}

impl Axis {
    /// An axis of one field, named after it.
    pub fn single(field: Field, values: Vec<toml::Value>) -> Axis {
        Axis {
            name: field.text(),
            fields: vec![field],
            values: values.into_iter().map(|v| vec![v]).collect(),
            design: None,
        }
    }

    /// An axis of several fields set together.
    pub fn zipped(name: &str, fields: Vec<Field>, values: Vec<Vec<toml::Value>>) -> Axis {
        Axis { name: name.to_string(), fields, values, design: None }
    }

    /// An axis of `design.members` values drawn by a Sobol design over its dimensions.
    pub fn sobol(name: &str, design: Design) -> Axis {
        Axis {
            name: name.to_string(),
            fields: design.fields(),
            values: design.values(),
            design: Some(design),
        }
    }

    /// Position of `field` among the axis' fields.
    pub fn position(&self, field: &Field) -> Option<usize> {
        self.fields.iter().position(|f| f == field)
    }
}

/// An axis in canonical form: name, field texts, values.
type CanonicalAxis<'a> = (&'a str, Vec<String>, &'a [Vec<toml::Value>]);

/// The canonical form of a study, hashed into its fingerprint.
#[derive(Serialize)]
struct Canonical<'a> {
    name: &'a str,
    grid: usize,
    band: f64,
    bases: Vec<(&'a str, String)>,
    axes: Vec<CanonicalAxis<'a>>,
}

/// A checked study.
#[derive(Debug, Clone)]
pub struct Study {
    /// Name (file stem of the outputs).
    pub name: String,
    /// Base scenarios, one per case row: `(case label, scenario)`.
    pub bases: Vec<(String, Scenario)>,
    /// Default points per grid axis.
    pub grid: usize,
    /// Settling band.
    pub band: f64,
    /// Axes in order.
    pub axes: Vec<Axis>,
    /// Fingerprint of the study's content, the base scenarios and the tool version.
    pub fingerprint: String,
}

impl Study {
    /// Reads and checks a study file; errors name the file, axis and field.
    pub fn load(path: &Path) -> Result<Study> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Study::from_toml(&text, dir).map_err(|e| e.in_file(path))
    }

    /// Parses a study from TOML text; `dir` resolves a relative `base` path.
    pub fn from_toml(text: &str, dir: &Path) -> Result<Study> {
        let spec: StudySpec =
            toml::from_str(text).map_err(|e| Error::invalid(format!("study TOML: {e}")))?;
        let bases = if spec.base == "paper" {
            let cases = if spec.cases.is_empty() { Case::ALL.to_vec() } else { spec.cases.clone() };
            paper_bases(&cases)
        } else {
            if !spec.cases.is_empty() {
                return Err(Error::invalid("`cases` applies to base = \"paper\" only"));
            }
            let p = dir.join(&spec.base);
            let t = std::fs::read_to_string(&p)
                .map_err(|source| Error::Read { path: p.clone(), source })?;
            let s = Scenario::from_toml_str(&t).map_err(|e| Error::from(e).in_file(&p))?;
            s.check_reserved_name().map_err(|e| Error::from(e).in_file(&p))?;
            vec![(s.name.clone(), s)]
        };
        let axes = spec.axes.iter().enumerate().map(|(k, a)| axis(k, a)).collect::<Result<_>>()?;
        Study::new(&spec.name, bases, spec.grid, spec.band, axes)
    }

    /// A study built as a value. Every member is built once, so a bad value is reported here;
    /// a study of more than [`CHECKED_MEMBERS`] members is checked on that many members spread
    /// evenly over it ([`Study::sample_members`]), and any other member when it runs (the error
    /// names it).
    pub fn new(
        name: &str,
        bases: Vec<(String, Scenario)>,
        grid: usize,
        band: f64,
        axes: Vec<Axis>,
    ) -> Result<Study> {
        if name.is_empty()
            || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(Error::invalid(format!(
                "`name` must be non-empty letters, digits, `-` or `_` (it names the output files), got `{name}`"
            )));
        }
        if !(2..=MAX_GRID).contains(&grid) {
            return Err(Error::invalid(format!(
                "`grid` must be between 2 and {MAX_GRID}, got {grid}"
            )));
        }
        if !(band.is_finite() && band > 0.0) {
            return Err(Error::invalid(format!("`band` must be positive, got {band}")));
        }
        let mut study =
            Study { name: name.to_string(), bases, grid, band, axes, fingerprint: String::new() };
        study.fingerprint = study.compute_fingerprint();
        for m in study.sample_members(CHECKED_MEMBERS) {
            for (label, _) in &study.bases {
                study.member_scenario(m, label)?;
            }
        }
        Ok(study)
    }

    fn compute_fingerprint(&self) -> String {
        let canonical = Canonical {
            name: &self.name,
            grid: self.grid,
            band: self.band,
            bases: self.bases.iter().map(|(l, s)| (l.as_str(), s.to_toml_string())).collect(),
            axes: self
                .axes
                .iter()
                .map(|a| {
                    (a.name.as_str(), a.fields.iter().map(Field::text).collect(), &a.values[..])
                })
                .collect(),
        };
        let mut h = fnv::FnvHasher::default();
        h.write(toml::to_string(&canonical).expect("a study serialises").as_bytes());
        h.write(env!("CARGO_PKG_VERSION").as_bytes());
        h.write(drifter::VERSION.as_bytes());
        format!("{:016x}", h.finish())
    }

    /// At most `limit` members, spread evenly over the study (every member if there are no
    /// more than `limit`; always the first and the last).
    pub fn sample_members(&self, limit: usize) -> Vec<usize> {
        let n = self.members();
        if n <= limit || limit < 2 {
            return (0..n).collect();
        }
        (0..limit).map(|k| k * (n - 1) / (limit - 1)).collect()
    }

    /// Number of members (the product of the axes' lengths; 1 without axes).
    pub fn members(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product()
    }

    /// Value index of each axis for member `m` (row-major, last axis fastest).
    pub fn member_indices(&self, mut m: usize) -> Vec<usize> {
        let mut idx = vec![0; self.axes.len()];
        for (k, a) in self.axes.iter().enumerate().rev() {
            idx[k] = m % a.values.len();
            m /= a.values.len();
        }
        idx
    }

    /// The scenario and grid size of member `m` for the base labelled `label`.
    pub fn member_scenario(&self, m: usize, label: &str) -> Result<(Scenario, usize)> {
        let base = &self
            .bases
            .iter()
            .find(|(l, _)| l == label)
            .ok_or_else(|| Error::invalid(format!("unknown base `{label}`")))?
            .1;
        let mut value = toml::Value::try_from(base)
            .map_err(|e| Error::invalid(format!("base `{label}`: {e}")))?;
        let mut grid = self.grid;
        let mut pair: Vec<(&Field, &toml::Value)> = Vec::new();
        let mut reference: Option<AngleReference> = None;
        let mut noise_stream: Option<u64> = None;
        for (a, &v) in self.axes.iter().zip(&self.member_indices(m)) {
            for (field, x) in a.fields.iter().zip(&a.values[v]) {
                let at = |e: Error| {
                    Error::study(
                        format!("axis `{}`, field `{}`", a.name, field.text()),
                        e.to_string(),
                    )
                };
                match field {
                    Field::Grid => grid = grid_size(x).map_err(at)?,
                    Field::RudderPair(_) => pair.push((field, x)),
                    Field::Label(_) => {}
                    Field::AngleReference => {
                        reference = Some(AngleReference::parse(x).map_err(at)?)
                    }
                    Field::PostProcessorGate => {
                        gate(x).map_err(at)?;
                    }
                    Field::Path(p) => set_path(&mut value, p, x.clone()).map_err(at)?,
                    Field::NoiseStream => {
                        let k = x.as_integer().filter(|k| *k >= 0).ok_or_else(|| {
                            at(Error::invalid(format!(
                                "expected a record index (an integer ≥ 0), got {x}"
                            )))
                        })?;
                        noise_stream = Some(k as u64);
                    }
                }
            }
        }
        let text = toml::to_string(&value)
            .map_err(|e| Error::study(format!("member {m}"), e.to_string()))?;
        let mut s = Scenario::from_toml_str(&text).map_err(Error::of(format!("member {m}")))?;
        let moved = !pair.is_empty();
        if moved {
            let mut g = RudderPair::of(&s);
            for (f, x) in pair {
                if let Field::RudderPair(which) = f {
                    g.set(*which, x)?;
                }
            }
            s = g.apply(&s);
        }
        if let Some(r) = reference {
            s = r.apply(&s);
        }
        if let Some(k) = noise_stream {
            let seed = crate::seeds::Stream::new(&self.name).case(label).seed(k);
            match &mut s.measurement {
                drifter::measurement::Measurement::Sampled(n) => n.seed = seed,
                _ => {
                    return Err(Error::study(
                        format!("member {m}"),
                        "field `measurement.seed_stream` needs a sampled measurement",
                    ))
                }
            }
        }
        if moved || reference.is_some() {
            s.validate().map_err(Error::of(format!("member {m}")))?;
        }
        Ok((s, grid))
    }

    /// The value `field` takes in member `m`, if an axis sets it.
    pub fn value(&self, m: usize, field: &Field) -> Option<&toml::Value> {
        let idx = self.member_indices(m);
        self.axes.iter().zip(idx).find_map(|(a, v)| a.position(field).map(|f| &a.values[v][f]))
    }

    /// The finite-time post-processor's gate `η` member `m` asks for (0 or absent: none).
    pub fn post_processor_gate(&self, m: usize) -> Result<Option<f64>> {
        self.value(m, &Field::PostProcessorGate).map_or(Ok(None), gate)
    }

    /// Members of shard `k` of `n` (1-based `k`).
    pub fn shard_members(&self, k: usize, n: usize) -> Vec<usize> {
        (0..self.members()).filter(|m| m % n == k - 1).collect()
    }
}

/// Members [`Study::new`] builds to check a study (all of them in a smaller study).
pub const CHECKED_MEMBERS: usize = 4096;

/// The `paper` preset of each case, labelled by the case's name.
pub fn paper_bases(cases: &[Case]) -> Vec<(String, Scenario)> {
    cases.iter().map(|&c| (c.name().to_string(), Scenario::paper(c))).collect()
}

/// Axis `k` of a study file, checked.
fn axis(k: usize, a: &AxisSpec) -> Result<Axis> {
    let at = |m: String| Error::study(format!("axis {}", k + 1), m);
    if let Some(kind) = &a.design {
        if kind != "sobol" {
            return Err(at(format!("unknown `design` `{kind}`; the one design is \"sobol\"")));
        }
        if a.field.is_some() || a.fields.is_some() || !a.values.is_empty() {
            return Err(at(
                "a design axis draws its values: give `members` and `[[axis.dimension]]`, not `field`, `fields` or `values`".into(),
            ));
        }
        let members = a.members.ok_or_else(|| at("a design axis needs `members`".into()))?;
        let design = Design::from_spec(members, &a.dimension).map_err(|e| at(e.to_string()))?;
        return Ok(Axis::sobol(a.name.as_deref().unwrap_or("design"), design));
    }
    if a.members.is_some() || !a.dimension.is_empty() {
        return Err(at(
            "`members` and `[[axis.dimension]]` belong to a design axis (`design = \"sobol\"`)"
                .into(),
        ));
    }
    let texts = match (&a.field, &a.fields) {
        (Some(f), None) => vec![f.clone()],
        (None, Some(fs)) if !fs.is_empty() => fs.clone(),
        _ => return Err(at("give either `field` or a non-empty `fields`".into())),
    };
    if a.values.is_empty() {
        return Err(at("`values` is empty".into()));
    }
    let fields = texts
        .iter()
        .map(|t| Field::parse(t).map_err(|e| at(e.to_string())))
        .collect::<Result<Vec<_>>>()?;
    let values = a
        .values
        .iter()
        .enumerate()
        .map(|(v, value)| {
            if fields.len() == 1 {
                Ok(vec![value.clone()])
            } else {
                match value {
                    toml::Value::Array(items) if items.len() == fields.len() => Ok(items.clone()),
                    _ => Err(at(format!(
                        "value {} must be a list of {} entries, one per field",
                        v + 1,
                        fields.len()
                    ))),
                }
            }
        })
        .collect::<Result<Vec<_>>>()?;
    let name = a.name.clone().unwrap_or_else(|| texts.join("+"));
    Ok(Axis { name, fields, values, design: None })
}

/// An axis as a study file writes it.
#[derive(Serialize)]
struct AxisOut<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    name: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    field: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    fields: Option<Vec<String>>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    values: Vec<toml::Value>,
    #[serde(skip_serializing_if = "Option::is_none")]
    design: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    members: Option<usize>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    dimension: Vec<DimensionSpec>,
}

/// A study file as written.
#[derive(Serialize)]
struct StudyOut<'a> {
    name: &'a str,
    base: &'a str,
    cases: Vec<Case>,
    grid: usize,
    band: f64,
    axis: Vec<AxisOut<'a>>,
}

impl Study {
    /// The study as a study file (TOML) that [`Study::load`] reads back to the same study
    /// (same fingerprint). Only studies on `paper` bases can be written.
    pub fn to_toml(&self) -> Result<String> {
        let cases = self
            .bases
            .iter()
            .map(|(label, s)| {
                let c: Case = label.parse()?;
                if *s != Scenario::paper(c) {
                    return Err(Error::invalid(format!(
                        "study {}: base `{label}` is not the paper preset; only paper bases can be written",
                        self.name
                    )));
                }
                Ok(c)
            })
            .collect::<Result<Vec<_>>>()?;
        let axis = self
            .axes
            .iter()
            .map(|a| {
                let texts: Vec<String> = a.fields.iter().map(Field::text).collect();
                let listed = |name, field, fields, values| AxisOut {
                    name,
                    field,
                    fields,
                    values,
                    design: None,
                    members: None,
                    dimension: Vec::new(),
                };
                if let Some(d) = &a.design {
                    AxisOut {
                        name: Some(a.name.as_str()),
                        field: None,
                        fields: None,
                        values: Vec::new(),
                        design: Some("sobol"),
                        members: Some(d.members),
                        dimension: d.specs(),
                    }
                } else if texts.len() == 1 {
                    listed(
                        (a.name != texts[0]).then_some(a.name.as_str()),
                        Some(texts[0].clone()),
                        None,
                        a.values.iter().map(|v| v[0].clone()).collect(),
                    )
                } else {
                    listed(
                        (a.name != texts.join("+")).then_some(a.name.as_str()),
                        None,
                        Some(texts),
                        a.values.iter().map(|v| toml::Value::Array(v.clone())).collect(),
                    )
                }
            })
            .collect();
        let out = StudyOut {
            name: &self.name,
            base: "paper",
            cases,
            grid: self.grid,
            band: self.band,
            axis,
        };
        toml::to_string(&out).map_err(|e| Error::invalid(format!("study {}: {e}", self.name)))
    }
}
