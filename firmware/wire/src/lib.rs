//! The traxbox wire protocol: message types and their byte format, shared by board and host.
//!
//! Layers, bottom up (docs/wire.md is the byte-by-byte spec):
//! - framing: COBS with 0x00 delimiters ([`packet`]), so a receiver resynchronises at the
//!   next 0x00 after any damage;
//! - packet: a protocol version byte, the payload, a CRC-32 ([`packet::CRC`]);
//! - payload: one [`Msg`] in postcard encoding (varints, zigzag for signed integers);
//! - messages ([`msg`]) with fixed-point quantisation (0.1 mm, 0.01 degree), sized so that a
//!   frame of 16 tags on the board stays under 250 bytes;
//! - camera previews ([`preview`]): a downscaled grey frame, losslessly coded and cut into
//!   chunks that fit between two Frames on a 115200 baud UART.
//!
//! Nothing allocates: [`encode`] writes into a caller's buffer of [`MAX_PACKET`] bytes and the
//! [`Decoder`] holds one fixed buffer. `no_std` unless the `std` feature adds
//! `std::error::Error` impls and [`write_msg`].
#![no_std]
#![deny(unsafe_code)]

#[cfg(feature = "std")]
extern crate std;

pub mod config;
mod decoder;
mod error;
pub mod msg;
pub mod packet;
pub mod preview;

/// The heapless version the message types use, so users need not match it themselves.
pub use heapless;

pub use config::Config;
pub use decoder::{Decoder, DecoderStats, Feed};
pub use error::{
    ConfigError, DecodeError, DownscaleError, EncodeError, PreviewEncodeError, PreviewError, Side,
    VersionMismatch,
};
pub use msg::{
    Board, BoardCorner, CameraPose, Cover, Frame, Hello, Log, LogLevel, Msg, PlanarPose,
    PreviewChunk, PreviewCodec, PreviewRate, PreviewRequest, PreviewSize, Setup, SetupProblem,
    Stats, TagEntry, TagState, HIDDEN_CORNERS_MASK, MAX_CODES, MAX_FAMILY_LEN, MAX_LOG_LEN,
    MAX_SETUP_PROBLEMS, MAX_TAGS, MAX_VERSION_LEN, PREVIEW_DATA_MAX, SETUP_BLUR_LIMIT_CENTI_PX,
};
pub use packet::{decode, encode, MAX_ENCODED, MAX_PACKET, MAX_PAYLOAD, PROTOCOL_VERSION};
pub use preview::{
    downscale, PreviewAssembler, PreviewEncoder, PreviewImage, Progress, PREVIEW_PACKET_MAX,
};

/// Encodes `msg` and writes the whole packet to `w` (one `write_all`, so a packet is never
/// interleaved with another writer's bytes when `w` is behind a lock); returns its length.
#[cfg(feature = "std")]
pub fn write_msg<W: std::io::Write + ?Sized>(w: &mut W, msg: &Msg) -> std::io::Result<usize> {
    let mut buf = [0u8; MAX_PACKET];
    let packet = encode(msg, &mut buf)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
    w.write_all(packet)?;
    Ok(packet.len())
}
