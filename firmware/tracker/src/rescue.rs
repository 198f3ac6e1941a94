//! Second chance: a window around a hole of a likely lost tag in, that window's borders out,
//! thresholded against the window's own local mean.
//!
//! The frame's tile threshold sees 8 x 8 tiles and their 3 x 3 neighbourhood. Where that
//! neighbourhood spans a shadow edge, a hot spot or a noisy dim patch, a tag's thin quiet
//! zone can read as ink in places; the tag's border then joins the table and no closed
//! border surrounds the tag, though its interior still shows as a hole. Around such a hole
//! (one that no tag of the frame explains) this stage thresholds a small window again, each
//! pixel against the mean of a box about a cell wide around it, so the quiet zone is paper
//! wherever it is brighter than its own surroundings, and traces that window's borders for
//! the detector to fit and decode as usual. It runs only where the first pass left such a
//! hole, so a clean frame costs nothing here.
//!
//! [`Rescue::second_chances`] is step 4 of the detector: it plans the windows (one per hole of
//! a tag's size that no tag found explains, and per outer border that was nearly a quad),
//! spends the frame's window budget ([`MAX_WINDOWS`], [`MAX_WINDOW_PIXELS`]) on them in
//! border order, and decodes what each window shows.

use crate::contour::{Border, ContourParams, ContourStorage, Contours};
use crate::decode::{self, Candidate, DecodeConfig, Detection, Frames};
use crate::quad::{self, Quad, QuadParams, QuadScratch};
#[cfg(feature = "alloc")]
use crate::storage::BufferId;
use crate::storage::{Buf, List, Sizes, StorageError};
use crate::threshold::BinaryImage;
#[cfg(feature = "alloc")]
use crate::threshold::ThresholdStorage;
use crate::view::GrayView;

/// Side of the largest window, pixels: a tag of about 110 px with its quiet zone, or one
/// of 75 px seen corner-on.
pub const WINDOW: usize = 160;
/// Recorded border points of one window.
pub const WINDOW_POINTS: usize = 16_384;
/// Recorded borders of one window.
pub const WINDOW_BORDERS: usize = 512;

impl Sizes {
    /// Sizes of the second-chance window's buffers ([`WindowStorage`]) for a detector of
    /// these sizes: a frame of [`WINDOW`] pixels a side (or the frame's, if smaller) with
    /// the window's own contour limits; only the [`crate::storage::BufferId::Binary`] and contour buffers
    /// are used.
    pub const fn window(&self) -> Sizes {
        Sizes {
            width: if self.width < WINDOW {
                self.width
            } else {
                WINDOW
            },
            height: if self.height < WINDOW {
                self.height
            } else {
                WINDOW
            },
            max_tags: 0,
            max_contour_points: WINDOW_POINTS,
            max_contours: WINDOW_BORDERS,
            max_tracks: 0,
        }
    }
}

/// The second-chance window's memory, sized by [`Sizes::window`] of the detector's sizes.
#[derive(Debug)]
pub struct WindowStorage<'a> {
    /// [`crate::storage::BufferId::Binary`] of the window: the window thresholded again.
    pub binary: Buf<'a, u64>,
    /// The window's border-following buffers.
    pub contours: ContourStorage<'a>,
}

#[cfg(feature = "alloc")]
impl WindowStorage<'static> {
    /// Every buffer of the window of `sizes` (a detector's) in its own allocation, made once.
    pub fn boxed(sizes: &Sizes) -> Result<Self, StorageError> {
        let w = sizes.window();
        Ok(WindowStorage {
            binary: Buf::filled(
                BufferId::Binary,
                ThresholdStorage::len(&w, BufferId::Binary),
                0,
            )?,
            contours: ContourStorage::boxed(&w)?,
        })
    }
}

/// A window of the frame: top-left pixel and size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    /// Frame column of the window's first pixel.
    pub x0: usize,
    /// Frame row of the window's first pixel.
    pub y0: usize,
    /// Width in pixels (at most [`WINDOW`]).
    pub w: usize,
    /// Height in pixels (at most [`WINDOW`]).
    pub h: usize,
}

/// Where [`Rescue::second_chances`] looks, and the first pass's settings it reuses.
#[derive(Debug, Clone, Copy)]
pub struct Seeds<'b> {
    /// The frame's borders, as the contour stage traced them.
    pub borders: &'b [Border],
    /// Indices into `borders` of outer borders that nearly made a quad.
    pub failed: &'b [u32],
    /// The quad stage's size limits.
    pub quad: &'b QuadParams,
    /// The contour stage's settings (a window records no loose holes).
    pub contour: &'b ContourParams,
    /// The threshold's tile side: a hole that is exactly a block of tiles is a flat paper
    /// tile beside ink, not a tag.
    pub tile: u16,
}

