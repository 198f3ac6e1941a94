//! Detection in the cases issue 3 names: every quarter turn, tilts up to 60 degrees, tags
//! from 40 to 200 px, a corner covered by a hand, and frames of the wrong size or stride.
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use trax_sim::{Camera, CameraPlacement, Hand, Renderer, Scenario, Scene, TagPlacement};
use trax_testkit::XorShift32;
use trax_tracker::detector::DetectError;
use trax_tracker::{Detection, Detector, GrayView, Limits, Params, ViewError};

const W: usize = 640;
const H: usize = 480;

fn scene(height_mm: f64, tilt_deg: f64) -> Scene {
    let placement = CameraPlacement {
        height_mm,
        tilt_deg,
        target_mm: [0.0, 0.0],
        yaw_deg: 0.0,
    };
    let mut s = Scene::new(Camera::default_640x480(), placement, Scenario::Indirect);
    s.defocus_px = 0.5;
    s
}

/// Renders `scene`, detects, and returns (truth, detections).
fn run(scene: &Scene, seed: u64) -> (trax_sim::FrameTruth, Vec<Detection>) {
    let mut r = Renderer::new(W, H).unwrap();
    let truth = r.render(scene, seed).unwrap();
    let view = GrayView::grey(r.pixels(), W, H).unwrap();
    let mut det =
        Detector::boxed(W, H, Params::default(), Limits::default()).expect("tracker storage");
    let found = det.detect(&view).unwrap().to_vec();
    (truth, found)
}

/// Largest corner error (px) of the detection of `id`, or `None` when it was not found.
/// Panics when any detection carries an ID that is not in the scene.
fn corner_error(truth: &trax_sim::FrameTruth, found: &[Detection], id: u16) -> Option<f64> {
    for d in found {
        assert!(
            truth.tags.iter().any(|t| t.id == d.id),
            "detected id {} which is not in the scene",
            d.id
        );
    }
    let t = truth.tags.iter().find(|t| t.id == id)?;
    let d = found.iter().find(|d| d.id == id)?;
    Some(worst_corner(d, &t.corners))
}

/// Largest distance (px) of a corner of `d` from the same corner of `truth`.
fn worst_corner(d: &Detection, truth: &[[f64; 2]; 4]) -> f64 {
    (0..4)
        .map(|i| (d.corners[i][0] as f64 - truth[i][0]).hypot(d.corners[i][1] as f64 - truth[i][1]))
        .fold(0.0f64, f64::max)
}

/// Renders partial-cover frame `seed` under `scenario` (`trax_sim::partial_cover_scene`, as
/// `cover_eval` does) and detects its tags with the frame's nominal lens: the truth and the
/// detections.
fn detect_cover_frame(
    det: &mut Detector,
    r: &mut Renderer,
    scenario: Scenario,
    seed: u64,
) -> (trax_sim::FrameTruth, Vec<Detection>) {
    let domain = trax_sim::Domain::default();
    let frame = trax_sim::partial_cover_scene(&domain, seed, scenario, W, H).unwrap();
    det.set_lens(Some(domain.nominal_camera(&frame.scene, seed).model()));
    let truth = r.render(&frame.scene, seed).unwrap();
    let view = GrayView::grey(r.pixels(), W, H).unwrap();
    let found = det.detect(&view).unwrap().to_vec();
    (truth, found)
}

/// The worst corner error of `d` against the true tag of its ID nearest it (by corner 0: a
/// scene may hold twins); panics when the ID is not in the scene.
fn nearest_twin_error(d: &Detection, truth: &trax_sim::FrameTruth, seed: u64) -> f64 {
    let near = |t: &&trax_sim::TagTruth| {
        (t.corners[0][0] - d.corners[0][0] as f64).hypot(t.corners[0][1] - d.corners[0][1] as f64)
    };
    let t = truth
        .tags
        .iter()
        .filter(|t| t.id == d.id)
        .min_by(|a, b| near(a).total_cmp(&near(b)))
        .unwrap_or_else(|| panic!("seed {seed}: ID {} is not in the scene", d.id));
    worst_corner(d, &t.corners)
}

#[test]
fn every_quarter_turn_is_read_with_the_right_id_and_corner_order() {
    for id in [0u16, 5, 12] {
        for turn in 0..4 {
            let mut s = scene(500.0, 0.0);
            s.tags
                .push(TagPlacement::new(id, 10.0, -5.0, 90.0 * turn as f64 + 7.0));
            let (truth, found) = run(&s, 3 + turn);
            let e = corner_error(&truth, &found, id)
                .unwrap_or_else(|| panic!("id {id} turned {} deg not found", 90 * turn));
            // Corner order follows the slot: a wrong order would be tens of pixels off.
            assert!(e < 0.6, "id {id} turn {turn}: corner error {e:.2} px");
        }
    }
}

#[test]
fn tilts_up_to_sixty_degrees_are_found() {
    for tilt in [0.0, 20.0, 40.0, 60.0] {
        let mut s = scene(450.0, 0.0);
        // Tilt the tag itself (held in a hand) about its x axis, lifted off the table.
        let mut t = TagPlacement::new(7, 0.0, 0.0, 15.0);
        t.tilt_deg = tilt;
        t.lift_mm = 40.0;
        s.tags.push(t);
        let (truth, found) = run(&s, 11);
        if std::env::var("DUMP").is_ok() {
            let mut r = Renderer::new(W, H).unwrap();
            r.render(&s, 11).unwrap();
            let img = image::GrayImage::from_raw(W as u32, H as u32, r.pixels().to_vec()).unwrap();
            img.save(format!("/tmp/tilt{tilt}.png")).unwrap();
        }
        let e = corner_error(&truth, &found, 7)
            .unwrap_or_else(|| panic!("tag tilted {tilt} deg not found"));
        assert!(e < 0.8, "tilt {tilt}: corner error {e:.2} px");
    }
}

