//! `trax-game`: Train Trax on the PC, fed by a camera box, a recording or the built-in demo.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Parser;

use host_game::demo::player::DemoPlayer;
use host_game::demo::vbox::{self, VirtualBox};
use host_game::demo::Session;
#[cfg(feature = "window")]
use host_game::game::Vec2;
use host_game::game::{GameConfig, TagRoles};
use host_game::link::{self, Endpoint, Link, LinkConfig, LinkState, Pacing};
use host_game::render::{Renderer, Scene};
use host_game::table::Applied;

/// Train Trax: a tabletop train game played with printed tags and a camera box.
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
struct Cli {
    /// Serial port of a real camera box (e.g. /dev/ttyACM0 or /dev/traxbox).
    #[arg(long, value_name = "PATH", conflicts_with_all = ["replay", "demo"])]
    port: Option<PathBuf>,
    /// Baud rate for --port (ignored by USB gadgets).
    #[arg(long, default_value_t = 115_200)]
    baud: u32,
    /// Replay a recorded stream: raw wire bytes or the host's own recording.
    #[arg(long, value_name = "FILE", conflicts_with = "demo")]
    replay: Option<PathBuf>,
    /// With --replay: read the whole file and print one JSON object of link statistics.
    #[arg(long, requires = "replay")]
    link_stats: bool,
    /// No hardware: a virtual camera box (simulator + tracker over a pty) and a demo player.
    #[arg(long)]
    demo: bool,
    /// End after this many seconds (simulated seconds in a headless demo), exit 0.
    #[arg(long, value_name = "N")]
    seconds: Option<f64>,
    /// No window: run without a display (use --record DIR to see what happened).
    #[arg(long)]
    headless: bool,
    /// Write a PNG frame every few seconds and DIR/summary.json.
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// Seed for the game (dealing, station, random tracks) and the demo player. Default: a
    /// fresh one from the system's entropy; the seed in use is printed at start, so a game
    /// can be replayed with --seed N.
    #[arg(long, value_name = "N")]
    seed: Option<u64>,
    /// Tag roles, tag size and game rules from a board-config profile (its [tags] and [game]
    /// sections: board/start/track IDs, start trigger and hold, deck, extra tracks, carry
    /// time), e.g. board-config/profiles/rpi4-usb-webcam.toml. Default: the built-in roles.
    #[arg(long, value_name = "FILE")]
    profile: Option<PathBuf>,
    /// Start with the debug overlay on (raw tag poses, IDs, states); D toggles it.
    #[arg(long)]
    debug_overlay: bool,
    /// Save the link's byte stream (with timestamps) to FILE; replay it with --replay.
    #[arg(long, value_name = "FILE")]
    record_stream: Option<PathBuf>,
    /// No sound (sound plays only in builds with the `sound` feature; never when headless).
    #[arg(long)]
    mute: bool,
}

