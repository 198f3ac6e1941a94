//! The table frame and planar poses: tag poses in, the board's frame and each tag's (x, y, theta) out.
//!
//! Every tag lies on one table, so the plane is fitted to all visible tags, not to three:
//! a consensus search over triples of tag centres rejects tags that are held up or badly
//! measured, then a least-squares fit over the agreeing ones fixes the plane. The board
//! tags (roles by ID, see [`Roles`]) give origin and axes. A tag's planar pose comes from
//! its four corner rays cut with that plane, which avoids the tilt ambiguity of a single
//! small tag entirely: a head-on tag cannot flip.
//!
//! Board frame: origin at the centre of the upper-left board tag, x toward the upper-right
//! tag, y in the plane toward the lower side (the lower-right tag), z into the table,
//! millimetres. The fourth, lower-left corner mirrors the upper-right one through the
//! centre of the upper-left/lower-right diagonal (a parallelogram).

use crate::pose::{add, cross, dot, from_columns, normalize, scale, sub, TagPose};
use trax_model::board;

/// Which tag IDs mark the board's corners: `trax_model`'s
/// [`BoardIds`](trax_model::board::BoardIds), re-exported under the tracker's name (the same
/// type, not a copy).
pub use trax_model::board::BoardIds as Roles;

/// Largest pose ambiguity (see [`TagPose::ambiguity`]) at which a tag's tilt counts in the
/// lifted test.
pub const MAX_TILT_AMBIGUITY: f32 = 0.5;

/// Thresholds of the plane fit and of the lifted test; see each field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableParams {
    /// A tag centre farther than this from a candidate plane does not support it, in mm
    /// (default 8: single-tag depth errors at 500 mm stay below about 3 mm).
    pub plane_inlier_mm: f32,
    /// A tag whose 3D centre is farther than this from the table is lifted, in mm
    /// (default 12; raise for thick tiles).
    pub lift_mm: f32,
    /// Corner error, in pixels, that the lifted test allows a tag's single-view pose
    /// (default 2.0). A tag's depth from one view is known to about z^2 e / (f S) (distance
    /// z, corner error e, focal length f, tag side S): a 25 px tag 1 m away is uncertain by
    /// tens of mm, so its lift threshold grows past `lift_mm` to that.
    pub lift_corner_px: f32,
    /// A tag whose face is tilted more than this from the table is lifted, in degrees
    /// (default 30; only trusted when the tag's pose is not ambiguous).
    pub lift_deg: f32,
}

impl TableParams {
    /// How far the single-view depth of `pose` may be off with `lift_corner_px` of corner
    /// error, mm: z^2 e / (f S) for distance z, focal length `focal_px` and tag side
    /// `tag_mm` (0 when either is not positive).
    pub fn depth_slack_mm(&self, pose: &TagPose, focal_px: f32, tag_mm: f32) -> f32 {
        let z = libm::sqrtf(dot(pose.t, pose.t));
        if focal_px > 0.0 && tag_mm > 0.0 {
            self.lift_corner_px * z * z / (focal_px * tag_mm)
        } else {
            0.0
        }
    }
}

impl Default for TableParams {
    fn default() -> Self {
        TableParams {
            plane_inlier_mm: 8.0,
            lift_mm: 12.0,
            lift_corner_px: 2.0,
            lift_deg: 30.0,
        }
    }
}

/// A tag's position on the board.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Planar {
    /// Tag centre along the board x axis, mm.
    pub x_mm: f32,
    /// Tag centre along the board y axis, mm.
    pub y_mm: f32,
    /// Angle from the board x axis to the tag's x axis, positive toward +y, in (-180, 180].
    pub theta_deg: f32,
}

/// One tag of the current frame as the table fit needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TagGeometry {
    /// Tag ID.
    pub id: u16,
    /// Its 3D pose.
    pub pose: TagPose,
    /// Its corners undistorted to normalised coordinates (TL, TR, BR, BL).
    pub norm: [[f32; 2]; 4],
    /// How far its single-view depth may be off, mm ([`TableParams::depth_slack_mm`]): a
    /// board tag this far off the plane still counts as lying on it.
    pub depth_slack_mm: f32,
    /// Its printed side, mm, when all four corners were measured; 0 when a corner was
    /// inferred under a cover. Tags with a side refine the plane by their outlines
    /// (see [`TableFrame::from_tags`]).
    pub side_mm: f32,
}

