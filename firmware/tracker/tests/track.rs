//! Tracks across frames: confirmation, occlusion, repeated IDs, resting jitter, following
//! moves and recovery from gross errors, on planar poses computed by the real geometry from
//! projected corners with Gaussian noise. Figures are printed with `--nocapture`.

mod common;

use common::setup::board_camera;
use trax_testkit::XorShift64Star;
use trax_tracker::camera::CameraModel;
use trax_tracker::pose::{estimate_pose, object_points};
use trax_tracker::table::{wrap_deg, Roles, TableFrame, TableParams, TagGeometry};
use trax_tracker::track::{
    Observation, TrackParams, TrackState, Tracker, HANDLED_FRAMES, SETTLE_FRAMES,
};

const TAG_MM: f32 = 50.0;

/// A table seen by a pinhole camera 620 mm away, tilted 25 degrees, board 400 x 280 mm.
struct World {
    cam: CameraModel,
    r: [[f64; 3]; 3],
    t: [f64; 3],
    table: TableFrame,
}

impl World {
    fn new() -> World {
        let cam = CameraModel::pinhole(560.0, 560.0, 319.5, 239.5);
        let (r, t) = board_camera(25.0);
        let mut w = World {
            cam,
            r,
            t,
            table: TableFrame {
                r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                t: [0.0; 3],
                corners_mm: [[0.0; 2]; 4],
                plane_tags: 0,
                plane_rms_mm: 0.0,
            },
        };
        let mut rng = XorShift64Star::new(1);
        let board: Vec<TagGeometry> = [
            (0u16, 0.0, 0.0),
            (1, 400.0, 0.0),
            (2, 400.0, 280.0),
            (5, 150.0, 120.0),
        ]
        .iter()
        .map(|&(id, x, y)| {
            let px = w.corners(x, y, 10.0, &mut rng, 0.0);
            let pose = estimate_pose(&w.cam, &px, TAG_MM).expect("pose");
            TagGeometry {
                id,
                pose,
                norm: px.map(|p| w.cam.undistort(p)),
                depth_slack_mm: 0.0,
                side_mm: TAG_MM,
            }
        })
        .collect();
        w.table = TableFrame::from_tags(&board, &Roles::default(), &TableParams::default(), None)
            .expect("table");
        w
    }

    /// Pixel corners of a flat tag at board (x, y, theta), with noise `sigma` px.
    fn corners(
        &self,
        x: f64,
        y: f64,
        theta: f64,
        rng: &mut XorShift64Star,
        sigma: f64,
    ) -> [[f32; 2]; 4] {
        let (s, c) = theta.to_radians().sin_cos();
        object_points(TAG_MM).map(|o| {
            let (ox, oy) = (o[0] as f64, o[1] as f64);
            let b = [x + c * ox + s * oy, y + s * ox - c * oy, 0.0];
            let p: [f64; 3] =
                core::array::from_fn(|i| self.r[i][0] * b[0] + self.r[i][1] * b[1] + self.t[i]);
            [
                (560.0 * p[0] / p[2] + 319.5 + sigma * rng.gauss()) as f32,
                (560.0 * p[1] / p[2] + 239.5 + sigma * rng.gauss()) as f32,
            ]
        })
    }

    fn observe(&self, id: u16, corners: [[f32; 2]; 4]) -> Observation {
        let norm = corners.map(|p| self.cam.undistort(p));
        Observation {
            id,
            corners,
            pose: estimate_pose(&self.cam, &corners, TAG_MM),
            planar: self.table.planar(&norm, TAG_MM).map(|p| p.0),
            lifted: false,
            quality: 1.0,
            known_for: None,
            hidden_corners: 0,
            outline_seen: 100,
        }
    }
}

