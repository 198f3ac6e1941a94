//! The AR camera view and the set-up view from hand-built messages: a test image drawn from
//! known tag corners, sent as real PreviewChunks (PreviewEncoder) with a Hello, Board, Frame
//! and Setup into a Session, rendered headless; the overlay must land on the image's tags,
//! the tags of the preview's own Frame even after they moved (today's are drawn apart).
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use host_game::game::{GameConfig, TagState};
use host_game::link::LinkState;
use host_game::render::{setup_lines, LineKind, Renderer, Scene, TagOutline};
use host_game::render::{BACKGROUND, TAG_IN_HAND, TAG_LIFTED, TAG_NOW, TAG_OCCLUDED, TAG_SEEN};
use host_game::session::Session;
use trax_testkit::num::worst_nearest;
use trax_wire::heapless;
use trax_wire::{
    Board, BoardCorner, CameraPose, Frame, Hello, Msg, PlanarPose, PreviewEncoder, PreviewSize,
    Setup, SetupProblem, TagEntry,
};

const W: usize = 640;
const H: usize = 480;
const TAG_MM: f32 = 50.0;
const TABLE: u8 = 170;
const INK: u8 = 20;
/// All five coefficients (k1, k2, p1, p2, k3) non-zero.
const DIST: [f32; 5] = [-0.12, 0.05, 0.002, -0.0015, -0.01];
const ROTVEC: [f32; 3] = [0.30, -0.12, 0.06];
const T_MM: [f32; 3] = [-200.0, -140.0, 720.0];

/// (id, state, x mm, y mm, theta deg) on the board.
const TAGS: [(u8, trax_wire::TagState, f32, f32, f32); 6] = [
    (0, trax_wire::TagState::Seen, 0.0, 0.0, 0.0),
    (1, trax_wire::TagState::Seen, 420.0, 0.0, 0.0),
    (2, trax_wire::TagState::Seen, 420.0, 300.0, 0.0),
    (4, trax_wire::TagState::Seen, 150.0, 120.0, 30.0),
    (5, trax_wire::TagState::Occluded, 300.0, 200.0, -20.0),
    (6, trax_wire::TagState::Lifted, 80.0, 250.0, 10.0),
];

fn hello() -> Msg {
    let mut codes = heapless::Vec::new();
    for i in 0..13u16 {
        let _ = codes.push(i);
    }
    let mut family = heapless::String::new();
    let _ = family.push_str("trax9");
    Msg::Hello(Hello {
        protocol: trax_wire::PROTOCOL_VERSION,
        firmware: heapless::String::new(),
        width: W as u16,
        height: H as u16,
        fx: 610.0,
        fy: 605.0,
        cx: 322.0,
        cy: 236.0,
        dist: DIST,
        tag_size_mm: TAG_MM,
        family,
        codes,
    })
}

fn board() -> Board {
    Board {
        camera_from_board: CameraPose::from_rotvec_mm(ROTVEC, T_MM).unwrap(),
        corners: [[0, 0], [4200, 0], [4200, 3000], [0, 3000]],
    }
}

fn frame() -> Msg {
    frame_at(77, 2_566_641, &TAGS)
}

/// A Frame `seq` captured at `capture_us` with `tags` (track numbers by index).
fn frame_at(
    seq: u32,
    capture_us: u64,
    tags_of: &[(u8, trax_wire::TagState, f32, f32, f32)],
) -> Msg {
    let mut tags = heapless::Vec::new();
    for (i, &(id, state, x, y, th)) in tags_of.iter().enumerate() {
        let _ = tags.push(TagEntry {
            id,
            track: i as u8,
            state,
            planar: PlanarPose::from_mm_deg(x, y, th),
            camera: None,
            quality: 220,
            cover: None,
        });
    }
    Msg::Frame(Frame {
        seq,
        capture_us,
        processing_us: 9000,
        tags,
    })
}

