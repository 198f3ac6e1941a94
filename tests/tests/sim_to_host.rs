//! End to end: simulator -> tracker -> wire -> pty -> host link, checked against ground truth.
//!
//! The daemon runs the default board scene (3 board tags, the start tag and 12 track tags)
//! and streams through a real pseudo-terminal; the host's link reads it as it would a cable.
//! Every resting tag must arrive with its ID and a planar pose within 1.5 mm and 0.5 degrees
//! of the simulator's truth (converted to board coordinates), and no tag may arrive that is
//! not on the table. A preview whose packet the box's writer drops is abandoned: no Setup
//! for it, counted in Stats, and named by the host's session with that cause.
#![cfg(unix)]

use host_game::link::{Endpoint, Link, LinkConfig};
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use trax_model::rotation::angle_diff_deg;
use trax_model::BoardOnTable;
use trax_sim::scene::BOARD_AREA_MM;
use trax_tests::e2e::board_error_mm;
use trax_tracker::source::FrameSource;
use trax_wire::{Msg, PreviewRate, PreviewRequest, PreviewSize, TagState};
use traxbox::daemon::{Daemon, Options};
use traxbox::source::sim;

#[test]
fn board_scene_arrives_at_the_host_with_true_ids_and_planar_poses() {
    let mut profile = board_config::Profile::default();
    let sink: traxbox::spec::SinkSpec = "pty".parse().expect("pty sink spec");
    let link = traxbox::sink::open(&sink, 115_200).expect("open a pty");
    let pty = link.pty_path.clone().expect("pty path");
    let mut src = sim::open(None, 30, 11).expect("simulator");
    sim::calibrate(&src, &mut profile.camera);
    let size = src.size();
    let frames = 60u64;
    let board_thread = std::thread::spawn(move || {
        let mut daemon = Daemon::new(&profile, size, link, Options::default()).expect("daemon");
        let mut truths = Vec::new();
        let stop = AtomicBool::new(false);
        for _ in 0..frames {
            daemon
                .run(&mut src, Some(truths.len() as u64 + 1), &stop)
                .expect("step");
            truths.push(src.last_truth().clone());
            // Keep to about the camera's pace so the pty never backs up.
            std::thread::sleep(Duration::from_millis(5));
        }
        let summary = daemon.finish();
        (truths, summary)
    });

    let host = Link::open(
        Endpoint::Serial {
            path: pty.into(),
            baud: 115_200,
        },
        LinkConfig::default(),
    )
    .expect("host link");
    let mut got = Vec::new();
    let mut board = None;
    let deadline = Instant::now() + Duration::from_secs(60);
    while Instant::now() < deadline && got.len() < frames as usize - 2 {
        match host.recv_timeout(Duration::from_millis(200)) {
            Some(Msg::Frame(f)) => got.push(f),
            Some(Msg::Board(b)) => board = Some(b),
            _ => {}
        }
    }
    let (truths, _summary) = board_thread.join().expect("board thread");
    assert!(
        got.len() >= 50,
        "only {} frames reached the host",
        got.len()
    );
    let board = board.expect("a Board message");
    assert!(
        board_error_mm(&board) < 2.0,
        "board corners {:?}",
        board.corners
    );

    // Board frame of `Scene::board_default`: origin at the upper-left tag (-210, 150).
    let board = BoardOnTable::centred(BOARD_AREA_MM);
    let (mut checked, mut worst_mm, mut worst_deg) = (0, 0.0f64, 0.0f64);
    for f in got.iter().filter(|f| f.seq >= 10) {
        let truth = &truths[f.seq as usize];
        // The scripted tag (the last one) moves; every other tag rests.
        let resting = &truth.tags[..truth.tags.len() - 1];
        for t in resting {
            let [bx, by, bt] =
                board.to_board_pose([t.planar.x_mm, t.planar.y_mm, t.planar.theta_deg]);
            let entry = f
                .tags
                .iter()
                .filter(|e| e.id as u16 == t.id && e.state == TagState::Seen)
                .filter_map(|e| e.planar.map(|p| (p.mm(), p.deg())))
                .min_by(|a, b| {
                    let da = (a.0[0] as f64 - bx).hypot(a.0[1] as f64 - by);
                    let db = (b.0[0] as f64 - bx).hypot(b.0[1] as f64 - by);
                    da.total_cmp(&db)
                });
            let Some(([x, y], th)) = entry else {
                panic!(
                    "frame {}: tag {} at ({bx:.0}, {by:.0}) missing",
                    f.seq, t.id
                );
            };
            let e_mm = (x as f64 - bx).hypot(y as f64 - by);
            let e_deg = angle_diff_deg(th as f64, bt);
            worst_mm = worst_mm.max(e_mm);
            worst_deg = worst_deg.max(e_deg);
            checked += 1;
        }
        // Nothing arrives that is not on the table.
        for e in &f.tags {
            assert!(
                truth.tags.iter().any(|t| t.id == e.id as u16),
                "frame {}: tag id {} is not in the scene",
                f.seq,
                e.id
            );
        }
    }
    println!("checked {checked} tag poses: worst {worst_mm:.2} mm, {worst_deg:.3} deg");
    assert!(checked >= 40 * 15, "only {checked} poses checked");
    assert!(worst_mm <= 1.5, "worst planar error {worst_mm:.2} mm");
    assert!(
        worst_deg <= 0.5,
        "worst planar angle error {worst_deg:.3} deg"
    );
}

