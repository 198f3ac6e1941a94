//! Decoding: a rough quad in; its sub-pixel corners, slot, code and ID out, or nothing.
//!
//! Step 3 of the detector ([`crate::detector`]). Each outer border that the quad stage fits
//! ([`read_borders`]), and each quad of a second-chance window ([`crate::rescue`]), is read
//! here, in order:
//! 0. a quad none of whose cells shows paper (a dark patch: every code leaves two cells
//!    paper) is dropped before any edge is fitted;
//! 1. coarse corners from edge lines fitted on the grey frame ([`crate::corners::refine`]);
//! 2. the tag's ink and paper planes ([`TagSampler`]); a border the planes do not fit is read
//!    pair by pair, which tells a shadow step across the tag (kept) from a cover (refused);
//! 3. the slot, which must also be a hole of the right size in the border band where it is
//!    large enough to survive thresholding;
//! 4. the nine cells, looked up in the dictionary with the bit-error limit; a faint tag (below
//!    the contrast limit, down to half of it, `FAINT_SHARE`) only when its code reads exactly and
//!    every cell stands clear of the midpoint;
//! 5. the final corners, located against the paper cells' level and moved back by the border
//!    band's edge bias ([`crate::corners::band_bias`]); a quad whose edges inside the tag (the
//!    band's inner edge, the edges between cells) lie off where its sides put them had a
//!    side on a cover's outline and is refused (`inner_edges_off`).

use crate::camera::CameraModel;
use crate::code;
use crate::contour::{Border, Contours};
use crate::corners::{self, Linear};
use crate::params::Params;
use crate::quad::{self, Quad, QuadParams, QuadReject, QuadScratch};
use crate::sampler::{self, TagSampler};
use crate::storage::List;
use crate::view::GrayView;

/// One identified tag in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Tag ID: index in the trax9 dictionary.
    pub id: u16,
    /// Image corners in pixels (distorted, pixel centres at integers), ordered TL, TR, BR, BL
    /// with "top" the slot side (docs/tag-spec.md).
    pub corners: [[f32; 2]; 4],
    /// Cells that disagreed with the code (0 or 1).
    pub bit_errors: u8,
    /// Paper minus ink level in grey levels, as measured on this tag.
    pub contrast: f32,
    /// Quad area in square pixels.
    pub area: f32,
    /// Corners not measured but inferred from their two sides: bit i for corner i in the
    /// order of `corners` (TL, TR, BR, BL); 0 when every corner was measured.
    pub hidden_corners: u8,
    /// Share of the border outline measured, percent 0..=100 (100: all of it).
    pub outline_seen: u8,
}

/// The frames a quad is read on.
#[derive(Debug, Clone, Copy)]
pub struct Frames<'v> {
    /// The frame itself: the final edges are located here.
    pub view: GrayView<'v>,
    /// Where the coarse corners, border levels, slot and cells are read: the frame, or its
    /// smoothed copy when the frame was noisy (each sample then averages nine pixels).
    pub levels: GrayView<'v>,
    /// `levels` is the smoothed copy of a noisy frame: edge profiles are taken densely.
    pub noisy: bool,
}

/// What decoding needs besides the frames.
#[derive(Debug, Clone, Copy)]
pub struct DecodeConfig<'c> {
    /// The detection parameters (contrast limit, bit errors, edge refinement).
    pub params: &'c Params,
    /// Grey level -> linear light, for the camera's gamma.
    pub linear: &'c Linear,
    /// The lens, when it bows the sides measurably somewhere in the frame.
    pub lens: Option<&'c CameraModel>,
}

/// One quad to read, and the borders it was found among.
#[derive(Debug, Clone, Copy)]
pub struct Candidate<'b> {
    /// The quad stage's corners, in frame pixels.
    pub rough: Quad,
    /// The borders of the image the quad was traced in (the frame's or a window's), to find
    /// the slot's hole among them.
    pub borders: &'b [Border],
    /// Index of the quad's outer border in `borders`.
    pub outer: u32,
    /// For a quad of a second-chance window: that window's origin in the frame (`borders`
    /// are in window coordinates).
    pub window: Option<[f32; 2]>,
}

/// Outer borders that failed the quad fit kept per frame as second-chance seeds.
pub const MAX_FAILED_SEEDS: usize = 32;

