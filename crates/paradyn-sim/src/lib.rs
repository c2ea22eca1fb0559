//! paradyn-sim — the flight model of a parachute-retarded store.
//!
//! Pure: no files, no printing, no command line. A scenario comes in as JSON text or a
//! `serde_json::Value`, is validated once into a [`model::Model`], and is flown by
//! [`flight::fly`]. The physics is `docs/model.md` (the paper's eqs. 1–14).
//!
//! # How one flight flows
//!
//! ```text
//! JSON text ─ scenario::parse_json ─▶ Value ─ scenario::from_value ─▶ Scenario   (as written)
//!   ─ Model::from_scenario ─▶ Model        (SI, names resolved to indices, every rule checked)
//!   ─ fly / fly_summary ─▶ Flight { summary: Summary, trajectory: Option<Trajectory> }
//! ```
//!
//! [`Model::from_json_str`] and [`Model::from_value`] run the first steps in one call. A
//! model is changed only through its checked setters ([`Model::set`] with a [`Param`] got by
//! dotted path, [`Model::set_solver`]) or [`Model::into_parts`] → edit →
//! [`ModelParts::build`], so [`fly`] only ever sees a valid model.
//!
//! # The modules
//!
//! - [`scenario`]: the file as written, a serde tree mirroring the JSON (quantities still
//!   numbers or strings with a unit), and the strict JSON reader.
//! - [`units`]: quantities with units (`"1500 ft"`) read into SI against their [`units::Dimension`].
//! - [`model`]: the validated [`Model`] and its rules; [`param`]: its numeric parameters by
//!   dotted path; [`paths`]: the same paths applied to a scenario's JSON before validation.
//! - [`atmosphere`], [`wind`], [`filling`]: `ρ(h)` and `dρ/dh`, the wind profile `w(h)`,
//!   the filling law `S*(τ)` (eqs. 13, 14).
//! - [`flight`]: the equations of motion (eqs. 1, 2, 5) integrated piecewise between
//!   breakpoints, each canopy's opening a state machine (the private `canopy` module), events
//!   and the ground located on the dense output; [`ode`] with [`dopri5`], [`tsit5`] and
//!   [`dop853`]: the embedded Runge–Kutta driver and its three tableaux; [`rosenbrock`]: the
//!   stiffly stable method of a long descent; [`roots`]: Brent's root finder and extremum
//!   search.
//! - [`summary`]: what a flight reports ([`Flight`], [`Summary`], the trajectory rows);
//!   [`finite`]: the check that no NaN or infinity is written; [`error`]: the crate's one
//!   error enum.
//!
//! # Example: a drop from rest against its closed form
//!
//! A store alone, released at rest from `h0 = 1000 m` in air of constant density. Along the
//! fall `v dv/dx = g (1 − v²/V_t²)` with the terminal velocity `V_t = √(2 m g / (ρ Cd S))`,
//! so after falling `h0` the speed is `V_t·√(1 − exp(−2 g h0 / V_t²))` (docs/model.md,
//! *Terminal velocity*).
//!
//! ```
//! use paradyn_sim::{fly_summary, model::G, Model};
//!
//! let model = Model::from_json_str(r#"{
//!     "release": {"altitude": "1000 m", "velocity": 0},
//!     "atmosphere": {"model": "constant", "density": "1.2 kg/m3"},
//!     "store": {"mass": "70 kg", "area": "0.037 m2", "cd": 0.2},
//!     "parachutes": [],
//!     "sequence": []
//! }"#)?;
//! let summary = fly_summary(&model)?;
//!
//! let (m, rho, cds, h0) = (70.0, 1.2, 0.2 * 0.037, 1000.0);
//! let vt = (2.0 * m * G / (rho * cds)).sqrt();
//! let v_impact = vt * (1.0 - (-2.0 * G * h0 / (vt * vt)).exp()).sqrt();
//! assert!((summary.impact.velocity - v_impact).abs() < 1e-5 * v_impact);
//! // The one stage's terminal velocity is the same closed form.
//! assert!((summary.stages[0].terminal_velocity - vt).abs() < 1e-9 * vt);
//! # Ok::<(), paradyn_sim::Error>(())
//! ```
#![warn(missing_docs)]

pub mod atmosphere;
mod canopy;
pub mod dop853;
pub mod dopri5;
pub mod error;
pub mod filling;
pub mod finite;
pub mod flight;
pub mod model;
pub mod ode;
pub mod param;
pub mod paths;
pub mod roots;
pub mod rosenbrock;
pub mod scenario;
pub mod summary;
pub mod tsit5;
pub mod units;
pub mod wind;

pub use error::{Error, Result};
pub use flight::{fly, fly_sampled, fly_summary, FlyOptions};
pub use model::{Model, ModelParts};
pub use param::Param;
pub use summary::{Flight, Summary};
