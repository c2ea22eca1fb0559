//! `paradyn design` tests.
