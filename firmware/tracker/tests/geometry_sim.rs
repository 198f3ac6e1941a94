//! End to end on the simulator: trax-sim frames of the default game board through the
//! detector, geometry and tracks, against the simulator's ground truth (R, t, planar).
//!
//! The simulator's table frame has x right, y away from the viewer, z up, angles counter-
//! clockwise from above; the board frame (see `table`) has its origin at the upper-left tag,
//! y toward the lower side and z into the table, so y and angles change sign.
//! Figures are printed with `--nocapture`.

mod common;

use common::setup::pipeline;
use trax_model::BoardOnTable;
use trax_sim::render::Renderer;
use trax_sim::scene::{Scenario, Scene, BOARD_AREA_MM};
use trax_testkit::num::median;
use trax_testkit::XorShift64;
use trax_tracker::camera::CameraModel;
use trax_tracker::params::{Limits, Params};
use trax_tracker::table::{wrap_deg, Roles};
use trax_tracker::track::TrackState;
use trax_tracker::view::GrayView;

fn camera_model(scene: &Scene) -> CameraModel {
    let c = &scene.camera;
    c.model()
}

/// Simulator table (x, y, theta) -> board (x, y, theta) of `Scene::board_default`.
fn to_board(x: f64, y: f64, theta: f64) -> (f64, f64, f64) {
    let [bx, by, bt] = BoardOnTable::centred(BOARD_AREA_MM).to_board_pose([x, y, theta]);
    (bx, by, bt)
}

#[test]
fn default_board_planar_poses_match_the_simulator_truth() {
    let scene = Scene::board_default(Scenario::Indirect);
    let mut renderer = Renderer::new(640, 480).expect("renderer");
    let cam = camera_model(&scene);
    let size = scene.tags[0].size_mm as f32;
    let mut p = pipeline(640, 480, cam, size);
    let mut truth = None;
    for k in 0..10u64 {
        let t = renderer.render(&scene, k + 1).expect("frame");
        let view = GrayView::grey(renderer.pixels(), 640, 480).expect("view");
        p.process(&view, k * 33_333).expect("frame");
        truth = Some(t);
    }
    let truth = truth.expect("rendered");
    let r = p.report();
    eprintln!(
        "sim board: {} detections of {} tags, {} tracks, table error {:?}",
        r.detections().len(),
        truth.tags.len(),
        r.tags().len(),
        r.table_error
    );
    assert!(r.table.is_some(), "no table frame: {:?}", r.table_error);
    // Untracked 3D poses against the truth (each detection matched by ID and nearest centre).
    let (mut rot, mut tra, mut inward) = (Vec::new(), Vec::new(), Vec::new());
    for d in r.detections() {
        let Some(pose) = d.pose else { continue };
        let Some(tt) = truth
            .tags
            .iter()
            .filter(|t| t.id == d.detection.id)
            .min_by(|a, b| {
                let da = (a.t[0] - pose.t[0] as f64).hypot(a.t[1] - pose.t[1] as f64);
                let db = (b.t[0] - pose.t[0] as f64).hypot(b.t[1] - pose.t[1] as f64);
                da.total_cmp(&db)
            })
        else {
            continue;
        };
        let mut tr = 0.0;
        for i in 0..3 {
            for k in 0..3 {
                tr += tt.r[i][k] * pose.r[i][k] as f64;
            }
        }
        let c = [
            (tt.corners[0][0] + tt.corners[2][0]) / 2.0,
            (tt.corners[0][1] + tt.corners[2][1]) / 2.0,
        ];
        for (dc, tc) in d.detection.corners.iter().zip(tt.corners) {
            let rad = [tc[0] - c[0], tc[1] - c[1]];
            let l = rad[0].hypot(rad[1]);
            inward.push(-((dc[0] as f64 - tc[0]) * rad[0] + (dc[1] as f64 - tc[1]) * rad[1]) / l);
        }
        rot.push(((tr - 1.0) * 0.5).clamp(-1.0, 1.0).acos().to_degrees());
        tra.push(
            (0..3)
                .map(|i| (tt.t[i] - pose.t[i] as f64).powi(2))
                .sum::<f64>()
                .sqrt(),
        );
    }
    // Tracked planar poses against the truth.
    let (mut pos, mut ang) = (Vec::new(), Vec::new());
    for t in r.tags() {
        assert_eq!(t.state, TrackState::Seen, "tag {} track {}", t.id, t.track);
        let pl = t.planar.expect("planar with a table");
        let best = truth
            .tags
            .iter()
            .filter(|g| g.id == t.id)
            .map(|g| to_board(g.planar.x_mm, g.planar.y_mm, g.planar.theta_deg))
            .min_by(|a, b| {
                let da = (a.0 - pl.x_mm as f64).hypot(a.1 - pl.y_mm as f64);
                let db = (b.0 - pl.x_mm as f64).hypot(b.1 - pl.y_mm as f64);
                da.total_cmp(&db)
            })
            .expect("tracked ID is in the scene");
        pos.push((best.0 - pl.x_mm as f64).hypot(best.1 - pl.y_mm as f64));
        ang.push(wrap_deg((pl.theta_deg as f64 - best.2) as f32).abs() as f64);
    }
    let worst_pos = pos.iter().cloned().fold(0.0, f64::max);
    let worst_ang = ang.iter().cloned().fold(0.0, f64::max);
    let (mr, mt, mp, ma) = (
        median(&mut rot),
        median(&mut tra),
        median(&mut pos),
        median(&mut ang),
    );
    eprintln!(
        "sim board: detector corners median inward bias {:+.3} px",
        median(&mut inward)
    );
    eprintln!(
        "sim board: 3D pose median rotation {mr:.3} deg, translation {mt:.3} mm; planar median {mp:.3} mm (worst {worst_pos:.3}), theta median {ma:.3} deg (worst {worst_ang:.3})"
    );
    assert!(
        r.tags().len() >= truth.tags.len() - 1,
        "tracks {}",
        r.tags().len()
    );
    assert!(mp <= 1.0, "planar median {mp} mm");
    assert!(ma <= 0.3, "theta median {ma} deg");
    assert!(worst_ang < 2.0, "a tag's angle flipped: {worst_ang} deg");
}

