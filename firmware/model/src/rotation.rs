//! Rotation forms and the conversions between them: rotation matrix, rotation vector
//! (axis times angle, Rodrigues), and the planar angle of a direction.
//!
//! The box computes rotation matrices and sends rotation vectors (the wire's `CameraPose`);
//! the host turns them back into matrices. Both ends convert here so that a round trip
//! returns what was sent. Matrices are row major and act on column vectors: `p' = R p`.

use crate::linalg::{dot, identity, mat_mul, Mat3, Vec3};
use crate::real::Real;

/// Angles below which [`matrix_from_rotvec`] uses its series (radians): there `sin(t) / t`
/// and `(1 - cos(t)) / t^2` lose their digits to cancellation.
const SERIES_BELOW_RAD: f64 = 1e-4;

/// `|sin(angle)|` below which [`rotvec_from_matrix`] treats the rotation as the identity or
/// a half turn, where the antisymmetric part no longer gives the axis.
const DEGENERATE_SIN: f64 = 1e-4;

/// The cross-product matrix `[w]x` (`[w]x v = w x v`).
#[inline]
pub fn skew<T: Real>(w: Vec3<T>) -> Mat3<T> {
    let z = T::ZERO;
    [[z, -w[2], w[1]], [w[2], z, -w[0]], [-w[1], w[0], z]]
}

/// Rotation matrix of the rotation vector `w` (axis times angle in radians), by Rodrigues'
/// formula `I + a [w]x + b [w]x^2`; exact to rounding for every angle, the identity for 0.
pub fn matrix_from_rotvec<T: Real>(w: Vec3<T>) -> Mat3<T> {
    let th2 = dot(w, w);
    let th = th2.sqrt();
    let (a, b) = if th < T::lit(SERIES_BELOW_RAD) {
        (T::ONE - th2 / T::lit(6.0), T::lit(0.5) - th2 / T::lit(24.0))
    } else {
        (th.sin() / th, (T::ONE - th.cos()) / th2)
    };
    let k = skew(w);
    let k2 = mat_mul(&k, &k);
    let e = identity::<T>();
    core::array::from_fn(|i| core::array::from_fn(|j| e[i][j] + a * k[i][j] + b * k2[i][j]))
}

/// Rotation vector (axis times angle in radians, angle 0..=pi) of the rotation matrix `r`;
/// the inverse of [`matrix_from_rotvec`]. Near a half turn the axis comes from the column of
/// `R + I` with the largest norm, so the result stays accurate there too. `r` should be
/// orthonormal; rounding-level deviations are harmless.
pub fn rotvec_from_matrix<T: Real>(r: &Mat3<T>) -> Vec3<T> {
    let tr = r[0][0] + r[1][1] + r[2][2];
    let c = ((tr - T::ONE) * T::lit(0.5)).clamp(-T::ONE, T::ONE);
    let angle = c.acos();
    let v = [r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]];
    let s = angle.sin();
    let half = T::lit(0.5);
    if s.abs() < T::lit(DEGENERATE_SIN) {
        if angle < T::ONE {
            // Near identity: the antisymmetric part is the rotation vector.
            return [v[0] * half, v[1] * half, v[2] * half];
        }
        // Near a half turn: the axis is the column of (R + I) with the largest norm.
        let mut best = [T::ZERO; 3];
        let mut best_n = -T::ONE;
        let e = identity::<T>();
        for c in 0..3 {
            let col = [r[0][c] + e[0][c], r[1][c] + e[1][c], r[2][c] + e[2][c]];
            let n = dot(col, col).sqrt();
            if n > best_n {
                best_n = n;
                best = [col[0] / n, col[1] / n, col[2] / n];
            }
        }
        return [best[0] * angle, best[1] * angle, best[2] * angle];
    }
    let k = angle / (T::lit(2.0) * s);
    [v[0] * k, v[1] * k, v[2] * k]
}

