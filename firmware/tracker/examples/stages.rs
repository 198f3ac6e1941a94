//! Per-stage detection time on one simulated 640x480 frame with 16 tags.
//!
//! `cargo run --release -p trax-tracker --example stages -- [SCENARIO] [REPEATS]`; with
//! `--once` it detects a single time (for `valgrind --tool=callgrind` instruction counts).

use std::time::Instant;
use trax_sim::{Renderer, Scenario, Scene};
use trax_tracker::{Detector, GrayView, Limits, Params};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scenario = Scenario::from_name(args.get(1).map(String::as_str).unwrap_or("indirect"))
        .unwrap_or(Scenario::Indirect);
    let once = args.iter().any(|a| a == "--once");
    let reps: usize = if once {
        1
    } else {
        args.get(2).and_then(|s| s.parse().ok()).unwrap_or(200)
    };
    let (w, h) = (640, 480);
    let mut renderer = Renderer::new(w, h).expect("renderer");
    let scene = Scene::random(7, scenario, 16, w, h).expect("scene");
    renderer.render(&scene, 7).expect("render");
    let view = GrayView::grey(renderer.pixels(), w, h).expect("view");
    let mut det =
        Detector::boxed(w, h, Params::default(), Limits::default()).expect("tracker storage");
    // Warm up: the first frame touches every buffer.
    det.detect(&view).expect("detect");
    let origin = Instant::now();
    let mut clock = || origin.elapsed().as_nanos() as u64;
    let mut t = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    let mut tags = 0;
    for _ in 0..reps {
        tags = det.detect_timed(&view, &mut clock).expect("detect").len();
        let s = det.stats().times;
        t[0].push(s.threshold);
        t[1].push(s.contours);
        t[2].push(s.decode);
        t[3].push(s.threshold + s.contours + s.decode);
    }
    let med = |v: &mut Vec<u64>| {
        v.sort_unstable();
        v[v.len() / 2] as f64 / 1e6
    };
    println!(
        "{}: {tags} tags, {} borders traced; median ms: threshold {:.3}, contours {:.3}, decode {:.3}, total {:.3}",
        scenario.name(),
        det.stats().contours,
        med(&mut t[0]),
        med(&mut t[1]),
        med(&mut t[2]),
        med(&mut t[3])
    );
}
