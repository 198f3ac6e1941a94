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
//! the detector to fit and decode as usual: only the borders round the hole, found by
//! following those that cross its row and column, are traced, inside their own box. It runs
//! only where the first pass left such a hole, so a clean frame costs nothing here.
//!
//! [`Rescue::second_chances`] is step 5 of the detector: it plans the windows (one per hole of
//! a tag's size that no tag found explains, and per outer border that was nearly a quad),
//! spends the stage's share of the frame's budget ([`crate::budget::Budget::windows`],
//! [`crate::budget::Budget::window_pixels`]) on them, likeliest first, and decodes what each
//! window shows.

use crate::budget::Budget;
use crate::contour::{self, Border, ContourParams, ContourStorage, Contours};
use crate::decode::{self, Candidate, DecodeConfig, Detection, Frames};
use crate::quad::{self, Quad, QuadParams, QuadReject, QuadScratch};
#[cfg(feature = "alloc")]
use crate::storage::BufferId;
use crate::storage::{Buf, List, Sizes, StorageError};
use crate::threshold::BinaryImage;
#[cfg(feature = "alloc")]
use crate::threshold::ThresholdStorage;
use crate::view::GrayView;
use crate::{bitten, partial};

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
    /// The frame's noise range, grey levels ([`crate::threshold::Thresholder::noise`]).
    pub noise: u16,
    /// The stage's share of the frame: windows and window pixels.
    pub budget: &'b Budget,
    /// Border pixels the first pass traced: the windows trace what it left of
    /// [`Budget::border_pixels`], at most [`Budget::window_border_pixels`].
    pub first_pass_border_pixels: u32,
}

