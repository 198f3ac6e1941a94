//! Covered or removed: the look of the table around a resting tag in, a verdict on a missed tag out.
//!
//! A tag that is not detected is either still there under something (a hand, an arm, a cup)
//! or gone. The difference shows in the image: a removed tag leaves bare table, which looks
//! like the table around it, which the tracker saw while the tag rested. So each resting
//! track keeps a [`Surround`]: grey levels on two square rings just outside the tag's quiet
//! zone (at 0.72 and 0.85 tag sides from the centre, in the tag's own frame mapped through
//! its corners' homography), each divided by the rings' median so that only the texture's
//! shape is kept, plus that median and how much the rings differ from frame to frame (noise).
//!
//! When the tag is missed, [`Surround::judge`] samples the rings in each frame, averages them
//! over the missed frames (up to [`AVERAGE_FRAMES`], which takes the sensor noise down; a
//! frame that matches far better than the average restarts it, so a cover that leaves is
//! forgotten at once), samples a grid over the tag's quad when the rings pass, and says
//! [`Look::Covered`] when any of these fails:
//! - the rings' median is within [`LEVEL_RATIO`] of the learnt one (nothing of another
//!   brightness lies on them, and the light did not change much),
//! - the rings' normalised texture matches the learnt one to within 3 times the noise left
//!   in the average (nothing lies on them, however bright: a hand of the table's brightness
//!   has no wood grain or cardboard mottle),
//! - the quad's median is within [`AREA_RATIO`] of the rings' and its spread is no larger
//!   than twice the table's own (no ink-and-paper contrast of a tag that is there but
//!   unreadable, no cup of another brightness); the quad's grid is averaged over the missed
//!   frames like the rings, and the table's spread is taken from the rings' interquartile
//!   range, since the rings of tracks laid edge to edge cross the neighbouring cards.
//!
//! When all hold, the verdict is [`Look::Bare`] if the learnt texture stands out of the noise
//! (at least twice it), at least [`PROOF_FRAMES`] missed frames are averaged and the rings
//! differ from the learnt texture by at most [`EXPLAINED`] of it: a match then proves the
//! table is bare. (A palm of the table's brightness over part of the rings leaves a mismatch
//! of about that part of the texture, which one noisy frame in dim light hides.) Otherwise (a plain table in
//! dim light, a ring burnt out by a hot spot) a cover of the table's brightness would look
//! the same, and the verdict is [`Look::Unknown`], as for a track without a learnt surround
//! or whose rings leave the image. All levels are ratios to a local median, so dim and
//! bright rooms are judged alike. Every sample is the mean of 3 x 3 pixels. The cost is
//! [`RING_POINTS`] samples for a resting tag in one frame of [`LEARN_EVERY`], and up to
//! [`RING_POINTS`] + [`AREA_POINTS`] per frame for a missed one; the state is fixed arrays:
//! nothing is allocated.
//!
//! By construction, a sheet cut wider than the ring (more than 11 mm of paper beyond a
//! 50 mm tag) makes the sheet's paper the "table", so its removal reads as a cover.

use crate::homography::Homography;
use crate::quad::centre;
use crate::view::GrayView;

