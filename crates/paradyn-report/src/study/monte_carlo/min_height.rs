//! Minimum firing height with a probability: every sample's own minimum height (the
//! designer's bisection), their quantile, its order-statistic bound, the verification at the
//! bound, and the section's table, finding and figure.
use paradyn_design::{bisect_min_altitude, BisectOptions, DesignError, Evaluator, Setting};
use paradyn_sim::model::Param;
use paradyn_sim::Model;
use serde_json::json;

use super::figures::CDF_POINTS;
use super::sampling::{sample_values, settings};
use super::statistics::quantile_with_inf;
use super::{finite_or_null, Ctx};
use crate::error::Result;
use crate::figure::{Figure, Rule};
use crate::spec::{MinHeightSpec, MonteCarloSpec};
use crate::stats;
use crate::study::{Hooks, Output};
use crate::table::{Cell, Table};

/// Half width of the first bracket around the nominal minimum height (m).
const GUESS_HALF_WIDTH: f64 = 25.0;

/// The lowest feasible release height of `model` (a sample of `ev`'s base, or the base) by
/// the designer's bisection, first inside ±[`GUESS_HALF_WIDTH`] of `guess`.
pub(super) fn min_height_of(
    ev: &Evaluator<'_>,
    model: &Model,
    spec: &MinHeightSpec,
    guess: Option<f64>,
) -> std::result::Result<f64, DesignError> {
    let mut o = BisectOptions::new((spec.from, spec.to), spec.tolerance);
    o.guess = guess;
    o.guess_half_width = GUESS_HALF_WIDTH;
    bisect_min_altitude(&ev.for_variant(model), &o)
}

/// The nominal model's own minimum firing height (the first guess of every sample's search),
/// when the study asks for minimum heights.
pub fn nominal_min_height(
    ev: &Evaluator<'_>,
    spec: &MonteCarloSpec,
) -> Option<std::result::Result<f64, String>> {
    spec.min_height
        .as_ref()
        .map(|mh| min_height_of(ev, ev.model(), mh, None).map_err(|e| e.to_string()))
}

/// Sample `i` released at `h` breaks a limit (or is rejected, or its flight fails).
pub(super) fn breaks_at(ev: &Evaluator<'_>, spec: &MonteCarloSpec, i: u64, h: f64) -> bool {
    let values = sample_values(spec, i);
    let release = Setting::new("release.altitude", Param::RELEASE_ALTITUDE, h);
    !ev.feasible(&settings(spec, &values, Some(release)))
}

/// The per-sample minimum heights, their quantile, its bound and the verification at the bound.
struct MinHeightStats {
    hs: Vec<f64>,
    none: usize,
    nn: usize,
    q_est: f64,
    rank: Option<usize>,
    bound: Option<f64>,
    /// (release height, samples breaking a limit there).
    verify: Option<(f64, usize)>,
}

/// Minimum firing height with probability q: the statistics, then its table, finding and
/// figure; returns the summary's `min_height`.
pub(super) fn min_height_section(
    c: &Ctx<'_>,
    mh: &MinHeightSpec,
    nominal: &std::result::Result<f64, String>,
    digest: &str,
    hooks: &Hooks<'_>,
    out: &mut Output,
) -> Result<serde_json::Value> {
    let m = min_height_stats(c, mh, digest, hooks)?;
    let tm = min_height_table(c, mh, nominal, &m, out);
    out.findings.insert(0, min_height_finding(c, mh, nominal, &m));
    out.figures.push(min_height_figure(c, mh, &m));
    let (spec, nn) = (c.spec, m.nn);
    let (q_est, bound, rank, none, verify) = (m.q_est, m.bound, m.rank, m.none, m.verify);
    let mh_json = json!({
        "probability": mh.probability,
        "confidence": mh.confidence,
        "estimate_m": finite_or_null(q_est),
        "upper_bound_m": bound.and_then(finite_or_null),
        "rank": rank,
        "samples_without_feasible_height": none,
        "nominal_m": nominal.as_ref().ok(),
        "verification": verify.map(|(b, k)| json!({"release_altitude_m": b, "broken": k, "samples": nn,
            "probability": k as f64 / nn as f64, "ci": stats::wilson(k, nn, spec.confidence)})),
    });
    out.tables.push(tm);
    Ok(mh_json)
}

