//! Camera previews and set-up reports from the box: chunk messages in, the latest complete
//! preview (with the tags of the Frame it was taken from) and the latest [`Setup`] out, and
//! for every preview that did not arrive whole, which one it was and why.
//!
//! [`Previews`] decodes chunks as they arrive with the wire crate's [`PreviewAssembler`]
//! into one buffer sized once for a full 640 x 480 frame, then copies each finished image
//! into the kept [`Preview`] (its buffer reused, so nothing is allocated per preview after
//! the first). It also keeps the last [`FRAME_RING`] Frames' tags by `seq`, so that a preview
//! (which names its Frame's `seq`) is drawn with the tags of its own moment, not today's.
//!
//! A preview that lost chunks is not an error but a [`PreviewLoss`], whose cause follows
//! from what arrived (docs/wire.md 11.7): its last chunk or its Setup arrived, so the box
//! sent it all and the link lost the rest; neither came before the next preview began, so
//! the box abandoned it (its link was full); or the stream ended first. The first loss of
//! each cause is a note for the operator (one line); later ones are counted and the latest
//! is kept for the set-up view.

use std::collections::VecDeque;

use crate::table::TableTag;
use trax_wire::{Msg, PreviewAssembler, PreviewChunk, PreviewError, PreviewRate, PreviewRequest};
use trax_wire::{PreviewSize, Progress, Setup};

/// Pixels of the assembler's buffer: a full-size preview of a 640 x 480 camera.
pub const PREVIEW_CAPACITY: usize = 640 * 480;

/// Frames whose tags are kept by `seq` for the preview that names one (about 1 s at 30
/// fps): the box sends a preview's first chunk right after its Frame, or a few frames later
/// when the link is busy, and the tags are taken from the ring at that first chunk.
pub const FRAME_RING: usize = 32;

/// What the game asks the box for: a 160 x 120 preview every 2 s (about 6 KB each, under
/// a tenth of a 115200 baud link next to the Frames).
pub const GAME_PREVIEW: PreviewRequest = PreviewRequest {
    rate: PreviewRate::EveryMs(2000),
    size: PreviewSize::Quarter,
};

/// What `--setup` asks for: 320 x 240 previews as fast as the link allows.
pub const SETUP_PREVIEW: PreviewRequest = PreviewRequest {
    rate: PreviewRate::EveryMs(0),
    size: PreviewSize::Half,
};

/// The Frame a preview was taken from, as the host read it.
#[derive(Clone, Debug, PartialEq)]
pub struct PreviewFrame {
    /// The Frame's capture time (us, box clock).
    pub capture_us: u64,
    /// Its tags, as the table model read them (poses in board mm and degrees).
    pub tags: Vec<TableTag>,
}

/// One complete camera preview: a downscaled grey copy of camera frame `seq`.
#[derive(Clone, Debug, PartialEq)]
pub struct Preview {
    /// The preview's id (+1 per preview on the box, wrapping).
    pub id: u8,
    /// [`trax_wire::Frame::seq`] of the camera frame it was taken from.
    pub seq: u32,
    /// Width in pixels.
    pub width: u16,
    /// Height in pixels.
    pub height: u16,
    /// `width * height` grey levels, row by row.
    pub pixels: Vec<u8>,
    /// Frame `seq` with its tags, when it arrived before the preview's first chunk (None
    /// when the box dropped it, or Frames were stopped).
    pub frame: Option<PreviewFrame>,
}

impl Preview {
    /// Grey level at (x, y), or None outside.
    pub fn at(&self, x: u32, y: u32) -> Option<u8> {
        if x >= u32::from(self.width) || y >= u32::from(self.height) {
            return None;
        }
        self.pixels
            .get(y as usize * usize::from(self.width) + x as usize)
            .copied()
    }

    /// Seconds from this preview's frame to the latest Frame, whose capture time is
    /// `latest_capture_us` (box clock); None when its own Frame did not arrive.
    pub fn age_s(&self, latest_capture_us: u64) -> Option<f32> {
        let f = self.frame.as_ref()?;
        Some(latest_capture_us.saturating_sub(f.capture_us) as f32 / 1e6)
    }
}

