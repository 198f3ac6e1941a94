//! The link over TCP on loopback, against a box played by the test: the same connect,
//! reconnect, stale, command and record/replay behaviour as over a serial port, a network
//! gone silent taken for lost, and a refused connection explained. Every wait has a limit.
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

#[path = "link_common.rs"]
mod common;

use std::io::Read;
use std::net::{TcpListener, TcpStream};
use std::process::Command;
use std::time::{Duration, Instant};

use common::*;
use host_game::link::{Endpoint, Link, LinkConfig, LinkState, Pacing};
use trax_wire::{Decoder, Msg};

/// A box that listens on a free loopback port.
fn listener() -> (TcpListener, Endpoint) {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = l.local_addr().unwrap().port();
    let e = Endpoint::from_port(&format!("tcp:127.0.0.1:{port}"), 0).unwrap();
    (l, e)
}

/// Takes the link's next connection (at most 5 s).
fn accept(l: &TcpListener) -> TcpStream {
    l.set_nonblocking(true).unwrap();
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        match l.accept() {
            Ok((s, _)) => {
                s.set_nonblocking(false).unwrap();
                s.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
                return s;
            }
            Err(_) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => panic!("the link did not connect within 5 s: {e}"),
        }
    }
}

/// The next command the host sends on `s` (at most 2 s).
fn command(s: &mut TcpStream) -> Msg {
    let mut d = Decoder::new();
    let mut buf = [0u8; 256];
    let deadline = Instant::now() + Duration::from_secs(2);
    while Instant::now() < deadline {
        let n = s.read(&mut buf).expect("a command from the host");
        if let Some(m) = d.feed(&buf[..n]).next() {
            return m.unwrap();
        }
    }
    panic!("no command within 2 s");
}

#[test]
fn connects_reconnects_after_the_box_restarts_and_carries_commands() {
    let (l, endpoint) = listener();
    let port = l.local_addr().unwrap().port();
    let mut cfg = quiet();
    cfg.preview = Some(host_game::preview::GAME_PREVIEW);
    let link = Link::open(endpoint, cfg).unwrap();
    let mut b = accept(&l);
    wait_state(&link, LinkState::Connected, Duration::from_secs(2));
    // The first thing the box hears is the preview request, as on a serial port.
    assert_eq!(
        command(&mut b),
        Msg::PreviewRequest(host_game::preview::GAME_PREVIEW)
    );
    write_all(&mut b, &packet(&frame(1)));
    recv_until(&link, Duration::from_secs(2), |m| seq_of(m) == Some(1));
    link.ping(42).unwrap();
    assert_eq!(command(&mut b), Msg::Ping(42));

    // The box goes away (its process ends): the link says so and waits for it.
    drop(b);
    drop(l);
    wait_state(&link, LinkState::Reconnecting, Duration::from_secs(2));
    assert_eq!(
        link.state().message(),
        Some("camera box disconnected: waiting for it to come back")
    );
    assert!(matches!(
        link.ping(1),
        Err(host_game::link::SendError::NotConnected)
    ));
    std::thread::sleep(Duration::from_millis(300));

    // The box restarts on the same port: the link connects again by itself.
    let l = TcpListener::bind(("127.0.0.1", port)).unwrap();
    let mut b = accept(&l);
    let took = wait_state(&link, LinkState::Connected, Duration::from_secs(3));
    println!("reconnected after {took:?}");
    assert_eq!(
        command(&mut b),
        Msg::PreviewRequest(host_game::preview::GAME_PREVIEW)
    );
    write_all(&mut b, &packet(&frame(2)));
    let got = recv_until(&link, Duration::from_secs(2), |m| seq_of(m) == Some(2));
    assert_eq!(got, vec![frame(2)]);
    assert_eq!(link.counters().reconnects, 1);
    assert_eq!(link.counters().rejected(), 0);
}

#[test]
fn stale_without_frames_and_reopened_after_silence() {
    let (l, endpoint) = listener();
    let mut cfg = quiet();
    cfg.silence_limit = Duration::from_millis(1500);
    let link = Link::open(endpoint, cfg).unwrap();
    let mut b = accept(&l);
    wait_state(&link, LinkState::Connected, Duration::from_secs(2));
    for s in 1..=5 {
        write_all(&mut b, &packet(&frame(s)));
        std::thread::sleep(Duration::from_millis(33));
    }
    recv_until(&link, Duration::from_secs(2), |m| seq_of(m) == Some(5));
    // Other traffic keeps the connection but not the frames: stale after a second.
    write_all(&mut b, &packet(&Msg::Pong(1)));
    wait_state(&link, LinkState::Stale, Duration::from_secs(3));
    assert_eq!(link.state().message(), Some("camera box not responding"));
    // Then nothing at all (a network gone without a word): the link drops the connection
    // and connects again.
    let mut again = accept(&l);
    let mut rest = [0u8; 16];
    b.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    assert_eq!(
        b.read(&mut rest).unwrap_or(0),
        0,
        "the silent one is closed"
    );
    wait_state(&link, LinkState::Connected, Duration::from_secs(3));
    write_all(&mut again, &packet(&frame(6)));
    recv_until(&link, Duration::from_secs(2), |m| seq_of(m) == Some(6));
    assert_eq!(link.counters().reconnects, 1);
}

#[test]
fn a_recording_of_a_tcp_link_replays() {
    let dir = temp_dir("tcp-record");
    let rec = dir.join("stream.trxrec");
    let (l, endpoint) = listener();
    let link = Link::open(
        endpoint,
        LinkConfig {
            record_to: Some(rec.clone()),
            ..quiet()
        },
    )
    .unwrap();
    let mut b = accept(&l);
    wait_state(&link, LinkState::Connected, Duration::from_secs(2));
    for s in 1..=30 {
        write_all(&mut b, &packet(&frame(s)));
    }
    recv_until(&link, Duration::from_secs(2), |m| seq_of(m) == Some(30));
    drop(link);
    let replay = Link::open(
        Endpoint::Replay {
            path: rec.clone(),
            pacing: Pacing::Fast,
        },
        quiet(),
    )
    .unwrap();
    let got = recv_until(&replay, Duration::from_secs(5), |m| seq_of(m) == Some(30));
    assert_eq!(got.len(), 30);
    assert_eq!(host_game::link::link_stats(&rec).unwrap().frames_ok, 30);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_refused_connection_says_what_to_start_and_the_link_keeps_trying() {
    // A port nothing listens on: bound, then let go.
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let out = Command::new(env!("CARGO_BIN_EXE_trax-game"))
        .args([
            "--port",
            &format!("tcp:127.0.0.1:{port}"),
            "--headless",
            "--seconds",
            "1",
            "--seed",
            "1",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains(&format!("127.0.0.1:{port} refused the connection"))
            && err.contains(&format!("traxbox run --sink tcp:0.0.0.0:{port}")),
        "{err}"
    );
    // Said once, not once per attempt.
    assert_eq!(err.matches("refused the connection").count(), 1, "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_bad_tcp_port_names_the_forms() {
    for (port, why) in [
        ("tcp:box.local", "names no port"),
        ("tcp:box.local:huge", "\"huge\", which is not a number"),
        ("tcp:::1:7319", "without brackets"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_trax-game"))
            .args(["--port", port, "--headless", "--seconds", "1"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(
            err.contains(&format!("--port {port:?} ")) && err.contains(why),
            "{port}: {err}"
        );
        assert!(err.contains("tcp:box.local:7319"), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}
