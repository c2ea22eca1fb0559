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

/// The whole scenario file as written (`configs/sirac.json` is the paper's standard drop).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Free text shown in outputs.
    #[serde(default)]
    pub name: Option<String>,
    /// Where and how the store leaves the aircraft.
    pub release: Release,
    /// ISA by default.
    #[serde(default)]
    pub atmosphere: Option<Atmosphere>,
    /// No wind by default.
    #[serde(default)]
    pub wind: Option<Vec<WindPoint>>,
    /// The store alone (paper Table 1).
    pub store: Store,
    /// Every parachute carried, packed at release (paper Tables 2 and 4).
    pub parachutes: Vec<Parachute>,
    /// The timed and triggered events that deploy, release and fire (docs/model.md, *Events*).
    pub sequence: Vec<Event>,
    /// Switches of the equations of motion; every term on by default.
    #[serde(default)]
    pub model: Option<ModelOptions>,
    /// Integrator settings and limits, each with its default when absent.
    #[serde(default)]
    pub solver: Option<Solver>,
    /// Design limits, read by paradyn-design (opaque here).
    #[serde(default)]
    pub design: Option<Value>,
}

/// `release`: the state at the instant of release, `t = 0` (the frame is docs/model.md's
/// *Frame and state*: `x` downrange along the release track, `h` up from the ground).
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
    /// True heading of the release track (clockwise from north); "0 deg" by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<Quantity>,
}

/// `atmosphere`: how the air density varies with height (docs/model.md, *Atmosphere and wind*).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Atmosphere {
    /// `"isa"` (the default) or `"constant"`.
    #[serde(default)]
    pub model: Option<String>,
    /// ISA only: elevation of the ground above sea level (a length; 0 by default). Heights
    /// in the scenario stay above ground; the ISA is evaluated at `h + ground_elevation`.
    #[serde(default)]
    pub ground_elevation: Option<Quantity>,
    /// ISA only: `ΔT` added to the standard temperature in `ρ = p/(R T)` (a temperature
    /// difference in K; 0 by default). The pressure keeps the standard law.
    #[serde(default)]
    pub temperature_offset: Option<Quantity>,
    /// `"constant"` only, and required there: the density everywhere (kg/m³).
    #[serde(default)]
    pub density: Option<Quantity>,
}

/// One row of the `wind` table, interpolated linearly in height between rows and constant
/// beyond the ends (docs/model.md, *Atmosphere and wind*).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WindPoint {
    /// Height above ground of the row (a length); strictly increasing down the table.
    pub height: Quantity,
    /// Horizontal wind speed there (a velocity); toward +x in a table without directions
    /// (a tailwind is positive).
    pub speed: Quantity,
    /// Meteorological direction the wind blows from (clockwise from true north). Either every
    /// row of a table has one or none has (then the wind blows toward +x, model 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<Quantity>,
}

/// `store`: the payload without its parachutes (paper Table 1).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Store {
    /// `m_s` (a mass).
    pub mass: Quantity,
    /// Reference area `S_s` of the drag coefficient (an area).
    pub area: Quantity,
    /// Drag coefficient `Cd_s` (dimensionless); the store's drag area is `Cd_s·S_s`.
    pub cd: Quantity,
}

/// One entry of `parachutes` (paper Tables 2 and 4; docs/model.md, *Bodies* and *Opening of
/// a parachute*).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Parachute {
    /// The name events deploy and release it by; unique, not empty.
    pub name: String,
    /// `m_i` of one canopy with its lines and pack (a mass); part of the system mass until
    /// the parachute is released.
    pub mass: Quantity,
    /// Nominal canopy area `S_i` (an area).
    pub area: Quantity,
    /// Drag coefficient `Cd_i` of the open canopy on `S_i` (dimensionless).
    pub cd: Quantity,
    /// `k_i` of the added mass `m_a,i = k_i·ρ·(CdS)_i^{3/2}` (the paper's K, k11; eq. 8).
    pub added_mass_coefficient: Quantity,
    /// The filling law's constants (eqs. 13, 14).
    pub filling: Filling,
    /// Knacke's infinite-mass opening-force coefficient `Cx` (optional; only the batch
    /// report's hand-method check uses it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opening_force_coefficient: Option<Quantity>,
    /// Identical canopies deployed, filled and released together (an integer ≥ 1; 1 by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub count: Option<Value>,
    /// Reefed stages before the full canopy: drag-area ratios strictly increasing in (0, 1),
    /// disreef times strictly increasing, measured from line stretch.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reefing: Option<Vec<Reefing>>,
}

/// A parachute's `filling`: `S*(τ) = A τ^B + (1 − A) τ²` (eq. 13), `t_f = C·√S / V0` (eq. 14).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Filling {
    /// `A` (dimensionless): the weight of the `τ^B` term.
    pub a: Quantity,
    /// `B ≥ 1` (dimensionless): the exponent of the first term.
    pub b: Quantity,
    /// `C > 0` (dimensionless): the filling-time constant.
    pub c: Quantity,
    /// `"time"` (the paper's `t_f = ℓ/V0`, the default) or `"distance"` (`τ = s/ℓ`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<String>,
}

