//! Design under uncertainty (issue 13): the design whose distribution-free upper confidence
//! bound `H_(r)` on the `q`-quantile of the per-sample minimum firing heights (the Monte Carlo
//! `min_height` study's bound, [`crate::stats::quantile_upper_bound`]) is lowest; or, at the
//! scenario's release height, the bound on the `q`-quantile of the largest peak opening load
//! or of the impact velocity, a sample breaking a limit counting as `+∞`.
//!
//! **Common random numbers.** Sample `i` of every candidate draws from the Monte Carlo's
//! generator of `(seed, i)` ([`super::monte_carlo::sample_model`]), about the candidate's own
//! values of the dispersed parameters: two candidates see the same gusts, masses and timer
//! errors, so the difference of their bounds is the design's, not sampling noise, and the
//! objective is a continuous function of the variables (an order statistic of continuous
//! per-sample heights) that Nelder–Mead can follow.
//!
//! **Method.** (1) Multi-start Nelder–Mead (argmin) on `search_samples` samples (default 200)
//! from the scenario's design and low-discrepancy points; (2) from the best of those, a
//! second Nelder–Mead with a smaller simplex on `samples` samples (default 1000); (3) a
//! verification Monte Carlo of the optimum, and of the starting design, on `samples` fresh
//! samples (seed [`verification_seed`], never the search's), whose numbers are the ones
//! reported — the search's sample set is biased in the optimum's favour. With fewer samples
//! than the bound needs at that confidence (200 samples for `q = 0.99`), the search stage
//! uses the sample maximum.
//!
//! Each per-sample height starts from that sample's height under the previous candidate of
//! the same start ([`sample::min_height`]); every start runs its candidates in order and the
//! samples of a candidate in parallel, so results do not depend on the number of threads.
pub mod nm;
pub mod sample;
pub mod study;

use std::sync::Mutex;

use paradyn_design::{min_altitude, Constraints, MinAltitudeOptions, Variable, VariableResult};
use paradyn_sim::model::Param;
use paradyn_sim::Model;
use rayon::prelude::*;
use serde::Serialize;

use super::monte_carlo::{sample_model, splitmix64};
use crate::error::{Error, Result};
use crate::spec::{Dispersion, MonteCarloSpec};
use crate::stats;
use sample::{Budget, Flyer, NoHeight, Prior};

/// What is minimised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RobustObjective {
    /// The bound on the `q`-quantile of the per-sample minimum firing heights (m).
    MinAltitude,
    /// The bound on the `q`-quantile of the largest peak opening load at the scenario's height (N).
    OpeningLoad,
    /// The bound on the `q`-quantile of the impact velocity at the scenario's height (m/s).
    ImpactVelocity,
}

impl RobustObjective {
    pub fn unit(self) -> &'static str {
        match self {
            Self::MinAltitude => "m",
            Self::OpeningLoad => "N",
            Self::ImpactVelocity => "m/s",
        }
    }
}

/// Settings of [`optimize`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobustOptions {
    pub objective: RobustObjective,
    /// `q` (0.99).
    pub probability: f64,
    /// One-sided confidence of the bound, and of the verification's Wilson interval (0.95).
    pub confidence: f64,
    /// Samples of the refinement and of the verification (default 1000).
    pub samples: usize,
    /// Samples of the first, locating stage (default 200).
    pub search_samples: usize,
    /// Seed of the search's samples (the verification's is [`verification_seed`]).
    pub seed: u64,
    /// Release heights searched per sample (m).
    pub range: (f64, f64),
    /// Tolerance of every per-sample height (m; the designer's 1 cm by default).
    pub tolerance: f64,
    /// Nelder–Mead starts of the locating stage (default 4).
    pub starts: usize,
    /// Iterations per start of the locating stage (default 60).
    pub max_iters: u64,
    /// Iterations of the refinement (default 30).
    pub refine_iters: u64,
    /// Flights of the whole run, every stage included (default 5 000 000).
    pub max_flights: u64,
    /// Keep canopy masses when their areas vary (default false: the mass scales with the area).
    pub fixed_canopy_mass: bool,
}

