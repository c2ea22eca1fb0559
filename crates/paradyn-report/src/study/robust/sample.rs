//! One sample's own minimum firing height in few flights, and the flight budget.
//!
//! The search starts from what the same sample's search left under the previous candidate of
//! the optimiser ([`Prior`]: its height, how far that height moved, the constraint that
//! failed first below it and the slope of that constraint's relative slack), else from the
//! nominal design's undispersed minimum height. It keeps the highest infeasible and the two
//! lowest feasible heights. From the feasible side it predicts the root: by the secant of
//! every constraint's relative slack between the two lowest feasible heights (the first
//! constraint to reach zero), else by Newton with the prior's slope. The prediction is the
//! feasible side's because a slack can jump where feasibility changes (a canopy short of full
//! opening at impact has an extrapolated, discontinuous slack), so a regula falsi across the
//! root converges slowly. The first probe is the prior height raised by the prior's move; a
//! probe aims `FAR` of the extrapolated distance above the predicted root, and once that is
//! within the tolerance the next two probes straddle it at ±tolerance/2, so that a good
//! prediction closes the bracket in two flights. Without a prediction it steps away (1 m,
//! doubling) until feasibility changes, or, inside a bracket, takes the Illinois regula falsi
//! point of the worst slack; a probe within the tolerance of an end is moved to just inside
//! the other side of the tolerance (so the bracket closes from both sides), and a bisection
//! is forced whenever four probes have not halved the bracket. Where no bracket holds — no
//! feasible height up to the range's top, or the probe bound — the designer's full adaptive
//! scan ([`paradyn_design::min_altitude`]) answers instead.
//!
//! Guarantee: the answer `H` is a feasible release height and a height less than the
//! tolerance below it is not (or `H` is the range's bottom). It is the sample's lowest
//! feasible height when the feasible heights above it form one interval — the assumption of
//! the Monte Carlo `min_height` study, which the verification run checks at the bound.
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use paradyn_design::{evaluate, min_altitude, Constraints, MinAltitudeOptions, ScanOptions};
use paradyn_sim::model::Param;
use paradyn_sim::{fly_summary, Model, Summary};

/// The flight budget of a whole run, shared by every thread.
#[derive(Debug)]
pub struct Budget {
    max: u64,
    used: AtomicU64,
    exhausted: AtomicBool,
}

impl Budget {
    pub fn new(max: u64) -> Self {
        Self {
            max,
            used: AtomicU64::new(0),
            exhausted: AtomicBool::new(false),
        }
    }

    /// Flights used so far.
    pub fn used(&self) -> u64 {
        self.used.load(Ordering::Relaxed)
    }

    pub fn max(&self) -> u64 {
        self.max
    }

    /// The budget ran out (every later flight is refused).
    pub fn exhausted(&self) -> bool {
        self.exhausted.load(Ordering::Relaxed)
    }

    /// Charge `n` flights already flown (by the designer's own searches); `false` when the
    /// budget is exceeded.
    pub fn charge(&self, n: u64) -> bool {
        let before = self.used.fetch_add(n, Ordering::Relaxed);
        if before + n > self.max {
            self.exhausted.store(true, Ordering::Relaxed);
            return false;
        }
        true
    }

    /// Take `n` flights; `false` (and exhausted from then on) when they do not fit.
    fn take(&self, n: u64) -> bool {
        !self.exhausted() && self.charge(n)
    }
}

/// Why a sample has no height: none in the range, or the budget ran out.
#[derive(Debug, Clone, PartialEq)]
pub enum NoHeight {
    /// No feasible release height in the range (or the sample's model or flights failed).
    None(String),
    /// The flight budget ran out.
    Budget,
}

/// Flights of one sample, counted, refused once the budget is gone.
pub struct Flyer<'a> {
    pub model: &'a Model,
    pub limits: &'a Constraints,
    pub budget: &'a Budget,
    /// Flights this sample used.
    pub flights: u64,
}

/// One probe: the height, feasible, the worst relative slack (NaN when the flight failed) and
/// every constraint's relative slack (empty when the flight failed).
#[derive(Debug, Clone)]
struct Probe {
    h: f64,
    feasible: bool,
    slack: f64,
    slacks: Vec<f64>,
}

