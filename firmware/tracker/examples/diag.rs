//! Diagnoses missed tags on simulator frames: which stage rejected each one.
//!
//! `cargo run --release -p trax-tracker --example diag -- SCENARIO FRAMES`
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use trax_sim::{Renderer, Scenario, Scene};
use trax_tracker::code;
use trax_tracker::corners;
use trax_tracker::quad::{self, QuadParams};
use trax_tracker::sampler::TagSampler;
use trax_tracker::{Detector, GrayView, Limits, Params};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scenario = Scenario::from_name(args.get(1).map(String::as_str).unwrap_or("indirect"))
        .unwrap_or(Scenario::Indirect);
    let frames: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(6);
    let (w, h) = (640, 480);
    let mut renderer = Renderer::new(w, h).unwrap();
    let mut params = Params::default();
    if let Some(t) = args.get(3).and_then(|s| s.parse().ok()) {
        params.tile_size = t;
    }
    if let Some(t) = args.get(4).and_then(|s| s.parse().ok()) {
        params.tile_spread = t;
    }
    if let Some(t) = args.get(5).and_then(|s| s.parse().ok()) {
        params.min_contrast_percent = t;
    }
    if let Some(v) = std::env::var("SPLIT").ok().and_then(|v| v.parse().ok()) {
        params.split_percent = v;
    }
    if std::env::var("WELLNER").is_ok() {
        params.threshold = trax_tracker::params::ThresholdMethod::Wellner;
    }
    let quiet = args.get(6).is_some();
    let mut total = (0usize, 0usize);
    let mut clock = std::time::Duration::ZERO;
    let mut det = Detector::boxed(w, h, params, Limits::default()).expect("tracker storage");
    let (mut bias, mut nb) = (0.0f64, 0usize);
    let (mut scale_sum, mut tscale_sum, mut scale_n) = (0.0f64, 0.0f64, 0usize);
    for k in 0..frames {
        let seed = 1000 + k * 7919 + scenario as u64 * 104729;
        let mut scene = if args.get(1).map(String::as_str) == Some("board") {
            Scene::board_default(Scenario::Indirect)
        } else if std::env::var("DOMAIN").is_ok() {
            let mut d = trax_sim::Domain::default();
            if let Some(lo) = std::env::var("DOM_DIM_PAPER")
                .ok()
                .and_then(|v| v.parse::<f64>().ok())
            {
                d.dim_paper = [lo, lo + 12.0];
            }
            d.scene(seed, scenario, 16, w, h).unwrap()
        } else {
            Scene::random(seed, scenario, 16, w, h).unwrap()
        };
        if std::env::var("DOMAIN").is_ok() {
            let nominal = trax_sim::Domain::default().nominal_camera(&scene, seed);
            det.set_lens(Some(nominal.model()));
        }
        if std::env::var("NODIST").is_ok() {
            scene.camera.dist = [0.0; 5];
        }
        if std::env::var("NONOISE").is_ok() {
            scene.noise = false;
        }
        let truth = renderer.render(&scene, seed).unwrap();
        let view = GrayView::grey(renderer.pixels(), w, h).unwrap();
        let t0 = std::time::Instant::now();
        let found: Vec<_> = det.detect(&view).unwrap().to_vec();
        clock += t0.elapsed();
        if let Ok(dir) = std::env::var("DUMP") {
            let px = renderer.pixels().to_vec();
            image::GrayImage::from_raw(w as u32, h as u32, px)
                .unwrap()
                .save(format!("{dir}/frame-{k}.png"))
                .unwrap();
            let b = det.binary();
            let mut bin = vec![0u8; w * h];
            for y in 0..h {
                for x in 0..w {
                    bin[y * w + x] = if b.get(x as isize, y as isize) {
                        0
                    } else {
                        255
                    };
                }
            }
            image::GrayImage::from_raw(w as u32, h as u32, bin)
                .unwrap()
                .save(format!("{dir}/binary-{k}.png"))
                .unwrap();
        }
        {
            let cam = scene.camera.model();
            let (_, table) = trax_tracker::pipeline::measure_detections(
                &cam,
                50.0,
                &trax_tracker::Roles::default(),
                &found,
            );
            if let Ok(t) = table {
                println!(
                    "table corners {:?} plane tags {} rms {:.2}",
                    t.corners_mm, t.plane_tags, t.plane_rms_mm
                );
            }
            let tc: Vec<trax_tracker::Detection> = truth
                .tags
                .iter()
                .map(|t| trax_tracker::Detection {
                    id: t.id,
                    corners: t.corners.map(|c| [c[0] as f32, c[1] as f32]),
                    bit_errors: 0,
                    contrast: 100.0,
                    area: 1000.0,
                    hidden_corners: 0,
                    outline_seen: 100,
                })
                .collect();
            let (_, table) = trax_tracker::pipeline::measure_detections(
                &cam,
                50.0,
                &trax_tracker::Roles::default(),
                &tc,
            );
            if let Ok(t) = table {
                println!("table from true corners {:?}", t.corners_mm);
            }
        }
        for t in &truth.tags {
            if t.visible < 0.999 || t.contrast < 10.0 {
                continue;
            }
            total.1 += 1;
            let c = trax_model::tag::centre(&t.corners);
            let side = ((t.corners[0][0] - t.corners[1][0]).powi(2)
                + (t.corners[0][1] - t.corners[1][1]).powi(2))
            .sqrt();
            if let Some(d) = found.iter().find(|d| {
                d.id == t.id && {
                    let dc = trax_model::tag::centre(&d.corners.map(|c| c.map(f64::from)));
                    (dc[0] - c[0]).hypot(dc[1] - c[1]) < 0.25 * side
                }
            }) {
                for i in 0..4 {
                    let (ex, ey) = (
                        d.corners[i][0] as f64 - t.corners[i][0],
                        d.corners[i][1] as f64 - t.corners[i][1],
                    );
                    let (ox, oy) = (t.corners[i][0] - c[0], t.corners[i][1] - c[1]);
                    let n = ox.hypot(oy);
                    bias += (ex * ox + ey * oy) / n;
                    nb += 1;
                }
                total.0 += 1;
                let cam = scene.camera.model();
                if let Some(p) = trax_tracker::pose::estimate_pose(&cam, &d.corners, 50.0) {
                    let tn = (t.t[0].powi(2) + t.t[1].powi(2) + t.t[2].powi(2)).sqrt();
                    let pn = ((p.t[0] as f64).powi(2)
                        + (p.t[1] as f64).powi(2)
                        + (p.t[2] as f64).powi(2))
                    .sqrt();
                    scale_sum += pn / tn;
                    scale_n += 1;
                    // The same with the true corners (what the geometry alone gives).
                    let tc = t.corners.map(|c| [c[0] as f32, c[1] as f32]);
                    if let Some(q) = trax_tracker::pose::estimate_pose(&cam, &tc, 50.0) {
                        let qn = ((q.t[0] as f64).powi(2)
                            + (q.t[1] as f64).powi(2)
                            + (q.t[2] as f64).powi(2))
                        .sqrt();
                        tscale_sum += qn / tn;
                    }
                }
                continue;
            }
            // Which border encloses this tag?
            let cont = det.contours();
            let cand = cont.borders().iter().enumerate().filter(|(_, b)| {
                !b.is_hole
                    && (b.bbox[0] as f64) < c[0]
                    && (b.bbox[2] as f64) > c[0]
                    && (b.bbox[1] as f64) < c[1]
                    && (b.bbox[3] as f64) > c[1]
                    && ((b.bbox[2] - b.bbox[0]) as f64) < 4.0 * side
            });
            let mut why = String::from("no border");
            for (_, b) in cand {
                if b.len == 0 {
                    why = format!("border with no points (perim {})", b.perimeter);
                    continue;
                }
                let qp = QuadParams {
                    min_area: params.min_area_px as f32,
                    max_area: 1e6,
                };
                match quad::fit(
                    cont.points(b),
                    &qp,
                    &mut quad::QuadScratch::boxed(480).expect("tracker storage"),
                ) {
                    Err(e) => why = format!("quad {e:?} (perim {})", b.perimeter),
                    Ok(rough) => {
                        let Some(q) =
                            corners::refine(&view, &rough, 10.0, &corners::Linear::new(2.2), None)
                        else {
                            why = "refine failed".into();
                            break;
                        };
                        let Some(s) = TagSampler::new(&view, &q) else {
                            why = "sampler".into();
                            break;
                        };
                        let slot = code::find_slot(&s);
                        if slot.is_none() {
                            why += &format!("scores {:.2?} ", code::slot_scores(&s));
                        }
                        let (ratio, gap) = s.border_pairs();
                        why += &format!(
                            "contrast {:.1} border_err {:.2} pairs {ratio:.2}/{gap:.0} slot {:?}",
                            s.contrast(),
                            s.border_error,
                            slot
                        );
                        if let Some(sl) = slot {
                            let wd = code::read_word(&s, sl.side);
                            why += &format!(
                                " word {:09b} (true {:09b}) margin {:.2}",
                                wd.bits,
                                code::CODES[t.id as usize],
                                wd.min_margin
                            );
                        }
                        break;
                    }
                }
            }
            if !quiet {
                println!(
                    "frame {k} id {:>2} side {:>5.1}px contrast {:>5.1} at ({:.0},{:.0}): {why}",
                    t.id, side, t.contrast, c[0], c[1]
                );
            }
        }
    }
    println!(
        "{}: found {}/{} mean detect time {:.3} ms",
        scenario.name(),
        total.0,
        total.1,
        clock.as_secs_f64() * 1e3 / frames as f64
    );
    println!(
        "distance ratio estimated/true: {:.5} (from true corners {:.5}) over {scale_n} tags",
        scale_sum / scale_n.max(1) as f64,
        tscale_sum / scale_n.max(1) as f64
    );
    println!(
        "mean outward corner bias {:.3} px over {nb} corners",
        bias / nb.max(1) as f64
    );
}
