//! Tag sampling: refined corners in; grey levels at tag coordinates, with the tag's own ink
//! and paper levels, out.
//!
//! A homography maps the unit square (0,0) TL, (1,0) TR, (1,1) BR, (0,1) BL onto the image
//! quad. Ink and paper are each modelled as a plane over the tag (from the border band and
//! the quiet zone), so a gradient or a soft shadow across a tag does not flip its cells.

use crate::homography::Homography;
use crate::quad::Quad;
use crate::view::GrayView;

/// Square-to-quad homography, row major, mapping (s, t, 1) to image (x, y, w).
#[derive(Debug, Clone, Copy)]
pub struct SquareMap {
    h: [f32; 9],
}

impl SquareMap {
    /// The projective map sending the unit square's corners TL, TR, BR, BL to `q[0..4]`: the
    /// geometry's homography from the tag square (x right, y toward the slot, -1..1), with
    /// s = (x + 1) / 2 and t = (1 - y) / 2 folded in.
    pub fn new(q: &Quad) -> Option<Self> {
        let m = Homography::from_unit_square(q)?.0;
        // h = m * [[2, 0, -1], [0, -2, 1], [0, 0, 1]].
        let mut h = [0.0f32; 9];
        for r in 0..3 {
            h[3 * r] = 2.0 * m[r][0];
            h[3 * r + 1] = -2.0 * m[r][1];
            h[3 * r + 2] = m[r][2] - m[r][0] + m[r][1];
        }
        Some(SquareMap { h })
    }

    /// Image point of unit-square point (s, t).
    #[inline]
    pub fn map(&self, s: f32, t: f32) -> [f32; 2] {
        let h = &self.h;
        let w = h[6] * s + h[7] * t + h[8];
        [
            (h[0] * s + h[1] * t + h[2]) / w,
            (h[3] * s + h[4] * t + h[5]) / w,
        ]
    }
}

/// A plane a + b (s - 1/2) + c (t - 1/2) over the unit square.
#[derive(Debug, Clone, Copy, Default)]
pub struct Plane {
    a: f32,
    b: f32,
    c: f32,
}

impl Plane {
    /// Value at (s, t).
    #[inline]
    pub fn at(&self, s: f32, t: f32) -> f32 {
        self.a + self.b * (s - 0.5) + self.c * (t - 0.5)
    }

    /// Least-squares plane through samples (s, t, value).
    fn fit(samples: &[[f32; 3]]) -> Plane {
        let n = samples.len() as f32;
        let (mut su, mut sv, mut sz) = (0.0, 0.0, 0.0);
        let (mut suu, mut svv, mut suv, mut suz, mut svz) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for p in samples {
            let (u, v, z) = (p[0] - 0.5, p[1] - 0.5, p[2]);
            su += u;
            sv += v;
            sz += z;
            suu += u * u;
            svv += v * v;
            suv += u * v;
            suz += u * z;
            svz += v * z;
        }
        // Centre the sums, then solve the 2 x 2 system for the slopes.
        let (mu, mv, mz) = (su / n, sv / n, sz / n);
        let cuu = suu / n - mu * mu;
        let cvv = svv / n - mv * mv;
        let cuv = suv / n - mu * mv;
        let cuz = suz / n - mu * mz;
        let cvz = svz / n - mv * mz;
        let det = cuu * cvv - cuv * cuv;
        let (b, c) = if det.abs() > 1e-9 {
            ((cuz * cvv - cvz * cuv) / det, (cvz * cuu - cuz * cuv) / det)
        } else {
            (0.0, 0.0)
        };
        Plane {
            a: mz - b * mu - c * mv,
            b,
            c,
        }
    }
}

/// Unit-square distance of the border-band centre line from the edge (tag 50: 5 mm in 50).
pub const BAND: f32 = 0.1;
/// Unit-square distance of the quiet-zone samples outside the edge (3.5 mm of the 5 mm zone,
/// clear of the blurred edge even on small tags).
pub const QUIET: f32 = 0.07;

