//! The designer (being built).
