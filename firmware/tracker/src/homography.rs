//! The plane-to-image homography of one tag: four undistorted corners in, a 3x3 matrix out.
//!
//! Four correspondences fix a homography exactly, so no least-squares DLT is needed: the
//! square-to-quad solution (Heckbert 1989) is solved in closed form. It is computed on the
//! quad translated to its centroid and scaled to unit mean radius (Hartley's normalisation),
//! which keeps f32 accurate for small tags far from the image centre, then mapped back.

use trax_model::linalg::mat_mul as mul3;

/// A 3x3 homography acting on homogeneous 2D points: `x ~ H * [X, Y, 1]`, row-major.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homography(pub [[f32; 3]; 3]);

/// The tag square in units of half a side, in corner order TL, TR, BR, BL (docs/tag-spec.md:
/// y toward the slot side). Multiply by `S / 2` for millimetres.
pub const UNIT_SQUARE: [[f32; 2]; 4] = trax_model::tag::UNIT_CORNERS;

impl Homography {
    /// The homography taking [`UNIT_SQUARE`] to `quad` (same corner order); `None` when the
    /// quad is degenerate (three corners on a line, non-finite input).
    pub fn from_unit_square(quad: &[[f32; 2]; 4]) -> Option<Homography> {
        if quad.iter().flatten().any(|v| !v.is_finite()) {
            return None;
        }
        let [cx, cy] = trax_model::tag::centre(quad);
        let mut radius = 0.0;
        for p in quad {
            radius += libm::sqrtf((p[0] - cx) * (p[0] - cx) + (p[1] - cy) * (p[1] - cy));
        }
        radius *= 0.25;
        if radius.is_nan() || radius <= 0.0 {
            return None;
        }
        let s = 1.0 / radius;
        let q: [[f32; 2]; 4] =
            core::array::from_fn(|i| [(quad[i][0] - cx) * s, (quad[i][1] - cy) * s]);

        // Heckbert's unit square (0,0),(1,0),(1,1),(0,1) -> q0..q3.
        let dx1 = q[1][0] - q[2][0];
        let dx2 = q[3][0] - q[2][0];
        let dx3 = q[0][0] - q[1][0] + q[2][0] - q[3][0];
        let dy1 = q[1][1] - q[2][1];
        let dy2 = q[3][1] - q[2][1];
        let dy3 = q[0][1] - q[1][1] + q[2][1] - q[3][1];
        let den = dx1 * dy2 - dx2 * dy1;
        if den.is_nan() || libm::fabsf(den) <= 1e-6 {
            return None;
        }
        let g = (dx3 * dy2 - dx2 * dy3) / den;
        let h = (dx1 * dy3 - dx3 * dy1) / den;
        let a = [
            [
                q[1][0] - q[0][0] + g * q[1][0],
                q[3][0] - q[0][0] + h * q[3][0],
                q[0][0],
            ],
            [
                q[1][1] - q[0][1] + g * q[1][1],
                q[3][1] - q[0][1] + h * q[3][1],
                q[0][1],
            ],
            [g, h, 1.0],
        ];
        // Unit-square (s, t) from the tag square: s = (X + 1) / 2, t = (1 - Y) / 2.
        let sq = [[0.5, 0.0, 0.5], [0.0, -0.5, 0.5], [0.0, 0.0, 1.0]];
        // Denormalise: x = cx + radius * x'.
        let tinv = [[radius, 0.0, cx], [0.0, radius, cy], [0.0, 0.0, 1.0]];
        let m = mul3(&tinv, &mul3(&a, &sq));
        if m.iter().flatten().any(|v| !v.is_finite()) {
            return None;
        }
        Some(Homography(m))
    }

    /// Image of the plane point `p`; `None` when it maps to infinity.
    pub fn map(&self, p: [f32; 2]) -> Option<[f32; 2]> {
        let m = &self.0;
        let w = m[2][0] * p[0] + m[2][1] * p[1] + m[2][2];
        if w.is_nan() || libm::fabsf(w) <= 1e-12 {
            return None;
        }
        Some([
            (m[0][0] * p[0] + m[0][1] * p[1] + m[0][2]) / w,
            (m[1][0] * p[0] + m[1][1] * p[1] + m[1][2]) / w,
        ])
    }
}