/// Spacing along the side of the three samples averaged into each ink or paper sample.
const ALONG: f32 = 0.05;
/// Positions along a side where ink (band) samples are taken, clear of the slot.
const BAND_POS: [f32; 4] = [0.12, 0.24, 0.76, 0.88];
/// Positions along a side where paper (quiet zone) samples are taken.
const QUIET_POS: [f32; 5] = [0.1, 0.3, 0.5, 0.7, 0.9];

/// Rotates unit-square point (s, t) by `k` quarter turns clockwise about the centre.
#[inline]
pub fn rot(k: usize, s: f32, t: f32) -> (f32, f32) {
    match k % 4 {
        0 => (s, t),
        1 => (1.0 - t, s),
        2 => (1.0 - s, 1.0 - t),
        _ => (t, 1.0 - s),
    }
}

/// A tag under the sampler: its map and its local ink and paper levels.
#[derive(Debug, Clone, Copy)]
pub struct TagSampler<'v, 'a> {
    view: &'v GrayView<'a>,
    map: SquareMap,
    /// Ink level model.
    pub ink: Plane,
    /// Paper level model.
    pub paper: Plane,
    /// Worst disagreement of a band or quiet-zone sample with its class, as a fraction of the
    /// local contrast (0 = clean; near or above 0.5 = something covers the border).
    pub border_error: f32,
    /// Built for a noisy frame (see [`TagSampler::sampled`]): readers average more samples.
    pub noisy: bool,
}

impl<'v, 'a> TagSampler<'v, 'a> {
    /// Builds the map and the level models; `None` for a degenerate quad.
    pub fn new(view: &'v GrayView<'a>, q: &Quad) -> Option<Self> {
        Self::sampled(view, q, false)
    }

    /// [`TagSampler::new`], each ink and paper sample the mean of three along the side when
    /// `noisy` (a dim frame: single samples bend the level planes).
    pub fn sampled(view: &'v GrayView<'a>, q: &Quad, noisy: bool) -> Option<Self> {
        let map = SquareMap::new(q)?;
        let mut ink = [[0.0f32; 3]; 16];
        let mut paper = [[0.0f32; 3]; 20];
        let mut ni = 0;
        let mut np = 0;
        // In a noisy frame each ink and paper sample is the mean of three along the side:
        // single samples bend the planes, and the corners' contrast with them.
        let mean3 = |k: usize, u: f32, t: f32| along(view, &map, noisy, k, u, t);
        for k in 0..4 {
            for &u in &BAND_POS {
                let (s, t) = rot(k, u, BAND);
                ink[ni] = [s, t, mean3(k, u, BAND)];
                ni += 1;
            }
            for &u in &QUIET_POS {
                let (s, t) = rot(k, u, -QUIET);
                paper[np] = [s, t, mean3(k, u, -QUIET)];
                np += 1;
            }
        }
        let ink_plane = Plane::fit(&ink);
        let paper_plane = Plane::fit(&paper);
        let mut worst = 0.0f32;
        for p in ink.iter() {
            let (lo, hi) = (ink_plane.at(p[0], p[1]), paper_plane.at(p[0], p[1]));
            worst = worst.max((p[2] - lo) / (hi - lo).max(1.0));
        }
        for p in paper.iter() {
            let (lo, hi) = (ink_plane.at(p[0], p[1]), paper_plane.at(p[0], p[1]));
            worst = worst.max((hi - p[2]) / (hi - lo).max(1.0));
        }
        Some(TagSampler {
            view,
            map,
            ink: ink_plane,
            paper: paper_plane,
            border_error: worst,
            noisy,
        })
    }