/// Why no table frame could be built from a frame's tags.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum TableError {
    /// A board tag is not in view (the ID of the missing role).
    MissingBoardTag(u16),
    /// A board ID is seen more than once and no earlier table tells which one is the board.
    DuplicateBoardTag(u16),
    /// Fewer than three tags agree on a plane.
    NoPlane,
    /// The board tags are (nearly) on one line, or the rays miss the plane.
    Degenerate,
    /// The lower-right tag lies on the upper side of the x axis: roles swapped or the
    /// camera sees the table from below.
    Mirrored,
}

impl core::fmt::Display for TableError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            TableError::MissingBoardTag(id) => {
                write!(f, "board tag {id} is not in view: uncover it or widen the camera's view")
            }
            TableError::DuplicateBoardTag(id) => write!(
                f,
                "board tag ID {id} is seen more than once: use IDs for the board tags that no other tag uses"
            ),
            TableError::NoPlane => {
                write!(f, "fewer than three tags lie on one plane: put the board tags flat on the table")
            }
            TableError::Degenerate => {
                write!(f, "the board tags are on one line: place them at three corners of the play area")
            }
            TableError::Mirrored => write!(
                f,
                "the lower-right board tag is above the x axis: check the board tag roles (upper-left, upper-right, lower-right)"
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for TableError {}

/// The table plane and the board frame on it, in the camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableFrame {
    /// Rotation board -> camera, row-major (columns: board x, y, z axes in the camera frame).
    pub r: [[f32; 3]; 3],
    /// Board origin (centre of the upper-left board tag) in the camera frame, mm.
    pub t: [f32; 3],
    /// Board corners UL, UR, LR, LL (tag centres; LL mirrored) in board coordinates, mm.
    pub corners_mm: [[f32; 2]; 4],
    /// Tags that agreed on the plane (the fit used them all).
    pub plane_tags: u8,
    /// RMS distance of those tags' centres from the plane, mm.
    pub plane_rms_mm: f32,
}

impl TableFrame {
    /// Builds the frame from one frame's tags. When a board ID appears twice, `prior` (the
    /// table of an earlier frame) picks the one nearest its old place. A board tag more than
    /// `lift_mm` off the fitted plane counts as missing.
    ///
    /// The tilt of the plane through the tag centres is then refined on the outlines of the
    /// tags that agree with it (`refine_plane`): a small, far tag's single-view depth is
    /// off by several per cent, which tilts a plane through the centres and puts the far
    /// board corners tens of mm from their place, while every tag's outline, cut with the
    /// right plane, is a square of its printed side.
    pub fn from_tags(
        tags: &[TagGeometry],
        roles: &Roles,
        params: &TableParams,
        prior: Option<&TableFrame>,
    ) -> Result<TableFrame, TableError> {
        let (normal, dist, count, rms) = fit_plane(tags, params.plane_inlier_mm)?;
        let supports =
            |t: &TagGeometry| libm::fabsf(dot(normal, t.pose.t) - dist) < params.plane_inlier_mm;
        let (normal, dist) = refine_plane(tags, &supports, normal, dist);
        let mut centres = [[0.0f32; 3]; 3];
        for (k, id) in [roles.board_ul, roles.board_ur, roles.board_lr]
            .into_iter()
            .enumerate()
        {
            let mut found: Option<[f32; 3]> = None;
            let mut best_d = f32::INFINITY;
            let mut seen = 0;
            // A board tag picked up off the table is not where the board corner is.
            // A far or small tag's depth is uncertain (a hot spot thins its border, moving
            // it tens of mm): its own slack applies, as in the lifted test.
            let on_table = |t: &&TagGeometry| {
                libm::fabsf(dot(normal, t.pose.t) - dist) <= params.lift_mm.max(t.depth_slack_mm)
            };
            for tag in tags.iter().filter(|t| t.id == id).filter(on_table) {
                let Some(c) = plane_centre(normal, dist, &tag.norm) else {
                    continue;
                };
                seen += 1;
                let d = match prior {
                    Some(p) => {
                        let old = p.board_to_camera([p.corners_mm[k][0], p.corners_mm[k][1], 0.0]);
                        let e = sub(c, old);
                        dot(e, e)
                    }
                    None => 0.0,
                };
                if d < best_d {
                    best_d = d;
                    found = Some(c);
                }
            }
            if seen > 1 && prior.is_none() {
                return Err(TableError::DuplicateBoardTag(id));
            }
            centres[k] = found.ok_or(TableError::MissingBoardTag(id))?;
        }
        let x = normalize(sub(centres[1], centres[0])).ok_or(TableError::Degenerate)?;
        // Remove any component along the normal left by rounding.
        let x = normalize(sub(x, scale(normal, dot(x, normal)))).ok_or(TableError::Degenerate)?;
        let y = cross(normal, x);
        let frame = TableFrame {
            r: from_columns(x, y, normal),
            t: centres[0],
            corners_mm: [[0.0; 2]; 4],
            plane_tags: count,
            plane_rms_mm: rms,
        };
        let ur = frame.camera_to_board(centres[1]);
        let lr = frame.camera_to_board(centres[2]);
        let span = libm::sqrtf(ur[0] * ur[0] + ur[1] * ur[1]);
        if span.is_nan() || span <= 1.0 || libm::fabsf(lr[1]) < 0.02 * span {
            return Err(TableError::Degenerate);
        }
        if lr[1] < 0.0 {
            return Err(TableError::Mirrored);
        }
        Ok(TableFrame {
            corners_mm: [
                [0.0, 0.0],
                [ur[0], ur[1]],
                [lr[0], lr[1]],
                [lr[0] - ur[0], lr[1] - ur[1]],
            ],
            ..frame
        })
    }

