//! The per-frame loop allocates nothing after start-up: counted with a global allocator.
//!
//! The simulator allocates while rendering (its script and renderer), so the frames are
//! rendered before the counted region and replayed from memory; everything from the frame
//! to the bytes on the sink (tracker, packet encoding, statistics, writer thread) is counted.

#[path = "common/counting.rs"]
mod counting;

use counting::{counting, rendered};
use trax_testkit::CountingAlloc;
use traxbox::daemon::{Daemon, Options, Step};

#[global_allocator]
static GLOBAL: CountingAlloc = counting();

#[test]
fn per_frame_loop_allocates_nothing() {
    let _turn = GLOBAL.take_turn();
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
    GLOBAL.check_sees_this_thread();
    GLOBAL.start();
    let t = std::time::Instant::now();
    let mut n = 0;
    while n < 60 || t.elapsed() < std::time::Duration::from_millis(350) {
        assert_eq!(daemon.step(&mut src).unwrap(), Step::Frame);
        n += 1;
    }
    let allocs = GLOBAL.stop();
    let summary = daemon.finish();
    let _ = std::fs::remove_file(&path);
    eprintln!("{n} frames, {allocs} allocations; {summary}");
    assert_eq!(allocs, 0, "{allocs} allocations in {n} frames");
    assert_eq!(summary.frames, n + 3);
    // Hello + frames + Stats (at least 3 periods of 100 ms) reached the file.
    assert!(summary.packets >= n + 3 + 1 + 3, "{summary}");
}
