//! paradyn-fit — fit the canopy filling constants A, B, C to wind-tunnel records.
//!
//! Model (docs/model.md, the paper's eqs. 13–14): run r's drag area is
//! `CdS(t) = (CdS)₀,r · S*(τ)`, `S* = A τ^B + (1 − A) τ²` for τ < 1 and 1 after,
//! `τ = t·V_r/(C√S_r)`. A, B, C are shared by every run ("collapse to one curve"); each
//! run's fully open (CdS)₀ is taken from the record or fitted.
//!
//! # Formulation of the bilinear problem
//! With (CdS)₀ unknown the model `D_r·(τ² + A·(τ^B − τ²))` is bilinear in (D_r, A), and A is
//! shared. The search is split so that every nonlinear step is over at most two variables
//! and everything linear is solved exactly:
//! - outer ([`search`]): (B, C) by a coarse grid, then Nelder–Mead (argmin), then polishing
//!   restarts — the grid guards against stopping in the wrong basin;
//! - inner ([`inner`]), for fixed (B, C): the exact optimum over A and all D_r. Physical
//!   curves (`S* ≥ 0`, `dS*/dτ ≥ 0` on a τ grid) make A an interval for each B. When every
//!   (CdS)₀ is given the cost is quadratic in A: a clarabel QP with those constraints. When
//!   some are unknown, each D_r ≥ 0 has a closed form for fixed A, so the cost becomes a
//!   function of A alone, minimised globally (scan + Brent) on the interval.
//!
//! The result is therefore the least-squares optimum among physical curves over the box
//! `1 ≤ B ≤ b_max`, `c_lo ≤ C ≤ c_hi`, `|A| ≤ a_limit`. The reported (CdS)₀ are re-solved at
//! the optimum as a clarabel QP (`D ≥ 0`), a check on the closed form.
//!
//! # Uncertainty
//! `confidence_95` is the hull of two 95 % intervals, both reported too:
//! `confidence_95_profile`, the profile-likelihood interval ([`profile`]: the values of each
//! constant where the RSS minimised over all other parameters stays below
//! `RSS_min·(1 + F₁,ₙ₋ₚ,₀.₉₅/(N − p))`), and `confidence_95_wald`, the Jacobian interval `±t·σ`
//! ([`stats`]: the larger of classical and sandwich variance, widened for residual
//! autocorrelation). The hull is a conservative choice made on evidence: over 1000 synthetic
//! records per case (tests/coverage.rs) the Wald interval under-covers A where A and B trade
//! off (93.8 %) and the profile interval under-covers B where the true A sits on its physical
//! limit (93.7 %); the hull covers at least nominally in every case measured. A side of a
//! profile that reaches the search bound is reported as open (`confidence_95_method`); if a
//! profile fails, that constant gets its Jacobian interval and the verdict says so. When the
//! best τ² curve is inside the 95 % region (A and B interchangeable) the intervals of A and B
//! are the whole search range.
//!
//! Pure: no files, no printing. [`record::parse_csv`] reads any `std::io::Read`.
pub mod budget;
pub mod config_edit;
pub mod degenerate;
pub mod error;
pub mod fastexp;
pub mod inner;
pub mod profile;
pub mod qp;
pub mod record;
pub mod search;
pub mod stats;
pub mod synth;

use serde::Serialize;

pub use error::FitError;
pub use record::{parse_csv, Record, Run};
pub use search::SearchOptions;

/// |Correlation| between two of A, B, C above which the verdict says the data cannot
/// separate them.
pub const CORRELATION_LIMIT: f64 = 0.999;
/// |Correlation| above which the verdict notes a strong trade-off (the intervals already
/// carry it).
pub const CORRELATION_NOTE: f64 = 0.98;

/// Fit of one run.
#[derive(Debug, Clone, Serialize)]
pub struct RunFit {
    pub run: String,
    /// m/s
    pub velocity: f64,
    /// m²
    pub canopy_area: f64,
    /// (CdS)₀ in m², given or fitted.
    pub full_drag_area: f64,
    /// True if `full_drag_area` was fitted (not read from the record).
    pub full_drag_area_fitted: bool,
    /// 95 % interval of the fitted (CdS)₀ (absent when given).
    pub full_drag_area_confidence_95: Option<[f64; 2]>,
    /// Filling time C√S/V, s.
    pub fill_time: f64,
    pub samples: usize,
    /// RMS residual, m².
    pub rms: f64,
    pub r_squared: f64,
}

