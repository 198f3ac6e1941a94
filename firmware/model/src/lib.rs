//! What the board, the simulator and the host must agree on, each written once.
//!
//! - [`dictionary`]: the trax9 codes, their rotations and the nearest code to a word;
//! - [`tag`]: the printed tag's geometry (outer square, border, cells, slot, quiet zone) and
//!   its corner order;
//! - [`camera`]: the pinhole camera with OpenCV's five distortion coefficients: project,
//!   distort, undistort a point;
//! - [`rotation`]: rotation matrix <-> rotation vector (Rodrigues), planar angles;
//! - [`board`]: the board-tag IDs and the board frame's conversions;
//! - [`linalg`], [`real`]: the plain-array vectors and matrices and the float types
//!   (`f32`, `f64`) the rest is generic over.
//!
//! The tag itself is specified in docs/tag-spec.md. The crate is `no_std` without `alloc`
//! and depends on `libm` only, so the tracker on the board, the simulator and the PC host
//! can all link it.
#![cfg_attr(not(test), no_std)]
#![deny(unsafe_code)]
#![warn(missing_docs)]

#[cfg(feature = "layout")]
extern crate alloc;

pub mod board;
pub mod camera;
pub mod dictionary;
#[cfg(feature = "layout")]
pub mod layout;
pub mod linalg;
pub mod real;
pub mod rotation;
mod rules;
pub mod tag;

pub use board::{BoardIds, BoardOnTable};
pub use camera::CameraModel;
pub use dictionary::{DICTIONARY_LEN, FAMILY};
pub use real::Real;
