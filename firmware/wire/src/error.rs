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
    /// items for a list, or bytes left over after the message.
    Malformed,
    /// More than [`crate::MAX_PACKET`] bytes arrived without a delimiter; skipped to the next 0x00.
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
            EncodeError::Serialize => f.write_str("message could not be serialized"),
        }
    }
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DecodeError::BadCrc => f.write_str("bad CRC (noise on the line or a cut packet)"),
            DecodeError::BadCobs => f.write_str("bad COBS framing (noise or a cut packet)"),
            DecodeError::UnknownVersion(v) => write!(
                f,
                "protocol version {v}, expected {}: update the camera box or the game so both match",
                crate::PROTOCOL_VERSION
            ),
            DecodeError::Truncated => f.write_str("truncated packet"),
            DecodeError::Malformed => f.write_str("malformed payload"),
            DecodeError::TooLong => f.write_str("packet too long (no delimiter in MAX_PACKET bytes)"),
            DecodeError::BadConfig(e) => write!(f, "config rejected: {e}"),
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

#[cfg(feature = "std")]
impl std::error::Error for EncodeError {}
#[cfg(feature = "std")]
impl std::error::Error for DecodeError {}
#[cfg(feature = "std")]
impl std::error::Error for ConfigError {}
