//! One Nelder–Mead start of the multi-start: the penalised cost argmin minimises, the log of
//! every evaluation (for the best feasible design and the counts), the convergence trace (an
//! argmin observer), and why the start stopped, in words.
use std::sync::{Arc, Mutex};

use argmin::core::observers::{Observe, ObserverMode};
use argmin::core::{
    CostFunction, Error as ArgminError, Executor, IterState, State, TerminationReason, TerminationStatus, KV,
};
use argmin::solver::neldermead::NelderMead;

use super::designer::Designer;
use super::{OptimizeOptions, StartReport, TraceRow};
use crate::error::{DesignError, Result};
use crate::search::{MinAltitudeOptions, WarmStart};

/// Penalty weight on the relative constraint violation.
const MU: f64 = 100.0;
/// Penalty weight on the distance outside the unit box.
const BOX: f64 = 1000.0;
/// Cost of a design whose flight failed.
const FAILED: f64 = 1.0e6;

/// One evaluation logged by a start.
#[derive(Debug, Clone)]
pub(super) struct Logged {
    pub u: Vec<f64>,
    pub objective: f64,
    pub feasible: bool,
    pub cost: f64,
}

/// Every evaluation of one start, with its flights and failures.
#[derive(Default)]
pub(super) struct Log {
    pub evals: Vec<Logged>,
    pub flights: usize,
    pub failures: usize,
    pub first_failure: Option<String>,
}

struct StartProblem<'a> {
    d: &'a Designer<'a>,
    inner: &'a MinAltitudeOptions,
    scale: f64,
    log: Mutex<Log>,
    /// The inner search of the previous candidate (argmin calls `cost` in sequence).
    warm: Mutex<WarmStart>,
}

impl CostFunction for StartProblem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    /// Never fails: argmin's Nelder–Mead unwraps the costs of its initial simplex, so a failed
    /// flight is logged and costs [`FAILED`].
    fn cost(&self, u: &Self::Param) -> std::result::Result<f64, ArgminError> {
        let outside: f64 = u.iter().map(|&ui| (ui - ui.clamp(0.0, 1.0)).abs()).sum();
        let x = self.d.x_of(u);
        let res = {
            let mut warm = self.warm.lock().unwrap_or_else(|p| p.into_inner());
            self.d.point(&x, self.inner, Some(&mut warm))
        };
        let mut log = self.log.lock().unwrap_or_else(|p| p.into_inner());
        let (cost, objective, feasible) = match res {
            Ok(p) => {
                log.flights += p.flights;
                let c = p.objective / self.scale + MU * p.eval.violation() + BOX * outside;
                (c, p.objective, p.eval.feasible)
            }
            Err(e) => {
                log.flights += 1;
                log.failures += 1;
                if log.first_failure.is_none() {
                    log.first_failure = Some(e.to_string());
                }
                (FAILED + BOX * outside, f64::NAN, false)
            }
        };
        log.evals.push(Logged {
            u: u.clone(),
            objective,
            feasible,
            cost,
        });
        Ok(cost)
    }
}

/// Collects the convergence trace of one start.
struct Tracer {
    start: usize,
    bounds: Vec<(f64, f64)>,
    rows: Arc<Mutex<Vec<TraceRow>>>,
}

impl Observe<IterState<Vec<f64>, (), (), (), (), f64>> for Tracer {
    fn observe_iter(
        &mut self,
        state: &IterState<Vec<f64>, (), (), (), (), f64>,
        _kv: &KV,
    ) -> std::result::Result<(), ArgminError> {
        let best = state
            .get_best_param()
            .map(|u| {
                self.bounds
                    .iter()
                    .zip(u)
                    .map(|(&(lo, hi), &ui)| lo + ui.clamp(0.0, 1.0) * (hi - lo))
                    .collect()
            })
            .unwrap_or_default();
        let mut rows = self.rows.lock().unwrap_or_else(|p| p.into_inner());
        rows.push(TraceRow {
            start: self.start,
            iteration: state.get_iter(),
            best_cost: state.get_best_cost(),
            best,
        });
        Ok(())
    }
}

/// The bases of the Halton sequence, one per variable (so at most this many variables).
pub(super) const PRIMES: [u64; 12] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];

