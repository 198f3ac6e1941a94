//! Adaptive threshold: grey view in, one bit per pixel (1 = ink) out, in integer fixed point.
//!
//! Two methods (see [`crate::params::ThresholdMethod`]):
//! - Wellner's running average (DigitalDesk, CyberCode) as the 2009 thesis tuned it: a long
//!   history because tags are large dark areas, no relaxation step, the running sum averaged
//!   with the row above so that a dark run does not drag the threshold down with it.
//! - Tiles: per-tile local minimum and maximum, spread over the 3 x 3 neighbouring tiles (as
//!   AprilTag 3 does). Tiles whose spread is below the minimum contrast take the threshold of
//!   the nearest tile that has contrast, so large uniform ink or paper areas stay what they are
//!   instead of dissolving into noise. Robust to hot spots, shadow edges and gradients.

use crate::params::{Params, ThresholdMethod};
use crate::storage::{check_frame, Buf, BufferId, Sizes, StorageError};
use crate::view::{GrayView, MAX_SIDE};
use trax_model::params::TILE_SIZE;

/// Smallest tile side the threshold accepts ([`TILE_SIZE`]): its per-tile buffers are sized
/// for it, so a new tile size ([`crate::detector::Detector::set_params`]) never needs more
/// memory.
pub const MIN_TILE: usize = *TILE_SIZE.start() as usize;

/// Largest tile side the threshold accepts ([`TILE_SIZE`]; larger requests are clamped to it).
pub const MAX_TILE: usize = *TILE_SIZE.end() as usize;

/// Most tiles in a row of tiles (the widest frame in the smallest tiles).
const MAX_TILES_X: usize = MAX_SIDE.div_ceil(MIN_TILE);

/// `dst[i]` = `f` over `src[i - s..=i + s]` (cut to the row) for every `i`: a tile row's
/// minima or maxima spread `s` tiles either way.
fn spread_row(src: &[u8], dst: &mut [u8], s: usize, f: fn(u8, u8) -> u8) {
    let n = src.len().min(dst.len());
    dst[..n].copy_from_slice(&src[..n]);
    for k in 1..=s.min(n.saturating_sub(1)) {
        for (d, &v) in dst[..n - k].iter_mut().zip(&src[k..n]) {
            *d = f(*d, v);
        }
        for (d, &v) in dst[k..n].iter_mut().zip(&src[..n - k]) {
            *d = f(*d, v);
        }
    }
}

/// Widest row [`BinaryImage::despeckle`] cleans, in 64-bit words (4096 pixels).
pub const DESPECKLE_WORDS: usize = 64;

/// A packed binary image, one bit per pixel, bit set = ink; rows padded to whole 64-bit words.
#[derive(Debug)]
pub struct BinaryImage<'a> {
    width: usize,
    height: usize,
    words_per_row: usize,
    bits: Buf<'a, u64>,
}

impl<'a> BinaryImage<'a> {
    /// An all-paper image of the given size in `bits` (at least
    /// [`Sizes::len`]`(BufferId::Binary)` words); checks the size of both.
    pub fn new(width: usize, height: usize, bits: Buf<'a, u64>) -> Result<Self, StorageError> {
        check_frame(width, height)?;
        let mut bits = bits.fit(
            BufferId::Binary,
            ThresholdStorage::len(&frame_sizes(width, height), BufferId::Binary),
        )?;
        bits.fill(0);
        Ok(BinaryImage {
            width,
            height,
            words_per_row: width.div_ceil(64),
            bits,
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// 64-bit words per row (bit `x % 64` of word `x / 64` is pixel x).
    pub fn words_per_row(&self) -> usize {
        self.words_per_row
    }

    /// The packed words of row `y` (panics if `y >= height`).
    #[inline]
    pub fn row(&self, y: usize) -> &[u64] {
        &self.bits[y * self.words_per_row..(y + 1) * self.words_per_row]
    }

    /// Every row's packed words, row after row ([`BinaryImage::words_per_row`] a row).
    #[inline]
    pub(crate) fn words(&self) -> &[u64] {
        &self.bits[..self.height * self.words_per_row]
    }

    /// Whether pixel (x, y) is ink; pixels outside the image are paper.
    #[inline]
    pub fn get(&self, x: isize, y: isize) -> bool {
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            return false;
        }
        let (x, y) = (x as usize, y as usize);
        self.bits[y * self.words_per_row + x / 64] >> (x % 64) & 1 == 1
    }

    /// Sets word `wi` of row `y` (pixels `64 wi..64 wi + 64`; inside the image).
    #[inline]
    pub(crate) fn set_word(&mut self, y: usize, wi: usize, bits: u64) {
        self.bits[y * self.words_per_row + wi] = bits;
    }

    /// Flips every pixel of the top-left `w` x `h` (inside the image) that differs from all
    /// four of its neighbours there: a lone speck of ink or of paper is noise, and each would
    /// be a border of its own to trace. A tag's border and quiet zone are bands, untouched.
    /// Rows of more than [`DESPECKLE_WORDS`] words are left as they are.
    pub fn despeckle(&mut self, w: usize, h: usize) {
        let (w, h) = (w.min(self.width), h.min(self.height));
        let words = w.div_ceil(64);
        if h < 3 || words == 0 || words > DESPECKLE_WORDS {
            return;
        }
        // Rows y - 1, y and y + 1 as they were before this pass, by turns in three buffers
        // (row y % 3 in buffer y % 3): each row is copied once, `words` words of it.
        let mut rows = [[0u64; DESPECKLE_WORDS]; 3];
        rows[0][..words].copy_from_slice(&self.row(0)[..words]);
        rows[1][..words].copy_from_slice(&self.row(1)[..words]);
        // Pixels 1..w - 1 of each row may flip: the first and last columns have a neighbour
        // outside the area.
        let flippable = |i: usize| {
            let lo = if i == 0 { !1u64 } else { u64::MAX };
            let end = w - 1 - 64 * i;
            let hi = if end >= 64 {
                u64::MAX
            } else {
                (1u64 << end) - 1
            };
            lo & hi
        };
        for y in 1..h - 1 {
            rows[(y + 1) % 3][..words].copy_from_slice(&self.row(y + 1)[..words]);
            let (up, cur, down) = (&rows[(y - 1) % 3], &rows[y % 3], &rows[(y + 1) % 3]);
            for i in 0..words {
                let c = cur[i];
                let left = (c << 1) | if i > 0 { cur[i - 1] >> 63 } else { 0 };
                let right = (c >> 1) | if i + 1 < words { cur[i + 1] << 63 } else { 0 };
                // Lone ink: no ink beside it; lone paper: ink all round.
                let lone_ink = c & !(left | right | up[i] | down[i]);
                let lone_paper = !c & left & right & up[i] & down[i];
                self.set_word(y, i, c ^ ((lone_ink | lone_paper) & flippable(i)));
            }
        }
    }

    /// Sets pixel (x, y) (inside the image) to ink or paper.
    pub fn set(&mut self, x: usize, y: usize, ink: bool) {
        let w = &mut self.bits[y * self.words_per_row + x / 64];
        if ink {
            *w |= 1 << (x % 64);
        } else {
            *w &= !(1 << (x % 64));
        }
    }
}

#[cfg(feature = "alloc")]
impl BinaryImage<'static> {
    /// An all-paper image of the given size in one allocation.
    pub fn boxed(width: usize, height: usize) -> Result<Self, StorageError> {
        check_frame(width, height)?;
        let n = ThresholdStorage::len(&frame_sizes(width, height), BufferId::Binary);
        BinaryImage::new(width, height, Buf::filled(BufferId::Binary, n, 0)?)
    }
}

/// Sizes of the buffers that depend on the frame size alone.
fn frame_sizes(width: usize, height: usize) -> Sizes {
    Sizes {
        width,
        height,
        max_tags: 0,
        max_contour_points: 0,
        max_contours: 0,
        max_tracks: 0,
    }
}

/// The threshold stage's memory; each buffer needs [`Sizes::len`] of its [`BufferId`]
/// (the per-tile ones sized for tiles of [`MIN_TILE`] pixels, so any tile size fits).
#[derive(Debug, Default)]
pub struct ThresholdStorage<'a> {
    /// [`BufferId::TileMin`].
    pub tile_min: Buf<'a, u8>,
    /// [`BufferId::TileMax`].
    pub tile_max: Buf<'a, u8>,
    /// [`BufferId::SpreadMin`].
    pub spread_min: Buf<'a, u8>,
    /// [`BufferId::SpreadMax`].
    pub spread_max: Buf<'a, u8>,
    /// [`BufferId::TileThreshold`].
    pub tile_threshold: Buf<'a, u16>,
    /// [`BufferId::TileFlat`].
    pub tile_flat: Buf<'a, bool>,
    /// [`BufferId::ColumnMin`].
    pub column_min: Buf<'a, u8>,
    /// [`BufferId::ColumnMax`].
    pub column_max: Buf<'a, u8>,
    /// [`BufferId::PreviousRow`].
    pub previous_row: Buf<'a, u32>,
    /// [`BufferId::Smooth`].
    pub smooth: Buf<'a, u8>,
    /// [`BufferId::SmoothTwice`].
    pub smooth_twice: Buf<'a, u8>,
    /// [`BufferId::SmoothRing`].
    pub smooth_ring: Buf<'a, u16>,
}