impl Flyer<'_> {
    /// Fly at release height `h` (or as the model stands with `None`).
    pub fn fly(&mut self, h: Option<f64>) -> std::result::Result<(Model, Summary), NoHeight> {
        if !self.budget.take(1) {
            return Err(NoHeight::Budget);
        }
        self.flights += 1;
        let mut m = self.model.clone();
        if let Some(h) = h {
            m.set(Param::RELEASE_ALTITUDE, h)
                .map_err(|e| NoHeight::None(format!("release height {h} m: {e}")))?;
        }
        let s = fly_summary(&m).map_err(|e| NoHeight::None(format!("flight failed: {e}")))?;
        Ok((m, s))
    }

    fn probe(&mut self, h: f64) -> std::result::Result<Probe, NoHeight> {
        match self.fly(Some(h)) {
            Ok((m, s)) => {
                let e = evaluate(&m, &s, self.limits);
                Ok(Probe {
                    h,
                    feasible: e.feasible,
                    slack: e.worst_slack,
                    slacks: e.values.iter().map(|v| v.relative_slack).collect(),
                })
            }
            Err(NoHeight::Budget) => Err(NoHeight::Budget),
            Err(NoHeight::None(_)) => Ok(Probe {
                h,
                feasible: false,
                slack: f64::NAN,
                slacks: Vec::new(),
            }),
        }
    }

    /// The designer's full search on this sample (the fallback).
    fn full_search(&mut self, range: (f64, f64), tolerance: f64) -> std::result::Result<f64, NoHeight> {
        let o = MinAltitudeOptions {
            range,
            tolerance,
            scan: ScanOptions {
                points: 21,
                resolution: 2.0,
                max_flights: FALLBACK_MAX_FLIGHTS,
            },
            full_report: false,
        };
        if !self.budget.take(FALLBACK_MAX_FLIGHTS as u64) {
            return Err(NoHeight::Budget);
        }
        let r = min_altitude(self.model, self.limits, &o);
        // Give back what the search did not fly.
        let used = r.as_ref().map_or(FALLBACK_MAX_FLIGHTS, |r| r.search.flights) as u64;
        self.budget.used.fetch_sub(
            FALLBACK_MAX_FLIGHTS as u64 - used.min(FALLBACK_MAX_FLIGHTS as u64),
            Ordering::Relaxed,
        );
        self.flights += used;
        match r {
            Ok(r) => r.min_altitude.ok_or_else(|| {
                NoHeight::None(format!(
                    "no height in {}..{} m meets the limits (full scan)",
                    range.0, range.1
                ))
            }),
            Err(e) => Err(NoHeight::None(e.to_string())),
        }
    }
}

/// Most flights of one fallback full search.
const FALLBACK_MAX_FLIGHTS: usize = 2_000;
/// First step away from the guess (m).
const FIRST_STEP: f64 = 1.0;
/// Most probes of one search (bracketing and closing together).
const MAX_PROBES: usize = 128;
/// Probes in a row that may leave a bracket more than half as wide before a bisection is forced.
const MAX_SLOW_PROBES: usize = 4;
/// A root predicted from `d` metres above is aimed at `FAR · d` above it (the prediction's
/// error grows with the distance it extrapolates over; a probe on the feasible side gives a
/// closer secant), then straddled at ±tolerance/2 once that is less than the tolerance.
const FAR: f64 = 0.02;

/// What one sample's search leaves for the same sample under the next candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior {
    /// The sample's minimum height (m); `+∞`: it had none; NaN: not searched yet.
    pub height: f64,
    /// The constraint that failed first below that height (its row in
    /// [`paradyn_design::Evaluation::values`]) and the slope of its relative slack on the
    /// feasible side (per metre, positive).
    pub binding: Option<(usize, f64)>,
    /// How far the height moved from the candidate before (m; NaN: unknown).
    pub shift: f64,
}

impl Prior {
    /// Nothing known: the search starts from the nominal height.
    pub const UNKNOWN: Prior = Prior {
        height: f64::NAN,
        binding: None,
        shift: f64::NAN,
    };
    /// The sample had no height.
    pub const NONE: Prior = Prior {
        height: f64::INFINITY,
        binding: None,
        shift: f64::NAN,
    };
}

