//! Small numeric helpers that the tests of several crates share: medians, 3 x 3 products and
//! point distances, all in f64 (angles and quad centres are trax-model's).

/// A 3 x 3 matrix, rows first.
pub type Mat3 = [[f64; 3]; 3];

/// The median of `v` (the upper middle one of an even count); sorts `v`, panics if it is empty.
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// The matrix product `a b`.
pub fn mat3_mul(a: &Mat3, b: &Mat3) -> Mat3 {
    core::array::from_fn(|i| core::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

/// The distance between points `a` and `b`.
pub fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// The largest distance from any of `points` to the nearest of `targets` (0 without
/// points, infinite without targets): how far drawn corners lie from true ones.
pub fn worst_nearest(points: impl IntoIterator<Item = [f64; 2]>, targets: &[[f64; 2]]) -> f64 {
    let mut worst = 0.0f64;
    for p in points {
        let d = targets
            .iter()
            .map(|t| (t[0] - p[0]).hypot(t[1] - p[1]))
            .fold(f64::MAX, f64::min);
        worst = worst.max(d);
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn helpers_give_the_textbook_numbers() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 3.0);
        let r = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
        let rr = mat3_mul(&r, &r);
        assert_eq!(rr, [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]);
        assert_eq!(dist([0.0, 0.0], [3.0, 4.0]), 5.0);
        let q = [[0.0, 0.0], [2.0, 0.0], [2.0, 4.0], [0.0, 4.0]];
        assert_eq!(worst_nearest([[1.0, 0.0], [2.0, 4.0]], &q), 1.0);
        assert_eq!(worst_nearest([], &q), 0.0);
    }
}