#[test]
fn tags_from_40_to_200_px_are_found() {
    // fx = 560: a 50 mm tag at 700 mm is 40 px; a 125 mm tag at 350 mm is 200 px.
    for (height, size) in [
        (700.0, 50.0),
        (500.0, 50.0),
        (350.0, 60.0),
        (350.0, 100.0),
        (350.0, 125.0),
    ] {
        let mut s = scene(height, 0.0);
        let mut t = TagPlacement::new(9, 0.0, 0.0, 30.0);
        t.size_mm = size;
        s.tags.push(t);
        let (truth, found) = run(&s, 5);
        let side = {
            let c = &truth.tags[0].corners;
            (c[0][0] - c[1][0]).hypot(c[0][1] - c[1][1])
        };
        let e =
            corner_error(&truth, &found, 9).unwrap_or_else(|| panic!("{side:.0} px tag not found"));
        assert!(e < 0.6, "{side:.0} px tag: corner error {e:.2} px");
    }
}

#[test]
fn a_covered_corner_is_never_reported_wrongly() {
    // A hand's fingers over one corner of each tag, at several depths of cover.
    let mut wrong = 0;
    let mut reported = 0;
    for (k, reach) in [10.0, 18.0, 26.0, 34.0].iter().enumerate() {
        let mut s = scene(500.0, 10.0);
        s.tags.push(TagPlacement::new(4, 0.0, 0.0, 0.0));
        // Fingers point at the tag's upper-right corner from up and to the right.
        let mut hand = Hand::new(25.0 + 60.0 + reach * 0.0, 25.0 + 60.0, 225.0);
        hand.x_mm = 25.0 + 70.0 - reach;
        hand.y_mm = 25.0 + 70.0 - reach;
        s.hands.push(hand);
        let (truth, found) = run(&s, 20 + k as u64);
        assert!(
            truth.tags[0].visible < 1.0,
            "the hand must cover part of the tag"
        );
        for d in &found {
            reported += 1;
            let e = corner_error(&truth, &found, d.id).unwrap_or(f64::MAX);
            if d.id != 4 || e > 1.5 {
                wrong += 1;
            }
        }
    }
    assert_eq!(
        wrong, 0,
        "{wrong} of {reported} reports of covered tags were wrong"
    );
}

#[test]
fn frames_of_the_wrong_size_or_stride_are_clear_errors() {
    let buf = vec![128u8; W * H];
    let mut det =
        Detector::boxed(W, H, Params::default(), Limits::default()).expect("tracker storage");
    let small = GrayView::grey(&buf, 320, 240).unwrap();
    match det.detect(&small) {
        Err(DetectError::WrongSize { expected, got }) => {
            assert_eq!((expected, got), ((W, H), (320, 240)));
        }
        other => panic!("expected WrongSize, got {other:?}"),
    }
    let msg = DetectError::WrongSize {
        expected: (W, H),
        got: (320, 240),
    }
    .to_string();
    assert!(msg.contains("320x240") && msg.contains("640x480"), "{msg}");
    assert!(matches!(
        GrayView::new(&buf, W, H, W - 1, 1),
        Err(ViewError::StrideTooShort { .. })
    ));
    assert!(matches!(
        GrayView::yuyv(&buf, W, H),
        Err(ViewError::BufferTooShort { .. })
    ));
    // Uniform, random and all-black frames: no tags, no panic.
    let black = vec![0u8; W * H];
    assert!(det
        .detect(&GrayView::grey(&black, W, H).unwrap())
        .unwrap()
        .is_empty());
    let mut x = XorShift32::new(12345);
    let noise: Vec<u8> = (0..W * H).map(|_| (x.next_u32() >> 24) as u8).collect();
    assert!(det
        .detect(&GrayView::grey(&noise, W, H).unwrap())
        .unwrap()
        .is_empty());
}

#[test]
fn yuyv_frames_give_the_same_tags_as_grey() {
    let mut s = scene(550.0, 15.0);
    s.tags.push(TagPlacement::new(2, -40.0, 10.0, 33.0));
    s.tags.push(TagPlacement::new(11, 50.0, -20.0, -70.0));
    let mut r = Renderer::new(W, H).unwrap();
    r.render(&s, 9).unwrap();
    let grey = r.pixels().to_vec();
    let yuyv: Vec<u8> = grey.iter().flat_map(|&y| [y, 128]).collect();
    let mut det =
        Detector::boxed(W, H, Params::default(), Limits::default()).expect("tracker storage");
    let a = det
        .detect(&GrayView::grey(&grey, W, H).unwrap())
        .unwrap()
        .to_vec();
    let b = det
        .detect(&GrayView::yuyv(&yuyv, W, H).unwrap())
        .unwrap()
        .to_vec();
    assert_eq!(a.len(), 2);
    assert_eq!(a, b);
}

/// Frames with no tag in them report none: tables of every randomised room (wood grain,
/// hot spots, shadows, dim noise, JPEG blocks) and pure noise at dim and mid levels. The
/// faint-tag rule (a code read below the contrast limit) must not turn noise into tags.
#[test]
fn frames_without_tags_report_none() {
    let mut r = Renderer::new(W, H).unwrap();
    let mut det =
        Detector::boxed(W, H, Params::default(), Limits::default()).expect("tracker storage");
    let mut frames = 0;
    for scenario in Scenario::ALL {
        for k in 0..6u64 {
            let seed = 9_000_017 + 7_919 * k + 104_729 * scenario as u64;
            let scene = trax_sim::Domain::default()
                .scene(seed, scenario, 0, W, H)
                .expect("scene");
            r.render(&scene, seed).unwrap();
            let view = GrayView::grey(r.pixels(), W, H).unwrap();
            let found = det.detect(&view).unwrap();
            assert!(
                found.is_empty(),
                "{} seed {seed}: {found:?}",
                scenario.name()
            );
            frames += 1;
        }
    }
    // Noise: a small LCG, uniform around a mean, at the levels of a dim room and a lit one.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut px = vec![0u8; W * H];
    for (mean, spread) in [(30u32, 12u32), (35, 24), (120, 60), (128, 255)] {
        for _ in 0..3 {
            for p in px.iter_mut() {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                let u = (state >> 33) as u32 % (spread + 1);
                *p = (mean + u).saturating_sub(spread / 2).min(255) as u8;
            }
            let view = GrayView::grey(&px, W, H).unwrap();
            let found = det.detect(&view).unwrap();
            assert!(found.is_empty(), "noise {mean}+-{}: {found:?}", spread / 2);
            frames += 1;
        }
    }
    assert_eq!(frames, 48);
}

