//! The pipeline on rendered frames: it allocates nothing per frame (a counting global
//! allocator around `Pipeline::process`, with every tag detected, posed and tracked), keeps
//! the table frame while a board tag is covered and reports covered tags as occluded.
//!
//! Frames are rendered here by ray casting each pixel (4x4 supersampled) onto the tag
//! planes, so the test needs nothing but the tracker (accuracy end to end is measured on
//! the simulator's frames in `geometry_sim.rs`).

#[path = "common/setup.rs"]
mod setup;

use setup::{board_camera, pipeline};
use trax_model::tag::Material;
use trax_testkit::alloc::thread_allocations;
use trax_testkit::{CountingAlloc, XorShift32};
use trax_tracker::camera::CameraModel;
use trax_tracker::table::TableError;
use trax_tracker::track::TrackState;
use trax_tracker::view::GrayView;

/// Counts this thread's allocations, so tests running in parallel do not disturb each other.
#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc::new();

const W: usize = 640;
const H: usize = 480;
const TAG_MM: f64 = 50.0;

/// A tag flat on the board at (x, y) mm, rotated by theta degrees.
#[derive(Clone, Copy)]
struct Placed {
    id: u16,
    x: f64,
    y: f64,
    theta: f64,
}

/// Ink (true), paper (false) or outside the tag's quiet zone (None) at tag-frame (x, y) mm.
fn tag_ink(id: u16, x: f64, y: f64) -> Option<bool> {
    let s = TAG_MM / 50.0;
    let code = trax_tracker::code::code_of(id).unwrap_or(0);
    match trax_model::tag::material_at(code, x / s, y / s) {
        Material::Outside => None,
        Material::Paper => Some(false),
        Material::Ink => Some(true),
    }
}

/// Renders the tags onto a grey table, 4x4 samples per pixel, plus a little pixel noise.
fn render(cam: &CameraModel, tilt: f64, tags: &[Placed], seed: u32) -> Vec<u8> {
    let (r, t) = board_camera(tilt);
    let mut img = vec![0u8; W * H];
    let mut noise = XorShift32::new(seed.wrapping_mul(2_654_435_761));
    for py in 0..H {
        for px in 0..W {
            let mut sum = 0.0;
            for sy in 0..4 {
                for sx in 0..4 {
                    let u = px as f32 - 0.375 + 0.25 * sx as f32;
                    let v = py as f32 - 0.375 + 0.25 * sy as f32;
                    let n = cam.undistort([u, v]);
                    let d = [n[0] as f64, n[1] as f64, 1.0];
                    // Board plane: board z = 0, its normal is the third column of r.
                    let nb = [r[0][2], r[1][2], r[2][2]];
                    let s = (nb[0] * t[0] + nb[1] * t[1] + nb[2] * t[2])
                        / (nb[0] * d[0] + nb[1] * d[1] + nb[2] * d[2]);
                    let p = [s * d[0] - t[0], s * d[1] - t[1], s * d[2] - t[2]];
                    let b = [
                        r[0][0] * p[0] + r[1][0] * p[1] + r[2][0] * p[2],
                        r[0][1] * p[0] + r[1][1] * p[1] + r[2][1] * p[2],
                    ];
                    let mut level = 110.0;
                    for tag in tags {
                        let (sn, cs) = tag.theta.to_radians().sin_cos();
                        let (dx, dy) = (b[0] - tag.x, b[1] - tag.y);
                        // Board offset -> tag frame: X along the tag x axis, Y = -(along tag y on board).
                        let tx = cs * dx + sn * dy;
                        let ty = -(-sn * dx + cs * dy);
                        if let Some(ink) = tag_ink(tag.id, tx, ty) {
                            level = if ink { 30.0 } else { 215.0 };
                            break;
                        }
                    }
                    sum += level;
                }
            }
            let jitter = (noise.next_u32() % 7) as f64 - 3.0;
            img[py * W + px] = (sum / 16.0 + jitter).clamp(0.0, 255.0) as u8;
        }
    }
    img
}

