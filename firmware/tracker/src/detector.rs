//! The detection stages over one frame: grey view in, identified tags with sub-pixel corners out.

use crate::camera::CameraModel;
use crate::code;
use crate::contour::{Border, ContourParams, ContourStorage, Contours};
use crate::corners::{self, Linear};
use crate::params::{Limits, ParamError, Params};
use crate::quad::{self, Quad, QuadParams, QuadReject, QuadScratch, QuadStorage};
use crate::rescue::{Rescue, Window, WindowStorage};
use crate::sampler::{self, TagSampler};
use crate::storage::{check_frame, Buf, BufferId, List, Sizes, StorageError};
use crate::threshold::{BinaryImage, ThresholdStorage, Thresholder};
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
}

/// Per-frame statistics, kept apart from the parameters.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FrameStats {
    /// Borders traced by the contour stage.
    pub contours: u32,
    /// Convex quads with a plausible slot that reached decoding.
    pub quads: u32,
    /// Tags reported.
    pub tags: u32,
    /// A limit (tags, contours or contour points) was hit: some tags may be missing.
    pub truncated: bool,
    /// Noise range the threshold measured (grey levels; see [`Params::smooth_noise`]).
    pub noise: u16,
    /// Spread reached by one 8 x 8 tile in twenty, grey levels: the strongest edges' contrast.
    pub edge_range: u16,
    /// The frame was thresholded from its 3 x 3 average because of heavy noise.
    pub smoothed: bool,
    /// Second-chance windows thresholded again around unexplained holes (see
    /// [`crate::rescue`]; at most [`MAX_WINDOWS`]).
    pub windows: u32,
    /// Tags found in those windows (included in `tags`).
    pub rescued: u32,
    /// Holes left without a window because the frame's window budget
    /// ([`MAX_WINDOW_PIXELS`]) or window count ([`MAX_WINDOWS`]) was spent.
    pub windows_skipped: u32,
    /// Which limits were hit (each also sets `truncated`).
    pub limits: LimitHits,
    /// Time per stage (zero unless timed).
    pub times: StageTimes,
}

/// The detector's limits ([`crate::params::Limits`]) hit in one frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LimitHits {
    /// More tags decoded than `max_tags`: the rest of the frame was not decoded.
    pub tags: bool,
    /// The border store (`max_contours`, or the trace table) was full.
    pub contours: bool,
    /// The contour point arena (`max_contour_points`) was full.
    pub contour_points: bool,
}

/// Why a frame could not be processed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum DetectError {
    /// The frame's size is not the one the detector was built for.
    WrongSize {
        /// Size the detector was built for.
        expected: (usize, usize),
        /// Size of the frame given.
        got: (usize, usize),
    },
}

impl core::fmt::Display for DetectError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            DetectError::WrongSize { expected, got } => write!(
                f,
                "frame is {}x{} but the tracker was built for {}x{}: rebuild it for the camera's resolution",
                got.0, got.1, expected.0, expected.1
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for DetectError {}

/// Every buffer a [`Detector`] works in; each needs [`Sizes::len`] of its [`BufferId`] for
/// [`Sizes::detector`] of the frame size and limits.
#[derive(Debug)]
pub struct DetectorStorage<'a> {
    /// [`BufferId::Binary`]: the thresholded frame.
    pub binary: Buf<'a, u64>,
    /// The threshold stage's buffers.
    pub threshold: ThresholdStorage<'a>,
    /// The border-following stage's buffers.
    pub contours: ContourStorage<'a>,
    /// The quad stage's buffers.
    pub quad: QuadStorage<'a>,
    /// [`BufferId::Detections`]: the tags of a frame.
    pub detections: List<'a, Detection>,
    /// The second-chance window's buffers ([`Sizes::window`]).
    pub window: WindowStorage<'a>,
}

impl DetectorStorage<'_> {
    /// Items buffer `b` needs for `sizes`: the frame's detections; 0 for the buffers of the
    /// stages the detector runs (each stage's storage says its own).
    pub const fn len(sizes: &Sizes, b: BufferId) -> usize {
        match b {
            BufferId::Detections => sizes.max_tags,
            _ => 0,
        }
    }
}

