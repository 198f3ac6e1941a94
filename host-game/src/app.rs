//! The host's frame loop: an open [`Link`] in, game ticks, frames on screen or in PNGs and a
//! summary out.
//!
//! `trax-game` (a camera box or a replay) and `trax-demo` (the virtual box) share this
//! loop; what only a source knows (moving the demo's virtual tags, making one frame on
//! request) comes in through [`Driver`] and [`Stepper`]. Two ways to run:
//!
//! - [`App::run_live`]: wall-clock pace, in a window or headless;
//! - [`App::run_stepped`]: one camera frame per step and 1/30 s of game time for each, as
//!   fast as the machine allows, so a headless demo is deterministic for a seed.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::game::{ConfigError, GameConfig, GameState, Vec2};
use crate::link::{Link, LinkState};
use crate::preview::{GAME_PREVIEW, SETUP_PREVIEW};
use crate::render::{RenderError, Renderer, Scene};
use crate::session::Session;
use crate::sound::Sound;
use crate::table::Applied;
use trax_wire::PreviewRequest;

/// Frame size of the window and the recorded PNGs (px).
pub const SIZE: (u32, u32) = (1024, 640);
/// Stepped runs: a PNG every this many camera frames (2 s at 30 fps).
pub const PNG_EVERY_FRAMES: u64 = 60;
/// Live runs: a PNG every this long.
pub const PNG_EVERY: Duration = Duration::from_secs(3);
/// Camera frames per second of a stepped run (the simulator's rate).
pub const STEPPED_FPS: f64 = 30.0;

/// The options every source shares: how long, where to, with which seed and profile.
#[derive(clap::Args, Clone, Debug, Default, PartialEq)]
pub struct RunArgs {
    /// End after this many seconds (simulated seconds in a headless demo), exit 0.
    #[arg(long, value_name = "N")]
    pub seconds: Option<f64>,
    /// No window: run without a display (use --record DIR to see what happened).
    #[arg(long)]
    pub headless: bool,
    /// Write a PNG frame every few seconds and DIR/summary.json.
    #[arg(long, value_name = "DIR")]
    pub record: Option<PathBuf>,
    /// Seed for the game (dealing, station, random tracks) and the demo player. Default: a
    /// fresh one from the system's entropy; the seed in use is printed at start, so a game
    /// can be replayed with --seed N.
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Tag roles, tag size and game rules from a board-config profile (its [tags] and [game]
    /// sections: board/start/track IDs, start trigger and hold, deck, extra tracks, carry
    /// time), e.g. board-config/profiles/rpi4-usb-webcam.toml. Default: the built-in roles.
    /// The box's Hello overrides the tag size. trax-game also takes the serial port and baud
    /// rate from its [link] (`port`, and the rate the box sets) unless --port or --baud say.
    #[arg(long, value_name = "FILE")]
    pub profile: Option<PathBuf>,
    /// Start with the debug overlay on (raw tag poses, IDs, states); D toggles it.
    #[arg(long)]
    pub debug_overlay: bool,
    /// Save the link's byte stream (with timestamps) to FILE; replay it with --replay.
    #[arg(long, value_name = "FILE")]
    pub record_stream: Option<PathBuf>,
    /// No sound (sound plays only in builds with the `sound` feature; never when headless).
    #[arg(long)]
    pub mute: bool,
    /// The set-up view: a large live camera preview with the box's focus, exposure and
    /// board-tag figures and a sentence for each problem (with --headless --record DIR the
    /// frames go to PNGs); asks the box for 320 x 240 previews as fast as the link allows.
    #[arg(long)]
    pub setup: bool,
    /// Do not ask the box for camera previews (the camera view stays a schematic).
    #[arg(long, conflicts_with = "setup")]
    pub no_preview: bool,
}

impl RunArgs {
    /// Checks the values alone (no file touched): `--seconds` must be 0 or more.
    pub fn validate(&self) -> Result<(), RunError> {
        if let Some(s) = self.seconds {
            if !(s.is_finite() && s >= 0.0) {
                return Err(RunError::BadSeconds(s));
            }
        }
        Ok(())
    }

    /// Makes the record directory and, for a window, checks that there is a display.
    pub fn prepare(&self) -> Result<(), RunError> {
        if let Some(dir) = &self.record {
            std::fs::create_dir_all(dir).map_err(|source| RunError::Write {
                path: dir.clone(),
                source,
            })?;
        }
        if !self.headless {
            check_display()?;
        }
        Ok(())
    }

    /// The previews to ask the box for when the link opens: [`SETUP_PREVIEW`] with
    /// `--setup`, none with `--no-preview`, else [`GAME_PREVIEW`] (the camera view).
    pub fn preview_request(&self) -> Option<PreviewRequest> {
        if self.setup {
            Some(SETUP_PREVIEW)
        } else if self.no_preview {
            None
        } else {
            Some(GAME_PREVIEW)
        }
    }

