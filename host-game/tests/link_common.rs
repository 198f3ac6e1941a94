//! Not a test: shared helpers for the link_* tests (included with `#[path]`).
#![allow(dead_code)]
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use host_game::link::{Link, LinkConfig, LinkState};
use trax_wire::{encode, Frame, Msg, PlanarPose, TagEntry, TagState, MAX_PACKET};

/// Frame `seq` with 16 tags on the board (about 220 bytes on the wire).
pub fn frame(seq: u32) -> Msg {
    let mut tags = trax_wire::heapless::Vec::new();
    for i in 0..16u32 {
        let _ = tags.push(TagEntry {
            id: (i % 13) as u8,
            track: i as u8,
            state: TagState::Seen,
            planar: PlanarPose::from_mm_deg(
                (i % 4) as f32 * 150.0 + (seq % 7) as f32,
                (i / 4) as f32 * 100.0,
                (seq as f32 * 3.7 + i as f32 * 20.0) % 360.0,
            ),
            camera: None,
            quality: 180 + (i as u8),
            cover: None,
        });
    }
    Msg::Frame(Frame {
        seq,
        capture_us: 5_000_000 + seq as u64 * 33_333,
        processing_us: 9_000 + seq % 100,
        tags,
    })
}

/// `m` encoded as one packet.
pub fn packet(m: &Msg) -> Vec<u8> {
    let mut buf = [0u8; MAX_PACKET];
    encode(m, &mut buf).unwrap().to_vec()
}

/// The sequence number of a Frame, `None` for other messages.
pub fn seq_of(m: &Msg) -> Option<u32> {
    match m {
        Msg::Frame(f) => Some(f.seq),
        _ => None,
    }
}

/// A fresh directory for one test's files.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("trax-link-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Quiet config: the tests count rejections themselves.
pub fn quiet() -> LinkConfig {
    LinkConfig {
        log_rejections: false,
        ..LinkConfig::default()
    }
}

/// Waits until the link reports `want`; returns how long it took, or panics after `limit`.
pub fn wait_state(link: &Link, want: LinkState, limit: Duration) -> Duration {
    let t0 = Instant::now();
    while link.state() != want {
        assert!(
            t0.elapsed() < limit,
            "link stayed {:?}, wanted {want:?}",
            link.state()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    t0.elapsed()
}

/// Receives until `pred` matches a message, within `limit`; returns everything received.
pub fn recv_until(link: &Link, limit: Duration, mut pred: impl FnMut(&Msg) -> bool) -> Vec<Msg> {
    let t0 = Instant::now();
    let mut got = Vec::new();
    while t0.elapsed() < limit {
        if let Some(m) = link.recv_timeout(Duration::from_millis(20)) {
            let done = pred(&m);
            got.push(m);
            if done {
                return got;
            }
        }
    }
    panic!(
        "wanted message not received in {limit:?}; got {} messages",
        got.len()
    );
}

/// Writes `bytes` to `w`, failing the test on an error.
pub fn write_all(w: &mut impl Write, bytes: &[u8]) {
    w.write_all(bytes).unwrap();
    w.flush().unwrap();
}
