//! `paradyn batch`: run a design-review batch and write its report.
//!
//! Files: every study is stored in `OUT/studies/NAME.json` as soon as it finishes, then the
//! report files are (re)generated. Every file is written to a temporary name in its directory
//! and renamed into place ([`files::write_atomic`]), so an interrupted run (Ctrl-C, SIGTERM, a
//! full disk) leaves finished studies intact and neither a half-written nor a temporary file;
//! `--resume` reuses the stored studies whose inputs are unchanged.
//!
//! The output directory belongs to one run at a time and to one batch file:
//! - `OUT/.paradyn-batch.lock` is locked (`flock`) for the whole run and holds the pid; a
//!   second run into the same directory exits 2 naming that pid. It is removed at the end
//!   (after `kill -9` it stays, unlocked, and the next run takes it over).
//! - `OUT/.paradyn-batch.json` (the [`Manifest`]) is written when the run starts: the batch
//!   file's canonical path and its FNV-1a digest. `--resume` continues only in a directory
//!   whose manifest names this batch file (by path, or by content when the file was moved);
//!   any other non-empty directory is refused before anything in it is touched.
//!
//! Checkpoints of unfinished studies (issue 8, item 14) belong under `OUT/studies/` (e.g.
//! `OUT/studies/NAME.chunks/`), written with [`files::replace_unsynced`] while the lock is held:
//! `--resume` keeps everything there, and a run without `--resume` starts in an empty directory.
use std::fs;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;

use paradyn_report::study::{self, StudyResult};
use paradyn_report::{Batch, BatchFile, Hooks, Report, RunInfo, Status};

use crate::error::{CliError, Result};
use crate::{files, output};

/// Run the studies of a batch file and write a design-review report into a directory.
#[derive(Debug, clap::Args)]
pub struct BatchCommand {
    /// The batch file (JSON): base scenario, overrides, limits and studies.
    pub config: PathBuf,
    /// Output directory: new or empty, or a previous run of this batch with --resume.
    #[arg(long)]
    pub out: PathBuf,
    /// Worker threads (default: every core). The results do not depend on it.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Reuse the studies already finished in --out (those whose inputs are unchanged).
    #[arg(long)]
    pub resume: bool,
    /// Exit 1 when a study, a sample or a sweep point failed, and 3 when a requirement is not
    /// met (a limit broken at the nominal design, a probability target no height reaches);
    /// default: both are recorded in the report's verdict and the exit code is 0.
    #[arg(long)]
    pub strict: bool,
}

/// Write `contents` to `path` atomically; a failure is exit 2 (the output cannot be written).
fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    fs::create_dir_all(dir).map_err(|e| files::output_error(dir, "create the directory", &e))?;
    files::write_atomic(path, contents, None).map_err(|e| files::output_error(path, "write", &e))
}

/// The lock file of a batch output directory.
const LOCK_FILE: &str = ".paradyn-batch.lock";
/// The manifest of a batch output directory.
const MANIFEST_FILE: &str = ".paradyn-batch.json";
/// What the manifest's `format` says.
const MANIFEST_FORMAT: &str = "paradyn-batch-run";

/// `OUT/.paradyn-batch.json`: which batch file this directory is a run of.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    /// Always [`MANIFEST_FORMAT`].
    format: String,
    /// The version of paradyn that started the run.
    tool_version: String,
    /// The batch file's canonical path.
    batch_file: String,
    /// FNV-1a of the batch file's text (finds a moved batch file).
    batch_fnv1a: String,
}

/// The output directory of a run, locked for as long as this lives.
struct RunDir {
    _lock: files::DirLock,
}

