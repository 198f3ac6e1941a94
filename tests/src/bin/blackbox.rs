//! `blackbox`: whole games of Train Trax through pixels, each ending classified.
//!
//! `blackbox --games N --player rough|gentle --seeds tuning|held-out|verdict --json FILE`
//! plays N games of a seed set (a new table, light and camera each) with one player, prints
//! the endings by kind and cause and writes FILE; `--soak-minutes 30` plays on one table for
//! 30 minutes at 30 fps and prints memory and latency per minute.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use anyhow::{bail, Context, Result};
use clap::Parser;
use serde::Serialize;
use trax_tests::blackbox::{
    run_game, soak, BoxFault, Class, GameOutcome, Player, RunOptions, SeedSet,
};

#[derive(Parser, Debug)]
#[command(
    name = "blackbox",
    about = "Black-box games of Train Trax through pixels"
)]
struct Cli {
    /// Games to play, each on a new table (light, camera and seed).
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    games: u64,
    /// The player: `rough` (the thesis's habits) or `gentle` (the careful player).
    #[arg(long, default_value = "rough", value_parser = parse_player)]
    player: Player,
    /// The seed set: `tuning` (seeds 1, 2, ...), `held-out` (1_000_001, ...) or `verdict`
    /// (2_000_001, ...); game k of a set plays its seed k.
    #[arg(long, default_value = "held-out", value_parser = parse_seeds)]
    seeds: SeedSet,
    /// Index of the first game (to replay game K of a run: `--from K-1 --games 1`).
    #[arg(long, default_value_t = 0)]
    from: u64,
    /// Write the endings as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Games played at the same time (each uses about one core).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=16))]
    jobs: u64,
    /// Instead of games: play this many minutes at 30 fps on one table and report memory
    /// and latency per minute.
    #[arg(long, value_name = "MINUTES", value_parser = clap::value_parser!(u32).range(1..=1440))]
    soak_minutes: Option<u32>,
    /// One line per player action and ending on stderr (games and soak).
    #[arg(long)]
    verbose: bool,
}

fn parse_player(s: &str) -> Result<Player, String> {
    Player::from_name(s).ok_or_else(|| format!("unknown player {s:?}: rough or gentle"))
}

fn parse_seeds(s: &str) -> Result<SeedSet, String> {
    SeedSet::from_name(s)
        .ok_or_else(|| format!("unknown seed set {s:?}: tuning, held-out or verdict"))
}

/// One game as the JSON file lists it.
#[derive(Serialize)]
struct Detail {
    seed: u64,
    scenario: &'static str,
    ending: &'static str,
    cause: String,
    score: u32,
    frames: u64,
    player: &'static str,
    seed_set: &'static str,
    box_faults: Vec<BoxFault>,
}

#[derive(Serialize)]
struct Endings {
    player: u64,
    program: u64,
    grey: u64,
}

