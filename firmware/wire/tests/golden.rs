//! Golden bytes: the exact packets of docs/wire.md. A change here is a protocol change.

mod common;

use trax_wire::*;

fn hex(s: &str) -> std::vec::Vec<u8> {
    s.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect()
}

fn check(m: Msg, packet_hex: &str) {
    let mut buf = [0u8; MAX_PACKET];
    let want = hex(packet_hex);
    assert_eq!(encode(&m, &mut buf).unwrap(), &want[..], "encoding {m:?}");
    assert_eq!(decode(&want), Ok(m));
}

/// The two-tag frame of the worked example in docs/wire.md.
pub fn example_frame() -> Frame {
    let mut f = common::board_frame(2);
    f.seq = 42;
    f.capture_us = 1_000_000;
    f.processing_us = 12_345;
    f.tags[1].state = TagState::Lifted;
    f.tags[1].planar = None;
    f.tags[1].camera = Some(CameraPose {
        rot: [1000, -250, 0],
        t: [-300, 150, 6500],
    });
    f
}

#[test]
fn size_constants_match_the_spec() {
    assert_eq!((MAX_PAYLOAD, MAX_ENCODED, MAX_PACKET), (1270, 1281, 1283));
    assert_eq!(PROTOCOL_VERSION, 2);
    assert_eq!(packet::CRC.checksum(b"123456789"), 0xCBF4_3926);
}

#[test]
fn ping() {
    check(
        Msg::Ping(0x1234_5678),
        "00 0c 02 07 f8 ac d1 91 01 04 97 19 fb 00",
    );
}

#[test]
fn get_config_and_stop() {
    check(Msg::GetConfig, "00 07 02 08 4f f8 34 7d 00");
    check(Msg::Stop, "00 07 02 0b f5 a9 3d e4 00");
}

#[test]
fn log() {
    check(
        Msg::Log(Log::new(LogLevel::Warn, "low light")),
        "00 12 02 04 01 09 6c 6f 77 20 6c 69 67 68 74 62 bc 72 61 00",
    );
}

#[test]
fn set_config_defaults() {
    check(
        Msg::SetConfig(Config::default()),
        "00 14 02 09 01 a0 01 0f 08 0c ac 02 f4 03 01 0a 01 f8 e0 79 46 00",
    );
}

#[test]
fn frame_with_two_tags() {
    let f = example_frame();
    assert_eq!(
        f.tags[0].planar,
        Some(PlanarPose {
            x: 400,
            y: 350,
            theta: -17900
        })
    );
    check(
        Msg::Frame(f),
        "00 0a 02 01 2a c0 84 3d b9 60 02 01 01 09 01 a0 06 bc 05 d7 97 02 05 c8 01 01 02 06 01 \
         d0 0f f3 03 0c d7 04 ac 02 c8 65 c8 cd 2d c5 77 00",
    );
}

/// The Stats example of docs/wire.md section 4.6 (protocol 2: the five limit counters at
/// the end).
#[test]
fn stats_with_limit_counters() {
    check(
        Msg::Stats(Stats {
            fps_centi: 2997,
            frames_dropped: 3,
            link_errors: 0,
            processing_us: 1180,
            latency_us: 1650,
            frames_tags_limit: 0,
            frames_contours_limit: 2,
            frames_points_limit: 0,
            tags_untracked: 5,
            tags_unsent: 200,
        }),
        "00 06 02 03 b5 17 03 05 9c 09 f2 0c 02 02 08 05 c8 01 22 e8 7f 6d 00",
    );
}

/// A version 1 packet (the Ping of the version 1 spec) is a packet of another release:
/// rejected by version, not misread.
#[test]
fn version_1_packets_are_rejected_by_version() {
    let v1 = hex("00 0c 01 07 f8 ac d1 91 01 99 8d f1 ca 00");
    assert_eq!(decode(&v1), Err(DecodeError::UnknownVersion(1)));
}

#[test]
fn log_text_is_cut_at_a_char_boundary() {
    let long = "é".repeat(60); // 120 bytes
    let log = Log::new(LogLevel::Info, &long);
    assert_eq!(log.text.len(), 96);
    assert!(log.text.chars().all(|c| c == 'é'));
}