#[cfg(feature = "alloc")]
impl DetectorStorage<'static> {
    /// Every buffer of `sizes` in its own allocation, made once.
    pub fn boxed(sizes: &Sizes) -> Result<Self, StorageError> {
        Ok(DetectorStorage {
            binary: Buf::filled(
                BufferId::Binary,
                ThresholdStorage::len(sizes, BufferId::Binary),
                0,
            )?,
            threshold: ThresholdStorage::boxed(sizes)?,
            contours: ContourStorage::boxed(sizes)?,
            quad: QuadStorage::boxed(sizes)?,
            detections: List::with_capacity(
                BufferId::Detections,
                DetectorStorage::len(sizes, BufferId::Detections),
            )?,
            window: WindowStorage::boxed(sizes)?,
        })
    }
}

/// The detector: works in storage checked once at construction, allocates nothing after.
pub struct Detector<'a> {
    width: usize,
    height: usize,
    params: Params,
    limits: Limits,
    thresholder: Thresholder<'a>,
    binary: BinaryImage<'a>,
    contours: Contours<'a>,
    linear: Linear,
    quad_scratch: QuadScratch<'a>,
    detections: List<'a, Detection>,
    rescue: Rescue<'a>,
    stats: FrameStats,
    lens: Option<CameraModel>,
}

/// Time spent in each stage of the last frame, in the caller's clock units (see
/// [`Detector::detect_timed`]); all zero for [`Detector::detect`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StageTimes {
    /// Adaptive threshold.
    pub threshold: u64,
    /// Border following.
    pub contours: u64,
    /// Quad fit, corner refinement, slot and code reading, and the second-chance windows.
    pub decode: u64,
}

#[cfg(feature = "alloc")]
impl Detector<'static> {
    /// A detector for `width` x `height` frames with its storage allocated once, here
    /// ([`Sizes::detector`] tells how much).
    pub fn boxed(
        width: usize,
        height: usize,
        params: Params,
        limits: Limits,
    ) -> Result<Self, StorageError> {
        check_frame(width, height)?;
        let storage = DetectorStorage::boxed(&Sizes::detector(width, height, &limits))?;
        Detector::new(width, height, params, limits, storage)
    }
}

impl<'a> Detector<'a> {
    /// A detector for `width` x `height` frames working in `storage`; checks the frame size
    /// (1..=[`crate::view::MAX_SIDE`] a side) and every buffer against
    /// [`Sizes::detector`].
    pub fn new(
        width: usize,
        height: usize,
        params: Params,
        limits: Limits,
        storage: DetectorStorage<'a>,
    ) -> Result<Self, StorageError> {
        check_frame(width, height)?;
        params.validate().map_err(StorageError::Params)?;
        let sizes = Sizes::detector(width, height, &limits);
        let s = storage;
        Ok(Detector {
            width,
            height,
            params,
            limits,
            thresholder: Thresholder::new(width, height, params.tile_size as usize, s.threshold)?,
            binary: BinaryImage::new(width, height, s.binary)?,
            contours: Contours::new(
                width,
                height,
                limits.max_contour_points,
                limits.max_contours,
                s.contours,
            )?,
            linear: Linear::new(params.gamma),
            quad_scratch: QuadScratch::new(height, s.quad)?,
            detections: s.detections.fit(
                BufferId::Detections,
                DetectorStorage::len(&sizes, BufferId::Detections),
            )?,
            rescue: Rescue::new(&sizes, s.window)?,
            stats: FrameStats::default(),
            lens: None,
        })
    }

    /// Frame size this detector accepts.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Current parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Replaces the parameters; takes effect from the next frame. A new tile size restarts
    /// the threshold stage in its own storage (sized for any tile): nothing is allocated.
    /// Parameters outside their ranges are refused and the old ones kept.
    pub fn set_params(&mut self, params: Params) -> Result<(), ParamError> {
        params.validate()?;
        if params.tile_size.clamp(4, 64) as usize != self.thresholder.tile() {
            self.thresholder.set_tile(params.tile_size as usize);
        }
        if params.gamma != self.params.gamma {
            self.linear = Linear::new(params.gamma);
        }
        self.params = params;
        Ok(())
    }

