//! Camera previews end to end: a simulator frame -> downscale -> encoder -> packets ->
//! streaming decoder -> assembler -> the same pixels, with the chunk budget and the losses.
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

#[path = "../../firmware/wire/tests/common/mod.rs"]
mod common;

use proptest::prelude::*;
use trax_sim::{Renderer, Scenario, Scene};
use trax_wire::preview::{FRAME_16_TAGS_MAX, UART_BYTES_PER_FRAME};
use trax_wire::*;

/// A 640 x 480 simulator frame of the default board with its tags (indirect light, noise).
fn sim_frame(scenario: Scenario, seed: u64) -> std::vec::Vec<u8> {
    let mut r = Renderer::new(640, 480).unwrap();
    r.render(&Scene::board_default(scenario), seed).unwrap();
    r.pixels().to_vec()
}

fn shrink(frame: &[u8], size: PreviewSize) -> (std::vec::Vec<u8>, u16, u16) {
    let (w, h) = size.dims(640, 480);
    let mut out = std::vec![0u8; w * h];
    let dims = downscale(frame, 640, 480, 640, 1, size, &mut out).unwrap();
    assert_eq!(dims, (w as u16, h as u16));
    (out, dims.0, dims.1)
}

/// All packets of one preview, in order.
fn packets(enc: &mut PreviewEncoder<std::vec::Vec<u8>>) -> std::vec::Vec<std::vec::Vec<u8>> {
    let mut out = std::vec::Vec::new();
    let mut buf = [0u8; PREVIEW_PACKET_MAX];
    while let Some(p) = enc.next_packet(&mut buf).unwrap() {
        out.push(p.to_vec());
    }
    out
}

/// Feeds packets through a streaming decoder into an assembler; returns the image of the
/// first complete preview and every assembler error.
fn assemble(
    stream: &[u8],
    capacity: usize,
) -> (Option<std::vec::Vec<u8>>, std::vec::Vec<PreviewError>) {
    let mut d = Decoder::new();
    let mut a = PreviewAssembler::new(std::vec![0u8; capacity]);
    let (mut image, mut errors) = (None, std::vec::Vec::new());
    for m in d.feed(stream) {
        if let Ok(Msg::PreviewChunk(c)) = m {
            match a.push(&c) {
                Ok(Progress::Complete(img)) if image.is_none() => image = Some(img.pixels.to_vec()),
                Ok(_) => {}
                Err(e) => errors.push(e),
            }
        }
    }
    errors.extend(a.finish());
    (image, errors)
}

fn psnr_db(a: &[u8], b: &[u8]) -> f64 {
    let mse = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2))
        .sum::<f64>()
        / a.len() as f64;
    10.0 * (255.0f64 * 255.0 / mse).log10()
}

#[test]
fn sim_frames_round_trip_bit_exact_within_the_bit_budget() {
    for (scenario, seed) in [(Scenario::Indirect, 1), (Scenario::Dim, 2)] {
        let frame = sim_frame(scenario, seed);
        // Measured 3.65-3.74 (160 x 120) and 3.48-4.31 (320 x 240): the table's texture and
        // the sensor noise, which no lossless code can drop, set the floor (docs/wire.md 11.4).
        for (size, bound_bpp) in [(PreviewSize::Quarter, 4.0), (PreviewSize::Half, 4.5)] {
            let (small, w, h) = shrink(&frame, size);
            if let Ok(dir) = std::env::var("PREVIEW_DUMP") {
                // For checking an outside decoder: the preview and its packets.
                std::fs::write(format!("{dir}/{scenario:?}_{w}x{h}.gray"), &small).unwrap();
                let mut enc = PreviewEncoder::new(small.clone(), w, h, 7, 108_000).unwrap();
                let stream = packets(&mut enc).concat();
                std::fs::write(format!("{dir}/{scenario:?}_{w}x{h}.wire"), stream).unwrap();
            }
            let mut enc = PreviewEncoder::new(small.clone(), w, h, 7, 108_000).unwrap();
            assert_eq!(enc.codec(), PreviewCodec::MedRice);
            let bpp = enc.bits_per_pixel();
            let ps = packets(&mut enc);
            println!(
                "{scenario:?} {w}x{h}: {bpp:.2} bits/pixel, {} bytes in {} chunks, \
                 {} bytes on the wire, {:.1} s at one chunk per frame over 115200 baud",
                enc.stream_len(),
                ps.len(),
                ps.iter().map(|p| p.len()).sum::<usize>(),
                ps.len() as f64 / 30.0,
            );
            assert!(bpp < bound_bpp, "{bpp} bits/pixel");
            assert!(
                bpp > 1.0,
                "{bpp} bits/pixel: the frame is not what the test thinks"
            );
            assert_eq!(ps.len(), usize::from(enc.count()));
            assert_eq!(ps.len(), enc.stream_len().div_ceil(PREVIEW_DATA_MAX));
            for p in &ps {
                assert!(p.len() <= PREVIEW_PACKET_MAX, "{} bytes", p.len());
            }
            let (image, errors) = assemble(&ps.concat(), 640 * 480);
            assert_eq!(errors, []);
            let image = image.unwrap();
            assert!(image == small, "decoded preview differs");
            assert_eq!(psnr_db(&image, &small), f64::INFINITY);
        }
    }
}

