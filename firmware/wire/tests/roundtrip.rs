//! Property tests: every message survives encode -> decode; arbitrary bytes never panic the
//! decoder and never produce a message nobody sent.

mod common;

use proptest::prelude::*;
use trax_wire::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn every_message_round_trips(m in common::msg()) {
        let mut buf = [0u8; MAX_PACKET];
        let packet = encode(&m, &mut buf).unwrap();
        prop_assert!(packet.len() <= MAX_PACKET);
        prop_assert_eq!(packet[0], 0);
        prop_assert_eq!(packet[packet.len() - 1], 0);
        prop_assert!(!packet[1..packet.len() - 1].contains(&0));
        prop_assert_eq!(decode(packet).unwrap(), m.clone());

        // The streaming decoder, fed in chunks of every size, agrees.
        for chunk in [1usize, 3, 64, MAX_PACKET] {
            let mut d = Decoder::new();
            let mut got = std::vec::Vec::new();
            for c in packet.chunks(chunk) {
                got.extend(d.feed(c));
            }
            prop_assert_eq!(got, vec![Ok(m.clone())]);
            prop_assert_eq!(d.stats().messages, 1);
        }
    }

    #[test]
    fn sequences_of_messages_decode_in_order(ms in proptest::collection::vec(common::msg(), 1..6)) {
        let mut stream = std::vec::Vec::new();
        let mut buf = [0u8; MAX_PACKET];
        for m in &ms {
            stream.extend_from_slice(encode(m, &mut buf).unwrap());
        }
        let mut d = Decoder::new();
        let got: std::vec::Vec<_> = d.feed(&stream).collect();
        prop_assert_eq!(got, ms.into_iter().map(Ok).collect::<std::vec::Vec<_>>());
    }

    #[test]
    fn arbitrary_bytes_never_yield_a_message(bytes in proptest::collection::vec(any::<u8>(), 0..4096)) {
        // With CRC-32 a random packet passes with probability 2^-32; a hit here means the
        // checks in front of postcard are broken.
        let mut d = Decoder::new();
        for r in d.feed(&bytes) {
            prop_assert!(r.is_err(), "accepted {:?}", r);
        }
        let _ = d.finish();
        prop_assert_eq!(d.stats().messages, 0);
        prop_assert_eq!(d.stats().bytes, bytes.len() as u64);
    }

    #[test]
    fn damaged_stream_yields_only_sent_messages(
        ms in proptest::collection::vec(common::msg(), 1..8),
        flips in proptest::collection::vec((any::<prop::sample::Index>(), 0u8..8), 0..6),
        garbage in proptest::collection::vec(any::<u8>(), 0..300),
        cut in any::<prop::sample::Index>(),
    ) {
        let mut stream = std::vec::Vec::new();
        let mut buf = [0u8; MAX_PACKET];
        for m in &ms {
            stream.extend_from_slice(encode(m, &mut buf).unwrap());
        }
        for (i, bit) in &flips {
            let at = i.index(stream.len());
            stream[at] ^= 1 << bit;
        }
        let at = cut.index(stream.len());
        let tail = stream.split_off(at);
        stream.extend_from_slice(&garbage);
        stream.extend_from_slice(&tail);
        let mut d = Decoder::new();
        for m in d.feed(&stream).flatten() {
            prop_assert!(ms.contains(&m), "accepted a message never sent: {:?}", m);
        }
    }

    #[test]
    fn out_of_range_config_is_refused_both_ways(mut c in common::config(), tile in 65u16..) {
        c.tile_size = tile;
        let mut buf = [0u8; MAX_PACKET];
        prop_assert_eq!(
            encode(&Msg::SetConfig(c), &mut buf),
            Err(EncodeError::BadConfig(ConfigError::TileSize))
        );
    }
}

#[test]
fn out_of_range_config_on_the_wire_is_bad_config() {
    // Build a valid packet, then patch the tile size and fix up the CRC as a buggy host would.
    let c = Config {
        tile_size: 200,
        ..Config::default()
    };
    let mut raw = std::vec![PROTOCOL_VERSION];
    raw.extend(postcard::to_allocvec(&Msg::SetConfig(c)).unwrap());
    raw.extend(packet::CRC.checksum(&raw).to_le_bytes());
    let packet = common::cobs_frame(&raw);
    assert_eq!(
        decode(&packet),
        Err(DecodeError::BadConfig(ConfigError::TileSize))
    );
}

#[test]
fn other_version_is_unknown_version() {
    for v in [1u8, 2, 3, 4, 6] {
        let mut raw = std::vec![v];
        raw.extend(postcard::to_allocvec(&Msg::Ping(7)).unwrap());
        raw.extend(packet::CRC.checksum(&raw).to_le_bytes());
        assert_eq!(
            decode(&common::cobs_frame(&raw)),
            Err(DecodeError::UnknownVersion(v))
        );
    }
}

