//! paradyn-design — the minimum firing height, the latest opening of an event, and the
//! constrained optimisation of a recovery sequence, on top of the flight model.
//!
//! Pure: no files, no printing. Every search flies clones of one validated [`Model`]
//! (`clone` + [`Model::set`]), never re-parses. Results are `Serialize`.
//!
//! - [`min_altitude`]: the lowest release height at which every [`Constraints`] holds
//!   (adaptive scan + bisection; the feasible set need not be an interval).
//! - [`latest_opening`]: the latest trigger time/delay (or lowest trigger height) of an event.
//! - [`optimize`]: multi-start Nelder–Mead (argmin) over [`Variable`]s for an [`Objective`].
//! - [`sensitivity`]: central differences for the design review.
//!
//! [`Model`]: paradyn_sim::Model
//! [`Model::set`]: paradyn_sim::Model::set
pub mod constraints;
pub mod error;
pub mod optimize;
pub mod quantity;
pub mod search;
pub mod sensitivity;

pub use constraints::{
    evaluate, ConstraintKind, ConstraintValue, Constraints, DesignSection, Evaluation, ImpactVelocityKind,
    OpeningLoadLimit,
};
pub use error::{DesignError, Result};
pub use optimize::{
    optimize, DesignPoint, Objective, OptimizeOptions, OptimizeResult, StartReport, TraceRow, Variable,
    VariableResult,
};
pub use search::{
    latest_opening, min_altitude, BestInfeasible, Crossing, Direction, Extreme, LatestOpeningOptions,
    LatestOpeningResult, MinAltitudeOptions, MinAltitudeResult, ScanOptions, ScanRow, SearchReport,
};
pub use sensitivity::{sensitivity, SensitivityOptions, SensitivityResult, SensitivityRow};
