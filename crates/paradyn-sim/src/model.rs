//! The validated model: every quantity in SI, every name resolved to an index, every
//! constraint of `docs/model.md` checked. The simulator only ever sees this form.
use serde_json::Value;

use crate::atmosphere::Atmosphere;
use crate::error::{Error, Result};
use crate::filling::FillingConstants;
pub use crate::param::Param;
use crate::param::{at_most, positive};
use crate::scenario::{self, Scenario};
use crate::units::{self, Dimension};
use crate::wind::Wind;

/// Standard gravity (m/s²), constant (MODEL.md).
pub const G: f64 = 9.80665;

/// Release conditions: the state at `t = 0` (docs/model.md, *Frame and state*): the store at
/// height `altitude` over the origin, inertial velocity `speed·(cos θ, sin θ)` in the vertical
/// plane of the release track.
#[derive(Debug, Clone, PartialEq)]
pub struct Release {
    /// Height above ground (m).
    pub altitude: f64,
    /// Inertial speed (m/s).
    pub speed: f64,
    /// Trajectory angle θ (rad), positive up.
    pub angle: f64,
    /// True heading ψ of the release track (rad clockwise from north).
    pub heading: f64,
}

/// The store (paper Table 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Store {
    /// Mass `m_s` (kg).
    pub mass: f64,
    /// Reference area `S_s` (m²).
    pub area: f64,
    /// Drag coefficient `Cd_s`.
    pub cd: f64,
}

/// One parachute (paper Tables 2 and 4).
#[derive(Debug, Clone, PartialEq)]
pub struct Parachute {
    /// The name events deploy and release it by, unique in the model; `load_<name>_N` in
    /// the trajectory.
    pub name: String,
    /// Mass `m_i` (kg).
    pub mass: f64,
    /// Nominal canopy area `S_i` (m²).
    pub area: f64,
    /// Drag coefficient `Cd_i` of the open canopy.
    pub cd: f64,
    /// Added-mass coefficient `k_i` (the paper's K, k11; eq. 8).
    pub k: f64,
    /// Filling constants A, B, C (eqs. 13, 14).
    pub filling: FillingConstants,
    /// Knacke's infinite-mass opening-force coefficient `Cx`, if given (not used by the
    /// flight; the batch report's hand-method check).
    pub opening_force_coefficient: Option<f64>,
    /// Cluster count `N` (identical canopies opened together), a whole number ≥ 1 after
    /// [`Model::check`].
    pub count: f64,
    /// How `τ` runs during a fill (every stage).
    pub law: FillLaw,
    /// The reefed stages before the full canopy (empty: unreefed).
    pub reefing: Vec<ReefStage>,
}

impl Parachute {
    /// Fully open drag area `(CdS)_0 = Cd·S` (m²).
    pub fn full_drag_area(&self) -> f64 {
        self.cd * self.area
    }

    /// Number of stages (reefed ones plus the full canopy).
    pub fn stage_count(&self) -> usize {
        self.reefing.len() + 1
    }

    /// Drag-area ratio `r_k` of stage `k` (1 for the last).
    pub fn stage_ratio(&self, k: usize) -> f64 {
        self.reefing.get(k).map_or(1.0, |r| r.drag_area_ratio)
    }

    /// Filling constants of stage `k`: the reefing entry's own, each defaulting to the
    /// parachute's; the full stage uses the parachute's.
    pub fn stage_filling(&self, k: usize) -> FillingConstants {
        let f = self.filling;
        match self.reefing.get(k) {
            None => f,
            Some(r) => FillingConstants {
                a: r.a.unwrap_or(f.a),
                b: r.b.unwrap_or(f.b),
                c: r.c.unwrap_or(f.c),
            },
        }
    }
}

/// How the dimensionless filling time `τ` runs (MODEL.md, *Opening*).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FillLaw {
    /// `τ = (t − t_k)/t_f,k`, `t_f,k = ℓ_k/V_k` (the paper's law).
    #[default]
    Time,
    /// `τ = s_k/ℓ_k`, `s_k` the air path flown since the stage started.
    Distance,
}

/// One reefed stage of a parachute.
#[derive(Debug, Clone, PartialEq)]
pub struct ReefStage {
    /// `r_k`, the stage's fraction of the full drag area, in (0, 1).
    pub drag_area_ratio: f64,
    /// `d_k`, the cutter's delay after line stretch (s).
    pub disreef_after: f64,
    /// This stage's own filling constant `A` of `S*(τ)` (eq. 13), where given; the
    /// parachute's otherwise ([`Parachute::stage_filling`]).
    pub a: Option<f64>,
    /// This stage's own exponent `B` of `S*(τ)` (eq. 13), where given.
    pub b: Option<f64>,
    /// This stage's own filling-time constant `C` (eq. 14), where given.
    pub c: Option<f64>,
}

/// When an event fires (docs/model.md, *Events*); an event fires at most once.
#[derive(Debug, Clone, PartialEq)]
pub enum Trigger {
    /// At this time after release (s).
    Time(f64),
    /// This long after another event fires.
    After {
        /// Index of the event waited for, in [`Model::events`].
        event: usize,
        /// Delay after that event fires (s).
        delay: f64,
    },
    /// When the store descends to this height above ground (m), at once if already below.
    HeightBelow(f64),
}

/// What an event does when it fires, in the order of its actions.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Deploy a parachute: it has no drag until line stretch, then starts filling
    /// (docs/model.md, *Opening of a parachute*).
    Deploy {
        /// Index of the parachute, in [`Model::parachutes`].
        parachute: usize,
        /// `Δ_ls`, from deployment to the start of filling `t_s` (s).
        line_stretch_delay: f64,
    },
    /// Release a parachute: its mass, drag and added mass leave at once.
    Release {
        /// Index of the parachute, in [`Model::parachutes`].
        parachute: usize,
    },
    /// A pyrotechnic step force `T = F·(cos δ·û − sin δ·n̂)` from the event on
    /// (docs/model.md, *Pyrotechnic thrust*; overlapping impulses add).
    Impulse {
        /// Magnitude `F` (N).
        force: f64,
        /// Duration `Δt` (s).
        duration: f64,
        /// `δ` from the body axis `û` (rad; it turns with `û`).
        angle: f64,
    },
}

/// A named event of the sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Its name in the sequence, unique in the model (`after` triggers and outputs use it).
    pub name: String,
    /// When it fires (at most once per flight).
    pub trigger: Trigger,
    /// What it does when it fires, in order.
    pub actions: Vec<Action>,
}

/// The embedded Runge–Kutta pair that integrates each smooth piece of the flight
/// (docs/model.md, *Numerics*).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Dormand–Prince 5(4), 4th-order dense output (the default: cheapest at the default
    /// tolerance).
    #[default]
    Dopri5,
    /// Dormand–Prince 8(5,3), 7th-order dense output (fewer evaluations at tight tolerances).
    Dop853,
    /// Tsitouras 5(4), 4th-order dense output (`crate::tsit5`).
    Tsit5,
}