/// What may already be in `out` for this run: nothing (or only a stale lock file), or, with
/// `--resume`, an earlier run of this batch file. Only reads.
fn check_contents(out: &Path, resume: bool, this: &Manifest) -> Result<()> {
    let entries = fs::read_dir(out)
        .map_err(|e| CliError::input(format!("--out {}: cannot read: {e}", out.display())))?;
    // Bounded by the directory; only the first few names are looked at.
    let mut names = Vec::new();
    for e in entries.take(64) {
        let e = e.map_err(|e| CliError::input(format!("--out {}: cannot read: {e}", out.display())))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if name != LOCK_FILE {
            names.push(name);
        }
    }
    if names.is_empty() {
        return Ok(());
    }
    if !resume {
        return Err(CliError::input(format!(
            "--out {}: directory is not empty (choose a new or empty directory, or pass --resume to continue a run)",
            out.display()
        )));
    }
    let mpath = out.join(MANIFEST_FILE);
    let refuse = |why: String| {
        CliError::input(format!(
            "--out {}: {why}; --resume continues only a run of this batch file, nothing was changed",
            out.display()
        ))
    };
    let text = match fs::read_to_string(&mpath) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(refuse(format!(
                "is not a paradyn batch run (it has no {MANIFEST_FILE})"
            )))
        }
        Err(e) => return Err(refuse(format!("cannot read {}: {e}", mpath.display()))),
    };
    let m: Manifest = serde_json::from_str(&text)
        .ok()
        .filter(|m: &Manifest| m.format == MANIFEST_FORMAT)
        .ok_or_else(|| refuse(format!("{} is not a paradyn batch manifest", mpath.display())))?;
    if m.batch_file != this.batch_file && m.batch_fnv1a != this.batch_fnv1a {
        return Err(refuse(format!(
            "is a run of another batch file, {}",
            m.batch_file
        )));
    }
    Ok(())
}

/// Remove temporary files left by a killed run (`kill -9`): only the lock holder writes in
/// the directory, so every such name is stale. Bounded depth.
fn remove_stale_temporaries(dir: &Path, depth: usize) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        match e.file_type() {
            Ok(t) if t.is_dir() && depth > 0 => remove_stale_temporaries(&p, depth - 1),
            Ok(t) if t.is_file() && files::is_temp_name(&name) => {
                let _ = fs::remove_file(&p);
            }
            _ => {}
        }
    }
}

/// Take `--out` for this run: checked (new, empty, or with `--resume` a run of this batch
/// file), locked, the manifest written, `studies/` created. A refusal touches nothing.
fn open_run_dir(out: &Path, resume: bool, this: &Manifest) -> Result<RunDir> {
    files::check_out_path(out)?;
    let held = |pid: Option<u32>| {
        CliError::input(format!(
            "--out {}: another paradyn batch run is writing there ({}; lock file {})",
            out.display(),
            pid.map_or_else(|| "pid unknown".to_string(), |p| format!("pid {p}")),
            out.join(LOCK_FILE).display()
        ))
    };
    let lock_path = out.join(LOCK_FILE);
    let lock_existed = lock_path.exists();
    if out.exists() {
        if !lock_path.exists() {
            // A user's directory must not get even a lock file when it is refused.
            check_contents(out, resume, this)?;
        }
    } else {
        fs::create_dir_all(out).map_err(|e| files::output_error(out, "create the directory", &e))?;
    }
    let mut lock = files::DirLock::try_acquire(&lock_path, true).map_err(|e| match e {
        files::LockError::Held(pid) => held(pid),
        files::LockError::Io(e) => files::output_error(&lock_path, "create the lock file", &e),
    })?;
    // Under the lock: the authoritative check (another run may have finished meanwhile).
    if let Err(e) = check_contents(out, resume, this) {
        if !lock_existed {
            lock.discard();
        }
        return Err(e);
    }
    lock.write_pid()
        .map_err(|e| files::output_error(&lock_path, "write the lock file", &e))?;
    remove_stale_temporaries(out, 3);
    let manifest = serde_json::to_vec_pretty(this).map_err(|e| CliError::failed(e.to_string()))?;
    write_atomic(&out.join(MANIFEST_FILE), &manifest)?;
    fs::create_dir_all(out.join("studies"))
        .map_err(|e| files::output_error(&out.join("studies"), "create the directory", &e))?;
    Ok(RunDir { _lock: lock })
}

// --- Checkpoints of long studies (issue 8 item 14) -------------------------------------
/// Chunks of the sweeps and Monte Carlos, in `OUT/studies/NAME.chunks/KEY.bin` (their binary
/// form, `paradyn_report::study::codec`), each written
/// by [`files::replace_unsynced`] (temporary file, rename); removed once the study is stored.
struct ChunkDir<'a> {
    studies: &'a Path,
    errors: &'a Mutex<Vec<CliError>>,
}

impl ChunkDir<'_> {
    fn dir(&self, study: &str) -> PathBuf {
        self.studies.join(format!("{study}.chunks"))
    }
}