/// What [`Rescue::second_chances`] did in one frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SecondChances {
    /// Windows thresholded again.
    pub windows: u32,
    /// Tags found in them.
    pub rescued: u32,
    /// Seeds left without a window: the window budget or count was spent.
    pub skipped: u32,
    /// The detection list filled up.
    pub tags_full: bool,
}

/// The second-chance stage: thresholds and traces one window at a time.
#[derive(Debug)]
pub struct Rescue<'a> {
    binary: BinaryImage<'a>,
    contours: Contours<'a>,
    /// Column sums of the box around the current row.
    columns: [u32; WINDOW],
    /// Running sums of `columns` along the row (entry x: columns 0..x).
    prefix: [u32; WINDOW + 1],
}

impl<'a> Rescue<'a> {
    /// The stage for frames of the detector sizes `sizes`, in `storage`; checks each buffer.
    pub fn new(sizes: &Sizes, storage: WindowStorage<'a>) -> Result<Self, StorageError> {
        let w = sizes.window();
        Ok(Rescue {
            binary: BinaryImage::new(w.width, w.height, storage.binary)?,
            contours: Contours::new(
                w.width,
                w.height,
                w.max_contour_points,
                w.max_contours,
                storage.contours,
            )?,
            columns: [0; WINDOW],
            prefix: [0; WINDOW + 1],
        })
    }

    /// The largest window this stage takes: (width, height).
    pub fn max_size(&self) -> (usize, usize) {
        (self.binary.width(), self.binary.height())
    }

