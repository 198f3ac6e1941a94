//! The link: bytes from a serial port, pty, TCP connection, file or stdin -> checked wire
//! messages.
//!
//! A [`Link`] runs one reader thread per source and hands messages to the game through
//! [`Link::poll`]. The thread resynchronises at the next 0x00 after damage (the wire
//! decoder does that), counts and logs every rejected packet, and for a live box survives
//! the link going away: a serial port's path coming back, or the box's TCP port answering
//! again, reopens it with back-off, so the game never restarts. Serial and TCP differ only
//! in how a byte stream is opened ([`Endpoint`]); reconnecting, staleness, commands and
//! recording are one code path above it. Staleness (no Frame for
//! [`LinkConfig::stale_after`]) is worked out when asked, so it shows even while the thread is
//! blocked in a read; a TCP connection that carries no byte at all for
//! [`LinkConfig::silence_limit`] is taken for a dead network and reopened.
//!
//! Replay files are either raw wire streams or the link's own recordings ([`recording`]);
//! [`link_stats`] reads either to the end and counts what it finds.

mod pipeline;
pub mod recording;

use std::fs::File;
use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use serde::Serialize;
use trax_wire::{Config, EncodeError, Msg, PreviewRequest};

pub use pipeline::LinkCounters;
use pipeline::Pipeline;
use recording::{Piece, ReplayReader};
pub use recording::{Recorder, StreamKind, MAGIC};

/// What the game shows while the link is [`LinkState::Stale`].
pub const STALE_MESSAGE: &str = "camera box not responding";

/// Where the bytes come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Endpoint {
    /// A serial port or pty path; reopened whenever it comes back after going away.
    Serial {
        /// Device path, e.g. /dev/ttyACM0 (a symlink such as /dev/traxbox works too).
        path: PathBuf,
        /// Baud rate (ignored by USB gadgets and ptys).
        baud: u32,
    },
    /// A box on the network that listens (`traxbox run --sink tcp:0.0.0.0:PORT`); connected
    /// again whenever the connection is lost, as a serial port is reopened.
    Tcp {
        /// The box's host name or address, e.g. `box.local` or `192.168.1.20`.
        host: String,
        /// Its TCP port, e.g. 7319.
        port: u16,
    },
    /// A raw wire stream or a recording, told apart by the header.
    Replay {
        /// The file.
        path: PathBuf,
        /// How fast to deliver it.
        pacing: Pacing,
    },
    /// Standard input, read as a raw wire stream until its end.
    Stdin,
}

impl Endpoint {
    /// What `--port` (or the profile's `link.port`) names: `tcp:HOST:PORT` is a box on the
    /// network, anything else a serial port path opened at `baud`. A `tcp:` text that does
    /// not parse is an error naming what is wrong ([`board_config::TCP_FORMS`] gives the fix).
    pub fn from_port(port: &str, baud: u32) -> Result<Endpoint, board_config::TcpAddrError> {
        match board_config::TcpAddr::parse_if_tcp(port) {
            Some(addr) => addr.map(|a| Endpoint::Tcp {
                host: a.host,
                port: a.port,
            }),
            None => Ok(Endpoint::Serial {
                path: PathBuf::from(port.trim()),
                baud,
            }),
        }
    }

    /// How the link names it in messages: the path, `tcp:HOST:PORT`, the file or `stdin`.
    pub fn name(&self) -> String {
        match self {
            Endpoint::Serial { path, .. } => path.display().to_string(),
            Endpoint::Tcp { host, port } => board_config::TcpAddr {
                host: host.clone(),
                port: *port,
            }
            .to_string(),
            Endpoint::Replay { path, .. } => path.display().to_string(),
            Endpoint::Stdin => "stdin".into(),
        }
    }
}

/// Replay speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// As recorded: recordings by their chunk timestamps, raw streams by the frames'
    /// capture timestamps. A gap longer than [`MAX_REPLAY_GAP`] is shortened to it.
    Recorded,
    /// As fast as the game takes messages.
    Fast,
}