impl study::Checkpoints for ChunkDir<'_> {
    fn load(&self, study: &str, key: &str) -> Option<Vec<u8>> {
        fs::read(self.dir(study).join(format!("{key}.bin"))).ok()
    }

    fn store(&self, study: &str, key: &str, bytes: &[u8]) {
        // Atomic and signal-safe like every other output of the run, but not fsynced: a chunk
        // is used only when it reads back whole (`Chunk::is`), and an fsync per chunk cost
        // more than the chunk's flights on a busy disk (issue 12).
        let path = self.dir(study).join(format!("{key}.bin"));
        let res = fs::create_dir_all(self.dir(study))
            .map_err(|e| files::output_error(&self.dir(study), "create the directory", &e))
            .and_then(|()| {
                files::replace_unsynced(&path, bytes).map_err(|e| files::output_error(&path, "write", &e))
            });
        if let Err(e) = res {
            if let Ok(mut w) = self.errors.lock() {
                w.push(e);
            }
        }
    }
}

// --- Streamed tables (issue 12 item 6) ---------------------------------------------------
/// The tables the studies stream while they run (a Monte Carlo's samples table), each in
/// `OUT/studies/TABLE.csv`: staged while its study runs ([`files::StagedWriter`]: nothing is
/// left after an error, a failed study or a signal), renamed into place once the study has
/// succeeded (before the study itself is stored); the report's `data/TABLE.csv` is a link of
/// it ([`files::link_atomic`]). Write errors are collected like the checkpoints'.
struct TableFiles<'a> {
    studies: &'a Path,
    errors: &'a Mutex<Vec<CliError>>,
}

/// Where a streamed table is stored.
fn stored_table(studies: &Path, table: &str) -> PathBuf {
    studies.join(format!("{table}.csv"))
}

/// One streamed table on its way to `target`; `file` is dropped (and the table not stored)
/// at the first write error, which is recorded.
struct TableFile<'a> {
    file: Option<files::StagedWriter>,
    target: PathBuf,
    errors: &'a Mutex<Vec<CliError>>,
}

impl TableFile<'_> {
    fn record(&mut self, action: &str, e: &std::io::Error) {
        self.file = None;
        if let Ok(mut w) = self.errors.lock() {
            w.push(files::output_error(&self.target, action, e));
        }
    }
}

impl study::TableStream for TableFile<'_> {
    fn append(&mut self, csv: &[u8]) {
        if let Some(Err(e)) = self.file.as_mut().map(|f| f.write(csv)) {
            self.record("write", &e);
        }
    }

    fn finish(mut self: Box<Self>) {
        if let Some(Err(e)) = self.file.take().map(|f| f.commit(&self.target)) {
            self.record("write", &e);
        }
    }
}

impl study::TableSink for TableFiles<'_> {
    fn open(&self, _study: &str, table: &str) -> Box<dyn study::TableStream + '_> {
        let mut t = TableFile {
            file: None,
            target: stored_table(self.studies, table),
            errors: self.errors,
        };
        match files::StagedWriter::create(&t.target) {
            Ok(f) => t.file = Some(f),
            Err(e) => t.record("create", &e),
        }
        Box::new(t)
    }
}

/// Put the streamed tables of the report in place: links of their stored files.
fn link_tables(out: &Path, report: &Report) -> Result<()> {
    for l in &report.linked {
        let target = out.join(&l.name);
        let dir = target.parent().unwrap_or(out);
        fs::create_dir_all(dir).map_err(|e| files::output_error(dir, "create the directory", &e))?;
        files::link_atomic(&stored_table(&out.join("studies"), &l.table), &target)
            .map_err(|e| files::output_error(&target, "write", &e))?;
    }
    Ok(())
}
// ---------------------------------------------------------------------------------------

fn lib_err(file: &Path, e: paradyn_report::Error) -> CliError {
    if e.is_input() {
        CliError::input(format!("{}: {e}", file.display()))
    } else {
        CliError::failed(format!("{}: {e}", file.display()))
    }
}

