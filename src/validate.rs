//! Domain checks shared by the scenario and the laws: each names the offending field.

/// A field holding a value outside its domain.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    /// Dotted path of the field, e.g. `physical.added_mass_kg`.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

/// A [`FieldError`] as an `Err`.
pub fn invalid(field: &str, message: String) -> Result<(), FieldError> {
    Err(FieldError { field: field.to_string(), message })
}

/// `v` must be a positive whole number of output intervals `dx`.
pub fn multiple_of(field: &str, v: f64, dx: f64) -> Result<(), FieldError> {
    positive(field, v)?;
    let k = (v / dx).round();
    if k >= 1.0 && (v - k * dx).abs() <= 1e-9 * v {
        Ok(())
    } else {
        invalid(
            field,
            format!("the period {v} s must be a whole multiple of integrator.output_interval_s ({dx} s)"),
        )
    }
}

/// `v` must be finite.
pub fn finite(field: &str, v: f64) -> Result<(), FieldError> {
    if v.is_finite() {
        Ok(())
    } else {
        invalid(field, format!("must be a finite number, got {v}"))
    }
}

/// Every entry of `v` must be finite; the error names the entry, e.g. `input.angles_rad[1]`.
pub fn all_finite(field: &str, v: &[f64]) -> Result<(), FieldError> {
    // The entry's name is formatted only for the error: a logged rudder table holds thousands.
    match v.iter().position(|x| !x.is_finite()) {
        Some(k) => finite(&format!("{field}[{k}]"), v[k]),
        None => Ok(()),
    }
}

/// `v` must be finite and positive.
pub fn positive(field: &str, v: f64) -> Result<(), FieldError> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        invalid(field, format!("must be positive, got {v}"))
    }
}

/// `v` must be finite and not negative.
pub fn non_negative(field: &str, v: f64) -> Result<(), FieldError> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        invalid(field, format!("must not be negative, got {v}"))
    }
}

/// A list must have one entry per rudder.
pub fn same_len(field: &str, got: usize, want: usize) -> Result<(), FieldError> {
    if got == want {
        Ok(())
    } else {
        invalid(field, format!("needs one entry per rudder ({want}), got {got}"))
    }
}

/// Deserialises a fixed-length list of numbers, refusing any other length (serde's arrays
/// would drop extra entries silently). Use as `#[serde(deserialize_with = "exactly")]`.
pub fn exactly<'de, D, const N: usize>(d: D) -> Result<[f64; N], D::Error>
where
    D: serde::Deserializer<'de>,
{
    use serde::de::{Error, SeqAccess, Visitor};
    struct Exactly<const N: usize>;
    impl<'de, const N: usize> Visitor<'de> for Exactly<N> {
        type Value = [f64; N];
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            write!(f, "a list of exactly {N} numbers")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[f64; N], A::Error> {
            let mut out = [0.0; N];
            for (k, slot) in out.iter_mut().enumerate() {
                *slot = seq.next_element()?.ok_or_else(|| A::Error::invalid_length(k, &self))?;
            }
            let mut extra = 0;
            while seq.next_element::<serde::de::IgnoredAny>()?.is_some() {
                extra += 1;
                if extra > 1_000 {
                    break;
                }
            }
            if extra > 0 {
                return Err(A::Error::invalid_length(N + extra, &self));
            }
            Ok(out)
        }
    }
    d.deserialize_seq(Exactly::<N>)
}