impl Default for RobustOptions {
    fn default() -> Self {
        Self {
            objective: RobustObjective::MinAltitude,
            probability: 0.99,
            confidence: 0.95,
            samples: 1000,
            search_samples: 200,
            seed: 1,
            range: (10.0, 5000.0),
            tolerance: 0.01,
            starts: 4,
            max_iters: 60,
            refine_iters: 30,
            max_flights: 5_000_000,
            fixed_canopy_mass: false,
        }
    }
}

/// Largest sample count of a stage.
pub const MAX_ROBUST_SAMPLES: usize = 1_000_000;

impl RobustOptions {
    /// Check the options before anything is flown; errors name the field.
    pub fn check(&self) -> Result<()> {
        for (field, x) in [("probability", self.probability), ("confidence", self.confidence)] {
            if !(x > 0.0 && x < 1.0) {
                return Err(Error::invalid(
                    field,
                    format!("must be strictly between 0 and 1, found {x}"),
                ));
            }
        }
        for (field, n) in [("samples", self.samples), ("search_samples", self.search_samples)] {
            if !(1..=MAX_ROBUST_SAMPLES).contains(&n) {
                return Err(Error::invalid(
                    field,
                    format!("must be 1..={MAX_ROBUST_SAMPLES}, found {n}"),
                ));
            }
        }
        if stats::quantile_upper_rank(self.samples, self.probability, self.confidence).is_none() {
            return Err(Error::invalid(
                "samples",
                format!(
                    "{} samples cannot bound the {}-quantile at {} confidence (too few)",
                    self.samples, self.probability, self.confidence
                ),
            ));
        }
        if !(1..=nm::MAX_STARTS).contains(&self.starts) {
            return Err(Error::invalid(
                "starts",
                format!("must be 1..={}, found {}", nm::MAX_STARTS, self.starts),
            ));
        }
        for (field, n) in [("max_iters", self.max_iters), ("refine_iters", self.refine_iters)] {
            if !(1..=nm::MAX_ITERS).contains(&n) {
                return Err(Error::invalid(
                    field,
                    format!("must be 1..={}, found {n}", nm::MAX_ITERS),
                ));
            }
        }
        if !(1..=MAX_FLIGHTS).contains(&self.max_flights) {
            return Err(Error::invalid(
                "max_flights",
                format!("must be 1..={MAX_FLIGHTS}, found {}", self.max_flights),
            ));
        }
        let (lo, hi) = self.range;
        if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi) {
            return Err(Error::invalid(
                "range",
                format!("need 0 < low < high, found {lo}..{hi}"),
            ));
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(Error::invalid("tolerance", "must be positive"));
        }
        Ok(())
    }
}

/// Most flights of one run.
pub const MAX_FLIGHTS: u64 = 1_000_000_000;

/// The verification's seed: never the search's.
pub fn verification_seed(seed: u64) -> u64 {
    let s = splitmix64(seed ^ 0x7665_7269_6679); // "verify"
    if s == seed {
        s.wrapping_add(1)
    } else {
        s
    }
}

/// What a run reports as it goes.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    pub stage: &'static str,
    pub flights: u64,
    pub max_flights: u64,
    /// The lowest bound seen so far in this stage.
    pub best: Option<f64>,
}

/// One candidate on one sample set.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluated {
    /// Variable values (SI).
    pub values: Vec<f64>,
    /// Per sample: the minimum height (or the quantity), `+∞` where none / a limit is broken.
    #[serde(skip)]
    pub per_sample: Vec<f64>,
    /// Per sample: what its search leaves for the next candidate (min-altitude only).
    #[serde(skip)]
    pub priors: Vec<Prior>,
    /// The bound `H_(r)` (`+∞`, written `null`: more samples without a height than the rank allows).
    #[serde(serialize_with = "finite_or_null")]
    pub bound: f64,
    /// Its rank `r` (the sample count when the set is too small for the bound).
    pub rank: usize,
    /// The bound exists at this sample count (else `bound` is the sample maximum).
    pub exact: bool,
    /// Empirical `q`-quantile (type 7; `null` when infinite).
    #[serde(serialize_with = "finite_or_null")]
    pub estimate: f64,
    pub samples_without: usize,
    pub flights: u64,
}

/// A stage of the search.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StageReport {
    pub samples: usize,
    pub seed: u64,
    pub candidates: usize,
    pub flights: u64,
    /// Flights per sample and candidate.
    pub mean_flights_per_sample: f64,
    pub best: Evaluated,
    /// Per start: its best bound and iterations.
    pub starts: Vec<StartSummary>,
}

