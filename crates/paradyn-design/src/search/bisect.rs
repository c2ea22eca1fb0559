//! The lowest feasible release height of one model by plain bisection: the per-sample entry
//! point of a Monte Carlo, cheaper than [`crate::min_altitude`]'s scan.
//!
//! **Guarantee.** The answer `h` is feasible and lies within `tolerance` above an infeasible
//! height (the feasible end of the final bracket). It is *the* lowest feasible height in the
//! range when the feasible heights form one interval reaching the top of the range, `[H, to]`
//! — the case for a sequence whose last canopy is open well before impact, where a higher
//! release only lengthens the descent under it — and then it is plain bisection's answer to
//! the last bit (of `guess ± guess_half_width` when `H` lies inside, else of the range). When
//! the feasible set has windows (see [`crate::search`]), bisection finds *a* feasibility
//! change, which may lie above a lower feasible window that [`crate::min_altitude`] would
//! find; callers that cannot rule that out check their answers (the batch Monte Carlo flies
//! every sample again at its bound).
//!
//! **Cost.** The top of the range, then, with a `guess`, the bisection of the guessed
//! bracket closed by the secant of the worst slack on bisection's own values (see
//! [`super::closing`]): its first probe is the guess itself, and the bracket's ends are flown
//! only when the change lies next to one of them (when it is outside, the bracket's end is
//! flown on the wrong side and the search goes on over the range). Without a guess, or
//! outside it, the bottom of the range and the bisection of the range, closed the same way.
//! At most [`MAX_BISECTIONS`] bisection steps. Measured on the review's Monte Carlo
//! (200 m..1500 m at 0.5 m, the nominal answer as the guess): see the README's *Designer
//! (issue 12)*.
use paradyn_sim::model::Param;
use serde::Serialize;

use super::closing::{close, close_between, Ends, Flown, Probes};
use crate::error::{DesignError, Result};
use crate::variant::{Evaluator, Setting};

/// Most bisection steps of [`bisect_min_altitude`] (halving any range of finite heights below
/// any positive tolerance takes fewer).
pub const MAX_BISECTIONS: usize = 64;

/// Settings of [`bisect_min_altitude`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BisectOptions {
    /// Release heights searched, `from < to` (m).
    pub range: (f64, f64),
    /// Stop when the bracket is this narrow (m).
    pub tolerance: f64,
    /// A first guess of the answer (e.g. the nominal model's): the bracket
    /// `guess ± guess_half_width` is tried first and kept when it brackets a change.
    pub guess: Option<f64>,
    /// Half width of the guessed bracket (m; default 25).
    pub guess_half_width: f64,
}

impl BisectOptions {
    /// `range` to `tolerance`, no guess, the default half width of 25 m.
    pub fn new(range: (f64, f64), tolerance: f64) -> Self {
        Self {
            range,
            tolerance,
            guess: None,
            guess_half_width: 25.0,
        }
    }
}

const RELEASE: &str = "release.altitude";

/// The lowest feasible release height of the evaluator's model in `options.range`, by
/// bisection (see the module doc for what is guaranteed and what it costs). A flight that
/// fails, or a height the model rejects, counts as infeasible. Nothing feasible at the top of
/// the range is [`DesignError::NoFeasibleHeight`], naming what breaks there.
pub fn bisect_min_altitude(ev: &Evaluator<'_>, options: &BisectOptions) -> Result<f64> {
    let (from, to) = options.range;
    let tol = options.tolerance;
    if !(from.is_finite() && to.is_finite() && from < to) {
        return Err(DesignError::bad_option(
            crate::DesignOption::Range,
            format!("{from}..{to}: the lower end must be below the upper end"),
        ));
    }
    if !(tol.is_finite() && tol > 0.0) {
        return Err(DesignError::bad_option(
            crate::DesignOption::Tolerance,
            format!("must be positive, found {tol}"),
        ));
    }
    let at = |h: f64| [Setting::new(RELEASE, Param::RELEASE_ALTITUDE, h)];
    let probe = |h: f64| match ev.fly(&at(h)) {
        Ok(a) => Probe {
            h,
            feasible: a.feasible(),
            slack: a.evaluation.worst_slack,
        },
        Err(_) => Probe {
            h,
            feasible: false,
            slack: f64::NAN,
        },
    };
    let top = match ev.variant(&at(to)) {
        Ok(m) => ev.assess(&m, String::new).map_err(|e| e.into_sim()),
        Err(e) => Err(e.into_sim()),
    };
    let top = match top {
        Ok(a) if a.feasible() => Probe {
            h: to,
            feasible: true,
            slack: a.evaluation.worst_slack,
        },
        Ok(a) => {
            return Err(DesignError::NoFeasibleHeight {
                top: to,
                violated: a.evaluation.violated(),
                failure: None,
            })
        }
        Err(e) => {
            return Err(DesignError::NoFeasibleHeight {
                top: to,
                violated: Vec::new(),
                failure: e,
            })
        }
    };
    let fly = |xs: &[f64]| Ok::<_, DesignError>(xs.iter().map(|&h| probe(h)).collect());
    if let Some(g) = options.guess {
        let w = options.guess_half_width;
        let (a, b) = ((g - w).max(from), (g + w).min(to));
        if a > from && b < to {
            // The guessed bracket's ends are flown only where the change lies next to one.
            let ends = Ends {
                values: (a, b),
                low_side_feasible: false,
            };
            if let Some((_, hi, _)) =
                close_between(ends, (None, None), tol, MAX_BISECTIONS, Probes::One, fly)?
            {
                return Ok(hi.h);
            }
        }
    }
    let bottom = probe(from);
    if bottom.feasible {
        return Ok(from);
    }
    let (_, hi, _) = close(bottom, top, tol, MAX_BISECTIONS, Probes::One, fly)?;
    Ok(hi.h)
}

/// One flown height: feasible (a rejected height or a failed flight is not), and the worst
/// relative slack (NaN when the flight failed).
#[derive(Debug, Clone)]
struct Probe {
    h: f64,
    feasible: bool,
    slack: f64,
}

impl Flown for Probe {
    fn x(&self) -> f64 {
        self.h
    }
    fn feasible(&self) -> bool {
        self.feasible
    }
    fn worst_slack(&self) -> f64 {
        self.slack
    }
}