/// Integrator settings and the flight's limits (every flight ends, by impact or by an error
/// naming the limit).
#[derive(Debug, Clone, PartialEq)]
pub struct SolverConfig {
    /// The Runge–Kutta pair (docs/model.md, *Numerics*).
    pub method: Method,
    /// Relative tolerance of the local error estimate, per state component.
    pub rtol: f64,
    /// Absolute tolerance of the local error estimate (m for positions, m/s for velocities).
    pub atol: f64,
    /// Largest step (s). The default, 100 s, is about three times the longest step the error
    /// control takes at the default tolerance (the Rosenbrock steps of a long fully open
    /// descent, ≈ 30 s; docs/model.md, *Numerics*), so the tolerance sizes the steps.
    pub max_step: f64,
    /// Simulated-time limit (s): no impact by then is an error.
    pub max_time: f64,
    /// Accepted-step limit over the flight.
    pub max_steps: usize,
    /// Interval of the trajectory output (s).
    pub output_interval: f64,
}

impl Default for SolverConfig {
    fn default() -> Self {
        Self {
            method: Method::Dopri5,
            rtol: DEFAULT_RTOL,
            atol: DEFAULT_ATOL,
            max_step: 100.0,
            max_time: 7200.0,
            max_steps: 1_000_000,
            output_interval: 0.05,
        }
    }
}

impl SolverConfig {
    /// The solver settings' rules.
    pub(crate) fn check(&self) -> Result<()> {
        if !(self.rtol >= limits::TOLERANCE_MIN && self.rtol < 1.0) {
            return Err(Error::invalid(
                "solver.rtol",
                format!(
                    "must lie in [{:e}, 1), found {}",
                    limits::TOLERANCE_MIN,
                    self.rtol
                ),
            ));
        }
        if !(self.atol >= limits::TOLERANCE_MIN && self.atol <= limits::ATOL_MAX) {
            return Err(Error::invalid(
                "solver.atol",
                format!(
                    "must lie in [{:e}, {:e}], found {}",
                    limits::TOLERANCE_MIN,
                    limits::ATOL_MAX,
                    self.atol
                ),
            ));
        }
        for (x, path, what) in [
            (self.max_step, "solver.max_step", "the largest step"),
            (self.max_time, "solver.max_time", "the time limit"),
            (
                self.output_interval,
                "solver.output_interval",
                "the output interval",
            ),
        ] {
            positive(x, || path.into(), what)?;
            at_most(x, limits::TIME, || path.into(), what, "s")?;
        }
        if self.max_steps == 0 || self.max_steps > limits::STEPS {
            return Err(Error::invalid(
                "solver.max_steps",
                format!("must lie in 1..={}, found {}", limits::STEPS, self.max_steps),
            ));
        }
        Ok(())
    }
}

/// Default relative tolerance of the integrator.
pub const DEFAULT_RTOL: f64 = 1e-6;
/// Default absolute tolerance of the integrator (m, m/s).
pub const DEFAULT_ATOL: f64 = 1e-6;

/// Documented input limits (README, "Refused input and size limits"). Beyond them a scenario
/// is refused naming the field: no input of a design review needs more, and each keeps the
/// cost of reading and flying a scenario bounded.
pub mod limits {
    /// Rows of the `wind` table.
    pub const WIND_POINTS: usize = 10_000;
    /// Events of the `sequence`.
    pub const EVENTS: usize = 1_000;
    /// Actions of one event.
    pub const ACTIONS_PER_EVENT: usize = 100;
    /// Parachutes.
    pub const PARACHUTES: usize = 100;
    /// Characters of a name (scenario, parachute, event).
    pub const NAME_CHARS: usize = 200;
    /// Rows of the trajectory output (`solver.output_interval` is refused when the flight
    /// would write more).
    pub const TRAJECTORY_ROWS: usize = 1_000_000;
    /// Largest height (m): release, wind-table heights, trigger heights.
    pub const HEIGHT: f64 = 100_000.0;
    /// Largest speed (m/s): release speed, wind speeds.
    pub const SPEED: f64 = 1_000.0;
    /// Largest mass (kg): store, parachutes.
    pub const MASS: f64 = 1e6;
    /// Largest area (m²): store reference area, canopy areas.
    pub const AREA: f64 = 1e5;
    /// Largest dimensionless coefficient: Cd, k, |A|, B, C, |wind.scale|.
    pub const COEFFICIENT: f64 = 1e4;
    /// Largest force (N) of an impulse.
    pub const FORCE: f64 = 1e8;
    /// Largest time (s): trigger times and delays, line-stretch delays, impulse durations,
    /// solver.max_step, solver.max_time, solver.output_interval.
    pub const TIME: f64 = 1e9;
    /// Largest |angle| (rad) of an impulse: one turn.
    pub const ANGLE: f64 = std::f64::consts::TAU;
    /// Largest constant density (kg/m³).
    pub const DENSITY: f64 = 100.0;
    /// Largest solver.max_steps.
    pub const STEPS: usize = 100_000_000;
    /// Smallest solver.rtol and solver.atol (below it the step control cannot work).
    pub const TOLERANCE_MIN: f64 = 1e-14;
    /// Largest solver.atol.
    pub const ATOL_MAX: f64 = 1e3;
}