/// Why a preview did not arrive whole (docs/wire.md 11.7).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum LossCause {
    /// The box sent every chunk (its last chunk or its Setup arrived) but `lost` of them did
    /// not reach the host: noise or a loose cable.
    Link {
        /// Chunks that did not arrive.
        lost: u16,
    },
    /// The box stopped sending it: neither its last chunk nor its Setup came before the next
    /// preview began. The box does this when its writer had to drop a packet of the preview
    /// because its link was full (counted in Stats `previews_abandoned`), or when asked Off.
    Abandoned,
    /// Its first chunks were sent before this host was listening.
    StartMissed,
    /// The stream ended, or the link was lost, while it arrived (the box may have sent the
    /// rest into a closed link).
    StreamEnded,
}

/// A preview that did not arrive whole: which one, how far it got and why.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct PreviewLoss {
    /// The preview's id.
    pub id: u8,
    /// The Frame it was taken from.
    pub seq: u32,
    /// Chunks in the preview.
    pub count: u16,
    /// Chunks that arrived.
    pub received: u16,
    /// Why the others did not.
    pub cause: LossCause,
}

impl std::fmt::Display for PreviewLoss {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (id, count, received) = (self.id, self.count, self.received);
        match self.cause {
            LossCause::Link { lost } => write!(
                f,
                "preview {id} incomplete: {lost} of {count} chunks lost on the link (the box sent \
                 them all; check the cable, or lower the baud rate)"
            ),
            LossCause::Abandoned => write!(
                f,
                "preview {id} incomplete: abandoned by the box after {received} of {count} chunks \
                 (its link was full, so it dropped the rest and sent no Setup; the next preview \
                 follows at once)"
            ),
            LossCause::StartMissed => write!(
                f,
                "preview {id} incomplete: its first chunks were sent before this host was \
                 listening ({received} of {count} arrived); the next one will be whole"
            ),
            LossCause::StreamEnded => write!(
                f,
                "preview {id} incomplete: the stream ended (or the link was lost) after \
                 {received} of {count} chunks"
            ),
        }
    }
}

/// Counts of what arrived, for the HUD and summary.json.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct PreviewCounters {
    /// Previews decoded completely.
    pub complete: u64,
    /// Previews dropped (a chunk lost, too large, or not decodable).
    pub lost: u64,
    /// Of `lost`: chunks lost on the link ([`LossCause::Link`]).
    pub lost_on_link: u64,
    /// Of `lost`: abandoned by the box ([`LossCause::Abandoned`]).
    pub abandoned_by_box: u64,
    /// Setup reports received.
    pub setups: u64,
}

/// The preview whose chunks are arriving, as far as the host has seen it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Arriving {
    id: u8,
    seq: u32,
    count: u16,
    /// Chunks that arrived.
    received: u16,
    /// The index expected next.
    next: u16,
    /// Chunk 0 arrived.
    started: bool,
    /// An index was skipped.
    gap: bool,
    /// The assembler refused it (too large, not decodable): already counted and noted.
    failed: bool,
}

impl Arriving {
    fn of(c: &PreviewChunk) -> Self {
        Self {
            id: c.id,
            seq: c.seq,
            count: c.count,
            received: 0,
            next: 0,
            started: c.index == 0,
            gap: false,
            failed: false,
        }
    }

    fn is(&self, c: &PreviewChunk) -> bool {
        self.id == c.id && self.seq == c.seq && self.count == c.count
    }

    /// Counts chunk `c`; true when it is the preview's last.
    fn take(&mut self, c: &PreviewChunk) -> bool {
        self.received = self.received.saturating_add(1);
        self.gap |= c.index != self.next;
        self.next = c.index.saturating_add(1);
        c.index.saturating_add(1) == self.count
    }

    /// The loss, if chunks are missing, when the box is known to have sent every chunk.
    fn settled(&self) -> Option<PreviewLoss> {
        let lost = self.count.saturating_sub(self.received);
        if self.failed {
            None
        } else if !self.started {
            Some(self.loss(LossCause::StartMissed))
        } else if self.gap || lost > 0 {
            Some(self.loss(LossCause::Link { lost }))
        } else {
            None
        }
    }

    fn loss(&self, cause: LossCause) -> PreviewLoss {
        PreviewLoss {
            id: self.id,
            seq: self.seq,
            count: self.count,
            received: self.received,
            cause,
        }
    }
}