/// One Nelder–Mead start of a stage.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StartSummary {
    #[serde(serialize_with = "finite_or_null")]
    pub bound: f64,
    pub iterations: u64,
    pub candidates: usize,
}

/// An infinite bound is written `null` (no height), never as a number.
fn finite_or_null<S: serde::Serializer>(x: &f64, s: S) -> std::result::Result<S::Ok, S::Error> {
    x.is_finite().then_some(*x).serialize(s)
}

/// The verification Monte Carlo.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verification {
    pub seed: u64,
    pub samples: usize,
    pub optimum: Evaluated,
    pub start: Evaluated,
    /// The release height the fresh samples were flown at (the bound; for a fixed-height
    /// objective the scenario's height).
    pub release_height: Option<f64>,
    /// Fresh samples breaking a limit there, their fraction and its Wilson interval.
    pub broken: Option<usize>,
    pub broken_fraction: Option<f64>,
    pub wilson: Option<(f64, f64)>,
    /// The optimum's nominal (undispersed) minimum firing height.
    pub nominal_min_height: Option<f64>,
    /// The nominal design meets the limits already at the bottom of the searched range, so
    /// `nominal_min_height` is that bottom and its true value at or below it.
    pub nominal_min_height_at_range_bottom: bool,
    pub flights: u64,
}

/// Result of [`optimize`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobustResult {
    pub objective: RobustObjective,
    pub unit: &'static str,
    pub probability: f64,
    pub confidence: f64,
    pub variables: Vec<VariableResult>,
    pub search: StageReport,
    pub refine: StageReport,
    pub verification: Verification,
    pub flights: u64,
    pub options: RobustOptions,
}

/// Penalty weight on the distance outside the unit box.
const BOX: f64 = 1000.0;
/// Scaled cost of a candidate whose bound is `+∞` (plus the fraction of samples without).
const NO_BOUND: f64 = 10.0;

/// The problem: base model, limits, variables, dispersions.
pub struct Problem<'a> {
    pub model: &'a Model,
    pub limits: &'a Constraints,
    pub variables: &'a [Variable],
    pub dispersions: &'a [Dispersion],
    pub options: &'a RobustOptions,
}

struct Evaluator<'a> {
    p: &'a Problem<'a>,
    budget: Budget,
    /// (area parameter, mass parameter, area, mass) at the start, for the mass scaling.
    chutes0: Vec<(Param, Param, f64, f64)>,
    progress: &'a (dyn Fn(&Progress) + Sync),
    best: Mutex<Option<f64>>,
    stage: Mutex<&'static str>,
}

/// A set of samples: sample `i` from the generator of `(seed, i)`.
#[derive(Debug, Clone, Copy)]
struct SampleSet {
    seed: u64,
    n: usize,
}

