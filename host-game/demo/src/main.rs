//! `trax-demo`: Train Trax with no hardware. A virtual camera box (simulator + tracker +
//! daemon on loopback TCP) feeds host-game's frame loop, and a demo player lays the tracks; drag
//! tags with the mouse, turn them with the wheel.

use anyhow::{bail, Result};
use clap::Parser;

use host_game::app::{self, App, RunArgs};
use host_game::game::role_ids;
use host_game::link::{Link, LinkConfig};
use host_game::session::Session;
use trax_demo::driver::DemoDriver;
use trax_demo::player::DemoPlayer;
use trax_demo::vbox::{Pacing, VirtualBox};

/// Train Trax without hardware: a virtual camera box and a demo player.
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
struct Cli {
    /// Accepted and ignored, for scripts written for `trax-game --demo`.
    #[arg(long, hide = true)]
    demo: bool,
    #[command(flatten)]
    run: RunArgs,
}

/// How often the demo player is too late on purpose (so that games end).
const MISS_CHANCE: f32 = 0.08;

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("trax-demo: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    let args = &cli.run;
    args.validate()?;
    args.prepare()?;
    let seed = args.seed();
    eprintln!("trax-demo: seed {seed} (replay this deal with --seed {seed})");
    let (profile, cfg) = app::game_config(args.profile.as_deref(), seed)?;
    check_roles(args, &profile)?;
    let mut app = App::new("trax-demo", Session::new(cfg)?, args)?;
    let (scene, player) = DemoPlayer::new(seed, MISS_CHANCE);
    let pacing = if args.headless {
        Pacing::Stepped
    } else {
        Pacing::Paced
    };
    let vbox = VirtualBox::start_with(scene, seed, pacing, &profile).map_err(anyhow::Error::msg)?;
    let link = Link::open(
        vbox.endpoint(),
        LinkConfig {
            record_to: args.record_stream.clone(),
            // The camera view shows the simulator's real frames once the box sends previews.
            preview: args.preview_request(),
            ..LinkConfig::default()
        },
    )?;
    let mut driver = DemoDriver::new(vbox, player);
    if args.headless {
        app.run_stepped(
            &link,
            "demo (virtual camera box on loopback TCP, stepped)",
            &mut driver,
        )?;
    } else {
        app.run_live(
            &link,
            "demo (virtual camera box on loopback TCP)",
            &mut driver,
            false,
        )?;
    }
    // The host lets go of the link before the box stops, so that the end of the run is not
    // taken for a lost box.
    drop(link);
    drop(driver);
    Ok(())
}

/// The demo's printed set has the default roles; a profile with others cannot play it.
fn check_roles(args: &RunArgs, profile: &board_config::Profile) -> Result<()> {
    let d = board_config::Tags::default();
    match &args.profile {
        Some(path) if role_ids(&profile.tags) != role_ids(&d) => bail!(
            "{}: the demo's printed set has board tags {:?}, start tag {} and track tags {:?}; \
             this profile gives other roles: use it with trax-game --port, or give the demo a \
             profile with these roles (e.g. board-config/profiles/sim.toml)",
            path.display(),
            d.board_ids().ids(),
            d.start,
            d.track
        ),
        _ => Ok(()),
    }
}
