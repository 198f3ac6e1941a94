//! Detection quality against the simulator's ground truth, on two kinds of scenes and two
//! sets of seeds (see `common/eval.rs`):
//!
//! - the reference simulator on the seeds the parameters were tuned on (issue 3's targets);
//! - domain-randomised scenes (tone curve, black level, MJPEG blocks, gloss, lens known to
//!   1-2 %, auto exposure, dim-room noise, defocus) on held-out seeds, never used for tuning.
//!
//! Counted per scenario: tags found among those fully visible and not washed out (contrast
//! of 10 grey levels or more), misidentified tags, tags read rotated (right ID, corners in another
//! order), false positives, and the RMS corner error in pixels.

mod common;

use common::eval::{evaluate, Scenes, Score, HELD_OUT, TUNE};
use trax_model::tag::centre as quad_centre;
use trax_sim::{Domain, Renderer, Scenario, Scene};
use trax_testkit::num::dist;
use trax_tracker::{Detector, GrayView, Limits, Params};

fn table(
    kind: Scenes,
    set: common::eval::SeedSet,
    frames: u64,
) -> (Vec<(Scenario, Score)>, Score, String) {
    let mut total = Score::default();
    let mut rows = Vec::new();
    let mut report = String::new();
    for s in Scenario::ALL {
        let sc = evaluate(kind, s, set, frames, Params::default(), true);
        report += &sc.row(s.name());
        report.push('\n');
        total.add(&sc);
        rows.push((s, sc));
    }
    report += &total.row("all");
    report.push('\n');
    println!("{report}");
    (rows, total, report)
}

/// Issue 3's targets on the reference simulator: >= 0.98 overall and >= 0.95 in every
/// scenario, no misidentified or rotated tag, no false positive, corner RMSE <= 0.25 px.
#[test]
fn reference_scenes_meet_the_detection_targets() {
    let (rows, total, report) = table(Scenes::Reference, TUNE, 6);
    for (s, sc) in &rows {
        assert!(
            sc.rate() >= 0.95,
            "{}: detection {:.3}\n{report}",
            s.name(),
            sc.rate()
        );
    }
    assert!(total.rate() >= 0.98, "overall detection\n{report}");
    assert_eq!(total.wrong_id + total.rotated, 0, "wrong answers\n{report}");
    assert_eq!(total.false_pos, 0, "false positives\n{report}");
    assert!(total.rmse() <= 0.25, "corner rmse\n{report}");
}

/// Held-out randomised scenes: what the box does on cameras and rooms it was not tuned on.
/// On these 12 frames a scenario (1152 tags) the detector finds 0.960 (indirect 1.000, dim
/// 0.901, the rest 0.953-0.974) with 0.262 px corner error and never a wrong answer (it
/// found 0.946, dim 0.870, before the second-chance windows); the bounds hold that level. The targets (0.98 overall, 0.95 each, 0.25 px) are met
/// on the reference scenes above but not yet here: dim rooms and hard shadows are the gap.
#[test]
fn held_out_randomised_scenes_are_detected_without_wrong_answers() {
    let (rows, total, report) = table(Scenes::Randomised, HELD_OUT, 12);
    for (s, sc) in &rows {
        assert!(
            sc.rate() >= if *s == Scenario::Dim { 0.88 } else { 0.94 },
            "{}: detection {:.3}\n{report}",
            s.name(),
            sc.rate()
        );
    }
    assert!(total.rate() >= 0.95, "overall detection\n{report}");
    assert_eq!(total.wrong_id, 0, "misidentified tags\n{report}");
    assert_eq!(total.rotated, 0, "tags read rotated\n{report}");
    assert_eq!(total.false_pos, 0, "false positives\n{report}");
    assert!(total.rmse() <= 0.3, "corner rmse\n{report}");
    // Every wrong answer is worse than a miss, most of all on small tags: at least half
    // the tags judged are small (under 60 px), so that none read rotated means something.
    assert!(
        total.small * 2 >= total.eligible,
        "too few small tags to judge: {} of {}",
        total.small,
        total.eligible
    );
    assert_eq!(total.small_rotated, 0, "small tags read rotated\n{report}");
}

