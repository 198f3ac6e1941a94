//! The detection stages over one frame: grey view in, identified tags with sub-pixel corners out.
//!
//! [`Detector::detect_timed`] runs six numbered, timed steps, each the function of its own
//! stage module: 1. threshold ([`crate::threshold`]), 2. borders ([`crate::contour`]),
//! 3. quads and codes ([`crate::decode::read_borders`]), 4. covered tags on the borders
//! that were a quad with a bite out of it ([`crate::bitten`], [`crate::partial`]), 5. second
//! chances ([`crate::rescue::Rescue::second_chances`]), 6. tags found from their interiors
//! ([`crate::interior::read_interiors`]). Every limit a step can reach is counted in
//! [`FrameStats`].

use crate::bitten;
use crate::budget::{Budget, Spent, Stopped};
use crate::camera::CameraModel;
use crate::contour::{ContourParams, ContourStorage, Contours};
use crate::corners::Linear;
use crate::decode::{self, DecodeConfig, Frames, MAX_FAILED_SEEDS};
use crate::interior::{self, Interiors};
use crate::params::{Limits, ParamError, Params};
use crate::partial;
use crate::quad::{self, Quad, QuadParams, QuadScratch, QuadStorage};
use crate::rescue::{inside, Rescue, SecondChances, Seeds, WindowStorage};
use crate::storage::{check_frame, Buf, BufferId, List, Sizes, StorageError};
use crate::threshold::{BinaryImage, ThresholdStorage, Thresholder, MAX_TILE, MIN_TILE};
use crate::view::GrayView;

pub use crate::decode::Detection;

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
    /// Tags found in those windows (included in `tags`).
    pub rescued: u32,
    /// Second-chance seeds left without a window because the frame's window share
    /// ([`crate::budget::Budget::windows`], [`crate::budget::Budget::window_pixels`]) was
    /// spent.
    pub windows_skipped: u32,
    /// Outer borders that nearly made a quad but found no room among the second-chance
    /// seeds ([`crate::decode::MAX_FAILED_SEEDS`] a frame).
    pub seeds_dropped: u32,
    /// Tags found through a cover over part of their border (steps 4, 5 and 6,
    /// [`crate::partial`]; included in `tags`).
    pub partial: u32,
    /// Known tracks' tags found through a cover near their predicted place
    /// ([`Detector::find_known`]; included in `tags`).
    pub known: u32,
    /// Which limits were hit (each also sets `truncated`).
    pub limits: LimitHits,
    /// What the content-driven stages took of the frame's [`crate::budget::Budget`] (second-chance
    /// windows, partial reads...), and which stopped on it.
    pub spent: Spent,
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
    /// The last frame's outer borders of a tag's size that read as no tag (failed quads,
    /// undecoded quads): where [`Detector::find_known_near`] looks.
    unread: [u32; 2 * MAX_FAILED_SEEDS],
    unread_len: usize,
}

/// Borders walked at most by one [`Detector::find_known_near`].
pub const NEAR_BORDERS: usize = 3;