/// What [`read_borders`] did with one frame's borders.
#[derive(Debug, Clone, Copy)]
pub struct FirstPass {
    /// Convex quads that reached decoding.
    pub quads: u32,
    /// Outer borders of a tag's size that were not quite a quad (a spur where the quiet zone
    /// broke, noise along a dim edge): second-chance seeds, the first `failed_len`.
    pub failed: [u32; MAX_FAILED_SEEDS],
    /// Seeds held in `failed`.
    pub failed_len: usize,
    /// Such borders beyond [`MAX_FAILED_SEEDS`], left without a second chance.
    pub failed_dropped: u32,
    /// Outer borders that fitted a quad that did not decode (a cover over part of the
    /// border can make a wrong quad): seeds for [`crate::partial`], the first
    /// `undecoded_len`.
    pub undecoded: [u32; MAX_FAILED_SEEDS],
    /// Seeds held in `undecoded`.
    pub undecoded_len: usize,
    /// The detection list filled up: the rest of the frame was not decoded.
    pub tags_full: bool,
    /// Quads decoded (at most the `max_decodes` given).
    pub decodes: u16,
    /// Quads were left undecoded because `max_decodes` was spent.
    pub decodes_stopped: bool,
}

/// Step 3: fits a quad to every outer border of `contours` and decodes it (at most
/// `max_decodes` of them, in border order), adding the tags to `detections`; stops when the
/// list is full.
pub fn read_borders(
    frames: &Frames,
    cfg: &DecodeConfig,
    contours: &Contours,
    qp: &QuadParams,
    max_decodes: u16,
    scratch: &mut QuadScratch,
    detections: &mut List<Detection>,
) -> FirstPass {
    let borders = contours.borders();
    let mut pass = FirstPass {
        quads: 0,
        failed: [0; MAX_FAILED_SEEDS],
        failed_len: 0,
        failed_dropped: 0,
        undecoded: [0; MAX_FAILED_SEEDS],
        undecoded_len: 0,
        tags_full: false,
        decodes: 0,
        decodes_stopped: false,
    };
    for (bi, b) in borders.iter().enumerate() {
        if b.is_hole || b.len == 0 {
            continue;
        }
        let rough = match quad::fit(contours.points(b), qp, scratch) {
            Ok(q) => q,
            Err(QuadReject::NotStraight | QuadReject::NotQuad | QuadReject::NotConvex) => {
                if let Some(f) = pass.failed.get_mut(pass.failed_len) {
                    *f = bi as u32;
                    pass.failed_len += 1;
                } else {
                    pass.failed_dropped += 1;
                }
                continue;
            }
            Err(_) => continue,
        };
        pass.quads += 1;
        if pass.decodes >= max_decodes {
            pass.decodes_stopped = true;
            break;
        }
        pass.decodes += 1;
        let candidate = Candidate {
            rough,
            borders,
            outer: bi as u32,
            window: None,
        };
        let Some(det) = decode(frames, cfg, &candidate) else {
            if let Some(u) = pass.undecoded.get_mut(pass.undecoded_len) {
                *u = bi as u32;
                pass.undecoded_len += 1;
            }
            continue;
        };
        // The list holds `max_tags`: a full one ends the frame's decoding.
        if detections.push(det).is_err() {
            pass.tags_full = true;
            break;
        }
    }
    pass
}

/// How far (px, plus 2 % of the side) the final edge pass may move a corner of a tag found
/// in a second-chance window (1 px in the first pass): there the first pass sits on a
/// quiet zone blurred into the table and is pulled inward by up to a pixel and a half,
/// which the second pass, against the paper cells' level, corrects.
pub const RESCUE_MAX_MOVE_PX: f32 = 2.0;

/// Bow (sagitta, pixels) below which a side is fitted as a straight line in the raw frame.
const MIN_BOW_PX: f32 = 0.1;