    /// The last window thresholded (for debugging views), in window coordinates.
    pub fn binary(&self) -> &BinaryImage<'a> {
        &self.binary
    }

    /// The borders of the last window, in window coordinates.
    pub fn contours(&self) -> &Contours<'a> {
        &self.contours
    }

    /// Step 4: a second chance around every hole among the frame's borders (`seeds`) of a
    /// tag's size that no tag in `detections` explains, and around each outer border that
    /// nearly made a quad; tags found are added to `detections`. Noisy frames also take
    /// such borders without a hole.
    pub fn second_chances(
        &mut self,
        frames: &Frames,
        cfg: &DecodeConfig,
        seeds: &Seeds,
        scratch: &mut QuadScratch,
        detections: &mut List<Detection>,
    ) -> SecondChances {
        let (borders, failed, qp, tile) = (seeds.borders, seeds.failed, seeds.quad, seeds.tile);
        let cp = seeds.contour;
        let mut out = SecondChances::default();
        let wcp = ContourParams {
            min_loose_hole_perimeter: u32::MAX,
            ..*cp
        };
        let min_hole = (MIN_HOLE_SHARE * qp.min_area).max(6.0);
        let (max_w, max_h) = self.max_size();
        let (frame_w, frame_h) = (frames.view.width(), frames.view.height());
        let mut budget = MAX_WINDOW_PIXELS;
        let seeds = borders.iter().map(|b| (b, false)).chain(
            failed
                .iter()
                .filter(|&&i| {
                    // A tag's border holds its interior: blobs without a hole are no tag,
                    // except in a noisy frame, where the interior's holes break open too.
                    frames.noisy
                        || borders
                            .iter()
                            .any(|h| h.is_hole && h.parent == i && h.area >= min_hole)
                })
                .map(|&i| (&borders[i as usize], true)),
        );
        for (h, outer_seed) in seeds {
            if out.tags_full {
                break;
            }
            if !outer_seed && (!h.is_hole || h.area < min_hole) {
                continue;
            }
            let ext = (h.bbox[2] - h.bbox[0]).max(h.bbox[3] - h.bbox[1]) as usize + 1;
            if ext < 3
                || ext > max_w.min(max_h).saturating_sub(20)
                || tile_block(&h.bbox, tile)
                || detections.iter().any(|d| inside(&d.corners, h.centroid))
            {
                continue;
            }
            let cx = (h.bbox[0] as usize + h.bbox[2] as usize) / 2;
            let cy = (h.bbox[1] as usize + h.bbox[3] as usize) / 2;
            // A hole may be a tag's interior (0.6 of its side): the window reaches well past
            // it. An outer border is the tag already.
            let half = if outer_seed {
                ext * OUTER_WINDOW_SCALE / 200
            } else {
                // A small hole may be a single code cell, a fifth of the side.
                (ext * CELL_WINDOW_SCALE / 200)
                    .min(CELL_WINDOW_HALF)
                    .max(ext * WINDOW_SCALE / 200)
            } + 4;
            let (ww, wh) = ((2 * half + 1).min(max_w), (2 * half + 1).min(max_h));
            let win = Window {
                x0: cx.saturating_sub(ww / 2).min(frame_w - ww),
                y0: cy.saturating_sub(wh / 2).min(frame_h - wh),
                w: ww,
                h: wh,
            };
            if ww * wh > budget || out.windows >= MAX_WINDOWS {
                out.skipped += 1;
                continue;
            }
            budget -= ww * wh;
            // An outer border spans the whole tag, twice a hole's share of it.
            let radius = (ext
                / if outer_seed {
                    2 * RADIUS_DIV
                } else {
                    RADIUS_DIV
                })
            .clamp(2, 4);
            out.windows += 1;
            self.run(&frames.levels, win, radius, RESCUE_PERCENT, &wcp);
            let origin = [win.x0 as f32, win.y0 as f32];
            let local = [h.centroid[0] - origin[0], h.centroid[1] - origin[1]];
            let wc = &self.contours;
            let wborders = wc.borders();
            for (wi, b) in wborders.iter().enumerate() {
                if b.is_hole
                    || b.len == 0
                    || local[0] < b.bbox[0] as f32
                    || local[0] > b.bbox[2] as f32
                    || local[1] < b.bbox[1] as f32
                    || local[1] > b.bbox[3] as f32
                {
                    continue;
                }
                let Ok(mut rough) = quad::fit(wc.points(b), qp, scratch) else {
                    continue;
                };
                for c in rough.iter_mut() {
                    c[0] += origin[0];
                    c[1] += origin[1];
                }
                let candidate = Candidate {
                    rough,
                    borders: wborders,
                    outer: wi as u32,
                    window: Some(origin),
                };
                let Some(det) = decode::decode(frames, cfg, &candidate) else {
                    continue;
                };
                if det.area < RESCUE_MIN_SIDE * RESCUE_MIN_SIDE {
                    continue;
                }
                let centre = quad::centre(&det.corners);
                if detections.iter().any(|d| inside(&d.corners, centre)) {
                    continue;
                }
                if detections.push(det).is_err() {
                    out.tags_full = true;
                    break;
                }
                out.rescued += 1;
            }
        }
        out
    }

    /// Thresholds `win` of `view` (inside it, no larger than [`Rescue::max_size`]): a pixel
    /// is ink where it lies `percent` % below the mean of the box of `radius` pixels around
    /// it (cut to the window); then traces the window's borders with `params`.
    pub fn run(
        &mut self,
        view: &GrayView,
        win: Window,
        radius: usize,
        percent: u32,
        params: &ContourParams,
    ) {
        let (bw, bh) = self.max_size();
        let (w, h) = (win.w.min(bw), win.h.min(bh));
        let wpr = self.binary.words_per_row();
        let step = view.step();
        let keep = 100u32.saturating_sub(percent.min(99));
        for y in 0..bh {
            for wi in 0..wpr {
                self.binary.set_word(y, wi, 0);
            }
        }
        let cols = &mut self.columns[..w];
        cols.fill(0);
        let row_at = |y: usize| &view.row(win.y0 + y)[win.x0 * step..];
        // Adds (`sign` true) or takes row `y` of the window from the column sums.
        let update = |cols: &mut [u32], y: usize, add: bool| {
            let row = row_at(y);
            if step == 1 {
                let row = &row[..cols.len()];
                if add {
                    for (c, &p) in cols.iter_mut().zip(row) {
                        *c += p as u32;
                    }
                } else {
                    for (c, &p) in cols.iter_mut().zip(row) {
                        *c -= p as u32;
                    }
                }
            } else {
                for (c, &p) in cols.iter_mut().zip(row.iter().step_by(step)) {
                    if add {
                        *c += p as u32;
                    } else {
                        *c -= p as u32;
                    }
                }
            }
        };
        let r = radius.max(1);
        // Rows lo..hi of the window are in the column sums.
        let (mut lo, mut hi) = (0usize, 0usize);
        let prefix = &mut self.prefix[..w + 1];
        for y in 0..h {
            while hi < h.min(y + r + 1) {
                update(cols, hi, true);
                hi += 1;
            }
            while lo < y.saturating_sub(r) {
                update(cols, lo, false);
                lo += 1;
            }
            let rows = (hi - lo) as u32;
            let mut acc = 0u32;
            for (p, &c) in prefix[1..].iter_mut().zip(cols.iter()) {
                acc += c;
                *p = acc;
            }
            let row = row_at(y);
            let mut word = 0u64;
            for x in 0..w {
                let (a, b) = (x.saturating_sub(r), (x + r + 1).min(w));
                let sum = prefix[b] - prefix[a];
                let n = rows * (b - a) as u32;
                let p = row[x * step] as u32;
                // p < mean * keep / 100, times 100 n.
                if p * n * 100 < sum * keep {
                    word |= 1 << (x % 64);
                }
                if x % 64 == 63 || x + 1 == w {
                    self.binary.set_word(y, x / 64, word);
                    word = 0;
                }
            }
        }
        self.contours.run(&self.binary, params);
    }
}

