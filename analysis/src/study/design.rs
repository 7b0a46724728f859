//! Space-filling designs: an axis whose values are not listed but drawn, one point of a Sobol
//! sequence per member, over the ranges and choices of its dimensions.
//!
//! ```toml
//! [[axis]]
//! name = "configuration"
//! design = "sobol"
//! members = 100000
//!
//! [[axis.dimension]]
//! field = "geometry.spacing_m"
//! range = [0.05, 1.5]       # uniform over [lo, hi), rounded to `decimals` (default 4)
//!
//! [[axis.dimension]]
//! field = "convention"
//! levels = ["rigid-body", "as-printed"]   # one of the levels, in equal shares
//! ```
//!
//! Member `m` takes point `m` of the unscrambled Sobol sequence with Joe and Kuo's direction
//! numbers (`new-joe-kuo-6`, the `sobol` crate), one coordinate per dimension in the order
//! written: a range maps its coordinate `u ∈ [0, 1)` to `lo + u (hi − lo)`, written as the
//! decimal it rounds to, and a choice takes level `⌊u k⌋` of its `k` levels. Point 0 is the
//! origin of the unit cube (every range at `lo`, every choice at its first level). The points
//! are a pure function of the axis, so any shard draws the same values for the same member.

use serde::{Deserialize, Serialize};
use sobol::params::JoeKuoD6;
use sobol::Sobol;

use super::field::Field;
use crate::error::{Error, Result};

/// Largest design the engine draws (each member is one integration per base).
pub const MAX_DESIGN_MEMBERS: usize = 1 << 22;

/// What one dimension of a design sets, as written in a study file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DimensionSpec {
    /// The field (any field an axis may set).
    pub field: String,
    /// `[lo, hi]` of a continuous dimension.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<[f64; 2]>,
    /// Decimals a range's values are rounded to (default 4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub decimals: Option<usize>,
    /// The levels of a discrete dimension.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub levels: Option<Vec<toml::Value>>,
}

/// How a dimension maps its coordinate.
#[derive(Debug, Clone, PartialEq)]
pub enum Levels {
    /// Uniform over `[lo, hi)`, rounded to `decimals`.
    Range {
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
        /// Decimals of the written value.
        decimals: usize,
    },
    /// One of the listed values.
    Choice(Vec<toml::Value>),
}

/// One dimension of a design.
#[derive(Debug, Clone, PartialEq)]
pub struct Dimension {
    /// What it sets.
    pub field: Field,
    /// How its coordinate becomes a value.
    pub levels: Levels,
}

impl Dimension {
    /// A continuous dimension over `[lo, hi)`, rounded to `decimals`.
    pub fn range(field: Field, lo: f64, hi: f64, decimals: usize) -> Dimension {
        Dimension { field, levels: Levels::Range { lo, hi, decimals } }
    }

    /// A discrete dimension.
    pub fn choice(field: Field, levels: Vec<toml::Value>) -> Dimension {
        Dimension { field, levels: Levels::Choice(levels) }
    }

    /// The value of coordinate `u ∈ [0, 1)`.
    pub fn value(&self, u: f64) -> toml::Value {
        match &self.levels {
            Levels::Range { lo, hi, decimals } => {
                let x = lo + u * (hi - lo);
                toml::Value::Float(format!("{x:.decimals$}").parse().expect("a decimal"))
            }
            Levels::Choice(v) => v[((u * v.len() as f64) as usize).min(v.len() - 1)].clone(),
        }
    }

    /// Whether `x` lies in this dimension's range (or is one of its levels).
    pub fn contains(&self, x: &toml::Value) -> bool {
        match &self.levels {
            Levels::Range { lo, hi, .. } => {
                super::field::number(x).is_some_and(|x| *lo <= x && x <= *hi)
            }
            Levels::Choice(v) => v.contains(x),
        }
    }

    fn spec(&self) -> DimensionSpec {
        match &self.levels {
            Levels::Range { lo, hi, decimals } => DimensionSpec {
                field: self.field.text(),
                range: Some([*lo, *hi]),
                decimals: Some(*decimals),
                levels: None,
            },
            Levels::Choice(v) => DimensionSpec {
                field: self.field.text(),
                range: None,
                decimals: None,
                levels: Some(v.clone()),
            },
        }
    }
}

