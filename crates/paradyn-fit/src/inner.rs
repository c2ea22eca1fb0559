//! The inner problem: for fixed (B, C), the least-squares optimum over A and the runs'
//! (CdS)₀ among physical curves.
//!
//! With `g = τ²`, `h = τ^B − τ²` while filling (`g = 1`, `h = 0` after, both 0 at τ = 0) the
//! model is `D_r·(g + A·h)`. Per run five sums of the data against `g` and `h` hold all the
//! least-squares information, so the inner problem costs `O(runs)` once they are formed.
//!
//! - Every (CdS)₀ given: the cost is a quadratic in A alone; it is solved as a clarabel QP
//!   with the physical constraints below.
//! - Some (CdS)₀ unknown: for fixed A each unknown `D_r ≥ 0` has the closed form
//!   `max(0, ⟨y, f⟩/⟨f, f⟩)` (a one-variable bound-constrained least squares). Eliminating
//!   them (variable projection) leaves a cost `ψ(A)` of one variable on the physical
//!   interval of A; it is minimised globally by a scan of [`SCAN`] points followed by Brent's
//!   method on the best bracket. A is the only coupling between runs, so this is the exact
//!   optimum over (A, D) for the given (B, C), not an alternating approximation.
//!
//! Physical curves: `S*(τ) ≥ 0` and `dS*/dτ ≥ 0` on the grid [`tau_grid`] (dense near 0, where
//! a B > 2 curve with A > 1 first turns negative). Both are linear in A, so the feasible A
//! for a given B is an interval; it is intersected with `|A| ≤ a_limit` (needed only near
//! B = 2, where `h` vanishes and A is unbounded by physics).
use crate::error::FitError;
use crate::qp;
use crate::record::Record;

/// Points of the scan over A before Brent's method.
pub const SCAN: usize = 48;
/// Iteration limit of Brent's method on A.
pub const BRENT_MAX_ITER: usize = 200;

/// τ points where the physical constraints are imposed (1e-4 … 1e-2 geometrically, then
/// 0.01 … 1 in steps of 0.01) with their logarithms, so that a constraint row costs one
/// inlined `exp` instead of a `powf` ([`feasible_a`] runs at every inner solve).
#[derive(Debug, Clone)]
pub struct TauGrid {
    tau: Vec<f64>,
    ln_tau: Vec<f64>,
}

impl TauGrid {
    /// The τ points.
    pub fn points(&self) -> &[f64] {
        &self.tau
    }
}

/// The grid of the physical constraints ([`TauGrid`]).
pub fn tau_grid() -> TauGrid {
    let mut tau: Vec<f64> = (0..20).map(|k| 1e-4 * 10f64.powf(f64::from(k) / 10.0)).collect();
    tau.extend((1..=100).map(|k| f64::from(k) / 100.0));
    let ln_tau = tau.iter().map(|t| t.ln()).collect();
    TauGrid { tau, ln_tau }
}

/// Constraint rows `a_k + A·d_k ≥ 0` for exponent B.
pub fn constraint_rows(b: f64, grid: &TauGrid) -> impl Iterator<Item = (f64, f64)> + '_ {
    let table = crate::fastexp::table();
    grid.tau
        .iter()
        .zip(&grid.ln_tau)
        .flat_map(move |(&tau, &ln_tau)| rows_at(table, b, tau, ln_tau))
}

/// The two rows at one τ (ln τ given).
fn rows_at(table: &[f64; crate::fastexp::N], b: f64, tau: f64, ln_tau: f64) -> [(f64, f64); 2] {
    // τ^(B−1) (exactly 1 at B = 1, within an ulp of `powf` otherwise).
    let tb1 = crate::fastexp::exp_with(table, (b - 1.0) * ln_tau);
    [
        // dS*/dτ = 2τ + A·(B τ^(B−1) − 2τ)
        (2.0 * tau, b * tb1 - 2.0 * tau),
        // S* = τ² + A·(τ^B − τ²)
        (tau * tau, tb1 * tau - tau * tau),
    ]
}

