//! Recording, replay of both file kinds, pacing, and link_stats on damaged files.
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

#[path = "link_common.rs"]
mod common;

use std::time::{Duration, Instant};

use common::*;
#[cfg(unix)]
use host_game::link::LinkConfig;
use host_game::link::{link_stats, Endpoint, Link, LinkState, Pacing, Recorder, StreamKind};
#[cfg(unix)]
use serialport::{SerialPort, TTYPort};
use trax_wire::Msg;

fn replay_all(path: &std::path::Path, pacing: Pacing) -> (Vec<Msg>, Link) {
    let link = Link::open(
        Endpoint::Replay {
            path: path.into(),
            pacing,
        },
        quiet(),
    )
    .unwrap();
    let mut got = Vec::new();
    let t0 = Instant::now();
    loop {
        match link.recv_timeout(Duration::from_millis(20)) {
            Some(m) => got.push(m),
            None if link.state() == LinkState::Ended => break,
            None => assert!(t0.elapsed() < Duration::from_secs(5), "replay did not end"),
        }
    }
    while let Some(m) = link.poll() {
        got.push(m);
    }
    (got, link)
}

// Records a live link over a pty pair (Unix only).
#[cfg(unix)]
#[test]
fn record_then_replay_gives_the_same_messages() {
    let dir = temp_dir("record");
    let rec = dir.join("game.trxrec");
    let (mut master, slave) = TTYPort::pair().unwrap();
    let path = slave.name().unwrap();
    drop(slave);
    let link = Link::open(
        Endpoint::Serial {
            path: path.into(),
            baud: 115_200,
        },
        LinkConfig {
            record_to: Some(rec.clone()),
            ..quiet()
        },
    )
    .unwrap();
    wait_state(&link, LinkState::Connected, Duration::from_secs(2));
    let mut sent = Vec::new();
    for s in 1..=20 {
        let m = frame(s);
        write_all(&mut master, &packet(&m));
        if s == 10 {
            // Garbage is recorded too, and rejected again on replay.
            write_all(&mut master, &[0x55; 40]);
        }
        sent.push(m);
        std::thread::sleep(Duration::from_millis(10));
    }
    let live = recv_until(&link, Duration::from_secs(3), |m| seq_of(m) == Some(20));
    assert_eq!(live, sent);
    let live_counters = link.counters();
    drop(link);

    let (fast, replay) = replay_all(&rec, Pacing::Fast);
    assert_eq!(fast, sent);
    assert_eq!(replay.counters().frames_ok, 20);
    assert_eq!(replay.counters().rejected(), live_counters.rejected());
    assert_eq!(replay.counters().bytes, live_counters.bytes);

    let stats = link_stats(&rec).unwrap();
    assert_eq!(stats.format, StreamKind::Recording);
    assert_eq!((stats.frames_ok, stats.rejected), (20, 1));
    assert!(!stats.recording_damaged);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn recordings_replay_at_recorded_pace_or_fast() {
    let dir = temp_dir("pace");
    let rec = dir.join("paced.trxrec");
    let mut r = Recorder::create(&rec).unwrap();
    for i in 0..4u32 {
        r.write_chunk_at(1_000_000 + i as u64 * 100_000, &packet(&frame(i)))
            .unwrap();
    }
    drop(r);
    let t0 = Instant::now();
    let (got, _) = replay_all(&rec, Pacing::Recorded);
    let paced = t0.elapsed();
    assert_eq!(got.len(), 4);
    assert!(
        paced >= Duration::from_millis(290),
        "paced replay took {paced:?}"
    );
    let t0 = Instant::now();
    let (got, _) = replay_all(&rec, Pacing::Fast);
    assert_eq!(got.len(), 4);
    assert!(t0.elapsed() < paced, "fast replay was not faster");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn raw_streams_replay_paced_by_capture_time() {
    let dir = temp_dir("raw");
    let raw = dir.join("sink.bin");
    // What `traxbox run --sink file:PATH` writes: packets back to back; 33.3 ms apart.
    let stream: Vec<u8> = (1..=10).flat_map(|s| packet(&frame(s))).collect();
    std::fs::write(&raw, &stream).unwrap();
    let t0 = Instant::now();
    let (got, link) = replay_all(&raw, Pacing::Recorded);
    let took = t0.elapsed();
    assert_eq!(got, (1..=10).map(frame).collect::<Vec<_>>());
    assert!(
        took >= Duration::from_millis(290),
        "raw replay took {took:?}"
    );
    assert_eq!(link.counters().bytes, stream.len() as u64);
    assert!(matches!(
        link.send(&Msg::Start),
        Err(host_game::link::SendError::ReadOnly)
    ));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Bumps a byte without ever making a 0x00, so a damaged packet stays one packet.
fn bump(b: &mut u8) {
    *b = if *b == 0xFF { 0xFE } else { *b + 1 };
}

#[test]
fn link_stats_counts_damage_in_a_raw_file_exactly() {
    let dir = temp_dir("stats-raw");
    let path = dir.join("damaged.bin");
    let mut stream = Vec::new();
    for s in 1..=50u32 {
        let mut p = packet(&frame(s));
        if [3, 10, 20].contains(&s) {
            let mid = p.len() / 2;
            bump(&mut p[mid]);
        }
        if s == 30 {
            stream.extend_from_slice(&[0x41; 120]);
        }
        if s == 50 {
            p.truncate(p.len() / 2);
        }
        stream.extend_from_slice(&p);
    }
    std::fs::write(&path, &stream).unwrap();
    let stats = link_stats(&path).unwrap();
    assert_eq!(stats.format, StreamKind::Raw);
    // 3 damaged + 1 garbage run + 1 cut at the end; 46 intact frames.
    assert_eq!(stats.frames_ok, 46);
    assert_eq!(stats.rejected, 5);
    assert_eq!(stats.rejected_crc + stats.rejected_framing, 5);
    assert_eq!(stats.bytes, stream.len() as u64);

    let json = serde_json::to_value(stats).unwrap();
    assert_eq!(json["frames_ok"], 46);
    assert_eq!(json["rejected"], 5);
    assert_eq!(json["format"], "raw");

    let missing = link_stats(&dir.join("nope.bin")).unwrap_err();
    assert!(missing.to_string().contains("nope.bin"), "{missing}");
    let empty = dir.join("empty.bin");
    std::fs::write(&empty, b"").unwrap();
    assert_eq!(link_stats(&empty).unwrap().frames_ok, 0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn link_stats_survives_a_broken_recording() {
    let dir = temp_dir("stats-rec");
    let path = dir.join("broken.trxrec");
    let mut r = Recorder::create(&path).unwrap();
    for s in 1..=10u32 {
        r.write_chunk_at(s as u64 * 33_333, &packet(&frame(s)))
            .unwrap();
    }
    drop(r);
    let mut bytes = std::fs::read(&path).unwrap();
    // Chunk 5's length field becomes 0xFFFFFFFF: the chunk structure is lost from there.
    let chunk = 12 + packet(&frame(1)).len();
    let len_at = 8 + 4 * chunk + 8;
    bytes[len_at..len_at + 4].copy_from_slice(&[0xFF; 4]);
    std::fs::write(&path, &bytes).unwrap();
    let stats = link_stats(&path).unwrap();
    assert!(stats.recording_damaged);
    // Every packet is still found: the rest of the file is read as a raw stream.
    assert_eq!(stats.frames_ok, 10);

    // A recording cut inside a chunk: the cut packet is a framing rejection.
    bytes.truncate(bytes.len() - 30);
    std::fs::write(&path, &bytes).unwrap();
    let stats = link_stats(&path).unwrap();
    assert_eq!(stats.frames_ok, 9);
    assert!(stats.rejected_framing >= 1);
    let _ = std::fs::remove_dir_all(&dir);
}
