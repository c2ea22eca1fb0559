//! Design constraints and their evaluation on a flight summary.
//!
//! Every constraint yields a *relative slack*: positive when it holds, negative when it is
//! violated, continuous in the design variables wherever the flight is (the deployment
//! constraint jumps where an event stops firing). The searches refine where the worst
//! relative slack comes near zero, the optimiser penalises its negative part.
//!
//! The full-opening constraints (on by default) ask that every canopy deployed and not
//! released before impact has finished filling (`τ = 1`) before impact, and — with
//! `min_full_open_height` > 0 — at or above that height. Their slacks stay continuous where a
//! canopy stops finishing: short of full opening they are extrapolated (the time still missing,
//! `t_s + t_f − t_impact`; that time times the descent rate at impact, for the height).
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::sync::Arc;

use paradyn_sim::model::{Action, Model};
use paradyn_sim::units::Dimension;
use paradyn_sim::Summary;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::error::{DesignError, Result};
use crate::quantity::{parse_range, parse_value};

/// Which impact velocity the limit applies to.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum ImpactVelocityKind {
    /// Ground-relative speed `|v|` at touchdown (includes wind drift): the default.
    #[default]
    Ground,
    /// Rate of descent `−vh` at touchdown.
    Vertical,
}

impl ImpactVelocityKind {
    /// Words used in every output.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Ground => "ground-relative speed",
            Self::Vertical => "vertical component (rate of descent)",
        }
    }

    /// The impact velocity of this kind (m/s).
    pub fn of(self, s: &Summary) -> f64 {
        match self {
            Self::Ground => s.impact.velocity,
            Self::Vertical => s.impact.descent_rate,
        }
    }
}

/// A limit on the peak opening load of one parachute.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OpeningLoadLimit {
    /// The parachute's name.
    pub parachute: String,
    /// Largest allowed peak opening load (N).
    pub limit: f64,
}

/// The design constraints. An absent limit is not checked.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Constraints {
    /// Largest allowed impact velocity (m/s), of kind `impact_velocity`.
    pub max_impact_velocity: Option<f64>,
    /// Which impact velocity `max_impact_velocity` limits.
    pub impact_velocity: ImpactVelocityKind,
    /// Per-parachute peak opening load limits.
    pub max_opening_load: Vec<OpeningLoadLimit>,
    /// Largest allowed peak load factor `|a − g|/g` (g).
    pub max_load_factor: Option<f64>,
    /// Every deployment of the sequence must fire and start filling before impact (default true).
    pub require_deployments: bool,
    /// Every canopy deployed and not released before impact must be fully open (`τ = 1`)
    /// before impact (default true).
    pub require_full_open: bool,
    /// Every such canopy must be fully open at or above this height above ground (m; default 0:
    /// no row of its own, `require_full_open` is the same condition). A positive value needs
    /// `require_full_open`.
    pub min_full_open_height: f64,
}

impl Default for Constraints {
    fn default() -> Self {
        Self {
            max_impact_velocity: None,
            impact_velocity: ImpactVelocityKind::Ground,
            max_opening_load: Vec::new(),
            max_load_factor: None,
            require_deployments: true,
            require_full_open: true,
            min_full_open_height: 0.0,
        }
    }
}

