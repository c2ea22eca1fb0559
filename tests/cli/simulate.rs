//! `paradyn simulate` tests.
