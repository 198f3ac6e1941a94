//! Calibration against the simulator's known lenses: views of the calibration sheet rendered
//! through each lens, calibrated, and compared with the truth (intrinsics, reprojection of
//! the true corners, planar poses through the calibrated lens); degenerate sets refused.
//! Figures are printed with `--nocapture`.

use nalgebra::{Rotation3, Vector3};
use trax_model::BoardOnTable;
use trax_sim::calibration::{calibration_views, CalibrationSheet, CalibrationView, Paper};
use trax_sim::scene::{Scenario, Scene, BOARD_AREA_MM};
use trax_sim::{Camera, CameraPlacement, Renderer};
use trax_testkit::num::median;
use trax_tracker::camera::CameraModel;
use trax_tracker::pipeline::measure_detections;
use trax_tracker::table::{wrap_deg, Roles};
use trax_tracker::view::GrayView;
use traxbox::calib::{calibrate_images, parse_layout, CalibError, Calibration, GreyImage, Layout};

fn lens(fx: f64, fy: f64, cx: f64, cy: f64, dist: [f64; 5]) -> Camera {
    Camera {
        width: 640,
        height: 480,
        fx,
        fy,
        cx,
        cy,
        dist,
    }
}

fn render(views: &[CalibrationView], seed: u64) -> Vec<GreyImage> {
    let cam = views[0].scene.camera;
    let mut r = Renderer::new(cam.width, cam.height).expect("renderer");
    views
        .iter()
        .enumerate()
        .map(|(k, v)| {
            r.render(&v.scene, seed + k as u64).expect("frame");
            GreyImage {
                name: format!("view-{k}"),
                width: cam.width,
                height: cam.height,
                pixels: r.pixels().to_vec(),
            }
        })
        .collect()
}

/// RMS over every wholly visible tag corner of the distance between the true (rendered)
/// corner and the layout corner projected through the calibrated lens and view pose.
fn truth_reprojection_rms(
    cal: &Calibration,
    sheet: &CalibrationSheet,
    views: &[CalibrationView],
) -> f64 {
    let layout = sheet.layout();
    let (mut s, mut n) = (0.0, 0usize);
    for fit in &cal.views {
        let k: usize = fit.name["view-".len()..].parse().expect("view name");
        let truth = trax_sim::render::truth(&views[k].scene);
        let r = Rotation3::new(Vector3::from(fit.pose.rvec));
        let t = Vector3::from(fit.pose.t);
        for (tag, tt) in layout.tags.iter().zip(&truth.tags) {
            let inside = tt
                .corners
                .iter()
                .all(|c| c[0] >= 0.0 && c[1] >= 0.0 && c[0] <= 639.0 && c[1] <= 479.0);
            if !inside {
                continue;
            }
            for (c, tc) in tag.corners_mm.iter().zip(&tt.corners) {
                let q = cal.lens.project(r * Vector3::new(c[0], c[1], 0.0) + t);
                s += (q[0] - tc[0]).powi(2) + (q[1] - tc[1]).powi(2);
                n += 1;
            }
        }
    }
    (s / n as f64).sqrt()
}

fn calibrate_lens(name: &str, cam: Camera, n: usize, seed: u64) -> Calibration {
    let sheet = CalibrationSheet::new(Paper::A4);
    let views = calibration_views(&sheet, &cam, n, seed).expect("views");
    let images = render(&views, seed);
    let cal = calibrate_images(&images, &sheet.layout(), Vec::new())
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let l = cal.lens;
    let truth_rms = truth_reprojection_rms(&cal, &sheet, &views);
    eprintln!(
        "{name}: fx {:.2} ({:+.3} %) fy {:.2} ({:+.3} %) cx {:.2} ({:+.2}) cy {:.2} ({:+.2}) dist {:.4?} (true {:?}); RMS {:.3} px on detections, {:.3} px on true corners",
        l.fx,
        100.0 * (l.fx / cam.fx - 1.0),
        l.fy,
        100.0 * (l.fy / cam.fy - 1.0),
        l.cx,
        l.cx - cam.cx,
        l.cy,
        l.cy - cam.cy,
        l.dist,
        cam.dist,
        cal.rms_px,
        truth_rms
    );
    assert!((l.fx / cam.fx - 1.0).abs() < 0.005, "{name}: fx {}", l.fx);
    assert!((l.fy / cam.fy - 1.0).abs() < 0.005, "{name}: fy {}", l.fy);
    assert!((l.cx - cam.cx).abs() < 2.0, "{name}: cx {}", l.cx);
    assert!((l.cy - cam.cy).abs() < 2.0, "{name}: cy {}", l.cy);
    assert!(
        truth_rms < 0.2,
        "{name}: true corners reproject at {truth_rms} px RMS"
    );
    assert!(
        cal.rms_px < 0.2,
        "{name}: detections reproject at {} px RMS",
        cal.rms_px
    );
    cal
}