/// Longest wait between two replayed pieces, so a damaged timestamp cannot freeze a replay.
pub const MAX_REPLAY_GAP: Duration = Duration::from_secs(2);

/// Link tuning; [`Default`] suits a 30 fps camera box.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LinkConfig {
    /// No Frame for this long -> [`LinkState::Stale`] (default 1 s).
    pub stale_after: Duration,
    /// First wait before reopening a lost port (default 50 ms); doubles per failed attempt.
    pub reconnect_min: Duration,
    /// Longest wait between reopen attempts (default 1 s).
    pub reconnect_max: Duration,
    /// Read timeout on the port, which bounds how quickly a stop request is noticed
    /// (default 50 ms).
    pub read_timeout: Duration,
    /// Record every byte read to this file (see [`recording`]).
    pub record_to: Option<PathBuf>,
    /// Log rejected packets to stderr, at most one line a second (default true).
    pub log_rejections: bool,
    /// Messages held for the game; a live link drops new ones when full (counted in
    /// [`LinkCounters::queue_full`]), a replay waits (default 256).
    pub queue: usize,
    /// Sent to the box each time the port (re)opens, so previews come whenever the box is
    /// there (default None: no previews asked for).
    pub preview: Option<PreviewRequest>,
    /// A TCP connection that carries no byte for this long is closed and opened again
    /// (default 5 s). A box sends Stats every second and Hello every two even when stopped,
    /// so silence means a network that went away without a word, which TCP itself may not
    /// notice for minutes. Serial ports ignore it: a silent cable is only [`LinkState::Stale`].
    pub silence_limit: Duration,
    /// How long one TCP connection attempt may take before it counts as unanswered
    /// (default 2 s).
    pub connect_timeout: Duration,
}

impl Default for LinkConfig {
    fn default() -> Self {
        LinkConfig {
            stale_after: Duration::from_secs(1),
            reconnect_min: Duration::from_millis(50),
            reconnect_max: Duration::from_secs(1),
            read_timeout: Duration::from_millis(50),
            record_to: None,
            log_rejections: true,
            queue: 256,
            preview: None,
            silence_limit: Duration::from_secs(5),
            connect_timeout: Duration::from_secs(2),
        }
    }
}

/// How the link is doing, as the game should show it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum LinkState {
    /// Source open and frames arriving.
    Connected,
    /// Source open but no Frame for [`LinkConfig::stale_after`]: [`STALE_MESSAGE`].
    Stale,
    /// The port or the connection is gone (or not there yet); waiting for it to come back.
    Reconnecting,
    /// A replay file or stdin reached its end, or the reader stopped for good.
    Ended,
}

impl LinkState {
    /// A line for the player, or `None` when all is well.
    pub fn message(self) -> Option<&'static str> {
        match self {
            LinkState::Connected => None,
            LinkState::Stale => Some(STALE_MESSAGE),
            LinkState::Reconnecting => Some("camera box disconnected: waiting for it to come back"),
            LinkState::Ended => Some("recording ended"),
        }
    }
}

/// Why a command could not be sent to the board.
#[derive(Debug)]
#[non_exhaustive]
pub enum SendError {
    /// The port is not open right now (the box is unplugged); try again once Connected.
    NotConnected,
    /// The source is a file or stdin: there is no board to talk to.
    ReadOnly,
    /// The message cannot be encoded (e.g. a Config value out of range).
    Encode(EncodeError),
    /// Writing to the port failed.
    Io(io::Error),
}

impl std::fmt::Display for SendError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SendError::NotConnected => f.write_str("camera box not connected; retry when it is"),
            SendError::ReadOnly => {
                f.write_str("replaying a file: there is no camera box to command")
            }
            SendError::Encode(e) => write!(f, "command not sent: {e}"),
            SendError::Io(e) => write!(f, "writing to the camera box failed: {e}"),
        }
    }
}

impl std::error::Error for SendError {}

type Writer = Box<dyn Write + Send>;