impl Evaluator<'_> {
    fn budget_error(&self) -> Error {
        let best = *self.best.lock().unwrap_or_else(|p| p.into_inner());
        Error::failed(
            "robust optimisation",
            format!(
                "the flight budget (max_flights = {}) ran out in the {} stage after {} flights{}",
                self.budget.max(),
                self.stage.lock().unwrap_or_else(|p| p.into_inner()),
                self.budget.used().min(self.budget.max()),
                match best {
                    Some(b) => format!("; lowest bound so far {b:.3} {}", self.p.options.objective.unit()),
                    None => String::new(),
                }
            ),
        )
    }

    fn model_of(&self, x: &[f64]) -> std::result::Result<Model, String> {
        let mut m = self.p.model.clone();
        for (v, &xi) in self.p.variables.iter().zip(x) {
            m.set(v.param, xi)
                .map_err(|e| format!("{} = {xi}: {e}", v.path))?;
        }
        for &(area, mass_p, a0, m0) in &self.chutes0 {
            let mass = m0 * m.get(area).map_err(|e| e.to_string())? / a0;
            m.set(mass_p, mass)
                .map_err(|e| format!("canopy mass {mass} kg (scaled with the area): {e}"))?;
        }
        Ok(m)
    }

    /// The Monte Carlo of `set` about candidate model `m`: the dispersions about the
    /// candidate's own values (a varied parameter that is also dispersed moves its nominal).
    fn spec_for(&self, m: &Model, set: SampleSet) -> std::result::Result<MonteCarloSpec, String> {
        let dispersions = self
            .p
            .dispersions
            .iter()
            .map(|d| {
                m.get(d.param)
                    .map(|nominal| Dispersion { nominal, ..d.clone() })
                    .map_err(|e| format!("{}: {e}", d.path))
            })
            .collect::<std::result::Result<_, _>>()?;
        Ok(MonteCarloSpec {
            samples: set.n,
            seed: set.seed,
            dispersions,
            min_height: None,
            confidence: self.p.options.confidence,
        })
    }

    /// One sample's value under candidate model `m` (see [`Evaluated::per_sample`]), what
    /// it leaves for the next candidate, its flights, and whether the budget ran out.
    fn sample_value(
        &self,
        m: &Model,
        spec: &MonteCarloSpec,
        i: u64,
        prior: &Prior,
        nominal: f64,
    ) -> (f64, Prior, u64, bool) {
        let Ok(mi) = sample_model(m, spec, i).1 else {
            return (f64::INFINITY, Prior::NONE, 0, false);
        };
        let mut f = Flyer {
            model: &mi,
            limits: self.p.limits,
            budget: &self.budget,
            flights: 0,
        };
        let o = self.p.options;
        let r = match o.objective {
            RobustObjective::MinAltitude => sample::min_height(&mut f, o.range, o.tolerance, prior, nominal),
            obj => f.fly(None).and_then(|(mm, s)| {
                let e = paradyn_design::evaluate(&mm, &s, self.p.limits);
                if !e.feasible {
                    return Err(NoHeight::None("breaks a limit".into()));
                }
                let v = match obj {
                    RobustObjective::ImpactVelocity => self.p.limits.impact_velocity.of(&s),
                    _ => s
                        .parachutes
                        .iter()
                        .filter_map(|p| p.peak_load)
                        .fold(0.0, f64::max),
                };
                Ok((v, Prior::UNKNOWN))
            }),
        };
        match r {
            Ok((v, next)) => (v, next, f.flights, false),
            Err(NoHeight::None(_)) => (f64::INFINITY, Prior::NONE, f.flights, false),
            Err(NoHeight::Budget) => (f64::INFINITY, Prior::NONE, f.flights, true),
        }
    }

    /// Candidate `x` on `set`, each sample starting from `priors[i]` (or `nominal`).
    fn evaluate(
        &self,
        x: &[f64],
        set: SampleSet,
        priors: Option<&[Prior]>,
        nominal: f64,
    ) -> Result<Evaluated> {
        let n = set.n;
        let model_and_spec = self.model_of(x).and_then(|m| {
            let spec = self.spec_for(&m, set)?;
            Ok((m, spec))
        });
        let (per_sample, priors, flights) = match model_and_spec {
            Err(_) => (vec![f64::INFINITY; n], vec![Prior::NONE; n], 0),
            Ok((m, spec)) => {
                let r: Vec<(f64, Prior, u64, bool)> = (0..n)
                    .into_par_iter()
                    .map(|i| {
                        let prior = priors.map_or(&Prior::UNKNOWN, |p| &p[i]);
                        self.sample_value(&m, &spec, i as u64, prior, nominal)
                    })
                    .collect();
                if r.iter().any(|v| v.3) {
                    return Err(self.budget_error());
                }
                (
                    r.iter().map(|v| v.0).collect(),
                    r.iter().map(|v| v.1).collect(),
                    r.iter().map(|v| v.2).sum(),
                )
            }
        };
        let o = self.p.options;
        let (bound, rank, exact) = stats::quantile_upper_bound(&per_sample, o.probability, o.confidence);
        let e = Evaluated {
            values: x.to_vec(),
            estimate: stats::quantile_of(&per_sample, o.probability),
            samples_without: per_sample.iter().filter(|h| !h.is_finite()).count(),
            per_sample,
            priors,
            bound,
            rank,
            exact,
            flights,
        };
        self.report(e.bound);
        Ok(e)
    }

    fn report(&self, bound: f64) {
        let best = {
            let mut b = self.best.lock().unwrap_or_else(|p| p.into_inner());
            if bound.is_finite() && b.is_none_or(|x| bound < x) {
                *b = Some(bound);
            }
            *b
        };
        (self.progress)(&Progress {
            stage: *self.stage.lock().unwrap_or_else(|p| p.into_inner()),
            flights: self.budget.used().min(self.budget.max()),
            max_flights: self.budget.max(),
            best,
        });
    }

    fn set_stage(&self, s: &'static str) {
        *self.stage.lock().unwrap_or_else(|p| p.into_inner()) = s;
        *self.best.lock().unwrap_or_else(|p| p.into_inner()) = None;
    }

    /// The design's nominal (undispersed) minimum firing height, flights charged, and whether
    /// it is the bottom of the searched range (feasible there: the true minimum is at or below).
    fn nominal_min_height(&self, x: &[f64]) -> Result<(Option<f64>, bool)> {
        let Ok(m) = self.model_of(x) else {
            return Ok((None, false));
        };
        let o = MinAltitudeOptions {
            range: self.p.options.range,
            tolerance: self.p.options.tolerance,
            full_report: false,
            ..MinAltitudeOptions::default()
        };
        let r =
            min_altitude(&m, self.p.limits, &o).map_err(|e| Error::failed("nominal minimum height", e))?;
        if !self.budget.charge(r.search.flights as u64) {
            return Err(self.budget_error());
        }
        Ok((
            r.min_altitude,
            r.min_altitude.is_some() && r.search.limited_by_range,
        ))
    }
}

