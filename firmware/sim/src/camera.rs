//! Camera model: pinhole intrinsics with OpenCV Brown-Conrady distortion, and its placement
//! above the table.
//!
//! The lens model is `trax_model`'s (the tracker's and the host's too), evaluated in `f64`.
//! The forward model ([`Camera::project`]) is the one OpenCV's `projectPoints` uses, so ground
//! truth corners can be compared with any OpenCV-based tool; the renderer inverts it once per
//! pixel ([`Camera::undistort`]) when it builds its ray table.

use crate::SimError;
use trax_model::camera::{CameraModel, Convergence};

pub use trax_model::linalg::{mat_mul, mat_vec, transpose};

/// A 3x3 matrix, row major.
pub type Mat3 = trax_model::linalg::Mat3<f64>;

/// Pinhole intrinsics (pixels) plus distortion `[k1, k2, p1, p2, k3]` as in OpenCV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels (top-left pixel centre is 0).
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
    /// Distortion `[k1, k2, p1, p2, k3]` (OpenCV order).
    pub dist: [f64; 5],
}

/// The distortion of the default camera: a mild barrel, like a cheap USB webcam.
pub const DEFAULT_DIST: [f64; 5] = [-0.05, 0.01, 0.0005, -0.0004, 0.0];

/// Largest squared normalised radius the model is used at (about 50 degrees off axis).
const MAX_R2: f64 = 1.5;

impl Camera {
    /// The project's reference webcam: 640x480, fx = fy = 560, centred, mild distortion.
    pub fn default_640x480() -> Camera {
        Camera::with_size(640, 480)
    }

    /// The reference webcam at another resolution: the same field of view across the width.
    pub fn with_size(width: usize, height: usize) -> Camera {
        let f = 560.0 * width as f64 / 640.0;
        Camera {
            width,
            height,
            fx: f,
            fy: f,
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
            dist: DEFAULT_DIST,
        }
    }

    /// The tracker's model of this camera: the same intrinsics and distortion, in `f32`.
    pub fn model(&self) -> trax_model::CameraModel {
        self.lens().cast()
    }

    /// This camera's intrinsics and distortion as the shared lens model, in `f64`.
    pub fn lens(&self) -> CameraModel<f64> {
        CameraModel {
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
            dist: self.dist,
        }
    }

    /// Checks that every parameter is finite and usable.
    pub fn validate(&self) -> Result<(), SimError> {
        if !(crate::MIN_SIDE..=crate::MAX_SIDE).contains(&self.width)
            || !(crate::MIN_SIDE..=crate::MAX_SIDE).contains(&self.height)
        {
            return Err(SimError::BadSize {
                width: self.width,
                height: self.height,
            });
        }
        if !(self.fx.is_finite() && self.fy.is_finite() && self.fx > 1.0 && self.fy > 1.0) {
            return Err(SimError::BadCamera(format!(
                "focal lengths fx={} fy={} must be finite and above 1 pixel",
                self.fx, self.fy
            )));
        }
        if !(self.cx.is_finite() && self.cy.is_finite()) {
            return Err(SimError::BadCamera("principal point must be finite".into()));
        }
        if self.dist.iter().any(|d| !d.is_finite() || d.abs() > 10.0) {
            return Err(SimError::BadCamera(format!(
                "distortion {:?} must be finite and within +-10",
                self.dist
            )));
        }
        Ok(())
    }

    /// Applies the distortion to normalised coordinates (x/z, y/z).
    pub fn distort(&self, x: f64, y: f64) -> [f64; 2] {
        self.lens().distort([x, y])
    }

    /// Projects a point in the camera frame (mm) to distorted pixel coordinates; `None` when
    /// it is behind the camera or so far off axis that the distortion model folds over.
    pub fn project(&self, p_cam: [f64; 3]) -> Option<[f64; 2]> {
        if p_cam[2].is_nan() || p_cam[2] <= 1e-9 {
            return None;
        }
        let x = p_cam[0] / p_cam[2];
        let y = p_cam[1] / p_cam[2];
        let r2 = x * x + y * y;
        let lens = self.lens();
        // d(r * radial(r)) / dr must stay positive, or two rays land on one pixel.
        if r2 > MAX_R2 || lens.radial_slope(r2) <= 0.05 {
            return None;
        }
        Some(lens.normalised_to_pixel([x, y]))
    }