#[test]
fn known_lenses_are_recovered_from_16_views() {
    calibrate_lens("reference webcam", Camera::default_640x480(), 16, 11);
    calibrate_lens(
        "strong barrel, off-centre",
        lens(520.0, 523.0, 337.0, 226.0, [-0.3, 0.09, 0.0, 0.0, 0.0]),
        16,
        12,
    );
    calibrate_lens(
        "narrow, tangential",
        lens(
            690.0,
            688.0,
            312.0,
            247.0,
            [-0.08, 0.05, 0.0015, -0.001, 0.0],
        ),
        14,
        13,
    );
}

/// Simulator table (x, y, theta) -> board (x, y, theta) of `Scene::board_default`.
fn to_board(x: f64, y: f64, theta: f64) -> (f64, f64, f64) {
    let [bx, by, bt] = BoardOnTable::centred(BOARD_AREA_MM).to_board_pose([x, y, theta]);
    (bx, by, bt)
}

#[test]
fn poses_through_a_calibrated_wide_angle_lens_meet_the_geometry_targets() {
    let cam = lens(500.0, 500.0, 326.0, 236.0, [-0.3, 0.1, 0.0, 0.0, 0.0]);
    let cal = calibrate_lens("k1 -0.3 for poses", cam, 16, 21);
    let l = cal.lens;
    let model = CameraModel {
        fx: l.fx as f32,
        fy: l.fy as f32,
        cx: l.cx as f32,
        cy: l.cy as f32,
        dist: l.dist.map(|d| d as f32),
    };
    let mut renderer = Renderer::new(640, 480).expect("renderer");
    let (mut pos, mut ang) = (Vec::new(), Vec::new());
    for (k, (height, tilt)) in [(470.0, 0.0), (430.0, 12.0), (450.0, 20.0)]
        .iter()
        .enumerate()
    {
        let mut scene = Scene::board_default(Scenario::Indirect);
        scene.camera = cam;
        scene.placement = CameraPlacement {
            height_mm: *height,
            tilt_deg: *tilt,
            ..scene.placement
        };
        let truth = renderer.render(&scene, 5 + k as u64).expect("frame");
        let view = GrayView::grey(renderer.pixels(), 640, 480).expect("view");
        let mut det = traxbox::calib::sheet_detector(640, 480).expect("detector");
        det.set_lens(Some(model));
        let found = det.detect(&view).expect("detect").to_vec();
        let (reports, table) = measure_detections(&model, 50.0, &Roles::default(), &found);
        assert!(table.is_ok(), "view {k}: no table frame: {:?}", table.err());
        for r in &reports {
            let Some(p) = r.planar else { continue };
            let Some(t) = truth
                .tags
                .iter()
                .filter(|t| t.id == r.detection.id)
                .min_by(|a, b| {
                    let d = |t: &trax_sim::TagTruth| {
                        let (x, y, _) = to_board(t.planar.x_mm, t.planar.y_mm, 0.0);
                        (x - p.x_mm as f64).hypot(y - p.y_mm as f64)
                    };
                    d(a).total_cmp(&d(b))
                })
            else {
                continue;
            };
            let (x, y, th) = to_board(t.planar.x_mm, t.planar.y_mm, t.planar.theta_deg);
            pos.push((x - p.x_mm as f64).hypot(y - p.y_mm as f64));
            ang.push(wrap_deg((th - p.theta_deg as f64) as f32).abs() as f64);
        }
    }
    let n = pos.len();
    let (mp, ma) = (median(&mut pos), median(&mut ang));
    eprintln!("k1 -0.3 lens, calibrated: {n} planar poses, median {mp:.3} mm, {ma:.3} deg");
    assert!(n >= 30, "only {n} planar poses");
    assert!(mp <= 1.0, "median planar error {mp} mm");
    assert!(ma <= 0.3, "median angle error {ma} deg");
}

