//! Fuzz target: arbitrary bytes through the streaming decoder, in arbitrary chunkings.
//!
//! Checks beyond "no panic": every accepted message re-encodes to a packet that decodes to
//! the same message, and the counters add up to the bytes and packets seen.
#![no_main]

use libfuzzer_sys::fuzz_target;
use trax_wire::{decode, encode, Decoder, MAX_PACKET};

fuzz_target!(|data: &[u8]| {
    // The first byte picks a chunk size so that split points are explored too.
    let Some((&chunk, bytes)) = data.split_first() else {
        return;
    };
    let chunk = usize::from(chunk).max(1);
    let mut d = Decoder::new();
    let mut results = 0u64;
    for part in bytes.chunks(chunk) {
        for r in d.feed(part) {
            results += 1;
            if let Ok(msg) = r {
                let mut buf = [0u8; MAX_PACKET];
                let packet = encode(&msg, &mut buf).expect("an accepted message re-encodes");
                assert_eq!(decode(packet), Ok(msg));
            }
        }
    }
    if d.finish().is_some() {
        results += 1;
    }
    let s = d.stats();
    assert_eq!(s.bytes, bytes.len() as u64);
    assert_eq!(s.messages + s.rejected(), results);
});
