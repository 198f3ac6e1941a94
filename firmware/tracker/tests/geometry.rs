//! Geometry against known truth: lens model round trips, homography accuracy in f32 and
//! single-tag pose accuracy over many random poses with Gaussian corner noise.
//!
//! Corners come from the crate's own projection of known poses (f64 truth where it matters),
//! so these tests do not depend on the detector. Figures are printed with `--nocapture`.

mod common;

use common::setup::axis_angle;
use trax_testkit::num::{mat3_mul, median, Mat3};
use trax_testkit::XorShift64Star;
use trax_tracker::camera::CameraModel;
use trax_tracker::homography::{Homography, UNIT_SQUARE};
use trax_tracker::pose::{estimate_pose, object_points, TagPose};

/// Truth projection in f64: the same lens model as the tracker's, in double precision.
fn project64(cam: &CameraModel, p: [f64; 3]) -> [f64; 2] {
    cam.cast::<f64>().project(p)
}

/// A random tag pose: centre at depth `depth` somewhere in view, facing the camera, tilted
/// by `tilt_deg` about a random axis in the image plane, random in-plane rotation.
fn random_pose(rng: &mut XorShift64Star, depth: f64, tilt_deg: f64) -> (Mat3, [f64; 3]) {
    let face = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
    let yaw = axis_angle(
        [0.0, 0.0, 1.0],
        rng.range(-std::f64::consts::PI, std::f64::consts::PI),
    );
    let phi = rng.range(0.0, std::f64::consts::TAU);
    let tilt = axis_angle([phi.cos(), phi.sin(), 0.0], tilt_deg.to_radians());
    let r = mat3_mul(&tilt, &mat3_mul(&face, &yaw));
    let t = [
        rng.range(-0.25, 0.25) * depth,
        rng.range(-0.18, 0.18) * depth,
        depth,
    ];
    (r, t)
}

fn corners_of(cam: &CameraModel, r: &Mat3, t: [f64; 3], tag_mm: f64) -> Option<[[f64; 2]; 4]> {
    let obj = object_points(tag_mm as f32);
    let mut out = [[0.0; 2]; 4];
    for (i, o) in obj.iter().enumerate() {
        let o = o.map(|v| v as f64);
        let p: [f64; 3] =
            core::array::from_fn(|k| r[k][0] * o[0] + r[k][1] * o[1] + r[k][2] * o[2] + t[k]);
        out[i] = project64(cam, p);
        if !(0.0..=639.0).contains(&out[i][0]) || !(0.0..=479.0).contains(&out[i][1]) {
            return None;
        }
    }
    Some(out)
}

fn rot_err_deg(r: &Mat3, pose: &TagPose) -> f64 {
    let mut tr = 0.0;
    for (ri, pi) in r.iter().zip(pose.r.iter()) {
        for (a, b) in ri.iter().zip(pi.iter()) {
            tr += a * *b as f64;
        }
    }
    ((tr - 1.0) * 0.5).clamp(-1.0, 1.0).acos().to_degrees()
}

fn webcam() -> CameraModel {
    CameraModel::pinhole(560.0, 560.0, 319.5, 239.5)
}

fn distorted_webcam() -> CameraModel {
    CameraModel {
        dist: [-0.25, 0.08, 0.001, -0.001, -0.01],
        ..webcam()
    }
}

#[test]
fn undistort_round_trip_under_a_hundredth_of_a_pixel_over_the_frame() {
    let cam = distorted_webcam();
    let mut worst = 0.0f32;
    for y in (0..480).step_by(3) {
        for x in (0..640).step_by(3) {
            let px = [x as f32, y as f32];
            let back = cam.normalised_to_pixel(cam.undistort(px));
            let e = ((back[0] - px[0]).powi(2) + (back[1] - px[1]).powi(2)).sqrt();
            worst = worst.max(e);
        }
    }
    eprintln!("undistort round trip: worst {worst:.5} px over 640x480");
    assert!(worst < 0.01, "worst round trip {worst} px");
    // The model really distorts: the frame corner moves by many pixels.
    let n = cam.undistort([0.0, 0.0]);
    let ideal = [n[0] * cam.fx + cam.cx, n[1] * cam.fy + cam.cy];
    assert!(
        ideal[0] < -20.0 && ideal[1] < -15.0,
        "corner maps to {ideal:?}"
    );
}

