//! `paradyn batch` tests.
