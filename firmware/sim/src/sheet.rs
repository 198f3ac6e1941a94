//! Printable tag sheets: A4 SVG pages at true scale (user units are millimetres).
//!
//! Each tag is drawn from [`TagGrid::ink_rects`] as one path, so the printed ink is exactly
//! the geometry the renderer and the tracker use; cut marks sit outside the 5 mm quiet zone.

use crate::scene::Ink;
use crate::tag::{TagGrid, PAPER_HALF_FRACTION, SPEC_SIZE_MM};
use crate::SimError;
use core::fmt::Write;

/// One tag on a sheet.
#[derive(Debug, Clone, PartialEq)]
pub struct SheetTag {
    /// Dictionary ID.
    pub id: u16,
    /// Role shown under the tag, e.g. "board upper-left".
    pub role: String,
    /// Ink colour.
    pub ink: Ink,
}

const PAGE_W: f64 = 210.0;
const PAGE_H: f64 = 297.0;
const COLS: usize = 3;
const ROWS: usize = 3;

/// Tags per A4 page at 50 mm.
pub const TAGS_PER_PAGE: usize = COLS * ROWS;

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Lays `tags` out on A4 pages (nine 50 mm tags per page) and returns one SVG document per
/// page. Print at 100 % ("actual size"); the 50 mm scale bar on each page checks it.
pub fn sheet_pages(tags: &[SheetTag]) -> Result<Vec<String>, SimError> {
    if tags.is_empty() {
        return Err(SimError::BadTag("a sheet needs at least one tag".into()));
    }
    let grids = tags
        .iter()
        .map(|t| TagGrid::new(t.id, SPEC_SIZE_MM))
        .collect::<Result<Vec<_>, _>>()?;
    let pages = tags.len().div_ceil(TAGS_PER_PAGE);
    let paper = 2.0 * PAPER_HALF_FRACTION * SPEC_SIZE_MM;
    let gap_x = 6.0;
    let pitch_x = paper + gap_x;
    let pitch_y = paper + 20.0;
    let left = (PAGE_W - (COLS as f64 * paper + (COLS - 1) as f64 * gap_x)) / 2.0;
    let top = 38.0;
    let mut out = Vec::with_capacity(pages);
    for page in 0..pages {
        let mut s = String::new();
        let _ = writeln!(
            s,
            r##"<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" width="{PAGE_W}mm" height="{PAGE_H}mm" viewBox="0 0 {PAGE_W} {PAGE_H}">
<title>{} tags, page {} of {}</title>
<rect x="0" y="0" width="{PAGE_W}" height="{PAGE_H}" fill="#ffffff"/>
<g font-family="sans-serif" fill="#000000">
<text x="{left}" y="14" font-size="5">{} tags: page {} of {}</text>
<text x="{left}" y="20" font-size="3">Print at 100 % (actual size, no fit-to-page). The bar below must measure 50 mm; cut along the marks, keeping the white border.</text>
</g>
<rect x="{left}" y="24" width="50" height="2" fill="#000000"/>
<text x="{:.1}" y="26" font-family="sans-serif" font-size="3">50 mm</text>"##,
            trax_model::FAMILY,
            page + 1,
            pages,
            trax_model::FAMILY,
            page + 1,
            pages,
            left + 53.0,
        );
        for (k, (tag, grid)) in tags
            .iter()
            .zip(&grids)
            .enumerate()
            .skip(page * TAGS_PER_PAGE)
            .take(TAGS_PER_PAGE)
        {
            let slot = k - page * TAGS_PER_PAGE;
            let x0 = left + (slot % COLS) as f64 * pitch_x;
            let y0 = top + (slot / COLS) as f64 * pitch_y;
            // Tag frame -> page: origin at the paper square's centre, page y runs down.
            let (ox, oy) = (x0 + paper / 2.0, y0 + paper / 2.0);
            let mut d = String::new();
            for [u0, v0, u1, v1] in grid.ink_rects() {
                let _ = write!(
                    d,
                    "M{:.3} {:.3}H{:.3}V{:.3}H{:.3}Z",
                    ox + u0,
                    oy - v1,
                    ox + u1,
                    oy - v0,
                    ox + u0
                );
            }
            let _ = writeln!(s, r#"<path d="{d}" fill="{}"/>"#, tag.ink.svg_color());
            // Cut marks: 3 mm lines continuing each paper edge, starting 1 mm out.
            let mut m = String::new();
            for (cx, cy, sx, sy) in [
                (x0, y0, -1.0, -1.0),
                (x0 + paper, y0, 1.0, -1.0),
                (x0 + paper, y0 + paper, 1.0, 1.0),
                (x0, y0 + paper, -1.0, 1.0),
            ] {
                let _ = write!(
                    m,
                    "M{:.2} {cy:.2}h{:.2}M{cx:.2} {:.2}v{:.2}",
                    cx + sx * 1.0,
                    sx * 3.0,
                    cy + sy * 1.0,
                    sy * 3.0
                );
            }
            let _ = writeln!(
                s,
                r##"<path d="{m}" stroke="#000000" stroke-width="0.2" fill="none"/>"##
            );
            let _ = writeln!(
                s,
                r#"<text x="{:.2}" y="{:.2}" font-family="sans-serif" font-size="3.5" text-anchor="middle">ID {} · {}</text>"#,
                ox,
                y0 + paper + 9.0,
                tag.id,
                escape(&tag.role)
            );
        }
        s.push_str("</svg>\n");
        out.push(s);
    }
    Ok(out)
}