/// A tag below `min_tag_contrast` but above this share of it is read when its code is exact
/// and clear ([`FAINT_MARGIN`]); set together with that margin on the tuning seeds' dim
/// scenes. It matters in darker dim rooms (paper at grey 18-30): there, and on the 800
/// tuning frames, 0.5 with a margin of 0.15 reads no wrong ID, while a higher share or margin
/// (0.6, 0.25) reads fewer faint tags. Raise either if faint tags come out with wrong IDs.
const FAINT_SHARE: f32 = 0.5;
/// How far from the ink/paper midpoint every cell of a faint tag must read (0..0.5).
const FAINT_MARGIN: f32 = 0.15;
/// Largest ratio (either way, linear light) between the quiet zone's level anywhere along
/// the border and the paper cells' for the cells' levels to place the final edges; beyond it
/// each edge profile's own ends place them. Of 1.3, 1.5 and 2.0, 1.5 gives the lowest corner
/// RMSE on the tuning seeds (most clearly in half_shadow): 1.3 refuses the cells' levels on
/// small tags whose quiet zone is blurred into the table, 2.0 takes them where the light at
/// the border differs from the cells'.
const QUIET_VS_CELLS: f32 = 1.5;
/// Largest spread of the paper cells' levels (highest minus lowest, over their mean, linear
/// light) for them to place the final edges ([`plateau_levels`]) on a clean frame: more is
/// uneven light across the tag (a hot spot, a shadow edge), where each edge profile's own
/// ends are the better reference.
const CLEAN_PAPER_SPREAD: f32 = 0.12;
/// [`CLEAN_PAPER_SPREAD`] on a noisy (smoothed) frame, where sensor noise alone spreads the
/// cells by about that much: with 0.12 three in five small dim tags (under 30 px) fell back to
/// each profile's own ends, whose outer end lies in the narrow quiet zone blurred into the
/// table, and their edges came out inward. Black-box tuning game 56 (dim, 830 mm head-on,
/// 30 px tags, blur 1.2 px): the board's upper-right corner at 425.9 mm of 420 before, 423.5
/// after; dim corner RMSE on the tuning seeds 0.353 -> 0.342 px (0.40 does no better).
const NOISY_PAPER_SPREAD: f32 = 0.25;
/// Edge profiles per pixel of side along the outer edges in the final corner pass on a clean
/// frame (the inner edges take [`corners::SAMPLES_PER_PX`]). With the band's bias
/// correction, 0.4 costs 0.001 px of corner RMSE on the tuning seeds against 0.5 (0.3:
/// 0.004 px) and saves a fifth of the pass, which pays for the inner edges. Raise it when
/// corner accuracy matters more than the pass's time.
const CLEAN_SAMPLES_PER_PX: f32 = 0.4;
/// Edge profiles per pixel of side in the final corner pass on a noisy (smoothed) frame: there
/// each profile is more noise than edge, and one a pixel averages it down. Fewer lose corner
/// accuracy in the dim scenes; 1.5 does no better.
const NOISY_SAMPLES_PER_PX: f32 = 1.0;
/// Farthest a border pair may lie off the line of the light's scaling, over its own
/// paper - ink difference, on a tag whose border the level planes do not fit (see
/// [`TagSampler::border_pairs`]): a step of light across the tag keeps the pairs on the
/// line, a cover pulls them off. 0.15-0.35 do about as well on the tuning frames, and all read
/// more tags than a plain ratio test; lower refuses more tags under a shadow edge, higher
/// takes more covers for a shadow.
const STEP_OFF_LINE: f32 = 0.25;

/// Farthest (px) an edge inside the tag may lie, on average over one span's profiles, from
/// where the fitted sides and the band's bias put it ([`inner_edges_off`]). A side fitted on
/// a cover's outline (a card's edge along the border, a finger across a corner) moves the
/// edges near it by most of the side's error. On the tuning cover frames (`cover_eval --
/// tuning 16`) 1.5 px refuses 20 reads, 16 of them with a corner more than 4 px off, and no
/// plain or textured tuning tag; 1.2 refuses three plain tags, 2.0 keeps 11 of the 16.
const INNER_OFF_PX: f32 = 1.5;
/// Least share of a side's edge profiles inside the tag that must find their edge: where a
/// cover hides most of a side's band, its "side" is the cover's edge and the edges inside lie
/// out of reach.
const INNER_FOUND_SHARE: f32 = 0.5;

/// Whether the edges inside the tag, measured along `spans` ([`corners::band_bias`]'s
/// `found`), contradict the fitted sides: a span's edge more than [`INNER_OFF_PX`] from its
/// predicted place (an edge at depth d from its side, its ink toward it, lies 2 b (1 - d) in
/// for a band bias b: blur moves the outer edges b out and every ink-to-paper edge b toward
/// the paper), or a side with too few of its profiles finding an edge at all.
fn inner_edges_off(found: &corners::InnerEdge, spans: &[corners::InnerSpan]) -> bool {
    let b = found.bias.unwrap_or(0.0);
    let (mut tried, mut hit) = ([0u32; 4], [0u32; 4]);
    for (sp, r) in spans.iter().zip(&found.spans[..found.len]) {
        let k = sp.side as usize % 4;
        tried[k] += r.tried as u32;
        hit[k] += r.found as u32;
        if r.found >= 2 {
            let off = r.sum / r.found as f32 - 2.0 * b * (1.0 - sp.depth);
            if libm::fabsf(off) > INNER_OFF_PX {
                return true;
            }
        }
    }
    (0..4).any(|k| tried[k] >= 2 && (hit[k] as f32) < INNER_FOUND_SHARE * tried[k] as f32)
}

