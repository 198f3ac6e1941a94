//! The per-frame loop: frame in, tracker, wire packets out to the writer; host commands in.
//!
//! Everything the loop touches per frame (the detector's buffers, the message, the packet
//! buffer, the writer's slots) is allocated in [`Daemon::new`]; [`Daemon::step`] allocates
//! nothing, which `tests/alloc.rs` checks with a counting allocator. Hello goes out first,
//! Stats once per period, Log for warnings; host commands (Ping, GetConfig, SetConfig,
//! Start, Stop, PreviewRequest) are answered between frames when the sink is bidirectional.
//! On a TCP sink each new host gets the Hello first (the sink sends it on connect), and what
//! the host before it asked for ends with it: frames stream again, previews are off until
//! asked for, and the Board goes out with the next frame.
//!
//! Previews (docs/wire.md section 11): when one is due, the step downscales the camera frame
//! into a pixel buffer allocated at start-up (large enough for a full-size preview), judges
//! the full frame with [`crate::setup::check`], and after each Frame sends as many chunks as
//! fit the link budget of the frame period (11.5: the bytes a frame period carries at the
//! link's baud, less everything already sent in the period); after the last chunk the Setup.
//! Frames always go first: a chunk that does not fit waits for the next frame. When the
//! writer drops a packet of a preview (its queue was full), that preview is abandoned: no more
//! of its chunks and no Setup go out, it is counted (`previews_abandoned` in Stats) and the
//! next preview starts with the next frame, whatever the request's period.

use crate::profile;
use crate::sink::Link;
use crate::source::{SourceError, SourceErrorKind};
use crate::stats::{LimitCounts, Summary, Timing};
use crate::writer::{Priority, Pushed, Writer};
use board_config::Profile;
use std::io::Read;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, TryRecvError};
use std::sync::Arc;
use std::time::{Duration, Instant};
use trax_model::rotation::rotvec_from_matrix;
use trax_tracker::camera::CameraModel;
use trax_tracker::detector::DetectError;
use trax_tracker::pipeline::Pipeline;
use trax_tracker::source::FrameSource;
use trax_tracker::table::{Roles, TableFrame};
use trax_tracker::track::{TrackParams, TrackState};
use trax_wire::{
    CameraPose, Cover, LogLevel, Msg, PlanarPose, PreviewEncoder, PreviewRate, PreviewRequest,
    PreviewSize, TagEntry, TagState, MAX_PACKET,
};

/// The Board message for a table frame (`None` when a value is out of the wire's range).
fn board_msg(t: &TableFrame) -> Option<trax_wire::Board> {
    let camera_from_board = CameraPose::from_rotvec_mm(rotvec_from_matrix(&t.r), t.t)?;
    Some(trax_wire::Board {
        camera_from_board,
        corners: t.corners_mm.map(trax_model::board::to_tenth_mm),
    })
}

/// Why the daemon cannot start or cannot go on; each message names the fix.
#[derive(Debug, thiserror::Error)]
pub enum DaemonError {
    /// The thread that writes packets to the sink could not be started.
    #[error("cannot start the writer thread: {0}: the system is out of threads or memory; stop other programs or raise the limit (`ulimit -u`)")]
    WriterThread(std::io::Error),
    /// The thread that reads host commands could not be started.
    #[error("cannot start the reader thread: {0}: the system is out of threads or memory; stop other programs or raise the limit (`ulimit -u`)")]
    ReaderThread(std::io::Error),
    /// The frame source stopped (a fatal [`SourceError`]; skips and losses are logged).
    #[error(transparent)]
    Source(#[from] SourceError),
    /// The tracker refused a frame (a source whose frame size changed).
    #[error(transparent)]
    Tracker(#[from] DetectError),
    /// The tracker's buffers could not be set up for this resolution and these limits.
    #[error("cannot build the tracker: {0}: lower `[tracker]` limits in the profile or the camera resolution")]
    Storage(trax_tracker::storage::StorageError),
}

/// The tracker the daemon runs for `size` frames under `profile` (lens, tag size, board
/// roles, detector parameters and limits), with its buffers allocated here.
pub fn pipeline(profile: &Profile, size: (usize, usize)) -> Result<Pipeline<'static>, DaemonError> {
    let (w, h) = size;
    let k = profile.camera.effective_intrinsics();
    let d = profile.camera.distortion;
    let camera = CameraModel {
        fx: k.fx as f32,
        fy: k.fy as f32,
        cx: k.cx as f32,
        cy: k.cy as f32,
        dist: [
            d[0] as f32,
            d[1] as f32,
            d[2] as f32,
            d[3] as f32,
            d[4] as f32,
        ],
    };
    let roles = profile.tags.board_ids();
    Pipeline::boxed(&trax_tracker::PipelineConfig {
        width: w,
        height: h,
        params: profile::params(&profile.tracker),
        limits: profile::limits(&profile.tracker),
        camera,
        tag_mm: profile.tags.tag_mm as f32,
        roles,
        track: TrackParams::default(),
    })
    .map_err(DaemonError::Storage)
}

/// How often Hello is repeated.
const HELLO_PERIOD: Duration = Duration::from_secs(2);
/// The board goes out again after this much camera time even when it has not moved.
const BOARD_PERIOD: Duration = Duration::from_secs(2);

/// Packets the writer may hold: a third of a second of frames at 30 fps plus the odd Stats.
pub const QUEUE_SLOTS: usize = 12;

/// How the loop reports.
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// Period of Stats packets (and `--stats` lines).
    pub stats_period: Duration,
    /// Print a statistics line to stderr each period.
    pub print_stats: bool,
    /// Baud rate of the link for the preview budget (docs/wire.md 11.5); `None` takes
    /// [`PTY_BUDGET_BAUD`] for a pty and the profile's `link.baud` for any other sink.
    pub link_baud: Option<u32>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            stats_period: Duration::from_secs(1),
            print_stats: false,
            link_baud: None,
        }
    }
}

