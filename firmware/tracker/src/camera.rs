//! The pinhole camera with OpenCV's five-coefficient lens distortion, applied to points.
//!
//! The model is written once, in `trax_model::camera`, for the board, the simulator and the
//! host; the tracker computes in `f32`. Only corner points are undistorted, never images:
//! four points per tag cost nothing next to remapping 300 000 pixels, and the detector keeps
//! working on the raw frame. Pixel coordinates have the centre of the top-left pixel at
//! (0, 0) (docs/tag-spec.md); normalised coordinates are `(X / Z, Y / Z)` in the camera
//! frame (x right, y down, z forward).

pub use trax_model::camera::{Convergence, Undistorted};

/// Intrinsics and distortion of one camera in `f32`, as the tracker uses them (see
/// [`trax_model::camera::CameraModel`] for every method).
pub type CameraModel = trax_model::camera::CameraModel<f32>;
