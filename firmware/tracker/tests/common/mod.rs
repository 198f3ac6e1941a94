//! Helpers shared by the tracker's integration tests: the detection scoring harness
//! ([`eval`]) and the truth and pipeline set-ups ([`setup`]).
pub mod cover;
pub mod eval;
pub mod setup;
