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

use crate::contour::{ContourParams, ContourStorage, Contours};
#[cfg(feature = "alloc")]
use crate::storage::{Buf, BufferId, Sizes, StorageError};
use crate::threshold::BinaryImage;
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
    /// the window's own contour limits; only the [`BufferId::Binary`] and contour buffers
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
