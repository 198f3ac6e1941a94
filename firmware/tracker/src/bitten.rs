//! Bitten quads: an outer border that is a tag's outline with a bite out of it (a fingertip
//! over a corner, a pen across an edge, another card's edge) in; the rough quads that its
//! straight stretches make out.
//!
//! The border is walked in order; stretches that keep one direction are fitted as lines, the
//! collinear ones joined (a side broken by a finger is one line); any four of the longest
//! lines that meet, in the border's order, in a plausible quad make a candidate, its
//! corners where the lines meet, even where the border never went (the hidden corner). The
//! candidates go to [`crate::partial`], which decides on the grey frame what they are.

use crate::quad::{self, Quad};

/// Border points looked at per border at most (longer borders are walked with a stride).
const MAX_POINTS: usize = 256;
/// Straight stretches kept per border.
const MAX_RUNS: usize = 48;
/// Lines tried in fours (the longest) on an outer border.
const TRY_LINES: usize = 7;
/// Lines tried in fours on a broken ring ([`ring_candidates`]): its tag's four sides and
/// the four of the zone's outer edge.
const TRY_RING_LINES: usize = 8;
/// Rough quads handed on per border at most.
pub const MAX_CANDIDATES: usize = 3;

/// A straight stretch of the border, fitted.
#[derive(Debug, Clone, Copy, Default)]
struct Run {
    /// Centre and unit direction (in the border's walking direction).
    c: [f32; 2],
    d: [f32; 2],
    /// Length measured along the stretch, px.
    support: f32,
    /// Index (in the walked points) of the stretch's middle: the lines' order on the border.
    at: usize,
}

/// Direction change (cosine) below which a walked point ends a stretch: about 14 degrees.
const SAME_DIRECTION: f32 = 0.97;

/// The rough quads (clockwise) that the straight stretches of border `points` make out, for
/// quads between `min_side` and `max_side` px a side; and how many.
pub fn candidates(
    points: &[[u16; 2]],
    min_side: f32,
    max_side: f32,
) -> ([Quad; MAX_CANDIDATES], usize) {
    candidates_of(points, min_side, max_side, TRY_LINES)
}

/// As [`candidates`], for the border of a broken ring (a tag's quiet zone that a cover broke,
/// its outline and the zone's outer edge in one border): more lines are tried, since the
/// tag's four sides come after the zone's longer four.
pub fn ring_candidates(
    points: &[[u16; 2]],
    min_side: f32,
    max_side: f32,
) -> ([Quad; MAX_CANDIDATES], usize) {
    candidates_of(points, min_side, max_side, TRY_RING_LINES)
}

