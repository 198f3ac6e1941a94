//! Partial views: a tag read through a cover (a fingertip on a corner, a pen across an edge,
//! another card's edge), from the parts of it that can be seen.
//!
//! A rough quad comes in: from an outer border that was a quad with a bite out of it
//! ([`crate::bitten`]) or from a known track's predicted place ([`crate::detector::Detector::find_known`]). Here:
//! 1. each side is fitted as a line on its visible stretches only: edge profiles across the
//!    side, those that find no ink-to-paper step dropped, those off the common line dropped
//!    (a finger's outline), twice, the second time from the first fit's corners; a hidden
//!    corner is where its two sides meet;
//! 2. the ink and paper levels are taken from the visible edge profiles' two ends, spread over
//!    the tag by distance, so a shadow across the tag does not flip a cell;
//! 3. the slot and the nine cells are read where they are seen: a cell is read only when all
//!    its samples are clearly ink or clearly paper, and a cell that a cover of its own shade
//!    could be hiding (a white card over a paper cell, a dark finger over an ink cell,
//!    entering from a covered stretch of the border) is not read at all;
//! 4. each side is checked against the band's inner edge beside the paper cells: a side fitted
//!    on anything but the tag's border lies off it and the view is refused.
//!
//! Nothing is read that is not seen: a new tag needs all nine cells and the slot, its code
//! exact; a known track needs at least [`MIN_KNOWN_CELLS`] cells, every one of them agreeing.

use crate::code;
use crate::corners::{self, Line, Linear, STEPS};
use crate::decode::{DecodeConfig, Detection, Frames};
use crate::quad::{self, Quad};
use crate::sampler::{self, SquareMap};
use crate::view::GrayView;

/// Edge profiles per side at most.
const MAX_PROFILES: usize = 40;

/// What a partial view is looked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Expect {
    /// Any tag: every cell and the slot must be seen, the code must be exact.
    Any,
    /// The tag of a known track, its slot on the rough quad's side 0 (corners TL, TR, BR, BL):
    /// the visible cells must all agree with `id`'s code.
    Known {
        /// The track's tag ID.
        id: u16,
        /// The rough quad is the track's predicted place, with the tag's shape (its last
        /// sighting's): one side hidden all but a stretch may be placed along the direction
        /// that shape gives it. `false` for a quad walked off a border near that place,
        /// which a cover shapes and where another card may lie: then the visible cells must
        /// also tell the ID apart on their own (no other code, and no other turn of this
        /// one, agrees with every one of them).
        shaped: bool,
    },
}

/// A tag read through a cover.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartialView {
    /// The tag, its corners where its fitted sides meet.
    pub detection: Detection,
    /// Bit i set: corner i (TL, TR, BR, BL) was not seen, only inferred from its sides.
    pub hidden_corners: u8,
    /// Share of the outline measured, percent.
    pub outline_seen: u8,
    /// Cells read (all nine for [`Expect::Any`] unless a cover hides some: at least
    /// [`MIN_NEW_CELLS`] then).
    pub cells_seen: u8,
}

/// Fewest cells a known track's partial view must read, with at least one ink and one paper
/// cell among them: with four, a random pattern agrees with a given code one time in sixteen,
/// and the edges, the inner-edge check and the track's predicted place must agree as well.
pub const MIN_KNOWN_CELLS: u32 = 4;

/// One edge profile across a side.
#[derive(Debug, Clone, Copy, Default)]
struct Profile {
    /// Position along the side, 0..1.
    t: f32,
    /// Edge point (frame pixels).
    p: [f32; 2],
    /// Ink level (linear light) at the profile's inner end.
    ink: f32,
    /// Paper level at its outer end.
    paper: f32,
    /// Kept for the side's line.
    inlier: bool,
}

impl Profile {
    /// The step's contrast, (paper - ink) / (paper + ink): the same in shadow as in light.
    fn contrast(&self) -> f32 {
        (self.paper - self.ink) / (self.paper + self.ink).max(1e-6)
    }

    /// Whether the step is to a cover rather than to paper ([`COVER_CONTRAST`]): less
    /// contrast than `min_contrast` and darker paper than `min_paper`.
    fn steps_to_cover(&self, [min_contrast, min_paper]: [f32; 2]) -> bool {
        self.contrast() < min_contrast && self.paper < min_paper
    }
}

/// A side fitted on its visible stretches.
#[derive(Debug, Clone, Copy)]
struct Side {
    /// The fitted line.
    line: Line,
    profiles: [Profile; MAX_PROFILES],
    n: usize,
    inliers: usize,
    /// Placed along a direction taken from the opposite side ([`fit_side_along`]): its two
    /// corners are inferred, not measured.
    along: bool,
}

impl Side {
    fn inliers(&self) -> impl Iterator<Item = &Profile> {
        self.profiles[..self.n].iter().filter(|p| p.inlier)
    }

    /// The medians over the kept profiles of their steps' contrast ([`Profile::contrast`])
    /// and of their paper level (linear light, the profiles' outer ends).
    fn contrast_and_paper(&self) -> [f32; 2] {
        let (mut c, mut p) = ([0.0f32; MAX_PROFILES], [0.0f32; MAX_PROFILES]);
        let mut n = 0;
        for pr in self.inliers() {
            (c[n], p[n]) = (pr.contrast(), pr.paper);
            n += 1;
        }
        [median(&mut c[..n]), median(&mut p[..n])]
    }

    /// Share of this side's profiles between `t0` and `t1` that were kept.
    fn seen_between(&self, t0: f32, t1: f32) -> f32 {
        let (mut all, mut kept) = (0u32, 0u32);
        for p in &self.profiles[..self.n] {
            if p.t >= t0 && p.t <= t1 {
                all += 1;
                kept += p.inlier as u32;
            }
        }
        if all == 0 {
            0.0
        } else {
            kept as f32 / all as f32
        }
    }
}

/// Measures one profile at `base` along outward normal `n`, `reach` px either way: the edge
/// point, the ink and paper ends; `None` without a clear ink-to-paper step, at least
/// `min_step` grey levels: as linear light at mid grey, or as grey levels themselves (in a
/// dim room a tag's paper sits low on the tone curve, where ten grey levels are a fraction of
/// the linear light they are at mid grey, and a clear edge would read as none).
fn profile(
    view: &GrayView,
    lin: &Linear,
    base: [f32; 2],
    n: [f32; 2],
    reach: f32,
    min_step: f32,
) -> Option<([f32; 2], f32, f32)> {
    let mut v = [0.0f32; STEPS];
    let h = 2.0 * reach / (STEPS - 1) as f32;
    for (k, s) in v.iter_mut().enumerate() {
        let o = -reach + h * k as f32;
        *s = lin.sample(view, base[0] + n[0] * o, base[1] + n[1] * o);
    }
    let ink = 0.5 * (v[0] + v[1]);
    let paper = 0.5 * (v[STEPS - 1] + v[STEPS - 2]);
    if ink > 0.8 * paper
        || (paper - ink < min_step * lin.contrast_scale
            && lin.grey(paper) - lin.grey(ink) < min_step)
    {
        return None;
    }
    let mid = 0.5 * (ink + paper);
    let o = corners::nearest_crossing(&v, mid, reach, h, 0..STEPS - 1)?;
    Some(([base[0] + n[0] * o, base[1] + n[1] * o], ink, paper))
}

