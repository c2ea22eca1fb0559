//! The outer search over the nonlinear constants (B, C), with A and the (CdS)₀ solved
//! exactly inside ([`crate::inner`]).
//!
//! The cost is `RSS/Σy²` as a function of `(B, ln C)` (ln C makes the simplex scale-free).
//! It has kinks (samples crossing τ = 1, the A constraint switching on) and may have more
//! than one basin, so a gradient method started anywhere is not enough: a coarse grid
//! (on a thinned copy of the data when the record is large) picks the most promising
//! starts, Nelder–Mead (argmin) refines each on the same thinned copy, and the best result
//! is polished on the full data by restarting Nelder–Mead with a small simplex until it no
//! longer improves.
//! Outside the box `1 ≤ B ≤ b_max`, `c_lo ≤ C ≤ c_hi` the cost is that of the nearest box
//! point plus a penalty larger than any cost inside.
use std::cell::{Cell, RefCell};

use argmin::core::{CostFunction, Executor, State, TerminationReason, TerminationStatus};
use argmin::solver::neldermead::NelderMead;
use nalgebra::Vector2;

use crate::budget::Budget;
use crate::error::FitError;
use crate::inner::{self, Prepared};

/// Limits of the whole search.
#[derive(Debug, Clone)]
pub struct SearchOptions {
    /// Largest B searched (B ≥ 1 always).
    pub b_max: f64,
    /// |A| limit (only binding near B = 2, where physics leaves A free).
    pub a_limit: f64,
    /// Nelder–Mead iteration limit of each run of the simplex.
    pub max_iters: u64,
    /// Polishing restarts at most.
    pub max_restarts: usize,
    /// Samples kept for the coarse grid (the record is thinned above this).
    pub grid_samples: usize,
    /// Wall-clock limit of the whole fit (search and intervals); beyond it the fit ends in
    /// [`FitError::TimeLimit`].
    pub time_limit: std::time::Duration,
    /// Inner solves (one per (B, C) point) allowed in the whole fit.
    pub max_evaluations: u64,
}

impl Default for SearchOptions {
    fn default() -> Self {
        Self {
            b_max: 12.0,
            a_limit: 100.0,
            max_iters: 1000,
            max_restarts: 6,
            grid_samples: 3000,
            time_limit: std::time::Duration::from_secs(600),
            max_evaluations: 2_000_000,
        }
    }
}

/// B values of the coarse grid (denser where the paper's canopies lie).
const B_GRID: [f64; 17] = [
    1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0, 3.5, 4.0, 4.5, 5.0, 6.0, 7.5, 9.5, 12.0,
];
/// Points of the coarse grid in ln C.
const C_GRID: usize = 28;
/// Starts refined by Nelder–Mead.
const STARTS: usize = 3;

/// The box of the search.
#[derive(Debug, Clone, Copy)]
pub struct Box2 {
    pub b: (f64, f64),
    pub ln_c: (f64, f64),
}

/// Best point found.
#[derive(Debug, Clone)]
pub struct Found {
    pub b: f64,
    pub c: f64,
    pub cost: f64,
    pub evaluations: u64,
}

struct Outer<'a> {
    data: &'a Prepared,
    grid: &'a inner::TauGrid,
    a_limit: f64,
    bounds: Box2,
    error: &'a RefCell<Option<FitError>>,
    evaluations: &'a Cell<u64>,
    budget: &'a Budget,
}

