//! One-dimensional feasibility searches: the minimum firing (release) height and the latest
//! opening of an event.
//!
//! The feasible set of a parameter need not be an interval (with wind the impact speed can
//! dip below its terminal value just above the height where the main barely opens), so a
//! search is: an adaptive scan, then a bisection of every feasibility change it saw.
//!
//! The scan works on `points` evenly spaced values over the range (default 51, the grid). It
//! flies every 8th of them first (every `2^k`-th, the largest power of two leaving at least 4
//! intervals; the last value always) and halves an interval — at the grid value in its middle
//! while its ends are more than one grid step apart, then at its midpoint down to
//! `resolution` — when any of these holds:
//! - feasibility differs at its ends (so a window inside a crossing bracket is not missed);
//! - the discrete state differs at its ends (which events fired, which canopies finished
//!   filling: the places where constraint values jump);
//! - the slacks allow a change inside when each constraint's relative slack `m` changes at
//!   most at twice the steepest secant slope `S` of that slack over the interval and its two
//!   neighbours (intervals across a state change do not count as slopes): between two
//!   feasible ends, some row could reach zero, `|m_a| + |m_b| < 2·S·(b − a)` (every row is
//!   tested, not only the worst one, so a row heading for its limit under another row's flat
//!   slack is seen); between two infeasible ends, no row stays negative throughout, i.e. none
//!   has `m_a, m_b < 0` and `|m_a| + |m_b| ≥ 2·S·(b − a)` (such a row rules out a feasible
//!   value inside under the same bound, whatever the other rows do).
//!
//! Where every constraint is far from its limit compared with how fast it changes, the scan
//! stays coarse — coarser than the grid where all its rows are flat (the SIRAC descent above
//! 1 km: 7 of the grid's 41 values there are flown); near the height where a canopy barely
//! opens it is refined to `resolution`. A feasible window narrower than `resolution`, or one
//! that leaves no trace in the slacks and states of the scanned points around it, can be
//! missed. Flights of one round run in parallel (rayon); the points of a round depend only on
//! the previous rounds, so results do not depend on the number of threads.
//!
//! Without the full report (the optimiser's inner search) the scan can be warm-started from
//! the previous search on a nearby model ([`min_altitude_warm`]): same stopping rule, same
//! answers where both find the same lowest change.
//!
//! This search makes no assumption on the shape of the feasible set. Where one model's lowest
//! feasible height is wanted many times over (a Monte Carlo's samples) and the feasible heights
//! are known to form one interval up to the top of the range, [`bisect_min_altitude`] is the
//! cheaper entry point; its module states what it guarantees and what it costs.
use paradyn_sim::model::{Model, Param, Trigger};
use paradyn_sim::Summary;
use serde::Serialize;

use crate::constraints::{Constraints, Evaluation, ImpactVelocityKind};
use crate::error::{DesignError, DesignOption, Result};
use crate::variant::{Evaluator, Setting};

mod bisect;
mod closing;
mod scan;

pub use bisect::{bisect_min_altitude, BisectOptions, MAX_BISECTIONS};
use scan::{search, Line};

/// Settings of the adaptive scan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScanOptions {
    /// Evenly spaced grid values over the range, ends included (default 51: about 100 m apart
    /// over the default altitude range); a full scan flies every 8th first and the others
    /// only where the refinement test asks for them (see the module doc).
    pub points: usize,
    /// Smallest interval the scan refines to, in the parameter's SI unit (default 0.25 m for
    /// heights, 5 ms for times).
    pub resolution: f64,
    /// Most flights for the whole search, scan and bisections (default 20 000).
    pub max_flights: usize,
}

impl ScanOptions {
    /// Check the counts (before anything is allocated or flown) and the resolution. Errors
    /// name `scan.max_flights`, `scan.points`, `scan.resolution`.
    pub fn check(&self) -> Result<()> {
        if self.max_flights == 0 || self.max_flights > MAX_FLIGHTS {
            return Err(DesignError::bad_option(
                DesignOption::MaxFlights,
                format!("{}: expected 1 to {MAX_FLIGHTS} flights", self.max_flights),
            ));
        }
        if self.points < 2 || self.points > self.max_flights {
            return Err(DesignError::bad_option(
                DesignOption::ScanPoints,
                format!(
                    "{}: expected 2 to {} points (each point is a flight, and the flight budget \
                     is {} flights)",
                    self.points, self.max_flights, self.max_flights
                ),
            ));
        }
        if !(self.resolution.is_finite() && self.resolution > 0.0) {
            return Err(DesignError::bad_option(
                DesignOption::ScanResolution,
                format!("must be positive, found {}", self.resolution),
            ));
        }
        Ok(())
    }

