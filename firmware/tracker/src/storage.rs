//! Caller-owned memory: the buffer and list types every stage works in, sized once, lent to it.
//!
//! As in smoltcp, you decide how much memory the tracker gets, allocate it where you like
//! (statics, a stack frame, or one heap allocation per buffer with the `alloc` feature) and
//! the stages borrow it for as long as they live. [`Sizes`] says how long each buffer must
//! be for a frame size and [`Limits`]; every constructor checks its storage against it and
//! names a short buffer in a [`StorageError`] instead of failing later. A buffer may be
//! longer than needed: only the needed part is used, so results do not depend on the spare
//! room, nor on what the memory held before (each stage clears what it reads).
//!
//! Two kinds of storage: a [`Buf`] is a plain array of numbers (labels, thresholds, the
//! contour point arena), borrowed from a slice; a [`List`] holds records a frame adds one by
//! one (borders, detections, tracks), borrowed from a `heapless::Vec` of any capacity
//! (through [`heapless::Vec::as_mut_view`]), so its records need no initial value. With
//! `alloc`, each stage's `boxed` constructor allocates exactly the sizes, once.
//!
//! This module is the floor: it knows no stage. Each stage owns its storage type and says
//! how long its buffers are (`ThresholdStorage::len`, `ContourStorage::len`, ...); the
//! [`crate::sizes`] module at the top composes them into [`Sizes::len`] and the byte totals.

use crate::params::Limits;
use core::fmt;
use core::mem::size_of;
use core::ops::{Deref, DerefMut};
use heapless::vec::VecView;
use trax_model::view::MAX_SIDE;

#[cfg(feature = "alloc")]
use alloc::{boxed::Box, vec::Vec};

/// Each buffer a stage needs, named as the field of its storage struct.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum BufferId {
    /// Packed binary image, one `u64` per 64 pixels of each row.
    Binary,
    /// Threshold: minimum of each tile (`u8` per tile of [`crate::threshold::MIN_TILE`] pixels).
    TileMin,
    /// Threshold: maximum of each tile.
    TileMax,
    /// Threshold: minimum over each tile's neighbourhood.
    SpreadMin,
    /// Threshold: maximum over each tile's neighbourhood.
    SpreadMax,
    /// Threshold: each tile's threshold (`u16`).
    TileThreshold,
    /// Threshold: tiles without contrast of their own (`bool`).
    TileFlat,
    /// Threshold: column minima of a row of tiles (`u8`, two per pixel of a row).
    ColumnMin,
    /// Threshold: column maxima of a row of tiles.
    ColumnMax,
    /// Threshold (Wellner): the row above's running sums (`u32` per pixel of a row).
    PreviousRow,
    /// Threshold: the 3 x 3 average of a noisy frame (`u8` per pixel).
    Smooth,
    /// Threshold: the 3 x 3 average of that, for a very noisy frame (`u8` per pixel).
    SmoothTwice,
    /// Threshold: three rows of horizontal sums for the averages (`u16`).
    SmoothRing,
    /// Contours: border label of each pixel (`i32` per pixel).
    Labels,
    /// Contours: pixels labelled in the last frame (`u32`, up to one per pixel).
    Dirty,
    /// Contours: every border traced in a frame, recorded or not.
    Traces,
    /// Contours: recorded borders ([`Limits::max_contours`]).
    Borders,
    /// Contours: points of recorded borders ([`Limits::max_contour_points`]).
    ContourPoints,
    /// Quads: leftmost point of each row of a border (`u16` per row).
    RowMin,
    /// Quads: rightmost point of each row of a border.
    RowMax,
    /// Quads: convex hull of a border (up to four points per row).
    Hull,
    /// Detector: tags found in a frame ([`Limits::max_tags`]).
    Detections,
    /// Tracker: live tracks ([`crate::track::TrackParams::max_tracks`]).
    Tracks,
    /// Tracker: confirmed tracks reported per frame.
    TrackReports,
    /// Tracker: the track each observation of a frame updated.
    Assignment,
    /// Pipeline: poses of the frame's tags for the table frame.
    Geometry,
    /// Pipeline: the frame's observations handed to the tracker.
    Observations,
    /// Pipeline: tracked tags in the frame report.
    TagReports,
    /// Pipeline: raw detections with their poses in the frame report.
    DetectionReports,
}

