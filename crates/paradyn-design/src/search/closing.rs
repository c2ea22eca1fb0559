//! Closing a feasibility bracket to the tolerance in few flights, on the values plain
//! bisection flies.
//!
//! Plain bisection of `a`–`b` flies midpoints `0.5·(l + u)` until the bracket is within the
//! tolerance. [`close`] ends on the same final bracket wherever the feasibility changes once
//! in `a`–`b`, to the last bit, but flies fewer of those values: it keeps the bisection's
//! bracket `l`–`u` and the flown points nearest the change on either side, and advances the
//! bisection without flying wherever the flown points already say which side a midpoint is
//! on (a midpoint at or below the highest flown point of `a`'s side is on `a`'s side, one at
//! or above the lowest of `b`'s side on `b`'s, as they are when the change is unique). Where
//! they do not, it predicts the change by the secant of the worst relative slack (from the
//! feasible side once a probe has replaced the feasible end: the binding constraint's slack
//! is smooth there, while across the change it can jump; before that, through the bracket's
//! ends), descends the bisection's own tree to the final bracket that holds the prediction,
//! and flies its ends (both together, or the feasible-side one first). A correct prediction
//! closes the bracket with those flights; a wrong one still narrows it. Whenever three
//! probes in a row have not halved the bisection's bracket the next probe is its midpoint,
//! so it never takes much longer than bisection.
//!
//! **Guarantee**: the returned ends are flown, differ in feasibility, and are within the
//! tolerance of each other unless the bisection's step limit stopped it first; when the
//! feasibility changes once in `a`–`b` they are plain bisection's final bracket.

/// A flown value: its feasibility and its worst relative slack.
pub(crate) trait Flown: Clone {
    fn x(&self) -> f64;
    fn feasible(&self) -> bool;
    fn worst_slack(&self) -> f64;
}

/// How [`close`] flies the ends of a predicted final bracket.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Probes {
    /// Both unflown ends in the first batch (for callers that fly a batch in parallel: a
    /// bracket the first prediction places right closes in one round), then as `One`.
    PairFirst,
    /// The feasible-side end first, one flight per batch.
    One,
}

/// Close `a`–`b` (their feasibility differs) to `tolerance` in at most `max_halvings`
/// bisection steps (see the module doc). `fly` flies a batch of values and returns their
/// points (it may fly only a prefix of the batch, not none). Returns the final ends, in
/// increasing order of value, and whether they are within the tolerance.
pub(crate) fn close<P: Flown, E>(
    a: P,
    b: P,
    tolerance: f64,
    max_halvings: usize,
    probes: Probes,
    fly: impl FnMut(&[f64]) -> Result<Vec<P>, E>,
) -> Result<(P, P, bool), E> {
    let ends = Ends {
        values: (a.x(), b.x()),
        low_side_feasible: a.feasible(),
    };
    let closed = close_between(ends, (Some(a), Some(b)), tolerance, max_halvings, probes, fly)?;
    Ok(closed.expect("flown ends of different feasibility always close"))
}

/// The bracket [`close_between`] bisects: its ends' values and the feasibility on the low
/// end's side.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ends {
    pub values: (f64, f64),
    pub low_side_feasible: bool,
}

