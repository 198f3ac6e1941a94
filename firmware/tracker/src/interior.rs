//! Interiors: a hole of paper that no tag explains in, a rough quad of the tag around it out.
//!
//! A dark finger, a hand or a pen laid across a tag's quiet zone joins its border to the
//! cover: the ink region is then the tag and the hand together, its outline too long to be
//! kept or of no tag's shape, and neither a quad nor a bitten quad is made of it. The tag's
//! interior still shows, as a hole in that region: its data window's paper around the cells.
//! Step 6 of the detector looks at each such hole ([`read_interiors`]) on the grey frame:
//! 1. the directions of the image's edges round the hole, angles taken four times over
//!    (every side and cell edge of a tag lies along one of two perpendicular directions),
//!    give the tag's axes;
//! 2. along each axis, the edge steps of five parallel profiles through the hole are summed,
//!    and the tag's centre and half-side along that axis are those that best put an
//!    ink-to-paper step at both outer edges of the border band and a paper-to-ink step at
//!    both inner ones (its 10 mm band is a fifth of the side), however the cells lie;
//! 3. that rough quad is read through the cover ([`crate::partial::read_first`], as any tag:
//!    every cell and the slot seen, the code exact or fixed by the cells left).
//!
//! A cover can hide one or two outer edges: the other edges still place the quad, and the
//! read fits each side on its visible stretches only. The work is bounded: the holes looked
//! at and the reads made each take a share of the frame's budget.

use crate::contour::Border;
use crate::decode::{DecodeConfig, Detection, Frames};
use crate::partial;
use crate::quad::Quad;
use crate::rescue::inside;
use crate::storage::List;
use crate::view::GrayView;

/// Parallel profiles summed along each axis.
const PROFILES: usize = 5;
/// Samples a profile holds at most (one a pixel).
const MAX_SAMPLES: usize = 256;
/// The band's inner edge, as a share of the half-side (15 mm of 25).
const INNER: f32 = 0.6;
/// Weight of the inner edges' steps against the outer ones'.
const INNER_WEIGHT: f32 = 0.5;
/// Least score of an axis's fit, as a share of what the band's four edges would give, sharp
/// and of the profiles' full contrast (the outer ones weighed 1, the inner ones
/// [`INNER_WEIGHT`]): on the tuning cover frames every tag found from its interior scored
/// 0.22 or more, where about two holes in five that held none score 0.18 or more.
const MIN_FIT: f32 = 0.18;
/// Least agreement of the edges' directions (0..1) for the hole to be looked at.
const MIN_COHERENCE: f32 = 0.25;
/// The axes' second pass keeps the edges within this of the first pass's direction, rad
/// (10 degrees).
const AXIS_SPREAD: f32 = 0.1745;
/// Steps of the fit's first search across the half-sides' range ([`fit_axis`]).
const FIT_STEPS: usize = 16;
/// The axes look at every pixel of a hole's box up to this extent, px; at every second one
/// (in both directions) up to twice it, and so on.
const AXES_FULL: usize = 16;
/// Least squared Sobel response of an edge pixel for the axes (a step of 8 grey levels).
const MIN_EDGE2: i32 = 1024;

/// What step 6 did in one frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Interiors {
    /// Holes looked at.
    pub looked: u16,
    /// Reads made of their rough quads (those past the quick look).
    pub reads: u16,
    /// Tags found.
    pub found: u32,
    /// Holes were left unlooked at or quads unread: the share was spent.
    pub stopped: bool,
    /// The detection list filled up.
    pub tags_full: bool,
}