#[test]
fn truth_corners_give_the_simulator_planar_truth() {
    // Geometry alone on the simulator's conventions: its truth corners (plus 0.15 px noise)
    // as detections, so a failure here is ours, not the detector's.
    use trax_tracker::detector::Detection;
    use trax_tracker::pipeline::measure_detections;
    let scene = Scene::board_default(Scenario::Indirect);
    let cam = camera_model(&scene);
    let truth = trax_sim::render::truth(&scene);
    let mut rng = XorShift64::new(0x9E37_79B9_7F4A_7C15);
    let mut gauss = move || rng.gauss();
    let dets: Vec<Detection> = truth
        .tags
        .iter()
        .map(|t| Detection {
            id: t.id,
            corners: t.corners.map(|c| {
                [
                    (c[0] + 0.15 * gauss()) as f32,
                    (c[1] + 0.15 * gauss()) as f32,
                ]
            }),
            bit_errors: 0,
            contrast: 100.0,
            area: 2000.0,
            hidden_corners: 0,
            outline_seen: 100,
        })
        .collect();
    let (out, table) =
        measure_detections(&cam, truth.tags[0].size_mm as f32, &Roles::default(), &dets);
    let table = table.expect("table from the truth corners");
    let c = table.corners_mm;
    eprintln!(
        "sim truth corners: board UR {:?}, LR {:?}, LL {:?}",
        c[1], c[2], c[3]
    );
    assert!(
        (c[1][0] - BOARD_AREA_MM[0] as f32).abs() < 1.5
            && (c[2][1] - BOARD_AREA_MM[1] as f32).abs() < 1.5
    );
    let (mut pos, mut ang, mut rot) = (Vec::new(), Vec::new(), Vec::new());
    for (d, t) in out.iter().zip(&truth.tags) {
        let pl = d.planar.expect("planar");
        let (x, y, th) = to_board(t.planar.x_mm, t.planar.y_mm, t.planar.theta_deg);
        pos.push((pl.x_mm as f64 - x).hypot(pl.y_mm as f64 - y));
        ang.push(wrap_deg((pl.theta_deg as f64 - th) as f32).abs() as f64);
        assert!(!d.lifted, "flat tag {} flagged lifted", t.id);
        let pose = d.pose.expect("pose");
        let mut tr = 0.0;
        for i in 0..3 {
            for k in 0..3 {
                tr += t.r[i][k] * pose.r[i][k] as f64;
            }
        }
        rot.push(((tr - 1.0) * 0.5).clamp(-1.0, 1.0).acos().to_degrees());
    }
    let worst_ang = ang.iter().cloned().fold(0.0, f64::max);
    let (mp, ma, mr) = (median(&mut pos), median(&mut ang), median(&mut rot));
    eprintln!(
        "sim truth corners + 0.15 px: planar median {mp:.3} mm, theta median {ma:.3} deg (worst {worst_ang:.3}), 3D rotation median {mr:.3} deg"
    );
    assert!(mp <= 1.0, "planar median {mp} mm");
    assert!(ma <= 0.3, "theta median {ma} deg");
    assert!(worst_ang < 1.0, "theta flipped: {worst_ang} deg");
}

