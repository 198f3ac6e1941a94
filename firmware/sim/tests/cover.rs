//! Occluders (fingertips, pens, cards' edges), their cover truth, the partial-cover frames and
//! pushed cards.

mod common;

use common::clean_scene;
use trax_sim::cover::meets;
use trax_sim::slide::{min_jerk, min_jerk_rate, MAX_PEAK_SPEED_MM_S, MAX_TURN_DEG};
use trax_sim::{
    cover_truth, partial_cover_scene, tag_cover, Camera, CameraPlacement, Contact, Cover,
    CoverPlan, Domain, Finger, Occluder, Pen, Planar, Renderer, Scenario, Scene, Slide,
    SlideSequence, TagPlacement,
};

const W: usize = 640;
const H: usize = 480;

/// One 50 mm tag at the table origin, seen from straight above.
fn overhead() -> Scene {
    let placement = CameraPlacement {
        height_mm: 500.0,
        tilt_deg: 0.0,
        target_mm: [0.0, 0.0],
        yaw_deg: 0.0,
    };
    let mut s = clean_scene(Camera::with_size(W, H), placement);
    s.tags.push(TagPlacement::new(0, 0.0, 0.0, 0.0));
    s
}

#[test]
fn an_uncovered_tag_has_nothing_hidden() {
    let s = overhead();
    let c = tag_cover(&s, 0).unwrap();
    assert!(c.is_clear(), "{c:?}");
    assert!(tag_cover(&s, 1).is_none());
}

#[test]
fn a_finger_on_corner_0_hides_corner_0_and_no_cell() {
    let mut s = overhead();
    // Corner 0 is top-left, (-25, 25); the finger comes from outside, pointing at the centre.
    s.occluders
        .push(Occluder::Finger(Finger::new([-25.0, 25.0], -45.0)));
    let c = tag_cover(&s, 0).unwrap();
    assert_eq!(c.corners, 0b0001, "{c:?}");
    assert_eq!(c.cells, 0, "{c:?}");
    assert!(!c.slot, "{c:?}");
    // The pad (8.5 mm radius) hides a stretch of the top and left sides near the corner.
    assert!(c.sides[0] > 0.1 && c.sides[0] < 0.25, "{c:?}");
    assert!(c.sides[3] > 0.1 && c.sides[3] < 0.25, "{c:?}");
    assert_eq!(c.sides[1], 0.0);
    assert!(c.paper > 0.03 && c.paper < 0.15, "{c:?}");
    // The same finger on the same tag turned 90 degrees is on another corner.
    s.tags[0].theta_deg = 90.0;
    let c = tag_cover(&s, 0).unwrap();
    assert_eq!(c.corners, 0b0010, "{c:?}");
}

#[test]
fn a_card_edge_over_the_right_column_hides_those_cells_and_two_corners() {
    let mut s = overhead();
    // The card's edge at x = 10 advancing toward -x: it lies over x > 10.
    s.occluders.push(Occluder::Cover(Cover::edge_at(
        [10.0, 0.0],
        180.0,
        [120.0, 100.0],
    )));
    let c = tag_cover(&s, 0).unwrap();
    assert_eq!(c.cells, 0b100_100_100, "{c:?}");
    assert!(!c.slot, "the slot ends at x = 9: {c:?}");
    assert_eq!(c.corners, 0b0110, "{c:?}");
    assert_eq!(c.sides[1], 1.0);
    assert!((c.sides[0] - 0.3).abs() < 0.02, "{c:?}");
    assert!((c.sides[2] - 0.3).abs() < 0.02, "{c:?}");
    assert_eq!(c.sides[3], 0.0);
    assert!((c.paper - 20.0 / 60.0).abs() < 0.03, "{c:?}");
    // Past the slot's end the slot is hidden too.
    s.occluders[0] = Occluder::Cover(Cover::edge_at([8.0, 0.0], 180.0, [120.0, 100.0]));
    assert!(tag_cover(&s, 0).unwrap().slot);
}