/// A hard shadow edge (4.5x light ratio, 1.5 mm penumbra) through a tag at several angles
/// and offsets: found, and its corners within 0.5 px. The paper cells may all lie on one
/// side of the edge, so their level is no reference for the edges on the other (issue 12:
/// 1.8 px off before, when the cells' level placed every edge).
#[test]
fn a_tag_across_a_hard_shadow_edge_keeps_its_corners() {
    for (k, (angle, offset_mm)) in [
        (0.0, 0.0),
        (20.0, 8.0),
        (45.0, -6.0),
        (70.0, 12.0),
        (100.0, -12.0),
        (135.0, 4.0),
        (160.0, -9.0),
        (200.0, 0.0),
    ]
    .into_iter()
    .enumerate()
    {
        let mut s = scene(420.0, 20.0);
        let (x, y) = (10.0, -5.0);
        s.tags
            .push(TagPlacement::new(5, x, y, 17.0 + 11.0 * k as f64));
        let (sn, cs) = f64::to_radians(angle).sin_cos();
        s.lighting.shadow = Some(trax_sim::ShadowEdge {
            point_mm: [x + offset_mm * cs, y + offset_mm * sn],
            normal_deg: angle,
            dark: 0.22,
            penumbra_mm: 1.5,
        });
        let (truth, found) = run(&s, 40 + k as u64);
        let e = corner_error(&truth, &found, 5)
            .unwrap_or_else(|| panic!("edge at {angle} deg, {offset_mm} mm: not found"));
        assert!(
            e < 0.5,
            "edge at {angle} deg, {offset_mm} mm: corner {e:.2} px off"
        );
    }
}

/// A card under a fingertip in a dim room (issue 27's slides: 0.17 of the slide frames
/// followed in dim light): its paper sits low on the tone curve, where a clear ink-to-paper
/// edge is a fraction of the linear light it would be at mid grey. The search for a known
/// track through the cover must still measure the edges and read the tag, at its place.
#[test]
fn a_known_tag_under_a_fingertip_is_read_in_a_dim_room() {
    use trax_sim::{Finger, Occluder};
    let mut found_known = 0;
    for (k, (corner, angle)) in [(1usize, 225.0f64), (0, 315.0), (2, 135.0), (3, 45.0)]
        .into_iter()
        .enumerate()
    {
        let placement = CameraPlacement {
            height_mm: 500.0,
            tilt_deg: 10.0,
            target_mm: [0.0, 0.0],
            yaw_deg: 0.0,
        };
        let mut s = Scene::new(Camera::default_640x480(), placement, Scenario::Dim);
        s.defocus_px = 0.5;
        s.tags.push(TagPlacement::new(6, 0.0, 0.0, 0.0));
        // The fingertip 3 mm inside the corner, pointing at it from outside.
        let c = [[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]][corner];
        let tip = [c[0] * 22.0, c[1] * 22.0];
        s.occluders.push(Occluder::Finger(Finger::new(tip, angle)));
        let mut r = Renderer::new(W, H).unwrap();
        let truth = r.render(&s, 40 + k as u64).unwrap();
        let t = &truth.tags[0];
        assert!(t.visible < 1.0, "the finger must cover part of the tag");
        let view = GrayView::grey(r.pixels(), W, H).unwrap();
        let mut det = Detector::boxed(W, H, Params::default(), Limits::default()).unwrap();
        let full = det.detect(&view).unwrap().to_vec();
        for d in &full {
            assert_eq!(d.id, 6, "a wrong ID under the finger: {d:?}");
        }
        // The track's predicted place: the truth, 1.5 px off.
        let rough: [[f32; 2]; 4] =
            core::array::from_fn(|i| [t.corners[i][0] as f32 + 1.5, t.corners[i][1] as f32]);
        let Some(d) = det.find_known(&view, &rough, 6) else {
            continue;
        };
        found_known += 1;
        assert_eq!(d.id, 6);
        let worst = worst_corner(&d, &t.corners);
        assert!(
            worst < 1.5,
            "corner {corner}: a corner {worst:.2} px off the truth"
        );
    }
    assert_eq!(
        found_known, 4,
        "known tags read under the finger in dim light"
    );
}

/// A card pushed fast by a fingertip (a tuning slide sequence of issue 27, dark background,
/// 280 mm/s at its peak), blurred over the exposure: the band's inner edge beside its paper
/// cells is checked against the fitted sides at the step's own middle, which blur leaves in
/// place; at the tag's ink and paper levels it read 1.8 px off and the known track's read was
/// refused through the middle of the push.
#[test]
fn a_known_tag_slid_fast_under_a_fingertip_is_read_through_its_blur() {
    let seq = trax_sim::SlideSequence::random(47_216, Scenario::DarkBackground, W, H).unwrap();
    let card = 2;
    let mut r = Renderer::new(W, H).unwrap();
    let mut det = Detector::boxed(W, H, Params::default(), Limits::default()).unwrap();
    det.set_lens(Some(seq.scene.camera.model()));
    let id = seq.scene.tags[card].id;
    let (mut tried, mut found) = (0, 0);
    for f in 0..12 {
        let t = 1.86 + f as f64 / 30.0;
        let scene = seq.scene_at(t);
        let truth = r.render(&scene, 90 + f).unwrap();
        let tt = truth.tags.iter().find(|x| x.id == id).unwrap();
        let view = GrayView::grey(r.pixels(), W, H).unwrap();
        for d in det.detect(&view).unwrap() {
            assert!(truth.tags.iter().any(|x| x.id == d.id), "a wrong ID: {d:?}");
        }
        // Predicted 1 px off the truth.
        let rough: [[f32; 2]; 4] =
            core::array::from_fn(|i| [tt.corners[i][0] as f32 + 1.0, tt.corners[i][1] as f32]);
        tried += 1;
        let Some(d) = det.find_known(&view, &rough, id) else {
            continue;
        };
        found += 1;
        let worst = worst_corner(&d, &tt.corners);
        // The truth is the pose at the exposure's start, the blur's middle is half an
        // exposure on (about 2 px at the peak).
        assert!(
            worst < 3.0,
            "t {t:.2}: a corner {worst:.2} px off the truth"
        );
    }
    assert!(found >= 10, "{found} of {tried} frames of the push read");
}