/// The latest preview and set-up report, from the box's messages.
#[derive(Debug)]
pub struct Previews {
    assembler: PreviewAssembler<Vec<u8>>,
    latest: Option<Preview>,
    setup: Option<Setup>,
    counters: PreviewCounters,
    arriving: Option<Arriving>,
    /// The Frame of the arriving preview, taken from the ring at its first chunk.
    arriving_frame: Option<PreviewFrame>,
    /// Recent Frames: (seq, capture time, tags), oldest first.
    frames: VecDeque<(u32, u64, Vec<TableTag>)>,
    last_loss: Option<PreviewLoss>,
    /// Loss causes already noted to the operator.
    noted: Vec<std::mem::Discriminant<LossCause>>,
    noted_error: bool,
}

impl Default for Previews {
    fn default() -> Self {
        Self::new()
    }
}

impl Previews {
    /// Nothing received yet; the assembler's buffer holds [`PREVIEW_CAPACITY`] pixels.
    pub fn new() -> Self {
        Self {
            assembler: PreviewAssembler::new(vec![0u8; PREVIEW_CAPACITY]),
            latest: None,
            setup: None,
            counters: PreviewCounters::default(),
            arriving: None,
            arriving_frame: None,
            frames: VecDeque::with_capacity(FRAME_RING),
            last_loss: None,
            noted: Vec::new(),
            noted_error: false,
        }
    }

    /// Keeps Frame `seq` (captured at `capture_us`) with its tags as the table model read
    /// them, for a preview of it; the oldest of [`FRAME_RING`] makes room (its buffer reused).
    pub fn frame(&mut self, seq: u32, capture_us: u64, tags: &[TableTag]) {
        let mut kept = if self.frames.len() >= FRAME_RING {
            self.frames.pop_front().map(|f| f.2).unwrap_or_default()
        } else {
            Vec::with_capacity(tags.len())
        };
        kept.clear();
        kept.extend_from_slice(tags);
        self.frames.push_back((seq, capture_us, kept));
    }

    /// Takes one message; returns a line for the operator when a preview was lost for a
    /// cause not noted before (later losses are counted, the latest kept in
    /// [`Previews::last_loss`]). Messages other than PreviewChunk and Setup are ignored.
    pub fn take(&mut self, msg: &Msg) -> Option<String> {
        match msg {
            Msg::PreviewChunk(c) => self.chunk(c),
            Msg::Setup(s) => {
                // The box sends a Setup only after a preview's last chunk: one still arriving
                // under this seq was sent whole, so what is missing was lost on the link.
                let note = match self.arriving {
                    Some(a) if a.seq == s.seq => {
                        self.arriving = None;
                        a.settled().and_then(|l| self.lost(l))
                    }
                    _ => None,
                };
                self.setup = Some(s.clone());
                self.counters.setups += 1;
                note
            }
            _ => None,
        }
    }

    fn chunk(&mut self, c: &PreviewChunk) -> Option<String> {
        let mut note = None;
        if !self.arriving.is_some_and(|a| a.is(c)) {
            // Another preview begins: the one arriving never finished, and no Setup came.
            if let Some(a) = self.arriving.take().filter(|a| !a.failed) {
                let cause = if a.started {
                    LossCause::Abandoned
                } else {
                    LossCause::StartMissed
                };
                note = self.lost(a.loss(cause));
            }
            self.arriving = Some(Arriving::of(c));
            self.arriving_frame =
                self.frames
                    .iter()
                    .rev()
                    .find(|f| f.0 == c.seq)
                    .map(|f| PreviewFrame {
                        capture_us: f.1,
                        tags: f.2.clone(),
                    });
        }
        let last = self.arriving.as_mut().is_some_and(|a| a.take(c));
        if last {
            if let Some(a) = self.arriving.take() {
                if let Some(l) = a.settled() {
                    note = note.or(self.lost(l));
                }
            }
        }
        match self.assembler.push(c) {
            Ok(Progress::Complete(img)) => {
                let p = self.latest.get_or_insert_with(|| Preview {
                    id: 0,
                    seq: 0,
                    width: 0,
                    height: 0,
                    pixels: Vec::with_capacity(PREVIEW_CAPACITY),
                    frame: None,
                });
                p.id = img.id;
                p.seq = img.seq;
                p.width = img.width;
                p.height = img.height;
                p.pixels.clear();
                p.pixels.extend_from_slice(img.pixels);
                p.frame = self.arriving_frame.take();
                self.counters.complete += 1;
            }
            Ok(_) => {}
            // Chunk losses are judged above, with their cause.
            Err(PreviewError::Incomplete { .. }) => {}
            Err(e) => {
                self.counters.lost += 1;
                // The preview is settled by this error: its later chunks add nothing.
                if let Some(a) = self.arriving.as_mut() {
                    a.failed = true;
                }
                if !self.noted_error {
                    self.noted_error = true;
                    note = note.or(Some(format!(
                        "camera preview: {e} (further such previews are only counted)"
                    )));
                }
            }
        }
        note
    }