    /// The seed to play with: `--seed`, or a fresh one.
    pub fn seed(&self) -> u64 {
        self.seed.unwrap_or_else(entropy_seed)
    }
}

/// Why a run could not start or stopped early; each names the fix.
#[derive(Debug)]
#[non_exhaustive]
pub enum RunError {
    /// `--seconds` is negative or not a number.
    BadSeconds(f64),
    /// A window was asked for, but there is no display server.
    NoDisplay,
    /// A window was asked for, but this build has no window support.
    NoWindowSupport,
    /// The window could not be opened or failed (the message says why and what to do).
    Window(String),
    /// The renderer refused the frame size.
    Render(RenderError),
    /// A PNG, the summary or the record directory could not be written.
    Write {
        /// The file or directory.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// The summary could not be turned into JSON.
    Summary(serde_json::Error),
    /// The source stopped (the demo's virtual box failed); its reason.
    SourceStopped(String),
    /// A stepped source made no frame within `waited_s` seconds; what it said.
    NoFrame {
        /// How long the loop waited (s).
        waited_s: u64,
        /// The source's error, or a guess.
        detail: String,
    },
    /// The link did not open its port within `waited_s` seconds.
    NotOpened {
        /// How long the loop waited (s).
        waited_s: u64,
    },
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::BadSeconds(s) => write!(f, "--seconds {s}: give a number of seconds, 0 or more"),
            RunError::NoDisplay => f.write_str(
                "no display found (DISPLAY/WAYLAND_DISPLAY unset): run with --headless --record DIR, or under xvfb-run",
            ),
            RunError::NoWindowSupport => f.write_str(
                "this build has no window support (feature `window` off): run with --headless --record DIR",
            ),
            RunError::Window(m) => f.write_str(m),
            RunError::Render(e) => write!(f, "{e}"),
            RunError::Write { path, source } => write!(f, "cannot write {}: {source}", path.display()),
            RunError::Summary(e) => write!(f, "cannot write the summary as JSON: {e}"),
            RunError::SourceStopped(m) => write!(f, "the virtual box stopped: {m}"),
            RunError::NoFrame { waited_s, detail } => {
                write!(f, "no frame from the virtual box for {waited_s} s: {detail}")
            }
            RunError::NotOpened { waited_s } => {
                write!(f, "cannot open the virtual box's pty within {waited_s} s")
            }
        }
    }
}

impl std::error::Error for RunError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RunError::Render(e) => Some(e),
            RunError::Write { source, .. } => Some(source),
            RunError::Summary(e) => Some(e),
            _ => None,
        }
    }
}

/// Why the game's configuration could not be built from a profile.
#[derive(Debug)]
pub enum ProfileConfigError {
    /// The profile could not be read, parsed or checked (the error names file and key).
    Profile(board_config::ProfileError),
    /// The profile is valid, but the game cannot play with it.
    Game {
        /// The profile file.
        file: PathBuf,
        /// What the game refused.
        error: ConfigError,
    },
}

impl std::fmt::Display for ProfileConfigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ProfileConfigError::Profile(e) => write!(f, "{e}"),
            ProfileConfigError::Game { file, error } => write!(f, "{}: {error}", file.display()),
        }
    }
}

impl std::error::Error for ProfileConfigError {}

/// The profile at `path` (or the default profile: the printed set's roles, a 50 mm tag on a
/// 60 mm card) and the game's configuration from its [tags] and [game] sections, with `seed`.
pub fn game_config(
    path: Option<&Path>,
    seed: u64,
) -> Result<(board_config::Profile, GameConfig), ProfileConfigError> {
    let base = GameConfig {
        seed,
        ..GameConfig::default()
    };
    let (profile, file) = match path {
        Some(p) => (
            board_config::Profile::load(p).map_err(ProfileConfigError::Profile)?,
            p.to_path_buf(),
        ),
        None => (
            board_config::Profile::default(),
            PathBuf::from("(default profile)"),
        ),
    };
    let cfg = base
        .with_profile(&profile)
        .map_err(|error| ProfileConfigError::Game { file, error })?;
    Ok((profile, cfg))
}

/// A seed nobody chose: the standard library's per-process random keys (from the operating
/// system) mixed with the clock and the process ID.
pub fn entropy_seed() -> u64 {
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

/// A window needs a display server (on X11/Wayland systems: DISPLAY or WAYLAND_DISPLAY set;
/// Windows and macOS always have one) and window support in this build.
pub fn check_display() -> Result<(), RunError> {
    if cfg!(all(unix, not(target_os = "macos"))) {
        let set = |k: &str| std::env::var_os(k).is_some_and(|v| !v.is_empty());
        if !(set("DISPLAY") || set("WAYLAND_DISPLAY")) {
            return Err(RunError::NoDisplay);
        }
    }
    if cfg!(not(feature = "window")) {
        return Err(RunError::NoWindowSupport);
    }
    Ok(())
}

/// Where the mouse is, in the board's terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PointerAt {
    /// Not over the window.
    Away,
    /// Over the window, outside the board view.
    OffBoard,
    /// Over the board view at this board point (mm).
    Board(Vec2),
}

