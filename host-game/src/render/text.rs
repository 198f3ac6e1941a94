//! Bitmap text: strings in, font8x8 glyphs written straight into an RGBA pixmap.
//!
//! Glyph pixels are opaque and written without blending, which is all the HUD needs and
//! costs a few microseconds per line (no paths, no rasteriser).

use font8x8::UnicodeFonts;
use tiny_skia::Pixmap;

/// Glyph cell side in pixels at scale 1.
pub const GLYPH: u32 = 8;

/// Width in pixels of `s` drawn at `scale`.
pub fn width(s: &str, scale: u32) -> u32 {
    s.chars().count() as u32 * GLYPH * scale
}

/// Draws `s` with its top-left corner at (x, y), each glyph pixel a `scale` x `scale` block
/// of `rgb`; characters without a glyph draw as '?'. Clipped to the pixmap.
pub fn draw(p: &mut Pixmap, x: i32, y: i32, scale: u32, rgb: [u8; 3], s: &str) {
    let (w, h) = (p.width() as i32, p.height() as i32);
    let scale = scale.max(1) as i32;
    let data = p.data_mut();
    let mut cx = x;
    for ch in s.chars() {
        let glyph = font8x8::BASIC_FONTS
            .get(ch)
            .or_else(|| font8x8::LATIN_FONTS.get(ch))
            .or_else(|| font8x8::BASIC_FONTS.get('?'))
            .unwrap_or([0; 8]);
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits & (1 << col) == 0 {
                    continue;
                }
                let px = cx + col * scale;
                let py = y + row as i32 * scale;
                for dy in 0..scale {
                    let yy = py + dy;
                    if yy < 0 || yy >= h {
                        continue;
                    }
                    for dx in 0..scale {
                        let xx = px + dx;
                        if xx < 0 || xx >= w {
                            continue;
                        }
                        let i = ((yy * w + xx) * 4) as usize;
                        data[i] = rgb[0];
                        data[i + 1] = rgb[1];
                        data[i + 2] = rgb[2];
                        data[i + 3] = 255;
                    }
                }
            }
        }
        cx += GLYPH as i32 * scale;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glyph_pixels_land_where_the_font_says() {
        let mut p = Pixmap::new(40, 20).unwrap();
        draw(&mut p, 2, 3, 2, [255, 0, 0], "I");
        // font8x8 'I' row 0 is 0x1E: columns 1..=4 set.
        let at = |x: u32, y: u32| p.pixel(x, y).unwrap().red();
        assert_eq!(at(2 + 2, 3), 255);
        assert_eq!(at(2, 3), 0);
        assert_eq!(width("abc", 2), 48);
        // Off-pixmap text is clipped, not a panic.
        draw(&mut p, -100, 500, 3, [1, 2, 3], "clipped");
    }
}
