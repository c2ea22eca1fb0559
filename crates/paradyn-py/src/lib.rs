//! `paradyn._native`: the Rust side of the Python package `paradyn`.
//!
//! Thin: every function converts its arguments at the boundary (JSON text in, JSON text or
//! flat buffers out) and calls the paradyn crates; the Python layer (`python/paradyn`) turns
//! the JSON into dicts and NumPy arrays. Long calls release the GIL (`Python::detach`) and
//! the Monte Carlo checks for signals (Ctrl-C) between chunks of flights.
use paradyn_design::{
    Constraints, DesignSection, LatestOpeningOptions, MinAltitudeOptions, Objective, OptimizeOptions,
    ScanOptions, SensitivityOptions, Variable,
};
use paradyn_report::spec::{Kind, MonteCarloSpec};
use paradyn_report::study::{self, monte_carlo, CHUNK};
use paradyn_report::{Batch, BatchFile};
use paradyn_sim::units::{self, Dimension};
use paradyn_sim::{fly, paths, scenario, FlyOptions, Model};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use serde_json::Value;

mod pyobj;

const VERSION: &str = env!("CARGO_PKG_VERSION");

/// `paradyn.InputError(message, path)` (defined in Python so it carries `.path`).
fn input_error(py: Python<'_>, message: String, path: Option<String>) -> PyErr {
    match py
        .import("paradyn")
        .and_then(|m| m.getattr("InputError"))
        .and_then(|c| c.call1((message.clone(), path)))
    {
        Ok(e) => PyErr::from_value(e),
        Err(_) => PyValueError::new_err(message),
    }
}

/// `paradyn.ComputationError(message)`: the computation itself failed (the CLI's exit 1).
fn computation_error(py: Python<'_>, message: String) -> PyErr {
    match py
        .import("paradyn")
        .and_then(|m| m.getattr("ComputationError"))
        .and_then(|c| c.call1((message.clone(),)))
    {
        Ok(e) => PyErr::from_value(e),
        Err(_) => PyRuntimeError::new_err(message),
    }
}

fn sim_err(py: Python<'_>, label: &str, e: paradyn_sim::Error) -> PyErr {
    let msg = format!("{label}: {e}");
    match e {
        paradyn_sim::Error::Invalid { path, .. } => input_error(py, msg, Some(path)),
        e if e.is_input() => input_error(py, msg, None),
        _ => computation_error(py, msg),
    }
}

fn design_err(py: Python<'_>, label: &str, e: paradyn_design::DesignError) -> PyErr {
    let msg = format!("{label}: {e}");
    match e {
        paradyn_design::DesignError::Invalid { path, .. } => input_error(py, msg, Some(path)),
        e if e.is_input() => input_error(py, msg, e.option().map(|o| o.to_string())),
        _ => computation_error(py, msg),
    }
}

fn report_err(py: Python<'_>, label: &str, e: paradyn_report::Error) -> PyErr {
    let msg = format!("{label}: {e}");
    match &e {
        paradyn_report::Error::Invalid { path, .. } => input_error(py, msg, Some(path.clone())),
        paradyn_report::Error::Scenario { source, .. } => match source {
            paradyn_sim::Error::Invalid { path, .. } => input_error(py, msg, Some(path.clone())),
            _ if e.is_input() => input_error(py, msg, None),
            _ => computation_error(py, msg),
        },
        _ if e.is_input() => input_error(py, msg, None),
        _ => computation_error(py, msg),
    }
}

fn parse(py: Python<'_>, what: &str, text: &str) -> PyResult<Value> {
    serde_json::from_str(text).map_err(|e| input_error(py, format!("{what}: {e}"), None))
}

fn to_json<T: serde::Serialize>(py: Python<'_>, v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| computation_error(py, format!("cannot encode the result: {e}")))
}

/// A validated scenario: its JSON (overrides applied), the model, and a label for messages.
#[pyclass(module = "paradyn._native", frozen)]
pub struct Scenario {
    doc: Value,
    model: Model,
    label: String,
}

#[pymethods]
impl Scenario {
    /// The scenario's JSON text, with the overrides applied.
    fn doc_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.doc).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    }
    /// Where the scenario came from (a file name or "<dict>").
    #[getter]
    fn label(&self) -> String {
        self.label.clone()
    }
    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.model.name().to_string()
    }
}