    /// The border read pair by pair, for light that changes in a step across the tag (a
    /// shadow edge), which the level planes cannot follow: at four places along each side
    /// the band's level and the quiet zone's level just outside it. Light scales ink and
    /// paper alike, so under any light the pairs lie on one line ink = a + b paper (a the
    /// camera's black level and toe); a cover over the band or the quiet zone pulls its
    /// pairs off that line. Returns the worst distance of a pair from the line fitted
    /// through all but the two farthest from a first fit (those are left out of the worst
    /// too), over that pair's own paper - ink difference; and the smallest such difference
    /// over all 16 pairs (raw grey levels).
    pub fn border_pairs(&self) -> (f32, f32) {
        let mut pairs = [[0.0f32; 2]; 16];
        for (k, side) in pairs.chunks_exact_mut(BAND_POS.len()).enumerate() {
            for (p, &u) in side.iter_mut().zip(&BAND_POS) {
                let at = |t| along(self.view, &self.map, self.noisy, k, u, t);
                *p = [at(-QUIET), at(BAND)];
            }
        }
        let gap = pairs.iter().map(|p| p[0] - p[1]).fold(f32::MAX, f32::min);
        let off = |(a, b): (f32, f32)| {
            pairs.map(|p| libm::fabsf(p[1] - (a + b * p[0])) / (p[0] - p[1]).max(1.0))
        };
        // Where the shadow's edge crosses the border a pair may straddle it: the line is
        // fitted again without the two pairs farthest from the first fit, which are let off.
        let mut first = off(fit_pairs(&pairs, &[usize::MAX; 2]));
        let mut skip = [0usize; 2];
        for s in &mut skip {
            let mut far = 0;
            for (i, &o) in first.iter().enumerate() {
                if o >= first[far] {
                    far = i;
                }
            }
            *s = far;
            first[far] = -1.0;
        }
        let worst = off(fit_pairs(&pairs, &skip))
            .iter()
            .enumerate()
            .filter(|(i, _)| !skip.contains(i))
            .fold(0.0f32, |w, (_, &o)| w.max(o));
        (worst, gap)
    }

    /// Smallest paper-minus-ink contrast over the tag's corners, in grey levels.
    pub fn contrast(&self) -> f32 {
        let mut c = f32::MAX;
        for (s, t) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
            c = c.min(self.paper.at(s, t) - self.ink.at(s, t));
        }
        c
    }

    /// Grey level at (s, t), scaled so the local ink level is 0 and paper is 1.
    pub fn level(&self, s: f32, t: f32) -> f32 {
        self.normalise(s, t, sample(self.view, &self.map, s, t))
    }

    /// Raw grey level `raw`, read at (s, t), scaled as [`TagSampler::level`] scales it.
    pub fn normalise(&self, s: f32, t: f32, raw: f32) -> f32 {
        let (lo, hi) = (self.ink.at(s, t), self.paper.at(s, t));
        (raw - lo) / (hi - lo).max(1.0)
    }

    /// Raw grey level at unit-square point (s, t).
    pub fn raw(&self, s: f32, t: f32) -> f32 {
        sample(self.view, &self.map, s, t)
    }

    /// The map from the unit square to the image.
    pub fn map(&self) -> &SquareMap {
        &self.map
    }
}

/// Level at unit-square point `u` along side `k` (rotated as [`rot`]), `t` off it; when
/// `noisy` the mean of three samples [`ALONG`] apart along the side.
#[inline(always)]
fn along(view: &GrayView, map: &SquareMap, noisy: bool, k: usize, u: f32, t: f32) -> f32 {
    if !noisy {
        let (s, t) = rot(k, u, t);
        return sample(view, map, s, t);
    }
    let mut acc = 0.0;
    for du in [-ALONG, 0.0, ALONG] {
        let (s, t) = rot(k, u + du, t);
        acc += sample(view, map, s, t);
    }
    acc / 3.0
}

/// Least-squares line ink = a + b paper through the (paper, ink) `pairs` but those in `skip`.
fn fit_pairs(pairs: &[[f32; 2]; 16], skip: &[usize; 2]) -> (f32, f32) {
    let (mut n, mut sp, mut si) = (0.0f32, 0.0f32, 0.0f32);
    for (i, p) in pairs.iter().enumerate() {
        if !skip.contains(&i) {
            n += 1.0;
            sp += p[0];
            si += p[1];
        }
    }
    let (mp, mi) = (sp / n, si / n);
    let (mut spp, mut spi) = (0.0f32, 0.0f32);
    for (i, p) in pairs.iter().enumerate() {
        if !skip.contains(&i) {
            spp += (p[0] - mp) * (p[0] - mp);
            spi += (p[0] - mp) * (p[1] - mi);
        }
    }
    let b = if spp > 1e-3 { spi / spp } else { 0.0 };
    (mi - b * mp, b)
}

