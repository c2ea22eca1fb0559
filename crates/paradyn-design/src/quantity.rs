//! Quantities and ranges written by the user: `"1 cm"`, `"10 m..5000 m"`.
//!
//! The simulator's unit table is used, plus `cm` and `mm` for lengths (tolerances).
use paradyn_sim::units::{self, Dimension};
use serde_json::Value;

use crate::error::{DesignError, Result};

/// Parse `text` as a quantity of `dim`; `what` names the input in errors.
pub fn parse_quantity(text: &str, dim: Dimension, what: &str) -> Result<f64> {
    let t = text.trim();
    if dim == Dimension::Length {
        for (suffix, f) in [("cm", 0.01), ("mm", 0.001)] {
            if let Some(num) = t.strip_suffix(suffix) {
                if let Ok(x) = num.trim().parse::<f64>() {
                    if x.is_finite() {
                        return Ok(x * f);
                    }
                }
            }
        }
    }
    units::parse_str(t, dim).map_err(|e| DesignError::invalid(what, e.to_string()))
}

/// Parse a JSON quantity (number in SI or string with unit).
pub fn parse_value(v: &Value, dim: Dimension, what: &str) -> Result<f64> {
    match v {
        Value::String(s) => parse_quantity(s, dim, what),
        other => units::parse_value(other, dim).map_err(|e| DesignError::invalid(what, e.to_string())),
    }
}

/// Parse `LO..HI` (each with its unit) into an increasing pair.
pub fn parse_range(text: &str, dim: Dimension, what: &str) -> Result<(f64, f64)> {
    let Some((a, b)) = text.split_once("..") else {
        return Err(DesignError::invalid(
            what,
            format!("{text:?}: expected LO..HI, e.g. \"10 m..5000 m\""),
        ));
    };
    let lo = parse_quantity(a, dim, what)?;
    let hi = parse_quantity(b, dim, what)?;
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(DesignError::invalid(
            what,
            format!("{text:?}: the lower end must be below the upper end"),
        ));
    }
    Ok((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_with_cm_and_ranges() {
        assert!((parse_quantity("1 cm", Dimension::Length, "t").unwrap() - 0.01).abs() < 1e-15);
        assert_eq!(
            parse_range("10 m..5 km", Dimension::Length, "r").unwrap(),
            (10.0, 5000.0)
        );
        assert!(parse_range("10 m", Dimension::Length, "r").is_err());
        assert!(parse_range("50 m..10 m", Dimension::Length, "r").is_err());
        assert!(parse_range("3 s..12 m", Dimension::Time, "r").is_err());
    }
}
