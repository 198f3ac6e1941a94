//! Camera previews: a grey frame in, downscaled, losslessly coded and cut into chunk packets
//! small enough to slip between two Frames on a 115200 baud UART; chunks in, the frame out.
//!
//! Three parts, each allocation-free (docs/wire.md section 11 is the bit-exact spec):
//! - [`downscale`]: a box filter from any grey view (stride and step, so a YUYV buffer needs
//!   no copy) to the preview size;
//! - [`PreviewEncoder`]: owns the downscaled image and hands out one chunk at a time, so the
//!   sender decides between Frames when a chunk fits (Frames always go first);
//! - [`PreviewAssembler`]: checks and decodes chunks as they arrive straight into one
//!   caller-given image buffer (no buffer for the compressed stream), and reports a lost
//!   chunk as [`PreviewError::Incomplete`] for that preview only.
//!
//! The codec ([`PreviewCodec::MedRice`]) is LOCO-I's median predictor with adaptive Rice
//! codes: about 2-3 bits per pixel on a table frame, never more than 8 (the encoder falls
//! back to [`PreviewCodec::Raw`] when coding would not pay).

use crate::packet::{cobs_max_len, CRC_LEN, HEADER_LEN, PREVIEW_CHUNK_MAX};
use crate::{
    encode, DownscaleError, EncodeError, Msg, PreviewChunk, PreviewCodec, PreviewEncodeError,
    PreviewError, PreviewSize, PREVIEW_DATA_MAX,
};

/// Largest preview chunk packet on the wire, both delimiters included (every varint at its
/// longest and [`PREVIEW_DATA_MAX`] data bytes): 125.
pub const PREVIEW_PACKET_MAX: usize = 2 + cobs_max_len(HEADER_LEN + PREVIEW_CHUNK_MAX + CRC_LEN);

/// Bytes a 115200 baud 8N1 UART carries in one frame period at 30 fps (10 bits a byte:
/// 11520 bytes/s, 384 per 33.3 ms).
pub const UART_BYTES_PER_FRAME: usize = 384;

/// The Frame budget the chunk size is chosen against: a 16-tag board Frame is at most this
/// many bytes on the wire (docs/wire.md section 5).
pub const FRAME_16_TAGS_MAX: usize = 250;

// A 16-tag Frame and one chunk fit in one frame period.
const _: () = assert!(FRAME_16_TAGS_MAX + PREVIEW_PACKET_MAX <= UART_BYTES_PER_FRAME);

/// Unary codes longer than this are escapes: the mapped residual follows in 8 bits.
const ESCAPE_ONES: u32 = 16;
/// Longest code in bits (an escape: 16 ones and 8 bits).
const MAX_CODE_BITS: u32 = ESCAPE_ONES + 8;
/// Gradient contexts: 0 for a flat neighbourhood up to 7 for 64 or more grey levels.
const CONTEXTS: usize = 8;
/// A context's counts are halved when it has seen this many pixels since the last halving.
const RESET: u32 = 64;
/// Largest Rice parameter.
const MAX_K: u32 = 7;
/// Prediction for the first pixel.
const FIRST_PREDICTION: u8 = 128;

