//! Sub-pixel corners: a rough quad and the grey view in, refined corners out.
//!
//! Along each side, short profiles across the edge are sampled (bilinear); on each the
//! position where the intensity crosses midway between the ink and paper levels is the edge
//! point, weighted by its contrast. A weighted total-least-squares line through each side's
//! points, intersected with its neighbours, gives the corners. The crossing of the mid level
//! is where an anti-aliased or blurred step edge truly lies when the tone curve is the one
//! assumed; under another one every edge moves toward the paper or the ink alike, and the
//! border band's inner edge, which moves the other way, measures by how much
//! ([`band_bias`]; [`shrink`] moves the sides back).

use crate::camera::CameraModel;
use crate::quad::Quad;
use crate::view::GrayView;

/// Most edge samples taken along one side.
pub const MAX_EDGE_SAMPLES: usize = 64;

/// Grey level to linear light, as a 256-entry table built once from the camera's gamma.
#[derive(Debug, Clone)]
pub struct Linear {
    lut: [f32; 256],
    /// Linear-light units per grey level at mid grey (scales grey-level thresholds).
    pub contrast_scale: f32,
}

impl Linear {
    /// The table for tone-curve exponent `gamma` (1.0 = identity); levels map to 0..=255.
    pub fn new(gamma: f32) -> Self {
        let g = if gamma.is_finite() && gamma > 0.1 {
            gamma
        } else {
            1.0
        };
        let mut lut = [0.0f32; 256];
        for (i, v) in lut.iter_mut().enumerate() {
            *v = 255.0 * libm::powf(i as f32 / 255.0, g);
        }
        Linear {
            lut,
            contrast_scale: (lut[160] - lut[96]) / 64.0,
        }
    }

    /// Linear value of grey level 255.
    pub fn max(&self) -> f32 {
        self.lut[255]
    }

    /// The grey level (fractional, 0..=255) whose linear value is `v`: the inverse of the
    /// table, interpolated between its entries (a binary search, no `powf`).
    pub fn grey(&self, v: f32) -> f32 {
        if v <= self.lut[0] {
            return 0.0;
        }
        if v >= self.lut[255] {
            return 255.0;
        }
        // lut[lo] < v <= lut[hi]
        let (mut lo, mut hi) = (0usize, 255usize);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.lut[mid] < v {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let (a, b) = (self.lut[lo], self.lut[hi]);
        lo as f32 + (v - a) / (b - a).max(1e-12)
    }

    /// Bilinear sample at (x, y) in linear light (the four pixels are linearised first).
    #[inline]
    pub fn sample(&self, view: &GrayView, x: f32, y: f32) -> f32 {
        // Sides are at most MAX_SIDE: the conversions go through u32, with the same values.
        let xf = x.clamp(0.0, (view.width() - 1) as u32 as f32);
        let yf = y.clamp(0.0, (view.height() - 1) as u32 as f32);
        let (x0, y0) = (xf as u32, yf as u32);
        let (ax, ay) = (xf - x0 as f32, yf - y0 as f32);
        let [a, b, c, d] =
            crate::sampler::block(view, x0 as usize, y0 as usize).map(|v| self.lut[v as usize]);
        let top = a + (b - a) * ax;
        let bot = c + (d - c) * ax;
        top + (bot - top) * ay
    }
}

/// A line as a point and a unit direction.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Line {
    /// A point on the line.
    pub(crate) p: [f32; 2],
    /// Its unit direction.
    pub(crate) d: [f32; 2],
}

/// Where two lines meet; `None` when they are (nearly) parallel.
pub(crate) fn intersect(a: &Line, b: &Line) -> Option<[f32; 2]> {
    let det = a.d[0] * b.d[1] - a.d[1] * b.d[0];
    if det.abs() < 1e-4 {
        return None;
    }
    let (wx, wy) = (b.p[0] - a.p[0], b.p[1] - a.p[1]);
    let t = (wx * b.d[1] - wy * b.d[0]) / det;
    Some([a.p[0] + t * a.d[0], a.p[1] + t * a.d[1]])
}

