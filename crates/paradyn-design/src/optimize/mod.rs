//! Constrained optimisation of the sequence with argmin's Nelder–Mead, multi-started.
//!
//! Variables live in a box `[lo, hi]` and are scaled to the unit cube. The cost is the
//! objective over its value at the start design plus an exact (L1) penalty
//! `100·Σ max(0, −relative slack)` and a box penalty; an infeasible design therefore costs
//! more than any feasible one near it, and the penalised minimum lies on the constraint
//! boundary itself. Starts: the scenario's own design, then Halton points (bases 2, 3, 5, …;
//! deterministic, `seed` offsets the sequence). Starts run in parallel, each with its own
//! evaluation log, so results do not depend on the thread count. The reported optimum is the
//! best *feasible* design seen; when the best penalised design is infeasible it is moved onto
//! the feasible side by bisection toward the best feasible design (the polish).
//!
//! For [`Objective::MinAltitude`] each candidate's inner search is warm-started from the
//! previous candidate of the same start ([`crate::min_altitude_warm`]: the same guarantee and,
//! where both scans see the same lowest change, the same answer as a cold search); the
//! start design, the polish and the final report search run cold.
use paradyn_sim::model::{Model, Param};
use paradyn_sim::Summary;
use rayon::prelude::*;
use serde::Serialize;

use crate::constraints::{Constraints, Evaluation};
use crate::error::{DesignError, DesignOption, Result};
use crate::search::{MinAltitudeOptions, ScanOptions};
use crate::variant::Evaluator;

mod designer;
mod start;
mod variable;

use designer::Designer;
use start::{halton, run_start, Logged, StartOutcome, PRIMES};
pub use variable::{parse_variables, Variable};

/// What the optimiser minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Objective {
    /// The minimum firing (release) height of the design (m): an inner [`crate::min_altitude`] search.
    MinAltitude,
    /// The sum of the varied canopy areas (m²).
    CanopyArea,
    /// The impact velocity of the constrained kind (m/s).
    ImpactVelocity,
    /// The largest peak opening load over the parachutes (N).
    OpeningLoad,
}

impl Objective {
    /// Every objective, in the order the docs list them.
    pub const ALL: [Objective; 4] = [
        Self::MinAltitude,
        Self::CanopyArea,
        Self::ImpactVelocity,
        Self::OpeningLoad,
    ];

    /// The objective's name in files and on the command line (`min-altitude`, ...): the one
    /// list of names.
    pub fn name(self) -> &'static str {
        match self {
            Self::MinAltitude => "min-altitude",
            Self::CanopyArea => "canopy-area",
            Self::ImpactVelocity => "impact-velocity",
            Self::OpeningLoad => "opening-load",
        }
    }

    /// The objective called `name` (one of [`Objective::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|o| o.name() == name)
    }

    /// The names for a message: `min-altitude, canopy-area, impact-velocity or opening-load`.
    pub fn expected() -> String {
        let names = Self::ALL.map(Self::name);
        format!(
            "{} or {}",
            names[..names.len() - 1].join(", "),
            names[names.len() - 1]
        )
    }

    /// The SI unit of the objective's values.
    pub fn unit(self) -> &'static str {
        match self {
            Self::MinAltitude => "m",
            Self::CanopyArea => "m2",
            Self::ImpactVelocity => "m/s",
            Self::OpeningLoad => "N",
        }
    }
}

/// Settings of [`optimize`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OptimizeOptions {
    /// Nelder–Mead starts (default 6): the start design, then Halton points.
    pub starts: usize,
    /// Iterations per start (default 150).
    pub max_iters: u64,
    /// Stop a start when the standard deviation of the simplex costs is below this (default 1e-6).
    pub sd_tolerance: f64,
    /// Initial simplex edge in the unit cube (default 0.15).
    pub simplex_size: f64,
    /// Offset into the Halton sequence (default 0).
    pub seed: u64,
    /// Keep canopy masses when their areas vary (default false: mass scales with area).
    pub fixed_canopy_mass: bool,
    /// The inner search for [`Objective::MinAltitude`] (default: 21 scan points, 2 m
    /// resolution, 1 cm tolerance, no full report).
    pub inner: MinAltitudeOptions,
    /// Final report search at the optimum for [`Objective::MinAltitude`] (default
    /// [`MinAltitudeOptions::default`]).
    pub report: MinAltitudeOptions,
}

