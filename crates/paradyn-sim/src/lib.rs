//! paradyn-sim — the flight model of a parachute-retarded store.
//!
//! Pure: no files, no printing, no command line. A scenario comes in as JSON text or a
//! `serde_json::Value`, is validated once into a [`model::Model`], and is flown by
//! [`flight::fly`]. The physics is `shared/MODEL.md` (the paper's eqs. 1–14).
pub mod filling;