/// Validate scenario JSON text with `(path, value-as-JSON-text)` overrides.
#[pyfunction]
#[pyo3(signature = (text, label, overrides))]
fn load(py: Python<'_>, text: &str, label: &str, overrides: Vec<(String, String)>) -> PyResult<Scenario> {
    let mut doc = scenario::parse_json(text).map_err(|e| sim_err(py, label, e))?;
    let mut on_model = Vec::new();
    for (p, v) in overrides {
        let v: Value = serde_json::from_str(&v).unwrap_or(Value::String(v));
        if paths::is_model_parameter(&p) {
            on_model.push((p, v));
            continue;
        }
        paths::set(&mut doc, &p, v)
            .map_err(|e| input_error(py, format!("{label}: set {p}: {e}"), Some(p.clone())))?;
    }
    let mut model = Model::from_value(&doc).map_err(|e| sim_err(py, label, e))?;
    for (p, v) in on_model {
        model
            .set_override(&p, &v)
            .map_err(|e| input_error(py, format!("{label}: set {p}: {e}"), Some(p.clone())))?;
    }
    Ok(Scenario {
        doc,
        model,
        label: label.to_string(),
    })
}

/// Fly once: (summary as the dict of its JSON, trajectory column names, row-major f64 numbers
/// (little endian), stage per row, event per row).
#[pyfunction]
#[allow(clippy::type_complexity)]
fn simulate<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    trajectory: bool,
) -> PyResult<(Bound<'py, PyAny>, Vec<String>, Vec<u8>, Vec<u32>, Vec<String>)> {
    let model = &scenario.model;
    let flight = py
        .detach(|| fly(model, FlyOptions { trajectory }))
        .map_err(|e| sim_err(py, &scenario.label, e))?;
    let summary = pyobj::to_py(py, &flight.summary)
        .map_err(|e| computation_error(py, format!("cannot encode the result: {e}")))?;
    let (mut cols, mut data, mut stages, mut events) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    if let Some(t) = &flight.trajectory {
        cols = t.columns();
        for r in &t.rows {
            for x in r.numbers() {
                data.extend_from_slice(&x.to_le_bytes());
            }
            stages.push(r.stage as u32);
            events.push(r.event.clone().unwrap_or_default());
        }
    }
    Ok((summary, cols, data, stages, events))
}

/// The benchmark's Rust reference (`examples/python/benchmark.py`): `n` summary-only flights
/// of the scenario flown in Rust on the calling thread (GIL released), nothing converted for
/// Python — what `simulate(trajectory=False)` costs without its boundary.
#[pyfunction]
fn fly_repeatedly(py: Python<'_>, scenario: &Scenario, n: usize) -> PyResult<()> {
    let model = &scenario.model;
    py.detach(|| {
        for _ in 0..n {
            std::hint::black_box(fly(model, FlyOptions { trajectory: false })?);
        }
        Ok(())
    })
    .map_err(|e| sim_err(py, &scenario.label, e))
}

/// The constraints: the scenario's `design` section with `overrides` (a `design`-section
/// object: numbers in SI or unit strings) laid over it, per parachute for `max_opening_load`.
fn constraints(py: Python<'_>, sc: &Scenario, overrides: &str) -> PyResult<(Constraints, DesignSection)> {
    let mut section = match sc.doc.get("design") {
        Some(Value::Object(m)) => m.clone(),
        _ => serde_json::Map::new(),
    };
    if let Value::Object(o) = parse(py, "constraints", overrides)? {
        for (k, v) in o {
            match (k.as_str(), section.get_mut(&k), &v) {
                ("max_opening_load", Some(Value::Object(old)), Value::Object(new)) => {
                    for (n, l) in new {
                        old.insert(n.clone(), l.clone());
                    }
                }
                _ => {
                    section.insert(k, v);
                }
            }
        }
    }
    let sec = DesignSection::from_value(&Value::Object(section), &sc.model)
        .map_err(|e| design_err(py, &sc.label, e))?;
    let c = Constraints::from_section(&sc.model, &sec, &DesignSection::default())
        .map_err(|e| input_error(py, format!("{}: {e}", sc.label), None))?;
    Ok((c, sec))
}

