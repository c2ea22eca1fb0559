//! Well-formed records that cannot determine the filling constants, found before any solver
//! runs so that the message says what is wrong with the data (not what a solver made of it).
//!
//! The classes, each an [`FitError::Degenerate`] naming the line and column to look at:
//! - a run whose drag area never rises above zero after the start of filling (the canopy
//!   never opens: no (CdS)₀, no curve);
//! - a run whose samples after `t = 0` fall on fewer than [`MIN_DISTINCT_TIMES`] distinct
//!   times (all at one time: one point of the curve, absorbed by the run's own (CdS)₀);
//! - a record whose drag area is constant within every run to [`CONSTANT_TOLERANCE`]
//!   relative (no rise anywhere: the data show no filling, only a fully open canopy).
//!
//! A run with fewer than [`crate::record::MIN_SAMPLES_PER_RUN`] samples (one sample per run)
//! is already refused by the parser.
use crate::error::FitError;
use crate::record::{Record, MIN_SAMPLES_PER_RUN};

/// Fewest distinct sample times after `t = 0` a run must have (as many as the samples the
/// parser asks for: repeated time stamps do not count twice).
pub const MIN_DISTINCT_TIMES: usize = MIN_SAMPLES_PER_RUN;

/// A run's drag area counts as constant when its spread after `t = 0` is at most this
/// fraction of the largest |drag area| in the record. 1e-6 is far below any tunnel
/// balance's resolution (a 30 m² canopy: 3e-5 m²), so real noise never trips it, and far
/// above rounding (1e-16).
pub const CONSTANT_TOLERANCE: f64 = 1e-6;

/// Check that `record` can determine A, B and C at all.
pub fn check(record: &Record) -> Result<(), FitError> {
    let column = record.measured;
    let mut scale: f64 = 0.0;
    for run in &record.runs {
        let after = || {
            run.time
                .iter()
                .zip(&run.drag_area)
                .zip(&run.lines)
                .filter(|((&t, _), _)| t > 0.0)
        };
        let first_line = after().next().map_or(0, |(_, &l)| l);
        let last_line = after().next_back().map_or(0, |(_, &l)| l);
        if after().all(|((_, &y), _)| y <= 0.0) {
            return Err(FitError::Degenerate {
                line: first_line,
                column: column.into(),
                message: format!(
                    "run `{}` never shows a positive drag area after the start of filling (lines {first_line}–{last_line}): the canopy does not open in this record, so neither its (CdS)₀ nor the filling curve can be fitted",
                    run.name
                ),
            });
        }
        let mut distinct = 0;
        let mut prev = f64::NAN;
        for ((&t, _), _) in after() {
            if t != prev {
                distinct += 1;
                prev = t;
            }
        }
        if distinct < MIN_DISTINCT_TIMES {
            return Err(FitError::Degenerate {
                line: first_line,
                column: "time".into(),
                message: format!(
                    "run `{}` has its samples after the start of filling at only {distinct} distinct time(s) (lines {first_line}–{last_line}); at least {MIN_DISTINCT_TIMES} are needed to see the drag area grow",
                    run.name
                ),
            });
        }
        scale = scale.max(after().map(|((_, &y), _)| y.abs()).fold(0.0, f64::max));
    }
    let spread = |run: &crate::record::Run| {
        let ys = run
            .time
            .iter()
            .zip(&run.drag_area)
            .filter(|(&t, _)| t > 0.0)
            .map(|(_, &y)| y);
        let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
            (lo.min(y), hi.max(y))
        });
        hi - lo
    };
    if record
        .runs
        .iter()
        .all(|r| spread(r) <= CONSTANT_TOLERANCE * scale)
    {
        let line = record
            .runs
            .first()
            .and_then(|r| r.lines.first().copied())
            .unwrap_or(0);
        return Err(FitError::Degenerate {
            line,
            column: column.into(),
            message: format!(
                "the drag area is constant within every run after the start of filling (spread ≤ {CONSTANT_TOLERANCE:e} of its largest value, {scale} m²): the record shows no filling, only an open canopy, so A, B and C cannot be fitted"
            ),
        });
    }
    Ok(())
}
