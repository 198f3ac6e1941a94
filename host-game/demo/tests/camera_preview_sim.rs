//! The AR camera view and the set-up view on the simulator's real frame: trax-sim renders
//! the demo's scene with its ground truth (FrameTruth), the host gets that frame as a real
//! preview (downscale + PreviewEncoder chunks) with a Hello for the simulator's lens and a
//! Board and Frame made from the truth's poses, and the overlay's tag corners must lie on
//! the simulator's true corners.
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use host_game::game::GameConfig;
use host_game::link::LinkState;
use host_game::render::{setup_lines, CameraProjection, Renderer, Scene, BACKGROUND};
use host_game::session::Session;
use trax_demo::vbox::hello_for;
use trax_model::board::{camera_to_board, planar_from_camera, to_tenth_mm};
use trax_model::rotation::{matrix_from_rotvec, rotvec_from_matrix};
use trax_sim::{FrameTruth, Scenario, Scene as SimScene};
use trax_testkit::num::worst_nearest;
use trax_wire::heapless;
use trax_wire::{
    Board, BoardCorner, CameraPose, Frame, Msg, PlanarPose, PreviewEncoder, PreviewSize, Setup,
    SetupProblem, TagEntry, TagState,
};

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    a.map(|v| v / n)
}

/// The Board and Frame messages the box would send for `truth` (board tags 0, 1, 2 at the
/// upper-left, upper-right and lower-right corners), from the truth's camera-frame poses.
fn messages(truth: &FrameTruth) -> (Board, Msg) {
    let pos = |id: u16| truth.tags.iter().find(|t| t.id == id).expect("board tag").t;
    let (ul, ur, lr) = (pos(0), pos(1), pos(2));
    // Board frame: origin at UL, x toward UR, y toward LR, z into the table.
    let x = unit(sub(ur, ul));
    let z = unit(cross(x, sub(lr, ul)));
    assert!(
        z[2] > 0.5,
        "the board's z points away from the camera: {z:?}"
    );
    let y = cross(z, x);
    let r = [0, 1, 2].map(|i| [x[i] as f32, y[i] as f32, z[i] as f32]);
    let camera_from_board =
        CameraPose::from_rotvec_mm(rotvec_from_matrix(&r), ul.map(|v| v as f32)).expect("in range");
    // The pose as the wire carries it.
    let rq = matrix_from_rotvec(camera_from_board.rotvec_rad());
    let tq = camera_from_board.t_mm();
    let on_board = |p: [f64; 3]| camera_to_board(&rq, tq, p.map(|v| v as f32));
    let (b_ur, b_lr) = (on_board(ur), on_board(lr));
    let corners = [
        [0, 0],
        to_tenth_mm([b_ur[0], b_ur[1]]),
        to_tenth_mm([b_lr[0], b_lr[1]]),
        to_tenth_mm([b_lr[0] - b_ur[0], b_lr[1] - b_ur[1]]),
    ];
    let mut tags = heapless::Vec::new();
    for (k, t) in truth.tags.iter().enumerate() {
        let tag_r = t.r.map(|row| row.map(|v| v as f32));
        let [px, py, th] =
            planar_from_camera(&rq, tq, &tag_r, t.t.map(|v| v as f32)).expect("a planar pose");
        let _ = tags.push(TagEntry {
            id: t.id as u8,
            track: k as u8,
            state: if t.id == 7 {
                TagState::Occluded
            } else {
                TagState::Seen
            },
            planar: PlanarPose::from_mm_deg(px, py, th),
            camera: None,
            quality: 200,
            cover: None,
        });
    }
    let frame = Msg::Frame(Frame {
        seq: 5,
        capture_us: 166_665,
        processing_us: 8000,
        tags,
    });
    (
        Board {
            camera_from_board,
            corners,
        },
        frame,
    )
}

/// The demo scene rendered by the simulator, and a session that took the box's messages
/// for it and a `size` preview of that frame.
fn setup(size: PreviewSize) -> (Session, FrameTruth, Vec<u8>) {
    let scene = SimScene::board_default(Scenario::Indirect);
    let mut sim = trax_sim::Renderer::new(640, 480).unwrap();
    let truth = sim.render(&scene, 11).unwrap();
    let side = truth.tags[0].size_mm as f32;
    let mut s = Session::new(GameConfig::default()).unwrap();
    s.take(&Msg::Hello(hello_for(&scene.camera, side)));
    let (board, frame) = messages(&truth);
    s.take(&Msg::Board(board));
    s.take(&frame);
    let (pw, ph) = size.dims(640, 480);
    let mut small = vec![0u8; pw * ph];
    trax_wire::downscale(sim.pixels(), 640, 480, 640, 1, size, &mut small).unwrap();
    let mut enc = PreviewEncoder::new(small.clone(), pw as u16, ph as u16, 1, 5).unwrap();
    eprintln!(
        "preview {pw} x {ph}: {} chunks, {:.2} bits per pixel",
        enc.count(),
        enc.bits_per_pixel()
    );
    while let Some(c) = enc.next_chunk() {
        s.take(&Msg::PreviewChunk(c));
    }
    assert_eq!(s.previews().counters().complete, 1);
    (s, truth, small)
}

fn scene(s: &Session) -> Scene<'_> {
    Scene {
        game: s.game().state(),
        table: s.table(),
        link: LinkState::Connected,
        debug: false,
        source: "sim",
        host: None,
        preview: s.previews().latest(),
        setup: s.previews().setup(),
        preview_loss: s.previews().last_loss(),
    }
}