/// Whether no cell of quad `q` (rough corners) shows paper: every code leaves at least two
/// of its nine cells paper (one with a bit error), so a quad whose cell centres are all
/// within `margin` grey levels of its darkest band corner is a dark patch (a check cloth's
/// square, a block of print, a shadow), not a tag, and needs no edge fit. The band's
/// corners and the cells' centres lie a tenth of the side and more from the edges, so the
/// rough corners' pixel or so of error leaves them where they are.
fn no_paper_cell(view: &GrayView, q: &Quad, margin: f32) -> bool {
    let Some(map) = sampler::SquareMap::new(q) else {
        return false;
    };
    let at = |s: f32, t: f32| {
        let [x, y] = map.map(s, t);
        view.sample(x, y)
    };
    let band = [(0.1, 0.1), (0.9, 0.1), (0.9, 0.9), (0.1, 0.9)]
        .iter()
        .fold(f32::MAX, |m, &(s, t)| m.min(at(s, t)));
    let mut brightest = f32::MIN;
    for t in [0.3, 0.5, 0.7] {
        for s in [0.3, 0.5, 0.7] {
            brightest = brightest.max(at(s, t));
        }
    }
    brightest - band < margin
}

/// How far the lens bows the sides of quad `q` off straight, in pixels: the sagitta of a side
/// as long as the quad's longest, at the quad's distance from the principal point, from the
/// radial terms' curvature (d^2/dr^2 of k1 r^3 + k2 r^5 + k3 r^7).
fn lens_bow_px(lens: &CameraModel, q: &Quad) -> f32 {
    let [k1, k2, _, _, k3] = lens.dist;
    let c = [
        0.25 * (q[0][0] + q[1][0] + q[2][0] + q[3][0]),
        0.25 * (q[0][1] + q[1][1] + q[2][1] + q[3][1]),
    ];
    let f = lens.fx.max(lens.fy).max(1.0);
    let r = libm::hypotf((c[0] - lens.cx) / lens.fx, (c[1] - lens.cy) / lens.fy);
    let mut side = 0.0f32;
    for i in 0..4 {
        let (a, b) = (q[i], q[(i + 1) % 4]);
        side = side.max(libm::hypotf(b[0] - a[0], b[1] - a[1]));
    }
    let l = side / f;
    let r2 = r * r;
    let curvature = 6.0 * k1 * r + 20.0 * k2 * r * r2 + 42.0 * k3 * r * r2 * r2;
    libm::fabsf(curvature) * l * l / 8.0 * f
}

/// Largest edge bias [`corners::band_bias`] may report, as a share of the side, for the sides
/// to be moved by it; a larger one is a misread edge.
const MAX_BAND_BIAS_SHARE: f32 = 0.05;

/// An empty span (fills the unused part of [`inner_spans`]'s list).
const NO_SPAN: corners::InnerSpan = corners::InnerSpan {
    side: 0,
    u0: 0.0,
    u1: 0.0,
    depth: 0.0,
};

/// Along each cell, how far from its ends the inner-edge profiles stay (a set neighbour turns
/// the edge there), as a share of the side.
const SPAN_MARGIN: f32 = 0.05;