fn min_height_stats(
    c: &Ctx<'_>,
    mh: &MinHeightSpec,
    digest: &str,
    hooks: &Hooks<'_>,
) -> Result<MinHeightStats> {
    let (spec, st) = (c.spec, c.st);
    let hs: Vec<f64> = c.cols.min_height.clone();
    let none = hs.iter().filter(|h| !h.is_finite()).count();
    let mut sorted = hs.clone();
    sorted.sort_unstable_by(f64::total_cmp); // as in `stats::sorted`
    let nn = sorted.len();
    let q_est = quantile_with_inf(&sorted, mh.probability);
    let rank = stats::quantile_upper_rank(nn, mh.probability, mh.confidence);
    let bound = rank.map(|r| sorted[r - 1]);
    // Verification: every sample flown at the bound.
    let ev = crate::study::evaluator(st)?;
    let verify = bound.filter(|b| b.is_finite()).map(|b| {
        let tag = format!("verify-{:016x}", b.to_bits());
        let mut broken = 0;
        let fly = |i| breaks_at(&ev, spec, i, b);
        crate::study::for_each_chunk(&st.name, digest, &tag, spec.samples as u64, 0, hooks, fly, |c| {
            broken += c.into_iter().filter(|bad| *bad).count()
        });
        (b, broken)
    });
    Ok(MinHeightStats {
        hs,
        none,
        nn,
        q_est,
        rank,
        bound,
        verify,
    })
}

/// The minimum-height table (and the verification's finding).
fn min_height_table(
    c: &Ctx<'_>,
    mh: &MinHeightSpec,
    nominal: &std::result::Result<f64, String>,
    m: &MinHeightStats,
    out: &mut Output,
) -> Table {
    let n = c.n;
    let (hs, none, nn, q_est, rank, bound, verify) =
        (&m.hs, m.none, m.nn, m.q_est, m.rank, m.bound, m.verify);
    let mut tm = Table::new(
        format!("{n}-min-height"),
        format!(
            "Minimum firing height meeting the limits with probability {} ({} % confidence)",
            mh.probability,
            mh.confidence * 100.0
        ),
        &["quantity", "value", "unit"],
    );
    let h_text = |x: Option<f64>| -> Cell {
        match x {
            Some(v) if v.is_finite() => Cell::Num(v),
            Some(_) => Cell::Text(format!("above {} m", mh.to)),
            None => Cell::Text("too few samples".into()),
        }
    };
    tm.rows.push(vec!["samples".into(), nn.into(), "".into()]);
    tm.rows.push(vec![
        format!(
            "samples with no feasible height in {}..{} m (or failed)",
            mh.from, mh.to
        )
        .into(),
        none.into(),
        "".into(),
    ]);
    tm.rows.push(vec![
        "nominal model's minimum firing height".into(),
        h_text(nominal.as_ref().ok().copied().or(Some(f64::INFINITY))),
        "m".into(),
    ]);
    let p = stats::sorted(hs.iter().copied());
    for pp in [50.0, 90.0, 99.0] {
        tm.rows.push(vec![
            format!("p{pp} of the samples' own minimum heights (finite ones)").into(),
            stats::percentile_sorted(&p, pp).into(),
            "m".into(),
        ]);
    }
    tm.rows.push(vec![
        format!("estimate: {}-quantile of the per-sample heights", mh.probability).into(),
        h_text(Some(q_est)),
        "m".into(),
    ]);
    tm.rows.push(vec![
        "rank r of the upper confidence bound".into(),
        rank.map_or(Cell::Empty, Cell::from),
        "".into(),
    ]);
    tm.rows.push(vec![
        format!("upper {} % confidence bound H_(r)", mh.confidence * 100.0).into(),
        h_text(bound),
        "m".into(),
    ]);
    if let Some((b, broken)) = verify {
        push_verification(&mut tm, out, c.spec.confidence, mh.probability, (b, broken, nn));
    }
    tm.note = Some(format!(
        "Per sample: bisection of the release height over {}..{} m to {} m (first inside ±{GUESS_HALF_WIDTH} m of the nominal answer), \
         feasibility judged by the designer's constraint evaluation. Estimate: empirical quantile; bound: distribution-free \
         order statistic (binomial). Samples without a feasible height count as +∞.",
        mh.from, mh.to, mh.tolerance
    ));
    tm
}