struct Inner {
    state: LinkState,
    /// Last Frame, or the moment the source was (re)opened.
    since: Instant,
    counters: LinkCounters,
}

struct Shared {
    stop: AtomicBool,
    inner: Mutex<Inner>,
    /// The port's write half while it is open; `None` while reconnecting.
    writer: Mutex<Option<Writer>>,
    config: LinkConfig,
    writable: bool,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Inner> {
        // A panic elsewhere cannot leave Inner inconsistent (plain counters), so go on.
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn set_state(&self, state: LinkState) {
        let mut inner = self.lock();
        inner.state = state;
        inner.since = Instant::now();
    }

    fn set_writer(&self, w: Option<Writer>) {
        *self.writer.lock().unwrap_or_else(|p| p.into_inner()) = w;
    }

    /// Encodes `msg` and writes it to the port, if one is open.
    fn send(&self, msg: &Msg) -> Result<(), SendError> {
        if !self.writable {
            return Err(SendError::ReadOnly);
        }
        let mut buf = [0u8; trax_wire::MAX_PACKET];
        let packet = trax_wire::encode(msg, &mut buf).map_err(SendError::Encode)?;
        let mut w = self.writer.lock().unwrap_or_else(|p| p.into_inner());
        let w = w.as_mut().ok_or(SendError::NotConnected)?;
        w.write_all(packet)
            .and_then(|()| w.flush())
            .map_err(SendError::Io)
    }

    fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// Sleeps `d` in short steps; false if asked to stop meanwhile.
    fn sleep(&self, d: Duration) -> bool {
        let end = Instant::now() + d;
        while !self.stopped() {
            let now = Instant::now();
            if now >= end {
                return true;
            }
            thread::sleep((end - now).min(Duration::from_millis(20)));
        }
        false
    }
}

/// What the reader thread does with bytes: count, decode, deliver, record.
struct Sink {
    shared: Arc<Shared>,
    pipeline: Pipeline,
    tx: SyncSender<Msg>,
    /// Replays wait for the game; live links never block the reader.
    blocking: bool,
    recorder: Option<Recorder>,
    /// Raw replay pacing by capture timestamps: (first capture_us, replay start).
    frame_clock: Option<(u64, Instant)>,
    pace_frames: bool,
}

impl Sink {
    /// Handles one read; false when the game has gone (the Link was dropped).
    fn bytes(&mut self, data: &[u8]) -> bool {
        if let Some(rec) = &mut self.recorder {
            if let Err(e) = rec.write_chunk(data) {
                eprintln!("trax link: recording stopped: {e}");
                self.recorder = None;
            }
        }
        let mut out = Vec::new();
        self.pipeline.feed(data, |m| out.push(m));
        // Counted before the game sees the messages: a game that reads the counters after its
        // last message finds that message counted.
        self.publish();
        let mut alive = true;
        for m in out {
            if self.pace_frames {
                if let Msg::Frame(f) = &m {
                    self.pace_frame(f.capture_us);
                }
            }
            let is_frame = matches!(m, Msg::Frame(_));
            if is_frame {
                let mut inner = self.shared.lock();
                inner.since = Instant::now();
                inner.state = LinkState::Connected;
            }
            if self.blocking {
                alive &= self.tx.send(m).is_ok();
            } else {
                match self.tx.try_send(m) {
                    Ok(()) => {}
                    Err(TrySendError::Full(_)) => self.pipeline.counters.queue_full += 1,
                    Err(TrySendError::Disconnected(_)) => alive = false,
                }
            }
        }
        self.publish();
        alive && !self.shared.stopped()
    }

    fn pace_frame(&mut self, capture_us: u64) {
        let (first, start) = *self.frame_clock.get_or_insert((capture_us, Instant::now()));
        let due = start + Duration::from_micros(capture_us.saturating_sub(first));
        let wait = due.saturating_duration_since(Instant::now());
        if wait > MAX_REPLAY_GAP {
            // Re-anchor after a jump so that later frames keep their spacing.
            self.frame_clock = Some((capture_us, Instant::now() + MAX_REPLAY_GAP));
        }
        self.shared.sleep(wait.min(MAX_REPLAY_GAP));
    }