fn std_dev(v: &[f64]) -> f64 {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn new_tags_are_confirmed_after_two_consistent_frames() {
    let w = World::new();
    let mut rng = XorShift64Star::new(2);
    let mut tr = Tracker::boxed(TrackParams::default(), 32).expect("tracker storage");
    let a = w.observe(4, w.corners(100.0, 100.0, 0.0, &mut rng, 0.1));
    assert!(tr.update(&[a]).is_empty(), "reported after one frame");
    let r = tr
        .update(&[w.observe(4, w.corners(101.0, 100.0, 0.0, &mut rng, 0.1))])
        .to_vec();
    assert_eq!(r.len(), 1);
    assert_eq!((r[0].id, r[0].state), (4, TrackState::Seen));
    // A tag that appears at two far places in two frames is not confirmed.
    let mut tr = Tracker::boxed(TrackParams::default(), 32).expect("tracker storage");
    tr.update(&[w.observe(4, w.corners(50.0, 50.0, 0.0, &mut rng, 0.1))]);
    assert!(tr
        .update(&[w.observe(4, w.corners(300.0, 200.0, 0.0, &mut rng, 0.1))])
        .is_empty());
    assert_eq!(
        tr.update(&[w.observe(4, w.corners(300.0, 200.0, 0.0, &mut rng, 0.1))])
            .len(),
        1
    );
}

#[test]
fn vanished_tag_is_occluded_with_its_last_pose_then_dropped() {
    let w = World::new();
    let mut rng = XorShift64Star::new(3);
    let params = TrackParams {
        occluded_frames: 5,
        ..TrackParams::default()
    };
    let mut tr = Tracker::boxed(params, 32).expect("tracker storage");
    for _ in 0..10 {
        tr.update(&[w.observe(7, w.corners(200.0, 150.0, 30.0, &mut rng, 0.1))]);
    }
    let last = tr.reports()[0];
    for k in 1..=5u16 {
        let r = tr.update(&[]);
        assert_eq!(r.len(), 1, "frame {k} of occlusion");
        assert_eq!(
            (r[0].state, r[0].missed, r[0].track),
            (TrackState::Occluded, k, last.track)
        );
        assert_eq!(r[0].planar, last.planar);
        assert!(r[0].quality < last.quality);
    }
    assert!(tr.update(&[]).is_empty(), "kept past the occlusion limit");
    // Coming back within the limit keeps the track number.
    let mut tr = Tracker::boxed(params, 32).expect("tracker storage");
    for _ in 0..5 {
        tr.update(&[w.observe(7, w.corners(200.0, 150.0, 30.0, &mut rng, 0.1))]);
    }
    let number = tr.reports()[0].track;
    tr.update(&[]);
    tr.update(&[]);
    let r = tr.update(&[w.observe(7, w.corners(203.0, 150.0, 30.0, &mut rng, 0.1))]);
    assert_eq!((r[0].track, r[0].state), (number, TrackState::Seen));
}

/// tests/tests/cover_sequence.rs with the search for missed tracks on: a fingertip reaching
/// over the resting twin-ID tag 5 left a partial read (two corners inferred from their
/// sides) whose tilt made it look lifted; the track forgot the table learnt around it and
/// took the tag for held up, so under the hand that followed its place could not be judged
/// and it was dropped a second later (frame 81). A read with inferred corners cannot tell
/// height: the track's last measured state stands. A read of all four corners still can.
#[test]
fn a_partial_read_cannot_lift_a_resting_tag_and_a_full_one_can() {
    let w = World::new();
    let mut rng = XorShift64Star::new(11);
    let mut tr = Tracker::boxed(TrackParams::default(), 32).expect("tracker storage");
    for _ in 0..10 {
        tr.update(&[w.observe(5, w.corners(150.0, 120.0, 10.0, &mut rng, 0.1))]);
    }
    let number = tr.reports()[0].track;
    let mut partial = w.observe(5, w.corners(150.0, 120.0, 10.0, &mut rng, 0.1));
    partial.lifted = true;
    partial.hidden_corners = 0b0110;
    partial.outline_seen = 78;
    partial.known_for = Some(number);
    for k in 0..3 {
        let r = tr.update(&[partial]);
        assert_eq!(
            (r[0].track, r[0].state),
            (number, TrackState::Seen),
            "partial read {k}"
        );
    }
    let mut full = w.observe(5, w.corners(150.0, 120.0, 10.0, &mut rng, 0.1));
    full.lifted = true;
    let r = tr.update(&[full]);
    assert_eq!((r[0].track, r[0].state), (number, TrackState::Lifted));
    // Held up, a partial read keeps it held up.
    let r = tr.update(&[partial]);
    assert_eq!((r[0].track, r[0].state), (number, TrackState::Lifted));
}

/// Frames a tag stays reported after it vanished with no frame to judge its place in.
fn frames_held_after(tr: &mut Tracker, number: u16) -> usize {
    (0..400)
        .take_while(|_| tr.update(&[]).iter().any(|r| r.track == number))
        .count()
}

/// The soak's stalled restart: the start tag, held up 30 mm over the table, read Lifted in
/// most frames and flat every few (its height is near the lifted limit); its last frames
/// before it was taken away read flat, so the box held it for 10 s as a tag slid under a
/// hand, and when it was shown again within that time it came back as the same track: the
/// game, which needs the start tag gone for 0.5 s before a new game, never saw it leave. A
/// tag held up goes after `occluded_frames` (1 s) whatever its last frames read; a tag set
/// down (lifted, then flat from then on) and covered at once is still held for the 10 s a
/// hand may rest on it.
#[test]
fn a_tag_held_up_and_taken_away_goes_within_a_second_even_if_its_last_frames_read_flat() {
    let w = World::new();
    let mut rng = XorShift64Star::new(21);
    let params = TrackParams::default();
    let at = |lifted: bool, rng: &mut XorShift64Star| Observation {
        lifted,
        ..w.observe(3, w.corners(120.0, 90.0, 8.0, rng, 0.1))
    };
    // Held up for 2 s, read flat one frame in three, and flat in the last three frames.
    let mut tr = Tracker::boxed(params, 32).expect("tracker storage");
    for k in 0..60 {
        tr.update(&[at(k % 3 != 2, &mut rng)]);
    }
    tr.update(&[at(false, &mut rng)]);
    tr.update(&[at(false, &mut rng)]);
    let r = tr.reports()[0];
    assert_eq!((r.id, r.state), (3, TrackState::Seen));
    let held = frames_held_after(&mut tr, r.track);
    eprintln!("held up, last frames flat: reported {held} frames after it went");
    assert_eq!(
        held,
        usize::from(params.occluded_frames),
        "held up, then taken away"
    );
    // Carried down and laid flat: lifted for 1 s, then flat for 3 frames (moving into
    // place), then a hand covers it: held like a tag slid under the hand.
    let mut tr = Tracker::boxed(params, 32).expect("tracker storage");
    for k in 0..30 {
        tr.update(&[Observation {
            lifted: true,
            ..w.observe(
                3,
                w.corners(120.0 + 2.0 * k as f64, 90.0, 8.0, &mut rng, 0.1),
            )
        }]);
    }
    for k in 0..3 {
        tr.update(&[w.observe(
            3,
            w.corners(180.0 + 2.0 * k as f64, 90.0, 8.0, &mut rng, 0.1),
        )]);
    }
    let number = tr.reports()[0].track;
    let held = frames_held_after(&mut tr, number);
    eprintln!("set down and covered at once: reported {held} frames after it went");
    assert_eq!(
        held,
        usize::from(HANDLED_FRAMES),
        "set down flat, then covered"
    );
}

/// A tag taken away while its place reads as covered, and another laid there (the soak's
/// crowded table: the game then saw the old ID where the new tag lay, "tag mistaken for
/// another"): once the other tag is seen on that place, the old track goes at once; a tag
/// does not rest under another. A tag seen beside it (more than half a side away) does not
/// drop it.
#[test]
fn a_tag_resting_where_an_occluded_one_lay_replaces_it_and_one_slid_across_does_not() {
    let w = World::new();
    let mut rng = XorShift64Star::new(8);
    let mut tr = Tracker::boxed(TrackParams::default(), 32).expect("tracker storage");
    for _ in 0..10 {
        tr.update(&[w.observe(7, w.corners(200.0, 150.0, 30.0, &mut rng, 0.1))]);
    }
    let old = tr.reports()[0].track;
    // Missed (no view given: the place cannot be judged, so it stays occluded).
    for _ in 0..3 {
        let r = tr.update(&[]);
        assert_eq!((r.len(), r[0].state), (1, TrackState::Occluded));
    }
    // Another tag right beside it (a side away) leaves it occluded.
    let beside = w.observe(9, w.corners(200.0 + 50.0, 150.0, 0.0, &mut rng, 0.1));
    let r = tr.update(&[beside]);
    assert!(r
        .iter()
        .any(|t| t.track == old && t.state == TrackState::Occluded));
    // Another tag slid across its place on the way elsewhere (12 px a frame): it rests
    // nowhere near, so the old track stays occluded.
    for k in 0..12 {
        let x = 140.0 + 12.0 * k as f64;
        let passing = w.observe(5, w.corners(x, 151.0, 10.0, &mut rng, 0.1));
        let r = tr.update(&[passing]);
        assert!(
            r.iter()
                .any(|t| t.track == old && t.state == TrackState::Occluded),
            "a tag sliding across dropped the occluded one at x {x}: {r:?}"
        );
    }
    // Another tag laid on its place (5 mm off, turned): the old track is gone once the new
    // one has rested there for SETTLE_FRAMES frames.
    let mut gone_after = None;
    for f in 1..=10 {
        let on = w.observe(6, w.corners(205.0, 152.0, 80.0, &mut rng, 0.1));
        let r = tr.update(&[on]);
        if r.iter().all(|t| t.track != old) {
            gone_after = Some(f);
            break;
        }
    }
    let gone_after = gone_after.expect("old track kept under a resting tag");
    assert!(gone_after <= 1 + SETTLE_FRAMES as usize, "{gone_after}");
    assert!(tr.removed() >= 1);
}

/// `obs` detected again `dx` pixels to the right: a duplicate detection of the same tag.
fn shifted(mut obs: Observation, dx: f32) -> Observation {
    for c in obs.corners.iter_mut() {
        c[0] += dx;
    }
    obs
}

#[test]
fn one_id_at_two_places_gives_two_tracks_and_duplicates_do_not() {
    let w = World::new();
    let mut rng = XorShift64Star::new(4);
    let mut tr = Tracker::boxed(TrackParams::default(), 32).expect("tracker storage");
    for k in 0..6 {
        let dx = k as f64 * 3.0;
        let a = w.observe(9, w.corners(60.0 + dx, 60.0, 0.0, &mut rng, 0.1));
        let b = w.observe(9, w.corners(330.0 - dx, 220.0, 90.0, &mut rng, 0.1));
        // A duplicate detection of the first tag a few pixels off (e.g. a reflection).
        tr.update(&[b, shifted(a, 6.0), a]);
    }
    let r = tr.reports();
    assert_eq!(r.len(), 2, "{r:?}");
    assert_ne!(r[0].track, r[1].track);
    let mut xs: Vec<f32> = r.iter().map(|t| t.planar.expect("planar").x_mm).collect();
    xs.sort_by(f32::total_cmp);
    assert!(
        (xs[0] - 75.0).abs() < 1.0 && (xs[1] - 315.0).abs() < 1.0,
        "{xs:?}"
    );
}

/// Black-box game 152 (dim, camera at 830 mm): a second tag of one ID laid edge to edge
/// with the first, 1.07 sides apart, lay within the first's 40 px gate and was taken for a
/// duplicate detection of it, so it was never reported.
#[test]
fn two_tags_of_one_id_laid_edge_to_edge_far_from_the_camera_are_two_tracks() {
    let w = World::new();
    // 30 px tags (a 50 mm tag seen from about 900 mm), centres 32 px apart: inside the gate.
    let square = |cx: f32, cy: f32| {
        [[-15.0, -15.0], [15.0, -15.0], [15.0, 15.0], [-15.0, 15.0]]
            .map(|d: [f32; 2]| [cx + d[0], cy + d[1]])
    };
    let mut tr = Tracker::boxed(TrackParams::default(), 32).expect("tracker storage");
    for _ in 0..6 {
        let a = w.observe(6, square(300.0, 200.0));
        let b = w.observe(6, square(332.0, 200.0));
        // A second detection of the first tag 3 px off stays a duplicate.
        tr.update(&[a, b, shifted(a, 3.0)]);
    }
    let r = tr.reports();
    assert_eq!(r.len(), 2, "{r:?}");
    assert_ne!(r[0].track, r[1].track);
    let mut xs: Vec<f32> = r
        .iter()
        .map(|t| trax_model::tag::centre(&t.corners)[0])
        .collect();
    xs.sort_by(f32::total_cmp);
    assert!(
        (xs[0] - 300.0).abs() < 1.0 && (xs[1] - 332.0).abs() < 1.0,
        "{xs:?}"
    );
}

#[test]
fn resting_tag_jitter_is_below_a_tenth_of_a_mm_and_005_deg() {
    let w = World::new();
    for sigma in [0.1, 0.2] {
        let mut rng = XorShift64Star::new(5);
        let mut tr = Tracker::boxed(TrackParams::default(), 32).expect("tracker storage");
        let (mut raw, mut out) = (Vec::new(), Vec::new());
        for _ in 0..101 {
            let obs = w.observe(3, w.corners(180.0, 90.0, -35.0, &mut rng, sigma));
            raw.push(obs.planar.expect("planar"));
            if let Some(r) = tr.update(&[obs]).first() {
                out.push(r.planar.expect("planar"));
            }
        }
        assert_eq!(out.len(), 100);
        let s = |v: &[trax_tracker::table::Planar]| {
            (
                std_dev(&v.iter().map(|p| p.x_mm as f64).collect::<Vec<_>>()),
                std_dev(&v.iter().map(|p| p.y_mm as f64).collect::<Vec<_>>()),
                std_dev(
                    &v.iter()
                        .map(|p| wrap_deg(p.theta_deg + 35.0) as f64)
                        .collect::<Vec<_>>(),
                ),
            )
        };
        let (rx, ry, rt) = s(&raw);
        let (ox, oy, ot) = s(&out);
        eprintln!(
            "sigma {sigma} px: raw std x {rx:.3} y {ry:.3} mm theta {rt:.3} deg -> tracked std x {ox:.3} y {oy:.3} mm theta {ot:.4} deg"
        );
        assert!(ox <= 0.1 && oy <= 0.1, "position std {ox} {oy} mm");
        assert!(ot <= 0.05, "theta std {ot} deg");
        assert!(tr.reports()[0].resting);
        let p = tr.reports()[0].planar.expect("planar");
        assert!(
            (p.x_mm - 180.0).abs() < 0.3 && (p.y_mm - 90.0).abs() < 0.3,
            "{p:?}"
        );
    }
}

#[test]
fn moving_tag_is_followed_at_once() {
    let w = World::new();
    let mut rng = XorShift64Star::new(6);
    let mut tr = Tracker::boxed(TrackParams::default(), 32).expect("tracker storage");
    for _ in 0..20 {
        tr.update(&[w.observe(3, w.corners(100.0, 100.0, 0.0, &mut rng, 0.15))]);
    }
    let mut worst = 0.0f32;
    for k in 1..=30 {
        // 3 mm per frame (90 mm/s), turning 1 degree per frame.
        let (x, th) = (100.0 + 3.0 * k as f64, k as f64);
        let r = tr.update(&[w.observe(3, w.corners(x, 100.0, th, &mut rng, 0.15))]);
        let p = r[0].planar.expect("planar");
        worst = worst.max((p.x_mm - x as f32).abs());
        assert!(
            (p.x_mm - x as f32).abs() < 0.6,
            "frame {k}: x {} vs {x}",
            p.x_mm
        );
        assert!(
            wrap_deg(p.theta_deg - th as f32).abs() < 0.6,
            "frame {k}: theta {}",
            p.theta_deg
        );
    }
    eprintln!("moving tag: worst lag error {worst:.3} mm");
}

/// Frames until the output is back within `tol` mm of the truth after one bad frame.
fn recovery(bad: impl Fn(&mut [[f32; 2]; 4]), first: bool) -> usize {
    let w = World::new();
    let mut rng = XorShift64Star::new(7);
    let mut tr = Tracker::boxed(TrackParams::default(), 32).expect("tracker storage");
    let start = if first { 0 } else { 30 };
    let mut since_bad = None;
    let mut last_bad_output = 0;
    for f in 0..start + 10 {
        let mut c = w.corners(250.0, 60.0, 120.0, &mut rng, 0.15);
        if f == start {
            bad(&mut c);
            since_bad = Some(0);
        }
        let r = tr.update(&[w.observe(3, c)]).to_vec();
        if let Some(k) = since_bad.as_mut() {
            if let Some(p) = r.first().and_then(|t| t.planar) {
                let e = (p.x_mm - 250.0)
                    .hypot(p.y_mm - 60.0)
                    .max(wrap_deg(p.theta_deg - 120.0).abs());
                if e > 0.5 {
                    last_bad_output = *k + 1;
                }
            }
            *k += 1;
        }
    }
    last_bad_output
}

#[test]
fn one_grossly_wrong_frame_is_gone_within_three_frames() {
    // One misfitted corner on a resting tag: never reaches the output.
    let corner = recovery(|c| c[2] = [c[2][0] + 9.0, c[2][1] - 7.0], false);
    // The whole quad off by 12 px for one frame: shown at most for that frame.
    let shifted = recovery(|c| c.iter_mut().for_each(|p| p[0] += 12.0), false);
    // A bad first frame must not freeze the estimate.
    let first = recovery(|c| c[0] = [c[0][0] - 8.0, c[0][1] + 8.0], true);
    eprintln!("frames showing the bad pose: misfitted corner {corner}, shifted quad {shifted}, bad first frame {first}");
    assert_eq!(corner, 0);
    assert!(shifted <= 1, "{shifted}");
    assert!(first <= 2, "{first}");
}

#[test]
fn capacity_is_fixed_and_overflow_is_counted() {
    let w = World::new();
    let mut rng = XorShift64Star::new(8);
    let params = TrackParams {
        max_tracks: 3,
        ..TrackParams::default()
    };
    let mut tr = Tracker::boxed(params, 4).expect("tracker storage");
    let obs: Vec<_> = (0..5)
        .map(|k| {
            w.observe(
                k,
                w.corners(40.0 + 80.0 * k as f64, 100.0, 0.0, &mut rng, 0.1),
            )
        })
        .collect();
    tr.update(&obs);
    let r = tr.update(&obs);
    assert_eq!(r.len(), 3);
    // Per update: one observation beyond the per-frame capacity of 4, one without a slot.
    assert_eq!(tr.dropped_last(), 2);
    assert_eq!(tr.dropped(), 4);
}

// ---------------------------------------------------------------------------------------
// Covered or removed, on simulator frames through the whole pipeline.
//
// A static scene is rendered `CYCLE` times with different noise seeds and the renders are
// fed in turn, so a 10 s cover costs a handful of renders; every change of the scene
// (a hand, a removed or moved tag) renders afresh. The sequence test in tests/tests/
// renders every frame.

mod covered {
    use trax_sim::render::{FrameTruth, Renderer};
    use trax_sim::scene::{Hand, Scenario, Scene, Surface, TagPlacement, BOARD_AREA_MM};
    use trax_tracker::pipeline::{Pipeline, TagReport};
    use trax_tracker::track::TrackState;
    use trax_tracker::view::GrayView;

    /// Noise variants rendered per static scene.
    const CYCLE: usize = 4;
    const W: usize = 640;
    const H: usize = 480;

    /// Something drawn over the rendered frame (a cup), by pixel.
    type Overlay = Box<dyn Fn(usize, usize, u8) -> u8>;

    pub struct Rig {
        pub scene: Scene,
        renderer: Renderer,
        pipeline: Pipeline<'static>,
        renders: Vec<Vec<u8>>,
        pub truth: FrameTruth,
        next: usize,
        seed: u64,
        frame: u64,
        pub overlay: Option<Overlay>,
    }

    impl Rig {
        pub fn new(scene: Scene) -> Rig {
            let c = &scene.camera;
            let cam = c.model();
            let size = scene.tags[0].size_mm as f32;
            Rig {
                renderer: Renderer::new(W, H).expect("renderer"),
                pipeline: super::common::setup::pipeline(W, H, cam, size),
                scene,
                renders: Vec::new(),
                truth: FrameTruth::default(),
                next: 0,
                seed: 100,
                frame: 0,
                overlay: None,
            }
        }

        /// Call after changing the scene or the overlay: the next frames show the change.
        pub fn changed(&mut self) {
            self.renders.clear();
        }

        /// Feeds the next frame; returns the reported tracks.
        pub fn step(&mut self) -> Vec<TagReport> {
            if self.renders.is_empty() {
                for _ in 0..CYCLE {
                    self.seed += 1;
                    self.truth = self
                        .renderer
                        .render(&self.scene, self.seed)
                        .expect("render");
                    let mut px = self.renderer.pixels().to_vec();
                    if let Some(o) = &self.overlay {
                        for y in 0..H {
                            for x in 0..W {
                                px[y * W + x] = o(x, y, px[y * W + x]);
                            }
                        }
                    }
                    self.renders.push(px);
                }
                self.next = 0;
            }
            let px = &self.renders[self.next % CYCLE];
            self.next += 1;
            let view = GrayView::grey(px, W, H).expect("view");
            self.frame += 1;
            let r = self
                .pipeline
                .process(&view, self.frame * 33_333)
                .expect("frame");
            r.tags().to_vec()
        }

        /// Tracks dropped so far because their place showed bare table.
        pub fn removed(&self) -> u32 {
            self.pipeline.tracker().removed()
        }

        /// Runs `n` frames, returning the last report.
        pub fn run(&mut self, n: usize) -> Vec<TagReport> {
            let mut last = Vec::new();
            for _ in 0..n {
                last = self.step();
            }
            last
        }

        /// Image centre of scene tag `i` (from the last render's truth).
        pub fn centre_px(&self, i: usize) -> [f64; 2] {
            trax_model::tag::centre(&self.truth.tags[i].corners)
        }

        /// Track number of scene tag `i`, which must be reported Seen with a planar pose
        /// within 3 mm of its place.
        pub fn track_of(&self, tags: &[TagReport], i: usize) -> u16 {
            let t = &self.scene.tags[i];
            let b = to_board(t.x_mm, t.y_mm);
            let r = tags
                .iter()
                .filter(|r| r.id == t.id && r.state == TrackState::Seen)
                .find(|r| r.planar.is_some_and(|p| dist(p, b) < 3.0))
                .unwrap_or_else(|| panic!("scene tag {i} (id {}) not reported: {tags:?}", t.id));
            r.track
        }
    }

    /// Simulator table (x, y) -> board (x, y) of `Scene::board_default`.
    pub fn to_board(x: f64, y: f64) -> [f64; 2] {
        trax_model::BoardOnTable::centred(BOARD_AREA_MM).to_board([x, y])
    }

    pub fn dist(p: trax_tracker::table::Planar, b: [f64; 2]) -> f64 {
        (p.x_mm as f64 - b[0]).hypot(p.y_mm as f64 - b[1])
    }

    /// Scene index of the track tag at (x, y) = (-45, 85) in `board_default`: top row, so a
    /// hand reaching from the far side covers it without its forearm crossing other tags.
    fn top_row_tag(scene: &Scene) -> usize {
        scene
            .tags
            .iter()
            .position(|t| (t.x_mm + 45.0).abs() < 1.0 && (t.y_mm - 85.0).abs() < 1.0)
            .expect("a track tag at (-45, 85)")
    }

    /// A hand resting over tag `i`, reaching in from the far side of the table.
    fn hand_over(scene: &Scene, i: usize) -> Hand {
        let t = &scene.tags[i];
        Hand::new(t.x_mm, t.y_mm, -90.0)
    }

    #[test]
    fn hand_over_a_tag_keeps_it_occluded_for_more_than_10_s_with_its_track_number() {
        let mut rig = Rig::new(Scene::board_default(Scenario::Indirect));
        let i = top_row_tag(&rig.scene);
        let tags = rig.run(30);
        let number = rig.track_of(&tags, i);
        let place = to_board(rig.scene.tags[i].x_mm, rig.scene.tags[i].y_mm);
        let h = hand_over(&rig.scene, i);
        rig.scene.hands.push(h);
        rig.changed();
        let (mut occluded, mut worst_mm) = (0, 0.0f64);
        for f in 0..330 {
            let tags = rig.step();
            assert_eq!(rig.truth.tags[i].visible, 0.0, "the hand must hide the tag");
            let r = tags
                .iter()
                .find(|r| r.track == number)
                .unwrap_or_else(|| panic!("frame {f} of the cover: track {number} lost"));
            assert_eq!(r.id, rig.scene.tags[i].id);
            occluded += (r.state == TrackState::Occluded) as usize;
            worst_mm = worst_mm.max(dist(r.planar.expect("planar"), place));
        }
        eprintln!("hand over a tag for 330 frames: occluded in {occluded}, worst {worst_mm:.2} mm");
        assert_eq!(occluded, 330, "a hidden tag is reported Occluded");
        assert!(worst_mm < 1.0, "{worst_mm} mm");
        rig.scene.hands.clear();
        rig.changed();
        let tags = rig.run(3);
        assert_eq!(rig.track_of(&tags, i), number, "the track number changed");
    }

    /// Black-box game 108 (gradient): a tag slid into place with a hand that then rested on
    /// it before the tag lay still there learnt no surround at its new place, so its place
    /// could not be judged and the plain 1 s limit dropped it under the resting hand. It
    /// vanished moving (240 mm/s), so since protocol 5 it is held in hand, not occluded: its
    /// last pose is where it was passing, and seen again it is the same track, seen.
    #[test]
    fn tag_slid_into_place_and_covered_at_once_stays_while_the_hand_rests() {
        let mut rig = Rig::new(Scene::board_default(Scenario::Indirect));
        let i = top_row_tag(&rig.scene);
        let tags = rig.run(30);
        let number = rig.track_of(&tags, i);
        // Slid 40 mm away from the board in five frames, seen in every one of them.
        for _ in 0..5 {
            rig.scene.tags[i].y_mm += 8.0;
            rig.changed();
            rig.step();
        }
        let place = to_board(rig.scene.tags[i].x_mm, rig.scene.tags[i].y_mm);
        let h = hand_over(&rig.scene, i);
        rig.scene.hands.push(h);
        rig.changed();
        let mut worst_mm = 0.0f64;
        for f in 0..150 {
            let tags = rig.step();
            assert_eq!(rig.truth.tags[i].visible, 0.0, "the hand must hide the tag");
            let r = tags
                .iter()
                .find(|r| r.track == number)
                .unwrap_or_else(|| panic!("frame {f} of a 5 s rest: track {number} lost"));
            assert_eq!(r.state, TrackState::InHand);
            worst_mm = worst_mm.max(dist(r.planar.expect("planar"), place));
        }
        eprintln!("slid and covered at once: held 150 frames, worst {worst_mm:.2} mm off");
        assert!(worst_mm < 5.0, "{worst_mm} mm");
        rig.scene.hands.clear();
        rig.changed();
        let tags = rig.run(3);
        assert_eq!(rig.track_of(&tags, i), number, "the track number changed");
        let r = tags.iter().find(|r| r.track == number).unwrap();
        assert_eq!(r.state, TrackState::Seen);
    }

    #[test]
    fn removed_tag_is_gone_within_15_frames_and_the_rest_stay() {
        let mut rig = Rig::new(Scene::board_default(Scenario::Indirect));
        let i = top_row_tag(&rig.scene);
        let tags = rig.run(30);
        let number = rig.track_of(&tags, i);
        let before = tags.len();
        rig.scene.tags.remove(i);
        rig.changed();
        let mut gone_after = None;
        for f in 1..=40 {
            let tags = rig.step();
            if gone_after.is_none() && !tags.iter().any(|r| r.track == number) {
                gone_after = Some(f);
            }
            if gone_after.is_some() {
                assert_eq!(tags.len(), before - 1, "frame {f}: {tags:?}");
            }
        }
        eprintln!("removed tag gone after {gone_after:?} frames");
        let f = gone_after.expect("the removed tag is still reported after 40 frames");
        assert!(f <= 15, "gone after {f} frames");
        assert_eq!(
            rig.removed(),
            1,
            "dropped for bare table, not by the time limit"
        );
    }

    #[test]
    fn tag_taken_away_under_a_hand_is_gone_within_15_frames_of_the_hand_leaving() {
        for scenario in [
            Scenario::Indirect,
            Scenario::Gradient,
            Scenario::DarkBackground,
        ] {
            let mut rig = Rig::new(Scene::board_default(scenario));
            let i = top_row_tag(&rig.scene);
            let tags = rig.run(30);
            let number = rig.track_of(&tags, i);
            let h = hand_over(&rig.scene, i);
            rig.scene.hands.push(h);
            rig.changed();
            rig.run(30);
            // The hand picks the tag up and rests a second longer.
            rig.scene.tags.remove(i);
            rig.changed();
            let tags = rig.run(30);
            assert!(
                tags.iter()
                    .any(|r| r.track == number && r.state == TrackState::Occluded),
                "{scenario:?}: dropped while the hand was still there"
            );
            rig.scene.hands.clear();
            rig.changed();
            let mut gone_after = None;
            for f in 1..=40 {
                let tags = rig.step();
                if !tags.iter().any(|r| r.track == number) {
                    gone_after = Some(f);
                    break;
                }
            }
            eprintln!("{scenario:?}: tag taken under a hand gone {gone_after:?} frames after the hand left");
            let f = gone_after.expect("still reported 40 frames after the hand left");
            assert!(f <= 15, "{scenario:?}: gone after {f} frames");
        }
    }

    #[test]
    fn tag_moved_a_little_while_covered_returns_as_the_same_track() {
        let mut rig = Rig::new(Scene::board_default(Scenario::Indirect));
        let i = top_row_tag(&rig.scene);
        let tags = rig.run(30);
        let number = rig.track_of(&tags, i);
        let h = hand_over(&rig.scene, i);
        rig.scene.hands.push(h);
        rig.changed();
        rig.run(20);
        // Under the hand, the tag is pushed 12 mm and turned 15 degrees.
        rig.scene.tags[i].x_mm += 9.0;
        rig.scene.tags[i].y_mm -= 8.0;
        rig.scene.tags[i].theta_deg += 15.0;
        rig.changed();
        let tags = rig.run(40);
        assert!(
            tags.iter()
                .any(|r| r.track == number && r.state == TrackState::Occluded),
            "the covered tag was dropped: {tags:?}"
        );
        rig.scene.hands.clear();
        rig.changed();
        let tags = rig.run(3);
        assert_eq!(rig.track_of(&tags, i), number, "came back as another track");
        assert_eq!(
            tags.iter().filter(|r| r.id == rig.scene.tags[i].id).count(),
            tags.iter()
                .filter(|r| r.id == rig.scene.tags[i].id)
                .map(|r| r.track)
                .collect::<std::collections::BTreeSet<_>>()
                .len(),
        );
    }

    /// Learns every track tag's surround on bare frames, then prints and returns the
    /// judge's figures for `tags` under `change`: (look, [level ratio, texture mismatch,
    /// threshold, area level, area spread, table spread]).
    fn judged(
        scenario: Scenario,
        surface: Surface,
        change: impl Fn(&mut Scene),
    ) -> Vec<(usize, trax_tracker::cover::Look, [f32; 8], usize, usize)> {
        judged_on(scenario, surface, |_| {}, change, 0.5)
    }

    /// [`judged`] on the default board changed by `base` before anything is learnt, judging
    /// every tag at most `max_visible` visible after `change`.
    fn judged_on(
        scenario: Scenario,
        surface: Surface,
        base: impl Fn(&mut Scene),
        change: impl Fn(&mut Scene),
        max_visible: f64,
    ) -> Vec<(usize, trax_tracker::cover::Look, [f32; 8], usize, usize)> {
        use trax_tracker::cover::Surround;
        let mut scene = Scene::board_default(scenario);
        scene.surface = surface;
        base(&mut scene);
        let mut renderer = Renderer::new(W, H).expect("renderer");
        let corners: Vec<[[f32; 2]; 4]> = trax_sim::render::truth(&scene)
            .tags
            .iter()
            .map(|t| t.corners.map(|p| [p[0] as f32, p[1] as f32]))
            .collect();
        let mut s = vec![Surround::new(); scene.tags.len()];
        for k in 0..12 {
            renderer.render(&scene, 500 + k).expect("render");
            let view = GrayView::grey(renderer.pixels(), W, H).expect("view");
            for (s, c) in s.iter_mut().zip(corners.iter()) {
                s.learn(&view, c);
            }
        }
        let mut changed = scene.clone();
        change(&mut changed);
        let truth = trax_sim::render::truth(&changed);
        let hidden: Vec<usize> = (0..scene.tags.len())
            .filter(|&i| {
                let t = &scene.tags[i];
                let still_there = changed
                    .tags
                    .iter()
                    .position(|c| c.id == t.id && c.x_mm == t.x_mm && c.y_mm == t.y_mm);
                still_there.map_or(0.0, |j| truth.tags[j].visible) <= max_visible
            })
            .collect();
        // The frames of a missed tag, judged as the tracker does: every frame, the last
        // verdict counting (the tracker drops a track only on a run of Bare).
        let mut verdicts = vec![Vec::new(); scene.tags.len()];
        let mut last = vec![[0.0f32; 8]; scene.tags.len()];
        for k in 0..12 {
            renderer.render(&changed, 900 + k).expect("render");
            let view = GrayView::grey(renderer.pixels(), W, H).expect("view");
            for &i in &hidden {
                let (look, f) = s[i].inspect(&view);
                verdicts[i].push(look);
                last[i] = f;
            }
        }
        let mut out = Vec::new();
        for &i in &hidden {
            let t = &scene.tags[i];
            let vis = changed
                .tags
                .iter()
                .position(|c| c.id == t.id && c.x_mm == t.x_mm && c.y_mm == t.y_mm)
                .map_or(0.0, |j| truth.tags[j].visible);
            let f = last[i];
            let look = *verdicts[i].last().expect("judged");
            let bare = verdicts[i]
                .iter()
                .filter(|l| **l == trax_tracker::cover::Look::Bare)
                .count();
            // Longest run of Bare verdicts: the tracker drops a track on a run of 3.
            let run = verdicts[i]
                .split(|l| *l != trax_tracker::cover::Look::Bare)
                .map(|r| r.len())
                .max()
                .unwrap_or(0);
            let tail = verdicts[i]
                .iter()
                .rev()
                .take_while(|l| **l == trax_tracker::cover::Look::Bare)
                .count();
            eprint!("{surface:?}: bare in {bare:2} of 12 frames; ");
            eprintln!(
                "{scenario:?} tag {i} (visible {vis:.2}): {look:?} level {:.3} mismatch {:.4} (max {:.4}) texture {:.4} noise {:.4} area level {:.3} spread {:.3} (max {:.3})",
                f[0], f[1], f[2], f[6], f[7], f[3], f[4], f[5]
            );
            out.push((i, look, f, run, tail));
        }
        out
    }

    /// The judge alone, frame by frame, in the six lighting scenarios and on the three
    /// tables: a place under a hand is never bare table, in any frame; a removed tag's
    /// place is bare table in (nearly) every frame, except where the table's texture is
    /// below the sensor noise (dim light on cardboard or on the dark table), where it may
    /// be Unknown (the tracker then keeps the 1 s time limit) but never Covered.
    #[test]
    fn covered_and_removed_places_are_told_apart_in_every_lighting() {
        use trax_tracker::cover::Look;
        let mut unknown_removed = Vec::new();
        let (mut hidden_judged, mut longest_bare_run) = (0, 0);
        for scenario in Scenario::ALL {
            for surface in Surface::ALL {
                // Two hands resting on the top row and the middle row.
                let hidden = judged(scenario, surface, |s| {
                    s.hands.push(Hand::new(-45.0, 85.0, -90.0));
                    s.hands.push(Hand::new(110.0, 10.0, 0.0));
                });
                assert!(
                    hidden.len() >= 5,
                    "{scenario:?} {surface:?}: {}",
                    hidden.len()
                );
                hidden_judged += hidden.len();
                for (i, look, _, run, _) in &hidden {
                    longest_bare_run = longest_bare_run.max(*run);
                    assert!(
                        *run < 3,
                        "{scenario:?} {surface:?}: tag {i} under a hand: {run}"
                    );
                    assert_ne!(*look, Look::Bare);
                }
                // One tag taken away.
                let removed = judged(scenario, surface, |s| {
                    s.tags.remove(5);
                });
                assert_eq!(removed.len(), 1);
                let (_, look, _, run, tail) = removed[0];
                assert_ne!(look, Look::Covered, "{scenario:?} {surface:?}: removed tag");
                // The tracker drops a track after 3 Bare verdicts in a row; where the last
                // verdicts of the 12 are not such a run, the 1 s limit applies instead.
                if tail < 3 {
                    unknown_removed.push((scenario, surface, run));
                }
            }
        }
        eprintln!(
            "{hidden_judged} hidden places judged 12 frames each: longest run of Bare {longest_bare_run}; \
             removed tag not proven bare (1 s limit) in: {unknown_removed:?}"
        );
        // Bare table is proven in at least 16 of the 18 conditions (not in dim light on
        // cardboard or on the dark table).
        assert!(unknown_removed.len() <= 2, "{unknown_removed:?}");
    }

    /// The rule: a plain cover of the table's brightness over a tag and part of its rings
    /// (a palm resting on the card, as players do) is never proven bare table in the first
    /// missed frames, when one noisy frame's match cannot tell it from the table. Palms of
    /// three skin tones (one near each table's brightness) rest 12 mm above each of the
    /// board's track tags in turn, in every lighting and on every table; no hidden place may
    /// see the run of 3 Bare verdicts that drops a track.
    #[test]
    fn a_plain_cover_of_the_tables_brightness_is_not_taken_for_bare_table() {
        let mut worst = (0usize, String::new());
        let mut judged_places = 0;
        let palms = std::cell::Cell::new(0usize);
        for scenario in Scenario::ALL {
            for surface in Surface::ALL {
                for (k, albedo) in [0.2, 0.42, 0.6].into_iter().enumerate() {
                    let hidden = judged(scenario, surface, |s| {
                        // Every third track tag (the row of tags under one palm apart).
                        let at: Vec<(f64, f64)> = s
                            .tags
                            .iter()
                            .skip(4 + k)
                            .step_by(3)
                            .map(|t| (t.x_mm, t.y_mm))
                            .collect();
                        for (x, y) in at {
                            let mut h = Hand::new(x, y, 90.0);
                            h.height_mm = 12.0;
                            h.albedo = albedo;
                            s.hands.push(h);
                            palms.set(palms.get() + 1);
                        }
                    });
                    judged_places += hidden.len();
                    for (i, _, _, run, _) in &hidden {
                        if *run > worst.0 {
                            worst = (
                                *run,
                                format!("{scenario:?} {surface:?} albedo {albedo} tag {i}"),
                            );
                        }
                    }
                }
            }
        }
        eprintln!(
            "{judged_places} places under a resting palm judged 12 frames each: longest run of Bare {} ({})",
            worst.0, worst.1
        );
        // Each palm hides at least the tag it rests on (`judged` runs `change` once).
        let palms = palms.get();
        assert!(
            judged_places >= palms,
            "{judged_places} places under {palms} palms"
        );
        assert!(
            worst.0 < 3,
            "a palm taken for bare table: {} Bare in a row, {}",
            worst.0,
            worst.1
        );
    }

    /// Tracks laid edge to edge (cards abutting, as players lay them), a resting palm over
    /// part of a row: the rings of each tag cross its neighbours' cards, so the rings'
    /// spread is no measure of the table's, and the grid over a tag half under the palm
    /// still shows its ink and paper. Black-box game 68 (dim, 690 mm) lost such a track:
    /// judged bare table in its 4th missed frame. No tag at most 0.8 visible may get a
    /// single Bare verdict (before the fix: one, on a dim cardboard table).
    #[test]
    fn a_tag_half_under_a_palm_among_edge_to_edge_cards_is_not_taken_for_bare_table() {
        let mut worst = (0usize, String::new());
        let (mut judged_places, mut palms) = (0, 0);
        for scenario in Scenario::ALL {
            for surface in Surface::ALL {
                for (k, dy) in [-52.0, -40.0, 40.0].into_iter().enumerate() {
                    palms += 1;
                    let hidden = judged_on(
                        scenario,
                        surface,
                        |s| {
                            s.tags.retain(|t| t.id <= 3);
                            for (j, x) in [-120.0, -60.0, 0.0, 60.0, 120.0].into_iter().enumerate()
                            {
                                s.tags.push(TagPlacement::new(4 + j as u16, x, -20.0, 0.0));
                            }
                        },
                        |s| {
                            let mut h = Hand::new(25.0 * k as f64 - 25.0, -20.0 + dy, 0.0);
                            h.height_mm = 12.0;
                            s.hands.push(h);
                        },
                        0.8,
                    );
                    judged_places += hidden.len();
                    for (i, _, _, run, _) in &hidden {
                        if *run > worst.0 {
                            worst = (*run, format!("{scenario:?} {surface:?} palm {k} tag {i}"));
                        }
                    }
                }
            }
        }
        eprintln!(
            "{judged_places} places half under a palm judged 12 frames each: longest run of Bare {} ({})",
            worst.0, worst.1
        );
        // Each palm has at least one tag half under it.
        assert!(
            judged_places >= palms,
            "{judged_places} places under {palms} palms"
        );
        assert!(
            worst.0 == 0,
            "a tag half under a palm taken for bare table: {} Bare in a row, {}",
            worst.0,
            worst.1
        );
    }

    /// A uniform disc (a cup seen from above) of grey `level` with a little noise, over tag
    /// `i`, on a table without board tags (so no table frame: planar poses are absent).
    fn cup_stays_covered(level: u8) {
        let mut scene = Scene::board_default(Scenario::Indirect);
        scene.tags.retain(|t| t.id > 2);
        let mut rig = Rig::new(scene);
        let i = rig
            .scene
            .tags
            .iter()
            .position(|t| (t.x_mm - 65.0).abs() < 1.0 && t.y_mm.abs() < 1.0)
            .expect("a track tag at (65, 0)");
        let tags = rig.run(30);
        assert!(
            tags.iter().all(|r| r.planar.is_none()),
            "no table frame expected"
        );
        let c = rig.centre_px(i);
        let rc = rig.truth.tags[i]
            .corners
            .iter()
            .map(|p| (p[0] - c[0]).hypot(p[1] - c[1]))
            .fold(0.0, f64::max);
        // The track seen just before the cover: the one at the tag's image centre.
        let id = rig.scene.tags[i].id;
        let seen: Vec<u16> = tags
            .iter()
            .filter(|r| r.id == id)
            .map(|r| r.track)
            .collect();
        let number = tags
            .iter()
            .filter(|r| r.id == id)
            .min_by(|a, b| {
                let d = |r: &TagReport| {
                    let k = r.corners.expect("seen");
                    let [x, y] = trax_model::tag::centre(&k).map(f64::from);
                    (x - c[0]).hypot(y - c[1])
                };
                d(a).total_cmp(&d(b))
            })
            .map(|r| r.track)
            .unwrap_or_else(|| panic!("tag {i} not reported: {seen:?}"));
        let r = rc * 1.25;
        rig.overlay = Some(Box::new(move |x, y, v| {
            if (x as f64 - c[0]).hypot(y as f64 - c[1]) <= r {
                // Sensor-like noise of about 2 grey levels, from the pixel's own position.
                let n = ((x * 7919 + y * 104_729) % 5) as i32 - 2;
                (level as i32 + n).clamp(0, 255) as u8
            } else {
                v
            }
        }));
        rig.changed();
        for f in 0..90 {
            let tags = rig.step();
            let t = tags.iter().find(|t| t.track == number);
            assert!(
                t.is_some_and(|t| t.state == TrackState::Occluded),
                "level {level}, frame {f} of the cup: {t:?}"
            );
        }
        rig.overlay = None;
        rig.changed();
        let tags = rig.run(3);
        assert!(
            tags.iter()
                .any(|t| t.track == number && t.state == TrackState::Seen),
            "level {level}: the tag came back as another track"
        );
    }

    #[test]
    fn dark_cup_over_a_tag_counts_as_covered() {
        cup_stays_covered(25);
    }

    #[test]
    fn bright_cup_over_a_tag_counts_as_covered() {
        cup_stays_covered(235);
    }
}

/// Every detector limit that a frame hits is named in the pipeline's frame report (and the
/// frame is marked truncated); a frame within every limit names none.
#[test]
fn each_limit_hit_is_named_in_the_frame_report() {
    use trax_sim::render::Renderer;
    use trax_sim::scene::{Scenario, Scene};
    use trax_tracker::detector::LimitHits;
    use trax_tracker::params::{Limits, Params};
    use trax_tracker::pipeline::Pipeline;
    use trax_tracker::view::GrayView;
    let scene = Scene::board_default(Scenario::Indirect);
    let mut renderer = Renderer::new(640, 480).expect("renderer");
    renderer.render(&scene, 3).expect("render");
    let view = GrayView::grey(renderer.pixels(), 640, 480).expect("view");
    let d = Limits::default();
    let none = LimitHits::default();
    let cases = [
        (d, none),
        (
            Limits { max_tags: 4, ..d },
            LimitHits { tags: true, ..none },
        ),
        (
            Limits {
                max_contours: 8,
                ..d
            },
            LimitHits {
                contours: true,
                ..none
            },
        ),
        (
            Limits {
                max_contour_points: 400,
                ..d
            },
            LimitHits {
                contour_points: true,
                ..none
            },
        ),
    ];
    let c = &scene.camera;
    let cam = c.model();
    for (limits, want) in cases {
        let mut p = Pipeline::boxed(&trax_tracker::PipelineConfig {
            width: 640,
            height: 480,
            params: Params::default(),
            limits,
            camera: cam,
            tag_mm: TAG_MM,
            roles: Roles::default(),
            track: TrackParams::default(),
        })
        .expect("tracker storage");
        let r = p.process(&view, 0).expect("frame");
        assert_eq!(r.limits.detector, want, "{limits:?}");
        assert_eq!(r.limits.untracked, 0);
        assert_eq!(r.truncated, want != none, "{limits:?}");
    }
    // Too few track slots: the observations left over are counted, per frame.
    let mut p = Pipeline::boxed(&trax_tracker::PipelineConfig {
        width: 640,
        height: 480,
        params: Params::default(),
        limits: d,
        camera: cam,
        tag_mm: TAG_MM,
        roles: Roles::default(),
        track: TrackParams {
            max_tracks: 10,
            ..TrackParams::default()
        },
    })
    .expect("tracker storage");
    let r = p.process(&view, 0).expect("frame");
    let seen = r.detections().len();
    assert_eq!(
        r.limits.untracked as usize,
        seen - 10,
        "{} detections",
        seen
    );
    assert!(r.truncated);
}

/// Regression (black-box games, 740-830 mm up and tilted 30 degrees, wide-angle lenses):
/// flat, resting tracks at the far edge of the view were reported Lifted for seconds. Their
/// sides are 25 px, so a pixel of corner error moves a single-view pose 40-80 mm in depth;
/// a fixed 12 mm lift threshold took that for a lift (299 of these 3002 reports, 10 %). The
/// threshold now grows with the pose's depth uncertainty and such a pose's tilt is not
/// trusted: 9 reports (0.3 %) remain, all in the dim scene, where noisy corners make the
/// pose itself wrong by 50-130 mm.
#[test]
fn far_small_resting_tags_are_rarely_reported_lifted() {
    use trax_sim::{CameraPlacement, Domain, Renderer, Scenario, Scene};
    use trax_tracker::GrayView;
    let domain = Domain::default();
    let (mut lifted, mut seen) = (0, 0);
    for k in 0..4u64 {
        let scenario = [Scenario::Dim, Scenario::Indirect][k as usize % 2];
        let mut scene = Scene::board_default(scenario);
        scene.camera = domain.lens(40 + k, 640, 480);
        scene.placement = CameraPlacement {
            height_mm: 740.0 + 30.0 * k as f64,
            tilt_deg: 30.0,
            target_mm: [0.0, 0.0],
            yaw_deg: 0.0,
        };
        domain.light_scene(40 + k, &mut scene);
        let c = scene.camera;
        let camera = c.model();
        let mut p = common::setup::pipeline(640, 480, camera, 50.0);
        let mut r = Renderer::new(640, 480).unwrap();
        for f in 0..60u64 {
            r.render(&scene, 900 + 97 * k + f).unwrap();
            let view = GrayView::grey(r.pixels(), 640, 480).unwrap();
            let rep = p.process(&view, f * 33_333).unwrap();
            if f < 10 {
                continue;
            }
            for t in rep.tags() {
                seen += 1;
                lifted += (t.state == TrackState::Lifted) as usize;
            }
        }
    }
    assert!(seen >= 4 * 50 * 12, "only {seen} track reports");
    assert!(
        lifted * 100 <= seen,
        "{lifted} of {seen} reports of resting tags said Lifted"
    );
}
