//! Quads: an outer border's points in, four rough corners of a plausible projected square out.
//!
//! The corners come from extreme points (farthest from the centroid, farthest from that,
//! farthest from their diagonal on either side), which for any convex quadrilateral are its
//! vertices; every hull point must then lie close to one of the four sides, so blobs are
//! rejected. The corners are returned clockwise on screen.

use crate::storage::{Buf, BufferId, Sizes, StorageError};

/// Why a border is not a tag candidate (counted for statistics and debugging).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QuadReject {
    /// Fewer points than a tag's outline needs.
    TooFewPoints,
    /// Not four clear vertices.
    NotQuad,
    /// Border points stray too far from the four sides.
    NotStraight,
    /// Not convex, or a corner angle outside 20..160 degrees.
    NotConvex,
    /// Area below the minimum or above the maximum.
    Size,
    /// Opposite sides too different for a square seen at up to ~70 degrees.
    Implausible,
}

/// Acceptance limits for quads.
#[derive(Debug, Clone, Copy)]
pub struct QuadParams {
    /// Smallest quad area in square pixels.
    pub min_area: f32,
    /// Largest quad area in square pixels.
    pub max_area: f32,
}

/// Four corners, clockwise on screen (image y grows downward), first corner arbitrary.
pub type Quad = [[f32; 2]; 4];

/// The mean of a quad's four corners: `trax_model`'s [`trax_model::tag::centre`],
/// re-exported where the stages have always called it.
pub use trax_model::tag::centre;

fn dist2(a: [f32; 2], b: [f32; 2]) -> f32 {
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    dx * dx + dy * dy
}

fn cross(o: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// The mean length of a quad's four sides, px.
pub fn mean_side(q: &Quad) -> f32 {
    let mut s = 0.0;
    for i in 0..4 {
        let j = (i + 1) % 4;
        s += libm::hypotf(q[j][0] - q[i][0], q[j][1] - q[i][1]);
    }
    s * 0.25
}

/// Signed area, positive when the corners run clockwise on screen.
pub fn signed_area(q: &Quad) -> f32 {
    let mut s = 0.0;
    for i in 0..4 {
        let (a, b) = (q[i], q[(i + 1) % 4]);
        s += a[0] * b[1] - b[0] * a[1];
    }
    0.5 * s
}

/// The quad stage's memory; each buffer needs [`Sizes::len`] of its [`BufferId`].
#[derive(Debug)]
pub struct QuadStorage<'a> {
    /// [`BufferId::RowMin`].
    pub row_min: Buf<'a, u16>,
    /// [`BufferId::RowMax`].
    pub row_max: Buf<'a, u16>,
    /// [`BufferId::Hull`].
    pub hull: Buf<'a, [f32; 2]>,
}

impl QuadStorage<'_> {
    /// Items buffer `b` needs for `sizes`; 0 for the buffers of other stages.
    pub const fn len(sizes: &Sizes, b: BufferId) -> usize {
        match b {
            BufferId::RowMin | BufferId::RowMax => sizes.height,
            BufferId::Hull => 4 * sizes.height + 4,
            _ => 0,
        }
    }
}

#[cfg(feature = "alloc")]
impl QuadStorage<'static> {
    /// Every buffer of `sizes` in its own allocation, made once.
    pub fn boxed(sizes: &Sizes) -> Result<Self, StorageError> {
        Ok(QuadStorage {
            row_min: Buf::filled(
                BufferId::RowMin,
                QuadStorage::len(sizes, BufferId::RowMin),
                u16::MAX,
            )?,
            row_max: Buf::filled(
                BufferId::RowMax,
                QuadStorage::len(sizes, BufferId::RowMax),
                0,
            )?,
            hull: Buf::filled(
                BufferId::Hull,
                QuadStorage::len(sizes, BufferId::Hull),
                [0.0; 2],
            )?,
        })
    }
}

/// Scratch space for [`fit`], sized once for the frame height.
#[derive(Debug)]
pub struct QuadScratch<'a> {
    row_min: Buf<'a, u16>,
    row_max: Buf<'a, u16>,
    hull: Buf<'a, [f32; 2]>,
    /// Points of the last border's hull at the start of `hull`.
    hull_len: usize,
}

/// Sizes of the quad buffers for frames of `height` rows.
fn quad_sizes(height: usize) -> Sizes {
    Sizes {
        width: 0,
        height,
        max_tags: 0,
        max_contour_points: 0,
        max_contours: 0,
        max_tracks: 0,
    }
}