/// Refines the corners of a clockwise quad; `None` when an edge cannot be measured (too little
/// contrast, a side covered) or the refined corners move implausibly far.
pub fn refine(
    view: &GrayView,
    q: &Quad,
    min_contrast: f32,
    lin: &Linear,
    lens: Option<&CameraModel>,
) -> Option<Quad> {
    let mut lines = [Line {
        p: [0.0; 2],
        d: [1.0, 0.0],
    }; 4];
    let (sides, scale, reach) = measure(q);
    let fr = Frame::new(view);
    for i in 0..4 {
        let (a, b) = (q[i], q[(i + 1) % 4]);
        let len = sides[i];
        if len < 4.0 {
            return None;
        }
        let d = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
        // Outward normal for a clockwise (on screen) quad.
        let nrm = [d[1], -d[0]];
        // A first, coarse line: the second pass (`refine_levels`) takes the dense samples.
        // At least 8 profiles, so that a short side keeps its quarter (below) when a few
        // are lost to noise or a hot spot (a floor of 4 loses tags on the tuning frames).
        let count = ((len / 5.0) as usize).clamp(8, MAX_EDGE_SAMPLES);
        let mut pts = [[0.0f32; 3]; MAX_EDGE_SAMPLES];
        // The binary edge need not sit where the grey edge does (the threshold is not at
        // mid level, blur, shadows): a few profiles first measure how far off it is, then
        // the full set is taken centred on the grey edge, so both levels of every profile
        // come from the plateaus.
        let mut shift = 0.0f32;
        let probes = count.min(4);
        let (mut sum, mut wsum) = (0.0f32, 0.0f32);
        for k in 0..probes {
            let t = 0.15 + 0.7 * (k as f32 + 0.5) / probes as f32;
            let base = [a[0] + d[0] * len * t, a[1] + d[1] * len * t];
            if let Some((s, w)) = edge_offset(&fr, base, nrm, reach, min_contrast, lin) {
                sum += s * w;
                wsum += w;
            }
        }
        if wsum > 0.0 {
            shift = sum / wsum;
        }
        let mut m = 0;
        for k in 0..count {
            // Stay clear of the corners, where the two edges blur into each other.
            let t = 0.15 + 0.7 * (k as f32 + 0.5) / count as f32;
            let base = [
                a[0] + d[0] * len * t + nrm[0] * shift,
                a[1] + d[1] * len * t + nrm[1] * shift,
            ];
            if let Some((s, w)) = edge_offset(&fr, base, nrm, reach, min_contrast, lin) {
                let p = [base[0] + nrm[0] * s, base[1] + nrm[1] * s];
                // Through a distorting lens the side is straight only in ideal pixels.
                let p = lens.map_or(p, |l| ideal(l, p));
                pts[m] = [p[0], p[1], w];
                m += 1;
            }
        }
        // A quarter of the side is enough for a line: under a lamp's hot spot part of an
        // edge can saturate. A covered edge is caught later by the border levels.
        if m < count.div_ceil(4).max(3) {
            return None;
        }
        lines[i] = fit_line(&pts[..m])?;
    }
    corners_of(&lines, q, lens, 2.5 + 0.05 * scale)
}

/// Second pass on a refined quad `q` (corners on the grey edges): each side's edge points are
/// located again, densely, where the profile crosses midway between that side's ink and paper
/// levels `levels[i] = (ink, paper)` in linear light, measured inside the tag (the border band
/// and the paper cells) rather than at the profile's ends; without levels, midway between
/// each profile's own ends. On a small or blurred tag the quiet
/// zone is only a pixel or two wide, so a profile's outer end already sees the table, which
/// pulls the midpoint and the edge inward (0.1-0.3 px at 1 px blur); plateaus measured where
/// they are wide do not. Two and a half times the samples of the first pass average the noise down.
pub fn refine_levels(
    view: &GrayView,
    q: &Quad,
    levels: Option<&[(f32, f32); 4]>,
    lin: &Linear,
    lens: Option<&CameraModel>,
) -> Option<Quad> {
    refine_levels_within(view, q, levels, lin, lens, 1.0, SAMPLES_PER_PX)
}

/// Edge profiles per pixel of side in [`refine_levels`] (at most [`MAX_EDGE_SAMPLES`]).
pub const SAMPLES_PER_PX: f32 = 0.5;

