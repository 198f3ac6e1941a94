//! Every detection (and pipeline report) of a fixed set of frames, printed exactly (Debug of
//! f32 round-trips), so two builds can be compared byte for byte:
//!
//! ```text
//! cargo run --release -p trax-tracker --example dump_detections -- FRAMES > out.txt
//! ```
//!
//! Detector: `FRAMES` tuning frames of each scenario, reference and randomised scenes (the
//! randomised ones with the nominal lens, as `eval` runs them). Pipeline: a sequence of
//! board scenes per scenario, with a tag moving, a hand coming over two tags and a tag taken
//! away.

#[path = "../tests/common/eval.rs"]
mod eval;

use eval::{model, scene, seed, Scenes, TUNE};
use trax_sim::{Hand, Renderer, Scenario, Scene};
use trax_tracker::{Detector, GrayView, Limits, Params, Pipeline, Roles, TrackParams};

fn main() {
    let frames: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(8);
    let (w, h) = (640, 480);
    let mut renderer = Renderer::new(w, h).expect("renderer");
    let mut det = Detector::boxed(w, h, Params::default(), Limits::default()).expect("storage");
    for kind in [Scenes::Reference, Scenes::Randomised] {
        for s in Scenario::ALL {
            for k in 0..frames {
                let sd = seed(TUNE, s, k);
                let (sc, nominal) = scene(kind, s, sd);
                det.set_lens((kind == Scenes::Randomised).then(|| model(&nominal)));
                renderer.render(&sc, sd).expect("render");
                let view = GrayView::grey(renderer.pixels(), w, h).expect("view");
                let found = det.detect(&view).expect("detect").to_vec();
                let st = *det.stats();
                println!(
                    "{kind:?} {} seed {sd}: contours {} quads {} tags {} trunc {} noise {} edge {} smoothed {}",
                    s.name(),
                    st.contours,
                    st.quads,
                    st.tags,
                    st.truncated,
                    st.noise,
                    st.edge_range,
                    st.smoothed
                );
                for d in &found {
                    println!("  {d:?}");
                }
            }
        }
    }
    // The same frames as YUYV (luma interleaved with chroma) and as an odd-sized crop
    // (629 x 471, the rows keeping their 640-byte stride): the paths for a pixel step of 2,
    // partial tiles and partial words.
    let (cw, ch) = (629, 471);
    let mut yuyv_det =
        Detector::boxed(w, h, Params::default(), Limits::default()).expect("storage");
    let mut crop_det =
        Detector::boxed(cw, ch, Params::default(), Limits::default()).expect("storage");
    for s in Scenario::ALL {
        for k in 0..frames.min(6) {
            let sd = seed(TUNE, s, k);
            let (sc, _) = scene(Scenes::Randomised, s, sd);
            renderer.render(&sc, sd).expect("render");
            let px = renderer.pixels();
            let yuyv: Vec<u8> = px.iter().flat_map(|&p| [p, 128]).collect();
            let yv = GrayView::yuyv(&yuyv, w, h).expect("view");
            let found = yuyv_det.detect(&yv).expect("detect").to_vec();
            println!("yuyv {} seed {sd}: {:?}", s.name(), yuyv_det.stats());
            for d in &found {
                println!("  {d:?}");
            }
            let cv = GrayView::new(&px[3 * w + 5..], cw, ch, w, 1).expect("view");
            let found = crop_det.detect(&cv).expect("detect").to_vec();
            println!("crop {} seed {sd}: {:?}", s.name(), crop_det.stats());
            for d in &found {
                println!("  {d:?}");
            }
        }
    }
    for s in Scenario::ALL {
        let mut sc = Scene::board_default(s);
        let camera = sc.camera.model();
        let mut p = Pipeline::boxed(&trax_tracker::PipelineConfig {
            width: w,
            height: h,
            params: Params::default(),
            limits: Limits::default(),
            camera,
            tag_mm: sc.tags[0].size_mm as f32,
            roles: Roles::default(),
            track: TrackParams::default(),
        })
        .expect("storage");
        let n = sc.tags.len();
        let mut t_us = 0;
        for f in 0..(3 * frames).max(24) {
            t_us += 33_333;
            // A tag slides, a hand arrives over two tags, a tag is taken away.
            if let Some(t) = sc.tags.get_mut(n - 1) {
                t.x_mm += 1.5;
                t.theta_deg += 0.7;
            }
            if f == frames.max(8) {
                let (x, y) = (sc.tags[n / 2].x_mm, sc.tags[n / 2].y_mm);
                sc.hands.push(Hand::new(x, y, 80.0));
            }
            if f == 2 * frames.max(8) {
                sc.tags.remove(n / 3);
            }
            renderer.render(&sc, 7 + f).expect("render");
            let view = GrayView::grey(renderer.pixels(), w, h).expect("view");
            let r = p.process(&view, t_us).expect("process");
            println!(
                "pipeline {} frame {f}: table {:?} changed {} error {:?} trunc {} limits {:?}",
                s.name(),
                r.table,
                r.table_changed,
                r.table_error,
                r.truncated,
                r.limits
            );
            for d in r.detections() {
                println!("  det {d:?}");
            }
            for t in r.tags() {
                println!("  tag {t:?}");
            }
        }
    }
}
