//! The Board packet's resend period counts camera time, not wall-clock time: a stepped or
//! replayed source gives the same packets however fast the loop runs.
//!
//! The black-box games step the simulator frame by frame; with a wall-clock period the
//! board went out again at whichever frame 2 s of real time happened to end on, which moved
//! the host's estimate of the table by a fraction of a millimetre at a different frame on a
//! loaded machine than on an idle one, and so changed a game's outcome between runs.

use std::time::Duration;
use trax_wire::{Decoder, Msg};
use traxbox::daemon::{Daemon, Options, Step};
use traxbox::source::sim;

/// Frame rate of the simulated camera.
const FPS: u64 = 30;

/// A Board packet: the capture time (us) of the Frame after it, and the board's corners.
type Sent = (u64, [[i32; 2]; 4]);

/// For each Board packet, the capture time (us) of the Frame that follows it, and the
/// board's corners; also the capture time of the run's last frame.
fn boards(frames: u64, pause: Duration, tag: &str) -> (Vec<Sent>, u64) {
    let mut profile = board_config::Profile::default();
    let mut src = sim::open(None, FPS as u32, 11).expect("simulator");
    sim::calibrate(&src, &mut profile.camera);
    let path = std::env::temp_dir().join(format!(
        "traxbox-board-period-{tag}-{}.bin",
        std::process::id()
    ));
    let link = traxbox::sink::open(&traxbox::spec::SinkSpec::File(path.clone()), 921_600)
        .expect("file sink");
    let opts = Options {
        print_stats: false,
        ..Options::default()
    };
    let mut daemon = Daemon::new(&profile, (640, 480), link, opts).expect("daemon");
    for _ in 0..frames {
        assert_eq!(daemon.step(&mut src).expect("step"), Step::Frame);
        std::thread::sleep(pause);
    }
    daemon.finish();
    let bytes = std::fs::read(&path).expect("read the stream back");
    let _ = std::fs::remove_file(&path);
    let mut dec = Decoder::new();
    let mut out = Vec::new();
    let mut pending = None;
    let mut last_us = 0;
    for b in bytes {
        match dec.push(b) {
            Some(Ok(Msg::Board(board))) => pending = Some(board.corners),
            Some(Ok(Msg::Frame(f))) => {
                last_us = f.capture_us;
                if let Some(c) = pending.take() {
                    out.push((f.capture_us, c));
                }
            }
            Some(Ok(_)) | None => {}
            Some(Err(e)) => panic!("the stream does not decode: {e}"),
        }
    }
    (out, last_us)
}

#[test]
fn the_board_goes_out_every_two_seconds_of_camera_time_at_any_loop_speed() {
    // 5 s of camera time, run as fast as the machine goes (well under 5 s of wall time).
    let (fast, end) = boards(5 * FPS, Duration::ZERO, "fast");
    assert!(!fast.is_empty(), "no Board packet in 5 s of a board scene");
    let period = 2_000_000;
    let frame = 1_000_000 / FPS;
    let mut times: Vec<u64> = fast.iter().map(|b| b.0).collect();
    times.push(end);
    for w in times.windows(2) {
        assert!(
            w[1] - w[0] <= period + frame,
            "no Board from {} us to {} us of camera time: {:?}",
            w[0],
            w[1],
            fast.iter().map(|b| b.0).collect::<Vec<_>>()
        );
    }
    // A slower loop (about 3 s of wall time for 3 s of camera time) sends the same boards
    // at the same frames.
    let (fast3, _) = boards(3 * FPS, Duration::ZERO, "fast3");
    let (slow3, _) = boards(3 * FPS, Duration::from_millis(25), "slow3");
    assert_eq!(fast3, slow3, "the Board stream depends on the loop's speed");
}
