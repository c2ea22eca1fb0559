//! One module per subcommand.
pub mod fit;
pub mod simulate;

use std::process::ExitCode;

use crate::cli::{Args, Command};
use crate::error::Result;

/// Run the chosen subcommand.
pub fn run(args: Args) -> Result<ExitCode> {
    match args.command {
        Command::Simulate(c) => simulate::run(&c),
        Command::Fit(c) => fit::run(&c),
    }
}
