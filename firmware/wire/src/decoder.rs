//! The streaming decoder: byte chunks of any size in, messages or counted rejections out.
//!
//! It holds one packet's worth of bytes ([`MAX_ENCODED`]) and nothing else, so it runs on the
//! board as well as the host. Every 0x00 ends a packet; whatever went wrong before it, the
//! next packet starts clean, which is the whole resynchronisation story.

use crate::packet::{decode_body, DELIMITER, MAX_ENCODED};
use crate::{DecodeError, Msg};

/// Counts of what a [`Decoder`] has seen; each rejection kind has its own counter.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecoderStats {
    /// Bytes fed, delimiters included.
    pub bytes: u64,
    /// Packets decoded into a message.
    pub messages: u64,
    /// [`DecodeError::BadCrc`] rejections.
    pub bad_crc: u64,
    /// [`DecodeError::BadCobs`] rejections.
    pub bad_cobs: u64,
    /// [`DecodeError::UnknownVersion`] rejections.
    pub unknown_version: u64,
    /// [`DecodeError::Truncated`] rejections.
    pub truncated: u64,
    /// [`DecodeError::Malformed`] rejections.
    pub malformed: u64,
    /// [`DecodeError::TooLong`] rejections.
    pub too_long: u64,
    /// [`DecodeError::BadConfig`] rejections.
    pub bad_config: u64,
}

impl DecoderStats {
    /// All rejected packets.
    pub fn rejected(&self) -> u64 {
        self.bad_crc
            + self.bad_cobs
            + self.unknown_version
            + self.truncated
            + self.malformed
            + self.too_long
            + self.bad_config
    }

    fn count(&mut self, result: &Result<Msg, DecodeError>) {
        let counter = match result {
            Ok(_) => &mut self.messages,
            Err(DecodeError::BadCrc) => &mut self.bad_crc,
            Err(DecodeError::BadCobs) => &mut self.bad_cobs,
            Err(DecodeError::UnknownVersion(_)) => &mut self.unknown_version,
            Err(DecodeError::Truncated) => &mut self.truncated,
            Err(DecodeError::Malformed) => &mut self.malformed,
            Err(DecodeError::TooLong) => &mut self.too_long,
            Err(DecodeError::BadConfig(_)) => &mut self.bad_config,
        };
        *counter = counter.saturating_add(1);
    }
}

/// A streaming packet decoder with a fixed buffer and no allocation.
#[derive(Debug, Clone)]
pub struct Decoder {
    buf: [u8; MAX_ENCODED],
    len: usize,
    overflow: bool,
    stats: DecoderStats,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Decoder {
    /// An empty decoder.
    pub const fn new() -> Self {
        Decoder {
            buf: [0; MAX_ENCODED],
            len: 0,
            overflow: false,
            stats: DecoderStats {
                bytes: 0,
                messages: 0,
                bad_crc: 0,
                bad_cobs: 0,
                unknown_version: 0,
                truncated: 0,
                malformed: 0,
                too_long: 0,
                bad_config: 0,
            },
        }
    }

    /// Feeds one byte; at a delimiter returns the packet's message or rejection.
    /// Empty packets (two delimiters in a row) are skipped without a result.
    pub fn push(&mut self, byte: u8) -> Option<Result<Msg, DecodeError>> {
        self.stats.bytes = self.stats.bytes.saturating_add(1);
        if byte != DELIMITER {
            if self.len < self.buf.len() {
                self.buf[self.len] = byte;
                self.len += 1;
            } else {
                self.overflow = true;
            }
            return None;
        }
        let result = if self.overflow {
            Err(DecodeError::TooLong)
        } else if self.len == 0 {
            return None;
        } else {
            decode_body(&mut self.buf[..self.len])
        };
        self.len = 0;
        self.overflow = false;
        self.stats.count(&result);
        Some(result)
    }

    /// Feeds a chunk; the iterator yields one result per packet ended in it. Bytes the
    /// iterator is not driven over are not consumed.
    pub fn feed<'d, 'b>(&'d mut self, bytes: &'b [u8]) -> Feed<'d, 'b> {
        Feed {
            decoder: self,
            bytes,
        }
    }

    /// Ends the stream: a partial packet left in the buffer is counted and returned as
    /// [`DecodeError::Truncated`] (or [`DecodeError::TooLong`]).
    pub fn finish(&mut self) -> Option<DecodeError> {
        if self.len == 0 && !self.overflow {
            return None;
        }
        let err = if self.overflow {
            DecodeError::TooLong
        } else {
            DecodeError::Truncated
        };
        self.len = 0;
        self.overflow = false;
        self.stats.count(&Err(err));
        Some(err)
    }

    /// Drops a partial packet without counting it (e.g. after reopening a port).
    pub fn reset(&mut self) {
        self.len = 0;
        self.overflow = false;
    }

    /// Bytes waiting for a delimiter.
    pub fn pending(&self) -> usize {
        self.len
    }

    /// What has been seen so far.
    pub fn stats(&self) -> &DecoderStats {
        &self.stats
    }
}

/// Iterator returned by [`Decoder::feed`].
#[derive(Debug)]
pub struct Feed<'d, 'b> {
    decoder: &'d mut Decoder,
    bytes: &'b [u8],
}

impl Iterator for Feed<'_, '_> {
    type Item = Result<Msg, DecodeError>;

    fn next(&mut self) -> Option<Self::Item> {
        while let Some((&b, rest)) = self.bytes.split_first() {
            self.bytes = rest;
            if let Some(result) = self.decoder.push(b) {
                return Some(result);
            }
        }
        None
    }
}