/// [`refine_levels`], letting a corner move up to `max_move` px plus 2 % of the side (1 px in
/// [`refine_levels`]): a first pass biased by a blurred, narrow quiet zone may be further off;
/// and taking `per_px` profiles per pixel of side ([`SAMPLES_PER_PX`] there): a noisy frame
/// takes more, to average its noise down.
pub fn refine_levels_within(
    view: &GrayView,
    q: &Quad,
    levels: Option<&[(f32, f32); 4]>,
    lin: &Linear,
    lens: Option<&CameraModel>,
    max_move: f32,
    per_px: f32,
) -> Option<Quad> {
    let mut lines = [Line {
        p: [0.0; 2],
        d: [1.0, 0.0],
    }; 4];
    let (sides, scale, reach) = measure(q);
    let fr = Frame::new(view);
    for i in 0..4 {
        let (a, b) = (q[i], q[(i + 1) % 4]);
        let len = sides[i];
        if len < 4.0 {
            return None;
        }
        let mid = mid_level(levels, i)?;
        let d = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
        let nrm = [d[1], -d[0]];
        let count = ((len * per_px) as usize).clamp(4, MAX_EDGE_SAMPLES);
        let mut pts = [[0.0f32; 3]; MAX_EDGE_SAMPLES];
        let mut m = 0;
        for k in 0..count {
            let t = 0.15 + 0.7 * (k as f32 + 0.5) / count as f32;
            let base = [a[0] + d[0] * len * t, a[1] + d[1] * len * t];
            if let Some((s, w)) = edge_crossing(&fr, base, nrm, reach, lin, mid) {
                // Only the crossing near the first pass's edge is this edge.
                if libm::fabsf(s) > 0.75 * reach {
                    continue;
                }
                let p = [base[0] + nrm[0] * s, base[1] + nrm[1] * s];
                let p = lens.map_or(p, |l| ideal(l, p));
                pts[m] = [p[0], p[1], w];
                m += 1;
            }
        }
        if m < count.div_ceil(4).max(3) {
            return None;
        }
        lines[i] = fit_line(&pts[..m])?;
    }
    // The first pass already found the corners: a second that moves one far is wrong.
    corners_of(&lines, q, lens, max_move + 0.02 * scale)
}

/// The level side `i`'s edge is located at: midway between its `(ink, paper)` levels, or
/// `Some(None)` without levels (each profile's own ends); `None` when the levels are
/// inverted (no edge to locate).
fn mid_level(levels: Option<&[(f32, f32); 4]>, i: usize) -> Option<Option<f32>> {
    match levels {
        Some(l) if l[i].1 > l[i].0 => Some(Some(0.5 * (l[i].0 + l[i].1))),
        Some(_) => None,
        None => Some(None),
    }
}

/// Side lengths of `q`, their mean (at least 1 px), and the search half-width across an edge
/// for that size: within the border band and the quiet zone (1/5 and 1/10 of the side), at
/// least 1.5 px, at most 4 px.
fn measure(q: &Quad) -> ([f32; 4], f32, f32) {
    let sides: [f32; 4] = core::array::from_fn(|i| {
        let (a, b) = (q[i], q[(i + 1) % 4]);
        libm::hypotf(b[0] - a[0], b[1] - a[1])
    });
    let scale = (sides.iter().sum::<f32>() * 0.25).max(1.0);
    (sides, scale, (scale * 0.07).clamp(1.5, 4.0))
}

/// The corners where the fitted sides meet (corner i joins side i-1 and side i), back in
/// frame pixels through `lens`; `None` when two sides are parallel or a corner moved more
/// than `max_move` px from `q`'s.
fn corners_of(
    lines: &[Line; 4],
    q: &Quad,
    lens: Option<&CameraModel>,
    max_move: f32,
) -> Option<Quad> {
    let mut out = *q;
    for i in 0..4 {
        let c = intersect(&lines[(i + 3) % 4], &lines[i])?;
        let c = lens.map_or(c, |l| distorted(l, c));
        if !(c[0].is_finite() && c[1].is_finite())
            || libm::hypotf(c[0] - q[i][0], c[1] - q[i][1]) > max_move
        {
            return None;
        }
        out[i] = c;
    }
    Some(out)
}

/// Ideal (undistorted) pixel coordinates of frame pixel `p`: where a pinhole camera with the
/// same intrinsics would have seen the point.
#[inline]
fn ideal(lens: &CameraModel, p: [f32; 2]) -> [f32; 2] {
    let n = lens.undistort(p);
    [lens.fx * n[0] + lens.cx, lens.fy * n[1] + lens.cy]
}

/// Frame pixel of ideal pixel `p` (the inverse of [`ideal`]).
#[inline]
fn distorted(lens: &CameraModel, p: [f32; 2]) -> [f32; 2] {
    lens.normalised_to_pixel([(p[0] - lens.cx) / lens.fx, (p[1] - lens.cy) / lens.fy])
}