impl Outer<'_> {
    fn eval(&self, b: f64, ln_c: f64) -> f64 {
        self.eval_with(b, ln_c, None)
    }

    /// The cost at (B, ln C), from `at_b`'s prefix sums when they are of this B.
    fn eval_with(&self, b: f64, ln_c: f64, at_b: Option<&inner::AtB<'_>>) -> f64 {
        // After an error every point costs the same: the simplex collapses at once and the
        // caller reports the error.
        if self.error.borrow().is_some() {
            return 1e10;
        }
        if let Err(e) = self.budget.charge("outer search over (B, C)") {
            *self.error.borrow_mut() = Some(e);
            return 1e10;
        }
        self.evaluations.set(self.evaluations.get() + 1);
        let cb = b.clamp(self.bounds.b.0, self.bounds.b.1);
        let cc = ln_c.clamp(self.bounds.ln_c.0, self.bounds.ln_c.1);
        let outside = (cb - b).abs() + (cc - ln_c).abs();
        let solved = match at_b {
            Some(at) if at.b() == cb => at.solve(cc),
            _ => inner::solve(self.data, cb, cc, self.grid, self.a_limit),
        };
        match solved {
            Ok(i) if !(i.rss / self.data.syy).is_finite() => {
                *self.error.borrow_mut() = Some(FitError::Optimiser {
                    stage: "outer search over (B, C)".into(),
                    message: format!(
                        "the residual sum of squares is not finite at B = {cb}, C = {} (every drag area zero?)",
                        cc.exp()
                    ),
                    source: None,
                });
                1e10
            }
            Ok(i) => {
                let cost = i.rss / self.data.syy;
                if outside > 0.0 {
                    2.0 + outside + cost
                } else {
                    cost
                }
            }
            Err(e) => {
                let mut slot = self.error.borrow_mut();
                if slot.is_none() {
                    *slot = Some(e);
                }
                1e10
            }
        }
    }
}

impl CostFunction for Outer<'_> {
    type Param = Vector2<f64>;
    type Output = f64;
    fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
        Ok(self.eval(p[0], p[1]))
    }
}

