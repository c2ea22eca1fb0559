//! The scenario file as written: a serde tree that mirrors the JSON, nothing checked yet.
//!
//! Quantities stay `serde_json::Value` here (a number in SI or a string with a unit); they are
//! read against the dimension each field expects in [`crate::model`], where the field path
//! is known. Unknown fields are errors everywhere.
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::error::{Error, Result};

/// A quantity as written: a bare SI number or a string such as `"1500 ft"`.
pub type Quantity = Value;

/// The whole scenario.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Free text shown in outputs.
    #[serde(default)]
    pub name: Option<String>,
    pub release: Release,
    /// ISA by default.
    #[serde(default)]
    pub atmosphere: Option<Atmosphere>,
    /// No wind by default.
    #[serde(default)]
    pub wind: Option<Vec<WindPoint>>,
    pub store: Store,
    pub parachutes: Vec<Parachute>,
    pub sequence: Vec<Event>,
    #[serde(default)]
    pub model: Option<ModelOptions>,
    #[serde(default)]
    pub solver: Option<Solver>,
    /// Design limits, read by paradyn-design (opaque here).
    #[serde(default)]
    pub design: Option<Value>,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Release {
    /// Height above ground at release.
    pub altitude: Quantity,
    /// Inertial speed at release.
    pub velocity: Quantity,
    /// Trajectory angle at release, positive up; "0 deg" by default.
    #[serde(default)]
    pub angle: Option<Quantity>,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Atmosphere {
    /// `"isa"` or `"constant"`.
    pub model: String,
    #[serde(default)]
    pub ground_elevation: Option<Quantity>,
    #[serde(default)]
    pub temperature_offset: Option<Quantity>,
    #[serde(default)]
    pub density: Option<Quantity>,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WindPoint {
    pub height: Quantity,
    pub speed: Quantity,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Store {
    pub mass: Quantity,
    pub area: Quantity,
    pub cd: Quantity,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Parachute {
    pub name: String,
    pub mass: Quantity,
    pub area: Quantity,
    pub cd: Quantity,
    pub added_mass_coefficient: Quantity,
    pub filling: Filling,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Filling {
    pub a: Quantity,
    pub b: Quantity,
    pub c: Quantity,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Event {
    pub name: String,
    pub trigger: Trigger,
    #[serde(default)]
    pub actions: Vec<Action>,
}

/// Exactly one form: `{"time"}`, `{"after", "delay"}` or `{"height_below"}`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Trigger {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<Quantity>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub after: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay: Option<Quantity>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height_below: Option<Quantity>,
}

/// Exactly one of `deploy` (with optional `line_stretch_delay`), `release`, `impulse`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Action {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deploy: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line_stretch_delay: Option<Quantity>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impulse: Option<Impulse>,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Impulse {
    pub force: Quantity,
    pub duration: Quantity,
    /// Angle from the body axis û; "0 deg" by default.
    #[serde(default)]
    pub angle: Option<Quantity>,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelOptions {
    /// Keep the `ṁ_a·Va` term (default true); false reproduces the paper's eq. (10).
    #[serde(default)]
    pub added_mass_rate_term: Option<bool>,
}

#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Solver {
    /// `"dopri5"` (default) or `"dop853"`.
    #[serde(default)]
    pub method: Option<String>,
    #[serde(default)]
    pub rtol: Option<f64>,
    #[serde(default)]
    pub atol: Option<f64>,
    #[serde(default)]
    pub max_step: Option<Quantity>,
    #[serde(default)]
    pub max_time: Option<Quantity>,
    #[serde(default)]
    pub max_steps: Option<u64>,
    #[serde(default)]
    pub output_interval: Option<Quantity>,
}

/// Parse scenario text into a JSON value (syntax errors carry line and column).
pub fn parse_json(text: &str) -> Result<Value> {
    serde_json::from_str(text).map_err(|e| Error::Syntax {
        line: e.line(),
        column: e.column(),
        message: strip_position(&e.to_string()),
    })
}

/// Deserialize a JSON value into the raw scenario tree; errors name the field path.
pub fn from_value(v: &Value) -> Result<Scenario> {
    let de = v.clone();
    serde_path_to_error::deserialize::<_, Scenario>(de).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." {
            "(top level)".to_string()
        } else {
            path
        };
        Error::invalid(path, strip_position(&e.inner().to_string()))
    })
}

fn strip_position(msg: &str) -> String {
    match msg.rfind(" at line ") {
        Some(i) => msg[..i].to_string(),
        None => msg.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_field_is_named_with_its_path() {
        let v = parse_json(
            r#"{"release": {"altitude": 1, "velocity": 1}, "store": {"mass": 1, "area": 1, "cd": 1, "colour": 3},
                "parachutes": [], "sequence": []}"#,
        )
        .unwrap();
        let e = from_value(&v).unwrap_err();
        match e {
            Error::Invalid { path, message } => {
                assert_eq!(path, "store.colour");
                assert!(message.contains("unknown field"), "{message}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn truncated_json_has_line_and_column() {
        let e = parse_json("{\n  \"release\": {\n").unwrap_err();
        assert!(matches!(e, Error::Syntax { line: 3, .. }), "{e:?}");
    }
}
