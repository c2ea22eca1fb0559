//! paradyn-design — the minimum firing height, the latest opening of an event, and the
//! constrained optimisation of a recovery sequence, on top of the flight model.
//!
//! Pure: no files, no printing. Every design point is flown through one API, [`Evaluator`]
//! ([`variant`]): a validated base [`Model`] and [`Constraints`] checked against it; a list of
//! [`Setting`]s makes a variant (`clone` + [`Model::set`], never a re-parse) and
//! [`Evaluator::fly`] returns its flight and constraint rows ([`Assessment`]) or a typed
//! [`DesignError`]. Results are `Serialize`.
//!
//! - [`min_altitude`]: the lowest release height at which every [`Constraints`] holds
//!   (adaptive scan + bisection; the feasible set need not be an interval).
//! - [`bisect_min_altitude`]: the same answer by plain bisection, for many models in a row
//!   (a Monte Carlo's samples) where the feasible heights form one interval.
//! - [`latest_opening`]: the latest trigger time/delay (or lowest trigger height) of an event.
//! - [`optimize()`]: multi-start Nelder–Mead (argmin) over [`Variable`]s for an [`Objective`].
//! - [`sensitivity()`]: central differences for the design review.
//!
//! Errors name the library's fields (`vary[2]`, `starts`, `design.max_opening_load.main`);
//! [`DesignError::Option`] carries a typed [`DesignOption`] so that a front end names the
//! option in its own words (a CLI flag, a batch-file field).
//!
//! [`Model`]: paradyn_sim::Model
//! [`Model::set`]: paradyn_sim::Model::set
#![warn(missing_docs)]

pub mod constraints;
pub mod error;
pub mod optimize;
pub mod quantity;
pub mod search;
pub mod sensitivity;
pub mod variant;

pub use constraints::{
    evaluate, ConstraintKind, ConstraintValue, Constraints, DesignSection, Evaluation, ImpactVelocityKind,
    Name, OpeningLoadLimit,
};
pub use error::{DesignError, DesignOption, Result};
pub use optimize::{
    optimize, parse_variables, DesignPoint, Objective, OptimizeOptions, OptimizeResult, StartReport,
    TraceRow, Variable, VariableResult,
};
pub use search::{
    bisect_min_altitude, latest_opening, min_altitude, min_altitude_warm, BestInfeasible, BisectOptions,
    Crossing, Direction, Extreme, LatestOpeningOptions, LatestOpeningResult, MinAltitudeOptions,
    MinAltitudeResult, ScanOptions, ScanRow, SearchReport, WarmStart,
};
pub use sensitivity::{sensitivity, SensitivityOptions, SensitivityResult, SensitivityRow};
pub use variant::{Assessment, Evaluator, Setting};

/// Start the thread pool the searches fly on, and build the atmosphere's pressure table on
/// it, in the background: a front end calls this before it reads its scenario, so that its
/// first search's first round waits neither for the pool's threads nor for the table (which
/// the first flight would build while the other threads' flights wait for it). Results do not
/// change: it only moves one-off work earlier.
pub fn warm_up() {
    rayon::spawn(|| {
        std::hint::black_box(paradyn_sim::atmosphere::standard_pressure(0.0));
    });
}
