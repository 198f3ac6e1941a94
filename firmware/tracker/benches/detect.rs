//! Detection speed on one simulated 640x480 frame with 16 tags: whole frame, each stage, the
//! full pipeline on the default board, and (with `--features bench-apriltag`) AprilTag 3 on
//! the same frame drawn with tag36h11 tags at the same corners.
//!
//! `cargo bench -p trax-tracker --bench detect [--features bench-apriltag]`;
//! `scripts/bench-tracker.sh` runs it and prints a summary. Stage times come from
//! `Detector::detect_timed` with a nanosecond clock, fed to criterion through `iter_custom`,
//! so each stage gets criterion's own median and confidence interval.
//!
//! The `textured` group times six held-out textured frames ([`trax_sim::textured`]: busy
//! tables, hands; frame 0 of each lighting scenario), one benchmark per frame
//! (`textured/<scenario>`) so each frame's median and the worst of them show, and
//! `textured/all_six`, one pass over the six (its time / 6 is their mean).

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::time::{Duration, Instant};
use trax_sim::textured::{self, TexturedSet};
use trax_sim::{Renderer, Scenario, Scene};
use trax_tracker::camera::CameraModel;
use trax_tracker::pipeline::Pipeline;
use trax_tracker::table::Roles;
use trax_tracker::track::TrackParams;
use trax_tracker::{Detector, GrayView, Limits, Params};

const W: usize = 640;
const H: usize = 480;
const TAGS: usize = 16;
/// Scene and noise seed of the benchmark frame (the same as `examples/stages.rs`).
const SEED: u64 = 7;

/// The benchmark frame: its scene, its pixels and the truth corners of its tags.
struct Frame {
    scene: Scene,
    pixels: Vec<u8>,
    corners: Vec<[[f64; 2]; 4]>,
}

fn frame() -> Frame {
    let scene = Scene::random(SEED, Scenario::Indirect, TAGS, W, H).expect("benchmark scene");
    let mut renderer = Renderer::new(W, H).expect("renderer");
    let truth = renderer.render(&scene, SEED).expect("render");
    Frame {
        pixels: renderer.pixels().to_vec(),
        corners: truth.tags.iter().map(|t| t.corners).collect(),
        scene,
    }
}

/// Nanoseconds since the first call: the clock `detect_timed` reads between stages.
fn ns_clock() -> impl FnMut() -> u64 {
    let origin = Instant::now();
    move || origin.elapsed().as_nanos() as u64
}

fn trax9(c: &mut Criterion, f: &Frame) {
    let view = GrayView::grey(&f.pixels, W, H).expect("view");
    let mut det =
        Detector::boxed(W, H, Params::default(), Limits::default()).expect("tracker storage");
    let found = det.detect(&view).expect("detect").len();
    println!("trax9: {found} of {TAGS} tags detected on the benchmark frame");

    let mut g = c.benchmark_group("trax9");
    g.bench_function("detect", |b| {
        b.iter(|| det.detect(black_box(&view)).map(|d| d.len()))
    });
    // One criterion benchmark per stage: each iteration runs the whole frame and counts only
    // that stage's time, so the stages see the same cache state as in a real frame.
    type Pick = fn(&trax_tracker::detector::StageTimes) -> u64;
    let stages: [(&str, Pick); 3] = [
        ("threshold", |t| t.threshold),
        ("contours", |t| t.contours),
        ("decode", |t| t.decode),
    ];
    for (name, pick) in stages {
        g.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let mut clock = ns_clock();
                let mut ns = 0u64;
                for _ in 0..iters {
                    let _ = black_box(det.detect_timed(black_box(&view), &mut clock));
                    ns += pick(&det.stats().times);
                }
                Duration::from_nanos(ns)
            })
        });
    }
    g.finish();
}

fn camera_model(scene: &Scene) -> CameraModel {
    let c = &scene.camera;
    c.model()
}