    /// Ends the stream: a preview still arriving is lost ([`LossCause::StreamEnded`]).
    pub fn finish(&mut self) -> Option<String> {
        self.assembler.finish();
        let a = self.arriving.take().filter(|a| !a.failed)?;
        self.lost(a.loss(LossCause::StreamEnded))
    }

    fn lost(&mut self, l: PreviewLoss) -> Option<String> {
        self.counters.lost += 1;
        match l.cause {
            LossCause::Link { .. } => self.counters.lost_on_link += 1,
            LossCause::Abandoned => self.counters.abandoned_by_box += 1,
            LossCause::StartMissed | LossCause::StreamEnded => {}
        }
        self.last_loss = Some(l);
        let kind = std::mem::discriminant(&l.cause);
        if self.noted.contains(&kind) {
            return None;
        }
        self.noted.push(kind);
        Some(format!(
            "camera preview: {l} (further previews lost so are only counted)"
        ))
    }

    /// The latest complete preview.
    pub fn latest(&self) -> Option<&Preview> {
        self.latest.as_ref()
    }

    /// The latest set-up report.
    pub fn setup(&self) -> Option<&Setup> {
        self.setup.as_ref()
    }

    /// The latest preview that did not arrive whole, and why.
    pub fn last_loss(&self) -> Option<&PreviewLoss> {
        self.last_loss.as_ref()
    }

    /// What arrived so far.
    pub fn counters(&self) -> PreviewCounters {
        self.counters
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use trax_wire::PreviewEncoder;

    fn chunks(w: u16, h: u16, id: u8, seq: u32) -> (Vec<u8>, Vec<Msg>) {
        let img: Vec<u8> = (0..usize::from(w) * usize::from(h))
            .map(|i| ((i * 7) % 251) as u8)
            .collect();
        let mut enc = PreviewEncoder::new(img.clone(), w, h, id, seq).unwrap();
        let mut out = Vec::new();
        while let Some(c) = enc.next_chunk() {
            out.push(Msg::PreviewChunk(c));
        }
        (img, out)
    }

    #[test]
    fn previews_assemble_and_a_lost_one_is_noted_once() {
        let mut p = Previews::new();
        let (img, msgs) = chunks(160, 120, 1, 42);
        assert!(msgs.len() > 10, "{} chunks", msgs.len());
        for m in &msgs {
            assert_eq!(p.take(m), None);
        }
        let got = p.latest().unwrap();
        assert_eq!((got.id, got.seq, got.width, got.height), (1, 42, 160, 120));
        assert_eq!(got.pixels, img);
        // Preview 2 loses chunk 3: one note, the kept preview stays preview 1.
        let (_, msgs) = chunks(160, 120, 2, 43);
        let notes: Vec<String> = msgs
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != 3)
            .filter_map(|(_, m)| p.take(m))
            .collect();
        assert_eq!(notes.len(), 1, "{notes:?}");
        assert!(
            notes[0].contains("preview 2 incomplete: 1 of")
                && notes[0].contains("chunks lost on the link"),
            "{notes:?}"
        );
        assert_eq!(p.latest().unwrap().seq, 42);
        // Preview 3 loses one too: counted, not noted again.
        let (img3, msgs) = chunks(320, 240, 3, 44);
        for (i, m) in msgs.iter().enumerate() {
            if i != 1 {
                assert_eq!(p.take(m), None);
            }
        }
        // Preview 4 arrives whole at 320 x 240.
        let (_, msgs4) = chunks(320, 240, 4, 45);
        for m in &msgs4 {
            assert_eq!(p.take(m), None);
        }
        assert_eq!(p.latest().unwrap().seq, 45);
        assert_eq!(p.latest().unwrap().pixels.len(), img3.len());
        assert_eq!(
            p.counters(),
            PreviewCounters {
                complete: 2,
                lost: 2,
                lost_on_link: 2,
                abandoned_by_box: 0,
                setups: 0
            }
        );
    }