    /// Sets the lens the frames come through; with one, edge points are undistorted before
    /// the sides are fitted as straight lines (a wide-angle lens bows them), and the corners
    /// are reported distorted again, in frame pixels. `None` fits lines in the raw frame.
    pub fn set_lens(&mut self, lens: Option<CameraModel>) {
        self.lens = lens.filter(|l| l.is_valid() && l.dist != [0.0; 5]);
    }

    /// Limits fixed at construction.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// Statistics of the last frame.
    pub fn stats(&self) -> &FrameStats {
        &self.stats
    }

    /// The binary image of the last frame (for debugging views).
    pub fn binary(&self) -> &BinaryImage<'a> {
        &self.binary
    }

    /// The borders of the last frame (for debugging views).
    pub fn contours(&self) -> &Contours<'a> {
        &self.contours
    }

    /// Finds and identifies the tags in `view`; allocates nothing.
    pub fn detect(&mut self, view: &GrayView) -> Result<&[Detection], DetectError> {
        self.detect_timed(view, &mut || 0)
    }

    /// As [`Detector::detect`], timing each stage with `clock` (any monotonic counter, e.g.
    /// nanoseconds); the times land in [`FrameStats::times`].
    pub fn detect_timed(
        &mut self,
        view: &GrayView,
        clock: &mut dyn FnMut() -> u64,
    ) -> Result<&[Detection], DetectError> {
        if (view.width(), view.height()) != (self.width, self.height) {
            return Err(DetectError::WrongSize {
                expected: (self.width, self.height),
                got: (view.width(), view.height()),
            });
        }
        self.detections.clear();
        self.stats = FrameStats::default();
        let t0 = clock();
        // Step 1. Threshold.
        self.thresholder.run(view, &self.params, &mut self.binary);
        let t1 = clock();
        // Step 2. Borders. A tag of the minimum area has a perimeter of about 4 sqrt(area).
        let min_side = libm::sqrtf(self.params.min_area_px as f32).max(6.0);
        let max_area =
            self.params.max_area_frac.clamp(0.0, 1.0) * (self.width * self.height) as f32;
        let cp = ContourParams {
            min_outer_perimeter: (3.0 * min_side) as u32,
            max_outer_perimeter: (5.0 * libm::sqrtf(max_area)) as u32 + 16,
            min_loose_hole_perimeter: MIN_LOOSE_HOLE_PERIMETER,
        };
        self.contours.run(&self.binary, &cp);
        let t2 = clock();
        // Step 3. Quads, corners, slot and code.
        let qp = QuadParams {
            min_area: self.params.min_area_px as f32,
            max_area,
        };
        // A frame smoothed against heavy noise is also read smoothed: the coarse edges, border
        // levels, slot and cells then average nine pixels each. The final edges are located
        // on the frame itself, where the extra blur cannot spread a small tag's edge into
        // its neighbourhood.
        let smoothed = self.thresholder.smoothed_view();
        let levels = smoothed.as_ref().unwrap_or(view);
        let borders = self.contours.borders();
        let mut truncated = self.contours.truncated();
        let mut tags_full = false;
        let mut quads = 0u32;
        // Outer borders of a tag's size that are not quite a quad (a spur where the quiet
        // zone broke, noise along a dim edge): second-chance seeds.
        let mut failed = [0u32; MAX_FAILED_SEEDS];
        let mut n_failed = 0usize;
        for (bi, b) in borders.iter().enumerate() {
            if b.is_hole || b.len == 0 {
                continue;
            }
            let rough = match quad::fit(self.contours.points(b), &qp, &mut self.quad_scratch) {
                Ok(q) => q,
                Err(QuadReject::NotStraight | QuadReject::NotQuad | QuadReject::NotConvex) => {
                    if let Some(f) = failed.get_mut(n_failed) {
                        *f = bi as u32;
                        n_failed += 1;
                    }
                    continue;
                }
                Err(_) => continue,
            };
            quads += 1;
            let Some(det) = decode(
                view,
                levels,
                &rough,
                &self.params,
                &self.linear,
                self.lens.as_ref(),
                borders,
                bi as u32,
                None,
            ) else {
                continue;
            };
            // The list holds `max_tags`: a full one ends the frame's decoding.
            if self.detections.push(det).is_err() {
                truncated = true;
                tags_full = true;
                break;
            }
        }
        // Step 4. A second chance around holes that no tag found explains: a tag whose
        // quiet zone broke (its border joined the table) still shows its interior as a hole.
        let (mut windows, mut rescued) = (0u32, 0u32);
        let wcp = ContourParams {
            min_loose_hole_perimeter: u32::MAX,
            ..cp
        };
        let min_hole = (MIN_HOLE_SHARE * qp.min_area).max(6.0);
        let (max_w, max_h) = self.rescue.max_size();
        let tile = self.thresholder.tile() as u16;
        let mut budget = MAX_WINDOW_PIXELS;
        let mut skipped = 0u32;
        let seeds = borders.iter().map(|b| (b, false)).chain(
            failed[..n_failed]
                .iter()
                .filter(|&&i| {
                    // A tag's border holds its interior: blobs without a hole are no tag,
                    // except in a noisy frame, where the interior's holes break open too.
                    smoothed.is_some()
                        || borders
                            .iter()
                            .any(|h| h.is_hole && h.parent == i && h.area >= min_hole)
                })
                .map(|&i| (&borders[i as usize], true)),
        );
        for (h, outer_seed) in seeds {
            if tags_full {
                break;
            }
            if !outer_seed && (!h.is_hole || h.area < min_hole) {
                continue;
            }
            let ext = (h.bbox[2] - h.bbox[0]).max(h.bbox[3] - h.bbox[1]) as usize + 1;
            if ext < 3
                || ext > max_w.min(max_h).saturating_sub(20)
                || tile_block(&h.bbox, tile)
                || self
                    .detections
                    .iter()
                    .any(|d| inside(&d.corners, h.centroid))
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
                x0: cx.saturating_sub(ww / 2).min(self.width - ww),
                y0: cy.saturating_sub(wh / 2).min(self.height - wh),
                w: ww,
                h: wh,
            };
            if ww * wh > budget || windows >= MAX_WINDOWS {
                skipped += 1;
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
            windows += 1;
            self.rescue.run(levels, win, radius, RESCUE_PERCENT, &wcp);
            let origin = [win.x0 as f32, win.y0 as f32];
            let local = [h.centroid[0] - origin[0], h.centroid[1] - origin[1]];
            let wc = self.rescue.contours();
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
                let Ok(mut rough) = quad::fit(wc.points(b), &qp, &mut self.quad_scratch) else {
                    continue;
                };
                for c in rough.iter_mut() {
                    c[0] += origin[0];
                    c[1] += origin[1];
                }
                let Some(det) = decode(
                    view,
                    levels,
                    &rough,
                    &self.params,
                    &self.linear,
                    self.lens.as_ref(),
                    wborders,
                    wi as u32,
                    Some(origin),
                ) else {
                    continue;
                };
                if det.area < RESCUE_MIN_SIDE * RESCUE_MIN_SIDE {
                    continue;
                }
                let centre = quad::centre(&det.corners);
                if self.detections.iter().any(|d| inside(&d.corners, centre)) {
                    continue;
                }
                if self.detections.push(det).is_err() {
                    truncated = true;
                    tags_full = true;
                    break;
                }
                rescued += 1;
            }
        }
        let t3 = clock();
        self.stats = FrameStats {
            contours: self.contours.traced() as u32,
            quads,
            tags: self.detections.len() as u32,
            truncated,
            noise: self.thresholder.noise(),
            edge_range: self.thresholder.edge_range(),
            smoothed: self.thresholder.smoothed(),
            windows,
            rescued,
            windows_skipped: skipped,
            limits: LimitHits {
                tags: tags_full,
                contours: self.contours.truncated() && !self.contours.points_full(),
                contour_points: self.contours.points_full(),
            },
            times: StageTimes {
                threshold: t1.wrapping_sub(t0),
                contours: t2.wrapping_sub(t1),
                decode: t3.wrapping_sub(t2),
            },
        };
        Ok(&self.detections)
    }
}

