//! `paradyn batch`: run a design-review batch and write its report.
//!
//! Files: every study is stored in `OUT/studies/NAME.json` as soon as it finishes, then the
//! report files are (re)generated. Every file is written to a temporary name in its directory
//! and renamed into place, so an interrupted run (Ctrl-C) leaves finished studies intact and
//! never a half-written file; `--resume` reuses the stored studies whose inputs are unchanged.
use std::fs;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;

use paradyn_report::study::{self, StudyResult};
use paradyn_report::{Batch, BatchFile, Hooks, RunInfo, Status};

use crate::error::{CliError, Result};
use crate::output;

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
    /// Exit 1 when a study, a sample or a sweep point failed (default: record and exit 0).
    #[arg(long)]
    pub strict: bool,
}

/// Write `contents` to `path` atomically: a temporary file in the same directory, then rename.
fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    fs::create_dir_all(dir).map_err(|e| CliError::failed(format!("cannot create {}: {e}", dir.display())))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "file".into());
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    fs::write(&tmp, contents)
        .map_err(|e| CliError::failed(format!("cannot write {}: {e}", tmp.display())))?;
    fs::rename(&tmp, path).map_err(|e| {
        let _ = fs::remove_file(&tmp);
        CliError::failed(format!("cannot move {} into place: {e}", path.display()))
    })
}

// --- Checkpoints of long studies (issue 8 item 14) -------------------------------------
/// Chunks of the sweeps and Monte Carlos, in `OUT/studies/NAME.chunks/KEY.json`, each written
/// to a temporary file, fsynced and renamed into place; removed once the study is stored.
struct ChunkDir<'a> {
    studies: &'a Path,
    errors: &'a Mutex<Vec<String>>,
}

impl ChunkDir<'_> {
    fn dir(&self, study: &str) -> PathBuf {
        self.studies.join(format!("{study}.chunks"))
    }
}

impl study::Checkpoints for ChunkDir<'_> {
    fn load(&self, study: &str, key: &str) -> Option<String> {
        fs::read_to_string(self.dir(study).join(format!("{key}.json"))).ok()
    }

    fn store(&self, study: &str, key: &str, text: &str) {
        use std::io::Write;
        let dir = self.dir(study);
        let path = dir.join(format!("{key}.json"));
        let tmp = dir.join(format!(".{key}.json.tmp-{}", std::process::id()));
        let res = fs::create_dir_all(&dir)
            .and_then(|_| {
                let mut f = fs::File::create(&tmp)?;
                f.write_all(text.as_bytes())?;
                f.sync_all()
            })
            .and_then(|_| fs::rename(&tmp, &path))
            .and_then(|_| fs::File::open(&dir)?.sync_all());
        if let Err(e) = res {
            let _ = fs::remove_file(&tmp);
            if let Ok(mut w) = self.errors.lock() {
                w.push(format!("cannot write checkpoint {}: {e}", path.display()));
            }
        }
    }
}
// ---------------------------------------------------------------------------------------

fn lib_err(file: &Path, e: paradyn_report::Error) -> CliError {
    if e.is_input() {
        CliError::input(format!("{}: {e}", file.display()))
    } else {
        CliError::failed(format!("{}: {e}", file.display()))
    }
}

/// Prepare `--out`: new or empty, or (with --resume) anything.
fn prepare_out(out: &Path, resume: bool) -> Result<()> {
    if out.exists() {
        if !out.is_dir() {
            return Err(CliError::input(format!(
                "--out {}: exists and is not a directory",
                out.display()
            )));
        }
        let non_empty = fs::read_dir(out)
            .map_err(|e| CliError::input(format!("--out {}: cannot read: {e}", out.display())))?
            .next()
            .is_some();
        if non_empty && !resume {
            return Err(CliError::input(format!(
                "--out {}: directory is not empty (choose a new or empty directory, or pass --resume to continue a run)",
                out.display()
            )));
        }
    }
    fs::create_dir_all(out.join("studies"))
        .map_err(|e| CliError::input(format!("--out {}: cannot create: {e}", out.display())))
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
            Ok(r) => v.push(r),
            Err(e) => eprintln!("warning: {}: {e}; running it again", p.display()),
        }
    }
    v
}

pub fn run(c: &BatchCommand) -> Result<ExitCode> {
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
    if c.jobs == Some(0) {
        return Err(CliError::input("--jobs: must be at least 1"));
    }
    prepare_out(&c.out, c.resume)?;
    let previous = if c.resume {
        stored(&c.out, &batch)
    } else {
        Vec::new()
    };
    let version = env!("CARGO_PKG_VERSION");

    let total: u64 = batch.studies.iter().map(study::work).sum();
    let bar = if std::io::stderr().is_terminal() {
        let pb = indicatif::ProgressBar::new(total);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} flights ({eta} left) {msg}",
        ) {
            pb.set_style(style);
        }
        pb
    } else {
        indicatif::ProgressBar::hidden()
    };
    let write_errors: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let studies_dir = c.out.join("studies");
    let progress = |n: u64| bar.inc(n);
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
                    w.push(e.to_string());
                }
            }
        }
        bar.set_message(format!("{} done", r.name));
    };
    let chunks = ChunkDir {
        studies: &studies_dir,
        errors: &write_errors,
    };
    let hooks = Hooks {
        progress: &progress,
        done: &done,
        checkpoints: Some(&chunks),
    };
    let results = paradyn_report::with_jobs(c.jobs, || {
        paradyn_report::run_batch(&batch, &previous, version, &hooks)
    })
    .map_err(|e| lib_err(&c.config, e))?;
    bar.finish_and_clear();
    if let Ok(w) = write_errors.lock() {
        if let Some(e) = w.first() {
            return Err(CliError::failed(format!("storing a finished study: {e}")));
        }
    }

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

    let mut text = String::new();
    let mut any_failure = !report.figure_errors.is_empty();
    for r in &results {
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
    text.push_str(&format!("report: {}\n", c.out.join("report.html").display()));
    output::print(&text)?;
    if any_failure && c.strict {
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