impl BufferId {
    /// Every buffer, in the order of the stages.
    pub const ALL: [BufferId; 29] = [
        BufferId::Binary,
        BufferId::TileMin,
        BufferId::TileMax,
        BufferId::SpreadMin,
        BufferId::SpreadMax,
        BufferId::TileThreshold,
        BufferId::TileFlat,
        BufferId::ColumnMin,
        BufferId::ColumnMax,
        BufferId::PreviousRow,
        BufferId::Smooth,
        BufferId::SmoothTwice,
        BufferId::SmoothRing,
        BufferId::Labels,
        BufferId::Dirty,
        BufferId::Traces,
        BufferId::Borders,
        BufferId::ContourPoints,
        BufferId::RowMin,
        BufferId::RowMax,
        BufferId::Hull,
        BufferId::Detections,
        BufferId::Tracks,
        BufferId::TrackReports,
        BufferId::Assignment,
        BufferId::Geometry,
        BufferId::Observations,
        BufferId::TagReports,
        BufferId::DetectionReports,
    ];

    /// The storage field that holds this buffer, e.g. `contours.labels`.
    pub const fn field(self) -> &'static str {
        match self {
            BufferId::Binary => "binary",
            BufferId::TileMin => "threshold.tile_min",
            BufferId::TileMax => "threshold.tile_max",
            BufferId::SpreadMin => "threshold.spread_min",
            BufferId::SpreadMax => "threshold.spread_max",
            BufferId::TileThreshold => "threshold.tile_threshold",
            BufferId::TileFlat => "threshold.tile_flat",
            BufferId::ColumnMin => "threshold.column_min",
            BufferId::ColumnMax => "threshold.column_max",
            BufferId::PreviousRow => "threshold.previous_row",
            BufferId::Smooth => "threshold.smooth",
            BufferId::SmoothTwice => "threshold.smooth_twice",
            BufferId::SmoothRing => "threshold.smooth_ring",
            BufferId::Labels => "contours.labels",
            BufferId::Dirty => "contours.dirty",
            BufferId::Traces => "contours.traces",
            BufferId::Borders => "contours.borders",
            BufferId::ContourPoints => "contours.points",
            BufferId::RowMin => "quad.row_min",
            BufferId::RowMax => "quad.row_max",
            BufferId::Hull => "quad.hull",
            BufferId::Detections => "detections",
            BufferId::Tracks => "tracker.tracks",
            BufferId::TrackReports => "tracker.reports",
            BufferId::Assignment => "tracker.assignment",
            BufferId::Geometry => "geometry",
            BufferId::Observations => "observations",
            BufferId::TagReports => "tags",
            BufferId::DetectionReports => "detection_reports",
        }
    }
}

impl fmt::Display for BufferId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.field())
    }
}

/// Why storage cannot be used for a stage.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum StorageError {
    /// A buffer or list holds fewer items than the frame size and limits need.
    TooSmall {
        /// The buffer that is short.
        buffer: BufferId,
        /// Items it must hold ([`Sizes::len`]).
        needed: usize,
        /// Items it holds.
        got: usize,
        /// Bytes the needed items take.
        bytes: usize,
    },
    /// The frame size is outside 1..=[`MAX_SIDE`] pixels on a side.
    FrameSize {
        /// Requested width in pixels.
        width: usize,
        /// Requested height in pixels.
        height: usize,
    },
    /// The heap could not give a buffer of the needed size (`alloc` constructors only).
    OutOfMemory {
        /// The buffer that could not be allocated.
        buffer: BufferId,
        /// Items it needed.
        needed: usize,
        /// Bytes they take.
        bytes: usize,
    },
    /// A detection parameter is outside its range ([`crate::params::Params::validate`]).
    Params(crate::params::ParamError),
}