    /// The table's unit normal in the camera frame, pointing into the table (away from the camera).
    pub fn normal(&self) -> [f32; 3] {
        [self.r[0][2], self.r[1][2], self.r[2][2]]
    }

    /// Board point (mm, z into the table) in the camera frame
    /// ([`trax_model::board::board_to_camera`] with this frame's `r` and `t`).
    pub fn board_to_camera(&self, p: [f32; 3]) -> [f32; 3] {
        board::board_to_camera(&self.r, self.t, p)
    }

    /// Camera-frame point in board coordinates (mm, z into the table)
    /// ([`trax_model::board::camera_to_board`] with this frame's `r` and `t`).
    pub fn camera_to_board(&self, p: [f32; 3]) -> [f32; 3] {
        board::camera_to_board(&self.r, self.t, p)
    }

    /// Board (x, y) where the ray through the normalised point `n` meets the table.
    pub fn intersect(&self, n: [f32; 2]) -> Option<[f32; 2]> {
        let p = ray_plane(self.normal(), dot(self.normal(), self.t), n)?;
        let b = self.camera_to_board(p);
        Some([b[0], b[1]])
    }

    /// Planar pose of a tag from its normalised corners (TL, TR, BR, BL), with the RMS
    /// residual of the rigid fit in mm (large for a tag that is not flat on the table).
    pub fn planar(&self, norm: &[[f32; 2]; 4], tag_mm: f32) -> Option<(Planar, f32)> {
        let model = square_model(tag_mm);
        let mut b = [[0.0f32; 2]; 4];
        for i in 0..4 {
            b[i] = self.intersect(norm[i])?;
        }
        let ([cx, cy], sc, ss) = square_fit(&b, tag_mm);
        let theta = libm::atan2f(ss, sc);
        let (s, c) = libm::sincosf(theta);
        let mut sq = 0.0;
        for i in 0..4 {
            let px = cx + c * model[i][0] - s * model[i][1];
            let py = cy + s * model[i][0] + c * model[i][1];
            sq += (px - b[i][0]) * (px - b[i][0]) + (py - b[i][1]) * (py - b[i][1]);
        }
        let planar = Planar {
            x_mm: cx,
            y_mm: cy,
            theta_deg: wrap_deg(theta.to_degrees()),
        };
        if !(planar.x_mm.is_finite() && planar.y_mm.is_finite() && planar.theta_deg.is_finite()) {
            return None;
        }
        Some((planar, libm::sqrtf(sq * 0.25)))
    }

    /// Height of a tag's 3D centre above the table, mm (positive toward the camera).
    pub fn height_mm(&self, pose: &TagPose) -> f32 {
        dot(self.normal(), sub(self.t, pose.t))
    }

