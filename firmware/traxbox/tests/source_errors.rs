//! How the loop treats source errors: a fatal one ends it with the source's message, a lost
//! camera is logged and skipped, and the simulator runs as a daemon source as it is.

use std::sync::atomic::AtomicBool;
use trax_tracker::source::{Frame, FrameSource};
use trax_tracker::GrayView;
use traxbox::daemon::{Daemon, DaemonError, Options};
use traxbox::source::{SourceError, SourceErrorKind};

/// A grey frame `n` times, then the error `fail` makes.
struct Scripted<E> {
    grey: Vec<u8>,
    good: u64,
    next: u64,
    fail: fn() -> E,
}

impl<E> FrameSource for Scripted<E> {
    type Error = E;
    fn next_frame(&mut self) -> Result<Option<Frame<'_>>, E> {
        let k = self.next;
        self.next += 1;
        if k >= self.good {
            return Err((self.fail)());
        }
        let view = GrayView::grey(&self.grey, 64, 48).expect("64x48 grey");
        Ok(Some(Frame {
            view,
            timestamp_us: k * 33_333,
            sequence: k,
        }))
    }
    fn size(&self) -> (usize, usize) {
        (64, 48)
    }
}

fn daemon(size: (usize, usize), name: &str) -> (Daemon, std::path::PathBuf) {
    let path =
        std::env::temp_dir().join(format!("traxbox-srcerr-{name}-{}.bin", std::process::id()));
    let link = traxbox::sink::open(&traxbox::spec::SinkSpec::File(path.clone()), 115_200)
        .expect("file sink");
    let d = Daemon::new(
        &board_config::Profile::default(),
        size,
        link,
        Options::default(),
    )
    .expect("daemon");
    (d, path)
}

#[test]
fn fatal_source_error_ends_the_loop_with_its_message() {
    let mut src = Scripted {
        grey: vec![128; 64 * 48],
        good: 2,
        next: 0,
        fail: || SourceError::fatal("replay: frame 2 is missing"),
    };
    let (mut d, path) = daemon((64, 48), "fatal");
    let stop = AtomicBool::new(false);
    let e = d.run(&mut src, None, &stop).unwrap_err();
    assert!(
        matches!(&e, DaemonError::Source(s) if s.kind() == SourceErrorKind::Fatal),
        "{e:?}"
    );
    assert_eq!(e.to_string(), "replay: frame 2 is missing");
    assert_eq!(d.frames().0, 2);
    let summary = d.finish();
    assert_eq!((summary.frames, summary.skipped), (2, 0));
    let _ = std::fs::remove_file(path);
}

#[test]
fn a_frame_of_another_size_is_the_trackers_error() {
    let mut src = Scripted {
        grey: vec![128; 64 * 48],
        good: 1,
        next: 0,
        fail: || SourceError::fatal("unreachable"),
    };
    // Built for 640x480, fed 64x48.
    let (mut d, path) = daemon((640, 480), "size");
    let e = d.step(&mut src).unwrap_err();
    assert!(matches!(e, DaemonError::Tracker(_)), "{e:?}");
    assert_eq!(
        e.to_string(),
        "frame is 64x48 but the tracker was built for 640x480: rebuild it for the camera's resolution"
    );
    d.finish();
    let _ = std::fs::remove_file(path);
}

#[cfg(feature = "camera")]
#[test]
fn lost_camera_is_skipped_and_counted() {
    use traxbox::daemon::Step;
    use traxbox::source::v4l::CameraError;
    let mut src = Scripted {
        grey: vec![128; 64 * 48],
        good: 1,
        next: 0,
        fail: || CameraError::NotOpen {
            path: "/dev/video7".into(),
        },
    };
    let (mut d, path) = daemon((64, 48), "gone");
    assert_eq!(d.step(&mut src).unwrap(), Step::Frame);
    assert_eq!(d.step(&mut src).unwrap(), Step::Skipped);
    assert_eq!(d.step(&mut src).unwrap(), Step::Skipped);
    let summary = d.finish();
    assert_eq!((summary.frames, summary.skipped), (1, 2));
    let _ = std::fs::remove_file(path);
}

#[cfg(feature = "sim")]
#[test]
fn the_simulator_is_a_daemon_source_as_it_is() {
    use traxbox::daemon::Step;
    use traxbox::source::sim;
    let mut src = sim::open(None, 30, 3).expect("simulator");
    let mut profile = board_config::Profile::default();
    sim::calibrate(&src, &mut profile.camera);
    let path = std::env::temp_dir().join(format!("traxbox-srcerr-sim-{}.bin", std::process::id()));
    let link = traxbox::sink::open(&traxbox::spec::SinkSpec::File(path.clone()), 115_200)
        .expect("file sink");
    let mut d = Daemon::new(&profile, src.size(), link, Options::default()).expect("daemon");
    for _ in 0..5 {
        assert_eq!(d.step(&mut src).unwrap(), Step::Frame);
    }
    assert_eq!(src.next_index(), 5);
    // 3 board tags + start + 12 track tags are all in view of the default scene.
    assert_eq!(src.last_truth().tags.len(), 16);
    let summary = d.finish();
    assert_eq!(summary.frames, 5);
    let _ = std::fs::remove_file(path);
}