/// A card pushed by a fingertip whose finger lies along one side (a tuning slide sequence of
/// issue 27, indirect light, the camera tilted 40 degrees): a cover hides all but a fifth of
/// that side, too little to fix a line's direction, and the known track's read was refused
/// from the push's first frame on. That side is now placed on its visible stretch along the
/// direction its opposite side and the track's last shape give it (its two corners then
/// reported inferred, unless the second fit, from the first one's corners, measures it).
#[test]
fn a_known_tag_with_one_side_nearly_hidden_is_read_from_the_other_three() {
    let seq = trax_sim::SlideSequence::random(27_101, Scenario::Indirect, W, H).unwrap();
    let card = 0;
    let mut r = Renderer::new(W, H).unwrap();
    let mut det = Detector::boxed(W, H, Params::default(), Limits::default()).unwrap();
    det.set_lens(Some(seq.scene.camera.model()));
    let id = seq.scene.tags[card].id;
    let (mut tried, mut found) = (0, 0);
    for f in 60..74 {
        let t = f as f64 / 30.0 - 1.0;
        let scene = seq.scene_at(t);
        let truth = r.render(&scene, 90 + f).unwrap();
        let tt = &truth.tags[card];
        let view = GrayView::grey(r.pixels(), W, H).unwrap();
        for d in det.detect(&view).unwrap() {
            assert!(truth.tags.iter().any(|x| x.id == d.id), "a wrong ID: {d:?}");
        }
        // Predicted 0.7 px off the truth.
        let rough: [[f32; 2]; 4] = core::array::from_fn(|i| {
            [tt.corners[i][0] as f32 + 0.5, tt.corners[i][1] as f32 - 0.5]
        });
        tried += 1;
        let Some(d) = det.find_known(&view, &rough, id) else {
            continue;
        };
        found += 1;
        let worst = worst_corner(&d, &tt.corners);
        assert!(
            worst < 2.0,
            "t {t:.2}: a corner {worst:.2} px off the truth"
        );
        // The corner under the finger is reported inferred.
        assert!(
            d.hidden_corners != 0,
            "t {t:.2}: every corner reported measured"
        );
    }
    eprintln!("{found} of {tried} frames read");
    assert!(found >= 11, "{found} of {tried} frames of the push read");
}

/// Narrows `seq`'s fingers to the lightest half of the simulator's skin tones (linear
/// reflectance 0.315-0.525, each finger keeping its place in the range): a light finger's
/// outline is an edge against the table that a side fit can lean on.
fn light_skin(seq: &mut trax_sim::SlideSequence) {
    let (dark, light) = (
        trax_sim::occluder::SKIN_DARKEST,
        trax_sim::occluder::SKIN_LIGHTEST,
    );
    for (_, s) in &mut seq.slides {
        let u = (s.finger.albedo - dark) / (light - dark);
        s.finger.albedo = 0.315 + 0.21 * u;
    }
}

/// Cards pushed by a fingertip (a tuning slide sequence of issue 27, half shadow, its fingers
/// light-skinned as the scene was first drawn: [`light_skin`]), each looked for where it was a
/// third of a second before (its track lost it for a while): not at that place, but on the
/// frame's borders that read as no tag, the nearest within reach, turned as the prediction is
/// and read as the known tag. Never a corner more than 3 px off (the truth is the pose at the
/// exposure's start, the blur's middle up to 2 px on). The read's shape is also checked
/// against the prediction's (a side fitted on a finger's outline changes it); on this
/// sequence that check alone catches no bad read: without it 81 frames are found, worst
/// corner 2.01 px. Off the
/// predicted place the visible cells must also tell the ID from every other code and turn on
/// their own (116 frames found without that rule, 67 with it).
#[test]
fn a_known_tag_slid_away_from_its_predicted_place_is_found_near_it() {
    let mut seq = trax_sim::SlideSequence::random(67_028, Scenario::HalfShadow, W, H).unwrap();
    light_skin(&mut seq);
    let mut r = Renderer::new(W, H).unwrap();
    let mut det = Detector::boxed(W, H, Params::default(), Limits::default()).unwrap();
    det.set_lens(Some(seq.scene.camera.model()));
    let (mut tried, mut found, mut stale_read) = (0, 0, 0);
    let mut worst_all = 0.0f64;
    for (card, slide) in &seq.slides {
        let id = seq.scene.tags[*card].id;
        let mut f = (slide.start_s * 30.0).ceil() as u64 + 10;
        while (f as f64) / 30.0 <= slide.stop_s() {
            let then = r
                .render(&seq.scene_at(f as f64 / 30.0 - 10.0 / 30.0), 1)
                .unwrap();
            let stale = then.tags[*card].corners;
            let pred: [[f32; 2]; 4] =
                core::array::from_fn(|i| [stale[i][0] as f32, stale[i][1] as f32]);
            let truth = r.render(&seq.scene_at(f as f64 / 30.0), 90 + f).unwrap();
            f += 1;
            let tt = &truth.tags[*card];
            let moved = (0..4)
                .map(|i| (tt.corners[i][0] - stale[i][0]).hypot(tt.corners[i][1] - stale[i][1]))
                .fold(0.0f64, f64::max);
            let view = GrayView::grey(r.pixels(), W, H).unwrap();
            let full = det.detect(&view).unwrap().to_vec();
            for d in &full {
                assert!(truth.tags.iter().any(|x| x.id == d.id), "a wrong ID: {d:?}");
            }
            if moved < 8.0 || full.iter().any(|d| d.id == id) {
                continue;
            }
            tried += 1;
            if det.find_known(&view, &pred, id).is_some() {
                stale_read += 1;
                continue;
            }
            let Some(d) = det.find_known_near(&view, &pred, &pred, id, 200.0, 6) else {
                continue;
            };
            found += 1;
            let worst = worst_corner(&d, &tt.corners);
            worst_all = worst_all.max(worst);
            assert!(
                worst < 3.0,
                "card {card} frame {f}: a corner {worst:.2} px off the truth"
            );
        }
    }
    eprintln!("{found} of {tried} frames found near the stale place ({stale_read} read at it), worst corner {worst_all:.2} px");
    assert!(found >= 60, "{found} of {tried} frames found");
}

