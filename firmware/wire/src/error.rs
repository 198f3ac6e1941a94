//! Error types of encoding and decoding: small `Copy` enums, one rejection per variant.

use core::fmt;

/// Why a message could not be encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum EncodeError {
    /// The output buffer is smaller than the packet; size it with [`crate::MAX_PACKET`].
    BufferTooSmall,
    /// A `SetConfig`/`Config` carries a value outside its documented range.
    BadConfig(ConfigError),
    /// A `PreviewChunk` fails [`crate::PreviewChunk::is_valid`] (count 0, index not below
    /// count, width or height 0, or no data).
    BadPreviewChunk,
    /// A Frame's `TagEntry` carries a cover that fails [`crate::Cover::is_valid`] (bits
    /// beyond the four corners, a share above 100 %, or a full view, which is `None`).
    BadCover,
    /// The serializer refused the message (cannot happen for messages built from this crate's
    /// types; kept so a serializer failure is an error, not a panic).
    Serialize,
}

/// Why a received packet was rejected; every rejection row of docs/wire.md is one variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum DecodeError {
    /// The CRC-32 over version byte and payload does not match the last four bytes.
    BadCrc,
    /// The COBS encoding is inconsistent (a code byte points past the packet end).
    BadCobs,
    /// The version byte is not [`crate::PROTOCOL_VERSION`] (board and host need the same release).
    UnknownVersion(u8),
    /// The packet is too short for version + CRC, or the payload ends inside a field.
    Truncated,
    /// The payload does not parse: unknown message tag, bad enum value, bad UTF-8, too many
    /// items for a list, a varint longer than its minimal form or overflowing its type, a
    /// PreviewChunk header out of range, a TagEntry cover out of range, or bytes left over
    /// after the message.
    Malformed,
    /// More than [`crate::MAX_ENCODED`] bytes arrived without a delimiter; skipped to the
    /// next 0x00 (or, at the end of the stream, reported instead of `Truncated`).
    TooLong,
    /// A `SetConfig`/`Config` parsed but a field is outside its documented range.
    BadConfig(ConfigError),
}

/// Which tracker parameter of a [`crate::Config`] is out of range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ConfigError {
    /// `threshold` is not 0 (Wellner) or 1 (Tiles).
    ThresholdMethod,
    /// `wellner_window` is outside [`crate::config::WELLNER_WINDOW`].
    WellnerWindow,
    /// `wellner_percent` is outside [`crate::config::WELLNER_PERCENT`].
    WellnerPercent,
    /// `tile_size` is outside [`crate::config::TILE_SIZE`].
    TileSize,
    /// `min_contrast` is outside [`crate::config::MIN_CONTRAST`].
    MinContrast,
    /// `min_area_px` is outside [`crate::config::MIN_AREA_PX`].
    MinArea,
    /// `max_area_permille` is outside [`crate::config::MAX_AREA_PERMILLE`].
    MaxArea,
    /// `max_bit_errors` is outside [`crate::config::MAX_BIT_ERRORS`].
    MaxBitErrors,
    /// `min_tag_contrast` is outside [`crate::config::MIN_TAG_CONTRAST`].
    MinTagContrast,
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EncodeError::BufferTooSmall => {
                f.write_str("output buffer too small for the packet: use a [u8; MAX_PACKET]")
            }
            EncodeError::BadConfig(e) => write!(f, "config not sent: {e}"),
            EncodeError::BadPreviewChunk => f.write_str(
                "preview chunk not sent: it needs count >= 1, index < count, a size of at least \
                 1 x 1 and 1..=96 data bytes",
            ),
            EncodeError::BadCover => f.write_str(
                "frame not sent: a tag's cover needs corner bits 0..=15, a share of at most \
                 100 % and not a full view (send None for that)",
            ),
            EncodeError::Serialize => f.write_str("message could not be serialized"),
        }
    }
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DecodeError::BadCrc => f.write_str("bad CRC (noise on the line or a cut packet)"),
            DecodeError::BadCobs => f.write_str("bad COBS framing (noise or a cut packet)"),
            DecodeError::UnknownVersion(v) => {
                let ours = crate::PROTOCOL_VERSION;
                if *v > ours {
                    write!(
                        f,
                        "the other side speaks protocol {v}, this side {ours}: it is newer, \
                         update this side (the game or the camera box) to protocol {v}"
                    )
                } else {
                    write!(
                        f,
                        "the other side speaks protocol {v}, this side {ours}: it is older, \
                         update the other side (the camera box or the game) to protocol {ours}"
                    )
                }
            }
            DecodeError::Truncated => f.write_str("truncated packet"),
            DecodeError::Malformed => f.write_str("malformed payload"),
            DecodeError::TooLong => {
                f.write_str("packet too long (no delimiter in MAX_ENCODED bytes)")
            }
            DecodeError::BadConfig(e) => write!(f, "config rejected: {e}"),
        }
    }
}

