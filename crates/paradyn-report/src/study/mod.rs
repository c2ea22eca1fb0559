//! Running the studies of a batch: each study is a pure function of its validated spec that
//! returns a [`StudyResult`] (tables, figure descriptions, headline numbers). Studies run in
//! parallel on rayon's current pool; a study that fails is recorded with its error and the
//! batch goes on. A result is `Serialize + Deserialize` so the binary can store it as it
//! finishes and `--resume` can reuse it.
pub mod codec;
pub mod design;
pub mod flight;
pub mod monte_carlo;
pub mod robust;
pub mod sweep;

use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::figure::Figure;
use crate::spec::{Batch, Kind, Study};
use crate::table::Table;

/// Version of the stored study format; a stored study of another version is rerun.
pub const FORMAT_VERSION: u32 = 1;

/// Outcome of a study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Ok,
    Failed,
}

/// What a study produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyResult {
    pub format_version: u32,
    pub name: String,
    pub kind: String,
    /// Digest of everything the study depends on (tool version, scenario, limits, study spec).
    pub digest: String,
    pub status: Status,
    pub error: Option<String>,
    /// Wall-clock time of the study (s); not part of `summary.json`.
    pub elapsed_s: f64,
    /// Headline numbers for `summary.json`.
    pub summary: Value,
    /// Sentences for the report.
    pub findings: Vec<String>,
    pub tables: Vec<Table>,
    pub figures: Vec<Figure>,
    /// How many items (samples, grid points) failed; the first few messages.
    pub failed_items: usize,
    pub failure_examples: Vec<String>,
}

/// How many failure messages a study keeps.
pub const MAX_FAILURE_EXAMPLES: usize = 10;

/// The outcome columns of one flight in the sweep and Monte-Carlo tables: `status`, impact
/// velocity, rate of descent, time of flight, range, each parachute's peak load, the load
/// factor and `limits_met`.
pub(crate) fn outcome_columns(chutes: &[String]) -> Vec<String> {
    let mut cols: Vec<String> = [
        "status",
        "impact_velocity_m_s",
        "descent_rate_m_s",
        "time_of_flight_s",
        "range_m",
    ]
    .map(String::from)
    .to_vec();
    cols.extend(chutes.iter().map(|c| format!("peak_load_{c}_N")));
    cols.extend(["peak_load_factor_g", "limits_met"].map(String::from));
    cols
}

/// The cells of [`outcome_columns`] for a flight that was flown.
pub(crate) fn outcome_cells(f: &Flown) -> Vec<crate::table::Cell> {
    outcome_cells_of(
        [f.impact_velocity, f.descent_rate, f.time_of_flight, f.range],
        f.peak_loads.iter().copied(),
        f.peak_load_factor,
        f.feasible,
    )
}

/// [`outcome_cells`] from the numbers: impact velocity, rate of descent, time of flight and
/// range; each parachute's peak load; the load factor; whether every limit holds.
pub(crate) fn outcome_cells_of(
    outcome: [f64; 4],
    peak_loads: impl Iterator<Item = Option<f64>>,
    load_factor: f64,
    feasible: bool,
) -> Vec<crate::table::Cell> {
    use crate::table::Cell;
    let mut row: Vec<Cell> = vec!["ok".into()];
    row.extend(outcome.map(Cell::from));
    row.extend(peak_loads.map(Cell::from));
    row.push(load_factor.into());
    row.push((if feasible { "yes" } else { "no" }).into());
    row
}

/// The cells of [`outcome_columns`] for a flight that failed.
pub(crate) fn failed_cells(chutes: usize) -> Vec<crate::table::Cell> {
    let mut row = vec![crate::table::Cell::from("failed")];
    row.resize(
        outcome_columns(&vec![String::new(); chutes]).len(),
        crate::table::Cell::Empty,
    );
    row
}