/// Element `index` of the Halton sequence in `base`.
pub(super) fn halton(mut index: u64, base: u64) -> f64 {
    let mut f = 1.0;
    let mut r = 0.0;
    while index > 0 {
        f /= base as f64;
        r += f * (index % base) as f64;
        index /= base;
    }
    r
}

/// What one start produced.
pub(super) struct StartOutcome {
    pub report: StartReport,
    pub log: Log,
    pub trace: Vec<TraceRow>,
}

/// The initial simplex around `u0`: `u0` and one vertex per axis, `h` away (inward at the
/// upper face of the cube).
fn simplex(u0: &[f64], h: f64) -> Vec<Vec<f64>> {
    let mut simplex = vec![u0.to_vec()];
    for j in 0..u0.len() {
        let mut v = u0.to_vec();
        v[j] = if v[j] + h <= 1.0 { v[j] + h } else { v[j] - h };
        simplex.push(v);
    }
    simplex
}

/// Run start `k` from unit-cube point `u0`; `scale` divides the objective.
pub(super) fn run_start(
    d: &Designer<'_>,
    k: usize,
    u0: &[f64],
    scale: f64,
    options: &OptimizeOptions,
) -> Result<StartOutcome> {
    let solver = NelderMead::new(simplex(u0, options.simplex_size))
        .with_sd_tolerance(options.sd_tolerance)
        .map_err(DesignError::optimizer)?;
    let problem = StartProblem {
        d,
        inner: &options.inner,
        scale,
        log: Mutex::new(Log::default()),
        warm: Mutex::new(WarmStart::new()),
    };
    let rows = Arc::new(Mutex::new(Vec::new()));
    let tracer = Tracer {
        start: k,
        bounds: d.vars.iter().map(|v| (v.lo, v.hi)).collect(),
        rows: Arc::clone(&rows),
    };
    let res = Executor::new(problem, solver)
        .configure(|s| s.max_iters(options.max_iters))
        .add_observer(tracer, ObserverMode::Always)
        .run()
        .map_err(DesignError::optimizer)?;
    let state = res.state();
    let best_u = state.get_best_param().cloned().unwrap_or_else(|| u0.to_vec());
    let iterations = state.get_iter();
    let best_cost = state.get_best_cost();
    let termination = termination_words(
        state.get_termination_status(),
        options.sd_tolerance,
        options.max_iters,
    );
    let log = res
        .problem
        .problem
        .map(|p| p.log.into_inner().unwrap_or_else(|p| p.into_inner()))
        .unwrap_or_default();
    let best_feasible = log
        .evals
        .iter()
        .filter(|e| e.cost == best_cost)
        .any(|e| e.feasible);
    let trace = std::mem::take(&mut *rows.lock().unwrap_or_else(|p| p.into_inner()));
    Ok(StartOutcome {
        report: StartReport {
            index: k,
            start: d.x_of(u0),
            best: d.x_of(&best_u),
            best_cost,
            best_feasible,
            iterations,
            evaluations: log.evals.len(),
            termination,
        },
        log,
        trace,
    })
}

/// Why a Nelder–Mead start stopped, in words (never Rust debug text).
fn termination_words(status: &TerminationStatus, sd_tolerance: f64, max_iters: u64) -> String {
    match status {
        TerminationStatus::NotTerminated => "stopped without a reason from the solver".into(),
        TerminationStatus::Terminated(r) => match r {
            TerminationReason::SolverConverged => {
                format!("converged: the simplex cost spread fell below {sd_tolerance:e}")
            }
            TerminationReason::MaxItersReached => {
                format!("reached the iteration limit of {max_iters} before converging")
            }
            TerminationReason::TargetCostReached => "reached the target cost".into(),
            TerminationReason::Interrupt => "interrupted".into(),
            TerminationReason::Timeout => "ran out of time".into(),
            TerminationReason::SolverExit(why) => format!("the solver stopped: {why}"),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halton_first_points() {
        assert_eq!(halton(1, 2), 0.5);
        assert_eq!(halton(2, 2), 0.25);
        assert!((halton(1, 3) - 1.0 / 3.0).abs() < 1e-15);
    }
}