/// The verification rows of the minimum-height table and their finding: `broken` of `nn`
/// fresh samples break a limit when released at the bound `b`, with the Wilson interval.
fn push_verification(
    tm: &mut Table,
    out: &mut Output,
    confidence: f64,
    probability: f64,
    (b, broken, nn): (f64, usize, usize),
) {
    let (lo, hi) = stats::wilson(broken, nn, confidence);
    tm.rows.push(vec![
        format!("verification: samples breaking a limit when released at {b:.1} m").into(),
        broken.into(),
        "".into(),
    ]);
    tm.rows.push(vec![
        "verification: probability of breaking a limit".into(),
        (broken as f64 / nn as f64).into(),
        "".into(),
    ]);
    tm.rows.push(vec![
        "verification: Wilson interval low".into(),
        lo.into(),
        "".into(),
    ]);
    tm.rows.push(vec![
        "verification: Wilson interval high".into(),
        hi.into(),
        "".into(),
    ]);
    out.findings.push(format!(
        "Released at {b:.1} m, {broken} of {nn} samples break a limit (P = {:.4}, {:.0} % Wilson interval {:.4}..{:.4}; target ≤ {:.4}).",
        broken as f64 / nn as f64,
        confidence * 100.0,
        lo,
        hi,
        1.0 - probability
    ));
}

/// The headline finding: the height, its bound and the nominal model's, or why there is none.
fn min_height_finding(
    c: &Ctx<'_>,
    mh: &MinHeightSpec,
    nominal: &std::result::Result<f64, String>,
    m: &MinHeightStats,
) -> String {
    let (none, nn, q_est, bound) = (m.none, m.nn, m.q_est, m.bound);
    match bound {
        Some(b) if b.is_finite() => format!(
            "Minimum firing height meeting the limits with probability {}: {:.1} m (estimate), {:.1} m upper {:.0} % confidence bound; the nominal model needs {}.",
            mh.probability,
            q_est,
            b,
            mh.confidence * 100.0,
            match &nominal {
                Ok(h) => format!("{h:.1} m"),
                Err(e) => e.clone(),
            }
        ),
        Some(_) => {
            let mut why = c.cols.no_height_why.clone();
            why.sort_by_key(|w| std::cmp::Reverse(w.1));
            format!(
                "No release height up to {} m meets the limits with probability {}: {} of {} samples break a limit even at {} m ({}).",
                mh.to,
                mh.probability,
                none,
                nn,
                mh.to,
                why.iter().take(4).map(|(k, n)| format!("{n}: {k}")).collect::<Vec<_>>().join("; ")
            )
        }
        None => format!("Too few samples to bound the {}-quantile.", mh.probability),
    }
}

/// The empirical distribution of the per-sample minimum heights.
fn min_height_figure(c: &Ctx<'_>, mh: &MinHeightSpec, m: &MinHeightStats) -> Figure {
    let (n, hs, nn, q_est, bound) = (c.n, &m.hs, m.nn, m.q_est, m.bound);
    let finite: Vec<f64> = hs.iter().copied().filter(|h| h.is_finite()).collect();
    let mut f = Figure::new(
        format!("{n}-min-height-cdf"),
        "Per-sample minimum firing height: empirical distribution",
        "minimum release height meeting the limits (m)",
        "fraction of samples at or below",
    );
    let s = stats::sorted(finite.iter().copied());
    let pts: Vec<(f64, f64)> = s
        .iter()
        .enumerate()
        .map(|(i, x)| (*x, (i + 1) as f64 / nn as f64))
        .collect();
    f = f.line(
        "empirical CDF (all samples in the denominator)",
        0,
        crate::study::thin(&pts, CDF_POINTS),
    );
    if q_est.is_finite() {
        f.x_rules.push(Rule {
            at: q_est,
            label: format!("q = {}", mh.probability),
        });
    }
    if let Some(b) = bound.filter(|b| b.is_finite()) {
        f.x_rules.push(Rule {
            at: b,
            label: "bound".into(),
        });
    }
    f
}