/// Total least squares line through the inliers of `ps`.
fn fit(ps: &[Profile]) -> Option<Line> {
    let mut pts = [[0.0f32; 3]; MAX_PROFILES];
    let mut n = 0;
    for p in ps.iter().filter(|p| p.inlier) {
        pts[n] = [p.p[0], p.p[1], 1.0];
        n += 1;
    }
    if n < 2 {
        return None;
    }
    corners::fit_line(&pts[..n])
}

/// Residual thresholds (px) of the successive refits: a finger's outline a few pixels off
/// the border goes in the first, a slightly bowed one in the last.
const REFIT_PX: [f32; 3] = [2.5, 1.4, 0.8];
/// Fewest profiles a side keeps, and the share of its profiles.
const MIN_SIDE_PROFILES: usize = 4;
/// Least spread along the side of the kept profiles (share of the side): a line needs two
/// ends apart.
const MIN_SIDE_SPAN: f32 = 0.25;

/// Side `i` of clockwise quad `q` with its edge profiles taken (`inlier` set on those that
/// found a step and whose paper is not a cover taken for paper), its line still the rough
/// side; `None` for a side too short to profile.
fn profile_side(
    view: &GrayView,
    lin: &Linear,
    q: &Quad,
    i: usize,
    reach: f32,
    min_step: f32,
) -> Option<Side> {
    let (a, b) = (q[i], q[(i + 1) % 4]);
    let len = libm::hypotf(b[0] - a[0], b[1] - a[1]);
    if len < 6.0 {
        return None;
    }
    let d = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
    let nrm = [d[1], -d[0]];
    let n = ((len / 2.0) as usize).clamp(10, MAX_PROFILES);
    let mut side = Side {
        line: Line { p: a, d },
        profiles: [Profile::default(); MAX_PROFILES],
        n,
        inliers: 0,
        along: false,
    };
    let mut papers = [0.0f32; MAX_PROFILES];
    let mut found = 0usize;
    for k in 0..n {
        let t = 0.04 + 0.92 * (k as f32 + 0.5) / n as f32;
        let base = [a[0] + d[0] * len * t, a[1] + d[1] * len * t];
        let pr = &mut side.profiles[k];
        pr.t = t;
        if let Some((p, ink, paper)) = profile(view, lin, base, nrm, reach, min_step) {
            *pr = Profile {
                t,
                p,
                ink,
                paper,
                inlier: true,
            };
            papers[found] = paper;
            found += 1;
        }
    }
    // Paper far darker than the side's own is a cover taken for paper (a finger).
    let med = median(&mut papers[..found]);
    for p in side.profiles[..n].iter_mut() {
        p.inlier = p.inlier && p.paper >= 0.5 * med;
    }
    Some(side)
}

/// Signed distance of `p` from `line` (positive to the right of its direction).
fn offset(line: &Line, p: [f32; 2]) -> f32 {
    (p[0] - line.p[0]) * line.d[1] - (p[1] - line.p[1]) * line.d[0]
}

/// Fits side `i` of clockwise quad `q` on its visible stretches.
fn fit_side(
    view: &GrayView,
    lin: &Linear,
    q: &Quad,
    i: usize,
    reach: f32,
    min_step: f32,
    min_share: f32,
) -> Option<Side> {
    let mut side = profile_side(view, lin, q, i, reach, min_step)?;
    let n = side.n;
    let ps = &mut side.profiles[..n];
    // The line is first the rough side, then the fit of what stays near it.
    let mut line = side.line;
    for thr in REFIT_PX {
        for p in ps.iter_mut() {
            if p.inlier {
                p.inlier = libm::fabsf(offset(&line, p.p)) <= thr;
            }
        }
        line = fit(ps)?;
    }
    let inl = ps.iter().filter(|p| p.inlier).count();
    let (mut t0, mut t1) = (1.0f32, 0.0f32);
    for p in ps.iter().filter(|p| p.inlier) {
        t0 = t0.min(p.t);
        t1 = t1.max(p.t);
    }
    if inl < MIN_SIDE_PROFILES || (inl as f32) < min_share * n as f32 || t1 - t0 < MIN_SIDE_SPAN {
        return None;
    }
    side.line = line;
    side.inliers = inl;
    Some(side)
}

/// A side whose steps have less than this share of the tag's median side contrast
/// ([`Profile::contrast`]), and whose paper is darker than [`COVER_PAPER`] of the tag's median
/// side paper, was fitted on a cover, not the border: ink 0.04 to skin 0.07-0.10 (the darkest
/// skin, shaded at a finger's side) is a contrast of 0.3 or less against the paper's 0.9. The
/// contrast alone also varies between a small tilted tag's true sides (0.36-0.74 on a tuning
/// slide, blur raising the ink end), and the paper alone between a half-shadowed tag's sides.
const COVER_CONTRAST: f32 = 0.6;
/// See [`COVER_CONTRAST`].
const COVER_PAPER: f32 = 0.5;

/// Fewest profiles a side fitted along a known direction keeps ([`fit_side_along`]).
const MIN_ALONG_PROFILES: usize = 3;

/// Fits a side (`side`, its profiles taken by [`profile_side`]) as a line of direction `d`
/// (a unit vector), placed on its visible profiles alone, leaving out those that step to a
/// cover ([`Profile::steps_to_cover`] with `cover`, as in [`fit_quad`]): for a known track's side
/// that a cover hides all but a short stretch of, too short to fix a line's direction but
/// not its place.
fn fit_side_along(mut side: Side, d: [f32; 2], cover: [f32; 2]) -> Option<Side> {
    let n = side.n;
    let ps = &mut side.profiles[..n];
    for p in ps.iter_mut() {
        p.inlier = p.inlier && !p.steps_to_cover(cover);
    }
    let mut line = Line { p: side.line.p, d };
    for thr in REFIT_PX {
        let (mut sum, mut k) = (0.0f32, 0u32);
        for p in ps.iter_mut() {
            if p.inlier {
                let r = offset(&line, p.p);
                p.inlier = libm::fabsf(r) <= thr;
                if p.inlier {
                    sum += r;
                    k += 1;
                }
            }
        }
        if k == 0 {
            return None;
        }
        let o = sum / k as f32;
        line.p = [line.p[0] + o * d[1], line.p[1] - o * d[0]];
    }
    let inl = ps.iter().filter(|p| p.inlier).count();
    if inl < MIN_ALONG_PROFILES {
        return None;
    }
    side.line = line;
    side.inliers = inl;
    side.along = true;
    Some(side)
}

