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
    /// The camera box: its serial port (e.g. /dev/ttyACM0, /dev/traxbox or COM3), or
    /// tcp:HOST:PORT for a box on the network (e.g. tcp:box.local:7319). Default: the
    /// profile's [link] port.
    #[arg(long, value_name = "PORT", conflicts_with = "replay")]
    port: Option<String>,
    /// Baud rate of the serial port (ignored by USB gadgets and TCP). Default: the box's, as
    /// the profile's [link] gives it (the sink's @BAUD, else baud), else 921600.
    #[arg(long, value_name = "BAUD")]
    baud: Option<u32>,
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

/// What `trax-game` says when it is given nothing to read.
const NO_SOURCE: &str = "choose a source: --port /dev/ttyACM0 (a camera box on a cable), --port \
    tcp:HOST:7319 (a box on the network; or `port` in the profile's [link]) or --replay FILE; \
    without hardware run the demo: cargo run --release -p trax-demo";

/// The port to open (a serial path or `tcp:HOST:PORT`) and the serial baud rate, with where
/// the rate came from.
#[derive(Debug, Clone, PartialEq, Eq)]
struct SerialSettings {
    /// `--port`, else the profile's `link.port`.
    path: PathBuf,
    /// `--baud`, else the box's rate from the profile ([`board_config::Link::sink_baud`]),
    /// which is [`board_config::DEFAULT_BAUD`] when the profile says nothing.
    baud: u32,
    /// Where `baud` came from, for the start-up line.
    baud_from: &'static str,
}

/// The port and baud rate from the flags, each falling back to the profile's `[link]`
/// (the default profile's when none is given); `None` when neither names a port.
fn serial_settings(cli: &Cli, link: &board_config::Link) -> Option<SerialSettings> {
    let path = cli
        .port
        .as_ref()
        .or(link.port.as_ref())
        .map(|p| PathBuf::from(p.trim()))?;
    let (baud, baud_from) = match (cli.baud, &cli.run.profile) {
        (Some(b), _) => (b, "--baud"),
        (None, Some(_)) => (link.sink_baud(), "the box's rate in the profile"),
        (None, None) => (link.sink_baud(), "the box's default rate"),
    };
    Some(SerialSettings {
        path,
        baud,
        baud_from,
    })
}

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
    let seed = cli.run.seed();
    // The profile comes first: its [link] may name the port.
    let (profile, cfg) = app::game_config(cli.run.profile.as_deref(), seed)?;
    let live = match &cli.replay {
        Some(_) => None,
        None => {
            let s = serial_settings(&cli, &profile.link).context(NO_SOURCE)?;
            let text = s.path.to_string_lossy().into_owned();
            // The profile's port was checked when it loaded; a bad --port stops here.
            let endpoint = Endpoint::from_port(&text, s.baud).map_err(|e| {
                anyhow::anyhow!(
                    "--port {text:?} {e}: {} (or a serial port such as /dev/ttyACM0)",
                    board_config::TCP_FORMS
                )
            })?;
            Some((s, endpoint))
        }
    };
    cli.run.prepare()?;
    eprintln!("trax-game: seed {seed} (replay this deal with --seed {seed})");
    let mut app = App::new("trax-game", Session::new(cfg)?, &cli.run)?;
    let (endpoint, name) = match (live, &cli.replay) {
        (Some((s, endpoint)), _) => {
            match &endpoint {
                Endpoint::Tcp { .. } => eprintln!(
                    "trax-game: {} (a box on the network; the link reconnects when it is lost)",
                    endpoint.name()
                ),
                _ => eprintln!(
                    "trax-game: {} at {} baud ({})",
                    s.path.display(),
                    s.baud,
                    s.baud_from
                ),
            }
            let name = endpoint.name();
            (endpoint, name)
        }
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
        (None, None) => bail!(NO_SOURCE),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn cli(args: &[&str]) -> Cli {
        Cli::try_parse_from(std::iter::once("trax-game").chain(args.iter().copied()))
            .expect("the flags parse")
    }

    fn profile(text: &str) -> board_config::Link {
        board_config::Profile::from_toml(text, "p.toml")
            .expect("the profile loads")
            .link
    }

    #[test]
    fn without_flags_or_profile_the_baud_is_the_boxs_default() {
        let c = cli(&["--port", "/dev/ttyACM0"]);
        let s = serial_settings(&c, &board_config::Link::default()).unwrap();
        assert_eq!(s.path, PathBuf::from("/dev/ttyACM0"));
        assert_eq!(s.baud, board_config::DEFAULT_BAUD);
        // The box's own default sink takes the same rate.
        assert_eq!(
            board_config::Profile::default().link.sink_baud(),
            board_config::DEFAULT_BAUD
        );
    }

    #[test]
    fn the_profiles_link_baud_is_used_and_baud_overrides_it() {
        let link = profile("[link]\nbaud = 115200\n");
        let c = cli(&["--profile", "p.toml", "--port", "/dev/ttyACM0"]);
        let s = serial_settings(&c, &link).unwrap();
        assert_eq!(
            (s.baud, s.baud_from),
            (115_200, "the box's rate in the profile")
        );
        let c = cli(&[
            "--profile",
            "p.toml",
            "--port",
            "/dev/ttyACM0",
            "--baud",
            "460800",
        ]);
        let s = serial_settings(&c, &link).unwrap();
        assert_eq!((s.baud, s.baud_from), (460_800, "--baud"));
        // A sink that names its rate is what the box sets, so the host follows it.
        let link = profile("[link]\nsink = \"serial:/dev/ttyAMA0@230400\"\nbaud = 115200\n");
        let c = cli(&["--profile", "p.toml", "--port", "/dev/ttyUSB0"]);
        assert_eq!(serial_settings(&c, &link).unwrap().baud, 230_400);
    }

    #[test]
    fn the_profiles_link_port_is_used_and_port_overrides_it() {
        let link = profile("[link]\nport = \"/dev/ttyACM3\"\n");
        let c = cli(&["--profile", "p.toml"]);
        let s = serial_settings(&c, &link).unwrap();
        assert_eq!(
            (s.path, s.baud),
            (PathBuf::from("/dev/ttyACM3"), board_config::DEFAULT_BAUD)
        );
        let c = cli(&["--profile", "p.toml", "--port", "/dev/ttyUSB1"]);
        assert_eq!(
            serial_settings(&c, &link).unwrap().path,
            PathBuf::from("/dev/ttyUSB1")
        );
        // Neither names a port: no serial source.
        let c = cli(&["--profile", "p.toml"]);
        assert_eq!(serial_settings(&c, &board_config::Link::default()), None);
    }

    #[test]
    fn a_tcp_port_from_the_flag_or_the_profile_is_a_network_box() {
        let link = profile("[link]\nport = \"tcp:box.local:7319\"\n");
        let s = serial_settings(&cli(&["--profile", "p.toml"]), &link).unwrap();
        assert_eq!(
            Endpoint::from_port(&s.path.to_string_lossy(), s.baud).unwrap(),
            Endpoint::Tcp {
                host: "box.local".into(),
                port: 7319
            }
        );
        let c = cli(&["--port", "tcp:127.0.0.1:40213"]);
        let s = serial_settings(&c, &link).unwrap();
        let e = Endpoint::from_port(&s.path.to_string_lossy(), s.baud).unwrap();
        assert_eq!(e.name(), "tcp:127.0.0.1:40213");
        assert!(Endpoint::from_port("tcp:box.local", 0).is_err());
    }
}