#[derive(Serialize)]
struct Report {
    player: &'static str,
    seed_set: &'static str,
    games: u64,
    endings: Endings,
    details: Vec<Detail>,
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    if let Some(minutes) = cli.soak_minutes {
        return run_soak(&cli, minutes);
    }
    // Fail on an unwritable file now, not after hours of games.
    if let Some(path) = &cli.json {
        std::fs::write(path, b"")
            .with_context(|| format!("cannot write the JSON file {}", path.display()))?;
    }
    let opts = RunOptions {
        verbose: cli.verbose,
        faults: cli.player.faults(),
        ..RunOptions::default()
    };
    eprintln!(
        "blackbox: player {}, seed set {} (seeds {} to {})",
        cli.player.name(),
        cli.seeds.name(),
        cli.seeds.game(cli.from).seed,
        cli.seeds.game(cli.from + cli.games - 1).seed
    );
    let next = AtomicU64::new(0);
    let results: Mutex<Vec<Result<GameOutcome, String>>> = Mutex::new(Vec::new());
    let started = std::time::Instant::now();
    std::thread::scope(|s| {
        for _ in 0..cli.jobs.min(cli.games) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= cli.games {
                    break;
                }
                let spec = cli.seeds.game(cli.from + k);
                let r = run_game(&spec, &opts).map_err(|e| format!("game seed {}: {e}", spec.seed));
                if let Ok(g) = &r {
                    eprintln!(
                        "game {:>4} seed {:>7} {:<16} cam {:>4.0} mm {:>2.0} deg: {:<7} {:<26} score {:>4} pieces {:>3} frames {:>5} box faults {:>3} ({:.0} s)",
                        cli.from + k + 1,
                        g.seed,
                        g.scenario,
                        g.camera[0],
                        g.camera[1],
                        g.verdict.class.name(),
                        g.verdict.cause,
                        g.score,
                        g.pieces_crossed,
                        g.frames,
                        g.box_faults.len(),
                        g.wall_s
                    );
                }
                results.lock().unwrap_or_else(|p| p.into_inner()).push(r);
            });
        }
    });
    let mut games = Vec::new();
    for r in results.into_inner().unwrap_or_else(|p| p.into_inner()) {
        match r {
            Ok(g) => games.push(g),
            Err(e) => bail!("{e}"),
        }
    }
    games.sort_by_key(|g| g.seed);
    print_table(&games, started.elapsed().as_secs_f64());
    if let Some(path) = &cli.json {
        let report = report(&games, cli.player, cli.seeds);
        let json = serde_json::to_string_pretty(&report)?;
        std::fs::write(path, json + "\n")
            .with_context(|| format!("cannot write the JSON file {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn report(games: &[GameOutcome], player: Player, seeds: SeedSet) -> Report {
    let count = |c: Class| games.iter().filter(|g| g.verdict.class == c).count() as u64;
    Report {
        player: player.name(),
        seed_set: seeds.name(),
        games: games.len() as u64,
        endings: Endings {
            player: count(Class::Player),
            program: count(Class::Program),
            grey: count(Class::Grey),
        },
        details: games
            .iter()
            .map(|g| Detail {
                seed: g.seed,
                scenario: g.scenario,
                ending: g.verdict.class.name(),
                cause: g.verdict.cause.clone(),
                score: g.score,
                frames: g.frames,
                player: player.name(),
                seed_set: seeds.name(),
                box_faults: g.box_faults.clone(),
            })
            .collect(),
    }
}

fn print_table(games: &[GameOutcome], wall_s: f64) {
    let n = games.len().max(1) as f64;
    let mut by: BTreeMap<(Class, &str), u32> = BTreeMap::new();
    for g in games {
        *by.entry((g.verdict.class, g.verdict.cause.as_str()))
            .or_default() += 1;
    }
    println!("| ending | cause | games |");
    println!("| --- | --- | --- |");
    for c in Class::ALL {
        let total: u32 = by.iter().filter(|(k, _)| k.0 == c).map(|(_, v)| v).sum();
        for ((_, cause), v) in by.iter().filter(|(k, _)| k.0 == c) {
            println!("| {} | {cause} | {v} |", c.name());
        }
        println!(
            "| **{}** | all | **{total}** ({:.1} %) |",
            c.name(),
            100.0 * f64::from(total) / n
        );
    }
    let frames: u64 = games.iter().map(|g| g.frames).sum();
    let score: u64 = games.iter().map(|g| u64::from(g.score)).sum();
    let pieces: u64 = games.iter().map(|g| u64::from(g.pieces_crossed)).sum();
    println!(
        "{} games, {frames} frames ({:.1} min of play), mean score {:.1}, mean pieces {:.1}, {:.1} min wall",
        games.len(),
        frames as f64 / 30.0 / 60.0,
        score as f64 / n,
        pieces as f64 / n,
        wall_s / 60.0
    );
}

fn run_soak(cli: &Cli, minutes: u32) -> Result<()> {
    let spec = cli.seeds.game(cli.from);
    println!("| minute | RSS (MiB) | round trip mean (ms) | p99 (ms) | max (ms) | tracker (ms) | games |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    let report = soak(&spec, minutes, cli.player.faults(), cli.verbose, |m| {
        println!(
            "| {} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} | {} |",
            m.minute,
            m.rss_kib as f64 / 1024.0,
            m.round_trip_mean_ms,
            m.round_trip_p99_ms,
            m.round_trip_max_ms,
            m.processing_mean_ms,
            m.games
        );
    })
    .map_err(anyhow::Error::msg)?;
    let mut by: BTreeMap<(Class, String), u32> = BTreeMap::new();
    for (v, _) in &report.endings {
        *by.entry((v.class, v.cause.clone())).or_default() += 1;
    }
    println!("{} frames; endings:", report.frames);
    for ((c, cause), v) in by {
        println!("  {} / {cause}: {v}", c.name());
    }
    if let Some(path) = &cli.json {
        let json = serde_json::json!({
            "minutes": report.minutes.iter().map(|m| serde_json::json!({
                "minute": m.minute, "rss_kib": m.rss_kib,
                "round_trip_mean_ms": m.round_trip_mean_ms, "round_trip_p99_ms": m.round_trip_p99_ms,
                "round_trip_max_ms": m.round_trip_max_ms, "processing_mean_ms": m.processing_mean_ms,
                "games": m.games,
            })).collect::<Vec<_>>(),
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)? + "\n")
            .with_context(|| format!("cannot write the JSON file {}", path.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use trax_tests::blackbox::Verdict;

    fn game(seed: u64, class: Class, cause: &str) -> GameOutcome {
        GameOutcome {
            seed,
            scenario: "dim",
            camera: [650.0, 10.0],
            verdict: Verdict {
                class,
                cause: cause.into(),
            },
            game_ending: "no track ahead",
            score: 700,
            pieces_crossed: 5,
            frames: 812,
            deliberate: None,
            wall_s: 1.0,
            box_faults: Vec::new(),
            injected: false,
        }
    }

    #[test]
    fn json_report_has_exactly_the_agreed_keys_and_counts() {
        let games = [
            game(3, Class::Player, "no track in time"),
            game(4, Class::Program, "covered track lost"),
            game(5, Class::Player, "wrong orientation"),
        ];
        let mut games = games.to_vec();
        games[1].box_faults.push(BoxFault {
            frame: 640,
            kind: "track dropped",
            tag: 7,
            detail: "under a hand".into(),
        });
        let v = serde_json::to_value(report(&games, Player::Rough, SeedSet::HeldOut)).unwrap();
        let expect = serde_json::json!({
            "player": "rough",
            "seed_set": "held-out",
            "games": 3,
            "endings": {"player": 2, "program": 1, "grey": 0},
            "details": [
                {"seed": 3, "scenario": "dim", "ending": "player", "cause": "no track in time", "score": 700, "frames": 812,
                 "player": "rough", "seed_set": "held-out", "box_faults": []},
                {"seed": 4, "scenario": "dim", "ending": "program", "cause": "covered track lost", "score": 700, "frames": 812,
                 "player": "rough", "seed_set": "held-out",
                 "box_faults": [{"frame": 640, "kind": "track dropped", "tag": 7, "detail": "under a hand"}]},
                {"seed": 5, "scenario": "dim", "ending": "player", "cause": "wrong orientation", "score": 700, "frames": 812,
                 "player": "rough", "seed_set": "held-out", "box_faults": []},
            ],
        });
        assert_eq!(v, expect);
    }

    #[test]
    fn bad_numbers_are_clap_errors_not_panics() {
        for args in [
            ["blackbox", "--games", "zero"],
            ["blackbox", "--games", "0"],
            ["blackbox", "--jobs", "99"],
        ] {
            let e = Cli::try_parse_from(args).expect_err("refused");
            assert_eq!(
                e.kind(),
                clap::error::ErrorKind::ValueValidation,
                "{args:?}"
            );
        }
        for args in [
            ["blackbox", "--player", "clumsy"],
            ["blackbox", "--seeds", "training"],
        ] {
            let e = Cli::try_parse_from(args).expect_err("refused");
            assert_eq!(
                e.kind(),
                clap::error::ErrorKind::ValueValidation,
                "{args:?}"
            );
        }
        let ok = Cli::try_parse_from(["blackbox", "--games", "200", "--json", "f.json"]).unwrap();
        assert_eq!(
            (ok.games, ok.jobs, ok.player, ok.seeds),
            (200, 1, Player::Rough, SeedSet::HeldOut)
        );
        let ok = Cli::try_parse_from([
            "blackbox", "--games", "40", "--player", "gentle", "--seeds", "tuning",
        ])
        .unwrap();
        assert_eq!((ok.player, ok.seeds), (Player::Gentle, SeedSet::Tuning));
    }
}
