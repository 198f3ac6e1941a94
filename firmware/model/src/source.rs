//! Frame sources: anything that yields borrowed grey frames with a capture time.
//!
//! The simulator, an image-sequence reader and the V4L2 camera implement [`FrameSource`], so
//! everything from [`GrayView`] onward runs the same code for a real box and a virtual one.

use crate::view::GrayView;

/// One captured frame: the Y plane, borrowed from the source until the next call.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// The luminance plane, read in place.
    pub view: GrayView<'a>,
    /// Capture time in microseconds on the source's monotonic clock.
    pub timestamp_us: u64,
    /// The source's own frame counter (gaps mean frames the source dropped).
    pub sequence: u64,
}

/// A producer of frames; the frame borrows the source until the next call.
pub trait FrameSource {
    /// The source's error (device gone, file unreadable, ...).
    type Error;
    /// Waits for and returns the next frame; `Ok(None)` when a finite source is exhausted.
    fn next_frame(&mut self) -> Result<Option<Frame<'_>>, Self::Error>;
    /// Width and height of the frames this source yields.
    fn size(&self) -> (usize, usize);
}
