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
    v.iter().enumerate().try_for_each(|(k, x)| finite(&format!("{field}[{k}]"), *x))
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
