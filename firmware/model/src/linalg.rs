//! Small fixed-size vectors and row-major 3x3 matrices as plain arrays, generic over [`Real`].
//!
//! Plain arrays keep the crate free of dependencies and let every caller (tracker, simulator,
//! host) pass its own `[[T; 3]; 3]` without conversion.

use crate::real::Real;

/// A 3-vector.
pub type Vec3<T> = [T; 3];

/// A 3x3 matrix, row major: `m[row][col]`.
pub type Mat3<T> = [[T; 3]; 3];

/// The identity matrix.
#[inline]
pub fn identity<T: Real>() -> Mat3<T> {
    let (o, z) = (T::ONE, T::ZERO);
    [[o, z, z], [z, o, z], [z, z, o]]
}

/// Dot product `a . b`.
#[inline]
pub fn dot<T: Real>(a: Vec3<T>, b: Vec3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product `a x b`.
#[inline]
pub fn cross<T: Real>(a: Vec3<T>, b: Vec3<T>) -> Vec3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Sum `a + b`.
#[inline]
pub fn add<T: Real>(a: Vec3<T>, b: Vec3<T>) -> Vec3<T> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// Difference `a - b`.
#[inline]
pub fn sub<T: Real>(a: Vec3<T>, b: Vec3<T>) -> Vec3<T> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a` times the scalar `s`.
#[inline]
pub fn scale<T: Real>(a: Vec3<T>, s: T) -> Vec3<T> {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// `a` scaled to unit length; `None` when its length is not finite or below 1e-20.
#[inline]
pub fn normalize<T: Real>(a: Vec3<T>) -> Option<Vec3<T>> {
    let n = dot(a, a).sqrt();
    if n > T::lit(1e-20) && n.is_finite() {
        Some(scale(a, T::ONE / n))
    } else {
        None
    }
}

/// Matrix times vector `m v`.
#[inline]
pub fn mat_vec<T: Real>(m: &Mat3<T>, v: Vec3<T>) -> Vec3<T> {
    [dot(m[0], v), dot(m[1], v), dot(m[2], v)]
}

/// Transposed matrix times vector `m^T v` (for a rotation: the inverse rotation).
#[inline]
pub fn mat_t_vec<T: Real>(m: &Mat3<T>, v: Vec3<T>) -> Vec3<T> {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

/// Matrix product `a b`.
#[inline]
pub fn mat_mul<T: Real>(a: &Mat3<T>, b: &Mat3<T>) -> Mat3<T> {
    core::array::from_fn(|i| {
        core::array::from_fn(|j| a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j])
    })
}

/// Matrix transpose.
#[inline]
pub fn transpose<T: Real>(m: &Mat3<T>) -> Mat3<T> {
    core::array::from_fn(|i| core::array::from_fn(|j| m[j][i]))
}

/// The matrix whose columns are `a`, `b`, `c`.
#[inline]
pub fn from_columns<T: Real>(a: Vec3<T>, b: Vec3<T>, c: Vec3<T>) -> Mat3<T> {
    [[a[0], b[0], c[0]], [a[1], b[1], c[1]], [a[2], b[2], c[2]]]
}

/// Column `j` of `m`.
#[inline]
pub fn column<T: Real>(m: &Mat3<T>, j: usize) -> Vec3<T> {
    [m[0][j], m[1][j], m[2][j]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_and_transpose_of_a_quarter_turn() {
        // A quarter turn about z: x -> y.
        let r = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
        assert_eq!(mat_vec(&r, [1.0, 2.0, 3.0]), [-2.0, 1.0, 3.0]);
        assert_eq!(mat_t_vec(&r, [-2.0, 1.0, 3.0]), [1.0, 2.0, 3.0]);
        assert_eq!(mat_mul(&r, &transpose(&r)), identity::<f64>());
        assert_eq!(cross([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0f32]);
        assert_eq!(normalize([0.0, -2.0, 0.0]), Some([0.0, -1.0, 0.0f64]));
        assert_eq!(normalize([0.0f32; 3]), None);
        assert_eq!(column(&r, 0), [0.0, 1.0, 0.0]);
    }
}
