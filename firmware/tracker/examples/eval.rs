//! Detection on domain-randomised (or reference) simulator frames, per scenario, for tuning.
//!
//! `cargo run --release -p trax-tracker --example eval -- [tune|held_out|verdict] FRAMES
//! [reference|dark]` (dark: dim rooms darker than the domain's, paper at grey 18-30) prints
//! one row per scenario and, for the tuning seeds, every missed tag (seed, ID, side,
//! contrast). Tune on `tune`; the held-out and verdict seeds are for the README and the
//! tests only.
//!
//! `eval -- textured [tuning|held_out] FRAMES` scores the textured frames instead
//! (`trax_sim::textured`: busy tables, hands and fingers; tags a hand or finger hides any of
//! are not counted as visible, see `evaluate_textured`), with the textured set's own seeds.

#[path = "../tests/common/eval.rs"]
mod eval;

use eval::{evaluate, evaluate_textured, Scenes, Score, HELD_OUT, TUNE, VERDICT};
use trax_sim::textured::TexturedSet;
use trax_sim::Scenario;
use trax_tracker::Params;

/// `eval textured SET FRAMES`: one row per scenario and one for all.
fn textured(args: &[String]) {
    let set = match args.first().map(String::as_str) {
        None => TexturedSet::Tuning,
        Some(name) => match TexturedSet::from_name(name) {
            Some(s) => s,
            None => {
                eprintln!("unknown textured set {name:?}: use tuning or held_out");
                std::process::exit(2);
            }
        },
    };
    let frames: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(8);
    let only = std::env::var("SCENARIO").ok();
    println!("textured set {}, {frames} frames a scenario", set.name());
    let mut total = Score::default();
    for s in Scenario::ALL {
        if only.as_deref().is_some_and(|o| o != s.name()) {
            continue;
        }
        let sc = evaluate_textured(s, set, frames, Params::default());
        println!("{}", sc.row(s.name()));
        if std::env::var("MISSES").is_ok() && set == TexturedSet::Tuning {
            for m in &sc.misses {
                println!(
                    "    miss seed {} id {} side {:.0} px contrast {:.0}",
                    m.0, m.1, m.2, m.3
                );
            }
        }
        total.add(&sc);
    }
    println!("{}", total.row("all"));
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("textured") {
        textured(&args[2..]);
        return;
    }
    let set = match args.get(1).map(String::as_str) {
        Some("held_out") => HELD_OUT,
        Some("verdict") => VERDICT,
        _ => TUNE,
    };
    let frames: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(8);
    let kind = match args.get(3).map(String::as_str) {
        Some("reference") => Scenes::Reference,
        Some("dark") => Scenes::DarkRoom,
        _ => Scenes::Randomised,
    };
    let only = std::env::var("SCENARIO").ok();
    let mut params = Params::default();
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f32>().ok());
    if let Some(v) = env("SMOOTH") {
        params.smooth_noise = v as u8;
    }
    if let Some(v) = env("SPLIT") {
        params.split_percent = v as u8;
    }
    if let Some(v) = env("MINC") {
        params.min_contrast = v as u8;
    }
    if let Some(v) = env("TWICE") {
        params.smooth_twice = v as u8;
    }
    if let Some(v) = env("MINTC") {
        params.min_tag_contrast = v as u8;
    }
    if let Some(v) = env("MINAREA") {
        params.min_area_px = v as u32;
    }
    if let Some(v) = env("MINCP") {
        params.min_contrast_percent = v as u8;
    }
    if let Some(v) = env("GAMMA") {
        params.gamma = v;
    }
    let nolens = std::env::var("NOLENS").is_ok();
    let mut total = Score::default();
    for s in Scenario::ALL {
        if only.as_deref().is_some_and(|o| o != s.name()) {
            continue;
        }
        let sc = evaluate(kind, s, set, frames, params, !nolens);
        println!("{}", sc.row(s.name()));
        if std::env::var("OUTWARD").is_ok() {
            let n = sc.outward.len().max(1) as f64;
            let mean = sc.outward.iter().sum::<f64>() / n;
            let rms = (sc.outward.iter().map(|o| o * o).sum::<f64>() / n).sqrt();
            // A uniform outward shift o moves each corner by o: its share of the squared error.
            println!("    outward per tag: mean {mean:.3} rms {rms:.3} px");
        }
        if set == TUNE && std::env::var("MISSES").is_ok() {
            for m in &sc.misses {
                println!(
                    "    miss seed {} id {} side {:.0} px contrast {:.0}",
                    m.0, m.1, m.2, m.3
                );
            }
        }
        total.add(&sc);
    }
    println!("{}", total.row("all"));
    let mut e: Vec<f64> = total.errors.iter().map(|e| e.1).collect();
    e.sort_by(f64::total_cmp);
    if !e.is_empty() {
        let p = |q: f64| e[((e.len() - 1) as f64 * q) as usize];
        println!(
            "per-tag rms corner error: median {:.3} p90 {:.3} p99 {:.3} max {:.3} px",
            p(0.5),
            p(0.9),
            p(0.99),
            p(1.0)
        );
        for (lo, hi) in [(0.0, 30.0), (30.0, 45.0), (45.0, 60.0), (60.0, 1e9)] {
            let b: Vec<f64> = total
                .errors
                .iter()
                .filter(|x| x.0 >= lo && x.0 < hi)
                .map(|x| x.1 * x.1)
                .collect();
            println!(
                "  side {lo:>3}-{hi:<3} px: {} tags, rms {:.3} px",
                b.len(),
                (b.iter().sum::<f64>() / b.len().max(1) as f64).sqrt()
            );
        }
    }
    println!(
        "small tags (< 60 px): {} read rotated of {}",
        total.small_rotated, total.small
    );
}
