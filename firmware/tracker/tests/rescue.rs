//! The second chance (issue 12): a tag whose thin quiet zone broke in the frame's threshold,
//! so that its border joined the shaded table, is found in a window thresholded against its
//! own local mean, with accurate corners; a clean frame opens no window; tags a shadow edge
//! crosses are read pair by pair.

mod common;

use common::eval::{model, scene, seed, Scenes, TUNE};
use trax_sim::{Renderer, Scenario, Scene};
use trax_tracker::detector::FrameStats;
use trax_tracker::{Detection, Detector, GrayView, Limits, Params};

const W: usize = 640;
const H: usize = 480;

/// Tuning frame `frame` of the hard shadow edge, rendered and detected with the nominal lens:
/// the truth, the detections and the frame's stats.
fn half_shadow_frame(frame: u64) -> (trax_sim::FrameTruth, Vec<Detection>, FrameStats) {
    let s = seed(TUNE, Scenario::HalfShadow, frame);
    let (scene, nominal) = scene(Scenes::Randomised, Scenario::HalfShadow, s);
    let mut r = Renderer::new(W, H).expect("renderer");
    let truth = r.render(&scene, s).expect("render");
    let view = GrayView::grey(r.pixels(), W, H).expect("view");
    let mut det = Detector::boxed(W, H, Params::default(), Limits::default()).expect("storage");
    det.set_lens(Some(model(&nominal)));
    let found = det.detect(&view).expect("detect").to_vec();
    (truth, found, *det.stats())
}

#[test]
fn a_tag_whose_quiet_zone_joined_the_shaded_table_is_found_in_a_window() {
    // Tuning frame 25 of the hard shadow edge: tag 2 at (427, 427) straddles the edge and
    // has no closed border in the frame's threshold.
    let (truth, found, stats) = half_shadow_frame(25);
    assert!(stats.spent.windows >= 1 && stats.rescued >= 1, "{stats:?}");
    let first_pass = found.len() - stats.rescued as usize;
    let t = truth
        .tags
        .iter()
        .find(|t| {
            let c = t
                .corners
                .iter()
                .fold([0.0; 2], |a, c| [a[0] + c[0], a[1] + c[1]]);
            t.id == 2 && (c[0] / 4.0 - 427.0).abs() < 5.0 && (c[1] / 4.0 - 427.0).abs() < 5.0
        })
        .expect("tag 2 at (427, 427)");
    let d = found[first_pass..]
        .iter()
        .find(|d| d.id == 2)
        .expect("tag 2 found in a second-chance window");
    for k in 0..4 {
        let e = (d.corners[k][0] as f64 - t.corners[k][0])
            .hypot(d.corners[k][1] as f64 - t.corners[k][1]);
        assert!(e < 0.5, "corner {k} is {e:.2} px off");
    }
    // Every detection is a true tag with its own ID.
    for d in &found {
        assert!(truth.tags.iter().any(|t| t.id == d.id), "{d:?}");
    }
}

#[test]
fn a_clean_frame_opens_no_window() {
    // The benchmark frame: 16 tags in indirect light, all found in the first pass.
    let scene = Scene::random(7, Scenario::Indirect, 16, W, H).expect("scene");
    let mut r = Renderer::new(W, H).expect("renderer");
    r.render(&scene, 7).expect("render");
    let view = GrayView::grey(r.pixels(), W, H).expect("view");
    let mut det = Detector::boxed(W, H, Params::default(), Limits::default()).expect("storage");
    assert_eq!(det.detect(&view).expect("detect").len(), 16);
    assert_eq!((det.stats().spent.windows, det.stats().rescued), (0, 0));
}