impl OptimizeOptions {
    /// Check the counts before anything is allocated: errors name `starts`, `max_iters`, or
    /// the inner and report searches' `scan.*` fields.
    pub fn check(&self) -> Result<()> {
        if self.starts == 0 || self.starts > MAX_STARTS {
            return Err(DesignError::bad_option(
                DesignOption::Starts,
                format!("{}: expected 1 to {MAX_STARTS} starts", self.starts),
            ));
        }
        if self.max_iters == 0 || self.max_iters > MAX_ITERS {
            return Err(DesignError::bad_option(
                DesignOption::MaxIters,
                format!(
                    "{}: expected 1 to {MAX_ITERS} iterations per start",
                    self.max_iters
                ),
            ));
        }
        self.inner.scan.check()?;
        self.report.scan.check()
    }
}

impl Default for OptimizeOptions {
    fn default() -> Self {
        Self {
            starts: 6,
            max_iters: 150,
            sd_tolerance: 1e-6,
            simplex_size: 0.15,
            seed: 0,
            fixed_canopy_mass: false,
            inner: MinAltitudeOptions {
                scan: ScanOptions {
                    points: 21,
                    resolution: 2.0,
                    max_flights: 5_000,
                },
                full_report: false,
                ..MinAltitudeOptions::default()
            },
            report: MinAltitudeOptions::default(),
        }
    }
}

/// A variable's values at the start and at the optimum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VariableResult {
    /// Dotted path of the variable.
    pub path: String,
    /// SI unit of its values.
    pub unit: &'static str,
    /// Lower bound (SI).
    pub lo: f64,
    /// Upper bound (SI).
    pub hi: f64,
    /// Value at the start design (the scenario's own, SI).
    pub start: f64,
    /// Value at the optimum (SI).
    pub optimum: f64,
    /// The optimum lies within 0.1 % of the box size of a bound.
    pub at_bound: bool,
}

/// One start of the multi-start.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StartReport {
    /// Position of the start (0: the scenario's design, then Halton points).
    pub index: usize,
    /// Start design (SI).
    pub start: Vec<f64>,
    /// Best design of this start (SI) and its penalised cost.
    pub best: Vec<f64>,
    /// Penalised cost of `best`.
    pub best_cost: f64,
    /// `best` meets every constraint.
    pub best_feasible: bool,
    /// Nelder–Mead iterations of this start.
    pub iterations: u64,
    /// Objective evaluations of this start.
    pub evaluations: usize,
    /// Why this start stopped, in words (e.g. "converged: the simplex cost spread fell below
    /// 1e-06", "reached the iteration limit of 150").
    pub termination: String,
}

/// One row of the convergence trace.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TraceRow {
    /// The start's position.
    pub start: usize,
    /// Nelder–Mead iteration.
    pub iteration: u64,
    /// Best penalised cost so far in this start.
    pub best_cost: f64,
    /// The best design so far (SI, in variable order).
    pub best: Vec<f64>,
}

/// A design point evaluated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignPoint {
    /// Variable values (SI).
    pub values: Vec<f64>,
    /// The objective there (in the objective's unit).
    pub objective: f64,
    /// Every constraint holds there.
    pub feasible: bool,
    /// The constraints there.
    pub evaluation: Evaluation,
    /// The flight (at the minimum altitude for [`Objective::MinAltitude`]).
    pub summary: Option<Summary>,
}

/// Result of [`optimize`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OptimizeResult {
    /// What was minimised.
    pub objective: Objective,
    /// Its SI unit.
    pub objective_unit: &'static str,
    /// A feasible design was found.
    pub feasible: bool,
    /// Each variable at the start and at the optimum.
    pub variables: Vec<VariableResult>,
    /// The start design (the scenario's own).
    pub start: DesignPoint,
    /// The best feasible design (or, when none was found, the least-violating one).
    pub optimum: DesignPoint,
    /// Each start of the multi-start.
    pub starts: Vec<StartReport>,
    /// Nelder–Mead iterations over all starts.
    pub iterations: u64,
    /// Objective evaluations over all starts.
    pub evaluations: usize,
    /// Flights over the whole optimisation (inner searches included).
    pub flights: usize,
    /// Design evaluations whose flight failed (treated as infeasible) and the first message.
    pub failed_evaluations: usize,
    /// The first failed evaluation's message.
    pub first_failure: Option<String>,
    /// Canopy masses were kept when their areas varied.
    pub fixed_canopy_mass: bool,
    /// The convergence trace of every start.
    pub trace: Vec<TraceRow>,
}