/// The tag's axes round hole `h`: the unit normal of one pair of sides (the other is its
/// quarter turn), from the edges in the hole's box (and 2 px round it); `None` when the
/// edges agree on no direction. The edges' angles are taken four times over, so the sides
/// and cell edges of a tag all point one way; a second pass keeps only the edges within
/// [`AXIS_SPREAD`] of the first pass's direction, so a cover's round outline across the box
/// does not lean on it.
pub fn axes(view: &GrayView, h: &Border) -> Option<[f32; 2]> {
    let (w, hh) = (view.width(), view.height());
    let x0 = (h.bbox[0] as usize).saturating_sub(2).max(1);
    let y0 = (h.bbox[1] as usize).saturating_sub(2).max(1);
    let x1 = (h.bbox[2] as usize + 2).min(w.saturating_sub(2));
    let y1 = (h.bbox[3] as usize + 2).min(hh.saturating_sub(2));
    if x0 >= x1 || y0 >= y1 {
        return None;
    }
    let every = ((x1 - x0).max(y1 - y0) / AXES_FULL + 1).max(1);
    // Sums of (gx + i gy)^4 / |g|^2 (the angle four times over, weighted by |g|^2) and of
    // |g|^2, over the edges within `spread` (a cosine of four times the angle) of `dir`.
    let sums = |dir: [f32; 2], spread: f32| {
        let (mut c, mut s, mut total) = (0.0f32, 0.0f32, 0.0f32);
        let step = view.step();
        for y in (y0..=y1).step_by(every) {
            let (up, row, down) = (view.row(y - 1), view.row(y), view.row(y + 1));
            let p = |r: &[u8], x: usize| i32::from(r[x * step]);
            for x in (x0..=x1).step_by(every) {
                // Sobel: the steps smoothed across, so a sharp edge's angle is not skewed.
                let gx = p(up, x + 1) + 2 * p(row, x + 1) + p(down, x + 1)
                    - p(up, x - 1)
                    - 2 * p(row, x - 1)
                    - p(down, x - 1);
                let gy = p(down, x - 1) + 2 * p(down, x) + p(down, x + 1)
                    - p(up, x - 1)
                    - 2 * p(up, x)
                    - p(up, x + 1);
                let m2 = gx * gx + gy * gy;
                if m2 < MIN_EDGE2 {
                    continue;
                }
                let a = (gx * gx - gy * gy) as f32;
                let b = (2 * gx * gy) as f32;
                let m2 = m2 as f32;
                let (c4, s4) = ((a * a - b * b) / m2, 2.0 * a * b / m2);
                if c4 * dir[0] + s4 * dir[1] < spread * m2 {
                    continue;
                }
                c += c4;
                s += s4;
                total += m2;
            }
        }
        (c, s, total)
    };
    let (c, s, total) = sums([0.0, 0.0], -1.0);
    let m = libm::hypotf(c, s);
    if total <= 0.0 || m < MIN_COHERENCE * total {
        return None;
    }
    let (c, s, _) = sums([c / m, s / m], libm::cosf(4.0 * AXIS_SPREAD));
    let theta = 0.25 * libm::atan2f(s, c);
    Some([libm::cosf(theta), libm::sinf(theta)])
}

/// The summed edge steps along `axis` through `centre`: `d[i]` is the grey level's rise
/// from `r - 1` to `r + 1` px at `r = i - reach`, summed over [`PROFILES`] profiles spread
/// `spread` px either side across the axis. Returns the samples used (`2 reach + 1`).
fn steps(
    view: &GrayView,
    centre: [f32; 2],
    axis: [f32; 2],
    reach: usize,
    spread: f32,
    d: &mut [f32; MAX_SAMPLES],
) -> (usize, f32) {
    let n = (2 * reach + 1).min(MAX_SAMPLES);
    d[..n].fill(0.0);
    let across = [-axis[1], axis[0]];
    let mut g = [0.0f32; MAX_SAMPLES + 2];
    let (mut lo, mut hi) = (f32::MAX, f32::MIN);
    for k in 0..PROFILES {
        let l = spread * (2.0 * k as f32 / (PROFILES - 1) as f32 - 1.0);
        let o = [centre[0] + l * across[0], centre[1] + l * across[1]];
        for (i, gi) in g[..n + 2].iter_mut().enumerate() {
            let r = i as f32 - 1.0 - reach as f32;
            // The nearest pixel: the edges are wanted to a pixel or so, not better.
            let (x, y) = (o[0] + r * axis[0] + 0.5, o[1] + r * axis[1] + 0.5);
            *gi = f32::from(view.get(x.max(0.0) as usize, y.max(0.0) as usize));
            lo = lo.min(*gi);
            hi = hi.max(*gi);
        }
        for (i, di) in d[..n].iter_mut().enumerate() {
            *di += g[i + 2] - g[i];
        }
    }
    (n, hi - lo)
}

/// Linear interpolation of `d` at `x` (index units); 0 outside.
fn at(d: &[f32], x: f32) -> f32 {
    if x < 0.0 {
        return 0.0;
    }
    let i = x as usize;
    match (d.get(i), d.get(i + 1)) {
        (Some(&a), Some(&b)) => a + (b - a) * (x - i as f32),
        (Some(&a), None) => a,
        _ => 0.0,
    }
}