/// A Sobol design: `members` points over `dimensions`.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// Number of points (members of the axis).
    pub members: usize,
    /// The dimensions, in the order their coordinates are drawn.
    pub dimensions: Vec<Dimension>,
}

impl Design {
    /// A checked design.
    pub fn new(members: usize, dimensions: Vec<Dimension>) -> Result<Design> {
        if !(1..=MAX_DESIGN_MEMBERS).contains(&members) {
            return Err(Error::invalid(format!(
                "`members` must be between 1 and {MAX_DESIGN_MEMBERS}, got {members}"
            )));
        }
        if dimensions.is_empty() {
            return Err(Error::invalid("a design needs at least one `dimension`"));
        }
        for d in &dimensions {
            let f = d.field.text();
            match &d.levels {
                Levels::Range { lo, hi, decimals } => {
                    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                        return Err(Error::invalid(format!(
                            "dimension `{f}`: `range` must be [lo, hi] with lo < hi, got [{lo}, {hi}]"
                        )));
                    }
                    if *decimals > 12 {
                        return Err(Error::invalid(format!(
                            "dimension `{f}`: `decimals` must be at most 12, got {decimals}"
                        )));
                    }
                }
                Levels::Choice(v) if v.is_empty() => {
                    return Err(Error::invalid(format!("dimension `{f}`: `levels` is empty")))
                }
                Levels::Choice(_) => {}
            }
        }
        Ok(Design { members, dimensions })
    }

    /// Reads the dimensions of a study file's design axis.
    pub fn from_spec(members: usize, dims: &[DimensionSpec]) -> Result<Design> {
        let dimensions = dims
            .iter()
            .map(|d| {
                let field = Field::parse(&d.field)?;
                match (&d.range, &d.levels) {
                    (Some([lo, hi]), None) => {
                        Ok(Dimension::range(field, *lo, *hi, d.decimals.unwrap_or(4)))
                    }
                    (None, Some(levels)) if d.decimals.is_none() => {
                        Ok(Dimension::choice(field, levels.clone()))
                    }
                    _ => Err(Error::invalid(format!(
                        "dimension `{}`: give either `range` (with optional `decimals`) or `levels`",
                        d.field
                    ))),
                }
            })
            .collect::<Result<Vec<_>>>()?;
        Design::new(members, dimensions)
    }

    /// The dimensions as a study file writes them.
    pub fn specs(&self) -> Vec<DimensionSpec> {
        self.dimensions.iter().map(Dimension::spec).collect()
    }

    /// The fields set, in dimension order.
    pub fn fields(&self) -> Vec<Field> {
        self.dimensions.iter().map(|d| d.field.clone()).collect()
    }

    /// Every member's values: `values[m][d]` for dimension `d`.
    pub fn values(&self) -> Vec<Vec<toml::Value>> {
        let params = JoeKuoD6::minimal();
        Sobol::<f64>::new(self.dimensions.len(), &params)
            .take(self.members)
            .map(|u| self.dimensions.iter().zip(&u).map(|(d, &u)| d.value(u)).collect())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design(members: usize) -> Design {
        Design::new(
            members,
            vec![
                Dimension::range(Field::path("a"), 0.0, 1.0, 3),
                Dimension::choice(Field::path("b"), vec!["x".into(), "y".into()]),
            ],
        )
        .unwrap()
    }

    #[test]
    fn sobol_points_fill_each_dimension_evenly_and_start_at_the_origin() {
        let v = design(1024).values();
        assert_eq!(v[0], vec![toml::Value::Float(0.0), "x".into()]);
        // A Sobol net: each of the 8 strata of [0, 1) holds exactly 1024 / 8 points.
        for s in 0..8 {
            let n = v
                .iter()
                .filter(|p| {
                    let a = p[0].as_float().unwrap();
                    (s as f64 / 8.0..(s + 1) as f64 / 8.0).contains(&a)
                })
                .count();
            assert_eq!(n, 128, "stratum {s}");
        }
        assert_eq!(v.iter().filter(|p| p[1].as_str() == Some("y")).count(), 512);
    }

    #[test]
    fn a_design_refuses_an_empty_range_and_names_the_dimension() {
        let e = Design::new(4, vec![Dimension::range(Field::path("a"), 1.0, 1.0, 3)]).unwrap_err();
        assert!(e.to_string().contains("dimension `a`"), "{e}");
        assert!(Design::new(0, design(1).dimensions).is_err());
    }
}