/// Most Nelder–Mead starts of one optimisation.
pub const MAX_STARTS: usize = 1_000;
/// Most Nelder–Mead iterations per start.
pub const MAX_ITERS: u64 = 1_000_000;

/// Bisection steps of the polish.
const POLISH_STEPS: usize = 40;

fn vary_at(i: usize, path: &str) -> DesignOption {
    DesignOption::Vary {
        index: Some(i),
        path: Some(path.to_string()),
    }
}

/// The variables and the objective fit together: 1 to 12 variables, none twice, not the
/// release altitude for [`Objective::MinAltitude`], a canopy area for [`Objective::CanopyArea`].
fn check_variables(vars: &[Variable], objective: Objective) -> Result<()> {
    let all = DesignOption::Vary {
        index: None,
        path: None,
    };
    if vars.is_empty() {
        return Err(DesignError::bad_option(
            all,
            "the optimiser needs at least one variable",
        ));
    }
    if vars.len() > PRIMES.len() {
        return Err(DesignError::bad_option(
            all,
            format!("at most {} variables (Halton starts)", PRIMES.len()),
        ));
    }
    for (i, v) in vars.iter().enumerate() {
        if vars[..i].iter().any(|w| w.param == v.param) {
            return Err(DesignError::bad_option(vary_at(i, &v.path), "varied twice"));
        }
        if objective == Objective::MinAltitude && v.param == Param::RELEASE_ALTITUDE {
            return Err(DesignError::bad_option(
                vary_at(i, &v.path),
                "the release altitude is what the min-altitude objective searches; it cannot also vary",
            ));
        }
    }
    if objective == Objective::CanopyArea && !vars.iter().any(|v| v.param.is_canopy_area()) {
        return Err(DesignError::bad_option(
            DesignOption::Minimize,
            "canopy-area needs at least one variable parachutes.NAME.area",
        ));
    }
    Ok(())
}

/// The start points in the unit cube: `u_start`, then Halton points offset by `seed`.
fn start_points(u_start: &[f64], options: &OptimizeOptions) -> Vec<Vec<f64>> {
    (0..options.starts)
        .map(|k| {
            if k == 0 {
                u_start.to_vec()
            } else {
                (0..u_start.len())
                    .map(|j| halton((k as u64).wrapping_add(options.seed), PRIMES[j]))
                    .collect()
            }
        })
        .collect()
}

/// The starts merged: counts, the first failure, the trace, the per-start reports, and the
/// best penalised and best feasible evaluations.
#[derive(Default)]
struct Merged {
    flights: usize,
    failures: usize,
    first_failure: Option<String>,
    trace: Vec<TraceRow>,
    reports: Vec<StartReport>,
    best_pen: Option<Logged>,
    best_feas: Option<Logged>,
    evaluations: usize,
    iterations: u64,
}

fn merge(outcomes: Vec<StartOutcome>) -> Merged {
    let mut g = Merged::default();
    for mut o in outcomes {
        g.flights += o.log.flights;
        g.failures += o.log.failures;
        if g.first_failure.is_none() {
            g.first_failure = o.log.first_failure.take();
        }
        g.evaluations += o.log.evals.len();
        g.iterations += o.report.iterations;
        for e in &o.log.evals {
            if g.best_pen.as_ref().is_none_or(|b| e.cost < b.cost) {
                g.best_pen = Some(e.clone());
            }
            if e.feasible && g.best_feas.as_ref().is_none_or(|b| e.objective < b.objective) {
                g.best_feas = Some(e.clone());
            }
        }
        g.trace.append(&mut o.trace);
        g.reports.push(o.report);
    }
    g
}

/// The polish: bisect from the best feasible design `feasible` toward the best penalised
/// (infeasible) one, keeping the best feasible point met. Counts its evaluations and flights.
fn polish(
    d: &Designer<'_>,
    feasible: &Logged,
    infeasible: &Logged,
    inner: &MinAltitudeOptions,
    g: &mut Merged,
) -> Vec<f64> {
    let (mut a, mut b) = (feasible.u.clone(), infeasible.u.clone());
    let mut best = feasible.clone();
    for _ in 0..POLISH_STEPS {
        let mid: Vec<f64> = a.iter().zip(&b).map(|(x, y)| 0.5 * (x + y)).collect();
        if a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-9) {
            break;
        }
        let pt = d.point(&d.x_of(&mid), inner, None);
        g.evaluations += 1;
        match pt {
            Ok(pt) => {
                g.flights += pt.flights;
                if pt.eval.feasible {
                    if pt.objective < best.objective {
                        best = Logged {
                            u: mid.clone(),
                            objective: pt.objective,
                            feasible: true,
                            cost: f64::NAN,
                        };
                    }
                    a = mid;
                } else {
                    b = mid;
                }
            }
            Err(_) => {
                g.flights += 1;
                b = mid;
            }
        }
    }
    best.u
}

