//! The per-frame loop allocates nothing after start-up: counted with a global allocator.
//!
//! The simulator allocates while rendering (its script and renderer), so the frames are
//! rendered before the counted region and replayed from memory; everything from the frame
//! to the bytes on the sink (tracker, packet encoding, statistics, writer thread) is counted.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use trax_tracker::source::{Frame, FrameSource};
use trax_tracker::GrayView;
use traxbox::daemon::{Daemon, Options, Step};
use traxbox::source::{sim, SourceError};

struct Counting;
static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicU64 = AtomicU64::new(0);

// SAFETY: forwards to the system allocator unchanged; only counts calls.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Frames rendered in advance, replayed in a loop.
struct Replay {
    frames: Vec<Vec<u8>>,
    size: (usize, usize),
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

#[test]
fn per_frame_loop_allocates_nothing() {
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
    let mut src = Replay {
        frames,
        size,
        next: 0,
    };
    let path = std::env::temp_dir().join(format!("traxbox-alloc-{}.bin", std::process::id()));
    let link = traxbox::sink::open(&traxbox::spec::SinkSpec::File(path.clone()), 921_600).unwrap();
    // A short stats period so Stats packets are encoded and sent inside the counted region.
    let opts = Options {
        stats_period: std::time::Duration::from_millis(100),
        print_stats: false,
        ..Options::default()
    };
    let profile = board_config::Profile::default();
    let mut daemon = Daemon::new(&profile, size, link, opts).unwrap();
    // Warm up: the first frames touch lazily initialised state (thread-locals, the clock).
    for _ in 0..3 {
        assert_eq!(daemon.step(&mut src).unwrap(), Step::Frame);
    }
    ALLOCS.store(0, Ordering::Relaxed);
    COUNTING.store(true, Ordering::Relaxed);
    let t = std::time::Instant::now();
    let mut n = 0;
    while n < 60 || t.elapsed() < std::time::Duration::from_millis(350) {
        assert_eq!(daemon.step(&mut src).unwrap(), Step::Frame);
        n += 1;
    }
    COUNTING.store(false, Ordering::Relaxed);
    let allocs = ALLOCS.load(Ordering::Relaxed);
    let summary = daemon.finish();
    let _ = std::fs::remove_file(&path);
    eprintln!("{n} frames, {allocs} allocations; {summary}");
    assert_eq!(allocs, 0, "{allocs} allocations in {n} frames");
    assert_eq!(summary.frames, n + 3);
    // Hello + frames + Stats (at least 3 periods of 100 ms) reached the file.
    assert!(summary.packets >= n + 3 + 1 + 3, "{summary}");
}