/// The test's own projection, in f64 and written out (Rodrigues, Brown-Conrady), from the
/// pose as the Board message carries it (quantised).
fn project(p: [f64; 3]) -> [f64; 2] {
    let b = board();
    let r = b.camera_from_board.rotvec_rad().map(f64::from);
    let t = b.camera_from_board.t_mm().map(f64::from);
    let th = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    let k = r.map(|v| v / th);
    let (s, c) = th.sin_cos();
    let kxp = [
        k[1] * p[2] - k[2] * p[1],
        k[2] * p[0] - k[0] * p[2],
        k[0] * p[1] - k[1] * p[0],
    ];
    let kdp = k[0] * p[0] + k[1] * p[1] + k[2] * p[2];
    let q: Vec<f64> = (0..3)
        .map(|i| p[i] * c + kxp[i] * s + k[i] * kdp * (1.0 - c) + t[i])
        .collect();
    let (x, y) = (q[0] / q[2], q[1] / q[2]);
    let d = DIST.map(f64::from);
    let r2 = x * x + y * y;
    let radial = 1.0 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
    let xd = x * radial + 2.0 * d[2] * x * y + d[3] * (r2 + 2.0 * x * x);
    let yd = y * radial + d[2] * (r2 + 2.0 * y * y) + 2.0 * d[3] * x * y;
    [610.0 * xd + 322.0, 605.0 * yd + 236.0]
}

/// The true corners of each tag in camera pixels.
fn true_corners() -> Vec<(u16, [[f64; 2]; 4])> {
    let h = f64::from(TAG_MM) / 2.0;
    TAGS.iter()
        .map(|&(id, _, x, y, th)| {
            let (s, c) = f64::from(th).to_radians().sin_cos();
            let corners = [(-h, h), (h, h), (h, -h), (-h, -h)].map(|(u, v)| {
                project([
                    f64::from(x) + u * c - v * s,
                    f64::from(y) + u * s + v * c,
                    0.0,
                ])
            });
            (u16::from(id), corners)
        })
        .collect()
}

/// The test image: table grey with each tag's quad in ink.
fn image() -> Vec<u8> {
    let quads = true_corners();
    let inside = |q: &[[f64; 2]; 4], x: f64, y: f64| {
        let mut sign = 0.0f64;
        for i in 0..4 {
            let (a, b) = (q[i], q[(i + 1) % 4]);
            let cr = (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]);
            if sign == 0.0 {
                sign = cr.signum();
            } else if cr.signum() != sign {
                return false;
            }
        }
        true
    };
    let mut img = vec![TABLE; W * H];
    for y in 0..H {
        for x in 0..W {
            let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
            if quads.iter().any(|(_, q)| inside(q, fx, fy)) {
                img[y * W + x] = INK;
            }
        }
    }
    img
}

/// A session that took Hello, Board, Frame and a preview of the test image at `size`.
fn session(size: PreviewSize) -> (Session, Vec<u8>) {
    let mut s = Session::new(GameConfig::default()).unwrap();
    s.take(&hello());
    s.take(&Msg::Board(board()));
    s.take(&frame());
    let full = image();
    let (pw, ph) = size.dims(W, H);
    let mut small = vec![0u8; pw * ph];
    trax_wire::downscale(&full, W, H, W, 1, size, &mut small).unwrap();
    let mut enc = PreviewEncoder::new(small.clone(), pw as u16, ph as u16, 9, 77).unwrap();
    let mut chunks = 0;
    while let Some(c) = enc.next_chunk() {
        s.take(&Msg::PreviewChunk(c));
        chunks += 1;
    }
    assert!(chunks > 20, "{chunks} chunks");
    let notes = s.drain_notes();
    assert!(notes.iter().all(|n| !n.contains("preview")), "{notes:?}");
    (s, small)
}

fn scene<'a>(s: &'a Session, with_preview: bool) -> Scene<'a> {
    Scene {
        game: s.game().state(),
        table: s.table(),
        link: LinkState::Connected,
        debug: false,
        source: "test",
        host: None,
        preview: if with_preview {
            s.previews().latest()
        } else {
            None
        },
        setup: s.previews().setup(),
        preview_loss: s.previews().last_loss(),
    }
}

