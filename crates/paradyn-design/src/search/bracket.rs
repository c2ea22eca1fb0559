//! Closing a feasibility bracket in few flights: regula falsi on the worst relative slack with
//! the Illinois modification, safeguarded by bisection. The searches' last step
//! ([`crate::min_altitude`], [`crate::latest_opening`]) and a building block for callers that
//! find their own brackets (a warm-started per-sample search).
//!
//! **Guarantee.** Given `lo.x < hi.x` with `lo.feasible != hi.feasible`, every probe lies
//! strictly inside the current bracket and replaces the end of the same feasibility, so the
//! bracket always holds a feasibility change; it stops when `hi.x − lo.x ≤ tolerance` (then
//! the feasible end is within `tolerance` of an infeasible value) or after `max_probes`
//! probes. This is exactly what bisection guarantees; only the probe positions differ.
//!
//! **Probe positions.** The secant zero of the worst slack through the two ends (their slacks
//! halved, Illinois, at an end kept twice in a row), when both ends' slacks are finite and
//! agree in sign with their feasibility (negative where infeasible); the midpoint otherwise,
//! and whenever three probes have not halved the bracket (so it at least halves every four
//! probes). A probe closer than `0.99·tolerance` to an end moves to that distance inside it,
//! so a secant that converges from one side still closes the bracket from the other.

/// One flown value of a bracket: feasible or not, and the worst relative slack there (NaN
/// when the flight failed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Probe {
    /// The parameter value (SI).
    pub x: f64,
    /// Every constraint holds there.
    pub feasible: bool,
    /// The smallest relative slack there (negative where violated).
    pub slack: f64,
}

impl Probe {
    /// The slack is finite and agrees in sign with the feasibility.
    fn consistent(&self) -> bool {
        self.slack.is_finite() && (self.slack >= 0.0) == self.feasible
    }
}

/// The final bracket of [`close_bracket`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closed {
    /// The lower end (SI).
    pub lo: Probe,
    /// The upper end (SI).
    pub hi: Probe,
    /// The bracket is at most the tolerance wide (false: `max_probes` stopped it).
    pub closed: bool,
    /// Probes flown.
    pub probes: usize,
}

/// Probes without halving the bracket before a bisection step is forced.
const MAX_UNHALVED: usize = 3;

