//! Busy tables (the textured frames of `trax_sim::textured`) and the frame budget
//! (`trax_tracker::budget`): a stage stops on its share and says so; a texture is not taken
//! for sensor noise.

mod common;

use common::eval::{model, scene, seed, Scenes, TUNE};
use trax_sim::{Renderer, Scenario, Scene};
use trax_tracker::detector::FrameStats;
use trax_tracker::{Detector, GrayView, Limits, Params};

const W: usize = 640;
const H: usize = 480;

/// Tuning frame 25 of half shadow (one of its tags is found only in a second-chance window:
/// `a_tag_whose_quiet_zone_joined_the_shaded_table_is_found_in_a_window`), rendered by the
/// returned renderer, and its lens.
fn half_shadow_25() -> (Renderer, trax_sim::Camera) {
    let s = seed(TUNE, Scenario::HalfShadow, 25);
    let (scene_25, nominal) = scene(Scenes::Randomised, Scenario::HalfShadow, s);
    let mut r = Renderer::new(W, H).expect("renderer");
    r.render(&scene_25, s).expect("render");
    (r, nominal)
}

/// Tags found in `view` with `limits` and the lens of `nominal`, the frame's stats, and the
/// border pixels the first pass traced.
fn detect(view: &GrayView, nominal: &trax_sim::Camera, limits: Limits) -> (usize, FrameStats, u32) {
    let mut det = Detector::boxed(W, H, Params::default(), limits).expect("storage");
    det.set_lens(Some(model(nominal)));
    let n = det.detect(view).expect("detect").len();
    (n, *det.stats(), det.contours().labelled() as u32)
}

/// The frame budget (`trax_tracker::budget`): with no second-chance windows allowed, the tag
/// of `a_tag_whose_quiet_zone_joined_the_shaded_table_is_found_in_a_window` is not found and
/// the stats say the stage stopped on its share; with four decodes, the first pass of a
/// 16-tag frame reads at most four tags and says so.
#[test]
fn a_stage_stops_on_its_share_of_the_frame_budget_and_says_so() {
    let (mut r, nominal) = half_shadow_25();
    let view = GrayView::grey(r.pixels(), W, H).expect("view");
    let (all, full, _) = detect(&view, &nominal, Limits::default());
    assert!(full.rescued >= 1 && !full.spent.stopped.windows, "{full:?}");
    assert!(full.spent.window_pixels <= Limits::default().budget.window_pixels);
    let mut none = Limits::default();
    none.budget.windows = 0;
    let (n, st, _) = detect(&view, &nominal, none);
    assert_eq!((st.spent.windows, st.rescued), (0, 0), "{st:?}");
    assert!(
        st.spent.stopped.windows && st.windows_skipped >= 1,
        "{st:?}"
    );
    assert_eq!(n, all - full.rescued as usize);

    let scene = Scene::random(7, Scenario::Indirect, 16, W, H).expect("scene");
    r.render(&scene, 7).expect("render");
    let view = GrayView::grey(r.pixels(), W, H).expect("view");
    let mut four = Limits::default();
    four.budget.decodes = 4;
    let mut det = Detector::boxed(W, H, Params::default(), four).expect("storage");
    let n = det.detect(&view).expect("detect").len();
    let st = det.stats();
    assert_eq!(st.spent.decodes, 4, "{st:?}");
    assert!(
        n <= 4 + st.rescued as usize + st.partial as usize,
        "{n} tags: {st:?}"
    );
    assert!(st.spent.stopped.decodes, "{st:?}");
}

/// The frame's border pixels (`Budget::border_pixels`) bound the first pass and the
/// second-chance windows together: the windows trace what the first pass left. On the frame
/// of the test above, a share exactly the first pass's border pixels leaves the windows
/// nothing (the tag they find is lost, and the stats say the stage stopped), and one that
/// covers what the windows traced with the default shares changes nothing.
#[test]
fn the_windows_trace_what_the_first_pass_left_of_the_frames_border_pixels() {
    let (r, nominal) = half_shadow_25();
    let view = GrayView::grey(r.pixels(), W, H).expect("view");
    let (all, full, first_pass) = detect(&view, &nominal, Limits::default());
    assert!(
        full.rescued >= 1 && full.spent.window_border_pixels > 0,
        "{full:?}"
    );
    assert!(
        first_pass + full.spent.window_border_pixels <= Limits::default().budget.border_pixels,
        "the default share binds on this plain frame: {first_pass} + {full:?}"
    );
    let mut spent = Limits::default();
    spent.budget.border_pixels = first_pass;
    let (n, st, _) = detect(&view, &nominal, spent);
    assert_eq!(
        (st.spent.windows, st.spent.window_border_pixels, st.rescued),
        (0, 0, 0),
        "{st:?}"
    );
    assert!(st.spent.stopped.windows, "{st:?}");
    assert_eq!(n, all - full.rescued as usize);
    let mut enough = Limits::default();
    enough.budget.border_pixels = first_pass + full.spent.window_border_pixels;
    let (n, st, _) = detect(&view, &nominal, enough);
    assert_eq!((n, st.spent, st.rescued), (all, full.spent, full.rescued));
}

