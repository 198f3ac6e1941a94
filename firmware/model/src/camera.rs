//! The pinhole camera with OpenCV's five-coefficient lens distortion, applied to points.
//!
//! One model for the board (the tracker undistorts corner points in `f32`), the simulator
//! (renders through it and inverts it per pixel in `f64`) and the host (draws its camera
//! view through the intrinsics the box's Hello sends). Only points are undistorted, never
//! images. Pixel coordinates have the centre of the top-left pixel at (0, 0)
//! (docs/tag-spec.md); normalised coordinates are `(X / Z, Y / Z)` in the camera frame
//! (x right, y down, z forward), as OpenCV's `projectPoints` uses them.

use crate::real::Real;

/// Focal length per pixel of image width assumed for a camera not yet calibrated
/// (`fx = fy = DEFAULT_FOCAL_PER_WIDTH * width`): a webcam about 60 degrees across.
pub const DEFAULT_FOCAL_PER_WIDTH: f64 = 0.875;

/// Intrinsics and distortion of one camera, as a calibration (OpenCV layout) gives them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraModel<T = f32> {
    /// Focal length along x in pixels (typical webcam at 640x480: 500..700).
    pub fx: T,
    /// Focal length along y in pixels (square pixels: equal to `fx`).
    pub fy: T,
    /// Principal point x in pixels (near `(width - 1) / 2`).
    pub cx: T,
    /// Principal point y in pixels (near `(height - 1) / 2`).
    pub cy: T,
    /// Distortion `[k1, k2, p1, p2, k3]`: radial k1, k2, k3 and tangential p1, p2, as OpenCV.
    pub dist: [T; 5],
}

/// How a Newton inversion of the distortion ended (see [`CameraModel::undistort_normalised`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Convergence {
    /// The residual or the step fell below the type's tolerance.
    Converged,
    /// The iteration limit was reached first; the point is the last iterate.
    IterationLimit,
    /// The distortion's Jacobian was singular (the lens model folds over here).
    Singular,
    /// An iterate left the allowed radius or became non-finite (outside the model's range).
    Diverged,
}

/// A normalised point found by undistortion and how the search ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Undistorted<T> {
    /// The ideal normalised point `(X / Z, Y / Z)` (the last iterate unless converged).
    pub n: [T; 2],
    /// How the search ended.
    pub status: Convergence,
}

impl<T: Real> CameraModel<T> {
    /// A camera without distortion.
    pub fn pinhole(fx: T, fy: T, cx: T, cy: T) -> Self {
        CameraModel {
            fx,
            fy,
            cx,
            cy,
            dist: [T::ZERO; 5],
        }
    }

    /// The stand-in for an uncalibrated camera of `width` x `height` pixels: fx = fy =
    /// [`DEFAULT_FOCAL_PER_WIDTH`] x `width`, principal point at the centre, no distortion.
    pub fn default_for(width: T, height: T) -> Self {
        let f = T::lit(DEFAULT_FOCAL_PER_WIDTH) * width;
        let two = T::lit(2.0);
        CameraModel::pinhole(f, f, (width - T::ONE) / two, (height - T::ONE) / two)
    }

    /// The same camera in another float type (`f64` -> `f32` rounds each value).
    pub fn cast<U: Real>(&self) -> CameraModel<U> {
        let c = |v: T| U::lit(v.to_f64());
        CameraModel {
            fx: c(self.fx),
            fy: c(self.fy),
            cx: c(self.cx),
            cy: c(self.cy),
            dist: self.dist.map(c),
        }
    }

    /// True when the intrinsics can be used: finite, positive focal lengths, finite rest.
    pub fn is_valid(&self) -> bool {
        self.fx.is_finite()
            && self.fy.is_finite()
            && self.fx > T::ZERO
            && self.fy > T::ZERO
            && self.cx.is_finite()
            && self.cy.is_finite()
            && self.dist.iter().all(|d| d.is_finite())
    }