#[test]
fn a_pen_along_the_bottom_side_hides_both_its_corners() {
    let mut s = overhead();
    s.occluders.push(Occluder::Pen(Pen::new([0.0, -24.0], 0.0)));
    let c = tag_cover(&s, 0).unwrap();
    assert_eq!(c.corners, 0b1100, "{c:?}");
    assert_eq!(c.sides[2], 1.0);
    assert_eq!(c.cells, 0, "{c:?}");
}

#[test]
fn a_tilted_camera_sees_a_raised_finger_shifted_away_from_it() {
    // Seen from the front (-y), a finger hovering over a point hides a point behind it (+y).
    let placement = CameraPlacement {
        height_mm: 500.0,
        tilt_deg: 35.0,
        target_mm: [0.0, 0.0],
        yaw_deg: 0.0,
    };
    let mut s = clean_scene(Camera::with_size(W, H), placement);
    s.tags.push(TagPlacement::new(0, 0.0, 0.0, 0.0));
    let mut f = Finger::new([0.0, 0.0], 0.0);
    f.hand = false;
    f.lift_mm = 20.0;
    s.occluders.push(Occluder::Finger(f));
    let c = tag_cover(&s, 0).unwrap();
    assert!(
        c.cells & 0b000_010_000 == 0,
        "the centre cell is seen past it: {c:?}"
    );
    assert!(c.cells & 0b000_000_010 != 0 || c.slot, "{c:?}");
}

#[test]
fn occluders_render_over_the_tag_and_count_in_its_visible_share() {
    let mut s = overhead();
    let mut r = Renderer::new(W, H).unwrap();
    let clear = r.render(&s, 1).unwrap();
    let before = r.pixels().to_vec();
    assert_eq!(clear.tags[0].visible, 1.0);
    s.occluders
        .push(Occluder::Finger(Finger::new([-25.0, 25.0], -45.0)));
    s.occluders.push(Occluder::Pen(Pen::new([0.0, -24.0], 0.0)));
    let t = r.render(&s, 1).unwrap();
    assert!(t.tags[0].visible < 0.95, "{}", t.tags[0].visible);
    // Corner 0 now shows skin (brighter than ink); the bottom side shows the dark pen over
    // the paper below the tag.
    let at = |px: &[u8], p: [f64; 2]| px[p[1].round() as usize * W + p[0].round() as usize];
    let c0 = t.tags[0].corners[0];
    let inside = [c0[0] + 3.0, c0[1] + 3.0];
    assert!(
        at(r.pixels(), inside) > at(&before, inside) + 30,
        "ink {} skin {}",
        at(&before, inside),
        at(r.pixels(), inside)
    );
    let c3 = t.tags[0].corners[3];
    let c2 = t.tags[0].corners[2];
    let below = [(c3[0] + c2[0]) / 2.0, (c3[1] + c2[1]) / 2.0 + 3.0];
    assert!(at(r.pixels(), below) + 60 < at(&before, below));
    // Far from both, nothing changed.
    assert_eq!(at(r.pixels(), [600.0, 60.0]), at(&before, [600.0, 60.0]));
}

#[test]
fn bad_occluders_are_errors_not_panics() {
    let mut s = overhead();
    let mut f = Finger::new([0.0, 0.0], 0.0);
    f.width_mm = 2.0;
    s.occluders.push(Occluder::Finger(f));
    let mut r = Renderer::new(W, H).unwrap();
    assert!(r.render(&s, 1).is_err());
    s.occluders[0] = Occluder::Pen(Pen::new([f64::NAN, 0.0], 0.0));
    assert!(s.validate().is_err());
    s.occluders[0] = Occluder::Cover(Cover::new([0.0, 0.0], 0.0, [0.0, 10.0]));
    assert!(s.validate().is_err());
}