/// Which end of the link a program is, for [`DecodeError::version_mismatch`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// The camera box (the board daemon).
    Box,
    /// The PC (the game or a tool).
    Host,
}

impl Side {
    fn name(self) -> &'static str {
        match self {
            Side::Box => "box",
            Side::Host => "host",
        }
    }

    fn other(self) -> Side {
        match self {
            Side::Box => Side::Host,
            Side::Host => Side::Box,
        }
    }
}

/// A packet from another protocol release, told from one side: its `Display` says which
/// side speaks what and which one to update, e.g. "box speaks protocol 3, this host 2:
/// update the host".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct VersionMismatch {
    /// The side that reads the message (where the packet arrived).
    pub this: Side,
    /// The protocol version of the packet (the other side's).
    pub theirs: u8,
    /// This side's [`crate::PROTOCOL_VERSION`].
    pub ours: u8,
}

impl VersionMismatch {
    /// The side that has to be updated: the one with the lower version.
    pub fn outdated(&self) -> Side {
        if self.theirs > self.ours {
            self.this
        } else {
            self.this.other()
        }
    }
}

impl fmt::Display for VersionMismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} speaks protocol {}, this {} {}: update the {}",
            self.this.other().name(),
            self.theirs,
            self.this.name(),
            self.ours,
            self.outdated().name()
        )
    }
}

impl DecodeError {
    /// For [`DecodeError::UnknownVersion`], the mismatch as seen from `this` side (a message
    /// naming the side to update); `None` for every other error.
    pub fn version_mismatch(&self, this: Side) -> Option<VersionMismatch> {
        match *self {
            DecodeError::UnknownVersion(theirs) => Some(VersionMismatch {
                this,
                theirs,
                ours: crate::PROTOCOL_VERSION,
            }),
            _ => None,
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use crate::config::*;
        match self {
            ConfigError::ThresholdMethod => {
                f.write_str("threshold must be 0 (Wellner) or 1 (Tiles)")
            }
            ConfigError::WellnerWindow => write!(
                f,
                "wellner_window must be {}..={} px",
                WELLNER_WINDOW.start(),
                WELLNER_WINDOW.end()
            ),
            ConfigError::WellnerPercent => write!(
                f,
                "wellner_percent must be {}..={}",
                WELLNER_PERCENT.start(),
                WELLNER_PERCENT.end()
            ),
            ConfigError::TileSize => write!(
                f,
                "tile_size must be {}..={} px",
                TILE_SIZE.start(),
                TILE_SIZE.end()
            ),
            ConfigError::MinContrast => write!(
                f,
                "min_contrast must be {}..={} grey levels",
                MIN_CONTRAST.start(),
                MIN_CONTRAST.end()
            ),
            ConfigError::MinArea => write!(
                f,
                "min_area_px must be {}..={} px",
                MIN_AREA_PX.start(),
                MIN_AREA_PX.end()
            ),
            ConfigError::MaxArea => write!(
                f,
                "max_area_permille must be {}..={}",
                MAX_AREA_PERMILLE.start(),
                MAX_AREA_PERMILLE.end()
            ),
            ConfigError::MaxBitErrors => write!(
                f,
                "max_bit_errors must be {}..={}",
                MAX_BIT_ERRORS.start(),
                MAX_BIT_ERRORS.end()
            ),
            ConfigError::MinTagContrast => write!(
                f,
                "min_tag_contrast must be {}..={} grey levels",
                MIN_TAG_CONTRAST.start(),
                MIN_TAG_CONTRAST.end()
            ),
        }
    }
}

/// Why [`crate::preview::downscale`] cannot shrink a view.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum DownscaleError {
    /// Width, height or step is zero.
    Empty,
    /// The view is smaller than one block of the divisor (the preview would have no pixel).
    TooSmall {
        /// View width in pixels.
        width: usize,
        /// View height in pixels.
        height: usize,
        /// The divisor asked for.
        divisor: usize,
    },
    /// The preview would be wider or higher than 65535 pixels.
    TooLarge,
    /// The source slice ends before the view's last pixel.
    SourceTooShort {
        /// Bytes the view needs: `(height - 1) * stride + (width - 1) * step + 1`.
        needed: usize,
        /// Bytes given.
        len: usize,
    },
    /// The output slice is smaller than the preview.
    OutputTooSmall {
        /// Preview pixels.
        needed: usize,
        /// Bytes given.
        len: usize,
    },
}