/// The stretches of the border band's inner edge with a paper cell inside them, for the tag
/// with cells `code` read with the slot on quad side `slot_side`; and how many there are.
/// On the slot's side the stretch beside the slot (0.28..0.72, the slot and its blur) is
/// left out.
fn inner_spans(code: u16, slot_side: usize) -> ([corners::InnerSpan; corners::MAX_SPANS], usize) {
    let mut out = [NO_SPAN; corners::MAX_SPANS];
    let mut n = 0;
    for j in 0..4 {
        let side = ((slot_side + j) % 4) as u8;
        for m in 0..3 {
            let uc = 0.3 + 0.2 * m as f32;
            // The cell beside the band there, in the slot's frame.
            let (cs, ct) = sampler::rot(j, uc, 0.3);
            let c = libm::roundf((cs - 0.3) / 0.2) as u16;
            let r = libm::roundf((ct - 0.3) / 0.2) as u16;
            if code >> (3 * r + c) & 1 == 1 {
                continue;
            }
            let (u0, u1) = (uc - 0.1 + SPAN_MARGIN, uc + 0.1 - SPAN_MARGIN);
            let (u0, u1) = if j == 0 {
                match m {
                    0 => (u0, u1.min(0.28)),
                    2 => (u0.max(0.72), u1),
                    _ => continue,
                }
            } else {
                (u0, u1)
            };
            if u1 > u0 {
                out[n] = corners::InnerSpan {
                    side,
                    u0,
                    u1,
                    depth: corners::INNER_EDGE,
                };
                n += 1;
            }
        }
    }
    (out, n)
}

/// The quad sides that have a stretch of the band's inner edge among `band`.
fn band_sides(band: &[corners::InnerSpan]) -> [bool; 4] {
    let mut seen = [false; 4];
    for sp in band {
        seen[sp.side as usize % 4] = true;
    }
    seen
}

/// Keeps, of the edges between cells `spans[n..all]`, those on the line nearest a side
/// without a stretch of the band's inner edge (`seen`, [`band_sides`]; 0.4 of the side from
/// it, where a cover's edge taken for that side moves them most), moving them down after the
/// first `n`; returns the new count.
fn keep_blind(
    spans: &mut [corners::InnerSpan; corners::MAX_SPANS],
    seen: &[bool; 4],
    n: usize,
    all: usize,
) -> usize {
    let mut kept = n;
    for i in n..all {
        let k = spans[i].side as usize % 4;
        let near = spans[i].depth < 0.5;
        if (!seen[k] && near) || (!seen[(k + 2) % 4] && !near) {
            spans[kept] = spans[i];
            kept += 1;
        }
    }
    kept
}

/// Adds to `out` (holding `n`) the edges between an ink cell and a paper cell beside it,
/// for the tag with cells `code` read with the slot on quad side `slot_side`, each as seen
/// from the quad side its ink lies toward; returns the new count.
fn cell_spans(
    code: u16,
    slot_side: usize,
    out: &mut [corners::InnerSpan; corners::MAX_SPANS],
    mut n: usize,
) -> usize {
    let ink = |r: usize, c: usize| code >> (3 * r + c) & 1 == 1;
    let mut push = |j: usize, u0: f32, u1: f32, depth: f32| {
        if let Some(o) = out.get_mut(n) {
            *o = corners::InnerSpan {
                side: ((slot_side + j) % 4) as u8,
                u0: u0 + SPAN_MARGIN,
                u1: u1 - SPAN_MARGIN,
                depth,
            };
            n += 1;
        }
    };
    // In the slot's frame (s across, t down): side 0 is the slot's (t = 0), side 1 the
    // right (s = 1), side 2 the bottom, side 3 the left; `sampler::rot(j, u, v)` is
    // (u, v), (1 - v, u), (1 - u, 1 - v), (v, 1 - u).
    for a in 0..3 {
        for b in 0..2 {
            let (lo, hi) = (0.2 + 0.2 * a as f32, 0.4 + 0.2 * a as f32);
            let edge = 0.4 + 0.2 * b as f32;
            // Between columns b and b + 1 of row a (s = edge, t from lo to hi).
            match (ink(a, b), ink(a, b + 1)) {
                (true, false) => push(3, 1.0 - hi, 1.0 - lo, edge),
                (false, true) => push(1, lo, hi, 1.0 - edge),
                _ => {}
            }
            // Between rows b and b + 1 of column a (t = edge, s from lo to hi).
            match (ink(b, a), ink(b + 1, a)) {
                (true, false) => push(0, lo, hi, edge),
                (false, true) => push(2, 1.0 - hi, 1.0 - lo, 1.0 - edge),
                _ => {}
            }
        }
    }
    n
}