    /// Applies the lens distortion to an ideal normalised point; the result is still normalised.
    #[inline]
    pub fn distort(&self, n: [T; 2]) -> [T; 2] {
        let [k1, k2, p1, p2, k3] = self.dist;
        let (x, y) = (n[0], n[1]);
        let two = T::lit(2.0);
        let r2 = x * x + y * y;
        let radial = T::ONE + r2 * (k1 + r2 * (k2 + r2 * k3));
        [
            x * radial + two * p1 * x * y + p2 * (r2 + two * x * x),
            y * radial + p1 * (r2 + two * y * y) + two * p2 * x * y,
        ]
    }

    /// Jacobian of [`CameraModel::distort`] at `n`, rows d(xd)/d(x, y) and d(yd)/d(x, y).
    #[inline]
    pub fn distort_jacobian(&self, n: [T; 2]) -> [[T; 2]; 2] {
        let [k1, k2, p1, p2, k3] = self.dist;
        let (x, y) = (n[0], n[1]);
        let (two, three, six) = (T::lit(2.0), T::lit(3.0), T::lit(6.0));
        let r2 = x * x + y * y;
        let radial = T::ONE + r2 * (k1 + r2 * (k2 + r2 * k3));
        // d(radial)/d(r2)
        let g = k1 + r2 * (two * k2 + three * k3 * r2);
        [
            [
                radial + two * x * x * g + two * p1 * y + six * p2 * x,
                two * x * y * g + two * p1 * x + two * p2 * y,
            ],
            [
                two * x * y * g + two * p1 * x + two * p2 * y,
                radial + two * y * y * g + six * p1 * y + two * p2 * x,
            ],
        ]
    }

    /// `d(r * radial(r)) / dr` at squared normalised radius `r2`: where it is not positive
    /// the radial distortion folds over and two rays land on one pixel.
    #[inline]
    pub fn radial_slope(&self, r2: T) -> T {
        let [k1, k2, _, _, k3] = self.dist;
        let (three, five, seven) = (T::lit(3.0), T::lit(5.0), T::lit(7.0));
        T::ONE + r2 * (three * k1 + r2 * (five * k2 + seven * k3 * r2))
    }

    /// Pixel of an already distorted normalised point (intrinsics only).
    #[inline]
    pub fn distorted_to_pixel(&self, d: [T; 2]) -> [T; 2] {
        [self.fx * d[0] + self.cx, self.fy * d[1] + self.cy]
    }

    /// Distorted normalised point of `pixel` (intrinsics only: the inverse of
    /// [`CameraModel::distorted_to_pixel`]).
    #[inline]
    pub fn pixel_to_distorted(&self, pixel: [T; 2]) -> [T; 2] {
        [
            (pixel[0] - self.cx) / self.fx,
            (pixel[1] - self.cy) / self.fy,
        ]
    }

    /// Pixel of an ideal normalised point (distortion applied).
    #[inline]
    pub fn normalised_to_pixel(&self, n: [T; 2]) -> [T; 2] {
        self.distorted_to_pixel(self.distort(n))
    }

    /// Pixel of a camera-frame point (mm or any unit), distortion applied. Points at or
    /// behind the camera (`z <= 1e-6`) are projected as if just in front of it, so the
    /// result is finite but far outside the frame; callers check `z` when that matters.
    #[inline]
    pub fn project(&self, p_cam: [T; 3]) -> [T; 2] {
        let min_z = T::lit(1e-6);
        let z = if p_cam[2] > min_z { p_cam[2] } else { min_z };
        self.normalised_to_pixel([p_cam[0] / z, p_cam[1] / z])
    }

    /// Ideal normalised point `(X / Z, Y / Z)` seen at `pixel`: inverts the distortion by
    /// Newton's method (converges for the mild to strong distortion of webcams; outside the
    /// region where the lens model is one-to-one it returns the last iterate). Use
    /// [`CameraModel::undistort_normalised`] to know whether it converged.
    pub fn undistort(&self, pixel: [T; 2]) -> [T; 2] {
        let target = self.pixel_to_distorted(pixel);
        if self.dist == [T::ZERO; 5] {
            return target;
        }
        self.undistort_normalised(target, T::INFINITY).n
    }

