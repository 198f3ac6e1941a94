//! Detection of partly covered tags (issue 27), per lighting scenario, for tuning the
//! detector on cards under fingers, pens and other cards.
//!
//! `cargo run --release -p trax-tracker --example cover_eval -- [tuning|held_out] FRAMES
//! [--json]` renders FRAMES partial-cover frames a scenario (`tests/common/cover.rs`), runs
//! `Detector` on each with the nominal lens and prints one row per scenario and overall:
//! found shares of tags with a corner hidden, with an edge stretch hidden (code visible in
//! both) and of uncovered tags; median and p90 error of the hidden corners; the largest
//! corner error of any reported tag; wrong IDs, rotated reads, false positives; how many tags
//! with cells or the slot partly hidden were reported and how many of those wrongly. The last
//! line is the overall figures as JSON (with `--json`, one JSON line per scenario too).
//! `SCENARIO=name` runs one scenario; `BIG=1` and `MISS=DIR` list the reads more than 4 px
//! off and the corner-hidden tags missed (docs/testing.md). Tune on `tuning`; `held_out` is
//! for reporting.

#[path = "../tests/common/cover.rs"]
mod cover;
// The scoring shared with `eval` (matching a detection to its true tag).
#[path = "../tests/common/eval.rs"]
mod eval;

use cover::{evaluate_cover, CoverScore, CoverSet};
use trax_sim::Scenario;
use trax_tracker::Params;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let json = args.iter().any(|a| a == "--json");
    let rest: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let set = match rest.first().map(|s| s.as_str()) {
        Some("held_out") => CoverSet::HeldOut,
        Some("tuning") | None => CoverSet::Tuning,
        Some(other) => {
            eprintln!("unknown seed set {other:?}: use tuning or held_out");
            std::process::exit(2);
        }
    };
    let frames: u64 = rest.get(1).and_then(|s| s.parse().ok()).unwrap_or(8);
    let only = std::env::var("SCENARIO").ok();
    let params = Params::default();
    let mut total = CoverScore::default();
    println!("cover set {}, {frames} frames a scenario", set.name());
    for s in Scenario::ALL {
        if only.as_deref().is_some_and(|o| o != s.name()) {
            continue;
        }
        let sc = evaluate_cover(s, set, frames, params);
        println!("{}", sc.row(s.name()));
        if json {
            println!("{{\"scenario\":\"{}\",\"score\":{}}}", s.name(), sc.json());
        }
        total.add(&sc);
    }
    println!("{}", total.row("all"));
    println!(
        "corner-hidden found by kind and count: {}",
        total.corner_breakdown()
    );
    println!(
        "visible corners of found covered tags: median err {:.2} px; hidden corners p99 {:.2} px",
        cover::quantile(&total.visible_corner_errors, 0.5),
        cover::quantile(&total.hidden_corner_errors, 0.99)
    );
    println!(
        "{{\"set\":\"{}\",\"frames_per_scenario\":{frames},\"all\":{}}}",
        set.name(),
        total.json()
    );
}
