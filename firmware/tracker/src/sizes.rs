//! How much memory: every buffer's length and item size, composed from the stages'.
//!
//! The roof over [`crate::storage`]: each stage says how long its own buffers are
//! ([`ThresholdStorage::len`], [`ContourStorage::len`], [`QuadStorage::len`],
//! [`DetectorStorage::len`], [`TrackerStorage::len`], [`PipelineStorage::len`]) and owns the
//! types of their items; this module adds them up into [`Sizes::len`], [`Sizes::bytes`] and
//! [`Sizes::total_bytes`]. No stage uses it, so the stages depend on the storage floor only.

use crate::contour::{Border, ContourStorage, Trace};
use crate::detector::{Detection, DetectorStorage};
use crate::pipeline::{DetectionReport, PipelineStorage, TagReport};
use crate::quad::QuadStorage;
use crate::storage::{BufferId, Sizes};
use crate::table::TagGeometry;
use crate::threshold::ThresholdStorage;
use crate::track::{Observation, Track, TrackReport, TrackerStorage};
use core::mem::size_of;

impl BufferId {
    /// Bytes of one item of this buffer.
    pub const fn item_bytes(self) -> usize {
        match self {
            BufferId::Binary => size_of::<u64>(),
            BufferId::TileMin
            | BufferId::TileMax
            | BufferId::SpreadMin
            | BufferId::SpreadMax
            | BufferId::ColumnMin
            | BufferId::ColumnMax
            | BufferId::Smooth
            | BufferId::SmoothTwice => size_of::<u8>(),
            BufferId::TileThreshold
            | BufferId::SmoothRing
            | BufferId::RowMin
            | BufferId::RowMax => size_of::<u16>(),
            BufferId::TileFlat => size_of::<bool>(),
            BufferId::PreviousRow | BufferId::Dirty => size_of::<u32>(),
            BufferId::Labels => size_of::<i32>(),
            BufferId::Traces => size_of::<Trace>(),
            BufferId::Borders => size_of::<Border>(),
            BufferId::ContourPoints => size_of::<[u16; 2]>(),
            BufferId::Hull => size_of::<[f32; 2]>(),
            BufferId::Detections => size_of::<Detection>(),
            BufferId::Tracks => size_of::<Track>(),
            BufferId::TrackReports => size_of::<TrackReport>(),
            BufferId::Assignment => size_of::<Option<usize>>(),
            BufferId::Geometry => size_of::<TagGeometry>(),
            BufferId::Observations => size_of::<Observation>(),
            BufferId::TagReports => size_of::<TagReport>(),
            BufferId::DetectionReports => size_of::<DetectionReport>(),
        }
    }
}

impl Sizes {
    /// Items buffer `b` must hold: the length its stage gives (every buffer belongs to one
    /// stage, and every other stage gives 0 for it).
    pub const fn len(&self, b: BufferId) -> usize {
        ThresholdStorage::len(self, b)
            + ContourStorage::len(self, b)
            + QuadStorage::len(self, b)
            + DetectorStorage::len(self, b)
            + TrackerStorage::len(self, b)
            + PipelineStorage::len(self, b)
    }

    /// Bytes buffer `b` takes.
    pub const fn bytes(&self, b: BufferId) -> usize {
        self.len(b).saturating_mul(b.item_bytes())
    }

    /// Bytes of all the storage these sizes describe (the tracker buffers only when
    /// `max_tracks` is set), with the second-chance window's ([`Sizes::window`]).
    pub const fn total_bytes(&self) -> usize {
        let mut sum = 0usize;
        let mut i = 0;
        while i < BufferId::ALL.len() {
            sum = sum.saturating_add(self.bytes(BufferId::ALL[i]));
            i += 1;
        }
        let w = self.window();
        let window = [
            BufferId::Binary,
            BufferId::Labels,
            BufferId::Dirty,
            BufferId::Traces,
            BufferId::Borders,
            BufferId::ContourPoints,
        ];
        let mut i = 0;
        while i < window.len() {
            sum = sum.saturating_add(w.bytes(window[i]));
            i += 1;
        }
        sum
    }
}