    /// The ideal normalised point whose distortion is `target` (a distorted normalised
    /// point), by Newton's method from `target` itself, with the type's tolerances
    /// ([`Real::UNDISTORT_ITERATIONS`], [`Real::UNDISTORT_RESIDUAL`], [`Real::UNDISTORT_STEP`]).
    /// The search gives up as [`Convergence::Diverged`] when an iterate's squared radius
    /// exceeds `max_r2` (pass infinity for no bound).
    pub fn undistort_normalised(&self, target: [T; 2], max_r2: T) -> Undistorted<T> {
        let mut n = target;
        for _ in 0..T::UNDISTORT_ITERATIONS {
            let d = self.distort(n);
            let r = [d[0] - target[0], d[1] - target[1]];
            if r[0].abs() < T::UNDISTORT_RESIDUAL && r[1].abs() < T::UNDISTORT_RESIDUAL {
                return Undistorted {
                    n,
                    status: Convergence::Converged,
                };
            }
            let j = self.distort_jacobian(n);
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if !det.is_finite() || det.abs() < T::lit(1e-12) {
                return Undistorted {
                    n,
                    status: Convergence::Singular,
                };
            }
            let dx = (j[1][1] * r[0] - j[0][1] * r[1]) / det;
            let dy = (j[0][0] * r[1] - j[1][0] * r[0]) / det;
            n = [n[0] - dx, n[1] - dy];
            if !(n[0].is_finite() && n[1].is_finite()) || n[0] * n[0] + n[1] * n[1] > max_r2 {
                return Undistorted {
                    n,
                    status: Convergence::Diverged,
                };
            }
            if dx.abs() + dy.abs() < T::UNDISTORT_STEP {
                return Undistorted {
                    n,
                    status: Convergence::Converged,
                };
            }
        }
        Undistorted {
            n,
            status: Convergence::IterationLimit,
        }
    }

    /// Unit direction, in the camera frame, of the ray through `pixel`.
    pub fn ray(&self, pixel: [T; 2]) -> [T; 3] {
        let n = self.undistort(pixel);
        let len = (n[0] * n[0] + n[1] * n[1] + T::ONE).sqrt();
        [n[0] / len, n[1] / len, T::ONE / len]
    }
}

