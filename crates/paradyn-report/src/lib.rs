//! Design-review reports (being built).