/// One reefed stage: the canopy fills toward `drag_area_ratio` of its full drag area until
/// the cutter fires `disreef_after` the canopy's line stretch.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Reefing {
    /// `r_k`: the stage's fraction of the full drag area `Cd·S` (dimensionless, in (0, 1)).
    pub drag_area_ratio: Quantity,
    /// `d_k`: the cutter's delay after line stretch (a time, > 0).
    pub disreef_after: Quantity,
    /// Filling constants of this stage's fill, each defaulting to the parachute's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub filling: Option<StageFilling>,
}

/// A reefed stage's own filling constants (any of them).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StageFilling {
    /// `A` of this stage's `S*(τ)`; the parachute's when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a: Option<Quantity>,
    /// `B` of this stage's `S*(τ)`; the parachute's when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b: Option<Quantity>,
    /// `C` of this stage's fill time; the parachute's when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c: Option<Quantity>,
}

/// One entry of `sequence`: an event fires once, when its trigger says, and runs its actions
/// in order (docs/model.md, *Events*).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Event {
    /// The name `after` triggers and outputs use; unique, not empty.
    pub name: String,
    /// When it fires.
    pub trigger: Trigger,
    /// What it does, in order (none by default: a marker event).
    #[serde(default)]
    pub actions: Vec<Action>,
}

/// Exactly one form: `{"time"}`, `{"after", "delay"}` or `{"height_below"}`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Trigger {
    /// Fire at this time after release (a time ≥ 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<Quantity>,
    /// Fire `delay` after the event of this name fires.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub after: Option<String>,
    /// With `after`: the delay (a time ≥ 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay: Option<Quantity>,
    /// Fire when the store descends to this height above ground (a length > 0), at once if
    /// it is already below.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height_below: Option<Quantity>,
}

/// Exactly one of `deploy` (with optional `line_stretch_delay`), `release`, `impulse`.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Action {
    /// Deploy the parachute of this name (at most once per parachute).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deploy: Option<String>,
    /// With `deploy`: from deployment to line stretch, the start of filling (a time ≥ 0;
    /// 0 by default; the paper: 0.4–0.7 s after the rescue rocket fires).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line_stretch_delay: Option<Quantity>,
    /// Release the parachute of this name: its mass, drag and added mass leave at once.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release: Option<String>,
    /// Fire a pyrotechnic impulse.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impulse: Option<Impulse>,
}

/// A step force from the firing event on (docs/model.md, *Pyrotechnic thrust*; paper section 2.3).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Impulse {
    /// Magnitude `F` (a force ≥ 0).
    pub force: Quantity,
    /// How long it acts, `Δt` (a time > 0).
    pub duration: Quantity,
    /// Angle from the body axis û; "0 deg" by default.
    #[serde(default)]
    pub angle: Option<Quantity>,
}

/// `model`: switches of the equations of motion.
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelOptions {
    /// Keep the `ṁ_a·Va` term (default true); false reproduces the paper's eq. (10).
    #[serde(default)]
    pub added_mass_rate_term: Option<bool>,
}

/// `solver`: the integrator's settings and limits, each with its default when absent
/// (docs/model.md, *Numerics*).
#[derive(Debug, Clone, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Solver {
    /// `"dopri5"` (default), `"tsit5"` or `"dop853"`.
    #[serde(default)]
    pub method: Option<String>,
    /// Relative tolerance of the local error estimate (1e-6 by default).
    #[serde(default)]
    pub rtol: Option<f64>,
    /// Absolute tolerance of the local error estimate, in m and m/s (1e-6 by default).
    #[serde(default)]
    pub atol: Option<f64>,
    /// Largest integration step (a time; 100 s by default).
    #[serde(default)]
    pub max_step: Option<Quantity>,
    /// Simulated-time limit: no impact by then is an error (a time; 7200 s by default).
    #[serde(default)]
    pub max_time: Option<Quantity>,
    /// Accepted-step limit over the flight (1 000 000 by default).
    #[serde(default)]
    pub max_steps: Option<u64>,
    /// Interval between trajectory rows (a time; 0.05 s by default).
    #[serde(default)]
    pub output_interval: Option<Quantity>,
}

/// Parse scenario text into a JSON value (syntax errors carry line and column).
///
/// Stricter than `serde_json` alone, for every JSON file paradyn reads (scenarios, batch
/// files with their dispersions): a UTF-8 byte-order mark at the start is skipped; a key
/// given twice in one object is refused naming the key and its path (serde_json would keep
/// the last silently); a number written with more than [`crate::units::MAX_NUMBER_CHARS`]
/// characters is refused naming its path; nesting deeper than 128 levels is a syntax error.
pub fn parse_json(text: &str) -> Result<Value> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let v: Value = serde_json::from_str(text).map_err(|e| Error::Syntax {
        line: e.line(),
        column: e.column(),
        message: strip_position(&e.to_string()),
    })?;
    check_tokens(text)?;
    Ok(v)
}

