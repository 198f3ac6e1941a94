//! Helpers shared by the tracker's integration tests.
pub mod eval;