/// Time spent in each stage of the last frame, in the caller's clock units (see
/// [`Detector::detect_timed`]); all zero for [`Detector::detect`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StageTimes {
    /// Adaptive threshold.
    pub threshold: u64,
    /// Border following.
    pub contours: u64,
    /// Quad fit, corner refinement, slot and code reading of the frame's borders.
    pub decode: u64,
    /// The second-chance windows: thresholding, tracing and decoding them.
    pub rescue: u64,
    /// Bitten borders read through their cover (step 4).
    pub partial: u64,
    /// Holes looked at for the tag round them (step 6).
    pub interior: u64,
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
            unread: [0; 2 * MAX_FAILED_SEEDS],
            unread_len: 0,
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
        if (params.tile_size as usize).clamp(MIN_TILE, MAX_TILE) != self.thresholder.tile() {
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

    /// This frame's detections: those of the last [`Detector::detect`] and any that
    /// [`Detector::find_known`] added since.
    pub fn detections(&self) -> &[Detection] {
        &self.detections
    }

    /// Looks for the tag of a known track (ID `id`) at rough corners `rough` (TL, TR, BR, BL,
    /// predicted from its last frames) in `view`, the frame last given to
    /// [`Detector::detect`], through whatever covers part of it ([`partial::read`] with
    /// [`partial::Expect::Known`]); adds it to the frame's detections when found and there
    /// is room. Allocates nothing.
    pub fn find_known(&mut self, view: &GrayView, rough: &Quad, id: u16) -> Option<Detection> {
        if (view.width(), view.height()) != (self.width, self.height) {
            return None;
        }
        let (frames, cfg) = inputs(
            view,
            &self.thresholder,
            &self.params,
            &self.linear,
            &self.lens,
        );
        self.stats.spent.known_searches += 1;
        let v = partial::read(
            &frames,
            &cfg,
            rough,
            partial::Expect::Known { id, shaped: true },
        )?;
        self.push_known(v.detection)
    }

    /// Reads rough clockwise quad `rough` as any tag through a cover ([`partial::read_why`]) in
    /// `view`, the frame last given to [`Detector::detect`], saying why it was refused; for
    /// the debugging tools (it adds nothing to the frame's detections).
    pub fn read_through_cover(
        &self,
        view: &GrayView,
        rough: &Quad,
    ) -> Result<partial::PartialView, &'static str> {
        let (frames, cfg) = inputs(
            view,
            &self.thresholder,
            &self.params,
            &self.linear,
            &self.lens,
        );
        partial::read_why(&frames, &cfg, rough, partial::Expect::Any)
    }

    /// Adds a known track's tag to the frame's detections and stats; `None` without room.
    fn push_known(&mut self, d: Detection) -> Option<Detection> {
        self.detections.push(d).ok()?;
        self.stats.known += 1;
        self.stats.tags += 1;
        Some(d)
    }

    /// Looks for the tag of a known track (ID `id`) that moved away from rough corners `pred`
    /// (TL, TR, BR, BL, its predicted place) under a cover: on the last frame's borders that
    /// read as no tag (the first pass's failed and undecoded quads), the nearest
    /// [`NEAR_BORDERS`] of a tag's size whose centre lies within `reach` px of `pred`'s. Each
    /// border's bitten quads ([`bitten::candidates`]), turned to the orientation of `last`
    /// (the track's last sighting, TL, TR, BR, BL), are read as in [`Detector::find_known`]
    /// and kept only with `last`'s proportions; each read is counted in the stats' known
    /// searches, none once `max_reads` are spent. Adds the tag found. Allocates nothing.
    pub fn find_known_near(
        &mut self,
        view: &GrayView,
        pred: &Quad,
        last: &Quad,
        id: u16,
        reach: f32,
        max_reads: u16,
    ) -> Option<Detection> {
        if (view.width(), view.height()) != (self.width, self.height) {
            return None;
        }
        let (frames, cfg) = inputs(
            view,
            &self.thresholder,
            &self.params,
            &self.linear,
            &self.lens,
        );
        let pc = quad::centre(pred);
        let side = quad::mean_side(last);
        let borders = self.contours.borders();
        // The nearest borders of about the tag's size (a cover joined to the border can
        // make it larger, never much smaller).
        let mut near = [(f32::MAX, u32::MAX); NEAR_BORDERS];
        for &bi in &self.unread[..self.unread_len] {
            let Some(b) = borders.get(bi as usize) else {
                continue;
            };
            let extent = (b.bbox[2] - b.bbox[0]).max(b.bbox[3] - b.bbox[1]) as f32;
            let d = libm::hypotf(b.centroid[0] - pc[0], b.centroid[1] - pc[1]);
            if extent < 0.6 * side || d > reach + extent {
                continue;
            }
            if let Some(slot) = near.iter_mut().max_by(|a, b| a.0.total_cmp(&b.0)) {
                if d < slot.0 {
                    *slot = (d, bi);
                }
            }
        }
        near.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        for &(_, bi) in near.iter().filter(|n| n.1 != u32::MAX) {
            let Some(b) = borders.get(bi as usize) else {
                continue;
            };
            let (quads, n) = bitten::candidates(self.contours.points(b), 0.6 * side, 1.6 * side);
            for q in &quads[..n] {
                let c = quad::centre(q);
                if libm::hypotf(c[0] - pc[0], c[1] - pc[1]) > reach
                    || self.detections.iter().any(|d| inside(&d.corners, c))
                {
                    continue;
                }
                if self.stats.spent.known_searches >= max_reads {
                    self.stats.spent.stopped.known_searches = true;
                    return None;
                }
                self.stats.spent.known_searches += 1;
                let turned = turned_like(q, last);
                let expect = partial::Expect::Known { id, shaped: false };
                if let Some(v) = partial::read(&frames, &cfg, &turned, expect)
                    .filter(|v| same_shape(&v.detection.corners, last))
                {
                    return self.push_known(v.detection);
                }
            }
        }
        None
    }

    /// Records in this frame's stats that missed tracks were left unsearched because the
    /// budget's [`crate::budget::Budget::known_searches`] was spent (`stopped`).
    pub fn note_known_stopped(&mut self, stopped: bool) {
        self.stats.spent.stopped.known_searches |= stopped;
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
        // Step 1. Threshold: the grey frame -> a packed binary image.
        self.thresholder.run(view, &self.params, &mut self.binary);
        let t1 = clock();
        // Step 2. Borders, with their hierarchy. A tag of the minimum area has a perimeter
        // of about 4 sqrt(area).
        let min_side = libm::sqrtf(self.params.min_area_px as f32).max(6.0);
        let max_area =
            self.params.max_area_frac.clamp(0.0, 1.0) * (self.width * self.height) as f32;
        let cp = ContourParams {
            min_outer_perimeter: (3.0 * min_side) as u32,
            max_outer_perimeter: (5.0 * libm::sqrtf(max_area)) as u32 + 16,
            min_loose_hole_perimeter: MIN_LOOSE_HOLE_PERIMETER,
            ring_points: RING_POINTS,
        };
        self.contours.run(&self.binary, &cp);
        let t2 = clock();
        // Step 3. Quads and codes: every outer border that fits a quad is decoded. A frame
        // smoothed against heavy noise is also read smoothed: the coarse edges, border
        // levels, slot and cells then average nine pixels each. The final edges are located
        // on the frame itself, where the extra blur cannot spread a small tag's edge into
        // its neighbourhood.
        let qp = QuadParams {
            min_area: self.params.min_area_px as f32,
            max_area,
        };
        let (frames, cfg) = inputs(
            view,
            &self.thresholder,
            &self.params,
            &self.linear,
            &self.lens,
        );
        let first = decode::read_borders(
            &frames,
            &cfg,
            &self.contours,
            &qp,
            self.limits.budget.decodes,
            &mut self.quad_scratch,
            &mut self.detections,
        );
        self.unread_len = 0;
        for &bi in first.failed[..first.failed_len]
            .iter()
            .chain(first.undecoded[..first.undecoded_len].iter())
        {
            self.unread[self.unread_len] = bi;
            self.unread_len += 1;
        }
        let t3 = clock();
        // Step 4. Covered tags: borders that were a quad with a bite out of it (a finger on
        // a corner, a pen over an edge) and that no tag found explains.
        let partial = if first.tags_full {
            Partials::default()
        } else {
            let seeds = first.failed[..first.failed_len]
                .iter()
                .chain(first.undecoded[..first.undecoded_len].iter());
            read_bitten(
                &frames,
                &cfg,
                &self.contours,
                seeds,
                [min_side, libm::sqrtf(max_area)],
                [
                    self.limits.budget.bitten_borders,
                    self.limits.budget.partial_reads,
                ],
                &mut self.detections,
            )
        };
        let t4 = clock();
        // Step 5. Second chances around holes that no tag found explains: a tag whose quiet
        // zone broke (its border joined the table) still shows its interior as a hole.
        // The covered reads' shares are what step 4 left of them.
        let budget = Budget {
            bitten_borders: self
                .limits
                .budget
                .bitten_borders
                .saturating_sub(partial.walked),
            partial_reads: self
                .limits
                .budget
                .partial_reads
                .saturating_sub(partial.tried),
            ..self.limits.budget
        };
        let second = if first.tags_full || partial.tags_full {
            SecondChances::default()
        } else {
            let seeds = Seeds {
                borders: self.contours.borders(),
                failed: &first.failed[..first.failed_len],
                quad: &qp,
                contour: &cp,
                tile: self.thresholder.tile() as u16,
                noise: self.thresholder.noise(),
                budget: &budget,
                first_pass_border_pixels: self.contours.labelled() as u32,
            };
            self.rescue.second_chances(
                &frames,
                &cfg,
                &seeds,
                &mut self.quad_scratch,
                &mut self.detections,
            )
        };
        let t5 = clock();
        // Step 6. Interiors: holes that no tag explains, looked at on the grey frame for the
        // tag round them (a dark cover joined its border to something larger).
        let inner = if first.tags_full || partial.tags_full || second.tags_full {
            Interiors::default()
        } else {
            interior::read_interiors(
                &frames,
                &cfg,
                self.contours.borders(),
                qp.min_area,
                [
                    self.limits.budget.interiors,
                    budget.partial_reads.saturating_sub(second.partial_reads),
                ],
                &mut self.detections,
            )
        };
        let t6 = clock();
        let tags_full = first.tags_full || second.tags_full || partial.tags_full || inner.tags_full;
        self.stats = FrameStats {
            contours: self.contours.traced() as u32,
            quads: first.quads,
            tags: self.detections.len() as u32,
            truncated: self.contours.truncated() || tags_full,
            noise: self.thresholder.noise(),
            edge_range: self.thresholder.edge_range(),
            smoothed: self.thresholder.smoothed(),
            rescued: second.rescued,
            windows_skipped: second.skipped,
            seeds_dropped: first.failed_dropped,
            limits: LimitHits {
                tags: tags_full,
                contours: self.contours.truncated() && !self.contours.points_full(),
                contour_points: self.contours.points_full(),
            },
            times: StageTimes {
                threshold: t1.wrapping_sub(t0),
                contours: t2.wrapping_sub(t1),
                decode: t3.wrapping_sub(t2),
                partial: t4.wrapping_sub(t3),
                rescue: t5.wrapping_sub(t4),
                interior: t6.wrapping_sub(t5),
            },
            partial: partial.found + second.partial_found + inner.found,
            known: 0,
            spent: Spent {
                decodes: first.decodes,
                windows: second.windows,
                window_pixels: second.pixels,
                window_border_pixels: second.border_pixels,
                bitten_borders: partial.walked + second.bitten_borders,
                partial_reads: partial.tried + second.partial_reads + inner.reads,
                interiors: inner.looked,
                known_searches: 0,
                stopped: Stopped {
                    decodes: first.decodes_stopped,
                    windows: second.skipped > 0,
                    partial_reads: partial.stopped || second.partial_stopped,
                    interiors: inner.stopped,
                    known_searches: false,
                },
            },
        };
        Ok(&self.detections)
    }
}