    /// The defaults for a height parameter.
    pub fn for_height() -> Self {
        Self {
            points: 51,
            resolution: 0.25,
            max_flights: 20_000,
        }
    }
    /// The defaults for a time parameter.
    pub fn for_time() -> Self {
        Self {
            points: 51,
            resolution: 0.005,
            max_flights: 20_000,
        }
    }
}

/// Settings of [`min_altitude`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MinAltitudeOptions {
    /// Release heights searched (m; default 10 m..5000 m).
    pub range: (f64, f64),
    /// Bisection stops when the bracket is this narrow (m; default 0.01).
    pub tolerance: f64,
    /// The adaptive scan.
    pub scan: ScanOptions,
    /// Bisect every crossing the scan saw, not only the one that gives the answer, fly the
    /// scenario's own altitude for the margin, and keep the scan table (default true). When
    /// false (the optimiser's inner search) the grid is flown bottom-up, 2 values at a
    /// time, up to the first batch that holds a feasible one, and only the intervals below the
    /// lowest feasible sample are refined: the answer is the same, the scan above it is not
    /// flown.
    pub full_report: bool,
}

impl Default for MinAltitudeOptions {
    fn default() -> Self {
        Self {
            range: (10.0, 5000.0),
            tolerance: 0.01,
            scan: ScanOptions::for_height(),
            full_report: true,
        }
    }
}

/// Settings of [`latest_opening`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LatestOpeningOptions {
    /// Values searched, SI. Default: for a time or delay trigger `0..T`, with `T` the impact
    /// time of the flight in which the event never fires; for a height trigger
    /// `tolerance..release altitude`.
    pub range: Option<(f64, f64)>,
    /// Bisection tolerance, SI (default 1 ms for times, 1 cm for heights).
    pub tolerance: Option<f64>,
    /// Default: [`ScanOptions::for_time`] or [`ScanOptions::for_height`] by trigger kind.
    pub scan: Option<ScanOptions>,
}

/// Which end of the feasible set a search wants.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Extreme {
    /// The smallest feasible value (minimum altitude, lowest trigger height).
    Lowest,
    /// The largest feasible value (latest trigger time or delay).
    Highest,
}

/// Direction of a feasibility change as the parameter increases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Infeasible below, feasible above.
    BecomesFeasible,
    /// Feasible below, infeasible above.
    BecomesInfeasible,
}

/// One scanned point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScanRow {
    /// Parameter value (SI).
    pub value: f64,
    /// Every constraint holds there.
    pub feasible: bool,
    /// Impact velocity of the constrained kind (m/s).
    pub impact_velocity: f64,
    /// Peak opening load per parachute, model order (N; `None` when it never deployed).
    pub peak_loads: Vec<Option<f64>>,
    /// Peak load factor (g).
    pub load_factor: f64,
    /// The smallest relative slack there.
    pub worst_slack: f64,
    /// Names of the violated constraints.
    pub violated: Vec<String>,
}

/// A feasibility change, located by bisection.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Crossing {
    /// Which way feasibility changes as the parameter increases.
    pub direction: Direction,
    /// Final bracket (SI); its width is at most the tolerance unless `bisected` is false.
    pub lower: f64,
    /// Upper end of the final bracket (SI).
    pub upper: f64,
    /// The feasible end of the bracket.
    pub feasible_value: f64,
    /// The bracket was narrowed to the tolerance (false: the bisection's step limit stopped it).
    pub bisected: bool,
    /// Constraints violated at the infeasible end.
    pub violated: Vec<String>,
}

