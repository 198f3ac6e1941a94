//! The benchmark frame for AprilTag 3: tag36h11 tags warped onto the trax9 truth corners.
//!
//! Shared by `benches/detect.rs` and `examples/callgrind.rs` (through `#[path]`), only with
//! `--features bench-apriltag`. Each tag's black border square lands on the simulator's
//! outer-square truth corners (a homography per tag, 4x4 supersampling), paper 200 and ink
//! 40 grey with a little noise, over the same table, lighting and noise rendered without tags.

use apriltag::{DetectorBuilder, Family, Image};
use trax_sim::Scene;

/// Grey levels of the drawn tags (the brief's paper and ink).
const PAPER: f64 = 200.0;
const INK: f64 = 40.0;
/// Cells across a tag36h11 image: white border, black border, 6 data cells.
const CELLS: usize = 10;
/// Supersamples per pixel along each axis.
const SS: usize = 4;

/// 3x3 homography from the unit square (0,0),(1,0),(1,1),(0,1) to `q` (Heckbert's
/// closed form), returned inverted: image pixel -> unit square.
fn pixel_to_unit(q: &[[f64; 2]; 4]) -> Option<[[f64; 3]; 3]> {
    let [[x0, y0], [x1, y1], [x2, y2], [x3, y3]] = *q;
    let (dx1, dx2, dx3) = (x1 - x2, x3 - x2, x0 - x1 + x2 - x3);
    let (dy1, dy2, dy3) = (y1 - y2, y3 - y2, y0 - y1 + y2 - y3);
    let den = dx1 * dy2 - dx2 * dy1;
    if den.abs() < 1e-12 {
        return None;
    }
    let g = (dx3 * dy2 - dx2 * dy3) / den;
    let h = (dx1 * dy3 - dx3 * dy1) / den;
    let m = [
        [x1 - x0 + g * x1, x3 - x0 + h * x3, x0],
        [y1 - y0 + g * y1, y3 - y0 + h * y3, y0],
        [g, h, 1.0],
    ];
    // Adjugate = inverse up to scale, which a homography ignores.
    let a = |r: usize, c: usize| m[r % 3][c % 3];
    let mut inv = [[0.0; 3]; 3];
    for (r, row) in inv.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = a(c + 1, r + 1) * a(c + 2, r + 2) - a(c + 1, r + 2) * a(c + 2, r + 1);
        }
    }
    Some(inv)
}

/// Ink (true) / paper (false) grid of tag36h11 code `idx`, from the C library's own
/// renderer so the layout is the family's.
#[allow(unsafe_code)] // the C library's renderer, for the comparison bench only
fn tag_cells(idx: i32) -> [[bool; CELLS]; CELLS] {
    let mut cells = [[false; CELLS]; CELLS];
    // SAFETY: the family and image come from the library's constructors, are checked for
    // null, read within their reported size and freed by the matching destructors.
    unsafe {
        let fam = apriltag_sys::tag36h11_create();
        assert!(!fam.is_null() && (*fam).total_width as usize == CELLS);
        let im = apriltag_sys::apriltag_to_image(fam, idx);
        assert!(!im.is_null());
        let (w, stride) = ((*im).width as usize, (*im).stride as usize);
        assert_eq!(w, CELLS);
        for (y, row) in cells.iter_mut().enumerate() {
            for (x, c) in row.iter_mut().enumerate() {
                *c = *(*im).buf.add(y * stride + x) < 128;
            }
        }
        apriltag_sys::image_u8_destroy(im);
        apriltag_sys::tag36h11_destroy(fam);
    }
    cells
}