/// The interval of A for which the curve is physical on the grid, within `|A| ≤ a_limit`.
///
/// Only the grid's first and last points can bind, so only their rows are evaluated (it
/// runs at every inner solve and every step of the profile's B projection). With
/// `u = τ^(B−2)` a row `a + A·d ≥ 0` bounds A by `−a/d`: `−1/(u − 1)` for S* ≥ 0 and
/// `−2/(B·u − 2)` for dS*/dτ ≥ 0.
/// - B > 2: u rises to 1 at τ = 1. The S* rows are upper bounds `1/(1 − u)`, smallest at
///   the first point; the slope rows are lower bounds where `B·u > 2`, largest at τ = 1
///   (`−2/(B − 2)`), and upper bounds `2/(2 − B·u) ≥ 1/(1 − u)` elsewhere, never tighter.
/// - B < 2: u falls to 1 at τ = 1. The S* rows are lower bounds `−1/(u − 1)`, largest at
///   the first point; the slope rows are lower bounds `−2/(B·u − 2) < −1/(u − 1)` where
///   `B·u > 2`, and upper bounds `2/(2 − B·u)`, smallest at τ = 1 (`2/(2 − B)`).
/// - B = 2: h = 0, no bound.
///
/// The test `feasible_interval_is_that_of_every_grid_point` compares with all the rows.
pub fn feasible_a(b: f64, grid: &TauGrid, a_limit: f64) -> (f64, f64) {
    let table = crate::fastexp::table();
    let ends = [
        grid.tau.first().zip(grid.ln_tau.first()),
        grid.tau.last().zip(grid.ln_tau.last()),
    ];
    let rows = ends
        .into_iter()
        .flatten()
        .flat_map(|(&tau, &ln_tau)| rows_at(table, b, tau, ln_tau));
    tighten((-a_limit, a_limit), rows)
}

/// `(lo, hi)` narrowed by the rows `a + A·d ≥ 0`.
fn tighten((mut lo, mut hi): (f64, f64), rows: impl Iterator<Item = (f64, f64)>) -> (f64, f64) {
    for (a, d) in rows {
        // a > 0 for τ > 0, so A = 0 is always feasible.
        if d > 0.0 {
            lo = lo.max(-a / d);
        } else if d < 0.0 {
            hi = hi.min(-a / d);
        }
    }
    (lo, hi)
}

/// One run prepared for fast evaluation.
#[derive(Debug, Clone)]
pub struct PreparedRun {
    /// ln(t·V/√S) of the samples with t > 0 (ln τ = this − ln C), non-decreasing (the
    /// samples are ordered by time), so the samples past full opening (τ ≥ 1) are a tail.
    log_scaled_time: Vec<f64>,
    /// t·V/√S of the same samples (τ = this / C): τ² without a second `exp`.
    scaled_time: Vec<f64>,
    /// Their drag areas.
    y: Vec<f64>,
    /// `tail_y[k]` = Σ y over the samples k, k + 1, … (one more entry than `y`, the last 0).
    tail_y: Vec<f64>,
    /// ln of the largest t·V/√S (the last sample's; 0 for a run without samples): the
    /// prefix sums of [`AtB`] are of `u = t·V/√S / that` ≤ 1, so no power overflows.
    ln_max: f64,
    /// Prefix sums Σ_{i<k} y·u² and Σ_{i<k} u⁴ (B-independent parts of [`AtB`]).
    prefix_yu2: Vec<f64>,
    prefix_u4: Vec<f64>,
    /// Σy² over all samples of the run (samples at t = 0 add only here).
    pub syy: f64,
    /// Given (CdS)₀.
    pub full: Option<f64>,
}

impl PreparedRun {
    /// How many samples are still filling at ln C (ln τ = lt − ln C < 0): the samples before
    /// the tail with lt ≥ ln C. A NaN ln C counts every sample (the sums are then NaN).
    fn filling(&self, ln_c: f64) -> usize {
        use std::cmp::Ordering::{Equal, Greater};
        self.log_scaled_time
            .partition_point(|lt| !matches!(lt.partial_cmp(&ln_c), Some(Greater | Equal)))
    }
}

/// The record in the form the inner problem needs; `stride` keeps every n-th sample.
#[derive(Debug, Clone)]
pub struct Prepared {
    pub runs: Vec<PreparedRun>,
    pub syy: f64,
    /// Every `stride`-th sample of the record is kept (1: all of them).
    pub stride: usize,
}

