//! Shared test data: realistic frames and proptest strategies for every message.
#![allow(dead_code)]
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use heapless::{String, Vec};
use proptest::collection::vec;
use proptest::prelude::*;
use trax_wire::*;

/// A frame of `n` tags lying on a 600 x 400 mm board, one hour after boot.
pub fn board_frame(n: usize) -> Frame {
    let mut tags = Vec::new();
    for i in 0..n {
        let planar = PlanarPose::from_mm_deg(
            40.0 + (i % 4) as f32 * 150.3,
            35.0 + (i / 4) as f32 * 101.7,
            -179.0 + i as f32 * 22.9,
        );
        tags.push(TagEntry {
            id: (i % 13) as u8,
            track: i as u8,
            state: TagState::Seen,
            planar,
            camera: None,
            quality: 200,
            cover: None,
        })
        .unwrap();
    }
    Frame {
        seq: 108_000,
        capture_us: 3_600_000_000,
        processing_us: 14_200,
        tags,
    }
}

fn hstring<const N: usize>() -> impl Strategy<Value = String<N>> {
    // Any Unicode scalar; keep only what fits so the test never fabricates a bad value.
    any::<std::string::String>().prop_map(|s| {
        let mut out = String::new();
        for c in s.chars() {
            if out.push(c).is_err() {
                break;
            }
        }
        out
    })
}

fn planar() -> impl Strategy<Value = PlanarPose> {
    (any::<i16>(), any::<i16>(), -18000i16..=18000).prop_map(|(x, y, theta)| PlanarPose {
        x,
        y,
        theta,
    })
}

fn camera() -> impl Strategy<Value = CameraPose> {
    (
        [-18000i16..=18000, -18000i16..=18000, -18000i16..=18000],
        any::<[i32; 3]>(),
    )
        .prop_map(|(rot, t)| CameraPose { rot, t })
}

/// Any cover that may be sent: corner bits, a share up to 100 %, never a full view.
pub fn cover() -> impl Strategy<Value = Cover> {
    (0u8..=15, 0u8..=100).prop_filter_map("a full view is None", |(h, s)| Cover::new(h, s))
}

fn tag() -> impl Strategy<Value = TagEntry> {
    (
        any::<u8>(),
        any::<u8>(),
        prop_oneof![
            Just(TagState::Seen),
            Just(TagState::Occluded),
            Just(TagState::Lifted),
            Just(TagState::InHand)
        ],
        proptest::option::of(planar()),
        proptest::option::of(camera()),
        any::<u8>(),
        proptest::option::of(cover()),
    )
        .prop_map(
            |(id, track, state, planar, camera, quality, cover)| TagEntry {
                id,
                track,
                state,
                planar,
                camera,
                quality,
                cover,
            },
        )
}

pub fn frame() -> impl Strategy<Value = Frame> {
    (
        any::<u32>(),
        any::<u64>(),
        any::<u32>(),
        vec(tag(), 0..=MAX_TAGS),
    )
        .prop_map(|(seq, capture_us, processing_us, tags)| Frame {
            seq,
            capture_us,
            processing_us,
            tags: Vec::from_slice(&tags).unwrap(),
        })
}

pub fn config() -> impl Strategy<Value = Config> {
    (
        0u8..=1,
        config::WELLNER_WINDOW,
        config::WELLNER_PERCENT,
        config::TILE_SIZE,
        config::MIN_CONTRAST,
        config::MIN_AREA_PX,
        config::MAX_AREA_PERMILLE,
        config::MAX_BIT_ERRORS,
        config::MIN_TAG_CONTRAST,
        any::<bool>(),
    )
        .prop_map(|(t, ww, wp, ts, mc, ma, mx, be, mtc, re)| Config {
            threshold: t,
            wellner_window: ww,
            wellner_percent: wp,
            tile_size: ts,
            min_contrast: mc,
            min_area_px: ma,
            max_area_permille: mx,
            max_bit_errors: be,
            min_tag_contrast: mtc,
            refine_edges: re,
        })
}

fn float() -> impl Strategy<Value = f32> {
    // NaN != NaN would make equality checks meaningless; finite and infinite values only.
    any::<f32>().prop_filter("not NaN", |f| !f.is_nan())
}