impl Constraints {
    /// Check the limits against the model: known parachute names, positive finite limits.
    pub fn check(&self, model: &Model) -> Result<()> {
        let pos = |x: f64, path: &str| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(DesignError::invalid(
                    path,
                    format!("must be positive and finite, found {x}"),
                ))
            }
        };
        if let Some(v) = self.max_impact_velocity {
            pos(v, "max_impact_velocity")?;
        }
        if let Some(n) = self.max_load_factor {
            pos(n, "max_load_factor")?;
        }
        let h = self.min_full_open_height;
        if !(h.is_finite() && h >= 0.0) {
            return Err(DesignError::invalid(
                "min_full_open_height",
                format!("must be a finite height ≥ 0 m, found {h} m"),
            ));
        }
        if h > 0.0 && !self.require_full_open {
            return Err(DesignError::invalid(
                "min_full_open_height",
                format!(
                    "{h} m asks for canopies fully open above that height, which contradicts \
                     not requiring full opening (drop one of the two)"
                ),
            ));
        }
        for (i, l) in self.max_opening_load.iter().enumerate() {
            if model.parachute_index(&l.parachute).is_none() {
                let names: Vec<&str> = model.parachutes().iter().map(|p| p.name.as_str()).collect();
                return Err(DesignError::invalid(
                    format!("max_opening_load.{}", l.parachute),
                    format!(
                        "no parachute named {:?} (parachutes: {})",
                        l.parachute,
                        names.join(", ")
                    ),
                ));
            }
            if self.max_opening_load[..i]
                .iter()
                .any(|o| o.parachute == l.parachute)
            {
                return Err(DesignError::invalid(
                    format!("max_opening_load.{}", l.parachute),
                    "given twice",
                ));
            }
            pos(l.limit, &format!("max_opening_load.{}", l.parachute))?;
        }
        Ok(())
    }

    /// The one way to build the constraints of a run: the scenario's `design` section with
    /// `overrides` (a front end's flags, a batch's limits) laid over it
    /// ([`DesignSection::overlay`]), the defaults for absent fields, checked against `model`.
    /// Errors name the field (`max_opening_load.main`, `min_full_open_height`).
    pub fn from_section(model: &Model, section: &DesignSection, overrides: &DesignSection) -> Result<Self> {
        let c = section.overlay(overrides).constraints();
        c.check(model)?;
        Ok(c)
    }

    /// True when nothing but (possibly) the deployments is constrained.
    pub fn has_limits(&self) -> bool {
        self.max_impact_velocity.is_some()
            || !self.max_opening_load.is_empty()
            || self.max_load_factor.is_some()
    }
}

/// What a constraint limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ConstraintKind {
    /// The impact velocity (m/s) against `max_impact_velocity`.
    ImpactVelocity,
    /// A parachute's peak opening load (N) against its `max_opening_load`.
    OpeningLoad,
    /// The peak load factor (g) against `max_load_factor`.
    LoadFactor,
    /// A deployment must fire and its canopy start filling before impact.
    Deployment,
    /// A deployed canopy must be fully open before impact (slack: seconds before impact).
    FullOpen,
    /// A deployed canopy must be fully open at or above a height (slack: metres above it).
    FullOpenHeight,
}

/// One constraint evaluated on one flight.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConstraintValue {
    /// `impact velocity (ground-relative speed)`, `opening load drag`, `load factor`,
    /// `deployment drag`, `full open drag`, `full-open height drag`.
    pub name: Name,
    /// What it limits.
    pub kind: ConstraintKind,
    /// The flown value in `unit`: speed (m/s), peak load (N), load factor (g); for a
    /// deployment the time from fill start to impact (s); for full opening the time from the
    /// end of filling to impact (s, negative: the time still missing at impact); for the
    /// full-open height the height at the end of filling (m). `None`: the chute never
    /// deployed, (for a deployment) its event never fired, or (for the height) the canopy
    /// never finished filling.
    pub value: Option<f64>,
    /// The limit in `unit` (0 s for a deployment and for full opening: lower bounds; the
    /// least height for the full-open height).
    pub limit: f64,
    /// The unit of `value`, `limit` and `slack` (`m/s`, `N`, `g`, `s`, `m`).
    pub unit: &'static str,
    /// Distance to the limit in `unit`, positive when the constraint holds (for a canopy short
    /// of full opening: extrapolated, see the module doc).
    pub slack: Option<f64>,
    /// Slack over the limit (for a deployment and full opening: in seconds; −1 when the event
    /// never fired).
    pub relative_slack: f64,
    /// The constraint holds.
    pub satisfied: bool,
    /// Set by the optimiser: the constraint is active at the optimum (relative slack < 1e-3).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub active: bool,
}

/// All constraints evaluated on one flight.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// Every constraint holds.
    pub feasible: bool,
    /// The smallest relative slack (positive when feasible); +1 when nothing is constrained.
    pub worst_slack: f64,
    /// Every constraint, in order: impact velocity, opening loads, load factor, deployments, full opening.
    pub values: Vec<ConstraintValue>,
}

impl Evaluation {
    /// Names of the violated constraints.
    pub fn violated(&self) -> Vec<String> {
        self.values
            .iter()
            .filter(|v| !v.satisfied)
            .map(|v| v.name.to_string())
            .collect()
    }

    /// The constraint with the smallest relative slack.
    pub fn worst(&self) -> Option<&ConstraintValue> {
        self.values
            .iter()
            .min_by(|a, b| a.relative_slack.total_cmp(&b.relative_slack))
    }