#[test]
fn a_card_over_a_tags_side_does_not_lend_its_edge_to_the_tags_border() {
    // Tuning cover frames (`cover_eval -- tuning 16`) where another card lying over one side
    // of a tag, or over one corner, or a finger along a side, made the tag's outline a quad
    // with a side on the cover's edge, and the cells still read: reported with a corner
    // 5.1-7.5 px off (ID 6, 2, 6, 2, 11 and, under the finger, 12), measured in full. The
    // edges inside the tag lie where the true sides put them, not the cover's edge: the
    // band's inner edge, and where a side has no paper cell beside it (ID 12's), the edges
    // between cells.
    let mut det =
        Detector::boxed(W, H, Params::default(), Limits::default()).expect("tracker storage");
    let mut r = Renderer::new(W, H).unwrap();
    let (mut reported, mut worst) = (0, 0.0f64);
    for (scenario, seed) in [
        (Scenario::Indirect, 40_000_000_000u64),
        (Scenario::Indirect, 40_000_118_785),
        (Scenario::Indirect, 40_000_079_190),
        (Scenario::DarkBackground, 40_002_055_439),
        (Scenario::Gradient, 40_005_007_934),
    ] {
        let (truth, found) = detect_cover_frame(&mut det, &mut r, scenario, seed);
        for d in &found {
            let e = nearest_twin_error(d, &truth, seed);
            assert!(
                e <= 4.0,
                "seed {seed}: ID {} reported with a corner {e:.1} px off",
                d.id
            );
            reported += 1;
            worst = worst.max(e);
        }
    }
    // The frames' other tags, covered or not, are still read (42 of them; 43 when the
    // scenes' fingers were drawn only from the lightest skin tones).
    assert!(reported >= 42, "only {reported} tags reported");
    eprintln!("{reported} tags reported, worst corner {worst:.2} px");
}

/// Tuning cover frames (`cover_eval -- tuning 16`) with tags whose cells a cover hides in
/// part: a cell beside a finger, a pen or another card on the border, or under it. The
/// cells left fix the ID with the dictionary's margin (every other code, in any quarter
/// turn, disagrees with two of them or more), so the tag is read without the hidden cells
/// when its contrast is above the faint range; before, "a cell unseen" refused each of these
/// seven (checked with `MIN_NEW_CELLS` at 10).
/// And one frame where that read leaned on the cover: a pen laid along ID 8's left side,
/// the side fitted on the pen's edge and its corner 5.3 px off, refused because the side kept
/// its profiles where the pen lies on its quiet zone (checked without the rule).
#[test]
fn a_tag_whose_cells_a_cover_hides_in_part_is_named_by_the_cells_left() {
    let mut det =
        Detector::boxed(W, H, Params::default(), Limits::default()).expect("tracker storage");
    let mut r = Renderer::new(W, H).unwrap();
    let mut named = 0;
    for (scenario, seed, ids) in [
        (Scenario::Indirect, 40_000_023_757u64, &[10u16, 12, 6][..]),
        (Scenario::Gradient, 40_005_063_367, &[7][..]),
        (Scenario::DarkBackground, 40_002_039_601, &[4][..]),
        (Scenario::DarkBackground, 40_002_055_439, &[4][..]),
        (Scenario::DarkBackground, 40_002_118_791, &[11][..]),
        (Scenario::HalfShadow, 40_004_102_959, &[][..]),
    ] {
        let (truth, found) = detect_cover_frame(&mut det, &mut r, scenario, seed);
        for d in &found {
            let e = nearest_twin_error(d, &truth, seed);
            assert!(
                e <= 4.0,
                "seed {seed}: ID {} reported with a corner {e:.1} px off",
                d.id
            );
        }
        for id in ids {
            // The ID's truth nearest one of its reads (a scene may hold twins) within 1 px.
            let near = truth.tags.iter().filter(|t| t.id == *id).any(|t| {
                found
                    .iter()
                    .any(|d| d.id == *id && worst_corner(d, &t.corners) <= 1.0)
            });
            assert!(near, "seed {seed}: ID {id} not read within 1 px");
        }
        named += found.len();
    }
    // Every other tag of the frames is read as well: 61 in all, 54 before the rule.
    assert!(named >= 61, "{named} tags read");
}

