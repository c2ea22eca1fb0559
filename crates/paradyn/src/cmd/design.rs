//! `paradyn design` (placeholder until it lands).
use std::process::ExitCode;

use crate::error::{CliError, Result};

/// Placeholder.
#[derive(Debug, clap::Args)]
pub struct DesignCommand {
    /// The input file.
    pub config: std::path::PathBuf,
}

pub fn run(_c: &DesignCommand) -> Result<ExitCode> {
    Err(CliError::failed("design: not yet built"))
}