    /// Angle in degrees between a tag's face and the table. When the pose is ambiguous
    /// (`ambiguity > 0.5`) the smaller of its two planar candidates' angles is used, so a
    /// flat tag whose tilt flipped is not mistaken for a tilted one.
    pub fn tilt_deg(&self, pose: &TagPose) -> f32 {
        let up = scale(self.normal(), -1.0);
        let m = pose.normal();
        let mut c = dot(m, up);
        if pose.ambiguity > 0.5 {
            if let Some(v) = normalize(pose.t) {
                let mirrored = sub(scale(v, 2.0 * dot(v, m)), m);
                c = c.max(dot(mirrored, up));
            }
        }
        libm::acosf(c.clamp(-1.0, 1.0)).to_degrees()
    }

    /// True when the tag's 3D pose puts it off the table by more than the lift thresholds:
    /// `lift_mm`, or for a far or small tag what `lift_corner_px` of corner error allows
    /// (seen through a lens of focal length `focal_px`, tags of side `tag_mm`); or tilted
    /// by more than `lift_deg`, where the pose's tilt can be trusted.
    pub fn is_lifted(
        &self,
        pose: &TagPose,
        params: &TableParams,
        focal_px: f32,
        tag_mm: f32,
    ) -> bool {
        let depth_slack = params.depth_slack_mm(pose, focal_px, tag_mm);
        let allowed = params.lift_mm.max(depth_slack);
        // The tilt of a pose that is as uncertain as that, or whose mirror candidate fitted
        // almost as well, says nothing: the mirror pose tilts the tag the other way.
        let tilt_known = depth_slack <= 2.0 * params.lift_mm && pose.ambiguity < MAX_TILT_AMBIGUITY;
        libm::fabsf(self.height_mm(pose)) > allowed
            || (tilt_known && self.tilt_deg(pose) > params.lift_deg)
    }

    /// Blend toward `newer` by `alpha` (0 keeps self, 1 takes newer): smooths the frame of a
    /// fixed camera over many frames. Axes are re-orthonormalised.
    pub fn blended(&self, newer: &TableFrame, alpha: f32) -> TableFrame {
        let mix = |a: [f32; 3], b: [f32; 3]| add(scale(a, 1.0 - alpha), scale(b, alpha));
        let col = |m: &[[f32; 3]; 3], j: usize| [m[0][j], m[1][j], m[2][j]];
        let z = normalize(mix(col(&self.r, 2), col(&newer.r, 2))).unwrap_or(col(&self.r, 2));
        let x0 = mix(col(&self.r, 0), col(&newer.r, 0));
        let x = normalize(sub(x0, scale(z, dot(x0, z)))).unwrap_or(col(&self.r, 0));
        let corners = core::array::from_fn(|i| {
            core::array::from_fn(|k| {
                self.corners_mm[i][k] * (1.0 - alpha) + newer.corners_mm[i][k] * alpha
            })
        });
        TableFrame {
            r: from_columns(x, cross(z, x), z),
            t: mix(self.t, newer.t),
            corners_mm: corners,
            plane_tags: newer.plane_tags,
            plane_rms_mm: newer.plane_rms_mm,
        }
    }

    /// How far `other` is from this frame: (largest board-corner displacement in mm,
    /// rotation angle in degrees).
    pub fn difference(&self, other: &TableFrame) -> (f32, f32) {
        let mut worst = 0.0f32;
        for c in &self.corners_mm {
            let a = self.board_to_camera([c[0], c[1], 0.0]);
            let b = other.board_to_camera([c[0], c[1], 0.0]);
            let e = sub(a, b);
            worst = worst.max(libm::sqrtf(dot(e, e)));
        }
        (
            worst,
            trax_model::rotation::angle_between_deg(&self.r, &other.r),
        )
    }
}

/// An angle wrapped into (-180, 180]: `trax_model`'s, re-exported for the tracker's users.
pub use trax_model::rotation::wrap_deg;

/// Camera-frame point where the ray through normalised `n` meets the plane `normal . X = dist`.
fn ray_plane(normal: [f32; 3], dist: f32, n: [f32; 2]) -> Option<[f32; 3]> {
    let d = [n[0], n[1], 1.0];
    let den = dot(normal, d);
    if den.is_nan() || libm::fabsf(den) <= 1e-6 {
        return None;
    }
    let s = dist / den;
    if s.is_nan() || s <= 0.0 {
        return None;
    }
    Some(scale(d, s))
}

