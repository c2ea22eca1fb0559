//! `paradyn simulate` (being built).
use std::process::ExitCode;

use crate::error::{CliError, Result};

/// Fly one scenario.
#[derive(Debug, clap::Args)]
pub struct SimulateCommand {
    /// The scenario JSON.
    pub config: std::path::PathBuf,
}

pub fn run(_c: &SimulateCommand) -> Result<ExitCode> {
    Err(CliError::failed("simulate: not yet built"))
}