/// Offset along `n` (from `base`) where the profile crosses mid level, and its contrast.
fn edge_offset(
    view: &Frame,
    base: [f32; 2],
    n: [f32; 2],
    reach: f32,
    min_contrast: f32,
    lin: &Linear,
) -> Option<(f32, f32)> {
    edge_crossing(view, base, n, reach, lin, None).filter(|_| min_contrast >= 0.0)
}

/// Offset along `n` (from `base`) where the profile crosses `mid` (linear light), or, without
/// one, midway between the profile's own ends; and the profile's contrast.
fn edge_crossing(
    frame: &Frame,
    base: [f32; 2],
    n: [f32; 2],
    reach: f32,
    lin: &Linear,
    mid: Option<f32>,
) -> Option<(f32, f32)> {
    let mut prof = [0.0f32; STEPS];
    let h = 2.0 * reach / (STEPS - 1) as f32;
    let (x0, y0) = (base[0] - n[0] * reach, base[1] - n[1] * reach);
    let (x1, y1) = (base[0] + n[0] * reach, base[1] + n[1] * reach);
    let (wmax, hmax) = (frame.wmax, frame.hmax);
    let inside = |x: f32, y: f32| x >= 0.0 && y >= 0.0 && x < wmax && y < hmax;
    let view = frame.view;
    if inside(x0, y0) && inside(x1, y1) {
        // The whole profile lies inside the frame (the usual case): walk it without clamps.
        let (data, stride, step) = (frame.data, frame.stride, frame.step);
        let (dx, dy) = (n[0] * h, n[1] * h);
        let walk = Walk {
            data,
            stride,
            step,
            lut: &lin.lut,
            start: [x0, y0],
            delta: [dx, dy],
        };
        let sample = |k: usize| walk.sample(k);
        // The samples lie in order along the profile (both coordinates are monotonic in
        // k): with the last one strictly inside too, every block is inside the frame and
        // no sample can fail, so they may be taken lazily, in any order, with the result
        // they give when all are taken first.
        let last = (x0 + dx * (STEPS - 1) as f32, y0 + dy * (STEPS - 1) as f32);
        if inside(last.0, last.1) {
            for k in [0, 1, STEPS - 2, STEPS - 1] {
                prof[k] = sample(k)?;
            }
            let (contrast, mid) = contrast_and_mid(&prof, lin, mid)?;
            #[allow(clippy::needless_range_loop)] // the middle samples, by their index
            for k in 3..=5 {
                prof[k] = sample(k)?;
            }
            // The two intervals around the middle first: a crossing there nearer the
            // middle than any outer interval can be is the one the full search finds.
            let near = nearest_crossing(&prof, mid, reach, h, 3..5);
            let bound = (-(-reach + h * 3.0)).min(-reach + h * 5.0);
            if let Some(s) = near.filter(|s| libm::fabsf(*s) < bound) {
                return Some((s, contrast));
            }
            prof[2] = sample(2)?;
            prof[6] = sample(6)?;
            return nearest_crossing(&prof, mid, reach, h, 0..STEPS - 1).map(|s| (s, contrast));
        }
        for (k, v) in prof.iter_mut().enumerate() {
            *v = sample(k)?;
        }
    } else {
        for (k, v) in prof.iter_mut().enumerate() {
            let s = -reach + h * k as f32;
            *v = lin.sample(view, base[0] + n[0] * s, base[1] + n[1] * s);
        }
    }
    let (contrast, mid) = contrast_and_mid(&prof, lin, mid)?;
    nearest_crossing(&prof, mid, reach, h, 0..STEPS - 1).map(|s| (s, contrast))
}

/// The frame as the edge profiles read it, unpacked once per quad.
struct Frame<'v, 'a> {
    view: &'v GrayView<'a>,
    data: &'a [u8],
    stride: usize,
    step: usize,
    /// Largest coordinates whose 2 x 2 block lies inside (width - 1, height - 1).
    wmax: f32,
    hmax: f32,
}

impl<'v, 'a> Frame<'v, 'a> {
    fn new(view: &'v GrayView<'a>) -> Self {
        let (data, stride, step) = view.raw();
        Frame {
            view,
            data,
            stride,
            step,
            wmax: (view.width() - 1) as f32,
            hmax: (view.height() - 1) as f32,
        }
    }
}

