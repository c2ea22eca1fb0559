//! `paradyn batch` (placeholder until it lands).
use std::process::ExitCode;

use crate::error::{CliError, Result};

/// Placeholder.
#[derive(Debug, clap::Args)]
pub struct BatchCommand {
    /// The input file.
    pub config: std::path::PathBuf,
}

pub fn run(_c: &BatchCommand) -> Result<ExitCode> {
    Err(CliError::failed("batch: not yet built"))
}
