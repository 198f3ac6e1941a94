//! Helpers shared by the simulator's tests.
#![allow(dead_code)]

use trax_sim::{Camera, CameraPlacement, Renderer, Scenario, Scene, TagPlacement};

/// A noise-free, sharp scene: one camera, even light, no tags yet.
pub fn clean_scene(camera: Camera, placement: CameraPlacement) -> Scene {
    let mut s = Scene::new(camera, placement, Scenario::Indirect);
    s.noise = false;
    s.defocus_px = 0.0;
    s
}

/// Linear sensor value of the image at (x, y), bilinear between pixel centres.
pub fn linear_at(px: &[u8], w: usize, h: usize, x: f64, y: f64) -> f64 {
    let xf = x.clamp(0.0, (w - 1) as f64);
    let yf = y.clamp(0.0, (h - 1) as f64);
    let x0 = (xf as usize).min(w - 2);
    let y0 = (yf as usize).min(h - 2);
    let ax = xf - x0 as f64;
    let ay = yf - y0 as f64;
    let g = |x: usize, y: usize| trax_sim::tone_inverse(px[y * w + x] as f64);
    let top = g(x0, y0) * (1.0 - ax) + g(x0 + 1, y0) * ax;
    let bot = g(x0, y0 + 1) * (1.0 - ax) + g(x0 + 1, y0 + 1) * ax;
    top * (1.0 - ay) + bot * ay
}

/// Projects tag point (u, v) (tag mm) of `t` to the image.
pub fn project_tag_point(scene: &Scene, t: &TagPlacement, u: f64, v: f64) -> [f64; 2] {
    let w = t.to_world([u, v, 0.0]);
    scene
        .camera
        .project(scene.placement.to_camera(w))
        .unwrap_or_else(|| panic!("tag point ({u}, {v}) does not project"))
}

/// For each outer-square side of tag `t`, at several points along it, the signed distance
/// (px, along the image normal) between where the rendered intensity crosses the mid-level of
/// ink and paper and where the side projects. Returns every offset.
pub fn edge_offsets(r: &Renderer, scene: &Scene, t: &TagPlacement) -> Vec<f64> {
    let (w, h) = (r.width(), r.height());
    let px = r.pixels();
    let half = t.size_mm / 2.0;
    let mut out = Vec::new();
    // Sides as (start, end) in tag mm, walked so that the tag's inside is on one side.
    let sides = [
        ([-half, half], [half, half]),
        ([half, half], [half, -half]),
        ([half, -half], [-half, -half]),
        ([-half, -half], [-half, half]),
    ];
    for (a, b) in sides {
        for k in 1..8 {
            let f = k as f64 / 8.0;
            let p = [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f];
            let q = [
                a[0] + (b[0] - a[0]) * (f + 0.01),
                a[1] + (b[1] - a[1]) * (f + 0.01),
            ];
            let ip = project_tag_point(scene, t, p[0], p[1]);
            let iq = project_tag_point(scene, t, q[0], q[1]);
            let (tx, ty) = (iq[0] - ip[0], iq[1] - ip[1]);
            let len = (tx * tx + ty * ty).sqrt();
            let mut n = [-ty / len, tx / len];
            // Point the normal outward: toward where the tag centre is not.
            let c = project_tag_point(scene, t, 0.0, 0.0);
            if (c[0] - ip[0]) * n[0] + (c[1] - ip[1]) * n[1] > 0.0 {
                n = [-n[0], -n[1]];
            }
            let at = |s: f64| linear_at(px, w, h, ip[0] + s * n[0], ip[1] + s * n[1]);
            let inside = at(-1.6);
            let outside = at(1.6);
            let mid = 0.5 * (inside + outside);
            // Walk outward in small steps and interpolate the crossing.
            let mut prev = (-1.5, at(-1.5));
            let mut found = None;
            let mut s = -1.5;
            while s < 1.5 {
                s += 0.05;
                let v = at(s);
                if (prev.1 - mid) * (v - mid) <= 0.0 && v != prev.1 {
                    found = Some(prev.0 + (s - prev.0) * (mid - prev.1) / (v - prev.1));
                    break;
                }
                prev = (s, v);
            }
            out.push(found.unwrap_or(f64::INFINITY));
        }
    }
    out
}