/// A wide-angle webcam (k1 = -0.3) through the detector: with the (nominal, 1.5 % off) lens
/// the edge points are straightened before the fit, and the corners come out nearly as
/// accurate as through a rectilinear lens; without it the bowed sides cost accuracy.
#[test]
fn wide_angle_lens_corners_are_as_accurate_as_rectilinear_ones() {
    let (w, h) = (640, 480);
    let mut renderer = Renderer::new(w, h).unwrap();
    let run = |k1: f64, lens: bool, renderer: &mut Renderer| {
        let mut d = Domain {
            k1: [k1, k1],
            defocus_px: [0.4, 0.4],
            jpeg_chance: 0.0,
            gloss_chance: 0.0,
            ..Domain::default()
        };
        d.calibration_error = 0.015;
        let mut det =
            Detector::boxed(w, h, Params::default(), Limits::default()).expect("tracker storage");
        let mut score = Score::default();
        for k in 0..6u64 {
            let seed = 77_001 + 13 * k;
            let mut scene = d.scene(seed, Scenario::Indirect, 16, w, h).unwrap();
            scene.response = trax_sim::Response::default();
            let nominal = d.nominal_camera(&scene, seed);
            det.set_lens(lens.then(|| common::eval::model(&nominal)));
            let truth = renderer.render(&scene, seed).unwrap();
            let view = GrayView::grey(renderer.pixels(), w, h).unwrap();
            score.eligible += truth
                .tags
                .iter()
                .filter(|t| t.visible >= 0.999 && t.contrast >= 10.0)
                .count();
            for d in det.detect(&view).unwrap() {
                let Some(t) = truth.tags.iter().find(|t| {
                    t.id == d.id
                        && (t.corners[0][0] - d.corners[0][0] as f64).abs() < 5.0
                        && (t.corners[0][1] - d.corners[0][1] as f64).abs() < 5.0
                }) else {
                    continue;
                };
                for c in 0..4 {
                    let dx = t.corners[c][0] - d.corners[c][0] as f64;
                    let dy = t.corners[c][1] - d.corners[c][1] as f64;
                    score.sq_err += dx * dx + dy * dy;
                    score.corners += 1;
                }
            }
        }
        score
    };
    let wide = run(-0.3, true, &mut renderer);
    let wide_raw = run(-0.3, false, &mut renderer);
    let flat = run(0.0, true, &mut renderer);
    let msg = format!(
        "k1 -0.3 with lens {:.3} px ({} corners), without {:.3} px, rectilinear {:.3} px",
        wide.rmse(),
        wide.corners,
        wide_raw.rmse(),
        flat.rmse()
    );
    println!("{msg}");
    // The error is measured on the corners of nine in ten of the tags in view or more.
    assert!(wide.corners * 10 >= 4 * wide.eligible * 9, "{msg}");
    assert!(wide.rmse() <= 0.85 * wide_raw.rmse(), "{msg}");
    assert!(
        wide.rmse() <= 1.3 * flat.rmse() && wide.rmse() <= 0.25,
        "{msg}"
    );
}

#[test]
fn tag_free_textured_frames_give_no_detections() {
    let (w, h) = (640, 480);
    let mut renderer = Renderer::new(w, h).unwrap();
    let mut det =
        Detector::boxed(w, h, Params::default(), Limits::default()).expect("tracker storage");
    let mut false_pos = 0;
    let mut frames = 0;
    for s in Scenario::ALL {
        for k in 0..4u64 {
            let seed = 77 + k * 31 + s as u64 * 1009;
            let mut scene = if k % 2 == 0 {
                Scene::random(seed, s, 4, w, h).unwrap()
            } else {
                Domain::default().scene(seed, s, 4, w, h).unwrap()
            };
            scene.tags.clear();
            renderer.render(&scene, seed).unwrap();
            let view = GrayView::grey(renderer.pixels(), w, h).unwrap();
            false_pos += det.detect(&view).unwrap().len();
            frames += 1;
        }
    }
    assert_eq!(
        false_pos, 0,
        "{false_pos} false detections on {frames} tag-free frames"
    );
}

/// Small tags of the codes that read alike turned (4, 7, 8, 10, 11, 12), where a paper cell
/// beside a thin border brightens the slot line of the opposite side too: their slot alone
/// must orient them, and does, clearly enough to read most of them and never turned.
#[test]
fn small_tags_whose_code_reads_alike_turned_are_oriented_by_their_slot() {
    const ALIKE: [u16; 6] = [4, 7, 8, 10, 11, 12];
    let (w, h) = (640, 480);
    let mut renderer = Renderer::new(w, h).unwrap();
    let mut det =
        Detector::boxed(w, h, Params::default(), Limits::default()).expect("tracker storage");
    let (mut small, mut found, mut turned, mut eligible) = (0usize, 0usize, 0usize, 0usize);
    for k in 0..120u64 {
        let seed = 5_100_007 + 7_919 * k;
        let s = Scenario::ALL[k as usize % Scenario::ALL.len()];
        let (mut scene, nominal) = common::eval::scene(Scenes::Randomised, s, seed);
        for (i, t) in scene.tags.iter_mut().enumerate() {
            t.id = ALIKE[i % ALIKE.len()];
        }
        det.set_lens(Some(common::eval::model(&nominal)));
        let truth = renderer.render(&scene, seed).unwrap();
        let view = GrayView::grey(renderer.pixels(), w, h).unwrap();
        let dets = det.detect(&view).unwrap();
        for t in &truth.tags {
            let side = dist(t.corners[0], t.corners[1]);
            if t.visible < 0.999 || t.contrast < 10.0 {
                continue;
            }
            eligible += 1;
            if side >= 30.0 {
                continue;
            }
            small += 1;
            let c = quad_centre(&t.corners);
            let as_f64 =
                |d: &trax_tracker::Detection| d.corners.map(|p| [p[0] as f64, p[1] as f64]);
            let Some(d) = dets
                .iter()
                .find(|d| dist(quad_centre(&as_f64(d)), c) < 0.25 * side)
            else {
                continue;
            };
            let first = dist(as_f64(d)[0], t.corners[0]);
            if d.id != t.id || first > side / 3.0 {
                turned += 1;
            } else {
                found += 1;
            }
        }
    }
    let msg = format!("{small} small tags: {found} read, {turned} turned or misread");
    println!("{msg}");
    // One tag judged in twenty or more is small enough (under 30 px) to read alike turned.
    assert!(small * 20 >= eligible, "{msg}");
    assert_eq!(turned, 0, "{msg}");
    assert!(found * 100 >= small * 85, "{msg}");
}