/// The stored studies of a previous run, for the studies of this batch.
fn stored(out: &Path, batch: &Batch) -> Vec<StudyResult> {
    let mut v = Vec::new();
    for st in &batch.studies {
        let p = out.join("studies").join(format!("{}.json", st.name));
        let Ok(text) = fs::read_to_string(&p) else {
            continue;
        };
        match study::parse_stored(&st.name, &text) {
            Ok(r) => match r
                .tables
                .iter()
                .find(|t| t.streamed.is_some() && !stored_table(&out.join("studies"), &t.name).is_file())
            {
                Some(t) => eprintln!(
                    "warning: {}: its table {} is missing; running it again",
                    p.display(),
                    stored_table(&out.join("studies"), &t.name).display()
                ),
                None => v.push(r),
            },
            Err(e) => eprintln!("warning: {}: {e}; running it again", p.display()),
        }
    }
    v
}

/// The stderr line of a finished study when stderr is not a terminal: name, status, time.
fn progress_line(r: &StudyResult, reused: bool) -> String {
    let status = match r.status {
        Status::Ok if r.failed_items > 0 => format!("ok ({} items failed)", r.failed_items),
        Status::Ok => "ok".to_string(),
        Status::Failed => "FAILED".to_string(),
    };
    format!(
        "batch: study {} ({}) {status}{} in {:.2} s",
        r.name,
        r.kind,
        if reused { ", reused" } else { "" },
        r.elapsed_s
    )
}

/// This run's manifest: the tool, the batch file's canonical path and its FNV-1a digest
/// (what `--resume` checks against the output directory's).
fn manifest(c: &BatchCommand, batch_text: &str) -> Manifest {
    Manifest {
        format: MANIFEST_FORMAT.to_string(),
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        batch_file: fs::canonicalize(&c.config)
            .unwrap_or_else(|_| c.config.clone())
            .display()
            .to_string(),
        batch_fnv1a: study::fnv1a(batch_text),
    }
}

pub fn run(c: &BatchCommand) -> Result<ExitCode> {
    let (batch_text, scenario_path, scenario_text, batch) = load(c)?;
    if c.jobs == Some(0) {
        return Err(CliError::input("--jobs: must be at least 1"));
    }
    let run_dir = open_run_dir(&c.out, c.resume, &manifest(c, &batch_text))?;
    let previous = if c.resume {
        stored(&c.out, &batch)
    } else {
        Vec::new()
    };
    let version = env!("CARGO_PKG_VERSION");

    let total: u64 = batch.studies.iter().map(study::work).sum();
    let terminal = std::io::stderr().is_terminal();
    let bar = progress_bar(total, terminal);
    let write_errors: Mutex<Vec<CliError>> = Mutex::new(Vec::new());
    let studies_dir = c.out.join("studies");
    // A hidden bar (no terminal) shows nothing: its count is not kept either (about 760
    // instructions per flight of a Monte Carlo, issue 12).
    let progress = |n: u64| {
        if terminal {
            bar.inc(n);
        }
    };
    let done = |r: &StudyResult| {
        let res = serde_json::to_vec(r)
            .map_err(|e| CliError::failed(e.to_string()))
            .and_then(|bytes| write_atomic(&studies_dir.join(format!("{}.json", r.name)), &bytes));
        match res {
            // The study is stored: its checkpoints are no longer needed.
            Ok(()) => {
                let _ = fs::remove_dir_all(studies_dir.join(format!("{}.chunks", r.name)));
            }
            Err(e) => {
                if let Ok(mut w) = write_errors.lock() {
                    w.push(e);
                }
            }
        }
        bar.set_message(format!("{} done", r.name));
        if !terminal {
            // No progress bar without a terminal: one line per finished study, for CI logs.
            eprintln!("{}", progress_line(r, false));
        }
    };
    let chunks = ChunkDir {
        studies: &studies_dir,
        errors: &write_errors,
    };
    let tables = TableFiles {
        studies: &studies_dir,
        errors: &write_errors,
    };
    let hooks = Hooks {
        progress: &progress,
        done: &done,
        checkpoints: Some(&chunks),
        tables: Some(&tables),
    };
    let results = paradyn_report::with_jobs(c.jobs, || {
        paradyn_report::run_batch(&batch, &previous, version, &hooks)
    })
    .map_err(|e| lib_err(&c.config, e))?;
    bar.finish_and_clear();
    if !terminal {
        for r in &results {
            if previous.iter().any(|p| p.digest == r.digest && p.name == r.name) {
                eprintln!("{}", progress_line(r, true));
            }
        }
    }
    stored_ok(write_errors)?;

    let info = RunInfo {
        tool_version: version.to_string(),
        batch_path: c.config.display().to_string(),
        batch_text,
        scenario_path: scenario_path.display().to_string(),
        scenario_text,
        command: std::env::args().collect::<Vec<_>>().join(" "),
    };
    let report = paradyn_report::build(&batch, &results, &info);
    for f in &report.files {
        write_atomic(&c.out.join(&f.name), &f.contents)?;
    }
    link_tables(&c.out, &report)?;

    let (mut text, any_failure) = summary(&results, &previous, &report);
    let v = &report.verdict;
    text.push_str(&format!("report: {}\n", c.out.join("report.html").display()));
    drop(run_dir);
    output::print(&text)?;
    if any_failure && c.strict {
        return Ok(ExitCode::from(1));
    }
    if !v.requirements_met && c.strict {
        return Ok(ExitCode::from(3));
    }
    Ok(ExitCode::SUCCESS)
}