/// The baud rate a pty's preview budget is worked out at (not a rate anything is set to): a
/// pty has none, and the host behind it may be a UART bridge, so previews are paced as on
/// the slowest supported link (115200 baud), not at the default rate
/// ([`board_config::DEFAULT_BAUD`]).
pub const PTY_BUDGET_BAUD: u32 = 115_200;

/// Bytes a link of `baud` (8N1: 10 bits a byte) carries in one frame period at `fps`
/// (384 at 115200 baud and 30 fps); at least one largest preview packet, so a preview always
/// gets through.
pub fn link_bytes_per_frame(baud: u32, fps: u32) -> usize {
    let bytes = u64::from(baud) / 10 / u64::from(fps.max(1));
    (bytes as usize).max(trax_wire::PREVIEW_PACKET_MAX)
}

/// What the preview sender has done since start (see [`Daemon::preview_counters`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PreviewCounters {
    /// Previews started (a frame downscaled and judged).
    pub started: u64,
    /// Previews whose every chunk and Setup were handed to the writer.
    pub completed: u64,
    /// Previews abandoned by a PreviewRequest with rate Off.
    pub abandoned: u64,
    /// Previews abandoned because the writer dropped one of their packets (its queue was
    /// full): no further chunk and no Setup of them was sent (Stats `previews_abandoned`).
    pub abandoned_dropped: u64,
    /// Preview packets the writer dropped or refused (Stats `previews_dropped`).
    pub packets_dropped: u64,
    /// Chunk packets handed to the writer.
    pub chunks: u64,
    /// Setup packets handed to the writer.
    pub setups: u64,
    /// The most bytes handed to the writer in one frame period (every packet, Frames too).
    pub max_period_bytes: usize,
    /// The link budget of a frame period in bytes.
    pub budget: usize,
}

/// A preview's pixels: a buffer for the largest preview, of which the first `len` bytes are
/// the preview being sent, so one allocation serves every size.
#[derive(Debug)]
struct Pixels {
    buf: Box<[u8]>,
    len: usize,
}

impl AsRef<[u8]> for Pixels {
    fn as_ref(&self) -> &[u8] {
        &self.buf[..self.len.min(self.buf.len())]
    }
}

/// The packet waiting for room in the link budget.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pending {
    /// Nothing is waiting.
    None,
    /// A chunk of `usize` bytes is in the preview packet buffer.
    Chunk(usize),
    /// The preview's Setup, `usize` bytes, is in the preview packet buffer.
    Setup(usize),
}

/// The preview sender's state: the request, the preview being sent and the link budget.
struct PreviewState {
    request: PreviewRequest,
    /// The preview being sent; `None` when idle (the pixels are then in `idle`).
    encoder: Option<PreviewEncoder<Pixels>>,
    /// The pixel buffer while no preview is being sent.
    idle: Option<Pixels>,
    /// The Setup to send after the last chunk.
    setup: Option<trax_wire::Setup>,
    /// Encoded next packet, waiting for room.
    pending: Pending,
    packet: Box<[u8; MAX_PACKET]>,
    next_id: u8,
    /// The id of the preview being sent, from its start until its Setup is handed over.
    sending: Option<u8>,
    /// The id of a preview started by rate Once: if the writer drops it, Once applies again.
    retry_once: Option<u8>,
    /// Capture time of the frame whose preview was finished last, for `EveryMs`.
    last_done_us: Option<u64>,
    /// Board tag roles for the set-up check.
    roles: Roles,
    /// The tags found in the frame being judged (capacity from the tracker's limits).
    seen: Vec<crate::setup::SeenTag>,
    /// Bytes a frame period carries.
    budget: usize,
    /// Bytes handed to the writer in this frame period.
    period_bytes: usize,
    /// Bytes of earlier periods beyond their budget (kept packets may overrun it), still on
    /// the line when this period starts.
    debt: usize,
    counters: PreviewCounters,
}