impl ThresholdStorage<'_> {
    /// Items buffer `b` needs for `sizes`: the threshold's own buffers and the packed
    /// binary image ([`BufferId::Binary`], which the detector and the second-chance window
    /// hold); 0 for the buffers of other stages.
    pub const fn len(sizes: &Sizes, b: BufferId) -> usize {
        let (w, h) = (sizes.width, sizes.height);
        match b {
            BufferId::Binary => w.div_ceil(64) * h,
            BufferId::TileMin
            | BufferId::TileMax
            | BufferId::SpreadMin
            | BufferId::SpreadMax
            | BufferId::TileThreshold
            | BufferId::TileFlat => w.div_ceil(MIN_TILE) * h.div_ceil(MIN_TILE),
            BufferId::ColumnMin | BufferId::ColumnMax => 2 * w,
            BufferId::PreviousRow => w,
            BufferId::Smooth | BufferId::SmoothTwice => w * h,
            BufferId::SmoothRing => 3 * w,
            _ => 0,
        }
    }
}

#[cfg(feature = "alloc")]
impl ThresholdStorage<'static> {
    /// Every buffer of `sizes` in its own allocation, made once.
    pub fn boxed(sizes: &Sizes) -> Result<Self, StorageError> {
        let u8s = |b: BufferId| Buf::filled(b, ThresholdStorage::len(sizes, b), 0u8);
        let u16s = |b: BufferId| Buf::filled(b, ThresholdStorage::len(sizes, b), 0u16);
        Ok(ThresholdStorage {
            tile_min: u8s(BufferId::TileMin)?,
            tile_max: u8s(BufferId::TileMax)?,
            spread_min: u8s(BufferId::SpreadMin)?,
            spread_max: u8s(BufferId::SpreadMax)?,
            tile_threshold: u16s(BufferId::TileThreshold)?,
            tile_flat: Buf::filled(
                BufferId::TileFlat,
                ThresholdStorage::len(sizes, BufferId::TileFlat),
                false,
            )?,
            column_min: u8s(BufferId::ColumnMin)?,
            column_max: u8s(BufferId::ColumnMax)?,
            previous_row: Buf::filled(
                BufferId::PreviousRow,
                ThresholdStorage::len(sizes, BufferId::PreviousRow),
                0u32,
            )?,
            smooth: u8s(BufferId::Smooth)?,
            smooth_twice: u8s(BufferId::SmoothTwice)?,
            smooth_ring: u16s(BufferId::SmoothRing)?,
        })
    }
}

#[cfg(feature = "alloc")]
impl Thresholder<'static> {
    /// [`Thresholder::new`] with its storage allocated once, here.
    pub fn boxed(width: usize, height: usize, tile: usize) -> Result<Self, StorageError> {
        check_frame(width, height)?;
        let storage = ThresholdStorage::boxed(&frame_sizes(width, height))?;
        Thresholder::new(width, height, tile, storage)
    }
}

/// The threshold stage: its per-tile and per-row state lives in storage checked at
/// construction.
#[derive(Debug)]
pub struct Thresholder<'a> {
    width: usize,
    height: usize,
    tile: usize,
    tiles_x: usize,
    tiles_y: usize,
    tmin: Buf<'a, u8>,
    tmax: Buf<'a, u8>,
    thresh: Buf<'a, u16>,
    flat: Buf<'a, bool>,
    smin: Buf<'a, u8>,
    smax: Buf<'a, u8>,
    col_min: Buf<'a, u8>,
    col_max: Buf<'a, u8>,
    prev_row: Buf<'a, u32>,
    smooth: Buf<'a, u8>,
    smooth2: Buf<'a, u8>,
    ring: Buf<'a, u16>,
    smoothed: bool,
    noise: u16,
    edge_range: u16,
}

/// Flat tiles at or below this level are taken as clipped black (below the black level).
const CLIP_BLACK: u8 = 16;
/// Flat tiles at or above this level are taken as saturated.
const CLIP_WHITE: u8 = 250;