impl<'a> QuadScratch<'a> {
    /// Scratch for borders inside a frame of `height` rows in `storage`; checks each
    /// buffer's length.
    pub fn new(height: usize, storage: QuadStorage<'a>) -> Result<Self, StorageError> {
        let sizes = quad_sizes(height);
        let mut row_min = storage
            .row_min
            .fit(BufferId::RowMin, QuadStorage::len(&sizes, BufferId::RowMin))?;
        let mut row_max = storage
            .row_max
            .fit(BufferId::RowMax, QuadStorage::len(&sizes, BufferId::RowMax))?;
        // Rows between borders hold "no point" (fit leaves them so after each border).
        row_min.fill(u16::MAX);
        row_max.fill(0);
        Ok(QuadScratch {
            row_min,
            row_max,
            hull: storage
                .hull
                .fit(BufferId::Hull, QuadStorage::len(&sizes, BufferId::Hull))?,
            hull_len: 0,
        })
    }
}

#[cfg(feature = "alloc")]
impl QuadScratch<'static> {
    /// [`QuadScratch::new`] with its storage allocated once, here.
    pub fn boxed(height: usize) -> Result<Self, StorageError> {
        QuadScratch::new(height, QuadStorage::boxed(&quad_sizes(height))?)
    }
}

/// Convex hull of a border, clockwise on screen, into `scratch.hull`. Only each row's
/// leftmost and rightmost points can be on the hull, and they come sorted by row, so the
/// monotone chain needs no sort: O(points + rows).
fn hull(points: &[[u16; 2]], scratch: &mut QuadScratch<'_>) {
    // The hull as a stack of `n` points on the start of the buffer.
    let h: &mut [[f32; 2]] = &mut scratch.hull;
    let mut n = 0usize;
    scratch.hull_len = 0;
    let (mut y0, mut y1) = (usize::MAX, 0usize);
    for p in points {
        let y = p[1] as usize;
        if y >= scratch.row_min.len() {
            continue;
        }
        scratch.row_min[y] = scratch.row_min[y].min(p[0]);
        scratch.row_max[y] = scratch.row_max[y].max(p[0]);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if y0 > y1 {
        return;
    }
    // Andrew's monotone chain over points sorted by (y, x): two chains, then joined.
    let turn = |o: [f32; 2], a: [f32; 2], b: [f32; 2]| cross(o, a, b);
    let push_chain = |h: &mut [[f32; 2]], n: &mut usize, floor: usize, p: [f32; 2]| {
        while *n >= floor + 2 && turn(h[*n - 2], h[*n - 1], p) <= 0.0 {
            *n -= 1;
        }
        // Each chain takes at most two points per row: 4 * height + 4 always has room.
        if let Some(slot) = h.get_mut(*n) {
            *slot = p;
            *n += 1;
        }
    };
    // One side: rows top to bottom, taking each row's (min x) then (max x).
    for y in y0..=y1 {
        if scratch.row_min[y] == u16::MAX {
            continue;
        }
        let (a, b) = (scratch.row_min[y] as f32, scratch.row_max[y] as f32);
        push_chain(h, &mut n, 0, [a, y as f32]);
        if b != a {
            push_chain(h, &mut n, 0, [b, y as f32]);
        }
    }
    let lower = n;
    // The other side: bottom to top, max x then min x.
    for y in (y0..=y1).rev() {
        if scratch.row_min[y] == u16::MAX {
            continue;
        }
        let (a, b) = (scratch.row_min[y] as f32, scratch.row_max[y] as f32);
        push_chain(h, &mut n, lower - 1, [b, y as f32]);
        if b != a {
            push_chain(h, &mut n, lower - 1, [a, y as f32]);
        }
        scratch.row_min[y] = u16::MAX;
        scratch.row_max[y] = 0;
    }
    // The last point repeats the first.
    if n > 1 {
        n -= 1;
    }
    scratch.hull_len = n;
}

/// Fits a quad to a closed border (integer pixel points in tracing order). The quad is
/// fitted to the border's convex hull, so a dent (a slot or a cell merged with the outside
/// on a small blurred tag, or a finger over an edge) does not hide a tag; what covers a
/// tag is caught later, by the border levels.
pub fn fit(
    points: &[[u16; 2]],
    params: &QuadParams,
    scratch: &mut QuadScratch<'_>,
) -> Result<Quad, QuadReject> {
    if points.len() < 16 {
        return Err(QuadReject::TooFewPoints);
    }
    hull(points, scratch);
    let pts = &scratch.hull[..scratch.hull_len];
    let n = pts.len();
    if n < 4 {
        return Err(QuadReject::NotQuad);
    }
    let p = |i: usize| -> [f32; 2] { pts[i] };
    let (mut cx, mut cy) = (0.0f32, 0.0f32);
    for pt in pts.iter() {
        cx += pt[0];
        cy += pt[1];
    }
    let c = [cx / n as f32, cy / n as f32];
    let farthest = |from: [f32; 2]| -> usize {
        let mut best = (0usize, -1.0f32);
        for i in 0..n {
            let d = dist2(p(i), from);
            if d > best.1 {
                best = (i, d);
            }
        }
        best.0
    };
    let i0 = farthest(c);
    let i2 = farthest(p(i0));
    let (a, b) = (p(i0), p(i2));
    let (mut i1, mut i3) = (i0, i0);
    let (mut dmax, mut dmin) = (0.0f32, 0.0f32);
    for i in 0..n {
        let d = cross(a, b, p(i));
        if d > dmax {
            dmax = d;
            i1 = i;
        }
        if d < dmin {
            dmin = d;
            i3 = i;
        }
    }
    let diag = libm::sqrtf(dist2(a, b));
    if diag < 4.0 || dmax / diag < 2.0 || -dmin / diag < 2.0 {
        return Err(QuadReject::NotQuad);
    }
    // Put the four corner indices in hull order.
    let mut idx = [i0, i1, i2, i3];
    idx.sort_unstable();
    if idx[0] == idx[1] || idx[1] == idx[2] || idx[2] == idx[3] {
        return Err(QuadReject::NotQuad);
    }
    let mut q: Quad = [p(idx[0]), p(idx[1]), p(idx[2]), p(idx[3])];
    // Every hull vertex between two corners must be near the side joining them.
    for s in 0..4 {
        let (ia, ib) = (idx[s], idx[(s + 1) % 4]);
        let (qa, qb) = (q[s], q[(s + 1) % 4]);
        let len = libm::sqrtf(dist2(qa, qb));
        if len < 6.0 {
            return Err(QuadReject::NotQuad);
        }
        // Loose enough for the rounded corners of small blurred tags; the later stages
        // (edges, border levels, slot, code) reject what is not a tag.
        let tol = 1.5 + 0.05 * len;
        let mut i = ia;
        loop {
            let d = cross(qa, qb, p(i)).abs() / len;
            if d > tol {
                return Err(QuadReject::NotStraight);
            }
            if i == ib {
                break;
            }
            i = (i + 1) % n;
        }
    }
    let area = signed_area(&q);
    if area < 0.0 {
        q.swap(1, 3);
    }
    let area = area.abs();
    if area < params.min_area || area > params.max_area {
        return Err(QuadReject::Size);
    }
    check_shape(&q)?;
    Ok(q)
}

/// Convexity, corner angles and side ratios of a clockwise quad.
pub fn check_shape(q: &Quad) -> Result<(), QuadReject> {
    let mut len = [0.0f32; 4];
    for i in 0..4 {
        len[i] = libm::sqrtf(dist2(q[i], q[(i + 1) % 4]));
        let (prev, cur, next) = (q[(i + 3) % 4], q[i], q[(i + 1) % 4]);
        let z = cross(prev, cur, next);
        // Clockwise on screen means each turn has a positive cross product in image coordinates.
        if z <= 0.0 {
            return Err(QuadReject::NotConvex);
        }
        let (ax, ay) = (prev[0] - cur[0], prev[1] - cur[1]);
        let (bx, by) = (next[0] - cur[0], next[1] - cur[1]);
        let cosang =
            (ax * bx + ay * by) / (libm::sqrtf(ax * ax + ay * ay) * libm::sqrtf(bx * bx + by * by));
        if !(-0.94..=0.94).contains(&cosang) {
            return Err(QuadReject::NotConvex);
        }
    }
    let r1 = len[0].max(len[2]) / len[0].min(len[2]).max(1e-3);
    let r2 = len[1].max(len[3]) / len[1].min(len[3]).max(1e-3);
    let r3 = (len[0] + len[2]).max(len[1] + len[3]) / (len[0] + len[2]).min(len[1] + len[3]);
    if r1 > 3.0 || r2 > 3.0 || r3 > 4.0 {
        return Err(QuadReject::Implausible);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec::Vec;

    /// The 8-connected outline of a polygon, rasterised edge by edge.
    fn outline(corners: &[[f32; 2]]) -> Vec<[u16; 2]> {
        let mut pts: Vec<[u16; 2]> = Vec::new();
        for i in 0..corners.len() {
            let (a, b) = (corners[i], corners[(i + 1) % corners.len()]);
            let steps = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs())).ceil() as usize;
            for k in 0..steps {
                let t = k as f32 / steps as f32;
                let pt = [
                    (a[0] + (b[0] - a[0]) * t).round() as u16,
                    (a[1] + (b[1] - a[1]) * t).round() as u16,
                ];
                if pts.last() != Some(&pt) {
                    pts.push(pt);
                }
            }
        }
        pts
    }

    const P: QuadParams = QuadParams {
        min_area: 100.0,
        max_area: 1e6,
    };

    #[test]
    fn rotated_square_corners_are_found_clockwise() {
        let c = [[100.0, 50.0], [150.0, 80.0], [120.0, 130.0], [70.0, 100.0]];
        let q = fit(&outline(&c), &P, &mut QuadScratch::boxed(300).unwrap()).unwrap();
        assert!(signed_area(&q) > 0.0);
        for corner in c {
            let best = q.iter().map(|x| dist2(*x, corner)).fold(f32::MAX, f32::min);
            assert!(best <= 2.0, "corner {corner:?} not found in {q:?}");
        }
    }

    /// The reason matters, not only the rejection: the detector keeps a border refused as
    /// NotStraight, NotQuad or NotConvex as a second-chance seed (a tag whose quiet zone
    /// broke can look like that) and drops the others (see `decode::read_borders`).
    #[test]
    fn triangle_circle_and_l_shape_are_rejected_for_their_shape() {
        let tri = outline(&[[10.0, 10.0], [90.0, 10.0], [50.0, 80.0]]);
        assert_eq!(
            fit(&tri, &P, &mut QuadScratch::boxed(300).unwrap()),
            Err(QuadReject::NotQuad),
            "three vertices are not four"
        );
        let circle: Vec<[f32; 2]> = (0..64)
            .map(|k| {
                let a = k as f32 / 64.0 * core::f32::consts::TAU;
                [100.0 + 40.0 * libm::cosf(a), 100.0 + 40.0 * libm::sinf(a)]
            })
            .collect();
        assert_eq!(
            fit(&outline(&circle), &P, &mut QuadScratch::boxed(300).unwrap()),
            Err(QuadReject::NotStraight),
            "a circle bulges away from any four sides"
        );
        let l = outline(&[
            [10.0, 10.0],
            [60.0, 10.0],
            [60.0, 30.0],
            [30.0, 30.0],
            [30.0, 60.0],
            [10.0, 60.0],
        ]);
        assert_eq!(
            fit(&l, &P, &mut QuadScratch::boxed(300).unwrap()),
            Err(QuadReject::NotStraight),
            "the L's hull has a fifth corner off the four sides"
        );
    }

    #[test]
    fn a_dart_is_not_convex_and_a_steep_trapezoid_is_implausible() {
        // A dart: one corner pushed inside the others' triangle (kept as a seed).
        let dart = [[0.0, 0.0], [20.0, 8.0], [40.0, 0.0], [20.0, 40.0]];
        assert_eq!(check_shape(&dart), Err(QuadReject::NotConvex));
        // Convex and clockwise, but its parallel sides differ fourfold (dropped).
        let steep = [[15.0, 0.0], [25.0, 0.0], [40.0, 30.0], [0.0, 30.0]];
        assert!(signed_area(&steep) > 0.0);
        assert_eq!(check_shape(&steep), Err(QuadReject::Implausible));
        let square = [[0.0, 0.0], [30.0, 0.0], [30.0, 30.0], [0.0, 30.0]];
        assert_eq!(check_shape(&square), Ok(()));
    }

    #[test]
    fn small_quads_are_rejected_by_area() {
        let c = [[10.0, 10.0], [13.0, 10.0], [13.0, 13.0], [10.0, 13.0]];
        assert_eq!(
            fit(&outline(&c), &P, &mut QuadScratch::boxed(300).unwrap()),
            Err(QuadReject::TooFewPoints)
        );
        let c = [[10.0, 10.0], [19.0, 10.0], [19.0, 19.0], [10.0, 19.0]];
        assert_eq!(
            fit(&outline(&c), &P, &mut QuadScratch::boxed(300).unwrap()),
            Err(QuadReject::Size)
        );
    }
}
