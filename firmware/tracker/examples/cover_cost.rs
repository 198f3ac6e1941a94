//! What covered-versus-removed costs per frame: the pipeline's track stage on the default
//! board with every tag resting, then with two hands hiding six tags.
//!
//! `cargo run --release -p trax-tracker --example cover_cost [-- FRAMES [resting|hidden]]`
//! (default 400 frames per case, the first quarter not timed; both cases; the hidden case
//! starts from the tracks of the resting one). Wall-clock figures on a shared machine are noisy;
//! instruction counts of the tracker alone are steady:
//! `valgrind --tool=callgrind --toggle-collect='*Tracker*update_in*'
//! target/release/examples/cover_cost 40`.

use trax_sim::render::Renderer;
use trax_sim::scene::{Hand, Scenario, Scene};
use trax_tracker::params::{Limits, Params};
use trax_tracker::pipeline::Pipeline;
use trax_tracker::table::Roles;
use trax_tracker::track::TrackParams;
use trax_tracker::view::GrayView;

const W: usize = 640;
const H: usize = 480;

fn main() -> Result<(), String> {
    let only = std::env::args().nth(2);
    let frames: u64 = match std::env::args().nth(1) {
        Some(a) => a.parse().map_err(|_| format!("{a} is not a frame count"))?,
        None => 400,
    };
    let mut scene = Scene::board_default(Scenario::Indirect);
    let c = &scene.camera;
    let cam = c.model();
    let size = scene.tags[0].size_mm as f32;
    let mut renderer = Renderer::new(W, H).map_err(|e| e.to_string())?;
    renderer.render(&scene, 1).map_err(|e| e.to_string())?;
    let bare = renderer.pixels().to_vec();
    scene.hands.push(Hand::new(-45.0, 85.0, -90.0));
    scene.hands.push(Hand::new(110.0, 10.0, 0.0));
    renderer.render(&scene, 2).map_err(|e| e.to_string())?;
    let hands = renderer.pixels().to_vec();
    let start = std::time::Instant::now();
    let mut clock = move || start.elapsed().as_nanos() as u64;
    let mut p = Pipeline::boxed(&trax_tracker::PipelineConfig {
        width: W,
        height: H,
        params: Params::default(),
        limits: Limits::default(),
        camera: cam,
        tag_mm: size,
        roles: Roles::default(),
        track: TrackParams::default(),
    })
    .map_err(|e| e.to_string())?;
    let mut k = 0u64;
    let cases = [
        ("all resting", &bare, "resting"),
        ("6 hidden by hands", &hands, "hidden"),
    ];
    for (name, px, _) in cases
        .iter()
        .filter(|c| only.as_deref().is_none_or(|o| o == c.2))
    {
        let view = GrayView::grey(px, W, H).map_err(|e| e.to_string())?;
        let (mut track, mut n) = (0u64, 0u64);
        for i in 0..frames {
            k += 1;
            let r = p
                .process_timed(&view, k * 33_333, &mut clock)
                .map_err(|e| e.to_string())?;
            // The first quarter settles the tracks (and the cover's verdicts).
            if i >= frames / 4 {
                track += r.times.track;
                n += 1;
            }
        }
        println!(
            "{name}: track stage {:.1} us per frame, {} tags reported",
            track as f64 / n as f64 / 1000.0,
            p.report().tags().len()
        );
    }
    Ok(())
}