impl PreviewState {
    fn new(budget: usize, width: usize, height: usize, roles: Roles, max_tags: usize) -> Self {
        let (w, h) = PreviewSize::Full.dims(width, height);
        PreviewState {
            request: PreviewRequest {
                rate: PreviewRate::Off,
                size: PreviewSize::Quarter,
            },
            encoder: None,
            idle: Some(Pixels {
                buf: vec![0u8; w * h].into_boxed_slice(),
                len: 0,
            }),
            setup: None,
            pending: Pending::None,
            packet: Box::new([0u8; MAX_PACKET]),
            next_id: 0,
            sending: None,
            retry_once: None,
            last_done_us: None,
            roles,
            seen: Vec::with_capacity(max_tags),
            budget,
            period_bytes: 0,
            debt: 0,
            counters: PreviewCounters {
                budget,
                ..PreviewCounters::default()
            },
        }
    }

    /// Whether a preview is being sent (chunks or its Setup still to go).
    fn busy(&self) -> bool {
        self.encoder.is_some() || self.setup.is_some() || self.pending != Pending::None
    }

    /// Takes a new request; rate Off abandons the preview being sent.
    fn request(&mut self, r: PreviewRequest) {
        if r.rate == PreviewRate::Off && self.busy() {
            self.abandon();
            self.counters.abandoned += 1;
        }
        self.request = r;
        self.retry_once = None;
    }

    /// Drops the preview being sent and takes its pixel buffer back.
    fn abandon(&mut self) {
        if let Some(e) = self.encoder.take() {
            self.idle = Some(e.into_pixels());
        }
        self.setup = None;
        self.pending = Pending::None;
        self.sending = None;
    }

    /// The writer dropped a packet of preview `id` (and every other one of it still queued):
    /// that preview is abandoned if it is still being sent, counted, and the next one is due
    /// at once (a Once request that it answered applies again).
    fn dropped(&mut self, id: u8) {
        self.counters.abandoned_dropped += 1;
        if self.sending == Some(id) {
            self.abandon();
        }
        if self.retry_once == Some(id) {
            self.retry_once = None;
            if self.request.rate == PreviewRate::Off {
                self.request.rate = PreviewRate::Once;
            }
        }
        self.last_done_us = None;
    }

    /// What the writer did with a pushed packet of `priority`, for the preview it cost.
    fn pushed(&mut self, outcome: Pushed, priority: Priority) {
        match (outcome, priority) {
            (Pushed::DroppedPreview(id), _) | (Pushed::Rejected, Priority::Preview(id)) => {
                self.dropped(id)
            }
            _ => {}
        }
    }

    /// Whether a preview of the frame captured at `now_us` is due.
    fn due(&self, now_us: u64) -> bool {
        if self.busy() || self.idle.is_none() {
            return false;
        }
        match self.request.rate {
            PreviewRate::Off => false,
            PreviewRate::Once => true,
            PreviewRate::EveryMs(ms) => self
                .last_done_us
                .is_none_or(|t| now_us.saturating_sub(t) >= u64::from(ms) * 1000),
        }
    }

    /// Starts a preview of `view` (Frame `seq`): downscales it, judges the full frame with
    /// the tags of `report`. Allocates nothing but what the set-up check needs.
    fn start(
        &mut self,
        view: &trax_tracker::GrayView,
        report: &trax_tracker::pipeline::FrameReport,
        seq: u32,
    ) -> Result<(), String> {
        let Some(mut pixels) = self.idle.take() else {
            return Ok(());
        };
        let (data, stride, step) = view.raw();
        let size = self.request.size;
        let dims = trax_wire::downscale(
            data,
            view.width(),
            view.height(),
            stride,
            step,
            size,
            &mut pixels.buf,
        );
        let (w, h) = match dims {
            Ok(d) => d,
            Err(e) => {
                self.idle = Some(pixels);
                self.request.rate = PreviewRate::Off;
                return Err(format!(
                    "cannot make a {size:?} preview of a {}x{} frame: {e:?}; previews are off until the host asks again with another size",
                    view.width(),
                    view.height()
                ));
            }
        };
        pixels.len = usize::from(w) * usize::from(h);
        let id = self.next_id;
        match PreviewEncoder::new(pixels, w, h, id, seq) {
            Ok(e) => self.encoder = Some(e),
            Err(e) => {
                // Cannot happen for a frame the tracker takes (under 65535 chunks); the
                // pixels went with the encoder, so the buffer is made again (rare path).
                let (fw, fh) = PreviewSize::Full.dims(view.width(), view.height());
                self.idle = Some(Pixels {
                    buf: vec![0u8; fw * fh].into_boxed_slice(),
                    len: 0,
                });
                self.request.rate = PreviewRate::Off;
                return Err(format!(
                    "cannot code a {w}x{h} preview: {e:?}; previews are off until the host asks again"
                ));
            }
        }
        self.next_id = self.next_id.wrapping_add(1);
        self.sending = Some(id);
        self.retry_once = None;
        if self.request.rate == PreviewRate::Once {
            self.request.rate = PreviewRate::Off;
            self.retry_once = Some(id);
        }
        self.seen.clear();
        for d in report.detections() {
            if self.seen.len() == self.seen.capacity() {
                break;
            }
            self.seen.push(crate::setup::SeenTag {
                id: d.detection.id,
                corners: d.detection.corners,
            });
        }
        let judged = crate::setup::check(view, &self.seen, self.roles);
        self.setup = Some(judged.to_wire(seq));
        self.counters.started += 1;
        Ok(())
    }

