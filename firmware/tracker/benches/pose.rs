//! Per-tag geometry costs: pose, planar pose, table frame from 16 tags, one tracker update.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use trax_tracker::camera::CameraModel;
use trax_tracker::pose::{estimate_pose, object_points};
use trax_tracker::table::{Roles, TableFrame, TableParams, TagGeometry};
use trax_tracker::track::{Observation, TrackParams, Tracker};

/// Corners of a flat tag at board (x, y) mm seen by a camera 620 mm away, tilted 25 deg.
fn corners(cam: &CameraModel, x: f32, y: f32, theta: f32) -> [[f32; 2]; 4] {
    let a = 25f32.to_radians();
    let (s, c) = theta.to_radians().sin_cos();
    object_points(50.0).map(|o| {
        let b = [x + c * o[0] + s * o[1], y + s * o[0] - c * o[1]];
        let p = [
            b[0] - 200.0,
            a.cos() * (b[1] - 140.0),
            620.0 + a.sin() * (b[1] - 140.0),
        ];
        cam.project(p)
    })
}

fn geometry(c: &mut Criterion) {
    let cam = CameraModel {
        dist: [-0.2, 0.05, 0.0, 0.0, 0.0],
        ..CameraModel::default()
    };
    let px = corners(&cam, 120.0, 90.0, 30.0);
    c.bench_function("estimate_pose (one tag, distorted camera)", |b| {
        b.iter(|| estimate_pose(&cam, black_box(&px), 50.0))
    });
    let places: Vec<(u16, f32, f32)> = (0..16)
        .map(|k| match k {
            0 => (0, 0.0, 0.0),
            1 => (1, 400.0, 0.0),
            2 => (2, 400.0, 280.0),
            _ => (
                3 + k as u16 % 10,
                40.0 + 22.0 * k as f32,
                40.0 + 13.0 * k as f32,
            ),
        })
        .collect();
    let tags: Vec<TagGeometry> = places
        .iter()
        .map(|&(id, x, y)| {
            let px = corners(&cam, x, y, 10.0 * id as f32);
            TagGeometry {
                id,
                pose: estimate_pose(&cam, &px, 50.0).expect("pose"),
                norm: px.map(|p| cam.undistort(p)),
                depth_slack_mm: 0.0,
                side_mm: 50.0,
            }
        })
        .collect();
    let params = TableParams::default();
    c.bench_function("TableFrame::from_tags (16 tags)", |b| {
        b.iter(|| TableFrame::from_tags(black_box(&tags), &Roles::default(), &params, None))
    });
    let table = TableFrame::from_tags(&tags, &Roles::default(), &params, None).expect("table");
    c.bench_function("TableFrame::planar (one tag)", |b| {
        b.iter(|| table.planar(black_box(&tags[5].norm), 50.0))
    });
    let obs: Vec<Observation> = tags
        .iter()
        .map(|t| Observation {
            id: t.id,
            corners: t.norm.map(|n| [n[0] * 560.0 + 319.5, n[1] * 560.0 + 239.5]),
            pose: Some(t.pose),
            planar: table.planar(&t.norm, 50.0).map(|p| p.0),
            lifted: false,
            quality: 1.0,
            known_for: None,
            hidden_corners: 0,
            outline_seen: 100,
        })
        .collect();
    let mut tracker = Tracker::boxed(TrackParams::default(), 32).expect("tracker storage");
    c.bench_function("Tracker::update (16 resting tags)", |b| {
        b.iter(|| tracker.update(black_box(&obs)).len())
    });
}

criterion_group!(benches, geometry);
criterion_main!(benches);
