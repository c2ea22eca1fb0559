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

/// Refuse to write a result holding a NaN or an infinity: serde_json would print it as `null`
/// (indistinguishable from "no value") and a CSV as `NaN`/`inf`. Such a value is a failed
/// computation, not an answer: exit 1 naming the field (`parachutes[1].peak_load`).
pub fn check_finite<T: serde::Serialize + ?Sized>(value: &T, what: &str) -> Result<()> {
    paradyn_sim::finite::check(value)
        .map_err(|e| CliError::failed(format!("{what}: {e}; nothing was written")))
}

/// The JSON text of `value` (pretty), after [`check_finite`].
pub fn finite_json<T: serde::Serialize + ?Sized>(value: &T, what: &str) -> Result<String> {
    check_finite(value, what)?;
    serde_json::to_string_pretty(value).map_err(|e| CliError::failed(format!("{what}: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Serialize)]
    struct Row {
        name: &'static str,
        peak: Option<f64>,
        values: Vec<f64>,
    }

    #[test]
    fn non_finite_values_are_found_with_their_path() {
        let ok = vec![Row {
            name: "a",
            peak: None,
            values: vec![1.0, 2.0],
        }];
        check_finite(&ok, "summary").unwrap();
        let bad = vec![
            Row {
                name: "a",
                peak: Some(1.0),
                values: vec![],
            },
            Row {
                name: "b",
                peak: Some(3.0),
                values: vec![0.0, f64::NAN],
            },
        ];
        let e = check_finite(&bad, "summary").unwrap_err();
        assert_eq!(e.exit_code(), 1);
        assert!(e.to_string().contains("[1].values[1]"), "{e}");
        let inf = Row {
            name: "c",
            peak: Some(f64::INFINITY),
            values: vec![],
        };
        let e = finite_json(&inf, "summary").unwrap_err().to_string();
        assert!(e.contains("peak") && e.contains("inf"), "{e}");
        let mut map = std::collections::BTreeMap::new();
        map.insert("drag", f64::NEG_INFINITY);
        assert!(check_finite(&map, "x").unwrap_err().to_string().contains("drag"));
        // serde_json::Value numbers are always finite.
        check_finite(&serde_json::json!({"a": [1, 2.5, null]}), "x").unwrap();
    }
}