/// Samples across an edge in [`edge_crossing`].
pub(crate) const STEPS: usize = 9;

/// A profile inside the frame: sample k is at `start + k delta`.
struct Walk<'a> {
    data: &'a [u8],
    stride: usize,
    step: usize,
    lut: &'a [f32; 256],
    start: [f32; 2],
    delta: [f32; 2],
}

impl Walk<'_> {
    /// Sample k in linear light (bilinear); `None` where its 2 x 2 block leaves the buffer.
    #[inline(always)]
    fn sample(&self, k: usize) -> Option<f32> {
        let (data, stride, step, l) = (self.data, self.stride, self.step, self.lut);
        let x = self.start[0] + self.delta[0] * k as f32;
        let y = self.start[1] + self.delta[1] * k as f32;
        let (xi, yi) = (x as u32 as usize, y as u32 as usize);
        let (ax, ay) = (x - xi as f32, y - yi as f32);
        let i = yi * stride + xi * step;
        let (a, b, c, d) = if step == 1 {
            // Grey frames: each pixel pair as a two-byte array; the lower pair fits exactly
            // when the whole 2 x 2 block does.
            let (t, _) = data.get(i..)?.split_first_chunk::<2>()?;
            let (u, _) = data.get(i + stride..)?.split_first_chunk::<2>()?;
            (
                l[t[0] as usize],
                l[t[1] as usize],
                l[u[0] as usize],
                l[u[1] as usize],
            )
        } else {
            let p = data.get(i..=i + stride + step)?;
            (
                l[p[0] as usize],
                l[p[step] as usize],
                l[p[stride] as usize],
                l[p[stride + step] as usize],
            )
        };
        let top = a + (b - a) * ax;
        let bot = c + (d - c) * ax;
        Some(top + (bot - top) * ay)
    }
}

/// The profile's contrast (its outer end over its inner end) and the level to locate the
/// edge at (`mid`, or midway between the ends); `None` when the contrast is too low.
#[inline(always)]
fn contrast_and_mid(prof: &[f32; STEPS], lin: &Linear, mid: Option<f32>) -> Option<(f32, f32)> {
    let inner = (prof[0] + prof[1]) * 0.5;
    let outer = (prof[STEPS - 1] + prof[STEPS - 2]) * 0.5;
    let contrast = outer - inner;
    // In linear light a dim tag's contrast is tiny in absolute terms: judge it relative to
    // the paper level here; the grey-level minimum is checked on the whole tag later.
    if contrast < 0.1 * outer || contrast < 0.3 * lin.contrast_scale {
        return None;
    }
    Some((contrast, mid.unwrap_or((inner + outer) * 0.5)))
}

/// Among the intervals `ks` (interval k spans samples k and k + 1), the crossing of `mid`
/// nearest the middle of the profile (the rough edge), as an offset from the middle; the
/// first of equally near ones.
#[inline(always)]
pub(crate) fn nearest_crossing(
    prof: &[f32; STEPS],
    mid: f32,
    reach: f32,
    h: f32,
    ks: core::ops::Range<usize>,
) -> Option<f32> {
    let mut best: Option<f32> = None;
    for k in ks {
        let (v0, v1) = (prof[k], prof[k + 1]);
        if (v0 - mid) * (v1 - mid) <= 0.0 && v0 != v1 {
            let f = (mid - v0) / (v1 - v0);
            let s = -reach + h * (k as f32 + f);
            if best.is_none_or(|b| libm::fabsf(s) < libm::fabsf(b)) {
                best = Some(s);
            }
        }
    }
    best
}

/// Weighted total least squares: the line through the weighted centroid along the principal axis.
#[inline]
pub(crate) fn fit_line(pts: &[[f32; 3]]) -> Option<Line> {
    let (mut sw, mut sx, mut sy) = (0.0f32, 0.0f32, 0.0f32);
    for p in pts {
        sw += p[2];
        sx += p[2] * p[0];
        sy += p[2] * p[1];
    }
    if sw <= 0.0 {
        return None;
    }
    let (mx, my) = (sx / sw, sy / sw);
    let (mut cxx, mut cxy, mut cyy) = (0.0f32, 0.0f32, 0.0f32);
    for p in pts {
        let (dx, dy) = (p[0] - mx, p[1] - my);
        cxx += p[2] * dx * dx;
        cxy += p[2] * dx * dy;
        cyy += p[2] * dy * dy;
    }
    let theta = 0.5 * libm::atan2f(2.0 * cxy, cxx - cyy);
    Some(Line {
        p: [mx, my],
        d: [libm::cosf(theta), libm::sinf(theta)],
    })
}

