//! The trax9 tag tracker: a borrowed grey frame in; identified tags, poses and tracks out.
//!
//! The tracker is built in stages, one module each, in the order a frame flows through them:
//!
//! - [`view`]: the borrowed Y plane of a camera buffer (GREY or YUYV), read in place;
//! - [`threshold`]: adaptive threshold in fixed point -> packed binary image;
//! - [`contour`]: border following (Suzuki-Abe) with a parent/child hierarchy;
//! - [`quad`]: polygon fit, convexity, size and the orientation slot;
//! - [`rescue`]: a second chance for a tag whose quiet zone broke: one window thresholded
//!   against its own local mean;
//! - [`interior`]: a tag whose border joined a cover, found round the hole of its interior;
//! - [`corners`]: sub-pixel corners from fitted edge lines, ordered from the slot;
//! - [`decode`]: a rough quad's corners, slot and code read against the dictionary;
//! - [`sampler`]: tag coordinates to grey levels, against the tag's own ink and paper;
//! - [`code`]: the trax9 dictionary and the reading of the 3x3 cells;
//! - [`detector`]: runs the detection stages over one frame with fixed buffers;
//! - [`budget`]: each content-driven stage's share of a frame's work, fixed at start-up;
//! - [`camera`], [`homography`], [`pose`]: lens model, homography and 3D pose per tag;
//! - [`table`]: the table frame from the board tags and planar poses;
//! - [`track`]: confirmation, occlusion and stabilisation across frames;
//! - [`cover`]: whether a missed tag's place shows a cover or bare table (removed);
//! - [`pipeline`]: all of the above behind one per-frame call.
//!
//! - [`storage`]: the buffer and list types the stages work in (the floor: it knows no stage);
//! - [`sizes`]: every buffer's length and bytes, composed from the stages' own (the roof).
//!
//! The core is `no_std` and needs no allocator. Every buffer is the caller's: storage sized
//! by [`storage::Sizes`] from the resolution and the [`params::Limits`] is handed to
//! [`detector::Detector::new`] or [`pipeline::Pipeline::new`], which check each buffer's
//! length and name a short one in a [`storage::StorageError`]. With the `alloc` feature
//! (implied by `std`) `Detector::boxed` and `Pipeline::boxed` allocate that storage once,
//! at construction. The per-frame calls allocate nothing, and a frame that exceeds a limit
//! is reported as truncated, never a panic.
#![no_std]
#![deny(unsafe_code)]
#![warn(missing_docs)]

#[cfg(feature = "alloc")]
extern crate alloc;
#[cfg(any(test, feature = "std"))]
extern crate std;

pub mod bitten;
pub mod budget;
pub mod camera;
pub mod code;
pub mod contour;
pub mod corners;
pub mod cover;
pub mod decode;
pub mod detector;
pub mod homography;
pub mod interior;
pub mod params;
pub mod partial;
pub mod pipeline;
pub mod pose;
pub mod quad;
pub mod rescue;
pub mod sampler;
pub mod sizes;
pub mod storage;
pub mod table;
pub mod threshold;
pub mod track;

/// The borrowed grey frame every stage reads: [`trax_model::view`], re-exported here.
pub mod view {
    pub use trax_model::view::{GrayView, ViewError, MAX_SIDE};
}

/// Frame sources (camera, simulator, files): [`trax_model::source`], re-exported here.
pub mod source {
    pub use trax_model::source::{Frame, FrameSource};
}

pub use camera::CameraModel;
pub use code::{DICTIONARY_LEN, FAMILY};
pub use detector::{Detection, Detector};
pub use params::{Limits, Params};
pub use pipeline::{FrameReport, Pipeline, PipelineConfig, TagReport};
pub use storage::{Sizes, StorageError};
pub use table::{Planar, Roles, TableFrame};
pub use track::{TrackParams, TrackState};
pub use view::{GrayView, ViewError};
