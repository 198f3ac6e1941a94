//! The 3D pose of one tag: four image corners in, rotation and translation (tag -> camera) out.
//!
//! The homography of the undistorted corners gives a first rotation, the orthonormal matrix
//! nearest (least squares, polar decomposition) to its first two columns, and a translation
//! by linear least squares. A square seen by a camera has two poses that explain the corners
//! almost equally well (the plane tilted toward or away along the line of sight, as IPPE
//! describes); the second candidate is the first one's mirror through the line of sight.
//! Both are refined by Levenberg-Marquardt on the reprojection error and the better one is
//! kept; the ratio of their errors tells the caller how ambiguous the tag was.
//!
//! Everything is f32: the normal equations are scaled (translation steps in units of depth)
//! so that their condition stays far inside f32's range for tags from 20 to 300 px.

use crate::camera::CameraModel;
use crate::homography::Homography;
use nalgebra::{Matrix6, Vector6};
use trax_model::rotation::{angle_between_deg, matrix_from_rotvec};

pub(crate) use trax_model::linalg::{
    add, cross, dot, from_columns, mat_mul, mat_vec, normalize, scale, sub,
};
pub use trax_model::tag::object_points;

/// Levenberg-Marquardt iterations per candidate; 5 to 8 are used in practice.
const LM_ITERATIONS: usize = 20;
/// Pixel error added to both errors of the ambiguity ratio so that two almost exact fits
/// (noise-free corners) do not produce a meaningless ratio of two rounding errors.
const AMBIGUITY_FLOOR_PX: f32 = 0.01;

/// The pose of a tag: the rigid transform from the tag frame to the camera frame (docs/tag-spec.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TagPose {
    /// Rotation, row-major: `p_cam = r * p_tag + t`.
    pub r: [[f32; 3]; 3],
    /// Translation in millimetres: the tag centre in the camera frame.
    pub t: [f32; 3],
    /// RMS distance in pixels between the detected corners and the reprojected model
    /// corners (distortion applied).
    pub reproj_err_px: f32,
    /// Error of the kept pose over the error of the other planar candidate (0..=1):
    /// near 0 the choice was clear, near 1 the tag is ambiguous (typically seen head-on
    /// or small) and its tilt should not be trusted; its position still can be.
    pub ambiguity: f32,
}

impl TagPose {
    /// The tag's z axis (out of the printed face) in the camera frame.
    pub fn normal(&self) -> [f32; 3] {
        [self.r[0][2], self.r[1][2], self.r[2][2]]
    }

    /// Maps a tag-frame point (mm) into the camera frame.
    pub fn transform(&self, p: [f32; 3]) -> [f32; 3] {
        add(mat_vec(&self.r, p), self.t)
    }

    /// Angle in degrees of the rotation taking this pose's rotation to `other`'s.
    pub fn rotation_angle_deg(&self, other: &TagPose) -> f32 {
        angle_between_deg(&self.r, &other.r)
    }

    /// The model corners (TL, TR, BR, BL) of a tag of side `tag_mm` projected into the image.
    pub fn project_corners(&self, camera: &CameraModel, tag_mm: f32) -> [[f32; 2]; 4] {
        let obj = object_points(tag_mm);
        core::array::from_fn(|i| camera.project(self.transform(obj[i])))
    }
}

/// Pose of a tag of side `tag_mm` from its detected corners (pixels, distorted, TL, TR, BR,
/// BL). `None` for a degenerate quad or one that cannot be in front of the camera.
pub fn estimate_pose(
    camera: &CameraModel,
    corners_px: &[[f32; 2]; 4],
    tag_mm: f32,
) -> Option<TagPose> {
    let norm: [[f32; 2]; 4] = core::array::from_fn(|i| camera.undistort(corners_px[i]));
    estimate_pose_normalised(camera, corners_px, &norm, tag_mm)
}