/// One open container of [`check_tokens`]'s walk.
enum Frame {
    /// An object: the keys seen so far, the current key, and whether a key comes next.
    Object {
        keys: std::collections::HashSet<String>,
        key: Option<String>,
        expect_key: bool,
    },
    /// An array and the index of its current element.
    Array { index: usize },
}

fn frame_path(stack: &[Frame]) -> String {
    let mut s = String::new();
    for f in stack {
        match f {
            Frame::Object { key: Some(k), .. } => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Frame::Object { key: None, .. } => {}
            Frame::Array { index } => s.push_str(&format!("[{index}]")),
        }
    }
    if s.is_empty() {
        "(top level)".into()
    } else {
        s
    }
}

/// Walk the tokens of text that is already known to be valid JSON (one linear pass): refuse
/// duplicate keys and overlong numbers, naming the field path.
fn check_tokens(text: &str) -> Result<()> {
    let b = text.as_bytes();
    let mut stack: Vec<Frame> = Vec::new();
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'"' => {
                let start = i;
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    i += if b[i] == b'\\' { 2 } else { 1 };
                }
                let raw = &text[start..(i + 1).min(text.len())];
                i += 1;
                if let Some(Frame::Object {
                    keys,
                    key,
                    expect_key: expect @ true,
                }) = stack.last_mut()
                {
                    // The key as the program sees it (escapes resolved).
                    let k: String = serde_json::from_str(raw).unwrap_or_else(|_| raw.to_string());
                    *expect = false;
                    let dup = !keys.insert(k.clone());
                    *key = Some(k.clone());
                    if dup {
                        return Err(Error::invalid(
                            frame_path(&stack),
                            format!("duplicate key {k:?}: each key may appear only once in an object"),
                        ));
                    }
                }
                continue;
            }
            b'{' => stack.push(Frame::Object {
                keys: Default::default(),
                key: None,
                expect_key: true,
            }),
            b'[' => stack.push(Frame::Array { index: 0 }),
            b'}' | b']' => {
                stack.pop();
            }
            b',' => match stack.last_mut() {
                Some(Frame::Object { expect_key, .. }) => *expect_key = true,
                Some(Frame::Array { index }) => *index += 1,
                None => {}
            },
            c if c == b'-' || c.is_ascii_digit() => {
                let start = i;
                while i < b.len()
                    && (b[i].is_ascii_digit() || matches!(b[i], b'+' | b'-' | b'.' | b'e' | b'E'))
                {
                    i += 1;
                }
                if i - start > crate::units::MAX_NUMBER_CHARS {
                    return Err(Error::invalid(
                        frame_path(&stack),
                        format!(
                            "a number of {} characters is too long (at most {})",
                            i - start,
                            crate::units::MAX_NUMBER_CHARS
                        ),
                    ));
                }
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    Ok(())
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
            Error::Invalid { path, message, .. } => {
                assert_eq!(path, "store.colour");
                assert!(message.contains("unknown field"), "{message}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn byte_order_mark_is_accepted() {
        let v = parse_json("\u{feff}{\"a\": 1}").unwrap();
        assert_eq!(v["a"], 1);
    }

    fn invalid(text: &str) -> (String, String) {
        match parse_json(text).unwrap_err() {
            Error::Invalid { path, message, .. } => (path, message),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn duplicate_keys_are_refused_with_their_path() {
        let (path, msg) = invalid(r#"{"store": {"mass": 1, "area": 2, "mass": 3}}"#);
        assert_eq!(path, "store.mass");
        assert!(msg.contains("duplicate key \"mass\""), "{msg}");
        let (path, _) = invalid(r#"{"parachutes": [{"name": "a"}, {"name": "b", "cd": 1, "name": "c"}]}"#);
        assert_eq!(path, "parachutes[1].name");
        let (path, _) = invalid(r#"{"a": 1, "a": 2}"#);
        assert_eq!(path, "a");
        // An escaped spelling of the same key is the same key.
        let (path, _) = invalid(r#"{"ab": 1, "\u0061b": 2}"#);
        assert_eq!(path, "ab");
        // Equal keys in different objects, and keys equal to string values, are fine.
        parse_json(r#"{"a": {"x": "a"}, "b": {"x": 1}, "c": ["x", "x"], "d": "a,\"x\":"}"#).unwrap();
    }

    #[test]
    fn overlong_numbers_are_refused_with_their_path() {
        let long = "1".repeat(101);
        let (path, msg) = invalid(&format!(r#"{{"wind": [{{"height": 0}}, {{"height": {long}}}]}}"#));
        assert_eq!(path, "wind[1].height");
        assert!(msg.contains("101 characters"), "{msg}");
        let ok = "1".repeat(100);
        parse_json(&format!(r#"{{"a": {ok}}}"#)).unwrap();
    }

    #[test]
    fn deep_nesting_is_a_syntax_error() {
        let deep = format!("{}{}", "[".repeat(10_000), "]".repeat(10_000));
        assert!(matches!(parse_json(&deep), Err(Error::Syntax { .. })));
    }

    #[test]
    fn truncated_json_has_line_and_column() {
        let e = parse_json("{\n  \"release\": {\n").unwrap_err();
        assert!(matches!(e, Error::Syntax { line: 3, .. }), "{e:?}");
    }
}
