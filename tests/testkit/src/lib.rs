//! Test support shared by the workspace's tests: seeded generators for now.
//!
//! Dev-only and dependency-free, so that any crate can dev-depend on it without a cycle:
//! helpers that need a workspace type (a simulator scene, a tracker detection) live in that
//! crate's own `tests/common` instead.
//!
//! - [`rng`]: the generators the tests draw their seeded data from, each under its
//!   algorithm's name, because a test's figures depend on the exact sequence.
#![deny(unsafe_code)]

pub mod rng;

pub use rng::{XorShift32, XorShift64, XorShift64Star};