/// Second-chance windows per frame at most (32 -> 48 with the pixel budget 4 -> 6 of the
/// largest windows: +9 tags on 288 tuning frames a scenario, twice both +11).
pub const MAX_WINDOWS: u32 = 48;
/// Window pixels per frame at most, over all its second-chance windows (six of the
/// largest): bounds the stage's cost on a frame full of unexplained holes.
pub const MAX_WINDOW_PIXELS: usize = 6 * crate::rescue::WINDOW * crate::rescue::WINDOW;
/// Holes inside an ink region too large to be recorded are kept from this many border
/// pixels on, as second-chance seeds.
const MIN_LOOSE_HOLE_PERIMETER: u32 = 8;
/// Smallest hole, as a share of the smallest tag area, that seeds a second chance.
const MIN_HOLE_SHARE: f32 = 0.04;
/// Outer borders that failed the quad fit kept per frame as second-chance seeds.
const MAX_FAILED_SEEDS: usize = 32;
/// Side of a second-chance window around a failed outer border, in percent of its extent
/// (plus 8 px).
const OUTER_WINDOW_SCALE: usize = 130;
/// Side of a second-chance window, in percent of the seed hole's extent (plus 8 px).
const WINDOW_SCALE: usize = 220;
/// Side of a second-chance window around a hole that may be one code cell, in percent of
/// the hole's extent (plus 8 px), and at most [`CELL_WINDOW_HALF`] px either side of it
/// (tuned: +5 tags; 600 % did no better, and a cap of 30 or 50 px the same).
const CELL_WINDOW_SCALE: usize = 500;
/// See [`CELL_WINDOW_SCALE`].
const CELL_WINDOW_HALF: usize = 40;
/// The window's mean box radius is the seed hole's extent over this, 2..=4 px: about the
/// quiet zone's width, so that the box mean at the quiet zone falls between its paper and
/// the ink on either side (tuned on the tuning seeds: 2..=4 px did as well, 12 px lost a
/// third of the gain).
const RADIUS_DIV: usize = 12;
/// A window pixel is ink this many percent below its box mean (tuned: 3; 0 with a 2-level
/// margin did as well, 10 and above lost tags).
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
/// pass). 20 px until the cells' level stopped placing edges under uneven light
/// ([`QUIET_VS_CELLS`]); 17 px gains 13 tags on 96 tuning frames a scenario at +0.002 px of
/// corner RMSE (15 px: 16 tags, the same RMSE). 13 px since the sides are moved back by the
/// band's edge bias ([`corners::band_bias`]): +28 tags on 288 tuning frames a scenario at
/// +0.001 px (10 px: no more).
const RESCUE_MIN_SIDE: f32 = 13.0;
/// How far (px, plus 2 % of the side) the final edge pass may move a corner of a tag found
/// in a second-chance window (1 px in the first pass): there the first pass sits on a
/// quiet zone blurred into the table and is pulled inward by up to a pixel and a half,
/// which the second pass, against the paper cells' level, corrects.
const RESCUE_MAX_MOVE_PX: f32 = 2.0;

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

