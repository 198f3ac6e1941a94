//! Bytes per frame on the wire: the 250-byte budget for 16 tags (30 fps under 7.5 kB/s).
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
    // Each extra planar tag on a 600 x 400 mm board costs 12-13 bytes.
    let per_tag = (sizes[2] - sizes[1]) as f64 / 8.0;
    assert!((12.0..=13.0).contains(&per_tag), "{per_tag} bytes per tag");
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
    let len = wire_len(&Msg::Frame(f));
    println!("worst-case 16-tag board frame: {len} bytes");
    assert!(len <= 250, "{len} bytes");
}