/// [`close`] of the bracket `ends` with flown ends where given: an end not flown is taken to
/// have its side's feasibility, and is flown only when the bisection reaches it (e.g. a
/// guessed bracket around a known answer: its ends are needed only when the change lies
/// next to one of them). `None` when a flown end turns out to be on the wrong side (the
/// change is outside the bracket) or the step limit stops the bisection before both sides
/// are flown.
pub(crate) fn close_between<P: Flown, E>(
    ends: Ends,
    (lo, hi): (Option<P>, Option<P>),
    tolerance: f64,
    max_halvings: usize,
    probes: Probes,
    mut fly: impl FnMut(&[f64]) -> Result<Vec<P>, E>,
) -> Result<Option<(P, P, bool)>, E> {
    let mut c = Closing {
        l: ends.values.0,
        u: ends.values.1,
        halvings: 0,
        low_side_feasible: ends.low_side_feasible,
        lo,
        hi,
        feasible_before: None,
        escaped: false,
        tolerance,
        max_halvings,
    };
    let mut widths: Vec<f64> = Vec::new();
    loop {
        c.advance();
        if c.escaped || c.u - c.l <= tolerance || c.halvings >= max_halvings {
            break;
        }
        let width = c.u - c.l;
        let stalled = widths.last().is_some_and(|&w| 2.0 * width > w);
        widths.push(width);
        let pair = probes == Probes::PairFirst && widths.len() == 1;
        let xs = c.probes(stalled, pair);
        for p in fly(&xs)? {
            c.take(p);
        }
    }
    // A side never flown: its end of the final bracket (the bracket's own end).
    for (missing, x) in [(c.lo.is_none(), c.l), (c.hi.is_none(), c.u)] {
        if missing && !c.escaped && c.u - c.l <= tolerance {
            for p in fly(&[x])? {
                c.take(p);
            }
        }
    }
    let bisected = c.u - c.l <= tolerance;
    Ok(match (c.lo, c.hi) {
        (Some(lo), Some(hi)) if !c.escaped => Some((lo, hi, bisected)),
        _ => None,
    })
}

/// The state of [`close_between`]: plain bisection's bracket `l`–`u` after `halvings`
/// steps, and the flown points nearest the change on the low end's side (`lo`) and on the
/// high end's (`hi`), `None` until one is flown.
struct Closing<P> {
    l: f64,
    u: f64,
    halvings: usize,
    low_side_feasible: bool,
    lo: Option<P>,
    hi: Option<P>,
    /// The feasible end the last probe on the feasible side replaced.
    feasible_before: Option<P>,
    /// A bracket end not flown before was flown on the wrong side.
    escaped: bool,
    tolerance: f64,
    max_halvings: usize,
}

impl<P: Flown> Closing<P> {
    /// The flown ends' values (`∓∞` for a side not flown yet).
    fn flown(&self) -> (f64, f64) {
        (
            self.lo.as_ref().map_or(f64::NEG_INFINITY, P::x),
            self.hi.as_ref().map_or(f64::INFINITY, P::x),
        )
    }

    /// Take the bisection's steps whose midpoints the flown points place.
    fn advance(&mut self) {
        let (lo, hi) = self.flown();
        while self.u - self.l > self.tolerance && self.halvings < self.max_halvings {
            let m = 0.5 * (self.l + self.u);
            if m <= lo {
                self.l = m;
            } else if m >= hi {
                self.u = m;
            } else {
                return;
            }
            self.halvings += 1;
        }
    }

    /// A flown point strictly inside the flown ends replaces the end on its side; a bracket
    /// end flown on the wrong side says the change is not inside.
    fn take(&mut self, p: P) {
        let (lo, hi) = self.flown();
        if !(p.x() > lo && p.x() < hi) {
            return;
        }
        let low_side = p.feasible() == self.low_side_feasible;
        if (low_side && p.x() >= self.u) || (!low_side && p.x() <= self.l) {
            self.escaped = true;
            return;
        }
        let end = if low_side { &mut self.lo } else { &mut self.hi };
        if let Some(old) = end.replace(p) {
            if old.feasible() {
                self.feasible_before = Some(old);
            }
        }
    }

    /// The values to fly next: the bisection's midpoint when `stalled` or nothing is
    /// predicted, else the unflown ends of the final bracket that holds the prediction (the
    /// feasible-side one alone unless `pair`).
    fn probes(&self, stalled: bool, pair: bool) -> Vec<f64> {
        let mid = 0.5 * (self.l + self.u);
        let Some(r) = self.predict().filter(|_| !stalled) else {
            return vec![mid];
        };
        let (lo, hi) = self.flown();
        let (mut a, mut b) = (self.l, self.u);
        let mut steps = self.halvings;
        while b - a > self.tolerance && steps < self.max_halvings {
            let m = 0.5 * (a + b);
            if m <= lo || (m < hi && r >= m) {
                a = m;
            } else {
                b = m;
            }
            steps += 1;
        }
        let inside = |x: &f64| *x > lo && *x < hi;
        let feasible_first = if self.low_side_feasible { [a, b] } else { [b, a] };
        let mut out: Vec<f64> = feasible_first.into_iter().filter(inside).collect();
        if !pair {
            out.truncate(1);
        }
        if out.is_empty() {
            out.push(mid);
        }
        out
    }