/// What the sweep and Monte-Carlo tables and figures use of one flown flight: the summary's
/// outcome numbers and the constraint evaluation. Serialisable, so that chunks of a study
/// can be checkpointed and merged (with serde_json's `float_roundtrip`, every number reads
/// back bit for bit).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Flown {
    pub impact_velocity: f64,
    pub descent_rate: f64,
    pub time_of_flight: f64,
    pub range: f64,
    /// The landing point: `x` along the release track and `y` to its right (m), the
    /// Monte Carlo's footprint (16 bytes per sample).
    pub downrange: f64,
    pub crossrange: f64,
    pub horizontal_velocity: f64,
    /// Per parachute, in the model's order.
    pub peak_loads: Vec<Option<f64>>,
    pub peak_load_factor: f64,
    pub feasible: bool,
    /// Every constraint row of the evaluation: (name, satisfied); the names are the
    /// evaluation's, shared (not copied).
    pub constraints: Vec<(paradyn_design::Name, bool)>,
}

impl Flown {
    pub fn new(s: &paradyn_sim::Summary, e: &paradyn_design::Evaluation) -> Self {
        Self {
            impact_velocity: s.impact.velocity,
            descent_rate: s.impact.descent_rate,
            time_of_flight: s.impact.time,
            range: s.impact.downrange,
            downrange: s.impact.downrange,
            crossrange: s.impact.crossrange,
            horizontal_velocity: s.impact.horizontal_velocity,
            peak_loads: s.parachutes.iter().map(|p| p.peak_load).collect(),
            peak_load_factor: s.peak_load_factor,
            feasible: e.feasible,
            constraints: e.values.iter().map(|v| (v.name.clone(), v.satisfied)).collect(),
        }
    }

    /// Names of the violated constraints.
    pub fn violated(&self) -> Vec<&str> {
        self.constraints
            .iter()
            .filter(|(_, ok)| !ok)
            .map(|(n, _)| n.as_str())
            .collect()
    }
}

/// The designer's evaluator of a study's model and limits: how sweeps and Monte Carlos fly
/// their variants.
pub(crate) fn evaluator(st: &Study) -> crate::Result<paradyn_design::Evaluator<'_>> {
    paradyn_design::Evaluator::new(&st.model, &st.limits)
        .map_err(|e| crate::spec::designer_error(&st.name, e))
}

/// The text kept for a variant that failed (a sample's or a grid point's `error` cell): a
/// failed flight's simulator message alone (the row names the variant), else the designer's
/// message (a rejected value names its setting).
pub(crate) fn failure_text(e: paradyn_design::DesignError) -> String {
    match e {
        paradyn_design::DesignError::Flight { source, .. } => source.to_string(),
        other => other.to_string(),
    }
}

/// Flights per checkpointed chunk of a sweep or Monte Carlo.
pub const CHUNK: u64 = 1000;

/// Where a long study keeps its finished chunks (the binary stores them in the output
/// directory; this crate opens no file). Keys are short file-name-safe strings; the bytes are
/// a chunk's binary form ([`codec`]).
pub trait Checkpoints: Sync {
    /// The bytes stored for `study` under `key`, if any.
    fn load(&self, study: &str, key: &str) -> Option<Vec<u8>>;
    /// Store `bytes` for `study` under `key` atomically (a failure is the store's to report).
    fn store(&self, study: &str, key: &str, bytes: &[u8]);
}

/// Where a study streams a long table (a Monte Carlo's samples table) as CSV text while it
/// runs, instead of keeping its rows: the binary stages it as a file beside the stored study
/// (this crate opens no file). A table streamed this way is returned with
/// [`Table::streamed`] set and without its rows (the report links the stored file).
pub trait TableSink: Sync {
    /// Begin table `table` of `study`; its CSV text follows through the stream. A sink that
    /// cannot store it reports that itself (as [`Checkpoints::store`] does).
    fn open(&self, study: &str, table: &str) -> Box<dyn TableStream + '_>;
}

/// The CSV text of one streamed table: dropped without [`TableStream::finish`] (the study
/// failed), it leaves nothing.
pub trait TableStream: Send {
    /// Append CSV text (whole records).
    fn append(&mut self, csv: &[u8]);
    /// The table is complete: store it.
    fn finish(self: Box<Self>);
}

