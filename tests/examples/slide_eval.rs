//! Cards slid by a fingertip through the daemon and the wire: the issue-27 sequence figures.
//!
//! `cargo run --release -p trax-tests --example slide_eval -- tuning|held_out N [--json] [--no-follow]`
//! runs sequences 0..N of the seed set under each of the six lighting scenarios
//! (trax_tests::slides; docs/testing.md) and prints the figures per scenario and overall,
//! or one JSON object with `--json`. `--no-follow` is the control: the profile's
//! `budget_known_searches = 0` turns off the search for missed tracks near their predicted
//! places. Two worker threads.

use std::sync::Mutex;
use trax_sim::Scenario;
use trax_tests::slides::{measure, Score, SeedSet};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: slide_eval tuning|held_out N [--json] [--no-follow]";
    let (set, n) = SeedSet::from_args(&args, usage)?;
    let json = args.iter().any(|a| a == "--json");
    let mut profile = board_config::Profile::default();
    if args.iter().any(|a| a == "--no-follow") {
        // The control: no search for missed tracks near their predicted places.
        profile.tracker.budget_known_searches = Some(0);
    }
    let jobs: Vec<(Scenario, u64)> = Scenario::ALL
        .iter()
        .flat_map(|&s| (0..n).map(move |k| (s, k)))
        .collect();
    let next = Mutex::new(0usize);
    let results: Mutex<Vec<(Scenario, u64, Score)>> = Mutex::new(Vec::new());
    let failed: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    std::thread::scope(|sc| {
        for _ in 0..2 {
            sc.spawn(|| loop {
                let j = {
                    let mut g = next.lock().unwrap_or_else(|p| p.into_inner());
                    let j = *g;
                    *g += 1;
                    j
                };
                let Some(&(s, k)) = jobs.get(j) else { break };
                let seed = set.seed(s, k);
                match measure(seed, s, &profile) {
                    Ok(score) => {
                        if !json {
                            eprintln!(
                                "{} seed {seed}: followed {}/{}, stops {}/{}, stale {}/{}, phantoms {}, wrong IDs {}",
                                s.name(),
                                score.slide_followed,
                                score.slide_frames,
                                score.stops_within,
                                score.slides,
                                score.stale,
                                score.slid_card_frames,
                                score.phantoms,
                                score.wrong_ids
                            );
                        }
                        results
                            .lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .push((s, seed, score));
                    }
                    Err(e) => {
                        *failed.lock().unwrap_or_else(|p| p.into_inner()) =
                            Some(e.context(format!("{} seed {seed}", s.name())));
                    }
                }
            });
        }
    });
    if let Some(e) = failed.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    let results = results.into_inner().unwrap_or_else(|p| p.into_inner());
    let mut total = Score::default();
    let mut per = serde_json::Map::new();
    for &s in &Scenario::ALL {
        let mut sc = Score::default();
        for (_, _, r) in results.iter().filter(|(x, _, _)| *x == s) {
            sc.add(r);
        }
        total.add(&sc);
        if json {
            per.insert(s.name().into(), sc.json());
        } else {
            println!(
                "== {} ({}, {n} seeds)\n{}\n",
                s.name(),
                set.name(),
                sc.summary()
            );
        }
    }
    if json {
        let out = serde_json::json!({
            "set": set.name(),
            "sequences_per_scenario": n,
            "scenarios": per,
            "all": total.json(),
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "== all ({}, {n} seeds a scenario)\n{}",
            set.name(),
            total.summary()
        );
        for f in &total.faults {
            println!("fault: {f:?}");
        }
    }
    Ok(())
}