/// Sample points on the two rings around a tag (24 per ring, 6 per side).
pub const RING_POINTS: usize = 48;
/// Sample points over the tag's quad (a 6 x 6 grid).
pub const AREA_POINTS: usize = 36;
/// Half-sides of the rings in half tag sides (the tag spans -1..1): 0.72 and 0.85 tag
/// sides from the centre, i.e. 11 and 17.5 mm outside a 50 mm tag, beyond its 5 mm quiet zone.
const RING_HALF_SIDES: [f32; 2] = [1.44, 1.70];
/// The quad grid spans -0.85..0.85 half sides: border and data cells, not the edge blur.
const AREA_HALF_SIDE: f32 = 0.85;
/// Largest ratio between the rings' median now and the learnt one for bare table (either way).
pub const LEVEL_RATIO: f32 = 1.3;
/// Largest ratio between the quad's median and the rings' median for bare table (either way):
/// wider than [`LEVEL_RATIO`] because the table under a tag was never seen.
pub const AREA_RATIO: f32 = 1.25;
/// Texture mismatch allowed for bare table, in multiples of the noise left in the averaged
/// rings (the learnt frame-to-frame residual over the root of the frames averaged).
const MATCH_NOISE: f32 = 3.0;
/// Smallest texture mismatch threshold (mean absolute difference of normalised levels):
/// what is left of a hand's or a cloth's difference from the table in bright light is
/// about 0.015 on the simulator's cardboard; bare table about 0.003.
const MATCH_FLOOR: f32 = 0.008;
/// Missed frames over which the rings are averaged at most.
pub const AVERAGE_FRAMES: u16 = 8;
/// The learnt texture (mean absolute deviation of the normalised rings) must be this many
/// times the noise for a match to prove bare table; below, the verdict is Unknown.
const INFORMATIVE: f32 = 2.0;
/// Missed frames averaged before a match can prove bare table: one frame's noise can hide
/// a plain cover over part of the rings (a hand of the table's brightness in dim light).
pub const PROOF_FRAMES: u16 = 4;
/// Largest share of the learnt texture that the averaged rings may still differ by for bare
/// table: a plain cover over part of the rings leaves about that part of the texture.
pub const EXPLAINED: f32 = 0.6;
/// Smallest learnt texture that can prove bare table at all: a ring burnt out by a lamp's
/// hot spot (or a perfectly plain table) has none.
const TEXTURE_FLOOR: f32 = 0.004;
/// Smallest spread (90th - 10th percentile, relative) allowed over the quad for bare table.
const AREA_SPREAD_FLOOR: f32 = 0.12;
/// The quad's spread allowed for bare table, in multiples of the rings' frame-to-frame
/// residual (a Gaussian's 10-90 % range is 2.6 standard deviations, the residual is about
/// 0.8 of one).
const AREA_NOISE: f32 = 4.0;
/// How far, in tag sides, a seen tag's centre may be from where its surround was learnt
/// before the surround is forgotten (0.1 of a 50 mm tag: 5 mm, half the ring's distance).
pub const NEAR_SIDES: f32 = 0.1;
/// Residual assumed before any has been measured.
const RESIDUAL_START: f32 = 0.02;
/// Consecutive disagreeing looks (one per [`LEARN_EVERY`] resting frames: 320 frames, about
/// 11 s) after which a seen, resting tag's surround is learnt afresh (its neighbourhood
/// changed for good, e.g. a piece was put beside it).
const RELEARN_FRAMES: u16 = 40;
/// Once learnt, one resting frame in this many is looked at.
pub const LEARN_EVERY: u8 = 8;
/// Frames blended in unconditionally after the capture, to measure the residual.
pub const LEARN_FRAMES: u16 = 8;
/// Blend weight of each resting frame into the learnt rings (about 16 frames' memory).
const BLEND: f32 = 1.0 / 16.0;

/// What a missed tag's place shows in this frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Look {
    /// Bare table: the tag was taken away.
    Bare,
    /// Something that is neither bare table nor a readable tag: a hand, an arm, a cup, or
    /// the tag itself unreadable (blur, half covered).
    Covered,
    /// Cannot tell: no surround learnt yet, the place is (partly) outside the image, or
    /// nothing shows a cover but the table's texture is too faint to prove bare table.
    Unknown,
}