impl Prepared {
    pub fn new(record: &Record, stride: usize) -> Self {
        let stride = stride.max(1);
        let runs: Vec<PreparedRun> = record
            .runs
            .iter()
            .map(|r| {
                let rate = r.rate();
                let mut kept = Vec::new();
                let mut syy = 0.0;
                for (i, (&t, &d)) in r.time.iter().zip(&r.drag_area).enumerate() {
                    if i % stride != 0 {
                        continue;
                    }
                    syy += d * d;
                    if t > 0.0 {
                        kept.push((t * rate, d));
                    }
                }
                // A parsed record is in time order already (`parse_csv` refuses a time that
                // goes backwards); a record built in code may not be.
                kept.sort_by(|p, q| p.0.total_cmp(&q.0));
                let mut tail_y = vec![0.0; kept.len() + 1];
                for k in (0..kept.len()).rev() {
                    tail_y[k] = tail_y[k + 1] + kept[k].1;
                }
                let max = kept.last().map_or(1.0, |p| p.0);
                let u2: Vec<f64> = kept.iter().map(|p| (p.0 / max) * (p.0 / max)).collect();
                PreparedRun {
                    log_scaled_time: kept.iter().map(|p| p.0.ln()).collect(),
                    scaled_time: kept.iter().map(|p| p.0).collect(),
                    y: kept.iter().map(|p| p.1).collect(),
                    tail_y,
                    ln_max: max.ln(),
                    prefix_yu2: prefix(kept.iter().zip(&u2).map(|(p, u2)| p.1 * u2)),
                    prefix_u4: prefix(u2.iter().map(|u2| u2 * u2)),
                    syy,
                    full: r.full_drag_area,
                }
            })
            .collect();
        let syy = runs.iter().map(|r| r.syy).sum();
        Self { runs, syy, stride }
    }
}

/// `[0, x₀, x₀ + x₁, …]`.
fn prefix(xs: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut out = vec![0.0];
    let mut acc = 0.0;
    for x in xs {
        acc += x;
        out.push(acc);
    }
    out
}

/// The five sums of one run at given (B, C).
#[derive(Debug, Clone, Copy, Default)]
pub struct Sums {
    pub syg: f64,
    pub syh: f64,
    pub sgg: f64,
    pub sgh: f64,
    pub shh: f64,
}

impl Sums {
    pub fn of(run: &PreparedRun, b: f64, ln_c: f64) -> Self {
        let mut s = Sums::default();
        // One `exp` per sample (issue 12 item 7): τ^B = exp(B·ln τ), τ² = (t·V/√S · 1/C)².
        // Its rounding differs from exp(2 ln τ) by an ulp or so; the outer search does not
        // depend on such bits (crate::search::SNAP, tests/fit.rs
        // `rounding_level_perturbations_of_a_record_fit_the_same`).
        // The `exp` is inlined ([`crate::fastexp`], within an ulp of the library's). The
        // samples with ln τ = lt − ln C ≥ 0 (g = 1, h = 0) are the tail from `filling` on.
        let inv_c = (-ln_c).exp();
        let table = crate::fastexp::table();
        let filling = run.filling(ln_c);
        let n = run.y.len();
        let (lts, sts, ys) = (
            &run.log_scaled_time[..filling],
            &run.scaled_time[..filling],
            &run.y[..filling],
        );
        // B·ln τ is monotone over the samples: its ends bound it.
        let in_range = |x: Option<&f64>| x.is_none_or(|&lt| (-700.0..=700.0).contains(&(b * (lt - ln_c))));
        if in_range(lts.first()) && in_range(lts.last()) {
            // Two samples at a time, each sum in two lanes (independent chains).
            let mut lanes = [Sums::default(); 2];
            let one = |lane: &mut Sums, lt: f64, st: f64, y: f64| {
                let tau = st * inv_c;
                let t2 = tau * tau;
                let h = crate::fastexp::exp_in_range(table, b * (lt - ln_c)) - t2;
                lane.add(y, t2, h);
            };
            let (lp, sp, yp) = (lts.chunks_exact(2), sts.chunks_exact(2), ys.chunks_exact(2));
            let rest = (lp.remainder(), sp.remainder(), yp.remainder());
            for ((l, t), y) in lp.zip(sp).zip(yp) {
                let [l0, l1] = [l[0], l[1]];
                let [t0, t1] = [t[0], t[1]];
                let [y0, y1] = [y[0], y[1]];
                let [a, b_] = &mut lanes;
                one(a, l0, t0, y0);
                one(b_, l1, t1, y1);
            }
            if let ([l], [t], [y]) = rest {
                one(&mut lanes[0], *l, *t, *y);
            }
            s = lanes[0].plus(&lanes[1]);
        } else {
            for ((&lt, &st), &y) in lts.iter().zip(sts).zip(ys) {
                let x = lt - ln_c; // ln τ < 0
                let tau = st * inv_c;
                let t2 = tau * tau;
                let h = crate::fastexp::exp_with(table, b * x) - t2;
                s.add(y, t2, h);
            }
        }
        s.syg += run.tail_y[filling];
        s.sgg += (n - filling) as f64;
        s
    }
    /// One sample with drag area y and g = τ², h = τ^B − τ².
    #[inline(always)]
    fn add(&mut self, y: f64, t2: f64, h: f64) {
        self.syg += y * t2;
        self.syh += y * h;
        self.sgg += t2 * t2;
        self.sgh += t2 * h;
        self.shh += h * h;
    }
    fn plus(&self, o: &Sums) -> Sums {
        Sums {
            syg: self.syg + o.syg,
            syh: self.syh + o.syh,
            sgg: self.sgg + o.sgg,
            sgh: self.sgh + o.sgh,
            shh: self.shh + o.shh,
        }
    }
    /// ⟨y, f⟩ and ⟨f, f⟩ for f = g + A·h.
    fn yf_ff(&self, a: f64) -> (f64, f64) {
        (
            self.syg + a * self.syh,
            self.sgg + 2.0 * a * self.sgh + a * a * self.shh,
        )
    }
    /// The least-squares D ≥ 0 at A.
    pub fn best_d(&self, a: f64) -> f64 {
        let (yf, ff) = self.yf_ff(a);
        Self::d_of(yf, ff)
    }
    fn d_of(yf: f64, ff: f64) -> f64 {
        if yf > 0.0 && ff > 0.0 {
            yf / ff
        } else {
            0.0
        }
    }
    /// RSS of the run at A with its (CdS)₀ `full`, or the best D ≥ 0 when that is `None`:
    /// `rss(syy, a, full.unwrap_or(best_d(a)))` with ⟨y, f⟩, ⟨f, f⟩ formed once.
    pub fn rss_at(&self, syy: f64, a: f64, full: Option<f64>) -> f64 {
        let (yf, ff) = self.yf_ff(a);
        let d = full.unwrap_or_else(|| Self::d_of(yf, ff));
        syy - 2.0 * d * yf + d * d * ff
    }
}