/// The sample's minimum height on `range` to `tolerance`, and what its search leaves for the
/// next candidate (see the module doc). It starts from `prior` (the same sample under the
/// previous candidate), else from `nominal` (the nominal design's height; the range's
/// middle when that is not finite either). A prior height of `+∞` says the sample had no
/// height under the previous candidate: the range's top is flown first, and when it still
/// breaks a limit the sample has none (one flight; the full scan runs only for a sample that
/// has just lost its height).
pub fn min_height(
    f: &mut Flyer<'_>,
    range: (f64, f64),
    tolerance: f64,
    prior: &Prior,
    nominal: f64,
) -> std::result::Result<(f64, Prior), NoHeight> {
    let (from, to) = range;
    if prior.height == f64::INFINITY && !f.probe(to)?.feasible {
        return Err(NoHeight::None(format!("no height up to {to} m meets the limits")));
    }
    let known = prior.height.is_finite();
    let shift = if known && prior.shift.is_finite() {
        prior.shift
    } else {
        0.0
    };
    let g = [prior.height + shift, nominal, 0.5 * (from + to)]
        .into_iter()
        .find(|g| g.is_finite())
        .unwrap_or(from)
        .clamp(from, to);
    let binding = if known { prior.binding } else { None };
    let mut s = Search {
        range,
        tolerance,
        binding,
        step_up: shift.max(FIRST_STEP),
        step_down: FIRST_STEP,
        lo: None,
        hi: None,
        hi2: None,
        scale: (1.0, 1.0),
        kept: None,
    };
    let Some(hi) = s.run(f, g)? else {
        let h = f.full_search(range, tolerance)?;
        return Ok((
            h,
            Prior {
                height: h,
                binding,
                shift: f64::NAN,
            },
        ));
    };
    let next = Prior {
        height: hi,
        binding: s
            .hi2
            .as_ref()
            .zip(s.hi.as_ref())
            .and_then(|(b2, b)| secant(b, b2))
            .map_or(binding, |(_, j, k)| Some((j, k))),
        shift: if known {
            (hi - prior.height).abs()
        } else {
            f64::NAN
        },
    };
    Ok((hi, next))
}

/// The root of the first constraint to fail below feasible `b`, from the slopes of every
/// constraint's relative slack between `b` and the feasible `b2` above it: (root, row, slope).
fn secant(b: &Probe, b2: &Probe) -> Option<(f64, usize, f64)> {
    let dh = b2.h - b.h;
    b.slacks
        .iter()
        .zip(&b2.slacks)
        .enumerate()
        .filter_map(|(j, (&s, &s2))| {
            let k = (s2 - s) / dh;
            (k > 0.0 && k.is_finite() && s.is_finite()).then(|| (b.h - s / k, j, k))
        })
        .max_by(|x, y| x.0.total_cmp(&y.0))
}

/// One sample's search: the highest infeasible and the two lowest feasible heights so far.
struct Search {
    range: (f64, f64),
    tolerance: f64,
    binding: Option<(usize, f64)>,
    step_up: f64,
    step_down: f64,
    lo: Option<Probe>,
    hi: Option<Probe>,
    hi2: Option<Probe>,
    /// Illinois scales of the worst slack at the infeasible and the feasible end, and which
    /// end the last probe replaced (`true`: the feasible one).
    scale: (f64, f64),
    kept: Option<bool>,
}

impl Search {
    /// Probe from `g` until a feasible height has an infeasible one less than the tolerance
    /// below it (or is the range's bottom): that height. `None`: nothing feasible up to the
    /// range's top, or the probe bound.
    fn run(&mut self, f: &mut Flyer<'_>, g: f64) -> std::result::Result<Option<f64>, NoHeight> {
        let (from, to) = self.range;
        let mut x = g;
        let mut width_before = f64::INFINITY;
        let mut slow = 0;
        for _ in 0..MAX_PROBES {
            let p = f.probe(x)?;
            self.illinois(p.feasible);
            if p.feasible {
                self.hi2 = self.hi.replace(p);
            } else {
                self.lo = Some(p);
            }
            match (&self.lo, &self.hi) {
                (_, Some(hi)) if hi.h <= from => return Ok(Some(hi.h)),
                (Some(lo), Some(hi)) => {
                    let w = hi.h - lo.h;
                    if w <= self.tolerance {
                        return Ok(Some(hi.h));
                    }
                    if w <= 0.5 * width_before {
                        width_before = w;
                        slow = 0;
                    } else {
                        slow += 1;
                    }
                }
                (Some(lo), None) if lo.h >= to => return Ok(None),
                _ => {}
            }
            x = self.next(slow >= MAX_SLOW_PROBES);
        }
        Ok(None)
    }