/// Largest distance (camera px) from an overlay corner to the true corner nearest to it.
fn worst_corner_error(outlines: &[TagOutline]) -> f64 {
    let truth = true_corners();
    assert_eq!(outlines.len(), truth.len());
    let mut worst = 0.0f64;
    for o in outlines {
        let (_, q) = truth.iter().find(|(id, _)| *id == o.id).expect("tag id");
        let drawn = o.frame_px.map(|c| [f64::from(c.0), f64::from(c.1)]);
        worst = worst.max(worst_nearest(drawn, q));
    }
    worst
}

fn near(r: &Renderer, (x, y): (f32, f32), rgb: [u8; 3], radius: i32) -> bool {
    (-radius..=radius).any(|dy| {
        (-radius..=radius).any(|dx| {
            let (px, py) = (x as i32 + dx, y as i32 + dy);
            px >= 0
                && py >= 0
                && r.pixel(px as u32, py as u32).is_some_and(|p| {
                    (0..3)
                        .map(|i| (i32::from(p[i]) - i32::from(rgb[i])).abs())
                        .sum::<i32>()
                        < 40
                })
        })
    })
}

#[test]
fn ar_view_outlines_every_tag_within_2_px_of_its_corners_over_the_preview() {
    let (s, small) = session(PreviewSize::Half);
    let pre = s.previews().latest().expect("a complete preview");
    assert_eq!((pre.width, pre.height, pre.seq), (320, 240, 77));
    assert_eq!(pre.pixels, small, "the preview decodes losslessly");
    let mut r = Renderer::new(1024, 640).unwrap();
    let sc = scene(&s, true);
    r.render(&sc);
    let outlines = r.tag_outlines(&sc, false);
    let err = worst_corner_error(&outlines);
    eprintln!("AR overlay: worst corner error {err:.3} px at full-frame scale");
    assert!(err < 2.0, "{err} px");
    // Quantisation of the wire poses (0.1 mm, 0.01 deg) is all that separates them.
    assert!(err < 0.5, "{err} px");
    // States have their colours, and each outline is drawn where it was projected.
    for o in &outlines {
        let want = match o.state {
            TagState::Seen => TAG_SEEN,
            TagState::Occluded => TAG_OCCLUDED,
            TagState::Lifted => TAG_LIFTED,
            TagState::InHand => TAG_IN_HAND,
        };
        for c in o.view_px {
            assert!(near(&r, c, want, 2), "tag {} corner {c:?}", o.id);
        }
    }
    assert_eq!(
        outlines.iter().map(|o| o.state).collect::<Vec<_>>(),
        [
            TagState::Seen,
            TagState::Seen,
            TagState::Seen,
            TagState::Seen,
            TagState::Occluded,
            TagState::Lifted
        ]
    );
    // The camera view shows the preview: ink at tag 4's centre, table grey away from tags.
    let cam = r.camera_area();
    let proj = host_game::render::CameraProjection::from_table(s.table(), cam).unwrap();
    let centre = proj.project([150.0, 120.0, 0.0]).unwrap();
    let ink = r.pixel(centre.0 as u32, centre.1 as u32).unwrap();
    assert!(ink[0] < 60 && ink[0] == ink[1], "{ink:?}");
    let table = proj.project([210.0, 40.0, 0.0]).unwrap();
    let t = r.pixel(table.0 as u32, table.1 as u32).unwrap();
    assert!((i32::from(t[0]) - i32::from(TABLE)).abs() <= 2, "{t:?}");
    // No schematic fill anywhere in the camera view.
    let bg = (cam.x as u32..(cam.x + cam.w) as u32)
        .flat_map(|x| (cam.y as u32..(cam.y + cam.h) as u32).map(move |y| (x, y)))
        .filter(|&(x, y)| r.pixel(x, y) == Some(BACKGROUND))
        .count();
    assert_eq!(bg, 0);
}