/// A neighbourhood whose darkest level is at least this share of its brightest is split at
/// the middle whatever `split_percent` says (20-30 % do about as well on the tuning seeds).
const SHALLOW_RANGE_PERCENT: u16 = 25;
/// Marks a tile without enough contrast to set its own threshold.
const NO_THRESHOLD: u16 = u16::MAX;

impl<'a> Thresholder<'a> {
    /// The stage for `width` x `height` frames with tiles of `tile` pixels (clamped to
    /// 4..=64) in `storage`; checks the frame size and every buffer's length.
    pub fn new(
        width: usize,
        height: usize,
        tile: usize,
        storage: ThresholdStorage<'a>,
    ) -> Result<Self, StorageError> {
        check_frame(width, height)?;
        let sizes = frame_sizes(width, height);
        let fit8 = |b: Buf<'a, u8>, id| b.fit(id, ThresholdStorage::len(&sizes, id));
        let s = storage;
        let mut t = Thresholder {
            width,
            height,
            tile: 0,
            tiles_x: 0,
            tiles_y: 0,
            tmin: fit8(s.tile_min, BufferId::TileMin)?,
            tmax: fit8(s.tile_max, BufferId::TileMax)?,
            thresh: s.tile_threshold.fit(
                BufferId::TileThreshold,
                ThresholdStorage::len(&sizes, BufferId::TileThreshold),
            )?,
            flat: s.tile_flat.fit(
                BufferId::TileFlat,
                ThresholdStorage::len(&sizes, BufferId::TileFlat),
            )?,
            smin: fit8(s.spread_min, BufferId::SpreadMin)?,
            smax: fit8(s.spread_max, BufferId::SpreadMax)?,
            col_min: fit8(s.column_min, BufferId::ColumnMin)?,
            col_max: fit8(s.column_max, BufferId::ColumnMax)?,
            prev_row: s.previous_row.fit(
                BufferId::PreviousRow,
                ThresholdStorage::len(&sizes, BufferId::PreviousRow),
            )?,
            smooth: fit8(s.smooth, BufferId::Smooth)?,
            smooth2: fit8(s.smooth_twice, BufferId::SmoothTwice)?,
            ring: s.smooth_ring.fit(
                BufferId::SmoothRing,
                ThresholdStorage::len(&sizes, BufferId::SmoothRing),
            )?,
            smoothed: false,
            noise: 0,
            edge_range: 255,
        };
        t.set_tile(tile);
        Ok(t)
    }

    /// Starts over with tiles of `tile` pixels (clamped to 4..=64): every buffer and
    /// statistic as a new stage has them. Allocates nothing (the per-tile buffers were
    /// sized for the smallest tile).
    pub fn set_tile(&mut self, tile: usize) {
        let tile = tile.clamp(MIN_TILE, MAX_TILE);
        self.tile = tile;
        self.tiles_x = self.width.div_ceil(tile);
        self.tiles_y = self.height.div_ceil(tile);
        for b in [
            &mut self.tmin,
            &mut self.tmax,
            &mut self.smin,
            &mut self.smax,
        ] {
            b.fill(0);
        }
        self.thresh.fill(0);
        self.flat.fill(false);
        for b in [
            &mut self.col_min,
            &mut self.col_max,
            &mut self.smooth,
            &mut self.smooth2,
        ] {
            b.fill(0);
        }
        self.prev_row.fill(0);
        self.ring.fill(0);
        self.smoothed = false;
        self.noise = 0;
        self.edge_range = 255;
    }

    /// Whether the last frame was thresholded from its 3 x 3 average (heavy noise).
    pub fn smoothed(&self) -> bool {
        self.smoothed
    }