/// Bow (sagitta, pixels) below which a side is fitted as a straight line in the raw frame.
const MIN_BOW_PX: f32 = 0.1;

/// A tag below `min_tag_contrast` but above this share of it is read when its code is exact
/// and clear (tuned on the tuning seeds' dim scenes; 0.6 -> 0.5 with FAINT_MARGIN 0.25 ->
/// 0.15 found 3062 instead of 3004 of 3791 tags in darker dim rooms, paper at grey 18-30,
/// and no wrong ID there or on the 800 tuning frames).
const FAINT_SHARE: f32 = 0.5;
/// How far from the ink/paper midpoint every cell of a faint tag must read (0..0.5).
const FAINT_MARGIN: f32 = 0.15;
/// Largest ratio (either way, linear light) between the quiet zone's level anywhere along
/// the border and the paper cells' for the cells' levels to place the final edges (tuned:
/// 1.5 took the corner RMSE on the tuning seeds from 0.248 to 0.239 px, half_shadow 0.201 ->
/// 0.185; 1.3 refused them on small tags whose quiet zone is blurred into the table, 2.0
/// gained less).
const QUIET_VS_CELLS: f32 = 1.5;
/// Edge profiles per pixel of side along the outer edges in the final corner pass on a clean
/// frame (the inner edges take [`corners::SAMPLES_PER_PX`]). Tuned with the band's bias
/// correction: 0.5 -> 0.4 cost 0.001 px of corner RMSE on the tuning seeds (0.3: 0.004) and
/// saves a fifth of the pass, which pays for the inner edges.
const CLEAN_SAMPLES_PER_PX: f32 = 0.4;
/// Edge profiles per pixel of side in the final corner pass on a noisy (smoothed) frame (tuned:
/// 1.0 took the dim scenes' corner error from 0.386 to 0.377 px; 1.5 did no better).
const NOISY_SAMPLES_PER_PX: f32 = 1.0;
/// Farthest a border pair may lie off the line of the light's scaling, over its own
/// paper - ink difference, on a tag whose border the level planes do not fit (see
/// [`TagSampler::border_pairs`]; tuned: 0.25, +10 tags on 288 tuning frames a scenario
/// over the plain ratio test; 0.15-0.35 did about as well).
const STEP_OFF_LINE: f32 = 0.25;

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
};

