//! The `paradyn` command line: parses arguments, reads files, writes outputs, maps errors
//! to exit codes. All physics lives in the library crates. A terminating signal (Ctrl-C,
//! SIGTERM, SIGHUP) removes the run's staging files first (`files`).
mod cli;
mod cmd;
mod error;
mod files;
mod output;
mod scenario_file;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    if std::env::args_os().nth(1).is_some_and(|a| a == "design") {
        // Its thread pool and tables, built while the arguments and the scenario are read.
        cmd::design::start();
    }
    let args = match cli::Args::try_parse() {
        Ok(args) => args,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    // Ctrl-C, SIGTERM and SIGHUP remove this run's staging files before the process ends: the
    // handler is installed with the first staged path (`files::Staged::create`).
    match cmd::run(args) {
        Ok(code) => code,
        Err(e) => {
            if e.is_broken_pipe() {
                return ExitCode::SUCCESS;
            }
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
