//! The float types the model is written for: `f32` on the board and the host, `f64` in the
//! simulator and the calibration.
//!
//! Every formula in this crate is written once, generic over [`Real`], so the board's `f32`
//! and the simulator's `f64` evaluate the same expression in the same order. The maths
//! functions come from `libm` for both, so results do not depend on the platform's C library.

use core::fmt::Debug;
use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Rem, Sub, SubAssign};

/// A floating-point type the model can compute in (`f32` or `f64`).
pub trait Real:
    Copy
    + Debug
    + PartialEq
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Rem<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// Positive infinity.
    const INFINITY: Self;
    /// Newton steps [`crate::camera::CameraModel::undistort`] may take (f32: 20, f64: 30).
    const UNDISTORT_ITERATIONS: usize;
    /// Undistortion stops once both normalised residuals are below this (f32: 0, i.e. never:
    /// its rounding floor is above any useful bound; f64: 1e-13).
    const UNDISTORT_RESIDUAL: Self;
    /// Undistortion stops once a Newton step `|dx| + |dy|` is below this (f32: 1e-8
    /// normalised, about 5e-6 px; f64: 0, i.e. never: it stops on the residual).
    const UNDISTORT_STEP: Self;

    /// The nearest value of this type to `v` (for the formulas' literal constants).
    fn lit(v: f64) -> Self;
    /// The value as `f64` (exact for both types).
    fn to_f64(self) -> f64;
    /// Absolute value.
    fn abs(self) -> Self;
    /// Square root (NaN below 0).
    fn sqrt(self) -> Self;
    /// Largest integer value not above `self`.
    fn floor(self) -> Self;
    /// Sine of an angle in radians.
    fn sin(self) -> Self;
    /// Cosine of an angle in radians.
    fn cos(self) -> Self;
    /// Arc cosine in radians, 0..=pi (NaN outside -1..=1).
    fn acos(self) -> Self;
    /// Four-quadrant arc tangent of `self / x` in radians, -pi..=pi.
    fn atan2(self, x: Self) -> Self;
    /// Radians to degrees, as the standard library converts.
    fn to_degrees(self) -> Self;
    /// Degrees to radians, as the standard library converts.
    fn to_radians(self) -> Self;
    /// True unless NaN or infinite.
    fn is_finite(self) -> bool;
    /// True for NaN.
    fn is_nan(self) -> bool;

    /// The larger of two values; when one is NaN, the other one (as `f32::max`).
    #[inline]
    fn max(self, other: Self) -> Self {
        if self.is_nan() || other > self {
            other
        } else {
            self
        }
    }

    /// `self` limited to `lo..=hi` (NaN stays NaN); `lo <= hi` is the caller's contract.
    #[inline]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        if self < lo {
            lo
        } else if self > hi {
            hi
        } else {
            self
        }
    }
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const INFINITY: Self = f32::INFINITY;
    const UNDISTORT_ITERATIONS: usize = 20;
    const UNDISTORT_RESIDUAL: Self = 0.0;
    const UNDISTORT_STEP: Self = 1e-8;

    #[inline]
    fn lit(v: f64) -> Self {
        v as f32
    }
    #[inline]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline]
    fn abs(self) -> Self {
        libm::fabsf(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        libm::sqrtf(self)
    }
    #[inline]
    fn floor(self) -> Self {
        libm::floorf(self)
    }
    #[inline]
    fn sin(self) -> Self {
        libm::sinf(self)
    }
    #[inline]
    fn cos(self) -> Self {
        libm::cosf(self)
    }
    #[inline]
    fn acos(self) -> Self {
        libm::acosf(self)
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        libm::atan2f(self, x)
    }
    #[inline]
    fn to_degrees(self) -> Self {
        f32::to_degrees(self)
    }
    #[inline]
    fn to_radians(self) -> Self {
        f32::to_radians(self)
    }
    #[inline]
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
    #[inline]
    fn is_nan(self) -> bool {
        f32::is_nan(self)
    }
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const INFINITY: Self = f64::INFINITY;
    const UNDISTORT_ITERATIONS: usize = 30;
    const UNDISTORT_RESIDUAL: Self = 1e-13;
    const UNDISTORT_STEP: Self = 0.0;

    #[inline]
    fn lit(v: f64) -> Self {
        v
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline]
    fn abs(self) -> Self {
        libm::fabs(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        libm::sqrt(self)
    }
    #[inline]
    fn floor(self) -> Self {
        libm::floor(self)
    }
    #[inline]
    fn sin(self) -> Self {
        libm::sin(self)
    }
    #[inline]
    fn cos(self) -> Self {
        libm::cos(self)
    }
    #[inline]
    fn acos(self) -> Self {
        libm::acos(self)
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        libm::atan2(self, x)
    }
    #[inline]
    fn to_degrees(self) -> Self {
        f64::to_degrees(self)
    }
    #[inline]
    fn to_radians(self) -> Self {
        f64::to_radians(self)
    }
    #[inline]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline]
    fn is_nan(self) -> bool {
        f64::is_nan(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn literal_constants_round_to_the_f32_literals() {
        // The formulas write their thresholds once, as f64; in f32 they must be the very
        // values the tracker's f32 literals were.
        assert_eq!(f32::lit(1e-12), 1e-12f32);
        assert_eq!(f32::lit(1e-4), 1e-4f32);
        assert_eq!(f32::lit(1e-20), 1e-20f32);
        assert_eq!(f32::lit(1e-6), 1e-6f32);
        assert_eq!(f32::lit(0.1), 0.1f32);
        assert_eq!(<f32 as Real>::max(f32::NAN, 2.0), 2.0);
        assert_eq!(<f64 as Real>::clamp(3.0, -1.0, 1.0), 1.0);
    }
}
