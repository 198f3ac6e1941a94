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
    assert_eq!((MAX_PAYLOAD, MAX_ENCODED, MAX_PACKET), (1366, 1377, 1379));
    assert_eq!(PROTOCOL_VERSION, 5);
    assert_eq!(packet::CRC.checksum(b"123456789"), 0xCBF4_3926);
}

#[test]
fn ping() {
    check(
        Msg::Ping(0x1234_5678),
        "00 0c 05 07 f8 ac d1 91 01 8a a9 be 3e 00",
    );
}

#[test]
fn get_config_and_stop() {
    check(Msg::GetConfig, "00 07 05 08 88 6e 75 32 00");
    check(Msg::Stop, "00 07 05 0b 32 3f 7c ab 00");
}

#[test]
fn log() {
    check(
        Msg::Log(Log::new(LogLevel::Warn, "low light")),
        "00 12 05 04 01 09 6c 6f 77 20 6c 69 67 68 74 3a ba 01 1c 00",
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
        "00 14 05 09 01 a0 01 0f 08 0c ac 02 f4 03 01 0a 01 e2 ef 78 dd 00",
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
        "00 0a 05 01 2a c0 84 3d b9 60 02 01 01 09 01 a0 06 bc 05 d7 97 02 02 c8 04 01 01 02 06 01 \
         d0 0f f3 03 08 d7 04 ac 02 c8 65 c8 05 50 23 91 c0 00",
    );
}

/// The frame of docs/wire.md section 6.1 (protocol 5): tag 3 (track 7) in hand at its last
/// place, and tag 5 (track 8) seen through a cover, its TR corner inferred and 62 % of its
/// outline measured.
#[test]
fn frame_with_an_in_hand_and_a_covered_tag() {
    let mut f = common::board_frame(2);
    f.seq = 43;
    f.capture_us = 1_033_333;
    f.processing_us = 12_000;
    f.tags[0].id = 3;
    f.tags[0].track = 7;
    f.tags[0].state = TagState::InHand;
    f.tags[0].quality = 190;
    f.tags[1].id = 5;
    f.tags[1].track = 8;
    f.tags[1].cover = Cover::new(0b0010, 62);
    assert_eq!(
        f.tags[1].cover,
        Some(Cover {
            hidden_corners: 2,
            outline_seen: 62
        })
    );
    check(
        Msg::Frame(f),
        "00 15 05 01 2b f5 88 3f e0 5d 02 03 07 03 01 a0 06 bc 05 d7 97 02 02 be 03 05 08 09 01 \
         de 1d bc 05 f3 f3 01 09 c8 01 02 3e 55 6c 7a 9f 00",
    );
}

/// The Stats example of docs/wire.md section 4.6 (since protocol 2: the five limit counters
/// at the end; since protocol 4: the two preview counters after them).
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
            previews_dropped: 3,
            previews_abandoned: 1,
        }),
        "00 06 05 03 b5 17 03 05 9c 09 f2 0c 02 02 0a 05 c8 01 03 01 db 3a be f5 00",
    );
}

/// A version 1 packet (the Ping of the version 1 spec) is a packet of another release:
/// rejected by version, not misread.
#[test]
fn version_1_packets_are_rejected_by_version() {
    let v1 = hex("00 0c 01 07 f8 ac d1 91 01 99 8d f1 ca 00");
    assert_eq!(decode(&v1), Err(DecodeError::UnknownVersion(1)));
}

