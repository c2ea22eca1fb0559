//! Profile-likelihood 95 % intervals of A, B and C (the `confidence_95_profile` of a fit;
//! the reported `confidence_95` is their hull with the Jacobian intervals, see the crate doc).
//!
//! For each constant θ the profiled residual sum of squares `RSS_p(θ)` is the minimum of the
//! RSS over every other parameter (the other two constants and each fitted (CdS)₀). The
//! interval is the set `RSS_p(θ) ≤ RSS_min·(1 + F₁,ₙ₋ₚ,₀.₉₅/(N − p))`, the standard F-based
//! profile interval of nonlinear least squares (`F₁,ν = t²₀.₉₇₅,ν`). Unlike the Jacobian
//! (Wald) interval it follows the curvature of the RSS and the physical constraints, so it
//! may be asymmetric. It assumes independent residuals (no widening for autocorrelation).
//!
//! Re-optimisation at a profile point, always over the full data:
//! - B fixed: ln C by Brent's method, A and the (CdS)₀ exact by [`inner::solve`];
//! - C fixed: B by Brent's method, the same inner solve;
//! - A fixed: each (CdS)₀ has the closed form [`inner::Sums::best_d`], (B, ln C) by the
//!   outer Nelder–Mead ([`crate::search`]); (A, B) pairs that are not physical (outside
//!   [`inner::feasible_a`]) are rejected by a penalty.
//!
//! Each is warm-started from the linear prediction of the other constants given θ (from the
//! Jacobian correlation at the optimum).
//!
//! Endpoint on each side: the signed root `z(θ) = √(RSS_p(θ) − RSS_min)` is nearly linear
//! in θ. Starting at the Wald endpoint, steps are extrapolated linearly (at most [`EXPAND`])
//! until the threshold is bracketed; if the search bound is reached with `RSS_p` still below
//! the threshold the side is *open*: the endpoint is the bound and it is reported as such.
//! The bracket is then closed by the Illinois (regula falsi) method on `z − z*` to
//! [`ROOT_TOL`] relative, at most [`ROOT_MAX_ITER`] steps; anything else is an error, on
//! which the caller falls back to the Wald interval.
use std::cell::{Cell, RefCell};

use argmin::core::CostFunction;
use nalgebra::Vector2;

use crate::budget::Budget;
use crate::error::FitError;
use crate::inner::{self, Prepared, Sums};
use crate::search;

/// Extrapolation steps allowed to bracket one endpoint.
pub const EXPAND: usize = 12;
/// Illinois iterations allowed to locate one endpoint.
pub const ROOT_MAX_ITER: usize = 40;
/// Relative tolerance on `z − z*` at an endpoint.
pub const ROOT_TOL: f64 = 1e-3;
/// An endpoint is also accepted once its bracket is narrower than this fraction of its
/// distance from the optimum or of the standard error, whichever is larger.
pub const ROOT_X_TOL: f64 = 2e-3;
/// Nelder–Mead tolerance (spread of the simplex costs, `ln(1 + ΔRSS/δ)` units).
pub const NM_SD_TOL: f64 = 3e-4;
/// Nelder–Mead iteration limit of the fixed-A re-optimisation.
pub const NM_MAX_ITER: u64 = 400;

/// A profile interval; `open[k]` when that side reached the search bound.
#[derive(Debug, Clone, Copy)]
pub struct Profile {
    pub interval: [f64; 2],
    pub open: [bool; 2],
}

/// What the profiles need from the fit.
#[derive(Clone)]
pub struct Setup<'a> {
    pub data: &'a Prepared,
    pub grid: &'a inner::TauGrid,
    pub a_limit: f64,
    pub b_box: (f64, f64),
    pub ln_c_box: (f64, f64),
    /// Optimum (A, B, ln C).
    pub opt: [f64; 3],
    /// Standard errors of (A, B, ln C) (used for steps and warm starts only).
    pub se: [f64; 3],
    /// Correlation of (A, B, C) at the optimum.
    pub corr: [[f64; 3]; 3],
    pub rss_min: f64,
    /// Threshold − RSS_min.
    pub delta: f64,
    /// (A, optimal (B, ln C)) of the fixed-A problems solved so far, starting with the
    /// optimum itself (warm starts).
    pub solved: RefCell<Vec<(f64, Vector2<f64>)>>,
    /// The fit's bound on work (checked at every profile point).
    pub budget: &'a Budget,
}