#[test]
fn a_version_1_stats_payload_is_truncated_in_version_2() {
    // Version 1 Stats stopped after latency_us: read as version 2 it ends inside a field.
    let mut raw = std::vec![
        PROTOCOL_VERSION,
        3,
        0xb5,
        0x17,
        3,
        0,
        0x9c,
        0x09,
        0xf2,
        0x0c
    ];
    raw.extend(packet::CRC.checksum(&raw).to_le_bytes());
    assert_eq!(
        decode(&common::cobs_frame(&raw)),
        Err(DecodeError::Truncated)
    );
}

#[test]
fn a_version_3_stats_payload_is_truncated_in_version_4() {
    // Version 3 Stats stopped after tags_unsent: read as version 4 it ends inside a field.
    let mut raw = std::vec![PROTOCOL_VERSION];
    raw.extend([
        3, 0xb5, 0x17, 3, 0, 0x9c, 0x09, 0xf2, 0x0c, 0, 2, 0, 5, 0xc8, 0x01,
    ]);
    raw.extend(packet::CRC.checksum(&raw).to_le_bytes());
    assert_eq!(
        decode(&common::cobs_frame(&raw)),
        Err(DecodeError::Truncated)
    );
}

#[test]
fn a_version_4_frame_payload_is_truncated_in_version_5() {
    // A version 4 TagEntry stopped after quality: read as version 5 the one-tag Frame ends
    // where the cover should be.
    let mut f = common::board_frame(1);
    f.tags[0].cover = None;
    let v5 = postcard::to_allocvec(&Msg::Frame(f)).unwrap();
    assert_eq!(v5.last(), Some(&0), "a full view's cover is one 00 byte");
    let mut raw = std::vec![PROTOCOL_VERSION];
    raw.extend(&v5[..v5.len() - 1]);
    raw.extend(packet::CRC.checksum(&raw).to_le_bytes());
    assert_eq!(
        decode(&common::cobs_frame(&raw)),
        Err(DecodeError::Truncated)
    );
}

/// The tag states' wire values (docs/wire.md 4.4): InHand is appended, so the codes of
/// versions 1 to 4 keep their values, and the next value is `Malformed`.
#[test]
fn tag_states_keep_their_codes_and_in_hand_is_3() {
    let mut f = common::board_frame(1);
    for (state, code) in [
        (TagState::Seen, 0u8),
        (TagState::Occluded, 1),
        (TagState::Lifted, 2),
        (TagState::InHand, 3),
    ] {
        f.tags[0].state = state;
        let payload = postcard::to_allocvec(&Msg::Frame(f.clone())).unwrap();
        // Msg index, seq (3 bytes), capture_us (5), processing_us (2), length, id, track.
        assert_eq!(payload[14], code, "{state:?}");
    }
    let mut payload = postcard::to_allocvec(&Msg::Frame(f)).unwrap();
    payload[14] = 4;
    assert_eq!(
        decode(&common::packet_of_payload(&payload)),
        Err(DecodeError::Malformed)
    );
}

/// A cover must name corners only, a share of at most 100 %, and not a full view (that is
/// `None`): the encoder refuses anything else, and a receiver takes it as `Malformed`.
#[test]
fn covers_out_of_range_are_refused_both_ways() {
    assert_eq!(Cover::new(0, 100), None);
    assert_eq!(Cover::new(0, 250), None);
    assert_eq!(
        Cover::new(0xF1, 101),
        Some(Cover {
            hidden_corners: 1,
            outline_seen: 100
        })
    );
    assert_eq!(Cover::new(0b1001, 40).unwrap().hidden_count(), 2);
    let mut buf = [0u8; MAX_PACKET];
    let mut f = common::board_frame(2);
    for bad in [
        Cover {
            hidden_corners: 0x10,
            outline_seen: 50,
        },
        Cover {
            hidden_corners: 1,
            outline_seen: 101,
        },
        Cover {
            hidden_corners: 0,
            outline_seen: 100,
        },
    ] {
        assert!(!bad.is_valid(), "{bad:?}");
        f.tags[1].cover = Some(bad);
        assert_eq!(
            encode(&Msg::Frame(f.clone()), &mut buf),
            Err(EncodeError::BadCover),
            "{bad:?}"
        );
        // As a buggy sender would put it on the wire, with a good CRC.
        let payload = postcard::to_allocvec(&Msg::Frame(f.clone())).unwrap();
        assert_eq!(
            decode(&common::packet_of_payload(&payload)),
            Err(DecodeError::Malformed),
            "{bad:?}"
        );
    }
    f.tags[1].cover = Cover::new(0b0100, 0);
    let p = encode(&Msg::Frame(f.clone()), &mut buf).unwrap().to_vec();
    assert_eq!(decode(&p), Ok(Msg::Frame(f)));
}