/// Along each cell, how far from its ends the inner-edge profiles stay (a set neighbour turns
/// the edge there), as a share of the side.
const SPAN_MARGIN: f32 = 0.05;

/// The stretches of the border band's inner edge with a paper cell inside them, for the tag
/// with cells `code` read with the slot on quad side `slot_side`; and how many there are.
/// On the slot's side the stretch beside the slot (0.28..0.72, the slot and its blur) is
/// left out.
fn inner_spans(code: u16, slot_side: usize) -> ([corners::InnerSpan; 12], usize) {
    let mut out = [NO_SPAN; 12];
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
                out[n] = corners::InnerSpan { side, u0, u1 };
                n += 1;
            }
        }
    }
    (out, n)
}

/// Ink and paper levels (linear light, read on `view`) for each side of the quad under `sampler`: ink from
/// the middle of that side's border band, paper from the centres of the code's paper cells
/// (`code` read with the slot on `slot_side`), both where the printed areas are wide.
fn plateau_levels(
    view: &GrayView,
    sampler: &TagSampler,
    code: u16,
    slot_side: usize,
    lin: &Linear,
) -> Option<[(f32, f32); 4]> {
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
    if hi - lo > 0.12 * paper || hi >= 0.98 * lin.max() {
        return None;
    }
    // Nor where the light across the tag changes in a step that the cells do not see (a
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

/// Corners, slot and code of one rough quad; `None` unless everything checks out. `levels`
/// is the frame or, when it was smoothed against noise, its smoothed copy: the first, coarse
/// corner pass, the border levels, the slot and the cells are read there; the final corners
/// are located on the frame itself (`view`). For a quad found in a second-chance window,
/// `window` is that window's origin: `borders` are in frame coordinates less it, and the
/// final corners may move further from the first pass (see [`RESCUE_MAX_MOVE_PX`]).
#[allow(clippy::too_many_arguments)] // the stage's inputs, each used once
fn decode(
    view: &GrayView,
    levels: &GrayView,
    rough: &Quad,
    params: &Params,
    linear: &Linear,
    lens: Option<&CameraModel>,
    borders: &[Border],
    outer: u32,
    window: Option<[f32; 2]>,
) -> Option<Detection> {
    let origin = window.unwrap_or([0.0; 2]);
    let min_contrast = params.min_tag_contrast as f32;
    // Straightening edge points through the lens costs a Newton solve each: only worth it
    // where the lens bows this tag's sides measurably.
    let lens = lens.filter(|l| lens_bow_px(l, rough) > MIN_BOW_PX);
    let q = if params.refine_edges {
        corners::refine(levels, rough, min_contrast, linear, lens)?
    } else {
        *rough
    };
    quad::check_shape(&q).ok()?;
    // `levels` is the smoothed copy exactly when the frame was noisy.
    let noisy = !core::ptr::eq(levels, view);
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
    if faint && (m.bit_errors > 0 || word.min_margin < FAINT_MARGIN) {
        return None;
    }
    let k = slot.side;
    // With the code known, the paper cells give the paper level from inside the tag; a
    // second pass locates the edges against it (see `corners::refine_levels`).
    let q = if params.refine_edges {
        let plateaus = plateau_levels(levels, &sampler, cells, k, linear);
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
        // sides move back by that (tuning seeds: corner RMSE 0.248 -> 0.214 px on 288
        // frames a scenario, every scenario better; 0.8 or 1.25 of the bias did no better).
        let (spans, n) = inner_spans(cells, k);
        let spans = &spans[..n];
        match corners::band_bias(
            view,
            &q,
            spans,
            plateaus.as_ref(),
            linear,
            lens,
            inner_per_px,
        ) {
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
    })
}