/// Centre of a tag on the plane: the mean of its four corner rays cut with the plane.
fn plane_centre(normal: [f32; 3], dist: f32, norm: &[[f32; 2]; 4]) -> Option<[f32; 3]> {
    let mut c = [0.0; 3];
    for n in norm {
        c = add(c, ray_plane(normal, dist, *n)?);
    }
    Some(scale(c, 0.25))
}

/// Robust plane through the tag centres: the triple supported by the most centres (ties:
/// lower squared residual), then least squares over its supporters. Returns the unit normal
/// pointing away from the camera, the distance from the camera, the supporters and the RMS.
fn fit_plane(tags: &[TagGeometry], inlier_mm: f32) -> Result<([f32; 3], f32, u8, f32), TableError> {
    let n = tags.len();
    if n < 3 {
        return Err(TableError::NoPlane);
    }
    let mut best: Option<([f32; 3], f32, usize, f32)> = None;
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let (a, b, c) = (tags[i].pose.t, tags[j].pose.t, tags[k].pose.t);
                let Some(nrm) = normalize(cross(sub(b, a), sub(c, a))) else {
                    continue;
                };
                let d = dot(nrm, a);
                let (mut count, mut sq) = (0usize, 0.0f32);
                for t in tags {
                    let e = dot(nrm, t.pose.t) - d;
                    if libm::fabsf(e) < inlier_mm {
                        count += 1;
                        sq += e * e;
                    }
                }
                let better = match best {
                    None => true,
                    Some((_, _, bc, bs)) => count > bc || (count == bc && sq < bs),
                };
                if better {
                    best = Some((nrm, d, count, sq));
                }
            }
        }
    }
    let (nrm0, d0, count, _) = best.ok_or(TableError::NoPlane)?;
    if count < 3 {
        return Err(TableError::NoPlane);
    }
    // Least squares over the supporters: centroid and the covariance's weakest direction.
    let inlier = |t: &TagGeometry| libm::fabsf(dot(nrm0, t.pose.t) - d0) < inlier_mm;
    let mut centroid = [0.0; 3];
    for t in tags.iter().filter(|t| inlier(t)) {
        centroid = add(centroid, t.pose.t);
    }
    centroid = scale(centroid, 1.0 / count as f32);
    let mut cov = nalgebra::Matrix3::<f32>::zeros();
    for t in tags.iter().filter(|t| inlier(t)) {
        let e = sub(t.pose.t, centroid);
        for r in 0..3 {
            for c in 0..3 {
                cov[(r, c)] += e[r] * e[c];
            }
        }
    }
    let eig = nalgebra::SymmetricEigen::new(cov);
    let mut kmin = 0;
    for k in 1..3 {
        if eig.eigenvalues[k] < eig.eigenvalues[kmin] {
            kmin = k;
        }
    }
    let v = eig.eigenvectors.column(kmin);
    let mut nrm = normalize([v[0], v[1], v[2]]).ok_or(TableError::NoPlane)?;
    if dot(nrm, centroid) < 0.0 {
        nrm = scale(nrm, -1.0);
    }
    let dist = dot(nrm, centroid);
    let mut sq = 0.0;
    for t in tags.iter().filter(|t| inlier(t)) {
        let e = dot(nrm, t.pose.t) - dist;
        sq += e * e;
    }
    if dist.is_nan() || dist <= 0.0 {
        return Err(TableError::NoPlane);
    }
    Ok((
        nrm,
        dist,
        count.min(255) as u8,
        libm::sqrtf(sq / count as f32),
    ))
}

/// Gauss-Newton steps of [`refine_plane`] at most.
const REFINE_STEPS: usize = 8;
/// RMS corner residual, in normalised image units, at which a tag's weight in
/// [`refine_plane`] halves (about 1 px through a 600 px lens): a tag whose outline fits no
/// square on the plane (a misread corner, a bent card, a small tag seen edge-on whose acute
/// corners are a pixel or two off) pulls little.
const REFINE_SCALE: f32 = 1.5e-3;

/// An orthonormal pair spanning the plane with unit normal `n`.
fn plane_basis(n: [f32; 3]) -> ([f32; 3], [f32; 3]) {
    let seed = if libm::fabsf(n[0]) < 0.8 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let u = normalize(sub(seed, scale(n, dot(seed, n)))).unwrap_or([1.0, 0.0, 0.0]);
    (u, cross(n, u))
}

