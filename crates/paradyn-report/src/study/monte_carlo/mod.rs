//! The `monte-carlo` study: N flights of the model with dispersed parameters.
//!
//! Sample `i` draws from its own generator, Xoshiro256++ seeded with
//! `SplitMix64(SplitMix64(seed) + i)`, so a sample's values depend only on the seed and its
//! index — never on the number of threads or the order samples run in. Each dispersion draws
//! one standard variate in the order the dispersions are listed (normal: Box–Muller-free
//! Ziggurat of rand_distr's `StandardNormal`; uniform: `u ∈ [0, 1)`; triangular: rand_distr's
//! `Triangular` on [-1, 1] with mode 0, the inverse CDF applied to one `u ∈ [0, 1)`), scaled by
//! the width and added to the nominal.
//! A sample whose values the model rejects, or whose flight fails, is recorded with its error.
//!
//! Minimum firing height with a probability `q`: for every sample, the designer's per-sample
//! entry point [`paradyn_design::bisect_min_altitude`] (a bisection of the release height on
//! that sample's model, feasibility by the designer's constraint evaluation, first inside
//! ±25 m of the nominal model's answer) gives the sample's own lowest release height `H_i`
//! meeting the limits (`+∞` when none in the range or when the sample failed). Its guarantee
//! is the designer's: `H_i` is feasible and within the tolerance above an infeasible height;
//! it is the lowest feasible height when the feasible heights above it form one interval
//! reaching the top of the range (for this model, a higher release only lengthens the descent
//! under the open drag chute), and about 6 flights per sample instead of the scan's 60 (the
//! search alone, on the review's dispersions, 2026-12-25; the bracket is closed by
//! `paradyn_design`'s secant on plain bisection's values). The estimate is
//! the empirical `q`-quantile of `H_i`; its
//! one-sided upper confidence bound is the order statistic `H_(r)` with the smallest rank `r`
//! such that `P(Binomial(N, q) ≤ r − 1) ≥ confidence` (distribution-free). If feasibility in
//! height is monotone for every sample (feasible at all heights above `H_i`), a release at
//! `H_(r)` meets the limits with probability at least `q`, with that confidence. The study
//! checks that claim directly: it flies every sample again at `H_(r)` and reports the
//! fraction breaking a limit with its Wilson interval.
mod csv_row;
mod figures;
mod min_height;
mod record;
mod samples_csv;
mod sampling;
mod statistics;

pub use min_height::nominal_min_height;
pub use record::{fly_sample, Columns, Part, Sample};
pub use sampling::{sample_model, sample_rng, sample_values, splitmix64};

use rayon::prelude::*;
use serde_json::json;

use super::{Hooks, Output, MAX_FAILURE_EXAMPLES};
use crate::error::Result;
use crate::spec::{MonteCarloSpec, Study};
use crate::table::Table;
use record::Outcome;

use figures::{cdfs, footprint, landing};
use min_height::min_height_section;
use samples_csv::SamplesTable;
use statistics::{constraint_probabilities, dispersions_table, percentiles};

/// Fly samples `range` of the study (in parallel on the current rayon pool): a part that
/// [`merge`] combines with the others. `digest` identifies the study (see [`super::digest`]).
pub fn run_range(
    st: &Study,
    spec: &MonteCarloSpec,
    digest: &str,
    range: std::ops::Range<u64>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Part> {
    let n = spec.samples as u64;
    if range.start > range.end || range.end > n {
        return Err(crate::Error::invalid(
            "sample_range",
            format!(
                "{}..{} is not a range of the study's {n} samples (0 ≤ a ≤ b ≤ {n})",
                range.start, range.end
            ),
        ));
    }
    let ev = super::evaluator(st)?;
    let guess = nominal_min_height(&ev, spec).and_then(|r| r.ok());
    let items = range
        .clone()
        .into_par_iter()
        .map(|i| fly_sample(&ev, spec, guess, i, progress))
        .collect();
    Ok(Part {
        format_version: super::FORMAT_VERSION,
        digest: digest.to_string(),
        start: range.start,
        end: range.end,
        items,
    })
}

/// The statistics of the whole study from parts that cover its samples exactly once (in any
/// order): identical to [`run`]. Minimum-height studies fly every sample once more at the
/// bound (the verification), checkpointed like the samples.
pub fn merge(
    st: &Study,
    spec: &MonteCarloSpec,
    digest: &str,
    parts: Vec<Part>,
    hooks: &Hooks<'_>,
) -> Result<Output> {
    let (d, samples) = super::tile(parts, spec.samples as u64)?;
    if d != digest {
        return Err(crate::Error::invalid(
            "parts",
            format!("the parts belong to another study (digest {d}, this study's is {digest})"),
        ));
    }
    let ev = super::evaluator(st)?;
    let mut kept = Kept::new(st, spec, hooks);
    kept.push(samples);
    kept.statistics(st, spec, digest, nominal_min_height(&ev, spec), hooks)
}

/// Run the study in checkpointed chunks of [`super::CHUNK`] samples (see [`super::for_each_chunk`]),
/// keeping only the [`Columns`] of each chunk's samples and their rows of the samples table
/// (streamed to `hooks.tables` when there is one), then its statistics.
pub fn run(st: &Study, spec: &MonteCarloSpec, digest: &str, hooks: &Hooks<'_>) -> Result<Output> {
    let ev = super::evaluator(st)?;
    let nominal_mh = nominal_min_height(&ev, spec);
    let guess = nominal_mh.as_ref().and_then(|r| r.as_ref().ok().copied());
    let work = if spec.min_height.is_some() { 2 } else { 1 };
    let mut kept = Kept::new(st, spec, hooks);
    super::for_each_chunk(
        &st.name,
        digest,
        "samples",
        spec.samples as u64,
        work,
        hooks,
        |i| fly_sample(&ev, spec, guess, i, hooks.progress),
        |chunk| kept.push(chunk),
    );
    kept.statistics(st, spec, digest, nominal_mh, hooks)
}

/// What a study keeps of its samples as they come in: the columns of the statistics and the
/// samples table (its rows, or their stream).
struct Kept<'h> {
    cols: Columns,
    table: SamplesTable<'h>,
}