    /// Encodes the next packet of the preview being sent into `packet`, if none is waiting;
    /// finishes the preview when its Setup has gone. `now_us` is the frame's capture time.
    fn fill(&mut self, now_us: u64) {
        if self.pending != Pending::None {
            return;
        }
        if let Some(enc) = self.encoder.as_mut() {
            if !enc.is_done() {
                match enc.next_packet(&mut self.packet[..]) {
                    Ok(Some(p)) => {
                        self.pending = Pending::Chunk(p.len());
                        return;
                    }
                    Ok(None) => {}
                    Err(e) => {
                        crate::warn!("cannot encode a preview chunk: {e:?}; preview abandoned");
                        self.abandon();
                        return;
                    }
                }
            }
        }
        if let Some(e) = self.encoder.take() {
            self.idle = Some(e.into_pixels());
        }
        if let Some(setup) = self.setup.take() {
            match trax_wire::encode(&Msg::Setup(setup), &mut self.packet[..]) {
                Ok(p) => self.pending = Pending::Setup(p.len()),
                Err(e) => {
                    crate::warn!("cannot encode a Setup packet: {e:?}");
                    self.sending = None;
                }
            }
            self.last_done_us = Some(now_us);
        }
    }
}

/// What one [`Daemon::step`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// A frame was processed (and sent unless the host said Stop).
    Frame,
    /// The source skipped a frame or lost its device for a moment; the loop carries on.
    Skipped,
    /// A finite source has no more frames.
    End,
}

/// The running box: tracker, packet buffers, writer and command channel.
pub struct Daemon {
    pipeline: Pipeline<'static>,
    /// Capture time (us) of the frame whose board went out last: the resend period counts
    /// camera time, so a replayed or stepped source sends the same packets at any speed.
    board_sent_us: Option<u64>,
    board_corners: Option<[[f32; 2]; 4]>,
    hello: Msg,
    hello_sent: Instant,
    frames_with_table: u64,
    writer: Writer,
    commands: Option<Receiver<Incoming>>,
    reader_stop: Arc<AtomicBool>,
    link_errors: Arc<std::sync::atomic::AtomicU64>,
    msg: Msg,
    buf: Box<[u8; MAX_PACKET]>,
    streaming: bool,
    opts: Options,
    started: Instant,
    window_start: Instant,
    window: Timing,
    total: Timing,
    skipped: u64,
    last_seq: Option<u64>,
    latency_sum_us: u64,
    latency_n: u64,
    latency_max_us: u64,
    seq: u32,
    limits: LimitCounts,
    preview: PreviewState,
}