/// Shrinks a grey view by `size`'s divisor `d` into `out`, returning the preview's width and
/// height.
///
/// Pixel `(x, y)` of the view is `src[y * stride + x * step]`. Preview pixel `(i, j)` is the
/// mean of the view's `d x d` block at `(i * d, j * d)`, rounded half up:
/// `(sum + d * d / 2) / (d * d)`; columns and rows that do not fill a block are left out.
/// The preview is written row by row to `out[..width * height]`.
pub fn downscale(
    src: &[u8],
    width: usize,
    height: usize,
    stride: usize,
    step: usize,
    size: PreviewSize,
    out: &mut [u8],
) -> Result<(u16, u16), DownscaleError> {
    if width == 0 || height == 0 || step == 0 {
        return Err(DownscaleError::Empty);
    }
    let d = size.divisor();
    let (w, h) = size.dims(width, height);
    if w == 0 || h == 0 {
        return Err(DownscaleError::TooSmall {
            width,
            height,
            divisor: d,
        });
    }
    let (Ok(w16), Ok(h16)) = (u16::try_from(w), u16::try_from(h)) else {
        return Err(DownscaleError::TooLarge);
    };
    let needed = (height - 1)
        .checked_mul(stride)
        .and_then(|r| (width - 1).checked_mul(step).and_then(|c| r.checked_add(c)))
        .and_then(|n| n.checked_add(1))
        .unwrap_or(usize::MAX);
    if src.len() < needed {
        return Err(DownscaleError::SourceTooShort {
            needed,
            len: src.len(),
        });
    }
    if out.len() < w * h {
        return Err(DownscaleError::OutputTooSmall {
            needed: w * h,
            len: out.len(),
        });
    }
    // d is 1, 2 or 4: a block of d * d pixels sums to at most 16 * 255, and the mean is a shift.
    let shift = 2 * d.trailing_zeros();
    let half = (d * d / 2) as u32;
    for (j, row) in out[..w * h].chunks_exact_mut(w).enumerate() {
        for (i, px) in row.iter_mut().enumerate() {
            let mut sum = 0u32;
            for dy in 0..d {
                let line = (j * d + dy) * stride;
                for dx in 0..d {
                    sum += u32::from(src[line + (i * d + dx) * step]);
                }
            }
            *px = ((sum + half) >> shift) as u8;
        }
    }
    Ok((w16, h16))
}

/// The adaptive state of [`PreviewCodec::MedRice`], the same in encoder and decoder.
#[derive(Debug, Clone)]
struct Model {
    /// Per context: sum of mapped residuals since the last halving.
    sum: [u32; CONTEXTS],
    /// Per context: pixels since the last halving.
    count: [u32; CONTEXTS],
}

impl Model {
    const fn new() -> Self {
        Model {
            sum: [4; CONTEXTS],
            count: [1; CONTEXTS],
        }
    }

    /// The Rice parameter: the smallest k with `count << k >= sum`, at most [`MAX_K`].
    fn k(&self, ctx: usize) -> u32 {
        let mut k = 0;
        while k < MAX_K && (self.count[ctx] << k) < self.sum[ctx] {
            k += 1;
        }
        k
    }

    fn update(&mut self, ctx: usize, m: u32) {
        self.sum[ctx] += m;
        self.count[ctx] += 1;
        if self.count[ctx] == RESET {
            self.sum[ctx] >>= 1;
            self.count[ctx] >>= 1;
        }
    }
}

/// Prediction and context of pixel `i` (column `col`) from the pixels before it in `img`.
fn predict(img: &[u8], width: usize, i: usize, col: usize) -> (u8, usize) {
    // Off the image, the missing neighbours take the value of the one that is there.
    let (a, b, c) = if i < width {
        if col == 0 {
            (FIRST_PREDICTION, FIRST_PREDICTION, FIRST_PREDICTION)
        } else {
            let a = img[i - 1];
            (a, a, a)
        }
    } else if col == 0 {
        let b = img[i - width];
        (b, b, b)
    } else {
        (img[i - 1], img[i - width], img[i - width - 1])
    };
    let pred = if c >= a.max(b) {
        a.min(b)
    } else if c <= a.min(b) {
        a.max(b)
    } else {
        // min(a, b) < c < max(a, b), so a + b - c lies between them.
        (u16::from(a) + u16::from(b) - u16::from(c)) as u8
    };
    let g = u32::from(a.abs_diff(c)) + u32::from(b.abs_diff(c));
    let ctx = (32 - g.leading_zeros()).min(CONTEXTS as u32 - 1) as usize;
    (pred, ctx)
}

/// The residual `x - pred` modulo 256, folded to 0..=255: 0, -1, 1, -2, 2, ... -> 0, 1, 2, ...
fn fold(x: u8, pred: u8) -> u32 {
    let e = x.wrapping_sub(pred) as i8;
    if e >= 0 {
        2 * e as u32
    } else {
        (-2 * i32::from(e) - 1) as u32
    }
}