/// The tag model's corners TL, TR, BR, BL for side `side`, centred. Tag (X, Y) lies on the
/// board at c + Rot(theta) (X, -Y): the tag's z points out of the face, toward the camera,
/// and the board's z into the table.
fn square_model(side: f32) -> [[f32; 2]; 4] {
    let h = side * 0.5;
    [[-h, -h], [h, -h], [h, h], [-h, h]]
}

/// The rigid move of the tag model of side `side` that best fits `b` (four points in a
/// plane's coordinates, TL, TR, BR, BL), least squares in closed form: the centre and the
/// unnormalised (cos, sin) of its angle.
fn square_fit(b: &[[f32; 2]; 4], side: f32) -> ([f32; 2], f32, f32) {
    let model = square_model(side);
    let c = trax_model::tag::centre(b);
    let (mut sc, mut ss) = (0.0, 0.0);
    for i in 0..4 {
        let (bx, by) = (b[i][0] - c[0], b[i][1] - c[1]);
        sc += model[i][0] * bx + model[i][1] * by;
        ss += model[i][0] * by - model[i][1] * bx;
    }
    (c, sc, ss)
}

/// Reprojection residuals (normalised units, x and y of the four corners) of tag `t` laid
/// flat on the plane `normal . X = dist`: its corner rays cut with the plane, the best square
/// of its side fitted there, and that square's corners projected back. `None` when a ray
/// misses the plane.
fn outline_residuals(normal: [f32; 3], dist: f32, t: &TagGeometry) -> Option<[f32; 8]> {
    let (u, v) = plane_basis(normal);
    let mut b = [[0.0f32; 2]; 4];
    for (k, n) in t.norm.iter().enumerate() {
        let p = ray_plane(normal, dist, *n)?;
        b[k] = [dot(p, u), dot(p, v)];
    }
    let (c, sc, ss) = square_fit(&b, t.side_mm);
    let r = libm::hypotf(sc, ss);
    let (cs, sn) = if r > 0.0 {
        (sc / r, ss / r)
    } else {
        (1.0, 0.0)
    };
    let model = square_model(t.side_mm);
    let origin = scale(normal, dist);
    let mut r = [0.0f32; 8];
    for k in 0..4 {
        let (mx, my) = (model[k][0], model[k][1]);
        let pu = c[0] + cs * mx - sn * my;
        let pv = c[1] + sn * mx + cs * my;
        let p = add(origin, add(scale(u, pu), scale(v, pv)));
        if p[2] <= 1e-3 {
            return None;
        }
        r[2 * k] = p[0] / p[2] - t.norm[k][0];
        r[2 * k + 1] = p[1] / p[2] - t.norm[k][1];
    }
    Some(r)
}

/// The plane through `pivot` whose normal is `normal` tipped by `step` radians along
/// `basis`: (unit normal, distance from the camera); `None` when it would face away.
fn tipped(
    normal: [f32; 3],
    basis: ([f32; 3], [f32; 3]),
    pivot: [f32; 3],
    step: [f32; 2],
) -> Option<([f32; 3], f32)> {
    let n = normalize(add(
        normal,
        add(scale(basis.0, step[0]), scale(basis.1, step[1])),
    ))?;
    let d = dot(n, pivot);
    (d > 0.0 && d.is_finite()).then_some((n, d))
}