/// A known card with a dark finger (the darkest skin the simulator draws, no hand behind it)
/// laid along one side, over the quiet zone and the band's outer 2.5 mm, under three lights
/// and on each side in turn. Ink to such skin is a step in grey levels, and the side was
/// fitted on the finger's inner outline, two corners 2.2-2.9 px inside the true ones and
/// reported measured. A known track's side whose steps have far less contrast than the
/// others' is now taken for a cover: it is placed from the track's last shape (as far from
/// its opposite side as in the prediction, scaled by the opposite side's measured length),
/// its two corners reported inferred.
#[test]
fn a_known_tag_with_one_side_under_a_dark_finger_is_placed_from_its_shape() {
    use trax_sim::{Finger, Occluder};
    let (mut tried, mut found, mut inferred) = (0, 0, 0);
    let mut worst_all = 0.0f64;
    for scenario in [Scenario::Indirect, Scenario::HalfShadow, Scenario::Dim] {
        for side in 0..4usize {
            let placement = CameraPlacement {
                height_mm: 500.0,
                tilt_deg: 15.0,
                target_mm: [0.0, 0.0],
                yaw_deg: 0.0,
            };
            let mut s = Scene::new(Camera::default_640x480(), placement, scenario);
            s.defocus_px = 0.5;
            s.tags.push(TagPlacement::new(6, 0.0, 0.0, 0.0));
            // Side 0 is the top (+y), then clockwise: the outward normal and the direction
            // the finger points, its axis 5 mm outside the side's line (its 17 mm width
            // covers 3.5 mm of the band), the tip 5 mm past the side's far end.
            let (n, along) = [
                ([0.0, 1.0], [1.0, 0.0]),
                ([1.0, 0.0], [0.0, -1.0]),
                ([0.0, -1.0], [-1.0, 0.0]),
                ([-1.0, 0.0], [0.0, 1.0]),
            ][side];
            let off = 25.0 + 5.0;
            let tip = [n[0] * off + along[0] * 30.0, n[1] * off + along[1] * 30.0];
            let mut f = Finger::new(tip, along[1].atan2(along[0]).to_degrees());
            f.albedo = trax_sim::skin_albedo(0.0);
            f.hand = false;
            f.pitch_deg = 10.0;
            f.length_mm = 90.0;
            s.occluders.push(Occluder::Finger(f));
            let mut r = Renderer::new(W, H).unwrap();
            let truth = r.render(&s, 60 + side as u64).unwrap();
            let t = &truth.tags[0];
            let view = GrayView::grey(r.pixels(), W, H).unwrap();
            let mut det = Detector::boxed(W, H, Params::default(), Limits::default()).unwrap();
            for d in det.detect(&view).unwrap() {
                assert_eq!(d.id, 6, "a wrong ID beside the finger: {d:?}");
            }
            // The track's predicted place: the truth, 1 px off.
            let rough: [[f32; 2]; 4] =
                core::array::from_fn(|i| [t.corners[i][0] as f32 + 1.0, t.corners[i][1] as f32]);
            tried += 1;
            let Some(d) = det.find_known(&view, &rough, 6) else {
                continue;
            };
            found += 1;
            let worst = worst_corner(&d, &t.corners);
            worst_all = worst_all.max(worst);
            assert!(
                worst < 2.0,
                "{} side {side}: a corner {worst:.2} px off the truth, hidden {:04b}",
                scenario.name(),
                d.hidden_corners
            );
            // The side's two corners (TL, TR, BR, BL; side i runs from corner i to i + 1).
            let pair = (1u8 << side) | (1u8 << ((side + 1) % 4));
            inferred += usize::from(d.hidden_corners & pair == pair);
        }
    }
    eprintln!("{found} of {tried} read, worst corner {worst_all:.2} px, {inferred} with the side's corners inferred");
    assert_eq!(found, tried, "every view read");
    assert!(
        inferred >= 10,
        "{inferred} of {found} with the finger's corners inferred"
    );
}

/// Cards pushed by a fingertip (tuning slide sequence 27000, indirect light), each looked for
/// at its true place (0.7 px off, as a track's prediction) in the frames the full detection
/// misses: with the finger over a corner, both sides meeting there can be hidden all but two
/// profiles, and the known track's read failed; the two are now placed from their fitted
/// opposites and the track's last shape (unscaled), three corners reported inferred: 42 of
/// the 52 frames the full detection misses read, 7 of them so, worst corner 1.44 px.
#[test]
fn a_known_tag_with_two_sides_under_a_finger_is_placed_from_the_other_two() {
    let seq = trax_sim::SlideSequence::random(27_000, Scenario::Indirect, W, H).unwrap();
    let mut r = Renderer::new(W, H).unwrap();
    let mut det = Detector::boxed(W, H, Params::default(), Limits::default()).unwrap();
    det.set_lens(Some(seq.scene.camera.model()));
    let (mut frames, mut tried, mut found, mut three) = (0, 0, 0, 0);
    let mut worst_all = 0.0f64;
    for (card, slide) in &seq.slides {
        let id = seq.scene.tags[*card].id;
        let mut f = (slide.start_s * 30.0).ceil() as u64 + 30;
        while (f as f64) / 30.0 <= slide.stop_s() {
            let truth = r
                .render(&seq.scene_at(f as f64 / 30.0 - 1.0), 90 + f)
                .unwrap();
            f += 1;
            frames += 1;
            let tt = &truth.tags[*card];
            let view = GrayView::grey(r.pixels(), W, H).unwrap();
            let full = det.detect(&view).unwrap().to_vec();
            if full.iter().any(|d| d.id == id) {
                continue;
            }
            let rough: [[f32; 2]; 4] = core::array::from_fn(|i| {
                [tt.corners[i][0] as f32 + 0.5, tt.corners[i][1] as f32 - 0.5]
            });
            tried += 1;
            let Some(d) = det.find_known(&view, &rough, id) else {
                continue;
            };
            found += 1;
            three += usize::from(d.hidden_corners.count_ones() >= 3);
            let worst = worst_corner(&d, &tt.corners);
            worst_all = worst_all.max(worst);
            assert!(
                worst < 2.0,
                "card {card} frame {f}: a corner {worst:.2} px off the truth"
            );
        }
    }
    eprintln!("{found} of {tried} read, {three} with three corners inferred, worst corner {worst_all:.2} px; {} of {frames} frames found by the full detection", frames - tried);
    // 81 frames were found by the full detection and 44 more by the known read without the
    // two sides placed (51 with them): 125 of 142. The full detection now finds 90 (a tag
    // named by the cells a finger leaves it, section 2 of docs/results.md), 132 in all.
    assert_eq!(frames, 142, "the sequence's slide frames");
    assert!(
        frames - tried + found >= 130,
        "{found} of {tried} frames read"
    );
    assert!(three >= 5, "{three} reads with three corners inferred");
}