#[inline]
fn sample(view: &GrayView, map: &SquareMap, s: f32, t: f32) -> f32 {
    let p = map.map(s, t);
    bilinear(view, p[0], p[1])
}

/// [`GrayView::sample`] (the same arithmetic, so the same value), with the pixel block read
/// inline.
#[inline(always)]
pub(crate) fn bilinear(view: &GrayView, x: f32, y: f32) -> f32 {
    // Sides are at most MAX_SIDE: every conversion below goes through u32 with the value
    // the usize one gives (a NaN position still reads pixel 0), more cheaply.
    let xf = x.clamp(0.0, (view.width() - 1) as u32 as f32);
    let yf = y.clamp(0.0, (view.height() - 1) as u32 as f32);
    let x0 = xf as u32;
    let y0 = yf as u32;
    let ax = xf - x0 as f32;
    let ay = yf - y0 as f32;
    let [p00, p10, p01, p11] = block(view, x0 as usize, y0 as usize).map(f32::from);
    let top = p00 + (p10 - p00) * ax;
    let bot = p01 + (p11 - p01) * ax;
    top + (bot - top) * ay
}

/// [`GrayView::quad`]: pixels (x0, y0), (x0 + 1, y0), (x0, y0 + 1), (x0 + 1, y0 + 1); inside
/// the frame read here as one slice (grey frames: its length bounds the four reads),
/// elsewhere clamped by the view.
#[inline(always)]
pub(crate) fn block(view: &GrayView, x0: usize, y0: usize) -> [u8; 4] {
    if x0 + 1 < view.width() && y0 + 1 < view.height() {
        let (data, stride, step) = view.raw();
        let i = y0 * stride + x0 * step;
        if step == 1 {
            // Each pixel pair as a two-byte array; the lower pair fits exactly when the
            // whole block does.
            let top = data.get(i..).and_then(|r| r.split_first_chunk::<2>());
            let bot = data
                .get(i + stride..)
                .and_then(|r| r.split_first_chunk::<2>());
            if let (Some((t, _)), Some((u, _))) = (top, bot) {
                return [t[0], t[1], u[0], u[1]];
            }
        } else if let Some(b) = data.get(i..=i + stride + step) {
            return [b[0], b[step], b[stride], b[stride + step]];
        }
    }
    view.quad(x0, y0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_map_hits_the_corners_and_the_centre_of_a_projective_quad() {
        let q = [[10.0, 10.0], [110.0, 20.0], [100.0, 90.0], [20.0, 80.0]];
        let m = SquareMap::new(&q).unwrap();
        for (i, (s, t)) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
            .iter()
            .enumerate()
        {
            let p = m.map(*s, *t);
            assert!((p[0] - q[i][0]).abs() < 1e-3 && (p[1] - q[i][1]).abs() < 1e-3);
        }
        // The centre maps to the intersection of the diagonals.
        let c = m.map(0.5, 0.5);
        let (a, b) = (q[0], q[2]);
        let (e, f) = (q[1], q[3]);
        let cross = |o: [f32; 2], p: [f32; 2], r: [f32; 2]| {
            (p[0] - o[0]) * (r[1] - o[1]) - (p[1] - o[1]) * (r[0] - o[0])
        };
        assert!(cross(a, b, c).abs() < 1e-2 && cross(e, f, c).abs() < 1e-2);
    }

    #[test]
    fn rot_turns_the_top_side_to_the_right() {
        assert_eq!(rot(1, 0.5, 0.1), (0.9, 0.5));
        assert_eq!(rot(2, 0.5, 0.1), (0.5, 0.9));
        assert_eq!(rot(3, 0.5, 0.1), (0.1, 0.5));
    }
}