/// Intervals of the three constants.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Intervals {
    pub a: [f64; 2],
    pub b: [f64; 2],
    pub c: [f64; 2],
}

/// The search box actually used.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SearchBox {
    pub a: [f64; 2],
    pub b: [f64; 2],
    pub c: [f64; 2],
    /// Physical interval of A at the fitted B.
    pub a_physical_at_b: [f64; 2],
    pub evaluations: u64,
}

/// The result of a fit.
#[derive(Debug, Clone, Serialize)]
pub struct FitResult {
    pub a: f64,
    pub b: f64,
    pub c: f64,
    pub runs: Vec<RunFit>,
    /// Overall RMS residual, m².
    pub rms: f64,
    pub r_squared: f64,
    /// Residual sum of squares, m⁴.
    pub rss: f64,
    pub samples: usize,
    /// Number of fitted parameters (3 + fitted (CdS)₀).
    pub parameters: usize,
    /// The reported 95 % intervals: the hull of the profile-likelihood and the Jacobian
    /// intervals (module doc); a constant whose profile failed gets its Jacobian interval
    /// (see `confidence_95_method` and the verdict).
    pub confidence_95: Intervals,
    /// How each of A, B, C's `confidence_95` was obtained: `"profile ∪ wald"`, `"profile ∪
    /// wald (profile open to the search bound)"`, `"degenerate (τ² family: whole search
    /// range)"` or `"wald (profile failed)"`.
    pub confidence_95_method: [&'static str; 3],
    /// The physical set of A over B's reported interval (the A for which some B in it gives
    /// a curve that never shrinks or turns negative; widened to A's profile interval, whose
    /// ends are physical at their own B); A's intervals are clipped to it.
    pub confidence_95_a_physical: [f64; 2],
    /// Whether the lower / upper end of A's reported interval was cut at that physical
    /// bound (the verdict says so too).
    pub confidence_95_a_at_physical_bound: [bool; 2],
    /// 95 % Jacobian (Wald) intervals `±t·σ` ([`stats`]), kept for comparison (A's clipped
    /// to its physical set).
    pub confidence_95_wald: Intervals,
    /// The profile-likelihood intervals alone (NaN where no profile was found).
    pub confidence_95_profile: Intervals,
    /// Standard errors of A, B, C.
    pub standard_error: [f64; 3],
    /// Correlation matrix of A, B, C.
    pub correlation: [[f64; 3]; 3],
    /// Lag-one correlation of the residuals within runs.
    pub residual_autocorrelation: f64,
    /// False when the data cannot pin down at least one of A, B, C.
    pub identifiable: bool,
    /// True when A sits on the physical limit of its interval.
    pub a_at_physical_limit: bool,
    /// Plain-language findings, most important first.
    pub verdict: Vec<String>,
    pub search: SearchBox,
}

/// One row of the residual table.
#[derive(Debug, Clone, Serialize)]
pub struct Residual {
    pub run: String,
    pub line: u64,
    pub time: f64,
    pub tau: f64,
    pub drag_area: f64,
    pub fitted: f64,
    pub residual: f64,
}

impl FitResult {
    /// The fitted constants as the simulator takes them.
    pub fn constants(&self) -> paradyn_sim::filling::FillingConstants {
        paradyn_sim::filling::FillingConstants {
            a: self.a,
            b: self.b,
            c: self.c,
        }
    }

