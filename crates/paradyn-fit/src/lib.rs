//! Filling-constant fits (placeholder until the fit crate lands).