#[test]
fn ray_points_through_the_pixel() {
    let cam = distorted_webcam();
    let ray = cam.ray([100.0, 400.0]);
    let len = (ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2]).sqrt();
    assert!((len - 1.0).abs() < 1e-6);
    let px = cam.project([ray[0] * 700.0, ray[1] * 700.0, ray[2] * 700.0]);
    assert!(
        (px[0] - 100.0).abs() < 0.01 && (px[1] - 400.0).abs() < 0.01,
        "{px:?}"
    );
}

#[test]
fn homography_is_accurate_in_f32_for_tags_from_40_to_300_px() {
    let cam = webcam();
    let mut rng = XorShift64Star::new(7);
    let mut worst = 0.0f64;
    for _ in 0..400 {
        let side_px = rng.range(40.0, 300.0);
        let depth = 560.0 * 50.0 / side_px;
        let tilt = rng.range(0.0, 60.0);
        let (r, t) = random_pose(&mut rng, depth, tilt);
        let Some(c) = corners_of(&cam, &r, t, 50.0) else {
            continue;
        };
        let norm: [[f32; 2]; 4] = core::array::from_fn(|i| {
            [
                ((c[i][0] - 319.5) / 560.0) as f32,
                ((c[i][1] - 239.5) / 560.0) as f32,
            ]
        });
        let h = Homography::from_unit_square(&norm).expect("valid quad");
        // Interior points of the tag: compare against the f64 truth projection.
        for (u, v) in [(0.0, 0.0), (0.5, -0.3), (-0.8, 0.9), (0.95, 0.95)] {
            let m = h.map([u as f32, v as f32]).expect("finite");
            let p: [f64; 3] =
                core::array::from_fn(|k| r[k][0] * 25.0 * u + r[k][1] * 25.0 * v + t[k]);
            let truth = project64(&cam, p);
            let e = ((m[0] as f64 * 560.0 + 319.5 - truth[0]).powi(2)
                + (m[1] as f64 * 560.0 + 239.5 - truth[1]).powi(2))
            .sqrt();
            worst = worst.max(e);
        }
        // Corners map exactly.
        for (i, sq) in UNIT_SQUARE.iter().enumerate() {
            let m = h.map(*sq).expect("finite");
            assert!((m[0] - norm[i][0]).abs() < 2e-6 && (m[1] - norm[i][1]).abs() < 2e-6);
        }
    }
    eprintln!("homography f32: worst interior error {worst:.5} px");
    assert!(worst < 0.005, "worst {worst} px");
}

