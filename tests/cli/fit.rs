//! `paradyn fit` tests (to be written with the fit command).
