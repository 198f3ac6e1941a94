//! The per-frame loop allocates nothing after start-up: counted with a global allocator.
//!
//! The simulator allocates while rendering (its script and renderer), so the frames are
//! rendered before the counted region and replayed from memory; everything from the frame
//! to the bytes on the sink (tracker, packet encoding, statistics, writer thread) is counted.
//!
//! Sending previews allocates nothing per frame either: the chunks of a preview go out of
//! the pixel buffer the daemon allocated at start-up. Only the step that starts a preview
//! may allocate (the set-up check of its full frame); every other step is counted, with
//! previews requested as fast as the link allows (EveryMs(0)).

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Read;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use trax_tracker::source::{Frame, FrameSource};
use trax_tracker::GrayView;
use traxbox::daemon::{Daemon, Options, Step};
use traxbox::source::{sim, SourceError};

struct Counting;
static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicU64 = AtomicU64::new(0);
/// The tests take turns: the count is global.
static SERIAL: Mutex<()> = Mutex::new(());

thread_local! {
    /// Set on a test's host thread: a host is not part of the box.
    static HOST: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether an allocation now counts: the loop's and the writer's threads, not a host's and
/// not the daemon's command reader (whose idle read time-outs make an error value every
/// 200 ms, whatever the frames do; a file sink has no reader).
fn counts() -> bool {
    COUNTING.load(Ordering::Relaxed)
        && !HOST.try_with(|h| h.get()).unwrap_or(true)
        && std::thread::current().name() != Some("traxbox-reader")
}

/// Checks that an allocation on this (the test's) thread is counted, so that the threads
/// left out above never include the one the loop runs on.
fn counting_sees_this_thread() {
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

/// Eight simulator frames rendered now, to replay inside the counted region.
fn rendered() -> Replay {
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

#[test]
fn per_frame_loop_allocates_nothing() {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut src = rendered();
    let size = src.size;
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
    counting_sees_this_thread();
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

#[test]
fn sending_previews_allocates_nothing_per_frame() {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut src = rendered();
    let size = src.size;
    let link = traxbox::sink::open(&traxbox::spec::SinkSpec::Pty, 115_200).unwrap();
    let pty = link.pty_path.clone().unwrap();
    let mut port = serialport::new(&pty, 115_200)
        .timeout(std::time::Duration::from_millis(50))
        .open()
        .unwrap();
    let mut reader = port.try_clone().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let stop_reader = Arc::clone(&stop);
    // The host side reads into a fixed buffer (it must not allocate either while counted).
    let host = std::thread::spawn(move || {
        HOST.with(|h| h.set(true));
        let mut buf = [0u8; 4096];
        let mut total = 0usize;
        while !stop_reader.load(Ordering::Relaxed) {
            if let Ok(n) = reader.read(&mut buf) {
                total += n;
            }
        }
        total
    });
    let profile = board_config::Profile::default();
    let mut daemon = Daemon::new(&profile, size, link, Options::default()).unwrap();
    let request = trax_wire::Msg::PreviewRequest(trax_wire::PreviewRequest {
        rate: trax_wire::PreviewRate::EveryMs(0),
        size: trax_wire::PreviewSize::Quarter,
    });
    trax_wire::write_msg(&mut port, &request).unwrap();
    std::thread::sleep(std::time::Duration::from_millis(500));
    for _ in 0..3 {
        assert_eq!(daemon.step(&mut src).unwrap(), Step::Frame);
    }
    assert_eq!(daemon.preview_counters().started, 1, "the request arrived");
    counting_sees_this_thread();
    let mut counted = 0u64;
    let mut allocs = 0u64;
    for _ in 0..250 {
        let before = daemon.preview_counters().started;
        ALLOCS.store(0, Ordering::Relaxed);
        COUNTING.store(true, Ordering::Relaxed);
        assert_eq!(daemon.step(&mut src).unwrap(), Step::Frame);
        COUNTING.store(false, Ordering::Relaxed);
        if daemon.preview_counters().started == before {
            allocs += ALLOCS.load(Ordering::Relaxed);
            counted += 1;
        }
    }
    let c = daemon.preview_counters();
    let _summary = daemon.finish();
    stop.store(true, Ordering::Relaxed);
    let bytes = host.join().unwrap();
    // On a loaded machine the writer may still hold queued chunks when `finish` gives up
    // waiting; it is left to fail them once the host stops reading, and that failure logs
    // a formatted message. Two allocations (14 and 1283 bytes) on a "traxbox-writer"
    // thread were seen in the other test's counted region under load: give a left-behind
    // writer time to do that before the lock lets the other test start. (Under two busy
    // loops 1 run in 14 still failed: the source of the rest is not found yet.)
    std::thread::sleep(std::time::Duration::from_millis(500));
    eprintln!("{counted} counted frames, {allocs} allocations; {c:?}; {bytes} bytes read");
    assert!(c.completed >= 2, "{c:?}");
    assert!(c.chunks >= 180, "{c:?}");
    assert_eq!(
        allocs, 0,
        "{allocs} allocations in {counted} frames sending previews"
    );
}
