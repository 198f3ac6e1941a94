//! End to end: simulator -> tracker -> wire -> pty -> host link, checked against ground truth.
//!
//! The daemon runs the default board scene (3 board tags, the start tag and 12 track tags)
//! and streams through a real pseudo-terminal; the host's link reads it as it would a cable.
//! Every resting tag must arrive with its ID and a planar pose within 1.5 mm and 0.5 degrees
//! of the simulator's truth (converted to board coordinates), and no tag may arrive that is
//! not on the table.

use host_game::link::{Endpoint, Link, LinkConfig};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};
use trax_model::BoardOnTable;
use trax_sim::scene::BOARD_AREA_MM;
use trax_tests::e2e::{angle_diff, board_error_mm};
use trax_tracker::source::FrameSource;
use trax_wire::{Msg, TagState};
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
            let e_deg = angle_diff(th as f64, bt);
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
