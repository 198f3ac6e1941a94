//! The detection stages over one frame: grey view in, identified tags with sub-pixel corners out.

use crate::code;
use crate::contour::{Border, ContourParams, Contours};
use crate::corners::{self, Linear};
use crate::params::{Limits, Params};
use crate::quad::{self, Quad, QuadParams, QuadScratch};
use crate::sampler::{self, TagSampler};
use crate::threshold::{BinaryImage, Thresholder};
use crate::view::GrayView;
use alloc::vec::Vec;

/// One identified tag in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Tag ID: index in the trax9 dictionary.
    pub id: u16,
    /// Image corners in pixels (distorted, pixel centres at integers), ordered TL, TR, BR, BL
    /// with "top" the slot side (TAG-SPEC.md).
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

/// The detector: owns every buffer a frame needs, sized once at construction.
pub struct Detector {
    width: usize,
    height: usize,
    params: Params,
    limits: Limits,
    thresholder: Thresholder,
    binary: BinaryImage,
    contours: Contours,
    linear: Linear,
    quad_scratch: QuadScratch,
    detections: Vec<Detection>,
    stats: FrameStats,
}

/// Time spent in each stage of the last frame, in the caller's clock units (see
/// [`Detector::detect_timed`]); all zero for [`Detector::detect`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StageTimes {
    /// Adaptive threshold.
    pub threshold: u64,
    /// Border following.
    pub contours: u64,
    /// Quad fit, corner refinement, slot and code reading.
    pub decode: u64,
}

impl Detector {
    /// Builds a detector for `width` x `height` frames; all allocation happens here.
    pub fn new(width: usize, height: usize, params: Params, limits: Limits) -> Self {
        Detector {
            width,
            height,
            params,
            limits,
            thresholder: Thresholder::new(width, height, params.tile_size as usize),
            binary: BinaryImage::new(width, height),
            contours: Contours::new(
                width,
                height,
                limits.max_contour_points,
                limits.max_contours,
            ),
            linear: Linear::new(params.gamma),
            quad_scratch: QuadScratch::new(height),
            detections: Vec::with_capacity(limits.max_tags),
            stats: FrameStats::default(),
        }
    }

    /// Frame size this detector accepts.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Current parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Replaces the parameters; takes effect from the next frame. A new tile size rebuilds the
    /// threshold stage's tile buffers (the only allocation outside construction).
    pub fn set_params(&mut self, params: Params) {
        if params.tile_size.clamp(4, 64) as usize != self.thresholder.tile() {
            self.thresholder = Thresholder::new(self.width, self.height, params.tile_size as usize);
        }
        if params.gamma != self.params.gamma {
            self.linear = Linear::new(params.gamma);
        }
        self.params = params;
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
    pub fn binary(&self) -> &BinaryImage {
        &self.binary
    }

    /// The borders of the last frame (for debugging views).
    pub fn contours(&self) -> &Contours {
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
        };
        self.contours.run(&self.binary, &cp);
        let t2 = clock();
        // Step 3. Quads, corners, slot and code.
        let qp = QuadParams {
            min_area: self.params.min_area_px as f32,
            max_area,
        };
        let borders = self.contours.borders();
        let mut truncated = self.contours.truncated();
        let mut tags_full = false;
        let mut quads = 0u32;
        for (bi, b) in borders.iter().enumerate() {
            if b.is_hole || b.len == 0 {
                continue;
            }
            let Ok(rough) = quad::fit(self.contours.points(b), &qp, &mut self.quad_scratch) else {
                continue;
            };
            quads += 1;
            let Some(det) = decode(view, &rough, &self.params, &self.linear, borders, bi as u32)
            else {
                continue;
            };
            if self.detections.len() >= self.limits.max_tags {
                truncated = true;
                tags_full = true;
                break;
            }
            self.detections.push(det);
        }
        let t3 = clock();
        self.stats = FrameStats {
            contours: self.contours.traced() as u32,
            quads,
            tags: self.detections.len() as u32,
            truncated,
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

/// Corners, slot and code of one rough quad; `None` unless everything checks out.
fn decode(
    view: &GrayView,
    rough: &Quad,
    params: &Params,
    linear: &Linear,
    borders: &[Border],
    outer: u32,
) -> Option<Detection> {
    let min_contrast = params.min_tag_contrast as f32;
    let q = if params.refine_edges {
        corners::refine(view, rough, min_contrast, linear)?
    } else {
        *rough
    };
    quad::check_shape(&q).ok()?;
    let sampler = TagSampler::new(view, &q)?;
    let contrast = sampler.contrast();
    if contrast < min_contrast || sampler.border_error > 0.55 {
        return None;
    }
    let slot = code::find_slot(&sampler)?;
    // Where the slot is large enough to survive thresholding (about 2 px wide), it must
    // also be a hole of the right size in the border band. The thesis took tag/hole area
    // 40..140; a hole's border chain runs through the ink pixels around it, so a thin slot
    // measures up to half again its area: 25..140 here.
    let area = quad::signed_area(&q);
    let side_px = libm::sqrtf(area);
    if side_px * 0.04 >= 2.5 {
        let (s, t) = sampler::rot(slot.side, 0.5, 0.1);
        let c = sampler.map().map(s, t);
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
    let k = slot.side;
    let corners = [q[k % 4], q[(k + 1) % 4], q[(k + 2) % 4], q[(k + 3) % 4]];
    Some(Detection {
        id: m.id,
        corners,
        bit_errors: m.bit_errors as u8,
        contrast,
        area,
    })
}