#[test]
fn resting_tags_on_simulator_frames_are_steady_over_100_frames() {
    let scene = Scene::board_default(Scenario::Indirect);
    let mut renderer = Renderer::new(640, 480).expect("renderer");
    let size = scene.tags[0].size_mm as f32;
    let mut p = pipeline(640, 480, camera_model(&scene), size);
    // Per track: planar poses over the 100 frames after the first 5.
    let mut series: Vec<(u16, Vec<[f64; 3]>)> = Vec::new();
    for k in 0..105u64 {
        renderer.render(&scene, 1000 + k).expect("frame");
        let view = GrayView::grey(renderer.pixels(), 640, 480).expect("view");
        let r = p.process(&view, k * 33_333).expect("frame");
        if k < 5 {
            continue;
        }
        for t in r.tags() {
            let Some(pl) = t.planar else { continue };
            let v = [pl.x_mm as f64, pl.y_mm as f64, pl.theta_deg as f64];
            match series.iter_mut().find(|s| s.0 == t.track) {
                Some(s) => s.1.push(v),
                None => series.push((t.track, vec![v])),
            }
        }
    }
    let std = |v: &[[f64; 3]], k: usize| {
        let base = v[0][k];
        let d: Vec<f64> = v
            .iter()
            .map(|e| wrap_deg((e[k] - base) as f32) as f64)
            .collect();
        let m = d.iter().sum::<f64>() / d.len() as f64;
        (d.iter().map(|x| (x - m).powi(2)).sum::<f64>() / d.len() as f64).sqrt()
    };
    let (mut worst_pos, mut worst_ang) = (0.0f64, 0.0f64);
    for (track, v) in &series {
        assert_eq!(v.len(), 100, "track {track} not reported in every frame");
        worst_pos = worst_pos.max(std(v, 0)).max(std(v, 1));
        worst_ang = worst_ang.max(std(v, 2));
    }
    eprintln!(
        "sim board, 100 frames of sensor noise, {} tracks: worst planar std {worst_pos:.4} mm, worst theta std {worst_ang:.4} deg",
        series.len()
    );
    assert!(series.len() >= scene.tags.len() - 1);
    assert!(worst_pos <= 0.1, "planar std {worst_pos} mm");
    assert!(worst_ang <= 0.05, "theta std {worst_ang} deg");
}

