//! Output helpers shared by the subcommands: atomic output directories and stdout writes.
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{CliError, Result};
use crate::files::{self, Staged};

/// Text or JSON on stdout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Text,
    Json,
}

/// Print to stdout; a closed pipe becomes [`CliError::BrokenPipe`].
pub fn print(s: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(s.as_bytes())?;
    out.flush()?;
    Ok(())
}

/// An output directory that appears complete or not at all.
///
/// Files are written into a hidden staging directory beside the target
/// (`.NAME.partial-PID`, a [`Staged`] path: removed on error, on drop and on SIGINT/SIGTERM/
/// SIGHUP); [`OutDir::commit`] renames it onto the target (which must be new or empty).
/// [`OutDir::create`] runs before the computation: a symbolic link, `.`, a non-empty directory
/// or an unwritable place is refused then (exit 2), not after.
pub struct OutDir {
    target: PathBuf,
    staging: Staged,
}

impl OutDir {
    /// Check that `target` is new or an empty directory and create the staging directory.
    pub fn create(target: &Path) -> Result<Self> {
        files::check_out_path(target)?;
        if target.exists() {
            let mut entries = fs::read_dir(target)
                .map_err(|e| CliError::input(format!("--out {}: cannot read: {e}", target.display())))?;
            if entries.next().is_some() {
                return Err(CliError::input(format!(
                    "--out {}: directory is not empty (choose a new or empty directory)",
                    target.display()
                )));
            }
        }
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&parent).map_err(|e| files::output_error(&parent, "create the directory", &e))?;
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        let staging = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if staging.exists() {
            let _ = fs::remove_dir_all(&staging);
        }
        let (staging, ()) = Staged::create(staging, |p| fs::create_dir(p)).map_err(|e| {
            files::output_error(target, "create the output (staging) directory beside it", &e)
        })?;
        Ok(Self {
            target: target.to_path_buf(),
            staging,
        })
    }

    /// Write a whole file into the staging directory (subdirectories as needed), `fsync`ed.
    pub fn write(&self, name: &str, contents: &[u8]) -> Result<()> {
        self.staging.with(|dir| {
            let p = dir.join(name);
            let res = (|| {
                if let Some(d) = p.parent() {
                    fs::create_dir_all(d)?;
                }
                let mut f = fs::File::create(&p)?;
                f.write_all(contents)?;
                f.sync_all()
            })();
            res.map_err(|e| files::output_error(&self.target.join(name), "write", &e))
        })
    }

    /// Move everything into the target directory (a rename replaces an empty directory).
    pub fn commit(self) -> Result<()> {
        let Self { target, staging } = self;
        staging
            .persist(&target)
            .map_err(|e| files::output_error(&target, "move the output into place", &e))
    }
}