/// A contiguous range `start..end` of a study's items (samples, grid points), with the digest
/// of the study it belongs to: the unit of checkpointing and of distributed shards.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Chunk<T> {
    pub format_version: u32,
    /// The study's [`digest`]: a chunk of another study, batch or tool version is not used.
    pub digest: String,
    pub start: u64,
    pub end: u64,
    pub items: Vec<T>,
}

impl<T> Chunk<T> {
    /// Whether this chunk is `start..end` of the study with `digest`, complete.
    pub fn is(&self, digest: &str, start: u64, end: u64) -> bool {
        self.format_version == FORMAT_VERSION
            && self.digest == digest
            && self.start == start
            && self.end == end
            && self.items.len() as u64 == end - start
    }
}

/// Put parts of `0..n` in order and check they cover it exactly once, all of one study.
pub fn tile<T>(mut parts: Vec<Chunk<T>>, n: u64) -> crate::Result<(String, Vec<T>)> {
    parts.sort_by_key(|p| p.start);
    let digest = match parts.first() {
        Some(p) => p.digest.clone(),
        None => return Err(crate::Error::invalid("parts", "no parts to merge")),
    };
    let mut next = 0;
    let mut items = Vec::with_capacity(n as usize);
    for p in parts {
        if p.digest != digest {
            return Err(crate::Error::invalid(
                "parts",
                format!(
                    "part {}..{} belongs to another study (digest {}, the first part's is {digest})",
                    p.start, p.end, p.digest
                ),
            ));
        }
        if p.format_version != FORMAT_VERSION || p.items.len() as u64 != p.end.saturating_sub(p.start) {
            return Err(crate::Error::invalid(
                "parts",
                format!("part {}..{} is incomplete or of another format", p.start, p.end),
            ));
        }
        if p.start != next {
            return Err(crate::Error::invalid(
                "parts",
                if p.start < next {
                    format!("part {}..{} overlaps samples before {next}", p.start, p.end)
                } else {
                    format!("samples {next}..{} are missing", p.start)
                },
            ));
        }
        next = p.end;
        items.extend(p.items);
    }
    if next != n {
        return Err(crate::Error::invalid(
            "parts",
            format!("samples {next}..{n} are missing"),
        ));
    }
    Ok((digest, items))
}

/// Items `0..n` of a study, chunk by chunk, each chunk's items handed to `sink` in order
/// (`0..CHUNK` first; only one chunk is alive at a time): a chunk stored under `tag` in
/// `hooks.checkpoints` for this study's `digest` is read back, any other is computed (`f` on
/// every index, in parallel) and stored in its binary form ([`codec`]; it reads back bit for
/// bit, so the result does not depend on which chunks were stored). `work` is the progress
/// reported per item of a reused chunk (`f` reports its own).
///
/// Chunks are stored by a writer thread while the next chunk is computed (writing a
/// checkpoint can take as long as a chunk's flights on a busy disk); the writer has finished
/// before this returns.
#[allow(clippy::too_many_arguments)]
pub(crate) fn for_each_chunk<T, F>(
    study: &str,
    digest: &str,
    tag: &str,
    n: u64,
    work: u64,
    hooks: &Hooks<'_>,
    f: F,
    mut sink: impl FnMut(Vec<T>),
) where
    T: codec::Record + Send,
    F: Fn(u64) -> T + Sync,
{
    std::thread::scope(|scope| {
        let writer = hooks.checkpoints.map(|c| Writer::start(scope, c, study));
        let mut a = 0;
        while a < n {
            let b = (a + CHUNK).min(n);
            let key = format!("{tag}-{a:010}-{b:010}");
            let stored = hooks
                .checkpoints
                .and_then(|c| c.load(study, &key))
                .and_then(|bytes| codec::decode_chunk::<T>(&bytes))
                .filter(|c| c.is(digest, a, b));
            match stored {
                Some(c) => {
                    (hooks.progress)(work * (b - a));
                    sink(c.items);
                }
                None => {
                    let items: Vec<T> = (a..b).into_par_iter().map(&f).collect();
                    let chunk = Chunk {
                        format_version: FORMAT_VERSION,
                        digest: digest.to_string(),
                        start: a,
                        end: b,
                        items,
                    };
                    if let Some(w) = &writer {
                        w.store(key, &chunk);
                    }
                    sink(chunk.items);
                }
            }
            a = b;
        }
    });
}