    /// Sum of the negative parts of the relative slacks (0 when feasible).
    pub fn violation(&self) -> f64 {
        self.values.iter().map(|v| (-v.relative_slack).max(0.0)).sum()
    }
}

/// The name of a constraint row: shared text, so that a flight's rows, and what a study
/// keeps of them, copy a pointer instead of formatting and allocating a `String` per row
/// (issue 12: a Monte Carlo flies millions of flights with the same few rows). Reads as a
/// `str` (`Deref`, `Display`, comparisons with `&str`); serialised as its text.
#[derive(Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Name(Arc<str>);

impl Name {
    /// The text.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl std::ops::Deref for Name {
    type Target = str;
    fn deref(&self) -> &str {
        &self.0
    }
}

impl AsRef<str> for Name {
    fn as_ref(&self) -> &str {
        &self.0
    }
}

impl std::borrow::Borrow<str> for Name {
    fn borrow(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Display for Name {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(&self.0)
    }
}

impl std::fmt::Debug for Name {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Debug::fmt(&*self.0, f)
    }
}

impl From<&str> for Name {
    fn from(s: &str) -> Self {
        Self(s.into())
    }
}

impl From<String> for Name {
    fn from(s: String) -> Self {
        Self(s.into())
    }
}

impl PartialEq<str> for Name {
    fn eq(&self, other: &str) -> bool {
        *self.0 == *other
    }
}

impl PartialEq<&str> for Name {
    fn eq(&self, other: &&str) -> bool {
        *self.0 == **other
    }
}

impl PartialEq<String> for Name {
    fn eq(&self, other: &String) -> bool {
        *self.0 == **other
    }
}

impl Serialize for Name {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&self.0)
    }
}

impl<'de> Deserialize<'de> for Name {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        String::deserialize(d).map(Self::from)
    }
}

/// The kinds of constraint rows, by the words of their names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Row {
    ImpactGround,
    ImpactVertical,
    LoadFactor,
    OpeningLoad,
    Deployment,
    FullOpen,
    FullOpenHeight,
}

/// Parachutes whose row names [`Row::name`] keeps (a larger index is formatted every time).
const NAMED_CHUTES: usize = 16;

/// A kept row name and the parachute name it was made for.
type Kept = Option<(Box<str>, Name)>;

thread_local! {
    /// The row names made on this thread: slot `row` for the rows without a parachute, slot
    /// `3 + 4·chute + kind` for a parachute's, each with the parachute name it was made for.
    /// Bounded ([`NAMED_CHUTES`]); a slot made for another model's parachute is made again.
    static NAMES: RefCell<Vec<Kept>> = const { RefCell::new(Vec::new()) };
}

impl Row {
    /// The name of this row for parachute `chute` named `chute_name` (ignored by the rows
    /// without a parachute): the same text on every call, made once per thread and
    /// parachute, then shared.
    fn name(self, chute: usize, chute_name: &str) -> Name {
        let (slot, chute_name) = match self {
            Row::ImpactGround => (0, ""),
            Row::ImpactVertical => (1, ""),
            Row::LoadFactor => (2, ""),
            Row::OpeningLoad | Row::Deployment | Row::FullOpen | Row::FullOpenHeight
                if chute >= NAMED_CHUTES =>
            {
                return self.text(chute_name).into();
            }
            Row::OpeningLoad => (3 + 4 * chute, chute_name),
            Row::Deployment => (4 + 4 * chute, chute_name),
            Row::FullOpen => (5 + 4 * chute, chute_name),
            Row::FullOpenHeight => (6 + 4 * chute, chute_name),
        };
        NAMES.with(|names| {
            let mut names = names.borrow_mut();
            if names.len() <= slot {
                names.resize(slot + 1, None);
            }
            match &names[slot] {
                Some((made_for, name)) if **made_for == *chute_name => name.clone(),
                _ => {
                    let name = Name::from(self.text(chute_name));
                    names[slot] = Some((chute_name.into(), name.clone()));
                    name
                }
            }
        })
    }