/// Depth of the border band's inner edge (the data window's edge, 15 of the tag's 25 mm
/// half-side from the centre), as a share of the side.
pub const INNER_EDGE: f32 = 0.2;

/// A stretch of an edge between ink and paper inside the tag, parallel to quad side `side`
/// (0 = `q[0]`-`q[1]`, clockwise) at `depth` from it, with the ink on the side's side: the
/// border band's inner edge where a paper cell lies beside the band (depth
/// [`INNER_EDGE`]), or the edge between an ink cell and a paper cell (0.4, 0.6). From `u0`
/// to `u1` along the side as a share of it (the unit square of [`crate::sampler::rot`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InnerSpan {
    /// Quad side, 0..4.
    pub side: u8,
    /// Start along the side, 0..1.
    pub u0: f32,
    /// End along the side, 0..1.
    pub u1: f32,
    /// Depth from the side, as a share of the side.
    pub depth: f32,
}

/// Most spans [`band_bias`] takes: twelve stretches of the band's inner edge and twelve
/// between cells.
pub const MAX_SPANS: usize = 24;

/// How far outward (pixels; negative: inward) the fitted sides of `q` lie off the printed
/// edge, from the border band's inner edge along `spans` (those at [`INNER_EDGE`]); and
/// where every span's edge was found against `q`'s prediction ([`InnerEdge`]). Blur
/// through a tone curve unlike the assumed one, or an ink or paper level off the true one,
/// moves an edge located at mid level toward the paper or the ink by the same amount on
/// both edges of the band; the band's outer edge then lies `b` out and its inner edge `b`
/// in, while the quad scaled by `b` predicts the inner edge 0.6 `b` out: the inner edge is
/// found 1.6 `b` further in than predicted. `levels`, `lens` and `per_px` as
/// [`refine_levels_within`] (the same mid level on both edges); `None` when `q` maps no
/// square or a band span's levels are inverted (the bias alone is `None` with fewer than
/// [`MIN_INNER_PROFILES`] profiles).
pub fn band_bias(
    view: &GrayView,
    q: &Quad,
    spans: &[InnerSpan],
    levels: Option<&[(f32, f32); 4]>,
    lin: &Linear,
    lens: Option<&CameraModel>,
    per_px: f32,
) -> Option<InnerEdge> {
    // Through a distorting lens the tag is a projective square only in ideal pixels: the
    // inner edge is predicted there and looked for in the frame.
    let ideal_q = lens.map_or(*q, |l| q.map(|c| ideal(l, c)));
    let map = crate::sampler::SquareMap::new(&ideal_q)?;
    let (sides, _, reach) = measure(q);
    let fr = Frame::new(view);
    let (mut sum, mut wsum, mut n) = (0.0f32, 0.0f32, 0usize);
    let mut out = InnerEdge {
        bias: None,
        spans: [SpanFound::default(); MAX_SPANS],
        len: spans.len().min(MAX_SPANS),
    };
    for (sp, found) in spans.iter().zip(out.spans.iter_mut()) {
        let k = sp.side as usize % 4;
        let band = sp.depth == INNER_EDGE;
        let Some(mid) = mid_level(levels, k) else {
            if band {
                return None;
            }
            continue;
        };
        let at = |u: f32, v: f32| {
            let (s, t) = crate::sampler::rot(k, u, v);
            let p = map.map(s, t);
            lens.map_or(p, |l| distorted(l, p))
        };
        // Across a fifth of the side the perspective is as good as affine: the span's ends
        // are mapped, the profiles' bases lie on the chord between them.
        let (p0, p1) = (at(sp.u0, sp.depth), at(sp.u1, sp.depth));
        let len = libm::hypotf(p1[0] - p0[0], p1[1] - p0[1]);
        if len <= 0.0 {
            continue;
        }
        // The normal toward the tag's centre: the profile runs from the band's ink to the
        // cell's paper, as an outer edge's runs from ink to the quiet zone.
        let mut nrm = [-(p1[1] - p0[1]) / len, (p1[0] - p0[0]) / len];
        let c = at(0.5 * (sp.u0 + sp.u1), sp.depth + 0.1);
        if nrm[0] * (c[0] - p0[0]) + nrm[1] * (c[1] - p0[1]) < 0.0 {
            nrm = [-nrm[0], -nrm[1]];
        }
        let count = (((sp.u1 - sp.u0) * sides[k] * per_px) as usize).max(1);
        for j in 0..count {
            let f = (j as f32 + 0.5) / count as f32;
            let base = [p0[0] + (p1[0] - p0[0]) * f, p0[1] + (p1[1] - p0[1]) * f];
            found.tried += 1;
            if let Some((s, w)) = edge_crossing(&fr, base, nrm, reach, lin, mid) {
                if libm::fabsf(s) > 0.75 * reach {
                    continue;
                }
                found.found += 1;
                found.sum += s;
                if band {
                    sum += s * w;
                    wsum += w;
                    n += 1;
                }
            }
        }
    }
    if n >= MIN_INNER_PROFILES && wsum > 0.0 {
        // One bias for the whole tag: judged side by side (solving each side with its
        // opposite, whose bias scales the prediction too) it does worse on the tuning
        // seeds, 0.213 px of corner RMSE against 0.209.
        out.bias = Some(sum / wsum / 1.6);
    }
    Some(out)
}