/// Largest distance (full-frame px) from an overlay corner to the nearest true corner of
/// the same scene tag (the truth's order: the Frame's track number is the scene index).
fn worst_error(outlines: &[host_game::render::TagOutline], truth: &FrameTruth) -> f64 {
    assert_eq!(outlines.len(), truth.tags.len());
    let mut worst = 0.0f64;
    for o in outlines {
        let t = &truth.tags[usize::from(o.track)];
        assert_eq!(t.id, o.id);
        let drawn = o.frame_px.map(|c| [f64::from(c.0), f64::from(c.1)]);
        worst = worst.max(worst_nearest(drawn, &t.corners));
    }
    worst
}

#[test]
fn ar_overlay_lies_on_the_simulators_true_corners() {
    let (s, truth, _) = setup(PreviewSize::Quarter);
    let mut r = Renderer::new(1024, 640).unwrap();
    let sc = scene(&s);
    r.render(&sc);
    if let Some(keep) = std::env::var_os("TRAX_KEEP_GAME_PNG") {
        r.save_png(std::path::Path::new(&keep)).unwrap();
    }
    let err = worst_error(&r.tag_outlines(&sc, false), &truth);
    eprintln!(
        "camera view over the sim frame: {} tags, worst corner error {err:.3} px (full frame)",
        truth.tags.len()
    );
    assert!(err < 2.0, "{err} px");
    // The camera view shows the frame, not the schematic.
    let cam = r.camera_area();
    let bg = (cam.x as u32..(cam.x + cam.w) as u32)
        .flat_map(|x| (cam.y as u32..(cam.y + cam.h) as u32).map(move |y| (x, y)))
        .filter(|&(x, y)| r.pixel(x, y) == Some(BACKGROUND))
        .count();
    assert_eq!(bg, 0, "schematic pixels in the camera view");
}

#[test]
fn setup_view_shows_the_sim_frame_and_a_missing_board_tag_sentence() {
    let (mut s, truth, small) = setup(PreviewSize::Half);
    let mut problems = heapless::Vec::new();
    let _ = problems.push(SetupProblem::BoardTagMissing {
        corner: BoardCorner::UpperRight,
        id: 1,
    });
    s.take(&Msg::Setup(Setup {
        seq: 5,
        blur_centi_px: Some(95),
        clipped_white_permille: 3,
        clipped_black_permille: 0,
        p99: 231,
        paper: Some(225),
        histogram_permille: [
            0, 0, 10, 30, 40, 60, 120, 200, 250, 150, 60, 30, 20, 15, 12, 3,
        ],
        board_seen: [true, false, true],
        tags_seen: 15,
        problems,
    }));
    let mut r = Renderer::new(1024, 640).unwrap();
    let sc = scene(&s);
    r.render_setup(&sc);
    let dir = std::env::temp_dir().join(format!("trax-demo-setup-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("setup.png");
    r.save_png(&png).unwrap();
    if let Some(keep) = std::env::var_os("TRAX_KEEP_PNG") {
        // To look at it: TRAX_KEEP_PNG=/tmp/setup.png cargo test -p trax-demo --test ...
        std::fs::copy(&png, keep).unwrap();
    }
    // The PNG's preview region has the sim frame's statistics.
    let img = image::open(&png).unwrap().to_rgb8();
    let _ = std::fs::remove_dir_all(&dir);
    let area = r.setup_area();
    let rect = CameraProjection::from_table(s.table(), area)
        .unwrap()
        .image_rect();
    let (mut same, mut sum_png, mut sum_sim, mut n) = (0u32, 0f64, 0f64, 0u32);
    for j in 0..240u32 {
        for i in 0..320u32 {
            let x = rect.x + (i as f32 + 0.5) * rect.w / 320.0;
            let y = rect.y + (j as f32 + 0.5) * rect.h / 240.0;
            let p = img.get_pixel(x as u32, y as u32).0;
            let want = small[(j * 320 + i) as usize];
            same += u32::from(p == [want; 3]);
            sum_png += f64::from(p[0]);
            sum_sim += f64::from(want);
            n += 1;
        }
    }
    let share = f64::from(same) / f64::from(n);
    let (mean_png, mean_sim) = (sum_png / f64::from(n), sum_sim / f64::from(n));
    eprintln!(
        "setup PNG: {:.1} % of the sim preview's pixels unchanged, mean grey {mean_png:.1} \
         vs {mean_sim:.1}",
        share * 100.0
    );
    assert!(share > 0.85, "{share}");
    assert!((mean_png - mean_sim).abs() < 4.0);
    // The big view's overlay is on the truth too.
    let err = worst_error(&r.tag_outlines(&sc, true), &truth);
    assert!(err < 2.0, "{err} px");
    // The sentence for the missing board tag, and the figures.
    let lines = setup_lines(s.previews().setup(), true);
    let text: Vec<&str> = lines.iter().map(|(_, l)| l.as_str()).collect();
    assert!(
        text.iter().any(|l| l.starts_with(
            "- the upper-right board tag (ID 1) is not in view: move the camera back"
        )),
        "{text:?}"
    );
    assert!(text.contains(&"board tag upper-right: MISSING"), "{text:?}");
    assert!(
        text.contains(&"focus: edge blur 0.95 px (sharp under 1.80)"),
        "{text:?}"
    );
}