    /// Residuals of every sample of `record` (the record that was fitted).
    pub fn residuals(&self, record: &Record) -> Vec<Residual> {
        let mut out = Vec::with_capacity(record.len());
        for (run, fit) in record.runs.iter().zip(&self.runs) {
            let rate = run.rate();
            for ((&t, &y), &line) in run.time.iter().zip(&run.drag_area).zip(&run.lines) {
                let p = stats::point(self.a, self.b, self.c, fit.full_drag_area, rate, t);
                out.push(Residual {
                    run: run.name.clone(),
                    line,
                    time: t,
                    tau: p.tau,
                    drag_area: y,
                    fitted: p.value,
                    residual: y - p.value,
                });
            }
        }
        out
    }
}

/// Residual sum of squares of `record` for constants (a, b, c) and (CdS)₀ per run — the
/// quantity the fit minimises.
pub fn rss(record: &Record, a: f64, b: f64, c: f64, full: &[f64]) -> f64 {
    record
        .runs
        .iter()
        .zip(full)
        .map(|(run, &d)| {
            let rate = run.rate();
            run.time
                .iter()
                .zip(&run.drag_area)
                .map(|(&t, &y)| {
                    let r = y - d * paradyn_sim::filling::s_star(a, b, t * rate / c);
                    r * r
                })
                .sum::<f64>()
        })
        .sum()
}

/// The C box: from a fill time a hundredth of the shortest record (or half the first
/// sample) to four times the longest record.
fn c_box(record: &Record) -> (f64, f64) {
    let mut min_span = f64::INFINITY;
    let mut max_span: f64 = 0.0;
    let mut first = f64::INFINITY;
    for run in &record.runs {
        let rate = run.rate();
        let last = run.time.last().copied().unwrap_or(0.0);
        min_span = min_span.min(last * rate);
        max_span = max_span.max(last * rate);
        if let Some(&t) = run.time.iter().find(|&&t| t > 0.0) {
            first = first.min(t * rate);
        }
    }
    let lo = (0.01 * min_span).max(0.5 * first);
    (lo, 4.0 * max_span)
}

/// Steps a fit reports to its progress callback ([`fit_with_progress`]): the coarse grid,
/// three Nelder–Mead starts, the polish, the Jacobian and τ² check, the profiles.
pub const PROGRESS_STEPS: u64 = 7;

/// Fit A, B, C (and the unknown (CdS)₀) to a validated record.
pub fn fit(record: &Record, opts: &SearchOptions) -> Result<FitResult, FitError> {
    fit_with_progress(record, opts, &|_| {})
}

/// [`fit`], calling `progress(stage)` as each of its [`PROGRESS_STEPS`] steps begins.
pub fn fit_with_progress(
    record: &Record,
    opts: &SearchOptions,
    progress: &dyn Fn(&str),
) -> Result<FitResult, FitError> {
    degenerate::check(record)?;
    let budget = budget::Budget::new(opts.time_limit, opts.max_evaluations);
    progress("coarse grid over (B, C)");
    let full = inner::Prepared::new(record, 1);
    let stride = record.len().div_ceil(opts.grid_samples.max(1)).max(1);
    let thin = inner::Prepared::new(record, stride);
    let c_box = c_box(record);
    let bounds = search::Box2 {
        b: (1.0, opts.b_max),
        ln_c: (c_box.0.ln(), c_box.1.ln()),
    };
    let found = search::search(&full, &thin, bounds, opts, &budget, progress)?;
    progress("uncertainty: Jacobian and the τ² family");
    let grid = inner::tau_grid();
    let best = inner::solve(&full, found.b, found.c.ln(), &grid, opts.a_limit)?;
    let optimum = Optimum {
        record,
        full: &full,
        grid: &grid,
        c_box,
        b: found.b,
        c: found.c,
        best,
        evaluations: found.evaluations,
    };
    uncertainty(&optimum, opts, &budget, progress)
}

/// The least-squares optimum the search found, and what its uncertainty needs.
struct Optimum<'a> {
    record: &'a Record,
    full: &'a inner::Prepared,
    grid: &'a inner::TauGrid,
    c_box: (f64, f64),
    b: f64,
    c: f64,
    /// The inner solution (A, the closed-form (CdS)₀, A's physical interval) at (B, C).
    best: inner::Inner,
    evaluations: u64,
}

