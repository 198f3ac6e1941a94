//! Instruction count of one detection on the benchmark frame, for `valgrind --tool=callgrind`.
//!
//! Renders the frame of `benches/detect.rs` (640x480, 16 tags, scenario `indirect`, seed 7),
//! runs one warm-up detection, then one detection inside [`measured_detect`], the only
//! function callgrind should count:
//!
//! ```text
//! valgrind --tool=callgrind --toggle-collect='*measured_*' \
//!     target/release/examples/callgrind [SCENARIO] [SEED]
//! ```
//!
//! With `--pipeline` it counts one `Pipeline::process` (detection, poses, table frame and
//! tracks) on the default board scene of `benches/detect.rs` after ten settling frames,
//! inside `measured_process`.
//!
//! With `--features bench-apriltag` and `--apriltag` after the arguments, it counts AprilTag 3
//! instead (tag36h11 frame of the bench, decimation 2, 1 thread) inside `measured_apriltag`:
//! the same toggle pattern `'*measured_*'` covers both. `scripts/bench-tracker.sh` runs it
//! and prints the counts and the hot spots.
//!
//! With `--textured SET N [SCENARIO]` (SET `tuning` or `held_out`) it renders N textured
//! frames ([`trax_sim::textured`]: busy tables, hands, randomised lens and light) of each
//! scenario (or of SCENARIO alone), gives the detector each frame's nominal lens, runs one
//! warm-up detection and then one `measured_detect` per frame, and prints one line per frame
//! in that order. Run it with `--dump-after='*measured_detect*'` so that callgrind writes one
//! dump per frame; `scripts/callgrind-frames.sh` does, and prints the mean, median and worst.

use std::hint::black_box;
use std::process::ExitCode;
use trax_sim::textured::{self, TexturedSet};
use trax_sim::{Renderer, Scenario, Scene};
use trax_tracker::{Detector, GrayView, Limits, Params, Pipeline, Roles, TrackParams};

const W: usize = 640;
const H: usize = 480;

/// The call callgrind counts (kept out of line so `--toggle-collect` can find it).
#[inline(never)]
fn measured_detect(det: &mut Detector, view: &GrayView) -> usize {
    det.detect(black_box(view)).map_or(0, |d| d.len())
}

/// The pipeline call callgrind counts.
#[inline(never)]
fn measured_process(p: &mut Pipeline, view: &GrayView, t_us: u64) -> usize {
    p.process(black_box(view), t_us)
        .map_or(0, |r| r.tags().len())
}

/// One steady-state `Pipeline::process` on the default board scene.
fn pipeline() -> ExitCode {
    let scene = Scene::board_default(Scenario::Indirect);
    let rendered = Renderer::new(W, H).and_then(|mut r| {
        r.render(&scene, 7)?;
        Ok(r.pixels().to_vec())
    });
    let Ok(pixels) = rendered else {
        eprintln!("callgrind: cannot render the board scene");
        return ExitCode::FAILURE;
    };
    let Ok(view) = GrayView::grey(&pixels, W, H) else {
        eprintln!("callgrind: the rendered frame is not {W}x{H}");
        return ExitCode::FAILURE;
    };
    let c = &scene.camera;
    let camera = c.model();
    let mut p = Pipeline::boxed(&trax_tracker::PipelineConfig {
        width: W,
        height: H,
        params: Params::default(),
        limits: Limits::default(),
        camera,
        tag_mm: scene.tags[0].size_mm as f32,
        roles: Roles::default(),
        track: TrackParams::default(),
    })
    .expect("tracker storage");
    let mut t_us = 0;
    for _ in 0..10 {
        t_us += 33_333;
        let _ = p.process(&view, t_us);
    }
    let tags = measured_process(&mut p, &view, t_us + 33_333);
    println!("pipeline: default board, {tags} tags reported");
    ExitCode::SUCCESS
}

#[cfg(feature = "bench-apriltag")]
#[path = "../benches/common/apriltag_frame.rs"]
mod apriltag_frame;

/// The AprilTag call callgrind counts.
#[cfg(feature = "bench-apriltag")]
#[inline(never)]
fn measured_apriltag(
    det: &mut apriltag::Detector,
    img: &apriltag::Image,
) -> Vec<apriltag::Detection> {
    det.detect(black_box(img))
}