/// Angle in degrees (0..=180) of the rotation taking `a` to `b`, i.e. of `b a^T`.
pub fn angle_between_deg<T: Real>(a: &Mat3<T>, b: &Mat3<T>) -> T {
    let mut tr = T::ZERO;
    for i in 0..3 {
        for k in 0..3 {
            tr += b[i][k] * a[i][k];
        }
    }
    let c = ((tr - T::ONE) * T::lit(0.5)).clamp(-T::ONE, T::ONE);
    c.acos().to_degrees()
}

/// Planar angle in degrees, (-180, 180], of the direction `(x, y)`: from +x toward +y.
/// `None` for the zero vector or a non-finite one, which have no direction.
pub fn planar_angle_deg<T: Real>(x: T, y: T) -> Option<T> {
    let ok = x.is_finite() && y.is_finite() && (x != T::ZERO || y != T::ZERO);
    ok.then(|| y.atan2(x).to_degrees())
}

/// `deg` wrapped into (-180, 180]: a half turn is +180, as `atan2` gives it (NaN and
/// infinities give NaN). Exact: an angle already in range comes back unchanged. The tracker's
/// and the board frame's wrap.
pub fn wrap_deg<T: Real>(deg: T) -> T {
    let full = T::lit(360.0);
    let half = T::lit(180.0);
    let mut d = deg % full;
    if d > half {
        d -= full;
    } else if d <= -half {
        d += full;
    }
    d
}

/// `deg` wrapped into [-180, 180): a half turn is -180, so the simulator's players turn a tag
/// by a half turn clockwise (NaN and infinities give NaN). Computed as
/// `(deg + 180).rem_euclid(360) - 180`, as the demo's and the black-box players always have.
pub fn wrap_deg_below_180<T: Real>(deg: T) -> T {
    let half = T::lit(180.0);
    rem_euclid_360(deg + half) - half
}

/// `deg` wrapped into (-180, 180] by the shift form of [`wrap_deg_below_180`], a half turn
/// taken as +180: the game's poses. Unlike [`wrap_deg`] it rounds through `deg + 180` (an
/// angle in range may come back off by half an ulp of 360, 1.5e-5 degrees in f32), bit for
/// bit as the game has always wrapped; the exact form moves some black-box endings.
pub fn wrap_deg_shifted<T: Real>(deg: T) -> T {
    let w = wrap_deg_below_180(deg);
    if w <= -T::lit(180.0) {
        w + T::lit(360.0)
    } else {
        w
    }
}

/// The smallest absolute difference between the angles `a` and `b` in degrees, in [0, 180]
/// (NaN when either is not finite): `(a - b).rem_euclid(360)` folded onto the half turn.
pub fn angle_diff_deg<T: Real>(a: T, b: T) -> T {
    let d = rem_euclid_360(a - b);
    let half = T::lit(180.0);
    if d > half {
        T::lit(360.0) - d
    } else {
        d
    }
}