impl Daemon {
    /// Builds the tracker for `size` frames and starts the writer on `link`; sends Hello.
    pub fn new(
        profile: &Profile,
        size: (usize, usize),
        link: Link,
        opts: Options,
    ) -> Result<Daemon, DaemonError> {
        let (w, h) = size;
        let pipeline = pipeline(profile, size)?;
        let roles = profile.tags.board_ids();
        let baud = opts.link_baud.unwrap_or(if link.pty_path.is_some() {
            PTY_BUDGET_BAUD
        } else {
            profile.link.baud
        });
        let preview = PreviewState::new(
            link_bytes_per_frame(baud, profile.camera.fps),
            w,
            h,
            roles,
            profile::limits(&profile.tracker).max_tags,
        );
        let hello = Msg::Hello(profile::hello(profile, w, h));
        if let Some(server) = &link.tcp {
            // Every host that connects gets this first, before the writer's next packet.
            let mut buf = [0u8; MAX_PACKET];
            match trax_wire::encode(&hello, &mut buf) {
                Ok(packet) => server.set_greeting(packet),
                Err(e) => crate::warn!("cannot encode the Hello for new hosts: {e:?}"),
            }
        }
        let writer =
            Writer::spawn(link.out, QUEUE_SLOTS, MAX_PACKET).map_err(DaemonError::WriterThread)?;
        let reader_stop = Arc::new(AtomicBool::new(false));
        let link_errors = Arc::new(std::sync::atomic::AtomicU64::new(0));
        let commands = match link.input {
            Some(input) => Some(spawn_reader(
                input,
                Arc::clone(&reader_stop),
                Arc::clone(&link_errors),
            )?),
            None => None,
        };
        let now = Instant::now();
        let mut d = Daemon {
            pipeline,
            board_sent_us: None,
            board_corners: None,
            hello,
            hello_sent: now,
            frames_with_table: 0,
            writer,
            commands,
            reader_stop,
            link_errors,
            msg: Msg::Frame(trax_wire::Frame {
                seq: 0,
                capture_us: 0,
                processing_us: 0,
                tags: heapless::Vec::new(),
            }),
            buf: Box::new([0u8; MAX_PACKET]),
            streaming: true,
            opts,
            started: now,
            window_start: now,
            window: Timing::default(),
            total: Timing::default(),
            skipped: 0,
            last_seq: None,
            latency_sum_us: 0,
            latency_n: 0,
            latency_max_us: 0,
            seq: 0,
            limits: LimitCounts::default(),
            preview,
        };
        let hello = d.hello.clone();
        d.send(&hello, Priority::Keep);
        Ok(d)
    }

    fn send(&mut self, msg: &Msg, priority: Priority) {
        match trax_wire::encode(msg, &mut self.buf[..]) {
            Ok(packet) => {
                self.preview.period_bytes += packet.len();
                let outcome = self.writer.push(packet, priority, Instant::now());
                self.preview.pushed(outcome, priority);
            }
            Err(e) => crate::warn!("cannot encode a packet: {e:?}"),
        }
    }

    /// Sends a Log packet and prints the line locally.
    pub fn log(&mut self, level: LogLevel, text: &str) {
        let l = match level {
            LogLevel::Error => crate::log::Level::Error,
            LogLevel::Warn => crate::log::Level::Warn,
            LogLevel::Info => crate::log::Level::Info,
            LogLevel::Debug => crate::log::Level::Debug,
        };
        crate::log::write(l, format_args!("{text}"));
        self.send(&Msg::Log(trax_wire::Log::new(level, text)), Priority::Keep);
    }