/// Close the bracket `lo`–`hi` (`lo.x < hi.x`, feasibility different at the ends) to
/// `tolerance` with at most `max_probes` calls of `probe` (see the module doc); an error of
/// `probe` is returned as is.
pub fn close_bracket<E>(
    lo: Probe,
    hi: Probe,
    tolerance: f64,
    max_probes: usize,
    mut probe: impl FnMut(f64) -> std::result::Result<Probe, E>,
) -> std::result::Result<Closed, E> {
    let (mut l, mut u) = (lo, hi);
    let (mut fl, mut fu) = (l.slack, u.slack);
    let mut kept = 0i8; // which end stayed last time (-1: lo, 1: hi), for the Illinois halving
    let mut width_before = u.x - l.x;
    let mut unhalved = 0;
    let mut probes = 0;
    while u.x - l.x > tolerance {
        if probes >= max_probes {
            return Ok(Closed { lo: l, hi: u, closed: false, probes });
        }
        let mid = 0.5 * (l.x + u.x);
        let near = 0.99 * tolerance;
        let secant = l.consistent() && u.consistent() && unhalved < MAX_UNHALVED && fu != fl;
        let mut x = if secant { u.x - fu * (u.x - l.x) / (fu - fl) } else { mid };
        if u.x - l.x < 2.0 * near || !x.is_finite() {
            x = mid;
        } else if x - l.x < near {
            x = l.x + near;
        } else if u.x - x < near {
            x = u.x - near;
        }
        let p = probe(x)?;
        probes += 1;
        if p.feasible == l.feasible {
            l = p;
            fl = p.slack;
            if kept == 1 {
                fu *= 0.5;
            }
            kept = 1;
        } else {
            u = p;
            fu = p.slack;
            if kept == -1 {
                fl *= 0.5;
            }
            kept = -1;
        }
        if u.x - l.x <= 0.5 * width_before {
            width_before = u.x - l.x;
            unhalved = 0;
        } else {
            unhalved += 1;
        }
    }
    Ok(Closed { lo: l, hi: u, closed: true, probes })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feasible above `x0`, slack `s(x)`: the probes and the final bracket.
    fn run(x0: f64, s: impl Fn(f64) -> f64, lo: f64, hi: f64, tol: f64) -> (Closed, Vec<f64>) {
        let at = |x: f64| Probe {
            x,
            feasible: x >= x0,
            slack: s(x),
        };
        let mut xs = Vec::new();
        let c = close_bracket::<()>(at(lo), at(hi), tol, 200, |x| {
            xs.push(x);
            Ok(at(x))
        })
        .unwrap();
        (c, xs)
    }

    #[test]
    fn a_linear_slack_closes_in_two_probes_from_both_sides() {
        // The secant lands on the root (within rounding); the next probe, 0.99 tol away on
        // the other side, closes the bracket.
        let (c, xs) = run(1.0 / 3.0, |x| x - 1.0 / 3.0, 0.0, 1.0, 1e-3);
        assert!(c.closed && c.probes <= 2, "{c:?} {xs:?}");
        assert!(!c.lo.feasible && c.hi.feasible);
        assert!(c.lo.x < 1.0 / 3.0 && c.hi.x >= 1.0 / 3.0 && c.hi.x - c.lo.x <= 1e-3);
    }

    #[test]
    fn a_slack_that_lies_about_feasibility_falls_back_to_bisection() {
        // Feasible above 0.7 while the slack says 0.2: the bracket still closes on 0.7, the
        // true change, within the bound of a safeguarded bisection (log2(1/1e-6) = 20 halvings,
        // at least one every four probes).
        let (c, _) = run(0.7, |x| x - 0.2, 0.0, 1.0, 1e-6);
        assert!(c.closed && c.probes <= 80, "{c:?}");
        assert!(c.lo.x < 0.7 && c.hi.x >= 0.7 && c.hi.x - c.lo.x <= 1e-6);
    }

    #[test]
    fn a_flat_then_steep_slack_is_closed_by_the_illinois_halving() {
        // A root at 0.9 of a slack bent like x^8: plain regula falsi would creep from one
        // side; with the Illinois halving and the forced bisections it closes in few probes.
        let (c, xs) = run(0.9, |x| x.powi(8) - 0.9f64.powi(8), 0.0, 1.0, 1e-6);
        assert!(c.closed && c.probes <= 20, "{c:?} {xs:?}");
        assert!(c.lo.x < 0.9 && c.hi.x >= 0.9);
    }

    #[test]
    fn becoming_infeasible_is_closed_the_same_way() {
        // Feasible below 0.25 (slack 0.25 − x), the searches' latest-opening direction.
        let at = |x: f64| Probe {
            x,
            feasible: x <= 0.25,
            slack: 0.25 - x,
        };
        let c = close_bracket::<()>(at(0.0), at(1.0), 1e-4, 200, |x| Ok(at(x))).unwrap();
        assert!(c.closed && c.probes <= 3, "{c:?}");
        assert!(c.lo.feasible && !c.hi.feasible && c.lo.x <= 0.25 && c.hi.x > 0.25);
    }

    #[test]
    fn the_probe_limit_stops_it_open() {
        let nan = |x: f64| Probe {
            x,
            feasible: x > 0.6,
            slack: f64::NAN,
        };
        let c = close_bracket::<()>(nan(0.0), nan(1.0), 1e-12, 5, |x| Ok(nan(x))).unwrap();
        assert!(!c.closed && c.probes == 5);
        // Five bisections: the bracket is 1/32 wide and holds the change.
        assert!((c.hi.x - c.lo.x - 1.0 / 32.0).abs() < 1e-15 && c.lo.x < 0.6 && c.hi.x > 0.6);
    }
}