    /// Regula falsi with the Illinois modification: an end kept twice in a row has its slack
    /// halved; an end replaced starts again from its own.
    fn illinois(&mut self, feasible: bool) {
        if feasible {
            self.scale.1 = 1.0;
            if self.kept == Some(true) {
                self.scale.0 *= 0.5;
            }
        } else {
            self.scale.0 = 1.0;
            if self.kept == Some(false) {
                self.scale.1 *= 0.5;
            }
        }
        self.kept = Some(feasible);
    }

    /// The root predicted from the feasible side: by the secant of the two lowest feasible
    /// heights, else by the prior's binding constraint and slope.
    fn predict(&self) -> Option<f64> {
        let hi = self.hi.as_ref()?;
        if let Some(r) = self.hi2.as_ref().and_then(|b2| secant(hi, b2)) {
            return Some(r.0);
        }
        let (j, k) = self.binding?;
        let s = *hi.slacks.get(j)?;
        s.is_finite().then(|| hi.h - s / k)
    }

    /// The regula falsi point of `[lo, hi]` on the (Illinois-scaled) worst relative slack,
    /// the middle when the slacks do not bracket zero.
    fn regula_falsi(&self, lo: &Probe, hi: &Probe) -> f64 {
        let (fa, fb) = (lo.slack * self.scale.0, hi.slack * self.scale.1);
        if fa < 0.0 && fb >= 0.0 && fa.is_finite() && fb.is_finite() {
            hi.h - fb * (hi.h - lo.h) / (fb - fa)
        } else {
            0.5 * (lo.h + hi.h)
        }
    }