#[test]
fn chunks_are_full_but_the_last_and_carry_the_header() {
    let (small, w, h) = shrink(&sim_frame(Scenario::Indirect, 3), PreviewSize::Quarter);
    let mut enc = PreviewEncoder::new(small, w, h, 200, 4242).unwrap();
    let count = enc.count();
    let mut total = 0;
    let mut i = 0;
    while let Some(c) = enc.next_chunk() {
        assert_eq!((c.id, c.index, c.count, c.seq), (200, i, count, 4242));
        assert_eq!((c.width, c.height), (160, 120));
        if i + 1 < count {
            assert_eq!(c.data.len(), PREVIEW_DATA_MAX);
        }
        assert!(!c.data.is_empty());
        total += c.data.len();
        i += 1;
    }
    assert_eq!((i, total), (count, enc.stream_len()));
    assert!(enc.is_done());
}

#[test]
fn a_chunk_fits_beside_a_16_tag_frame_in_one_uart_frame_period() {
    assert_eq!(PREVIEW_PACKET_MAX, 125);
    assert_eq!(UART_BYTES_PER_FRAME, 115_200 / 10 / 30);
    let mut buf = [0u8; MAX_PACKET];
    let frame = encode(&Msg::Frame(common::board_frame(16)), &mut buf)
        .unwrap()
        .len();
    assert!(frame <= FRAME_16_TAGS_MAX);
    // The longest chunk: every varint at its longest, a full data block with no zero byte.
    let chunk = PreviewChunk {
        id: 255,
        index: u16::MAX - 1,
        count: u16::MAX,
        width: u16::MAX,
        height: u16::MAX,
        codec: PreviewCodec::MedRice,
        seq: u32::MAX,
        data: heapless::Vec::from_slice(&[0xA5; PREVIEW_DATA_MAX]).unwrap(),
    };
    let longest = encode(&Msg::PreviewChunk(chunk), &mut buf).unwrap().len();
    assert_eq!(longest, PREVIEW_PACKET_MAX);
    assert!(
        frame + longest <= UART_BYTES_PER_FRAME,
        "{frame} + {longest}"
    );
}

#[test]
fn a_dropped_chunk_loses_that_preview_only() {
    let frame = sim_frame(Scenario::Indirect, 4);
    let (small, w, h) = shrink(&frame, PreviewSize::Quarter);
    let first = packets(&mut PreviewEncoder::new(small.clone(), w, h, 1, 10).unwrap());
    let second = packets(&mut PreviewEncoder::new(small.clone(), w, h, 2, 11).unwrap());
    let count = first.len() as u16;
    assert!(count > 5);

    let mut stream = std::vec::Vec::new();
    for (i, p) in first.iter().enumerate() {
        if i != 5 {
            stream.extend_from_slice(p);
        }
    }
    // Frames between the chunks do not disturb the assembly.
    let mut buf = [0u8; MAX_PACKET];
    stream.extend_from_slice(encode(&Msg::Frame(common::board_frame(16)), &mut buf).unwrap());
    stream.extend_from_slice(&second.concat());
    let (image, errors) = assemble(&stream, 160 * 120);
    assert_eq!(
        errors,
        [PreviewError::Incomplete {
            id: 1,
            missing: 5,
            count
        }]
    );
    assert!(image.unwrap() == small);

    // The last chunk missing: reported when the next preview starts, or at the end.
    let cut = &first[..first.len() - 1];
    let (image, errors) = assemble(&cut.concat(), 160 * 120);
    assert_eq!(image, None);
    let missing = count - 1;
    assert_eq!(
        errors,
        [PreviewError::Incomplete {
            id: 1,
            missing,
            count
        }]
    );

    // Joining in the middle of a preview: that one is lost, the next one is taken.
    let (image, errors) = assemble(&[&first[3..], &second[..]].concat().concat(), 160 * 120);
    assert_eq!(
        errors,
        [PreviewError::Incomplete {
            id: 1,
            missing: 0,
            count
        }]
    );
    assert!(image.unwrap() == small);
}