/// The inverse of [`fold`].
fn unfold(m: u32, pred: u8) -> u8 {
    let e = if m & 1 == 0 {
        (m / 2) as u8
    } else {
        0u8.wrapping_sub(m.div_ceil(2) as u8)
    };
    pred.wrapping_add(e)
}

/// The code of mapped residual `m` with Rice parameter `k`: `(bits, length)`, MSB first.
fn rice(m: u32, k: u32) -> (u32, u32) {
    let q = m >> k;
    if q < ESCAPE_ONES {
        // q ones, a zero, then the k low bits of m.
        let ones = ((1u32 << q) - 1) << 1;
        ((ones << k) | (m & ((1 << k) - 1)), q + 1 + k)
    } else {
        ((((1u32 << ESCAPE_ONES) - 1) << 8) | m, MAX_CODE_BITS)
    }
}

/// Bytes of the MedRice stream of an image (a dry run of the encoder).
fn med_rice_len(img: &[u8], width: usize) -> usize {
    let mut model = Model::new();
    let mut bits = 0usize;
    let mut col = 0;
    for (i, &x) in img.iter().enumerate() {
        let (pred, ctx) = predict(img, width, i, col);
        let m = fold(x, pred);
        bits += rice(m, model.k(ctx)).1 as usize;
        model.update(ctx, m);
        col += 1;
        if col == width {
            col = 0;
        }
    }
    bits.div_ceil(8)
}

/// A preview being sent: owns the downscaled image and gives out its chunks in order.
///
/// Made once per preview ([`PreviewEncoder::new`] codes the image once to count the chunks);
/// then each [`PreviewEncoder::next_packet`] codes just enough for one chunk, so a sender can
/// put one between two Frames whenever the link has room. `B` is anything holding the
/// pixels (`Vec<u8>`, an array, `&[u8]`); [`PreviewEncoder::into_pixels`] gives it back for
/// the next preview.
#[derive(Debug, Clone)]
pub struct PreviewEncoder<B> {
    pixels: B,
    width: u16,
    height: u16,
    id: u8,
    seq: u32,
    codec: PreviewCodec,
    count: u16,
    stream_len: usize,
    next_index: u16,
    /// Next pixel to code.
    pos: usize,
    col: usize,
    model: Model,
    /// Coded bits not yet in a chunk: the low `nbits` bits, MSB first.
    acc: u64,
    nbits: u32,
}

impl<B: AsRef<[u8]>> PreviewEncoder<B> {
    /// An encoder for preview `id` of camera frame `seq`, with the smaller of MedRice and Raw.
    pub fn new(
        pixels: B,
        width: u16,
        height: u16,
        id: u8,
        seq: u32,
    ) -> Result<Self, PreviewEncodeError> {
        Self::with_codec(pixels, width, height, id, seq, None)
    }

    /// As [`PreviewEncoder::new`], with `Some(codec)` forcing a codec.
    pub fn with_codec(
        pixels: B,
        width: u16,
        height: u16,
        id: u8,
        seq: u32,
        codec: Option<PreviewCodec>,
    ) -> Result<Self, PreviewEncodeError> {
        let (w, h) = (usize::from(width), usize::from(height));
        if w == 0 || h == 0 {
            return Err(PreviewEncodeError::Empty);
        }
        let img = pixels.as_ref();
        if img.len() != w * h {
            return Err(PreviewEncodeError::SizeMismatch {
                expected: w * h,
                len: img.len(),
            });
        }
        let (codec, stream_len) = match codec {
            Some(PreviewCodec::Raw) => (PreviewCodec::Raw, img.len()),
            Some(PreviewCodec::MedRice) => (PreviewCodec::MedRice, med_rice_len(img, w)),
            None => {
                let coded = med_rice_len(img, w);
                if coded < img.len() {
                    (PreviewCodec::MedRice, coded)
                } else {
                    (PreviewCodec::Raw, img.len())
                }
            }
        };
        let count = u16::try_from(stream_len.div_ceil(PREVIEW_DATA_MAX))
            .map_err(|_| PreviewEncodeError::TooManyChunks)?;
        Ok(PreviewEncoder {
            pixels,
            width,
            height,
            id,
            seq,
            codec,
            count,
            stream_len,
            next_index: 0,
            pos: 0,
            col: 0,
            model: Model::new(),
            acc: 0,
            nbits: 0,
        })
    }