/// The thread that stores a study's checkpoints while its next chunks are computed, one
/// chunk behind at most.
struct Writer {
    to: std::sync::mpsc::SyncSender<(String, Vec<u8>)>,
}

impl Writer {
    fn start<'s, 'e: 's>(
        scope: &'s std::thread::Scope<'s, 'e>,
        store: &'e dyn Checkpoints,
        study: &'e str,
    ) -> Self {
        let (to, from) = std::sync::mpsc::sync_channel::<(String, Vec<u8>)>(1);
        scope.spawn(move || {
            for (key, bytes) in from {
                store.store(study, &key, &bytes);
            }
        });
        Self { to }
    }

    /// Store `chunk` under `key` (waits while an earlier chunk is still queued).
    fn store<T: codec::Record>(&self, key: String, chunk: &Chunk<T>) {
        // The receiver lives until the sender is dropped: sending cannot fail.
        let _ = self.to.send((key, codec::encode_chunk(chunk)));
    }
}

/// What a study function returns before the bookkeeping.
#[derive(Debug, Default)]
pub struct Output {
    pub summary: Value,
    pub findings: Vec<String>,
    pub tables: Vec<Table>,
    pub figures: Vec<Figure>,
    pub failed_items: usize,
    pub failure_examples: Vec<String>,
}

/// Progress and completion callbacks, called from worker threads.
pub struct Hooks<'a> {
    /// `n` units of work finished (flights, roughly).
    pub progress: &'a (dyn Fn(u64) + Sync),
    /// A study finished (not called for reused ones).
    pub done: &'a (dyn Fn(&StudyResult) + Sync),
    /// Where sweeps and Monte Carlos checkpoint their chunks (`None`: nowhere).
    pub checkpoints: Option<&'a dyn Checkpoints>,
    /// Where a Monte Carlo streams its samples table (`None`: the rows are kept in the
    /// returned table).
    pub tables: Option<&'a dyn TableSink>,
}

fn no_progress(_: u64) {}
fn no_report(_: &StudyResult) {}

impl Hooks<'static> {
    /// No progress, no callback per study, no checkpoints: for tests and library callers
    /// that only want the results.
    pub fn silent() -> Self {
        Hooks {
            progress: &no_progress,
            done: &no_report,
            checkpoints: None,
            tables: None,
        }
    }
}