/// Second-chance windows per frame at most, set together with [`MAX_WINDOW_PIXELS`]. Fewer
/// (32, with a pixel budget of four of the largest windows) lose tags on the tuning frames;
/// twice both find hardly more and double the stage's worst case. Raise both when
/// [`SecondChances::skipped`] is often above zero on frames that matter and the frame time
/// allows.
pub const MAX_WINDOWS: u32 = 48;
/// Window pixels per frame at most, over all its second-chance windows (six of the
/// largest): bounds the stage's cost on a frame full of unexplained holes.
pub const MAX_WINDOW_PIXELS: usize = 6 * WINDOW * WINDOW;
/// Smallest hole, as a share of the smallest tag area, that seeds a second chance.
const MIN_HOLE_SHARE: f32 = 0.04;
/// Side of a second-chance window around a failed outer border, in percent of its extent
/// (plus 8 px).
const OUTER_WINDOW_SCALE: usize = 130;
/// Side of a second-chance window, in percent of the seed hole's extent (plus 8 px).
const WINDOW_SCALE: usize = 220;
/// Side of a second-chance window around a hole that may be one code cell, in percent of
/// the hole's extent (plus 8 px), and at most [`CELL_WINDOW_HALF`] px either side of it (never
/// smaller than the window of [`WINDOW_SCALE`]): a cell is a fifth of the tag's side, so the
/// window must reach across the whole tag. The window of [`WINDOW_SCALE`] alone loses a few
/// tags on the tuning frames; 600 % does no better, nor does a cap of 30 or 50 px.
const CELL_WINDOW_SCALE: usize = 500;
/// See [`CELL_WINDOW_SCALE`].
const CELL_WINDOW_HALF: usize = 40;
/// The window's mean box radius is the seed hole's extent over this, 2..=4 px: about the
/// quiet zone's width, so that the box mean at the quiet zone falls between its paper and
/// the ink on either side. On the tuning seeds any radius in 2..=4 px does about as well; a
/// 12 px one loses a third of the tags this stage finds.
const RADIUS_DIV: usize = 12;
/// A window pixel is ink this many percent below its box mean: small, so that a blurred
/// quiet zone is paper wherever it is brighter than its surroundings at all. 0 with a
/// 2-level margin does as well on the tuning seeds; 10 and above lose tags.
const RESCUE_PERCENT: u32 = 3;

/// Whether a hole's box `bbox` (of the chain through the ink around it) is exactly a block
/// of whole threshold tiles of `tile` pixels: a flat paper tile beside ink, not a tag.
fn tile_block(bbox: &[u16; 4], tile: u16) -> bool {
    let t = tile.max(1);
    (bbox[0] + 1).is_multiple_of(t)
        && (bbox[1] + 1).is_multiple_of(t)
        && bbox[2].is_multiple_of(t)
        && bbox[3].is_multiple_of(t)
}

/// Smallest side of a tag found in a second-chance window, pixels: below it the quiet zone
/// is a pixel or two wide and blurred into the table, and the corners come out about a
/// pixel off (0.8 px rms on the tuning seeds, against 0.3 px for tags read in the first
/// pass). The final edges, placed against the paper cells' level and moved back by the
/// band's edge bias ([`crate::corners::band_bias`]), hold such tags' corners down to this
/// size: a larger limit (17 px) loses small tags on the tuning frames and saves only
/// 0.001 px of corner RMSE; a smaller one (10 px) finds no more. Raise it when the corners of
/// small tags matter more than finding them.
const RESCUE_MIN_SIDE: f32 = 13.0;

/// Whether `p` lies inside the convex quad `q` (either winding).
fn inside(q: &Quad, p: [f32; 2]) -> bool {
    let mut sign = 0.0f32;
    for i in 0..4 {
        let (a, b) = (q[i], q[(i + 1) % 4]);
        let c = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
        if c * sign < 0.0 {
            return false;
        }
        if c != 0.0 {
            sign = c;
        }
    }
    true
}
