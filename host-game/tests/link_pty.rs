//! The link over a real pty pair, with a fault-injecting proxy in front of the master end.
//! Unix only: Windows has no pty (the same link code is tested over TCP in link_tcp.rs).
#![cfg(unix)]

#[path = "link_common.rs"]
mod common;

use std::collections::HashMap;
use std::time::Duration;

use common::*;
use host_game::link::{Endpoint, Link, LinkState};
use serialport::{SerialPort, TTYPort};
use trax_testkit::XorShift64Star;
use trax_wire::{Decoder, Msg};

/// One way to damage the stream for a stretch of frames.
#[derive(Debug, Clone, Copy)]
enum Fault {
    BitFlips,
    DropBytes,
    DuplicateBytes,
    Truncate,
    Garbage,
}

/// Applies `fault` to one packet's bytes (the in-test proxy).
fn damage(fault: Fault, rng: &mut XorShift64Star, p: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(p.len() + 64);
    match fault {
        Fault::BitFlips => {
            // Rate 1e-3 per bit, applied bit by bit.
            for &b in p {
                let mut b = b;
                for bit in 0..8 {
                    if rng.chance(1e-3) {
                        b ^= 1 << bit;
                    }
                }
                out.push(b);
            }
        }
        Fault::DropBytes => {
            for &b in p {
                if !rng.chance(0.01) {
                    out.push(b);
                }
            }
        }
        Fault::DuplicateBytes => {
            for &b in p {
                out.push(b);
                if rng.chance(0.01) {
                    out.push(b);
                }
            }
        }
        Fault::Truncate => {
            let keep = 1 + rng.below(p.len() as u64 - 1) as usize;
            out.extend_from_slice(&p[..keep]);
        }
        Fault::Garbage => {
            for _ in 0..rng.below(200) {
                out.push(rng.next_u64() as u8);
            }
            out.extend_from_slice(p);
        }
    }
    out
}

fn open_pair() -> (TTYPort, String) {
    let (master, slave) = TTYPort::pair().expect("a pty pair (Linux /dev/ptmx)");
    let path = slave.name().expect("pty slave path");
    // The link opens the slave by path like a real port; the pty stays while master lives.
    drop(slave);
    (master, path)
}

#[test]
fn faults_never_pass_a_corrupted_packet_and_the_next_frame_gets_through() {
    let (mut master, path) = open_pair();
    let link = Link::open(
        Endpoint::Serial {
            path: path.into(),
            baud: 115_200,
        },
        quiet(),
    )
    .unwrap();
    wait_state(&link, LinkState::Connected, Duration::from_secs(2));

    let mut rng = XorShift64Star::new(0x7EA_C0DE);
    let mut sent: HashMap<u32, Msg> = HashMap::new();
    let mut must_arrive = Vec::new();
    let mut seq = 0u32;
    let mut next = |sent: &mut HashMap<u32, Msg>| {
        seq += 1;
        let m = frame(seq);
        sent.insert(seq, m.clone());
        (seq, m)
    };
    let phases = [
        Fault::BitFlips,
        Fault::DropBytes,
        Fault::DuplicateBytes,
        Fault::Truncate,
        Fault::Garbage,
    ];
    for fault in phases {
        for _ in 0..60 {
            let (_, m) = next(&mut sent);
            write_all(&mut master, &damage(fault, &mut rng, &packet(&m)));
        }
        // The first clean frame after the fault must arrive: recovery within one frame.
        let (s, m) = next(&mut sent);
        must_arrive.push(s);
        write_all(&mut master, &packet(&m));
    }
    let last = *must_arrive.last().unwrap();
    let got = recv_until(&link, Duration::from_secs(5), |m| seq_of(m) == Some(last));

    let mut seen = Vec::new();
    for m in &got {
        let s = seq_of(m).expect("only frames were sent");
        assert_eq!(Some(m), sent.get(&s), "frame {s} arrived altered");
        seen.push(s);
    }
    for s in &must_arrive {
        assert!(seen.contains(s), "clean frame {s} after a fault was lost");
    }
    let c = link.counters();
    println!(
        "sent {} frames, accepted {}, rejected {} (crc {}, framing {}, malformed {})",
        seq,
        c.frames_ok,
        c.rejected(),
        c.rejected_crc,
        c.rejected_framing,
        c.rejected_malformed
    );
    assert_eq!(c.frames_ok, got.len() as u64);
    // 60 frames per fault: truncation alone rejects all 60, the others some.
    assert!(c.rejected() >= 60 + 20, "only {} rejected", c.rejected());
    assert!(c.frames_ok >= must_arrive.len() as u64);
    assert!(c.frames_ok < seq as u64);
}