    fn publish(&mut self) {
        let reconnects = self.shared.lock().counters.reconnects;
        let mut c = self.pipeline.counters;
        c.reconnects = reconnects;
        self.shared.lock().counters = c;
    }
}

/// A running link; dropping it stops the reader thread.
pub struct Link {
    shared: Arc<Shared>,
    rx: Option<Receiver<Msg>>,
    thread: Option<JoinHandle<()>>,
    /// Stdin reads cannot be interrupted, so that thread is left to end with the process.
    join_on_drop: bool,
}

impl std::fmt::Debug for Link {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Link")
            .field("state", &self.state())
            .field("counters", &self.counters())
            .finish()
    }
}

impl Link {
    /// Starts reading `endpoint`. A serial port that is not there yet, or a box that does
    /// not answer yet, is not an error (the link waits in [`LinkState::Reconnecting`] and
    /// says why on stderr, once per cause); a replay file that cannot be opened, or a
    /// recording that cannot be created, is.
    pub fn open(endpoint: Endpoint, config: LinkConfig) -> io::Result<Link> {
        let recorder = match &config.record_to {
            Some(p) => Some(Recorder::create(p)?),
            None => None,
        };
        match endpoint {
            Endpoint::Serial { path, baud } => {
                let name = path.display().to_string();
                let opener = Box::new(SerialOpener { path, baud });
                Ok(Self::live(config, name, recorder, opener))
            }
            Endpoint::Tcp { host, port } => {
                let opener = Box::new(TcpOpener { host, port });
                let name = opener.name();
                Ok(Self::live(config, name, recorder, opener))
            }
            Endpoint::Replay { path, pacing } => {
                let file = File::open(&path).map_err(|e| {
                    io::Error::new(
                        e.kind(),
                        format!("cannot open replay file {}: {e}", path.display()),
                    )
                })?;
                let name = path.display().to_string();
                Ok(Self::spawn(
                    config,
                    false,
                    true,
                    name,
                    recorder,
                    move |sink| run_replay(sink, file, pacing),
                ))
            }
            Endpoint::Stdin => Ok(Self::from_reader_inner(
                io::stdin(),
                "stdin".into(),
                config,
                recorder,
                false,
            )),
        }
    }