fn pipeline(c: &mut Criterion) {
    let scene = Scene::board_default(Scenario::Indirect);
    let mut renderer = Renderer::new(W, H).expect("renderer");
    renderer.render(&scene, SEED).expect("render");
    let view = GrayView::grey(renderer.pixels(), W, H).expect("view");
    let mut p = Pipeline::boxed(&trax_tracker::PipelineConfig {
        width: W,
        height: H,
        params: Params::default(),
        limits: Limits::default(),
        camera: camera_model(&scene),
        tag_mm: scene.tags[0].size_mm as f32,
        roles: Roles::default(),
        track: TrackParams::default(),
    })
    .expect("tracker storage");
    // Settle the tracks and the table frame so the timed frames are steady-state ones.
    let mut t_us = 0u64;
    for _ in 0..10 {
        t_us += 33_333;
        p.process(&view, t_us).expect("frame");
    }
    let r = p.report();
    println!(
        "pipeline: {} of {} board tags detected, {} tracks, table {}",
        r.detections().len(),
        scene.tags.len(),
        r.tags().len(),
        if r.table.is_some() {
            "found"
        } else {
            "missing"
        }
    );
    // Default board: detection, poses, table frame and tracks of 16 tags.
    let mut g = c.benchmark_group("pipeline");
    g.bench_function("process", |b| {
        b.iter(|| {
            t_us += 33_333;
            p.process(black_box(&view), t_us).map(|r| r.tags().len())
        })
    });
    g.finish();
}

/// One held-out textured frame: its scenario, its pixels and the nominal lens.
struct Textured {
    scenario: Scenario,
    pixels: Vec<u8>,
    lens: CameraModel,
}

fn textured_frames() -> Vec<Textured> {
    let mut renderer = Renderer::new(textured::WIDTH, textured::HEIGHT).expect("textured renderer");
    Scenario::ALL
        .into_iter()
        .map(|s| {
            let seed = textured::seed(TexturedSet::HeldOut, s, 0);
            let (scene, nominal) = textured::scene(s, seed).expect("textured scene");
            renderer.render(&scene, seed).expect("render");
            Textured {
                scenario: s,
                pixels: renderer.pixels().to_vec(),
                lens: nominal.model(),
            }
        })
        .collect()
}

fn textured(c: &mut Criterion) {
    let (w, h) = (textured::WIDTH, textured::HEIGHT);
    let frames = textured_frames();
    let mut det =
        Detector::boxed(w, h, Params::default(), Limits::default()).expect("tracker storage");
    let mut g = c.benchmark_group("textured");
    for f in &frames {
        let view = GrayView::grey(&f.pixels, w, h).expect("view");
        det.set_lens(Some(f.lens));
        let found = det.detect(&view).expect("detect").len();
        println!(
            "textured {}: held-out frame 0, {found} tags detected",
            f.scenario.name()
        );
        g.bench_function(f.scenario.name(), |b| {
            b.iter(|| det.detect(black_box(&view)).map(|d| d.len()))
        });
    }
    let views: Vec<GrayView> = frames
        .iter()
        .map(|f| GrayView::grey(&f.pixels, w, h).expect("view"))
        .collect();
    g.bench_function("all_six", |b| {
        b.iter(|| {
            let mut n = 0;
            for (f, view) in frames.iter().zip(&views) {
                det.set_lens(Some(f.lens));
                n += det.detect(black_box(view)).map_or(0, |d| d.len());
            }
            n
        })
    });
    g.finish();
}

#[cfg(feature = "bench-apriltag")]
#[path = "common/apriltag_frame.rs"]
mod apriltag_frame;

#[cfg(feature = "bench-apriltag")]
fn april(c: &mut Criterion, f: &Frame) {
    let pixels = apriltag_frame::frame(&f.scene, &f.corners, SEED);
    let img = apriltag_frame::image(&pixels, W, H);
    let mut det = apriltag_frame::detector();
    let found = apriltag_frame::correct(&det.detect(&img), &f.corners);
    println!(
        "apriltag: {found} of {} tag36h11 tags detected (decimate 2, 1 thread)",
        f.corners.len()
    );
    if std::env::var_os("TRAX_BENCH_DUMP").is_some() {
        let path = std::env::temp_dir().join("trax-bench-apriltag.pgm");
        let mut pgm = format!("P5\n{W} {H}\n255\n").into_bytes();
        pgm.extend_from_slice(&pixels);
        if std::fs::write(&path, pgm).is_ok() {
            println!("apriltag frame written to {}", path.display());
        }
    }
    let mut g = c.benchmark_group("apriltag");
    g.bench_function("detect", |b| b.iter(|| det.detect(black_box(&img)).len()));
    g.finish();
}

fn benches(c: &mut Criterion) {
    let f = frame();
    trax9(c, &f);
    pipeline(c);
    textured(c);
    #[cfg(feature = "bench-apriltag")]
    april(c, &f);
    #[cfg(not(feature = "bench-apriltag"))]
    {
        let _ = (&f.scene, &f.corners);
        println!("apriltag: skipped (run with --features bench-apriltag)");
    }
}

criterion_group! {
    name = detect;
    config = Criterion::default()
        .warm_up_time(Duration::from_secs(2))
        .measurement_time(Duration::from_secs(5));
    targets = benches
}
criterion_main!(detect);
