//! Packets: message -> postcard payload -> version byte + payload + CRC-32 -> COBS -> 0x00.
//!
//! Packet layout before COBS (the "raw packet"): `[version] [payload ...] [crc32 LE x4]`, the
//! CRC covering version and payload. COBS removes every 0x00, so 0x00 delimits packets; the
//! encoder writes one before and one after each packet, so that garbage before a packet is
//! cut off by the leading delimiter and the packet itself survives.

use crc::{Crc, CRC_32_ISO_HDLC};

use crate::{DecodeError, EncodeError, Msg, MAX_TAGS, PREVIEW_DATA_MAX};

/// The protocol version in every packet header and in [`crate::Hello`].
///
/// 2: Stats gained five limit counters at its end; 3: camera previews (PreviewRequest,
/// PreviewChunk, Setup); 4: Stats gained two preview counters at its end, and only minimal
/// varints are accepted; 5: TagEntry gained `cover` at its end and TagState the value
/// InHand (docs/wire.md section 10).
pub const PROTOCOL_VERSION: u8 = 5;

/// The packet delimiter.
pub const DELIMITER: u8 = 0x00;

/// CRC-32/ISO-HDLC (the zlib/Ethernet CRC): poly 0x04C11DB7 reflected, init and xorout
/// 0xFFFFFFFF.
pub const CRC: Crc<u32> = Crc::<u32>::new(&CRC_32_ISO_HDLC);

/// Bytes of the version header.
pub const HEADER_LEN: usize = 1;
/// Bytes of the CRC trailer.
pub const CRC_LEN: usize = 4;

const VARINT_U16: usize = 3;
const VARINT_U32: usize = 5;
const VARINT_U64: usize = 10;
const VARINT_I16: usize = 3;
const VARINT_I32: usize = 5;
/// Length prefix of a list or string of at most 127 items.
const LEN_SMALL: usize = 1;

const CAMERA_POSE_MAX: usize = 3 * VARINT_I16 + 3 * VARINT_I32;
/// id, track, state, planar, camera, quality, cover.
const TAG_ENTRY_MAX: usize = 1 + 1 + 1 + (1 + 3 * VARINT_I16) + (1 + CAMERA_POSE_MAX) + 1 + (1 + 2);
const FRAME_MAX: usize =
    1 + VARINT_U32 + VARINT_U64 + VARINT_U32 + LEN_SMALL + MAX_TAGS * TAG_ENTRY_MAX;
const HELLO_MAX: usize = 1
    + 1
    + (LEN_SMALL + crate::MAX_VERSION_LEN)
    + 2 * VARINT_U16
    + 4 * 4
    + 5 * 4
    + 4
    + (LEN_SMALL + crate::MAX_FAMILY_LEN)
    + (LEN_SMALL + crate::MAX_CODES * VARINT_U16);
/// Msg index, id, index, count, width, height, codec, seq, data length, data.
pub(crate) const PREVIEW_CHUNK_MAX: usize =
    1 + 1 + 4 * VARINT_U16 + 1 + VARINT_U32 + LEN_SMALL + PREVIEW_DATA_MAX;
// The data length prefix is one byte only below 128.
const _: () = assert!(PREVIEW_DATA_MAX < 128);

const fn max(a: usize, b: usize) -> usize {
    if a > b {
        a
    } else {
        b
    }
}

/// Largest postcard payload of any [`Msg`] (a [`crate::Frame`] of [`MAX_TAGS`] tags with camera
/// poses and every varint at its longest); the small messages are far below it.
pub const MAX_PAYLOAD: usize = max(max(FRAME_MAX, HELLO_MAX), PREVIEW_CHUNK_MAX);

/// Largest raw packet: version + payload + CRC.
pub const MAX_RAW: usize = HEADER_LEN + MAX_PAYLOAD + CRC_LEN;

/// Bytes COBS needs for `n` input bytes (one code byte per started 254-byte block).
pub const fn cobs_max_len(n: usize) -> usize {
    n + n / 254 + 1
}