/// Ink and paper levels (linear light, read on `view`) for each side of the quad under
/// `sampler`: ink from the middle of that side's border band, where it is wide; paper the
/// paper cells' evenly lit level [`even_paper`] found.
fn plateau_levels(
    view: &GrayView,
    sampler: &TagSampler,
    paper: f32,
    lin: &Linear,
) -> Option<[(f32, f32); 4]> {
    let map = sampler.map();
    let at = |s: f32, t: f32| {
        let p = map.map(s, t);
        lin.sample(view, p[0], p[1])
    };
    // Not where the light across the tag changes in a step that the cells do not see (a
    // shadow's edge across the border only): the quiet zone along every side must be lit
    // like the cells.
    for k in 0..4 {
        for u in [0.1f32, 0.5, 0.9] {
            let (s, t) = sampler::rot(k, u, -sampler::QUIET);
            let q = at(s, t);
            if q > QUIET_VS_CELLS * paper || q * QUIET_VS_CELLS < paper {
                return None;
            }
        }
    }
    let mut out = [(0.0f32, paper); 4];
    for (k, o) in out.iter_mut().enumerate() {
        // Clear of the slot, which spans 0.32..0.68 of the top side's band.
        let mut ink = 0.0;
        for u in [0.16f32, 0.26, 0.74, 0.84] {
            let (s, t) = sampler::rot(k, u, 0.1);
            ink += at(s, t);
        }
        o.0 = ink / 4.0;
    }
    Some(out)
}

/// The mean level (linear light, read on `view`) of the centres of the paper cells of the
/// tag under `sampler` (`code` read with the slot on `slot_side`), when they are lit evenly
/// (their spread within [`CLEAN_PAPER_SPREAD`], or [`NOISY_PAPER_SPREAD`] when `noisy`, as
/// [`Frames::noisy`]) and none is saturated; `None` otherwise.
fn even_paper(
    view: &GrayView,
    sampler: &TagSampler,
    code: u16,
    slot_side: usize,
    lin: &Linear,
    noisy: bool,
) -> Option<f32> {
    let map = sampler.map();
    let at = |s: f32, t: f32| {
        let p = map.map(s, t);
        lin.sample(view, p[0], p[1])
    };
    let (mut paper, mut n) = (0.0f32, 0u32);
    let (mut lo, mut hi) = (f32::MAX, f32::MIN);
    for r in 0..3 {
        for c in 0..3 {
            if code >> (3 * r + c) & 1 == 1 {
                continue;
            }
            let (cs, ct) = (0.3 + 0.2 * c as f32, 0.3 + 0.2 * r as f32);
            let mut cell = 0.0;
            for (ds, dt) in [
                (0.0, 0.0),
                (-0.04, 0.0),
                (0.04, 0.0),
                (0.0, -0.04),
                (0.0, 0.04),
            ] {
                let (s, t) = sampler::rot(slot_side, cs + ds, ct + dt);
                cell += at(s, t);
            }
            paper += cell;
            n += 5;
            lo = lo.min(cell * 0.2);
            hi = hi.max(cell * 0.2);
        }
    }
    if n == 0 {
        return None;
    }
    let paper = paper / n as f32;
    // The window's paper stands for the paper at the edges only under even light: under a
    // hot spot, a shadow edge or a highlight across the tag the first pass's local ends are
    // the better reference. Saturated paper says nothing of the level either.
    let spread = if noisy {
        NOISY_PAPER_SPREAD
    } else {
        CLEAN_PAPER_SPREAD
    };
    if hi - lo > spread * paper || hi >= 0.98 * lin.max() {
        return None;
    }
    Some(paper)
}

