//! A study as a value: its bases, grid, band and axes, checked when it is built, and the
//! scenario of every member.

use std::hash::Hasher;
use std::path::Path;

use drifter::scenario::{Case, Scenario};
use serde::{Deserialize, Serialize};

use super::field::{gate, grid_size, set_path, Field, RudderPair, MAX_GRID};
use crate::error::{Error, Result};

/// One axis of a study file, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct AxisSpec {
    name: Option<String>,
    field: Option<String>,
    fields: Option<Vec<String>>,
    values: Vec<toml::Value>,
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
}

impl Axis {
    /// An axis of one field, named after it.
    pub fn single(field: Field, values: Vec<toml::Value>) -> Axis {
        Axis {
            name: field.text(),
            fields: vec![field],
            values: values.into_iter().map(|v| vec![v]).collect(),
        }
    }

    /// An axis of several fields set together.
    pub fn zipped(name: &str, fields: Vec<Field>, values: Vec<Vec<toml::Value>>) -> Axis {
        Axis { name: name.to_string(), fields, values }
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
            vec![(s.name.clone(), s)]
        };
        let axes = spec.axes.iter().enumerate().map(|(k, a)| axis(k, a)).collect::<Result<_>>()?;
        Study::new(&spec.name, bases, spec.grid, spec.band, axes)
    }

    /// A study built as a value; every member is built once, so a bad value is reported here.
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
        for m in 0..study.members() {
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
                    Field::PostProcessorGate => {
                        gate(x).map_err(at)?;
                    }
                    Field::Path(p) => set_path(&mut value, p, x.clone()).map_err(at)?,
                }
            }
        }
        let text = toml::to_string(&value)
            .map_err(|e| Error::study(format!("member {m}"), e.to_string()))?;
        let mut s = Scenario::from_toml_str(&text)
            .map_err(|e| Error::study(format!("member {m}"), e.to_string()))?;
        if !pair.is_empty() {
            let mut g = RudderPair::of(&s);
            for (f, x) in pair {
                if let Field::RudderPair(which) = f {
                    g.set(*which, x)?;
                }
            }
            s = g.apply(&s);
            s.validate().map_err(|e| Error::study(format!("member {m}"), e.to_string()))?;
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

/// The `paper` preset of each case, labelled by the case's name.
pub fn paper_bases(cases: &[Case]) -> Vec<(String, Scenario)> {
    cases.iter().map(|&c| (c.name().to_string(), Scenario::paper(c))).collect()
}

/// Axis `k` of a study file, checked.
fn axis(k: usize, a: &AxisSpec) -> Result<Axis> {
    let at = |m: String| Error::study(format!("axis {}", k + 1), m);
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
    Ok(Axis { name, fields, values })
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
    values: Vec<toml::Value>,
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
                if texts.len() == 1 {
                    AxisOut {
                        name: (a.name != texts[0]).then_some(a.name.as_str()),
                        field: Some(texts[0].clone()),
                        fields: None,
                        values: a.values.iter().map(|v| v[0].clone()).collect(),
                    }
                } else {
                    AxisOut {
                        name: (a.name != texts.join("+")).then_some(a.name.as_str()),
                        field: None,
                        fields: Some(texts),
                        values: a.values.iter().map(|v| toml::Value::Array(v.clone())).collect(),
                    }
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