/// The mouse in one window frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pointer {
    /// Where it is.
    pub at: PointerAt,
    /// Left button held.
    pub down: bool,
    /// Wheel steps this frame (positive away from the user).
    pub wheel: f32,
}

/// What the loop asks of a source beyond its link. A camera box or a replay needs none of
/// it (use [`NoDriver`]); the demo moves its virtual tags here.
pub trait Driver {
    /// The game advanced by `dt_s` seconds to `state`: move what the source shows.
    fn advance(&mut self, _state: &GameState, _dt_s: f64) {}
    /// The mouse in a window frame (called once per frame while a window is open).
    fn pointer(&mut self, _pointer: &Pointer) {}
    /// Why the source stopped, if it failed (reported when the run ends).
    fn error(&self) -> Option<String> {
        None
    }
}

/// A source that makes one camera frame on request, for [`App::run_stepped`].
pub trait Stepper: Driver {
    /// Lets one frame through; the reason once the source has stopped.
    fn step(&mut self) -> Result<(), String>;
}

/// The driver of a source that needs none: a camera box or a replay.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoDriver;

impl Driver for NoDriver {}

/// The running program: session, renderer, recording, overlay and sound.
pub struct App {
    name: &'static str,
    session: Session,
    renderer: Renderer,
    record: Option<PathBuf>,
    pngs: u32,
    debug: bool,
    setup: bool,
    /// No window (a build without the `window` feature never opens one).
    #[cfg(feature = "window")]
    headless: bool,
    seconds: Option<f64>,
    sound: Sound,
}

impl App {
    /// An app named `name` (the prefix of its messages) playing `cfg` with `args`' options.
    pub fn new(name: &'static str, session: Session, args: &RunArgs) -> Result<App, RunError> {
        Ok(App {
            name,
            session,
            renderer: Renderer::new(SIZE.0, SIZE.1).map_err(RunError::Render)?,
            record: args.record.clone(),
            pngs: 0,
            debug: args.debug_overlay,
            setup: args.setup,
            #[cfg(feature = "window")]
            headless: args.headless,
            seconds: args.seconds,
            sound: Sound::open(!args.mute && !args.headless),
        })
    }

