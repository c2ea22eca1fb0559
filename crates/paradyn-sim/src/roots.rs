//! Brent's methods on a scalar function: a root in a sign-changing bracket ([`brent`]) and a
//! minimum or maximum in a bracket ([`minimize`], [`maximize`]). The flight finds its events
//! and refines its peaks with them on the integrator's dense output; the fitter minimises
//! its one-dimensional profiles.
//!
//! argmin's `BrentRoot` and `BrentOpt` (argmin 0.11, already a dependency of the designer) give
//! the same answers to the last digit here but are slower, so these stay. Measured by
//! `cargo bench -p paradyn-sim --bench roots` (release, this project's loaded 2-core machine):
//! a root of a cubic to 1e-13, 614 ns here against 2.88 µs through argmin (4.7×); the minimum
//! of a smooth peak to 1e-10, 781 ns against 4.54 µs (5.8×). Why, from argmin's source:
//! - [`brent`] takes `g(a)` and `g(b)`, which the flight already has from the step ends;
//!   `BrentRoot::init` evaluates both again: 2 extra evaluations of the dense output per root
//!   call.
//! - [`minimize`] starts from a known interior point `(x0, g(x0))` (the fitter's best grid
//!   point); `BrentOpt::init` always starts from the golden point:
//!   1 extra evaluation and a different iterate sequence, so different last digits.
//! - An argmin run builds an `Executor` with a `Problem` whose evaluation counters are a
//!   `HashMap` (1 allocation per call and a string-keyed hash update per evaluation), where
//!   these allocate nothing.

/// Brent's method for a root of `g` in `[a, b]` where `g(a)` and `g(b)` differ in sign
/// (or one is zero). Stops when the bracket is below `tol` or after `max_iter` iterations.
pub fn brent<G: FnMut(f64) -> f64>(
    mut g: G,
    mut a: f64,
    mut b: f64,
    ga: f64,
    gb: f64,
    tol: f64,
    max_iter: usize,
) -> f64 {
    let (mut fa, mut fb) = (ga, gb);
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let mut c = a;
    let mut fc = fa;
    let mut d = b - a;
    let mut e = d;
    for _ in 0..max_iter {
        if (fb > 0.0) == (fc > 0.0) {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * tol;
        let xm = 0.5 * (c - b);
        if xm.abs() <= tol1 || fb == 0.0 {
            return b;
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * xm * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            }
            p = p.abs();
            let min1 = 3.0 * xm * q - (tol1 * q).abs();
            let min2 = (e * q).abs();
            if 2.0 * p < min1.min(min2) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol1 { d } else { tol1.copysign(xm) };
        fb = g(b);
    }
    b
}

/// The golden section `(3 − √5)/2`.
const CGOLD: f64 = 0.381_966_011_250_105_1;

/// Brent's method (golden section with parabolic steps, Brent's `fmin`) for the minimum of
/// `g` on `[a, b]`. It starts from `start = (x0, g(x0))` if given (a point inside the bracket
/// that is already known), else from the golden point. The abscissa tolerance is
/// `tol + 1e-12·|x|`. Returns `(x, g(x))`, or `None` if `max_iter` iterations did not converge.
pub fn minimize<G: FnMut(f64) -> f64>(
    mut g: G,
    mut a: f64,
    mut b: f64,
    start: Option<(f64, f64)>,
    tol: f64,
    max_iter: usize,
) -> Option<(f64, f64)> {
    let (mut x, mut fx) = match start {
        Some(p) => p,
        None => {
            let x = a + CGOLD * (b - a);
            (x, g(x))
        }
    };
    let (mut w, mut v) = (x, x);
    let (mut fw, mut fv) = (fx, fx);
    let mut d: f64 = 0.0;
    let mut e: f64 = 0.0;
    for _ in 0..max_iter {
        let xm = 0.5 * (a + b);
        let tol1 = tol + 1e-12 * x.abs();
        let tol2 = 2.0 * tol1;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            return Some((x, fx));
        }
        let mut golden = true;
        if e.abs() > tol1 {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let etemp = e;
            e = d;
            if p.abs() < (0.5 * q * etemp).abs() && p > q * (a - x) && p < q * (b - x) {
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = tol1.copysign(xm - x);
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= xm { a - x } else { b - x };
            d = CGOLD * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else {
            x + tol1.copysign(d)
        };
        let fu = g(u);
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, w, x) = (w, x, u);
            (fv, fw, fx) = (fw, fx, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, w) = (w, u);
                (fv, fw) = (fw, fu);
            } else if fu <= fv || v == x || v == w {
                v = u;
                fv = fu;
            }
        }
    }
    None
}