/// Holes inside an ink region too large to be recorded are kept from this many border
/// pixels on, as second-chance seeds.
const MIN_LOOSE_HOLE_PERIMETER: u32 = 8;

/// Contour points the first pass's broken rings may keep in all (see
/// [`ContourParams::ring_points`]): the rings of forty 50 px tags, a small share of the
/// arena ([`crate::params::Limits::max_contour_points`]).
const RING_POINTS: u32 = 16_384;

/// The frames a quad is read on (the frame, and its smoothed copy when the threshold smoothed
/// it against noise) and what decoding needs besides.
fn inputs<'c>(
    view: &GrayView<'c>,
    thresholder: &'c Thresholder<'_>,
    params: &'c Params,
    linear: &'c Linear,
    lens: &'c Option<CameraModel>,
) -> (Frames<'c>, DecodeConfig<'c>) {
    let smoothed = thresholder.smoothed_view();
    let frames = Frames {
        view: *view,
        levels: smoothed.unwrap_or(*view),
        noisy: smoothed.is_some(),
    };
    let cfg = DecodeConfig {
        params,
        linear,
        lens: lens.as_ref(),
    };
    (frames, cfg)
}

/// What step 4 did.
#[derive(Debug, Clone, Copy, Default)]
struct Partials {
    found: u32,
    walked: u16,
    tried: u16,
    stopped: bool,
    tags_full: bool,
}