/// 64-bit FNV-1a, as hex: a stable digest for `--resume` (not a security hash).
pub fn fnv1a(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.as_bytes() {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The digest of a study: changes whenever its inputs do.
pub fn digest(batch: &Batch, study: &Study, tool_version: &str) -> String {
    let _ = batch;
    let limits = serde_json::to_string(&study.limits).unwrap_or_default();
    let doc = serde_json::to_string(&study.doc).unwrap_or_default();
    let raw = serde_json::to_string(&study.raw).unwrap_or_default();
    fnv1a(&format!(
        "{FORMAT_VERSION}\u{1}{tool_version}\u{1}{limits}\u{1}{doc}\u{1}{raw}"
    ))
}

/// Work units of a study, for the progress bar.
pub fn work(study: &Study) -> u64 {
    match &study.kind {
        Kind::Flight(_) => 1,
        Kind::Sweep(s) => s.axes.iter().map(|a| a.values.len() as u64).product(),
        Kind::MonteCarlo(m) => m.samples as u64 * if m.min_height.is_some() { 2 } else { 1 },
        Kind::MinAltitude(_)
        | Kind::LatestOpening(_)
        | Kind::Optimize(_)
        | Kind::Sensitivity(_)
        | Kind::RobustOptimize(_) => 1,
    }
}

/// Run every study of `batch` (in parallel), reusing the `previous` results whose digest
/// matches and that succeeded. Results come back in the batch's order.
pub fn run_batch(
    batch: &Batch,
    previous: &[StudyResult],
    tool_version: &str,
    hooks: &Hooks<'_>,
) -> Vec<StudyResult> {
    batch
        .studies
        .par_iter()
        .map(|st| {
            let d = digest(batch, st, tool_version);
            if let Some(p) = previous
                .iter()
                .find(|p| p.name == st.name && p.digest == d && p.status == Status::Ok)
            {
                (hooks.progress)(work(st));
                return p.clone();
            }
            let r = run_study(batch, st, d, hooks);
            (hooks.done)(&r);
            r
        })
        .collect()
}

fn run_study(batch: &Batch, st: &Study, digest: String, hooks: &Hooks<'_>) -> StudyResult {
    let t0 = Instant::now();
    let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match &st.kind {
        Kind::Flight(f) => flight::run(batch, st, f, hooks),
        Kind::Sweep(s) => sweep::run(st, s, &digest, hooks),
        Kind::MonteCarlo(m) => monte_carlo::run(st, m, &digest, hooks),
        Kind::MinAltitude(_)
        | Kind::LatestOpening(_)
        | Kind::Optimize(_)
        | Kind::Sensitivity(_)
        | Kind::RobustOptimize(_) => design::run(st, hooks),
    }));
    let out = match out {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            Err(crate::Error::failed(
                &st.name,
                format!("internal error (a bug: please report): {msg}"),
            ))
        }
    };
    let elapsed_s = t0.elapsed().as_secs_f64();
    match out {
        Ok(o) => StudyResult {
            format_version: FORMAT_VERSION,
            name: st.name.clone(),
            kind: st.kind.name().to_string(),
            digest,
            status: Status::Ok,
            error: None,
            elapsed_s,
            summary: o.summary,
            findings: o.findings,
            tables: o.tables,
            figures: o.figures,
            failed_items: o.failed_items,
            failure_examples: o.failure_examples,
        },
        Err(e) => StudyResult {
            format_version: FORMAT_VERSION,
            name: st.name.clone(),
            kind: st.kind.name().to_string(),
            digest,
            status: Status::Failed,
            error: Some(e.to_string()),
            elapsed_s,
            summary: Value::Null,
            findings: Vec::new(),
            tables: Vec::new(),
            figures: Vec::new(),
            failed_items: 0,
            failure_examples: Vec::new(),
        },
    }
}

/// Read a stored study back (for `--resume`).
pub fn parse_stored(name: &str, text: &str) -> crate::Result<StudyResult> {
    let r: StudyResult = serde_json::from_str(text).map_err(|e| crate::Error::Stored {
        name: name.to_string(),
        message: e.to_string(),
    })?;
    if r.format_version != FORMAT_VERSION {
        return Err(crate::Error::Stored {
            name: name.to_string(),
            message: format!(
                "format version {} (this tool writes {FORMAT_VERSION})",
                r.format_version
            ),
        });
    }
    Ok(r)
}

/// A short name for a constraint to use in column names: `impact_velocity`, `opening_load_drag`.
pub fn slug(s: &str) -> String {
    let mut o = String::new();
    for c in s.chars() {
        if c.is_ascii_alphanumeric() {
            o.push(c.to_ascii_lowercase());
        } else if !o.ends_with('_') && !o.is_empty() {
            o.push('_');
        }
    }
    o.trim_end_matches('_').to_string()
}

/// Keep a few evenly spread points of a long series (first and last kept), for figures.
pub fn thin<T: Clone>(v: &[T], max: usize) -> Vec<T> {
    if v.len() <= max || max < 2 {
        return v.to_vec();
    }
    (0..max)
        .map(|i| v[i * (v.len() - 1) / (max - 1)].clone())
        .collect()
}