/// The Ping golden packets of protocols 2, 3 and 4: rejected by version, and the message
/// says which side to update.
#[test]
fn older_versions_are_rejected_by_version_with_advice() {
    for (v, packet) in [
        (2, "00 0c 02 07 f8 ac d1 91 01 04 97 19 fb 00"),
        (3, "00 0c 03 07 f8 ac d1 91 01 b0 9c 6e 5d 00"),
        (4, "00 0c 04 07 f8 ac d1 91 01 3e a2 c9 98 00"),
    ] {
        let e = decode(&hex(packet)).unwrap_err();
        assert_eq!(e, DecodeError::UnknownVersion(v));
        assert_eq!(
            e.version_mismatch(Side::Host).unwrap().to_string(),
            format!("box speaks protocol {v}, this host 5: update the box")
        );
        assert_eq!(
            e.to_string(),
            format!(
                "the other side speaks protocol {v}, this side 5: it is older, update the other \
                 side (the camera box or the game) to protocol 5"
            )
        );
    }
    // What a protocol 5 side says about a newer one; a protocol 4 host reading this box's
    // packets says "the other side speaks protocol 5, this side 4: it is newer, update this
    // side (the game or the camera box) to protocol 5" (its own release's text, the same
    // words as this release's).
    let newer = DecodeError::UnknownVersion(6);
    assert_eq!(
        newer.version_mismatch(Side::Box).unwrap().to_string(),
        "host speaks protocol 6, this box 5: update the box"
    );
    assert_eq!(
        newer.to_string(),
        "the other side speaks protocol 6, this side 5: it is newer, update this side (the \
         game or the camera box) to protocol 6"
    );
    let old_host = VersionMismatch {
        this: Side::Host,
        theirs: 5,
        ours: 4,
    };
    assert_eq!(
        old_host.to_string(),
        "box speaks protocol 5, this host 4: update the host"
    );
    assert_eq!(DecodeError::BadCrc.version_mismatch(Side::Host), None);
}

/// Varints must be minimal (docs/wire.md section 4): Ping(1) is `07 01`; the same value in
/// two or three bytes (`07 81 00`, `07 81 80 00`) is over-long, and a u16 of 65536 (`ff ff
/// 04`) overflows. Each has a good CRC and is `Malformed`; 65535 in its 3 bytes is taken.
#[test]
fn over_long_and_overflowing_varints_are_malformed() {
    check(Msg::Ping(1), "00 08 05 07 01 a8 bd cc c1 00");
    for packet in [
        "00 04 05 07 81 05 a1 90 4d 31 00",
        "00 05 05 07 81 80 05 28 a9 61 48 00",
    ] {
        assert_eq!(
            decode(&hex(packet)),
            Err(DecodeError::Malformed),
            "{packet}"
        );
    }
    // A 1 x 1 Raw chunk of preview 1 whose width is 65535: `ff ff 03` is minimal.
    let chunk = PreviewChunk {
        id: 1,
        index: 0,
        count: 1,
        width: u16::MAX,
        height: 1,
        codec: PreviewCodec::Raw,
        seq: 0,
        data: heapless::Vec::from_slice(&[0]).unwrap(),
    };
    check(
        Msg::PreviewChunk(chunk),
        "00 04 05 0d 01 06 01 ff ff 03 01 01 02 01 05 75 19 93 4c 00",
    );
    // The same with `ff ff 04` (65536) is an overflow; `ff ff 83 00` is four bytes for a u16.
    for payload in [
        "0d 01 00 01 ff ff 04 01 00 00 01 00",
        "0d 01 00 01 ff ff 83 00 01 00 00 01 00",
    ] {
        assert_eq!(
            decode(&common::packet_of_payload(&hex(payload))),
            Err(DecodeError::Malformed),
            "{payload}"
        );
    }
}

/// Angles outside their documented ranges are not an error: the decoder takes any i16
/// (docs/wire.md 4.4), and the values read as the same angle (theta 20000 is 200.00 degrees,
/// the heading of -160.00); the box's quantisers never make them.
#[test]
fn out_of_range_angles_decode_as_sent() {
    let mut f = example_frame();
    f.tags[0].planar = Some(PlanarPose {
        x: 0,
        y: 0,
        theta: 20000,
    });
    f.tags[1].camera = Some(CameraPose {
        rot: [i16::MAX, i16::MIN, 0],
        t: [0, 0, 0],
    });
    let mut buf = [0u8; MAX_PACKET];
    let packet = encode(&Msg::Frame(f.clone()), &mut buf).unwrap().to_vec();
    assert_eq!(decode(&packet), Ok(Msg::Frame(f.clone())));
    assert!((f.tags[0].planar.unwrap().deg() - 200.0).abs() < 1e-3);
    // What the box sends for that heading: wrapped into -180..=180.
    assert_eq!(
        PlanarPose::from_mm_deg(0.0, 0.0, 200.0).unwrap().theta,
        -16000
    );
    assert_eq!(
        PlanarPose::from_mm_deg(0.0, 0.0, -180.0).unwrap().theta,
        -18000
    );
    assert_eq!(
        PlanarPose::from_mm_deg(0.0, 0.0, 540.0).unwrap().theta,
        18000
    );
}