/// The learnt look of the table around one resting tag; fixed size, no allocation.
#[derive(Debug, Clone, Copy)]
pub struct Surround {
    /// Ring levels divided by their median.
    ring: [f32; RING_POINTS],
    /// Median grey level of the rings when learnt.
    level: f32,
    /// Mean absolute difference between a frame's normalised rings and the learnt ones
    /// while the tag rested: the sensor noise, in the rings' own units.
    residual: f32,
    /// 90th minus 10th percentile of the learnt normalised rings: the table's own spread.
    spread: f32,
    /// Frames blended in since learnt.
    frames: u16,
    /// Consecutive looks while resting that disagreed with the learnt rings.
    disagree: u16,
    /// Something has been learnt (the fields above mean something).
    valid: bool,
    /// Image corners of the tag where the rings were learnt (blended like the rings).
    corners: [[f32; 2]; 4],
    /// Normalised rings averaged over the missed frames since the tag was last seen.
    average: [f32; RING_POINTS],
    /// Missed frames judged since the tag was last seen.
    missed_n: u16,
    /// Normalised quad grids averaged over the missed frames whose rings passed.
    area_average: [f32; AREA_POINTS],
    /// Quad grids in `area_average`.
    area_n: u16,
    /// Resting frames skipped since the last blended one.
    skip: u8,
}

impl Default for Surround {
    fn default() -> Self {
        Surround::new()
    }
}

impl Surround {
    /// Nothing learnt yet: [`Surround::judge`] says [`Look::Unknown`].
    pub const fn new() -> Surround {
        Surround {
            ring: [1.0; RING_POINTS],
            level: 0.0,
            residual: RESIDUAL_START,
            spread: 0.0,
            frames: 0,
            disagree: 0,
            valid: false,
            corners: [[0.0; 2]; 4],
            average: [1.0; RING_POINTS],
            missed_n: 0,
            area_average: [1.0; AREA_POINTS],
            area_n: 0,
            skip: 0,
        }
    }

    /// Whether a surround has been learnt.
    pub fn is_valid(&self) -> bool {
        self.valid
    }

    /// Forgets the learnt surround (the tag moved to another place).
    pub fn forget(&mut self) {
        *self = Surround::new();
    }

    /// Whether a tag seen with image `corners` is still where the surround was learnt: its
    /// centre within [`NEAR_SIDES`] of a side from the learnt one. A quad misfitted while a
    /// hand half covers the tag stays near; a tag pushed to another place does not.
    pub fn is_near(&self, corners: &[[f32; 2]; 4]) -> bool {
        let (a, b) = (centre(&self.corners), centre(corners));
        let side = libm::hypotf(
            self.corners[1][0] - self.corners[0][0],
            self.corners[1][1] - self.corners[0][1],
        );
        libm::hypotf(a[0] - b[0], a[1] - b[1]) <= NEAR_SIDES * side
    }

    /// Learns from one frame in which the tag with image `corners` (TL, TR, BR, BL) was seen
    /// resting. The first call captures the rings; the next [`LEARN_FRAMES`] blend in
    /// and measure the frame-to-frame residual; after that every [`LEARN_EVERY`]th frame is
    /// blended in when it agrees (the table changes slowly; this keeps the cost of a resting
    /// tag to a few samples per frame), and a long run of disagreeing ones relearns.
    pub fn learn(&mut self, view: &GrayView, corners: &[[f32; 2]; 4]) {
        self.missed_n = 0;
        if self.valid && self.frames >= LEARN_FRAMES {
            self.skip = (self.skip + 1) % LEARN_EVERY;
            if self.skip != 0 {
                return;
            }
        }
        // Always sampled where learnt (the corners follow slowly), so corner noise does not
        // move the samples over the table's texture.
        let at = if self.valid { self.corners } else { *corners };
        let Some(mut ring) = sample_ring(view, &at) else {
            return;
        };
        let Some(level) = normalise(&mut ring) else {
            return;
        };
        if !self.valid {
            self.capture(&ring, level, corners);
            return;
        }
        let d = mean_abs_diff(&ring, &self.ring);
        // The first frames are taken as they come (the tag rests, so its surroundings are
        // what they are): they measure the noise that later frames are judged against.
        let learning = self.frames < LEARN_FRAMES;
        if learning || (self.level_ok(level) && d <= self.threshold()) {
            // Residual first, against the rings before this frame is blended in.
            let w = if self.frames < 16 {
                1.0 / (self.frames as f32 + 1.0)
            } else {
                BLEND
            };
            self.residual += (d - self.residual) * w;
            for (a, b) in self.ring.iter_mut().zip(ring.iter()) {
                *a += (b - *a) * BLEND;
            }
            self.level += (level - self.level) * BLEND;
            for (a, b) in self.corners.iter_mut().zip(corners.iter()) {
                a[0] += (b[0] - a[0]) * BLEND;
                a[1] += (b[1] - a[1]) * BLEND;
            }
            self.spread = table_spread(&self.ring);
            self.frames = self.frames.saturating_add(1);
            self.disagree = 0;
        } else {
            self.disagree = self.disagree.saturating_add(1);
            if self.disagree >= RELEARN_FRAMES {
                self.capture(&ring, level, corners);
            }
        }
    }