impl Setup<'_> {
    /// Linear prediction of parameter `j` given parameter `k` at value `v`, and its
    /// conditional standard deviation given k (floored).
    fn predict(&self, j: usize, k: usize, v: f64) -> (f64, f64) {
        let r = self.corr[j][k];
        let sk = self.se[k].max(1e-300);
        let mean = self.opt[j] + r * self.se[j] / sk * (v - self.opt[k]);
        let sd = self.se[j] * (1.0 - r * r).max(1e-6).sqrt();
        (mean, sd.max(1e-9 * (1.0 + self.opt[j].abs())))
    }

    /// RSS at fixed (A, B, ln C), (CdS)₀ exact; `None` if the curve is not physical.
    fn rss_fixed_a(&self, a: f64, b: f64, ln_c: f64) -> Option<f64> {
        let (lo, hi) = inner::feasible_a(b, self.grid, self.a_limit);
        if a < lo || a > hi {
            return None;
        }
        Some(
            self.data
                .runs
                .iter()
                .map(|r| {
                    let s = Sums::of(r, b, ln_c);
                    s.rss_at(r.syy, a, r.full)
                })
                .sum::<f64>()
                .max(0.0),
        )
    }

    /// Minimum over one variable `x` of `f` near `(x0, sd)` inside `bounds`, by Brent's
    /// method, re-centred if the minimum lands on the edge of the bracket.
    fn line_min(
        &self,
        f: &mut dyn FnMut(f64) -> f64,
        x0: f64,
        sd: f64,
        bounds: (f64, f64),
    ) -> Result<f64, FitError> {
        let mut centre = x0.clamp(bounds.0, bounds.1);
        let w = 4.0 * sd;
        for _ in 0..6 {
            let (lo, hi) = ((centre - w).max(bounds.0), (centre + w).min(bounds.1));
            let f0 = f(centre);
            let (x, fx) = paradyn_sim::ode::minimize(&mut *f, lo, hi, Some((centre, f0)), 1e-3 * sd, 200)
                .ok_or_else(|| FitError::IterationLimit {
                    stage: "profile re-optimisation (Brent)".into(),
                    limit: 200,
                })?;
            let edge = (x - lo < 0.05 * w && lo > bounds.0) || (hi - x < 0.05 * w && hi < bounds.1);
            if !edge {
                return Ok(fx);
            }
            centre = x;
        }
        Err(FitError::IterationLimit {
            stage: "profile re-optimisation (bracket moves)".into(),
            limit: 6,
        })
    }

    /// RSS_p of constant `k` (0 = A, 1 = B, 2 = ln C) at value `v`.
    fn rss_profile(&self, k: usize, v: f64) -> Result<f64, FitError> {
        self.budget.charge(
            [
                "profile interval of A",
                "profile interval of B",
                "profile interval of C",
            ][k],
        )?;
        let err = RefCell::new(None);
        let solve = |b: f64, ln_c: f64| match inner::solve(self.data, b, ln_c, self.grid, self.a_limit) {
            Ok(i) => i.rss,
            Err(e) => {
                err.borrow_mut().get_or_insert(e);
                f64::INFINITY
            }
        };
        let out = match k {
            1 => {
                let (x0, sd) = self.predict(2, 1, v);
                let at_b = inner::AtB::new(self.data, v, self.grid, self.a_limit);
                let mut at = |ln_c: f64| match at_b.solve(ln_c) {
                    Ok(i) => i.rss,
                    Err(e) => {
                        err.borrow_mut().get_or_insert(e);
                        f64::INFINITY
                    }
                };
                self.line_min(&mut at, x0, sd, self.ln_c_box)?
            }
            2 => {
                let (x0, sd) = self.predict(1, 2, v);
                self.line_min(&mut |b| solve(b, v), x0, sd, self.b_box)?
            }
            _ => self.rss_a(v)?,
        };
        search::check(&err)?;
        Ok(out)
    }

    /// RSS_p of A at `a`: Nelder–Mead over (B, ln C).
    fn rss_a(&self, a: f64) -> Result<f64, FitError> {
        let (mut b0, sb) = self.predict(1, 0, a);
        let (mut l0, sl) = self.predict(2, 0, a);
        // Warm start from the nearest A already profiled (the linear prediction is poor
        // where a physical limit bends the profile path).
        if let Some(&(_, x)) = self
            .solved
            .borrow()
            .iter()
            .min_by(|p, q| (p.0 - a).abs().total_cmp(&(q.0 - a).abs()))
        {
            (b0, l0) = (x[0], x[1]);
        }
        let err = RefCell::new(None);
        let problem = FixedA {
            setup: self,
            a,
            sd: [sb, sl],
            best: Cell::new(f64::INFINITY),
        };
        let b0 = problem.project_b(b0.clamp(self.b_box.0, self.b_box.1));
        let x0 = Vector2::new(b0, l0.clamp(self.ln_c_box.0, self.ln_c_box.1));
        let step = Vector2::new(0.5 * sb, 0.5 * sl);
        let (xx, ff) = search::nelder_mead(&problem, x0, step, NM_MAX_ITER, NM_SD_TOL, &err)?;
        if ff < 1e5 {
            self.solved.borrow_mut().push((a, xx));
        }
        Ok(problem.best.get())
    }

    /// One endpoint of constant `k` on side `dir` (±1) up to `bound`.
    fn side(&self, k: usize, dir: f64, bound: f64) -> Result<(f64, bool), FitError> {
        let x0 = self.opt[k];
        let target = self.delta.sqrt();
        let z = |v: f64| -> Result<f64, FitError> {
            Ok((self.rss_profile(k, v)? - self.rss_min).max(0.0).sqrt())
        };
        let clamp = |v: f64| if dir > 0.0 { v.min(bound) } else { v.max(bound) };
        if (bound - x0) * dir <= 0.0 {
            return Ok((x0, true));
        }
        // Bracket: (inside, z_in) below the target, (outside, z_out) above it.
        let (mut xin, mut zin) = (x0, 0.0);
        let mut x = clamp(x0 + dir * 1.96 * self.se[k].max(1e-12 * (1.0 + x0.abs())));
        let mut bracket = None;
        for _ in 0..EXPAND {
            let zx = z(x)?;
            if zx >= target {
                bracket = Some((x, zx));
                break;
            }
            if x == bound {
                return Ok((bound, true));
            }
            let next = if zx > zin {
                xin + (x - xin) * (target - zin) / (zx - zin) * 1.1
            } else {
                x0 + (x - x0) * 2.0
            };
            (xin, zin) = (x, zx);
            let grown = x0 + (next - x0).clamp(-4.0 * (x - x0).abs(), 4.0 * (x - x0).abs());
            x = clamp(if (grown - x) * dir > 0.0 {
                grown
            } else {
                x + (x - x0)
            });
        }
        let (mut xout, zout) = bracket.ok_or(FitError::IterationLimit {
            stage: "profile interval (bracketing)".into(),
            limit: EXPAND as u64,
        })?;
        // Illinois on g = z − target: g(xin) < 0 ≤ g(xout).
        let (mut gin, mut gout) = (zin - target, zout - target);
        let mut last = 0i8;
        for _ in 0..ROOT_MAX_ITER {
            let secant = xout - gout * (xout - xin) / (gout - gin);
            let xn = if secant.is_finite() {
                secant
            } else {
                0.5 * (xin + xout)
            };
            let zn = z(xn)?;
            let gn = zn - target;
            if gn.abs() <= ROOT_TOL * target {
                return Ok((xn, false));
            }
            if gn < 0.0 {
                (xin, gin) = (xn, gn);
                if last == -1 {
                    gout *= 0.5;
                }
                last = -1;
            } else {
                (xout, gout) = (xn, gn);
                if last == 1 {
                    gin *= 0.5;
                }
                last = 1;
            }
            // Steep profile (a physical limit): the bracket is already narrow enough.
            let scale = (xin - x0).abs().max(self.se[k]);
            if (xout - xin).abs() <= ROOT_X_TOL * scale + 1e-12 * (1.0 + x0.abs()) {
                return Ok((0.5 * (xin + xout), false));
            }
        }
        Err(FitError::IterationLimit {
            stage: "profile interval (Illinois root)".into(),
            limit: ROOT_MAX_ITER as u64,
        })
    }

    /// One endpoint of constant `k` (0 = A, 1 = B, 2 = ln C): the lower one for `dir` = −1
    /// (down to `bound`), the upper one for +1; `true` if open to the bound.
    pub fn endpoint(&self, k: usize, dir: f64, bound: f64) -> Result<(f64, bool), FitError> {
        if !(self.delta > 0.0 && self.delta.is_finite()) {
            return Err(FitError::Optimiser {
                stage: "profile interval".into(),
                message: "the residuals are zero: there is no F-test region to profile".into(),
                source: None,
            });
        }
        let (x, open) = self.side(k, dir, bound)?;
        Ok((
            if dir > 0.0 {
                x.max(self.opt[k])
            } else {
                x.min(self.opt[k])
            },
            open,
        ))
    }

    /// The profile interval of constant `k` within `bounds` (both endpoints).
    pub fn interval(&self, k: usize, bounds: (f64, f64)) -> Result<Profile, FitError> {
        let lo = self.endpoint(k, -1.0, bounds.0)?;
        let hi = self.endpoint(k, 1.0, bounds.1)?;
        Ok(Profile::from_sides(lo, hi))
    }
}

