//! Tracks across frames: confirmation, occlusion, repeated IDs, resting jitter, following
//! moves and recovery from gross errors, on planar poses computed by the real geometry from
//! projected corners with Gaussian noise. Figures are printed with `--nocapture`.

use trax_tracker::camera::CameraModel;
use trax_tracker::pose::{estimate_pose, object_points};
use trax_tracker::table::{wrap_deg, Roles, TableFrame, TableParams, TagGeometry};
use trax_tracker::track::{Observation, TrackParams, TrackState, Tracker};

struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn gauss(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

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
        let a = 25f64.to_radians();
        let r = [
            [1.0, 0.0, 0.0],
            [0.0, a.cos(), -a.sin()],
            [0.0, a.sin(), a.cos()],
        ];
        let c = [200.0, 140.0 * a.cos(), 140.0 * a.sin()];
        let t = [-c[0], -c[1], 620.0 - c[2]];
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
        let mut rng = Rng(1);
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
            }
        })
        .collect();
        w.table = TableFrame::from_tags(&board, &Roles::default(), &TableParams::default(), None)
            .expect("table");
        w
    }

    /// Pixel corners of a flat tag at board (x, y, theta), with noise `sigma` px.
    fn corners(&self, x: f64, y: f64, theta: f64, rng: &mut Rng, sigma: f64) -> [[f32; 2]; 4] {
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
    let mut rng = Rng(2);
    let mut tr = Tracker::new(TrackParams::default(), 32);
    let a = w.observe(4, w.corners(100.0, 100.0, 0.0, &mut rng, 0.1));
    assert!(tr.update(&[a]).is_empty(), "reported after one frame");
    let r = tr
        .update(&[w.observe(4, w.corners(101.0, 100.0, 0.0, &mut rng, 0.1))])
        .to_vec();
    assert_eq!(r.len(), 1);
    assert_eq!((r[0].id, r[0].state), (4, TrackState::Seen));
    // A tag that appears at two far places in two frames is not confirmed.
    let mut tr = Tracker::new(TrackParams::default(), 32);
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
    let mut rng = Rng(3);
    let params = TrackParams {
        occluded_frames: 5,
        ..TrackParams::default()
    };
    let mut tr = Tracker::new(params, 32);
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
    let mut tr = Tracker::new(params, 32);
    for _ in 0..5 {
        tr.update(&[w.observe(7, w.corners(200.0, 150.0, 30.0, &mut rng, 0.1))]);
    }
    let number = tr.reports()[0].track;
    tr.update(&[]);
    tr.update(&[]);
    let r = tr.update(&[w.observe(7, w.corners(203.0, 150.0, 30.0, &mut rng, 0.1))]);
    assert_eq!((r[0].track, r[0].state), (number, TrackState::Seen));
}

#[test]
fn one_id_at_two_places_gives_two_tracks_and_duplicates_do_not() {
    let w = World::new();
    let mut rng = Rng(4);
    let mut tr = Tracker::new(TrackParams::default(), 32);
    for k in 0..6 {
        let dx = k as f64 * 3.0;
        let a = w.observe(9, w.corners(60.0 + dx, 60.0, 0.0, &mut rng, 0.1));
        let b = w.observe(9, w.corners(330.0 - dx, 220.0, 90.0, &mut rng, 0.1));
        // A duplicate detection of the first tag a few pixels off (e.g. a reflection).
        let mut dup = a;
        for c in dup.corners.iter_mut() {
            c[0] += 6.0;
        }
        tr.update(&[b, dup, a]);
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

#[test]
fn resting_tag_jitter_is_below_a_tenth_of_a_mm_and_005_deg() {
    let w = World::new();
    for sigma in [0.1, 0.2] {
        let mut rng = Rng(5);
        let mut tr = Tracker::new(TrackParams::default(), 32);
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
    let mut rng = Rng(6);
    let mut tr = Tracker::new(TrackParams::default(), 32);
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
    let mut rng = Rng(7);
    let mut tr = Tracker::new(TrackParams::default(), 32);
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
    let mut rng = Rng(8);
    let params = TrackParams {
        max_tracks: 3,
        ..TrackParams::default()
    };
    let mut tr = Tracker::new(params, 4);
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
    assert!(tr.dropped() >= 3, "dropped {}", tr.dropped());
}