/// The centre offset and half-side along one axis that best fit the summed steps `d`
/// (centred at index `reach`): ink-to-paper rises at both outer edges (outward), paper-to-ink
/// at both inner ones, for half-sides `lo..=hi` px and offsets within `shift` px; with the
/// fit's score. Searched [`FIT_STEPS`] apart across the half-sides' range (a pixel at
/// least), then at half that step round the best, down to half a pixel: the cost does not
/// grow with the tag's size.
fn fit_axis(d: &[f32], reach: usize, lo: f32, hi: f32, shift: f32) -> ([f32; 2], f32) {
    let mid = reach as f32;
    let score = |c: f32, half: f32| {
        let outer = at(d, mid + c + half) - at(d, mid + c - half);
        let inner = at(d, mid + c - INNER * half) - at(d, mid + c + INNER * half);
        outer + INNER_WEIGHT * inner
    };
    let mut step = ((hi - lo) / FIT_STEPS as f32).max(1.0);
    let mut best = ([0.0f32; 2], f32::MIN);
    let mut c = -shift;
    while c <= shift {
        let mut half = lo;
        while half <= hi {
            let s = score(c, half);
            if s > best.1 {
                best = ([c, half], s);
            }
            half += step;
        }
        c += step;
    }
    while step > 0.5 {
        step = (0.5 * step).max(0.5);
        let [c0, h0] = best.0;
        for dc in [-step, 0.0, step] {
            for dh in [-step, 0.0, step] {
                let s = score(c0 + dc, h0 + dh);
                if s > best.1 {
                    best = ([c0 + dc, h0 + dh], s);
                }
            }
        }
    }
    best
}

/// The tag's half-side is `LO..=HI` times the hole's half box, its centre within `SHIFT` of
/// it from the hole's centroid.
const LO: f32 = 1.0;
/// See [`LO`].
const HI: f32 = 2.4;
/// See [`LO`].
const SHIFT: f32 = 0.5;

/// Reach of the profiles either side of the hole's centroid for a half box `e`, px.
fn reach(e: f32) -> usize {
    ((SHIFT + HI) * e + 2.0) as usize
}

/// A rough clockwise quad of the tag whose interior hole `h` may be, or `None` when the
/// edges round it show no tag's axes or the frame is too small to hold it.
pub fn rough_quad(view: &GrayView, h: &Border) -> Option<Quad> {
    let u = axes(view, h)?;
    let v = [-u[1], u[0]];
    let e = 0.5 * f32::from((h.bbox[2] - h.bbox[0]).max(h.bbox[3] - h.bbox[1])) + 0.5;
    // The hole is the data window (0.6 of the side) less the cells that join the band, seen
    // at any turn (its box up to 1.41 times as wide): the half-side is 1.0-2.4 of its half
    // box, and its centre within half of it.
    let (lo, hi, shift) = (LO * e, HI * e, SHIFT * e);
    let reach = reach(e);
    if 2 * reach + 1 > MAX_SAMPLES {
        return None;
    }
    let c = h.centroid;
    let mut d = [0.0f32; MAX_SAMPLES];
    let mut fit = [[0.0f32; 2]; 2];
    for (k, axis) in [u, v].into_iter().enumerate() {
        let (n, range) = steps(view, c, axis, reach, 0.6 * e, &mut d);
        let (f, score) = fit_axis(&d[..n], reach, lo, hi, shift);
        if score < MIN_FIT * 3.0 * PROFILES as f32 * range.max(1.0) {
            return None;
        }
        fit[k] = f;
    }
    let [[cu, hu], [cv, hv]] = fit;
    let centre = [c[0] + cu * u[0] + cv * v[0], c[1] + cu * u[1] + cv * v[1]];
    let corner = |a: f32, b: f32| {
        [
            centre[0] + a * hu * u[0] + b * hv * v[0],
            centre[1] + a * hu * u[1] + b * hv * v[1],
        ]
    };
    Some([
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
    ])
}

/// Holes ranked for a look in one frame at most (the largest first).
pub const MAX_LOOKS: usize = 32;

