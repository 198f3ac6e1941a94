//! Lens types: intrinsics and distortion (and the sheet's pose in a view) in; pixels of
//! camera-frame points, rays of pixels and the pose's tilt out.

use nalgebra::{Matrix3, Vector3};
use trax_model::rotation::{matrix_from_rotvec, rotvec_from_matrix};

/// Intrinsics and distortion in the OpenCV layout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lens {
    /// Focal length along x, px.
    pub fx: f64,
    /// Focal length along y, px.
    pub fy: f64,
    /// Principal point x, px.
    pub cx: f64,
    /// Principal point y, px.
    pub cy: f64,
    /// `[k1, k2, p1, p2, k3]`.
    pub dist: [f64; 5],
}

impl Lens {
    /// The nine parameters in the fit's order: fx, fy, cx, cy, k1, k2, p1, p2, k3.
    pub(super) fn to_array(self) -> [f64; 9] {
        let d = self.dist;
        [
            self.fx, self.fy, self.cx, self.cy, d[0], d[1], d[2], d[3], d[4],
        ]
    }

    /// The lens of nine parameters in `Lens::to_array`'s order (`a` holds at least 9).
    pub(super) fn from_array(a: &[f64]) -> Lens {
        Lens {
            fx: a[0],
            fy: a[1],
            cx: a[2],
            cy: a[3],
            dist: [a[4], a[5], a[6], a[7], a[8]],
        }
    }

    /// The shared lens model (`trax_model`) with these values.
    pub fn model(&self) -> trax_model::CameraModel<f64> {
        trax_model::CameraModel {
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
            dist: self.dist,
        }
    }

    /// Pixel of camera-frame point `p` (distortion applied); points at or behind the camera
    /// are pushed just in front of it so the result stays finite.
    pub fn project(&self, p: Vector3<f64>) -> [f64; 2] {
        let z = p.z.max(1e-9);
        self.model().normalised_to_pixel([p.x / z, p.y / z])
    }

    /// The normalised ray `(x, y)` (z = 1) seen at `pixel`, by Newton's method.
    pub fn undistort(&self, pixel: [f64; 2]) -> [f64; 2] {
        self.model().undistort(pixel)
    }
}

/// Pose of the sheet in one view: rotation vector (axis times angle, rad) and translation (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SheetPose {
    /// Rotation from the sheet frame to the camera frame as a rotation vector.
    pub rvec: [f64; 3],
    /// Sheet origin in the camera frame, mm.
    pub t: [f64; 3],
}

impl SheetPose {
    /// The pose of rotation matrix `r` (orthonormal) and translation `t` (mm); the rotation
    /// vector by [`trax_model::rotation::rotvec_from_matrix`].
    pub(super) fn from_rotation(r: &Matrix3<f64>, t: [f64; 3]) -> SheetPose {
        let rows = core::array::from_fn(|i| core::array::from_fn(|j| r[(i, j)]));
        SheetPose {
            rvec: rotvec_from_matrix(&rows),
            t,
        }
    }

    /// The rotation matrix of `rvec`, by [`trax_model::rotation::matrix_from_rotvec`].
    pub(super) fn rotation(&self) -> Matrix3<f64> {
        let r = matrix_from_rotvec(self.rvec);
        Matrix3::from_fn(|i, j| r[i][j])
    }

    /// Angle between the sheet's normal and the optical axis, degrees (0 = face-on).
    pub fn tilt_deg(&self) -> f64 {
        let r = self.rotation();
        r[(2, 2)].abs().clamp(0.0, 1.0).acos().to_degrees()
    }
}

/// Largest shift the lens's distortion gives a point of a tag's side relative to the
/// straight line through its ends, estimated as the distortion's displacement change over a
/// 40 px span anywhere on the image, px.
pub(super) fn max_distortion_px(lens: &Lens, w: usize, h: usize) -> f64 {
    let ideal = Lens {
        dist: [0.0; 5],
        ..*lens
    };
    let mut worst: f64 = 0.0;
    for gy in 0..=6 {
        for gx in 0..=8 {
            let p = [
                gx as f64 * (w as f64 - 1.0) / 8.0,
                gy as f64 * (h as f64 - 1.0) / 6.0,
            ];
            let shift = |p: [f64; 2]| {
                let n = ideal.undistort(p);
                let q = lens.project(Vector3::new(n[0], n[1], 1.0));
                [q[0] - p[0], q[1] - p[1]]
            };
            let a = shift([p[0] - 20.0, p[1]]);
            let b = shift([p[0] + 20.0, p[1]]);
            let m = shift(p);
            let bow = ((m[0] - (a[0] + b[0]) / 2.0).powi(2) + (m[1] - (a[1] + b[1]) / 2.0).powi(2))
                .sqrt();
            worst = worst.max(bow);
        }
    }
    worst
}