fn scene() -> Vec<Placed> {
    vec![
        Placed {
            id: 0,
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        },
        Placed {
            id: 1,
            x: 400.0,
            y: 0.0,
            theta: 10.0,
        },
        Placed {
            id: 2,
            x: 400.0,
            y: 280.0,
            theta: -20.0,
        },
        Placed {
            id: 5,
            x: 120.0,
            y: 100.0,
            theta: 35.0,
        },
        Placed {
            id: 6,
            x: 250.0,
            y: 170.0,
            theta: 170.0,
        },
        Placed {
            id: 7,
            x: 90.0,
            y: 230.0,
            theta: -95.0,
        },
        Placed {
            id: 8,
            x: 310.0,
            y: 80.0,
            theta: 60.0,
        },
    ]
}

#[test]
fn process_allocates_nothing_after_the_first_frame() {
    let cam = CameraModel::pinhole(560.0, 560.0, 319.5, 239.5);
    let frames: Vec<Vec<u8>> = (0..3).map(|k| render(&cam, 25.0, &scene(), k)).collect();
    let mut p = pipeline(W, H, cam, TAG_MM as f32);
    let view = GrayView::grey(&frames[0], W, H).expect("view");
    p.process(&view, 0).expect("frame");
    let before = thread_allocations();
    let mut seen = 0;
    for k in 1..40u64 {
        let f = &frames[(k % 3) as usize];
        let view = GrayView::grey(f, W, H).expect("view");
        let r = p.process(&view, k * 33_333).expect("frame");
        seen = r.detections().len();
    }
    let during = thread_allocations() - before;
    // A wrong-sized frame is an error, not a panic, and allocates nothing either.
    let small = vec![0u8; 320 * 240];
    let view = GrayView::grey(&small, 320, 240).expect("view");
    let before_err = thread_allocations();
    assert!(p.process(&view, 0).is_err());
    let on_error = thread_allocations() - before_err;
    eprintln!("allocations in 39 frames: {during}; detections per frame: {seen}");
    assert_eq!(during, 0, "process() allocated {during} times");
    assert_eq!(on_error, 0, "process() allocated on a wrong-sized frame");
    assert_eq!(
        seen,
        scene().len(),
        "the detector should see every rendered tag"
    );
    // The measured frames ran the whole path: table frame, planar poses and tracks.
    let r = p.report();
    assert!(r.table.is_some(), "no table frame: {:?}", r.table_error);
    assert_eq!(r.tags().len(), scene().len());
    assert!(r
        .tags()
        .iter()
        .all(|t| t.state == TrackState::Seen && t.planar.is_some()));
}

#[test]
fn covered_board_tag_keeps_the_table_and_the_tag_turns_occluded() {
    let cam = CameraModel::pinhole(560.0, 560.0, 319.5, 239.5);
    let full = render(&cam, 25.0, &scene(), 1);
    let covered: Vec<Placed> = scene().into_iter().filter(|t| t.id != 1).collect();
    let partial = render(&cam, 25.0, &covered, 2);
    let mut p = pipeline(W, H, cam, TAG_MM as f32);
    let mut changed = 0;
    for k in 0..5u64 {
        let view = GrayView::grey(&full, W, H).expect("view");
        changed += p.process(&view, k).expect("frame").table_changed as u32;
    }
    assert_eq!(changed, 1, "the table is established once");
    let before = p.report().table.expect("table");
    let track_of_1 = p
        .report()
        .tags()
        .iter()
        .find(|t| t.id == 1)
        .expect("tag 1")
        .track;
    for k in 5..8u64 {
        let view = GrayView::grey(&partial, W, H).expect("view");
        let r = p.process(&view, k).expect("frame");
        assert!(!r.table_changed);
        assert_eq!(r.table_error, Some(TableError::MissingBoardTag(1)));
        assert_eq!(r.table, Some(before), "the kept table must not move");
        let t1 = r
            .tags()
            .iter()
            .find(|t| t.id == 1)
            .expect("tag 1 still reported");
        assert_eq!(
            (t1.track, t1.state, t1.corners),
            (track_of_1, TrackState::Occluded, None)
        );
        assert!(t1.planar.is_some());
        assert_eq!(r.tags().len(), scene().len());
    }
}