    fn setup(seq: u32) -> Msg {
        Msg::Setup(Setup {
            seq,
            blur_centi_px: None,
            clipped_white_permille: 0,
            clipped_black_permille: 0,
            p99: 200,
            paper: None,
            histogram_permille: [0; 16],
            board_seen: [true; 3],
            tags_seen: 0,
            problems: trax_wire::heapless::Vec::new(),
        })
    }

    #[test]
    fn an_abandoned_preview_is_told_from_one_the_link_lost() {
        let mut p = Previews::new();
        // Preview 5 stops after 10 chunks and preview 6 begins: no Setup came for 5, so the
        // box abandoned it.
        let (_, five) = chunks(160, 120, 5, 50);
        let count = five.len();
        for m in &five[..10] {
            assert_eq!(p.take(m), None);
        }
        let (_, six) = chunks(160, 120, 6, 51);
        let note = p.take(&six[0]).expect("a note");
        assert_eq!(
            note,
            format!(
                "camera preview: preview 5 incomplete: abandoned by the box after 10 of {count} \
                 chunks (its link was full, so it dropped the rest and sent no Setup; the next \
                 preview follows at once) (further previews lost so are only counted)"
            )
        );
        assert_eq!(p.last_loss().unwrap().cause, LossCause::Abandoned);
        // Preview 6 loses its last chunk on the link: its Setup says the box sent it all.
        for m in &six[1..six.len() - 1] {
            assert_eq!(p.take(m), None);
        }
        let note = p.take(&setup(51)).expect("a note");
        assert!(
            note.contains(&format!(
                "preview 6 incomplete: 1 of {} chunks lost on the link",
                six.len()
            )),
            "{note}"
        );
        // Preview 7 is whole with its Setup; preview 8 is cut by the end of the stream.
        let (_, seven) = chunks(160, 120, 7, 52);
        for m in &seven {
            assert_eq!(p.take(m), None);
        }
        assert_eq!(p.take(&setup(52)), None);
        let (_, eight) = chunks(160, 120, 8, 53);
        assert_eq!(p.take(&eight[0]), None);
        let note = p.finish().expect("a note");
        assert!(
            note.contains(&format!(
                "preview 8 incomplete: the stream ended (or the link was lost) after 1 of {}",
                eight.len()
            )),
            "{note}"
        );
        let c = p.counters();
        assert_eq!(
            (
                c.complete,
                c.lost,
                c.lost_on_link,
                c.abandoned_by_box,
                c.setups
            ),
            (1, 3, 1, 1, 2)
        );
    }

    #[test]
    fn a_preview_keeps_the_tags_of_its_own_frame() {
        let tag = |x: f32| TableTag {
            id: 4,
            track: 0,
            state: crate::game::TagState::Seen,
            planar: Some([x, 100.0, 0.0]),
            remembered: false,
            camera: None,
            quality: 200,
            cover: None,
        };
        let mut p = Previews::new();
        // Frames 0..40, the tag moving 1 mm a frame; the preview is of frame 20.
        for seq in 0..40u32 {
            p.frame(seq, u64::from(seq) * 33_333, &[tag(seq as f32)]);
            if seq == 20 {
                let (_, msgs) = chunks(16, 12, 1, 20);
                for m in &msgs {
                    assert_eq!(p.take(m), None);
                }
            }
        }
        let pre = p.latest().unwrap();
        let f = pre.frame.as_ref().expect("frame 20 was kept");
        assert_eq!(f.capture_us, 20 * 33_333);
        assert_eq!(f.tags, vec![tag(20.0)]);
        let age = pre.age_s(39 * 33_333).unwrap();
        assert!((age - 0.633).abs() < 0.001, "{age}");
        // A preview of a frame older than the ring has no frame (and no age).
        let (_, msgs) = chunks(16, 12, 2, 3);
        for m in &msgs {
            p.take(m);
        }
        assert_eq!(p.latest().unwrap().frame, None);
        assert_eq!(p.latest().unwrap().age_s(0), None);
    }
}