pub(crate) fn check(error: &RefCell<Option<FitError>>) -> Result<(), FitError> {
    match error.borrow_mut().take() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// The `STARTS` best grid points `(cost, i, j)` that are not neighbours of a better one
/// (sorts `points` by cost).
fn distinct_starts(points: &mut [(f64, usize, usize)]) -> Vec<(usize, usize)> {
    points.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut starts: Vec<(usize, usize)> = Vec::new();
    for &(_, i, j) in points.iter() {
        if starts
            .iter()
            .all(|&(si, sj)| si.abs_diff(i) > 1 || sj.abs_diff(j) > 1)
        {
            starts.push((i, j));
            if starts.len() == STARTS {
                break;
            }
        }
    }
    starts
}

/// Search (B, C) for the least-squares optimum.
pub fn search(
    full: &Prepared,
    thin: &Prepared,
    bounds: Box2,
    opts: &SearchOptions,
    budget: &Budget,
    progress: &dyn Fn(&str),
) -> Result<Found, FitError> {
    let grid = inner::tau_grid();
    let error = RefCell::new(None);
    let evaluations = Cell::new(0);
    let outer = |data| Outer {
        data,
        grid: &grid,
        a_limit: opts.a_limit,
        bounds,
        error: &error,
        evaluations: &evaluations,
        budget,
    };

    // 1. Coarse grid on the thinned data.
    let coarse = outer(thin);
    let c_step = (bounds.ln_c.1 - bounds.ln_c.0) / (C_GRID - 1) as f64;
    let bs: Vec<f64> = B_GRID.iter().copied().filter(|&b| b <= bounds.b.1).collect();
    let mut points = Vec::with_capacity(bs.len() * C_GRID);
    for (i, &b) in bs.iter().enumerate() {
        // One `exp` per sample for the whole column of C values.
        let at_b = inner::AtB::new(thin, b, &grid, opts.a_limit);
        for j in 0..C_GRID {
            let ln_c = bounds.ln_c.0 + c_step * j as f64;
            points.push((coarse.eval_with(b, ln_c, Some(&at_b)), i, j));
        }
    }
    check(&error)?;
    let starts = distinct_starts(&mut points);

    // 2. Nelder–Mead from each start, on the thinned data too (the polish below is on the
    // full data; a record of at most `grid_samples` samples is not thinned).
    let mut best: Option<(Vector2<f64>, f64)> = None;
    for (n, &(i, j)) in starts.iter().enumerate() {
        progress(&format!("Nelder–Mead from start {} of {}", n + 1, starts.len()));
        let x0 = Vector2::new(bs[i], bounds.ln_c.0 + c_step * j as f64);
        let step = Vector2::new(0.25, 0.5 * c_step);
        let (x, f) = nelder_mead(outer(thin), x0, step, opts.max_iters, 1e-15, &error)?;
        if best.as_ref().is_none_or(|b| f < b.1) {
            best = Some((x, f));
        }
    }
    let (mut x, mut f) = best.ok_or_else(|| FitError::Optimiser {
        stage: "outer search".into(),
        message: "the coarse grid produced no start".into(),
        source: None,
    })?;
    if thin.stride > 1 {
        // The polish compares costs of the full data.
        f = outer(full).eval(x[0], x[1]);
        check(&error)?;
    }

    // 3. Polish: restart with a small simplex until the cost stops improving.
    progress("polishing the optimum");
    let mut improved = false;
    for k in 0..opts.max_restarts {
        let scale = 0.02 / (1u32 << k.min(20)) as f64;
        let step = Vector2::new(scale, 0.5 * scale);
        let (xn, fnew) = nelder_mead(outer(full), x, step, opts.max_iters, 1e-15, &error)?;
        let gain = f - fnew;
        if fnew < f {
            (x, f) = (xn, fnew);
        }
        if gain <= 1e-12 * f.abs() {
            improved = true;
            break;
        }
    }
    if !improved {
        return Err(FitError::IterationLimit {
            stage: "outer polish (Nelder–Mead restarts)".into(),
            limit: opts.max_restarts as u64,
        });
    }
    let b = x[0].clamp(bounds.b.0, bounds.b.1);
    let ln_c = x[1].clamp(bounds.ln_c.0, bounds.ln_c.1);
    Ok(Found {
        b,
        c: ln_c.exp(),
        cost: f,
        evaluations: evaluations.get(),
    })
}

/// Grid on which Nelder–Mead evaluates the cost: 2⁻⁴⁰ ≈ 9.1·10⁻¹³ in B and in ln C.
///
/// argmin's Nelder–Mead stops only when the standard deviation of the simplex's costs falls
/// below its tolerance (1e-15 for the outer search). The cost is a sum with cancellation
/// (`Σy² − 2D⟨y, f⟩ + D²⟨f, f⟩`, each inner A found by Brent to its rounding limit), so two
/// points an ulp apart differ in cost by rounding noise, about 1e-14 on a record whose
/// constants trade off along a flat valley (one that stops at τ = 0.5: tests/fit.rs
/// `never_panics_on_odd_but_valid_records`). Once the simplex has collapsed to a few ulps
/// its costs are that noise, which need not fall below 1e-15, and the search ran into its
/// iteration limit — or not, depending on the last bits of the arithmetic. Evaluating at
/// the nearest grid point gives the simplex a size at which it has converged: when its
/// vertices share a grid point their costs are equal and it stops. The grid is far below
/// any precision the fit reports (its intervals are ≥ 1e-4 wide).
pub const SNAP: f64 = 1.0 / (1u64 << 40) as f64;

/// `p` on the [`SNAP`] grid.
pub fn snap(p: &Vector2<f64>) -> Vector2<f64> {
    p.map(|v| (v / SNAP).round() * SNAP)
}

/// A cost evaluated at the [`SNAP`] grid point nearest to the simplex's.
struct Snapped<P>(P);

impl<P: CostFunction<Param = Vector2<f64>, Output = f64>> CostFunction for Snapped<P> {
    type Param = Vector2<f64>;
    type Output = f64;
    fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
        self.0.cost(&snap(p))
    }
}