    /// The 3 x 3 average of the last frame when it was smoothed (see [`Thresholder::smoothed`]).
    pub fn smoothed_view(&self) -> Option<GrayView<'_>> {
        if !self.smoothed {
            return None;
        }
        GrayView::grey(&self.smooth, self.width, self.height).ok()
    }

    /// Spread reached by one tile in twenty in the last frame (before smoothing), grey levels:
    /// the contrast of its strongest edges.
    pub fn edge_range(&self) -> u16 {
        self.edge_range
    }

    /// Noise range of the last frame, grey levels: the spread of the quietest quarter of the
    /// tiles (after smoothing, when the frame was smoothed).
    pub fn noise(&self) -> u16 {
        self.noise
    }

    /// Tile side in pixels this stage was built for.
    pub fn tile(&self) -> usize {
        self.tile
    }

    /// Thresholds `view` into `out` with the method and constants in `params`.
    /// `view` and `out` must have the size this stage was built for (checked by the detector).
    pub fn run(&mut self, view: &GrayView, params: &Params, out: &mut BinaryImage<'_>) {
        debug_assert_eq!((view.width(), view.height()), (self.width, self.height));
        match params.threshold {
            ThresholdMethod::Tiles => {
                let mut noise = self.tile_extremes(view);
                // Noise matters relative to the tags' contrast: in a dim frame ink and paper
                // are only a few noise ranges apart, in a bright one the same noise is
                // harmless, and so it is beside a dark table, where paper is the only light.
                let limit = params.smooth_noise as u16;
                let heavy =
                    |noise: u16| limit > 0 && noise >= 6 && noise * 100 >= limit * self.edge_range;
                if heavy(noise) {
                    // A busy table (a check cloth, wood grain, print) spreads every tile as
                    // noise does, but its neighbouring pixels mostly agree: a range far above
                    // what the pixel-to-pixel differences allow is texture, and the noise is
                    // what they allow.
                    let allowed = diff_noise(view, self.tile);
                    if f32::from(noise) >= TEXTURE_FACTOR * f32::from(allowed) {
                        noise = allowed;
                    }
                }
                self.smoothed = heavy(noise);
                let consts = (
                    if self.smoothed {
                        params.min_contrast / 2
                    } else {
                        params.min_contrast
                    },
                    params.min_contrast_percent.min(100),
                    params.tile_spread.min(3) as usize,
                    params.split_percent.clamp(10, 90) as u16,
                );
                if self.smoothed {
                    // Heavy sensor noise breaks thin ink into fragments: threshold a 3 x 3
                    // average instead (noise / 3); corners are still refined on the frame.
                    self.smooth3(view);
                    let buf = core::mem::take(&mut self.smooth);
                    let mut twice = core::mem::take(&mut self.smooth2);
                    let very = noise * 100 >= params.smooth_twice as u16 * self.edge_range;
                    if let Ok(sv) = GrayView::grey(&buf, self.width, self.height) {
                        if very {
                            box3(&sv, &mut self.ring, &mut twice);
                        }
                        let src = if very { &twice } else { &buf };
                        if let Ok(tv) = GrayView::grey(src, self.width, self.height) {
                            // Measured again on what is thresholded: smoothing lowers a
                            // noise range, not a texture's, which keeps the cap.
                            noise = self.tile_extremes(&tv).min(noise);
                            self.tiles(&tv, noise, consts.0, consts.1, consts.2, consts.3, out);
                        }
                    }
                    self.smooth = buf;
                    self.smooth2 = twice;
                } else {
                    self.tiles(view, noise, consts.0, consts.1, consts.2, consts.3, out);
                }
                self.noise = noise;
            }
            ThresholdMethod::Wellner => {
                self.wellner(view, params.wellner_window, params.wellner_percent, out)
            }
        }
    }

    /// Steps 1 and 2 of the tile method: every tile's minimum and maximum, and the frame's
    /// noise range (the spread of the quietest quarter of the tiles, grey levels).
    fn tile_extremes(&mut self, view: &GrayView) -> u16 {
        let (t, tx, ty) = (self.tile, self.tiles_x, self.tiles_y);
        let step = view.step();
        // 1. Minimum and maximum of every tile, a row of tiles at a time: first element-wise
        //    over the tile's rows (plain slice loops, which compile to vector min/max),
        //    then across each tile.
        for j in 0..ty {
            let y0 = j * t;
            let y1 = ((j + 1) * t).min(self.height);
            let n = view.row(y0).len();
            let cmin = &mut self.col_min[..n];
            let cmax = &mut self.col_max[..n];
            cmin.copy_from_slice(view.row(y0));
            cmax.copy_from_slice(view.row(y0));
            // Two rows at a time: their own minimum and maximum first, then the columns'.
            let mut y = y0 + 1;
            while y + 1 < y1 {
                let (ra, rb) = (&view.row(y)[..n], &view.row(y + 1)[..n]);
                for (((lo, hi), &a), &b) in cmin.iter_mut().zip(cmax.iter_mut()).zip(ra).zip(rb) {
                    *lo = (*lo).min(a.min(b));
                    *hi = (*hi).max(a.max(b));
                }
                y += 2;
            }
            if y < y1 {
                let row = &view.row(y)[..n];
                for ((lo, hi), &p) in cmin.iter_mut().zip(cmax.iter_mut()).zip(row) {
                    *lo = (*lo).min(p);
                    *hi = (*hi).max(p);
                }
            }
            let lo_row = &mut self.tmin[j * tx..(j + 1) * tx];
            let hi_row = &mut self.tmax[j * tx..(j + 1) * tx];
            if t == 8 && step == 1 && n == self.width && n & 7 == 0 {
                // Whole tiles only: each tile's eight columns reduced as one small array
                // (a horizontal vector minimum and maximum).
                for ((lo, hi), (a, b)) in lo_row
                    .iter_mut()
                    .zip(hi_row.iter_mut())
                    .zip(cmin.chunks_exact(8).zip(cmax.chunks_exact(8)))
                {
                    *lo = a.iter().copied().fold(u8::MAX, u8::min);
                    *hi = b.iter().copied().fold(0, u8::max);
                }
            } else if t == 8 && step == 1 && n == self.width {
                // Eight pixels per tile: one 64-bit word each, folded in three steps.
                for (i, (lo, hi)) in lo_row.iter_mut().zip(hi_row.iter_mut()).enumerate() {
                    let a = word_at(cmin, 8 * i);
                    let b = word_at(cmax, 8 * i);
                    let valid = (self.width - 8 * i).min(8);
                    // Bytes past the frame edge must not win: pad them neutrally.
                    let pad = if valid == 8 { 0 } else { !0u64 << (8 * valid) };
                    let wa = a | pad;
                    let m = min8(wa, wa >> 32);
                    let m = min8(m, m >> 16);
                    let l = min8(m, m >> 8) as u8;
                    let wb = b & !pad;
                    let m = max8(wb, wb >> 32);
                    let m = max8(m, m >> 16);
                    let h = max8(m, m >> 8) as u8;
                    *lo = l;
                    *hi = h;
                }
            } else {
                for i in 0..tx {
                    let a = i * t * step;
                    let b = ((i + 1) * t * step).min(n);
                    let (mut lo, mut hi) = (255u8, 0u8);
                    let mut k = a;
                    while k < b {
                        lo = lo.min(cmin[k]);
                        hi = hi.max(cmax[k]);
                        k += step;
                    }
                    lo_row[i] = lo;
                    hi_row[i] = hi;
                }
            }
        }
        // 2. The sensor noise sets a floor for the contrast: a quarter of the tiles are
        //    bare table or paper, whose spread is noise and texture alone.
        let mut hist = [0u32; 256];
        let mut clipped = 0u32;
        // The per-tile buffers are sized for the smallest tile: this tile size uses the start.
        let tiles = tx * ty;
        for (&lo, &hi) in self.tmin[..tiles].iter().zip(self.tmax[..tiles].iter()) {
            hist[(hi - lo) as usize] += 1;
            clipped += (hi == lo && (lo <= CLIP_BLACK || lo >= CLIP_WHITE)) as u32;
        }
        // The spread that one tile in twenty reaches: the contrast of the frame's strongest
        // edges, ink against paper where there are tags.
        let twentieth = (tx * ty) as u32 / 20;
        let mut acc = 0;
        self.edge_range = 255;
        for (v, &n) in hist.iter().enumerate().rev() {
            acc += n;
            if acc > twentieth {
                self.edge_range = v as u16;
                break;
            }
        }
        // Clipped tiles (black below the black level, or saturated) have no spread at all
        // and say nothing about the noise: leave them out. A flat tile at a mid level is a
        // noise-free frame's (a rendered test card's) and counts.
        let quarter = ((tx * ty) as u32 - clipped) / 4;
        hist[0] -= clipped;
        let mut acc = 0;
        let mut noise = 0u16;
        for (v, &n) in hist.iter().enumerate() {
            acc += n;
            if acc > quarter {
                noise = v as u16;
                break;
            }
        }
        noise
    }

    /// 3 x 3 box average of `view` into `self.smooth`.
    #[inline(never)]
    fn smooth3(&mut self, view: &GrayView) {
        box3(view, &mut self.ring, &mut self.smooth);
    }

    #[allow(clippy::too_many_arguments)] // the tile method's constants, each documented in Params
    fn tiles(
        &mut self,
        view: &GrayView,
        noise: u16,
        min_contrast: u8,
        percent: u8,
        spread: usize,
        split: u16,
        out: &mut BinaryImage,
    ) {
        let (t, tx, ty) = (self.tile, self.tiles_x, self.tiles_y);
        let step = view.step();
        // Spreading over more tiles widens the noise range too.
        let floor = (noise * if spread > 0 { 7 } else { 5 } / 4).max(min_contrast as u16);
        // 3. Spread over the neighbourhood; threshold where the contrast is enough.
        //    Separable: along each row of tiles first, then down the columns, each pass a
        //    few whole-row minima and maxima the compiler vectorises.
        for j in 0..ty {
            let r = j * tx..(j + 1) * tx;
            spread_row(
                &self.tmin[r.clone()],
                &mut self.smin[r.clone()],
                spread,
                u8::min,
            );
            spread_row(&self.tmax[r.clone()], &mut self.smax[r], spread, u8::max);
        }
        let mut col_lo = [0u8; MAX_TILES_X];
        let mut col_hi = [0u8; MAX_TILES_X];
        let (col_lo, col_hi) = (&mut col_lo[..tx], &mut col_hi[..tx]);
        for j in 0..ty {
            let (a, b) = (j.saturating_sub(spread), (j + spread + 1).min(ty));
            col_lo.copy_from_slice(&self.smin[a * tx..(a + 1) * tx]);
            col_hi.copy_from_slice(&self.smax[a * tx..(a + 1) * tx]);
            for jj in a + 1..b {
                let row = jj * tx..(jj + 1) * tx;
                for (c, &v) in col_lo.iter_mut().zip(&self.smin[row.clone()]) {
                    *c = (*c).min(v);
                }
                for (c, &v) in col_hi.iter_mut().zip(&self.smax[row]) {
                    *c = (*c).max(v);
                }
            }
            for i in 0..tx {
                let (lo, hi) = (col_lo[i], col_hi[i]);
                let d = (hi - lo) as u16;
                let relative = d * 100 >= hi as u16 * percent as u16;
                let k = j * tx + i;
                let (own_lo, own_hi) = (self.tmin[k] as u16, self.tmax[k] as u16);
                self.thresh[k] = if d >= floor && relative {
                    if own_hi - own_lo < floor {
                        // A flat tile beside contrast goes wholly to one side, split at a
                        // quarter of the range: ink sits at the bottom of it, while paper in
                        // a shadow next to lit paper sits well above, though below the middle.
                        if (own_lo + own_hi) / 2 < lo as u16 + d / 4 {
                            256
                        } else {
                            0
                        }
                    } else {
                        // Below the middle only where the contrast stands well clear of the
                        // noise (with heavy noise the ink's own spread needs the middle), and
                        // only where the range is deep: ink beside lit paper, or a shadow edge
                        // whose shaded paper sits low in the range. Where the darkest level
                        // is still a good fraction of the brightest (a dim room, or the thin
                        // blurred border of a small tag that never reaches full ink) the
                        // middle keeps that border whole.
                        let deep = (lo as u16) * 100 < hi as u16 * SHALLOW_RANGE_PERCENT;
                        let at = if d >= 4 * noise.max(1) && deep {
                            split
                        } else {
                            50
                        };
                        lo as u16 + (d * at).div_ceil(100)
                    }
                } else {
                    NO_THRESHOLD
                };
            }
        }
        // 4. Tiles without contrast inherit from the nearest tiles with contrast, and then
        //    go wholly to one side: they hold noise and texture only, and splitting them at a
        //    borrowed threshold would turn a table near that level into salt and pepper.
        for (f, &th) in self.flat[..tx * ty].iter_mut().zip(self.thresh.iter()) {
            *f = th == NO_THRESHOLD;
        }
        self.fill_missing();
        for k in 0..tx * ty {
            if self.flat[k] {
                let mid = (self.tmin[k] as u16 + self.tmax[k] as u16).div_ceil(2);
                self.thresh[k] = if mid < self.thresh[k] { 256 } else { 0 };
            }
        }
        // 5. Compare each pixel with its tile's threshold and pack the bits: eight pixels
        //    at a time with byte-wise comparisons in a 64-bit word where the tile allows.
        let wpr = out.words_per_row;
        if t == 8 && (step == 1 || step == 2) {
            self.binarize8(view, out);
            return;
        }
        let fast = t % 8 == 0;
        for y in 0..self.height {
            let row = view.row(y);
            let trow = &self.thresh[(y / t) * tx..(y / t) * tx + tx];
            let orow = &mut out.bits[y * wpr..(y + 1) * wpr];
            orow.fill(0);
            for (i, &th) in trow.iter().enumerate() {
                let x0 = i * t;
                let x1 = (x0 + t).min(self.width);
                let mut x = x0;
                while x < x1 {
                    let n = (x1 - x).min(8);
                    let bits: u64 = if th == 0 {
                        0
                    } else if th > 255 {
                        (1u64 << n) - 1
                    } else if fast && n == 8 {
                        if step == 1 {
                            less8(word_at(row, x), th as u8) as u64
                        } else {
                            let lo = less8(word_at(row, 2 * x), th as u8);
                            let hi = less8(word_at(row, 2 * x + 8), th as u8);
                            (even_bits(lo) | (even_bits(hi) << 4)) as u64
                        }
                    } else {
                        let mut m = 0u64;
                        for k in 0..n {
                            m |= (((row[(x + k) * step] as u16) < th) as u64) << k;
                        }
                        m
                    };
                    let (wi, off) = (x / 64, x % 64);
                    orow[wi] |= bits << off;
                    if off + n > 64 {
                        orow[wi + 1] |= bits >> (64 - off);
                    }
                    x += n;
                }
            }
        }
    }

    /// Step 5 for the default 8-pixel tiles: one tile is one byte of the output word.
    #[inline(never)]
    fn binarize8(&self, view: &GrayView, out: &mut BinaryImage) {
        let tx = self.tiles_x;
        let wpr = out.words_per_row;
        let step = view.step();
        let full = self.width / 8;
        for j in 0..self.tiles_y {
            let trow = &self.thresh[j * tx..j * tx + tx];
            let (y0, y1) = (8 * j, (8 * j + 8).min(self.height));
            let mut rows: [&[u8]; 8] = [&[]; 8];
            for (k, r) in rows.iter_mut().enumerate().take(y1 - y0) {
                *r = view.row(y0 + k);
            }
            let rows = &rows[..y1 - y0];
            // Eight tiles make one output word, the same eight for the tile's rows: flat
            // tiles (most of a table) are all paper or all ink and need no pixel read.
            for wi in 0..wpr {
                let first = wi * 8;
                let last = (first + 8).min(full);
                let (mut ink, mut read) = (0u64, 0u8);
                for (k, &th) in trow.iter().enumerate().take(last).skip(first) {
                    if th > 255 {
                        ink |= 0xff << (8 * (k - first));
                    } else if th != 0 {
                        read |= 1 << (k - first);
                    }
                }
                for y in y0..y1 {
                    out.bits[y * wpr + wi] = ink;
                }
                // Tile by tile down its rows, the tile's threshold held throughout.
                let mut r = read;
                while r != 0 {
                    let k = r.trailing_zeros() as usize;
                    r &= r - 1;
                    let i = first + k;
                    let th = trow[i] as u8;
                    for (y, row) in (y0..y1).zip(rows.iter()) {
                        let m = if step == 1 {
                            less8(word_at(row, 8 * i), th)
                        } else {
                            let lo = less8(word_at(row, 16 * i), th);
                            let hi = less8(word_at(row, 16 * i + 8), th);
                            even_bits(lo) | (even_bits(hi) << 4)
                        };
                        out.bits[y * wpr + wi] |= (m as u64) << (8 * k);
                    }
                }
            }
            // A last, partial tile.
            for (y, row) in (y0..y1).zip(rows.iter()) {
                let orow = &mut out.bits[y * wpr..(y + 1) * wpr];
                for x in full * 8..self.width {
                    if (row[x * step] as u16) < trow[x / 8] {
                        orow[x / 64] |= 1 << (x % 64);
                    }
                }
            }
        }
    }

    #[inline(never)]
    fn fill_missing(&mut self) {
        let (tx, ty) = (self.tiles_x, self.tiles_y);
        let thresh = &mut self.thresh[..tx * ty];
        if thresh.iter().all(|&v| v == NO_THRESHOLD) {
            // No contrast anywhere: the whole frame is paper.
            thresh.fill(0);
            return;
        }
        // Each pass gives a missing tile the mean of its 4-neighbours that have a value, so
        // values spread one tile per pass from the nearest tiles with contrast. Passes run
        // forward then backward, so most tiles settle in two or three passes.
        let mut missing = thresh.iter().filter(|&&v| v == NO_THRESHOLD).count();
        let mut forward = true;
        while missing > 0 {
            for n in 0..tx * ty {
                let k = if forward { n } else { tx * ty - 1 - n };
                if thresh[k] != NO_THRESHOLD {
                    continue;
                }
                let (i, j) = (k % tx, k / tx);
                let mut sum = 0u32;
                let mut cnt = 0u32;
                for (ok, kk) in [
                    (i > 0, k.wrapping_sub(1)),
                    (i + 1 < tx, k + 1),
                    (j > 0, k.wrapping_sub(tx)),
                    (j + 1 < ty, k + tx),
                ] {
                    if ok && thresh[kk] != NO_THRESHOLD {
                        sum += thresh[kk] as u32;
                        cnt += 1;
                    }
                }
                if let Some(mean) = sum.checked_div(cnt) {
                    thresh[k] = mean as u16;
                    missing -= 1;
                }
            }
            forward = !forward;
        }
    }

    fn wellner(&mut self, view: &GrayView, window: u16, percent: u8, out: &mut BinaryImage) {
        // Running sum g ~ s * mean over the last s pixels, in 8 fractional bits.
        let s = window.max(2) as u32;
        let keep = 100u32.saturating_sub(percent.min(99) as u32);
        let step = view.step();
        let wpr = out.words_per_row;
        for y in 0..self.height {
            let row = view.row(y);
            // Start each row from the row's first pixel, so the frame edge is not a false edge.
            let mut g = row[0] as u32 * s;
            let orow = &mut out.bits[y * wpr..(y + 1) * wpr];
            orow.fill(0);
            let mut k = 0;
            for x in 0..self.width {
                let p = row[k] as u32;
                k += step;
                g = g - g / s + p;
                // Average this row's sum with the row above's (the first row uses itself).
                let above = if y == 0 { g } else { self.prev_row[x] };
                self.prev_row[x] = g;
                let avg = (g + above) / 2;
                // Ink when p < (avg / s) * keep / 100, in integers: p * s * 100 < avg * keep.
                if p * s * 100 < avg * keep {
                    orow[x / 64] |= 1 << (x % 64);
                }
            }
        }
    }
}

