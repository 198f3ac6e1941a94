//! Bytes per frame on the wire: the 250-byte budget for 16 tags seen in full (30 fps under
//! 7.5 kB/s), and the 115200 baud frame period's room beside a preview chunk for the worst.
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

mod common;

use trax_wire::*;

fn wire_len(m: &Msg) -> usize {
    let mut buf = [0u8; MAX_PACKET];
    encode(m, &mut buf).unwrap().len()
}

#[test]
fn bytes_per_frame_for_1_8_16_tags() {
    let mut sizes = std::vec::Vec::new();
    for n in [1usize, 8, 16] {
        let len = wire_len(&Msg::Frame(common::board_frame(n)));
        println!(
            "Frame with {n:2} planar tags: {len:3} bytes on the wire, {:.2} kB/s at 30 fps",
            len as f64 * 30.0 / 1000.0
        );
        sizes.push(len);
    }
    assert!(sizes[2] <= 250, "16 tags take {} bytes", sizes[2]);
    assert!(sizes[2] * 30 < 7500);
    // Each extra planar tag on a 600 x 400 mm board costs 13-14 bytes: 12-13 up to version 4,
    // and since version 5 one more for its cover (None, a full view).
    let per_tag = (sizes[2] - sizes[1]) as f64 / 8.0;
    assert!((13.0..=14.0).contains(&per_tag), "{per_tag} bytes per tag");
}

#[test]
fn worst_case_16_tag_board_frame_is_in_budget() {
    // Every varint at its longest for a board up to 819.1 mm on a side and a box up for years.
    let mut f = common::board_frame(16);
    f.seq = u32::MAX;
    f.capture_us = u64::MAX;
    f.processing_us = u32::MAX;
    for t in f.tags.iter_mut() {
        t.planar = Some(PlanarPose {
            x: -8191,
            y: 8191,
            theta: -18000,
        });
        t.quality = 255;
    }
    let len = wire_len(&Msg::Frame(f.clone()));
    println!("worst-case 16-tag board frame: {len} bytes");
    // A frame period of a 115200 baud UART at 30 fps carries 384 bytes, and a preview chunk
    // takes up to PREVIEW_PACKET_MAX of them beside the Frame (docs/wire.md 11.5).
    let room = 11_520 / 30 - PREVIEW_PACKET_MAX;
    assert_eq!(room, 259);
    assert!(len <= room, "{len} bytes");
    // Every tag measured through a cover costs 2 bytes more: then the Frame alone still fits
    // the period, and the box's pacing holds the chunk back (section 11.5).
    for t in f.tags.iter_mut() {
        t.cover = Cover::new(0x0F, 0);
    }
    let covered = wire_len(&Msg::Frame(f));
    println!("worst-case 16-tag board frame, every tag covered: {covered} bytes");
    assert!(
        covered <= 11_520 / 30 && covered <= len + 2 * 16 + 1,
        "{covered} bytes"
    );
}