/// The inner problem at one B for any C, by prefix sums: each evaluation costs `O(runs ·
/// log samples)` instead of an `exp` per sample. With `u = t·V/√S / max` (≤ 1, per run) and
/// `ρ = max/C`, τ = ρ·u, and over the samples still filling (τ < 1, the first k):
/// `Σ y g = ρ² Σ y u²` (+ Σ y of the rest), `Σ g² = ρ⁴ Σ u⁴` (+ their count),
/// `Σ y h = ρ^B Σ y u^B − ρ² Σ y u²`, `Σ g h = ρ^(B+2) Σ u^(B+2) − ρ⁴ Σ u⁴`,
/// `Σ h² = ρ^(2B) Σ u^(2B) − 2 ρ^(B+2) Σ u^(B+2) + ρ⁴ Σ u⁴`. The differences cancel where
/// h is small (B near 2); the relative error of the RSS stays near 10⁻¹⁰, far below the
/// tolerances of its users (the coarse grid's ranking, the profile of B, the τ² check); a
/// negative `Σ h²` from rounding is taken as 0, and any non-finite sum falls back to
/// [`Sums::of`].
pub struct AtB<'a> {
    data: &'a Prepared,
    b: f64,
    /// The physical interval of A at B.
    a_range: (f64, f64),
    /// Per run: prefix sums of y·u^B, u^(B+2), u^(2B).
    runs: Vec<[Vec<f64>; 3]>,
}

impl<'a> AtB<'a> {
    /// One `exp` per sample of `data`.
    pub fn new(data: &'a Prepared, b: f64, grid: &TauGrid, a_limit: f64) -> Self {
        let table = crate::fastexp::table();
        let runs = data
            .runs
            .iter()
            .map(|r| {
                let inv_max = (-r.ln_max).exp();
                let (mut yub, mut ub2, mut u2b) = (vec![0.0], vec![0.0], vec![0.0]);
                let (mut a1, mut a2, mut a3) = (0.0, 0.0, 0.0);
                for ((&lt, &st), &y) in r.log_scaled_time.iter().zip(&r.scaled_time).zip(&r.y) {
                    let ub = crate::fastexp::exp_with(table, b * (lt - r.ln_max));
                    let u = st * inv_max;
                    a1 += y * ub;
                    a2 += ub * u * u;
                    a3 += ub * ub;
                    yub.push(a1);
                    ub2.push(a2);
                    u2b.push(a3);
                }
                [yub, ub2, u2b]
            })
            .collect();
        Self {
            data,
            b,
            a_range: feasible_a(b, grid, a_limit),
            runs,
        }
    }