    /// The text of the name (see [`ConstraintValue::name`]).
    fn text(self, chute_name: &str) -> String {
        match self {
            Row::ImpactGround => format!("impact velocity ({})", ImpactVelocityKind::Ground.describe()),
            Row::ImpactVertical => format!("impact velocity ({})", ImpactVelocityKind::Vertical.describe()),
            Row::LoadFactor => "load factor".into(),
            Row::OpeningLoad => format!("opening load {chute_name}"),
            Row::Deployment => format!("deployment {chute_name}"),
            Row::FullOpen => format!("full open {chute_name}"),
            Row::FullOpenHeight => format!("full-open height {chute_name}"),
        }
    }
}

/// Relative slack of a deployment whose event never fired.
pub const NOT_FIRED_SLACK: f64 = -1.0;

/// Evaluate `c` on the flight `s` of `model`.
pub fn evaluate(model: &Model, s: &Summary, c: &Constraints) -> Evaluation {
    // Rows: impact velocity, opening loads, load factor, up to three per deployment (room
    // for all, so the rows never grow: evaluate is on the designer's hot path).
    let actions = model.events().iter().map(|ev| ev.actions.len()).sum::<usize>();
    let mut values = Vec::with_capacity(2 + c.max_opening_load.len() + 3 * actions);
    if let Some(limit) = c.max_impact_velocity {
        let v = c.impact_velocity.of(s);
        let which = match c.impact_velocity {
            ImpactVelocityKind::Ground => Row::ImpactGround,
            ImpactVelocityKind::Vertical => Row::ImpactVertical,
        };
        values.push(upper(
            which.name(0, ""),
            ConstraintKind::ImpactVelocity,
            Some(v),
            limit,
            "m/s",
        ));
    }
    for l in &c.max_opening_load {
        let chute = s.parachutes.iter().position(|p| p.name == l.parachute);
        let load = chute.and_then(|i| s.parachutes[i].peak_load);
        values.push(upper(
            Row::OpeningLoad.name(chute.unwrap_or(usize::MAX), &l.parachute),
            ConstraintKind::OpeningLoad,
            load,
            l.limit,
            "N",
        ));
    }
    if let Some(limit) = c.max_load_factor {
        values.push(upper(
            Row::LoadFactor.name(0, ""),
            ConstraintKind::LoadFactor,
            Some(s.peak_load_factor),
            limit,
            "g",
        ));
    }
    // Every deployment of the sequence, in order: (parachute, line-stretch delay). A closure
    // (not a Vec): evaluate is on the designer's hot path.
    let deployments = || {
        model
            .events()
            .iter()
            .flat_map(|ev| ev.actions.iter())
            .filter_map(|act| match *act {
                Action::Deploy {
                    parachute,
                    line_stretch_delay,
                } => Some((parachute, line_stretch_delay)),
                _ => None,
            })
    };
    if c.require_deployments {
        for (parachute, line_stretch_delay) in deployments() {
            values.push(deployment(model, s, parachute, line_stretch_delay));
        }
    }
    if c.require_full_open {
        for (parachute, line_stretch_delay) in deployments() {
            full_open(&mut values, model, s, parachute, line_stretch_delay, c);
        }
    }
    let worst_slack = values
        .iter()
        .map(|v| v.relative_slack)
        .fold(f64::INFINITY, f64::min)
        .min(1.0);
    Evaluation {
        feasible: values.iter().all(|v| v.satisfied),
        worst_slack,
        values,
    }
}

fn upper(
    name: Name,
    kind: ConstraintKind,
    value: Option<f64>,
    limit: f64,
    unit: &'static str,
) -> ConstraintValue {
    // A chute that never opened carries no load: the load limit holds (its deployment
    // constraint, if required, reports the failure).
    let v = value.unwrap_or(0.0);
    let slack = limit - v;
    ConstraintValue {
        name,
        kind,
        value,
        limit,
        unit,
        slack: Some(slack),
        relative_slack: slack / limit,
        satisfied: v <= limit,
        active: false,
    }
}

fn deployment(model: &Model, s: &Summary, chute: usize, line_stretch_delay: f64) -> ConstraintValue {
    let name = Row::Deployment.name(chute, &model.parachutes()[chute].name);
    let rep = s.parachutes.get(chute);
    let t_impact = s.impact.time;
    let fill_start = rep.and_then(|r| {
        r.fill_start_time
            .or_else(|| r.deploy_time.map(|td| td + line_stretch_delay))
    });
    let (value, rel, ok) = match fill_start {
        Some(ts) => {
            let d = t_impact - ts;
            (Some(d), d, d > 0.0)
        }
        None => (None, NOT_FIRED_SLACK, false),
    };
    ConstraintValue {
        name,
        kind: ConstraintKind::Deployment,
        value,
        limit: 0.0,
        unit: "s",
        slack: value,
        relative_slack: rel,
        satisfied: ok,
        active: false,
    }
}