/// Largest change of a side's share of the quad's mean side between a known track's
/// prediction and its read through a cover: a side fitted on a finger's outline a few pixels
/// inside the border shortens its two neighbours by more (7 px of 48 on a tuning slide).
const SHAPE_TOL: f32 = 0.05;

/// Whether quad `q`'s sides keep the proportions of `like`'s (each side's length over the
/// mean within [`SHAPE_TOL`]): a card moves and turns little between two frames, so a read
/// through a cover that changed its shape leans on the cover.
fn same_shape(q: &Quad, like: &Quad) -> bool {
    let (mq, ml) = (quad::mean_side(q), quad::mean_side(like));
    if mq <= 0.0 || ml <= 0.0 {
        return false;
    }
    (0..4).all(|i| {
        let len = |p: &Quad| libm::hypotf(p[(i + 1) % 4][0] - p[i][0], p[(i + 1) % 4][1] - p[i][1]);
        libm::fabsf(len(q) / mq - len(like) / ml) <= SHAPE_TOL
    })
}

/// Clockwise quad `q` with its corners renumbered so that it points the way `like` does
/// (corner 0 in the direction from the centre nearest `like`'s corner 0).
fn turned_like(q: &Quad, like: &Quad) -> Quad {
    let (qc, lc) = (quad::centre(q), quad::centre(like));
    let v = [like[0][0] - lc[0], like[0][1] - lc[1]];
    let mut best = (f32::MIN, 0usize);
    for (k, p) in q.iter().enumerate() {
        let u = [p[0] - qc[0], p[1] - qc[1]];
        let cos = (u[0] * v[0] + u[1] * v[1])
            / (libm::hypotf(u[0], u[1]) * libm::hypotf(v[0], v[1])).max(1e-6);
        if cos > best.0 {
            best = (cos, k);
        }
    }
    core::array::from_fn(|j| q[(j + best.1) % 4])
}