/// The trax9 frame with its tags and their quiet zones painted over by tag36h11 tags
/// whose black border square sits on the trax9 outer-square corners; tag k gets ID k.
pub fn frame(scene: &Scene, corners: &[[[f64; 2]; 4]], seed: u64) -> Vec<u8> {
    let (w, h) = (scene.camera.width, scene.camera.height);
    // Background: the same table, lighting and noise without any tag.
    let mut bare = scene.clone();
    bare.tags.clear();
    let mut renderer = trax_sim::Renderer::new(w, h).expect("renderer");
    renderer.render(&bare, seed).expect("render");
    let mut out = renderer.pixels().to_vec();
    // The trax9 quiet zone (0.1 S) is narrower than tag36h11's white cell (1/8 S):
    // paint the larger one so AprilTag sees its full white border.
    let lo = -1.0 / 8.0 - 0.02;
    let hi = 1.0 - lo;
    let mut noise = 0x9E37_79B9_7F4A_7C15u64;
    for (k, q) in corners.iter().enumerate() {
        let Some(inv) = pixel_to_unit(q) else {
            continue;
        };
        let cells = tag_cells(k as i32);
        // Bounding box of the painted area: corners pushed out by the margin.
        let c = [
            0.25 * q.iter().map(|p| p[0]).sum::<f64>(),
            0.25 * q.iter().map(|p| p[1]).sum::<f64>(),
        ];
        let grow = 1.0 + 2.0 * (hi - 1.0) + 0.1;
        let xs = q.iter().map(|p| c[0] + grow * (p[0] - c[0]));
        let ys = q.iter().map(|p| c[1] + grow * (p[1] - c[1]));
        let x0 = xs.clone().fold(f64::MAX, f64::min).floor().max(0.0) as usize;
        let x1 = (xs.fold(f64::MIN, f64::max).ceil() as usize).min(w - 1);
        let y0 = ys.clone().fold(f64::MAX, f64::min).floor().max(0.0) as usize;
        let y1 = (ys.fold(f64::MIN, f64::max).ceil() as usize).min(h - 1);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (mut sum, mut hits) = (0.0, 0usize);
                for sy in 0..SS {
                    for sx in 0..SS {
                        // Pixel centres at integers, as the simulator's truth corners.
                        let px = x as f64 - 0.5 + (sx as f64 + 0.5) / SS as f64;
                        let py = y as f64 - 0.5 + (sy as f64 + 0.5) / SS as f64;
                        let s = inv[2][0] * px + inv[2][1] * py + inv[2][2];
                        let u = (inv[0][0] * px + inv[0][1] * py + inv[0][2]) / s;
                        let v = (inv[1][0] * px + inv[1][1] * py + inv[1][2]) / s;
                        if !(lo..hi).contains(&u) || !(lo..hi).contains(&v) {
                            continue;
                        }
                        // Unit square = black border square = cells 1..=8 of 10.
                        let cx = ((u * 8.0 + 1.0).floor() as isize).clamp(0, 9) as usize;
                        let cy = ((v * 8.0 + 1.0).floor() as isize).clamp(0, 9) as usize;
                        sum += if cells[cy][cx] { INK } else { PAPER };
                        hits += 1;
                    }
                }
                if hits == 0 {
                    continue;
                }
                let n = (SS * SS) as f64;
                let bg = out[y * w + x] as f64;
                // Sum of 4 uniforms: roughly Gaussian noise of sigma 2 grey levels.
                let mut e = 0.0;
                for _ in 0..4 {
                    noise ^= noise << 13;
                    noise ^= noise >> 7;
                    noise ^= noise << 17;
                    e += (noise >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                }
                let level = (sum + bg * (n - hits as f64)) / n + 2.0 * 1.73 * e;
                out[y * w + x] = level.round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    out
}

/// AprilTag 3 as the comparison runs it: tag36h11, 2 bits corrected, quad_decimate 2,
/// 1 thread, the library's defaults otherwise.
pub fn detector() -> apriltag::Detector {
    let mut det = DetectorBuilder::new()
        .add_family_bits(Family::tag_36h11(), 2)
        .build()
        .expect("apriltag detector");
    det.set_thread_number(1);
    det.set_decimation(2.0);
    det
}

/// `pixels` (tightly packed `w` x `h` grey) as an AprilTag image.
pub fn image(pixels: &[u8], w: usize, h: usize) -> Image {
    let mut img = Image::zeros_with_alignment(w, h, apriltag::image_buf::DEFAULT_ALIGNMENT_U8)
        .expect("apriltag image");
    for y in 0..h {
        for x in 0..w {
            img[(x, y)] = pixels[y * w + x];
        }
    }
    img
}

/// Detections that are right: tag k has ID k, its centre within 2 px of the truth centre.
pub fn correct(dets: &[apriltag::Detection], corners: &[[[f64; 2]; 4]]) -> usize {
    dets.iter()
        .filter(|d| {
            corners.get(d.id()).is_some_and(|q| {
                let c = [
                    0.25 * q.iter().map(|p| p[0]).sum::<f64>(),
                    0.25 * q.iter().map(|p| p[1]).sum::<f64>(),
                ];
                let e = d.center();
                (e[0] - c[0]).hypot(e[1] - c[1]) < 2.0
            })
        })
        .count()
}