/// Frame size of the window and the recorded PNGs.
const SIZE: (u32, u32) = (1024, 640);
/// Headless demo: a PNG every this many camera frames (2 s at 30 fps).
const PNG_EVERY_FRAMES: u64 = 60;
/// Live modes: a PNG every this long.
const PNG_EVERY: Duration = Duration::from_secs(3);

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("trax-game: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    if cli.link_stats {
        let path = cli
            .replay
            .as_deref()
            .context("--link-stats needs --replay FILE")?;
        let stats = link::link_stats(path)?;
        println!("{}", serde_json::to_string(&stats)?);
        return Ok(());
    }
    if let Some(s) = cli.seconds {
        if !(s.is_finite() && s >= 0.0) {
            bail!("--seconds {s}: give a number of seconds, 0 or more");
        }
    }
    if cli.port.is_none() && cli.replay.is_none() && !cli.demo {
        bail!("choose a source: --demo (no hardware), --port /dev/ttyACM0 (a camera box) or --replay FILE");
    }
    if let Some(dir) = &cli.record {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the record directory {}", dir.display()))?;
    }
    if !cli.headless {
        check_display()?;
    }
    let seed = cli.seed.unwrap_or_else(entropy_seed);
    eprintln!("trax-game: seed {seed} (replay this deal with --seed {seed})");
    let cfg = game_config(&cli, seed)?;
    let session = Session::new(cfg).map_err(|e| anyhow::anyhow!("{e}"))?;
    let link_cfg = LinkConfig {
        record_to: cli.record_stream.clone(),
        ..LinkConfig::default()
    };
    let mut app = App {
        session,
        renderer: Renderer::new(SIZE.0, SIZE.1)?,
        record: cli.record.clone(),
        pngs: 0,
        debug: cli.debug_overlay,
        sound: host_game::sound::Sound::open(!cli.mute && !cli.headless),
    };
    if cli.demo && cli.headless {
        return app.demo_stepped(&cli, seed, link_cfg);
    }
    let (endpoint, source, vbox) = if cli.demo {
        let (scene, player) = DemoPlayer::new(seed, 0.08);
        let b = VirtualBox::start(scene, seed, vbox::Pacing::Paced).map_err(anyhow::Error::msg)?;
        let ep = Endpoint::Serial {
            path: b.pty_path().into(),
            baud: 921_600,
        };
        (
            ep,
            "demo (virtual camera box on a pty)".to_string(),
            Some((b, player)),
        )
    } else if let Some(p) = &cli.port {
        (
            Endpoint::Serial {
                path: p.clone(),
                baud: cli.baud,
            },
            p.display().to_string(),
            None,
        )
    } else {
        let p = cli.replay.clone().context("no replay file")?;
        if !p.exists() {
            bail!("replay file {} does not exist", p.display());
        }
        let name = format!("replay {}", p.display());
        (
            Endpoint::Replay {
                path: p,
                pacing: Pacing::Recorded,
            },
            name,
            None,
        )
    };
    let link = Link::open(endpoint, link_cfg)?;
    app.live(&cli, &link, &source, vbox)
}

/// The game's configuration: the profile's [tags] and [game] sections when one is given
/// (the built-in defaults otherwise), with `seed`.
fn game_config(cli: &Cli, seed: u64) -> Result<GameConfig> {
    let base = GameConfig {
        seed,
        ..GameConfig::default()
    };
    let Some(path) = &cli.profile else {
        // The default profile: the printed set's roles, a 50 mm tag on a 60 mm card.
        return base
            .with_profile(&board_config::Profile::default())
            .map_err(|e| anyhow::anyhow!("{e}"));
    };
    let profile = board_config::Profile::load(path)?;
    let cfg = base
        .with_profile(&profile)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    if cli.demo && cfg.roles != TagRoles::default() {
        let d = TagRoles::default();
        bail!(
            "{}: the demo's printed set has board tags {:?}, start tag {} and track tags {:?}; \
             this profile gives other roles: use it with --port, or give the demo a profile \
             with these roles (e.g. board-config/profiles/sim.toml)",
            path.display(),
            d.board,
            d.start,
            d.tracks
        );
    }
    Ok(cfg)
}

/// A seed nobody chose: the standard library's per-process random keys (from the operating
/// system) mixed with the clock and the process ID.
fn entropy_seed() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or_default();
    h.write_u128(now);
    h.write_u32(std::process::id());
    h.finish()
}

/// A window needs a display server and window support in this build.
fn check_display() -> Result<()> {
    let set = |k: &str| std::env::var_os(k).is_some_and(|v| !v.is_empty());
    if !(set("DISPLAY") || set("WAYLAND_DISPLAY")) {
        bail!("no display found (DISPLAY/WAYLAND_DISPLAY unset): run with --headless --record DIR, or under xvfb-run");
    }
    if cfg!(not(feature = "window")) {
        bail!("this build has no window support (feature `window` off): run with --headless --record DIR");
    }
    Ok(())
}

struct App {
    session: Session,
    renderer: Renderer,
    record: Option<PathBuf>,
    pngs: u32,
    debug: bool,
    sound: host_game::sound::Sound,
}

impl App {
    fn draw(&mut self, link: LinkState, source: &str, host: Option<(f32, f32)>) {
        let scene = Scene {
            game: self.session.game().state(),
            table: self.session.table(),
            link,
            debug: self.debug,
            source,
            host,
        };
        self.renderer.render(&scene);
    }

    fn print_notes(&mut self) {
        for n in self.session.drain_notes() {
            eprintln!("trax-game: {n}");
        }
    }