/// Scaled cost of a candidate for Nelder–Mead.
fn cost_of(e: &Evaluated, scale: f64) -> f64 {
    if e.bound.is_finite() {
        e.bound / scale
    } else {
        NO_BOUND + e.samples_without as f64 / e.per_sample.len().max(1) as f64
    }
}

/// One Nelder–Mead start on `set`: its best candidate, candidates and iterations.
struct StartRun {
    best: Evaluated,
    candidates: usize,
    iterations: u64,
}

#[allow(clippy::too_many_arguments)]
fn run_start(
    ev: &Evaluator<'_>,
    set: SampleSet,
    u0: &[f64],
    size: f64,
    iters: u64,
    first: &Evaluated,
    scale: f64,
    nominal: f64,
) -> Result<StartRun> {
    let x_of = |u: &[f64]| -> Vec<f64> {
        ev.p.variables
            .iter()
            .zip(u)
            .map(|(v, &ui)| v.lo + ui.clamp(0.0, 1.0) * (v.hi - v.lo))
            .collect()
    };
    // (priors, best so far, candidates)
    let state = Mutex::new((first.priors.clone(), first.clone(), 0usize));
    let f = |u: &[f64]| -> f64 {
        if ev.budget.exhausted() {
            return 0.0;
        }
        let outside: f64 = u.iter().map(|&ui| (ui - ui.clamp(0.0, 1.0)).abs()).sum();
        let x = x_of(u);
        let priors = state.lock().unwrap_or_else(|p| p.into_inner()).0.clone();
        let Ok(e) = ev.evaluate(&x, set, Some(&priors), nominal) else {
            return 0.0;
        };
        let c = cost_of(&e, scale) + BOX * outside;
        let mut s = state.lock().unwrap_or_else(|p| p.into_inner());
        s.0.clone_from(&e.priors);
        s.2 += 1;
        if outside == 0.0 && cost_of(&e, scale) < cost_of(&s.1, scale) {
            s.1 = e;
        }
        c
    };
    let end = nm::minimize(&f, u0, size, iters, SD_TOLERANCE)?;
    if ev.budget.exhausted() {
        return Err(ev.budget_error());
    }
    let (_, best, candidates) = state.into_inner().unwrap_or_else(|p| p.into_inner());
    Ok(StartRun {
        best,
        candidates,
        iterations: end.iterations,
    })
}

/// Nelder–Mead stops a start when the spread of its simplex costs is below this.
const SD_TOLERANCE: f64 = 1e-5;
/// Initial simplex edge of the locating stage and of the refinement (unit cube).
const SIMPLEX: f64 = 0.15;
const REFINE_SIMPLEX: f64 = 0.04;