#[test]
fn partial_cover_frames_repeat_and_meet_their_plans() {
    let d = Domain::default();
    let mut counts = [0usize; 5];
    for seed in 0..6u64 {
        let sc = Scenario::ALL[seed as usize % 6];
        let f = partial_cover_scene(&d, 77 + seed, sc, W, H).unwrap();
        assert_eq!(f, partial_cover_scene(&d, 77 + seed, sc, W, H).unwrap());
        assert!((8..=16).contains(&f.scene.tags.len()));
        let truth = cover_truth(&f.scene);
        for ((plan, occ), c) in f.plans.iter().zip(&truth) {
            assert!(meets(*plan, c), "seed {seed}: {plan:?} {c:?}");
            assert_eq!(occ.is_some(), *plan != CoverPlan::Clear);
            counts[*plan as usize] += 1;
        }
    }
    // Every plan shows up, clear tags are the largest group and most covered tags keep
    // their code visible.
    assert!(counts.iter().all(|&n| n > 0), "{counts:?}");
    assert!(counts[0] >= counts[1], "{counts:?}");
    assert!(counts[1] + counts[2] + counts[3] > counts[4], "{counts:?}");
}

fn planar(x: f64, y: f64, t: f64) -> Planar {
    Planar {
        x_mm: x,
        y_mm: y,
        theta_deg: t,
    }
}

#[test]
fn min_jerk_starts_and_stops_still_and_peaks_at_1_875() {
    assert_eq!(min_jerk(0.0), 0.0);
    assert_eq!(min_jerk(1.0), 1.0);
    assert_eq!(min_jerk(-1.0), 0.0);
    assert!((min_jerk(0.5) - 0.5).abs() < 1e-12);
    assert_eq!(min_jerk_rate(0.0), 0.0);
    assert_eq!(min_jerk_rate(1.0), 0.0);
    assert!((min_jerk_rate(0.5) - 1.875).abs() < 1e-12);
    // The rate is the derivative of the profile.
    for k in 1..20 {
        let t = k as f64 / 20.0;
        let num = (min_jerk(t + 1e-6) - min_jerk(t - 1e-6)) / 2e-6;
        assert!((num - min_jerk_rate(t)).abs() < 1e-6);
    }
}

#[test]
fn a_slide_runs_from_its_start_to_its_end_within_its_peak_speed() {
    let start = planar(-100.0, 20.0, 10.0);
    let end = planar(100.0, -30.0, 35.0);
    let s = Slide::new(start, end, Contact::Corner(2), 1.0, 250.0);
    s.validate().unwrap();
    assert!((s.distance_mm() - 206.155).abs() < 1e-3);
    assert!((s.turn_deg() - 25.0).abs() < 1e-9);
    assert!((s.peak_speed_mm_s() - 250.0).abs() < 1e-9);
    assert_eq!(s.pose_at(0.0), start);
    assert_eq!(s.pose_at(1.0), start);
    assert_eq!(s.pose_at(s.stop_s()), end);
    assert_eq!(s.pose_at(s.stop_s() + 5.0), end);
    assert_eq!(s.velocity_at(1.0), [0.0, 0.0]);
    assert_eq!(s.velocity_at(s.stop_s()), [0.0, 0.0]);
    let speed = |t: f64| {
        let v = s.velocity_at(t);
        v[0].hypot(v[1])
    };
    let mut peak: f64 = 0.0;
    for k in 0..=1000 {
        let t = s.start_s + s.duration_s * k as f64 / 1000.0;
        peak = peak.max(speed(t));
        // Velocity matches the pose's rate of change; the turn too.
        let (a, b) = (s.pose_at(t - 1e-5), s.pose_at(t + 1e-5));
        let v = s.velocity_at(t);
        assert!(((b.x_mm - a.x_mm) / 2e-5 - v[0]).abs() < 1e-3);
        assert!(((b.y_mm - a.y_mm) / 2e-5 - v[1]).abs() < 1e-3);
        assert!(((b.theta_deg - a.theta_deg) / 2e-5 - s.turn_rate_at(t)).abs() < 1e-3);
    }
    assert!((peak - 250.0).abs() < 0.01, "{peak}");
    assert!((speed(s.start_s + 0.5 * s.duration_s) - 250.0).abs() < 1e-9);
    // Near the ends it is slow: ease-in and ease-out.
    assert!(speed(s.start_s + 0.02 * s.duration_s) < 2.0);
    assert!(speed(s.stop_s() - 0.02 * s.duration_s) < 2.0);
}

