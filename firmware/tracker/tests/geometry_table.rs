//! The table frame and planar poses against known truth: board tags and game tags on a
//! table seen by a 640x480 camera, corners projected from the truth with Gaussian noise.
//!
//! Figures are printed with `--nocapture`.

mod common;

use common::setup::axis_angle;
use trax_testkit::num::{mat3_mul, median, Mat3};
use trax_testkit::XorShift64Star;
use trax_tracker::camera::CameraModel;
use trax_tracker::pose::{estimate_pose, object_points};
use trax_tracker::table::{wrap_deg, Roles, TableError, TableFrame, TableParams, TagGeometry};

fn mv(a: &Mat3, v: [f64; 3]) -> [f64; 3] {
    core::array::from_fn(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

const TAG_MM: f64 = 50.0;
const W: f64 = 400.0;
const H: f64 = 280.0;

/// A camera looking at the board centre from `dist` mm, tilted by `tilt_deg` about the
/// board x axis: (board -> camera rotation, board origin in the camera).
fn camera_pose(tilt_deg: f64, dist: f64) -> (Mat3, [f64; 3]) {
    let r = axis_angle([1.0, 0.0, 0.0], tilt_deg.to_radians());
    let c = mv(&r, [W / 2.0, H / 2.0, 0.0]);
    (r, [-c[0], -c[1], dist - c[2]])
}

/// One tag on (or `lift` mm above, tilted by `tilt` deg) the board at (x, y, theta).
struct TruthTag {
    id: u16,
    x: f64,
    y: f64,
    theta: f64,
    lift: f64,
    tilt: f64,
}

/// Noisy pixel corners of a truth tag, or None when a corner leaves the frame.
fn corners(
    cam: &CameraModel,
    rcb: &Mat3,
    tcb: [f64; 3],
    tag: &TruthTag,
    rng: &mut XorShift64Star,
    sigma: f64,
) -> Option<[[f32; 2]; 4]> {
    let (s, c) = tag.theta.to_radians().sin_cos();
    // Tag axes on the board: x = (c, s, 0), y = (s, -c, 0), z = (0, 0, -1); then a tilt
    // about the tag's x axis for lifted, tilted tags.
    let rtb: Mat3 = [[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]];
    let rtb = mat3_mul(&rtb, &axis_angle([1.0, 0.0, 0.0], tag.tilt.to_radians()));
    let mut out = [[0.0f32; 2]; 4];
    for (i, o) in object_points(TAG_MM as f32).iter().enumerate() {
        let pb = mv(&rtb, o.map(|v| v as f64));
        let pb = [pb[0] + tag.x, pb[1] + tag.y, pb[2] - tag.lift];
        let pc = mv(rcb, pb);
        let pc = [pc[0] + tcb[0], pc[1] + tcb[1], pc[2] + tcb[2]];
        // The truth goes through the same lens model, in f64.
        let [u, v] = cam.cast::<f64>().project(pc);
        let u = u + sigma * rng.gauss();
        let v = v + sigma * rng.gauss();
        if !(0.0..=639.0).contains(&u) || !(0.0..=479.0).contains(&v) {
            return None;
        }
        out[i] = [u as f32, v as f32];
    }
    Some(out)
}

fn scene(rng: &mut XorShift64Star, extra: usize) -> Vec<TruthTag> {
    let mut tags = vec![
        TruthTag {
            id: 0,
            x: 0.0,
            y: 0.0,
            theta: rng.range(-180.0, 180.0),
            lift: 0.0,
            tilt: 0.0,
        },
        TruthTag {
            id: 1,
            x: W,
            y: 0.0,
            theta: rng.range(-180.0, 180.0),
            lift: 0.0,
            tilt: 0.0,
        },
        TruthTag {
            id: 2,
            x: W,
            y: H,
            theta: rng.range(-180.0, 180.0),
            lift: 0.0,
            tilt: 0.0,
        },
    ];
    while tags.len() < 3 + extra {
        let (x, y) = (rng.range(20.0, W - 20.0), rng.range(20.0, H - 20.0));
        if tags.iter().any(|t| (t.x - x).hypot(t.y - y) < 80.0) {
            continue;
        }
        let id = 3 + (tags.len() % 10) as u16;
        tags.push(TruthTag {
            id,
            x,
            y,
            theta: rng.range(-180.0, 180.0),
            lift: 0.0,
            tilt: 0.0,
        });
    }
    tags
}

fn geometry(cam: &CameraModel, px: &[[f32; 2]; 4], id: u16) -> Option<TagGeometry> {
    let pose = estimate_pose(cam, px, TAG_MM as f32)?;
    Some(TagGeometry {
        id,
        pose,
        norm: px.map(|p| cam.undistort(p)),
        depth_slack_mm: TableParams::default().depth_slack_mm(&pose, cam.fx, TAG_MM as f32),
        side_mm: TAG_MM as f32,
    })
}

fn cameras() -> [(&'static str, CameraModel); 2] {
    let pin = CameraModel::pinhole(560.0, 560.0, 319.5, 239.5);
    [
        ("pinhole", pin),
        (
            "distorted",
            CameraModel {
                dist: [-0.25, 0.08, 0.001, -0.001, -0.01],
                ..pin
            },
        ),
    ]
}

/// (median position error mm, median theta error deg, worst theta error deg, lifted flags)
fn planar_errors(
    cam: &CameraModel,
    cam_tilt: f64,
    sigma: f64,
    scenes: usize,
    seed: u64,
) -> (f64, f64, f64, usize) {
    let mut rng = XorShift64Star::new(seed);
    let (rcb, tcb) = camera_pose(cam_tilt, 620.0);
    let (mut pos, mut ang, mut false_lift) = (Vec::new(), Vec::new(), 0);
    let params = TableParams::default();
    for _ in 0..scenes {
        let truth = scene(&mut rng, 10);
        let mut geo = Vec::new();
        let mut seen = Vec::new();
        for t in &truth {
            if let Some(px) = corners(cam, &rcb, tcb, t, &mut rng, sigma) {
                geo.push(geometry(cam, &px, t.id).expect("pose"));
                seen.push(t);
            }
        }
        let table = TableFrame::from_tags(&geo, &Roles::default(), &params, None).expect("table");
        for (g, t) in geo.iter().zip(&seen) {
            let (p, rms) = table.planar(&g.norm, TAG_MM as f32).expect("planar");
            assert!(rms < 1.0, "rigid fit residual {rms} mm for a flat tag");
            pos.push((p.x_mm as f64 - t.x).hypot(p.y_mm as f64 - t.y));
            ang.push(wrap_deg((p.theta_deg as f64 - t.theta) as f32).abs() as f64);
            if table.is_lifted(&g.pose, &params, cam.fx, TAG_MM as f32) {
                false_lift += 1;
            }
        }
    }
    let worst = ang.iter().cloned().fold(0.0, f64::max);
    (median(&mut pos), median(&mut ang), worst, false_lift)
}

#[test]
fn planar_pose_within_1mm_and_0_3deg_including_frontal_tags() {
    for (name, cam) in cameras() {
        for cam_tilt in [0.0, 25.0] {
            for sigma in [0.1, 0.2] {
                let (p, a, worst, lifted) = planar_errors(&cam, cam_tilt, sigma, 40, 21);
                eprintln!(
                    "{name}, camera tilt {cam_tilt} deg, sigma {sigma} px: planar median {p:.3} mm, theta median {a:.3} deg (worst {worst:.2}), false lifted {lifted}"
                );
                assert!(p <= 1.0, "median planar error {p} mm");
                assert!(a <= 0.3, "median theta error {a} deg");
                // No flips: a head-on tag's planar angle never jumps.
                assert!(worst < 2.0, "worst theta error {worst} deg");
                assert_eq!(lifted, 0, "flat tags flagged lifted");
            }
        }
    }
}

#[test]
fn board_frame_matches_the_truth() {
    let (_, cam) = cameras()[1];
    let mut rng = XorShift64Star::new(5);
    let (rcb, tcb) = camera_pose(20.0, 620.0);
    let truth = scene(&mut rng, 6);
    let geo: Vec<_> = truth
        .iter()
        .filter_map(|t| geometry(&cam, &corners(&cam, &rcb, tcb, t, &mut rng, 0.1)?, t.id))
        .collect();
    let table = TableFrame::from_tags(&geo, &Roles::default(), &TableParams::default(), None)
        .expect("table");
    let c = table.corners_mm;
    assert!(c[0] == [0.0, 0.0]);
    assert!(
        (c[1][0] as f64 - W).abs() < 1.5 && (c[1][1] as f64).abs() < 1e-3,
        "UR {:?}",
        c[1]
    );
    assert!(
        (c[2][0] as f64 - W).abs() < 1.5 && (c[2][1] as f64 - H).abs() < 1.5,
        "LR {:?}",
        c[2]
    );
    assert!(
        (c[3][0] as f64).abs() < 2.0 && (c[3][1] as f64 - H).abs() < 2.0,
        "LL {:?}",
        c[3]
    );
    // Plane normal against the truth: board z in the camera frame is the third column.
    let n = table.normal();
    let cosang = n[0] as f64 * rcb[0][2] + n[1] as f64 * rcb[1][2] + n[2] as f64 * rcb[2][2];
    let ang = cosang.clamp(-1.0, 1.0).acos().to_degrees();
    eprintln!(
        "table normal error {ang:.3} deg from {} tags, rms {:.2} mm",
        table.plane_tags, table.plane_rms_mm
    );
    assert!(ang < 0.5, "normal off by {ang} deg");
    assert_eq!(table.plane_tags as usize, geo.len());
}

#[test]
fn a_lifted_tag_neither_tilts_the_plane_nor_passes_as_flat() {
    let (_, cam) = cameras()[0];
    let mut rng = XorShift64Star::new(9);
    let (rcb, tcb) = camera_pose(25.0, 620.0);
    let mut truth = scene(&mut rng, 6);
    truth[5].lift = 60.0;
    truth[5].tilt = 35.0;
    truth[6].lift = 30.0; // held flat but above the table
    let geo: Vec<_> = truth
        .iter()
        .map(|t| {
            geometry(
                &cam,
                &corners(&cam, &rcb, tcb, t, &mut rng, 0.1).expect("in view"),
                t.id,
            )
            .expect("pose")
        })
        .collect();
    let params = TableParams::default();
    let table = TableFrame::from_tags(&geo, &Roles::default(), &params, None).expect("table");
    assert_eq!(
        table.plane_tags as usize,
        geo.len() - 2,
        "lifted tags left out of the plane"
    );
    let n = table.normal();
    let cosang = n[0] as f64 * rcb[0][2] + n[1] as f64 * rcb[1][2] + n[2] as f64 * rcb[2][2];
    let ang = cosang.clamp(-1.0, 1.0).acos().to_degrees();
    assert!(ang < 0.5, "plane tilted by {ang} deg");
    for (i, g) in geo.iter().enumerate() {
        let lifted = table.is_lifted(&g.pose, &params, cam.fx, TAG_MM as f32);
        assert_eq!(
            lifted,
            i == 5 || i == 6,
            "tag {i}: height {:.1} mm, tilt {:.1} deg",
            table.height_mm(&g.pose),
            table.tilt_deg(&g.pose)
        );
    }
    assert!((table.height_mm(&geo[6].pose) - 30.0).abs() < 5.0);
}

#[test]
fn missing_duplicate_and_mirrored_board_tags_are_errors() {
    let (_, cam) = cameras()[0];
    let mut rng = XorShift64Star::new(2);
    let (rcb, tcb) = camera_pose(10.0, 620.0);
    let truth = scene(&mut rng, 4);
    let geo: Vec<_> = truth
        .iter()
        .map(|t| {
            geometry(
                &cam,
                &corners(&cam, &rcb, tcb, t, &mut rng, 0.1).expect("in view"),
                t.id,
            )
            .expect("pose")
        })
        .collect();
    let params = TableParams::default();
    let roles = Roles::default();
    let without_ur: Vec<_> = geo.iter().filter(|g| g.id != 1).cloned().collect();
    assert_eq!(
        TableFrame::from_tags(&without_ur, &roles, &params, None),
        Err(TableError::MissingBoardTag(1))
    );
    let mut dup = geo.clone();
    dup[4].id = 2;
    assert_eq!(
        TableFrame::from_tags(&dup, &roles, &params, None),
        Err(TableError::DuplicateBoardTag(2))
    );
    // An earlier table resolves the duplicate: the one near the old lower-right corner wins.
    let prior = TableFrame::from_tags(&geo, &roles, &params, None).expect("table");
    let again =
        TableFrame::from_tags(&dup, &roles, &params, Some(&prior)).expect("table with prior");
    assert!((again.corners_mm[2][0] - prior.corners_mm[2][0]).abs() < 0.5);
    let swapped = Roles {
        board_ur: 2,
        board_lr: 1,
        ..roles
    };
    assert_eq!(
        TableFrame::from_tags(&geo, &swapped, &params, None),
        Err(TableError::Mirrored)
    );
    assert_eq!(
        TableFrame::from_tags(&geo[..2], &roles, &params, None),
        Err(TableError::NoPlane)
    );
}

#[test]
fn a_board_tag_picked_up_counts_as_missing() {
    let (_, cam) = cameras()[0];
    let mut rng = XorShift64Star::new(12);
    let (rcb, tcb) = camera_pose(20.0, 620.0);
    let mut truth = scene(&mut rng, 6);
    truth[1].lift = 40.0;
    let geo: Vec<_> = truth
        .iter()
        .map(|t| {
            let px = corners(&cam, &rcb, tcb, t, &mut rng, 0.1).expect("in view");
            geometry(&cam, &px, t.id).expect("pose")
        })
        .collect();
    let r = TableFrame::from_tags(&geo, &Roles::default(), &TableParams::default(), None);
    assert_eq!(r, Err(TableError::MissingBoardTag(1)));
}

/// Black-box game 64 (hot spot, camera 830 mm up): the upper-right board tag sat in a lamp's
/// glare, its ink border thinned by a pixel, its single-view depth 28 mm too far, and the
/// board was never found (that tag counted as picked up). A board tag within its own depth
/// uncertainty of the plane lies on it, and the board corner (a ray through the plane) is
/// still where it belongs; with no allowance for that uncertainty it is missing.
#[test]
fn a_far_board_tag_whose_depth_is_off_by_its_uncertainty_still_makes_the_board() {
    let (_, cam) = cameras()[0];
    let mut rng = XorShift64Star::new(31);
    let (rcb, tcb) = camera_pose(20.0, 950.0);
    let truth = scene(&mut rng, 8);
    let mut geo: Vec<TagGeometry> = truth
        .iter()
        .map(|t| {
            let mut px = corners(&cam, &rcb, tcb, t, &mut rng, 0.05).expect("in view");
            if t.id == 1 {
                // The glare eats a pixel of ink all round: every corner 1 px nearer the centre.
                let c = trax_model::tag::centre(&px);
                for p in px.iter_mut() {
                    let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                    let n = dx.hypot(dy);
                    *p = [p[0] - dx / n * 1.4, p[1] - dy / n * 1.4];
                }
            }
            geometry(&cam, &px, t.id).expect("pose")
        })
        .collect();
    let params = TableParams::default();
    let t = TableFrame::from_tags(&geo, &Roles::default(), &params, None).expect("board found");
    // The board spans W x H mm: the upper-right corner within 3 mm of that.
    let ur = t.corners_mm[1];
    assert!(
        (ur[0] as f64 - W).abs() < 3.0 && (ur[1] as f64).abs() < 3.0,
        "upper-right corner at {ur:?}"
    );
    // The same tags without the allowance: the thinned tag reads as picked up.
    let off = {
        let g = geo.iter().find(|g| g.id == 1).expect("tag 1");
        let n = [t.r[0][2], t.r[1][2], t.r[2][2]];
        let d = n[0] * (g.pose.t[0] - t.t[0])
            + n[1] * (g.pose.t[1] - t.t[1])
            + n[2] * (g.pose.t[2] - t.t[2]);
        d.abs()
    };
    assert!(
        off > params.lift_mm,
        "the thinned tag is only {off} mm off: no test"
    );
    for g in geo.iter_mut() {
        g.depth_slack_mm = 0.0;
    }
    let r = TableFrame::from_tags(&geo, &Roles::default(), &params, None);
    assert_eq!(r, Err(TableError::MissingBoardTag(1)));
}

/// A camera tilted 40 degrees sees the far board tags small and edge-on: a single-view depth
/// there is off by several per cent, and a plane through the tags' centres tilts with it.
/// Refined on the tags' outlines, the board's far corners stay within a few mm.
#[test]
fn a_steep_camera_keeps_the_far_board_corners_in_place() {
    let (_, cam) = cameras()[1];
    let mut rng = XorShift64Star::new(77);
    let (rcb, tcb) = camera_pose(40.0, 700.0);
    let mut errs = Vec::new();
    for _ in 0..60 {
        let truth = scene(&mut rng, 4);
        let geo: Vec<_> = truth
            .iter()
            .filter_map(|t| geometry(&cam, &corners(&cam, &rcb, tcb, t, &mut rng, 0.3)?, t.id))
            .collect();
        let Ok(t) = TableFrame::from_tags(&geo, &Roles::default(), &TableParams::default(), None)
        else {
            continue;
        };
        let c = t.corners_mm;
        let ur = (c[1][0] as f64 - W).hypot(c[1][1] as f64);
        let lr = (c[2][0] as f64 - W).hypot(c[2][1] as f64 - H);
        errs.push(ur.max(lr));
    }
    assert!(
        errs.len() >= 50,
        "board found in {} of 60 scenes",
        errs.len()
    );
    errs.sort_by(f64::total_cmp);
    let (med, p90) = (errs[errs.len() / 2], errs[errs.len() * 9 / 10]);
    eprintln!("camera tilt 40 deg, 0.3 px noise: far board corners off by median {med:.2} mm, p90 {p90:.2} mm");
    assert!(med < 2.0 && p90 < 4.0, "median {med} mm, p90 {p90} mm");
}
