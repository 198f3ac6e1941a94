//! The table frame on its own: every tag of the slide sequences' scenes lying still (the
//! settling second, before any push), each frame's planar poses against that frame's own
//! table estimate, compared with the truth in the board frame the board tags define.
//!
//! `cargo run --release -p trax-tests --example table_eval -- tuning|held_out N` runs the
//! first N sequences of the seed set under each of the six lighting scenarios (the same
//! scenes as `slide_eval`, docs/testing.md section 3), 20 frames each, the lens known
//! exactly, and prints per scenario and overall the median, 90th percentile and largest
//! frame error (a frame's error: its worst tag's distance from the truth, mm), with each
//! sequence's camera height, tilt and worst frame.

use trax_sim::Scenario;
use trax_tests::slides::{plan, SeedSet};
use trax_tracker::table::Roles;

/// Frames rendered per sequence.
const FRAMES: u64 = 20;

fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: table_eval tuning|held_out N";
    let (set, n) = SeedSet::from_args(&args, usage)?;
    let (w, h) = (640usize, 480usize);
    let mut all = Vec::new();
    for s in Scenario::ALL {
        let mut errs = Vec::new();
        let mut no_table = 0;
        for k in 0..n {
            let seed = set.seed(s, k);
            let Some(p) = plan(seed, s) else { continue };
            let Some(board) = p.board() else { continue };
            let scene = p.seq.scene_at(-0.9);
            let c = &scene.camera;
            let camera = trax_tracker::CameraModel {
                fx: c.fx as f32,
                fy: c.fy as f32,
                cx: c.cx as f32,
                cy: c.cy as f32,
                dist: c.dist.map(|x| x as f32),
            };
            let tag_mm = scene.tags[0].size_mm as f32;
            let mut det = trax_tracker::Detector::boxed(
                w,
                h,
                trax_tracker::Params::default(),
                trax_tracker::Limits::default(),
            )?;
            det.set_lens(Some(camera));
            let mut r = trax_sim::render::Renderer::new(w, h)?;
            let mut worst = 0.0f64;
            for f in 0..FRAMES {
                let truth = r.render(&scene, seed.wrapping_mul(100).wrapping_add(f))?;
                let view = trax_tracker::view::GrayView::grey(r.pixels(), w, h)?;
                let found = det
                    .detect(&view)
                    .map_err(|e| anyhow::anyhow!("detect: {e:?}"))?
                    .to_vec();
                let (reports, table) = trax_tracker::pipeline::measure_detections(
                    &camera,
                    tag_mm,
                    &Roles::default(),
                    &found,
                );
                if table.is_err() {
                    no_table += 1;
                    continue;
                }
                let mut e = 0.0f64;
                for t in &truth.tags {
                    let at = board.to_board([t.planar.x_mm, t.planar.y_mm]);
                    for d in reports.iter().filter(|d| d.detection.id == t.id) {
                        if let Some(q) = d.planar {
                            e = e.max((q.x_mm as f64 - at[0]).hypot(q.y_mm as f64 - at[1]));
                        }
                    }
                }
                worst = worst.max(e);
                errs.push(e);
            }
            eprintln!(
                "{} seed {seed}: camera {:.0} mm, tilt {:.0} deg, worst frame {worst:.1} mm",
                s.name(),
                scene.placement.height_mm,
                scene.placement.tilt_deg
            );
        }
        println!(
            "{:<16} frames {:3} (no table {no_table:2})  error median {:.2} mm  p90 {:.2} mm  max {:.2} mm",
            s.name(),
            errs.len(),
            quantile(&mut errs, 0.5),
            quantile(&mut errs, 0.9),
            quantile(&mut errs, 1.0)
        );
        all.extend(errs);
    }
    println!(
        "{:<16} frames {:3}                error median {:.2} mm  p90 {:.2} mm  max {:.2} mm",
        "all",
        all.len(),
        quantile(&mut all, 0.5),
        quantile(&mut all, 0.9),
        quantile(&mut all, 1.0)
    );
    Ok(())
}