/// `x.rem_euclid(360)` exactly as the standard library computes it: in [0, 360].
fn rem_euclid_360<T: Real>(x: T) -> T {
    let full = T::lit(360.0);
    let r = x % full;
    if r < T::ZERO {
        r + full
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{mat_vec, transpose};

    fn max_diff(a: &Mat3<f64>, b: &Mat3<f64>) -> f64 {
        let mut m = 0.0f64;
        for i in 0..3 {
            for j in 0..3 {
                m = m.max((a[i][j] - b[i][j]).abs());
            }
        }
        m
    }

    #[test]
    fn quarter_turn_about_z_takes_x_to_y() {
        let r = matrix_from_rotvec([0.0, 0.0, core::f64::consts::FRAC_PI_2]);
        let p = mat_vec(&r, [1.0, 0.0, 0.0]);
        assert!((p[0]).abs() < 1e-15 && (p[1] - 1.0).abs() < 1e-15, "{p:?}");
        assert!((angle_between_deg(&identity(), &r) - 90.0).abs() < 1e-9);
    }

    #[test]
    fn rotvec_matrix_rotvec_round_trips_from_tiny_angles_to_half_turns() {
        let axes = [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.6, -0.48, 0.64],
            [-0.36, 0.48, 0.8],
        ];
        for axis in axes {
            // The last angle is 3e-6 rad short of a half turn.
            let near_half_turn = core::f64::consts::PI - 3e-6;
            for angle in [0.0, 1e-7, 5e-5, 1e-3, 0.3, 1.0, 2.0, 3.0, near_half_turn] {
                let w: [f64; 3] = axis.map(|a| a * angle);
                let r = matrix_from_rotvec(w);
                // Orthonormal: R R^T = I.
                assert!(max_diff(&mat_mul(&r, &transpose(&r)), &identity()) < 1e-14);
                let back = rotvec_from_matrix(&r);
                let err = (0..3).map(|i| (back[i] - w[i]).abs()).fold(0.0, f64::max);
                // Within 3e-6 rad of a half turn the axis comes from R + I, whose
                // antisymmetric part (sin of the angle) then limits it to about 1e-5 rad.
                let tol = if angle > 3.1 { 1e-5 } else { 2e-8 };
                assert!(
                    err < tol,
                    "axis {axis:?} angle {angle}: {back:?}, error {err:e}"
                );
                // And matrix -> rotvec -> matrix.
                assert!(max_diff(&matrix_from_rotvec(back), &r) < tol);
            }
        }
    }

    #[test]
    fn f32_round_trip_stays_within_a_hundredth_of_a_degree() {
        // The wire sends rotation vectors in 0.01 degree steps: f32 must do far better.
        for k in 0..200 {
            let t = k as f32 * 0.0157;
            let w = [0.3 * libm::sinf(t), -0.8 * libm::cosf(t), 0.52 * t];
            let back = rotvec_from_matrix(&matrix_from_rotvec(w));
            for i in 0..3 {
                assert!(
                    (back[i] - w[i]).abs().to_degrees() < 1e-3,
                    "{w:?} -> {back:?}"
                );
            }
        }
    }

    #[test]
    fn planar_angles_and_wrapping() {
        assert_eq!(planar_angle_deg(0.0, 1.0), Some(90.0));
        assert_eq!(planar_angle_deg(-1.0, 0.0), Some(180.0));
        assert_eq!(planar_angle_deg(0.0f32, 0.0), None);
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert_eq!(wrap_deg(190.0f32), -170.0);
        assert_eq!(wrap_deg(-45.5), -45.5);
        assert_eq!(wrap_deg_below_180(180.0), -180.0);
        assert_eq!(wrap_deg_below_180(-180.0f32), -180.0);
        assert_eq!(wrap_deg_below_180(190.0), -170.0);
        assert_eq!(wrap_deg_below_180(-190.0), 170.0);
        assert_eq!(wrap_deg_shifted(-180.0), 180.0);
        assert_eq!(wrap_deg_shifted(540.0f32), 180.0);
        assert_eq!(wrap_deg_shifted(-190.0), 170.0);
        assert_eq!(angle_diff_deg(170.0, -170.0), 20.0);
        assert_eq!(angle_diff_deg(-90.0f32, 90.0), 180.0);
        assert_eq!(angle_diff_deg(10.0, 370.0), 0.0);
    }

    #[test]
    fn wrapping_matches_the_standard_library_forms_bit_for_bit() {
        // The forms the host, the demo and the black-box player wrote by hand.
        for k in -4000..4000 {
            let a = k as f64 * 0.173 + 1e-9 * k as f64;
            assert_eq!(
                wrap_deg_below_180(a).to_bits(),
                ((a + 180.0).rem_euclid(360.0) - 180.0).to_bits()
            );
            let w = (a + 180.0).rem_euclid(360.0) - 180.0;
            let host = if w <= -180.0 { w + 360.0 } else { w };
            assert_eq!(wrap_deg_shifted(a).to_bits(), host.to_bits());
            let d = (a - 1.25).rem_euclid(360.0);
            let folded = if d > 180.0 { 360.0 - d } else { d };
            assert_eq!(angle_diff_deg(a, 1.25).to_bits(), folded.to_bits());
            let f = a as f32;
            let d = (f - 1.25).rem_euclid(360.0);
            let folded = if d > 180.0 { 360.0 - d } else { d };
            assert_eq!(angle_diff_deg(f, 1.25).to_bits(), folded.to_bits());
        }
    }
}