/// Declares [`Model`] (fields private to this crate) and [`ModelParts`] (the same fields,
/// public) from one field list, with the moves between them: a field is added once, here.
macro_rules! model_and_parts {
    ($($(#[$doc:meta])* $field:ident: $ty:ty,)*) => {
        /// The validated scenario: every value within its rule, every name resolved, the event
        /// graph sound. The fields are private to this crate: outside it a model is read
        /// through its accessors and changed only through [`Model::set`] (one validated
        /// parameter), [`Model::set_solver`], or [`Model::into_parts`] → edit →
        /// [`ModelParts::build`] (everything re-checked).
        ///
        /// **Adding a field**: one line in the `model_and_parts!` list, one read-only
        /// accessor, its rule in [`Model::check`]; a numeric field that studies vary also gets
        /// a `Param` target (`crate::param`).
        #[derive(Debug, Clone, PartialEq)]
        pub struct Model {
            $($(#[$doc])* pub(crate) $field: $ty,)*
        }

        /// A model taken apart for editing: the same fields, public and unchecked, until
        /// [`ModelParts::build`] checks them all ([`Model::check`]) and gives the model back.
        #[derive(Debug, Clone, PartialEq)]
        pub struct ModelParts {
            $($(#[$doc])* pub $field: $ty,)*
        }

        impl Model {
            /// Take the model apart for editing; [`ModelParts::build`] re-checks it.
            pub fn into_parts(self) -> ModelParts {
                ModelParts { $($field: self.$field,)* }
            }
        }

        impl ModelParts {
            /// Check every invariant ([`Model::check`]) and return the model.
            pub fn build(self) -> Result<Model> {
                let model = Model { $($field: self.$field,)* };
                model.check()?;
                Ok(model)
            }
        }
    };
}

model_and_parts! {
    /// Free text shown in outputs.
    name: String,
    /// Release conditions.
    release: Release,
    /// The atmosphere model.
    atmosphere: Atmosphere,
    /// The wind profile.
    wind: Wind,
    /// The store.
    store: Store,
    /// The parachutes, in the scenario's order.
    parachutes: Vec<Parachute>,
    /// The events of the sequence, in the scenario's order.
    events: Vec<Event>,
    /// Keep the `ṁ_a·Va` term of eq. (5) (false: the paper's eq. 10).
    added_mass_rate_term: bool,
    /// Integrator settings and limits.
    solver: SolverConfig,
}

/// Read-only accessors.
impl Model {
    /// The scenario's name (free text).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The release conditions.
    pub fn release(&self) -> &Release {
        &self.release
    }

    /// The atmosphere model.
    pub fn atmosphere(&self) -> &Atmosphere {
        &self.atmosphere
    }

    /// The wind profile (with its scale).
    pub fn wind(&self) -> &Wind {
        &self.wind
    }

    /// The store.
    pub fn store(&self) -> &Store {
        &self.store
    }

    /// The parachutes, in the scenario's order.
    pub fn parachutes(&self) -> &[Parachute] {
        &self.parachutes
    }

    /// The events of the sequence, in the scenario's order.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// Whether the `ṁ_a·Va` term of eq. (5) is kept (false: the paper's eq. 10).
    pub fn added_mass_rate_term(&self) -> bool {
        self.added_mass_rate_term
    }

    /// The integrator settings and limits.
    pub fn solver(&self) -> &SolverConfig {
        &self.solver
    }

    /// Replace the integrator settings (checked; on error the model is unchanged).
    pub fn set_solver(&mut self, solver: SolverConfig) -> Result<()> {
        solver.check()?;
        self.solver = solver;
        Ok(())
    }
}

/// Read a quantity of `dim` at `path`.
fn q(v: &Value, dim: Dimension, path: &str) -> Result<f64> {
    units::parse_value(v, dim).map_err(|e| Error::unit(path, e))
}

fn opt_q(v: &Option<Value>, dim: Dimension, path: &str, default: f64) -> Result<f64> {
    match v {
        Some(v) => q(v, dim, path),
        None => Ok(default),
    }
}

/// A list longer than `max` elements is refused, naming `path`.
fn list_at_most(n: usize, max: usize, path: &str, what: &str) -> Result<()> {
    if n <= max {
        Ok(())
    } else {
        Err(Error::invalid(
            path,
            format!("{n} {what} are too many (at most {max}: the documented input limit)"),
        ))
    }
}

/// A name longer than [`limits::NAME_CHARS`] characters is refused, naming `path`.
fn name_at_most(name: &str, path: &str) -> Result<()> {
    let n = name.chars().count();
    if n <= limits::NAME_CHARS {
        Ok(())
    } else {
        Err(Error::invalid(
            path,
            format!(
                "a name of {n} characters is too long (at most {})",
                limits::NAME_CHARS
            ),
        ))
    }
}

/// The documented size limits of the raw scenario ([`limits`]): names, wind rows,
/// parachutes, events and actions per event, checked before anything is read.
fn check_sizes(s: &Scenario) -> Result<()> {
    if let Some(name) = &s.name {
        name_at_most(name, "name")?;
    }
    if let Some(w) = &s.wind {
        list_at_most(w.len(), limits::WIND_POINTS, "wind", "wind-table rows")?;
    }
    list_at_most(s.parachutes.len(), limits::PARACHUTES, "parachutes", "parachutes")?;
    list_at_most(s.sequence.len(), limits::EVENTS, "sequence", "events")?;
    for (i, p) in s.parachutes.iter().enumerate() {
        name_at_most(&p.name, &format!("parachutes[{i}].name"))?;
    }
    for (i, e) in s.sequence.iter().enumerate() {
        name_at_most(&e.name, &format!("sequence[{i}].name"))?;
        list_at_most(
            e.actions.len(),
            limits::ACTIONS_PER_EVENT,
            &format!("sequence[{i}].actions"),
            "actions of one event",
        )?;
    }
    Ok(())
}

/// `release`: height, speed, trajectory angle and heading in SI (angles 0 when absent).
fn build_release(r: &scenario::Release) -> Result<Release> {
    Ok(Release {
        altitude: q(&r.altitude, Dimension::Length, "release.altitude")?,
        speed: q(&r.velocity, Dimension::Velocity, "release.velocity")?,
        angle: opt_q(&r.angle, Dimension::Angle, "release.angle", 0.0)?,
        heading: opt_q(&r.heading, Dimension::Angle, "release.heading", 0.0)?,
    })
}

/// `atmosphere`: the ISA at sea level without an offset when absent; `model` picks the form.
fn build_atmosphere(a: Option<&scenario::Atmosphere>) -> Result<Atmosphere> {
    let Some(a) = a else {
        return Ok(Atmosphere::isa(0.0, 0.0));
    };
    match a.model.as_deref().unwrap_or("isa") {
        "isa" => isa_atmosphere(a),
        "constant" => constant_atmosphere(a),
        other => Err(Error::invalid(
            "atmosphere.model",
            format!("unknown model {other:?}: expected \"isa\" or \"constant\""),
        )),
    }
}

/// The ISA's ground elevation and temperature offset (0 when absent); it takes no density.
fn isa_atmosphere(a: &scenario::Atmosphere) -> Result<Atmosphere> {
    if a.density.is_some() {
        return Err(Error::invalid(
            "atmosphere.density",
            "only the \"constant\" model takes a density (the ISA computes it)",
        ));
    }
    Ok(Atmosphere::isa(
        opt_q(
            &a.ground_elevation,
            Dimension::Length,
            "atmosphere.ground_elevation",
            0.0,
        )?,
        opt_q(
            &a.temperature_offset,
            Dimension::Temperature,
            "atmosphere.temperature_offset",
            0.0,
        )?,
    ))
}

/// The constant atmosphere's density, required; it takes nothing else.
fn constant_atmosphere(a: &scenario::Atmosphere) -> Result<Atmosphere> {
    for (f, name) in [
        (&a.ground_elevation, "ground_elevation"),
        (&a.temperature_offset, "temperature_offset"),
    ] {
        if f.is_some() {
            return Err(Error::invalid(
                format!("atmosphere.{name}"),
                "the \"constant\" model takes only a density",
            ));
        }
    }
    let Some(d) = &a.density else {
        return Err(Error::invalid(
            "atmosphere.density",
            "the \"constant\" model needs a density, e.g. \"1.225 kg/m3\"",
        ));
    };
    Ok(Atmosphere::Constant {
        density: q(d, Dimension::Density, "atmosphere.density")?,
    })
}

/// `store`: mass, reference area and drag coefficient in SI.
fn build_store(s: &scenario::Store) -> Result<Store> {
    Ok(Store {
        mass: q(&s.mass, Dimension::Mass, "store.mass")?,
        area: q(&s.area, Dimension::Area, "store.area")?,
        cd: q(&s.cd, Dimension::Dimensionless, "store.cd")?,
    })
}

/// `parachutes`, in order: each named (non-empty, unique) and read into SI.
fn build_parachutes(rows: &[scenario::Parachute]) -> Result<Vec<Parachute>> {
    let mut parachutes: Vec<Parachute> = Vec::with_capacity(rows.len());
    for (i, p) in rows.iter().enumerate() {
        let path = format!("parachutes[{i}]");
        if p.name.trim().is_empty() {
            return Err(Error::invalid(
                format!("{path}.name"),
                "a parachute needs a non-empty name",
            ));
        }
        if let Some(j) = parachutes.iter().position(|c| c.name == p.name) {
            return Err(Error::invalid(
                format!("{path}.name"),
                format!("duplicate parachute name {:?} (also parachutes[{j}])", p.name),
            ));
        }
        parachutes.push(build_parachute(p, &path)?);
    }
    Ok(parachutes)
}

/// One parachute at `path` (`parachutes[i]`), its fields read in the order they are listed.
fn build_parachute(p: &scenario::Parachute, path: &str) -> Result<Parachute> {
    Ok(Parachute {
        name: p.name.clone(),
        mass: q(&p.mass, Dimension::Mass, &format!("{path}.mass"))?,
        area: q(&p.area, Dimension::Area, &format!("{path}.area"))?,
        cd: q(&p.cd, Dimension::Dimensionless, &format!("{path}.cd"))?,
        k: q(
            &p.added_mass_coefficient,
            Dimension::Dimensionless,
            &format!("{path}.added_mass_coefficient"),
        )?,
        opening_force_coefficient: build_opening_force_coefficient(
            p.opening_force_coefficient.as_ref(),
            path,
        )?,
        filling: build_filling(&p.filling, path)?,
        count: build_count(p.count.as_ref(), path)?,
        law: build_law(p.filling.law.as_deref(), path)?,
        reefing: build_reefing(p.reefing.as_deref().unwrap_or(&[]), path)?,
    })
}

/// `parachutes[i].opening_force_coefficient`: Knacke's `Cx`, positive when given.
fn build_opening_force_coefficient(v: Option<&Value>, path: &str) -> Result<Option<f64>> {
    let Some(v) = v else { return Ok(None) };
    let path = format!("{path}.opening_force_coefficient");
    let x = q(v, Dimension::Dimensionless, &path)?;
    if !(x.is_finite() && x > 0.0) {
        return Err(Error::invalid(
            path,
            format!("must be a positive number (Knacke's Cx, typically 1 to 2), got {x}"),
        ));
    }
    Ok(Some(x))
}

/// `parachutes[i].filling`: the constants A, B, C of eqs. 13 and 14.
fn build_filling(f: &scenario::Filling, path: &str) -> Result<FillingConstants> {
    let constant = |v: &Value, name: &str| q(v, Dimension::Dimensionless, &format!("{path}.filling.{name}"));
    Ok(FillingConstants {
        a: constant(&f.a, "a")?,
        b: constant(&f.b, "b")?,
        c: constant(&f.c, "c")?,
    })
}

/// `solver`: each given setting over [`SolverConfig::default`]'s.
fn build_solver(sv: Option<&scenario::Solver>) -> Result<SolverConfig> {
    let mut solver = SolverConfig::default();
    let Some(sv) = sv else { return Ok(solver) };
    if let Some(name) = &sv.method {
        solver.method = build_method(name)?;
    }
    if let Some(r) = sv.rtol {
        solver.rtol = r;
    }
    if let Some(a) = sv.atol {
        solver.atol = a;
    }
    solver.max_step = opt_q(&sv.max_step, Dimension::Time, "solver.max_step", solver.max_step)?;
    solver.max_time = opt_q(&sv.max_time, Dimension::Time, "solver.max_time", solver.max_time)?;
    solver.output_interval = opt_q(
        &sv.output_interval,
        Dimension::Time,
        "solver.output_interval",
        solver.output_interval,
    )?;
    if let Some(n) = sv.max_steps {
        solver.max_steps = usize::try_from(n).unwrap_or(usize::MAX);
    }
    Ok(solver)
}

/// `solver.method`: `"dopri5"`, `"tsit5"` or `"dop853"`.
fn build_method(name: &str) -> Result<Method> {
    match name {
        "dopri5" => Ok(Method::Dopri5),
        "tsit5" => Ok(Method::Tsit5),
        "dop853" => Ok(Method::Dop853),
        other => Err(Error::invalid(
            "solver.method",
            format!("unknown method {other:?}: expected \"dopri5\", \"tsit5\" or \"dop853\""),
        )),
    }
}

impl Model {
    /// Parse scenario text and validate it.
    pub fn from_json_str(text: &str) -> Result<Self> {
        let v = scenario::parse_json(text)?;
        Self::from_value(&v)
    }

    /// Validate a scenario given as a JSON value.
    pub fn from_value(v: &Value) -> Result<Self> {
        let raw = scenario::from_value(v)?;
        Self::from_scenario(&raw)
    }

    /// Validate the raw scenario tree.
    pub fn from_scenario(s: &Scenario) -> Result<Self> {
        check_sizes(s)?;
        let release = build_release(&s.release)?;
        let atmosphere = build_atmosphere(s.atmosphere.as_ref())?;
        let wind = build_wind(s.wind.as_deref().unwrap_or(&[]))?;
        let store = build_store(&s.store)?;
        let parachutes = build_parachutes(&s.parachutes)?;
        let events = build_events(s, &parachutes)?;
        let added_mass_rate_term = s
            .model
            .as_ref()
            .and_then(|m| m.added_mass_rate_term)
            .unwrap_or(true);
        let solver = build_solver(s.solver.as_ref())?;
        let model = Model {
            name: s.name.clone().unwrap_or_else(|| "unnamed scenario".into()),
            release,
            atmosphere,
            wind,
            store,
            parachutes,
            events,
            added_mass_rate_term,
            solver,
        };
        model.check()?;
        Ok(model)
    }

    /// Check every invariant of the model: each value's rule (the rule [`Model::set`] applies
    /// to one value), the joint rules (atmosphere top, wind table, filling shape), the event
    /// graph ([`check_events`]) and the solver settings. [`ModelParts::build`] runs it.
    pub fn check(&self) -> Result<()> {
        use crate::param::Target::*;
        for t in [ReleaseAltitude, ReleaseVelocity, ReleaseAngle, ReleaseHeading] {
            self.check_value(t)?;
        }
        self.atmosphere.check(self.release.altitude)?;
        self.wind.check()?;
        for t in [StoreMass, StoreArea, StoreCd] {
            self.check_value(t)?;
        }
        for i in 0..self.parachutes.len() {
            for t in [
                ChuteMass(i),
                ChuteArea(i),
                ChuteCd(i),
                ChuteK(i),
                ChuteA(i),
                ChuteB(i),
                ChuteC(i),
            ] {
                self.check_value(t)?;
            }
            self.check_filling_shape(i)?;
            self.check_cluster_and_stages(i)?;
        }
        check_events(&self.events, &self.parachutes)?;
        for (e, ev) in self.events.iter().enumerate() {
            self.check_value(self.trigger_param(e)?.target())?;
            for (a, act) in ev.actions.iter().enumerate() {
                let targets: &[_] = match act {
                    Action::Deploy { .. } => &[LineStretchDelay(e, a)],
                    Action::Release { .. } => &[],
                    Action::Impulse { .. } => {
                        &[ImpulseForce(e, a), ImpulseDuration(e, a), ImpulseAngle(e, a)]
                    }
                };
                for &t in targets {
                    self.check_value(t)?;
                }
            }
        }
        self.solver.check()
    }

    /// `S*(τ)` of parachute `i` must not shrink during filling:
    /// `dS*/dτ = A·B·τ^(B−1) + 2(1−A)·τ ≥ 0` on (0, 1).
    pub(crate) fn check_filling_shape(&self, i: usize) -> Result<()> {
        let Some(p) = self.parachutes.get(i) else {
            return Ok(());
        };
        let f = &p.filling;
        if filling_is_monotone(f.a, f.b) {
            return Ok(());
        }
        Err(Error::invalid(
            format!("parachutes[{i}].filling.a"),
            format!(
                "with A = {} and B = {} the drag area would shrink or go negative during filling",
                f.a, f.b
            ),
        ))
    }

    /// Refuse a trajectory output of more than [`limits::TRAJECTORY_ROWS`] rows for a flight
    /// of `duration` s (one row every `solver.output_interval`, plus one per event, per fill
    /// start and end and at impact), naming `solver.output_interval` and the interval needed.
    pub fn check_trajectory_rows(&self, duration: f64) -> Result<()> {
        let interval = self.solver.output_interval;
        let extra = self.events.len() + 2 * self.parachutes.len() + 2;
        let budget = (limits::TRAJECTORY_ROWS - extra) as f64;
        let rows = (duration / interval).floor() + 1.0;
        if duration.is_finite() && rows <= budget {
            return Ok(());
        }
        let needed = duration / (budget - 1.0);
        Err(Error::invalid(
            "solver.output_interval",
            format!(
                "an output interval of {interval:e} s over this {duration:.3} s flight would write \
                 about {rows:.3e} trajectory rows (at most {}): use an interval of at least {needed:.3e} s",
                limits::TRAJECTORY_ROWS
            ),
        ))
    }

    /// Index of the parachute named `name`.
    pub fn parachute_index(&self, name: &str) -> Option<usize> {
        self.parachutes.iter().position(|p| p.name == name)
    }

    /// Index of the event named `name`.
    pub fn event_index(&self, name: &str) -> Option<usize> {
        self.events.iter().position(|e| e.name == name)
    }
}

/// True when `S*(τ) = Aτ^B + (1−A)τ²` never decreases on (0, 1) (so it stays in [0, 1]).
pub fn filling_is_monotone(a: f64, b: f64) -> bool {
    if !(a.is_finite() && b.is_finite()) {
        return false;
    }
    // dS*/dτ / τ = A·B·τ^(B−2) + 2(1−A). For A ∈ [0,1] both terms are ≥ 0.
    if (0.0..=1.0).contains(&a) {
        return true;
    }
    if a < 0.0 {
        // A·B·τ^(B−2) is most negative at τ = 1 when B ≥ 2, as τ → 0 when B < 2.
        if b < 2.0 {
            return false;
        }
        return a * b + 2.0 * (1.0 - a) >= 0.0;
    }
    // A > 1: 2(1−A) < 0; A·B·τ^(B−2) is smallest as τ → 0 when B > 2, at τ = 1 when B < 2.
    if b > 2.0 {
        false
    } else if b == 2.0 {
        2.0 * a + 2.0 * (1.0 - a) >= 0.0
    } else {
        a * b + 2.0 * (1.0 - a) >= 0.0
    }
}

/// `sequence`: every event named (non-empty, unique), its trigger and its actions resolved to
/// indices, then the event graph checked ([`check_events`]).
fn build_events(s: &Scenario, chutes: &[Parachute]) -> Result<Vec<Event>> {
    let names: Vec<&str> = s.sequence.iter().map(|e| e.name.as_str()).collect();
    check_event_names(&s.sequence)?;
    let mut owners = ActionOwners {
        deployed_by: vec![None; chutes.len()],
        released_by: vec![None; chutes.len()],
    };
    let mut events = Vec::new();
    for (i, e) in s.sequence.iter().enumerate() {
        let trigger = build_trigger(&e.trigger, &format!("sequence[{i}].trigger"), &names)?;
        let mut actions = Vec::new();
        for (a, act) in e.actions.iter().enumerate() {
            actions.push(build_action(act, (i, a), chutes, &mut owners)?);
        }
        events.push(Event {
            name: e.name.clone(),
            trigger,
            actions,
        });
    }
    check_events(&events, chutes)?;
    Ok(events)
}

/// Every event of the sequence has a non-empty name that no earlier event has.
fn check_event_names(sequence: &[scenario::Event]) -> Result<()> {
    for (i, e) in sequence.iter().enumerate() {
        if e.name.trim().is_empty() {
            return Err(Error::invalid(
                format!("sequence[{i}].name"),
                "an event needs a non-empty name",
            ));
        }
        if let Some(j) = sequence[..i].iter().position(|n| n.name == e.name) {
            return Err(Error::invalid(
                format!("sequence[{i}].name"),
                format!("duplicate event name {:?} (also sequence[{j}])", e.name),
            ));
        }
    }
    Ok(())
}

/// The trigger at `tp` (`sequence[i].trigger`) in exactly one of its three forms; an `after`
/// names one of `names`, the sequence's events.
fn build_trigger(t: &scenario::Trigger, tp: &str, names: &[&str]) -> Result<Trigger> {
    Ok(match (&t.time, &t.after, &t.delay, &t.height_below) {
        (Some(time), None, None, None) => Trigger::Time(q(time, Dimension::Time, &format!("{tp}.time"))?),
        (None, Some(after), delay, None) => {
            let Some(j) = names.iter().position(|n| n == after) else {
                return Err(Error::invalid(
                    format!("{tp}.after"),
                    format!("no event named {after:?} in the sequence (events: {})", names.join(", ")),
                ));
            };
            let Some(delay) = delay else {
                return Err(Error::invalid(
                    format!("{tp}.delay"),
                    "an \"after\" trigger needs a delay, e.g. \"3 s\"",
                ));
            };
            Trigger::After {
                event: j,
                delay: q(delay, Dimension::Time, &format!("{tp}.delay"))?,
            }
        }
        (None, None, None, Some(h)) => {
            Trigger::HeightBelow(q(h, Dimension::Length, &format!("{tp}.height_below"))?)
        }
        (None, None, Some(_), None) => {
            return Err(Error::invalid(
                format!("{tp}.delay"),
                "a delay needs \"after\": the event it follows",
            ))
        }
        _ => {
            return Err(Error::invalid(
                tp,
                "expected exactly one trigger: {\"time\": ...}, {\"after\": EVENT, \"delay\": ...} or {\"height_below\": ...}",
            ))
        }
    })
}

/// The (event, action) that deploys and the one that releases each parachute so far, while
/// the sequence is read: a second deploy or release of one parachute is refused naming the first.
struct ActionOwners {
    deployed_by: Vec<Option<(usize, usize)>>,
    released_by: Vec<Option<(usize, usize)>>,
}

/// Action `a` of event `i` in exactly one of its three forms, its parachute resolved to an
/// index; only a deploy takes a line-stretch delay.
fn build_action(
    act: &scenario::Action,
    (i, a): (usize, usize),
    chutes: &[Parachute],
    owners: &mut ActionOwners,
) -> Result<Action> {
    let ap = format!("sequence[{i}].actions[{a}]");
    let action = match (&act.deploy, &act.release, &act.impulse) {
        (Some(name), None, None) => {
            let c = parachute_named(chutes, name, &format!("{ap}.deploy"))?;
            if let Some((pe, pa)) = owners.deployed_by[c] {
                return Err(Error::invalid(
                    format!("{ap}.deploy"),
                    format!("parachute {name:?} is already deployed by sequence[{pe}].actions[{pa}]"),
                ));
            }
            owners.deployed_by[c] = Some((i, a));
            let lsd = format!("{ap}.line_stretch_delay");
            Action::Deploy {
                parachute: c,
                line_stretch_delay: opt_q(&act.line_stretch_delay, Dimension::Time, &lsd, 0.0)?,
            }
        }
        (None, Some(name), None) => {
            let c = parachute_named(chutes, name, &format!("{ap}.release"))?;
            if let Some((pe, pa)) = owners.released_by[c] {
                return Err(Error::invalid(
                    format!("{ap}.release"),
                    format!(
                        "parachute {name:?} is not attached any more: sequence[{pe}].actions[{pa}] releases it"
                    ),
                ));
            }
            owners.released_by[c] = Some((i, a));
            Action::Release { parachute: c }
        }
        (None, None, Some(imp)) => build_impulse(imp, &ap)?,
        _ => return Err(Error::invalid(
            ap,
            "expected exactly one action: {\"deploy\": NAME}, {\"release\": NAME} or {\"impulse\": {...}}",
        )),
    };
    if act.line_stretch_delay.is_some() && act.deploy.is_none() {
        return Err(Error::invalid(
            format!("{ap}.line_stretch_delay"),
            "only a deploy action has a line-stretch delay",
        ));
    }
    Ok(action)
}

/// The impulse of the action at `ap`: force, duration and angle (0 when absent) in SI.
fn build_impulse(imp: &scenario::Impulse, ap: &str) -> Result<Action> {
    Ok(Action::Impulse {
        force: q(&imp.force, Dimension::Force, &format!("{ap}.impulse.force"))?,
        duration: q(&imp.duration, Dimension::Time, &format!("{ap}.impulse.duration"))?,
        angle: opt_q(&imp.angle, Dimension::Angle, &format!("{ap}.impulse.angle"), 0.0)?,
    })
}

/// The index of the parachute named `name`, or an error at `path` listing the names there are.
fn parachute_named(chutes: &[Parachute], name: &str, path: &str) -> Result<usize> {
    chutes.iter().position(|c| c.name == name).ok_or_else(|| {
        let have: Vec<&str> = chutes.iter().map(|c| c.name.as_str()).collect();
        Error::invalid(
            path,
            format!(
                "unknown parachute {name:?} (parachutes: {})",
                crate::paths::names_or_none(&have)
            ),
        )
    })
}

/// The event graph's invariants: every `after` names an event of the sequence and no event
/// waits for itself through a cycle of them; every action names a parachute of the model,
/// each parachute is deployed at most once and released at most once, and not released
/// before it is deployed where the sequence fixes both times ([`check_release_order`]).
pub fn check_events(events: &[Event], chutes: &[Parachute]) -> Result<()> {
    let mut deployed_by: Vec<Option<(usize, usize)>> = vec![None; chutes.len()];
    let mut released_by: Vec<Option<(usize, usize)>> = vec![None; chutes.len()];
    for (e, ev) in events.iter().enumerate() {
        if let Trigger::After { event, .. } = ev.trigger {
            if event >= events.len() {
                return Err(Error::invalid(
                    format!("sequence[{e}].trigger.after"),
                    format!(
                        "refers to event {event}, but the sequence has {} events",
                        events.len()
                    ),
                ));
            }
        }
        for (a, act) in ev.actions.iter().enumerate() {
            let (c, slots, verb) = match *act {
                Action::Deploy { parachute, .. } => (parachute, &mut deployed_by, "deploy"),
                Action::Release { parachute } => (parachute, &mut released_by, "release"),
                Action::Impulse { .. } => continue,
            };
            let Some(slot) = slots.get_mut(c) else {
                return Err(Error::invalid(
                    format!("sequence[{e}].actions[{a}].{verb}"),
                    format!(
                        "refers to parachute {c}, but the model has {} parachutes",
                        chutes.len()
                    ),
                ));
            };
            if let Some((pe, pa)) = *slot {
                return Err(Error::invalid(
                    format!("sequence[{e}].actions[{a}].{verb}"),
                    format!(
                        "parachute {:?} is {verb}d twice (also by sequence[{pe}].actions[{pa}])",
                        chutes[c].name
                    ),
                ));
            }
            *slot = Some((e, a));
        }
    }
    for start in 0..events.len() {
        let mut cur = start;
        for _ in 0..=events.len() {
            let Trigger::After { event, .. } = events[cur].trigger else {
                break;
            };
            if event == start {
                return Err(Error::invalid(
                    format!("sequence[{start}].trigger.after"),
                    format!(
                        "event {:?} waits for itself through a cycle of \"after\" triggers",
                        events[start].name
                    ),
                ));
            }
            cur = event;
        }
    }
    check_release_order(events, chutes)
}

/// No parachute is released before it is deployed, where both times are fixed by the
/// sequence ([`fixed_time`]; at equal times, or in one event, the action order decides).
/// Allocates nothing unless it fails: [`Model::set`] runs it after an event time changes.
pub fn check_release_order(events: &[Event], chutes: &[Parachute]) -> Result<()> {
    let actions = || {
        events
            .iter()
            .enumerate()
            .flat_map(|(e, ev)| ev.actions.iter().enumerate().map(move |(a, act)| (e, a, act)))
    };
    for (re, ra, act) in actions() {
        let Action::Release { parachute: c } = *act else {
            continue;
        };
        let deploy =
            actions().find(|(_, _, d)| matches!(d, Action::Deploy { parachute, .. } if *parachute == c));
        let Some((de, da, _)) = deploy else {
            continue;
        };
        let before = match (fixed_time(events, de), fixed_time(events, re)) {
            (Some(td), Some(tr)) => tr < td || (tr == td && (re, ra) < (de, da)),
            _ => de == re && ra < da,
        };
        if before {
            let name = chutes.get(c).map_or("?", |p| p.name.as_str());
            return Err(Error::invalid(
                format!("sequence[{de}].actions[{da}].deploy"),
                format!(
                    "parachute {name:?} is not attached any more when event {:?} deploys it: event {:?} releases it first",
                    events[de].name, events[re].name
                ),
            ));
        }
    }
    Ok(())
}

/// The firing time of event `i` when it is known without flying: a time trigger, or an
/// `after` chain rooted in one (`None` for a height trigger in the chain, a cycle or a
/// dangling reference). The walk is bounded by the number of events.
pub fn fixed_time(events: &[Event], i: usize) -> Option<f64> {
    let mut t = 0.0;
    let mut cur = i;
    for _ in 0..=events.len() {
        match events.get(cur)?.trigger {
            Trigger::Time(t0) => return Some(t + t0),
            Trigger::After { event, delay } => {
                t += delay;
                cur = event;
            }
            Trigger::HeightBelow(_) => return None,
        }
    }
    None
}

/// Firing times known without flying ([`fixed_time`] of every event).
pub fn fixed_times(events: &[Event]) -> Vec<Option<f64>> {
    (0..events.len()).map(|i| fixed_time(events, i)).collect()
}

/// The wind table in one of its two forms: every row with a `direction` or none.
fn build_wind(rows: &[scenario::WindPoint]) -> Result<Wind> {
    let mut points = Vec::with_capacity(rows.len());
    let mut directions = Vec::new();
    let form = rows.first().map(|r| r.direction.is_some());
    for (i, p) in rows.iter().enumerate() {
        points.push((
            q(&p.height, Dimension::Length, &format!("wind[{i}].height"))?,
            q(&p.speed, Dimension::Velocity, &format!("wind[{i}].speed"))?,
        ));
        match (&p.direction, form) {
            (Some(d), Some(true)) => {
                directions.push(q(d, Dimension::Angle, &format!("wind[{i}].direction"))?);
            }
            (None, Some(false)) => {}
            (d, _) => {
                let (has, lacks) = if d.is_some() { (i, 0) } else { (0, i) };
                return Err(Error::invalid(
                    format!("wind[{i}].direction"),
                    format!(
                        "one wind table uses one form: wind[{has}] gives a direction and wind[{lacks}] \
                         does not (give every row a direction, or none)"
                    ),
                ));
            }
        }
    }
    Ok(match form {
        Some(true) => Wind::with_directions(points, directions),
        _ => Wind::new(points, 1.0),
    })
}

/// `parachutes[i].count`: a whole number ≥ 1 (1 when absent).
fn build_count(v: Option<&Value>, path: &str) -> Result<f64> {
    let Some(v) = v else { return Ok(1.0) };
    match v.as_f64() {
        Some(n) if v.is_number() => Ok(n),
        _ => Err(Error::invalid(
            format!("{path}.count"),
            format!("expected a whole number of canopies ≥ 1, found {v}"),
        )),
    }
}

/// `parachutes[i].filling.law`: `"time"` (the default) or `"distance"`.
fn build_law(v: Option<&str>, path: &str) -> Result<FillLaw> {
    match v {
        None | Some("time") => Ok(FillLaw::Time),
        Some("distance") => Ok(FillLaw::Distance),
        Some(other) => Err(Error::invalid(
            format!("{path}.filling.law"),
            format!("unknown law {other:?}: expected \"time\" or \"distance\""),
        )),
    }
}

fn build_reefing(rows: &[scenario::Reefing], path: &str) -> Result<Vec<ReefStage>> {
    let mut out = Vec::with_capacity(rows.len());
    for (k, r) in rows.iter().enumerate() {
        let p = format!("{path}.reefing[{k}]");
        let constant = |v: Option<&Value>, name: &str| -> Result<Option<f64>> {
            v.map(|v| q(v, Dimension::Dimensionless, &format!("{p}.filling.{name}")))
                .transpose()
        };
        let f = r.filling.as_ref();
        out.push(ReefStage {
            drag_area_ratio: q(
                &r.drag_area_ratio,
                Dimension::Dimensionless,
                &format!("{p}.drag_area_ratio"),
            )?,
            disreef_after: q(&r.disreef_after, Dimension::Time, &format!("{p}.disreef_after"))?,
            a: constant(f.and_then(|f| f.a.as_ref()), "a")?,
            b: constant(f.and_then(|f| f.b.as_ref()), "b")?,
            c: constant(f.and_then(|f| f.c.as_ref()), "c")?,
        });
    }
    Ok(out)
}

/// Largest cluster count (canopies of one parachute entry).
pub const MAX_COUNT: f64 = 1000.0;

impl Model {
    /// Parachute `i`'s cluster count and reefed stages follow MODEL.md's rules: a whole
    /// count in 1..=[`MAX_COUNT`]; ratios strictly increasing in (0, 1); disreef times
    /// strictly increasing and > 0; every stage's `B ≥ 1`, `C > 0` and a filling that does
    /// not shrink. Paths are built only for an error.
    pub(crate) fn check_cluster_and_stages(&self, i: usize) -> Result<()> {
        let Some(p) = self.parachutes.get(i) else {
            return Ok(());
        };
        check_count(p.count, || format!("parachutes[{i}].count"))?;
        let mut prev: Option<&ReefStage> = None;
        for (k, r) in p.reefing.iter().enumerate() {
            let rp = |f: &str| format!("parachutes[{i}].reefing[{k}].{f}");
            check_ratio(r.drag_area_ratio, || rp("drag_area_ratio"))?;
            check_disreef(r.disreef_after, || rp("disreef_after"))?;
            if let Some(q) = prev {
                let rows = [
                    (
                        r.drag_area_ratio,
                        q.drag_area_ratio,
                        "drag_area_ratio",
                        "reefed ratios",
                        "",
                    ),
                    (
                        r.disreef_after,
                        q.disreef_after,
                        "disreef_after",
                        "disreef times",
                        " s",
                    ),
                ];
                for (now, before, field, what, unit) in rows {
                    if now <= before {
                        return Err(Error::invalid(
                            rp(field),
                            format!("{what} must increase strictly: {now}{unit} follows {before}{unit}"),
                        ));
                    }
                }
            }
            for (v, name) in [(r.a, "a"), (r.b, "b"), (r.c, "c")] {
                if let Some(v) = v {
                    at_most(
                        v,
                        limits::COEFFICIENT,
                        || rp(&format!("filling.{name}")),
                        "a filling constant",
                        "",
                    )?;
                }
            }
            let f = p.stage_filling(k);
            if f.b < 1.0 {
                return Err(Error::invalid(
                    rp("filling.b"),
                    format!("B must be at least 1 in every stage, found {}", f.b),
                ));
            }
            positive(f.c, || rp("filling.c"), "the filling constant C")?;
            if !filling_is_monotone(f.a, f.b) {
                return Err(Error::invalid(
                    rp("filling.a"),
                    format!(
                        "with A = {} and B = {} the drag area would shrink during this stage's fill",
                        f.a, f.b
                    ),
                ));
            }
            prev = Some(r);
        }
        Ok(())
    }
}

/// A cluster count: a whole number in 1..=[`MAX_COUNT`].
pub(crate) fn check_count(n: f64, path: impl FnOnce() -> String) -> Result<()> {
    if n.is_finite() && n >= 1.0 && n == n.trunc() && n <= MAX_COUNT {
        return Ok(());
    }
    Err(Error::invalid(
        path(),
        format!("expected a whole number of canopies in 1..={MAX_COUNT}, found {n}"),
    ))
}

/// A reefed drag-area ratio: strictly between 0 and 1.
pub(crate) fn check_ratio(x: f64, path: impl FnOnce() -> String) -> Result<()> {
    if x > 0.0 && x < 1.0 {
        return Ok(());
    }
    Err(Error::invalid(
        path(),
        format!("a reefed drag-area ratio must lie strictly between 0 and 1, found {x}"),
    ))
}

/// A disreef time after line stretch: positive, within the time limit.
pub(crate) fn check_disreef(d: f64, path: impl FnOnce() -> String) -> Result<()> {
    if d > 0.0 && d <= limits::TIME {
        return Ok(());
    }
    Err(Error::invalid(
        path(),
        format!(
            "the disreef time after line stretch must be positive (at most {:e} s), found {d} s",
            limits::TIME
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn standard() -> Value {
        serde_json::from_str(include_str!("../../../configs/sirac.json")).unwrap()
    }

    #[test]
    fn set_by_param_equals_set_by_path() {
        // One mechanism: a numeric path set in the JSON (as `--set` does) and the same path
        // resolved to a Param and set on the validated model give the same model.
        let cases: &[(&str, Value, f64)] = &[
            ("release.altitude", json!("400 m"), 400.0),
            ("release.velocity", json!("50 m/s"), 50.0),
            ("release.angle", json!("10 deg"), 10f64.to_radians()),
            ("store.mass", json!("72 kg"), 72.0),
            ("store.cd", json!(0.25), 0.25),
            ("parachutes.drag.area", json!("50 m2"), 50.0),
            ("parachutes.pilot.filling.c", json!(4.5), 4.5),
            ("parachutes.drag.added_mass_coefficient", json!(0.7), 0.7),
            ("sequence.timer1.trigger.time", json!("8 s"), 8.0),
            ("sequence.rocket.trigger.delay", json!("2 s"), 2.0),
            (
                "sequence.rocket.actions.0.line_stretch_delay",
                json!("0.7 s"),
                0.7,
            ),
            ("sequence.timer1.actions.1.impulse.force", json!("0.5 kN"), 500.0),
            ("atmosphere.temperature_offset", json!("15 K"), 15.0),
        ];
        let doc = standard();
        let base = Model::from_value(&doc).unwrap();
        for (path, text, si) in cases {
            let mut edited = doc.clone();
            crate::paths::set(&mut edited, path, text.clone()).unwrap();
            let by_path = Model::from_value(&edited).unwrap();
            let mut by_param = base.clone();
            let p = base.param(path).unwrap();
            by_param.set(p, *si).unwrap();
            assert!((by_param.get(p).unwrap() - si).abs() < 1e-12, "{path}");
            // Compare through the parameter and a full flight (floating-point unit factors).
            assert!(
                (by_path.get(p).unwrap() - si).abs() < 1e-12,
                "{path}: {} vs {si}",
                by_path.get(p).unwrap()
            );
            let (a, b) = (
                crate::fly_summary(&by_path).unwrap(),
                crate::fly_summary(&by_param).unwrap(),
            );
            assert!((a.impact.time - b.impact.time).abs() < 1e-12, "{path}");
        }
    }

    #[test]
    fn trajectory_rows_are_bounded_before_recording() {
        let mut m = Model::from_value(&standard()).unwrap();
        m.solver.output_interval = 1e-6;
        // Summary-only flights do not record rows: unaffected.
        let t = crate::fly_summary(&m).unwrap().impact.time;
        let opts = crate::FlyOptions { trajectory: true };
        let t0 = std::time::Instant::now();
        match crate::fly(&m, opts).unwrap_err() {
            Error::Invalid { path, message, .. } => {
                assert_eq!(path, "solver.output_interval");
                assert!(message.contains("at least"), "{message}");
            }
            e => panic!("{e:?}"),
        }
        assert!(t0.elapsed().as_secs() < 30, "refused before recording");
        // The bound itself: T / interval + 1 rows against 10^6 minus the event and filling rows.
        let extra = (m.events.len() + 2 * m.parachutes.len() + 2) as f64;
        let fits = t / (limits::TRAJECTORY_ROWS as f64 - extra - 2.0);
        m.solver.output_interval = fits;
        assert!(m.check_trajectory_rows(t).is_ok());
        m.solver.output_interval = t / (limits::TRAJECTORY_ROWS as f64 - extra + 1.0);
        assert!(m.check_trajectory_rows(t).is_err());
    }

    #[test]
    fn param_errors_name_the_path() {
        let doc = standard();
        let m = Model::from_value(&doc).unwrap();
        assert!(m
            .param("parachutes.main.area")
            .unwrap_err()
            .to_string()
            .contains("pilot, drag"));
        assert!(m.param("store.colour").is_err());
        assert!(m
            .param("sequence.rocket.trigger.time")
            .unwrap_err()
            .to_string()
            .contains("no time trigger"));
        assert!(
            m.param("atmosphere.density").is_err(),
            "ISA has no density parameter"
        );
        let mut m2 = m.clone();
        let p = m.param("parachutes.drag.area").unwrap();
        let err = m2.set(p, -1.0).unwrap_err();
        assert!(err.to_string().contains("parachutes[1].area"), "{err}");
        assert_eq!(m2, m, "a rejected set leaves the model unchanged");
        // A non-finite value names the field, not the enum variant.
        let err = m2.set(p, f64::INFINITY).unwrap_err().to_string();
        assert!(err.starts_with("parachutes[1].area: "), "{err}");
        let p = m.param("sequence.timer1.actions.1.impulse.duration").unwrap();
        assert_eq!(m.param_path(p), "sequence[1].actions[1].impulse.duration");
        let err = m2.set(p, f64::NAN).unwrap_err().to_string();
        assert!(
            err.starts_with("sequence[1].actions[1].impulse.duration: "),
            "{err}"
        );
    }

    #[test]
    fn filling_monotonicity_boundaries() {
        // dS*/dτ = τ [A B τ^(B−2) + 2(1 − A)] ≥ 0 on (0, 1), checked by brute force.
        let brute = |a: f64, b: f64| {
            (1..2000).all(|i| {
                let t = f64::from(i) / 2000.0;
                a * b * t.powf(b - 1.0) + 2.0 * (1.0 - a) * t >= -1e-12
            })
        };
        for &a in &[-3.0, -1.0, -0.2, 0.0, 0.5, 1.0, 1.2, 2.0, 5.0] {
            for &b in &[1.0, 1.5, 2.0, 2.5, 3.0, 6.0] {
                assert_eq!(filling_is_monotone(a, b), brute(a, b), "A={a} B={b}");
            }
        }
    }
}