/// As [`estimate_pose`], with the corners already undistorted to normalised coordinates
/// (`norm`, from [`CameraModel::undistort`]) so that callers who need them too undistort once.
pub fn estimate_pose_normalised(
    camera: &CameraModel,
    corners_px: &[[f32; 2]; 4],
    norm: &[[f32; 2]; 4],
    tag_mm: f32,
) -> Option<TagPose> {
    if tag_mm.is_nan() || tag_mm <= 0.0 || !camera.is_valid() {
        return None;
    }
    let h = Homography::from_unit_square(norm)?.0;
    // The homography is defined up to scale; pick the sign that puts the tag in front.
    let sign = if h[2][2] < 0.0 { -1.0 } else { 1.0 };
    let c1 = [h[0][0] * sign, h[1][0] * sign, h[2][0] * sign];
    let c2 = [h[0][1] * sign, h[1][1] * sign, h[2][1] * sign];
    let c3 = [h[0][2] * sign, h[1][2] * sign, h[2][2] * sign];
    let r1 = nearest_rotation(c1, c2)?;

    // The mirrored candidate: a half turn about the line of sight to the tag centre,
    // then a half turn about the tag's own normal (keeps the corners' order).
    let v = normalize(c3)?;
    let half_turn: [[f32; 3]; 3] =
        core::array::from_fn(|i| core::array::from_fn(|j| 2.0 * v[i] * v[j] - eye(i, j)));
    let flip = [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]];
    let r2 = mat_mul(&mat_mul(&half_turn, &r1), &flip);

    let obj = object_points(tag_mm);
    let w = [camera.fx, camera.fy];
    let mut best: Option<(Candidate, Candidate)> = None;
    for r in [r1, r2] {
        let Some(t) = translation_for(&r, &obj, norm) else {
            continue;
        };
        let Some(c) = refine(r, t, &obj, norm, w) else {
            continue;
        };
        best = Some(match best {
            None => (
                c,
                Candidate {
                    err: f32::INFINITY,
                    ..c
                },
            ),
            Some((a, _)) if c.err < a.err => (c, a),
            Some((a, b)) if c.err < b.err => (a, c),
            Some(pair) => pair,
        });
    }
    let (kept, other) = best?;
    let ambiguity = if other.err.is_finite() {
        ((kept.err + AMBIGUITY_FLOOR_PX) / (other.err + AMBIGUITY_FLOOR_PX)).min(1.0)
    } else {
        0.0
    };
    let mut pose = TagPose {
        r: kept.r,
        t: kept.t,
        reproj_err_px: 0.0,
        ambiguity,
    };
    let proj = pose.project_corners(camera, tag_mm);
    let mut sq = 0.0;
    for i in 0..4 {
        let dx = proj[i][0] - corners_px[i][0];
        let dy = proj[i][1] - corners_px[i][1];
        sq += dx * dx + dy * dy;
    }
    pose.reproj_err_px = libm::sqrtf(sq * 0.25);
    if !pose.reproj_err_px.is_finite() {
        return None;
    }
    Some(pose)
}

/// One refined candidate pose and its RMS error (pixel-weighted normalised residual).
#[derive(Debug, Clone, Copy)]
struct Candidate {
    r: [[f32; 3]; 3],
    t: [f32; 3],
    err: f32,
}

/// The rotation whose first two columns are nearest, in the least-squares sense, to the
/// directions of `a` and `b` (the homography's first two columns): polar decomposition
/// `A (A^T A)^(-1/2)` of the 3x2 matrix, in closed form.
fn nearest_rotation(a: [f32; 3], b: [f32; 3]) -> Option<[[f32; 3]; 3]> {
    // Scale out the homography's arbitrary magnitude first.
    let s = libm::sqrtf(dot(a, a) + dot(b, b));
    if s.is_nan() || s <= 0.0 {
        return None;
    }
    let a = scale(a, 1.0 / s);
    let b = scale(b, 1.0 / s);
    let (m00, m01, m11) = (dot(a, a), dot(a, b), dot(b, b));
    let det = m00 * m11 - m01 * m01;
    if det.is_nan() || det <= 1e-12 {
        return None;
    }
    let sd = libm::sqrtf(det);
    let k = libm::sqrtf(m00 + m11 + 2.0 * sd);
    // sqrt(M) = (M + sqrt(det) I) / k; invert that 2x2.
    let (s00, s01, s11) = ((m00 + sd) / k, m01 / k, (m11 + sd) / k);
    let sdet = s00 * s11 - s01 * s01;
    let (i00, i01, i11) = (s11 / sdet, -s01 / sdet, s00 / sdet);
    let r1 = add(scale(a, i00), scale(b, i01));
    let r2 = add(scale(a, i01), scale(b, i11));
    let r3 = cross(r1, r2);
    Some(from_columns(r1, r2, r3))
}

/// Translation that best explains the normalised corners for a given rotation (linear
/// least squares on `x (R p + t)_z = (R p + t)_x`, and the same for y).
fn translation_for(
    r: &[[f32; 3]; 3],
    obj: &[[f32; 3]; 4],
    norm: &[[f32; 2]; 4],
) -> Option<[f32; 3]> {
    let mut a = nalgebra::Matrix3::<f32>::zeros();
    let mut rhs = nalgebra::Vector3::<f32>::zeros();
    for i in 0..4 {
        let q = mat_vec(r, obj[i]);
        let (x, y) = (norm[i][0], norm[i][1]);
        let rows = [
            ([1.0, 0.0, -x], x * q[2] - q[0]),
            ([0.0, 1.0, -y], y * q[2] - q[1]),
        ];
        for (row, b) in rows {
            for j in 0..3 {
                for k in 0..3 {
                    a[(j, k)] += row[j] * row[k];
                }
                rhs[j] += row[j] * b;
            }
        }
    }
    let t = a.cholesky()?.solve(&rhs);
    let t = [t[0], t[1], t[2]];
    if t.iter().all(|v| v.is_finite()) && t[2] > 0.0 {
        Some(t)
    } else {
        None
    }
}