    /// The sums of every run at ln C.
    pub fn sums(&self, ln_c: f64) -> Vec<Sums> {
        self.data
            .runs
            .iter()
            .zip(&self.runs)
            .map(|(r, [yub, ub2, u2b])| {
                let k = r.filling(ln_c);
                let ln_rho = r.ln_max - ln_c;
                let (r2, rb) = ((2.0 * ln_rho).exp(), (self.b * ln_rho).exp());
                let (yu2, u4) = (r.prefix_yu2[k], r.prefix_u4[k]);
                let s = Sums {
                    syg: r2 * yu2 + r.tail_y[k],
                    syh: rb * yub[k] - r2 * yu2,
                    sgg: r2 * r2 * u4 + (r.y.len() - k) as f64,
                    sgh: rb * r2 * ub2[k] - r2 * r2 * u4,
                    shh: (rb * rb * u2b[k] - 2.0 * rb * r2 * ub2[k] + r2 * r2 * u4).max(0.0),
                };
                let finite = [s.syg, s.syh, s.sgg, s.sgh, s.shh].iter().all(|v| v.is_finite());
                if finite {
                    s
                } else {
                    Sums::of(r, self.b, ln_c)
                }
            })
            .collect()
    }

    /// [`solve`] at (B, ln C).
    pub fn solve(&self, ln_c: f64) -> Result<Inner, FitError> {
        solve_sums(self.data, &self.sums(ln_c), self.a_range)
    }

    /// The B of these sums.
    pub fn b(&self) -> f64 {
        self.b
    }
}

/// Optimum of the inner problem.
#[derive(Debug, Clone)]
pub struct Inner {
    pub a: f64,
    pub rss: f64,
    /// (CdS)₀ per run (given or fitted).
    pub d: Vec<f64>,
    /// The physical interval of A at this B.
    pub a_range: (f64, f64),
}

/// Solve the inner problem at (B, ln C).
pub fn solve(data: &Prepared, b: f64, ln_c: f64, grid: &TauGrid, a_limit: f64) -> Result<Inner, FitError> {
    let sums: Vec<Sums> = data.runs.iter().map(|r| Sums::of(r, b, ln_c)).collect();
    solve_sums(data, &sums, feasible_a(b, grid, a_limit))
}

/// The inner optimum from the runs' sums and the physical interval `(lo, hi)` of A.
fn solve_sums(data: &Prepared, sums: &[Sums], (lo, hi): (f64, f64)) -> Result<Inner, FitError> {
    let psi = |a: f64| -> f64 {
        data.runs
            .iter()
            .zip(sums)
            .map(|(r, s)| s.rss_at(r.syy, a, r.full))
            .sum()
    };
    let a = if data.runs.iter().all(|r| r.full.is_some()) {
        known_full_qp(data, sums, lo, hi)?.clamp(lo, hi)
    } else {
        minimise_on_interval(&psi, lo, hi)?
    };
    let d = data
        .runs
        .iter()
        .zip(sums)
        .map(|(r, s)| r.full.unwrap_or_else(|| s.best_d(a)))
        .collect();
    Ok(Inner {
        a,
        rss: psi(a).max(0.0),
        d,
        a_range: (lo, hi),
    })
}

/// Every (CdS)₀ known: RSS(A) = const + q·A + ½·P·A², the QP of A under the physical
/// constraints. Each grid constraint is a bound on A, so only the tightest lower and upper
/// bound (the interval `lo ≤ A ≤ hi`) can be active: the QP is [`quadratic_on_interval`].
fn known_full_qp(data: &Prepared, sums: &[Sums], lo: f64, hi: f64) -> Result<f64, FitError> {
    let (mut p, mut q) = (0.0, 0.0);
    for (r, s) in data.runs.iter().zip(sums) {
        let d = r.full.unwrap_or(0.0);
        p += 2.0 * d * d * s.shh;
        q += -2.0 * d * s.syh + 2.0 * d * d * s.sgh;
    }
    // Scale the objective to order one: the optimum does not change.
    let scale = 1.0 / data.syy.max(f64::MIN_POSITIVE);
    quadratic_on_interval(p * scale, q * scale, lo, hi)
}