/// Rows apart that [`diff_noise`] samples: 30 rows of a 640x480 frame, about 0.1 M
/// instructions, only on frames whose tiles look noisy.
const DIFF_ROWS: usize = 16;
/// A flat tile's noise range over the median difference of neighbouring pixels under white
/// noise: the range of 64 samples is about 4.8 sigma, the median difference 0.95 sigma.
const RANGE_PER_DIFF: f32 = 5.0;
/// How many times what the pixel differences allow ([`diff_noise`]) the tiles' noise range
/// must be before it is taken for a texture: noise that a camera's compression has made to
/// vary less from pixel to pixel stays below it (on the tuning frames noisy ones reach 1.4
/// and keep their measured range), a check cloth (44 against 19) does not; at 2 a third of
/// the tags the cap finds on the textured tuning frames are lost again.
const TEXTURE_FACTOR: f32 = 1.5;

/// The noise range (grey levels, as [`Thresholder::noise`] measures it on flat tiles) that
/// the differences between horizontally neighbouring pixels allow: [`RANGE_PER_DIFF`] times
/// their median (interpolated within its grey level), over every [`DIFF_ROWS`]-th row from
/// the middle of the first row of tiles. Noise moves every pixel against its neighbour, a
/// texture's edges only a few.
fn diff_noise(view: &GrayView, tile: usize) -> u16 {
    let mut hist = [0u32; 256];
    let mut n = 0u32;
    let step = view.step();
    for y in (tile / 2..view.height()).step_by(DIFF_ROWS) {
        let row = view.row(y);
        if step == 1 {
            for p in row.windows(2) {
                hist[p[0].abs_diff(p[1]) as usize] += 1;
            }
            n += row.len().saturating_sub(1) as u32;
        } else {
            let mut it = row.iter().step_by(step);
            if let Some(mut prev) = it.next().copied() {
                for &p in it {
                    hist[prev.abs_diff(p) as usize] += 1;
                    prev = p;
                    n += 1;
                }
            }
        }
    }
    // Differences of d stand for d - 0.5..d + 0.5 (0 for 0..0.5): the median within them.
    let half = n as f32 * 0.5;
    let mut below = 0.0f32;
    for (d, &c) in hist.iter().enumerate() {
        let c = c as f32;
        if c > 0.0 && below + c >= half {
            let (lo, width) = if d == 0 {
                (0.0, 0.5)
            } else {
                (d as f32 - 0.5, 1.0)
            };
            let median = lo + width * (half - below) / c;
            return libm::ceilf(RANGE_PER_DIFF * median).clamp(1.0, 255.0) as u16;
        }
        below += c;
    }
    u16::MAX
}