/// The box's side of a link that the test can stall: while `open` is false every write
/// waits, as a serial port whose host stopped reading does; everything written is kept.
struct Gate {
    open: Arc<AtomicBool>,
    bytes: Arc<Mutex<Vec<u8>>>,
}

impl Write for Gate {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        while !self.open.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(1));
        }
        self.bytes
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .extend_from_slice(b);
        Ok(b.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// The host's commands to the box: packets from a channel, timing out as a serial port does.
struct Commands {
    rx: Receiver<Vec<u8>>,
    pending: Vec<u8>,
}

impl Read for Commands {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        if self.pending.is_empty() {
            match self.rx.recv_timeout(Duration::from_millis(50)) {
                Ok(p) => self.pending = p,
                Err(_) => return Err(std::io::ErrorKind::TimedOut.into()),
            }
        }
        let n = out.len().min(self.pending.len());
        out[..n].copy_from_slice(&self.pending[..n]);
        self.pending.drain(..n);
        Ok(n)
    }
}

#[test]
fn a_preview_the_box_drops_gets_no_setup_is_counted_in_stats_and_named_by_the_host() {
    let mut profile = board_config::Profile::default();
    let mut src = sim::open(None, 30, 11).expect("simulator");
    sim::calibrate(&src, &mut profile.camera);
    let open = Arc::new(AtomicBool::new(true));
    let bytes = Arc::new(Mutex::new(Vec::new()));
    let (tx, rx) = channel();
    let link = traxbox::sink::Link::from_parts(
        Box::new(Gate {
            open: Arc::clone(&open),
            bytes: Arc::clone(&bytes),
        }),
        Some(Box::new(Commands {
            rx,
            pending: Vec::new(),
        })),
        "a link the test stalls",
    );
    let opts = Options {
        link_baud: Some(115_200),
        ..Options::default()
    };
    let mut daemon = Daemon::new(&profile, src.size(), link, opts).expect("daemon");
    // A preview a minute: after the first, the next one is due only because the first was
    // abandoned.
    let mut request = [0u8; trax_wire::MAX_PACKET];
    let r = Msg::PreviewRequest(PreviewRequest {
        rate: PreviewRate::EveryMs(60_000),
        size: PreviewSize::Quarter,
    });
    tx.send(trax_wire::encode(&r, &mut request).unwrap().to_vec())
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));

    // Stall the link 20 chunks into preview 0, until the writer's queue overflows.
    let (mut stalled, mut dropped_at, mut second_at, mut done_at) = (None, None, None, None);
    for n in 0..1500u64 {
        daemon.step(&mut src).expect("step");
        let c = daemon.preview_counters();
        if stalled.is_none() && c.started == 1 && c.chunks >= 20 {
            open.store(false, Ordering::Relaxed);
            stalled = Some(n);
        }
        if dropped_at.is_none() && c.abandoned_dropped == 1 {
            open.store(true, Ordering::Relaxed);
            dropped_at = Some(n);
        }
        if second_at.is_none() && c.started == 2 {
            second_at = Some(n);
        }
        if done_at.is_none() && c.completed == 1 {
            done_at = Some(n);
        }
        if done_at.is_some_and(|d| n >= d + 10) {
            break;
        }
    }
    open.store(true, Ordering::Relaxed);
    let c = daemon.preview_counters();
    let summary = daemon.finish();
    println!(
        "stalled at frame {stalled:?}, preview 0 abandoned at {dropped_at:?}, preview 1 started \
         at {second_at:?}, complete at {done_at:?}; {c:?}; summary: {summary}"
    );
    let (dropped_at, second_at) = (dropped_at.unwrap(), second_at.unwrap());
    assert!(done_at.is_some(), "preview 1 completed");
    assert_eq!(
        (c.started, c.completed, c.abandoned_dropped, c.abandoned),
        (2, 1, 1, 0)
    );
    assert!(c.packets_dropped >= 1, "{c:?}");
    // The next preview started at once, not a minute later.
    assert!(second_at <= dropped_at + 1, "{dropped_at} -> {second_at}");
    assert_eq!(
        (summary.previews_dropped, summary.previews_abandoned),
        (c.packets_dropped, 1)
    );
    assert!(
        summary.to_string().contains(&format!(
            "previews: {} packets dropped, 1 abandoned",
            c.packets_dropped
        )),
        "{summary}"
    );

    // On the wire: part of preview 0 and no Setup for it; preview 1 whole with its Setup.
    let bytes = bytes.lock().unwrap().clone();
    let mut dec = trax_wire::Decoder::new();
    let msgs: Vec<Msg> = dec
        .feed(&bytes)
        .map(|m| m.expect("every packet decodes"))
        .collect();
    assert_eq!(dec.finish(), None);
    let chunks = |id: u8| {
        msgs.iter()
            .filter_map(|m| match m {
                Msg::PreviewChunk(c) if c.id == id => Some(c.clone()),
                _ => None,
            })
            .collect::<Vec<_>>()
    };
    let (zero, one) = (chunks(0), chunks(1));
    let count = zero[0].count;
    assert!(
        zero.len() >= 10 && zero.len() < usize::from(count),
        "{} of {count}",
        zero.len()
    );
    assert_eq!(one.len(), usize::from(one[0].count));
    let setups: Vec<u32> = msgs
        .iter()
        .filter_map(|m| match m {
            Msg::Setup(s) => Some(s.seq),
            _ => None,
        })
        .collect();
    assert_eq!(setups, vec![one[0].seq], "a Setup for preview 1 only");
    // The last Stats counts what the box did.
    let stats = msgs
        .iter()
        .rev()
        .find_map(|m| match m {
            Msg::Stats(s) => Some(*s),
            _ => None,
        })
        .expect("a Stats packet");
    assert_eq!(
        (stats.previews_abandoned, u64::from(stats.previews_dropped)),
        (1, c.packets_dropped)
    );

    // The host's session names the preview and the cause.
    let mut host =
        host_game::session::Session::new(host_game::game::GameConfig::default()).expect("session");
    let mut notes = Vec::new();
    for m in &msgs {
        host.take(m);
        notes.extend(host.drain_notes());
    }
    let want = format!(
        "preview 0 incomplete: abandoned by the box after {} of {count} chunks (its link was \
         full",
        zero.len()
    );
    assert!(notes.iter().any(|n| n.contains(&want)), "{notes:?}");
    let p = host.previews().counters();
    assert_eq!((p.complete, p.abandoned_by_box, p.lost_on_link), (1, 1, 0));
    assert_eq!(host.previews().latest().map(|l| l.id), Some(1));
    assert_eq!(
        host.previews().last_loss().map(|l| (l.id, l.cause)),
        Some((0, host_game::preview::LossCause::Abandoned))
    );
}
