//! Recordings: the link's byte stream with arrival times, in a small self-describing file.
//!
//! Layout: the 8-byte magic [`MAGIC`] (`"TRXREC1\n"`), then chunks of
//! `[t_us: u64 LE][len: u32 LE][len bytes]`, `t_us` counted from the start of the recording.
//! Anything else is a raw wire stream (what `traxbox run --sink file:PATH` writes: packets
//! back to back). Both replay through the same decoder, so damage is handled the same way.

use std::fs::File;
use std::io::{self, BufWriter, Read, Write};
use std::path::Path;
use std::time::Instant;

/// The first bytes of a recording.
pub const MAGIC: &[u8; 8] = b"TRXREC1\n";

/// Longest chunk accepted when reading; a longer length field is damage, not data.
pub const MAX_CHUNK: usize = 1 << 20;

/// What a replay file holds, told apart by its first bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StreamKind {
    /// Packets back to back, no timestamps.
    Raw,
    /// A [`MAGIC`] header and timestamped chunks.
    Recording,
}

/// Writes a recording; each [`Recorder::write_chunk`] is one read from the link.
#[derive(Debug)]
pub struct Recorder {
    out: BufWriter<File>,
    start: Instant,
}

impl Recorder {
    /// Creates (truncates) `path` and writes the header.
    pub fn create(path: &Path) -> io::Result<Recorder> {
        let file = File::create(path).map_err(|e| {
            io::Error::new(
                e.kind(),
                format!("cannot create recording {}: {e}", path.display()),
            )
        })?;
        let mut out = BufWriter::new(file);
        out.write_all(MAGIC)?;
        out.flush()?;
        Ok(Recorder {
            out,
            start: Instant::now(),
        })
    }

    /// Appends `bytes` stamped with the time since [`Recorder::create`]; flushed at once so a
    /// crash loses at most the chunk being written.
    pub fn write_chunk(&mut self, bytes: &[u8]) -> io::Result<()> {
        let t_us = self.start.elapsed().as_micros().min(u64::MAX as u128) as u64;
        self.write_chunk_at(t_us, bytes)
    }

    /// Appends `bytes` with an explicit timestamp (for tools that convert streams).
    pub fn write_chunk_at(&mut self, t_us: u64, bytes: &[u8]) -> io::Result<()> {
        for part in bytes.chunks(MAX_CHUNK) {
            self.out.write_all(&t_us.to_le_bytes())?;
            self.out.write_all(&(part.len() as u32).to_le_bytes())?;
            self.out.write_all(part)?;
        }
        self.out.flush()
    }
}

/// One piece of a replay file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Piece {
    /// Stream bytes, with their recorded arrival time when the file is a recording.
    Bytes {
        /// Recorded time in microseconds since the recording started (`None` for raw files).
        t_us: Option<u64>,
        /// The bytes.
        data: Vec<u8>,
    },
    /// The recording's chunk structure is broken here (a cut chunk or an impossible length);
    /// the rest of the file is delivered as raw bytes so that the packets in it still count.
    Damaged,
}

/// Reads a replay file of either kind as [`Piece`]s, never failing on damage.
#[derive(Debug)]
pub struct ReplayReader<R> {
    inner: R,
    kind: StreamKind,
    /// Set once the chunk structure is lost: read the rest raw.
    raw: bool,
    /// Header bytes read while sniffing a raw file, delivered first.
    pending: Vec<u8>,
}

/// Reads until `buf` is full or the end; returns how many bytes were read.
fn read_full<R: Read>(r: &mut R, buf: &mut [u8]) -> io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

impl<R: Read> ReplayReader<R> {
    /// Sniffs the header and prepares to read.
    pub fn new(mut inner: R) -> io::Result<Self> {
        let mut head = [0u8; MAGIC.len()];
        let n = read_full(&mut inner, &mut head)?;
        let kind = if n == MAGIC.len() && &head == MAGIC {
            StreamKind::Recording
        } else {
            StreamKind::Raw
        };
        let pending = if kind == StreamKind::Raw {
            head[..n].to_vec()
        } else {
            Vec::new()
        };
        Ok(ReplayReader {
            inner,
            raw: kind == StreamKind::Raw,
            kind,
            pending,
        })
    }

    /// What the header said.
    pub fn kind(&self) -> StreamKind {
        self.kind
    }

    /// The next piece, or `None` at the end of the file.
    pub fn next_piece(&mut self) -> io::Result<Option<Piece>> {
        if !self.pending.is_empty() {
            return Ok(Some(Piece::Bytes {
                t_us: None,
                data: std::mem::take(&mut self.pending),
            }));
        }
        if self.raw {
            let mut data = vec![0u8; 16 * 1024];
            let n = read_full(&mut self.inner, &mut data)?;
            if n == 0 {
                return Ok(None);
            }
            data.truncate(n);
            return Ok(Some(Piece::Bytes { t_us: None, data }));
        }
        let mut head = [0u8; 12];
        let n = read_full(&mut self.inner, &mut head)?;
        if n == 0 {
            return Ok(None);
        }
        if n < head.len() {
            self.raw = true;
            self.pending = head[..n].to_vec();
            return Ok(Some(Piece::Damaged));
        }
        let t_us = u64::from_le_bytes([
            head[0], head[1], head[2], head[3], head[4], head[5], head[6], head[7],
        ]);
        let len = u32::from_le_bytes([head[8], head[9], head[10], head[11]]) as usize;
        if len > MAX_CHUNK {
            self.raw = true;
            self.pending = head.to_vec();
            return Ok(Some(Piece::Damaged));
        }
        let mut data = vec![0u8; len];
        let got = read_full(&mut self.inner, &mut data)?;
        if got < len {
            data.truncate(got);
            self.raw = true;
            self.pending = data;
            return Ok(Some(Piece::Damaged));
        }
        Ok(Some(Piece::Bytes {
            t_us: Some(t_us),
            data,
        }))
    }
}