/// Append the full-opening rows of one deployed canopy to `out`: none when its event never
/// fired (the deployment row reports that) or it was released before impact.
fn full_open(
    out: &mut Vec<ConstraintValue>,
    model: &Model,
    s: &Summary,
    chute: usize,
    line_stretch_delay: f64,
    c: &Constraints,
) {
    let p = &model.parachutes()[chute];
    let Some(rep) = s.parachutes.get(chute) else {
        return;
    };
    let t_impact = s.impact.time;
    if rep.release_time.is_some_and(|tr| tr <= t_impact) {
        return;
    }
    // Time from the end of filling to impact: negative (the time still missing) when the
    // canopy did not finish. A fill that never started is extrapolated with the fill time
    // the canopy would have had at the impact air speed, so the slack is continuous where
    // the fill start crosses impact.
    let margin = match (rep.full_open_time, rep.fill_start_time, rep.fill_time) {
        (Some(t_open), _, _) => t_impact - t_open,
        (None, Some(ts), Some(tf)) => t_impact - (ts + tf),
        _ => match rep.deploy_time {
            Some(td) => {
                let ts = td + line_stretch_delay;
                let tf = if s.impact.air_speed > 0.0 {
                    p.filling.fill_time(p.area, s.impact.air_speed)
                } else {
                    0.0
                };
                t_impact - (ts + tf)
            }
            None => return,
        },
    };
    let open = rep.full_open_time.is_some_and(|t| t <= t_impact);
    out.push(ConstraintValue {
        name: Row::FullOpen.name(chute, &p.name),
        kind: ConstraintKind::FullOpen,
        value: Some(margin),
        limit: 0.0,
        unit: "s",
        slack: Some(margin),
        relative_slack: margin,
        satisfied: open && margin >= 0.0,
        active: false,
    });
    let h_min = c.min_full_open_height;
    if h_min > 0.0 {
        // Short of full opening, the height is extrapolated below ground with the descent
        // rate at impact (continuous where the end of filling crosses impact).
        let (value, h) = match rep.full_open_altitude {
            Some(h) if open => (Some(h), h),
            _ => (None, s.impact.descent_rate.max(0.0) * margin.min(0.0)),
        };
        let slack = h - h_min;
        out.push(ConstraintValue {
            name: Row::FullOpenHeight.name(chute, &p.name),
            kind: ConstraintKind::FullOpenHeight,
            value,
            limit: h_min,
            unit: "m",
            slack: Some(slack),
            relative_slack: slack / h_min,
            satisfied: value.is_some() && slack >= 0.0,
            active: false,
        });
    }
}

/// The `design` section of a scenario, as validated. Every field is optional; command-line
/// flags win over it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DesignSection {
    /// Largest impact velocity (m/s).
    pub max_impact_velocity: Option<f64>,
    /// Which impact velocity is limited (default ground-relative).
    pub impact_velocity: Option<ImpactVelocityKind>,
    /// Per-parachute peak opening load limits (N).
    pub max_opening_load: Vec<OpeningLoadLimit>,
    /// Largest peak load factor (g).
    pub max_load_factor: Option<f64>,
    /// Every deployment must fire and start filling before impact (default true).
    pub require_deployments: Option<bool>,
    /// Every deployed canopy must be fully open before impact (default true).
    pub require_full_open: Option<bool>,
    /// Least height above ground at which every canopy is fully open (m).
    pub min_full_open_height: Option<f64>,
    /// Release-altitude search range (m).
    pub altitude_range: Option<(f64, f64)>,
    /// Search tolerance on the altitude (m).
    pub tolerance: Option<f64>,
}

/// The `design` section of a scenario (also a batch's `limits`): the design limits.
#[derive(Debug, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(rename = "DesignSection")]
struct RawDesign {
    #[serde(default)]
    max_impact_velocity: Option<Value>,
    #[serde(default)]
    impact_velocity: Option<ImpactVelocityKind>,
    #[serde(default)]
    max_opening_load: Option<BTreeMap<String, Value>>,
    #[serde(default)]
    max_load_factor: Option<f64>,
    #[serde(default)]
    require_deployments: Option<bool>,
    #[serde(default)]
    require_full_open: Option<bool>,
    #[serde(default)]
    min_full_open_height: Option<Value>,
    #[serde(default)]
    altitude_range: Option<String>,
    #[serde(default)]
    tolerance: Option<Value>,
}