/// The fit's result at `opt`: the (CdS)₀, the Jacobian and profile intervals, A's physical
/// clipping, the run table and the verdict.
fn uncertainty(
    opt: &Optimum<'_>,
    opts: &SearchOptions,
    budget: &budget::Budget,
    progress: &dyn Fn(&str),
) -> Result<FitResult, FitError> {
    let (record, full, grid, best) = (opt.record, opt.full, opt.grid, &opt.best);
    let (a, b, c) = (best.a, opt.b, opt.c);
    let (c_lo, c_hi) = opt.c_box;

    // (CdS)₀ of the runs without a given value: the QP D ≥ 0 at the optimum (clarabel).
    let fitted: Vec<bool> = record.runs.iter().map(|r| r.full_drag_area.is_none()).collect();
    let d = final_full_drag_areas(full, record, a, b, c, &best.d)?;

    let cov = stats::covariance(record, a, b, c, &d, &fitted);
    let t = stats::t975(cov.dof);
    let se: Vec<f64> = cov.variance.iter().map(|v| v.max(0.0).sqrt()).collect();
    let wald = wald_intervals(full, grid, opts, (a, b, c), &se, t, &cov, best.rss)?;

    // Profile-likelihood intervals; the reported ones are their hull with the Jacobian ones.
    let setup = profile::Setup {
        data: full,
        grid,
        a_limit: opts.a_limit,
        b_box: (1.0, opts.b_max),
        ln_c_box: (c_lo.ln(), c_hi.ln()),
        opt: [a, b, c.ln()],
        se: [se[0], se[1], se[2] / c],
        corr: corr3(&cov),
        rss_min: best.rss,
        delta: best.rss * t * t / cov.dof as f64,
        solved: std::cell::RefCell::new(vec![(a, nalgebra::Vector2::new(b, c.ln()))]),
        budget,
    };
    budget.check_time("uncertainty (Jacobian)")?;
    progress("profile-likelihood intervals");
    let mut hull = profile_hull(&setup, &wald, budget, opts)?;
    let physical = PhysicalA::clip(&mut hull, &wald, grid, opts.a_limit);

    let quality = run_quality(record, (a, b, c), &d, &fitted, t, &se);
    let a_box = (-opts.a_limit, opts.a_limit);
    let near = |x: f64| (a - x).abs() <= 1e-7 * (1.0 + a.abs());
    let a_at_limit = (near(best.a_range.0) && best.a_range.0 > a_box.0)
        || (near(best.a_range.1) && best.a_range.1 < a_box.1);
    let intervals = |v: [[f64; 2]; 3]| Intervals {
        a: v[0],
        b: v[1],
        c: v[2],
    };
    let mut result = FitResult {
        a,
        b,
        c,
        runs: quality.runs,
        rms: quality.rms,
        r_squared: quality.r_squared,
        rss: quality.rss,
        samples: record.len(),
        parameters: cov.parameters(),
        confidence_95: intervals(hull.cis),
        confidence_95_method: hull.methods,
        confidence_95_a_physical: physical.range,
        confidence_95_a_at_physical_bound: physical.at_bound,
        confidence_95_profile: intervals(hull.profiles.map(|p| p.unwrap_or([f64::NAN; 2]))),
        confidence_95_wald: intervals([physical.wald, wald.cis[1], wald.cis[2]]),
        standard_error: [se[0], se[1], se[2]],
        correlation: corr3(&cov),
        residual_autocorrelation: cov.rho,
        identifiable: true,
        a_at_physical_limit: a_at_limit,
        verdict: Vec::new(),
        search: SearchBox {
            a: [a_box.0, a_box.1],
            b: [1.0, opts.b_max],
            c: [c_lo, c_hi],
            a_physical_at_b: [best.a_range.0, best.a_range.1],
            evaluations: opt.evaluations,
        },
    };
    verdict(
        &mut result,
        hull.clipped,
        (c_lo, c_hi),
        opts,
        cov.conditioning,
        wald.tau2_consistent,
    );
    result.verdict.extend(hull.notes);
    Ok(result)
}

/// A's physical set over B's reported interval, and A's intervals clipped to it.
struct PhysicalA {
    range: [f64; 2],
    /// Whether the reported interval's lower / upper end was cut.
    at_bound: [bool; 2],
    /// A's Wald interval, clipped.
    wald: [f64; 2],
}

impl PhysicalA {
    /// A's interval stays inside the physical set: the A for which some B of B's interval
    /// gives a curve that never shrinks or turns negative (B > 2: A ≤ 1). The Jacobian
    /// interval is symmetric and can reach past it; the profile never does. The profile's
    /// own endpoints are physical (re-optimised over B, possibly just outside B's
    /// interval), so they are never cut. Clips `hull`'s interval of A in place.
    fn clip(hull: &mut Hull, wald: &Wald, grid: &inner::TauGrid, a_limit: f64) -> Self {
        let mut range = physical_a_range(hull.cis[1], grid, a_limit);
        if let Some(p) = hull.profiles[0] {
            range = [range[0].min(p[0]), range[1].max(p[1])];
        }
        let ci_a = hull.cis[0];
        let at_bound = [ci_a[0] < range[0], ci_a[1] > range[1]];
        hull.cis[0] = [ci_a[0].max(range[0]), ci_a[1].min(range[1])];
        let wald_a = wald.cis[0];
        Self {
            range,
            at_bound,
            wald: [wald_a[0].max(range[0]), wald_a[1].min(range[1])],
        }
    }
}