/// Nelder–Mead (argmin) from `x0` with the simplex `x0`, `x0 + step` along each axis, the
/// cost evaluated on the [`SNAP`] grid (the answer is a grid point); also used by
/// [`crate::profile`] for the (B, C) re-optimisation at fixed A.
pub(crate) fn nelder_mead<P>(
    problem: P,
    x0: Vector2<f64>,
    step: Vector2<f64>,
    max_iters: u64,
    sd_tolerance: f64,
    error: &RefCell<Option<FitError>>,
) -> Result<(Vector2<f64>, f64), FitError>
where
    P: CostFunction<Param = Vector2<f64>, Output = f64>,
{
    let simplex = vec![
        x0,
        x0 + Vector2::new(step[0], 0.0),
        x0 + Vector2::new(0.0, step[1]),
    ];
    // argmin's own text ("Potential bug … please file a report on argmin") is no answer for
    // a user: say what failed in our terms.
    let optimiser = |e: argmin::core::Error| {
        FitError::Optimiser {
        stage: "Nelder–Mead search over (B, C)".into(),
        message: "the simplex could not continue (its costs are not comparable: not finite, or the data do not change with B and C)".into(),
        source: Some(std::sync::Arc::from(Box::<dyn std::error::Error + Send + Sync>::from(e))),
    }
    };
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(sd_tolerance)
        .map_err(optimiser)?;
    let res = Executor::new(Snapped(problem), solver)
        .configure(|s| s.max_iters(max_iters))
        .run()
        .map_err(optimiser)?;
    check(error)?;
    let state = res.state();
    if let TerminationStatus::Terminated(TerminationReason::MaxItersReached) = state.get_termination_status()
    {
        return Err(FitError::IterationLimit {
            stage: "outer search (Nelder–Mead)".into(),
            limit: max_iters,
        });
    }
    let x = state
        .get_best_param()
        .map(snap)
        .ok_or_else(|| FitError::Optimiser {
            stage: "outer search (Nelder–Mead)".into(),
            message: "no best point".into(),
            source: None,
        })?;
    Ok((x, state.get_best_cost()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth bowl (minimum 0.015 at (3.7, 1.08), the size of the cost of the record that
    /// stops at τ = 0.5) plus deterministic noise of ±3e-14 that changes with every bit of
    /// the point and with `seed`: the rounding noise measured on that record's cost.
    struct NoisyBowl(u64);

    impl CostFunction for NoisyBowl {
        type Param = Vector2<f64>;
        type Output = f64;
        fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
            let bits = p[0].to_bits() ^ p[1].to_bits().rotate_left(29) ^ self.0;
            let noise = crate::synth::SplitMix64::new(bits).uniform() * 2.0 - 1.0;
            Ok(0.015 + 0.01 * ((p[0] - 3.7).powi(2) + 0.3 * (p[1] - 1.08).powi(2)) + 3e-14 * noise)
        }
    }

    #[test]
    fn nelder_mead_stops_on_a_cost_with_rounding_noise() {
        let (x0, step) = (Vector2::new(3.0, 0.5), Vector2::new(0.25, 0.1));
        let mut plain_failures = 0;
        for seed in 0..50 {
            // argmin's simplex alone, with the outer search's tolerance 1e-15 on the spread
            // of its costs: once collapsed, it stops only if the noise happens to agree.
            let simplex = vec![
                x0,
                x0 + Vector2::new(step[0], 0.0),
                x0 + Vector2::new(0.0, step[1]),
            ];
            let solver = NelderMead::new(simplex).with_sd_tolerance(1e-15).unwrap();
            let plain = Executor::new(NoisyBowl(seed), solver)
                .configure(|s| s.max_iters(1000))
                .run()
                .unwrap();
            if plain.state().get_termination_status()
                == &TerminationStatus::Terminated(TerminationReason::MaxItersReached)
            {
                plain_failures += 1;
            }
            // On the SNAP grid it always converges, to the minimum within what the noise
            // lets a cost resolve: 0.01·|Δx|² ≤ 6e-14, |Δx| ≤ 2.5e-6 (B), 4.5e-6 (ln C).
            let error = RefCell::new(None);
            let (x, f) = nelder_mead(NoisyBowl(seed), x0, step, 1000, 1e-15, &error)
                .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            assert!(
                (x[0] - 3.7).abs() < 5e-6 && (x[1] - 1.08).abs() < 1e-5,
                "seed {seed}: {x}"
            );
            assert!((f - 0.015).abs() <= 1e-13, "seed {seed}: {f}");
            assert_eq!(x, snap(&x), "the answer is a grid point");
        }
        // The failure the grid removes is real: 14 of these 50 noise patterns (measured).
        assert!(plain_failures > 0, "plain Nelder–Mead converged on every pattern");
    }
}