#[test]
fn a_preview_larger_than_the_buffer_is_too_large() {
    let (small, w, h) = shrink(&sim_frame(Scenario::Indirect, 5), PreviewSize::Half);
    let ps = packets(&mut PreviewEncoder::new(small, w, h, 9, 0).unwrap());
    let (image, errors) = assemble(&ps.concat(), 160 * 120);
    assert_eq!(image, None);
    assert_eq!(
        errors,
        [PreviewError::TooLarge {
            id: 9,
            width: 320,
            height: 240,
            capacity: 19_200
        }]
    );
}

#[test]
fn noise_falls_back_to_raw_and_tiny_images_work() {
    // A xorshift noise image does not compress: the encoder sends it raw, 8 bits a pixel.
    let mut x = trax_testkit::XorShift32::new(0x1234_5678);
    let noise: std::vec::Vec<u8> = (0..64 * 48).map(|_| x.next_u32() as u8).collect();
    let mut enc = PreviewEncoder::new(noise.clone(), 64, 48, 3, 0).unwrap();
    assert_eq!(enc.codec(), PreviewCodec::Raw);
    assert_eq!(enc.bits_per_pixel(), 8.0);
    assert_eq!(enc.count(), 32);
    let (image, errors) = assemble(&packets(&mut enc).concat(), 64 * 48);
    assert_eq!(errors, []);
    assert!(image.unwrap() == noise);

    for codec in [PreviewCodec::Raw, PreviewCodec::MedRice] {
        let mut enc = PreviewEncoder::with_codec(std::vec![77u8], 1, 1, 0, 0, Some(codec)).unwrap();
        assert_eq!(enc.count(), 1);
        let (image, errors) = assemble(&packets(&mut enc).concat(), 1);
        assert_eq!((image, errors), (Some(std::vec![77u8]), std::vec![]));
    }
    assert_eq!(
        PreviewEncoder::new([0u8; 5], 2, 2, 0, 0).err(),
        Some(PreviewEncodeError::SizeMismatch {
            expected: 4,
            len: 5
        })
    );
    assert_eq!(
        PreviewEncoder::new([0u8; 0], 0, 2, 0, 0).err(),
        Some(PreviewEncodeError::Empty)
    );
}

#[test]
fn downscale_box_filters_a_strided_yuyv_view() {
    // 8 x 4 grey in the Y bytes of a YUYV row (step 2), rows padded to 20 bytes (stride).
    let grey: [[u8; 8]; 4] = [
        [0, 1, 2, 3, 10, 10, 10, 10],
        [4, 5, 6, 7, 10, 10, 10, 10],
        [8, 9, 10, 11, 255, 255, 0, 0],
        [12, 13, 14, 15, 255, 254, 0, 1],
    ];
    let mut yuyv = [0x80u8; 20 * 4];
    for (y, row) in grey.iter().enumerate() {
        for (x, &g) in row.iter().enumerate() {
            yuyv[y * 20 + x * 2] = g;
        }
    }
    let mut out = [0u8; 8];
    assert_eq!(
        downscale(&yuyv, 8, 4, 20, 2, PreviewSize::Half, &mut out),
        Ok((4, 2))
    );
    // (0+1+4+5+2)/4 = 2.5 -> 3 (sum 10 + 2 = 12, >> 2); 255+255+255+254 = 1019 -> 255.
    assert_eq!(out, [3, 5, 10, 10, 11, 13, 255, 0]);
    assert_eq!(
        downscale(&yuyv, 8, 4, 20, 2, PreviewSize::Quarter, &mut out),
        Ok((2, 1))
    );
    // (0 + 1 + ... + 15 = 120, + 8) >> 4 = 8; (8 * 10 + 3 * 255 + 254 + 1 = 1100, + 8) >> 4 = 69.
    assert_eq!(out[..2], [8, 69]);
    assert_eq!(
        downscale(&yuyv[..60], 8, 4, 20, 2, PreviewSize::Half, &mut out),
        Err(DownscaleError::SourceTooShort {
            needed: 75,
            len: 60
        })
    );
    assert_eq!(
        downscale(&yuyv, 8, 4, 20, 2, PreviewSize::Half, &mut out[..7]),
        Err(DownscaleError::OutputTooSmall { needed: 8, len: 7 })
    );
    assert_eq!(
        downscale(&yuyv, 3, 4, 20, 2, PreviewSize::Quarter, &mut out),
        Err(DownscaleError::TooSmall {
            width: 3,
            height: 4,
            divisor: 4
        })
    );
    assert_eq!(
        downscale(&yuyv, 8, 4, 20, 0, PreviewSize::Half, &mut out),
        Err(DownscaleError::Empty)
    );
}