#[test]
fn single_tilted_tag_at_500mm_on_simulator_frames() {
    use trax_sim::camera::{Camera, CameraPlacement};
    use trax_sim::scene::TagPlacement;
    use trax_tracker::detector::Detector;
    use trax_tracker::pose::estimate_pose;
    let mut renderer = Renderer::new(640, 480).expect("renderer");
    let mut detector =
        Detector::boxed(640, 480, Params::default(), Limits::default()).expect("tracker storage");
    let (mut rot, mut tra, mut missed) = (Vec::new(), Vec::new(), 0);
    for k in 0..60u32 {
        let placement = CameraPlacement {
            height_mm: 530.0,
            ..CameraPlacement::default()
        };
        let mut scene = Scene::new(Camera::default_640x480(), placement, Scenario::Indirect);
        scene.defocus_px = 0.4;
        // Deterministic spread: tilt 10..60 deg, angle and position varied.
        let tilt = 10.0 + 50.0 * ((k * 7) % 60) as f64 / 59.0;
        let mut tag = TagPlacement::new(
            (k % 13) as u16,
            -120.0 + 240.0 * ((k * 13) % 60) as f64 / 59.0,
            -80.0 + 160.0 * ((k * 29) % 60) as f64 / 59.0,
            -180.0 + 6.0 * k as f64,
        );
        tag.lift_mm = 30.0;
        tag.tilt_deg = tilt;
        scene.tags.push(tag);
        let truth = renderer.render(&scene, 77 + k as u64).expect("frame");
        let view = GrayView::grey(renderer.pixels(), 640, 480).expect("view");
        let dets = detector.detect(&view).expect("frame");
        let Some(d) = dets.iter().find(|d| d.id == tag.id) else {
            missed += 1;
            continue;
        };
        let cam = camera_model(&scene);
        let pose = estimate_pose(&cam, &d.corners, tag.size_mm as f32).expect("pose");
        let tt = &truth.tags[0];
        let mut tr = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                tr += tt.r[i][j] * pose.r[i][j] as f64;
            }
        }
        rot.push(((tr - 1.0) * 0.5).clamp(-1.0, 1.0).acos().to_degrees());
        tra.push(
            (0..3)
                .map(|i| (tt.t[i] - pose.t[i] as f64).powi(2))
                .sum::<f64>()
                .sqrt(),
        );
    }
    let n = rot.len();
    let (mr, mt) = (median(&mut rot), median(&mut tra));
    eprintln!(
        "sim single tag, 500 mm, tilt 10-60: {n} detected ({missed} missed), median rotation {mr:.3} deg, translation {mt:.3} mm"
    );
    // Five in six of the rendered tags or more are detected and posed.
    assert!(
        n * 6 >= (n + missed) * 5,
        "only {n} of {} tags detected",
        n + missed
    );
    assert!(mr <= 0.3, "median rotation error {mr} deg");
    assert!(mt <= 3.0, "median translation error {mt} mm");
}

/// Black-box tuning game 56 (dim light, the camera 830 mm up looking straight down, tags
/// about 30 px): each frame's table estimate put the board corners 20-90 mm (mostly in
/// depth) and several degrees (in tilt) from the kept one, which counted as a move, so the
/// kept table was replaced by a single frame's estimate every third frame and the tracks'
/// averaging restarted with it: resting tags' planar poses jumped by 1-2 mm, their speed
/// crossed the in-hand limit and a resting track went in hand. The board tags themselves
/// sat still in the image, and that is what a move is now judged by. Before: 29 tables in
/// 90 frames, a resting tag's pose spread over 26 mm, 38 reports in hand.
#[test]
fn a_board_seen_head_on_from_far_in_dim_light_keeps_one_table_and_its_tags_stay_put() {
    // Game 56's lens and light (the domain's draws for its seed) on the default board.
    let mut scene = Scene::board_default(Scenario::Dim);
    let domain = trax_sim::Domain::default();
    scene.camera = domain.lens(56, 640, 480);
    scene.placement.height_mm = 830.0;
    scene.placement.tilt_deg = 0.0;
    domain.light_scene(56, &mut scene);
    let mut renderer = Renderer::new(640, 480).expect("renderer");
    let cam = camera_model(&scene);
    let size = scene.tags[0].size_mm as f32;
    let mut p = pipeline(640, 480, cam, size);
    let (mut changed, mut in_hand) = (0, 0);
    let mut spans: std::collections::BTreeMap<u16, ([f32; 2], [f32; 2])> = Default::default();
    for k in 0..90u64 {
        renderer.render(&scene, k + 1).expect("frame");
        let view = GrayView::grey(renderer.pixels(), 640, 480).expect("view");
        let r = p.process(&view, k * 33_333).expect("frame");
        changed += r.table_changed as u32;
        in_hand += r
            .tags()
            .iter()
            .filter(|t| t.state == TrackState::InHand)
            .count();
        if k < 30 {
            continue;
        }
        for t in r.tags().iter().filter(|t| t.state == TrackState::Seen) {
            let Some(pl) = t.planar else { continue };
            let e = spans
                .entry(t.track)
                .or_insert(([pl.x_mm, pl.y_mm], [pl.x_mm, pl.y_mm]));
            e.0 = [e.0[0].min(pl.x_mm), e.0[1].min(pl.y_mm)];
            e.1 = [e.1[0].max(pl.x_mm), e.1[1].max(pl.y_mm)];
        }
    }
    let worst = spans
        .values()
        .map(|(lo, hi)| (hi[0] - lo[0]).max(hi[1] - lo[1]))
        .fold(0.0f32, f32::max);
    eprintln!(
        "head-on from 830 mm, dim: table changed {changed} times in 90 frames, {} tracks, \
         widest spread of a resting tag's planar pose over the last 60 frames {worst:.2} mm, \
         {in_hand} reports in hand",
        spans.len()
    );
    assert_eq!(changed, 1, "the table is established once and kept");
    assert!(
        spans.len() >= scene.tags.len() - 1,
        "tracks {}",
        spans.len()
    );
    // What is left is the blended table's own noise (about 2 mm at the board's far side;
    // 26 mm when every third frame replaced it).
    assert!(worst < 3.0, "a resting tag's pose spread over {worst} mm");
    assert_eq!(in_hand, 0, "a resting tag reported in hand");
}