/// Minimise the bound (see the module doc). `progress` is called after every candidate.
pub fn optimize(p: &Problem<'_>, progress: &(dyn Fn(&Progress) + Sync)) -> Result<RobustResult> {
    let o = p.options;
    o.check()?;
    check_variables(p)?;
    p.limits
        .check(p.model)
        .map_err(|e| Error::invalid("limits", e.to_string()))?;
    let chutes0 = if o.fixed_canopy_mass {
        Vec::new()
    } else {
        p.variables
            .iter()
            .filter_map(|v| {
                let mass = p.model.canopy_mass_param(v.param)?;
                if p.variables.iter().any(|w| w.param == mass) {
                    return None;
                }
                Some((v.param, mass, p.model.get(v.param).ok()?, p.model.get(mass).ok()?))
            })
            .collect()
    };
    let ev = Evaluator {
        p,
        budget: Budget::new(o.max_flights),
        chutes0,
        progress,
        best: Mutex::new(None),
        stage: Mutex::new("start"),
    };
    let x0: Vec<f64> = p
        .variables
        .iter()
        .map(|v| p.model.get(v.param).map(|x| x.clamp(v.lo, v.hi)))
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| Error::invalid("vary", e.to_string()))?;
    let u0: Vec<f64> = p
        .variables
        .iter()
        .zip(&x0)
        .map(|(v, x)| (x - v.lo) / (v.hi - v.lo))
        .collect();
    let nominal0 = match o.objective {
        RobustObjective::MinAltitude => ev.nominal_min_height(&x0)?.0.unwrap_or(f64::NAN),
        _ => f64::NAN,
    };
    let search = stage(
        &ev,
        "search",
        SampleSet {
            seed: o.seed,
            n: o.search_samples,
        },
        std::slice::from_ref(&u0),
        &x0,
        nominal0,
        o,
    )?;
    let u_best = unit_of(p.variables, &search.best.values);
    let refine = stage(
        &ev,
        "refine",
        SampleSet {
            seed: o.seed,
            n: o.samples,
        },
        &[u_best],
        &search.best.values,
        nominal0,
        o,
    )?;
    let verification = verify(&ev, &refine.best.values, &x0, nominal0)?;
    let variables = p
        .variables
        .iter()
        .zip(&x0)
        .zip(&verification.optimum.values)
        .map(|((v, &s), &opt)| VariableResult {
            path: v.path.clone(),
            unit: v.unit,
            lo: v.lo,
            hi: v.hi,
            start: s,
            optimum: opt,
            at_bound: (opt - v.lo).min(v.hi - opt) <= 1e-3 * (v.hi - v.lo),
        })
        .collect();
    Ok(RobustResult {
        objective: o.objective,
        unit: o.objective.unit(),
        probability: o.probability,
        confidence: o.confidence,
        variables,
        search,
        refine,
        verification,
        flights: ev.budget.used(),
        options: o.clone(),
    })
}

fn unit_of(vars: &[Variable], x: &[f64]) -> Vec<f64> {
    vars.iter()
        .zip(x)
        .map(|(v, x)| ((x - v.lo) / (v.hi - v.lo)).clamp(0.0, 1.0))
        .collect()
}

fn check_variables(p: &Problem<'_>) -> Result<()> {
    if p.variables.is_empty() {
        return Err(Error::invalid(
            "vary",
            "the optimiser needs at least one variable",
        ));
    }
    for (i, v) in p.variables.iter().enumerate() {
        if p.variables[..i].iter().any(|w| w.param == v.param) {
            return Err(Error::invalid(format!("vary {}", v.path), "varied twice"));
        }
        if v.param == Param::RELEASE_ALTITUDE && p.options.objective == RobustObjective::MinAltitude {
            return Err(Error::invalid(
                format!("vary {}", v.path),
                "the release height is what min-altitude searches per sample; it cannot also vary",
            ));
        }
    }
    Ok(())
}