    /// Takes one frame from `src`, tracks it and queues its packet; answers pending host
    /// commands, sends Stats when a period is over, then what fits of a preview. Allocates
    /// nothing, but for the set-up check of a frame whose preview starts.
    ///
    /// Any source whose error converts into a [`SourceError`] will do: the daemon's own
    /// sources, trax-sim's `SimSource` itself (`sim` feature), or another crate's source that uses
    /// [`SourceError::fatal`]. A skipped frame or a lost camera is logged and the loop
    /// carries on; a fatal source error or a frame the tracker refuses ends it.
    pub fn step<S>(&mut self, src: &mut S) -> Result<Step, DaemonError>
    where
        S: FrameSource,
        S::Error: Into<SourceError>,
    {
        // A frame period starts: what the line still carries of earlier periods is debt.
        self.preview.period_bytes = 0;
        self.handle_commands();
        let mut frame_us = None;
        let outcome = match src.next_frame() {
            Ok(None) => Step::End,
            Ok(Some(frame)) => {
                let arrived = Instant::now();
                if let Some(last) = self.last_seq {
                    self.skipped += frame.sequence.saturating_sub(last + 1);
                }
                self.last_seq = Some(frame.sequence);
                let report = self.pipeline.process(&frame.view, frame.timestamp_us)?;
                let processing = arrived.elapsed();
                self.window.add(processing);
                self.total.add(processing);
                // The board goes out when it changes (by more than 1 mm at a corner, as the
                // estimate settles), and every few seconds for late listeners.
                let last = self.board_corners;
                let board = report.table.filter(|t| {
                    let moved = last.is_none_or(|l| {
                        l.iter()
                            .zip(t.corners_mm.iter())
                            .any(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]) > 1.0)
                    });
                    report.table_changed
                        || moved
                        || self.board_sent_us.is_none_or(|t| {
                            frame.timestamp_us < t
                                || frame.timestamp_us - t >= BOARD_PERIOD.as_micros() as u64
                        })
                });
                let mut unsent = 0;
                if let Msg::Frame(f) = &mut self.msg {
                    f.seq = self.seq;
                    f.capture_us = frame.timestamp_us;
                    f.processing_us = processing.as_micros().min(u32::MAX as u128) as u32;
                    f.tags.clear();
                    for t in report.tags() {
                        let state = match t.state {
                            TrackState::Seen => TagState::Seen,
                            TrackState::Occluded => TagState::Occluded,
                            TrackState::Lifted => TagState::Lifted,
                            TrackState::InHand => TagState::InHand,
                        };
                        let planar = t
                            .planar
                            .and_then(|p| PlanarPose::from_mm_deg(p.x_mm, p.y_mm, p.theta_deg));
                        // The camera pose is implied by Board + planar for a tag on the table;
                        // send it only when it is not (lifted, or no board known).
                        let camera = if planar.is_none() || state == TagState::Lifted {
                            t.pose.and_then(|p| {
                                CameraPose::from_rotvec_mm(rotvec_from_matrix(&p.r), p.t)
                            })
                        } else {
                            None
                        };
                        let entry = TagEntry {
                            id: t.id.min(255) as u8,
                            track: (t.track % 256) as u8,
                            state,
                            planar,
                            camera,
                            quality: (t.quality.clamp(0.0, 1.0) * 255.0) as u8,
                            // None, one byte, for a pose measured in full.
                            cover: Cover::new(t.hidden_corners, t.outline_seen),
                        };
                        if f.tags.push(entry).is_err() {
                            unsent += 1;
                        }
                    }
                }
                self.limits.add(&report.limits, unsent);
                if report.table.is_some() {
                    self.frames_with_table += 1;
                }
                if let Some(table) = board {
                    if let Some(b) = board_msg(&table) {
                        self.send(&Msg::Board(b), Priority::Keep);
                        self.board_sent_us = Some(frame.timestamp_us);
                        self.board_corners = Some(table.corners_mm);
                    }
                }
                let seq = self.seq;
                self.seq = self.seq.wrapping_add(1);
                if self.streaming {
                    if let Ok(packet) = trax_wire::encode(&self.msg, &mut self.buf[..]) {
                        self.preview.period_bytes += packet.len();
                        let outcome = self.writer.push(packet, Priority::Droppable, arrived);
                        self.preview.pushed(outcome, Priority::Droppable);
                    }
                }
                if self.preview.due(frame.timestamp_us) {
                    if let Err(e) = self.preview.start(&frame.view, self.pipeline.report(), seq) {
                        self.log(LogLevel::Warn, &e);
                    }
                }
                frame_us = Some(frame.timestamp_us);
                Step::Frame
            }
            Err(e) => {
                let e: SourceError = e.into();
                let level = match e.kind() {
                    SourceErrorKind::Fatal => return Err(e.into()),
                    SourceErrorKind::Gone => LogLevel::Warn,
                    SourceErrorKind::Skip => LogLevel::Debug,
                };
                self.skipped += 1;
                self.log(level, &e.to_string());
                Step::Skipped
            }
        };
        if self.window_start.elapsed() >= self.opts.stats_period {
            self.report();
        }
        // Hello again now and then: a host that opens the link late still learns the camera.
        if self.hello_sent.elapsed() >= HELLO_PERIOD {
            let hello = self.hello.clone();
            self.send(&hello, Priority::Keep);
            self.hello_sent = Instant::now();
        }
        if let Some(us) = frame_us {
            self.send_preview(us);
        }
        let p = &mut self.preview;
        p.counters.max_period_bytes = p.counters.max_period_bytes.max(p.period_bytes);
        p.debt = (p.debt + p.period_bytes).saturating_sub(p.budget);
        Ok(outcome)
    }

    /// After the frame's packets: the preview's next chunks (and at its end the Setup), as
    /// many as fit in what the period's budget has left. A packet that does not fit waits
    /// for the next frame, so no Frame is ever delayed by a preview.
    fn send_preview(&mut self, frame_us: u64) {
        loop {
            let p = &mut self.preview;
            p.fill(frame_us);
            let (len, setup) = match p.pending {
                Pending::None => return,
                Pending::Chunk(n) => (n, false),
                Pending::Setup(n) => (n, true),
            };
            if p.debt + p.period_bytes + len > p.budget {
                return;
            }
            // A link behind its budget (a slow pty reader) keeps its slots for Frames.
            if self.writer.queued() >= QUEUE_SLOTS / 2 {
                return;
            }
            let Some(id) = p.sending else {
                p.pending = Pending::None;
                return;
            };
            let priority = Priority::Preview(id);
            let outcome = self.writer.push(&p.packet[..len], priority, Instant::now());
            p.pushed(outcome, priority);
            if p.sending != Some(id) {
                // This packet cost its own preview (refused, or an earlier one of it dropped).
                continue;
            }
            p.period_bytes += len;
            p.pending = Pending::None;
            if setup {
                p.counters.setups += 1;
                p.counters.completed += 1;
                p.sending = None;
            } else {
                p.counters.chunks += 1;
            }
        }
    }

    /// What the preview sender has done so far (and the preview packets the writer dropped).
    pub fn preview_counters(&self) -> PreviewCounters {
        PreviewCounters {
            packets_dropped: self
                .writer
                .counters()
                .previews_dropped
                .load(Ordering::Relaxed),
            ..self.preview.counters
        }
    }

    fn report(&mut self) {
        let secs = self.window_start.elapsed().as_secs_f64();
        let c = self.writer.counters();
        let (lat_mean, lat_max, lat_n) = c.take_latency();
        self.latency_sum_us += lat_mean * lat_n;
        self.latency_n += lat_n;
        self.latency_max_us = self.latency_max_us.max(lat_max);
        let dropped = c.dropped.load(Ordering::Relaxed) + self.skipped;
        let fps = if secs > 0.0 {
            self.window.frames as f64 / secs
        } else {
            0.0
        };
        let stats = trax_wire::Stats {
            fps_centi: (fps * 100.0).round().min(u16::MAX as f64) as u16,
            frames_dropped: dropped.min(u32::MAX as u64) as u32,
            link_errors: self
                .link_errors
                .load(Ordering::Relaxed)
                .min(u32::MAX as u64) as u32,
            processing_us: self.window.mean_us().min(u32::MAX as u64) as u32,
            latency_us: lat_mean.min(u32::MAX as u64) as u32,
            frames_tags_limit: sat32(self.limits.tags),
            frames_contours_limit: sat32(self.limits.contours),
            frames_points_limit: sat32(self.limits.points),
            tags_untracked: sat32(self.limits.untracked),
            tags_unsent: sat32(self.limits.unsent),
            previews_dropped: sat32(c.previews_dropped.load(Ordering::Relaxed)),
            previews_abandoned: sat32(self.preview.counters.abandoned_dropped),
        };
        if self.opts.print_stats {
            eprintln!(
                "traxbox: stats: {:.1} fps, processing mean {} us max {} us, latency mean {} us max {} us, dropped {}, link errors {}, limits hit: tags {} contours {} points {} (frames) untracked {} unsent {} (tags), budget spent: decodes {} windows {} partial {} known {} (frames), previews: {} packets dropped, {} abandoned (the link was full)",
                fps,
                self.window.mean_us(),
                self.window.max_us,
                lat_mean,
                lat_max,
                dropped,
                stats.link_errors,
                self.limits.tags,
                self.limits.contours,
                self.limits.points,
                self.limits.untracked,
                self.limits.unsent,
                self.limits.budget[0],
                self.limits.budget[1],
                self.limits.budget[2],
                self.limits.budget[3],
                stats.previews_dropped,
                stats.previews_abandoned
            );
        }
        self.send(&Msg::Stats(stats), Priority::Keep);
        self.window = Timing::default();
        self.window_start = Instant::now();
    }

    /// A new host took over a TCP sink: what the one before asked for ends with it.
    fn new_host(&mut self) {
        self.streaming = true;
        self.preview.request(PreviewRequest {
            rate: PreviewRate::Off,
            size: PreviewSize::Quarter,
        });
        // The Board goes out with the next frame that has one.
        self.board_sent_us = None;
    }

    fn handle_commands(&mut self) {
        loop {
            let cmd = match self.commands.as_ref().map(|r| r.try_recv()) {
                Some(Ok(Incoming::Command(cmd))) => cmd,
                Some(Ok(Incoming::NewHost)) => {
                    self.new_host();
                    continue;
                }
                Some(Err(TryRecvError::Disconnected)) => {
                    self.commands = None;
                    return;
                }
                _ => return,
            };
            match cmd {
                Msg::Ping(n) => self.send(&Msg::Pong(n), Priority::Keep),
                Msg::GetConfig => {
                    let c = profile::to_wire(self.pipeline.detector().params());
                    self.send(&Msg::Config(c), Priority::Keep);
                }
                Msg::SetConfig(c) => {
                    match profile::from_wire(&c, self.pipeline.detector().params()) {
                        Ok(p) => {
                            if let Err(e) = self.pipeline.detector().set_params(p) {
                                self.log(LogLevel::Warn, &format!("SetConfig refused: {e}"));
                            }
                            let c = profile::to_wire(self.pipeline.detector().params());
                            self.send(&Msg::Config(c), Priority::Keep);
                        }
                        Err(e) => {
                            self.log(
                                LogLevel::Warn,
                                &format!("SetConfig refused: {e:?} out of range"),
                            );
                            let c = profile::to_wire(self.pipeline.detector().params());
                            self.send(&Msg::Config(c), Priority::Keep);
                        }
                    }
                }
                Msg::Start => self.streaming = true,
                Msg::Stop => self.streaming = false,
                Msg::PreviewRequest(r) => self.preview.request(r),
                other => crate::debug!("ignoring a board-to-host message from the host: {other:?}"),
            }
        }
    }

    /// Frames processed so far, and how many of them had the table frame.
    pub fn frames(&self) -> (u64, u64) {
        (self.total.frames, self.frames_with_table)
    }

    /// Bytes the writer has put on the link so far.
    pub fn bytes_written(&self) -> u64 {
        self.writer.counters().bytes.load(Ordering::Relaxed)
    }

    /// Whether frames are being sent (the host can Stop and Start them).
    pub fn streaming(&self) -> bool {
        self.streaming
    }

    /// Runs until the source ends, `frames` are processed or `stop` is set; errors as
    /// [`Daemon::step`].
    pub fn run<S>(
        &mut self,
        src: &mut S,
        frames: Option<u64>,
        stop: &AtomicBool,
    ) -> Result<(), DaemonError>
    where
        S: FrameSource,
        S::Error: Into<SourceError>,
    {
        while frames.is_none_or(|n| self.total.frames < n) && !stop.load(Ordering::Relaxed) {
            if self.step(src)? == Step::End {
                break;
            }
        }
        Ok(())
    }

    /// Sends a last Stats packet, writes out the queue (waiting up to 2 s) and returns the totals.
    pub fn finish(mut self) -> Summary {
        self.report();
        self.reader_stop.store(true, Ordering::Relaxed);
        let seconds = self.started.elapsed().as_secs_f64();
        let c = self.writer.counters();
        let dropped = c.dropped.load(Ordering::Relaxed);
        let link_errors = self.link_errors.load(Ordering::Relaxed);
        let total = self.total;
        let skipped = self.skipped;
        let (lat_n, lat_sum, lat_max) = (self.latency_n, self.latency_sum_us, self.latency_max_us);
        let previews_dropped = c.previews_dropped.load(Ordering::Relaxed);
        let previews_abandoned = self.preview.counters.abandoned_dropped;
        let (bytes, packets) = self.writer.finish(Duration::from_secs(2));
        Summary {
            previews_dropped,
            previews_abandoned,
            frames: total.frames,
            timing: total,
            dropped,
            skipped,
            bytes,
            packets,
            latency_mean_us: lat_sum.checked_div(lat_n).unwrap_or(0),
            latency_max_us: lat_max,
            link_errors,
            seconds,
            limits: self.limits,
        }
    }
}