/// Places side `i` of clockwise quad `q` (a known track's prediction, its shape the last
/// sighting's) when a cover hides all of it but two profiles or fewer: along direction `d`,
/// as far from the fitted opposite side as `q`'s side `i` is from its own, scaled by the
/// opposite side's fitted length over `q`'s (its ends where the two fitted sides beside it
/// meet it), or unscaled with `two_gone` (a side beside the opposite one is placed too).
/// `fitted` holds the sides fitted, `side` the side's profiles ([`profile_side`]), none of
/// which is kept; its two corners are inferred (`along`), and the band's inner edge beside
/// it, where it is seen, must still agree ([`inner_edges_agree`]).
fn place_side(
    mut side: Side,
    q: &Quad,
    i: usize,
    d: [f32; 2],
    fitted: &[Option<Side>; 4],
    two_gone: bool,
) -> Option<Side> {
    let opp = fitted[(i + 2) % 4].as_ref()?;
    let (r1, r2) = (q[(i + 2) % 4], q[(i + 3) % 4]);
    let rough_len = libm::hypotf(r2[0] - r1[0], r2[1] - r1[1]);
    if rough_len < 6.0 {
        return None;
    }
    let rough_opp = Line {
        p: r1,
        d: side_dir(q, (i + 2) % 4),
    };
    let rough_gap = 0.5 * (offset(&rough_opp, q[i]) + offset(&rough_opp, q[(i + 1) % 4]));
    // The fitted opposite line, turned the way the rough side runs, so the gap's sign holds.
    let mut o = opp.line.d;
    if o[0] * rough_opp.d[0] + o[1] * rough_opp.d[1] < 0.0 {
        o = [-o[0], -o[1]];
    }
    let (gap, m) = if two_gone {
        // The rough opposite side's middle, dropped onto the fitted opposite line.
        let rm = [0.5 * (r1[0] + r2[0]), 0.5 * (r1[1] + r2[1])];
        let line = Line {
            p: opp.line.p,
            d: o,
        };
        let off = offset(&line, rm);
        (rough_gap, [rm[0] - off * o[1], rm[1] + off * o[0]])
    } else {
        let c1 = intersect(fitted[(i + 1) % 4].as_ref()?, opp)?;
        let c2 = intersect(opp, fitted[(i + 3) % 4].as_ref()?)?;
        let len = libm::hypotf(c2[0] - c1[0], c2[1] - c1[1]);
        (
            rough_gap * len / rough_len,
            [0.5 * (c1[0] + c2[0]), 0.5 * (c1[1] + c2[1])],
        )
    };
    for p in side.profiles[..side.n].iter_mut() {
        p.inlier = false;
    }
    side.line = Line {
        p: [m[0] + gap * o[1], m[1] - gap * o[0]],
        d,
    };
    side.inliers = 0;
    side.along = true;
    Some(side)
}

fn median(v: &mut [f32]) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_unstable_by(|a, b| a.partial_cmp(b).unwrap_or(core::cmp::Ordering::Equal));
    v[v.len() / 2]
}

/// Where two sides meet, when they cross at more than about 11.5 degrees.
fn intersect(a: &Side, b: &Side) -> Option<[f32; 2]> {
    let (a, b) = (&a.line, &b.line);
    if libm::fabsf(a.d[0] * b.d[1] - a.d[1] * b.d[0]) < 0.2 {
        return None;
    }
    corners::intersect(a, b)
}

/// Direction of a clockwise quad's side `i`, a unit vector.
fn side_dir(q: &Quad, i: usize) -> [f32; 2] {
    let (a, b) = (q[i], q[(i + 1) % 4]);
    let len = libm::hypotf(b[0] - a[0], b[1] - a[1]).max(1e-6);
    [(b[0] - a[0]) / len, (b[1] - a[1]) / len]
}

/// The four sides of `q` fitted on what is visible, and their corners. With `keep_shape`
/// (`q` is a known track's prediction, its shape its last sighting's), one side a cover
/// hides too much of to fit is placed along the direction its opposite side's fit and
/// `q`'s shape give it.
fn fit_quad(
    view: &GrayView,
    lin: &Linear,
    q: &Quad,
    reach: f32,
    min_step: f32,
    min_share: f32,
    keep_shape: bool,
) -> Option<([Side; 4], Quad)> {
    let mut fitted: [Option<Side>; 4] = [None; 4];
    let mut missing = 0;
    // Without the shape to fall back on no side may be missing; with it, two beside each
    // other at most (a finger over a corner), each placed from its fitted opposite.
    let max_missing = if keep_shape { 2 } else { 0 };
    for (i, f) in fitted.iter_mut().enumerate() {
        *f = fit_side(view, lin, q, i, reach, min_step, min_share);
        missing += usize::from(f.is_none());
        if missing > max_missing {
            return None;
        }
    }
    // A side fitted on a dark cover's inner outline (a finger over the band's outer part,
    // as dark as skin gets) steps from ink to skin, not to paper: far less contrast than the
    // tag's other sides, whatever the light on each. With the shape to fall back on, such a
    // side is placed instead.
    let mut cover = [0.0f32; 2];
    if keep_shape {
        let stats: [Option<[f32; 2]>; 4] =
            core::array::from_fn(|i| fitted[i].as_ref().map(Side::contrast_and_paper));
        let (mut contrasts, mut papers) = ([0.0f32; 4], [0.0f32; 4]);
        let mut n = 0;
        for [c, p] in stats.iter().flatten() {
            (contrasts[n], papers[n]) = (*c, *p);
            n += 1;
        }
        cover = [
            COVER_CONTRAST * median(&mut contrasts[..n]),
            COVER_PAPER * median(&mut papers[..n]),
        ];
        for (f, st) in fitted.iter_mut().zip(stats) {
            if st.is_some_and(|[c, p]| c < cover[0] && p < cover[1]) {
                *f = None;
                missing += 1;
                if missing > max_missing {
                    return None;
                }
            }
        }
    }
    // Here every missing side's opposite is fitted (two missing sides are never opposite).
    let gone: [bool; 4] = core::array::from_fn(|i| fitted[i].is_none());
    if (0..2).any(|i| gone[i] && gone[i + 2]) {
        return None;
    }
    for i in (0..4).filter(|&i| gone[i]) {
        let opp = fitted[(i + 2) % 4].as_ref()?;
        // The opposite side runs the other way round the quad: turn its fitted direction by
        // the angle the rough quad has between the two.
        let (r, o) = (side_dir(q, i), side_dir(q, (i + 2) % 4));
        let (cos, sin) = (-(r[0] * o[0] + r[1] * o[1]), -(o[0] * r[1] - o[1] * r[0]));
        let f = opp.line.d;
        let d = [cos * f[0] - sin * f[1], sin * f[0] + cos * f[1]];
        let profiled = profile_side(view, lin, q, i, reach, min_step)?;
        fitted[i] = Some(match fit_side_along(profiled, d, cover) {
            Some(s) => s,
            None => place_side(profiled, q, i, d, &fitted, missing == 2)?,
        });
    }
    let [Some(s0), Some(s1), Some(s2), Some(s3)] = fitted else {
        return None;
    };
    let sides = [s0, s1, s2, s3];
    let mut out = [[0.0f32; 2]; 4];
    for (i, o) in out.iter_mut().enumerate() {
        *o = intersect(&sides[(i + 3) % 4], &sides[i])?;
    }
    quad::check_shape(&out).ok()?;
    Some((sides, out))
}

