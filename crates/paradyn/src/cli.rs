//! Command-line arguments (clap derive). The doc comments are the help text.
use clap::{Parser, Subcommand};

/// paradyn — design the recovery sequence of a parachute-retarded store.
///
/// Simulates the drop (canopy filling, added mass, opening loads, pyrotechnic impulses),
/// searches the minimum firing height and timer settings, fits filling constants to
/// wind-tunnel records and writes design-review reports.
#[derive(Debug, Parser)]
#[command(name = "paradyn", version, about, long_about = None)]
pub struct Args {
    #[command(subcommand)]
    pub command: Command,
}

// Parsed once per run: the size of the largest variant costs nothing worth boxing for.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Fly one scenario and print its summary (events, openings, loads, impact).
    Simulate(crate::cmd::simulate::SimulateCommand),
    /// Search the minimum firing height, the latest opening, or optimise the sequence.
    Design(crate::cmd::design::DesignCommand),
    /// Run a batch of studies and write a design-review report.
    Batch(crate::cmd::batch::BatchCommand),
    /// Fit the filling constants A, B, C to wind-tunnel records (CSV).
    Fit(crate::cmd::fit::FitCommand),
    /// Print the JSON Schema (draft 2020-12) of the scenario file, or of the batch file (--batch).
    Schema(crate::cmd::schema::SchemaCommand),
    /// Print a shell completion script, e.g. `paradyn completions bash > ~/.local/share/bash-completion/completions/paradyn`.
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
}