/// What [`Rescue::second_chances`] did in one frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SecondChances {
    /// Windows thresholded again.
    pub windows: u16,
    /// Their pixels.
    pub pixels: u32,
    /// Their work in border steps: the borders followed to find those round each seed and
    /// the borders traced round it, and a step for every [`THRESHOLD_PIXELS_PER_STEP`]
    /// pixels thresholded.
    pub border_pixels: u32,
    /// Tags found in them.
    pub rescued: u32,
    /// Seeds left without a window: the window budget or count was spent.
    pub skipped: u32,
    /// Seeds given no window because their box holds too little contrast for a tag
    /// ([`SEED_MIN_RANGE`], [`SEED_MIN_SHARE`]).
    pub flat: u32,
    /// Window borders walked for bitten quads (they fitted no quad).
    pub bitten_borders: u16,
    /// Partial reads made of those borders' bitten quads.
    pub partial_reads: u16,
    /// Tags those reads found (also counted in `rescued`).
    pub partial_found: u32,
    /// A window border went unwalked or a bitten quad unread: the budget's bitten borders
    /// or partial reads were spent.
    pub partial_stopped: bool,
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

    /// Step 5: a second chance around every hole among the frame's borders (`seeds`) of a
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
            ring_points: 0,
            ..*cp
        };
        let min_hole = (MIN_HOLE_SHARE * qp.min_area).max(6.0);
        let (max_w, max_h) = self.max_size();
        let (frame_w, frame_h) = (frames.view.width(), frames.view.height());
        let mut budget = seeds.budget.window_pixels as usize;
        let border_share = seeds.budget.window_border_pixels.min(
            seeds
                .budget
                .border_pixels
                .saturating_sub(seeds.first_pass_border_pixels),
        );
        // Only a smoothed frame's noise range is noise (on a busy table it is texture).
        let margin = if frames.noisy {
            u32::from(seeds.noise) * MARGIN_NOISE_PERCENT / 100
        } else {
            0
        };
        // Plan: every seed that may hold a lost tag, ranked so the budget goes to the likeliest
        // first (tag-shaped holes, then outer borders of tag shape, then holes of other
        // shapes), each kind in border order. A failed outer border of no tag's shape gets
        // no window: on the tuning frames (32 plain and 16 textured a lighting) its 327
        // windows found no tag and took a third of the plain frames' window pixels.
        let usable = |h: &Border| {
            let ext = extent(h);
            ext >= 3 && ext <= max_w.min(max_h).saturating_sub(20) && !tile_block(&h.bbox, tile)
        };
        let mut plan = [(0u8, 0u32); MAX_SEEDS];
        let mut planned = 0usize;
        let mut holed = [false; decode::MAX_FAILED_SEEDS];
        let mut add = |rank: u8, at: u32, out: &mut SecondChances| {
            if let Some(slot) = plan.get_mut(planned) {
                *slot = (rank, at);
                planned += 1;
            } else {
                out.skipped += 1;
            }
        };
        for (bi, h) in borders.iter().enumerate() {
            if !h.is_hole || h.area < min_hole {
                continue;
            }
            // A tag's border holds its interior: a failed border with a hole may be a tag.
            if let Ok(k) = failed.binary_search(&h.parent) {
                if let Some(f) = holed.get_mut(k) {
                    *f = true;
                }
            }
            if usable(h) {
                let rank = if tag_shaped(h) { 0 } else { 2 };
                add(rank, bi as u32, &mut out);
            }
        }
        for (k, &i) in failed.iter().enumerate() {
            // Blobs without a hole are no tag, except in a noisy frame, where the interior's
            // holes break open too; nor are blobs of another shape.
            let Some(h) = borders.get(i as usize) else {
                continue;
            };
            if (frames.noisy || holed.get(k).copied().unwrap_or(false))
                && usable(h)
                && tag_shaped(h)
            {
                add(1, i | OUTER_SEED, &mut out);
            }
        }
        let plan = &mut plan[..planned];
        plan.sort_unstable();
        // Holes of other shapes found 3 tags in 302 windows on the textured tuning frames and
        // none in 202 on the plain ones: they get a small share.
        let mut odd_budget = budget / 3;
        for &(rank, at) in plan.iter() {
            if out.tags_full {
                break;
            }
            let outer_seed = at & OUTER_SEED != 0;
            let h = &borders[(at & !OUTER_SEED) as usize];
            let ext = extent(h);
            if detections.iter().any(|d| inside(&d.corners, h.centroid)) {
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
            let odd = rank >= 2;
            if out.border_pixels >= border_share
                || ww * wh > budget
                || out.windows >= seeds.budget.windows
                || (odd && ww * wh > odd_budget)
            {
                out.skipped += 1;
                continue;
            }
            // A lost tag's interior shows its cells and the band around them: a seed whose box
            // spans little contrast is a gap in wood grain or a cloth's weave.
            if !holds_contrast(&frames.levels, &h.bbox) {
                out.flat += 1;
                continue;
            }
            budget -= ww * wh;
            out.pixels += (ww * wh) as u32;
            if odd {
                odd_budget -= ww * wh;
            }
            // An outer border spans the whole tag, twice a hole's share of it.
            let radius = (ext
                / if outer_seed {
                    2 * RADIUS_DIV
                } else {
                    RADIUS_DIV
                })
            .clamp(2, 4);
            out.windows += 1;
            self.threshold(&frames.levels, win, radius, RESCUE_PERCENT, margin);
            let origin = [win.x0 as f32, win.y0 as f32];
            let local = [h.centroid[0] - origin[0], h.centroid[1] - origin[1]];
            // Only the borders round the seed are read: the window's borders are traced
            // only inside the box of those, found by following the borders that cross the
            // seed's row and column.
            let (region, probed) = self.around(local, (ww, wh), &wcp);
            out.border_pixels += probed + (ww * wh / THRESHOLD_PIXELS_PER_STEP) as u32;
            let Some(region) = region else {
                continue;
            };
            self.keep_only(&region);
            self.contours.run(&self.binary, &wcp);
            out.border_pixels += self.contours.labelled() as u32;
            let wc = &self.contours;
            let wborders = wc.borders();
            for (wi, b) in wborders.iter().enumerate() {
                if b.is_hole
                    || b.len == 0
                    || local[0] < b.bbox[0] as f32
                    || local[0] > b.bbox[2] as f32
                    || local[1] < b.bbox[1] as f32
                    || local[1] > b.bbox[3] as f32
                    || cut(b, &region, (ww, wh))
                {
                    continue;
                }
                let mut rough = match quad::fit(wc.points(b), qp, scratch) {
                    Ok(q) => q,
                    // A cover across the tag's border and quiet zone (a fingertip, a pen, a
                    // card's edge) joins the border to the table in the frame's threshold and
                    // to its own outline in the window's: the tag is there with a bite out of
                    // its outline, for the partial read (out of the budget step 4 left).
                    Err(QuadReject::NotQuad | QuadReject::NotStraight | QuadReject::NotConvex) => {
                        let found = read_bitten(
                            frames,
                            cfg,
                            wc.points(b),
                            origin,
                            qp,
                            seeds.budget,
                            &mut out,
                            detections,
                        );
                        if found {
                            break;
                        }
                        continue;
                    }
                    Err(_) => continue,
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
        margin: u32,
        params: &ContourParams,
    ) {
        self.threshold(view, win, radius, percent, margin);
        self.contours.run(&self.binary, params);
    }

    /// The box of the recordable outer borders of the last window's image
    /// ([`Rescue::threshold`]) whose boxes hold `c` (window pixels), a pixel wider each way
    /// (`None`: there are none); and the border steps followed to find them. An outer border
    /// round `c` crosses the row through it to its left and the column through it above it:
    /// the border through each first pixel of a run on that stretch of row (then of column)
    /// is followed ([`contour::probe`]) unless an earlier one stepped on that pixel; those of
    /// an outer border's length `params` records whose boxes hold `c` make the region. Traced
    /// within it (every pixel outside cleared), those borders come out as the whole window
    /// traces them, with their holes and all they hold. Past `size`'s pixels over
    /// [`PROBE_PIXELS_PER_STEP`] steps the region is the whole window (`size`, its pixels).
    fn around(
        &self,
        c: [f32; 2],
        size: (usize, usize),
        params: &ContourParams,
    ) -> (Option<[u16; 4]>, u32) {
        let bin = &self.binary;
        let (w, h) = (bin.width(), bin.height());
        let (cx, cy) = (
            (c[0].max(0.0) as usize).min(w.saturating_sub(1)),
            (c[1].max(0.0) as usize).min(h.saturating_sub(1)),
        );
        let mut seen = [contour::Probe {
            bbox: [0; 4],
            area2: 0,
            steps: 0,
        }; MAX_AROUND];
        let (mut n, mut steps) = (0usize, 0u32);
        let mut region: Option<[u16; 4]> = None;
        // Pixels of the row and the column already stepped on: a border that crosses them
        // again is followed once.
        let (mut on_row, mut on_col) = ([0u64; WINDOW.div_ceil(64)], [0u64; WINDOW.div_ceil(64)]);
        let mut take = |x: usize,
                        y: usize,
                        dir0: usize,
                        steps: &mut u32,
                        on_row: &mut [u64],
                        on_col: &mut [u64]| {
            let mut walked = 0u32;
            let found = contour::probe(
                bin,
                x as i32,
                y as i32,
                dir0,
                params.max_outer_perimeter.saturating_add(1),
                |px, py| {
                    walked += 1;
                    if py as usize == cy {
                        on_row[px as usize / 64] |= 1 << (px as usize % 64);
                    }
                    if px as usize == cx {
                        on_col[py as usize / 64] |= 1 << (py as usize % 64);
                    }
                },
            );
            *steps += walked;
            let Some(p) = found else {
                return;
            };
            let holds = |b: &[u16; 4]| {
                (b[0] as f32..=b[2] as f32).contains(&c[0])
                    && (b[1] as f32..=b[3] as f32).contains(&c[1])
            };
            if p.area2 > 0
                || p.steps < params.min_outer_perimeter
                || p.steps > params.max_outer_perimeter
                || !holds(&p.bbox)
                || seen[..n].contains(&p)
            {
                return;
            }
            if let Some(slot) = seen.get_mut(n) {
                *slot = p;
                n += 1;
            }
            let b = [
                p.bbox[0].saturating_sub(1),
                p.bbox[1].saturating_sub(1),
                (p.bbox[2] + 1).min(w as u16 - 1),
                (p.bbox[3] + 1).min(h as u16 - 1),
            ];
            region = Some(match region {
                None => b,
                Some(r) => [
                    r[0].min(b[0]),
                    r[1].min(b[1]),
                    r[2].max(b[2]),
                    r[3].max(b[3]),
                ],
            });
        };
        let stepped = |bits: &[u64], i: usize| bits[i / 64] >> (i % 64) & 1 == 1;
        // A border too long to record that crosses the row or column many times is followed
        // from each crossing its last follow did not reach: past `limit` steps the whole
        // window is traced instead, once.
        let limit = (size.0 * size.1 / PROBE_PIXELS_PER_STEP) as u32;
        let whole = Some([0, 0, size.0 as u16 - 1, size.1 as u16 - 1]);
        for x in 0..=cx {
            if bin.get(x as isize, cy as isize)
                && !bin.get(x as isize - 1, cy as isize)
                && !stepped(&on_row, x)
            {
                if steps > limit {
                    return (whole, steps);
                }
                take(x, cy, 4, &mut steps, &mut on_row, &mut on_col);
            }
        }
        for y in 0..=cy {
            if bin.get(cx as isize, y as isize)
                && !bin.get(cx as isize, y as isize - 1)
                && !stepped(&on_col, y)
            {
                if steps > limit {
                    return (whole, steps);
                }
                take(cx, y, 2, &mut steps, &mut on_row, &mut on_col);
            }
        }
        (region, steps)
    }

    /// Clears every pixel of the last window's image outside `region` (min x, min y, max x,
    /// max y, window pixels).
    fn keep_only(&mut self, region: &[u16; 4]) {
        let (w, h) = (self.binary.width(), self.binary.height());
        let wpr = self.binary.words_per_row();
        let (x0, x1) = (region[0] as usize, (region[2] as usize).min(w - 1));
        for y in 0..h {
            for wi in 0..wpr {
                let keep = if y < region[1] as usize || y > region[3] as usize {
                    0
                } else {
                    // Bits x0..=x1 of word wi.
                    let (lo, hi) = (64 * wi, 64 * wi + 63);
                    if x1 < lo || x0 > hi {
                        0
                    } else {
                        let a = x0.max(lo) - lo;
                        let b = x1.min(hi) - lo;
                        (u64::MAX >> (63 - b)) & (u64::MAX << a)
                    }
                };
                let word = self.binary.row(y)[wi];
                self.binary.set_word(y, wi, word & keep);
            }
        }
    }

    /// Thresholds `win` of `view` as [`Rescue::run`] does, without tracing its borders.
    fn threshold(
        &mut self,
        view: &GrayView,
        win: Window,
        radius: usize,
        percent: u32,
        margin: u32,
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
        let mut prefix = [0u32; WINDOW + 1];
        let mut ink = [0u8; WINDOW];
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
            let row = row_at(y);
            // Box sums from the running sums of the column sums: the box of pixel x spans
            // columns x - r..=x + r, cut to the window.
            let mut acc = 0u32;
            prefix[0] = 0;
            for (p, &c) in prefix[1..=w].iter_mut().zip(cols.iter()) {
                acc += c;
                *p = acc;
            }
            let full = rows * (2 * r + 1) as u32 * 100;
            // Pixel x is ink where p + margin < mean * keep / 100, times 100 n.
            let edge = |x: usize| {
                let (a, b) = (x.saturating_sub(r), (x + r + 1).min(w));
                let n100 = rows * (b - a) as u32 * 100;
                let p = row[x * step] as u32;
                u8::from((p + margin) * n100 < (prefix[b] - prefix[a]) * keep)
            };
            let (lo_end, hi_start) = (r.min(w), w.saturating_sub(r).max(r.min(w)));
            for (x, m) in ink[..lo_end].iter_mut().enumerate() {
                *m = edge(x);
            }
            // The full boxes, in one pass the compiler can vectorise.
            if step == 1 && hi_start > lo_end {
                let px = &row[lo_end..hi_start];
                let ends = &prefix[lo_end + r + 1..hi_start + r + 1];
                let starts = &prefix[lo_end - r..hi_start - r];
                for (((m, &p), &e), &s0) in ink[lo_end..hi_start]
                    .iter_mut()
                    .zip(px)
                    .zip(ends)
                    .zip(starts)
                {
                    *m = u8::from((p as u32 + margin) * full < (e - s0) * keep);
                }
            } else {
                for (x, m) in ink[lo_end..hi_start].iter_mut().enumerate() {
                    *m = edge(lo_end + x);
                }
            }
            for (x, m) in ink[hi_start..w].iter_mut().enumerate() {
                *m = edge(hi_start + x);
            }
            for (wi, chunk) in ink[..w].chunks(64).enumerate() {
                self.binary.set_word(y, wi, pack_bits(chunk));
            }
        }
        self.binary.despeckle(w, h);
    }
}

/// Walks window border `points` (window coordinates, the window at `origin` in the frame)
/// for bitten quads and reads them through a cover ([`partial::read`]) while the budget's
/// bitten borders and partial reads last, skipping quads a tag found explains; true when a
/// tag was added (or the list filled up, `out.tags_full`).
#[allow(clippy::too_many_arguments)] // the stage's pieces, as in second_chances
fn read_bitten(
    frames: &Frames,
    cfg: &DecodeConfig,
    points: &[[u16; 2]],
    origin: [f32; 2],
    qp: &QuadParams,
    budget: &Budget,
    out: &mut SecondChances,
    detections: &mut List<Detection>,
) -> bool {
    if out.bitten_borders >= budget.bitten_borders || out.partial_reads >= budget.partial_reads {
        out.partial_stopped = true;
        return false;
    }
    out.bitten_borders += 1;
    let min_side = libm::sqrtf(qp.min_area).max(6.0);
    let max_side = libm::sqrtf(qp.max_area);
    let (mut quads, n) = bitten::candidates(points, min_side, max_side);
    for q in quads[..n].iter_mut() {
        *q = q.map(|c| [c[0] + origin[0], c[1] + origin[1]]);
    }
    let explained = |q: &Quad| {
        detections
            .iter()
            .any(|d| inside(&d.corners, quad::centre(q)))
    };
    let max_reads = budget.partial_reads;
    match partial::read_first(
        frames,
        cfg,
        &quads[..n],
        explained,
        &mut out.partial_reads,
        max_reads,
    ) {
        partial::FirstRead::Tag(v) => {
            if detections.push(v.detection).is_err() {
                out.tags_full = true;
            } else {
                out.rescued += 1;
                out.partial_found += 1;
            }
            true
        }
        partial::FirstRead::Spent => {
            out.partial_stopped = true;
            false
        }
        partial::FirstRead::Nothing => false,
    }
}

/// Fewest grey levels between the darkest and the lightest pixel of a seed's box for it to
/// get a window; see [`SEED_MIN_SHARE`].
pub const SEED_MIN_RANGE: u8 = 16;
/// Smallest share of its lightest pixel that a seed box's range must reach. On the tuning
/// frames (plain, 32 a scenario; textured, 16 a scenario) every window that found a tag had
/// a range of 23 levels or more and 0.48 of its lightest pixel or more, while half of the
/// windows that found nothing spanned 10 levels (plain) or 33 (textured) or less; 16 and
/// 0.35 give three in four of the plain frames' windows and one in four of the textured
/// ones' back to the budget.
pub const SEED_MIN_SHARE: f32 = 0.35;

/// Whether the pixels of `view` inside `bbox` span [`SEED_MIN_RANGE`] levels and
/// [`SEED_MIN_SHARE`] of the lightest.
fn holds_contrast(view: &GrayView, bbox: &[u16; 4]) -> bool {
    let step = view.step();
    let (x0, x1) = (bbox[0] as usize, (bbox[2] as usize).min(view.width() - 1));
    if x0 > x1 {
        return false;
    }
    let (mut lo, mut hi) = (u8::MAX, 0u8);
    for y in bbox[1] as usize..=(bbox[3] as usize).min(view.height() - 1) {
        for &p in view.row(y)[x0 * step..=x1 * step].iter().step_by(step) {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    let range = hi.saturating_sub(lo);
    range >= SEED_MIN_RANGE && f32::from(range) >= SEED_MIN_SHARE * f32::from(hi)
}

/// Bit `i` set where `flags[i]` (each 0 or 1, at most 64 of them) is 1: eight flags at a
/// time, gathered by one multiply (flag `k` of a little-endian word lands in bit `56 + k`).
fn pack_bits(flags: &[u8]) -> u64 {
    let mut word = 0u64;
    for (j, eight) in flags.chunks(8).enumerate().take(8) {
        let mut b = [0u8; 8];
        b[..eight.len()].copy_from_slice(eight);
        let bits = u64::from_le_bytes(b).wrapping_mul(0x0102_0408_1020_4080) >> 56;
        word |= bits << (8 * j);
    }
    word
}

/// Window pixels thresholded for the cost of one border step (about 8 and 130 instructions):
/// the windows' share of the frame's border budget counts their thresholding too.
pub const THRESHOLD_PIXELS_PER_STEP: usize = 16;

/// Whether border `b` of a window of `size` traced inside `region` ([`Rescue::around`]) meets
/// the region's edge where that edge lies inside the window: a piece of a border too long to
/// record, cut there, not one of the borders round the seed.
fn cut(b: &Border, region: &[u16; 4], size: (usize, usize)) -> bool {
    (b.bbox[0] <= region[0] && region[0] > 0)
        || (b.bbox[1] <= region[1] && region[1] > 0)
        || (b.bbox[2] >= region[2] && (region[2] as usize) + 1 < size.0)
        || (b.bbox[3] >= region[3] && (region[3] as usize) + 1 < size.1)
}

/// Window pixels for each border step [`Rescue::around`] may follow before it traces the
/// whole window instead (a quarter of a step a pixel: more than a busy window's borders).
const PROBE_PIXELS_PER_STEP: usize = 4;

/// Borders round one seed that [`Rescue::around`] tells apart (more still widen its region).
const MAX_AROUND: usize = 16;

/// Seeds planned per frame at most ([`Rescue::second_chances`]); more are counted as skipped.
const MAX_SEEDS: usize = 512;
/// Marks a planned seed that is an outer border (else a hole), above any border index.
const OUTER_SEED: u32 = 1 << 31;

/// The longer side of border `b`'s box, pixels.
fn extent(b: &Border) -> usize {
    (b.bbox[2] - b.bbox[0]).max(b.bbox[3] - b.bbox[1]) as usize + 1
}

/// Whether border `b` (a hole, or an outer border) has a tag's shape as the frame's threshold
/// left it: not a speck (25 px), filling a third of its box, its chain not ragged
/// (16 area / perimeter^2, 1 for a square, at least 0.45), not thin (box sides within
/// 2.2 : 1). On the plain tuning frames every window that found a tag lay at such a seed,
/// against a fifth of those that found nothing.
fn tag_shaped(b: &Border) -> bool {
    let bw = f32::from(b.bbox[2] - b.bbox[0]) + 1.0;
    let bh = f32::from(b.bbox[3] - b.bbox[1]) + 1.0;
    let perimeter = b.perimeter.max(1) as f32;
    b.area >= 25.0
        && b.area >= 0.35 * bw * bh
        && 16.0 * b.area >= 0.45 * perimeter * perimeter
        && bw.max(bh) <= 2.2 * bw.min(bh)
}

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
/// In a frame smoothed against noise, a window pixel is ink only this far (in percent of the
/// frame's noise range) below its box's threshold too: a quarter keeps every tag the
/// windows found on the tuning frames and traces a tenth fewer borders in a dim one; a half
/// loses dim tags.
const MARGIN_NOISE_PERCENT: u32 = 25;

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
pub(crate) fn inside(q: &Quad, p: [f32; 2]) -> bool {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::storage::Sizes;
    use alloc::vec;
    use alloc::vec::Vec;

    /// A xorshift stream from `state`: the tests' noise.
    fn xorshift(mut state: u64) -> impl FnMut() -> u64 {
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        }
    }

    /// The second-chance stage of a detector for `fw` x `fh` frames, its storage boxed.
    fn rescue_for(fw: usize, fh: usize) -> Rescue<'static> {
        let sizes = Sizes::detector(fw, fh, &crate::params::Limits::default());
        let storage = WindowStorage::boxed(&sizes).expect("storage");
        Rescue::new(&sizes, storage).expect("rescue")
    }

    #[test]
    fn flags_pack_into_the_bits_of_a_word() {
        let mut x = 7u32;
        for n in [1usize, 7, 8, 9, 63, 64] {
            let flags: Vec<u8> = (0..n)
                .map(|_| {
                    x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
                    (x >> 20) as u8 & 1
                })
                .collect();
            let want = flags
                .iter()
                .enumerate()
                .fold(0u64, |acc, (i, &m)| acc | (u64::from(m) << i));
            assert_eq!(pack_bits(&flags), want, "{n} flags");
        }
        assert_eq!(pack_bits(&[1; 64]), u64::MAX);
    }

    #[test]
    fn a_seed_gets_a_window_only_where_its_box_spans_a_tags_contrast() {
        // A 20 x 20 frame: paper at 200 with an ink square at 40 in the middle (a tag's
        // interior and band), and a grain of 150..170 on the right half.
        let (w, h) = (20usize, 20usize);
        let mut px = vec![200u8; w * h];
        for y in 6..12 {
            for x in 2..8 {
                px[y * w + x] = 40;
            }
        }
        for y in 0..h {
            for x in 12..w {
                px[y * w + x] = 150 + ((x * 7 + y * 3) % 21) as u8;
            }
        }
        let view = GrayView::grey(&px, w, h).unwrap();
        assert!(holds_contrast(&view, &[0, 4, 10, 14]), "ink beside paper");
        // 150..170 spans 20 levels, but only 0.12 of the lightest.
        assert!(!holds_contrast(&view, &[12, 0, 19, 19]), "grain");
        // Paper alone, and a box reaching past the frame's edge.
        assert!(!holds_contrast(&view, &[0, 0, 5, 3]));
        assert!(holds_contrast(&view, &[5, 5, 40, 40]));
        // A dim tag: ink at 8, paper at 30 (range 22 > 16, 0.73 of the lightest).
        let dim: Vec<u8> = px.iter().map(|&p| if p == 40 { 8 } else { 30 }).collect();
        let view = GrayView::grey(&dim, w, h).unwrap();
        assert!(holds_contrast(&view, &[0, 4, 10, 14]));
    }

    /// The window threshold and despeckle, written the slow way: each pixel against the mean
    /// of its box cut to the window, then every interior pixel unlike all four neighbours
    /// flipped.
    fn reference(
        px: &[u8],
        stride: usize,
        win: Window,
        r: usize,
        keep: u32,
        margin: u32,
    ) -> Vec<bool> {
        let (w, h) = (win.w, win.h);
        let at = |x: usize, y: usize| px[(win.y0 + y) * stride + win.x0 + x] as u32;
        let mut ink = alloc::vec![false; w * h];
        for y in 0..h {
            for x in 0..w {
                let (x0, x1) = (x.saturating_sub(r), (x + r + 1).min(w));
                let (y0, y1) = (y.saturating_sub(r), (y + r + 1).min(h));
                let mut sum = 0;
                for yy in y0..y1 {
                    for xx in x0..x1 {
                        sum += at(xx, yy);
                    }
                }
                let n = ((x1 - x0) * (y1 - y0)) as u32;
                ink[y * w + x] = (at(x, y) + margin) * n * 100 < sum * keep;
            }
        }
        let mut out = ink.clone();
        for y in 1..h.saturating_sub(1) {
            for x in 1..w.saturating_sub(1) {
                let c = ink[y * w + x];
                let lone = [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)]
                    .iter()
                    .all(|&(a, b)| ink[b * w + a] != c);
                if lone {
                    out[y * w + x] = !c;
                }
            }
        }
        out
    }

    /// An outer border as a window's trace records it: its points, and its holes' areas,
    /// centroids and boxes.
    type Traced = (Vec<[u16; 2]>, Vec<(f32, [f32; 2], [u16; 4])>);

    /// The recorded outer borders of the window's last trace whose boxes hold `c` and that
    /// no region edge inside the window cuts.
    fn round(
        rescue: &Rescue,
        c: [f32; 2],
        region: Option<[u16; 4]>,
        size: (usize, usize),
    ) -> Vec<Traced> {
        let wc = rescue.contours();
        let borders = wc.borders();
        let cut = |b: &Border| region.is_some_and(|r| cut(b, &r, size));
        borders
            .iter()
            .enumerate()
            .filter(|(_, b)| {
                !b.is_hole
                    && b.len > 0
                    && (b.bbox[0] as f32..=b.bbox[2] as f32).contains(&c[0])
                    && (b.bbox[1] as f32..=b.bbox[3] as f32).contains(&c[1])
                    && !cut(b)
            })
            .map(|(i, b)| {
                let holes = borders
                    .iter()
                    .filter(|h| h.is_hole && h.parent == i as u32)
                    .map(|h| (h.area, h.centroid, h.bbox))
                    .collect();
                (wc.points(b).to_vec(), holes)
            })
            .collect()
    }

    /// Whether `p` lies inside the closed chain `pts` (crossings of a ray to the left).
    fn encloses(pts: &[[u16; 2]], p: [f32; 2]) -> bool {
        let mut inside = false;
        for (i, a) in pts.iter().enumerate() {
            let b = pts[(i + 1) % pts.len()];
            let (ax, ay, bx, by) = (a[0] as f32, a[1] as f32, b[0] as f32, b[1] as f32);
            if (ay > p[1]) != (by > p[1]) && p[0] > ax + (p[1] - ay) * (bx - ax) / (by - ay) {
                inside = !inside;
            }
        }
        inside
    }

    #[test]
    fn a_window_traces_the_borders_round_its_seed_as_the_whole_window_does() {
        // Print-like noise over blocks of ink and paper, with tag-like squares on it: a band
        // round an interior of paper with ink cells, a slot hole in the band.
        let (fw, fh) = (200usize, 170usize);
        let mut next = xorshift(0x0bad_cafe_1234_5678u64);
        let mut px: Vec<u8> = (0..fw * fh)
            .map(|i| {
                let (x, y) = (i % fw, i / fw);
                let base = if (x / 11 + y / 5) % 4 == 0 { 60 } else { 180 };
                (base + (next() % 60) as i32 - 30).clamp(0, 255) as u8
            })
            .collect();
        let squares = [
            (20usize, 30usize, 50usize),
            (110, 20, 36),
            (60, 100, 60),
            (150, 110, 30),
        ];
        for &(x0, y0, side) in &squares {
            for y in y0 - 6..y0 + side + 6 {
                for x in x0 - 6..x0 + side + 6 {
                    let (u, v) = (
                        (x as f32 - x0 as f32) / side as f32,
                        (y as f32 - y0 as f32) / side as f32,
                    );
                    let inside = (0.0..1.0).contains(&u) && (0.0..1.0).contains(&v);
                    let band = inside && !((0.2..0.8).contains(&u) && (0.2..0.8).contains(&v));
                    let slot = (0.45..0.55).contains(&u) && (0.05..0.12).contains(&v);
                    let cell = inside
                        && !band
                        && (((u - 0.2) / 0.2) as u32 + ((v - 0.2) / 0.2) as u32 * 3)
                            .is_multiple_of(2);
                    px[y * fw + x] = if (band && !slot) || cell { 30 } else { 210 };
                }
            }
        }
        let view = GrayView::grey(&px, fw, fh).expect("view");
        let mut rescue = rescue_for(fw, fh);
        let params = ContourParams {
            min_outer_perimeter: 36,
            max_outer_perimeter: 2_000,
            min_loose_hole_perimeter: u32::MAX,
            ring_points: 0,
        };
        let win = Window {
            x0: 10,
            y0: 5,
            w: 160,
            h: 160,
        };
        let (mut seeds, mut enclosed) = (0, 0);
        for cy in (2..158).step_by(9) {
            for cx in (3..158).step_by(7) {
                let c = [cx as f32 + 0.3, cy as f32 + 0.4];
                rescue.run(&view, win, 3, RESCUE_PERCENT, 0, &params);
                let full = round(&rescue, c, None, (win.w, win.h));
                rescue.threshold(&view, win, 3, RESCUE_PERCENT, 0);
                let (region, _) = rescue.around(c, (win.w, win.h), &params);
                let near = match region {
                    Some(r) => {
                        rescue.keep_only(&r);
                        rescue.contours.run(&rescue.binary, &params);
                        round(&rescue, c, region, (win.w, win.h))
                    }
                    None => Vec::new(),
                };
                seeds += 1;
                // Every border round the seed, and nothing else: as the whole window has it.
                for b in &full {
                    if encloses(&b.0, c) {
                        enclosed += 1;
                        assert!(near.contains(b), "seed {c:?}: a border round it is missing");
                    }
                }
                for b in &near {
                    assert!(
                        full.contains(b),
                        "seed {c:?}: a border the whole window has not"
                    );
                }
            }
        }
        assert!(
            seeds > 300 && enclosed > 100,
            "{seeds} seeds, {enclosed} borders round them"
        );
    }

    #[test]
    fn a_long_border_across_the_seeds_row_is_followed_a_bounded_number_of_steps() {
        // One meander of ink across the window (bars joined at the top and the bottom by
        // turns): a border far too long to record crosses the seed's row at every bar.
        let (fw, fh) = (170usize, 170usize);
        let px: Vec<u8> = (0..fw * fh)
            .map(|i| {
                let (x, y) = (i % fw, i / fw);
                let bar = x % 6 < 2;
                let top = y < 4 && (x / 6) % 2 == 0;
                let bottom = y > 163 && (x / 6) % 2 == 1;
                if (bar && (3..167).contains(&y)) || top || bottom {
                    30
                } else {
                    210
                }
            })
            .collect();
        let view = GrayView::grey(&px, fw, fh).expect("view");
        let mut rescue = rescue_for(fw, fh);
        let params = ContourParams {
            min_outer_perimeter: 36,
            max_outer_perimeter: 1_000,
            min_loose_hole_perimeter: u32::MAX,
            ring_points: 0,
        };
        let win = Window {
            x0: 5,
            y0: 5,
            w: 160,
            h: 160,
        };
        rescue.threshold(&view, win, 3, RESCUE_PERCENT, 0);
        let (region, steps) = rescue.around([150.5, 80.5], (win.w, win.h), &params);
        let limit = (160 * 160 / PROBE_PIXELS_PER_STEP) as u32;
        assert_eq!(
            region,
            Some([0, 0, 159, 159]),
            "the whole window, {steps} steps"
        );
        assert!(
            steps > limit && steps <= limit + params.max_outer_perimeter + 1,
            "{steps}"
        );
    }

    #[test]
    fn window_threshold_matches_the_box_mean_definition() {
        let (fw, fh) = (300usize, 200usize);
        let mut next = xorshift(0x1234_5678_9abc_def0u64);
        // Noise over blocks of ink and paper: specks, bands and edges all occur.
        let px: Vec<u8> = (0..fw * fh)
            .map(|i| {
                let (x, y) = (i % fw, i / fw);
                let base = if (x / 9 + y / 7) % 3 == 0 { 60 } else { 170 };
                (base + (next() % 40) as i32 - 20) as u8
            })
            .collect();
        let view = GrayView::grey(&px, fw, fh).expect("view");
        let mut rescue = rescue_for(fw, fh);
        let params = ContourParams {
            min_outer_perimeter: 8,
            max_outer_perimeter: 10_000,
            min_loose_hole_perimeter: u32::MAX,
            ring_points: 0,
        };
        for (i, &(w, h, r, margin)) in [
            (160, 160, 2, 0),
            (160, 157, 4, 3),
            (64, 65, 3, 0),
            (63, 20, 2, 5),
            (7, 5, 4, 1),
            (129, 1, 2, 0),
        ]
        .iter()
        .enumerate()
        {
            let win = Window {
                x0: 3 + 17 * i,
                y0: 2 + 5 * i,
                w,
                h,
            };
            rescue.run(&view, win, r, RESCUE_PERCENT, margin, &params);
            let want = reference(&px, fw, win, r, 100 - RESCUE_PERCENT, margin);
            for y in 0..h {
                for x in 0..w {
                    assert_eq!(
                        rescue.binary().get(x as isize, y as isize),
                        want[y * w + x],
                        "window {i} ({w} x {h}, r {r}): pixel ({x}, {y})"
                    );
                }
            }
        }
    }
}