impl fmt::Display for StorageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            StorageError::TooSmall {
                buffer,
                needed,
                got,
                bytes,
            } => write!(
                f,
                "tracker storage `{buffer}` holds {got} items but needs {needed} ({bytes} bytes): size it from `Sizes::len(BufferId::{buffer:?})` for this frame size and limits"
            ),
            StorageError::FrameSize { width, height } => write!(
                f,
                "frame size {width}x{height} is not usable: each side must be 1..={MAX_SIDE} pixels"
            ),
            StorageError::OutOfMemory {
                buffer,
                needed,
                bytes,
            } => write!(
                f,
                "cannot allocate tracker storage `{buffer}` ({needed} items, {bytes} bytes): lower the limits or the frame size"
            ),
            StorageError::Params(e) => write!(
                f,
                "tracker parameter {e} (the profile's `[tracker]` section, or SetConfig)"
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for StorageError {}

/// Checks a frame size against what the stages can index.
pub(crate) fn check_frame(width: usize, height: usize) -> Result<(), StorageError> {
    if (1..=MAX_SIDE).contains(&width) && (1..=MAX_SIDE).contains(&height) {
        Ok(())
    } else {
        Err(StorageError::FrameSize { width, height })
    }
}

/// The numbers every buffer's length follows: frame size, [`Limits`] and track count.
/// [`Sizes::len`] tells how many items each buffer needs.
///
/// Every function is `const`, so storage can be sized at compile time:
///
/// ```
/// use trax_tracker::storage::{BufferId, Sizes};
/// use trax_tracker::{budget::Budget, Limits};
/// const LIMITS: Limits = Limits {
///     max_tags: 8,
///     max_contour_points: 4096,
///     max_contours: 256,
///     budget: Budget::DEFAULT,
/// };
/// const SIZES: Sizes = Sizes::detector(64, 48, &LIMITS);
/// static LABELS: [i32; SIZES.len(BufferId::Labels)] = [0; SIZES.len(BufferId::Labels)];
/// assert_eq!(LABELS.len(), 64 * 48);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sizes {
    /// Frame width in pixels.
    pub width: usize,
    /// Frame height in pixels.
    pub height: usize,
    /// Tags per frame ([`Limits::max_tags`]).
    pub max_tags: usize,
    /// Recorded contour points per frame ([`Limits::max_contour_points`]).
    pub max_contour_points: usize,
    /// Recorded borders per frame ([`Limits::max_contours`]).
    pub max_contours: usize,
    /// Tracks held at once (0 for a detector alone; `TrackParams::max_tracks` clamped into
    /// `track::MAX_TRACKS` for a pipeline).
    pub max_tracks: usize,
}

impl Sizes {
    /// Sizes of a [`crate::detector::Detector`]'s storage (no tracker buffers).
    pub const fn detector(width: usize, height: usize, limits: &Limits) -> Sizes {
        Sizes {
            width,
            height,
            max_tags: limits.max_tags,
            max_contour_points: limits.max_contour_points,
            max_contours: limits.max_contours,
            max_tracks: 0,
        }
    }
}

enum BufData<'a, T> {
    Borrowed(&'a mut [T]),
    #[cfg(feature = "alloc")]
    Owned(Box<[T]>),
}

/// A buffer of a fixed number of items: a slice the caller lends, or (with `alloc`) one
/// allocation. Dereferences to its items: both forms are a pointer and a length at the
/// same place, so reading one costs what reading a `Vec` costs.
pub struct Buf<'a, T> {
    data: BufData<'a, T>,
}

/// Bytes of `n` items of `T`.
const fn bytes_of<T>(n: usize) -> usize {
    n.saturating_mul(size_of::<T>())
}

impl<'a, T> Buf<'a, T> {
    /// The buffer cut to exactly `needed` items, or why it cannot hold them.
    pub(crate) fn fit(self, buffer: BufferId, needed: usize) -> Result<Self, StorageError> {
        let got = self.len();
        if got < needed {
            return Err(StorageError::TooSmall {
                buffer,
                needed,
                got,
                bytes: bytes_of::<T>(needed),
            });
        }
        let data = match self.data {
            BufData::Borrowed(s) => BufData::Borrowed(&mut s[..needed]),
            #[cfg(feature = "alloc")]
            BufData::Owned(b) if b.len() == needed => BufData::Owned(b),
            #[cfg(feature = "alloc")]
            BufData::Owned(b) => {
                let mut v = Vec::from(b);
                v.truncate(needed);
                BufData::Owned(v.into_boxed_slice())
            }
        };
        Ok(Buf { data })
    }
}

