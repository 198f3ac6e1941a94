//! What the board, the simulator and the host must agree on, each written once.
//!
//! - [`dictionary`]: the trax9 codes, their rotations and the nearest code to a word;
//! - [`tag`]: the printed tag's geometry (outer square, border, cells, slot, quiet zone) and
//!   its corner order;
//! - [`camera`]: the pinhole camera with OpenCV's five distortion coefficients: project,
//!   distort, undistort a point;
//! - [`rotation`]: rotation matrix <-> rotation vector (Rodrigues), planar angles;
//! - [`board`]: the board-tag IDs and the board frame's conversions;
//! - [`params`]: the tracker parameters every side sets or checks: their ranges, defaults and
//!   the threshold methods;
//! - [`view`], [`source`]: the borrowed grey frame and the frame sources (camera, simulator,
//!   files) that yield it;
//! - [`linalg`], [`real`]: the plain-array vectors and matrices and the float types
//!   (`f32`, `f64`) the rest is generic over.
//!
//! - [`layout`] (feature `layout`): the calibration sheet's layout, one serde type for the
//!   simulator that prints the sheet and the calibration that reads it.
//!
//! The tag itself is specified in docs/tag-spec.md. The crate is `no_std`; by default it
//! needs no allocator and depends on `libm` only, so the tracker on the board, the simulator
//! and the PC host can all link it. The `serde` feature derives serde's traits for the types
//! a profile names; `layout` adds the layout type, which needs `alloc`.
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
pub mod limits;
pub mod linalg;
pub mod params;
pub mod real;
pub mod rotation;
mod rules;
pub mod source;
pub mod tag;
pub mod view;

pub use board::{BoardIds, BoardOnTable};
pub use camera::CameraModel;
pub use dictionary::{DICTIONARY_LEN, FAMILY};
pub use real::Real;
pub use source::{Frame, FrameSource};
pub use view::{GrayView, ViewError};