/// The tag's ink and paper levels where they were measured: the visible profiles' ends,
/// averaged in four stretches a side.
#[derive(Debug, Clone, Copy)]
struct Levels {
    /// (place, ink, paper) per stretch.
    refs: [([f32; 2], f32, f32); 16],
    n: usize,
    /// Distance (px) that keeps near references from taking all the weight.
    soft: f32,
}

impl Levels {
    fn new(sides: &[Side; 4], soft: f32) -> Levels {
        let mut out = Levels {
            refs: [([0.0; 2], 0.0, 0.0); 16],
            n: 0,
            soft,
        };
        for s in sides {
            for bin in 0..4 {
                let (t0, t1) = (0.25 * bin as f32, 0.25 * (bin + 1) as f32);
                let (mut k, mut p, mut ink, mut paper) = (0.0f32, [0.0f32; 2], 0.0f32, 0.0f32);
                for pr in s.inliers().filter(|pr| pr.t >= t0 && pr.t < t1) {
                    k += 1.0;
                    p[0] += pr.p[0];
                    p[1] += pr.p[1];
                    ink += pr.ink;
                    paper += pr.paper;
                }
                if k > 0.0 {
                    out.refs[out.n] = ([p[0] / k, p[1] / k], ink / k, paper / k);
                    out.n += 1;
                }
            }
        }
        out
    }

    /// Ink and paper at image point `p`, weighted by inverse squared distance.
    fn at(&self, p: [f32; 2]) -> (f32, f32) {
        let (mut w, mut ink, mut paper) = (0.0f32, 0.0f32, 0.0f32);
        for (q, i, pa) in &self.refs[..self.n] {
            let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
            let k = 1.0 / (dx * dx + dy * dy + self.soft * self.soft);
            w += k;
            ink += k * i;
            paper += k * pa;
        }
        if w <= 0.0 {
            return (0.0, 1.0);
        }
        (ink / w, paper / w)
    }
}

/// A sample's place between ink (0) and paper (1) at unit-square point (s, t).
fn shade(view: &GrayView, lin: &Linear, map: &SquareMap, lv: &Levels, s: f32, t: f32) -> f32 {
    let p = map.map(s, t);
    let (ink, paper) = lv.at(p);
    let v = lin.sample(view, p[0], p[1]);
    (v - ink) / (paper - ink).max(1e-3)
}

/// Below this a sample is ink; above [`PAPER`] paper; between, neither (a cover, a blurred
/// edge).
const INK: f32 = 0.35;
/// See [`INK`].
const PAPER: f32 = 0.65;

/// How one cell reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cell {
    Ink,
    Paper,
    /// Neither clearly, or hidden by a cover of its own shade.
    Unseen,
}

/// Positions along each side where the band and quiet zone are sampled.
const ALONG: [f32; 10] = [0.05, 0.15, 0.25, 0.35, 0.45, 0.55, 0.65, 0.75, 0.85, 0.95];
/// Slot samples along its side (the slot spans 0.32..0.68 at depth 0.08..0.12).
const SLOT_ALONG: [f32; 5] = [0.38, 0.44, 0.5, 0.56, 0.62];
/// Band samples beside the slot, clear of it, to compare it with.
const SLOT_BAND: [f32; 4] = [0.16, 0.24, 0.76, 0.84];
/// Smallest slot score (slot shade minus band shade) for a slot, and the largest for none.
const SLOT_YES: f32 = 0.3;
/// See [`SLOT_YES`].
const SLOT_NO: f32 = 0.15;

/// The slot reading of side `k`: `Some(score)` when the side's slot stretch was seen, or
/// when a slot reads there clearly where a dark cover on the quiet zone (`dark`, at
/// [`ALONG`]) took the edge's profiles.
fn slot_score(
    view: &GrayView,
    lin: &Linear,
    map: &SquareMap,
    sides: &[Side; 4],
    lv: &Levels,
    k: usize,
    dark: &[bool; ALONG.len()],
) -> Option<f32> {
    // The side's edge must be seen along the slot's stretch, or the band there could be a
    // light cover. Where a dark cover lies on the quiet zone instead, the edge is lost but no
    // paper can be faked: a slot read clearly there is the slot (a slot not seen there may
    // be under the cover, so the side stays unseen).
    let seen = sides[k].seen_between(0.25, 0.75) >= 0.7;
    if !seen && !seen_beside_dark(&sides[k], dark) {
        return None;
    }
    let (mut slot, mut band) = (0.0f32, 0.0f32);
    for u in SLOT_ALONG {
        let (s, t) = sampler::rot(k, u, 0.1);
        slot += shade(view, lin, map, lv, s, t);
    }
    for u in SLOT_BAND {
        let (s, t) = sampler::rot(k, u, 0.1);
        let v = shade(view, lin, map, lv, s, t);
        if v > INK {
            return None;
        }
        band += v;
    }
    let score = slot / SLOT_ALONG.len() as f32 - band / SLOT_BAND.len() as f32;
    (seen || score >= SLOT_YES).then_some(score)
}

/// Whether 0.7 of `side`'s profiles along the slot's stretch (0.25-0.75) kept their edge or
/// lie beside a dark cover on the quiet zone (`dark`, at [`ALONG`]).
fn seen_beside_dark(side: &Side, dark: &[bool; ALONG.len()]) -> bool {
    let (mut all, mut kept) = (0u32, 0u32);
    for p in &side.profiles[..side.n] {
        if p.t >= 0.25 && p.t <= 0.75 {
            all += 1;
            let under_dark = ALONG
                .iter()
                .zip(dark)
                .any(|(u, d)| *d && libm::fabsf(u - p.t) <= 0.05);
            kept += (p.inlier || under_dark) as u32;
        }
    }
    all > 0 && kept as f32 >= 0.7 * all as f32
}

/// A dark cover cut straight across one corner of the tag (a pen, a dark card's edge): every
/// dark sample of the quiet zone lies beside that corner, on both of its sides, so the cover
/// crosses the band there and its inner edge runs between the two sides' last dark samples.
#[derive(Debug, Clone, Copy)]
struct CornerCut {
    /// The corner, in the unit square.
    corner: [f32; 2],
    /// How far the cover may reach along each of the corner's sides, as a share of the side
    /// from the corner: its last dark quiet-zone sample and half the samples' spacing.
    reach: [f32; 2],
}

impl CornerCut {
    /// Whether the cell centred at unit-square point `(cs, ct)` lies wholly beyond the
    /// cover's inner edge, so that a straight cover cannot hide it. The edge runs from the
    /// first quiet-zone sample past the cover on one side to that on the other (the quiet
    /// zone is sampled 0.05 outside the tag); the cell's point nearest the corner must lie
    /// a tenth past it.
    fn spares(&self, cs: f32, ct: f32) -> bool {
        let inward = |v: f32, c: f32| if c < 0.5 { v } else { 1.0 - v };
        // In the corner's inward axes, moved out to the quiet zone's samples.
        let x = inward(cs, self.corner[0]) - 0.1 + 0.05;
        let y = inward(ct, self.corner[1]) - 0.1 + 0.05;
        let (xa, yb) = (self.reach[0] + 0.1, self.reach[1] + 0.1);
        x / xa + y / yb > 1.1
    }
}