    /// The renderer (the last frame drawn).
    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }

    /// The session (what was played so far).
    pub fn session(&self) -> &Session {
        &self.session
    }

    fn draw(&mut self, link: LinkState, source: &str, host: Option<(f32, f32)>) {
        let scene = Scene {
            game: self.session.game().state(),
            table: self.session.table(),
            link,
            debug: self.debug,
            source,
            host,
            preview: self.session.previews().latest(),
            setup: self.session.previews().setup(),
            preview_loss: self.session.previews().last_loss(),
        };
        if self.setup {
            self.renderer.render_setup(&scene);
        } else {
            self.renderer.render(&scene);
        }
    }

    fn print_notes(&mut self) {
        for n in self.session.drain_notes() {
            eprintln!("{}: {n}", self.name);
        }
    }

    fn save_png(&mut self) -> Result<(), RunError> {
        if let Some(dir) = &self.record {
            let path = dir.join(format!("frame-{:04}.png", self.pngs));
            self.renderer
                .save_png(&path)
                .map_err(|source| RunError::Write { path, source })?;
            self.pngs += 1;
        }
        Ok(())
    }

    /// Writes the summary to DIR/summary.json (or stdout without `--record`).
    fn finish(&mut self, link: &Link) -> Result<(), RunError> {
        let pngs = self.pngs;
        let s = self.session.summary_mut();
        s.pngs = pngs;
        s.link = Some(link.counters());
        let json =
            serde_json::to_string_pretty(self.session.summary()).map_err(RunError::Summary)?;
        match &self.record {
            Some(dir) => {
                let path = dir.join("summary.json");
                std::fs::write(&path, json + "\n")
                    .map_err(|source| RunError::Write { path, source })?;
            }
            None => println!("{json}"),
        }
        Ok(())
    }

    /// Stepped: one camera frame per step of `source`, 1/30 s of game time each, as fast
    /// as the machine allows; deterministic for a seed. Ends after `--seconds` (simulated).
    pub fn run_stepped(
        &mut self,
        link: &Link,
        name: &str,
        source: &mut dyn Stepper,
    ) -> Result<(), RunError> {
        wait_connected(link)?;
        let frames = self.seconds.map(|s| (s * STEPPED_FPS).round() as u64);
        let frame_s = 1.0 / STEPPED_FPS;
        let ticks_per_frame =
            (frame_s / f64::from(self.session.game().config().dt_s)).round() as u32;
        let mut k = 0u64;
        let mut since_png = 0u64;
        while frames.is_none_or(|n| k < n) {
            source.step().map_err(RunError::SourceStopped)?;
            // Wait for this frame's packet; the others (Hello, Board, Stats) come on the way.
            let deadline = Instant::now() + Duration::from_secs(20);
            loop {
                let Some(msg) = link.recv_timeout(Duration::from_millis(200)) else {
                    if Instant::now() > deadline {
                        return Err(RunError::NoFrame {
                            waited_s: 20,
                            detail: source.error().unwrap_or_else(|| "it may be stuck".into()),
                        });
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
            source.advance(self.session.game().state(), frame_s);
            k += 1;
            since_png += 1;
            if self.record.is_some() && since_png == PNG_EVERY_FRAMES {
                since_png = 0;
                self.draw(LinkState::Connected, name, None);
                self.save_png()?;
            }
        }
        if self.record.is_some() {
            self.draw(LinkState::Connected, name, None);
            self.save_png()?;
        }
        self.finish(link)
    }

    /// Live: wall-clock pace, in a window unless headless; ends after `--seconds`, when the
    /// window closes, or (headless, with `end_with_link`) when the link ends (a replay).
    pub fn run_live(
        &mut self,
        link: &Link,
        name: &str,
        source: &mut dyn Driver,
        end_with_link: bool,
    ) -> Result<(), RunError> {
        #[cfg(feature = "window")]
        let mut window = if self.headless {
            None
        } else {
            Some(
                crate::window::Window::open("Train Trax", SIZE.0 as usize, SIZE.1 as usize)
                    .map_err(RunError::Window)?,
            )
        };
        let dt = Duration::from_secs_f32(self.session.game().config().dt_s);
        let start = Instant::now();
        let mut next_tick = start;
        let mut last_png = start;
        let mut fps = (0.0f32, Instant::now(), 0u32);
        let mut render_ms = 0.0f32;
        let mut drawn = 0u64;
        let mut last_state = LinkState::Connected;
        loop {
            let now = Instant::now();
            if self
                .seconds
                .is_some_and(|s| now.duration_since(start).as_secs_f64() >= s)
            {
                break;
            }
            while let Some(msg) = link.poll() {
                self.session.take(&msg);
            }
            let state = link.state();
            let lost = matches!(state, LinkState::Ended | LinkState::Reconnecting);
            if lost && !matches!(last_state, LinkState::Ended | LinkState::Reconnecting) {
                self.session.end_of_stream();
            }
            last_state = state;
            self.print_notes();
            let mut ticks = 0;
            while next_tick <= now && ticks < 6 {
                let events = self.session.tick(state);
                self.sound.play(events);
                source.advance(self.session.game().state(), dt.as_secs_f64());
                next_tick += dt;
                ticks += 1;
            }
            if next_tick < now {
                // Too far behind (a stall): drop the backlog rather than fast-forward.
                next_tick = now + dt;
            }
            let t0 = Instant::now();
            self.draw(state, name, Some((fps.0, render_ms)));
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
                let input = w.present(&self.renderer).map_err(RunError::Window)?;
                if input.quit {
                    break;
                }
                if input.toggle_debug {
                    self.debug = !self.debug;
                }
                source.pointer(&self.pointer(&input));
                continue;
            }
            if state == LinkState::Ended && end_with_link && self.seconds.is_none() {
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
            "{}: {drawn} frames drawn in {secs:.1} s ({:.1} fps), last render {render_ms:.1} ms",
            self.name,
            drawn as f64 / secs.max(1e-9)
        );
        if let Some(e) = source.error() {
            eprintln!("{}: the virtual box stopped: {e}", self.name);
        }
        self.finish(link)
    }

    /// The window's mouse in board terms.
    #[cfg(feature = "window")]
    fn pointer(&self, input: &crate::window::Input) -> Pointer {
        let at = match input.mouse {
            None => PointerAt::Away,
            Some((x, y)) => match self.renderer.board_view().to_board(x, y) {
                Some(b) => PointerAt::Board(b),
                None => PointerAt::OffBoard,
            },
        };
        Pointer {
            at,
            down: input.mouse_down,
            wheel: input.wheel,
        }
    }
}

/// Waits until the link has opened its port (a pty opens at once).
fn wait_connected(link: &Link) -> Result<(), RunError> {
    let deadline = Instant::now() + Duration::from_secs(5);
    while link.state() == LinkState::Reconnecting {
        if Instant::now() > deadline {
            return Err(RunError::NotOpened { waited_s: 5 });
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(())
}