/// 3 x 3 box average of `view` into `out` (`width * height`, row major), in integers: one
/// row of horizontal sums per row of the window, kept in `ring` (three rows).
fn box3(view: &GrayView, ring: &mut [u16], out: &mut [u8]) {
    let (w, h) = (view.width(), view.height());
    if w < 2 || h < 2 {
        for y in 0..h {
            for x in 0..w {
                out[y * w + x] = view.get(x, y);
            }
        }
        return;
    }
    let step = view.step();
    let hsum = |row: &[u8], out: &mut [u16]| {
        if step == 1 {
            let row = &row[..w];
            out[0] = 2 * row[0] as u16 + row[1] as u16;
            // Three shifted slices (vector adds), not windows.
            for (((o, &a), &b), &c) in out[1..w - 1]
                .iter_mut()
                .zip(&row[..w - 2])
                .zip(&row[1..w - 1])
                .zip(&row[2..])
            {
                *o = a as u16 + b as u16 + c as u16;
            }
            out[w - 1] = row[w - 2] as u16 + 2 * row[w - 1] as u16;
        } else {
            let p = |x: usize| row[x * step] as u16;
            out[0] = 2 * p(0) + p(1);
            for (x, o) in out.iter_mut().enumerate().take(w - 1).skip(1) {
                *o = p(x - 1) + p(x) + p(x + 1);
            }
            out[w - 1] = p(w - 2) + 2 * p(w - 1);
        }
    };
    hsum(view.row(0), &mut ring[..w]);
    hsum(view.row(1), &mut ring[w..2 * w]);
    for y in 0..h {
        if y >= 1 && y + 1 < h {
            let k = (y + 1) % 3;
            hsum(view.row(y + 1), &mut ring[k * w..(k + 1) * w]);
        }
        let (a, b, c) = (y.saturating_sub(1) % 3, y % 3, (y + 1).min(h - 1) % 3);
        let o = &mut out[y * w..(y + 1) * w];
        let (ra, rb, rc) = (
            &ring[a * w..(a + 1) * w],
            &ring[b * w..(b + 1) * w],
            &ring[c * w..(c + 1) * w],
        );
        for (((o, &p), &q), &r) in o.iter_mut().zip(ra).zip(rb).zip(rc) {
            // Division by 9 as a multiply: 7282 / 65536 = 1 / 9 to 4e-5, rounded:
            // (s * 7282 + 32768) >> 16, from the product's high and low 16 bits (vector
            // 16-bit multiplies; the sum of nine pixels is below 2^12).
            let s = p + q + r;
            let hi = ((s as u32 * 7282) >> 16) as u16;
            let lo = s.wrapping_mul(7282);
            *o = (hi + (lo >> 15)) as u8;
        }
    }
}