/// A white card laid over a tag's top (the slot's side) 4-7 mm deep, its edge parallel to the
/// side, under three lights and at three turns of the tag: the tag's ink then ends in the
/// card's straight edge, 1-4 mm past the slot, and that edge with the other three sides is a
/// whole quad a tenth narrower than the tag, whose band ends on the first row of cells: the
/// paper cell there read as the slot, the cells read right, and the tag was reported measured
/// in full with its top corners 5.2-7.6 px off (34 of 36 views). The band's inner stripe
/// must read ink beside every paper cell ([`trax_tracker::code::band_is_whole`]); no view is
/// now reported, and no wrong ID (checked to fail without it).
#[test]
fn a_card_edge_over_the_slot_side_is_not_taken_for_the_tags_top() {
    use trax_sim::{Cover, Occluder};
    let (mut views, mut reported, mut worst_all) = (0, 0, 0.0f64);
    for scenario in [
        Scenario::Indirect,
        Scenario::HalfShadow,
        Scenario::DirectSpot,
    ] {
        for turn in [-18.0f64, 0.0, 25.0] {
            for depth in [4.0f64, 5.0, 6.0, 7.0] {
                let placement = CameraPlacement {
                    height_mm: 500.0,
                    tilt_deg: 15.0,
                    target_mm: [0.0, 0.0],
                    yaw_deg: 0.0,
                };
                let mut s = Scene::new(Camera::default_640x480(), placement, scenario);
                s.defocus_px = 0.5;
                s.tags.push(TagPlacement::new(6, 0.0, 0.0, turn));
                // The tag's +y (its top) turned with it; the card lies beyond the edge.
                let a = turn.to_radians();
                let n = [-a.sin(), a.cos()];
                let edge = [n[0] * (25.0 - depth), n[1] * (25.0 - depth)];
                let inward = (-n[1]).atan2(-n[0]).to_degrees();
                s.occluders
                    .push(Occluder::Cover(Cover::edge_at(edge, inward, [90.0, 60.0])));
                let mut r = Renderer::new(W, H).unwrap();
                let truth = r.render(&s, 70 + views as u64).unwrap();
                let t = &truth.tags[0];
                let view = GrayView::grey(r.pixels(), W, H).unwrap();
                let mut det = Detector::boxed(W, H, Params::default(), Limits::default()).unwrap();
                views += 1;
                for d in det.detect(&view).unwrap() {
                    assert_eq!(d.id, 6, "a wrong ID beside the card: {d:?}");
                    let worst = worst_corner(d, &t.corners);
                    worst_all = worst_all.max(worst);
                    assert!(
                        worst <= 4.0,
                        "{} turn {turn} depth {depth}: a corner {worst:.2} px off the truth",
                        scenario.name()
                    );
                    reported += 1;
                }
            }
        }
    }
    eprintln!("{reported} of {views} views reported, worst corner {worst_all:.2} px");
}

/// Tuning cover frames (`cover_eval -- tuning 64`) where a card or a finger along a side made
/// the tag's outline a whole quad a few pixels narrower than the tag, read in full with a
/// corner 4-7 px off: the band's inner stripe there lay on a paper cell. The band must read
/// ink beside every paper cell ([`trax_tracker::code::band_is_whole`]); each frame's reads
/// are now within 4 px (checked to fail without it: seed 40000126704, ID 7, 4.8 px off).
#[test]
fn a_cover_along_a_side_does_not_leave_a_narrower_quad_read_in_full() {
    let mut det =
        Detector::boxed(W, H, Params::default(), Limits::default()).expect("tracker storage");
    let mut r = Renderer::new(W, H).unwrap();
    let mut reported = 0;
    for (scenario, seed) in [
        (Scenario::Indirect, 40_000_126_704u64),
        (Scenario::Indirect, 40_000_150_461),
        (Scenario::DarkBackground, 40_002_079_196),
        (Scenario::DirectSpot, 40_003_158_389),
        (Scenario::DirectSpot, 40_003_253_417),
        (Scenario::DirectSpot, 40_003_388_040),
        (Scenario::DirectSpot, 40_003_490_987),
    ] {
        let (truth, found) = detect_cover_frame(&mut det, &mut r, scenario, seed);
        for d in &found {
            let e = truth
                .tags
                .iter()
                .filter(|t| t.id == d.id)
                .map(|t| worst_corner(d, &t.corners))
                .fold(f64::MAX, f64::min);
            assert!(
                e <= 4.0,
                "seed {seed}: ID {} reported with a corner {e:.1} px off",
                d.id
            );
            reported += 1;
        }
    }
    // The frames' other tags are still read.
    assert!(reported >= 60, "only {reported} tags reported");
}