/// The JSON Schema of the `design` section (a `$ref` into `generator`'s definitions).
pub fn design_section_schema(generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
    generator.subschema_for::<RawDesign>()
}

impl DesignSection {
    /// Read the scenario's `design` section (the JSON value of the `design` key). Errors name
    /// the field as `design.max_opening_load.drag`.
    ///
    /// ```json
    /// "design": {"max_impact_velocity": "7 m/s", "impact_velocity": "ground",
    ///            "max_opening_load": {"drag": "45 kN"}, "max_load_factor": 60,
    ///            "require_deployments": true, "require_full_open": true,
    ///            "min_full_open_height": "0 m", "altitude_range": "10 m..5000 m", "tolerance": "1 cm"}
    /// ```
    pub fn from_value(v: &Value, model: &Model) -> Result<Self> {
        let raw: RawDesign = serde_path_to_error::deserialize(v.clone()).map_err(|e| {
            let p = e.path().to_string();
            let path = if p == "." {
                "design".to_string()
            } else {
                format!("design.{p}")
            };
            let msg = e.inner().to_string();
            let msg = match msg.rfind(" at line ") {
                Some(i) => msg[..i].to_string(),
                None => msg,
            };
            DesignError::invalid(path, msg)
        })?;
        let mut out = DesignSection {
            impact_velocity: raw.impact_velocity,
            require_deployments: raw.require_deployments,
            require_full_open: raw.require_full_open,
            ..Default::default()
        };
        if let Some(v) = &raw.min_full_open_height {
            out.min_full_open_height =
                Some(parse_value(v, Dimension::Length, "design.min_full_open_height")?);
        }
        if let Some(v) = &raw.max_impact_velocity {
            out.max_impact_velocity =
                Some(parse_value(v, Dimension::Velocity, "design.max_impact_velocity")?);
        }
        if let Some(map) = &raw.max_opening_load {
            for (name, q) in map {
                let path = format!("design.max_opening_load.{name}");
                if model.parachute_index(name).is_none() {
                    let names: Vec<&str> = model.parachutes().iter().map(|p| p.name.as_str()).collect();
                    return Err(DesignError::invalid(
                        path,
                        format!("no parachute named {name:?} (parachutes: {})", names.join(", ")),
                    ));
                }
                out.max_opening_load.push(OpeningLoadLimit {
                    parachute: name.clone(),
                    limit: parse_value(q, Dimension::Force, &path)?,
                });
            }
        }
        out.max_load_factor = raw.max_load_factor;
        if let Some(r) = &raw.altitude_range {
            out.altitude_range = Some(parse_range(r, Dimension::Length, "design.altitude_range")?);
        }
        if let Some(t) = &raw.tolerance {
            out.tolerance = Some(parse_value(t, Dimension::Length, "design.tolerance")?);
        }
        Constraints::from_section(model, &out, &DesignSection::default()).map_err(|e| match e {
            DesignError::Invalid { path, message } => DesignError::invalid(format!("design.{path}"), message),
            other => other,
        })?;
        Ok(out)
    }

    /// This section with `over` laid over it: every field `over` gives wins; for
    /// `max_opening_load`, per parachute (the other parachutes' limits stay, in order).
    pub fn overlay(&self, over: &DesignSection) -> DesignSection {
        let mut loads = self.max_opening_load.clone();
        for l in &over.max_opening_load {
            loads.retain(|o| o.parachute != l.parachute);
            loads.push(l.clone());
        }
        DesignSection {
            max_impact_velocity: over.max_impact_velocity.or(self.max_impact_velocity),
            impact_velocity: over.impact_velocity.or(self.impact_velocity),
            max_opening_load: loads,
            max_load_factor: over.max_load_factor.or(self.max_load_factor),
            require_deployments: over.require_deployments.or(self.require_deployments),
            require_full_open: over.require_full_open.or(self.require_full_open),
            min_full_open_height: over.min_full_open_height.or(self.min_full_open_height),
            altitude_range: over.altitude_range.or(self.altitude_range),
            tolerance: over.tolerance.or(self.tolerance),
        }
    }