/// Eight bytes of `row` from `at` as a little-endian word (zero-padded past the end).
#[inline]
fn word_at(row: &[u8], at: usize) -> u64 {
    if let Some(b) = row.get(at..at + 8) {
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        return u64::from_le_bytes(a);
    }
    let mut a = [0u8; 8];
    let end = row.len().min(at + 8);
    if at < end {
        a[..end - at].copy_from_slice(&row[at..end]);
    }
    u64::from_le_bytes(a)
}

/// Bit k set when byte k of `x` is below `th` (unsigned, byte-wise, no branches).
#[inline]
fn less8(x: u64, th: u8) -> u8 {
    // With t = th or th - 128 (whichever is below 128, or 128), every byte of (x | H) - t
    // is 128 + (low seven bits of x) - t, in 0..=254: no borrow crosses bytes, and its high
    // bit says the low seven bits are >= t. A byte is below th <= 128 when neither its own
    // high bit nor that one is set, and below th > 128 when not both are.
    const H: u64 = 0x8080_8080_8080_8080;
    let lt = if th <= 128 {
        !(x | ((x | H) - u64::from_ne_bytes([th; 8]))) & H
    } else {
        !(x & ((x | H) - u64::from_ne_bytes([th - 128; 8]))) & H
    };
    // Gather the eight high bits into one byte: byte k's bit lands at bit 56 + k.
    (((lt >> 7).wrapping_mul(0x0102_0408_1020_4080)) >> 56) as u8
}

/// High bit of each byte set where the byte of `x` is below that of `y` (unsigned).
#[inline]
fn lt_bytes(x: u64, y: u64) -> u64 {
    const H: u64 = 0x8080_8080_8080_8080;
    let d = (x | H) - (y & !H);
    ((!x & y) | (!(x ^ y) & !d)) & H
}

/// Byte-wise minimum of two words.
#[inline]
fn min8(a: u64, b: u64) -> u64 {
    let m = (lt_bytes(a, b) >> 7) * 0xff;
    (a & m) | (b & !m)
}

/// Byte-wise maximum of two words.
#[inline]
fn max8(a: u64, b: u64) -> u64 {
    let m = (lt_bytes(a, b) >> 7) * 0xff;
    (b & m) | (a & !m)
}

/// Bits 0, 2, 4, 6 of `m` packed into bits 0..4 (the luma bytes of a YUYV word).
#[inline]
fn even_bits(m: u8) -> u8 {
    let m = m & 0x55;
    let m = (m | (m >> 1)) & 0x33;
    (m | (m >> 2)) & 0x0f
}

#[cfg(test)]
mod tests {
    use super::{diff_noise, spread_row, BinaryImage, GrayView};