#[cfg(feature = "alloc")]
impl<T: Clone> Buf<'static, T> {
    /// One allocation of `len` copies of `value`; [`StorageError::OutOfMemory`] when the
    /// heap cannot give it.
    pub fn filled(buffer: BufferId, len: usize, value: T) -> Result<Self, StorageError> {
        let mut v = Vec::new();
        v.try_reserve_exact(len)
            .map_err(|_| StorageError::OutOfMemory {
                buffer,
                needed: len,
                bytes: bytes_of::<T>(len),
            })?;
        v.resize(len, value);
        Ok(Buf {
            data: BufData::Owned(v.into_boxed_slice()),
        })
    }
}

impl<'a, T> From<&'a mut [T]> for Buf<'a, T> {
    fn from(s: &'a mut [T]) -> Self {
        Buf {
            data: BufData::Borrowed(s),
        }
    }
}

impl<'a, T, const N: usize> From<&'a mut [T; N]> for Buf<'a, T> {
    fn from(s: &'a mut [T; N]) -> Self {
        Buf::from(&mut s[..])
    }
}

impl<T> Default for Buf<'_, T> {
    /// An empty buffer (what a stage holds while it lends its own buffer out).
    fn default() -> Self {
        Buf {
            data: BufData::Borrowed(&mut []),
        }
    }
}

impl<T> Deref for Buf<'_, T> {
    type Target = [T];
    #[inline]
    fn deref(&self) -> &[T] {
        match &self.data {
            BufData::Borrowed(s) => s,
            #[cfg(feature = "alloc")]
            BufData::Owned(b) => b,
        }
    }
}

impl<T> DerefMut for Buf<'_, T> {
    #[inline]
    fn deref_mut(&mut self) -> &mut [T] {
        match &mut self.data {
            BufData::Borrowed(s) => s,
            #[cfg(feature = "alloc")]
            BufData::Owned(b) => b,
        }
    }
}

impl<T> fmt::Debug for Buf<'_, T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Buf").field("len", &self.len()).finish()
    }
}

enum ListData<'a, T> {
    Borrowed(&'a mut VecView<T>),
    #[cfg(feature = "alloc")]
    Owned(Vec<T>),
}

/// A list of up to a fixed number of items: a `heapless::Vec` the caller lends (as its
/// [`VecView`]), or (with `alloc`) one allocation. Pushing never allocates; a full list
/// gives the item back. Dereferences to the items held.
pub struct List<'a, T> {
    data: ListData<'a, T>,
    cap: usize,
}

impl<'a, T> List<'a, T> {
    /// Items the list may hold.
    pub fn capacity(&self) -> usize {
        self.cap
    }

    fn memory(&self) -> usize {
        match &self.data {
            ListData::Borrowed(v) => v.capacity(),
            #[cfg(feature = "alloc")]
            ListData::Owned(v) => v.capacity(),
        }
    }

    /// The list emptied and limited to `needed` items, or why it cannot hold them.
    pub(crate) fn fit(mut self, buffer: BufferId, needed: usize) -> Result<Self, StorageError> {
        let got = self.memory();
        if got < needed {
            return Err(StorageError::TooSmall {
                buffer,
                needed,
                got,
                bytes: bytes_of::<T>(needed),
            });
        }
        self.clear();
        self.cap = needed;
        Ok(self)
    }

    /// Appends `item`, or gives it back when the list holds its capacity.
    #[inline]
    pub fn push(&mut self, item: T) -> Result<(), T> {
        match &mut self.data {
            ListData::Borrowed(v) if v.len() < self.cap => v.push(item),
            #[cfg(feature = "alloc")]
            ListData::Owned(v) if v.len() < self.cap => {
                v.push(item);
                Ok(())
            }
            _ => Err(item),
        }
    }

