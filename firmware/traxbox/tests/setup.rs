//! The set-up checks on simulator scenes: a good table passes, and each fault is named:
//! a board tag out of view, a defocused camera (blur sigma 3 px), an over-exposed frame.
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use trax_sim::{Renderer, Scenario, Scene};
use trax_tracker::detector::Detector;
use trax_tracker::params::{Limits, Params};
use trax_tracker::table::Roles;
use trax_tracker::GrayView;
use traxbox::setup::{check, BoardCorner, Problem, SeenTag, SetupReport};

/// Renders `scene` (seed `seed`), runs the detector and the set-up checks.
fn judge(scene: &Scene, seed: u64) -> SetupReport {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut renderer = Renderer::new(w, h).unwrap();
    renderer.render(scene, seed).unwrap();
    let view = GrayView::grey(renderer.pixels(), w, h).unwrap();
    let mut detector = Detector::boxed(w, h, Params::default(), Limits::default()).unwrap();
    let tags: Vec<SeenTag> = detector
        .detect(&view)
        .unwrap()
        .iter()
        .map(|d| SeenTag {
            id: d.id,
            corners: d.corners,
        })
        .collect();
    check(&view, &tags, Roles::default())
}

fn has(report: &SetupReport, pred: impl Fn(&Problem) -> bool) -> bool {
    report.problems.iter().any(pred)
}

#[test]
fn a_good_table_has_no_problem() {
    for (seed, scenario) in [(1, Scenario::Indirect), (2, Scenario::Gradient)] {
        let scene = Scene::board_default(scenario);
        let r = judge(&scene, seed);
        let blur = r.focus.blur_px.unwrap();
        println!("{scenario:?}: blur {blur:.2} px, {:?}", r.exposure);
        assert!(r.problems.is_empty(), "{:?}", r.problems);
        assert_eq!(r.board_seen, [true; 3]);
        // The scene's defocus is 0.4 px; pixel integration adds about 0.3 px.
        assert!((0.3..1.2).contains(&blur), "blur {blur}");
    }
}

#[test]
fn a_defocused_camera_is_named_with_its_blur() {
    let mut scene = Scene::board_default(Scenario::Indirect);
    scene.defocus_px = 3.0;
    let r = judge(&scene, 3);
    let blur = r
        .focus
        .blur_px
        .expect("some tags are still found at sigma 3");
    println!("defocus 3.0: blur {blur:.2} px from {} tags", r.focus.tags);
    assert!((2.2..3.6).contains(&blur), "blur {blur}");
    assert!(has(&r, |p| matches!(p, Problem::OutOfFocus { .. })));
    let text = r.problems.iter().map(|p| p.to_string()).collect::<Vec<_>>();
    assert!(text
        .iter()
        .any(|t| t.contains("out of focus") && t.contains("lens")));
}

#[test]
fn a_board_tag_out_of_view_is_named() {
    let mut scene = Scene::board_default(Scenario::Indirect);
    // The lower-right board tag slides off the table's visible part.
    let lr = scene.tags.iter_mut().find(|t| t.id == 2).unwrap();
    lr.x_mm += 400.0;
    let r = judge(&scene, 4);
    assert_eq!(r.board_seen, [true, true, false]);
    let missing: Vec<_> = r
        .problems
        .iter()
        .filter_map(|p| match p {
            Problem::BoardTagMissing { corner, id } => Some((*corner, *id)),
            _ => None,
        })
        .collect();
    assert_eq!(missing, vec![(BoardCorner::LowerRight, 2)]);
    let sentence = r
        .problems
        .iter()
        .find(|p| matches!(p, Problem::BoardTagMissing { .. }));
    let sentence = sentence.unwrap().to_string();
    assert!(sentence.contains("lower-right board tag") && sentence.contains("move the camera"));
    assert!(!has(&r, |p| matches!(p, Problem::OutOfFocus { .. })));
}

#[test]
fn an_over_exposed_frame_is_named() {
    let mut scene = Scene::board_default(Scenario::Indirect);
    // Three times the light the auto exposure would have let in: the paper clips.
    scene.lighting.gain *= 3.0;
    let r = judge(&scene, 5);
    println!("gain x3: {:?}", r.exposure);
    assert!(r.exposure.clipped_white > 0.3, "{:?}", r.exposure);
    assert!(has(&r, |p| matches!(p, Problem::OverExposed { .. })));
    assert!(!has(&r, |p| matches!(p, Problem::TooDark { .. })));
}

#[test]
fn a_blank_frame_says_no_tags_and_does_not_panic() {
    for level in [0u8, 128, 255] {
        let frame = vec![level; 640 * 480];
        let view = GrayView::grey(&frame, 640, 480).unwrap();
        let r = check(&view, &[], Roles::default());
        assert!(has(&r, |p| *p == Problem::NoTags));
        assert_eq!(r.board_seen, [false; 3]);
        assert_eq!(r.exposure.histogram.iter().sum::<u32>(), 640 * 480);
    }
}

#[test]
fn the_annotated_picture_outlines_tags_and_lists_the_problems() {
    let mut scene = Scene::board_default(Scenario::Indirect);
    scene.defocus_px = 3.0;
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut renderer = Renderer::new(w, h).unwrap();
    renderer.render(&scene, 3).unwrap();
    let view = GrayView::grey(renderer.pixels(), w, h).unwrap();
    let tags = [SeenTag {
        id: 4,
        corners: [
            [100.0, 100.0],
            [160.0, 100.0],
            [160.0, 160.0],
            [100.0, 160.0],
        ],
    }];
    let r = check(&view, &tags, Roles::default());
    let img = traxbox::setup::annotate(&view, &tags, Roles::default(), &r);
    assert_eq!(img.width(), 640);
    // The frame, then one summary line and at least one line per problem.
    assert!(img.height() >= 480 + 12 * (1 + r.problems.len() as u32));
    // The outline of a track tag is green where the frame is grey.
    assert_eq!(img.get_pixel(130, 100).0, [40, 220, 60]);
    assert_eq!(img.get_pixel(100, 100).0, [255, 60, 40]);
    let grey = img.get_pixel(300, 300).0;
    assert!(grey[0] == grey[1] && grey[1] == grey[2]);
}