    /// Reads any byte stream (a pipe, a socket, an in-memory buffer) as a raw wire stream
    /// until its end; commands cannot be sent.
    pub fn from_reader<R: Read + Send + 'static>(
        reader: R,
        name: &str,
        config: LinkConfig,
    ) -> io::Result<Link> {
        let recorder = match &config.record_to {
            Some(p) => Some(Recorder::create(p)?),
            None => None,
        };
        Ok(Self::from_reader_inner(
            reader,
            name.into(),
            config,
            recorder,
            true,
        ))
    }

    fn from_reader_inner<R: Read + Send + 'static>(
        reader: R,
        name: String,
        config: LinkConfig,
        recorder: Option<Recorder>,
        join_on_drop: bool,
    ) -> Link {
        let mut link = Self::spawn(config, false, false, name, recorder, move |sink| {
            run_reader(sink, reader)
        });
        link.join_on_drop = join_on_drop;
        link
    }

    /// A live link: the reader thread opens the byte stream with `opener` and reopens it
    /// whenever it is lost (serial and TCP alike).
    fn live(
        config: LinkConfig,
        name: String,
        recorder: Option<Recorder>,
        mut opener: Box<dyn Opener + Send>,
    ) -> Link {
        Self::spawn(config, true, true, name, recorder, move |sink| {
            run_reconnecting(sink, opener.as_mut())
        })
    }

    fn spawn(
        config: LinkConfig,
        writable: bool,
        live: bool,
        name: String,
        recorder: Option<Recorder>,
        body: impl FnOnce(&mut Sink) + Send + 'static,
    ) -> Link {
        let (tx, rx) = mpsc::sync_channel(config.queue.max(1));
        let log = config.log_rejections;
        let shared = Arc::new(Shared {
            stop: AtomicBool::new(false),
            inner: Mutex::new(Inner {
                state: if writable {
                    LinkState::Reconnecting
                } else {
                    LinkState::Connected
                },
                since: Instant::now(),
                counters: LinkCounters::default(),
            }),
            writer: Mutex::new(None),
            config,
            writable,
        });
        let mut sink = Sink {
            shared: shared.clone(),
            pipeline: Pipeline::new(name, log),
            tx,
            // Live sources must keep reading whatever the game does; files can wait.
            blocking: !live || !writable,
            recorder,
            frame_clock: None,
            pace_frames: false,
        };
        let thread = thread::Builder::new()
            .name("trax-link".into())
            .spawn(move || {
                body(&mut sink);
                sink.pipeline.finish();
                sink.publish();
                sink.shared.set_writer(None);
                sink.shared.lock().state = LinkState::Ended;
            });
        let thread = match thread {
            Ok(t) => Some(t),
            Err(e) => {
                // No thread, no data: say so through the state instead of panicking.
                eprintln!("trax link: cannot start the reader thread: {e}");
                shared.lock().state = LinkState::Ended;
                None
            }
        };
        Link {
            shared,
            rx: Some(rx),
            thread,
            join_on_drop: true,
        }
    }

    /// The next message, if one is waiting (never blocks).
    pub fn poll(&self) -> Option<Msg> {
        self.rx.as_ref()?.try_recv().ok()
    }

    /// The next message, waiting at most `timeout`.
    pub fn recv_timeout(&self, timeout: Duration) -> Option<Msg> {
        self.rx.as_ref()?.recv_timeout(timeout).ok()
    }

    /// The link's state now; [`LinkState::Stale`] is decided here from the last Frame's age.
    pub fn state(&self) -> LinkState {
        let inner = self.shared.lock();
        match inner.state {
            LinkState::Connected if inner.since.elapsed() > self.shared.config.stale_after => {
                LinkState::Stale
            }
            s => s,
        }
    }

    /// The counters so far (updated after every read).
    pub fn counters(&self) -> LinkCounters {
        self.shared.lock().counters
    }

    /// Sends one message (normally a command: Ping, GetConfig, SetConfig, Start, Stop) to
    /// the board over the same port; the answer arrives through [`Link::poll`].
    pub fn send(&self, msg: &Msg) -> Result<(), SendError> {
        self.shared.send(msg)
    }

    /// Asks the board for camera previews (replacing the last request); they arrive as
    /// PreviewChunk messages through [`Link::poll`].
    pub fn request_preview(&self, req: PreviewRequest) -> Result<(), SendError> {
        self.send(&Msg::PreviewRequest(req))
    }

    /// Sends `Ping(n)`; the board answers `Pong(n)`.
    pub fn ping(&self, n: u32) -> Result<(), SendError> {
        self.send(&Msg::Ping(n))
    }

    /// Asks for the board's tracker parameters; the answer is a `Config` message.
    pub fn get_config(&self) -> Result<(), SendError> {
        self.send(&Msg::GetConfig)
    }

    /// Sets the board's tracker parameters (checked here first); the board answers `Config`.
    pub fn set_config(&self, config: Config) -> Result<(), SendError> {
        self.send(&Msg::SetConfig(config))
    }

    /// Asks the board to start streaming frames.
    pub fn start(&self) -> Result<(), SendError> {
        self.send(&Msg::Start)
    }

    /// Asks the board to stop streaming frames.
    pub fn stop(&self) -> Result<(), SendError> {
        self.send(&Msg::Stop)
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        // Dropping the receiver first frees a replay thread blocked on a full queue.
        self.rx = None;
        if self.join_on_drop {
            if let Some(t) = self.thread.take() {
                let _ = t.join();
            }
        }
    }
}