fn quantity(py: Python<'_>, what: &str, text: &str, dim: Dimension) -> PyResult<f64> {
    let v = parse(py, what, text)?;
    units::parse_value(&v, dim).map_err(|e| input_error(py, format!("{what}: {e}"), Some(what.to_string())))
}

fn range(py: Python<'_>, what: &str, text: &str, dim: Dimension) -> PyResult<(f64, f64)> {
    let v = parse(py, what, text)?;
    let (Some(a), Some(b)) = (v.get(0), v.get(1)) else {
        return Err(input_error(
            py,
            format!("{what}: expected (low, high)"),
            Some(what.to_string()),
        ));
    };
    let lo = units::parse_value(a, dim)
        .map_err(|e| input_error(py, format!("{what}: {e}"), Some(what.to_string())))?;
    let hi = units::parse_value(b, dim)
        .map_err(|e| input_error(py, format!("{what}: {e}"), Some(what.to_string())))?;
    if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
        return Err(input_error(
            py,
            format!("{what}: low {lo} must be below high {hi}"),
            Some(what.to_string()),
        ));
    }
    Ok((lo, hi))
}

/// The designer's minimum firing height (the CLI's `design --min-altitude --format json`).
#[pyfunction]
#[pyo3(signature = (scenario, constraints_json, altitude_range=None, tolerance=None))]
fn min_altitude(
    py: Python<'_>,
    scenario: &Scenario,
    constraints_json: &str,
    altitude_range: Option<&str>,
    tolerance: Option<&str>,
) -> PyResult<String> {
    let (c, sec) = constraints(py, scenario, constraints_json)?;
    let mut o = MinAltitudeOptions::default();
    if let Some(r) = altitude_range {
        o.range = range(py, "altitude_range", r, Dimension::Length)?;
    } else if let Some(r) = sec.altitude_range {
        o.range = r;
    }
    if let Some(t) = tolerance {
        o.tolerance = quantity(py, "tolerance", t, Dimension::Length)?;
    } else if let Some(t) = sec.tolerance {
        o.tolerance = t;
    }
    let m = &scenario.model;
    let r = py
        .detach(|| paradyn_design::min_altitude(m, &c, &o))
        .map_err(|e| design_err(py, &scenario.label, e))?;
    to_json(py, &r)
}

/// The latest opening of `event` (the CLI's `design --latest-opening EVENT`).
#[pyfunction]
#[pyo3(signature = (scenario, event, constraints_json, range_json=None, tolerance=None))]
fn latest_opening(
    py: Python<'_>,
    scenario: &Scenario,
    event: &str,
    constraints_json: &str,
    range_json: Option<&str>,
    tolerance: Option<&str>,
) -> PyResult<String> {
    let (c, _) = constraints(py, scenario, constraints_json)?;
    let m = &scenario.model;
    let e = m.event_index(event).ok_or_else(|| {
        let names: Vec<&str> = m.events().iter().map(|e| e.name.as_str()).collect();
        input_error(
            py,
            format!("event: no event named {event:?} (events: {})", names.join(", ")),
            Some("event".into()),
        )
    })?;
    let dim = match m.events()[e].trigger {
        paradyn_sim::model::Trigger::HeightBelow(_) => Dimension::Length,
        _ => Dimension::Time,
    };
    let o = LatestOpeningOptions {
        range: range_json.map(|r| range(py, "range", r, dim)).transpose()?,
        tolerance: tolerance.map(|t| quantity(py, "tolerance", t, dim)).transpose()?,
        scan: Some(if dim == Dimension::Length {
            ScanOptions::for_height()
        } else {
            ScanOptions::for_time()
        }),
    };
    let r = py
        .detach(|| paradyn_design::latest_opening(m, event, &c, &o))
        .map_err(|e| design_err(py, &scenario.label, e))?;
    to_json(py, &r)
}