    fn capture(&mut self, ring: &[f32; RING_POINTS], level: f32, corners: &[[f32; 2]; 4]) {
        self.ring = *ring;
        self.corners = *corners;
        self.level = level;
        self.residual = RESIDUAL_START;
        self.spread = table_spread(ring);
        self.frames = 1;
        self.disagree = 0;
        self.valid = true;
    }

    fn level_ok(&self, level: f32) -> bool {
        level <= self.level * LEVEL_RATIO && level * LEVEL_RATIO >= self.level
    }

    /// Texture mismatch below which the rings count as unchanged.
    fn threshold(&self) -> f32 {
        (MATCH_NOISE * self.residual).max(MATCH_FLOOR)
    }

    /// What the place of a missed tag (where its surround was learnt) shows in `view`.
    /// Called once per frame while the tag is missed: the rings are averaged over the
    /// missed frames (up to [`AVERAGE_FRAMES`]), which brings the sensor noise down so that
    /// the table's texture shows even in dim light.
    pub fn judge(&mut self, view: &GrayView) -> Look {
        self.inspect(view).0
    }

    /// [`Surround::judge`] with its measurements, for diagnostics and tuning (all zero when
    /// unknown): the rings' level ratio to the learnt one, their texture mismatch and its
    /// threshold, the quad's level ratio to the rings, its spread and the largest spread
    /// allowed, the learnt texture's strength and the noise left after averaging.
    pub fn inspect(&mut self, view: &GrayView) -> (Look, [f32; 8]) {
        if !self.valid {
            return (Look::Unknown, [0.0; 8]);
        }
        let Some(mut ring) = sample_ring(view, &self.corners) else {
            return (Look::Unknown, [0.0; 8]);
        };
        let Some(level) = normalise(&mut ring) else {
            // A black ring (lights off, lens covered): nothing to compare, not bare table.
            return (Look::Covered, [0.0; 8]);
        };
        // Average the normalised rings over the missed frames (a running mean, then an
        // exponential one so that a cover that left is forgotten within a few frames).
        // When this frame alone matches the table far better than the average does, the
        // cover has just left: the average starts again from this frame.
        let d_now = mean_abs_diff(&ring, &self.ring);
        let d_avg = mean_abs_diff(&self.average, &self.ring);
        if self.missed_n > 0 && d_now + MATCH_NOISE * self.residual < d_avg {
            self.missed_n = 0;
        }
        if self.missed_n == 0 {
            self.area_n = 0;
        }
        self.missed_n = self.missed_n.saturating_add(1);
        let averaged = blend(&mut self.average, &ring, self.missed_n);
        // Noise left in the average: the residual over the root of the frames averaged.
        let noise = self.residual / libm::sqrtf(averaged);
        let threshold = (MATCH_NOISE * noise).max(MATCH_FLOOR);
        let d = mean_abs_diff(&self.average, &self.ring);
        let texture = mean_abs_diff(&self.ring, &[1.0; RING_POINTS]);
        let mut figures = [
            level / self.level,
            d,
            threshold,
            0.0,
            0.0,
            0.0,
            texture,
            noise,
        ];
        if !self.level_ok(level) || d > threshold {
            // Something lies on the rings: the quad need not be looked at.
            return (Look::Covered, figures);
        }
        let Some(mut area) = sample_area(view, &self.corners) else {
            return (Look::Unknown, figures);
        };
        // The quad's grid is averaged over the missed frames like the rings: a tag that is
        // there but unreadable (half under a hand) keeps its ink-and-paper spread while the
        // sensor noise, a large part of the level on a dark table in dim light, averages out.
        for v in area.iter_mut() {
            *v /= level;
        }
        self.area_n = self.area_n.saturating_add(1);
        let area_noise =
            self.residual / libm::sqrtf(blend(&mut self.area_average, &area, self.area_n));
        let area = self.area_average;
        let area_level = median(&area);
        let area_spread = spread(&area);
        let area_max = (2.0 * self.spread)
            .max(AREA_NOISE * area_noise)
            .max(AREA_SPREAD_FLOOR);
        figures[3..6].copy_from_slice(&[area_level, area_spread, area_max]);
        let covered =
            area_level > AREA_RATIO || area_level * AREA_RATIO < 1.0 || area_spread > area_max;
        let look = if covered {
            Look::Covered
        } else if texture < (INFORMATIVE * noise).max(TEXTURE_FLOOR) {
            // Nothing contradicts bare table, but the table's texture is below the noise
            // (or burnt out): a cover of the table's brightness would look the same.
            Look::Unknown
        } else if averaged < PROOF_FRAMES as f32 || d > EXPLAINED * texture {
            // The match does not yet prove it: a plain cover of the table's brightness over
            // part of the rings leaves a mismatch of about that part of the texture, which
            // one or two noisy frames cannot tell from noise.
            Look::Unknown
        } else {
            Look::Bare
        };
        (look, figures)
    }
}

