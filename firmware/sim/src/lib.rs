//! The virtual camera: renders what the box's webcam would see of a table with trax9 tags.
//!
//! Every later stage is developed and tested against these frames, so the renderer is built
//! for exact ground truth rather than looks: per-pixel rays through an OpenCV Brown-Conrady
//! camera, exact ray/plane intersection for every tag (lifted and tilted tags included),
//! analytic box-filter coverage so edges are true to sub-pixel, then lighting, blur, noise,
//! a gamma tone curve and quantisation to 8 bits. The same seed gives the same bytes.
//!
//! Conventions (shared with the tracker and the tests):
//! - Table frame: x to the right, y away from the viewer, z up out of the table, millimetres.
//! - Tag frame (docs/tag-spec.md): x right, y toward the slot side, z out of the printed face.
//! - Camera frame (OpenCV): x right, y down, z forward; the top-left pixel centre is (0, 0).
//! - Ground-truth `R`, `t` map the tag frame to the camera frame.
//!
//! Modules: [`camera`] (intrinsics and placement), [`tag`] (the docs/tag-spec.md geometry, used by
//! the renderer and the print tools), [`scene`] (what is on the table and how it is lit),
//! [`occluder`] (fingertips, pens and cards' edges over tags), [`cover`] (what of each tag
//! they hide, and the partial-cover frames), [`slide`] (cards pushed by a fingertip),
//! [`render`] (the renderer and its ground truth), [`source`] (a frame source for the
//! tracker), [`sheet`] (printable SVG sheets), [`calibration`] (the camera calibration sheet
//! and simulated views of it), [`textured`] (the benchmark frames on busy tables: wood,
//! cardboard, tablecloths, newspaper, with hands).

#![deny(unsafe_code)]

pub mod calibration;
pub mod camera;
pub mod cover;
pub mod domain;
pub mod occluder;
mod pattern;
pub mod render;
pub mod response;
mod rng;
pub mod scene;
pub mod sheet;
pub mod slide;
pub mod source;
pub mod tag;
mod texture;
pub mod textured;

pub use camera::{Camera, CameraPlacement};
pub use cover::{cover_truth, partial_cover_scene, tag_cover, CoverPlan, CoverScene, TagCover};
pub use domain::Domain;
pub use occluder::{skin_albedo, Cover, Finger, Occluder, Pen};
pub use render::{tone, tone_inverse, FrameTruth, Planar, Renderer, TagTruth};
pub use response::{Response, ToneCurve};
pub use scene::{
    Gloss, GradientLight, Hand, Ink, Lighting, Scenario, Scene, ShadowEdge, Spot, Surface,
    TagPlacement, UnknownScenario,
};
pub use slide::{Contact, Slide, SlideSequence, SlideState};
pub use source::SimSource;

/// Largest frame side the renderer accepts: a frame view's ([`trax_model::view::MAX_SIDE`]).
pub use trax_model::view::MAX_SIDE;

/// Smallest frame side the renderer accepts: below this no tag is recognisable.
pub const MIN_SIDE: usize = 16;

/// Why the simulator cannot do what was asked.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum SimError {
    /// The frame size is outside [`MIN_SIDE`]..=[`MAX_SIDE`].
    BadSize {
        /// Requested width in pixels.
        width: usize,
        /// Requested height in pixels.
        height: usize,
    },
    /// The scene's camera has another resolution than the renderer.
    SizeMismatch {
        /// The renderer's (width, height).
        renderer: (usize, usize),
        /// The scene camera's (width, height).
        camera: (usize, usize),
    },
    /// A camera parameter is unusable (the message names it).
    BadCamera(String),
    /// A tag placement is unusable (the message names it).
    BadTag(String),
    /// A tag ID that the trax9 dictionary does not have.
    UnknownTagId(u16),
    /// Random placement could not fit that many non-overlapping tags in view.
    TooManyTags {
        /// Tags asked for.
        asked: usize,
        /// Tags that fitted.
        placed: usize,
    },
}

impl core::fmt::Display for SimError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SimError::BadSize { width, height } => write!(
                f,
                "frame size {width}x{height} is not usable: each side must be {MIN_SIDE}..={MAX_SIDE} pixels"
            ),
            SimError::SizeMismatch { renderer, camera } => write!(
                f,
                "the scene's camera is {}x{} but the renderer was built for {}x{}: build the renderer with the camera's size",
                camera.0, camera.1, renderer.0, renderer.1
            ),
            SimError::BadCamera(m) => write!(f, "bad camera: {m}"),
            SimError::BadTag(m) => write!(f, "bad tag placement: {m}"),
            SimError::UnknownTagId(id) => write!(
                f,
                "tag ID {id} is not in the {} dictionary: valid IDs are 0..={}",
                trax_model::FAMILY,
                trax_model::DICTIONARY_LEN - 1
            ),
            SimError::TooManyTags { asked, placed } => write!(
                f,
                "only {placed} of {asked} tags fit in view without overlapping: ask for fewer tags or a larger frame"
            ),
        }
    }
}

impl std::error::Error for SimError {}
