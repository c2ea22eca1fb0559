//! `paradyn fit` (placeholder until the fit command lands).
use std::process::ExitCode;

use crate::error::{CliError, Result};

/// Fit filling constants A, B, C to wind-tunnel records.
#[derive(Debug, clap::Args)]
pub struct FitCommand {
    /// The wind-tunnel CSV.
    pub csv: std::path::PathBuf,
}

pub fn run(_c: &FitCommand) -> Result<ExitCode> {
    Err(CliError::failed("fit: not yet built"))
}