/// The corner cut of a tag's quiet zone, if its dark samples (below [`INK`]) make one: all
/// within [`CUT_MAX_REACH`] of one corner and on both of its sides. `quiet_zone[k]` holds the
/// shades of side `k`'s quiet zone at [`ALONG`].
fn corner_cut(quiet_zone: &[[f32; ALONG.len()]; 4]) -> Option<CornerCut> {
    let mut corner: Option<[f32; 2]> = None;
    let mut reach = [0.0f32; 2];
    let mut sides = [false; 2];
    for (k, side) in quiet_zone.iter().enumerate() {
        for (&quiet, u) in side.iter().zip(ALONG) {
            if quiet >= INK {
                continue;
            }
            let (qs, qt) = sampler::rot(k, u, -0.05);
            // The corner of the square nearest this sample.
            let c = [
                if qs < 0.5 { 0.0 } else { 1.0 },
                if qt < 0.5 { 0.0 } else { 1.0 },
            ];
            if corner.is_some_and(|o| o != c) {
                return None;
            }
            corner = Some(c);
            let (x, y) = (libm::fabsf(qs - c[0]), libm::fabsf(qt - c[1]));
            // On the side along x the sample sits 0.05 outside in y, and the other way round.
            let (along, axis) = if y < x { (x, 0) } else { (y, 1) };
            if along > CUT_MAX_REACH {
                return None;
            }
            reach[axis] = reach[axis].max(along + 0.05);
            sides[axis] = true;
        }
    }
    let corner = corner?;
    (sides[0] && sides[1]).then_some(CornerCut { corner, reach })
}

/// Farthest a dark quiet-zone sample may lie from the corner for a [`CornerCut`], as a share
/// of the side: past that the cover may reach the middle cells. A pen crossing a side at a
/// shallow angle darkens the quiet zone farther along it than the band (0.4 of the side on
/// tuning pens), and every cell is still judged against the cut's line
/// ([`CornerCut::spares`]); a fingertip's round end cannot reach so far along one side and
/// cross the other (the chord would be longer than the finger is wide).
const CUT_MAX_REACH: f32 = 0.45;

/// The cells seen of `cells` read with the slot on quad side `k`: (ink, seen), bit b = 3r + c
/// of the slot's frame set in `ink` for an ink cell and in `seen` for any cell seen.
fn seen_cells(cells: &[Cell; 9], k: usize) -> (u16, u16) {
    let (mut ink, mut seen) = (0u16, 0u16);
    for b in 0..9 {
        match cell_at(cells, k, b) {
            Cell::Ink => {
                ink |= 1 << b;
                seen |= 1 << b;
            }
            Cell::Paper => seen |= 1 << b,
            Cell::Unseen => {}
        }
    }
    (ink, seen)
}

/// The word read with the slot on quad side `k`, `None` with a cell unseen.
fn word_of(cells: &[Cell; 9], k: usize) -> Option<u16> {
    let (ink, seen) = seen_cells(cells, k);
    (seen == 0x1ff).then_some(ink)
}

/// Cell `b` (bit b = 3r + c of the slot's frame, slot on quad side `k`) of `cells` (the quad's
/// own frame, row-major).
fn cell_at(cells: &[Cell; 9], k: usize, b: usize) -> Cell {
    let (s, t) = sampler::rot(k, 0.3 + 0.2 * (b % 3) as f32, 0.3 + 0.2 * (b / 3) as f32);
    let c = libm::roundf((s - 0.3) / 0.2) as usize;
    let r = libm::roundf((t - 0.3) / 0.2) as usize;
    cells[(3 * r + c).min(8)]
}

/// Whether the cells seen of `cells` (the quad's frame, the slot on side `k`) agree with
/// tag `id`'s code read that way and with no other code of the dictionary, nor any other
/// quarter turn of a code (this one's included).
fn cells_tell_apart(cells: &[Cell; 9], k: usize, id: u16) -> bool {
    let (ink, mask) = seen_cells(cells, k);
    let mut agree = 0;
    for &code in trax_model::dictionary::CODES.iter() {
        let mut turned = code;
        for _ in 0..4 {
            if (turned ^ ink) & mask == 0 {
                agree += 1;
            }
            turned = trax_model::dictionary::rot90(turned);
        }
    }
    // Exactly one: `id`'s own code in this orientation (checked by the caller).
    agree == 1 && code::code_of(id).is_some_and(|c| (c ^ ink) & mask == 0)
}

/// Whether a side of `sides` kept most of its edge profiles (half or more within a tenth of
/// the side) where a cover lies on its quiet zone or band (`cover_at`, at [`ALONG`]): a
/// border seen through a cover is the cover's outline (a pen laid along the side, a light
/// card over the band).
fn side_kept_under_cover(sides: &[Side; 4], cover_at: &[[bool; ALONG.len()]; 4]) -> bool {
    sides.iter().zip(cover_at).any(|(side, at)| {
        at.iter()
            .zip(ALONG)
            .any(|(&c, u)| c && side.seen_between(u - 0.1, u + 0.1) >= 0.5)
    })
}

/// Fewest cells a tag not yet tracked must read when a cover hides the others: with three
/// hidden, the nine-cell distance of [`trax_model::dictionary::MIN_DISTANCE`] leaves most
/// codes no margin on the rest ([`id_fixed_by`]).
pub const MIN_NEW_CELLS: u32 = 6;

/// The ID whose code, read with the slot where it was seen, agrees with every seen cell
/// (`mask`, ink in `bits`, bit b = 3r + c of the slot's frame), while every other code, in
/// any quarter turn (the dictionary's own distance rule), disagrees with at least
/// [`trax_model::dictionary::MIN_DISTANCE`] - 1 of them: one misread cell can then make no
/// other ID, as one misread cell of a full read is corrected to its own. The orientation is
/// the slot's, so the code's own turns do not count. `None` otherwise.
fn id_fixed_by(bits: u16, mask: u16) -> Option<u16> {
    let margin = trax_model::dictionary::MIN_DISTANCE - 1;
    let mut found = None;
    for (id, &code) in trax_model::dictionary::CODES.iter().enumerate() {
        if (code ^ bits) & mask == 0 && found.is_none() {
            found = Some(id as u16);
            continue;
        }
        let mut turned = code;
        for _ in 0..4 {
            if ((turned ^ bits) & mask).count_ones() < margin {
                return None;
            }
            turned = trax_model::dictionary::rot90(turned);
        }
    }
    found
}

/// What [`read_first`] made of a border's bitten quads.
#[derive(Debug, Clone, Copy)]
pub enum FirstRead {
    /// A quad read as this tag.
    Tag(PartialView),
    /// The reads ran out before a quad read.
    Spent,
    /// No quad read.
    Nothing,
}

