//! Bytes -> checked messages, with the link's counters and rate-limited rejection logging.

use std::time::{Duration, Instant};

use serde::Serialize;
use trax_wire::{DecodeError, Decoder, Msg};

/// What the link has seen; `rejected_*` split the rejected packets by cause.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct LinkCounters {
    /// Frame messages accepted.
    pub frames_ok: u64,
    /// Messages of any kind accepted.
    pub messages: u64,
    /// Packets rejected for a bad CRC-32.
    pub rejected_crc: u64,
    /// Packets rejected for framing: bad COBS, too long, or cut short.
    pub rejected_framing: u64,
    /// Packets rejected for an unknown protocol version.
    pub rejected_version: u64,
    /// Packets with a good CRC whose payload does not parse or is out of range.
    pub rejected_malformed: u64,
    /// Bytes read from the source.
    pub bytes: u64,
    /// Times the port was lost and reopened.
    pub reconnects: u64,
    /// Messages dropped because the game did not poll fast enough.
    pub queue_full: u64,
}

impl LinkCounters {
    /// All rejected packets.
    pub fn rejected(&self) -> u64 {
        self.rejected_crc + self.rejected_framing + self.rejected_version + self.rejected_malformed
    }

    /// Counts one decoder result.
    pub(crate) fn count(&mut self, r: &Result<Msg, DecodeError>) {
        match r {
            Ok(Msg::Frame(_)) => {
                self.frames_ok += 1;
                self.messages += 1;
            }
            Ok(_) => self.messages += 1,
            Err(DecodeError::BadCrc) => self.rejected_crc += 1,
            Err(DecodeError::UnknownVersion(_)) => self.rejected_version += 1,
            Err(DecodeError::Malformed | DecodeError::BadConfig(_)) => self.rejected_malformed += 1,
            // BadCobs, TooLong, Truncated, and anything a later wire release adds.
            Err(_) => self.rejected_framing += 1,
        }
    }
}

/// A decoder plus counters; shared by the live link, replay and [`super::link_stats`].
pub(crate) struct Pipeline {
    decoder: Decoder,
    pub(crate) counters: LinkCounters,
    log: Option<RateLog>,
    source: String,
}

impl Pipeline {
    pub(crate) fn new(source: String, log: bool) -> Self {
        Pipeline {
            decoder: Decoder::new(),
            counters: LinkCounters::default(),
            log: log.then(|| RateLog::new(source.clone())),
            source,
        }
    }

    /// Feeds bytes; calls `deliver` for each accepted message.
    pub(crate) fn feed(&mut self, bytes: &[u8], mut deliver: impl FnMut(Msg)) {
        self.counters.bytes += bytes.len() as u64;
        for r in self.decoder.feed(bytes) {
            self.counters.count(&r);
            match r {
                Ok(m) => deliver(m),
                Err(e) => {
                    if let Some(log) = &mut self.log {
                        log.rejected(e, self.counters.rejected());
                    }
                }
            }
        }
    }

    /// End of the stream: a partial packet counts as a framing rejection.
    pub(crate) fn finish(&mut self) {
        if let Some(e) = self.decoder.finish() {
            self.counters.count(&Err(e));
        }
    }

    /// Forgets a partial packet without counting it (the port was reopened).
    pub(crate) fn reset(&mut self) {
        self.decoder.reset();
    }

    /// The source's name, as the rejection log gives it.
    pub(crate) fn source(&self) -> &str {
        &self.source
    }
}

/// Logs rejections to stderr, at most one line a second, so noise cannot flood the terminal.
struct RateLog {
    source: String,
    last: Option<Instant>,
    suppressed: u64,
}

impl RateLog {
    fn new(source: String) -> Self {
        RateLog {
            source,
            last: None,
            suppressed: 0,
        }
    }

    fn rejected(&mut self, e: DecodeError, total: u64) {
        let now = Instant::now();
        if self
            .last
            .is_some_and(|t| now.duration_since(t) < Duration::from_secs(1))
        {
            self.suppressed += 1;
            return;
        }
        let more = if self.suppressed > 0 {
            format!(", {} more since the last report", self.suppressed)
        } else {
            String::new()
        };
        eprintln!(
            "trax link {}: rejected a packet: {e} ({total} rejected in all{more})",
            self.source
        );
        self.last = Some(now);
        self.suppressed = 0;
    }
}
