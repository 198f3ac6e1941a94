//! Camera previews and set-up reports from the box: chunk messages in, the latest complete
//! preview and the latest [`Setup`] out.
//!
//! [`Previews`] decodes chunks as they arrive with the wire crate's [`PreviewAssembler`]
//! into one buffer sized once for a full 640 x 480 frame, then copies each finished image
//! into the kept [`Preview`] (its buffer reused, so nothing is allocated per preview after
//! the first). A preview that lost a chunk is not an error: the first loss is a note for the
//! operator (one line), later ones are only counted, and the next preview replaces it.

use trax_wire::{Msg, PreviewAssembler, PreviewError, PreviewRate, PreviewRequest, PreviewSize};
use trax_wire::{Progress, Setup};

/// Pixels of the assembler's buffer: a full-size preview of a 640 x 480 camera.
pub const PREVIEW_CAPACITY: usize = 640 * 480;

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

/// One complete camera preview: a downscaled grey copy of camera frame `seq`.
#[derive(Clone, Debug, PartialEq, Eq)]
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
}

/// Counts of what arrived, for the HUD and summary.json.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct PreviewCounters {
    /// Previews decoded completely.
    pub complete: u64,
    /// Previews dropped (a chunk lost, too large, or not decodable).
    pub lost: u64,
    /// Setup reports received.
    pub setups: u64,
}

/// The latest preview and set-up report, from the box's messages.
#[derive(Debug)]
pub struct Previews {
    assembler: PreviewAssembler<Vec<u8>>,
    latest: Option<Preview>,
    setup: Option<Setup>,
    counters: PreviewCounters,
    noted: bool,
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
            noted: false,
        }
    }

    /// Takes one message; returns a line for the operator when it is the first preview
    /// lost (later losses are counted only). Messages other than PreviewChunk and Setup are
    /// ignored.
    pub fn take(&mut self, msg: &Msg) -> Option<String> {
        match msg {
            Msg::PreviewChunk(c) => match self.assembler.push(c) {
                Ok(Progress::Complete(img)) => {
                    let p = self.latest.get_or_insert_with(|| Preview {
                        id: 0,
                        seq: 0,
                        width: 0,
                        height: 0,
                        pixels: Vec::with_capacity(PREVIEW_CAPACITY),
                    });
                    p.id = img.id;
                    p.seq = img.seq;
                    p.width = img.width;
                    p.height = img.height;
                    p.pixels.clear();
                    p.pixels.extend_from_slice(img.pixels);
                    self.counters.complete += 1;
                    None
                }
                Ok(_) => None,
                Err(e) => self.lost(e),
            },
            Msg::Setup(s) => {
                self.setup = Some(s.clone());
                self.counters.setups += 1;
                None
            }
            _ => None,
        }
    }

    /// Ends the stream: a preview still waiting for chunks counts as lost.
    pub fn finish(&mut self) -> Option<String> {
        self.assembler.finish().and_then(|e| self.lost(e))
    }

    fn lost(&mut self, e: PreviewError) -> Option<String> {
        self.counters.lost += 1;
        if self.noted {
            return None;
        }
        self.noted = true;
        Some(format!(
            "camera preview: {e} (further lost previews are only counted)"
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
        assert!(notes[0].contains("preview 2 is incomplete"), "{notes:?}");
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
                setups: 0
            }
        );
    }
}