/// The quick look before a read: whether rough quad `rough`'s border band is darker than
/// its quiet zone along at least two sides (a cover may hide the other two). Most rough quads
/// that are no tag end here, at eight samples each, so [`read_first`] does not count them
/// as reads.
pub fn band_darker(frames: &Frames, cfg: &DecodeConfig, rough: &Quad) -> bool {
    let (view, lin) = (&frames.levels, cfg.linear);
    let Some(rmap) = SquareMap::new(rough) else {
        return false;
    };
    let mut dark_sides = 0;
    for k in 0..4 {
        let at = |u: f32, t: f32| {
            let (s, t) = sampler::rot(k, u, t);
            let p = rmap.map(s, t);
            lin.sample(view, p[0], p[1])
        };
        let quiet = at(0.5, -0.05);
        if at(0.25, 0.1) < 0.7 * quiet && at(0.75, 0.1) < 0.7 * quiet {
            dark_sides += 1;
        }
    }
    dark_sides >= 2
}

/// Reads the rough quads `quads` (a bitten border's candidates) through a cover in turn,
/// as any tag, skipping those `explained` says a tag already found accounts for; each read
/// is counted in `reads`, which stops at `max_reads`. The first that reads is the tag.
pub fn read_first(
    frames: &Frames,
    cfg: &DecodeConfig,
    quads: &[Quad],
    explained: impl Fn(&Quad) -> bool,
    reads: &mut u16,
    max_reads: u16,
) -> FirstRead {
    for q in quads {
        if explained(q) || !band_darker(frames, cfg, q) {
            continue;
        }
        if *reads >= max_reads {
            return FirstRead::Spent;
        }
        *reads += 1;
        if let Ok(v) = read_looked(frames, cfg, q, Expect::Any) {
            return FirstRead::Tag(v);
        }
    }
    FirstRead::Nothing
}

/// Reads a tag through a cover from rough clockwise quad `rough` (for [`Expect::Known`], its
/// corners TL, TR, BR, BL of the expected tag); `None` unless what is seen fixes the tag.
pub fn read(
    frames: &Frames,
    cfg: &DecodeConfig,
    rough: &Quad,
    expect: Expect,
) -> Option<PartialView> {
    read_why(frames, cfg, rough, expect).ok()
}

/// As [`read`], saying why a view was refused (for the debugging tools).
pub fn read_why(
    frames: &Frames,
    cfg: &DecodeConfig,
    rough: &Quad,
    expect: Expect,
) -> Result<PartialView, &'static str> {
    if !band_darker(frames, cfg, rough) {
        return Err("no dark band");
    }
    read_looked(frames, cfg, rough, expect)
}