/// Multi-start Nelder–Mead over `vary` ("PATH=LO..HI"), as `design --optimize`.
#[pyfunction]
#[pyo3(signature = (scenario, minimize, vary, constraints_json, starts=None, max_iters=None, seed=None, fixed_canopy_mass=false))]
#[allow(clippy::too_many_arguments)]
fn optimize(
    py: Python<'_>,
    scenario: &Scenario,
    minimize: &str,
    vary: Vec<String>,
    constraints_json: &str,
    starts: Option<usize>,
    max_iters: Option<u64>,
    seed: Option<u64>,
    fixed_canopy_mass: bool,
) -> PyResult<String> {
    let (c, sec) = constraints(py, scenario, constraints_json)?;
    let objective = Objective::from_name(&minimize.replace('_', "-")).ok_or_else(|| {
        input_error(
            py,
            format!("minimize: {minimize:?}: expected {}", Objective::expected()),
            Some("minimize".into()),
        )
    })?;
    if vary.is_empty() {
        return Err(input_error(
            py,
            "vary: at least one \"PATH=LO..HI\" is needed".into(),
            Some("vary".into()),
        ));
    }
    let vars = vary
        .iter()
        .map(|s| Variable::parse(&scenario.model, s))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| design_err(py, "vary", e))?;
    let mut o = OptimizeOptions {
        fixed_canopy_mass,
        ..OptimizeOptions::default()
    };
    if let Some(s) = starts {
        o.starts = s;
    }
    if let Some(m) = max_iters {
        o.max_iters = m;
    }
    if let Some(s) = seed {
        o.seed = s;
    }
    if let Some(r) = sec.altitude_range {
        o.inner.range = r;
        o.report.range = r;
    }
    if let Some(t) = sec.tolerance {
        o.inner.tolerance = t;
        o.report.tolerance = t;
    }
    let m = &scenario.model;
    let r = py
        .detach(|| paradyn_design::optimize(m, &c, &vars, objective, &o))
        .map_err(|e| design_err(py, &scenario.label, e))?;
    to_json(py, &r)
}