/// A pen across a tag's corner on a table darker than paper, its cells and slot clear: the
/// pen joins the tag's border to the table through the broken quiet zone, so no outer
/// border is the tag's, and its outline is left only as the inner side of the broken zone
/// (a hole's border). Read from that border, such a tag must be found with its corners in
/// place, the hidden one from its two sides. The pen lies across the corner's diagonal or
/// turned 10 or 15 degrees from it, when it darkens the quiet zone up to 0.4 of a side
/// along: 72 of 72 views found (11 before broken zones were read, 38 with the corner cut's
/// reach at 0.35 of a side, 66 with the slot's side unseen where a dark cover took its
/// profiles).
#[test]
fn a_pen_across_a_corner_on_a_dark_table_leaves_the_tag_found() {
    use trax_sim::{cover_truth, Occluder, Pen, Surface};
    let (mut views, mut found, mut worst_all) = (0, 0, 0.0f64);
    for scenario in [Scenario::Indirect, Scenario::Dim, Scenario::HalfShadow] {
        for (turn, skew) in [-20.0f64, 33.0]
            .into_iter()
            .flat_map(|t| [0.0f64, 10.0, 15.0].map(|k| (t, k)))
        {
            for corner in 0..4 {
                let mut s = scene(480.0, 10.0);
                s.scenario = scenario;
                s.surface = Surface::Dark;
                s.tags.push(TagPlacement::new(9, 5.0, -5.0, turn));
                // Corner `corner` of the outer square (25, 25) turned by `corner` quarter
                // turns and by `turn`; the pen's axis 44.4 mm out along the diagonal
                // (x + y = 44.4 in the corner's frame): the corner's tip under its 9 mm
                // barrel, the cells and the slot at least 5 mm clear of it.
                let a = (turn + 90.0 * corner as f64).to_radians();
                let rot = |p: [f64; 2]| {
                    [
                        5.0 + p[0] * a.cos() - p[1] * a.sin(),
                        -5.0 + p[0] * a.sin() + p[1] * a.cos(),
                    ]
                };
                let centre = rot([22.2, 22.2]);
                let along = (turn + 90.0 * corner as f64 - 45.0 + skew).rem_euclid(360.0);
                s.occluders.push(Occluder::Pen(Pen::new(centre, along)));
                let cover = &cover_truth(&s)[0];
                assert!(
                    cover.corners != 0 && !cover.code_hidden(),
                    "setup: corner {corner} turn {turn} skew {skew}: {cover:?}"
                );
                let mut r = Renderer::new(W, H).unwrap();
                let truth = r.render(&s, 90 + views as u64).unwrap();
                let view = GrayView::grey(r.pixels(), W, H).unwrap();
                let mut det = Detector::boxed(W, H, Params::default(), Limits::default()).unwrap();
                views += 1;
                for d in det.detect(&view).unwrap() {
                    assert_eq!(d.id, 9, "a wrong ID beside the pen: {d:?}");
                    let worst = worst_corner(d, &truth.tags[0].corners);
                    worst_all = worst_all.max(worst);
                    assert!(
                        worst <= 2.0,
                        "{} corner {corner} turn {turn} skew {skew}: a corner {worst:.2} px off",
                        scenario.name()
                    );
                    found += 1;
                }
            }
        }
    }
    eprintln!("{found} of {views} views found, worst corner {worst_all:.2} px");
    assert!(
        found * 100 >= views * 95,
        "only {found} of {views} views found"
    );
}

/// A dark fingertip (the darkest skin drawn, with its hand behind it) pressed on a corner of a
/// tag from beside one of its sides joins the tag's border to the hand, an ink region of no
/// tag's shape; the tag's interior still shows, and step 6 finds the tag round it
/// ([`trax_tracker::interior`]): every reported tag has the right ID and no corner more than
/// 2 px off. The control: with the budget's share of interiors set to 0 the same views lose
/// the tags step 6 found (61 of 72 views found then, 72 with it).
#[test]
fn a_dark_finger_joining_a_tag_to_the_hand_leaves_the_tag_found_from_its_interior() {
    use trax_sim::{cover_truth, skin_albedo, Finger, Occluder};
    let no_interiors = Limits {
        budget: trax_tracker::budget::Budget {
            interiors: 0,
            ..trax_tracker::budget::Budget::DEFAULT
        },
        ..Limits::default()
    };
    let (mut views, mut found, mut found_without, mut worst_all) = (0, 0, 0, 0.0f64);
    for scenario in [Scenario::Dim, Scenario::Gradient, Scenario::HalfShadow] {
        for (turn, along) in [-20.0f64, 12.0, 33.0]
            .into_iter()
            .flat_map(|t| [180.0f64, 270.0].map(|a| (t, a)))
        {
            for corner in 0..4 {
                let mut s = scene(480.0, 10.0);
                s.scenario = scenario;
                s.tags.push(TagPlacement::new(6, 5.0, -5.0, turn));
                // The pad 33.2 mm out along corner `corner`'s diagonal (the 17 mm tip over the
                // corner and the quiet zone round it), the finger laid along one of the sides
                // that meet there.
                let a = (turn + 45.0 + 90.0 * corner as f64).to_radians();
                let tip = [5.0 + 33.2 * a.cos(), -5.0 + 33.2 * a.sin()];
                let mut f = Finger::new(tip, (turn + along + 90.0 * corner as f64) % 360.0);
                f.albedo = skin_albedo(0.0);
                s.occluders.push(Occluder::Finger(f));
                let cover = &cover_truth(&s)[0];
                assert!(
                    cover.corners != 0 && !cover.code_hidden(),
                    "setup: corner {corner} turn {turn}: {cover:?}"
                );
                let mut r = Renderer::new(W, H).unwrap();
                let truth = r.render(&s, 300 + views as u64).unwrap();
                let view = GrayView::grey(r.pixels(), W, H).unwrap();
                views += 1;
                let mut det = Detector::boxed(W, H, Params::default(), Limits::default()).unwrap();
                for d in det.detect(&view).unwrap() {
                    assert_eq!(d.id, 6, "a wrong ID beside the finger: {d:?}");
                    let worst = worst_corner(d, &truth.tags[0].corners);
                    worst_all = worst_all.max(worst);
                    assert!(
                        worst <= 2.0,
                        "{} corner {corner} turn {turn}: a corner {worst:.2} px off",
                        scenario.name()
                    );
                    found += 1;
                }
                let mut det = Detector::boxed(W, H, Params::default(), no_interiors).unwrap();
                found_without += det.detect(&view).unwrap().len();
            }
        }
    }
    eprintln!(
        "{found} of {views} views found ({found_without} without interiors), worst corner {worst_all:.2} px"
    );
    assert!(
        found * 100 >= views * 95,
        "only {found} of {views} views found"
    );
    assert!(
        found >= found_without + views / 9,
        "interiors found {found}, without them {found_without}"
    );
}