/// [`read_why`] for a rough quad that passed the quick look ([`band_darker`]).
fn read_looked(
    frames: &Frames,
    cfg: &DecodeConfig,
    rough: &Quad,
    expect: Expect,
) -> Result<PartialView, &'static str> {
    let view = &frames.levels;
    let lin = cfg.linear;
    // Grey levels ([`profile`]).
    let min_step = 0.5 * cfg.params.min_tag_contrast as f32;
    let scale = quad::mean_side(rough);
    let min_share = match expect {
        Expect::Any => 0.3,
        Expect::Known { .. } => 0.2,
    };
    let keep_shape = matches!(expect, Expect::Known { shaped: true, .. });
    // First from the rough quad with a wide reach, then from the first fit with the usual.
    let wide = (scale * 0.1).clamp(2.0, 5.0);
    let (_, q1) = fit_quad(view, lin, rough, wide, min_step, min_share, keep_shape)
        .ok_or("sides (first fit)")?;
    for i in 0..4 {
        if libm::hypotf(q1[i][0] - rough[i][0], q1[i][1] - rough[i][1]) > 0.25 * scale + 2.0 {
            return Err("corners moved too far");
        }
    }
    let reach = (scale * 0.07).clamp(1.5, 4.0);
    let (sides, q) = fit_quad(view, lin, &q1, reach, min_step, min_share, keep_shape)
        .ok_or("sides (second fit)")?;
    let map = SquareMap::new(&q).ok_or("map")?;
    let lv = Levels::new(&sides, 0.1 * scale);
    // The nine cells in the quad's own frame, row-major, with their lightest and darkest
    // samples.
    let mut cells = [Cell::Unseen; 9];
    let mut lo = [0.0f32; 9];
    let mut hi = [0.0f32; 9];
    for (j, cell) in cells.iter_mut().enumerate() {
        let (cs, ct) = (0.3 + 0.2 * (j % 3) as f32, 0.3 + 0.2 * (j / 3) as f32);
        let (mut l, mut h) = (f32::MAX, f32::MIN);
        for ds in [-0.05f32, 0.0, 0.05] {
            for dt in [-0.05f32, 0.0, 0.05] {
                let v = shade(view, lin, &map, &lv, cs + ds, ct + dt);
                l = l.min(v);
                h = h.max(v);
            }
        }
        (lo[j], hi[j]) = (l, h);
        *cell = if h < INK {
            Cell::Ink
        } else if l > PAPER {
            Cell::Paper
        } else {
            Cell::Unseen
        };
    }
    // Covers along the border, and the shade they would give a cell they hid: the darkest
    // dark cover on the quiet zone, the lightest light cover on the band, beside each cell.
    let mut quiet_zone = [[0.0f32; ALONG.len()]; 4];
    for (k, side) in quiet_zone.iter_mut().enumerate() {
        for (q, u) in side.iter_mut().zip(ALONG) {
            let (qs, qt) = sampler::rot(k, u, -0.05);
            *q = shade(view, lin, &map, &lv, qs, qt);
        }
    }
    let cut = corner_cut(&quiet_zone);
    let mut dark = [f32::MAX; 9];
    let mut light = [f32::MIN; 9];
    // Where along each side a cover lies on the quiet zone or the band.
    let mut cover_at = [[false; ALONG.len()]; 4];
    let mut dark_at = [[false; ALONG.len()]; 4];
    for (k, side) in quiet_zone.iter().enumerate() {
        for (i, (&quiet, u)) in side.iter().zip(ALONG).enumerate() {
            let (bs, bt) = sampler::rot(k, u, 0.1);
            // The slot reads paper on its side: not a cover.
            let in_slot_stretch = (0.28..=0.72).contains(&u);
            let band = shade(view, lin, &map, &lv, bs, bt);
            let is_light = band > PAPER && !in_slot_stretch;
            let is_dark = quiet < INK;
            if !(is_light || is_dark) {
                continue;
            }
            cover_at[k][i] = true;
            dark_at[k][i] = is_dark;
            for j in 0..9 {
                let (cs, ct) = (0.3 + 0.2 * (j % 3) as f32, 0.3 + 0.2 * (j / 3) as f32);
                if libm::fabsf(cs - bs).max(libm::fabsf(ct - bt)) <= 0.3 {
                    if is_light {
                        light[j] = light[j].max(band);
                    }
                    if is_dark && !cut.is_some_and(|c| c.spares(cs, ct)) {
                        dark[j] = dark[j].min(quiet);
                    }
                }
            }
        }
    }
    // A cover as dark as an ink cell (or as light as a paper cell) beside it could be hiding
    // it, and any cell of that shade joined to it: those are not read.
    const SAME_SHADE: f32 = 0.1;
    let mut changed = true;
    while changed {
        changed = false;
        for j in 0..9 {
            let hidden = match cells[j] {
                Cell::Ink => hi[j] >= dark[j] - SAME_SHADE,
                Cell::Paper => lo[j] <= light[j] + SAME_SHADE,
                Cell::Unseen => false,
            };
            if !hidden {
                continue;
            }
            let (r, c) = (j / 3, j % 3);
            for (dr, dc) in [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)] {
                let (rr, cc) = (r as i32 + dr, c as i32 + dc);
                if !(0..3).contains(&rr) || !(0..3).contains(&cc) {
                    continue;
                }
                let o = (rr * 3 + cc) as usize;
                if cells[o] == cells[j] {
                    dark[o] = dark[o].min(dark[j]);
                    light[o] = light[o].max(light[j]);
                }
            }
            cells[j] = Cell::Unseen;
            changed = true;
        }
    }
    // The slot.
    let scores: [Option<f32>; 4] =
        core::array::from_fn(|k| slot_score(view, lin, &map, &sides, &lv, k, &dark_at[k]));
    let k = match expect {
        Expect::Any => {
            let mut found = None;
            for (k, s) in scores.iter().enumerate() {
                match *s {
                    Some(v) if v >= SLOT_YES => {
                        if found.is_some() {
                            return Err("two slots");
                        }
                        found = Some(k);
                    }
                    Some(v) if v > SLOT_NO => return Err("slot unclear"),
                    _ => {}
                }
            }
            let k = found.ok_or("no slot seen")?;
            // A side whose slot stretch is hidden could hold the slot, unless the cells read
            // that way are no tag's code.
            for (j, s) in scores.iter().enumerate() {
                if s.is_none()
                    && j != k
                    && word_of(&cells, j).is_some_and(|w| code::lookup(w, 0).is_some())
                {
                    return Err("slot side hidden and the code reads both ways");
                }
            }
            k
        }
        Expect::Known { .. } => {
            for (k, s) in scores.iter().enumerate() {
                match (k, *s) {
                    (0, Some(v)) if v < SLOT_YES => return Err("no slot where expected"),
                    (1..=3, Some(v)) if v > SLOT_NO => return Err("a slot where none is expected"),
                    _ => {}
                }
            }
            0
        }
    };
    // The cells in the slot's frame: bit b = 3r + c.
    let at = |b: usize| cell_at(&cells, k, b);
    let (id, code, seen) = match expect {
        Expect::Any => {
            let (bits, mask) = seen_cells(&cells, k);
            let seen = mask.count_ones();
            let id = if seen == 9 {
                code::lookup(bits, 0).ok_or("no exact code")?.id
            } else if seen < MIN_NEW_CELLS {
                return Err("a cell unseen");
            } else if side_kept_under_cover(&sides, &cover_at) {
                // The side's line may be the cover's edge, and the cells beside it are hidden:
                // nothing but the cover would then say where the tag is.
                return Err("a side measured under a cover");
            } else {
                id_fixed_by(bits, mask).ok_or("the cells seen do not fix the code")?
            };
            (id, code::code_of(id).ok_or("code")?, seen as u8)
        }
        Expect::Known { id, .. } => {
            let code = code::code_of(id).ok_or("unknown id")?;
            let (mut seen, mut ink, mut paper) = (0u32, 0u32, 0u32);
            for b in 0..9 {
                let want = code >> b & 1 == 1;
                match at(b) {
                    Cell::Ink if want => ink += 1,
                    Cell::Paper if !want => paper += 1,
                    Cell::Unseen => continue,
                    _ => return Err("a cell disagrees"),
                }
                seen += 1;
            }
            if seen < MIN_KNOWN_CELLS {
                return Err("too few cells");
            }
            if ink == 0 {
                return Err("no ink cell seen");
            }
            if paper == 0 {
                return Err("no paper cell seen");
            }
            if !keep_shape && !cells_tell_apart(&cells, k, id) {
                return Err("the cells seen fit another code");
            }
            (id, code, seen as u8)
        }
    };
    if !inner_edges_agree(view, lin, &map, &lv, code, k, scale, &quiet_zone, &sides) {
        return Err("inner edges off the sides");
    }
    // What was seen of the outline and its corners.
    let mut hidden = 0u8;
    let (mut kept, mut all) = (0usize, 0usize);
    for (i, s) in sides.iter().enumerate() {
        kept += s.inliers;
        all += s.n.max(1);
        let prev = &sides[(i + 3) % 4];
        if s.along
            || prev.along
            || s.seen_between(0.0, 0.2) < 0.5
            || prev.seen_between(0.8, 1.0) < 0.5
        {
            hidden |= 1 << i;
        }
    }
    let outline = (100 * kept / all.max(1)).min(100) as u8;
    // Corner i of the quad is corner (i - k) of the tag.
    let mut hidden_tag = 0u8;
    for i in 0..4 {
        if hidden >> ((i + k) % 4) & 1 == 1 {
            hidden_tag |= 1 << i;
        }
    }
    let (mut ink, mut paper) = (0.0f32, 0.0f32);
    let mut n = 0.0f32;
    for s in &sides {
        for p in s.inliers() {
            ink += p.ink;
            paper += p.paper;
            n += 1.0;
        }
    }
    let contrast = (paper - ink) / n.max(1.0) / lin.contrast_scale.max(1e-6);
    if matches!(expect, Expect::Any) && seen < 9 {
        // Cells hidden while the whole border reads: the border may be a cover's edge (a
        // card laid over a side, its edge straight as the band's).
        if hidden == 0 && outline == 100 {
            return Err("cells hidden, the outline whole");
        }
        // A faint tag is read only with every cell clear (the decoder's faint rule).
        if contrast < f32::from(cfg.params.min_tag_contrast) {
            return Err("too faint to read with cells hidden");
        }
    }
    let corners = [q[k % 4], q[(k + 1) % 4], q[(k + 2) % 4], q[(k + 3) % 4]];
    Ok(PartialView {
        detection: Detection {
            id,
            corners,
            bit_errors: 0,
            contrast,
            area: quad::signed_area(&q),
            hidden_corners: hidden_tag,
            outline_seen: outline,
        },
        hidden_corners: hidden_tag,
        outline_seen: outline,
        cells_seen: seen,
    })
}

/// Largest offset (px, or share of the side) of the band's inner edge from where the fitted
/// sides put it.
const INNER_EDGE_PX: f32 = 1.0;
/// See [`INNER_EDGE_PX`].
const INNER_EDGE_SHARE: f32 = 0.03;

/// How far along the outline (share of a side) a dark cover over the quiet zone may reach
/// across the band: a finger coming in at 45 degrees covers the inner edge a band's width
/// along from where it crosses the outer one.
const COVER_REACH: f32 = 0.2;

/// Whether a dark cover lies on the quiet zone (`quiet_zone[side][i]` the shade at
/// [`ALONG`]`[i]`, 0.05 outside) within [`COVER_REACH`] along the outline of point `u` of
/// quad side `side`, on that side or round a corner: it may reach over the band there.
fn dark_cover_near(quiet_zone: &[[f32; ALONG.len()]; 4], side: usize, u: f32) -> bool {
    ALONG.iter().enumerate().any(|(i, &a)| {
        let here = libm::fabsf(a - u) <= COVER_REACH && quiet_zone[side % 4][i] < INK;
        let before = (1.0 - a) + u <= COVER_REACH && quiet_zone[(side + 3) % 4][i] < INK;
        let after = a + (1.0 - u) <= COVER_REACH && quiet_zone[(side + 1) % 4][i] < INK;
        here || before || after
    })
}

