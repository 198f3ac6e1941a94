//! `traxbox run`: capture, track and stream packets until the source ends or `--frames`.

use anyhow::{anyhow, Result};
use board_config::Profile;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use trax_tracker::source::FrameSource;
use traxbox::daemon::{Daemon, Options};
use traxbox::log::Level;
use traxbox::source::AnySource;
use traxbox::spec::{SinkSpec, SourceSpec};

/// The profile a board uses when `--profile` is not given (installed by the .deb).
pub const SYSTEM_PROFILE: &str = "/etc/traxbox/profile.toml";

/// Arguments of `traxbox run`; flags override the profile's keys.
#[derive(clap::Args)]
pub struct RunArgs {
    /// Frame source: v4l:/dev/videoN, sim[:SCENARIO] or dir:PATH (default: camera.device).
    #[arg(long)]
    source: Option<String>,
    /// Packet sink: serial:/dev/ttyX[@BAUD], pty, tcp:ADDRESS:PORT (listen for the game, e.g.
    /// tcp:0.0.0.0:7319; port 0 picks a free one), file:PATH or stdout (default: link.sink).
    #[arg(long)]
    sink: Option<String>,
    /// Stop after this many processed frames.
    #[arg(long, allow_negative_numbers = true)]
    frames: Option<u64>,
    /// Profile file (default /etc/traxbox/profile.toml when it exists, else built-in defaults).
    #[arg(long)]
    profile: Option<PathBuf>,
    /// Print statistics once a second and a summary at the end (stderr).
    #[arg(long)]
    stats: bool,
    /// error, warn, info or debug.
    #[arg(long, default_value = "info")]
    log_level: String,
}

/// Loads `--profile`, else the system profile when present, else the defaults; checks roles.
pub fn load_profile(path: Option<&Path>) -> Result<(Profile, String)> {
    let (profile, name) = match path {
        Some(p) => (Profile::load(p)?, p.display().to_string()),
        None if Path::new(SYSTEM_PROFILE).exists() => (
            Profile::load(Path::new(SYSTEM_PROFILE))?,
            SYSTEM_PROFILE.to_string(),
        ),
        None => (Profile::default(), "(built-in defaults)".to_string()),
    };
    traxbox::profile::check_tag_ids(&profile, &name)?;
    Ok((profile, name))
}

/// Runs `traxbox run`.
pub fn main(args: RunArgs) -> Result<()> {
    traxbox::log::set_level(Level::parse(&args.log_level)?);
    let (mut profile, profile_name) = load_profile(args.profile.as_deref())?;
    let source_text = args
        .source
        .clone()
        .unwrap_or_else(|| profile.camera.device.clone());
    let sink_text = args
        .sink
        .clone()
        .unwrap_or_else(|| profile.link.sink.clone());
    let from = |flag: bool, key: &str| {
        if flag {
            String::new()
        } else {
            format!(" (from {key} in {profile_name})")
        }
    };
    let source: SourceSpec = source_text
        .parse()
        .map_err(|e| anyhow!("{e}{}", from(args.source.is_some(), "camera.device")))?;
    let sink: SinkSpec = sink_text
        .parse()
        .map_err(|e| anyhow!("{e}{}", from(args.sink.is_some(), "link.sink")))?;
    traxbox::info!("profile {profile_name}; source {source_text}; sink {sink_text}");

    let mut src = AnySource::open(&source, &profile.camera)?;
    src.calibrate(&mut profile.camera);
    if !profile.camera.is_calibrated() {
        traxbox::warn!(
            "{profile_name} holds no camera calibration: poses are approximate (nominal {} deg lens, no distortion); {}",
            profile.camera.hfov_deg,
            traxbox::feature::HOW_TO_CALIBRATE
        );
    }
    let link = traxbox::sink::open(&sink, profile.link.baud)?;
    if let Some(path) = &link.pty_path {
        // The host needs this path; stdout is free when the sink is a pty.
        println!("{path}");
        traxbox::info!("pty ready: connect the game with `trax-game --port {path}`");
    }
    if let Some(server) = &link.tcp {
        let addr = server.local_addr();
        // One line a script can parse, whatever the log level (the port may have been 0).
        eprintln!("traxbox: listening on tcp:{addr}");
        traxbox::info!(
            "connect the game with `trax-game --port tcp:HOST:{}` (HOST: this box's name or address)",
            addr.port()
        );
    }
    traxbox::info!("streaming to {}", link.name);
    // The preview budget (docs/wire.md 11.5) follows the link's baud: the spec's, else the
    // profile's; a pty is budgeted as a 115200 baud UART (daemon::PTY_BUDGET_BAUD).
    let link_baud = match &sink {
        SinkSpec::Serial { baud, .. } => Some(baud.unwrap_or(profile.link.baud)),
        _ => None,
    };
    let opts = Options {
        print_stats: args.stats,
        link_baud,
        ..Options::default()
    };
    let mut daemon = Daemon::new(&profile, src.size(), link, opts)?;
    let stop = AtomicBool::new(false);
    let result = daemon.run(&mut src, args.frames, &stop);
    let summary = daemon.finish();
    if args.stats {
        eprintln!("traxbox: summary: {summary}");
    } else {
        traxbox::info!("{} frames, {} bytes written", summary.frames, summary.bytes);
    }
    Ok(result?)
}