fn run_reader<R: Read>(sink: &mut Sink, mut reader: R) {
    let mut buf = vec![0u8; 4096];
    while !sink.shared.stopped() {
        match reader.read(&mut buf) {
            Ok(0) => return,
            Ok(n) => {
                if !sink.bytes(&buf[..n]) {
                    return;
                }
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => {
                eprintln!("trax link: read failed: {e}");
                return;
            }
        }
    }
}

fn run_replay(sink: &mut Sink, file: File, pacing: Pacing) {
    let mut reader = match ReplayReader::new(io::BufReader::new(file)) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("trax link: cannot read replay file: {e}");
            return;
        }
    };
    let start = Instant::now();
    // Recording time that maps to `start`, moved forward when a gap is shortened.
    let mut offset_us: Option<u64> = None;
    sink.pace_frames = pacing == Pacing::Recorded && reader.kind() == StreamKind::Raw;
    loop {
        let piece = match reader.next_piece() {
            Ok(Some(p)) => p,
            Ok(None) => return,
            Err(e) => {
                eprintln!("trax link: replay read failed: {e}");
                return;
            }
        };
        match piece {
            Piece::Damaged => {
                eprintln!("trax link: recording damaged; reading the rest as a raw stream");
                sink.pace_frames = pacing == Pacing::Recorded;
            }
            Piece::Bytes { t_us, data } => {
                if let (Pacing::Recorded, Some(t)) = (pacing, t_us) {
                    let base = *offset_us.get_or_insert(t);
                    let due = start + Duration::from_micros(t.saturating_sub(base));
                    let wait = due.saturating_duration_since(Instant::now());
                    if wait > MAX_REPLAY_GAP {
                        let skip = wait - MAX_REPLAY_GAP;
                        offset_us = Some(base.saturating_add(skip.as_micros() as u64));
                    }
                    if !sink.shared.sleep(wait.min(MAX_REPLAY_GAP)) {
                        return;
                    }
                }
                if !sink.bytes(&data) {
                    return;
                }
            }
        }
    }
}

/// One byte stream to the box, as opened by an [`Opener`].
struct Opened {
    /// The stream's read half; reads time out after [`LinkConfig::read_timeout`].
    reader: Box<dyn Read + Send>,
    /// The write half for commands, if the stream can be shared.
    writer: Option<Writer>,
    /// Silence after which the stream counts as lost (TCP), `None` to wait for ever.
    silence_limit: Option<Duration>,
    /// A line for stderr when it opens, if the kind of stream has one to say.
    note: Option<String>,
}

/// How one kind of live endpoint opens its byte stream; everything above it (reconnecting,
/// staleness, commands, recording) is [`run_reconnecting`]'s and the same for every kind.
trait Opener {
    /// Opens the stream, or says why it cannot be opened now (and what to check).
    fn open(&mut self, config: &LinkConfig) -> Result<Opened, String>;
}

/// A serial port or pty by path.
struct SerialOpener {
    path: PathBuf,
    baud: u32,
}

impl Opener for SerialOpener {
    fn open(&mut self, config: &LinkConfig) -> Result<Opened, String> {
        // A Windows port (COM3) is no file: only a Unix device path can be looked for.
        if cfg!(unix) && !self.path.exists() {
            return Err(format!(
                "{} is not there (is the box plugged in?)",
                self.path.display()
            ));
        }
        let port = serialport::new(self.path.to_string_lossy(), self.baud)
            .timeout(config.read_timeout)
            .open()
            .map_err(|e| format!("cannot open {}: {e}", self.path.display()))?;
        let writer: Option<Writer> = match port.try_clone() {
            Ok(w) => Some(Box::new(w)),
            Err(e) => {
                eprintln!(
                    "trax link {}: commands unavailable: {e}",
                    self.path.display()
                );
                None
            }
        };
        Ok(Opened {
            reader: Box::new(port),
            writer,
            silence_limit: None,
            note: None,
        })
    }
}

/// A box listening on TCP.
struct TcpOpener {
    host: String,
    port: u16,
}