#[test]
fn the_finger_comes_rides_on_its_corner_rests_and_lifts_away() {
    let start = planar(0.0, 0.0, 0.0);
    let end = planar(150.0, 0.0, -20.0);
    let s = Slide::new(start, end, Contact::Corner(0), 1.0, 200.0);
    assert!(s.finger_at(s.finger_from_s() - 0.01).is_none());
    assert!(s.finger_at(s.finger_until_s()).is_none());
    let coming = s.finger_at(s.finger_from_s() + 0.01).unwrap();
    assert!(coming.lift_mm > 40.0, "{coming:?}");
    for t in [
        s.start_s,
        s.start_s + 0.5 * s.duration_s,
        s.stop_s(),
        s.stop_s() + s.hold_s - 0.01,
    ] {
        let f = s.finger_at(t).unwrap();
        assert_eq!(f.lift_mm, 0.0, "t {t}");
        // The pad is on corner 0, moved 3 mm in, in the tag's pose at t.
        let p = s.pose_at(t);
        let tag = TagPlacement::new(0, p.x_mm, p.y_mm, p.theta_deg);
        let w = tag.to_world([-22.0, 22.0, 0.0]);
        assert!(
            (f.tip_mm[0] - w[0]).hypot(f.tip_mm[1] - w[1]) < 1e-9,
            "t {t}"
        );
        // It turns with the card.
        assert!((f.angle_deg - (s.finger.angle_deg + p.theta_deg)).abs() < 1e-9);
        // And hides that corner.
        let mut scene = overhead();
        s.place(t, &mut scene.tags[0]);
        scene.occluders.push(Occluder::Finger(f));
        assert_eq!(tag_cover(&scene, 0).unwrap().corners & 1, 1, "t {t}");
    }
    let going = s.finger_at(s.finger_until_s() - 0.01).unwrap();
    assert!(going.lift_mm > 40.0, "{going:?}");
    // An edge contact sits on its side.
    let e = Contact::Edge {
        side: 1,
        along: 0.5,
    };
    assert_eq!(e.point(50.0, 2.0), [23.0, 0.0]);
    assert_eq!(Contact::Corner(2).point(50.0, 0.0), [25.0, -25.0]);
}

#[test]
fn random_slide_sequences_repeat_keep_their_limits_and_stay_in_view() {
    let mut total = 0;
    for seed in 0..4u64 {
        let sc = Scenario::ALL[seed as usize];
        let q = SlideSequence::random(seed, sc, W, H).unwrap();
        assert_eq!(q, SlideSequence::random(seed, sc, W, H).unwrap());
        assert!(
            (3..=6).contains(&q.scene.tags.len()),
            "{}",
            q.scene.tags.len()
        );
        assert!(!q.slides.is_empty());
        total += q.slides.len();
        for (i, s) in &q.slides {
            assert!(*i < q.scene.tags.len());
            assert!(
                (100.0..=300.0).contains(&s.distance_mm()),
                "{}",
                s.distance_mm()
            );
            assert!(s.peak_speed_mm_s() <= MAX_PEAK_SPEED_MM_S + 1e-9);
            assert!(s.turn_deg().abs() <= MAX_TURN_DEG);
            assert!(s.finger_until_s() <= q.duration_s);
            // Chained: a tag's slide starts where the tag was.
            let (p, v) = q.tag_state_at(*i, s.start_s).unwrap();
            assert!((p.x_mm - s.start.x_mm).abs() < 1e-9 && v == [0.0, 0.0]);
        }
        let mut r = Renderer::new(W, H).unwrap();
        let mut fingers = 0;
        for k in 0..12 {
            let t = q.duration_s * k as f64 / 12.0;
            let scene = q.scene_at(t);
            fingers += scene.occluders.len();
            let truth = r.render(&scene, k).unwrap();
            for tt in &truth.tags {
                for c in tt.corners {
                    assert!(c[0] >= 0.0 && c[1] >= 0.0 && c[0] < W as f64 && c[1] < H as f64);
                }
            }
        }
        assert!(fingers > 0);
    }
    assert!(total >= 4);
}