/// Samples the rings of the tag with image `corners`; `None` when the homography is
/// degenerate or a ring point lies outside the image.
fn sample_ring(view: &GrayView, corners: &[[f32; 2]; 4]) -> Option<[f32; RING_POINTS]> {
    let h = Homography::from_unit_square(corners)?;
    let (w, ht) = (view.width() as f32 - 1.0, view.height() as f32 - 1.0);
    let mut ring = [0.0; RING_POINTS];
    let per_side = RING_POINTS / RING_HALF_SIDES.len() / 4;
    let mut k = 0;
    for &r in RING_HALF_SIDES.iter() {
        for side in 0..4 {
            for j in 0..per_side {
                // Evenly along the side, corners excluded (they lie farther out).
                let t = -r + 2.0 * r * (j as f32 + 0.5) / per_side as f32;
                let p = match side {
                    0 => [t, r],
                    1 => [r, -t],
                    2 => [-t, -r],
                    _ => [-r, t],
                };
                let [x, y] = h.map(p)?;
                if !(x >= 0.0 && y >= 0.0 && x <= w && y <= ht) {
                    return None;
                }
                ring[k] = patch(view, x, y);
                k += 1;
            }
        }
    }
    Some(ring)
}

/// Samples the grid over the quad of the tag with image `corners`; `None` when the
/// homography is degenerate.
fn sample_area(view: &GrayView, corners: &[[f32; 2]; 4]) -> Option<[f32; AREA_POINTS]> {
    let h = Homography::from_unit_square(corners)?;
    let mut area = [0.0; AREA_POINTS];
    let n = 6;
    for i in 0..n {
        for j in 0..n {
            let u = -AREA_HALF_SIDE + 2.0 * AREA_HALF_SIDE * i as f32 / (n - 1) as f32;
            let v = -AREA_HALF_SIDE + 2.0 * AREA_HALF_SIDE * j as f32 / (n - 1) as f32;
            let [x, y] = h.map([u, v])?;
            area[i * n + j] = patch(view, x, y);
        }
    }
    Some(area)
}

