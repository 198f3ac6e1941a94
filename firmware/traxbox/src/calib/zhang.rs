//! Zhang's initialisation: the views' sheet-to-image homographies in; first intrinsics
//! (no distortion) and each view's sheet pose out.

use super::lens::{Lens, SheetPose};
use nalgebra::{DMatrix, Matrix3};
use trax_model::camera::DEFAULT_FOCAL_PER_WIDTH;

/// Zhang's closed form from the homographies (pixel coordinates normalised for
/// conditioning); `None` when the result is not a plausible camera.
pub(super) fn zhang(homs: &[Matrix3<f64>], w: f64, h: f64) -> Option<Lens> {
    let s = w.max(h);
    let nrm = Matrix3::new(
        1.0 / s,
        0.0,
        -w / 2.0 / s,
        0.0,
        1.0 / s,
        -h / 2.0 / s,
        0.0,
        0.0,
        1.0,
    );
    let mut v = DMatrix::<f64>::zeros(2 * homs.len().max(3), 6);
    for (k, hm) in homs.iter().enumerate() {
        let hn = nrm * hm;
        let hn = hn / hn.norm();
        let vij = |i: usize, j: usize| -> [f64; 6] {
            let (a, b) = (hn.column(i), hn.column(j));
            [
                a[0] * b[0],
                a[0] * b[1] + a[1] * b[0],
                a[1] * b[1],
                a[2] * b[0] + a[0] * b[2],
                a[2] * b[1] + a[1] * b[2],
                a[2] * b[2],
            ]
        };
        let v12 = vij(0, 1);
        let v11 = vij(0, 0);
        let v22 = vij(1, 1);
        for c in 0..6 {
            v[(2 * k, c)] = v12[c];
            v[(2 * k + 1, c)] = v11[c] - v22[c];
        }
    }
    let svd = v.svd(false, true);
    let vt = svd.v_t?;
    let (kmin, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let b = vt.row(kmin);
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let den = b11 * b22 - b12 * b12;
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let alpha2 = lambda / b11;
    let beta2 = lambda * b11 / den;
    if !(alpha2 > 0.0 && beta2 > 0.0) {
        return None;
    }
    let alpha = alpha2.sqrt();
    let beta = beta2.sqrt();
    let gamma = -b12 * alpha2 * beta / lambda;
    let u0 = gamma * v0 / beta - b13 * alpha2 / lambda;
    let lens = Lens {
        fx: alpha * s,
        fy: beta * s,
        cx: u0 * s + w / 2.0,
        cy: v0 * s + h / 2.0,
        dist: [0.0; 5],
    };
    let plausible = lens.fx > 0.2 * w
        && lens.fx < 10.0 * w
        && (lens.fy / lens.fx - 1.0).abs() < 0.2
        && (lens.cx - w / 2.0).abs() < 0.25 * w
        && (lens.cy - h / 2.0).abs() < 0.25 * h;
    plausible.then_some(lens)
}

/// The focal length (square pixels) with the principal point at the image centre, from
/// the same two constraints per view: the fallback when Zhang's closed form fails.
pub(super) fn fixed_centre_focal(homs: &[Matrix3<f64>], w: f64, h: f64) -> Lens {
    let (cx, cy) = ((w - 1.0) / 2.0, (h - 1.0) / 2.0);
    let t = Matrix3::new(1.0, 0.0, -cx, 0.0, 1.0, -cy, 0.0, 0.0, 1.0);
    let (mut saa, mut sab) = (0.0, 0.0);
    for hm in homs {
        let m = t * hm;
        let m = m / m.norm();
        let c = |i: usize, j: usize| m[(i, j)];
        // x = 1 / f^2: a x + b = 0 for each constraint.
        let rows = [
            (c(0, 0) * c(0, 1) + c(1, 0) * c(1, 1), c(2, 0) * c(2, 1)),
            (
                c(0, 0).powi(2) + c(1, 0).powi(2) - c(0, 1).powi(2) - c(1, 1).powi(2),
                c(2, 0).powi(2) - c(2, 1).powi(2),
            ),
        ];
        for (a, b) in rows {
            saa += a * a;
            sab += a * b;
        }
    }
    let x = -sab / saa;
    let f = if x.is_finite() && x > 0.0 {
        1.0 / x.sqrt()
    } else {
        DEFAULT_FOCAL_PER_WIDTH * w
    };
    Lens {
        fx: f,
        fy: f,
        cx,
        cy,
        dist: [0.0; 5],
    }
}

/// The sheet's pose from a homography and intrinsics (Zhang, section 3.1), rotation made
/// orthonormal; `None` for a degenerate homography.
pub(super) fn pose_from_homography(hm: &Matrix3<f64>, lens: &Lens) -> Option<SheetPose> {
    let kinv = Matrix3::new(
        1.0 / lens.fx,
        0.0,
        -lens.cx / lens.fx,
        0.0,
        1.0 / lens.fy,
        -lens.cy / lens.fy,
        0.0,
        0.0,
        1.0,
    );
    let m = kinv * hm;
    let (h1, h2, h3) = (m.column(0), m.column(1), m.column(2));
    let mut lambda = 1.0 / h1.norm();
    if !lambda.is_finite() {
        return None;
    }
    if h3[2] * lambda < 0.0 {
        lambda = -lambda;
    }
    let r1 = h1 * lambda;
    let r2 = h2 * lambda;
    let r3 = r1.cross(&r2);
    let t = h3 * lambda;
    let q = Matrix3::from_columns(&[r1, r2, r3]);
    let svd = q.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut r = u * vt;
    if r.determinant() < 0.0 {
        r = -r;
    }
    Some(SheetPose::from_rotation(&r, [t.x, t.y, t.z]))
}