    /// Inverts the distortion of pixel `(u, v)`: the normalised ray `(x, y)` with z = 1, by
    /// Newton's method; `None` when it does not converge (outside the model's range).
    pub fn undistort(&self, u: f64, v: f64) -> Option<[f64; 2]> {
        let lens = self.lens();
        let target = lens.pixel_to_distorted([u, v]);
        let found = lens.undistort_normalised(target, 4.0 * MAX_R2);
        if matches!(found.status, Convergence::Singular | Convergence::Diverged) {
            return None;
        }
        let [x, y] = found.n;
        let back = lens.distort([x, y]);
        if (back[0] - target[0]).abs() > 1e-9 || (back[1] - target[1]).abs() > 1e-9 {
            return None;
        }
        Some([x, y])
    }
}

/// Where the camera is: extrinsics from the table frame to the camera frame.
///
/// The camera sits `height_mm` above the table on the viewer's side of `target_mm` and looks
/// at it: with tilt 0 it looks straight down (image up = table +y, image right = table +x);
/// tilt turns the view toward table +y, as a box standing at the near edge of the table does.
/// `yaw_deg` then turns the whole camera counter-clockwise about the vertical.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPlacement {
    /// Height of the optical centre above the table, mm.
    pub height_mm: f64,
    /// Angle between the optical axis and straight down, degrees (0 to about 60).
    pub tilt_deg: f64,
    /// Where the optical axis meets the table, mm (table frame).
    pub target_mm: [f64; 2],
    /// Rotation about the vertical axis, counter-clockwise seen from above, degrees.
    pub yaw_deg: f64,
}

impl Default for CameraPlacement {
    fn default() -> Self {
        CameraPlacement {
            height_mm: 600.0,
            tilt_deg: 0.0,
            target_mm: [0.0, 0.0],
            yaw_deg: 0.0,
        }
    }
}

impl CameraPlacement {
    /// Checks height (10..=5000 mm), tilt (0..=75 degrees) and that all values are finite.
    pub fn validate(&self) -> Result<(), SimError> {
        let finite = self.height_mm.is_finite()
            && self.tilt_deg.is_finite()
            && self.yaw_deg.is_finite()
            && self.target_mm.iter().all(|v| v.is_finite());
        if !finite || !(10.0..=5000.0).contains(&self.height_mm) {
            return Err(SimError::BadCamera(format!(
                "camera height {} mm must be 10..=5000",
                self.height_mm
            )));
        }
        if !(0.0..=75.0).contains(&self.tilt_deg) {
            return Err(SimError::BadCamera(format!(
                "camera tilt {} degrees must be 0..=75",
                self.tilt_deg
            )));
        }
        Ok(())
    }

    /// The optical centre in the table frame, mm.
    pub fn center(&self) -> [f64; 3] {
        let back = self.height_mm * self.tilt_deg.to_radians().tan();
        let (s, c) = self.yaw_deg.to_radians().sin_cos();
        // The camera stands `back` mm toward the viewer (-y) from the target, before yaw.
        [
            self.target_mm[0] + s * back,
            self.target_mm[1] - c * back,
            self.height_mm,
        ]
    }

    /// Rotation whose columns are the camera's x, y, z axes in the table frame.
    pub fn world_from_camera(&self) -> Mat3 {
        let (st, ct) = self.tilt_deg.to_radians().sin_cos();
        let (sy, cy) = self.yaw_deg.to_radians().sin_cos();
        let rot = |v: [f64; 3]| [cy * v[0] - sy * v[1], sy * v[0] + cy * v[1], v[2]];
        let x = rot([1.0, 0.0, 0.0]);
        let y = rot([0.0, -ct, -st]);
        let z = rot([0.0, st, -ct]);
        [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]]
    }

    /// Rotation from the table frame to the camera frame (the transpose of the above).
    pub fn camera_from_world(&self) -> Mat3 {
        transpose(&self.world_from_camera())
    }

    /// A table-frame point in the camera frame.
    pub fn to_camera(&self, p: [f64; 3]) -> [f64; 3] {
        let c = self.center();
        mat_vec(
            &self.camera_from_world(),
            [p[0] - c[0], p[1] - c[1], p[2] - c[2]],
        )
    }
}
