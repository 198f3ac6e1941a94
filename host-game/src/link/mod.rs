//! The serial link: bytes from a serial port, pty, file or stdin -> checked wire messages.
//!
//! A [`Link`] runs one reader thread per source and hands messages to the game through
//! [`Link::poll`]. The thread resynchronises at the next 0x00 after damage (the wire
//! decoder does that), counts and logs every rejected packet, and for a serial port survives
//! the device going away: it waits for the path to come back and reopens it with back-off,
//! so the game never restarts. Staleness (no Frame for [`LinkConfig::stale_after`]) is worked
//! out when asked, so it shows even while the thread is blocked in a read.
//!
//! Replay files are either raw wire streams or the link's own recordings ([`recording`]);
//! [`link_stats`] reads either to the end and counts what it finds.

mod pipeline;
pub mod recording;

use std::fs::File;
use std::io::{self, Read, Write};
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
    /// The port is gone (or not there yet); waiting for it to come back.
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
    /// Starts reading `endpoint`. A serial port that is not there yet is not an error (the
    /// link waits in [`LinkState::Reconnecting`]); a replay file that cannot be opened, or a
    /// recording that cannot be created, is.
    pub fn open(endpoint: Endpoint, config: LinkConfig) -> io::Result<Link> {
        let recorder = match &config.record_to {
            Some(p) => Some(Recorder::create(p)?),
            None => None,
        };
        match endpoint {
            Endpoint::Serial { path, baud } => {
                let name = path.display().to_string();
                Ok(Self::spawn(
                    config,
                    true,
                    true,
                    name,
                    recorder,
                    move |sink| run_serial(sink, &path, baud),
                ))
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

fn run_serial(sink: &mut Sink, path: &Path, baud: u32) {
    let config = sink.shared.config.clone();
    let mut backoff = config.reconnect_min;
    let mut ever_open = false;
    let mut buf = vec![0u8; 4096];
    while !sink.shared.stopped() {
        let port = if path.exists() {
            serialport::new(path.to_string_lossy(), baud)
                .timeout(config.read_timeout)
                .open()
        } else {
            Err(serialport::Error::new(
                serialport::ErrorKind::NoDevice,
                "no such device",
            ))
        };
        let mut port = match port {
            Ok(p) => p,
            Err(_) => {
                if !sink.shared.sleep(backoff) {
                    return;
                }
                backoff = (backoff * 2).min(config.reconnect_max);
                continue;
            }
        };
        backoff = config.reconnect_min;
        match port.try_clone() {
            Ok(w) => sink.shared.set_writer(Some(Box::new(w))),
            Err(e) => eprintln!("trax link {}: commands unavailable: {e}", path.display()),
        }
        if ever_open {
            sink.shared.lock().counters.reconnects += 1;
            eprintln!("trax link {}: reopened", path.display());
        }
        ever_open = true;
        sink.pipeline.reset();
        sink.shared.set_state(LinkState::Connected);
        if let Some(req) = config.preview {
            if let Err(e) = sink.shared.send(&Msg::PreviewRequest(req)) {
                eprintln!(
                    "trax link {}: preview request not sent: {e}",
                    path.display()
                );
            }
        }
        let lost = loop {
            if sink.shared.stopped() {
                return;
            }
            match port.read(&mut buf) {
                Ok(0) => break "end of file".to_string(),
                Ok(n) => {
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
        };
        sink.shared.set_writer(None);
        sink.shared.set_state(LinkState::Reconnecting);
        eprintln!(
            "trax link {}: lost ({lost}); waiting for it to come back",
            path.display()
        );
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