fn candidates_of(
    points: &[[u16; 2]],
    min_side: f32,
    max_side: f32,
    try_lines: usize,
) -> ([Quad; MAX_CANDIDATES], usize) {
    let mut out = [[[0.0f32; 2]; 4]; MAX_CANDIDATES];
    let mut scores = [0.0f32; MAX_CANDIDATES];
    let mut found = 0usize;
    let n_all = points.len();
    if n_all < 16 {
        return (out, 0);
    }
    let stride = n_all.div_ceil(MAX_POINTS);
    let mut pts = [[0.0f32; 2]; MAX_POINTS];
    let mut n = 0;
    for p in points.iter().step_by(stride) {
        if n == MAX_POINTS {
            break;
        }
        pts[n] = [p[0] as f32, p[1] as f32];
        n += 1;
    }
    // Local direction at each point, over a chord of `w` points either side.
    let w = (3 / stride).max(2);
    let mut dirs = [[0.0f32; 2]; MAX_POINTS];
    for (i, d) in dirs[..n].iter_mut().enumerate() {
        let a = pts[(i + n - w) % n];
        let b = pts[(i + w) % n];
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l = norm(dx, dy).max(1e-3);
        *d = [dx / l, dy / l];
    }
    let dir = |i: usize| dirs[i];
    // Start where the direction turns most, so no stretch wraps.
    let mut start = 0;
    let mut worst = 2.0f32;
    for i in 0..n {
        let (a, b) = (dir(i), dir((i + w) % n));
        let c = a[0] * b[0] + a[1] * b[1];
        if c < worst {
            worst = c;
            start = (i + w / 2) % n;
        }
    }
    let mut runs = [Run::default(); MAX_RUNS];
    let mut nr = 0;
    let mut i = 0;
    while i < n && nr < MAX_RUNS {
        let d0 = dir((start + i) % n);
        let mut j = i + 1;
        let mut sum = d0;
        while j < n {
            let dj = dir((start + j) % n);
            let l = norm(sum[0], sum[1]).max(1e-3);
            if (dj[0] * sum[0] + dj[1] * sum[1]) / l < SAME_DIRECTION {
                break;
            }
            sum[0] += dj[0];
            sum[1] += dj[1];
            j += 1;
        }
        if let Some(r) = fit_run(&pts[..n], start, i, j, min_side) {
            runs[nr] = r;
            nr += 1;
        }
        i = j;
    }
    // Join collinear stretches (a side broken by a cover).
    let mut lines = [Run::default(); MAX_RUNS];
    let mut nl = 0;
    for r in &runs[..nr] {
        let mut joined = false;
        for l in lines[..nl].iter_mut() {
            let cosang = r.d[0] * l.d[0] + r.d[1] * l.d[1];
            let off = (r.c[0] - l.c[0]) * l.d[1] - (r.c[1] - l.c[1]) * l.d[0];
            if cosang > 0.99 && libm::fabsf(off) < 2.0 {
                let (a, b) = (l.support, r.support);
                let k = b / (a + b);
                l.c = [
                    l.c[0] + (r.c[0] - l.c[0]) * k,
                    l.c[1] + (r.c[1] - l.c[1]) * k,
                ];
                if b > a {
                    l.d = r.d;
                }
                l.support = a + b;
                joined = true;
                break;
            }
        }
        if !joined {
            lines[nl] = *r;
            nl += 1;
        }
    }
    // The longest few, in the border's order.
    lines[..nl].sort_unstable_by(|a, b| {
        b.support
            .partial_cmp(&a.support)
            .unwrap_or(core::cmp::Ordering::Equal)
    });
    let nl = nl.min(try_lines);
    if nl < 4 {
        return (out, 0);
    }
    let top = &mut lines[..nl];
    top.sort_unstable_by_key(|l| l.at);
    for a in 0..nl {
        for b in a + 1..nl {
            for c in b + 1..nl {
                for d in c + 1..nl {
                    let four = [top[a], top[b], top[c], top[d]];
                    let Some((q, score)) = quad_of(&four, min_side, max_side) else {
                        continue;
                    };
                    // Keep the best few.
                    let slot = if found < MAX_CANDIDATES {
                        found += 1;
                        found - 1
                    } else {
                        let (mut k, mut lo) = (0, f32::MAX);
                        for (m, s) in scores.iter().enumerate() {
                            if *s < lo {
                                lo = *s;
                                k = m;
                            }
                        }
                        if score <= lo {
                            continue;
                        }
                        k
                    };
                    out[slot] = q;
                    scores[slot] = score;
                }
            }
        }
    }
    (out, found)
}