/// Why a [`crate::preview::PreviewEncoder`] cannot be made for an image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum PreviewEncodeError {
    /// Width or height is zero.
    Empty,
    /// The pixel slice does not hold exactly width x height bytes.
    SizeMismatch {
        /// width x height.
        expected: usize,
        /// Bytes given.
        len: usize,
    },
    /// The codec stream would need more than 65535 chunks; send a smaller preview size.
    TooManyChunks,
}

/// Why a preview was not assembled; each is about one preview, and the next one starts clean.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum PreviewError {
    /// A chunk of preview `id` did not arrive (lost on the link, dropped by a box whose link
    /// was full, or the stream ended first): the preview is dropped and the next one
    /// replaces it.
    Incomplete {
        /// The preview's id.
        id: u8,
        /// The first chunk index that did not arrive, counting from 0 (`0..count`); also the
        /// number of chunks that did arrive in order before it.
        missing: u16,
        /// Chunks in that preview.
        count: u16,
    },
    /// Preview `id` is larger than the assembler's buffer.
    TooLarge {
        /// The preview's id.
        id: u8,
        /// Preview width in pixels.
        width: u16,
        /// Preview height in pixels.
        height: u16,
        /// Buffer bytes.
        capacity: usize,
    },
    /// The codec stream of preview `id` does not decode (a sender bug: every chunk passed
    /// its CRC): too short, too long, a code out of range, or padding bits not zero.
    Corrupt {
        /// The preview's id.
        id: u8,
    },
    /// A chunk header fails [`crate::PreviewChunk::is_valid`].
    BadChunk {
        /// The chunk's preview id.
        id: u8,
    },
}

impl fmt::Display for DownscaleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DownscaleError::Empty => f.write_str("grey view has a zero width, height or step"),
            DownscaleError::TooSmall {
                width,
                height,
                divisor,
            } => write!(
                f,
                "a {width} x {height} view has no {divisor} x {divisor} block: \
                 use a smaller divisor"
            ),
            DownscaleError::TooLarge => {
                f.write_str("the preview would exceed 65535 pixels a side: use a larger divisor")
            }
            DownscaleError::SourceTooShort { needed, len } => write!(
                f,
                "grey view needs {needed} bytes but the slice has {len}: check stride and step"
            ),
            DownscaleError::OutputTooSmall { needed, len } => write!(
                f,
                "preview needs {needed} bytes but the output slice has {len}"
            ),
        }
    }
}

impl fmt::Display for PreviewEncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PreviewEncodeError::Empty => f.write_str("preview has a zero width or height"),
            PreviewEncodeError::SizeMismatch { expected, len } => write!(
                f,
                "preview pixels: {len} bytes given, width x height is {expected}"
            ),
            PreviewEncodeError::TooManyChunks => {
                f.write_str("preview needs more than 65535 chunks: ask for a smaller preview size")
            }
        }
    }
}

impl fmt::Display for PreviewError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PreviewError::Incomplete { id, missing, count } => write!(
                f,
                "preview {id} is incomplete (chunk {missing} of chunks 0..={} did not \
                 arrive): dropped, waiting for the next preview",
                count.saturating_sub(1)
            ),
            PreviewError::TooLarge {
                id,
                width,
                height,
                capacity,
            } => write!(
                f,
                "preview {id} is {width} x {height} but the buffer holds {capacity} pixels: \
                 ask for a smaller preview size or give a larger buffer"
            ),
            PreviewError::Corrupt { id } => write!(
                f,
                "preview {id} does not decode although its chunks passed the CRC: \
                 the box's encoder is broken, report it"
            ),
            PreviewError::BadChunk { id } => write!(
                f,
                "a chunk of preview {id} has an unusable header (count 0, index past count, \
                 zero size or no data)"
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for EncodeError {}
#[cfg(feature = "std")]
impl std::error::Error for DownscaleError {}
#[cfg(feature = "std")]
impl std::error::Error for PreviewEncodeError {}
#[cfg(feature = "std")]
impl std::error::Error for PreviewError {}
#[cfg(feature = "std")]
impl std::error::Error for DecodeError {}
#[cfg(feature = "std")]
impl std::error::Error for ConfigError {}