/// Step 6: the holes among `borders` of at least `min_hole` px² and of a tag interior's
/// shape that no tag in `detections` holds, the largest first, are looked at
/// ([`rough_quad`]) and their quads read through a cover; a hole inside a quad already read
/// in vain is passed over (one tag's interior split by its cells makes the same quad twice).
/// At most `max_looked` holes (and [`MAX_LOOKS`]) and `max_reads` reads. Tags found are
/// added to `detections`.
pub fn read_interiors(
    frames: &Frames,
    cfg: &DecodeConfig,
    borders: &[Border],
    min_hole: f32,
    [max_looked, max_reads]: [u16; 2],
    detections: &mut List<Detection>,
) -> Interiors {
    let mut out = Interiors::default();
    // The largest holes first: a tag's interior is its largest hole.
    let mut ranked = [(0.0f32, 0u32); MAX_LOOKS];
    let mut n = 0usize;
    for (i, h) in borders.iter().enumerate() {
        if !h.is_hole || h.area < min_hole || !interior_shaped(h) {
            continue;
        }
        if detections.iter().any(|d| inside(&d.corners, h.centroid)) {
            continue;
        }
        if n < MAX_LOOKS {
            ranked[n] = (h.area, i as u32);
            n += 1;
        } else if let Some(least) = ranked.iter_mut().min_by(|a, b| a.0.total_cmp(&b.0)) {
            out.stopped = true;
            if h.area > least.0 {
                *least = (h.area, i as u32);
            }
        }
    }
    let ranked = &mut ranked[..n];
    ranked.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
    let mut tried = [[[0.0f32; 2]; 4]; MAX_LOOKS];
    let mut n_tried = 0usize;
    for &(_, i) in ranked.iter() {
        let Some(h) = borders.get(i as usize) else {
            continue;
        };
        // A tag found from a larger hole may hold this one, or a quad read in vain (the
        // holes of one tag's interior, split by its cells, make the same quad).
        if detections.iter().any(|d| inside(&d.corners, h.centroid))
            || tried[..n_tried].iter().any(|q| inside(q, h.centroid))
        {
            continue;
        }
        if out.looked >= max_looked || out.reads >= max_reads {
            out.stopped = true;
            break;
        }
        out.looked += 1;
        let Some(q) = rough_quad(&frames.levels, h) else {
            continue;
        };
        let explained = |q: &Quad| {
            let c = crate::quad::centre(q);
            detections.iter().any(|d| inside(&d.corners, c))
        };
        let r = partial::read_first(frames, cfg, &[q], explained, &mut out.reads, max_reads);
        if matches!(r, partial::FirstRead::Nothing) && n_tried < MAX_LOOKS {
            tried[n_tried] = q;
            n_tried += 1;
        }
        match r {
            partial::FirstRead::Tag(v) => {
                if detections.push(v.detection).is_err() {
                    out.tags_full = true;
                    break;
                }
                out.found += 1;
            }
            partial::FirstRead::Spent => {
                out.stopped = true;
                break;
            }
            partial::FirstRead::Nothing => {}
        }
    }
    out
}