    fn save_png(&mut self) -> Result<()> {
        if let Some(dir) = &self.record {
            let path = dir.join(format!("frame-{:04}.png", self.pngs));
            self.renderer.save_png(&path)?;
            self.pngs += 1;
        }
        Ok(())
    }

    fn finish(&mut self, link: &Link) -> Result<()> {
        let pngs = self.pngs;
        let s = self.session.summary_mut();
        s.pngs = pngs;
        s.link = Some(link.counters());
        let json = serde_json::to_string_pretty(self.session.summary())?;
        match &self.record {
            Some(dir) => {
                let path = dir.join("summary.json");
                std::fs::write(&path, json + "\n")
                    .with_context(|| format!("cannot write {}", path.display()))?;
            }
            None => println!("{json}"),
        }
        Ok(())
    }

    /// The headless demo: one camera frame per step, 1/30 s of game time each, as fast as
    /// the machine allows; deterministic for a seed.
    fn demo_stepped(&mut self, cli: &Cli, seed: u64, link_cfg: LinkConfig) -> Result<()> {
        let (scene, mut player) = DemoPlayer::new(seed, 0.08);
        let vb =
            VirtualBox::start(scene, seed, vbox::Pacing::Stepped).map_err(anyhow::Error::msg)?;
        let link = Link::open(
            Endpoint::Serial {
                path: vb.pty_path().into(),
                baud: 921_600,
            },
            link_cfg,
        )?;
        wait_connected(&link)?;
        let shared = vb.scene();
        let frames = cli.seconds.map(|s| (s * 30.0).round() as u64);
        let ticks_per_frame = 2;
        let source = "demo (virtual camera box on a pty, stepped)";
        let mut k = 0u64;
        let mut since_png = 0u64;
        while frames.is_none_or(|n| k < n) {
            if !vb.step() {
                bail!(
                    "the virtual box stopped: {}",
                    vb.error().unwrap_or_default()
                );
            }
            // Wait for this frame's packet; the others (Hello, Board, Stats) come on the way.
            let deadline = Instant::now() + Duration::from_secs(20);
            loop {
                let Some(msg) = link.recv_timeout(Duration::from_millis(200)) else {
                    if Instant::now() > deadline {
                        bail!(
                            "no frame from the virtual box for 20 s: {}",
                            vb.error().unwrap_or_else(|| "it may be stuck".into())
                        );
                    }
                    continue;
                };
                let applied = self.session.take(&msg);
                self.print_notes();
                if applied == Applied::Frame {
                    break;
                }
            }
            for _ in 0..ticks_per_frame {
                // Simulated time: a frame that arrived is a connected link, however long the
                // machine took to make it.
                self.session.tick(LinkState::Connected);
            }
            {
                let mut s = shared.lock().unwrap_or_else(|p| p.into_inner());
                player.update(self.session.game().state(), &mut s, 1.0 / 30.0);
            }
            k += 1;
            since_png += 1;
            if self.record.is_some() && since_png == PNG_EVERY_FRAMES {
                since_png = 0;
                self.draw(LinkState::Connected, source, None);
                self.save_png()?;
            }
        }
        if self.record.is_some() {
            self.draw(LinkState::Connected, source, None);
            self.save_png()?;
        }
        self.finish(&link)
    }

