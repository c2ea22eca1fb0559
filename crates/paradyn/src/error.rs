//! The binary's error type and its exit codes.
//!
//! Exit codes: 0 success; 1 the computation itself failed (integrator, solver, time limit);
//! 2 bad usage or invalid input (file, field path and expectation in the message);
//! 3 a design search found no feasible design (an answer, not a crash).
use std::fmt;

/// Everything `paradyn` can fail with, by the exit code it maps to.
#[derive(Debug)]
pub enum CliError {
    /// Bad usage or invalid input: exit 2.
    Input(String),
    /// The computation failed: exit 1.
    Failed(String),
    /// No feasible design exists in the searched range: exit 3 (output was still written).
    Infeasible(String),
    /// Writing to stdout failed because the reader went away: exit 0 quietly.
    BrokenPipe,
}

impl CliError {
    pub fn input(msg: impl Into<String>) -> Self {
        Self::Input(msg.into())
    }
    pub fn failed(msg: impl Into<String>) -> Self {
        Self::Failed(msg.into())
    }
    pub fn exit_code(&self) -> u8 {
        match self {
            Self::Input(_) => 2,
            Self::Failed(_) => 1,
            Self::Infeasible(_) => 3,
            Self::BrokenPipe => 0,
        }
    }
    pub fn is_broken_pipe(&self) -> bool {
        matches!(self, Self::BrokenPipe)
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Input(m) | Self::Failed(m) | Self::Infeasible(m) => f.write_str(m),
            Self::BrokenPipe => f.write_str("broken pipe"),
        }
    }
}

impl std::error::Error for CliError {}

impl From<std::io::Error> for CliError {
    fn from(e: std::io::Error) -> Self {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            Self::BrokenPipe
        } else {
            Self::Failed(format!("I/O error: {e}"))
        }
    }
}

pub type Result<T> = std::result::Result<T, CliError>;