/// Corners, slot and code of one rough quad (`candidate`); `None` unless everything checks
/// out. The first, coarse corner pass, the border levels, the slot and the cells are read on
/// `frames.levels`; the final corners are located on the frame itself (`frames.view`). For a
/// quad found in a second-chance window, the final corners may move further from the first
/// pass (see [`RESCUE_MAX_MOVE_PX`]).
pub fn decode(frames: &Frames, cfg: &DecodeConfig, candidate: &Candidate) -> Option<Detection> {
    let (view, levels, noisy) = (&frames.view, &frames.levels, frames.noisy);
    let (params, linear) = (cfg.params, cfg.linear);
    let (rough, borders, outer, window) = (
        &candidate.rough,
        candidate.borders,
        candidate.outer,
        candidate.window,
    );
    let origin = window.unwrap_or([0.0; 2]);
    let min_contrast = params.min_tag_contrast as f32;
    // Straightening edge points through the lens costs a Newton solve each: only worth it
    // where the lens bows this tag's sides measurably.
    let lens = cfg.lens.filter(|l| lens_bow_px(l, rough) > MIN_BOW_PX);
    // Half the faintest contrast read below: a faint tag's paper cells still stand clear.
    if no_paper_cell(levels, rough, 0.5 * min_contrast * FAINT_SHARE) {
        return None;
    }
    let q = if params.refine_edges {
        corners::refine(levels, rough, min_contrast, linear, lens)?
    } else {
        *rough
    };
    quad::check_shape(&q).ok()?;
    let sampler = TagSampler::sampled(levels, &q, noisy)?;
    let mut contrast = sampler.contrast();
    // A border that the level planes do not fit is either covered in part (a finger) or
    // lit in a step (a shadow edge across the tag): read pair by pair, a step leaves every
    // pair on the line of the light's scaling, a cover does not. Under a step the planes'
    // contrast at a corner says little, the pairs' smallest difference does.
    if sampler.border_error > 0.55 || contrast < min_contrast * FAINT_SHARE {
        let (off_line, gap) = sampler.border_pairs();
        if off_line > STEP_OFF_LINE || gap < min_contrast * FAINT_SHARE {
            return None;
        }
        contrast = gap;
    }
    // A faint tag (a dim room, a weak print) is read only if its code reads exactly and
    // every cell stands clear of the midpoint; down to FAINT_SHARE of the contrast limit.
    let faint = contrast < min_contrast;
    let slot = code::find_slot_or_code(&sampler)?;
    // Where the slot is large enough to survive thresholding (about 2 px wide), it must
    // also be a hole of the right size in the border band. The thesis took tag/hole area
    // 40..140; a hole's border chain runs through the ink pixels around it, so a thin slot
    // measures up to half again its area: 25..140 here.
    let area = quad::signed_area(&q);
    let side_px = libm::sqrtf(area);
    if side_px * 0.04 >= 2.5 {
        let (s, t) = sampler::rot(slot.side, 0.5, 0.1);
        let c = sampler.map().map(s, t);
        let c = [c[0] - origin[0], c[1] - origin[1]];
        let tol = 0.08 * side_px;
        let found = borders.iter().any(|h| {
            h.is_hole
                && h.parent == outer
                && h.area > 0.0
                && (25.0..=140.0).contains(&(area / h.area.max(1.0)))
                && libm::hypotf(h.centroid[0] - c[0], h.centroid[1] - c[1]) <= tol
        });
        if !found {
            return None;
        }
    }
    let word = code::read_word(&sampler, slot.side);
    let m = code::lookup(word.bits, params.max_bit_errors as u32)?;
    let cells = code::code_of(m.id)?;
    if !word.accepts(&m, cells, 0.15) {
        return None;
    }
    // On a tag of 30 px or more (on smaller ones blur fills the stripe), the band is whole.
    if side_px >= 30.0 && !code::band_is_whole(&sampler, cells, slot.side) {
        return None;
    }
    if faint && (m.bit_errors > 0 || word.min_margin < FAINT_MARGIN) {
        return None;
    }
    let k = slot.side;
    // With the code known, the paper cells give the paper level from inside the tag; a
    // second pass locates the edges against it (see `corners::refine_levels`).
    let q = if params.refine_edges {
        let paper = even_paper(levels, &sampler, cells, k, linear, noisy);
        let plateaus = paper.and_then(|p| plateau_levels(levels, &sampler, p, linear));
        let max_move = if window.is_some() {
            RESCUE_MAX_MOVE_PX
        } else {
            1.0
        };
        // In a noisy frame each edge profile is more noise than edge: take one a pixel.
        let (per_px, inner_per_px) = if noisy {
            (NOISY_SAMPLES_PER_PX, NOISY_SAMPLES_PER_PX)
        } else {
            (CLEAN_SAMPLES_PER_PX, corners::SAMPLES_PER_PX)
        };
        let q = corners::refine_levels_within(
            view,
            &q,
            plateaus.as_ref(),
            linear,
            lens,
            max_move,
            per_px,
        )
        .unwrap_or(q);
        // The same mid level places the band's inner edge: where it lies against the quad's
        // prediction tells how far out both edges were placed (tone curve, blur), and the
        // sides move back by that (on the tuning seeds this lowers the corner RMSE by about
        // 0.03 px, and in every scenario; moving them by 0.8 or 1.25 of the bias does no
        // better).
        let (mut spans, n) = inner_spans(cells, k);
        // A side with no paper cell beside it shows no inner edge: there the edges between
        // cells parallel to it stand in, where the cells are lit evenly (a shadow's edge
        // across them shifts their crossings by a pixel or two).
        let seen = band_sides(&spans[..n]);
        let n = if paper.is_some() && (0..2).any(|j| !seen[j] || !seen[j + 2]) {
            let all = cell_spans(cells, k, &mut spans, n);
            keep_blind(&mut spans, &seen, n, all)
        } else {
            n
        };
        let spans = &spans[..n];
        let inner = corners::band_bias(
            view,
            &q,
            spans,
            plateaus.as_ref(),
            linear,
            lens,
            inner_per_px,
        );
        // A side on a cover's outline is no measured side: the edges inside say so.
        if inner.as_ref().is_some_and(|e| inner_edges_off(e, spans)) {
            return None;
        }
        match inner.and_then(|e| e.bias) {
            Some(b) if libm::fabsf(b) <= MAX_BAND_BIAS_SHARE * side_px => {
                corners::shrink(&q, b).unwrap_or(q)
            }
            _ => q,
        }
    } else {
        q
    };
    let corners = [q[k % 4], q[(k + 1) % 4], q[(k + 2) % 4], q[(k + 3) % 4]];
    Some(Detection {
        id: m.id,
        corners,
        bit_errors: m.bit_errors as u8,
        contrast,
        area,
        // Every border read here was closed all round: measured in full.
        hidden_corners: 0,
        outline_seen: 100,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    use std::vec;

    /// A 40 x 40 px square at (20, 20) on paper (200): solid ink (40), or a tag's border band
    /// (a fifth of the side) around cells whose centre is ink or paper by `code` (bit 3r + c).
    fn square(code: Option<u16>) -> vec::Vec<u8> {
        let mut px = vec![200u8; 80 * 80];
        for y in 20..60 {
            for x in 20..60 {
                let (u, v) = (x - 20, y - 20);
                let band = !(8..32).contains(&u) || !(8..32).contains(&v);
                let ink = match code {
                    None => true,
                    Some(c) => band || c >> (3 * ((v - 8) / 8) + (u - 8) / 8) & 1 == 1,
                };
                if ink {
                    px[y * 80 + x] = 40;
                }
            }
        }
        px
    }

    #[test]
    fn every_edge_between_cells_has_ink_toward_its_side_and_paper_beyond() {
        // In the slot's frame: which cell (row, column) a point lies in, 0.2..0.8 both ways.
        let cell = |s: f32, t: f32| (((t - 0.2) / 0.2) as u16, ((s - 0.2) / 0.2) as u16);
        for code in 0u16..512 {
            let (mut spans, n0) = inner_spans(code, 0);
            let n = cell_spans(code, 0, &mut spans, n0);
            let mut edges = 0;
            for r in 0..3 {
                for c in 0..2 {
                    edges += (code >> (3 * r + c) & 1 != code >> (3 * r + c + 1) & 1) as usize;
                    edges += (code >> (3 * c + r) & 1 != code >> (3 * c + 3 + r) & 1) as usize;
                }
            }
            assert_eq!(n - n0, edges, "code {code:09b}");
            for sp in &spans[n0..n] {
                assert!(sp.u1 > sp.u0 && [0.4f32, 0.6].iter().any(|d| (sp.depth - d).abs() < 1e-6));
                for u in [sp.u0, 0.5 * (sp.u0 + sp.u1), sp.u1] {
                    let j = sp.side as usize;
                    let (si, ti) = sampler::rot(j, u, sp.depth - 0.05);
                    let (so, to) = sampler::rot(j, u, sp.depth + 0.05);
                    let ((ri, ci), (ro, co)) = (cell(si, ti), cell(so, to));
                    assert_eq!(
                        code >> (3 * ri + ci) & 1,
                        1,
                        "code {code:09b} {sp:?}: no ink"
                    );
                    assert_eq!(
                        code >> (3 * ro + co) & 1,
                        0,
                        "code {code:09b} {sp:?}: no paper"
                    );
                }
            }
        }
    }

    #[test]
    fn a_dark_patch_has_no_paper_cell_and_a_tag_has() {
        let rough: Quad = [[20.6, 19.5], [59.4, 20.4], [59.5, 59.6], [19.5, 58.8]];
        let solid = square(None);
        let view = GrayView::grey(&solid, 80, 80).unwrap();
        assert!(no_paper_cell(&view, &rough, 2.5));
        // The darkest code (seven set cells) still shows paper in two cells.
        let dark_code = 0b101_111_101;
        let tag = square(Some(dark_code));
        let view = GrayView::grey(&tag, 80, 80).unwrap();
        assert!(!no_paper_cell(&view, &rough, 2.5));
    }
}
