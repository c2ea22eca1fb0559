//! Quantities and ranges written by the user (`"1 cm"`, `"10 m..5000 m"`): the simulator's
//! unit parser, with errors turned into this crate's, naming the input.
use paradyn_sim::units::{self, Dimension};
use serde_json::Value;

use crate::error::{DesignError, Result};

/// Parse `text` as a quantity of `dim`; `what` names the input in errors.
pub fn parse_quantity(text: &str, dim: Dimension, what: &str) -> Result<f64> {
    units::parse_str(text, dim).map_err(|e| DesignError::invalid(what, e.to_string()))
}

/// Parse a JSON quantity (number in SI or string with unit).
pub fn parse_value(v: &Value, dim: Dimension, what: &str) -> Result<f64> {
    units::parse_value(v, dim).map_err(|e| DesignError::invalid(what, e.to_string()))
}

/// Parse `LO..HI` (each with its unit) into an increasing pair.
pub fn parse_range(text: &str, dim: Dimension, what: &str) -> Result<(f64, f64)> {
    units::parse_range(text, dim).map_err(|e| DesignError::invalid(what, e.to_string()))
}