#[test]
fn port_closed_and_reopened_reconnects_without_a_new_link() {
    let dir = temp_dir("reopen");
    let dev = dir.join("ttyTRAX");
    let (mut master, slave) = open_pair();
    std::os::unix::fs::symlink(&slave, &dev).unwrap();
    let link = Link::open(
        Endpoint::Serial {
            path: dev.clone(),
            baud: 115_200,
        },
        quiet(),
    )
    .unwrap();
    wait_state(&link, LinkState::Connected, Duration::from_secs(2));
    write_all(&mut master, &packet(&frame(1)));
    recv_until(&link, Duration::from_secs(2), |m| seq_of(m) == Some(1));

    // Commands go out over the same port.
    link.ping(77).unwrap();
    let mut d = Decoder::new();
    let mut buf = [0u8; 64];
    let mut cmd = None;
    while cmd.is_none() {
        let n = std::io::Read::read(&mut master, &mut buf).expect("the ping packet");
        cmd = d.feed(&buf[..n]).next();
    }
    assert_eq!(cmd, Some(Ok(Msg::Ping(77))));

    // Unplug: the pty and its path go away.
    drop(master);
    std::fs::remove_file(&dev).unwrap();
    wait_state(&link, LinkState::Reconnecting, Duration::from_secs(2));
    assert!(matches!(
        link.ping(1),
        Err(host_game::link::SendError::NotConnected)
    ));
    std::thread::sleep(Duration::from_millis(300));

    // Plug back in as a different device node behind the same path.
    let (mut master, slave) = open_pair();
    std::os::unix::fs::symlink(&slave, &dev).unwrap();
    let took = wait_state(&link, LinkState::Connected, Duration::from_secs(3));
    println!("reopened after {took:?}");
    write_all(&mut master, &packet(&frame(2)));
    let got = recv_until(&link, Duration::from_secs(2), |m| seq_of(m) == Some(2));
    assert_eq!(got, vec![frame(2)]);
    assert_eq!(link.counters().reconnects, 1);
    assert_eq!(link.counters().rejected(), 0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn stale_after_a_second_without_frames_then_connected_again() {
    let (mut master, path) = open_pair();
    let link = Link::open(
        Endpoint::Serial {
            path: path.into(),
            baud: 115_200,
        },
        quiet(),
    )
    .unwrap();
    wait_state(&link, LinkState::Connected, Duration::from_secs(2));
    for s in 1..=5 {
        write_all(&mut master, &packet(&frame(s)));
        std::thread::sleep(Duration::from_millis(33));
    }
    recv_until(&link, Duration::from_secs(2), |m| seq_of(m) == Some(5));
    let stopped = std::time::Instant::now();
    // Other traffic does not keep the link alive: only frames count.
    write_all(&mut master, &packet(&Msg::Pong(1)));
    wait_state(&link, LinkState::Stale, Duration::from_secs(3));
    let after = stopped.elapsed();
    println!("stale {after:?} after the last frame");
    assert!(
        after >= Duration::from_millis(950),
        "stale too early: {after:?}"
    );
    assert!(
        after <= Duration::from_millis(1500),
        "stale too late: {after:?}"
    );
    assert_eq!(link.state().message(), Some("camera box not responding"));

    write_all(&mut master, &packet(&frame(6)));
    recv_until(&link, Duration::from_secs(2), |m| seq_of(m) == Some(6));
    assert_eq!(link.state(), LinkState::Connected);
}

#[test]
fn preview_request_is_sent_on_connect_and_chunks_become_the_sessions_preview() {
    let (mut master, path) = open_pair();
    let mut cfg = quiet();
    cfg.preview = Some(host_game::preview::SETUP_PREVIEW);
    let link = Link::open(
        Endpoint::Serial {
            path: path.into(),
            baud: 115_200,
        },
        cfg,
    )
    .unwrap();
    wait_state(&link, LinkState::Connected, Duration::from_secs(2));
    // The first thing the box hears is the request.
    let mut d = Decoder::new();
    let mut buf = [0u8; 64];
    let mut cmd = None;
    while cmd.is_none() {
        let n = std::io::Read::read(&mut master, &mut buf).expect("the request packet");
        cmd = d.feed(&buf[..n]).next();
    }
    assert_eq!(
        cmd,
        Some(Ok(Msg::PreviewRequest(host_game::preview::SETUP_PREVIEW)))
    );
    // A 160 x 120 preview in chunks between Frames reaches the session whole.
    let img: Vec<u8> = (0..160 * 120).map(|i| ((i / 160) * 2) as u8).collect();
    let mut enc = trax_wire::PreviewEncoder::new(img.clone(), 160, 120, 3, 9).unwrap();
    let mut seq = 0;
    while let Some(c) = enc.next_chunk() {
        write_all(&mut master, &packet(&Msg::PreviewChunk(c)));
        write_all(&mut master, &packet(&frame(seq)));
        seq += 1;
    }
    let mut session =
        host_game::session::Session::new(host_game::game::GameConfig::default()).unwrap();
    recv_until(&link, Duration::from_secs(5), |m| {
        session.take(m);
        seq_of(m) == Some(seq - 1)
    });
    let p = session.previews().latest().expect("the preview");
    assert_eq!((p.width, p.height, p.seq), (160, 120, 9));
    assert_eq!(p.pixels, img);
    assert_eq!(session.summary().previews.complete, 1);
    assert_eq!(session.summary().previews.lost, 0);
}