fn sheet_images(
    cam: Camera,
    n: usize,
    seed: u64,
    edit: impl Fn(&mut CalibrationView),
) -> Vec<GreyImage> {
    let sheet = CalibrationSheet::new(Paper::A4);
    let mut views = calibration_views(&sheet, &cam, n, seed).expect("views");
    for v in &mut views {
        edit(v);
    }
    render(&views, seed)
}

fn layout() -> Layout {
    CalibrationSheet::new(Paper::A4).layout()
}

#[test]
fn face_on_views_are_refused() {
    let images = sheet_images(Camera::default_640x480(), 6, 31, |v| {
        v.scene.placement.tilt_deg = 3.0;
        v.scene.placement.height_mm = 300.0;
    });
    let e = calibrate_images(&images, &layout(), Vec::new()).expect_err("refused");
    assert!(matches!(e, CalibError::Frontal { tilted: 0, .. }), "{e}");
    assert!(e.to_string().contains("tilted 20-50 degrees"), "{e}");
}

#[test]
fn three_views_are_too_few_and_unusable_ones_are_named() {
    let mut images = sheet_images(Camera::default_640x480(), 3, 32, |_| {});
    images.push(GreyImage {
        name: "blank.png".into(),
        width: 640,
        height: 480,
        pixels: vec![200; 640 * 480],
    });
    let e = calibrate_images(&images, &layout(), Vec::new()).expect_err("refused");
    let CalibError::TooFewViews { usable, skipped } = &e else {
        panic!("{e}");
    };
    assert_eq!(*usable, 3);
    assert_eq!(skipped.len(), 1, "{skipped:?}");
    assert_eq!(skipped[0].0, "blank.png");
    assert!(e.to_string().contains("blank.png (0 tag(s)"), "{e}");
}

#[test]
fn a_resized_print_is_refused() {
    // Tags printed at 90 % of their size around the same centres: the layout's spacing no
    // longer matches, which a uniform rescale of the whole sheet would not show.
    let images = sheet_images(Camera::default_640x480(), 8, 33, |v| {
        for t in &mut v.scene.tags {
            t.size_mm = 27.0;
        }
    });
    let e = calibrate_images(&images, &layout(), Vec::new()).expect_err("refused");
    let CalibError::WrongScale { ratio } = e else {
        panic!("{e}");
    };
    assert!((ratio - 0.9).abs() < 0.02, "ratio {ratio}");
}

#[test]
fn images_of_different_sizes_are_refused() {
    let mut images = sheet_images(Camera::default_640x480(), 4, 34, |_| {});
    images[2] = GreyImage {
        name: "big.png".into(),
        width: 800,
        height: 600,
        pixels: vec![128; 800 * 600],
    };
    let e = calibrate_images(&images, &layout(), Vec::new()).expect_err("refused");
    assert!(matches!(e, CalibError::MixedSizes { .. }), "{e}");
    assert!(e.to_string().contains("big.png is 800x600"), "{e}");
}

/// The A4 sheet's layout exactly as `traxbox tags calibration-sheet --json` printed it before
/// the layout became one serde type (trax_model::layout); outside tools read this text.
const A4_LAYOUT: &str = include_str!("../../sim/tests/data/calibration-layout-a4.json");

#[test]
fn calibration_sheet_json_is_the_pinned_text_and_reads_back() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_traxbox"))
        .args(["tags", "calibration-sheet", "--paper", "a4", "--json"])
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("UTF-8");
    assert_eq!(text, A4_LAYOUT);
    let read = parse_layout(&text, "a4.json").expect("the printed layout reads");
    assert_eq!(read, layout());
    let again = serde_json::to_string(&read).expect("serialises");
    assert_eq!(again + "\n", A4_LAYOUT);
}