impl<'h> Kept<'h> {
    fn new(st: &Study, spec: &MonteCarloSpec, hooks: &Hooks<'h>) -> Self {
        let chutes: Vec<String> = st.model.parachutes().iter().map(|p| p.name.clone()).collect();
        Self {
            cols: Columns::new(spec, chutes.len()),
            table: SamplesTable::new(&st.name, spec, &chutes, hooks.tables),
        }
    }

    /// The next samples, in order.
    fn push(&mut self, samples: Vec<Sample>) {
        self.table.push(self.cols.samples, &samples);
        samples.into_iter().for_each(|s| self.cols.push(s));
    }

    /// The statistics; a streamed samples table is stored once they succeed.
    fn statistics(
        self,
        st: &Study,
        spec: &MonteCarloSpec,
        digest: &str,
        nominal_mh: Option<std::result::Result<f64, String>>,
        hooks: &Hooks<'_>,
    ) -> Result<Output> {
        let (table, stream) = self.table.finish();
        let out = statistics(st, spec, digest, nominal_mh, self.cols, table, hooks)?;
        if let Some(s) = stream {
            s.finish();
        }
        Ok(out)
    }
}

/// What every section of the statistics reads: the study and its samples' columns.
struct Ctx<'a> {
    st: &'a Study,
    spec: &'a MonteCarloSpec,
    n: &'a str,
    chutes: Vec<String>,
    cols: &'a Columns,
    ok: &'a [Outcome],
    failed: usize,
}

/// The study's tables, figures, findings and summary from its samples, section by section.
fn statistics(
    st: &Study,
    spec: &MonteCarloSpec,
    digest: &str,
    nominal_mh: Option<std::result::Result<f64, String>>,
    cols: Columns,
    samples_table: Table,
    hooks: &Hooks<'_>,
) -> Result<Output> {
    let c = Ctx {
        st,
        spec,
        n: &st.name,
        chutes: st.model.parachutes().iter().map(|p| p.name.clone()).collect(),
        failed: cols.failed,
        ok: &cols.ok,
        cols: &cols,
    };
    let failure_examples: Vec<String> = cols
        .failures
        .iter()
        .map(|(i, e)| format!("sample {i}: {e}"))
        .take(MAX_FAILURE_EXAMPLES)
        .collect();
    let mut out = Output {
        failed_items: c.failed,
        failure_examples,
        ..Default::default()
    };
    out.tables.push(dispersions_table(&c));
    let pct_json = percentiles(&c, &mut out);
    let (cons_json, any) = constraint_probabilities(&c, &mut out);
    let footprint_json = footprint(&c, &mut out);
    landing(&c, &mut out);
    cdfs(&c, &mut out);
    let mh_json = match (&spec.min_height, nominal_mh) {
        (Some(mh), Some(nominal)) => min_height_section(&c, mh, &nominal, digest, hooks, &mut out)?,
        _ => serde_json::Value::Null,
    };
    out.tables.push(samples_table);
    let (samples, failed, ok) = (cols.samples, c.failed, c.ok);
    out.findings.push(format!(
        "{} samples (seed {}), {} failed; P(any limit broken) = {:.4}.",
        samples,
        spec.seed,
        failed,
        if ok.is_empty() {
            f64::NAN
        } else {
            any as f64 / ok.len() as f64
        }
    ));
    out.summary = json!({
        "samples": samples,
        "seed": spec.seed,
        "failed_samples": failed,
        "percentiles": pct_json,
        "constraints": cons_json,
        "footprint": footprint_json,
        "min_height": mh_json,
    });
    Ok(out)
}

fn finite_or_null(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}