    /// The predicted change, strictly inside the flown ends: the zero of the worst slack's
    /// secant through the feasible end and the feasible point it replaced, else through the
    /// two ends.
    fn predict(&self) -> Option<f64> {
        let (lo, hi) = self.flown();
        let inside = |r: &f64| *r > lo && *r < hi;
        let end = if self.low_side_feasible {
            &self.lo
        } else {
            &self.hi
        };
        let from_feasible = end
            .as_ref()
            .zip(self.feasible_before.as_ref())
            .and_then(|(e, p)| secant_root((e.x(), e), (p.x(), p)));
        let across = || match (&self.lo, &self.hi) {
            (Some(a), Some(b)) => secant_root((lo, a), (hi, b)),
            _ => None,
        };
        from_feasible.filter(inside).or_else(|| across().filter(inside))
    }
}

/// Where the secant of the worst relative slack through `a` at `xa` and `b` at `xb` is zero
/// (`x` a value or an index), when both slacks are finite, differ, and agree in sign with
/// their feasibility.
pub(crate) fn secant_root<P: Flown>((xa, a): (f64, &P), (xb, b): (f64, &P)) -> Option<f64> {
    let agrees = |p: &P| {
        let f = p.worst_slack();
        f.is_finite() && (f >= 0.0) == p.feasible()
    };
    let (fa, fb) = (a.worst_slack(), b.worst_slack());
    if !(agrees(a) && agrees(b)) || fa == fb {
        return None;
    }
    let x = xa + (xb - xa) * fa / (fa - fb);
    x.is_finite().then_some(x)
}

#[cfg(test)]
mod tests {
    use super::{close, close_between, Ends, Flown, Probes};

    /// A point of a test function: feasible where `f ≥ 0`.
    #[derive(Debug, Clone, PartialEq)]
    struct P(f64, f64);

    impl Flown for P {
        fn x(&self) -> f64 {
            self.0
        }
        fn feasible(&self) -> bool {
            self.1 >= 0.0
        }
        fn worst_slack(&self) -> f64 {
            self.1
        }
    }

    /// A test slack.
    type Slack = dyn Fn(f64) -> f64;

    /// Plain bisection of `a`–`b` on `f`: the final bracket and the flights.
    fn plain(f: impl Fn(f64) -> f64, a: f64, b: f64, tol: f64) -> ((f64, f64), usize) {
        let (mut l, mut u) = (a, b);
        let fl = f(a) >= 0.0;
        let mut n = 0;
        while u - l > tol {
            let m = 0.5 * (l + u);
            n += 1;
            if (f(m) >= 0.0) == fl {
                l = m;
            } else {
                u = m;
            }
        }
        ((l, u), n)
    }

    fn closed(f: &Slack, a: f64, b: f64, tol: f64, probes: Probes) -> ((f64, f64), usize) {
        let mut n = 0;
        let fly = |xs: &[f64]| -> Result<Vec<P>, ()> {
            n += xs.len();
            Ok(xs.iter().map(|&x| P(x, f(x))).collect())
        };
        let (lo, hi, ok) = close(P(a, f(a)), P(b, f(b)), tol, 200, probes, fly).unwrap();
        assert!(ok);
        assert_ne!(lo.feasible(), hi.feasible());
        ((lo.0, hi.0), n)
    }