    /// The codec in use.
    pub fn codec(&self) -> PreviewCodec {
        self.codec
    }

    /// Chunks in this preview.
    pub fn count(&self) -> u16 {
        self.count
    }

    /// Chunks handed out so far.
    pub fn sent(&self) -> u16 {
        self.next_index
    }

    /// Whether every chunk has been handed out.
    pub fn is_done(&self) -> bool {
        self.next_index == self.count
    }

    /// Bytes of the codec stream (all chunks' data).
    pub fn stream_len(&self) -> usize {
        self.stream_len
    }

    /// Codec stream bits per preview pixel.
    pub fn bits_per_pixel(&self) -> f32 {
        (self.stream_len * 8) as f32 / (usize::from(self.width) * usize::from(self.height)) as f32
    }

    /// The next chunk, or `None` once all [`PreviewEncoder::count`] were given out.
    pub fn next_chunk(&mut self) -> Option<PreviewChunk> {
        if self.is_done() {
            return None;
        }
        let mut chunk = PreviewChunk {
            id: self.id,
            index: self.next_index,
            count: self.count,
            width: self.width,
            height: self.height,
            codec: self.codec,
            seq: self.seq,
            data: heapless::Vec::new(),
        };
        match self.codec {
            PreviewCodec::Raw => self.fill_raw(&mut chunk.data),
            PreviewCodec::MedRice => self.fill_med_rice(&mut chunk.data),
        }
        self.next_index += 1;
        Some(chunk)
    }

    /// Encodes the next chunk as a packet into `out` (at least [`PREVIEW_PACKET_MAX`] bytes);
    /// `Ok(None)` once all chunks were given out.
    pub fn next_packet<'o>(&mut self, out: &'o mut [u8]) -> Result<Option<&'o [u8]>, EncodeError> {
        if out.len() < PREVIEW_PACKET_MAX {
            return Err(EncodeError::BufferTooSmall);
        }
        match self.next_chunk() {
            Some(chunk) => encode(&Msg::PreviewChunk(chunk), out).map(Some),
            None => Ok(None),
        }
    }

    /// Gives the pixel buffer back (for the next preview).
    pub fn into_pixels(self) -> B {
        self.pixels
    }

    fn fill_raw(&mut self, data: &mut heapless::Vec<u8, PREVIEW_DATA_MAX>) {
        let img = self.pixels.as_ref();
        let end = (self.pos + PREVIEW_DATA_MAX).min(img.len());
        // Cannot fail: at most PREVIEW_DATA_MAX bytes.
        let _ = data.extend_from_slice(&img[self.pos..end]);
        self.pos = end;
    }

    fn fill_med_rice(&mut self, data: &mut heapless::Vec<u8, PREVIEW_DATA_MAX>) {
        let img = self.pixels.as_ref();
        let width = usize::from(self.width);
        while !data.is_full() {
            if self.nbits >= 8 {
                self.nbits -= 8;
                let _ = data.push((self.acc >> self.nbits) as u8);
            } else if self.pos < img.len() {
                // nbits <= 7 here, so the accumulator holds at most 31 bits.
                let (pred, ctx) = predict(img, width, self.pos, self.col);
                let m = fold(img[self.pos], pred);
                let (bits, len) = rice(m, self.model.k(ctx));
                self.acc = (self.acc << len) | u64::from(bits);
                self.nbits += len;
                self.model.update(ctx, m);
                self.pos += 1;
                self.col += 1;
                if self.col == width {
                    self.col = 0;
                }
            } else if self.nbits > 0 {
                // The last byte, padded with zero bits.
                let _ = data.push((self.acc << (8 - self.nbits)) as u8);
                self.nbits = 0;
            } else {
                break;
            }
        }
    }
}

