//! Sending previews allocates nothing per frame: counted with a global allocator.
//!
//! The chunks of a preview go out of the pixel buffer the daemon allocated at start-up. Only
//! the step that starts a preview may allocate (the set-up check of its full frame); every
//! other step is counted, with previews requested as fast as the link allows (EveryMs(0)).
//! The frames are rendered before the counted region and replayed from memory.
#![cfg(unix)]

#[path = "common/counting.rs"]
mod counting;

use counting::{counting, rendered};
use std::io::Read;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use trax_testkit::alloc::leave_this_thread_out;
use trax_testkit::CountingAlloc;
use traxbox::daemon::{Daemon, Options, Step};

#[global_allocator]
static GLOBAL: CountingAlloc = counting();

#[test]
fn sending_previews_allocates_nothing_per_frame() {
    let _turn = GLOBAL.take_turn();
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
        leave_this_thread_out();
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
    GLOBAL.check_sees_this_thread();
    let mut counted = 0u64;
    let mut allocs = 0u64;
    for _ in 0..250 {
        let before = daemon.preview_counters().started;
        GLOBAL.start();
        assert_eq!(daemon.step(&mut src).unwrap(), Step::Frame);
        let n = GLOBAL.stop();
        if daemon.preview_counters().started == before {
            allocs += n;
            counted += 1;
        }
    }
    let c = daemon.preview_counters();
    let _summary = daemon.finish();
    stop.store(true, Ordering::Relaxed);
    let bytes = host.join().unwrap();
    eprintln!("{counted} counted frames, {allocs} allocations; {c:?}; {bytes} bytes read");
    assert!(c.completed >= 2, "{c:?}");
    assert!(c.chunks >= 180, "{c:?}");
    assert_eq!(
        allocs, 0,
        "{allocs} allocations in {counted} frames sending previews"
    );
}