impl TcpOpener {
    fn name(&self) -> String {
        Endpoint::Tcp {
            host: self.host.clone(),
            port: self.port,
        }
        .name()
    }

    /// Why a connection attempt to `addr` failed, and what to check.
    fn connect_error(&self, addr: SocketAddr, e: &io::Error, timeout: Duration) -> String {
        let port = self.port;
        match e.kind() {
            io::ErrorKind::ConnectionRefused => format!(
                "{addr} refused the connection: nothing listens on port {port} there; start the box with `traxbox run --sink tcp:0.0.0.0:{port}` (or `sink = \"tcp:0.0.0.0:{port}\"` in its profile) and check that both ends name the same port"
            ),
            io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock => format!(
                "{addr} did not answer within {:.0} s: check that the box is on and on the same network as this PC, and that no firewall blocks TCP port {port}",
                timeout.as_secs_f64()
            ),
            io::ErrorKind::HostUnreachable | io::ErrorKind::NetworkUnreachable => format!(
                "{addr} is unreachable ({e}): check this PC's network connection (Wi-Fi) and the box's address"
            ),
            io::ErrorKind::AddrNotAvailable => format!(
                "cannot connect to {addr} ({e}): use the box's own name or address, not 0.0.0.0"
            ),
            _ => format!("cannot connect to {addr}: {e}"),
        }
    }
}

impl Opener for TcpOpener {
    fn open(&mut self, config: &LinkConfig) -> Result<Opened, String> {
        let addrs: Vec<SocketAddr> = (self.host.as_str(), self.port)
            .to_socket_addrs()
            .map_err(|e| {
                format!(
                    "cannot find the box's address {}: {e}; check the name (a .local name needs mDNS: avahi on Linux, Bonjour on Windows) or give its IP address (`hostname -I` on the box)",
                    self.host
                )
            })?
            .collect();
        let mut why = format!("{} resolves to no address", self.host);
        for addr in addrs {
            match TcpStream::connect_timeout(&addr, config.connect_timeout) {
                Ok(stream) => {
                    let setup = || -> io::Result<TcpStream> {
                        stream.set_nodelay(true)?;
                        stream.set_read_timeout(Some(config.read_timeout))?;
                        // A command must not hang the game on a stalled network.
                        stream.set_write_timeout(Some(Duration::from_secs(1)))?;
                        stream.try_clone()
                    };
                    let writer = setup().map_err(|e| format!("cannot set up {addr}: {e}"))?;
                    return Ok(Opened {
                        reader: Box::new(stream),
                        writer: Some(Box::new(writer)),
                        silence_limit: Some(config.silence_limit),
                        note: Some(format!("connected to {addr}")),
                    });
                }
                Err(e) => why = self.connect_error(addr, &e, config.connect_timeout),
            }
        }
        Err(why)
    }
}