/// A finished preview, borrowed from the [`PreviewAssembler`]'s buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PreviewImage<'a> {
    /// The preview's id.
    pub id: u8,
    /// The camera frame it was taken from ([`crate::Frame::seq`]).
    pub seq: u32,
    /// Width in pixels.
    pub width: u16,
    /// Height in pixels.
    pub height: u16,
    /// `width * height` grey levels, row by row.
    pub pixels: &'a [u8],
}

/// What [`PreviewAssembler::push`] did with a chunk that caused no error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress<'a> {
    /// Taken; the preview waits for more chunks.
    Pending {
        /// The preview's id.
        id: u8,
        /// Chunks taken so far.
        received: u16,
        /// Chunks in the preview.
        count: u16,
    },
    /// A chunk of a preview already reported lost; ignored.
    Skipped {
        /// The preview's id.
        id: u8,
    },
    /// The preview's last chunk: here is the image.
    Complete(PreviewImage<'a>),
}

/// The header fields every chunk of one preview repeats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Header {
    id: u8,
    count: u16,
    width: u16,
    height: u16,
    codec: PreviewCodec,
    seq: u32,
}

impl Header {
    fn of(c: &PreviewChunk) -> Self {
        Header {
            id: c.id,
            count: c.count,
            width: c.width,
            height: c.height,
            codec: c.codec,
            seq: c.seq,
        }
    }

    fn pixels(&self) -> usize {
        usize::from(self.width) * usize::from(self.height)
    }

    fn image<'a>(&self, buf: &'a [u8]) -> PreviewImage<'a> {
        PreviewImage {
            id: self.id,
            seq: self.seq,
            width: self.width,
            height: self.height,
            pixels: &buf[..self.pixels()],
        }
    }
}

/// Where the assembler is.
#[derive(Debug, Clone)]
enum State {
    /// No preview started (or the last one was taken apart by an error already reported).
    Idle,
    /// Chunks `0..next` of a preview decoded into the buffer.
    Receiving {
        header: Header,
        next: u16,
        stream: Stream,
    },
    /// Chunks of this preview are ignored: its loss has been reported.
    Lost { id: u8 },
    /// The buffer holds this preview.
    Complete { header: Header },
}

/// The MedRice / Raw decoder's position in the stream, fed chunk by chunk.
#[derive(Debug, Clone)]
struct Stream {
    pos: usize,
    col: usize,
    model: Model,
    acc: u64,
    nbits: u32,
}

/// The stream does not decode.
struct Corrupt;

impl Stream {
    const fn new() -> Self {
        Stream {
            pos: 0,
            col: 0,
            model: Model::new(),
            acc: 0,
            nbits: 0,
        }
    }

    fn take(&mut self, len: u32) -> Result<u32, Corrupt> {
        if len > self.nbits {
            return Err(Corrupt);
        }
        self.nbits -= len;
        Ok(((self.acc >> self.nbits) & ((1u64 << len) - 1)) as u32)
    }

    fn pixel(&mut self, img: &mut [u8], width: usize) -> Result<(), Corrupt> {
        let (pred, ctx) = predict(img, width, self.pos, self.col);
        let k = self.model.k(ctx);
        let mut q = 0;
        while q < ESCAPE_ONES && self.take(1)? == 1 {
            q += 1;
        }
        let m = if q == ESCAPE_ONES {
            self.take(8)?
        } else {
            (q << k) | self.take(k)?
        };
        if m > 255 {
            return Err(Corrupt);
        }
        img[self.pos] = unfold(m, pred);
        self.model.update(ctx, m);
        self.pos += 1;
        self.col += 1;
        if self.col == width {
            self.col = 0;
        }
        Ok(())
    }