/// What [`band_bias`] found of the edges inside the tag.
#[derive(Debug, Clone, Copy)]
pub struct InnerEdge {
    /// How far outward the fitted sides lie off the printed edge, pixels; `None` with fewer
    /// than [`MIN_INNER_PROFILES`] profiles on the band's inner edge.
    pub bias: Option<f32>,
    /// The profiles span by span, in the order of the spans given; the first `len`.
    pub spans: [SpanFound; MAX_SPANS],
    /// Spans measured.
    pub len: usize,
}

/// The edge profiles across one [`InnerSpan`].
#[derive(Debug, Clone, Copy, Default)]
pub struct SpanFound {
    /// Profiles taken.
    pub tried: u16,
    /// Profiles that crossed the mid level within reach.
    pub found: u16,
    /// Sum of their offsets (pixels, from the ink toward the paper).
    pub sum: f32,
}

/// Fewest inner-edge profiles [`band_bias`] judges a tag's edge bias from.
pub const MIN_INNER_PROFILES: usize = 6;

/// `q` with every side moved `by` pixels inward (outward when negative), the corners where
/// the moved sides meet; `None` when two sides are parallel.
pub fn shrink(q: &Quad, by: f32) -> Option<Quad> {
    let mut lines = [Line {
        p: [0.0; 2],
        d: [1.0, 0.0],
    }; 4];
    for (i, l) in lines.iter_mut().enumerate() {
        let (a, b) = (q[i], q[(i + 1) % 4]);
        let len = libm::hypotf(b[0] - a[0], b[1] - a[1]);
        if len <= 0.0 {
            return None;
        }
        let d = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
        // Outward normal for a clockwise (on screen) quad, as in `refine`.
        let nrm = [d[1], -d[0]];
        *l = Line {
            p: [a[0] - nrm[0] * by, a[1] - nrm[1] * by],
            d,
        };
    }
    let mut out = *q;
    for (i, o) in out.iter_mut().enumerate() {
        *o = intersect(&lines[(i + 3) % 4], &lines[i])?;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::Linear;

    #[test]
    fn grey_inverts_the_linear_table() {
        for gamma in [1.0f32, 2.2] {
            let lin = Linear::new(gamma);
            for g in [0usize, 1, 15, 40, 96, 160, 254, 255] {
                let back = lin.grey(lin.lut[g]);
                assert!(
                    (back - g as f32).abs() < 1e-3,
                    "gamma {gamma}: {g} -> {back}"
                );
            }
            // Between two entries: interpolated, and clamped outside the table.
            let mid = 0.5 * (lin.lut[40] + lin.lut[41]);
            assert!((lin.grey(mid) - 40.5).abs() < 0.01, "{}", lin.grey(mid));
            assert_eq!(lin.grey(-1.0), 0.0);
            assert_eq!(lin.grey(1e6), 255.0);
        }
        // In a dim room's range a 25-level edge is under 4 linear units at gamma 2.2, less
        // than the 4.8 that 5 grey levels are at mid grey.
        let lin = Linear::new(2.2);
        let (paper, ink) = (lin.lut[40], lin.lut[15]);
        assert!(paper - ink < 5.0 * lin.contrast_scale);
        assert!((lin.grey(paper) - lin.grey(ink) - 25.0).abs() < 1e-3);
    }
}