/// Largest COBS body between two delimiters; longer runs are [`DecodeError::TooLong`].
pub const MAX_ENCODED: usize = cobs_max_len(MAX_RAW);

/// Largest packet [`encode`] writes, both delimiters included: size output buffers with it.
pub const MAX_PACKET: usize = MAX_ENCODED + 2;

/// COBS-encodes `src` into `dst`, returning the length; `None` if `dst` is too small.
fn cobs_encode(src: &[u8], dst: &mut [u8]) -> Option<usize> {
    let mut code_at = 0;
    let mut out = 1;
    let mut code: u8 = 1;
    *dst.get_mut(code_at)? = 0;
    for &b in src {
        if b == 0 {
            *dst.get_mut(code_at)? = code;
            code_at = out;
            *dst.get_mut(code_at)? = 0;
            out += 1;
            code = 1;
        } else {
            *dst.get_mut(out)? = b;
            out += 1;
            code += 1;
            if code == 0xFF {
                *dst.get_mut(code_at)? = code;
                code_at = out;
                *dst.get_mut(code_at)? = 0;
                out += 1;
                code = 1;
            }
        }
    }
    *dst.get_mut(code_at)? = code;
    Some(out)
}

/// Decodes COBS in place (the output never outruns the input); `None` when a code byte
/// is zero or points past the end.
fn cobs_decode_in_place(buf: &mut [u8]) -> Option<usize> {
    let mut read = 0;
    let mut write = 0;
    while read < buf.len() {
        let code = buf[read] as usize;
        if code == 0 || read + code > buf.len() {
            return None;
        }
        read += 1;
        for _ in 1..code {
            buf[write] = buf[read];
            write += 1;
            read += 1;
        }
        // A block shorter than 254 data bytes stood for a zero, except at the very end.
        if code != 0xFF && read < buf.len() {
            buf[write] = 0;
            write += 1;
        }
    }
    Some(write)
}

/// Encodes `msg` as one packet (`0x00`, COBS body, `0x00`) into `out`, returning the bytes
/// written; `out` of [`MAX_PACKET`] bytes always suffices.
pub fn encode<'a>(msg: &Msg, out: &'a mut [u8]) -> Result<&'a [u8], EncodeError> {
    match msg {
        Msg::Config(c) | Msg::SetConfig(c) => c.validate().map_err(EncodeError::BadConfig)?,
        Msg::PreviewChunk(c) if !c.is_valid() => return Err(EncodeError::BadPreviewChunk),
        Msg::Frame(f) if !f.tags.iter().all(|t| t.is_valid()) => return Err(EncodeError::BadCover),
        _ => {}
    }
    let mut raw = [0u8; MAX_RAW];
    raw[0] = PROTOCOL_VERSION;
    let payload_len = postcard::to_slice(msg, &mut raw[HEADER_LEN..HEADER_LEN + MAX_PAYLOAD])
        .map_err(|e| match e {
            postcard::Error::SerializeBufferFull => EncodeError::BufferTooSmall,
            _ => EncodeError::Serialize,
        })?
        .len();
    let crc_at = HEADER_LEN + payload_len;
    let crc = CRC.checksum(&raw[..crc_at]);
    raw[crc_at..crc_at + CRC_LEN].copy_from_slice(&crc.to_le_bytes());
    let raw = &raw[..crc_at + CRC_LEN];

    if out.len() < 2 {
        return Err(EncodeError::BufferTooSmall);
    }
    out[0] = DELIMITER;
    let body_end = out.len() - 1;
    let n = cobs_encode(raw, &mut out[1..body_end]).ok_or(EncodeError::BufferTooSmall)?;
    out[1 + n] = DELIMITER;
    Ok(&out[..n + 2])
}