    /// Decodes `data` into `img` (`width * height` bytes); `last` checks the stream ends there.
    fn feed(
        &mut self,
        codec: PreviewCodec,
        data: &[u8],
        img: &mut [u8],
        width: usize,
        last: bool,
    ) -> Result<(), Corrupt> {
        match codec {
            PreviewCodec::Raw => {
                let end = self.pos + data.len();
                if end > img.len() || (last && end != img.len()) {
                    return Err(Corrupt);
                }
                img[self.pos..end].copy_from_slice(data);
                self.pos = end;
            }
            PreviewCodec::MedRice => {
                for &b in data {
                    // nbits < MAX_CODE_BITS before each byte: at most 31 bits held.
                    self.acc = (self.acc << 8) | u64::from(b);
                    self.nbits += 8;
                    while self.nbits >= MAX_CODE_BITS {
                        if self.pos == img.len() {
                            return Err(Corrupt);
                        }
                        self.pixel(img, width)?;
                    }
                }
                if last {
                    while self.pos < img.len() {
                        self.pixel(img, width)?;
                    }
                    let padding = self.acc & ((1u64 << self.nbits) - 1);
                    if self.nbits >= 8 || padding != 0 {
                        return Err(Corrupt);
                    }
                }
            }
        }
        Ok(())
    }
}

/// Puts previews back together from their chunks, decoding each chunk as it arrives into one
/// image buffer.
///
/// Chunks must come in the order sent (as over any serial link). A chunk that is missing,
/// out of order or from a preview whose start was not seen loses that preview (reported once
/// as [`PreviewError::Incomplete`]); the next preview's chunk 0 starts clean. `B` is the
/// image buffer (`Vec<u8>`, an array, `&mut [u8]`); it limits the preview size the assembler
/// takes (`width * height <= buffer length`).
#[derive(Debug, Clone)]
pub struct PreviewAssembler<B> {
    buf: B,
    state: State,
}

impl<B: AsRef<[u8]> + AsMut<[u8]>> PreviewAssembler<B> {
    /// An assembler decoding into `buf`.
    pub fn new(buf: B) -> Self {
        PreviewAssembler {
            buf,
            state: State::Idle,
        }
    }