/// The closest a search came when nothing was feasible.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BestInfeasible {
    /// Parameter value with the largest worst relative slack (SI); slacks within 1e-5·(1 +
    /// |slack|) of the largest are a tie (rounding on a flat slack), broken toward the wanted
    /// extreme (the lowest altitude, the latest time).
    pub value: f64,
    /// Its smallest relative slack (negative).
    pub worst_slack: f64,
    /// The constraints violated there.
    pub violated: Vec<String>,
    /// Every constraint there.
    pub evaluation: Evaluation,
}

/// What a one-dimensional search reports (shared by min-altitude and latest-opening).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SearchReport {
    /// Dotted path of the searched parameter.
    pub parameter: String,
    /// SI unit of the parameter's values.
    pub unit: &'static str,
    /// Which end of the feasible set is wanted.
    pub extreme: Extreme,
    /// The searched range (SI).
    pub range: (f64, f64),
    /// The bisection tolerance (SI).
    pub tolerance: f64,
    /// A feasible value was found.
    pub feasible: bool,
    /// The constraints that decide the answer (violated just past it); empty when the answer
    /// is an end of the range.
    pub binding_constraints: Vec<String>,
    /// The first of `binding_constraints`, or `None`.
    pub binding_constraint: Option<String>,
    /// Set when the answer is an end of the searched range rather than a crossing.
    pub limited_by_range: bool,
    /// Which impact velocity the limit applies to.
    pub impact_velocity_kind: ImpactVelocityKind,
    /// The scenario's own value of the parameter (SI).
    pub scenario_value: f64,
    /// Distance from the scenario's value to the answer, positive when the scenario is on the
    /// feasible side (above the minimum, earlier than the latest).
    pub margin: Option<f64>,
    /// The constraints flown at the scenario's own value.
    pub at_scenario: Option<Evaluation>,
    /// Every feasibility change the scan saw, in increasing parameter order.
    pub crossings: Vec<Crossing>,
    /// Every scanned point, in increasing order (empty without the full report).
    pub scan: Vec<ScanRow>,
    /// Flights run by the search.
    pub flights: usize,
    /// When nothing in the range is feasible.
    pub best_infeasible: Option<BestInfeasible>,
    /// The constraints at the answer.
    pub evaluation: Option<Evaluation>,
    /// The flight at the answer.
    pub summary: Option<Summary>,
}

/// Result of [`min_altitude`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MinAltitudeResult {
    /// The lowest release height above ground at which every constraint holds (m).
    pub min_altitude: Option<f64>,
    #[serde(flatten)]
    /// The search.
    pub search: SearchReport,
}

/// Result of [`latest_opening`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LatestOpeningResult {
    /// The searched event.
    pub event: String,
    /// `time`, `delay` or `height_below`.
    pub trigger: &'static str,
    /// The latest time or delay (s), or the lowest trigger height (m), that is feasible.
    pub latest: Option<f64>,
    #[serde(flatten)]
    /// The search.
    pub search: SearchReport,
}

/// What a lowest-height search without the full report leaves for the next one on a nearby
/// model (the optimiser's next candidate of the same start): see [`min_altitude_warm`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WarmStart {
    /// Both ends of each interval below the answer that the scan closed to its resolution at a
    /// change of feasibility or discrete state, in increasing order.
    pub(crate) seeds: Vec<f64>,
    /// The previous answer.
    pub(crate) answer: Option<f64>,
}

impl WarmStart {
    /// Nothing known yet: the first search runs cold.
    pub fn new() -> Self {
        Self::default()
    }

    /// The last search's answer.
    pub fn answer(&self) -> Option<f64> {
        self.answer
    }
}

/// Largest flight budget a search accepts (about a day of flights at the slowest rates).
pub const MAX_FLIGHTS: usize = 100_000_000;

/// The lowest release height (above ground) in `options.range` at which every constraint
/// holds, to `options.tolerance`, with every other feasibility change the scan saw.
/// No feasible height is an answer (`feasible: false`, `best_infeasible` set), not an error.
pub fn min_altitude(
    model: &Model,
    constraints: &Constraints,
    options: &MinAltitudeOptions,
) -> Result<MinAltitudeResult> {
    min_altitude_with(model, constraints, options, None)
}