/// The minimiser of `½·p·A² + q·A` on `[lo, hi]`: in closed form ([`closed_form_qp`]) when
/// its assumptions hold, else the clarabel QP (a flat or concave cost, an empty interval,
/// non-finite data — where the solver's own diagnosis is the answer).
pub fn quadratic_on_interval(p: f64, q: f64, lo: f64, hi: f64) -> Result<f64, FitError> {
    match closed_form_qp(p, q, lo, hi) {
        Some(a) => Ok(a),
        None => Ok(qp::solve(&[p], &[q], &[1.0, -1.0], &[hi, -lo])?[0]),
    }
}

/// `clamp(−q/p, lo, hi)` when `p > 0`, all finite and `lo ≤ hi`, and the KKT conditions of
/// the bound-constrained QP hold there as evaluated: the gradient `g = p·A + q` is zero
/// (interior, `A = −q/p` exactly), or `g ≥ 0` at `A = lo` (the multiplier of `A ≥ lo`), or
/// `g ≤ 0` at `A = hi`. With `p > 0` the cost is strictly convex, so that point is the unique
/// minimiser; `None` otherwise (and when rounding makes the sign check fail at a bound).
pub fn closed_form_qp(p: f64, q: f64, lo: f64, hi: f64) -> Option<f64> {
    if !(p > 0.0 && p.is_finite() && q.is_finite() && lo.is_finite() && hi.is_finite() && lo <= hi) {
        return None;
    }
    let free = -q / p;
    if !free.is_finite() {
        return None;
    }
    if free < lo {
        (p * lo + q >= 0.0).then_some(lo)
    } else if free > hi {
        (p * hi + q <= 0.0).then_some(hi)
    } else {
        Some(free)
    }
}

/// Global minimum of a smooth function of one variable on [lo, hi]: scan, then Brent.
pub fn minimise_on_interval(f: &impl Fn(f64) -> f64, lo: f64, hi: f64) -> Result<f64, FitError> {
    if hi <= lo {
        return Ok(lo);
    }
    let step = (hi - lo) / (SCAN - 1) as f64;
    let xs: Vec<f64> = (0..SCAN).map(|i| lo + step * i as f64).collect();
    let fs: Vec<f64> = xs.iter().map(|&x| f(x)).collect();
    let mut best = 0;
    for i in 1..SCAN {
        if fs[i] < fs[best] {
            best = i;
        }
    }
    let a = xs[best.saturating_sub(1)];
    let b = xs[(best + 1).min(SCAN - 1)];
    let (x, fx) = brent(f, a, b, xs[best], fs[best])?;
    Ok(if fx <= fs[best] { x } else { xs[best] })
}