#[test]
fn without_a_preview_the_camera_view_is_the_schematic() {
    let (s, _) = session(PreviewSize::Quarter);
    let mut r = Renderer::new(1024, 640).unwrap();
    r.render(&scene(&s, false));
    let cam = r.camera_area();
    let bg = (cam.x as u32..(cam.x + cam.w) as u32)
        .flat_map(|x| (cam.y as u32..(cam.y + cam.h) as u32).map(move |y| (x, y)))
        .filter(|&(x, y)| r.pixel(x, y) == Some(BACKGROUND))
        .count();
    assert!(bg > 10_000, "{bg} background pixels");
}

#[test]
fn setup_view_shows_the_preview_large_and_names_a_missing_board_tag() {
    let (mut s, small) = session(PreviewSize::Half);
    let mut problems = heapless::Vec::new();
    let missing = SetupProblem::BoardTagMissing {
        corner: BoardCorner::LowerRight,
        id: 2,
    };
    let _ = problems.push(missing);
    let _ = problems.push(SetupProblem::OutOfFocus { blur_centi_px: 310 });
    let mut hist = [0u16; 16];
    hist[1] = 80;
    hist[10] = 920;
    s.take(&Msg::Setup(Setup {
        seq: 77,
        blur_centi_px: Some(310),
        clipped_white_permille: 0,
        clipped_black_permille: 12,
        p99: 171,
        paper: Some(170),
        histogram_permille: hist,
        board_seen: [true, true, false],
        tags_seen: 5,
        problems,
    }));
    assert_eq!(s.summary().previews.setups, 1);
    assert_eq!(s.summary().previews.complete, 1);
    let lines = setup_lines(s.previews().setup(), true);
    let text: Vec<&str> = lines.iter().map(|(_, l)| l.as_str()).collect();
    let sentence = missing.to_string();
    assert!(sentence.contains("lower-right board tag (ID 2) is not in view"));
    assert!(text.contains(&format!("- {sentence}").as_str()), "{text:?}");
    assert!(text.contains(&"board tag lower-right: MISSING"), "{text:?}");
    assert!(text.contains(&"board tag upper-left: visible"), "{text:?}");
    assert!(
        text.contains(&"focus: edge blur 3.10 px (sharp under 1.80)"),
        "{text:?}"
    );
    assert!(text
        .iter()
        .any(|l| l.contains("the camera is out of focus")));
    assert!(text.contains(&"tags seen: 5"), "{text:?}");
    assert!(lines
        .iter()
        .any(|(k, l)| *k == LineKind::Bad && l.contains("MISSING")));

    let mut r = Renderer::new(1024, 640).unwrap();
    let sc = scene(&s, true);
    r.render_setup(&sc);
    let dir = std::env::temp_dir().join(format!("trax-setup-view-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("setup.png");
    r.save_png(&png).unwrap();
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
    let _ = std::fs::remove_dir_all(&dir);
    // The large preview: its image rectangle's grey levels match the preview's (the
    // overlay covers a few per cent of it).
    let area = r.setup_area();
    let proj = host_game::render::CameraProjection::from_table(s.table(), area).unwrap();
    let rect = proj.image_rect();
    assert!(rect.w > 600.0, "{rect:?}");
    let (mut same, mut n) = (0u32, 0u32);
    for j in 0..240u32 {
        for i in 0..320u32 {
            let x = rect.x + (i as f32 + 0.5) * rect.w / 320.0;
            let y = rect.y + (j as f32 + 0.5) * rect.h / 240.0;
            let p = r.pixel(x as u32, y as u32).unwrap();
            n += 1;
            same += u32::from(p == [small[(j * 320 + i) as usize]; 3]);
        }
    }
    let share = f64::from(same) / f64::from(n);
    eprintln!(
        "setup view: {:.1} % of the preview's pixels shown unchanged",
        share * 100.0
    );
    assert!(share > 0.9, "{share}");
    // The overlay in the big view is within 2 px too.
    assert!(worst_corner_error(&r.tag_outlines(&sc, true)) < 2.0);
}

#[test]
fn over_an_old_preview_the_overlay_is_its_own_frames_and_todays_moved_tags_are_apart() {
    let (mut s, _) = session(PreviewSize::Half);
    // 2.1 s later tag 4 has slid 60 mm along x; the others lie where they were.
    let mut now = TAGS;
    now[3].2 += 60.0;
    s.take(&frame_at(140, 2_566_641 + 2_100_000, &now));
    assert_eq!(
        s.table().tags()[3].planar.map(|p| p[0].round()),
        Some(210.0)
    );
    let pre = s.previews().latest().unwrap();
    assert_eq!(
        pre.frame.as_ref().map(|f| (f.capture_us, f.tags.len())),
        Some((2_566_641, TAGS.len()))
    );
    assert_eq!(
        host_game::render::preview_label(pre, s.table()),
        "preview of frame 77, 2.1 s old"
    );
    let mut r = Renderer::new(1024, 640).unwrap();
    let sc = scene(&s, true);
    r.render(&sc);
    if let Some(keep) = std::env::var_os("TRAX_KEEP_CAMERA_PNG") {
        r.save_png(std::path::Path::new(&keep)).unwrap();
    }
    // The outlines in state colours are frame 77's: on the picture's tags, tag 4 included.
    let shown = r.tag_outlines(&sc, false);
    let err = worst_corner_error(&shown);
    assert!(err < 0.5, "{err} px");
    // Today's tag 4 alone is drawn apart, where it is now, in TAG_NOW.
    let moved = r.moved_tag_outlines(&sc, false);
    assert_eq!(moved.iter().map(|o| o.id).collect::<Vec<_>>(), vec![4]);
    let then = shown.iter().find(|o| o.id == 4).unwrap();
    let shift = moved[0].frame_px[0].0 - then.frame_px[0].0;
    assert!(shift > 30.0, "moved {shift} px in the camera image");
    for c in moved[0].view_px {
        assert!(near(&r, c, TAG_NOW, 2), "tag 4 now, corner {c:?}");
    }
    for c in then.view_px {
        assert!(near(&r, c, TAG_SEEN, 2), "tag 4 then, corner {c:?}");
    }
    // Without the preview the camera view is today's schematic: today's tag 4 in its
    // state colour (none drawn apart).
    let sc = scene(&s, false);
    assert!(r.moved_tag_outlines(&sc, false).is_empty());
    let today = r.tag_outlines(&sc, false);
    assert!(
        (today[3].frame_px[0].0 - moved[0].frame_px[0].0).abs() < 1e-3,
        "{today:?}"
    );
}

#[test]
fn a_preview_whose_frame_did_not_arrive_has_no_age_and_shows_todays_tags() {
    let mut s = Session::new(GameConfig::default()).unwrap();
    s.take(&hello());
    s.take(&Msg::Board(board()));
    // Frame 77 was dropped by the box: only frame 78 arrives, then the preview of 77.
    s.take(&frame_at(78, 2_600_000, &TAGS));
    let mut enc = PreviewEncoder::new(vec![TABLE; 160 * 120], 160, 120, 3, 77).unwrap();
    while let Some(c) = enc.next_chunk() {
        s.take(&Msg::PreviewChunk(c));
    }
    let pre = s.previews().latest().unwrap();
    assert_eq!(pre.frame, None);
    assert_eq!(
        host_game::render::preview_label(pre, s.table()),
        "preview of frame 77, age unknown"
    );
    let r = Renderer::new(1024, 640).unwrap();
    let sc = scene(&s, true);
    assert_eq!(r.tag_outlines(&sc, false).len(), TAGS.len());
    assert!(r.moved_tag_outlines(&sc, false).is_empty());
}