/// The 3×3 correlation block of A, B, C.
fn corr3(cov: &stats::Covariance) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = cov.corr[(i, j)];
        }
    }
    m
}

/// The Jacobian (Wald) intervals `±t·σ` of A, B, C, clipped to the search box, and whether
/// the τ² family (B = 2 with any A, or A = 0 with any B) is inside the 95 % region.
struct Wald {
    cis: [[f64; 2]; 3],
    /// Whether each interval reached (or was cut at) its search bound.
    clipped: [bool; 3],
    tau2_consistent: bool,
}

#[allow(clippy::too_many_arguments)]
fn wald_intervals(
    full: &inner::Prepared,
    grid: &inner::TauGrid,
    opts: &SearchOptions,
    (a, b, c): (f64, f64, f64),
    se: &[f64],
    t: f64,
    cov: &stats::Covariance,
    rss_min: f64,
) -> Result<Wald, FitError> {
    let clip = |v: f64, h: f64, lo: f64, hi: f64| -> ([f64; 2], bool) {
        let (l, u) = (v - t * h, v + t * h);
        let clipped = !(l.is_finite() && u.is_finite()) || l < lo || u > hi;
        let l = if l.is_finite() { l.max(lo) } else { lo };
        let u = if u.is_finite() { u.min(hi) } else { hi };
        ([l.min(v), u.max(v)], clipped)
    };
    let (mut ci_a, mut clip_a) = clip(a, se[0], -opts.a_limit, opts.a_limit);
    let (mut ci_b, mut clip_b) = clip(b, se[1], 1.0, opts.b_max);
    let (ci_c, clip_c) = clip(c, se[2], 0.0, f64::INFINITY);

    // The Jacobian sees one point of the optimum; the family has a whole curve of equal
    // fits, S* = τ² (B = 2 with any A, or A = 0 with any B). Profile it: if the best τ² fit
    // (over C) is inside the 95 % region, neither A nor B is determined.
    let rho_factor = if cov.rho > 0.0 {
        (1.0 + cov.rho) / (1.0 - cov.rho)
    } else {
        1.0
    };
    let threshold = t * t * rss_min / cov.dof as f64 * rho_factor;
    let at_2 = inner::AtB::new(full, 2.0, grid, opts.a_limit);
    let tau2 = |ln_c: f64| at_2.solve(ln_c).map_or(f64::INFINITY, |i| i.rss);
    let ln_c = c.ln();
    let at = inner::minimise_on_interval(&tau2, ln_c - 0.7, ln_c + 0.7)?;
    let tau2_consistent = tau2(at) - rss_min <= threshold;
    if tau2_consistent {
        ci_a = [-opts.a_limit, opts.a_limit];
        ci_b = [1.0, opts.b_max];
        clip_a = true;
        clip_b = true;
    }
    Ok(Wald {
        cis: [ci_a, ci_b, ci_c],
        clipped: [clip_a, clip_b, clip_c],
        tau2_consistent,
    })
}

