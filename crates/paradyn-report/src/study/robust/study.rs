//! The `robust-optimize` batch study, and the dispersion files of `design --dispersions`.
use paradyn_design::quantity::{parse_range, parse_value};
use paradyn_design::{DesignSection, Variable};
use paradyn_sim::units::Dimension;
use paradyn_sim::Model;
use serde::Deserialize;
use serde_json::Value;

use super::{optimize, Evaluated, Problem, RobustObjective, RobustOptions, RobustResult};
use crate::error::{Error, Result};
use crate::spec::{dispersions_from_value, Dispersion, RobustSpec, Study};
use crate::study::Output;
use crate::table::{fmt_num, Cell, Table};

/// The dispersions of a `--dispersions` file, resolved on `model`. The
/// file is one of: a list of dispersions (as a Monte Carlo study's `dispersions`); an object
/// whose only field is `dispersions`; a batch file (an object with `studies`), whose first
/// `monte-carlo` study gives them (its `set` overrides are not applied). Errors name the
/// field path inside the file.
pub fn dispersions_of_file(v: &Value, model: &Model) -> Result<Vec<Dispersion>> {
    let list = match v {
        Value::Array(_) => return dispersions_from_value(v, "(top level)", model),
        Value::Object(o) if o.contains_key("studies") => {
            let studies = o
                .get("studies")
                .and_then(Value::as_array)
                .ok_or_else(|| Error::invalid("studies", "expected a list of studies"))?;
            let (k, st) = studies
                .iter()
                .enumerate()
                .find(|(_, s)| s.get("kind").and_then(Value::as_str) == Some("monte-carlo"))
                .ok_or_else(|| {
                    Error::invalid(
                        "studies",
                        "no study of kind \"monte-carlo\" to take the dispersions from",
                    )
                })?;
            let at = format!("studies[{k}].dispersions");
            let d = st
                .get("dispersions")
                .ok_or_else(|| Error::invalid(&at, "missing (the list of dispersions)"))?;
            return dispersions_from_value(d, &at, model);
        }
        Value::Object(o) => {
            if let Some(k) = o.keys().find(|k| *k != "dispersions") {
                return Err(Error::invalid(
                    k.as_str(),
                    "unknown field (an object here has only \"dispersions\"; a batch file has \"studies\")",
                ));
            }
            o.get("dispersions")
                .ok_or_else(|| Error::invalid("dispersions", "missing (the list of dispersions)"))?
        }
        _ => {
            return Err(Error::invalid(
                "(top level)",
                "expected a list of dispersions, an object with a \"dispersions\" field, or a batch file with a monte-carlo study",
            ))
        }
    };
    dispersions_from_value(list, "dispersions", model)
}

/// A `robust-optimize` study as written, without `name`, `kind`, `set` and `limits` (read by
/// the batch for every kind): the fields of `optimize` plus the robust ones.
#[derive(Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
struct RobustFile {
    /// `["sequence.timer1.trigger.time=3 s..12 s", ..]`.
    vary: Vec<String>,
    /// `min-altitude` (default), `opening-load` or `impact-velocity`.
    #[serde(default)]
    objective: Option<String>,
    #[serde(default)]
    starts: Option<usize>,
    #[serde(default)]
    max_iters: Option<u64>,
    #[serde(default)]
    seed: Option<u64>,
    probability: f64,
    #[serde(default)]
    confidence: Option<f64>,
    #[serde(default)]
    samples: Option<usize>,
    #[serde(default)]
    search_samples: Option<usize>,
    /// The list of dispersions, as a Monte Carlo study's.
    #[schemars(with = "Vec<crate::spec::DispersionFile>")]
    dispersions: Value,
    /// Release heights searched per sample, `"50 m..1500 m"`.
    #[serde(default)]
    range: Option<String>,
    #[serde(default)]
    tolerance: Option<Value>,
    #[serde(default)]
    max_flights: Option<u64>,
    #[serde(default)]
    fixed_canopy_mass: Option<bool>,
}

/// The JSON Schema of a `robust-optimize` study's own fields (for `paradyn schema --batch`).
pub(crate) fn robust_file_schema(g: &mut schemars::SchemaGenerator) -> schemars::Schema {
    <RobustFile as schemars::JsonSchema>::json_schema(g)
}

/// A study's robust problem, resolved.
struct Resolved {
    variables: Vec<Variable>,
    dispersions: Vec<Dispersion>,
    options: RobustOptions,
}