/// A count clamped into a wire `u32` (it saturates instead of wrapping after years).
fn sat32(n: u64) -> u32 {
    n.min(u32::MAX as u64) as u32
}

/// What the reader thread hands the loop.
// A command travels by value, as a bare Msg did: boxing it would allocate per command.
#[allow(clippy::large_enum_variant)]
enum Incoming {
    /// A command from the host.
    Command(Msg),
    /// A new host took over the TCP sink; its commands follow.
    NewHost,
}

/// Reads host bytes, decodes packets and hands the messages to the loop; counts rejects.
fn spawn_reader(
    mut input: Box<dyn Read + Send>,
    stop: Arc<AtomicBool>,
    errors: Arc<std::sync::atomic::AtomicU64>,
) -> Result<Receiver<Incoming>, DaemonError> {
    let (tx, rx) = sync_channel::<Incoming>(16);
    std::thread::Builder::new()
        .name("traxbox-reader".into())
        .spawn(move || {
            let mut dec = trax_wire::Decoder::new();
            let mut buf = [0u8; 256];
            while !stop.load(Ordering::Relaxed) {
                let n = match input.read(&mut buf) {
                    Ok(0) => {
                        std::thread::sleep(Duration::from_millis(50));
                        continue;
                    }
                    Ok(n) => n,
                    Err(e) if crate::tcp::is_new_host(&e) => {
                        // A command cut short by the old host is not joined to the new one's;
                        // the mark waits for room, so that it is never lost.
                        dec.reset();
                        if tx.send(Incoming::NewHost).is_err() {
                            return;
                        }
                        continue;
                    }
                    Err(e)
                        if e.kind() == std::io::ErrorKind::TimedOut
                            || e.kind() == std::io::ErrorKind::WouldBlock
                            || e.kind() == std::io::ErrorKind::Interrupted =>
                    {
                        continue
                    }
                    Err(_) => {
                        // A pty without a peer or an unplugged USB host: wait for it to return.
                        std::thread::sleep(Duration::from_millis(200));
                        continue;
                    }
                };
                for &b in &buf[..n] {
                    match dec.push(b) {
                        Some(Ok(msg)) => {
                            // A full channel means the loop is busy: the command is dropped
                            // and the host retries; the stop flag ends the thread.
                            let _ = tx.try_send(Incoming::Command(msg));
                        }
                        Some(Err(_)) => {
                            errors.fetch_add(1, Ordering::Relaxed);
                        }
                        None => {}
                    }
                }
            }
        })
        .map_err(DaemonError::ReaderThread)?;
    Ok(rx)
}