#[test]
fn degenerate_quads_give_no_homography_and_no_pose() {
    let line = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]];
    assert!(Homography::from_unit_square(&line).is_none());
    let nan = [[f32::NAN, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    assert!(Homography::from_unit_square(&nan).is_none());
    let cam = webcam();
    let px = [
        [100.0, 100.0],
        [200.0, 200.0],
        [300.0, 300.0],
        [400.0, 400.0],
    ];
    assert!(estimate_pose(&cam, &px, 50.0).is_none());
    let good = [
        [100.0, 100.0],
        [150.0, 100.0],
        [150.0, 150.0],
        [100.0, 150.0],
    ];
    assert!(estimate_pose(&cam, &good, 0.0).is_none());
    assert!(estimate_pose(&cam, &good, 50.0).is_some());
}

/// Pose errors over `n` random poses: (median rotation deg, median translation mm,
/// share of flips above 5 deg).
fn pose_errors(
    cam: &CameraModel,
    seed: u64,
    n: usize,
    tilt: (f64, f64),
    sigma: f64,
) -> (f64, f64, f64) {
    let mut rng = XorShift64Star::new(seed);
    let mut rot = Vec::new();
    let mut tra = Vec::new();
    while rot.len() < n {
        let tilt_deg = rng.range(tilt.0, tilt.1);
        let (r, t) = random_pose(&mut rng, 500.0, tilt_deg);
        let Some(c) = corners_of(cam, &r, t, 50.0) else {
            continue;
        };
        let noisy: [[f32; 2]; 4] = core::array::from_fn(|i| {
            [
                (c[i][0] + sigma * rng.gauss()) as f32,
                (c[i][1] + sigma * rng.gauss()) as f32,
            ]
        });
        let pose = estimate_pose(cam, &noisy, 50.0).expect("pose of a visible tag");
        assert!(
            pose.reproj_err_px < 1.0,
            "reprojection {}",
            pose.reproj_err_px
        );
        assert!((0.0..=1.0).contains(&pose.ambiguity));
        rot.push(rot_err_deg(&r, &pose));
        tra.push(
            ((0..3)
                .map(|k| (pose.t[k] as f64 - t[k]).powi(2))
                .sum::<f64>())
            .sqrt(),
        );
    }
    let flips = rot.iter().filter(|e| **e > 5.0).count() as f64 / n as f64;
    (median(&mut rot), median(&mut tra), flips)
}

#[test]
fn pose_accuracy_single_tag_500mm_tilt_10_to_60() {
    for (name, cam) in [("pinhole", webcam()), ("distorted", distorted_webcam())] {
        for sigma in [0.1, 0.2] {
            let (r, t, flips) = pose_errors(&cam, 11, 1000, (10.0, 60.0), sigma);
            eprintln!(
                "{name} sigma {sigma} px, tilt 10-60: median rotation {r:.3} deg, translation {t:.3} mm, flips {:.1} %",
                flips * 100.0
            );
            // The refined pose is the maximum-likelihood estimate, so its error grows
            // linearly with the corner noise: the 0.3 deg target holds at 0.1 px.
            assert!(
                r <= 0.3 * sigma / 0.1,
                "median rotation error {r} deg at {sigma} px"
            );
            assert!(t <= 3.0, "median translation error {t} mm");
        }
    }
    for band in [(10.0, 20.0), (20.0, 40.0), (40.0, 60.0), (0.0, 5.0)] {
        let (r, t, flips) = pose_errors(&webcam(), 5, 500, band, 0.15);
        eprintln!(
            "pinhole sigma 0.15, tilt {:?}: median rotation {r:.3} deg, translation {t:.3} mm, flips {:.1} %",
            band,
            flips * 100.0
        );
    }
}

#[test]
fn noise_free_pose_is_exact_and_unambiguous_when_tilted() {
    let cam = distorted_webcam();
    let mut rng = XorShift64Star::new(3);
    let mut done = 0;
    while done < 200 {
        let (depth, tilt) = (rng.range(300.0, 900.0), rng.range(30.0, 60.0));
        let (r, t) = random_pose(&mut rng, depth, tilt);
        let Some(c) = corners_of(&cam, &r, t, 50.0) else {
            continue;
        };
        let px = c.map(|p| p.map(|v| v as f32));
        let pose = estimate_pose(&cam, &px, 50.0).expect("pose");
        let re = rot_err_deg(&r, &pose);
        let te = ((0..3)
            .map(|k| (pose.t[k] as f64 - t[k]).powi(2))
            .sum::<f64>())
        .sqrt();
        assert!(
            re < 0.05 && te < 0.1,
            "rotation {re} deg, translation {te} mm"
        );
        assert!(
            pose.reproj_err_px < 0.005,
            "reprojection {}",
            pose.reproj_err_px
        );
        assert!(
            pose.ambiguity < 0.2,
            "ambiguity {} for a clearly tilted tag",
            pose.ambiguity
        );
        done += 1;
    }
}