fn resolve(st: &Study, options: &Value, section: &DesignSection) -> Result<Resolved> {
    let at = |f: &str| format!("study {}.{f}", st.name);
    let f: RobustFile = serde_path_to_error::deserialize(options.clone()).map_err(|e| {
        let inner = e.path().to_string();
        let path = if inner == "." {
            format!("study {}", st.name)
        } else {
            at(&inner)
        };
        Error::invalid(path, e.into_inner().to_string())
    })?;
    let variables = f
        .vary
        .iter()
        .map(|s| Variable::parse(&st.model, s))
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(|e| Error::invalid(at("vary"), e.to_string()))?;
    let objective = match f.objective.as_deref() {
        None | Some("min-altitude") => RobustObjective::MinAltitude,
        Some("opening-load") => RobustObjective::OpeningLoad,
        Some("impact-velocity") => RobustObjective::ImpactVelocity,
        Some(other) => {
            return Err(Error::invalid(
                at("objective"),
                format!("{other:?}: expected min-altitude, opening-load or impact-velocity"),
            ))
        }
    };
    let dispersions = dispersions_from_value(&f.dispersions, &at("dispersions"), &st.model)?;
    let d = RobustOptions::default();
    let design = |e: paradyn_design::DesignError| Error::invalid(at("range"), e.to_string());
    let range = match (&f.range, section.altitude_range) {
        (Some(r), _) => parse_range(r, Dimension::Length, &at("range")).map_err(design)?,
        (None, Some(r)) => r,
        (None, None) => (
            d.range.0,
            d.range.1.min(st.model.atmosphere().max_release_height()),
        ),
    };
    let tolerance = match &f.tolerance {
        Some(t) => parse_value(t, Dimension::Length, &at("tolerance"))
            .map_err(|e| Error::invalid(at("tolerance"), e.to_string()))?,
        None => section.tolerance.unwrap_or(d.tolerance),
    };
    let options = RobustOptions {
        objective,
        probability: f.probability,
        confidence: f.confidence.unwrap_or(d.confidence),
        samples: f.samples.unwrap_or(d.samples),
        search_samples: f.search_samples.unwrap_or(d.search_samples),
        seed: f.seed.unwrap_or(d.seed),
        range,
        tolerance,
        starts: f.starts.unwrap_or(d.starts),
        max_iters: f.max_iters.unwrap_or(d.max_iters),
        max_flights: f.max_flights.unwrap_or(d.max_flights),
        fixed_canopy_mass: f.fixed_canopy_mass.unwrap_or(d.fixed_canopy_mass),
        ..d
    };
    options.check().map_err(|e| match e {
        Error::Invalid { path, message } => Error::invalid(at(&path), message),
        other => other,
    })?;
    Ok(Resolved {
        variables,
        dispersions,
        options,
    })
}

/// Check a `robust-optimize` study without running it.
pub fn validate(st: &Study, options: &Value) -> Result<()> {
    resolve(st, options, &DesignSection::default()).map(|_| ())
}

/// Run a `robust-optimize` study: the optimum, its verification and the search's cost.
pub fn run(st: &Study, spec: &RobustSpec) -> Result<Output> {
    let r = resolve(st, &spec.options, &spec.design_section)?;
    let problem = Problem {
        model: &st.model,
        limits: &st.limits,
        variables: &r.variables,
        dispersions: &r.dispersions,
        options: &r.options,
    };
    let res = optimize(&problem, &|_| {}).map_err(|e| match e {
        Error::Failed { message, .. } => Error::failed(&st.name, message),
        other => other,
    })?;
    Ok(Output {
        summary: serde_json::to_value(&res).map_err(|e| Error::failed(&st.name, e))?,
        findings: vec![finding(&res)],
        tables: vec![table(&st.name, &res)],
        ..Output::default()
    })
}

/// A table cell and its unit: the number, or in words why there is none (then no unit).
fn shown(x: f64, r: &RobustResult) -> (Cell, &'static str) {
    if x.is_finite() {
        (Cell::Num(x), r.unit)
    } else {
        let words = match r.objective {
            RobustObjective::MinAltitude => {
                format!("none: no height up to {} m", fmt_num(r.options.range.1))
            }
            _ => "none: too many samples break a limit".into(),
        };
        (Cell::Text(words), "")
    }
}

/// Why candidate `e` has no bound (its bound is `+∞`), in words: for the minimum firing
/// height, `no height up to 1500 m meets the limits with probability 0.99 on these samples
/// (312 of 1000 have none; the bound allows at most 4)`; for a quantity at the scenario's
/// release height, how many samples break a limit there.
pub fn no_bound_words(e: &Evaluated, r: &RobustResult) -> String {
    let n = e.per_sample.len();
    let allowed = n.saturating_sub(e.rank);
    let k = e.samples_without;
    match r.objective {
        RobustObjective::MinAltitude => format!(
            "no height up to {} m meets the limits with probability {} on these samples \
             ({k} of {n} have none; the bound allows at most {allowed})",
            fmt_num(r.options.range.1),
            r.probability
        ),
        _ => format!(
            "no bound: {k} of {n} samples break a limit at the scenario's release height \
             (the bound allows at most {allowed})"
        ),
    }
}

