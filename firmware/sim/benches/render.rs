//! Render time per frame: 640x480, 16 tags, several scenarios.
//!
//! Criterion reports wall time, which a loaded machine inflates; the bench also prints the
//! thread's CPU time per frame (from /proc/thread-self/stat, Linux only) over 100 frames.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use trax_sim::{Renderer, Scenario, Scene};

/// User + system CPU time of this thread in seconds, if /proc says.
fn thread_cpu_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    let rest = s.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn scene(scenario: Scenario) -> Scene {
    Scene::random(7, scenario, 16, 640, 480).unwrap_or_else(|e| panic!("bench scene: {e}"))
}

fn render(c: &mut Criterion) {
    let scenarios = [
        Scenario::Indirect,
        Scenario::DirectSpot,
        Scenario::HalfShadow,
    ];
    for scenario in scenarios {
        let scene = scene(scenario);
        let mut r = Renderer::new(640, 480).unwrap_or_else(|e| panic!("renderer: {e}"));
        let mut seed = 0u64;
        c.bench_function(
            &format!("render_640x480_16_tags_{}", scenario.name()),
            |b| {
                b.iter(|| {
                    seed += 1;
                    black_box(r.render(black_box(&scene), seed).map(|t| t.tags.len()))
                })
            },
        );
    }
    let board = Scene::board_default(Scenario::Indirect);
    let mut r = Renderer::new(640, 480).unwrap_or_else(|e| panic!("renderer: {e}"));
    c.bench_function("render_board_default_16_tags", |b| {
        b.iter(|| black_box(r.render(black_box(&board), 3).map(|t| t.tags.len())))
    });
    for scenario in scenarios {
        let scene = scene(scenario);
        let _ = r.render(&scene, 0);
        if let Some(t0) = thread_cpu_s() {
            let n = 100;
            for k in 0..n {
                let _ = black_box(r.render(black_box(&scene), k));
            }
            if let Some(t1) = thread_cpu_s() {
                println!(
                    "cpu time per frame, {}: {:.2} ms ({n} frames)",
                    scenario.name(),
                    (t1 - t0) * 1e3 / n as f64
                );
            }
        }
    }
}

criterion_group!(benches, render);
criterion_main!(benches);