/// Black-box game 104: a dim room darker than the tuned ones (paper at grey 25, noise 4)
/// put a far tag at a measured contrast of 8 with cells 0.19 clear of the midpoint; the
/// faint rule (down to 0.6 of the contrast limit, cells 0.25 clear) refused it every frame.
/// Faint tags are read down to half the limit when their code reads exactly with every cell
/// 0.15 clear. The reference is the same 48 held-out frames (rooms with paper at grey 18-30)
/// read with the contrast limit halved, so that every tag the faint rule weighs is read
/// unchecked: of the 137 faint tags that reading finds, the rule reads 136 and never a wrong
/// one (the old rule read 131, 95.6 %, below the bound); overall the detector finds 517 tags
/// to the reference's 518 (without the faint rule, 383).
#[test]
fn faint_tags_in_a_room_darker_than_tuned_are_read_when_every_cell_is_clear() {
    let params = Params::default();
    let dark = |params| evaluate(Scenes::DarkRoom, Scenario::Dim, HELD_OUT, 48, params, true);
    let sc = dark(params);
    let reference = dark(Params {
        min_tag_contrast: params.min_tag_contrast / 2,
        ..params
    });
    let limit = f32::from(params.min_tag_contrast);
    let faint_ref = reference.contrasts.iter().filter(|&&c| c < limit).count();
    let report = format!(
        "{}\n{}\nfaint tags: {} read of the {faint_ref} the halved limit reads",
        sc.row("darker dim"),
        reference.row("limit halved"),
        sc.faint
    );
    println!("{report}");
    // The frames are what the test says: most tags judged, a tenth or more of them faint.
    assert!(
        sc.eligible * 2 >= sc.rendered,
        "too few tags to judge\n{report}"
    );
    assert!(
        faint_ref * 10 >= sc.eligible,
        "too few faint tags to judge\n{report}"
    );
    assert!(
        sc.faint * 100 >= faint_ref * 97,
        "faint tags read\n{report}"
    );
    assert!(
        sc.found * 100 >= reference.found * 97,
        "detection\n{report}"
    );
    assert_eq!(sc.wrong_id, 0, "misidentified tags\n{report}");
    assert_eq!(sc.rotated, 0, "tags read rotated\n{report}");
    assert_eq!(sc.false_pos, 0, "false positives\n{report}");
}

/// Blur through a tone curve unlike the assumed 2.2 gamma moves an edge located at mid level
/// toward the paper or the ink: every side of a tag out or in by the same amount, so the tag
/// reads too large or too small. The border band's inner edge moves the other way by that
/// amount, and the detector moves the sides back by it. On held-out randomised scenes (pure
/// gammas 1.8-2.6, sRGB, Rec.709, defocus 0.3-1.2 px) the mean outward error of each tag's
/// corners is near zero.
#[test]
fn tags_blurred_through_an_unknown_tone_curve_come_out_their_true_size() {
    let mut total = Score::default();
    for s in [Scenario::Indirect, Scenario::DirectSpot, Scenario::Gradient] {
        total.add(&evaluate(
            Scenes::Randomised,
            s,
            HELD_OUT,
            24,
            Params::default(),
            true,
        ));
    }
    let n = total.outward.len();
    let mean = total.outward.iter().sum::<f64>() / n as f64;
    let rms = (total.outward.iter().map(|o| o * o).sum::<f64>() / n as f64).sqrt();
    let report = format!(
        "{}\noutward error per tag: mean {mean:.3} px, rms {rms:.3} px over {n} tags",
        total.row("three scenarios")
    );
    println!("{report}");
    // The outward error is the mean over nine in ten of the tags judged or more.
    assert!(
        n * 10 >= total.eligible * 9,
        "too few tags to judge\n{report}"
    );
    // 72 frames: 0.136 px rms and 0.200 px corner RMSE; with the sides left where the mid
    // level put them, 0.177 and 0.230.
    assert!(mean.abs() <= 0.04, "{report}");
    assert!(rms <= 0.15, "{report}");
    assert!(total.rmse() <= 0.215, "{report}");
}