/// Mean of the 3 x 3 pixels around the pixel nearest (x, y) (moved inside the frame's
/// border): takes the sensor noise down by 3 and keeps the table's millimetre texture.
/// Integer positions are enough: every sample of a surround is taken at the same (learnt)
/// place.
fn patch(view: &GrayView, x: f32, y: f32) -> f32 {
    let (w, h) = (view.width(), view.height());
    if w < 3 || h < 3 {
        return view.sample(x, y);
    }
    // Float-to-int casts saturate (NaN gives 0), so any input lands inside the frame.
    // Through u32 (cheaper, and the same once clamped: sides are at most MAX_SIDE).
    let cx = ((x + 0.5) as u32 as usize).clamp(1, w - 2);
    let cy = ((y + 0.5) as u32 as usize).clamp(1, h - 2);
    let (data, stride, step) = view.raw();
    let mut sum = 0u32;
    for yy in cy - 1..=cy + 1 {
        // The three pixels of this row as one short slice (one bounds check).
        let at = yy * stride + (cx - 1) * step;
        if let Some(p) = data.get(at..=at + 2 * step) {
            sum += p[0] as u32 + p[step] as u32 + p[2 * step] as u32;
        }
    }
    sum as f32 * (1.0 / 9.0)
}

/// Divides `v` by its median and returns the median; `None` when it is below one grey level.
fn normalise<const N: usize>(v: &mut [f32; N]) -> Option<f32> {
    let m = median(v);
    // NaN (a NaN corner slipped through) fails this too.
    if m.is_nan() || m < 1.0 {
        return None;
    }
    let inv = 1.0 / m;
    for x in v.iter_mut() {
        *x *= inv;
    }
    Some(m)
}

/// The `k`th smallest of `v` (a selection, cheaper than sorting).
fn kth<const N: usize>(v: &mut [f32; N], k: usize) -> f32 {
    *v.select_nth_unstable_by(k, f32::total_cmp).1
}

fn median<const N: usize>(v: &[f32; N]) -> f32 {
    kth(&mut v.clone(), N / 2)
}

/// 90th minus 10th percentile.
fn spread<const N: usize>(v: &[f32; N]) -> f32 {
    between(v, N / 10, N * 9 / 10)
}

/// The table's own spread on the rings: 1.9 times their interquartile range, which is
/// the 90th - 10th percentile spread of noise or an even texture but leaves out a
/// neighbouring card that the rings cross (tracks are laid edge to edge).
fn table_spread<const N: usize>(v: &[f32; N]) -> f32 {
    1.9 * between(v, N / 4, N * 3 / 4)
}

/// The `hi`th smallest of `v` minus the `lo`th (`lo < hi < N`).
fn between<const N: usize>(v: &[f32; N], lo: usize, hi: usize) -> f32 {
    let mut s = *v;
    let top = kth(&mut s, hi);
    // The selection left every element below the `hi`th in front of it.
    let (below, _) = s.split_at_mut(hi);
    top - *below.select_nth_unstable_by(lo, f32::total_cmp).1
}

/// Blends `frame` into `average` as the `n`th frame (from 1) since it restarted: a running
/// mean over the first [`AVERAGE_FRAMES`], an exponential one after, so that a cover that
/// left is forgotten within a few frames. Returns about how many frames the average holds
/// (an exponential mean of weight w averages about (2 - w) / w frames).
fn blend<const N: usize>(average: &mut [f32; N], frame: &[f32; N], n: u16) -> f32 {
    let w = 1.0 / (n.clamp(1, AVERAGE_FRAMES) as f32);
    for (a, b) in average.iter_mut().zip(frame.iter()) {
        *a = if n <= 1 { *b } else { *a + (b - *a) * w };
    }
    ((2.0 - w) / w).min(n as f32)
}

fn mean_abs_diff<const N: usize>(a: &[f32; N], b: &[f32; N]) -> f32 {
    let mut sum = 0.0;
    for (x, y) in a.iter().zip(b.iter()) {
        sum += libm::fabsf(x - y);
    }
    sum / N as f32
}