    /// The next height to probe (`bisect`: the bracket has closed too slowly).
    fn next(&mut self, bisect: bool) -> f64 {
        let (from, to) = self.range;
        let tol = self.tolerance;
        let near = 0.99 * tol;
        let Some(hi) = self.hi.as_ref() else {
            // Nothing feasible yet: step up from the highest infeasible height.
            let lo = self.lo.as_ref().map_or(from, |p| p.h);
            let x = (lo + self.step_up).min(to);
            self.step_up *= 2.0;
            return x;
        };
        let pred = if bisect { None } else { self.predict() };
        let Some(lo) = self.lo.as_ref() else {
            // Nothing infeasible yet: just below the predicted root, else a step down.
            let x = match pred {
                Some(r) if r < hi.h => (r + FAR * (hi.h - r) - 0.5 * tol).min(hi.h - 0.5 * tol),
                _ => {
                    let x = hi.h - self.step_down;
                    self.step_down *= 2.0;
                    x
                }
            };
            return x.max(from);
        };
        let x = match pred {
            // The prediction is below what is known infeasible: search above that height by
            // twice the miss.
            Some(r) if r <= lo.h => lo.h + (2.0 * (lo.h - r)).max(FAR * (hi.h - lo.h)).max(tol),
            // Aim just above the predicted root, then straddle it (just below it, or just
            // above the infeasible end).
            Some(r) if r < hi.h => r + FAR * (hi.h - r) - 0.5 * tol,
            _ if bisect => 0.5 * (lo.h + hi.h),
            _ => self.regula_falsi(lo, hi),
        };
        // Close from both sides: a probe within the tolerance of an end goes just past it.
        if x - lo.h < near {
            lo.h + near
        } else if hi.h - x < near {
            hi.h - near
        } else {
            x
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::{dispersions_from_value, MonteCarloSpec};
    use crate::study::monte_carlo::sample_model;
    use paradyn_design::{bisect_min_altitude, BisectOptions, Evaluator, OpeningLoadLimit, Variable};

    #[test]
    fn the_budget_refuses_what_does_not_fit() {
        let b = Budget::new(3);
        assert!(b.take(2));
        assert!(!b.take(2));
        assert!(b.exhausted());
        assert!(!b.take(1));
    }

    const REEFED: &str = include_str!("../../../../../configs/sirac-reefed.json");
    const DISPERSIONS: &str = include_str!("../../../../../tests/data/robust/dispersions.json");

    /// Every per-sample height, from the nominal height and then from the same sample's prior
    /// under the candidate before (small and large moves of the reefing), equals the Monte
    /// Carlo `min_height` study's own search (the designer's bisection) on that sample to the
    /// tolerance — both are feasible heights within the tolerance above an infeasible one —
    /// and a sample without a height has none there either. The prior makes the search cheaper.
    #[test]
    fn per_sample_heights_from_a_prior_equal_the_monte_carlo_bisection_to_the_tolerance() {
        let doc: serde_json::Value = serde_json::from_str(REEFED).unwrap();
        let base = Model::from_value(&doc).unwrap();
        let dispersions =
            dispersions_from_value(&serde_json::from_str(DISPERSIONS).unwrap(), "dispersions", &base)
                .unwrap();
        // The limits: 7 m/s at impact, 45 kN on the drag chute.
        let mut limits = Constraints {
            max_impact_velocity: Some(7.0),
            ..Constraints::default()
        };
        let drag = OpeningLoadLimit {
            parachute: "drag".into(),
            limit: 45_000.0,
        };
        limits.max_opening_load.push(drag);
        let ratio = Variable::new(&base, "parachutes.drag.reefing.0.drag_area_ratio", 0.05, 0.6).unwrap();
        let disreef = Variable::new(&base, "parachutes.drag.reefing.0.disreef_after", 0.3, 4.0).unwrap();
        let spec = MonteCarloSpec {
            samples: 16,
            seed: 3,
            dispersions,
            min_height: None,
            confidence: 0.95,
        };
        let (range, tol) = ((50.0, 1500.0), 0.01);
        let budget = Budget::new(1_000_000);
        // (reefing ratio, disreef time): the scenario's, a small move, a large one, back.
        let candidates = [(0.3, 1.5), (0.32, 1.45), (0.5, 1.1), (0.3, 1.5)];
        let mut priors = vec![Prior::UNKNOWN; spec.samples];
        let mut flights = Vec::new();
        let mut found = 0;
        for (c, &(r, d)) in candidates.iter().enumerate() {
            let mut m = base.clone();
            m.set(ratio.param, r).unwrap();
            m.set(disreef.param, d).unwrap();
            let ev = Evaluator::new(&m, &limits).unwrap();
            let nominal = bisect_min_altitude(&ev, &BisectOptions::new(range, tol)).unwrap();
            let mut n = 0;
            for (i, prior) in priors.iter_mut().enumerate() {
                let mi = sample_model(&m, &spec, i as u64).1.unwrap();
                let mut f = Flyer {
                    model: &mi,
                    limits: &limits,
                    budget: &budget,
                    flights: 0,
                };
                let ours = min_height(&mut f, range, tol, prior, nominal);
                n += f.flights;
                let theirs = bisect_min_altitude(&ev.for_variant(&mi), &BisectOptions::new(range, tol));
                match (&ours, &theirs) {
                    (Ok((h, next)), Ok(b)) => {
                        assert!(
                            (h - b).abs() <= tol + 1e-9,
                            "candidate {c} sample {i}: {h} vs {b}"
                        );
                        *prior = *next;
                        found += 1;
                    }
                    (Err(NoHeight::None(_)), Err(_)) => *prior = Prior::NONE,
                    _ => panic!("candidate {c} sample {i}: {ours:?} vs {theirs:?}"),
                }
            }
            flights.push(n as f64 / spec.samples as f64);
        }
        // Most samples have a height (the others none on both sides).
        assert!(found > 2 * spec.samples, "{found} heights found");
        eprintln!("{found} heights; flights per sample {flights:?}");
        // The small move from the prior costs fewer flights than the search from the nominal.
        assert!(flights[1] < flights[0], "flights per sample {flights:?}");
    }
}
