//! Set-ups the tracker's tests share: rotations and camera poses to build truth from, and a
//! pipeline with the default parameters.
#![allow(dead_code)]

use trax_testkit::num::Mat3;
use trax_tracker::camera::CameraModel;
use trax_tracker::params::{Limits, Params};
use trax_tracker::pipeline::Pipeline;
use trax_tracker::table::Roles;
use trax_tracker::track::TrackParams;

/// Rotation by `angle` radians about `axis` (any length): the model's Rodrigues in f64.
pub fn axis_angle(axis: [f64; 3], angle: f64) -> Mat3 {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    trax_model::rotation::matrix_from_rotvec(axis.map(|a| a / n * angle))
}

/// Board -> camera (R, t) of a camera 620 mm from board point (200, 140), the middle of a
/// 400 x 280 mm board, tilted `tilt_deg` degrees about the board's x axis.
pub fn board_camera(tilt_deg: f64) -> (Mat3, [f64; 3]) {
    let a = tilt_deg.to_radians();
    let r = [
        [1.0, 0.0, 0.0],
        [0.0, a.cos(), -a.sin()],
        [0.0, a.sin(), a.cos()],
    ];
    let c = [200.0, 140.0 * a.cos(), 140.0 * a.sin()];
    (r, [-c[0], -c[1], 620.0 - c[2]])
}

/// A boxed pipeline for `width` x `height` frames through `camera`, `tag_mm` tags, and the
/// default parameters, limits, roles and track parameters.
pub fn pipeline(
    width: usize,
    height: usize,
    camera: CameraModel,
    tag_mm: f32,
) -> Pipeline<'static> {
    Pipeline::boxed(&trax_tracker::PipelineConfig {
        width,
        height,
        params: Params::default(),
        limits: Limits::default(),
        camera,
        tag_mm,
        roles: Roles::default(),
        track: TrackParams::default(),
    })
    .expect("tracker storage")
}