fn hello() -> impl Strategy<Value = Hello> {
    (
        any::<u8>(),
        hstring::<MAX_VERSION_LEN>(),
        any::<(u16, u16)>(),
        [float(), float(), float(), float()],
        [float(), float(), float(), float(), float()],
        float(),
        hstring::<MAX_FAMILY_LEN>(),
        vec(any::<u16>(), 0..=MAX_CODES),
    )
        .prop_map(
            |(protocol, firmware, (width, height), k, dist, tag_size_mm, family, codes)| Hello {
                protocol,
                firmware,
                width,
                height,
                fx: k[0],
                fy: k[1],
                cx: k[2],
                cy: k[3],
                dist,
                tag_size_mm,
                family,
                codes: Vec::from_slice(&codes).unwrap(),
            },
        )
}

/// Every message variant with arbitrary valid contents.
pub fn msg() -> impl Strategy<Value = Msg> {
    prop_oneof![
        hello().prop_map(Msg::Hello),
        frame().prop_map(Msg::Frame),
        (camera(), any::<[[i32; 2]; 4]>()).prop_map(|(camera_from_board, corners)| Msg::Board(
            Board {
                camera_from_board,
                corners
            }
        )),
        (
            any::<(u16, u32, u32, u32, u32)>(),
            any::<(u32, u32, u32, u32, u32)>(),
            any::<(u32, u32)>()
        )
            .prop_map(
                |((a, b, c, d, e), (f, g, h, i, j), (k, l))| Msg::Stats(Stats {
                    fps_centi: a,
                    frames_dropped: b,
                    link_errors: c,
                    processing_us: d,
                    latency_us: e,
                    frames_tags_limit: f,
                    frames_contours_limit: g,
                    frames_points_limit: h,
                    tags_untracked: i,
                    tags_unsent: j,
                    previews_dropped: k,
                    previews_abandoned: l,
                })
            ),
        (
            prop_oneof![
                Just(LogLevel::Error),
                Just(LogLevel::Warn),
                Just(LogLevel::Info),
                Just(LogLevel::Debug)
            ],
            hstring::<MAX_LOG_LEN>()
        )
            .prop_map(|(level, text)| Msg::Log(Log { level, text })),
        any::<u32>().prop_map(Msg::Pong),
        config().prop_map(Msg::Config),
        any::<u32>().prop_map(Msg::Ping),
        Just(Msg::GetConfig),
        config().prop_map(Msg::SetConfig),
        Just(Msg::Start),
        Just(Msg::Stop),
        preview_request().prop_map(Msg::PreviewRequest),
        preview_chunk().prop_map(Msg::PreviewChunk),
    ]
}

fn preview_request() -> impl Strategy<Value = PreviewRequest> {
    (
        prop_oneof![
            Just(PreviewRate::Off),
            Just(PreviewRate::Once),
            any::<u32>().prop_map(PreviewRate::EveryMs)
        ],
        prop_oneof![
            Just(PreviewSize::Quarter),
            Just(PreviewSize::Half),
            Just(PreviewSize::Full)
        ],
    )
        .prop_map(|(rate, size)| PreviewRequest { rate, size })
}

/// A chunk with a valid header and arbitrary data.
pub fn preview_chunk() -> impl Strategy<Value = PreviewChunk> {
    (
        any::<u8>(),
        (1u16.., any::<prop::sample::Index>()),
        (1u16.., 1u16..),
        prop_oneof![Just(PreviewCodec::Raw), Just(PreviewCodec::MedRice)],
        any::<u32>(),
        vec(any::<u8>(), 1..=PREVIEW_DATA_MAX),
    )
        .prop_map(
            |(id, (count, index), (width, height), codec, seq, data)| PreviewChunk {
                id,
                index: index.index(usize::from(count)) as u16,
                count,
                width,
                height,
                codec,
                seq,
                data: Vec::from_slice(&data).unwrap(),
            },
        )
}

/// COBS-frames a raw packet (`0x00`, body, `0x00`): an encoder independent of the crate's,
/// so a bug in it cannot hide itself.
pub fn cobs_frame(raw: &[u8]) -> std::vec::Vec<u8> {
    let mut out = std::vec![0u8];
    for block in raw.split(|&b| b == 0) {
        let mut block = block;
        loop {
            let take = block.len().min(254);
            out.push(take as u8 + 1);
            out.extend_from_slice(&block[..take]);
            block = &block[take..];
            if take < 254 {
                break;
            }
        }
    }
    out.push(0);
    out
}

/// The packet on the wire of a hand-made `payload`: this version's byte, the payload, its
/// CRC, framed (for payloads the encoder would never write).
pub fn packet_of_payload(payload: &[u8]) -> std::vec::Vec<u8> {
    let mut raw = std::vec![PROTOCOL_VERSION];
    raw.extend_from_slice(payload);
    raw.extend(packet::CRC.checksum(&raw).to_le_bytes());
    cobs_frame(&raw)
}