/// Weighted squared reprojection error of the outlines of the tags `use_tag` accepts against
/// the plane through `pivot` with normal `normal`, and with `basis` the normal equations
/// (J^T J, J^T r) of a tip along it.
fn outline_cost(
    tags: &[TagGeometry],
    use_tag: &dyn Fn(&TagGeometry) -> bool,
    normal: [f32; 3],
    pivot: [f32; 3],
    basis: Option<([f32; 3], [f32; 3])>,
) -> (f32, [[f32; 2]; 2], [f32; 2], usize) {
    const H: f32 = 1e-3;
    let (mut cost, mut jtj, mut jtr, mut used) = (0.0f32, [[0.0f32; 2]; 2], [0.0f32; 2], 0);
    let dist = dot(normal, pivot);
    for t in tags.iter().filter(|t| t.side_mm > 0.0 && use_tag(t)) {
        let Some(r0) = outline_residuals(normal, dist, t) else {
            continue;
        };
        let sq: f32 = r0.iter().map(|e| e * e).sum();
        // Cauchy weight on the tag's RMS corner residual.
        let w = 1.0 / (1.0 + sq * 0.125 / (REFINE_SCALE * REFINE_SCALE));
        cost += w * sq;
        used += 1;
        let Some(basis) = basis else {
            continue;
        };
        let mut j = [[0.0f32; 8]; 2];
        let mut ok = true;
        for (k, jk) in j.iter_mut().enumerate() {
            let mut h = [0.0; 2];
            h[k] = H;
            match tipped(normal, basis, pivot, h).and_then(|(n, d)| outline_residuals(n, d, t)) {
                Some(r1) => {
                    for i in 0..8 {
                        jk[i] = (r1[i] - r0[i]) / H;
                    }
                }
                None => ok = false,
            }
        }
        if !ok {
            continue;
        }
        for a in 0..2 {
            for b in 0..2 {
                jtj[a][b] += w * (0..8).map(|i| j[a][i] * j[b][i]).sum::<f32>();
            }
            jtr[a] += w * (0..8).map(|i| j[a][i] * r0[i]).sum::<f32>();
        }
    }
    (cost, jtj, jtr, used)
}

/// Refines the tilt of the plane `(normal, dist)` on the outlines of the tags `supports`
/// accepts whose four corners were measured: damped Gauss-Newton on their corners'
/// reprojection error, each tag laid flat as the square of its printed side that fits best.
/// The plane keeps passing through the supporters' centres weighted by their depth's
/// precision (1 / slack^2: a near tag's depth counts, a far one's hardly). A plane through
/// the centres alone weighs a far tag's single-view depth, off by several per cent, like a
/// near one's and tilts with it; the outlines tell the tilt by every tag's foreshortening
/// and size across the table. The distance is not refined: on the tuning frames a free
/// distance put a dim board 2 % too far (the edges of dim, blurred tags sit a few tenths of
/// a pixel inward, which shrinks every outline alike), the centres' depths 1.2 %. Returns the
/// plane unchanged with fewer than two such tags or when no step lowers the error.
fn refine_plane(
    tags: &[TagGeometry],
    supports: &dyn Fn(&TagGeometry) -> bool,
    normal: [f32; 3],
    dist: f32,
) -> ([f32; 3], f32) {
    let (mut sum, mut weight) = ([0.0f32; 3], 0.0f32);
    for t in tags.iter().filter(|t| supports(t)) {
        let s = t.depth_slack_mm.max(1.0);
        let w = 1.0 / (s * s);
        sum = add(sum, scale(t.pose.t, w));
        weight += w;
    }
    if weight <= 0.0 {
        return (normal, dist);
    }
    let pivot = scale(sum, 1.0 / weight);
    let mut n = normal;
    let mut lambda = 1e-3f32;
    for _ in 0..REFINE_STEPS {
        let basis = plane_basis(n);
        let (cost, jtj, jtr, used) = outline_cost(tags, supports, n, pivot, Some(basis));
        if used < 2 || cost <= 0.0 {
            break;
        }
        let mut improved = false;
        for _ in 0..4 {
            let a = [
                [jtj[0][0] * (1.0 + lambda), jtj[0][1]],
                [jtj[1][0], jtj[1][1] * (1.0 + lambda)],
            ];
            let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
            if det.is_nan() || libm::fabsf(det) <= 1e-20 {
                lambda *= 10.0;
                continue;
            }
            let step = [
                (-jtr[0] * a[1][1] + jtr[1] * a[0][1]) / det,
                (-jtr[1] * a[0][0] + jtr[0] * a[1][0]) / det,
            ];
            let Some((n1, _)) = tipped(n, basis, pivot, step) else {
                lambda *= 10.0;
                continue;
            };
            let (c1, _, _, _) = outline_cost(tags, supports, n1, pivot, None);
            if c1 < cost {
                n = n1;
                lambda = (lambda * 0.1).max(1e-6);
                // A tip of a hundredth of a degree: done.
                improved = step.iter().any(|s| libm::fabsf(*s) > 2e-4);
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    let d = dot(n, pivot);
    if d > 0.0 && d.is_finite() {
        (n, d)
    } else {
        (normal, dist)
    }
}
