//! A counting global allocator and replayed simulator frames, shared by the allocation tests.
//! Each test file that uses it is its own process, so a thread left behind by one test (a
//! writer stuck on a pty nobody reads) cannot allocate inside another's counted region.
#![allow(dead_code)]
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;
use trax_tracker::source::{Frame, FrameSource};
use trax_tracker::GrayView;
use traxbox::source::{sim, SourceError};

/// The counting allocator: forwards to the system allocator, counts the calls that [`counts`] admits.
pub struct Counting;
/// Whether allocations are being counted.
pub static COUNTING: AtomicBool = AtomicBool::new(false);
/// Allocations counted.
pub static ALLOCS: AtomicU64 = AtomicU64::new(0);
/// The tests take turns: the count is global.
pub static SERIAL: Mutex<()> = Mutex::new(());

thread_local! {
    /// Set on a test's host thread: a host is not part of the box.
    pub static HOST: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether an allocation now counts: the loop's and the writer's threads, not a host's and
/// not the daemon's command reader (whose idle read time-outs make an error value every
/// 200 ms, whatever the frames do; a file sink has no reader).
pub fn counts() -> bool {
    COUNTING.load(Ordering::Relaxed)
        && !HOST.try_with(|h| h.get()).unwrap_or(true)
        && std::thread::current().name() != Some("traxbox-reader")
}

/// Checks that an allocation on this (the test's) thread is counted, so that the threads
/// left out above never include the one the loop runs on.
pub fn counting_sees_this_thread() {
    ALLOCS.store(0, Ordering::Relaxed);
    COUNTING.store(true, Ordering::Relaxed);
    let b = std::hint::black_box(Box::new(7u64));
    COUNTING.store(false, Ordering::Relaxed);
    drop(b);
    assert_eq!(
        ALLOCS.load(Ordering::Relaxed),
        1,
        "the counter misses the test's thread"
    );
    ALLOCS.store(0, Ordering::Relaxed);
}

// SAFETY: forwards to the system allocator unchanged; only counts calls.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if counts() {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if counts() {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        System.realloc(p, l, n)
    }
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