/// Step 4: walks `seeds` (outer borders of `contours`, at most `max_walks` of them) for
/// bitten quads and reads those through [`partial::read`], at most `max_reads` (both bound
/// the step's cost on a frame full of borders that nearly make quads: wood grain, a crumpled
/// cloth), skipping borders a tag already found lies in; `[min_side, max_side]` bound the
/// borders taken, pixels. What the walks leave goes to the frame's broken rings (holes that
/// kept their points, [`ContourParams::ring_points`]): a tag whose quiet zone a pen or a dark
/// card broke on a dark table has its outline there. Adds the tags found.
fn read_bitten<'s>(
    frames: &Frames,
    cfg: &DecodeConfig,
    contours: &Contours,
    seeds: impl Iterator<Item = &'s u32>,
    [min_side, max_side]: [f32; 2],
    [max_walks, max_reads]: [u16; 2],
    detections: &mut List<Detection>,
) -> Partials {
    let mut out = Partials::default();
    let borders = contours.borders();
    // Only broken rings kept their points ([`ContourParams::ring_points`]).
    let rings = (0..borders.len() as u32).filter(|&bi| {
        let b = &borders[bi as usize];
        b.is_hole && b.len > 0
    });
    for bi in seeds.copied().chain(rings) {
        let Some(b) = borders.get(bi as usize) else {
            continue;
        };
        let (w, h) = (
            (b.bbox[2] - b.bbox[0]) as f32,
            (b.bbox[3] - b.bbox[1]) as f32,
        );
        if w.max(h) < min_side
            || w.min(h) > 1.5 * max_side
            || detections.iter().any(|d| inside(&d.corners, b.centroid))
        {
            continue;
        }
        // A tag's ring is a tag's size both ways.
        if b.is_hole && w.min(h) < min_side {
            continue;
        }
        if out.walked >= max_walks {
            out.stopped = true;
            return out;
        }
        out.walked += 1;
        let (quads, n) = if b.is_hole {
            bitten::ring_candidates(contours.points(b), min_side, max_side)
        } else {
            bitten::candidates(contours.points(b), min_side, max_side)
        };
        // A tag already found there explains the border.
        let explained = |q: &Quad| {
            let c = quad::centre(q);
            let side = libm::sqrtf(quad::signed_area(q).abs());
            detections.iter().any(|d| {
                let e = quad::centre(&d.corners);
                libm::hypotf(e[0] - c[0], e[1] - c[1]) < 0.5 * side
            })
        };
        match partial::read_first(
            frames,
            cfg,
            &quads[..n],
            explained,
            &mut out.tried,
            max_reads,
        ) {
            partial::FirstRead::Tag(v) => {
                if detections.push(v.detection).is_err() {
                    out.tags_full = true;
                    return out;
                }
                out.found += 1;
            }
            partial::FirstRead::Spent => {
                out.stopped = true;
                return out;
            }
            partial::FirstRead::Nothing => {}
        }
    }
    out
}