/// Residuals (pixel-weighted normalised, 8) and RMS error of a pose; `None` if a corner
/// falls behind the camera.
fn residuals(
    r: &[[f32; 3]; 3],
    t: [f32; 3],
    obj: &[[f32; 3]; 4],
    norm: &[[f32; 2]; 4],
    w: [f32; 2],
) -> Option<([f32; 8], f32)> {
    let mut res = [0.0; 8];
    let mut sq = 0.0;
    for i in 0..4 {
        let p = add(mat_vec(r, obj[i]), t);
        if p[2].is_nan() || p[2] <= 1e-6 {
            return None;
        }
        res[2 * i] = w[0] * (p[0] / p[2] - norm[i][0]);
        res[2 * i + 1] = w[1] * (p[1] / p[2] - norm[i][1]);
        sq += res[2 * i] * res[2 * i] + res[2 * i + 1] * res[2 * i + 1];
    }
    Some((res, libm::sqrtf(sq * 0.25)))
}

/// Levenberg-Marquardt on the reprojection error: rotation updated on the left by a small
/// rotation vector, translation in steps scaled by the depth (balances the normal equations).
fn refine(
    mut r: [[f32; 3]; 3],
    mut t: [f32; 3],
    obj: &[[f32; 3]; 4],
    norm: &[[f32; 2]; 4],
    w: [f32; 2],
) -> Option<Candidate> {
    let (mut res, mut err) = residuals(&r, t, obj, norm, w)?;
    let depth = t[2];
    let mut lambda = 1e-3f32;
    for _ in 0..LM_ITERATIONS {
        let mut jtj = Matrix6::<f32>::zeros();
        let mut jtr = Vector6::<f32>::zeros();
        for i in 0..4 {
            let q = mat_vec(&r, obj[i]);
            let p = add(q, t);
            let iz = 1.0 / p[2];
            let du = [w[0] * iz, 0.0, -w[0] * p[0] * iz * iz];
            let dv = [0.0, w[1] * iz, -w[1] * p[1] * iz * iz];
            // d p / d omega_k = e_k x q; d p / d s_k = depth * e_k.
            let dp_dw = [[0.0, -q[2], q[1]], [q[2], 0.0, -q[0]], [-q[1], q[0], 0.0]];
            for (row, ri) in [(du, res[2 * i]), (dv, res[2 * i + 1])] {
                let mut jr = [0.0f32; 6];
                for k in 0..3 {
                    jr[k] = dot(row, dp_dw[k]);
                    jr[3 + k] = row[k] * depth;
                }
                // The upper triangle only: the lower one sums the same products in the
                // same order, so it is mirrored once below.
                for a in 0..6 {
                    for b in a..6 {
                        jtj[(a, b)] += jr[a] * jr[b];
                    }
                    jtr[a] += jr[a] * ri;
                }
            }
        }
        for a in 0..6 {
            for b in 0..a {
                jtj[(a, b)] = jtj[(b, a)];
            }
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut m = jtj;
            for d in 0..6 {
                m[(d, d)] += lambda * (jtj[(d, d)] + 1e-9);
            }
            let Some(chol) = m.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let step = chol.solve(&jtr);
            let rn = mat_mul(&matrix_from_rotvec([-step[0], -step[1], -step[2]]), &r);
            let tn = [
                t[0] - step[3] * depth,
                t[1] - step[4] * depth,
                t[2] - step[5] * depth,
            ];
            match residuals(&rn, tn, obj, norm, w) {
                Some((rs, e)) if e < err => {
                    let gain = err - e;
                    r = rn;
                    t = tn;
                    res = rs;
                    err = e;
                    lambda = (lambda * 0.3).max(1e-7);
                    improved = gain > err * 1e-5 + 1e-6;
                    break;
                }
                _ => lambda *= 8.0,
            }
        }
        if !improved {
            break;
        }
    }
    Some(Candidate {
        r: orthonormalize(&r),
        t,
        err,
    })
}

/// Gram-Schmidt clean-up of a nearly orthonormal rotation (rounding after many updates).
fn orthonormalize(r: &[[f32; 3]; 3]) -> [[f32; 3]; 3] {
    let c0 = [r[0][0], r[1][0], r[2][0]];
    let c1 = [r[0][1], r[1][1], r[2][1]];
    let (Some(x), Some(z)) = (normalize(c0), normalize(cross(c0, c1))) else {
        return *r;
    };
    from_columns(x, cross(z, x), z)
}

fn eye(i: usize, j: usize) -> f32 {
    if i == j {
        1.0
    } else {
        0.0
    }
}