    /// The last finished preview, until the next chunk is pushed (which may overwrite it).
    pub fn image(&self) -> Option<PreviewImage<'_>> {
        match &self.state {
            State::Complete { header } => Some(header.image(self.buf.as_ref())),
            _ => None,
        }
    }

    /// Ends the stream: a preview still waiting for chunks is [`PreviewError::Incomplete`]
    /// (with the next index as `missing`), reported once; its partly decoded pixels are not
    /// an image ([`PreviewAssembler::image`] is `None`) and the next chunk 0 starts clean.
    pub fn finish(&mut self) -> Option<PreviewError> {
        let lost = self.lost();
        if lost.is_some() {
            self.state = State::Idle;
        }
        lost
    }

    /// The loss of the preview being received, if one is.
    fn lost(&self) -> Option<PreviewError> {
        match &self.state {
            State::Receiving { header, next, .. } => Some(PreviewError::Incomplete {
                id: header.id,
                missing: *next,
                count: header.count,
            }),
            _ => None,
        }
    }

    /// Takes one chunk. At chunk 0 a new preview starts; if another was still waiting for
    /// chunks that is reported as [`PreviewError::Incomplete`] and the new one has started
    /// all the same. One problem is reported per chunk: a new preview too large for the
    /// buffer ([`PreviewError::TooLarge`]) or whose chunk 0 does not decode
    /// ([`PreviewError::Corrupt`]) is reported instead of the earlier loss.
    pub fn push(&mut self, chunk: &PreviewChunk) -> Result<Progress<'_>, PreviewError> {
        if !chunk.is_valid() {
            let lost = self.lost();
            self.state = State::Lost { id: chunk.id };
            return Err(lost.unwrap_or(PreviewError::BadChunk { id: chunk.id }));
        }
        let header = Header::of(chunk);
        if chunk.index == 0 {
            let lost = self.lost();
            if header.pixels() > self.buf.as_ref().len() {
                self.state = State::Lost { id: chunk.id };
                return Err(PreviewError::TooLarge {
                    id: chunk.id,
                    width: chunk.width,
                    height: chunk.height,
                    capacity: self.buf.as_ref().len(),
                });
            }
            self.state = State::Receiving {
                header,
                next: 0,
                stream: Stream::new(),
            };
            let progress = self.decode_next(header, chunk)?;
            return match lost {
                Some(e) => Err(e),
                None => Ok(progress),
            };
        }
        match &self.state {
            State::Receiving {
                header: h, next, ..
            } if *h == header && *next == chunk.index => self.decode_next(header, chunk),
            State::Lost { id } if *id == chunk.id => Ok(Progress::Skipped { id: chunk.id }),
            _ => {
                // A gap: the preview being received (or, joining mid-preview, this one)
                // lost a chunk.
                let lost = self.lost().unwrap_or(PreviewError::Incomplete {
                    id: chunk.id,
                    missing: 0,
                    count: chunk.count,
                });
                self.state = State::Lost { id: chunk.id };
                Err(lost)
            }
        }
    }

    /// Decodes the next chunk of the preview in [`State::Receiving`].
    fn decode_next(
        &mut self,
        header: Header,
        chunk: &PreviewChunk,
    ) -> Result<Progress<'_>, PreviewError> {
        let State::Receiving { next, stream, .. } = &mut self.state else {
            return Err(PreviewError::Corrupt { id: header.id });
        };
        let last = chunk.index + 1 == header.count;
        let img = &mut self.buf.as_mut()[..header.pixels()];
        if stream
            .feed(
                header.codec,
                &chunk.data,
                img,
                usize::from(header.width),
                last,
            )
            .is_err()
        {
            self.state = State::Lost { id: header.id };
            return Err(PreviewError::Corrupt { id: header.id });
        }
        *next += 1;
        let received = *next;
        if last {
            self.state = State::Complete { header };
            return Ok(Progress::Complete(header.image(self.buf.as_ref())));
        }
        Ok(Progress::Pending {
            id: header.id,
            received,
            count: header.count,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fold_and_unfold_are_inverse_for_every_pair() {
        for pred in 0..=255u8 {
            for x in 0..=255u8 {
                let m = fold(x, pred);
                assert!(m <= 255);
                assert_eq!(unfold(m, pred), x);
            }
        }
        assert_eq!((fold(10, 10), fold(9, 10), fold(11, 10)), (0, 1, 2));
        assert_eq!((fold(0, 128), fold(255, 128)), (255, 254));
    }

    #[test]
    fn rice_codes_have_the_spec_lengths() {
        assert_eq!(rice(0, 0), (0b0, 1));
        assert_eq!(rice(3, 0), (0b1110, 4));
        assert_eq!(rice(5, 2), (0b10_01, 4));
        assert_eq!(rice(15, 0), (0x7FFF << 1, 16));
        assert_eq!(rice(16, 0), (0xFFFF << 8 | 16, 24));
        assert_eq!(rice(255, 7), (0b10_1111111, 9));
    }

    #[test]
    fn med_picks_the_median_and_contexts_count_bits() {
        // a = 100 (left), b = 50 (up), c = 120 (up-left): c >= max -> min(a, b).
        let img = [120, 50, 100];
        assert_eq!(predict(&img, 2, 3, 1), (50, 7));
        let img = [60, 50, 100];
        assert_eq!(predict(&img, 2, 3, 1), (90, 6));
        assert_eq!(predict(&[], 4, 0, 0), (128, 0));
    }

    #[test]
    fn model_k_follows_the_mean() {
        let mut m = Model::new();
        assert_eq!(m.k(0), 2);
        for _ in 0..62 {
            m.update(0, 0);
        }
        assert_eq!((m.sum[0], m.count[0]), (4, 63));
        m.update(0, 0);
        assert_eq!((m.sum[0], m.count[0]), (2, 32));
        assert_eq!(m.k(0), 0);
    }
}