impl Profile {
    /// From the (endpoint, open) of each side.
    pub fn from_sides(lo: (f64, bool), hi: (f64, bool)) -> Self {
        Self {
            interval: [lo.0, hi.0],
            open: [lo.1, hi.1],
        }
    }
}

/// The (B, ln C) problem at fixed A for Nelder–Mead; cost scaled by the threshold.
struct FixedA<'a, 'b> {
    setup: &'a Setup<'b>,
    a: f64,
    /// Step scales of (B, ln C) for the penalty.
    sd: [f64; 2],
    best: Cell<f64>,
}

impl FixedA<'_, '_> {
    /// The physical B nearest to `b` on the way to B = 2 (every |A| ≤ a_limit is physical at
    /// B = 2, and the physical B of a given A form an interval around 2), by bisection.
    fn project_b(&self, b: f64) -> f64 {
        let s = self.setup;
        let ok = |b: f64| {
            let (lo, hi) = inner::feasible_a(b, s.grid, s.a_limit);
            lo <= self.a && self.a <= hi
        };
        if ok(b) {
            return b;
        }
        let (mut bad, mut good) = (b, 2.0f64.clamp(s.b_box.0, s.b_box.1));
        for _ in 0..60 {
            if (bad - good).abs() <= 1e-12 * (1.0 + good.abs()) {
                break;
            }
            let mid = 0.5 * (bad + good);
            if ok(mid) {
                good = mid;
            } else {
                bad = mid;
            }
        }
        good
    }
}

impl CostFunction for &FixedA<'_, '_> {
    type Param = Vector2<f64>;
    type Output = f64;
    /// Cost of the nearest physical point inside the box, plus a steep penalty for the
    /// distance to it (continuous, so the simplex can slide along a physical limit).
    fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
        let s = self.setup;
        let b_box = p[0].clamp(s.b_box.0, s.b_box.1);
        let l = p[1].clamp(s.ln_c_box.0, s.ln_c_box.1);
        let b = self.project_b(b_box);
        let penalty = 100.0 * ((p[0] - b).abs() / self.sd[0] + (p[1] - l).abs() / self.sd[1]);
        Ok(match s.rss_fixed_a(self.a, b, l) {
            Some(rss) if rss.is_finite() => {
                if rss < self.best.get() {
                    self.best.set(rss);
                }
                // Monotone in the RSS (same optimum): absolute accuracy near the optimum,
                // relative far from it, where only "above the threshold" matters.
                ((rss - s.rss_min).max(0.0) / s.delta).ln_1p() + penalty
            }
            // Not physical even at the projection (A beyond the search limit).
            _ => 1e6 + penalty,
        })
    }
}