/// Decodes one COBS body (the bytes between two delimiters, none of them 0x00) in place.
pub(crate) fn decode_body(body: &mut [u8]) -> Result<Msg, DecodeError> {
    let n = cobs_decode_in_place(body).ok_or(DecodeError::BadCobs)?;
    let raw = &body[..n];
    if raw.len() < HEADER_LEN + CRC_LEN {
        return Err(DecodeError::Truncated);
    }
    let (covered, crc_bytes) = raw.split_at(raw.len() - CRC_LEN);
    let sent = u32::from_le_bytes([crc_bytes[0], crc_bytes[1], crc_bytes[2], crc_bytes[3]]);
    if CRC.checksum(covered) != sent {
        return Err(DecodeError::BadCrc);
    }
    if covered[0] != PROTOCOL_VERSION {
        return Err(DecodeError::UnknownVersion(covered[0]));
    }
    let (msg, rest) =
        postcard::take_from_bytes::<Msg>(&covered[HEADER_LEN..]).map_err(|e| match e {
            postcard::Error::DeserializeUnexpectedEnd => DecodeError::Truncated,
            _ => DecodeError::Malformed,
        })?;
    if !rest.is_empty() {
        return Err(DecodeError::Malformed);
    }
    // One message has one encoding: re-encoding must give the payload back byte for byte.
    // Encoding is canonical (minimal varints, bool 0/1, Option tag 0/1), so this rejects
    // exactly the over-long varints postcard itself takes (e.g. `80 00` for 0), which would
    // otherwise decode differently on 32- and 64-bit receivers (list lengths are usize).
    let mut again = [0u8; MAX_PAYLOAD];
    let payload = &covered[HEADER_LEN..];
    match postcard::to_slice(&msg, &mut again) {
        Ok(canonical) if canonical == payload => {}
        _ => return Err(DecodeError::Malformed),
    }
    match &msg {
        Msg::Config(c) | Msg::SetConfig(c) => c.validate().map_err(DecodeError::BadConfig)?,
        Msg::PreviewChunk(c) if !c.is_valid() => return Err(DecodeError::Malformed),
        Msg::Frame(f) if !f.tags.iter().all(|t| t.is_valid()) => {
            return Err(DecodeError::Malformed)
        }
        _ => {}
    }
    Ok(msg)
}

/// Decodes one whole packet, with or without its delimiters (e.g. the output of [`encode`]).
pub fn decode(packet: &[u8]) -> Result<Msg, DecodeError> {
    let start = packet
        .iter()
        .position(|&b| b != DELIMITER)
        .unwrap_or(packet.len());
    let end = packet
        .iter()
        .rposition(|&b| b != DELIMITER)
        .map_or(start, |i| i + 1);
    let body = &packet[start..end];
    if body.is_empty() {
        return Err(DecodeError::Truncated);
    }
    if body.len() > MAX_ENCODED {
        return Err(DecodeError::TooLong);
    }
    if body.contains(&DELIMITER) {
        return Err(DecodeError::BadCobs);
    }
    let mut buf = [0u8; MAX_ENCODED];
    buf[..body.len()].copy_from_slice(body);
    decode_body(&mut buf[..body.len()])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cobs_round_trips_blocks_and_zeros() {
        for len in [0usize, 1, 253, 254, 255, 508, 600] {
            for fill in [0u8, 1, 0xFF] {
                let src: [u8; 600] =
                    core::array::from_fn(|i| if fill == 1 { (i % 7) as u8 } else { fill });
                let src = &src[..len];
                let mut enc = [0u8; 700];
                let n = cobs_encode(src, &mut enc).unwrap();
                assert!(n <= cobs_max_len(len), "len {len}: {n} bytes");
                assert!(!enc[..n].contains(&0));
                let d = cobs_decode_in_place(&mut enc[..n]).unwrap();
                assert_eq!(&enc[..d], src);
            }
        }
    }

    #[test]
    fn cobs_rejects_code_past_end() {
        assert_eq!(cobs_decode_in_place(&mut [5, 1, 2]), None);
    }
}
