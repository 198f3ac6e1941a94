//! The detection stages over one frame: grey view in, identified tags with sub-pixel corners out.

use crate::params::{Limits, Params};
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
    detections: Vec<Detection>,
    stats: FrameStats,
}

impl Detector {
    /// Builds a detector for `width` x `height` frames; all allocation happens here.
    pub fn new(width: usize, height: usize, params: Params, limits: Limits) -> Self {
        Detector {
            width,
            height,
            params,
            limits,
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

    /// Replaces the parameters; takes effect from the next frame.
    pub fn set_params(&mut self, params: Params) {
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

    /// Finds and identifies the tags in `view`; allocates nothing.
    pub fn detect(&mut self, view: &GrayView) -> Result<&[Detection], DetectError> {
        if (view.width(), view.height()) != (self.width, self.height) {
            return Err(DetectError::WrongSize {
                expected: (self.width, self.height),
                got: (view.width(), view.height()),
            });
        }
        self.detections.clear();
        self.stats = FrameStats::default();
        Ok(&self.detections)
    }
}