/// Tags that a hard shadow edge crosses (tuning frames of `half_shadow`): the level planes
/// cannot follow the step, so the border is read pair by pair (issue 12). Each is found, with
/// its corners within 0.5 px, and nothing else is reported.
#[test]
fn tags_across_a_shadow_edge_are_read_pair_by_pair() {
    for (frame, id, at) in [
        (32, 12, [165.0, 324.0]),
        (82, 11, [349.0, 241.0]),
        (92, 6, [285.0, 337.0]),
    ] {
        let (truth, found, _) = half_shadow_frame(frame);
        let centre = trax_model::tag::centre::<f64>;
        let t = truth
            .tags
            .iter()
            .find(|t| {
                let c = centre(&t.corners);
                t.id == id && (c[0] - at[0]).abs() < 5.0 && (c[1] - at[1]).abs() < 5.0
            })
            .unwrap_or_else(|| panic!("frame {frame}: tag {id} at {at:?}"));
        let d = found
            .iter()
            .find(|d| {
                let c = centre(&d.corners.map(|c| [c[0] as f64, c[1] as f64]));
                d.id == id && (c[0] - at[0]).abs() < 5.0 && (c[1] - at[1]).abs() < 5.0
            })
            .unwrap_or_else(|| panic!("frame {frame}: tag {id} across the edge not found"));
        for k in 0..4 {
            let e = (d.corners[k][0] as f64 - t.corners[k][0])
                .hypot(d.corners[k][1] as f64 - t.corners[k][1]);
            assert!(
                e < 0.5,
                "frame {frame} tag {id}: corner {k} is {e:.2} px off"
            );
        }
        for d in &found {
            assert!(truth.tags.iter().any(|t| t.id == d.id), "{d:?}");
        }
    }
}

/// Cover tuning frame 11 of the hard shadow edge: tag 8 has a cover over one corner, which
/// joins its border to the table in the frame's threshold (neither a bitten border nor a
/// broken ring of its own for step 4) and to the cover's outline in the window's. The
/// window's border fits no quad; read through the cover as a bitten quad it gives the tag,
/// with its hidden corner where its sides meet. Without windows step 6 finds it from its
/// interior ([`trax_tracker::interior`]); without either the tag is not found.
#[test]
fn a_covered_tag_whose_border_joined_the_table_is_read_through_its_cover_in_a_window() {
    let domain = trax_sim::Domain::default();
    let s = common::cover::cover_seed(common::cover::CoverSet::Tuning, Scenario::HalfShadow, 11);
    let frame = trax_sim::cover::partial_cover_scene(&domain, s, Scenario::HalfShadow, W, H)
        .expect("scene");
    let nominal = domain.nominal_camera(&frame.scene, s);
    let mut r = Renderer::new(W, H).expect("renderer");
    let truth = r.render(&frame.scene, s).expect("render");
    let view = GrayView::grey(r.pixels(), W, H).expect("view");
    let detect = |limits: Limits| {
        let mut det = Detector::boxed(W, H, Params::default(), limits).expect("storage");
        det.set_lens(Some(nominal.model()));
        let found = det.detect(&view).expect("detect").to_vec();
        (found, *det.stats())
    };
    let (found, stats) = detect(Limits::default());
    let t = truth.tags.iter().find(|t| t.id == 8).expect("tag 8");
    let d = found
        .iter()
        .find(|d| d.id == 8)
        .expect("tag 8 read through its cover");
    assert!(d.hidden_corners != 0, "tag 8 read as if uncovered: {d:?}");
    assert!(stats.spent.windows >= 1 && stats.partial >= 1, "{stats:?}");
    for k in 0..4 {
        let e = (d.corners[k][0] as f64 - t.corners[k][0])
            .hypot(d.corners[k][1] as f64 - t.corners[k][1]);
        assert!(
            e < 2.0,
            "corner {k} is {e:.2} px off (hidden {:04b})",
            d.hidden_corners
        );
    }
    for d in &found {
        assert!(truth.tags.iter().any(|t| t.id == d.id), "{d:?}");
    }
    let mut no_windows = Limits::default();
    no_windows.budget.windows = 0;
    let (interior_only, st) = detect(no_windows);
    assert!(
        interior_only.iter().any(|d| d.id == 8) && st.spent.interiors >= 1,
        "tag 8 not found from its interior without a window: {st:?}"
    );
    no_windows.budget.interiors = 0;
    let (without, _) = detect(no_windows);
    assert!(
        without.iter().all(|d| d.id != 8),
        "tag 8 found without a window or its interior"
    );
}