/// The stream's end (docs/wire.md section 2): bytes after the last 0x00 are `Truncated` when
/// they could still have been a packet, `TooLong` when they are already more than
/// `MAX_ENCODED`; either way one error, counted once.
#[test]
fn truncated_or_too_long_at_the_end_of_the_stream() {
    let mut d = Decoder::new();
    let mut buf = [0u8; MAX_PACKET];
    let ping = encode(&Msg::Ping(7), &mut buf).unwrap().to_vec();
    // A whole packet, then half of one: the half is Truncated at the end.
    let mut stream = ping.clone();
    stream.extend_from_slice(&ping[..ping.len() / 2]);
    assert_eq!(
        d.feed(&stream).collect::<std::vec::Vec<_>>(),
        std::vec![Ok(Msg::Ping(7))]
    );
    assert_eq!(d.finish(), Some(DecodeError::Truncated));
    assert_eq!(d.finish(), None, "reported once");
    // MAX_ENCODED bytes without a delimiter could still be a packet: Truncated.
    let run = std::vec![1u8; MAX_ENCODED];
    assert_eq!(d.feed(&run).count(), 0);
    assert_eq!(d.finish(), Some(DecodeError::Truncated));
    // One byte more cannot: TooLong, at the end as at a delimiter.
    let run = std::vec![1u8; MAX_ENCODED + 1];
    assert_eq!(d.feed(&run).count(), 0);
    assert_eq!(d.finish(), Some(DecodeError::TooLong));
    assert_eq!(
        d.feed(&[1, 0]).collect::<std::vec::Vec<_>>(),
        std::vec![Err(DecodeError::Truncated)],
        "the decoder starts clean after the end"
    );
    let s = d.stats();
    assert_eq!((s.truncated, s.too_long, s.messages), (3, 1, 1));
}