#[test]
fn trailing_payload_bytes_are_malformed() {
    let mut raw = std::vec![PROTOCOL_VERSION];
    raw.extend(postcard::to_allocvec(&Msg::Ping(7)).unwrap());
    raw.push(0x55);
    raw.extend(packet::CRC.checksum(&raw).to_le_bytes());
    assert_eq!(
        decode(&common::cobs_frame(&raw)),
        Err(DecodeError::Malformed)
    );
}

#[test]
fn unknown_message_tag_is_malformed_and_short_packet_truncated() {
    let mut raw = std::vec![PROTOCOL_VERSION, 15];
    raw.extend(packet::CRC.checksum(&raw).to_le_bytes());
    assert_eq!(
        decode(&common::cobs_frame(&raw)),
        Err(DecodeError::Malformed)
    );
    // Frame tag with nothing after it: the payload ends inside the first field.
    let mut raw = std::vec![PROTOCOL_VERSION, 1];
    raw.extend(packet::CRC.checksum(&raw).to_le_bytes());
    assert_eq!(
        decode(&common::cobs_frame(&raw)),
        Err(DecodeError::Truncated)
    );
    assert_eq!(decode(&[0, 3, 1, 2, 0]), Err(DecodeError::Truncated));
}

#[test]
fn overlong_run_is_too_long_once_then_resyncs() {
    let mut stream = std::vec![0x41u8; MAX_PACKET * 2];
    stream.push(0);
    let mut buf = [0u8; MAX_PACKET];
    stream.extend_from_slice(encode(&Msg::Ping(9), &mut buf).unwrap());
    let mut d = Decoder::new();
    let got: std::vec::Vec<_> = d.feed(&stream).collect();
    assert_eq!(got, std::vec![Err(DecodeError::TooLong), Ok(Msg::Ping(9))]);
    assert_eq!(d.stats().too_long, 1);
}

#[test]
fn partial_packet_at_end_is_truncated_by_finish() {
    let mut buf = [0u8; MAX_PACKET];
    let p = encode(&Msg::Ping(9), &mut buf).unwrap();
    let mut d = Decoder::new();
    assert_eq!(d.feed(&p[..p.len() - 2]).count(), 0);
    assert_eq!(d.finish(), Some(DecodeError::Truncated));
    assert_eq!(d.stats().truncated, 1);
    assert_eq!(d.finish(), None);
}

#[test]
fn worst_case_messages_fit_max_packet() {
    let tag = TagEntry {
        id: 255,
        track: 255,
        state: TagState::Lifted,
        planar: Some(PlanarPose {
            x: i16::MIN,
            y: i16::MIN,
            theta: -18000,
        }),
        camera: Some(CameraPose {
            rot: [i16::MIN; 3],
            t: [i32::MIN; 3],
        }),
        quality: 255,
        cover: Cover::new(0x0F, 0),
    };
    let frame = Frame {
        seq: u32::MAX,
        capture_us: u64::MAX,
        processing_us: u32::MAX,
        tags: heapless::Vec::from_slice(&[tag; MAX_TAGS]).unwrap(),
    };
    let payload = postcard::to_allocvec(&Msg::Frame(frame.clone())).unwrap();
    // The bound is tight: the worst frame is exactly MAX_PAYLOAD.
    assert_eq!(payload.len(), MAX_PAYLOAD);
    let mut buf = [0u8; MAX_PACKET];
    let p = encode(&Msg::Frame(frame.clone()), &mut buf).unwrap();
    assert!(p.len() <= MAX_PACKET, "{} > {}", p.len(), MAX_PACKET);
    assert_eq!(decode(p), Ok(Msg::Frame(frame)));
    assert_eq!(
        encode(&Msg::Ping(1), &mut [0u8; 4]),
        Err(EncodeError::BufferTooSmall)
    );
}

#[test]
fn quantisation_rounds_to_the_stated_steps() {
    let p = PlanarPose::from_mm_deg(123.449, -0.05, 359.996).unwrap();
    assert_eq!((p.x, p.y, p.theta), (1234, -1, 0));
    let p = PlanarPose::from_mm_deg(3276.7, -3276.8, -190.0).unwrap();
    assert_eq!((p.x, p.y, p.theta), (32767, -32768, 17000));
    assert_eq!(PlanarPose::from_mm_deg(3300.0, 0.0, 0.0), None);
    assert_eq!(PlanarPose::from_mm_deg(f32::NAN, 0.0, 0.0), None);
    let c = CameraPose::from_rotvec_mm([0.01, -3.0, 0.0], [10.04, -20.06, 1500.0]).unwrap();
    assert_eq!(c.rot, [57, -17189, 0]);
    assert_eq!(c.t, [100, -201, 15000]);
    let back = c.rotvec_rad();
    assert!((back[1] + 3.0).abs() < 0.0001 * 3.0, "{back:?}");
}