/// Central-difference sensitivities of the minimum height, impact velocity and peak load.
#[pyfunction]
#[pyo3(signature = (scenario, params, constraints_json, relative_step=None))]
fn sensitivity(
    py: Python<'_>,
    scenario: &Scenario,
    params: Vec<String>,
    constraints_json: &str,
    relative_step: Option<f64>,
) -> PyResult<String> {
    let (c, sec) = constraints(py, scenario, constraints_json)?;
    let ps = params
        .iter()
        .map(|p| {
            scenario
                .model
                .param(p)
                .map(|q| (p.clone(), q))
                .map_err(|e| input_error(py, format!("params: {p}: {e}"), Some(p.clone())))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let mut o = SensitivityOptions::default();
    if let Some(s) = relative_step {
        o.relative_step = s;
    }
    if let Some(r) = sec.altitude_range {
        o.min_altitude.range = r;
    }
    let m = &scenario.model;
    let r = py
        .detach(|| paradyn_design::sensitivity(m, &c, &ps, &o))
        .map_err(|e| design_err(py, &scenario.label, e))?;
    to_json(py, &r)
}

/// Fit A, B, C to wind-tunnel records given as CSV text.
#[pyfunction]
fn fit(py: Python<'_>, csv_text: &str, label: &str) -> PyResult<String> {
    let record = paradyn_fit::parse_csv(csv_text.as_bytes())
        .map_err(|e| input_error(py, format!("{label}: {e}"), None))?;
    let r = py
        .detach(|| paradyn_fit::fit(&record, &paradyn_fit::SearchOptions::default()))
        .map_err(|e| computation_error(py, format!("{label}: fit failed: {e}")))?;
    to_json(py, &r)
}

/// A one-study batch holding the Monte Carlo `study_json` of `scenario`.
fn mc_batch(
    py: Python<'_>,
    scenario: &Scenario,
    study_json: &str,
    limits_json: Option<&str>,
) -> PyResult<Batch> {
    let mut file = serde_json::json!({
        "scenario": scenario.label,
        "studies": [parse(py, "monte_carlo", study_json)?],
    });
    if let Some(l) = limits_json {
        file["limits"] = parse(py, "limits", l)?;
    }
    let f = BatchFile::parse(&file.to_string()).map_err(|e| report_err(py, "monte_carlo", e))?;
    let text = serde_json::to_string(&scenario.doc).map_err(|e| computation_error(py, e.to_string()))?;
    Batch::resolve(&f, &text, &scenario.label).map_err(|e| report_err(py, "monte_carlo", e))
}

/// The one-study batch of a Monte Carlo, its spec and its digest (what a part carries).
fn mc_study(
    py: Python<'_>,
    scenario: &Scenario,
    study_json: &str,
    limits_json: Option<&str>,
) -> PyResult<(Batch, MonteCarloSpec, String)> {
    let b = mc_batch(py, scenario, study_json, limits_json)?;
    let st = &b.studies[0];
    let Kind::MonteCarlo(spec) = &st.kind else {
        return Err(input_error(
            py,
            "monte_carlo: not a Monte-Carlo study".into(),
            None,
        ));
    };
    let (spec, digest) = (spec.clone(), study::digest(&b, st, VERSION));
    Ok((b, spec, digest))
}

/// Samples `start..end` of a Monte Carlo as a part (JSON text), flown in chunks with the GIL
/// released and Ctrl-C checked between chunks.
#[pyfunction]
#[pyo3(signature = (scenario, study_json, limits_json, start, end))]
fn monte_carlo_part(
    py: Python<'_>,
    scenario: &Scenario,
    study_json: &str,
    limits_json: Option<&str>,
    start: u64,
    end: u64,
) -> PyResult<String> {
    let (b, spec, digest) = mc_study(py, scenario, study_json, limits_json)?;
    let (st, spec) = (&b.studies[0], &spec);
    if start > end || end > spec.samples as u64 {
        return Err(input_error(
            py,
            format!(
                "sample_range: ({start}, {end}) is not a range of the {} samples",
                spec.samples
            ),
            Some("sample_range".into()),
        ));
    }
    let progress = |_: u64| {};
    let mut whole: Option<monte_carlo::Part> = None;
    let mut a = start;
    while a < end || whole.is_none() {
        let z = (a + CHUNK).min(end);
        let part = py
            .detach(|| monte_carlo::run_range(st, spec, &digest, a..z, &progress))
            .map_err(|e| report_err(py, "monte_carlo", e))?;
        py.check_signals()?;
        match &mut whole {
            None => whole = Some(part),
            Some(w) => {
                w.end = part.end;
                w.items.extend(part.items);
            }
        }
        a = z;
    }
    to_json(py, &whole)
}

/// The columns of [`landing_points`], in the order of its buffer.
const LANDING_COLUMNS: [&str; 4] = ["downrange_m", "crossrange_m", "east_m", "north_m"];

/// Every sample's landing point, in sample order (`parts` sorted by their start): the four
/// [`LANDING_COLUMNS`] one after the other, `n` little-endian f64 each, NaN where the sample
/// failed. East and north turn (downrange x, crossrange y) by the sample's own release heading
/// ψ as the flight's summary does (MODEL.md, *Frame and state*): the drawn value when
/// `release.heading` is dispersed, else the scenario's.
fn landing_points(model: &Model, spec: &MonteCarloSpec, parts: &mut [monte_carlo::Part]) -> Vec<u8> {
    parts.sort_by_key(|p| p.start);
    let heading = model
        .param("release.heading")
        .ok()
        .and_then(|h| spec.dispersions.iter().position(|d| d.param == h));
    let nominal = model.release().heading;
    let n: usize = parts.iter().map(|p| p.items.len()).sum();
    let mut cols = vec![Vec::with_capacity(n); LANDING_COLUMNS.len()];
    for s in parts.iter().flat_map(|p| &p.items) {
        let (x, y) = match &s.flight {
            Ok(f) => (f.downrange, f.crossrange),
            Err(_) => (f64::NAN, f64::NAN),
        };
        let psi = heading.and_then(|k| s.values.get(k).copied()).unwrap_or(nominal);
        let point = [x, y, x * psi.sin() + y * psi.cos(), x * psi.cos() - y * psi.sin()];
        for (c, v) in cols.iter_mut().zip(point) {
            c.push(v);
        }
    }
    cols.into_iter().flatten().flat_map(f64::to_le_bytes).collect()
}

/// The statistics of the whole Monte Carlo from parts (JSON texts) covering its samples, and
/// every sample's landing point ([`landing_points`]).
#[pyfunction]
#[pyo3(signature = (scenario, study_json, limits_json, parts))]
fn monte_carlo_merge(
    py: Python<'_>,
    scenario: &Scenario,
    study_json: &str,
    limits_json: Option<&str>,
    parts: Vec<String>,
) -> PyResult<(String, Vec<String>, Vec<u8>)> {
    let (b, spec, digest) = mc_study(py, scenario, study_json, limits_json)?;
    let (st, spec) = (&b.studies[0], &spec);
    let mut parts = parts
        .iter()
        .map(|p| serde_json::from_str::<monte_carlo::Part>(p))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| {
            input_error(
                py,
                format!("parts: not a Monte-Carlo part: {e}"),
                Some("parts".into()),
            )
        })?;
    let landing = landing_points(&st.model, spec, &mut parts);
    let hooks = paradyn_report::Hooks::silent();
    let out = py
        .detach(|| monte_carlo::merge(st, spec, &digest, parts, &hooks))
        .map_err(|e| report_err(py, "merge_monte_carlo", e))?;
    let tables: serde_json::Map<String, Value> = out
        .tables
        .iter()
        .map(|t| {
            let name = t
                .name
                .strip_prefix(&format!("{}-", st.name))
                .unwrap_or(&t.name)
                .to_string();
            (name, serde_json::json!({"columns": t.columns, "csv": t.to_csv()}))
        })
        .collect();
    let result = to_json(
        py,
        &serde_json::json!({
            "summary": out.summary,
            "findings": out.findings,
            "failed_samples": out.failed_items,
            "failure_examples": out.failure_examples,
            "tables": tables,
        }),
    )?;
    Ok((result, LANDING_COLUMNS.map(String::from).to_vec(), landing))
}

/// Run a batch file like `paradyn batch`: the report's files as (relative name, bytes).
#[pyfunction]
fn batch_files(py: Python<'_>, batch_path: &str) -> PyResult<Vec<(String, Vec<u8>)>> {
    let p = std::path::Path::new(batch_path);
    let text = std::fs::read_to_string(p)
        .map_err(|e| input_error(py, format!("{batch_path}: cannot read the batch file: {e}"), None))?;
    let file = BatchFile::parse(&text).map_err(|e| report_err(py, batch_path, e))?;
    let scenario_path = p
        .parent()
        .unwrap_or(std::path::Path::new(""))
        .join(&file.scenario);
    let scenario_text = std::fs::read_to_string(&scenario_path).map_err(|e| {
        input_error(
            py,
            format!(
                "{batch_path}: scenario: cannot read {}: {e}",
                scenario_path.display()
            ),
            Some("scenario".into()),
        )
    })?;
    let b = Batch::resolve(&file, &scenario_text, &scenario_path.display().to_string())
        .map_err(|e| report_err(py, batch_path, e))?;
    let hooks = paradyn_report::Hooks::silent();
    let results = py.detach(|| paradyn_report::run_batch(&b, &[], VERSION, &hooks));
    let info = paradyn_report::RunInfo {
        tool_version: VERSION.to_string(),
        batch_path: batch_path.to_string(),
        batch_text: text,
        scenario_path: scenario_path.display().to_string(),
        scenario_text,
        command: format!("paradyn.batch({batch_path:?})"),
    };
    let report = paradyn_report::build(&b, &results, &info);
    let mut files: Vec<(String, Vec<u8>)> = report.files.into_iter().map(|f| (f.name, f.contents)).collect();
    for r in &results {
        files.push((format!("studies/{}.json", r.name), to_json(py, r)?.into_bytes()));
    }
    Ok(files)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(fly_repeatedly, m)?)?;
    m.add_function(wrap_pyfunction!(min_altitude, m)?)?;
    m.add_function(wrap_pyfunction!(latest_opening, m)?)?;
    m.add_function(wrap_pyfunction!(optimize, m)?)?;
    m.add_function(wrap_pyfunction!(sensitivity, m)?)?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(monte_carlo_part, m)?)?;
    m.add_function(wrap_pyfunction!(monte_carlo_merge, m)?)?;
    m.add_function(wrap_pyfunction!(batch_files, m)?)?;
    m.add("__version__", VERSION)?;
    Ok(())
}