#[test]
fn bad_chunk_headers_are_refused_both_ways() {
    let mut buf = [0u8; MAX_PACKET];
    let good = PreviewChunk {
        id: 1,
        index: 0,
        count: 1,
        width: 1,
        height: 1,
        codec: PreviewCodec::Raw,
        seq: 0,
        data: heapless::Vec::from_slice(&[9]).unwrap(),
    };
    for bad in [
        PreviewChunk {
            index: 1,
            ..good.clone()
        },
        PreviewChunk {
            count: 0,
            index: 0,
            ..good.clone()
        },
        PreviewChunk {
            width: 0,
            ..good.clone()
        },
        PreviewChunk {
            data: heapless::Vec::new(),
            ..good.clone()
        },
    ] {
        assert_eq!(
            encode(&Msg::PreviewChunk(bad.clone()), &mut buf),
            Err(EncodeError::BadPreviewChunk)
        );
        let mut raw = std::vec![PROTOCOL_VERSION];
        raw.extend(postcard::to_allocvec(&Msg::PreviewChunk(bad.clone())).unwrap());
        raw.extend(packet::CRC.checksum(&raw).to_le_bytes());
        // COBS by hand (the raw packet is short and holds blocks under 254 bytes).
        let mut body = std::vec![0u8];
        for block in raw.split(|&b| b == 0) {
            body.push(block.len() as u8 + 1);
            body.extend_from_slice(block);
        }
        body.push(0);
        assert_eq!(decode(&body), Err(DecodeError::Malformed));
        let mut a = PreviewAssembler::new([0u8; 4]);
        assert_eq!(a.push(&bad), Err(PreviewError::BadChunk { id: 1 }));
    }
    let mut a = PreviewAssembler::new([0u8; 4]);
    assert!(matches!(a.push(&good), Ok(Progress::Complete(img)) if img.pixels == [9]));
    assert_eq!(a.image().map(|i| i.pixels[0]), Some(9));
}