    /// Removes and returns the last item.
    #[inline]
    pub fn pop(&mut self) -> Option<T> {
        match &mut self.data {
            ListData::Borrowed(v) => v.pop(),
            #[cfg(feature = "alloc")]
            ListData::Owned(v) => v.pop(),
        }
    }

    /// Removes every item.
    pub fn clear(&mut self) {
        match &mut self.data {
            ListData::Borrowed(v) => v.clear(),
            #[cfg(feature = "alloc")]
            ListData::Owned(v) => v.clear(),
        }
    }

    /// Keeps the first `len` items.
    pub fn truncate(&mut self, len: usize) {
        match &mut self.data {
            ListData::Borrowed(v) => v.truncate(len),
            #[cfg(feature = "alloc")]
            ListData::Owned(v) => v.truncate(len),
        }
    }

    /// Keeps the items for which `keep` returns true, in order (it may change them).
    pub fn retain_mut(&mut self, keep: impl FnMut(&mut T) -> bool) {
        match &mut self.data {
            ListData::Borrowed(v) => v.retain_mut(keep),
            #[cfg(feature = "alloc")]
            ListData::Owned(v) => v.retain_mut(keep),
        }
    }
}

impl<T: Clone> List<'_, T> {
    /// Shortens or lengthens the list to `len` items (at most the capacity), new ones
    /// `value`.
    pub fn resize(&mut self, len: usize, value: T) {
        let len = len.min(self.cap);
        match &mut self.data {
            ListData::Borrowed(v) => {
                // `len` is within the memory (checked by `fit`), so this cannot fail.
                let _ = v.resize(len, value);
            }
            #[cfg(feature = "alloc")]
            ListData::Owned(v) => v.resize(len, value),
        }
    }
}

#[cfg(feature = "alloc")]
impl<T> List<'static, T> {
    /// An empty list in one allocation of `capacity` items; [`StorageError::OutOfMemory`]
    /// when the heap cannot give it.
    pub fn with_capacity(buffer: BufferId, capacity: usize) -> Result<Self, StorageError> {
        let mut v = Vec::new();
        v.try_reserve_exact(capacity)
            .map_err(|_| StorageError::OutOfMemory {
                buffer,
                needed: capacity,
                bytes: bytes_of::<T>(capacity),
            })?;
        Ok(List {
            data: ListData::Owned(v),
            cap: capacity,
        })
    }
}

#[cfg(feature = "alloc")]
impl<T> List<'static, T> {
    /// A list in `items`' allocation, holding up to its capacity (for one-off use: that
    /// `Vec` was allocated by the caller, unchecked).
    pub fn from_vec(items: Vec<T>) -> Self {
        let cap = items.capacity();
        List {
            data: ListData::Owned(items),
            cap,
        }
    }
}

impl<'a, T> From<&'a mut VecView<T>> for List<'a, T> {
    fn from(v: &'a mut VecView<T>) -> Self {
        let cap = v.capacity();
        List {
            data: ListData::Borrowed(v),
            cap,
        }
    }
}

impl<'a, T, const N: usize> From<&'a mut heapless::Vec<T, N>> for List<'a, T> {
    fn from(v: &'a mut heapless::Vec<T, N>) -> Self {
        List::from(v.as_mut_view())
    }
}

impl<T> Deref for List<'_, T> {
    type Target = [T];
    #[inline]
    fn deref(&self) -> &[T] {
        match &self.data {
            ListData::Borrowed(v) => v,
            #[cfg(feature = "alloc")]
            ListData::Owned(v) => v,
        }
    }
}

impl<T> DerefMut for List<'_, T> {
    #[inline]
    fn deref_mut(&mut self) -> &mut [T] {
        match &mut self.data {
            ListData::Borrowed(v) => v,
            #[cfg(feature = "alloc")]
            ListData::Owned(v) => v,
        }
    }
}

impl<'b, T> IntoIterator for &'b List<'_, T> {
    type Item = &'b T;
    type IntoIter = core::slice::Iter<'b, T>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

impl<'b, T> IntoIterator for &'b mut List<'_, T> {
    type Item = &'b mut T;
    type IntoIter = core::slice::IterMut<'b, T>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter_mut()
    }
}

impl<T: fmt::Debug> fmt::Debug for List<'_, T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}
