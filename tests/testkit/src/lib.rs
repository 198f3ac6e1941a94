//! Test support shared by the workspace's tests: seeded generators, a counting global
//! allocator and small numeric helpers.
//!
//! Dev-only and dependency-free, so that any crate can dev-depend on it without a cycle:
//! helpers that need a workspace type (a simulator scene, a tracker detection) live in that
//! crate's own `tests/common` instead.
//!
//! - [`rng`]: the generators the tests draw their seeded data from, each under its
//!   algorithm's name, because a test's figures depend on the exact sequence;
//! - [`alloc`]: [`CountingAlloc`], a global allocator that counts allocations, per thread
//!   and in a switched region across threads;
//! - [`num`]: medians, angle differences, 3 x 3 products, quad centres, point distances.
#![deny(unsafe_code)]
#![deny(missing_docs)]

pub mod alloc;
pub mod num;
pub mod rng;

pub use alloc::CountingAlloc;
pub use rng::{XorShift32, XorShift64, XorShift64Star};