#[test]
fn a_corrupt_stream_is_corrupt_not_a_panic() {
    // Every one-byte stream of a 2 x 2 MedRice preview either decodes to an image that
    // re-encodes to that byte, or is Corrupt (codes running past the end, a code above 255,
    // padding bits not zero).
    let mut decoded = 0;
    for byte in 0..=255u8 {
        let c = PreviewChunk {
            id: 4,
            index: 0,
            count: 1,
            width: 2,
            height: 2,
            codec: PreviewCodec::MedRice,
            seq: 0,
            data: heapless::Vec::from_slice(&[byte]).unwrap(),
        };
        let mut a = PreviewAssembler::new([0u8; 4]);
        match a.push(&c) {
            Ok(Progress::Complete(img)) => {
                decoded += 1;
                // What decodes re-encodes to the same byte.
                let mut enc = PreviewEncoder::with_codec(
                    img.pixels.to_vec(),
                    2,
                    2,
                    4,
                    0,
                    Some(PreviewCodec::MedRice),
                )
                .unwrap();
                assert_eq!(enc.next_chunk().unwrap().data[..], [byte]);
            }
            Err(e) => assert_eq!(e, PreviewError::Corrupt { id: 4 }),
            Ok(p) => panic!("{p:?}"),
        }
    }
    assert!(decoded > 0 && decoded < 256, "{decoded}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn any_image_round_trips_with_either_codec(
        (w, h, pixels) in (1u16..40, 1u16..30).prop_flat_map(|(w, h)| {
            (Just(w), Just(h), proptest::collection::vec(any::<u8>(), usize::from(w) * usize::from(h)))
        }),
        smooth in any::<bool>(),
        raw in any::<bool>(),
    ) {
        // Half the cases are smoothed so that MedRice codes short codes as well as escapes.
        let mut pixels = pixels;
        if smooth {
            for i in 1..pixels.len() {
                pixels[i] = pixels[i - 1].wrapping_add(pixels[i] % 5);
            }
        }
        let codec = if raw { PreviewCodec::Raw } else { PreviewCodec::MedRice };
        let mut enc = PreviewEncoder::with_codec(pixels.clone(), w, h, 5, 1, Some(codec)).unwrap();
        let ps = packets(&mut enc);
        let (image, errors) = assemble(&ps.concat(), usize::from(w) * usize::from(h));
        prop_assert_eq!(errors, std::vec![]);
        prop_assert_eq!(image, Some(pixels));
    }

    #[test]
    fn arbitrary_chunks_never_panic_the_assembler(
        chunks in proptest::collection::vec(
            (any::<u8>(), 0u16..4, 0u16..4, 0u16..12, 0u16..12, any::<bool>(),
             proptest::collection::vec(any::<u8>(), 0..=PREVIEW_DATA_MAX)),
            1..40,
        )
    ) {
        let mut a = PreviewAssembler::new([0u8; 64]);
        for (id, index, count, width, height, raw, data) in chunks {
            let c = PreviewChunk {
                id: id % 3,
                index,
                count,
                width,
                height,
                codec: if raw { PreviewCodec::Raw } else { PreviewCodec::MedRice },
                seq: 0,
                data: heapless::Vec::from_slice(&data).unwrap(),
            };
            if let Ok(Progress::Complete(img)) = a.push(&c) {
                prop_assert_eq!(img.pixels.len(), usize::from(width) * usize::from(height));
            }
        }
        let _ = a.finish();
    }

    #[test]
    fn random_bytes_never_complete_a_preview(bytes in proptest::collection::vec(any::<u8>(), 0..4096)) {
        let (image, _) = assemble(&bytes, 64 * 64);
        prop_assert_eq!(image, None);
    }

    #[test]
    fn damaged_preview_streams_never_panic_and_never_lie(
        flips in proptest::collection::vec((any::<prop::sample::Index>(), 0u8..8), 0..8),
        garbage in proptest::collection::vec(any::<u8>(), 0..200),
        at in any::<prop::sample::Index>(),
    ) {
        let pixels: std::vec::Vec<u8> = (0..40 * 30).map(|i| ((i % 40) * 3 + (i / 40) * 2) as u8).collect();
        let ps = packets(&mut PreviewEncoder::new(pixels.clone(), 40, 30, 6, 0).unwrap());
        let mut stream = ps.concat();
        for (i, bit) in &flips {
            let i = i.index(stream.len());
            stream[i] ^= 1 << bit;
        }
        let at = at.index(stream.len());
        let tail = stream.split_off(at);
        stream.extend_from_slice(&garbage);
        stream.extend_from_slice(&tail);
        // The CRC stops damage: a completed preview is always the sent one.
        let (image, _) = assemble(&stream, 40 * 30);
        if let Some(image) = image {
            prop_assert_eq!(image, pixels);
        }
    }
}

#[test]
fn assembler_and_encoder_hold_little_beside_the_image() {
    // The receiver's only large storage is the caller's image buffer; the stream is never
    // kept (a code running over a chunk boundary waits in a 64-bit accumulator).
    let a = core::mem::size_of::<PreviewAssembler<&mut [u8]>>();
    let e = core::mem::size_of::<PreviewEncoder<&[u8]>>();
    println!("assembler {a} bytes, encoder {e} bytes besides the pixels");
    assert!(a <= 160, "{a}");
    assert!(e <= 160, "{e}");
}