impl Default for CameraModel<f32> {
    /// A typical 640x480 webcam ([`CameraModel::default_for`]: fx = fy = 560, principal point
    /// (319.5, 239.5), no distortion); only a stand-in until the camera is calibrated.
    fn default() -> Self {
        CameraModel::default_for(640.0, 480.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strong wide-angle lens at 640x480 (k1 = -0.3), with every coefficient in use.
    fn strong<T: Real>() -> CameraModel<T> {
        CameraModel {
            fx: T::lit(500.0),
            fy: T::lit(500.0),
            cx: T::lit(326.0),
            cy: T::lit(236.0),
            dist: [-0.3, 0.1, 0.0015, -0.001, -0.01].map(T::lit),
        }
    }

    /// Largest pixel error of undistort(distort(p)) over every 4th pixel of the frame.
    fn worst_round_trip_px<T: Real>(cam: &CameraModel<T>) -> f64 {
        let mut worst = 0.0f64;
        for v in (0..480).step_by(4) {
            for u in (0..640).step_by(4) {
                // The ideal point that lands on this pixel is what undistort must find, so
                // go pixel -> ideal -> pixel and compare in pixels.
                let px = [T::lit(u as f64), T::lit(v as f64)];
                let back = cam.normalised_to_pixel(cam.undistort(px));
                let e = (back[0] - px[0]).abs().max((back[1] - px[1]).abs());
                worst = worst.max(e.to_f64());
            }
        }
        worst
    }

    #[test]
    fn undistort_inverts_a_strong_lens_to_a_ten_thousandth_of_a_pixel() {
        let w32 = worst_round_trip_px(&strong::<f32>());
        let w64 = worst_round_trip_px(&strong::<f64>());
        assert!(w32 < 1e-4, "f32 worst {w32:e} px");
        assert!(w64 < 1e-9, "f64 worst {w64:e} px");
    }

    /// Largest pixel error of undistort(distort(n)) for ideal points out to the frame's
    /// corners (|x| <= 0.65, |y| <= 0.47 before distortion).
    fn worst_ideal_round_trip_px<T: Real>(cam: &CameraModel<T>) -> f64 {
        let mut worst = 0.0f64;
        for i in 0..=40 {
            for j in 0..=40 {
                let n = [-0.65 + 0.0325 * i as f64, -0.47 + 0.0235 * j as f64].map(T::lit);
                let back = cam.undistort(cam.normalised_to_pixel(n));
                let e = ((back[0] - n[0]) * cam.fx)
                    .abs()
                    .max(((back[1] - n[1]) * cam.fy).abs());
                worst = worst.max(e.to_f64());
            }
        }
        worst
    }

    #[test]
    fn distort_then_undistort_returns_the_ideal_point() {
        let w32 = worst_ideal_round_trip_px(&strong::<f32>());
        let w64 = worst_ideal_round_trip_px(&strong::<f64>());
        assert!(w32 < 1e-4, "f32 worst {w32:e} px");
        assert!(w64 < 1e-9, "f64 worst {w64:e} px");
        let cam = strong::<f64>();
        let u = cam.undistort_normalised(cam.pixel_to_distorted([0.0, 0.0]), 6.0);
        assert_eq!(u.status, Convergence::Converged);
        // Far outside the frame the strong lens folds over: the search reports it.
        let far = cam.undistort_normalised([3.0, 3.0], 6.0);
        assert_ne!(far.status, Convergence::Converged);
    }

    #[test]
    fn pinhole_projects_and_undistorts_exactly() {
        let cam = CameraModel::<f32>::default();
        assert_eq!(cam.project([100.0, -50.0, 1000.0]), [375.5, 211.5]);
        assert_eq!(cam.undistort([375.5, 211.5]), [0.1, -0.05]);
        let r = cam.ray([319.5, 239.5]);
        assert_eq!(r, [0.0, 0.0, 1.0]);
        assert!(cam.is_valid());
        assert!(!CameraModel::pinhole(0.0f32, 1.0, 0.0, 0.0).is_valid());
        assert_eq!(cam, CameraModel::pinhole(560.0, 560.0, 319.5, 239.5));
        let wide = CameraModel::<f64>::default_for(1280.0, 720.0);
        assert_eq!(
            (wide.fx, wide.fy, wide.cx, wide.cy),
            (1120.0, 1120.0, 639.5, 359.5)
        );
    }

    #[test]
    fn jacobian_matches_finite_differences_and_slope_marks_the_fold() {
        let cam = strong::<f64>();
        let n = [0.4, -0.3];
        let j = cam.distort_jacobian(n);
        let h = 1e-7;
        let (a, b) = (cam.distort([n[0] + h, n[1]]), cam.distort([n[0] - h, n[1]]));
        assert!(((a[0] - b[0]) / (2.0 * h) - j[0][0]).abs() < 1e-6);
        assert!(((a[1] - b[1]) / (2.0 * h) - j[1][0]).abs() < 1e-6);
        // k1 = -0.3 alone folds over where 1 + 3 k1 r^2 = 0, at r^2 = 1.11.
        let k1_only = CameraModel {
            dist: [-0.3, 0.0, 0.0, 0.0, 0.0],
            ..cam
        };
        assert!((k1_only.radial_slope(0.5) - 0.55).abs() < 1e-12);
        assert!((k1_only.radial_slope(1.5) + 0.35).abs() < 1e-12);
    }

    #[test]
    fn cast_keeps_the_values() {
        let c = strong::<f64>().cast::<f32>();
        assert_eq!(c, strong::<f32>());
    }
}