/// Read and resolve the batch file and its scenario: the batch text, the scenario's path and
/// text, and the resolved batch.
fn load(c: &BatchCommand) -> Result<(String, PathBuf, String, Batch)> {
    let batch_text = fs::read_to_string(&c.config)
        .map_err(|e| CliError::input(format!("{}: cannot read the batch file: {e}", c.config.display())))?;
    let file = BatchFile::parse(&batch_text).map_err(|e| lib_err(&c.config, e))?;
    let base_dir = c.config.parent().unwrap_or(Path::new(""));
    let scenario_path = base_dir.join(&file.scenario);
    let scenario_text = fs::read_to_string(&scenario_path).map_err(|e| {
        CliError::input(format!(
            "{}: scenario: cannot read {}: {e}",
            c.config.display(),
            scenario_path.display()
        ))
    })?;
    let batch = Batch::resolve(&file, &scenario_text, &scenario_path.display().to_string())
        .map_err(|e| lib_err(&c.config, e))?;
    Ok((batch_text, scenario_path, scenario_text, batch))
}

/// The progress bar over `total` flights: drawn on a terminal, hidden otherwise.
fn progress_bar(total: u64, terminal: bool) -> indicatif::ProgressBar {
    if terminal {
        let pb = indicatif::ProgressBar::new(total);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} flights ({eta} left) {msg}",
        ) {
            pb.set_style(style);
        }
        pb
    } else {
        indicatif::ProgressBar::hidden()
    }
}

/// A study that could not be stored is an output that cannot be written: exit 2 like every
/// other write failure.
fn stored_ok(write_errors: Mutex<Vec<CliError>>) -> Result<()> {
    let first_write_error = write_errors
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .into_iter()
        .next();
    match first_write_error {
        Some(CliError::Input(m)) => Err(CliError::input(format!("storing a finished study: {m}"))),
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// One line per study (its status and first finding) and the verdict; whether any study or
/// item failed.
fn summary(results: &[StudyResult], previous: &[StudyResult], report: &Report) -> (String, bool) {
    let mut text = String::new();
    let mut any_failure = !report.figure_errors.is_empty();
    for r in results {
        let reused = previous.iter().any(|p| p.digest == r.digest && p.name == r.name);
        match r.status {
            Status::Ok => {
                text.push_str(&format!(
                    "{:<20} {:<15} ok{}{}\n",
                    r.name,
                    r.kind,
                    if reused { " (reused)" } else { "" },
                    if r.failed_items > 0 {
                        format!(", {} items failed", r.failed_items)
                    } else {
                        String::new()
                    }
                ));
                if let Some(f) = r.findings.first() {
                    text.push_str(&format!("    {f}\n"));
                }
                any_failure |= r.failed_items > 0;
            }
            Status::Failed => {
                any_failure = true;
                text.push_str(&format!(
                    "{:<20} {:<15} FAILED: {}\n",
                    r.name,
                    r.kind,
                    r.error.clone().unwrap_or_default()
                ));
            }
        }
    }
    let v = &report.verdict;
    text.push_str(&format!("verdict: {}\n", v.result.word()));
    for f in &v.findings {
        text.push_str(&format!("    {f}\n"));
    }
    (text, any_failure)
}