/// A check tablecloth (tuning frame 9 of the textured set's indirect light, `eval --
/// textured`): its 8 x 8 tiles all spread as wide as a noisy frame's, and a noise range
/// taken from them raised the threshold's contrast floor until the tags' borders broke (3 of
/// 13 found). The noise range the pixel differences allow keeps the floor down.
#[test]
fn a_check_tablecloth_is_not_taken_for_sensor_noise() {
    use trax_sim::textured::{self, TexturedSet};
    let s = textured::seed(TexturedSet::Tuning, Scenario::Indirect, 9);
    let (scene, nominal) = textured::scene(Scenario::Indirect, s).expect("scene");
    let mut r = Renderer::new(textured::WIDTH, textured::HEIGHT).expect("renderer");
    let truth = r.render(&scene, s).expect("render");
    let view = GrayView::grey(r.pixels(), textured::WIDTH, textured::HEIGHT).expect("view");
    let mut det = Detector::boxed(
        textured::WIDTH,
        textured::HEIGHT,
        Params::default(),
        Limits::default(),
    )
    .expect("storage");
    det.set_lens(Some(model(&nominal)));
    let found = det.detect(&view).expect("detect").to_vec();
    let st = det.stats();
    assert!(
        st.noise <= 30,
        "noise range {} on a clean frame: {st:?}",
        st.noise
    );
    let right = found
        .iter()
        .filter(|d| {
            let c = d.corners.iter().fold([0.0f64; 2], |a, p| {
                [a[0] + p[0] as f64 / 4.0, a[1] + p[1] as f64 / 4.0]
            });
            truth.tags.iter().any(|t| {
                let tc = t
                    .corners
                    .iter()
                    .fold([0.0; 2], |a, p| [a[0] + p[0] / 4.0, a[1] + p[1] / 4.0]);
                t.id == d.id && (tc[0] - c[0]).hypot(tc[1] - c[1]) < 3.0
            })
        })
        .count();
    assert_eq!(right, found.len(), "every detection a true tag");
    assert!(right >= 12, "{right} of {} tags", truth.tags.len());
}

/// Step 6 (tags found from their interiors) stops on its share: on a dark tablecloth (tuning
/// frame 1 of the textured set's dark_background light, whose holes fill the default share
/// of six looks and more), two allowed are two taken and the stats say the stage stopped, 32
/// allowed take more than six, none allowed is none taken.
#[test]
fn the_interiors_stop_on_their_share_of_the_frame_budget() {
    use trax_sim::textured::{self, TexturedSet};
    let s = textured::seed(TexturedSet::Tuning, Scenario::DarkBackground, 1);
    let (scene, nominal) = textured::scene(Scenario::DarkBackground, s).expect("scene");
    let mut r = Renderer::new(textured::WIDTH, textured::HEIGHT).expect("renderer");
    r.render(&scene, s).expect("render");
    let view = GrayView::grey(r.pixels(), textured::WIDTH, textured::HEIGHT).expect("view");
    let (_, full, _) = detect(&view, &nominal, Limits::default());
    let share = Limits::default().budget.interiors;
    assert_eq!(full.spent.interiors, share, "{full:?}");
    assert!(full.spent.stopped.interiors, "{full:?}");
    let mut two = Limits::default();
    two.budget.interiors = 2;
    let (_, st, _) = detect(&view, &nominal, two);
    assert_eq!(st.spent.interiors, 2, "{st:?}");
    assert!(st.spent.stopped.interiors, "{st:?}");
    let mut more = Limits::default();
    more.budget.interiors = 32;
    let (_, st, _) = detect(&view, &nominal, more);
    assert!(st.spent.interiors > share, "{st:?}");
    let mut none = Limits::default();
    none.budget.interiors = 0;
    let (_, st, _) = detect(&view, &nominal, none);
    assert_eq!(st.spent.interiors, 0, "{st:?}");
}

/// The holes of one tag that no read takes are looked at once: on the half-shadow benchmark
/// frame (seed 7) a tag across a hard shadow edge is read neither whole nor through a cover,
/// and its interior shows as two holes; the second lies inside the quad the first gave, so
/// step 6 looks at one of them (it looked at both, for the same quad, before it kept the
/// quads it read in vain).
#[test]
fn the_holes_of_one_unread_tag_are_looked_at_once() {
    let scene = Scene::random(7, Scenario::HalfShadow, 16, W, H).expect("scene");
    let mut r = Renderer::new(W, H).expect("renderer");
    r.render(&scene, 7).expect("render");
    let view = GrayView::grey(r.pixels(), W, H).expect("view");
    let mut det = Detector::boxed(W, H, Params::default(), Limits::default()).expect("storage");
    let n = det.detect(&view).expect("detect").len();
    let st = *det.stats();
    assert_eq!((n, st.spent.interiors), (15, 1), "{st:?}");
}
