//! Golden bytes: the exact packets of docs/wire.md. A change here is a protocol change.
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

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
    assert_eq!(PROTOCOL_VERSION, 3);
    assert_eq!(packet::CRC.checksum(b"123456789"), 0xCBF4_3926);
}

#[test]
fn ping() {
    check(
        Msg::Ping(0x1234_5678),
        "00 0c 03 07 f8 ac d1 91 01 b0 9c 6e 5d 00",
    );
}

#[test]
fn get_config_and_stop() {
    check(Msg::GetConfig, "00 07 03 08 0e c9 2f 64 00");
    check(Msg::Stop, "00 07 03 0b b4 98 26 fd 00");
}

#[test]
fn log() {
    check(
        Msg::Log(Log::new(LogLevel::Warn, "low light")),
        "00 12 03 04 01 09 6c 6f 77 20 6c 69 67 68 74 e7 65 e4 bc 00",
    );
}

#[test]
fn set_config_example() {
    // The spec's example: the tracker's defaults with `min_area_px` 300.
    check(
        Msg::SetConfig(Config {
            min_area_px: 300,
            ..Config::default()
        }),
        "00 14 03 09 01 a0 01 0f 08 0c ac 02 f4 03 01 0a 01 10 3b 82 ff 00",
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
        "00 0a 03 01 2a c0 84 3d b9 60 02 01 01 09 01 a0 06 bc 05 d7 97 02 05 c8 01 01 02 06 01 \
         d0 0f f3 03 0c d7 04 ac 02 c8 65 c8 64 26 4c 39 00",
    );
}

/// The Stats example of docs/wire.md section 4.6 (since protocol 2: the five limit counters
/// at the end).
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
        "00 06 03 03 b5 17 03 05 9c 09 f2 0c 02 02 08 05 c8 01 b3 79 17 c3 00",
    );
}

/// A version 1 packet (the Ping of the version 1 spec) is a packet of another release:
/// rejected by version, not misread.
#[test]
fn version_1_packets_are_rejected_by_version() {
    let v1 = hex("00 0c 01 07 f8 ac d1 91 01 99 8d f1 ca 00");
    assert_eq!(decode(&v1), Err(DecodeError::UnknownVersion(1)));
}

/// The Ping golden packet of protocol 2: rejected by version, and the message says which
/// side to update.
#[test]
fn version_2_packets_are_rejected_by_version_with_advice() {
    let v2 = hex("00 0c 02 07 f8 ac d1 91 01 04 97 19 fb 00");
    let e = decode(&v2).unwrap_err();
    assert_eq!(e, DecodeError::UnknownVersion(2));
    assert_eq!(
        e.version_mismatch(Side::Host).unwrap().to_string(),
        "box speaks protocol 2, this host 3: update the box"
    );
    assert_eq!(
        e.to_string(),
        "the other side speaks protocol 2, this side 3: it is older, update the other side \
         (the camera box or the game) to protocol 3"
    );
    // What a protocol 3 side says about a newer one; a protocol 2 host reading this box's
    // packets says "protocol version 3, expected 2" (its own release's text).
    let newer = DecodeError::UnknownVersion(4);
    assert_eq!(
        newer.version_mismatch(Side::Box).unwrap().to_string(),
        "host speaks protocol 4, this box 3: update the box"
    );
    assert!(newer.to_string().contains("it is newer, update this side"));
    let old_host = VersionMismatch {
        this: Side::Host,
        theirs: 3,
        ours: 2,
    };
    assert_eq!(
        old_host.to_string(),
        "box speaks protocol 3, this host 2: update the host"
    );
    assert_eq!(DecodeError::BadCrc.version_mismatch(Side::Host), None);
}

/// The preview requests of docs/wire.md section 11.1.
#[test]
fn preview_requests() {
    check(
        Msg::PreviewRequest(PreviewRequest {
            rate: PreviewRate::EveryMs(2000),
            size: PreviewSize::Quarter,
        }),
        "00 06 03 0c 02 d0 0f 05 78 df be 52 00",
    );
    check(
        Msg::PreviewRequest(PreviewRequest {
            rate: PreviewRate::Once,
            size: PreviewSize::Half,
        }),
        "00 09 03 0c 01 01 41 88 f7 54 00",
    );
    check(
        Msg::PreviewRequest(PreviewRequest {
            rate: PreviewRate::Off,
            size: PreviewSize::Quarter,
        }),
        "00 03 03 0c 01 05 96 89 eb 3a 00",
    );
}