/// A live box: opens the stream, reads it until it is lost, and opens it again with
/// back-off, for as long as the link runs. Each new cause of failure is said once.
fn run_reconnecting(sink: &mut Sink, opener: &mut dyn Opener) {
    let config = sink.shared.config.clone();
    let name = sink.pipeline.source().to_string();
    let mut backoff = config.reconnect_min;
    let mut ever_open = false;
    let mut last_failure: Option<String> = None;
    let mut buf = vec![0u8; 4096];
    while !sink.shared.stopped() {
        let opened = match opener.open(&config) {
            Ok(o) => o,
            Err(why) => {
                if last_failure.as_deref() != Some(why.as_str()) {
                    eprintln!("trax link {name}: {why}; trying again");
                    last_failure = Some(why);
                }
                if !sink.shared.sleep(backoff) {
                    return;
                }
                backoff = (backoff * 2).min(config.reconnect_max);
                continue;
            }
        };
        last_failure = None;
        let opened_at = Instant::now();
        let Opened {
            mut reader,
            writer,
            silence_limit,
            note,
        } = opened;
        sink.shared.set_writer(writer);
        if let Some(note) = note {
            eprintln!("trax link {name}: {note}");
        }
        if ever_open {
            sink.shared.lock().counters.reconnects += 1;
            eprintln!("trax link {name}: reopened");
        }
        ever_open = true;
        sink.pipeline.reset();
        sink.shared.set_state(LinkState::Connected);
        if let Some(req) = config.preview {
            if let Err(e) = sink.shared.send(&Msg::PreviewRequest(req)) {
                eprintln!("trax link {name}: preview request not sent: {e}");
            }
        }
        let mut last_byte = Instant::now();
        let lost = loop {
            if sink.shared.stopped() {
                return;
            }
            match reader.read(&mut buf) {
                Ok(0) => break "end of file".to_string(),
                Ok(n) => {
                    last_byte = Instant::now();
                    if !sink.bytes(&buf[..n]) {
                        return;
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut
                            | io::ErrorKind::Interrupted
                            | io::ErrorKind::WouldBlock
                    ) => {}
                Err(e) => break e.to_string(),
            }
            if let Some(limit) = silence_limit {
                if last_byte.elapsed() > limit {
                    break format!(
                        "no byte for {:.0} s: the network may be down",
                        limit.as_secs_f64()
                    );
                }
            }
        };
        sink.shared.set_writer(None);
        sink.shared.set_state(LinkState::Reconnecting);
        eprintln!("trax link {name}: lost ({lost}); waiting for it to come back");
        // A link that held is tried again at once; one that dropped as soon as it opened (a
        // box that closes every connection, or another host taking it over each time) backs
        // off as a failed open does, so that the two ends never spin.
        if opened_at.elapsed() >= config.reconnect_max {
            backoff = config.reconnect_min;
        } else {
            if !sink.shared.sleep(backoff) {
                return;
            }
            backoff = (backoff * 2).min(config.reconnect_max);
        }
    }
}

/// What [`link_stats`] found in a file; serialises to one JSON object whose first keys are
/// `frames_ok` and `rejected`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct LinkStats {
    /// Frame messages accepted.
    pub frames_ok: u64,
    /// Packets rejected (CRC + framing + version + malformed).
    pub rejected: u64,
    /// Rejected for a bad CRC.
    pub rejected_crc: u64,
    /// Rejected for framing (bad COBS, too long, cut short, including a cut last packet).
    pub rejected_framing: u64,
    /// Rejected for an unknown protocol version.
    pub rejected_version: u64,
    /// Good CRC but the payload does not parse or is out of range.
    pub rejected_malformed: u64,
    /// Messages of every kind accepted.
    pub messages: u64,
    /// Wire bytes read (chunk payloads for a recording; the whole file for a raw stream).
    pub bytes: u64,
    /// Raw wire stream or recording.
    pub format: StreamKind,
    /// Whether the recording's chunk structure was broken (the rest was read raw).
    pub recording_damaged: bool,
}

/// Reads a raw wire stream or a recording to its end and counts what is in it. Damage is
/// counted, never an error; only a file that cannot be opened or read is.
pub fn link_stats(path: &Path) -> io::Result<LinkStats> {
    let file = File::open(path)
        .map_err(|e| io::Error::new(e.kind(), format!("cannot open {}: {e}", path.display())))?;
    let mut reader = ReplayReader::new(io::BufReader::new(file))?;
    let mut pipeline = Pipeline::new(path.display().to_string(), false);
    let mut damaged = false;
    while let Some(piece) = reader.next_piece()? {
        match piece {
            Piece::Damaged => damaged = true,
            Piece::Bytes { data, .. } => pipeline.feed(&data, |_| {}),
        }
    }
    pipeline.finish();
    let c = pipeline.counters;
    Ok(LinkStats {
        frames_ok: c.frames_ok,
        rejected: c.rejected(),
        rejected_crc: c.rejected_crc,
        rejected_framing: c.rejected_framing,
        rejected_version: c.rejected_version,
        rejected_malformed: c.rejected_malformed,
        messages: c.messages,
        bytes: c.bytes,
        format: reader.kind(),
        recording_damaged: damaged,
    })
}
