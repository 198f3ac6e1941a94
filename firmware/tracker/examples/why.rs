//! Prints, for one PNG frame, what each stage made of every candidate border.
//!
//! `cargo run --release -p trax-tracker --example why -- FRAME.png`

use trax_tracker::code;
use trax_tracker::corners::{self, Linear};
use trax_tracker::quad::{self, QuadParams, QuadScratch};
use trax_tracker::sampler::TagSampler;
use trax_tracker::{Detector, GrayView, Limits, Params};

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: why FRAME.png");
        std::process::exit(2);
    };
    let img = match image::open(&path) {
        Ok(i) => i.to_luma8(),
        Err(e) => {
            eprintln!("cannot read {path}: {e}");
            std::process::exit(1);
        }
    };
    let (w, h) = (img.width() as usize, img.height() as usize);
    let view = GrayView::grey(img.as_raw(), w, h).expect("size");
    let params = Params::default();
    let mut det = Detector::boxed(w, h, params, Limits::default()).expect("tracker storage");
    let found = det.detect(&view).expect("detect");
    println!("{} tags", found.len());
    for d in found {
        let [cx, cy] = trax_model::tag::centre(&d.corners);
        println!("  tag {} at ({cx:.0}, {cy:.0})", d.id);
    }
    let st = det.stats();
    println!(
        "noise {} edge range {} smoothed {} windows {} rescued {} skipped {}",
        st.noise, st.edge_range, st.smoothed, st.spent.windows, st.rescued, st.windows_skipped
    );
    if let Ok(out) = std::env::var("WHY_BINARY") {
        let b = det.binary();
        let px: Vec<u8> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| {
                if b.get(x as isize, y as isize) {
                    0
                } else {
                    255
                }
            })
            .collect();
        if let Some(img) = image::GrayImage::from_raw(w as u32, h as u32, px) {
            let _ = img.save(&out);
        }
    }
    let lin = Linear::new(params.gamma);
    let mut scratch = QuadScratch::boxed(h).expect("tracker storage");
    let qp = QuadParams {
        min_area: params.min_area_px as f32,
        max_area: 1e9,
    };
    let cont = det.contours();
    for (i, b) in cont.borders().iter().enumerate() {
        if b.is_hole || b.len == 0 {
            continue;
        }
        let holes: Vec<_> = cont
            .borders()
            .iter()
            .filter(|hb| hb.is_hole && hb.parent == i as u32)
            .map(|hb| (hb.area, hb.centroid))
            .collect();
        print!(
            "border {i} perim {} bbox {:?} holes {:?}: ",
            b.perimeter, b.bbox, holes
        );
        let rough = match quad::fit(cont.points(b), &qp, &mut scratch) {
            Ok(q) => q,
            Err(e) => {
                println!("quad {e:?}");
                continue;
            }
        };
        let Some(q) = corners::refine(&view, &rough, params.min_tag_contrast as f32, &lin, None)
        else {
            println!("refine failed from {rough:?}");
            continue;
        };
        let Some(s) = TagSampler::new(&view, &q) else {
            println!("no sampler");
            continue;
        };
        let slot = code::find_slot(&s);
        print!(
            "area {:.0} contrast {:.1} border_err {:.2} slot {slot:?} ",
            quad::signed_area(&q),
            s.contrast(),
            s.border_error
        );
        if let Some(sl) = slot {
            let wd = code::read_word(&s, sl.side);
            let (a, t) = trax_tracker::sampler::rot(sl.side, 0.5, 0.1);
            print!(
                "word {:09b} margin {:.2} slot at {:?}",
                wd.bits,
                wd.min_margin,
                s.map().map(a, t)
            );
        }
        println!();
        let (global, local, local_ok) = code::slot_scores(&s);
        print!("    slot scores {global:.2?} local {local:.2?} ok {local_ok}; words");
        for side in 0..4 {
            let wd = code::read_word(&s, side);
            let id = code::lookup(wd.bits, 1).map(|m| (m.id, m.bit_errors));
            print!(" [{side}: {:09b} m {:.2} {id:?}]", wd.bits, wd.min_margin);
        }
        println!();
    }
}
