//! Ground truth agrees with the rendered pixels and with the camera model.

mod common;

use common::{clean_scene, edge_offsets, project_tag_point};
use trax_sim::camera::DEFAULT_DIST;
use trax_sim::{Camera, CameraPlacement, Renderer, TagPlacement};

fn worst(offsets: &[f64]) -> f64 {
    offsets.iter().fold(0.0f64, |m, o| m.max(o.abs()))
}

#[test]
fn edges_cross_mid_level_within_a_tenth_of_a_pixel() {
    let cam = Camera::default_640x480();
    let mut r = Renderer::new(640, 480).unwrap();
    let cases = [
        // (camera tilt, tag x, y, theta, tag tilt, lift)
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        (0.0, 60.0, -40.0, 23.0, 0.0, 0.0),
        (30.0, -50.0, 80.0, -61.0, 0.0, 0.0),
        (20.0, 30.0, 20.0, 140.0, 25.0, 40.0),
    ];
    for (tilt, x, y, theta, tag_tilt, lift) in cases {
        let placement = CameraPlacement {
            tilt_deg: tilt,
            ..Default::default()
        };
        let mut scene = clean_scene(cam, placement);
        let mut t = TagPlacement::new(5, x, y, theta);
        t.tilt_deg = tag_tilt;
        t.lift_mm = lift;
        scene.tags.push(t);
        r.render(&scene, 1).unwrap();
        let off = edge_offsets(&r, &scene, &t);
        assert_eq!(off.len(), 28);
        let w = worst(&off);
        assert!(
            w < 0.1,
            "camera tilt {tilt}, tag theta {theta}: worst edge offset {w:.3} px: {off:?}"
        );
    }
}

#[test]
fn edges_near_the_image_corner_follow_the_distortion() {
    // Strong barrel so that the pinhole position is clearly wrong near the corner.
    let mut cam = Camera::default_640x480();
    cam.dist = [-0.25, 0.05, 0.001, -0.001, 0.0];
    let placement = CameraPlacement::default();
    let mut scene = clean_scene(cam, placement);
    // Near the upper-left image corner (table -x, +y at 600 mm).
    let t = TagPlacement::new(2, -255.0, 185.0, 10.0);
    scene.tags.push(t);
    let mut r = Renderer::new(640, 480).unwrap();
    r.render(&scene, 1).unwrap();
    let off = edge_offsets(&r, &scene, &t);
    assert!(
        worst(&off) < 0.1,
        "distorted edges off by {:.3} px",
        worst(&off)
    );
    // The same corner without distortion would be several pixels away.
    let tl = project_tag_point(&scene, &t, -25.0, 25.0);
    let mut pinhole = cam;
    pinhole.dist = [0.0; 5];
    let p = pinhole
        .project(scene.placement.to_camera(t.to_world([-25.0, 25.0, 0.0])))
        .unwrap();
    let shift = ((tl[0] - p[0]).powi(2) + (tl[1] - p[1]).powi(2)).sqrt();
    assert!(
        shift > 5.0,
        "barrel distortion moved the corner only {shift:.2} px"
    );
    // Barrel: the distorted point is closer to the principal point.
    let rd = ((tl[0] - cam.cx).powi(2) + (tl[1] - cam.cy).powi(2)).sqrt();
    let rp = ((p[0] - cam.cx).powi(2) + (p[1] - cam.cy).powi(2)).sqrt();
    assert!(rd < rp - 5.0, "distorted radius {rd:.1} vs pinhole {rp:.1}");
}

#[test]
fn undistort_inverts_project_over_the_frame() {
    let cam = Camera::default_640x480();
    assert_eq!(cam.dist, DEFAULT_DIST);
    let mut worst = 0.0f64;
    for j in 0..=12 {
        for i in 0..=16 {
            let u = i as f64 * 639.0 / 16.0;
            let v = j as f64 * 479.0 / 12.0;
            let [x, y] = cam.undistort(u, v).unwrap();
            let back = cam.project([x * 500.0, y * 500.0, 500.0]).unwrap();
            worst = worst.max((back[0] - u).abs()).max((back[1] - v).abs());
        }
    }
    assert!(worst < 1e-6, "round trip error {worst:e} px");
}

#[test]
fn straight_down_corners_match_the_pinhole_numbers() {
    // No distortion, 600 mm straight down: a 50 mm tag spans 560 * 50 / 600 px.
    let mut cam = Camera::default_640x480();
    cam.dist = [0.0; 5];
    let mut scene = clean_scene(cam, CameraPlacement::default());
    scene.tags.push(TagPlacement::new(3, 0.0, 0.0, 0.0));
    let truth = trax_sim::render::truth(&scene);
    let half = 560.0 * 25.0 / 600.0;
    let expect = [
        [319.5 - half, 239.5 - half],
        [319.5 + half, 239.5 - half],
        [319.5 + half, 239.5 + half],
        [319.5 - half, 239.5 + half],
    ];
    let tt = &truth.tags[0];
    for (c, e) in tt.corners.iter().zip(expect) {
        assert!(
            (c[0] - e[0]).abs() < 1e-9 && (c[1] - e[1]).abs() < 1e-9,
            "{c:?} vs {e:?}"
        );
    }
    // Tag z (up) is the camera's -z; tag y (slot, table +y) is image up (camera -y).
    assert_eq!(
        tt.r,
        [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]].map(|r| r.map(|v: f64| v + 0.0))
    );
    assert!((tt.t[2] - 600.0).abs() < 1e-9 && tt.t[0].abs() < 1e-9 && tt.t[1].abs() < 1e-9);
}

#[test]
fn truth_pose_reprojects_to_truth_corners() {
    let scene = trax_sim::Scene::random(42, trax_sim::Scenario::Indirect, 12, 640, 480).unwrap();
    let truth = trax_sim::render::truth(&scene);
    assert_eq!(truth.tags.len(), 12);
    for (tt, tp) in truth.tags.iter().zip(&scene.tags) {
        // R is a rotation.
        let r = tt.r;
        for i in 0..3 {
            for j in 0..3 {
                let d: f64 = (0..3).map(|k| r[k][i] * r[k][j]).sum();
                assert!((d - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        let h = tp.size_mm / 2.0;
        for (c, (u, v)) in tt.corners.iter().zip([(-h, h), (h, h), (h, -h), (-h, -h)]) {
            let p: Vec<f64> = (0..3)
                .map(|i| r[i][0] * u + r[i][1] * v + tt.t[i])
                .collect();
            let q = scene.camera.project([p[0], p[1], p[2]]).unwrap();
            // Independent path: table frame, then camera frame.
            let q2 = project_tag_point(&scene, tp, u, v);
            assert!((q[0] - c[0]).abs() < 1e-9 && (q[1] - c[1]).abs() < 1e-9);
            assert!((q2[0] - c[0]).abs() < 1e-6 && (q2[1] - c[1]).abs() < 1e-6);
        }
        // Corners run clockwise in the image (TL, TR, BR, BL seen on the printed face).
        let c = tt.corners;
        let area2: f64 = (0..4)
            .map(|i| c[i][0] * c[(i + 1) % 4][1] - c[(i + 1) % 4][0] * c[i][1])
            .sum();
        assert!(
            area2 > 0.0,
            "corners of tag {} are not clockwise in image coordinates",
            tt.id
        );
        assert_eq!(tt.planar.x_mm, tp.x_mm);
        assert_eq!(tt.visible, 1.0);
    }
}
