//! The allocation tests' set-up: their counting allocator (trax-testkit's, told which
//! daemon thread to leave out) and simulator frames rendered in advance to replay.
//!
//! Each test file that uses it is its own process, so a thread left behind by one test (a
//! writer stuck on a pty nobody reads) cannot allocate inside another's counted region.
#![allow(dead_code)]
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use trax_testkit::CountingAlloc;
use trax_tracker::source::{Frame, FrameSource};
use trax_tracker::GrayView;
use traxbox::source::{sim, SourceError};

/// The allocator the allocation tests declare: its global count leaves out the daemon's
/// command reader, whose idle read time-outs make an error value every 200 ms whatever the
/// frames do (a file sink has no reader). A test's host thread leaves itself out
/// ([`trax_testkit::alloc::leave_this_thread_out`]): a host is not part of the box.
pub const fn counting() -> CountingAlloc {
    CountingAlloc::skipping_thread("traxbox-reader")
}

/// Frames rendered in advance, replayed in a loop.
pub struct Replay {
    frames: Vec<Vec<u8>>,
    /// Frame size.
    pub size: (usize, usize),
    next: u64,
}

impl FrameSource for Replay {
    type Error = SourceError;
    fn next_frame(&mut self) -> Result<Option<Frame<'_>>, SourceError> {
        let k = self.next;
        self.next += 1;
        let buf = &self.frames[(k as usize) % self.frames.len()];
        let view = GrayView::grey(buf, self.size.0, self.size.1)
            .map_err(|e| SourceError::fatal(e.to_string()))?;
        Ok(Some(Frame {
            view,
            timestamp_us: k * 33_333,
            sequence: k,
        }))
    }
    fn size(&self) -> (usize, usize) {
        self.size
    }
}

/// Eight simulator frames rendered now, to replay inside the counted region.
pub fn rendered() -> Replay {
    let mut sim = sim::open(None, 30, 7).unwrap();
    let size = sim.size();
    let mut frames = Vec::new();
    for _ in 0..8 {
        let f = sim.next_frame().unwrap().unwrap();
        let mut buf = vec![0u8; size.0 * size.1];
        for y in 0..size.1 {
            for x in 0..size.0 {
                buf[y * size.0 + x] = f.view.get(x, y);
            }
        }
        frames.push(buf);
    }
    Replay {
        frames,
        size,
        next: 0,
    }
}