/// Brent's minimisation on [a, b] from the known point `(x0, f0)` (the simulator's
/// [`paradyn_sim::ode::minimize`]), with this crate's iteration-limit error.
fn brent(f: &impl Fn(f64) -> f64, a: f64, b: f64, x0: f64, f0: f64) -> Result<(f64, f64), FitError> {
    paradyn_sim::ode::minimize(f, a, b, Some((x0, f0)), 1e-14, BRENT_MAX_ITER).ok_or_else(|| {
        FitError::IterationLimit {
            stage: "inner line search over A (Brent)".into(),
            limit: BRENT_MAX_ITER as u64,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use paradyn_sim::filling::{s_star, s_star_rate};

    /// The five sums (one `exp` per sample) against their definitions with `powf`:
    /// g = τ², h = τ^B − τ² for τ < 1, g = 1, h = 0 after.
    #[test]
    fn sums_match_their_definitions() {
        let time: Vec<f64> = (0..50).map(|k| 0.04 * f64::from(k)).collect();
        let drag_area: Vec<f64> = time.iter().map(|t| 3.0 * t + 0.5 * (7.0 * t).sin()).collect();
        let run = crate::record::Run {
            name: "r".into(),
            velocity: 30.0,
            canopy_area: 40.5,
            full_drag_area: None,
            lines: (0..50).collect(),
            time,
            drag_area,
        };
        let record = Record {
            runs: vec![run],
            measured: "drag_area",
        };
        let p = Prepared::new(&record, 1);
        let (b, c): (f64, f64) = (2.7, 1.3);
        let s = Sums::of(&p.runs[0], b, c.ln());
        let r = &record.runs[0];
        let mut want = Sums::default();
        for (&t, &y) in r.time.iter().zip(&r.drag_area) {
            let tau = t * r.rate() / c;
            if t <= 0.0 {
                continue;
            }
            let (g, h) = if tau >= 1.0 {
                (1.0, 0.0)
            } else {
                (tau.powf(2.0), tau.powf(b) - tau.powf(2.0))
            };
            want.syg += y * g;
            want.syh += y * h;
            want.sgg += g * g;
            want.sgh += g * h;
            want.shh += h * h;
        }
        for (got, want) in [
            (s.syg, want.syg),
            (s.syh, want.syh),
            (s.sgg, want.sgg),
            (s.sgh, want.sgh),
            (s.shh, want.shh),
        ] {
            assert!(
                (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                "{got} vs {want}"
            );
        }
    }

    /// The end points' rows give the interval of every row of the grid (the analysis in
    /// [`feasible_a`]'s documentation), over B from 1 to 12 and around B = 2.
    #[test]
    fn feasible_interval_is_that_of_every_grid_point() {
        let grid = tau_grid();
        let bs = (0..=1100)
            .map(|k| 1.0 + f64::from(k) / 100.0)
            .chain((-50..=50).map(|k| 2.0 + f64::from(k) * 1e-6));
        for b in bs {
            for a_limit in [100.0, 1e6] {
                let every = tighten((-a_limit, a_limit), constraint_rows(b, &grid));
                let ends = feasible_a(b, &grid, a_limit);
                for (e, f) in [(every.0, ends.0), (every.1, ends.1)] {
                    assert!(
                        (e - f).abs() <= 1e-12 * e.abs().max(1.0),
                        "B {b}: every row {every:?}, ends {ends:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn feasible_interval_matches_the_analysis() {
        let grid = tau_grid();
        // B > 2: A ≤ 1 (up to the grid's first point), A ≥ −2/(B − 2).
        let (lo, hi) = feasible_a(3.0, &grid, 100.0);
        assert!((lo + 2.0).abs() < 1e-9, "{lo}");
        assert!((1.0..1.001).contains(&hi), "{hi}");
        // B < 2: 0 ≤ A ≤ 2/(2 − B) (slightly below 0 allowed: the grid starts at 1e-4).
        let (lo, hi) = feasible_a(1.5, &grid, 100.0);
        assert!(lo <= 0.0 && lo > -0.02 && (hi - 4.0).abs() < 1e-9, "{lo} {hi}");
        // B = 2: every A is physical; the search limit applies.
        assert_eq!(feasible_a(2.0, &grid, 7.0), (-7.0, 7.0));
        // Curves inside the interval really are physical on a fine grid.
        for &b in &[1.0, 1.3, 2.5, 3.0, 6.0] {
            let (lo, hi) = feasible_a(b, &grid, 100.0);
            for a in [lo, hi] {
                for k in 1..=1000 {
                    let tau = f64::from(k) / 1000.0;
                    assert!(s_star(a, b, tau) >= -1e-12);
                    assert!(s_star_rate(a, b, tau) >= -1e-9, "a={a} b={b} tau={tau}");
                }
            }
        }
    }

    /// `AtB`'s prefix sums against the direct sums ([`Sums::of`], tied to their definitions
    /// above) on a record with noise: the RSS of the inner optimum agrees to 1e-9 relative
    /// for B on both sides of 2, at 2 (where h vanishes and the differences cancel) and up
    /// to 12, and C from where every sample is filling to where most are past τ = 1.
    #[test]
    fn prefix_sums_at_fixed_b_match_the_direct_sums() {
        let specs = crate::synth::drag_chute_runs(&[20.0, 35.0, 50.0], 300, 1.5, 0.3);
        let record = crate::synth::record(&specs, 1.0, 3.0, 2.0, 5, false);
        let data = Prepared::new(&record, 1);
        let grid = tau_grid();
        let mut worst: f64 = 0.0;
        for b in [1.0, 1.5, 1.99, 2.0, 2.01, 3.0, 6.0, 12.0] {
            let at = AtB::new(&data, b, &grid, 100.0);
            for c in [0.3, 0.8, 1.5, 2.0, 3.0, 8.0] {
                let ln_c: f64 = f64::ln(c);
                let direct = solve(&data, b, ln_c, &grid, 100.0).unwrap().rss;
                let prefix = at.solve(ln_c).unwrap().rss;
                worst = worst.max((prefix - direct).abs() / direct);
            }
        }
        assert!(worst <= 1e-9, "largest relative difference of the RSS {worst:e}");
    }

    /// The closed form against clarabel on the same inner problems of a record with every
    /// (CdS)₀ given, over a grid of (B, C) on which the optimum is interior at some points
    /// and at either physical bound at others.
    #[test]
    fn closed_form_qp_matches_clarabel() {
        let specs = crate::synth::drag_chute_runs(&[20.0, 35.0, 50.0], 200, 1.5, 0.3);
        let record = crate::synth::record(&specs, 1.0, 3.0, 2.0, 11, true);
        let data = Prepared::new(&record, 1);
        let grid = tau_grid();
        let scale = 1.0 / data.syy;
        let mut seen = [0; 3]; // at lo, interior, at hi
        for b in [1.0, 1.4, 1.8, 2.5, 3.0, 3.5, 5.0, 8.0] {
            for c in [0.5, 1.0, 2.0, 3.0, 6.0] {
                let ln_c: f64 = f64::ln(c);
                let sums: Vec<Sums> = data.runs.iter().map(|r| Sums::of(r, b, ln_c)).collect();
                let (lo, hi) = feasible_a(b, &grid, 100.0);
                let (mut p, mut q) = (0.0, 0.0);
                for (r, s) in data.runs.iter().zip(&sums) {
                    let d = r.full.unwrap();
                    p += 2.0 * d * d * s.shh * scale;
                    q += (-2.0 * d * s.syh + 2.0 * d * d * s.sgh) * scale;
                }
                let closed = closed_form_qp(p, q, lo, hi).expect("p > 0 here");
                let clarabel = qp::solve(&[p], &[q], &[1.0, -1.0], &[hi, -lo]).unwrap()[0];
                assert!(
                    (closed - clarabel).abs() <= 1e-7 * (1.0 + closed.abs()),
                    "B {b} C {c}: closed form {closed}, clarabel {clarabel}"
                );
                // The cost there is no larger than clarabel's (the exact minimiser).
                let cost = |a: f64| 0.5 * p * a * a + q * a;
                assert!(cost(closed) <= cost(clarabel.clamp(lo, hi)) + 1e-15 * cost(closed).abs());
                seen[if closed == lo {
                    0
                } else if closed == hi {
                    2
                } else {
                    1
                }] += 1;
            }
        }
        assert!(
            seen.iter().all(|&n| n > 0),
            "interior and both bounds exercised: {seen:?}"
        );
    }

    /// Outside the closed form's assumptions the QP goes to clarabel, and gives its answer:
    /// a linear cost (p = 0: the minimum is the bound the slope points to), an empty
    /// interval (no physical curve). A concave cost (p < 0, which Σ D²·Σh² ≥ 0 excludes)
    /// is no closed-form case either.
    #[test]
    fn quadratic_falls_back_to_clarabel_where_the_closed_form_does_not_apply() {
        assert_eq!(closed_form_qp(0.0, 1.0, -1.0, 2.0), None);
        let a = quadratic_on_interval(0.0, 1.0, -1.0, 2.0).unwrap();
        assert!((a + 1.0).abs() < 1e-6, "{a}");
        let a = quadratic_on_interval(0.0, -1.0, -1.0, 2.0).unwrap();
        assert!((a - 2.0).abs() < 1e-6, "{a}");
        assert_eq!(closed_form_qp(-1.0, 0.0, -1.0, 2.0), None);
        assert_eq!(closed_form_qp(1.0, 0.0, 1.0, -1.0), None);
        assert!(matches!(
            quadratic_on_interval(1.0, 0.0, 1.0, -1.0),
            Err(FitError::Solver { .. })
        ));
        // Inside them: min ½·2A² − 6A (A = 3) on [−1, 2] → 2, on [4, 5] → 4, on [0, 9] → 3.
        assert_eq!(closed_form_qp(2.0, -6.0, -1.0, 2.0), Some(2.0));
        assert_eq!(closed_form_qp(2.0, -6.0, 4.0, 5.0), Some(4.0));
        assert_eq!(closed_form_qp(2.0, -6.0, 0.0, 9.0), Some(3.0));
    }

    #[test]
    fn brent_finds_a_minimum_inside_the_bracket() {
        let f = |x: f64| (x - 0.3).powi(2) + 0.1 * (5.0 * x).sin();
        let x = minimise_on_interval(&f, -2.0, 2.0).unwrap();
        // Brute force on a fine grid.
        let best = (0..=400_000).map(|i| -2.0 + 4.0 * f64::from(i) / 400_000.0).fold(
            (0.0, f64::INFINITY),
            |acc, x| if f(x) < acc.1 { (x, f(x)) } else { acc },
        );
        assert!(f(x) <= best.1 + 1e-12, "{x} {}", best.0);
    }
}
