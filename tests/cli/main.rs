//! CLI tests: one integration binary driving the real `paradyn` executable.
//! Each subcommand has its own module; `common` holds the `TestCommand` helper.
mod common;
mod fit;
mod simulate;