/// One `measured_detect` per textured frame: `args` are SET N [SCENARIO].
fn textured_frames(args: &[String]) -> ExitCode {
    let usage = "callgrind: --textured needs SET N [SCENARIO] (SET tuning or held_out)";
    let Some(set) = args.first().and_then(|s| TexturedSet::from_name(s)) else {
        eprintln!("{usage}");
        return ExitCode::FAILURE;
    };
    let Some(n) = args.get(1).and_then(|s| s.parse::<u64>().ok()) else {
        eprintln!("{usage}");
        return ExitCode::FAILURE;
    };
    let scenarios: Vec<Scenario> = match args.get(2).map(|s| Scenario::from_name(s)) {
        None => Scenario::ALL.to_vec(),
        Some(Ok(s)) => vec![s],
        Some(Err(e)) => {
            eprintln!("callgrind: {e}");
            return ExitCode::FAILURE;
        }
    };
    let Ok(mut renderer) = Renderer::new(textured::WIDTH, textured::HEIGHT) else {
        eprintln!("callgrind: cannot build the renderer");
        return ExitCode::FAILURE;
    };
    let (w, h) = (textured::WIDTH, textured::HEIGHT);
    let mut det =
        Detector::boxed(w, h, Params::default(), Limits::default()).expect("tracker storage");
    let mut frame = 0;
    for s in scenarios {
        for k in 0..n {
            let seed = textured::seed(set, s, k);
            let drawn = textured::scene(s, seed).and_then(|(scene, nominal)| {
                renderer.render(&scene, seed)?;
                Ok((scene, nominal))
            });
            let (scene, nominal) = match drawn {
                Ok(d) => d,
                Err(e) => {
                    eprintln!("callgrind: cannot render textured frame {seed}: {e}");
                    return ExitCode::FAILURE;
                }
            };
            let Ok(view) = GrayView::grey(renderer.pixels(), w, h) else {
                eprintln!("callgrind: the rendered frame is not {w}x{h}");
                return ExitCode::FAILURE;
            };
            det.set_lens(Some(nominal.model()));
            let warm = det.detect(&view).map_or(0, |d| d.len());
            let tags = measured_detect(&mut det, &view);
            let st = det.stats();
            println!(
                "frame {frame} set {} scenario {} k {k} seed {seed} surface {} fingers {} hands {} tags {tags} warm {warm} borders {} windows {} rescued {}",
                set.name(),
                s.name(),
                scene.surface.name(),
                scene.occluders.len(),
                scene.hands.len(),
                st.contours,
                st.spent.windows,
                st.rescued
            );
            frame += 1;
        }
    }
    ExitCode::SUCCESS
}

fn main() -> ExitCode {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "--pipeline") {
        return pipeline();
    }
    if let Some(i) = args.iter().position(|a| a == "--textured") {
        return textured_frames(&args[i + 1..]);
    }
    let april = args.iter().any(|a| a == "--apriltag");
    args.retain(|a| a != "--apriltag");
    let name = args.first().map_or("indirect", String::as_str);
    let scenario = match Scenario::from_name(name) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("callgrind: {e}");
            return ExitCode::FAILURE;
        }
    };
    let seed = match args.get(1).map(|s| s.parse::<u64>()) {
        None => 7,
        Some(Ok(s)) => s,
        Some(Err(_)) => {
            eprintln!("callgrind: seed {:?} is not a whole number", args[1]);
            return ExitCode::FAILURE;
        }
    };
    let frame = Scene::random(seed, scenario, 16, W, H)
        .and_then(|scene| {
            let mut r = Renderer::new(W, H)?;
            let truth = r.render(&scene, seed)?;
            let corners: Vec<[[f64; 2]; 4]> = truth.tags.iter().map(|t| t.corners).collect();
            Ok((scene, corners, r.pixels().to_vec()))
        })
        .map_err(|e| format!("{e}"));
    let (scene, corners, pixels) = match frame {
        Ok(f) => f,
        Err(e) => {
            eprintln!("callgrind: cannot render the frame: {e}");
            return ExitCode::FAILURE;
        }
    };
    if april {
        #[cfg(feature = "bench-apriltag")]
        {
            let img = apriltag_frame::image(&apriltag_frame::frame(&scene, &corners, seed), W, H);
            let mut det = apriltag_frame::detector();
            let warm = apriltag_frame::correct(&det.detect(&img), &corners);
            let found = apriltag_frame::correct(&measured_apriltag(&mut det, &img), &corners);
            println!(
                "apriltag {}: seed {seed}, {found} tags right (warm-up {warm})",
                scenario.name()
            );
            return ExitCode::SUCCESS;
        }
        #[cfg(not(feature = "bench-apriltag"))]
        {
            let _ = (&scene, &corners);
            eprintln!(
                "callgrind: --apriltag needs the example built with --features bench-apriltag"
            );
            return ExitCode::FAILURE;
        }
    }
    let Ok(view) = GrayView::grey(&pixels, W, H) else {
        eprintln!("callgrind: the rendered frame is not {W}x{H}");
        return ExitCode::FAILURE;
    };
    let mut det =
        Detector::boxed(W, H, Params::default(), Limits::default()).expect("tracker storage");
    // Warm-up: the first frame touches every buffer, as a running box has.
    let warm = det.detect(&view).map_or(0, |d| d.len());
    let tags = measured_detect(&mut det, &view);
    println!(
        "{}: seed {seed}, {tags} tags (warm-up {warm}), {} borders traced, {} second-chance windows ({} tags)",
        scenario.name(),
        det.stats().contours,
        det.stats().spent.windows,
        det.stats().rescued
    );
    ExitCode::SUCCESS
}