/// The design reported: the best penalised design when feasible, else the polish toward it
/// from the best feasible one, else the least-violating one (clamped to the cube).
fn chosen(d: &Designer<'_>, u_start: &[f64], inner: &MinAltitudeOptions, g: &mut Merged) -> Vec<f64> {
    let (pen, feas) = (g.best_pen.clone(), g.best_feas.clone());
    let mut u = match (&pen, &feas) {
        (Some(p), _) if p.feasible => p.u.clone(),
        (Some(p), Some(f)) => polish(d, f, p, inner, g),
        (Some(p), None) => p.u.clone(),
        (None, _) => u_start.to_vec(),
    };
    for ui in u.iter_mut() {
        *ui = ui.clamp(0.0, 1.0);
    }
    u
}

/// The variables at the start and at the optimum.
fn variable_results(vars: &[Variable], x_start: &[f64], x_opt: &[f64]) -> Vec<VariableResult> {
    vars.iter()
        .zip(x_start)
        .zip(x_opt)
        .map(|((v, &s), &o)| VariableResult {
            path: v.path.clone(),
            unit: v.unit,
            lo: v.lo,
            hi: v.hi,
            start: s,
            optimum: o,
            at_bound: (o - v.lo).min(v.hi - o) <= 1e-3 * (v.hi - v.lo),
        })
        .collect()
}

/// Minimise `objective` over `vars` subject to `constraints` (see the module doc).
/// With no feasible design found the result has `feasible: false` (not an error).
pub fn optimize(
    model: &Model,
    constraints: &Constraints,
    vars: &[Variable],
    objective: Objective,
    options: &OptimizeOptions,
) -> Result<OptimizeResult> {
    let ev = Evaluator::new(model, constraints)?;
    check_variables(vars, objective)?;
    options.check()?;
    let d = Designer::new(ev, vars, objective, options.fixed_canopy_mass)?;
    let x_start: Vec<f64> = vars
        .iter()
        .map(|v| d.ev.value(&v.path, v.param))
        .collect::<Result<_>>()?;
    let u_start: Vec<f64> = vars
        .iter()
        .zip(&x_start)
        .map(|(v, &x)| ((x - v.lo) / (v.hi - v.lo)).clamp(0.0, 1.0))
        .collect();
    let start_point = d.point(&d.x_of(&u_start), &options.inner, None)?;
    let scale = if start_point.objective.is_finite() && start_point.objective > 0.0 {
        start_point.objective
    } else {
        1.0
    };
    let outcomes: Vec<Result<StartOutcome>> = start_points(&u_start, options)
        .par_iter()
        .enumerate()
        .map(|(k, u0)| run_start(&d, k, u0, scale, options))
        .collect();
    let mut g = merge(outcomes.into_iter().collect::<Result<_>>()?);
    g.flights += start_point.flights;
    let x_opt = d.x_of(&chosen(&d, &u_start, &options.inner, &mut g));
    let report = if objective == Objective::MinAltitude {
        &options.report
    } else {
        &options.inner
    };
    let opt = d.point(&x_opt, report, None)?;
    g.flights += opt.flights;
    let mut opt_eval = opt.eval.clone();
    for v in opt_eval.values.iter_mut() {
        v.active = v.satisfied && v.relative_slack < 1e-3;
    }
    Ok(OptimizeResult {
        objective,
        objective_unit: objective.unit(),
        feasible: opt.eval.feasible,
        variables: variable_results(vars, &x_start, &x_opt),
        start: DesignPoint {
            values: x_start,
            objective: start_point.objective,
            feasible: start_point.eval.feasible,
            evaluation: start_point.eval,
            summary: start_point.summary,
        },
        optimum: DesignPoint {
            values: x_opt,
            objective: opt.objective,
            feasible: opt.eval.feasible,
            evaluation: opt_eval,
            summary: opt.summary,
        },
        starts: g.reports,
        iterations: g.iterations,
        evaluations: g.evaluations,
        flights: g.flights,
        failed_evaluations: g.failures,
        first_failure: g.first_failure,
        fixed_canopy_mass: options.fixed_canopy_mass,
        trace: g.trace,
    })
}