/// Whether hole `h` has the shape of a tag's interior: not a speck, filling 0.3 of its box
/// or more, not thin (box sides within 2.2 : 1), and small enough for the profiles
/// ([`MAX_SAMPLES`]) to reach past the tag round it.
fn interior_shaped(h: &Border) -> bool {
    let bw = f32::from(h.bbox[2] - h.bbox[0]) + 1.0;
    let bh = f32::from(h.bbox[3] - h.bbox[1]) + 1.0;
    h.area >= 25.0
        && h.area >= 0.3 * bw * bh
        && bw.max(bh) <= 2.2 * bw.min(bh)
        && reach(0.5 * bw.max(bh)) < MAX_SAMPLES / 2
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec::Vec;

    /// A 60 px tag of code `code` at (100, 100) turned `theta` rad in a 200 x 200 frame (4 x 4
    /// samples a pixel), its quiet zone on a mid-grey table, a dark cover (a 10 mm disc and a
    /// 14 mm wide arm to the frame's edge) over corner `corner`: the frame, the true corners
    /// (TL, TR, BR, BL turned) and the data window's hole as the contour stage gives it.
    fn tag_under_a_cover(theta: f32, code: u16, corner: usize) -> (Vec<u8>, Quad, Border) {
        let (w, scale) = (200usize, 60.0f32 / 50.0);
        let (sn, cs) = libm::sincosf(theta);
        let to_tag = |x: f32, y: f32| {
            let (dx, dy) = ((x - 100.0) / scale, (y - 100.0) / scale);
            (cs * dx + sn * dy, -sn * dx + cs * dy)
        };
        let corner_mm = [
            (-25.0f32, -25.0f32),
            (25.0, -25.0),
            (25.0, 25.0),
            (-25.0, 25.0),
        ];
        let (kx, ky) = corner_mm[corner];
        let level = |x: f32, y: f32| -> (f32, bool) {
            let (u, v) = to_tag(x, y);
            // The cover: a disc on the corner, an arm outward along its diagonal.
            let (du, dv) = (u - kx, v - ky);
            let along = (du * kx + dv * ky) / libm::hypotf(kx, ky);
            let off = libm::fabsf(du * ky - dv * kx) / libm::hypotf(kx, ky);
            if libm::hypotf(du, dv) < 10.0 || (along > 0.0 && off < 7.0) {
                return (40.0, false);
            }
            let (au, av) = (libm::fabsf(u), libm::fabsf(v));
            if au > 30.0 || av > 30.0 {
                return (120.0, false);
            }
            if au > 25.0 || av > 25.0 {
                return (200.0, false);
            }
            // The slot in the top border (y up in the tag's frame is -v here).
            if au <= 9.0 && (-v) >= 19.0 && (-v) <= 21.0 {
                return (200.0, false);
            }
            if au > 15.0 || av > 15.0 {
                return (30.0, false);
            }
            let (c, r) = (((u + 15.0) / 10.0) as u16, ((v + 15.0) / 10.0) as u16);
            if code >> (3 * r.min(2) + c.min(2)) & 1 == 1 {
                (30.0, false)
            } else {
                (200.0, true)
            }
        };
        let mut px = Vec::with_capacity(w * w);
        let (mut area, mut sx, mut sy) = (0.0f32, 0.0f32, 0.0f32);
        let mut bbox = [u16::MAX, u16::MAX, 0, 0];
        for y in 0..w {
            for x in 0..w {
                let (mut sum, mut hole) = (0.0f32, 0u32);
                for k in 0..16 {
                    let (ox, oy) = ((k % 4) as f32 * 0.25 - 0.375, (k / 4) as f32 * 0.25 - 0.375);
                    let (g, in_hole) = level(x as f32 + ox, y as f32 + oy);
                    sum += g;
                    hole += in_hole as u32;
                }
                px.push((sum / 16.0) as u8);
                if hole >= 8 {
                    area += 1.0;
                    sx += x as f32;
                    sy += y as f32;
                    bbox = [
                        bbox[0].min(x as u16),
                        bbox[1].min(y as u16),
                        bbox[2].max(x as u16),
                        bbox[3].max(y as u16),
                    ];
                }
            }
        }
        let truth = corner_mm.map(|(u, v)| {
            [
                100.0 + scale * (cs * u - sn * v),
                100.0 + scale * (sn * u + cs * v),
            ]
        });
        (px, truth, hole(area, [sx / area, sy / area], bbox))
    }

    /// A loose hole as the contour stage records it (no points, no parent).
    fn hole(area: f32, centroid: [f32; 2], bbox: [u16; 4]) -> Border {
        Border {
            is_hole: true,
            parent: crate::contour::NONE,
            start: 0,
            len: 0,
            perimeter: 0,
            area,
            centroid,
            bbox,
        }
    }

    /// The rough quad's corners against the truth, allowing any quarter turn (the read finds
    /// the slot): the largest distance, px.
    fn worst(q: &Quad, truth: &Quad) -> f32 {
        (0..4)
            .map(|k| {
                (0..4)
                    .map(|i| {
                        let (a, b) = (q[(i + k) % 4], truth[i]);
                        libm::hypotf(a[0] - b[0], a[1] - b[1])
                    })
                    .fold(0.0f32, f32::max)
            })
            .fold(f32::MAX, f32::min)
    }

    #[test]
    fn a_covered_corner_leaves_the_quad_placed_from_the_interior_within_the_reads_reach() {
        // Codes with an ink cell on the window's edge, at turns from square to near 45 deg.
        for code in [
            0b000_011_010u16,
            0b001_010_100,
            0b101_000_101,
            0b011_000_110,
        ] {
            for theta in [0.0f32, 0.2, 0.45, 0.7, -0.3] {
                for corner in 0..4 {
                    let (px, truth, hole) = tag_under_a_cover(theta, code, corner);
                    let view = GrayView::grey(&px, 200, 200).unwrap();
                    let q = rough_quad(&view, &hole)
                        .unwrap_or_else(|| panic!("code {code:09b} turn {theta} corner {corner}"));
                    // partial::read's first fit reaches 5 px (a tenth of the side, at most).
                    let err = worst(&q, &truth);
                    assert!(
                        err <= 3.0,
                        "code {code:09b} turn {theta} corner {corner}: {err:.2} px off, {q:?} for {truth:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_hole_in_plain_texture_gives_no_quad() {
        // Paper with no edges round it (a light patch of an even table): no axes, no quad.
        let px = std::vec![150u8; 200 * 200];
        let view = GrayView::grey(&px, 200, 200).unwrap();
        let flat = hole(900.0, [100.0, 100.0], [85, 85, 115, 115]);
        assert_eq!(rough_quad(&view, &flat), None);
    }
}