/// The 4 x 2 preview of the codec example in docs/wire.md section 11.6, one chunk.
#[test]
fn preview_chunk_of_a_4_by_2_image() {
    let pixels = [120u8, 122, 121, 121, 119, 121, 200, 122];
    // So small an image is shorter raw (8 bytes): MedRice is forced for the example.
    let mut enc =
        PreviewEncoder::with_codec(pixels, 4, 2, 1, 42, Some(PreviewCodec::MedRice)).unwrap();
    assert_eq!(
        (enc.codec(), enc.count(), enc.stream_len()),
        (PreviewCodec::MedRice, 1, 10)
    );
    let chunk = enc.next_chunk().unwrap();
    assert_eq!(chunk.data[..], hex("ec 82 02 3f ff e7 bf ff e6 c0")[..]);
    let want = "00 04 03 0d 01 15 01 04 02 01 2a 0a ec 82 02 3f ff e7 bf ff e6 c0 56 29 ca 1f 00";
    check(Msg::PreviewChunk(chunk.clone()), want);
    let mut a = PreviewAssembler::new([0u8; 8]);
    let Ok(Progress::Complete(img)) = a.push(&chunk) else {
        panic!("the one chunk completes the preview");
    };
    assert_eq!((img.id, img.seq, img.width, img.height), (1, 42, 4, 2));
    assert_eq!(img.pixels, pixels);
}

#[test]
fn log_text_is_cut_at_a_char_boundary() {
    let long = "é".repeat(60); // 120 bytes
    let log = Log::new(LogLevel::Info, &long);
    assert_eq!(log.text.len(), 96);
    assert!(log.text.chars().all(|c| c == 'é'));
}

/// The Setup of docs/wire.md section 11.8: the lower-right board tag missing.
#[test]
fn setup_with_a_missing_board_tag() {
    let mut histogram_permille = [0u16; 16];
    histogram_permille[14] = 1000;
    let mut problems = heapless::Vec::new();
    problems
        .push(SetupProblem::BoardTagMissing {
            corner: BoardCorner::LowerRight,
            id: 2,
        })
        .unwrap();
    let setup = Setup {
        seq: 7,
        blur_centi_px: Some(65),
        clipped_white_permille: 0,
        clipped_black_permille: 0,
        p99: 224,
        paper: Some(224),
        histogram_permille,
        board_seen: [true, true, false],
        tags_seen: 15,
        problems,
    };
    let want = "00 06 03 0e 07 01 41 01 04 e0 01 e0 01 01 01 01 01 01 01 01 01 01 01 01 01 03 e8 \
                07 03 01 01 03 0f 01 07 02 02 14 e8 e6 d3 00";
    check(Msg::Setup(setup.clone()), want);
    assert!(setup.problems[0]
        .to_string()
        .starts_with("the lower-right board tag (ID 2) is not in view: move the camera"));
}

/// The largest Setup (every option set, every problem slot used) fits one packet with room
/// to spare, and fits the link budget's chunk allowance.
#[test]
fn the_largest_setup_fits_a_preview_chunks_budget() {
    let mut problems = heapless::Vec::new();
    for _ in 0..MAX_SETUP_PROBLEMS {
        problems
            .push(SetupProblem::OverExposed {
                clipped_white_permille: 1000,
                paper: Some(255),
            })
            .unwrap();
    }
    let setup = Setup {
        seq: u32::MAX,
        blur_centi_px: Some(u16::MAX),
        clipped_white_permille: 1000,
        clipped_black_permille: 1000,
        p99: 255,
        paper: Some(255),
        histogram_permille: [1000; 16],
        board_seen: [true; 3],
        tags_seen: u16::MAX,
        problems,
    };
    let mut buf = [0u8; MAX_PACKET];
    let n = encode(&Msg::Setup(setup), &mut buf).unwrap().len();
    println!("largest Setup packet: {n} bytes");
    assert!(n <= PREVIEW_PACKET_MAX, "{n} bytes");
}