/// The bound of candidate `e` with its unit, or why there is none.
pub fn bound_words(e: &Evaluated, r: &RobustResult) -> String {
    if e.bound.is_finite() {
        format!("{} {}", fmt_num(e.bound), r.unit)
    } else {
        format!("none — {}", no_bound_words(e, r))
    }
}

/// A nominal minimum firing height in words: `405.3 m`, or `at or below the searched range's
/// bottom, 200 m` when the design already meets the limits there.
pub fn nominal_height_words(h: f64, at_range_bottom: bool) -> String {
    if at_range_bottom {
        format!("at or below the searched range's bottom, {} m", fmt_num(h))
    } else {
        format!("{} m", fmt_num(h))
    }
}

fn finding(r: &RobustResult) -> String {
    let v = &r.verification;
    let design: Vec<String> = r
        .variables
        .iter()
        .map(|x| {
            format!(
                "{} = {:.4}{}{}",
                x.path,
                x.optimum,
                if x.unit.is_empty() { "" } else { " " },
                x.unit
            )
        })
        .collect();
    let mut s = format!(
        "Robust optimum ({}): {}; on {} fresh samples its {}-quantile bound is {} (start design {})",
        match r.objective {
            RobustObjective::MinAltitude => "minimum firing height",
            RobustObjective::OpeningLoad => "largest peak opening load",
            RobustObjective::ImpactVelocity => "impact velocity",
        },
        design.join(", "),
        v.samples,
        r.probability,
        bound_words(&v.optimum, r),
        bound_words(&v.start, r),
    );
    if let (Some(k), Some((lo, hi))) = (v.broken, v.wilson) {
        s.push_str(&format!(
            "; {k} of {} break a limit there (Wilson {lo:.4}..{hi:.4})",
            v.samples
        ));
    }
    if let Some(h) = v.nominal_min_height {
        s.push_str(&format!(
            "; its nominal minimum firing height is {}",
            nominal_height_words(h, v.nominal_min_height_at_range_bottom)
        ));
    }
    s.push('.');
    s
}

fn table(name: &str, r: &RobustResult) -> Table {
    let v = &r.verification;
    let mut t = Table::new(
        format!("{name}-robust"),
        format!(
            "Robust optimum: {}-quantile at {} % confidence, verified on fresh samples (seed {})",
            r.probability,
            r.confidence * 100.0,
            v.seed
        ),
        &["quantity", "value", "unit"],
    );
    for x in &r.variables {
        t.rows.push(vec![
            format!("{} (start)", x.path).into(),
            x.start.into(),
            x.unit.into(),
        ]);
        t.rows.push(vec![
            format!("{} (optimum)", x.path).into(),
            x.optimum.into(),
            x.unit.into(),
        ]);
    }
    let rows: [(&str, (Cell, &str)); 8] = [
        ("optimum: q-quantile estimate", shown(v.optimum.estimate, r)),
        ("optimum: upper confidence bound H_(r)", shown(v.optimum.bound, r)),
        ("rank r", (v.optimum.rank.into(), "")),
        ("start design: upper confidence bound", shown(v.start.bound, r)),
        (
            "fresh samples breaking a limit at the bound",
            (v.broken.map_or(Cell::Empty, Cell::from), ""),
        ),
        (
            "Wilson interval low",
            (v.wilson.map_or(Cell::Empty, |w| w.0.into()), ""),
        ),
        (
            "Wilson interval high",
            (v.wilson.map_or(Cell::Empty, |w| w.1.into()), ""),
        ),
        (
            "optimum: nominal minimum firing height",
            (v.nominal_min_height.map_or(Cell::Empty, Cell::from), "m"),
        ),
    ];
    for (q, (c, u)) in rows {
        t.rows.push(vec![q.into(), c, u.into()]);
    }
    for (stage, s) in [("search", &r.search), ("refinement", &r.refine)] {
        t.rows.push(vec![
            format!("{stage}: candidates × samples").into(),
            (s.candidates * s.samples).into(),
            "".into(),
        ]);
        t.rows.push(vec![
            format!("{stage}: flights per sample").into(),
            s.mean_flights_per_sample.into(),
            "".into(),
        ]);
    }
    t.rows.push(vec![
        "flights, whole run".into(),
        (r.flights as usize).into(),
        "".into(),
    ]);
    t
}