/// One stage: the first point `x_first` evaluated on `set`, then Nelder–Mead from the
/// first unit point (and, in the locating stage, from further low-discrepancy starts).
fn stage(
    ev: &Evaluator<'_>,
    name: &'static str,
    set: SampleSet,
    first_u: &[Vec<f64>],
    x_first: &[f64],
    nominal: f64,
    o: &RobustOptions,
) -> Result<StageReport> {
    ev.set_stage(name);
    let f0 = ev.budget.used();
    let first = ev.evaluate(x_first, set, None, nominal)?;
    let scale = if first.bound.is_finite() && first.bound > 0.0 {
        first.bound
    } else {
        o.range.1
    };
    let locating = name == "search";
    let (starts, size, iters) = if locating {
        let mut s = first_u.to_vec();
        s.extend((1..o.starts).map(|k| nm::start_point(k, x_first.len())));
        (s, SIMPLEX, o.max_iters)
    } else {
        (first_u.to_vec(), REFINE_SIMPLEX, o.refine_iters)
    };
    let runs: Vec<Result<StartRun>> = starts
        .par_iter()
        .map(|u| run_start(ev, set, u, size, iters, &first, scale, nominal))
        .collect();
    let runs: Vec<StartRun> = runs.into_iter().collect::<Result<_>>()?;
    let mut best = first;
    for r in &runs {
        if cost_of(&r.best, scale) < cost_of(&best, scale) {
            best = r.best.clone();
        }
    }
    let candidates = 1 + runs.iter().map(|r| r.candidates).sum::<usize>();
    let flights = ev.budget.used() - f0;
    Ok(StageReport {
        samples: set.n,
        seed: set.seed,
        candidates,
        flights,
        mean_flights_per_sample: flights as f64 / (candidates * set.n) as f64,
        starts: runs
            .iter()
            .map(|r| StartSummary {
                bound: r.best.bound,
                iterations: r.iterations,
                candidates: r.candidates,
            })
            .collect(),
        best,
    })
}

/// The verification Monte Carlo of the optimum `x` and the start `x0` on fresh samples.
fn verify(ev: &Evaluator<'_>, x: &[f64], x0: &[f64], nominal0: f64) -> Result<Verification> {
    ev.set_stage("verification");
    let o = ev.p.options;
    let set = SampleSet {
        seed: verification_seed(o.seed),
        n: o.samples,
    };
    let f0 = ev.budget.used();
    let (nominal, at_bottom) = match o.objective {
        RobustObjective::MinAltitude => ev.nominal_min_height(x)?,
        _ => (None, false),
    };
    let optimum = ev.evaluate(x, set, None, nominal.unwrap_or(nominal0))?;
    let start = ev.evaluate(x0, set, None, nominal0)?;
    let (release_height, broken) = match o.objective {
        RobustObjective::MinAltitude if optimum.bound.is_finite() => {
            (Some(optimum.bound), Some(broken_at(ev, x, set, optimum.bound)?))
        }
        RobustObjective::MinAltitude => (None, None),
        _ => (
            ev.p.model.get(Param::RELEASE_ALTITUDE).ok(),
            Some(optimum.samples_without),
        ),
    };
    let n = set.n;
    Ok(Verification {
        seed: set.seed,
        samples: n,
        release_height,
        broken,
        broken_fraction: broken.map(|k| k as f64 / n as f64),
        wilson: broken.map(|k| stats::wilson(k, n, o.confidence)),
        nominal_min_height: nominal,
        nominal_min_height_at_range_bottom: at_bottom,
        flights: ev.budget.used() - f0,
        optimum,
        start,
    })
}

/// How many samples of `set` break a limit when design `x` is released at `h`.
fn broken_at(ev: &Evaluator<'_>, x: &[f64], set: SampleSet, h: f64) -> Result<usize> {
    let mut m = ev.model_of(x).map_err(|e| Error::failed("verification", e))?;
    m.set(Param::RELEASE_ALTITUDE, h)
        .map_err(|e| Error::failed("verification", e))?;
    let spec = ev
        .spec_for(&m, set)
        .map_err(|e| Error::failed("verification", e))?;
    let r: Vec<Option<bool>> = (0..set.n as u64)
        .into_par_iter()
        .map(|i| {
            let Ok(mi) = sample_model(&m, &spec, i).1 else {
                return Some(true);
            };
            let mut f = Flyer {
                model: &mi,
                limits: ev.p.limits,
                budget: &ev.budget,
                flights: 0,
            };
            match f.fly(None) {
                Ok((mm, s)) => Some(!paradyn_design::evaluate(&mm, &s, ev.p.limits).feasible),
                Err(NoHeight::None(_)) => Some(true),
                Err(NoHeight::Budget) => None,
            }
        })
        .collect();
    if r.iter().any(Option::is_none) {
        return Err(ev.budget_error());
    }
    Ok(r.into_iter().filter(|b| *b == Some(true)).count())
}