/// The maximum of `g` on `[a, b]` by [`minimize`] on `−g`; returns `(t, g(t))`. Where the
/// iterations run out (not seen: a smooth peak takes a few tens) the best point so far is
/// returned, a lower bound of the supremum.
pub fn maximize<G: FnMut(f64) -> f64>(g: G, a: f64, b: f64, tol: f64, max_iter: usize) -> (f64, f64) {
    maximize_from(g, a, b, None, tol, max_iter)
}

/// [`maximize`] from a known interior point `start = (x0, g(x0))` ([`minimize`]'s start).
fn maximize_from<G: FnMut(f64) -> f64>(
    mut g: G,
    a: f64,
    b: f64,
    start: Option<(f64, f64)>,
    tol: f64,
    max_iter: usize,
) -> (f64, f64) {
    let mut best = start.unwrap_or((a, f64::NEG_INFINITY));
    let mut f = |x: f64| {
        let v = g(x);
        if v > best.1 {
            best = (x, v);
        }
        -v
    };
    match minimize(&mut f, a, b, start.map(|(x, v)| (x, -v)), tol, max_iter) {
        Some((x, fx)) => (x, -fx),
        None => best,
    }
}

/// The maximum of `g` on `[a, b]` where `g` rises into `b` and `gb = g(b)` is known (a sample
/// the caller has counted); returns `(t, g(t))` as [`maximize`] does.
///
/// Brent's method converges only linearly onto a bracket's end: on a `g` rising into `b` it
/// takes golden sections `x0 = a + c(b − a)`, `x1 = x0 + c(b − x0)`, `x2 = x1 + c(b − x1)`, …
/// (`c ≈ 0.382`), about 18 of them to `tol = 1e-4·(b − a)`. So the end is tested first, in
/// four evaluations: Brent's own first three points and `u = b − tol`. If
/// `g(x0) ≤ g(x1) ≤ g(x2) ≤ g(u) < gb` and the slopes of the four secants through
/// `x0, x1, x2, u, b` are monotone (`g` looks convex or concave on `[x0, b]`), the answer is
/// `(b, gb)`, which the caller's sample already has: a `g` convex or concave on `[x0, b]`
/// peaks there at `b`, and a `g` unimodal on the bracket (what Brent's method assumes) has its
/// maximum in `[u, b]` — within Brent's abscissa tolerance of `b` — since a maximum at
/// `p < u` would make `g` fall from `u` to `b`. Otherwise Brent's method goes on from `x0`
/// exactly as [`maximize`] would (its next points on a rising `g` are `x1` and `x2`, not
/// evaluated again): the same iterates, the same answer, so an interior maximum that
/// [`maximize`] finds is found too.
pub fn maximize_to_end<G: FnMut(f64) -> f64>(
    mut g: G,
    a: f64,
    b: f64,
    gb: f64,
    tol: f64,
    max_iter: usize,
) -> (f64, f64) {
    let x0 = a + CGOLD * (b - a);
    let g0 = g(x0);
    let x1 = x0 + CGOLD * (b - x0);
    let g1 = g(x1);
    let x2 = x1 + CGOLD * (b - x1);
    let u = b - tol;
    let mut g2 = None;
    if g0 <= g1 && u > x2 {
        let v2 = g(x2);
        g2 = Some(v2);
        let gu = g(u);
        // The secants' slopes, rising and monotone: `g` looks convex or concave on [x0, b].
        let s = [
            (g1 - g0) / (x1 - x0),
            (v2 - g1) / (x2 - x1),
            (gu - v2) / (u - x2),
            (gb - gu) / (b - u),
        ];
        let up = s.windows(2).all(|w| w[0] <= w[1]);
        let down = s.windows(2).all(|w| w[0] >= w[1]);
        if g1 <= v2 && v2 <= gu && gu < gb && (up || down) {
            return (b, gb);
        }
    }
    // Brent's next points from x0 on a rising `g` are x1 and x2: their values are known.
    let mut known = [Some((x1, g1)), g2.map(|v| (x2, v))].into_iter().flatten();
    let mut next = known.next();
    let replay = |x: f64| match next {
        Some((k, v)) if k.to_bits() == x.to_bits() => {
            next = known.next();
            v
        }
        _ => {
            next = None;
            g(x)
        }
    };
    maximize_from(replay, a, b, Some((x0, g0)), tol, max_iter)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_root_and_maximize() {
        let r = brent(|x| x * x - 2.0, 0.0, 2.0, -2.0, 2.0, 1e-14, 100);
        assert!((r - 2f64.sqrt()).abs() < 1e-13);
        let mut calls = 0;
        let (x, v) = maximize(
            |x| {
                calls += 1;
                -(x - 0.3).powi(2) + 1.0
            },
            0.0,
            1.0,
            1e-10,
            200,
        );
        assert!((x - 0.3).abs() < 1e-8 && (v - 1.0).abs() < 1e-15);
        // Golden section alone would need ln(1e-10)/ln(0.618) ≈ 48 evaluations.
        assert!(
            calls < 45,
            "parabolic steps should beat golden section: {calls} calls"
        );
        // A non-parabolic peak still converges.
        let (x, _) = maximize(|x: f64| (-(x - 0.7).abs()).exp(), 0.0, 1.0, 1e-9, 200);
        assert!((x - 0.7).abs() < 1e-8);
    }

    /// A function rising into the bracket's end: the end in 4 evaluations (Brent's method
    /// takes ≈ 18 golden sections onto it), a lower point never returned.
    #[test]
    fn a_maximum_at_the_end_is_found_in_four_evaluations() {
        for g in [|x: f64| x * x, |x: f64| x.sqrt(), |x: f64| (3.0 * x).sin()] {
            let (a, b, tol) = (0.2, 0.5, 1e-4 * 0.3);
            let mut calls = 0;
            let (x, v) = maximize_to_end(
                |x| {
                    calls += 1;
                    g(x)
                },
                a,
                b,
                g(b),
                tol,
                100,
            );
            assert_eq!((x, v), (b, g(b)));
            assert_eq!(calls, 4);
            let mut brent = 0;
            let (xb, vb) = maximize(
                |x| {
                    brent += 1;
                    g(x)
                },
                a,
                b,
                tol,
                100,
            );
            assert!(brent >= 15 && b - xb <= 2.0 * tol && vb < v, "{brent} {xb} {vb}");
        }
    }

    /// An interior hump above a rising end: found wherever Brent's method finds it, to the
    /// same point. The humps' centres sweep the bracket; `gb` is the end's value.
    #[test]
    fn an_interior_maximum_next_to_a_rising_end_is_found() {
        let mut found = 0;
        for k in 1..80 {
            let centre = k as f64 / 80.0;
            for width in [0.03, 0.05, 0.1, 0.15, 0.4] {
                // A hump of height 1.5 over a ramp rising to 1 at the end.
                let g = |x: f64| x + 1.5 * (-((x - centre) / width).powi(2)).exp();
                let (b, tol) = (1.0, 1e-4);
                let sup = (0..=100_000)
                    .map(|i| g(i as f64 / 100_000.0))
                    .fold(f64::MIN, f64::max);
                let brent = maximize(g, 0.0, b, tol, 100);
                let ours = maximize_to_end(g, 0.0, b, g(b), tol, 100);
                if brent.1 > g(b) {
                    // Brent's method found the hump: so does the end-first search, exactly.
                    assert_eq!(ours, brent, "centre {centre}, width {width}");
                    assert!(
                        ours.1 >= sup * (1.0 - 1e-5),
                        "centre {centre}, width {width}: {ours:?}, {sup}"
                    );
                    found += 1;
                } else {
                    assert!(ours.1 >= brent.1, "centre {centre}, width {width}");
                }
            }
        }
        assert!(found >= 250, "{found} humps found");
    }
}