/// Black-box tuning game 56 again (dim light, 830 mm head-on, board tags about 30 px, blur
/// 1.2 px): the board came out 1.4 % too large, its upper-right corner at 425.9 mm of 420
/// (the same scene under indirect light: 421.1). The tags' edges sat inward: in the noisy,
/// smoothed frame the paper cells' spread failed the even-light test for most small tags, so
/// the final edges were located against each profile's own ends, the outer one in a quiet
/// zone blurred into the table. With the noise allowed for the corner was at 423.5 mm.
/// Game 58 (blur 0.6 px) went from 417.2 to 419.7 mm.
///
/// The plane's tilt is checked frame by frame too: through the tag centres alone it was off
/// by a median 3.6 and 2.3 degrees in these two games (single-view depths of 30 px tags),
/// which moved the far board corners by millimetres from frame to frame; refined on the
/// tags' outlines, under 2 degrees. What is left of the scale error in game 56 (1.2 %, the
/// upper-right corner at 425 mm) is the distance: the dim, blurred tags' edges sit a few
/// tenths of a pixel inward, so every tag looks 1-2 % small and the table as far.
#[test]
fn a_dim_board_seen_head_on_from_far_keeps_its_scale() {
    for (seed, tol) in [(56u64, 5.5f64), (58, 2.1)] {
        let mut scene = Scene::board_default(Scenario::Dim);
        let domain = trax_sim::Domain::default();
        scene.camera = domain.lens(seed, 640, 480);
        scene.placement.height_mm = 830.0;
        scene.placement.tilt_deg = 0.0;
        domain.light_scene(seed, &mut scene);
        let mut renderer = Renderer::new(640, 480).expect("renderer");
        let size = scene.tags[0].size_mm as f32;
        let mut p = pipeline(640, 480, camera_model(&scene), size);
        let (mut ur, mut tilt) = (Vec::new(), Vec::new());
        for k in 0..30u64 {
            let truth = renderer.render(&scene, k + 1).expect("frame");
            let view = GrayView::grey(renderer.pixels(), 640, 480).expect("view");
            let r = p.process(&view, k * 33_333).expect("frame");
            if let Some(t) = &r.table {
                ur.push(t.corners_mm[1][0] as f64);
            }
            // This frame's own estimate's tilt against the truth (the table's normal is
            // minus every flat tag's z axis).
            let dets: Vec<_> = r.detections().iter().map(|d| d.detection).collect();
            let (_, est) = trax_tracker::pipeline::measure_detections(
                &camera_model(&scene),
                size,
                &trax_tracker::table::Roles::default(),
                &dets,
            );
            if let (Ok(t), Some(tag)) = (est, truth.tags.first()) {
                let n = t.normal();
                let c: f64 = (0..3).map(|i| -(n[i] as f64) * tag.r[i][2]).sum();
                tilt.push(c.clamp(-1.0, 1.0).acos().to_degrees());
            }
        }
        assert!(
            ur.len() >= 25,
            "game {seed}: {} tables in 30 frames",
            ur.len()
        );
        let x = median(&mut ur);
        let tilt_med = median(&mut tilt);
        eprintln!(
            "dim board head-on from 830 mm, game {seed}: upper-right corner at {x:.1} mm of {}, plane tilt off by median {tilt_med:.2} deg ({} frames)",
            BOARD_AREA_MM[0],
            tilt.len()
        );
        assert!(
            (x - BOARD_AREA_MM[0]).abs() < tol,
            "game {seed}: board upper-right corner at {x:.1} mm"
        );
        assert!(
            tilt.len() >= 25 && tilt_med < 2.0,
            "game {seed}: plane tilt off by median {tilt_med:.2} deg in {} frames",
            tilt.len()
        );
    }
}
