//! `trax-game`: Train Trax on the PC, fed by a camera box or a recording.
//!
//! Parsing and the choice of source live here; the frame loop is [`host_game::app`]. The
//! no-hardware demo is its own program: `cargo run --release -p trax-demo`.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Parser;

use host_game::app::{self, App, NoDriver, RunArgs};
use host_game::link::{self, Endpoint, Link, LinkConfig, Pacing};
use host_game::session::Session;

/// Train Trax: a tabletop train game played with printed tags and a camera box.
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
struct Cli {
    /// Serial port of a real camera box (e.g. /dev/ttyACM0 or /dev/traxbox).
    #[arg(long, value_name = "PATH", conflicts_with = "replay")]
    port: Option<PathBuf>,
    /// Baud rate for --port (ignored by USB gadgets).
    #[arg(long, default_value_t = 115_200)]
    baud: u32,
    /// Replay a recorded stream: raw wire bytes or the host's own recording.
    #[arg(long, value_name = "FILE")]
    replay: Option<PathBuf>,
    /// With --replay: read the whole file and print one JSON object of link statistics.
    #[arg(long, requires = "replay")]
    link_stats: bool,
    /// Moved: the demo is the program `trax-demo` (this flag only says so).
    #[arg(long, hide = true)]
    demo: bool,
    #[command(flatten)]
    run: RunArgs,
}

/// What `trax-game --demo` says: where the demo went.
const DEMO_MOVED: &str = "the demo is its own program now (it brings the virtual camera box): \
    run `cargo run --release -p trax-demo` (or `trax-demo`) with the same flags, without --demo";

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("trax-game: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    if cli.demo {
        bail!(DEMO_MOVED);
    }
    if cli.link_stats {
        let path = cli
            .replay
            .as_deref()
            .context("--link-stats needs --replay FILE")?;
        let stats = link::link_stats(path)?;
        println!("{}", serde_json::to_string(&stats)?);
        return Ok(());
    }
    cli.run.validate()?;
    if cli.port.is_none() && cli.replay.is_none() {
        bail!("choose a source: --port /dev/ttyACM0 (a camera box) or --replay FILE; without hardware run the demo: cargo run --release -p trax-demo");
    }
    cli.run.prepare()?;
    let seed = cli.run.seed();
    eprintln!("trax-game: seed {seed} (replay this deal with --seed {seed})");
    let (_, cfg) = app::game_config(cli.run.profile.as_deref(), seed)?;
    let mut app = App::new("trax-game", Session::new(cfg)?, &cli.run)?;
    let (endpoint, name) = match (&cli.port, &cli.replay) {
        (Some(p), _) => (
            Endpoint::Serial {
                path: p.clone(),
                baud: cli.baud,
            },
            p.display().to_string(),
        ),
        (None, Some(p)) => {
            if !p.exists() {
                bail!("replay file {} does not exist", p.display());
            }
            (
                Endpoint::Replay {
                    path: p.clone(),
                    pacing: Pacing::Recorded,
                },
                format!("replay {}", p.display()),
            )
        }
        (None, None) => bail!("no source"),
    };
    let link_cfg = LinkConfig {
        record_to: cli.run.record_stream.clone(),
        preview: cli.run.preview_request(),
        ..LinkConfig::default()
    };
    let link = Link::open(endpoint, link_cfg)?;
    app.run_live(&link, &name, &mut NoDriver, cli.replay.is_some())?;
    Ok(())
}