    /// Window or headless at wall-clock pace: port, replay or the paced demo.
    fn live(
        &mut self,
        cli: &Cli,
        link: &Link,
        source: &str,
        mut demo: Option<(VirtualBox, DemoPlayer)>,
    ) -> Result<()> {
        #[cfg(feature = "window")]
        let mut window = if cli.headless {
            None
        } else {
            Some(
                host_game::window::Window::open("Train Trax", SIZE.0 as usize, SIZE.1 as usize)
                    .map_err(anyhow::Error::msg)?,
            )
        };
        let dt = Duration::from_secs_f32(self.session.game().config().dt_s);
        let start = Instant::now();
        let mut next_tick = start;
        let mut last_png = start;
        #[cfg(feature = "window")]
        let mut grabbed: Option<usize> = None;
        let mut fps = (0.0f32, Instant::now(), 0u32);
        let mut render_ms = 0.0f32;
        let mut drawn = 0u64;
        loop {
            let now = Instant::now();
            if cli
                .seconds
                .is_some_and(|s| now.duration_since(start).as_secs_f64() >= s)
            {
                break;
            }
            while let Some(msg) = link.poll() {
                self.session.take(&msg);
            }
            self.print_notes();
            let state = link.state();
            let mut ticks = 0;
            while next_tick <= now && ticks < 6 {
                let events = self.session.tick(state);
                self.sound.play(events);
                if let Some((vb, player)) = demo.as_mut() {
                    let shared = vb.scene();
                    let mut s = shared.lock().unwrap_or_else(|p| p.into_inner());
                    player.update(self.session.game().state(), &mut s, dt.as_secs_f64());
                }
                next_tick += dt;
                ticks += 1;
            }
            if next_tick < now {
                // Too far behind (a stall): drop the backlog rather than fast-forward.
                next_tick = now + dt;
            }
            let t0 = Instant::now();
            self.draw(state, source, Some((fps.0, render_ms)));
            render_ms = t0.elapsed().as_secs_f32() * 1000.0;
            fps.2 += 1;
            drawn += 1;
            if fps.1.elapsed() >= Duration::from_secs(1) {
                fps.0 = fps.2 as f32 / fps.1.elapsed().as_secs_f32();
                fps = (fps.0, Instant::now(), 0);
            }
            if self.record.is_some() && last_png.elapsed() >= PNG_EVERY {
                self.save_png()?;
                last_png = Instant::now();
            }
            #[cfg(feature = "window")]
            if let Some(w) = window.as_mut() {
                let input = w.present(&self.renderer).map_err(anyhow::Error::msg)?;
                if input.quit {
                    break;
                }
                if input.toggle_debug {
                    self.debug = !self.debug;
                }
                if let Some((vb, player)) = demo.as_mut() {
                    handle_mouse(&self.renderer, vb, player, &input, &mut grabbed);
                }
                continue;
            }
            if state == LinkState::Ended && cli.replay.is_some() && cli.seconds.is_none() {
                // A headless replay ends with its file.
                break;
            }
            std::thread::sleep(next_tick.saturating_duration_since(Instant::now()));
        }
        if self.record.is_some() {
            self.save_png()?;
        }
        let secs = start.elapsed().as_secs_f64();
        eprintln!(
            "trax-game: {drawn} frames drawn in {secs:.1} s ({:.1} fps), last render {render_ms:.1} ms",
            drawn as f64 / secs.max(1e-9)
        );
        if let Some((vb, _)) = &demo {
            if let Some(e) = vb.error() {
                eprintln!("trax-game: the virtual box stopped: {e}");
            }
        }
        self.finish(link)
    }
}

#[cfg(feature = "window")]
fn handle_mouse(
    r: &Renderer,
    vb: &VirtualBox,
    player: &mut DemoPlayer,
    input: &host_game::window::Input,
    grabbed: &mut Option<usize>,
) {
    let Some((x, y)) = input.mouse else {
        *grabbed = None;
        return;
    };
    let Some(at) = r.board_view().to_board(x, y) else {
        return;
    };
    let shared = vb.scene();
    let mut scene = shared.lock().unwrap_or_else(|p| p.into_inner());
    // One wheel notch turns a tag by 15 degrees.
    let turn = input.wheel.signum() * if input.wheel != 0.0 { 15.0 } else { 0.0 };
    if input.mouse_down || turn != 0.0 {
        if grabbed.is_none() {
            *grabbed = player.grab(&scene, at);
        }
        if let Some(idx) = *grabbed {
            let to = if input.mouse_down {
                at
            } else {
                tag_at(player, &scene, idx).unwrap_or(at)
            };
            player.drag(&mut scene, idx, to, turn);
        }
        if !input.mouse_down {
            *grabbed = None;
        }
    } else {
        *grabbed = None;
    }
}

#[cfg(feature = "window")]
fn tag_at(player: &DemoPlayer, scene: &trax_sim::Scene, idx: usize) -> Option<Vec2> {
    scene
        .tags
        .get(idx)
        .map(|t| player.board_frame().to_board([t.x_mm, t.y_mm]))
}

/// Waits until the link has opened its port (a pty opens at once).
fn wait_connected(link: &Link) -> Result<()> {
    let deadline = Instant::now() + Duration::from_secs(5);
    while link.state() == LinkState::Reconnecting {
        if Instant::now() > deadline {
            bail!("cannot open the virtual box's pty within 5 s");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(())
}