/// [`min_altitude`] warm-started from the previous search on a nearby model, and leaving
/// `warm` for the next one. Without the full report (`options.full_report` false) the search
/// flies the previous search's seeds (the two ends of each interval it closed at a change of
/// feasibility or discrete state below its answer) together with every grid value below
/// them, continues bottom-up on the grid only when none is feasible, refines with the same
/// test as the cold scan, and bisects the change from the previous answer: the value of the
/// bisection's final spacing at it first ([`SearchReport::flights`] counts them all).
///
/// **Guarantee: the same as the cold search.** The samples it ends with satisfy the scan's
/// stopping rule below the answer (every grid value below the lowest feasible sample flown,
/// every interval there refined until it is within the resolution or the refinement test
/// finds nothing that could change in it, see the module doc), and the bisection ends on two
/// neighbouring values of the cold bisection's final spacing. So the answer is the cold
/// search's wherever the scans find the same lowest change (a window that one scan's samples
/// show and the other's do not is the only way they differ), bit for bit. With the full
/// report the cold full scan runs; `warm` is only updated.
pub fn min_altitude_warm(
    model: &Model,
    constraints: &Constraints,
    options: &MinAltitudeOptions,
    warm: &mut WarmStart,
) -> Result<MinAltitudeResult> {
    min_altitude_with(model, constraints, options, Some(warm))
}

fn min_altitude_with(
    model: &Model,
    constraints: &Constraints,
    options: &MinAltitudeOptions,
    warm: Option<&mut WarmStart>,
) -> Result<MinAltitudeResult> {
    let line = Line {
        ev: Evaluator::new(model, constraints)?,
        param: Param::RELEASE_ALTITUDE,
        label: "release.altitude",
        unit: "m",
    };
    let (search, min_altitude) = search(
        &line,
        options.range,
        options.tolerance,
        &options.scan,
        Extreme::Lowest,
        options.full_report,
        warm,
    )?;
    Ok(MinAltitudeResult { min_altitude, search })
}

/// A trigger time or delay (s) after any impact: the event never fires.
const NEVER: f64 = 1.0e7;

/// The latest trigger time (or delay, for an `after` trigger) of `event` — or, for a height
/// trigger, the lowest trigger height — at which the constraints hold at the scenario's
/// release altitude.
pub fn latest_opening(
    model: &Model,
    event: &str,
    constraints: &Constraints,
    options: &LatestOpeningOptions,
) -> Result<LatestOpeningResult> {
    let ev = Evaluator::new(model, constraints)?;
    let Some(e) = model.event_index(event) else {
        let names: Vec<&str> = model.events().iter().map(|e| e.name.as_str()).collect();
        return Err(DesignError::bad_option(
            DesignOption::Event,
            format!("no event named {event:?} (events: {})", names.join(", ")),
        ));
    };
    let (kind, extreme, unit) = match model.events()[e].trigger {
        Trigger::Time(_) => ("time", Extreme::Highest, "s"),
        Trigger::After { .. } => ("delay", Extreme::Highest, "s"),
        Trigger::HeightBelow(_) => ("height_below", Extreme::Lowest, "m"),
    };
    let param = model.trigger_param(e).map_err(|e| DesignError::Model {
        what: format!("sequence.{event}.trigger"),
        source: e,
    })?;
    let is_time = extreme == Extreme::Highest;
    let tolerance = options.tolerance.unwrap_or(if is_time { 0.001 } else { 0.01 });
    let scan = options.scan.clone().unwrap_or_else(|| {
        if is_time {
            ScanOptions::for_time()
        } else {
            ScanOptions::for_height()
        }
    });
    let label = format!("sequence.{event}.trigger.{kind}");
    let mut extra = 0;
    let range = match options.range {
        Some(r) => r,
        None if is_time => {
            // The flight in which the event never fires bounds the useful range.
            let m = ev.variant(&[Setting::new(&label, param, NEVER)])?;
            let a = ev.assess(&m, || format!("{label} = never"))?;
            extra = 1;
            (0.0, a.summary.impact.time)
        }
        None => (tolerance, model.release().altitude),
    };
    let line = Line {
        ev,
        param,
        label: &label,
        unit,
    };
    let (mut search, latest) = search(&line, range, tolerance, &scan, extreme, true, None)?;
    search.flights += extra;
    Ok(LatestOpeningResult {
        event: event.to_string(),
        trigger: kind,
        latest,
        search,
    })
}