/// Whether the band's inner edge, beside every seen paper cell next to the border, lies where
/// the fitted sides put it (0.2 of the side in): a side fitted on a cover's outline does not.
/// Where a dark cover lies on the quiet zone nearby ([`dark_cover_near`]; `quiet_zone` as
/// there) and the fitted side (of `sides`) kept no profile of the border there, the cover may
/// lie over the inner edge too, as dark as the band, so the edge is not looked at there; a
/// side that did keep profiles under a dark quiet zone may be fitted on the cover's own
/// outline, and is checked.
#[allow(clippy::too_many_arguments)]
fn inner_edges_agree(
    view: &GrayView,
    lin: &Linear,
    map: &SquareMap,
    lv: &Levels,
    code: u16,
    k: usize,
    scale: f32,
    quiet_zone: &[[f32; ALONG.len()]; 4],
    sides: &[Side; 4],
) -> bool {
    let tol = INNER_EDGE_PX.max(INNER_EDGE_SHARE * scale);
    let px_per_unit = scale;
    for j in 0..4 {
        let (mut sum, mut n) = (0.0f32, 0u32);
        for m in 0..3 {
            let u = 0.3 + 0.2 * m as f32;
            // The cell beside the band there, in the slot's frame.
            let (cs, ct) = sampler::rot(j, u, 0.3);
            let c = libm::roundf((cs - 0.3) / 0.2) as u16;
            let r = libm::roundf((ct - 0.3) / 0.2) as u16;
            if code >> (3 * r + c) & 1 == 1 {
                continue;
            }
            for du in [-0.04f32, 0.0, 0.04] {
                let (qs, uu) = ((k + j) % 4, u + du);
                if dark_cover_near(quiet_zone, qs, uu)
                    && sides[qs].seen_between(uu - COVER_REACH, uu + COVER_REACH) < 0.5
                {
                    continue;
                }
                // Across the inner edge, band (0.12) to cell (0.28), in the quad's frame.
                let mut v = [0.0f32; STEPS];
                let mut pts = [[0.0f32; 2]; STEPS];
                for (i, (vv, pp)) in v.iter_mut().zip(pts.iter_mut()).enumerate() {
                    let d = 0.12 + 0.16 * i as f32 / (STEPS - 1) as f32;
                    let (s, t) = sampler::rot(k + j, u + du, d);
                    let p = map.map(s, t);
                    *pp = p;
                    *vv = lin.sample(view, p[0], p[1]);
                }
                let mid_p = pts[STEPS / 2];
                let (ink, paper) = lv.at(mid_p);
                if v[0] > ink + 0.35 * (paper - ink) || v[STEPS - 1] < ink + 0.65 * (paper - ink) {
                    // Not a clean band-to-paper step here: covered, or not seen.
                    continue;
                }
                // The step's own middle: under motion blur the band and a paper cell beside it
                // no longer reach the tag's ink and paper levels, and a middle taken from those
                // shifts the crossing by a pixel or two toward the less saturated side.
                let mid = 0.5 * (v[0] + v[STEPS - 1]);
                let mut cross = None;
                for i in 0..STEPS - 1 {
                    let (a, b) = (v[i], v[i + 1]);
                    if (a - mid) * (b - mid) <= 0.0 && a != b {
                        let d = 0.12 + 0.16 * (i as f32 + (mid - a) / (b - a)) / (STEPS - 1) as f32;
                        if cross.is_none_or(|x: f32| libm::fabsf(d - 0.2) < libm::fabsf(x - 0.2)) {
                            cross = Some(d);
                        }
                    }
                }
                if let Some(d) = cross {
                    sum += (d - 0.2) * px_per_unit;
                    n += 1;
                }
            }
        }
        if n >= 2 && libm::fabsf(sum / n as f32) > tol {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::{id_fixed_by, CornerCut, MIN_NEW_CELLS};
    use trax_model::dictionary::{rot90, CODES};

    #[test]
    fn one_misread_cell_among_the_cells_seen_never_makes_another_id() {
        // Every code, every set of hidden cells that leaves MIN_NEW_CELLS or more seen, and
        // every reading of the seen cells with one of them misread.
        let mut fixed = [0usize; 10];
        let mut masks = [0usize; 10];
        for (id, &code) in CODES.iter().enumerate() {
            for mask in 0u16..512 {
                let seen = mask.count_ones();
                if seen < MIN_NEW_CELLS || seen == 9 {
                    continue;
                }
                masks[seen as usize] += 1;
                let bits = code & mask;
                if let Some(got) = id_fixed_by(bits, mask) {
                    assert_eq!(got as usize, id, "code {code:#05b} mask {mask:#011b}");
                    fixed[seen as usize] += 1;
                }
                for b in (0..9).filter(|b| mask >> b & 1 == 1) {
                    let misread = bits ^ (1 << b);
                    assert_eq!(
                        id_fixed_by(misread, mask),
                        None,
                        "ID {id} with cell {b} misread (mask {mask:#011b}) read as an ID"
                    );
                }
                // Read with the slot on another side (a slot misjudged), no other ID.
                let mut turned = code;
                for _ in 1..4 {
                    turned = rot90(turned);
                    if let Some(got) = id_fixed_by(turned & mask, mask) {
                        assert_eq!(got as usize, id, "ID {id} read turned as {got}");
                    }
                }
            }
        }
        // One hidden cell always leaves the margin (the codes are three cells apart).
        assert_eq!(fixed[8], masks[8], "one hidden cell");
        assert!(
            fixed[7] > 0 && fixed[7] < masks[7],
            "two hidden: {fixed:?} of {masks:?}"
        );
    }

    #[test]
    fn a_straight_cut_across_a_corner_spares_the_cells_beyond_its_inner_edge() {
        // A pen over the upper-left corner, dark on the quiet zone 0.15 along both sides.
        let pen = CornerCut {
            corner: [0.0, 0.0],
            reach: [0.2, 0.2],
        };
        assert!(pen.spares(0.3, 0.3), "the corner cell lies past the pen");
        assert!(pen.spares(0.5, 0.3) && pen.spares(0.5, 0.5));
        // The same at the opposite corner, mirrored.
        let far = CornerCut {
            corner: [1.0, 1.0],
            reach: [0.2, 0.2],
        };
        assert!(far.spares(0.7, 0.7));
        // A wide cover, dark a third of the way along both sides: it may reach the corner
        // cell, not the middle one.
        let wide = CornerCut {
            corner: [0.0, 0.0],
            reach: [0.4, 0.4],
        };
        assert!(
            !wide.spares(0.3, 0.3),
            "a cover that far in may hide the corner cell"
        );
        assert!(wide.spares(0.7, 0.7));
        // A pen at a slant, far along one side and a little less along the other: its
        // inner edge passes the corner cell's nearest point.
        let slant = CornerCut {
            corner: [0.0, 0.0],
            reach: [0.45, 0.35],
        };
        assert!(!slant.spares(0.3, 0.3));
        assert!(slant.spares(0.5, 0.5));
    }
}