    /// The constraints of this section with the defaults for absent fields (unchecked: see
    /// [`Constraints::from_section`]).
    pub fn constraints(&self) -> Constraints {
        let d = Constraints::default();
        Constraints {
            max_impact_velocity: self.max_impact_velocity,
            impact_velocity: self.impact_velocity.unwrap_or_default(),
            max_opening_load: self.max_opening_load.clone(),
            max_load_factor: self.max_load_factor,
            require_deployments: self.require_deployments.unwrap_or(d.require_deployments),
            require_full_open: self.require_full_open.unwrap_or(d.require_full_open),
            min_full_open_height: self.min_full_open_height.unwrap_or(d.min_full_open_height),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(parachute: &str, limit: f64) -> OpeningLoadLimit {
        OpeningLoadLimit {
            parachute: parachute.into(),
            limit,
        }
    }

    /// A row's name is its words and the parachute's name, whichever model asked before on
    /// this thread (a slot made for another parachute name is made again), shared between
    /// calls, and right beyond the parachutes it keeps.
    #[test]
    fn row_names_are_the_words_and_shared() {
        let cases = [
            (Row::ImpactGround, "impact velocity (ground-relative speed)"),
            (
                Row::ImpactVertical,
                "impact velocity (vertical component (rate of descent))",
            ),
            (Row::LoadFactor, "load factor"),
            (Row::OpeningLoad, "opening load "),
            (Row::Deployment, "deployment "),
            (Row::FullOpen, "full open "),
            (Row::FullOpenHeight, "full-open height "),
        ];
        for chute in [0, 1, NAMED_CHUTES - 1, NAMED_CHUTES, usize::MAX] {
            for chute_name in ["drag", "main", "drag", "pilot chute 2", ""] {
                for (row, words) in cases {
                    let with_chute =
                        !matches!(row, Row::ImpactGround | Row::ImpactVertical | Row::LoadFactor);
                    let want = if with_chute {
                        format!("{words}{chute_name}")
                    } else {
                        words.to_string()
                    };
                    let a = row.name(chute, chute_name);
                    let b = row.name(chute, chute_name);
                    assert_eq!(a, want.as_str());
                    assert_eq!(b, want);
                    assert_eq!(
                        Arc::ptr_eq(&a.0, &b.0),
                        chute < NAMED_CHUTES || !with_chute,
                        "{want}: shared when kept"
                    );
                }
            }
        }
    }

    /// A name prints, pads, debugs and serialises as its text does.
    #[test]
    fn a_name_reads_as_its_text() {
        let text = "full open \"main\"";
        let n = Name::from(text);
        assert_eq!(
            format!("{n}|{n:>20}|{n:<20}|"),
            format!("{text}|{text:>20}|{text:<20}|")
        );
        assert_eq!(format!("{n:?}"), format!("{text:?}"));
        assert_eq!(
            serde_json::to_string(&n).unwrap(),
            serde_json::to_string(text).unwrap()
        );
        let back: Name = serde_json::from_str(&serde_json::to_string(&n).unwrap()).unwrap();
        assert_eq!(back, n);
        assert_eq!(&*n, text);
        let owned = String::from(text);
        assert!(n == text && n == owned && n.as_str() == text);
    }

    #[test]
    fn overrides_win_field_by_field_and_per_parachute() {
        let section = DesignSection {
            max_impact_velocity: Some(7.0),
            max_opening_load: vec![load("drag", 45_000.0), load("pilot", 5_000.0)],
            require_full_open: Some(false),
            tolerance: Some(0.01),
            ..DesignSection::default()
        };
        let over = DesignSection {
            max_load_factor: Some(60.0),
            max_opening_load: vec![load("drag", 40_000.0)],
            require_full_open: Some(true),
            ..DesignSection::default()
        };
        let m = section.overlay(&over);
        assert_eq!(m.max_impact_velocity, Some(7.0));
        assert_eq!(m.max_load_factor, Some(60.0));
        assert_eq!(m.require_full_open, Some(true));
        assert_eq!(m.tolerance, Some(0.01));
        // The overridden parachute's limit replaces its own, after the others (as a flag does).
        assert_eq!(
            m.max_opening_load,
            vec![load("pilot", 5_000.0), load("drag", 40_000.0)]
        );
        let c = m.constraints();
        assert!(c.require_deployments, "absent: the default");
        assert_eq!(c.min_full_open_height, 0.0);
    }
}