    #[test]
    fn a_single_change_ends_on_plain_bisections_bracket_bit_for_bit_in_fewer_flights() {
        // Smooth, kinked, and jumping across the change (an extrapolated slack), rising and
        // falling: the final bracket is plain bisection's, whatever the probes.
        let fs: [(&Slack, f64, f64); 5] = [
            (
                &|x: f64| 0.02 * (x - 405.337) - 1e-4 * (x - 405.337).powi(2),
                380.0,
                430.0,
            ),
            (&|x: f64| (x - 405.337).min(0.1 * (x - 405.337)), 10.0, 5000.0),
            (
                &|x: f64| if x < 405.337 { -3.0 + 0.001 * x } else { x - 405.0 },
                200.0,
                1500.0,
            ),
            (&|x: f64| 3.72 - x, 0.0, 60.0),
            (&|x: f64| (1.0 - x * x).signum(), 0.1, 7.3),
        ];
        for (i, (f, a, b)) in fs.into_iter().enumerate() {
            for tol in [0.5, 0.01, 1e-3] {
                let (want, n_plain) = plain(f, a, b, tol);
                for probes in [Probes::PairFirst, Probes::One] {
                    let (got, n) = closed(f, a, b, tol, probes);
                    assert_eq!(got, want, "function {i}, tolerance {tol}, {probes:?}");
                    assert!(
                        n <= n_plain + 2,
                        "function {i}, {tol}, {probes:?}: {n} > {n_plain}"
                    );
                }
            }
        }
        // The smooth slack closes in a few flights where bisection needs 13.
        let (_, n) = closed(fs[0].0, 380.0, 430.0, 0.01, Probes::One);
        assert!(n <= 6, "{n} flights");
    }

    #[test]
    fn several_changes_still_end_on_a_flown_change_within_the_tolerance() {
        // Feasible windows: the ends are flown, differ in feasibility, and are close.
        let f = |x: f64| (x * 3.0).sin();
        let (got, _) = closed(&f, 0.5, 9.7, 1e-3, Probes::PairFirst);
        assert!(got.1 - got.0 <= 1e-3);
        assert_ne!(f(got.0) >= 0.0, f(got.1) >= 0.0);
    }

    #[test]
    fn a_guessed_bracket_flies_its_ends_only_next_to_the_change_and_sees_a_change_outside() {
        // Feasible above 405.337 (smooth slack); guessed brackets 380..430 (inside), and
        // 340..390 / 420..470 (the change below or above: None, the caller goes on).
        let f = |x: f64| 0.02 * (x - 405.337) - 1e-4 * (x - 405.337).powi(2);
        let run = |a: f64, b: f64| {
            let mut flown = Vec::new();
            let fly = |xs: &[f64]| -> Result<Vec<P>, ()> {
                flown.extend_from_slice(xs);
                Ok(xs.iter().map(|&x| P(x, f(x))).collect())
            };
            let ends = Ends {
                values: (a, b),
                low_side_feasible: false,
            };
            let r = close_between(ends, (None, None), 0.01, 200, Probes::One, fly).unwrap();
            (r.map(|(lo, hi, ok)| (lo.0, hi.0, ok)), flown)
        };
        let (got, flown) = run(380.0, 430.0);
        let (want, n_plain) = plain(f, 380.0, 430.0, 0.01);
        assert_eq!(got, Some((want.0, want.1, true)));
        assert!(!flown.contains(&380.0) && !flown.contains(&430.0), "{flown:?}");
        assert!(flown.len() < n_plain, "{} flights", flown.len());
        for (a, b) in [(340.0, 390.0), (420.0, 470.0)] {
            let (got, flown) = run(a, b);
            assert_eq!(got, None, "{a}..{b}");
            assert!(flown.contains(&a) || flown.contains(&b), "{flown:?}");
        }
        // Near an end of the guessed bracket the end itself is flown and closes it.
        let (got, flown) = run(405.335, 455.335);
        let (want, _) = plain(f, 405.335, 455.335, 0.01);
        assert_eq!(got, Some((want.0, want.1, true)));
        assert!(flown.contains(&405.335), "{flown:?}");
    }
}