/// The reported intervals: each profile-likelihood interval's hull with the Wald one.
struct Hull {
    cis: [[f64; 2]; 3],
    clipped: [bool; 3],
    methods: [&'static str; 3],
    profiles: [Option<[f64; 2]>; 3],
    /// Verdict lines for profiles that failed.
    notes: Vec<String>,
}

/// Profile A (its upper side on a second thread), B and C, and take each hull with its Wald
/// interval; a profile that fails leaves the Wald interval and a note, the fit's own time or
/// evaluation bound ends the fit.
fn profile_hull(
    setup: &profile::Setup<'_>,
    wald: &Wald,
    budget: &budget::Budget,
    opts: &SearchOptions,
) -> Result<Hull, FitError> {
    let mut hull = Hull {
        cis: wald.cis,
        clipped: wald.clipped,
        methods: ["profile ∪ wald"; 3],
        profiles: [None; 3],
        notes: Vec::new(),
    };
    let bounds = [(-opts.a_limit, opts.a_limit), setup.b_box, setup.ln_c_box];
    // The upper side of A (a two-variable re-optimisation at each point, often along the
    // physical limit) on its own thread; the lower side of A, B and C here.
    let results: [Option<Result<profile::Profile, FitError>>; 3] = std::thread::scope(|scope| {
        let skip = |k: usize| k < 2 && wald.tau2_consistent;
        let setup_a = setup.clone();
        let a_upper = scope.spawn(move || (!skip(0)).then(|| setup_a.endpoint(0, 1.0, bounds[0].1)));
        let a_lower = (!skip(0)).then(|| setup.endpoint(0, -1.0, bounds[0].0));
        let rb = (!skip(1)).then(|| setup.interval(1, bounds[1]));
        let rc = Some(setup.interval(2, bounds[2]));
        let a_upper = a_upper.join().unwrap_or_else(|_| {
            Some(Err(FitError::Optimiser {
                stage: "profile interval of A".into(),
                message: "the profiling thread panicked".into(),
                source: None,
            }))
        });
        let ra = match (a_lower, a_upper) {
            (Some(lo), Some(hi)) => Some(lo.and_then(|lo| hi.map(|hi| profile::Profile::from_sides(lo, hi)))),
            _ => None,
        };
        [ra, rb, rc]
    });
    for (k, pr) in results.into_iter().enumerate() {
        let Some(pr) = pr else {
            hull.methods[k] = "degenerate (τ² family: whole search range)";
            continue;
        };
        match pr {
            Ok(p) => {
                let prof = if k == 2 {
                    [p.interval[0].exp(), p.interval[1].exp()]
                } else {
                    p.interval
                };
                hull.profiles[k] = Some(prof);
                // The reported interval is the hull of the profile and the Wald interval:
                // each alone under-covers in one regime of the coverage experiment
                // (tests/coverage.rs), the hull in none.
                hull.cis[k] = [prof[0].min(hull.cis[k][0]), prof[1].max(hull.cis[k][1])];
                hull.clipped[k] = hull.clipped[k] || p.open[0] || p.open[1];
                if p.open[0] || p.open[1] {
                    hull.methods[k] = "profile ∪ wald (profile open to the search bound)";
                }
            }
            // The fit's own bound is no profile failure: the whole fit ends.
            Err(e)
                if matches!(e, FitError::TimeLimit { .. }) || budget.evaluations() > opts.max_evaluations =>
            {
                return Err(e)
            }
            Err(e) => {
                hull.methods[k] = "wald (profile failed)";
                hull.notes.push(format!(
                    "the profile-likelihood interval of {} could not be found ({e}); its Jacobian (Wald) interval is reported instead",
                    ["A", "B", "C"][k]
                ));
            }
        }
    }
    Ok(hull)
}

/// Per-run and overall quality of the fit.
struct Quality {
    runs: Vec<RunFit>,
    rms: f64,
    rss: f64,
    r_squared: f64,
}

fn run_quality(
    record: &Record,
    (a, b, c): (f64, f64, f64),
    d: &[f64],
    fitted: &[bool],
    t: f64,
    se: &[f64],
) -> Quality {
    let mut runs = Vec::with_capacity(record.runs.len());
    let (mut rss_all, mut sy, mut syy) = (0.0, 0.0, 0.0);
    let mut col = 3;
    for (r, run) in record.runs.iter().enumerate() {
        let rate = run.rate();
        let (mut rss_r, mut my) = (0.0, 0.0);
        for (&tm, &y) in run.time.iter().zip(&run.drag_area) {
            let p = stats::point(a, b, c, d[r], rate, tm);
            rss_r += (y - p.value).powi(2);
            my += y;
            sy += y;
            syy += y * y;
        }
        let m = run.time.len() as f64;
        my /= m;
        let sst: f64 = run.drag_area.iter().map(|y| (y - my).powi(2)).sum();
        rss_all += rss_r;
        let ci = if fitted[r] {
            let h = t * se[col];
            col += 1;
            Some([d[r] - h, d[r] + h])
        } else {
            None
        };
        runs.push(RunFit {
            run: run.name.clone(),
            velocity: run.velocity,
            canopy_area: run.canopy_area,
            full_drag_area: d[r],
            full_drag_area_fitted: fitted[r],
            full_drag_area_confidence_95: ci,
            fill_time: c * run.canopy_area.sqrt() / run.velocity,
            samples: run.time.len(),
            rms: (rss_r / m).sqrt(),
            r_squared: if sst > 0.0 { 1.0 - rss_r / sst } else { f64::NAN },
        });
    }
    let nf = record.len() as f64;
    let sst_all = syy - sy * sy / nf;
    Quality {
        runs,
        rms: (rss_all / nf).sqrt(),
        rss: rss_all,
        r_squared: if sst_all > 0.0 {
            1.0 - rss_all / sst_all
        } else {
            f64::NAN
        },
    }
}

/// The union over B in `b_ci` of the physical interval of A ([`inner::feasible_a`]): its
/// ends are monotone in B on each side of B = 2 (where every |A| ≤ a_limit is physical), so
/// the ends of `b_ci`, B = 2 when inside, and a fine grid between give it exactly.
fn physical_a_range(b_ci: [f64; 2], grid: &inner::TauGrid, a_limit: f64) -> [f64; 2] {
    let (b_lo, b_hi) = (b_ci[0].min(b_ci[1]), b_ci[0].max(b_ci[1]));
    let mut bs: Vec<f64> = (0..=200)
        .map(|k| b_lo + (b_hi - b_lo) * f64::from(k) / 200.0)
        .collect();
    if b_lo <= 2.0 && 2.0 <= b_hi {
        bs.push(2.0);
    }
    bs.iter().fold([f64::INFINITY, f64::NEG_INFINITY], |acc, &b| {
        let (lo, hi) = inner::feasible_a(b, grid, a_limit);
        [acc[0].min(lo), acc[1].max(hi)]
    })
}

fn final_full_drag_areas(
    data: &inner::Prepared,
    record: &Record,
    a: f64,
    b: f64,
    c: f64,
    closed_form: &[f64],
) -> Result<Vec<f64>, FitError> {
    let unknown: Vec<usize> = (0..record.runs.len())
        .filter(|&r| record.runs[r].full_drag_area.is_none())
        .collect();
    let mut d = closed_form.to_vec();
    if unknown.is_empty() {
        return Ok(d);
    }
    // One separable QP (each run its own D ≥ 0), built with diagonal matrices: O(runs).
    let k = unknown.len();
    let mut p = vec![0.0; k];
    let mut q = vec![0.0; k];
    for (i, &r) in unknown.iter().enumerate() {
        let s = inner::Sums::of(&data.runs[r], b, c.ln());
        let (yf, ff) = (s.syg + a * s.syh, s.sgg + 2.0 * a * s.sgh + a * a * s.shh);
        // Scale each run's objective to order one (does not move the optimum).
        let w = 1.0 / ff.max(f64::MIN_POSITIVE);
        p[i] = 2.0 * ff * w;
        q[i] = -2.0 * yf * w;
    }
    let x = qp::solve_separable(&p, &q, &vec![0.0; k])?;
    for (i, &r) in unknown.iter().enumerate() {
        let v = x[i];
        // The QP and the closed form must agree; a clarabel value at the bound is ≈1e-10.
        let cf = closed_form[r];
        if v.is_nan() || v <= 1e-8 * cf.abs().max(1.0) || cf <= 0.0 {
            return Err(FitError::NonPositiveFullDragArea {
                run: record.runs[r].name.clone(),
                value: v.max(cf),
            });
        }
        // Keep the exact closed form (clarabel agrees to its tolerance).
        d[r] = if (v - cf).abs() <= 1e-6 * cf { cf } else { v };
    }
    Ok(d)
}

/// The verdict: what the data determine, then the notes on bounds, fit quality and noise.
fn verdict(
    res: &mut FitResult,
    clipped: [bool; 3],
    c_box: (f64, f64),
    opts: &SearchOptions,
    conditioning: f64,
    tau2_consistent: bool,
) {
    let mut v = identifiability(res, clipped, conditioning, tau2_consistent);
    v.extend(bound_notes(res, c_box, opts));
    if res.r_squared < 0.98 {
        v.push(format!(
            "poor fit (R² = {:.4}): the record is not well described by S* = A τ^B + (1 − A) τ²",
            res.r_squared
        ));
    }
    if res.residual_autocorrelation > 0.5 {
        v.push(format!(
            "residuals of neighbouring samples are correlated (ρ = {:.2}): the curve misses systematic structure, or the noise is not white; intervals are widened for it",
            res.residual_autocorrelation
        ));
    }
    res.verdict = v;
}

const NAMES: [&str; 3] = ["A", "B", "C"];

/// Sets `res.identifiable` and says what the data determine: the constants with their
/// intervals, or which cannot be determined or separated and why; strong correlations.
fn identifiability(
    res: &mut FitResult,
    clipped: [bool; 3],
    conditioning: f64,
    tau2_consistent: bool,
) -> Vec<String> {
    let mut v = Vec::new();
    let mut bad = Vec::new();
    let halfwidth = |ci: [f64; 2]| 0.5 * (ci[1] - ci[0]);
    let cis = [res.confidence_95.a, res.confidence_95.b, res.confidence_95.c];
    let vals = [res.a, res.b, res.c];
    for k in 0..3 {
        let wide = match k {
            0 => halfwidth(cis[0]) > 0.5,
            _ => halfwidth(cis[k]) > 0.5 * vals[k].abs(),
        };
        if clipped[k] || wide {
            bad.push(k);
        }
    }
    let correlated = |limit: f64| {
        let mut pairs = Vec::new();
        for i in 0..3 {
            for j in i + 1..3 {
                let r = res.correlation[i][j];
                if r.abs() > limit {
                    pairs.push((i, j, r));
                }
            }
        }
        pairs
    };
    let pairs = correlated(CORRELATION_LIMIT);
    let degenerate_ab = tau2_consistent
        || (res.confidence_95.b[0] <= 2.0 && 2.0 <= res.confidence_95.b[1] && bad.contains(&0))
        || (res.confidence_95.a[0] <= 0.0 && 0.0 <= res.confidence_95.a[1] && bad.contains(&1));
    res.identifiable = bad.is_empty() && pairs.is_empty() && conditioning > 1e-12 && !tau2_consistent;
    if res.identifiable {
        v.push(format!(
            "A, B and C are determined by the data: A = {:.4} [{:.4}, {:.4}], B = {:.4} [{:.4}, {:.4}], C = {:.4} [{:.4}, {:.4}] (95 %)",
            res.a, cis[0][0], cis[0][1], res.b, cis[1][0], cis[1][1], res.c, cis[2][0], cis[2][1]
        ));
        for (i, j, r) in correlated(CORRELATION_NOTE) {
            v.push(format!(
                "{} and {} are strongly correlated (correlation {r:+.4}); the intervals above include that trade-off",
                NAMES[i], NAMES[j]
            ));
        }
        return v;
    }
    let list: Vec<&str> = bad.iter().map(|&k| NAMES[k]).collect();
    if !list.is_empty() {
        v.push(format!(
            "the data cannot determine {}: the 95 % interval is wide or reaches the edge of the search box",
            list.join(", ")
        ));
    }
    for &(i, j, r) in &pairs {
        v.push(format!(
            "the data cannot separate {} and {} (correlation {r:+.4}): they trade off against each other",
            NAMES[i], NAMES[j]
        ));
    }
    if degenerate_ab {
        v.push(
            "S* ≈ τ² here: with B = 2 (or A = 0) the curve is τ² whatever the other constant is, so A and B are interchangeable; record the early filling (small τ) more densely or fix one of them"
                .into(),
        );
    }
    if conditioning <= 1e-12 {
        v.push("the least-squares problem is singular in some direction (conditioning below 1e-12)".into());
    }
    v
}

/// Notes on constants cut at, sitting on, or at the edge of a bound.
fn bound_notes(res: &FitResult, c_box: (f64, f64), opts: &SearchOptions) -> Vec<String> {
    let mut v = Vec::new();
    let [lo_cut, hi_cut] = res.confidence_95_a_at_physical_bound;
    if lo_cut || hi_cut {
        let ends: Vec<String> = [
            lo_cut.then(|| format!("A ≥ {:.4}", res.confidence_95_a_physical[0])),
            hi_cut.then(|| format!("A ≤ {:.4}", res.confidence_95_a_physical[1])),
        ]
        .into_iter()
        .flatten()
        .collect();
        v.push(format!(
            "the 95 % interval of A is cut at its physical bound {} (for B in [{:.4}, {:.4}] a larger |A| makes the curve shrink or turn negative during filling)",
            ends.join(" and "),
            res.confidence_95.b[0],
            res.confidence_95.b[1]
        ));
    }
    if res.a_at_physical_limit {
        v.push(format!(
            "A = {:.4} sits on the physical limit at B = {:.4} (the curve would otherwise shrink or turn negative): the optimum is constrained",
            res.a, res.b
        ));
    }
    if (res.b - 1.0).abs() < 1e-9 || (res.b - opts.b_max).abs() < 1e-9 {
        v.push(format!(
            "B = {:.4} is at the edge of the search range [1, {}]",
            res.b, opts.b_max
        ));
    }
    if (res.c - c_box.0).abs() <= 1e-9 * c_box.0 || (res.c - c_box.1).abs() <= 1e-9 * c_box.1 {
        v.push(format!(
            "C = {:.4} is at the edge of the search range [{:.4}, {:.4}]",
            res.c, c_box.0, c_box.1
        ));
    }
    v
}
