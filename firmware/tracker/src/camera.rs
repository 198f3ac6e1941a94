//! The pinhole camera with OpenCV's five-coefficient lens distortion, applied to points.
//!
//! Only corner points are undistorted, never images: four points per tag cost nothing next
//! to remapping 300 000 pixels, and the detector keeps working on the raw frame. Pixel
//! coordinates have the centre of the top-left pixel at (0, 0) (TAG-SPEC.md); normalised
//! coordinates are `(X / Z, Y / Z)` in the camera frame (x right, y down, z forward).

/// Newton steps allowed when undistorting a point; mild webcam distortion needs 3 to 5.
const UNDISTORT_ITERATIONS: usize = 20;

/// Intrinsics and distortion of one camera, as a calibration (OpenCV layout) gives them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraModel {
    /// Focal length along x in pixels (typical webcam at 640x480: 500..700).
    pub fx: f32,
    /// Focal length along y in pixels (square pixels: equal to `fx`).
    pub fy: f32,
    /// Principal point x in pixels (near `(width - 1) / 2`).
    pub cx: f32,
    /// Principal point y in pixels (near `(height - 1) / 2`).
    pub cy: f32,
    /// Distortion `[k1, k2, p1, p2, k3]`: radial k1, k2, k3 and tangential p1, p2, as OpenCV.
    pub dist: [f32; 5],
}

impl CameraModel {
    /// A camera without distortion.
    pub fn pinhole(fx: f32, fy: f32, cx: f32, cy: f32) -> Self {
        CameraModel {
            fx,
            fy,
            cx,
            cy,
            dist: [0.0; 5],
        }
    }

    /// True when the intrinsics can be used: finite, positive focal lengths, finite rest.
    pub fn is_valid(&self) -> bool {
        self.fx.is_finite()
            && self.fy.is_finite()
            && self.fx > 0.0
            && self.fy > 0.0
            && self.cx.is_finite()
            && self.cy.is_finite()
            && self.dist.iter().all(|d| d.is_finite())
    }

    /// Applies the lens distortion to an ideal normalised point; the result is still normalised.
    pub fn distort(&self, n: [f32; 2]) -> [f32; 2] {
        let [k1, k2, p1, p2, k3] = self.dist;
        let (x, y) = (n[0], n[1]);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        [
            x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
        ]
    }

    /// Jacobian of [`CameraModel::distort`] at `n`, rows d(xd)/d(x, y) and d(yd)/d(x, y).
    fn distort_jacobian(&self, n: [f32; 2]) -> [[f32; 2]; 2] {
        let [k1, k2, p1, p2, k3] = self.dist;
        let (x, y) = (n[0], n[1]);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        // d(radial)/d(r2)
        let g = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);
        [
            [
                radial + 2.0 * x * x * g + 2.0 * p1 * y + 6.0 * p2 * x,
                2.0 * x * y * g + 2.0 * p1 * x + 2.0 * p2 * y,
            ],
            [
                2.0 * x * y * g + 2.0 * p1 * x + 2.0 * p2 * y,
                radial + 2.0 * y * y * g + 6.0 * p1 * y + 2.0 * p2 * x,
            ],
        ]
    }

    /// Pixel of an ideal normalised point (distortion applied).
    pub fn normalised_to_pixel(&self, n: [f32; 2]) -> [f32; 2] {
        let d = self.distort(n);
        [self.fx * d[0] + self.cx, self.fy * d[1] + self.cy]
    }

    /// Pixel of a camera-frame point (mm or any unit), distortion applied. Points at or
    /// behind the camera (`z <= 0`) are projected as if just in front of it, so the result
    /// is finite but far outside the frame; callers check `z` when that matters.
    pub fn project(&self, p_cam: [f32; 3]) -> [f32; 2] {
        let z = if p_cam[2] > 1e-6 { p_cam[2] } else { 1e-6 };
        self.normalised_to_pixel([p_cam[0] / z, p_cam[1] / z])
    }

    /// Ideal normalised point `(X / Z, Y / Z)` seen at `pixel`: inverts the distortion by
    /// Newton's method (converges for the mild to moderate distortion of webcams; outside
    /// the region where the lens model is one-to-one it returns the last iterate).
    pub fn undistort(&self, pixel: [f32; 2]) -> [f32; 2] {
        let target = [
            (pixel[0] - self.cx) / self.fx,
            (pixel[1] - self.cy) / self.fy,
        ];
        if self.dist == [0.0; 5] {
            return target;
        }
        let mut n = target;
        for _ in 0..UNDISTORT_ITERATIONS {
            let d = self.distort(n);
            let r = [d[0] - target[0], d[1] - target[1]];
            let j = self.distort_jacobian(n);
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if !det.is_finite() || libm::fabsf(det) < 1e-12 {
                break;
            }
            let dx = (j[1][1] * r[0] - j[0][1] * r[1]) / det;
            let dy = (j[0][0] * r[1] - j[1][0] * r[0]) / det;
            n = [n[0] - dx, n[1] - dy];
            // 1e-8 normalised is about 5e-6 px: far below any corner noise.
            if libm::fabsf(dx) + libm::fabsf(dy) < 1e-8 {
                break;
            }
        }
        n
    }

    /// Unit direction, in the camera frame, of the ray through `pixel`.
    pub fn ray(&self, pixel: [f32; 2]) -> [f32; 3] {
        let n = self.undistort(pixel);
        let len = libm::sqrtf(n[0] * n[0] + n[1] * n[1] + 1.0);
        [n[0] / len, n[1] / len, 1.0 / len]
    }
}

impl Default for CameraModel {
    /// A typical 640x480 webcam (fx = fy = 560, centred principal point, no distortion);
    /// only a stand-in until the camera is calibrated.
    fn default() -> Self {
        CameraModel::pinhole(560.0, 560.0, 319.5, 239.5)
    }
}