    /// Despeckling flips exactly the pixels of the area, off its edge, that differ from all
    /// four neighbours in the image as it was (read pixel by pixel), on areas one to three
    /// words wide and speckled at random, and leaves everything outside the area alone.
    #[test]
    fn despeckle_flips_the_lone_pixels_of_the_image_as_it_was() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for (w, h, aw, ah) in [
            (160, 40, 160, 40),
            (130, 30, 71, 25),
            (64, 12, 64, 12),
            (200, 9, 150, 9),
        ] {
            let mut b = BinaryImage::boxed(w, h).unwrap();
            for y in 0..h {
                for x in 0..w {
                    // About one pixel in three ink, so lone ink and lone paper both occur.
                    b.set(x, y, next() % 3 == 0);
                }
            }
            let before: std::vec::Vec<bool> = (0..w * h)
                .map(|i| b.get((i % w) as isize, (i / w) as isize))
                .collect();
            let at = |x: usize, y: usize| before[y * w + x];
            b.despeckle(aw, ah);
            let mut flipped = 0;
            for y in 0..h {
                for x in 0..w {
                    let inner = x >= 1 && y >= 1 && x + 1 < aw && y + 1 < ah;
                    let lone = inner && {
                        let v = at(x, y);
                        [at(x - 1, y), at(x + 1, y), at(x, y - 1), at(x, y + 1)]
                            .iter()
                            .all(|&n| n != v)
                    };
                    let now = b.get(x as isize, y as isize);
                    assert_eq!(now, at(x, y) ^ lone, "{w}x{h} area {aw}x{ah}: ({x}, {y})");
                    flipped += lone as usize;
                }
            }
            assert!(flipped > 0, "{w}x{h}: no lone pixel to flip");
        }
    }

    /// The vectorised spread gives each tile the extreme of its window cut to the row, as
    /// a plain loop over the window does.
    #[test]
    fn a_rows_spread_is_the_extreme_over_each_tiles_window() {
        let mut x = 12345u32;
        for n in [1usize, 2, 3, 7, 80] {
            let src: [u8; 80] = core::array::from_fn(|_| {
                x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
                (x >> 16) as u8
            });
            let src = &src[..n];
            for s in 0..=3usize {
                let (mut lo, mut hi) = ([0u8; 80], [0u8; 80]);
                spread_row(src, &mut lo[..n], s, u8::min);
                spread_row(src, &mut hi[..n], s, u8::max);
                for i in 0..n {
                    let w = &src[i.saturating_sub(s)..(i + s + 1).min(n)];
                    assert_eq!(lo[i], *w.iter().min().unwrap(), "n {n} s {s} i {i}");
                    assert_eq!(hi[i], *w.iter().max().unwrap(), "n {n} s {s} i {i}");
                }
            }
        }
    }

    /// A check cloth spreads every 8 x 8 tile but barely moves neighbouring pixels; white
    /// noise moves both: the difference cap keeps the first and passes the second.
    #[test]
    fn pixel_differences_tell_a_texture_from_noise() {
        let (w, h) = (160usize, 96usize);
        let checks: Vec<u8> = (0..w * h)
            .map(|i| {
                if ((i % w) / 5 + (i / w) / 5) % 2 == 0 {
                    60
                } else {
                    190
                }
            })
            .collect();
        let view = GrayView::grey(&checks, w, h).expect("view");
        // Edges every 5 px: a fifth of the differences are 130, the median is 0: the cap
        // is a few levels, far below the tiles' spread of 130.
        let cap = diff_noise(&view, 8);
        assert!((1..=5).contains(&cap), "cap {cap}");
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let noisy: Vec<u8> = (0..w * h)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                // Uniform in 100..=140: range 40 over a tile, median difference about 12.
                (100 + state % 41) as u8
            })
            .collect();
        let view = GrayView::grey(&noisy, w, h).expect("view");
        let cap = diff_noise(&view, 8);
        assert!(
            (60..=120).contains(&cap),
            "cap {cap}: noise must pass its range of 40"
        );
    }

    #[test]
    fn byte_wise_less_than_matches_scalar() {
        let mut seed = 0x1234_5678_9abc_def0u64;
        for _ in 0..20000 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let x = seed;
            let th = (seed >> 13) as u8;
            let mut want = 0u8;
            for k in 0..8 {
                want |= ((((x >> (8 * k)) as u8) < th) as u8) << k;
            }
            assert_eq!(super::less8(x, th), want, "x {x:016x} th {th}");
        }
        for _ in 0..20000 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let (a, b) = (seed, seed.rotate_left(29) ^ 0x5a5a_5a5a_0000_ffff);
            let (lo, hi) = (super::min8(a, b), super::max8(a, b));
            for k in 0..8 {
                let (x, y) = ((a >> (8 * k)) as u8, (b >> (8 * k)) as u8);
                assert_eq!(
                    ((lo >> (8 * k)) as u8, (hi >> (8 * k)) as u8),
                    (x.min(y), x.max(y))
                );
            }
        }
        assert_eq!(super::even_bits(0b0101_0101), 0b1111);
        assert_eq!(super::even_bits(0b0100_0001), 0b1001);
    }

    use super::*;
    use std::vec;
    use std::vec::Vec;

    fn frame(w: usize, h: usize, f: impl Fn(usize, usize) -> u8) -> Vec<u8> {
        let mut v = vec![0; w * h];
        for y in 0..h {
            for x in 0..w {
                v[y * w + x] = f(x, y);
            }
        }
        v
    }

    fn square(x: usize, y: usize) -> bool {
        (40..80).contains(&x) && (30..70).contains(&y)
    }

    #[test]
    fn both_methods_find_a_dark_square_under_a_gradient() {
        let (w, h) = (128, 100);
        // Paper from 120 to 220 left to right, ink at 40% of the local paper level.
        let img = frame(w, h, |x, y| {
            let paper = 120.0 + 100.0 * x as f32 / w as f32;
            (if square(x, y) { paper * 0.4 } else { paper }) as u8
        });
        let view = GrayView::grey(&img, w, h).unwrap();
        for method in [ThresholdMethod::Tiles, ThresholdMethod::Wellner] {
            let params = Params {
                threshold: method,
                wellner_window: 32,
                ..Params::default()
            };
            let mut th = Thresholder::boxed(w, h, params.tile_size as usize).unwrap();
            let mut out = BinaryImage::boxed(w, h).unwrap();
            th.run(&view, &params, &mut out);
            let mut wrong = 0;
            for y in 0..h {
                for x in 0..w {
                    // Wellner lags behind the leading edge by design; judge the interior.
                    let interior = (44..76).contains(&x) && (34..66).contains(&y);
                    let outside = !(36..84).contains(&x) || !(26..74).contains(&y);
                    if (interior && !out.get(x as isize, y as isize))
                        || (outside && out.get(x as isize, y as isize))
                    {
                        wrong += 1;
                    }
                }
            }
            if wrong >= 40 {
                for y in (0..h).step_by(4) {
                    let line: std::string::String = (0..w)
                        .step_by(2)
                        .map(|x| {
                            if out.get(x as isize, y as isize) {
                                '#'
                            } else {
                                '.'
                            }
                        })
                        .collect();
                    std::println!("{line}");
                }
            }
            assert!(wrong < 40, "{method:?}: {wrong} wrong pixels");
        }
    }

    #[test]
    fn large_uniform_ink_area_stays_ink_with_tiles() {
        let (w, h) = (200, 200);
        let img = frame(w, h, |x, y| {
            if (20..180).contains(&x) && (20..180).contains(&y) {
                30
            } else {
                200
            }
        });
        let view = GrayView::grey(&img, w, h).unwrap();
        let params = Params::default();
        let mut th = Thresholder::boxed(w, h, 8).unwrap();
        let mut out = BinaryImage::boxed(w, h).unwrap();
        th.run(&view, &params, &mut out);
        for y in 20..180 {
            for x in 20..180 {
                assert!(
                    out.get(x, y),
                    "pixel {x},{y} inside the ink area read as paper"
                );
            }
        }
        assert!(!out.get(5, 5) && !out.get(195, 100));
    }

    #[test]
    fn flat_frame_is_all_paper() {
        let img = vec![77u8; 64 * 48];
        let view = GrayView::grey(&img, 64, 48).unwrap();
        let mut th = Thresholder::boxed(64, 48, 8).unwrap();
        let mut out = BinaryImage::boxed(64, 48).unwrap();
        th.run(&view, &Params::default(), &mut out);
        assert!((0..48).all(|y| out.row(y).iter().all(|&w| w == 0)));
    }
}