/// Fits walked points `i..j` (offset by `start`, wrapping) as a line; `None` when shorter
/// than a fifth of `min_side` or not straight.
fn fit_run(pts: &[[f32; 2]], start: usize, i: usize, j: usize, min_side: f32) -> Option<Run> {
    let n = pts.len();
    let count = j - i;
    if count < 3 {
        return None;
    }
    let p = |k: usize| pts[(start + k) % n];
    let (a, b) = (p(i), p(j - 1));
    let len = norm(b[0] - a[0], b[1] - a[1]);
    if len < (0.2 * min_side).max(5.0) {
        return None;
    }
    // A total least squares fit over the stretch, in place (the walked points wrap).
    let (mut sx, mut sy) = (0.0f32, 0.0f32);
    for k in i..j {
        sx += p(k)[0];
        sy += p(k)[1];
    }
    let c = [sx / count as f32, sy / count as f32];
    let (mut cxx, mut cxy, mut cyy) = (0.0f32, 0.0f32, 0.0f32);
    for k in i..j {
        let (dx, dy) = (p(k)[0] - c[0], p(k)[1] - c[1]);
        cxx += dx * dx;
        cxy += dx * dy;
        cyy += dy * dy;
    }
    let th = 0.5 * libm::atan2f(2.0 * cxy, cxx - cyy);
    let mut d = [libm::cosf(th), libm::sinf(th)];
    // Along the walking direction.
    if d[0] * (b[0] - a[0]) + d[1] * (b[1] - a[1]) < 0.0 {
        d = [-d[0], -d[1]];
    }
    let mut worst = 0.0f32;
    for k in i..j {
        let r = (p(k)[0] - c[0]) * d[1] - (p(k)[1] - c[1]) * d[0];
        worst = worst.max(libm::fabsf(r));
    }
    if worst > 1.5 {
        return None;
    }
    Some(Run {
        c,
        d,
        support: len,
        at: (start + (i + j) / 2) % n,
    })
}

/// The clockwise quad where four lines (in border order) meet, and its score (support over
/// perimeter); `None` unless it is a plausible quad the lines make out.
fn quad_of(l: &[Run; 4], min_side: f32, max_side: f32) -> Option<(Quad, f32)> {
    let mut q = [[0.0f32; 2]; 4];
    for i in 0..4 {
        let (a, b) = (&l[(i + 3) % 4], &l[i]);
        // Consecutive sides turn the same way by 20..160 degrees.
        let cross = a.d[0] * b.d[1] - a.d[1] * b.d[0];
        if libm::fabsf(cross) < 0.34 {
            return None;
        }
        let det = a.d[0] * b.d[1] - a.d[1] * b.d[0];
        let (wx, wy) = (b.c[0] - a.c[0], b.c[1] - a.c[1]);
        let s = (wx * b.d[1] - wy * b.d[0]) / det;
        q[i] = [a.c[0] + s * a.d[0], a.c[1] + s * a.d[1]];
    }
    let turns: [f32; 4] = core::array::from_fn(|i| {
        let (a, b) = (&l[(i + 3) % 4], &l[i]);
        a.d[0] * b.d[1] - a.d[1] * b.d[0]
    });
    if !(turns.iter().all(|t| *t > 0.0) || turns.iter().all(|t| *t < 0.0)) {
        return None;
    }
    if quad::signed_area(&q) < 0.0 {
        q.swap(1, 3);
    }
    quad::check_shape(&q).ok()?;
    let mut perimeter = 0.0;
    for i in 0..4 {
        let (a, b) = (q[i], q[(i + 1) % 4]);
        let s = norm(b[0] - a[0], b[1] - a[1]);
        if s < min_side * 0.6 || s > max_side {
            return None;
        }
        perimeter += s;
    }
    let support: f32 = l.iter().map(|r| r.support).sum();
    // Each line's stretch must lie on its side of the quad, not beyond a corner.
    for r in l {
        let mut near = f32::MAX;
        for i in 0..4 {
            let (a, b) = (q[i], q[(i + 1) % 4]);
            near = near.min(seg_dist(r.c, a, b));
        }
        if near > 2.0 {
            return None;
        }
    }
    let score = support / perimeter;
    if !(0.45..=1.15).contains(&score) {
        return None;
    }
    Some((q, score))
}

/// Length of (x, y): pixel distances here are far from overflow, so the plain root serves
/// (libm's `hypotf` guards against it at several times the cost).
#[inline]
fn norm(x: f32, y: f32) -> f32 {
    libm::sqrtf(x * x + y * y)
}

fn seg_dist(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    let (bx, by) = (b[0] - a[0], b[1] - a[1]);
    let (px, py) = (p[0] - a[0], p[1] - a[1]);
    let h = ((px * bx + py * by) / (bx * bx + by * by).max(1e-6)).clamp(0.0, 1.0);
    norm(px - bx * h, py - by * h)
}