/// The preview requests of docs/wire.md section 11.1.
#[test]
fn preview_requests() {
    check(
        Msg::PreviewRequest(PreviewRequest {
            rate: PreviewRate::EveryMs(2000),
            size: PreviewSize::Quarter,
        }),
        "00 06 05 0c 02 d0 0f 05 65 3c e7 84 00",
    );
    check(
        Msg::PreviewRequest(PreviewRequest {
            rate: PreviewRate::Once,
            size: PreviewSize::Half,
        }),
        "00 09 05 0c 01 01 9d d7 9c 71 00",
    );
    check(
        Msg::PreviewRequest(PreviewRequest {
            rate: PreviewRate::Off,
            size: PreviewSize::Quarter,
        }),
        "00 03 05 0c 01 05 4a d6 80 1f 00",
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
    let want = "00 04 05 0d 01 15 01 04 02 01 2a 0a ec 82 02 3f ff e7 bf ff e6 c0 83 b4 e9 9b 00";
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
    let want = "00 06 05 0e 07 01 41 01 04 e0 01 e0 01 01 01 01 01 01 01 01 01 01 01 01 01 03 e8 \
                07 03 01 01 03 0f 01 07 02 02 67 92 31 1f 00";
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

/// The numbers in Setup sentences (docs/wire.md 11.8) are rounded in integers, halves up:
/// blur to 0.1 px, the white share to 1 %; without a paper level OverExposed leaves its
/// clause out.
#[test]
fn setup_sentences_round_halves_up_and_drop_a_missing_paper_level() {
    let focus = |c: u16| SetupProblem::OutOfFocus { blur_centi_px: c }.to_string();
    for (centi, px) in [
        (225, "2.3"),
        (265, "2.7"),
        (234, "2.3"),
        (5, "0.1"),
        (999, "10.0"),
    ] {
        assert!(
            focus(centi).contains(&format!("blurred by {px} px, sharp is under 1.8)")),
            "{centi}: {}",
            focus(centi)
        );
    }
    let over = |w: u16, paper| {
        SetupProblem::OverExposed {
            clipped_white_permille: w,
            paper,
        }
        .to_string()
    };
    assert_eq!(
        over(785, Some(255)),
        "the picture is over-exposed (79 % of it is pure white, the tags' paper reads 255 of \
         255): lower the exposure (`[camera] exposure` in the profile), or move the lamp so it \
         does not shine on the table from above"
    );
    assert_eq!(
        over(775, None),
        "the picture is over-exposed (78 % of it is pure white): lower the exposure (`[camera] \
         exposure` in the profile), or move the lamp so it does not shine on the table from \
         above"
    );
    assert!(over(4, None).contains("(0 % of it"));
    assert!(over(5, None).contains("(1 % of it"));
}

/// A Raw stream must hold exactly width x height bytes (docs/wire.md 11.4): one byte too many
/// is `Corrupt` at the chunk that brings it, one too few at the last chunk.
#[test]
fn a_raw_stream_of_the_wrong_length_is_corrupt() {
    let chunk = |index: u16, count: u16, data: &[u8]| PreviewChunk {
        id: 3,
        index,
        count,
        width: 10,
        height: 10,
        codec: PreviewCodec::Raw,
        seq: 9,
        data: heapless::Vec::from_slice(data).unwrap(),
    };
    let mut a = PreviewAssembler::new([0u8; 100]);
    // 96 + 4 bytes: exact.
    assert!(a.push(&chunk(0, 2, &[7; 96])).is_ok());
    assert!(matches!(
        a.push(&chunk(1, 2, &[7; 4])),
        Ok(Progress::Complete(_))
    ));
    // 96 + 5 bytes: one too many.
    assert!(a.push(&chunk(0, 2, &[7; 96])).is_ok());
    assert_eq!(
        a.push(&chunk(1, 2, &[7; 5])),
        Err(PreviewError::Corrupt { id: 3 })
    );
    // 96 + 96 with count 3: past 100 bytes already at chunk 1, before the last.
    assert!(a.push(&chunk(0, 3, &[7; 96])).is_ok());
    assert_eq!(
        a.push(&chunk(1, 3, &[7; 96])),
        Err(PreviewError::Corrupt { id: 3 })
    );
    // 96 + 3 bytes: one too few, found at the last chunk.
    assert!(a.push(&chunk(0, 2, &[7; 96])).is_ok());
    assert_eq!(
        a.push(&chunk(1, 2, &[7; 3])),
        Err(PreviewError::Corrupt { id: 3 })
    );
    assert_eq!(a.image(), None);
}

/// Chunk indices count from 0 (docs/wire.md 11.2, 11.7): "chunk 5" of a 94-chunk preview is
/// the sixth, and a stream that ends inside a preview loses it with the next index missing.
#[test]
fn chunk_numbers_count_from_zero_and_the_stream_end_loses_a_partial_preview() {
    let img: std::vec::Vec<u8> = (0..160 * 120).map(|i| (i * 13 % 251) as u8).collect();
    let mut enc = PreviewEncoder::new(img, 160, 120, 7, 40).unwrap();
    let chunks: std::vec::Vec<PreviewChunk> = core::iter::from_fn(|| enc.next_chunk()).collect();
    let count = chunks.len() as u16;
    assert_eq!(chunks[0].index, 0);
    assert_eq!(chunks[chunks.len() - 1].index, count - 1);
    let mut a = PreviewAssembler::new(std::vec![0u8; 160 * 120]);
    // Chunks 0..=4 arrive (five chunks), chunk 5 does not.
    for c in &chunks[..5] {
        assert!(matches!(a.push(c), Ok(Progress::Pending { .. })));
    }
    let e = a.push(&chunks[6]).unwrap_err();
    assert_eq!(
        e,
        PreviewError::Incomplete {
            id: 7,
            missing: 5,
            count
        }
    );
    assert_eq!(
        e.to_string(),
        format!(
            "preview 7 is incomplete (chunk 5 of chunks 0..={} did not arrive): dropped, \
             waiting for the next preview",
            count - 1
        )
    );
    // The stream ends after chunk 9 of the next preview: it is lost with chunk 10 missing,
    // and nothing of it is shown.
    for c in &chunks[..10] {
        let mut c = c.clone();
        c.id = 8;
        assert!(a.push(&c).is_ok());
    }
    assert_eq!(
        a.finish(),
        Some(PreviewError::Incomplete {
            id: 8,
            missing: 10,
            count
        })
    );
    assert_eq!(a.image(), None);
    assert_eq!(a.finish(), None, "reported once");
}
