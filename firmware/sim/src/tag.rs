//! The printed trax9 tag for the renderer and the print tools: `trax_model`'s geometry
//! (docs/tag-spec.md) as exact pixel coverage.
//!
//! The printed face is piecewise constant on a 9 x 9 grid of axis-aligned rectangles (the
//! outer square, data window, cells, slot and quiet zone all share edges), so coverage of a
//! pixel footprint is computed exactly as a sum of rectangle overlaps instead of by
//! supersampling: exact, and fast enough for every pixel of every tag.

use crate::SimError;
use trax_model::dictionary as code;
use trax_model::tag::{
    CELL_MM, DATA_HALF_MM, OUTER_HALF_MM, PAPER_HALF_MM, QUIET_MM, SLOT_HALF_LENGTH_MM,
    SLOT_INNER_Y_MM, SLOT_OUTER_Y_MM, SPEC_SIDE_MM,
};

pub use trax_model::tag::Material;

/// The side of the outer square that the tag spec draws; every length scales with the real
/// side.
pub const SPEC_SIZE_MM: f64 = SPEC_SIDE_MM as f64;

/// Quiet zone width as a fraction of the side (5 mm at 50 mm).
pub const QUIET_FRACTION: f64 = QUIET_MM as f64 / SPEC_SIZE_MM;

/// Half of the paper square (outer square plus quiet zone) as a fraction of the side.
pub const PAPER_HALF_FRACTION: f64 = 0.5 + QUIET_FRACTION;

/// Grid lines along the tag's x axis at S = 50 mm: paper edge, outer square, data window,
/// slot ends, cell edges.
const U_LINES: [f64; 10] = {
    let (p, o, d) = (
        PAPER_HALF_MM as f64,
        OUTER_HALF_MM as f64,
        DATA_HALF_MM as f64,
    );
    let (s, c) = (SLOT_HALF_LENGTH_MM as f64, d - CELL_MM as f64);
    [-p, -o, -d, -s, -c, c, s, d, o, p]
};
/// Grid lines along the tag's y axis at S = 50 mm (the slot spans 19..21).
const V_LINES: [f64; 10] = {
    let (p, o, d) = (
        PAPER_HALF_MM as f64,
        OUTER_HALF_MM as f64,
        DATA_HALF_MM as f64,
    );
    let c = d - CELL_MM as f64;
    let (s0, s1) = (SLOT_INNER_Y_MM as f64, SLOT_OUTER_Y_MM as f64);
    [-p, -o, -d, -c, c, d, s0, s1, o, p]
};

/// What the tag spec prints at `(x, y)` (tag frame, mm, for side S = 50) of a tag with `code`.
fn material_spec(code: u16, x: f64, y: f64) -> Material {
    trax_model::tag::material_at(code, x, y)
}

/// What tag `id` of side `size_mm` shows at `(u, v)` in its own frame (mm); `Outside` for
/// unknown IDs.
pub fn material(id: u16, size_mm: f64, u: f64, v: f64) -> Material {
    match code::code_of(id) {
        Some(c) if size_mm > 0.0 => {
            let k = SPEC_SIZE_MM / size_mm;
            material_spec(c, u * k, v * k)
        }
        _ => Material::Outside,
    }
}

/// Whether tag `id` of side `size_mm` is inked at `(u, v)` (tag frame, mm).
pub fn is_ink(id: u16, size_mm: f64, u: f64, v: f64) -> bool {
    material(id, size_mm, u, v) == Material::Ink
}

/// The tag's face as a grid of constant rectangles, scaled to its side, for coverage.
#[derive(Debug, Clone)]
pub struct TagGrid {
    us: [f32; 10],
    vs: [f32; 10],
    /// `ink[j] >> i & 1`: rectangle (column i, row j from -v) is ink.
    ink: [u16; 9],
    /// Half of the paper square, mm.
    half: f32,
}

impl TagGrid {
    /// The grid of tag `id` at side `size_mm`.
    pub fn new(id: u16, size_mm: f64) -> Result<TagGrid, SimError> {
        let c = code::code_of(id).ok_or(SimError::UnknownTagId(id))?;
        if !(size_mm.is_finite() && size_mm > 0.0) {
            return Err(SimError::BadTag(format!(
                "tag side {size_mm} mm must be positive"
            )));
        }
        let k = size_mm / SPEC_SIZE_MM;
        let mut g = TagGrid {
            us: U_LINES.map(|u| (u * k) as f32),
            vs: V_LINES.map(|v| (v * k) as f32),
            ink: [0; 9],
            half: (30.0 * k) as f32,
        };
        for j in 0..9 {
            for i in 0..9 {
                let um = 0.5 * (U_LINES[i] + U_LINES[i + 1]);
                let vm = 0.5 * (V_LINES[j] + V_LINES[j + 1]);
                if material_spec(c, um, vm) == Material::Ink {
                    g.ink[j] |= 1 << i;
                }
            }
        }
        Ok(g)
    }

    /// Half of the paper square's side, mm.
    pub fn half_paper(&self) -> f32 {
        self.half
    }

    /// Fractions `(ink, paper)` of the box `[u - hu, u + hu] x [v - hv, v + hv]` (tag mm);
    /// the rest is outside the paper. Exact for that box filter.
    #[inline]
    pub fn coverage(&self, u: f32, v: f32, hu: f32, hv: f32) -> (f32, f32) {
        let hu = hu.max(1e-4);
        let hv = hv.max(1e-4);
        let (u0, u1, v0, v1) = (u - hu, u + hu, v - hv, v + hv);
        if u1 <= -self.half || u0 >= self.half || v1 <= -self.half || v0 >= self.half {
            return (0.0, 0.0);
        }
        let mut ou = [0f32; 9];
        let mut iu = (0usize, 0usize);
        let mut first = true;
        for (i, slot) in ou.iter_mut().enumerate() {
            let o = u1.min(self.us[i + 1]) - u0.max(self.us[i]);
            if o > 0.0 {
                *slot = o;
                if first {
                    iu.0 = i;
                    first = false;
                }
                iu.1 = i;
            }
        }
        let (mut ink, mut paper) = (0f32, 0f32);
        for j in 0..9 {
            let ov = v1.min(self.vs[j + 1]) - v0.max(self.vs[j]);
            if ov <= 0.0 {
                continue;
            }
            let row = self.ink[j];
            for (i, &o) in ou.iter().enumerate().take(iu.1 + 1).skip(iu.0) {
                let w = o * ov;
                if (row >> i) & 1 == 1 {
                    ink += w;
                } else {
                    paper += w;
                }
            }
        }
        let norm = 1.0 / (4.0 * hu * hv);
        (ink * norm, paper * norm)
    }

    /// The ink as axis-aligned rectangles `[u0, v0, u1, v1]` (tag mm), merged along rows.
    pub fn ink_rects(&self) -> Vec<[f64; 4]> {
        let mut out = Vec::new();
        for j in 0..9 {
            let mut i = 0;
            while i < 9 {
                if (self.ink[j] >> i) & 1 == 1 {
                    let start = i;
                    while i < 9 && (self.ink[j] >> i) & 1 == 1 {
                        i += 1;
                    }
                    out.push([
                        self.us[start] as f64,
                        self.vs[j] as f64,
                        self.us[i] as f64,
                        self.vs[j + 1] as f64,
                    ]);
                } else {
                    i += 1;
                }
            }
        }
        out
    }
}

/// Smallest and largest outer-square side, in pixels, that [`rasterize`] accepts.
pub const RASTER_PX: core::ops::RangeInclusive<usize> = 10..=4000;

/// Draws tag `id` face-on as a grey image (ink 0, paper 255, exact anti-aliasing): the outer
/// square spans `px` pixels and a quiet zone of `ceil(px / 10)` pixels surrounds it.
/// Returns `(side, pixels)`, row 0 at the slot side.
pub fn rasterize(id: u16, px: usize) -> Result<(usize, Vec<u8>), SimError> {
    if !RASTER_PX.contains(&px) {
        return Err(SimError::BadTag(format!(
            "tag side {px} px must be {}..={} pixels",
            RASTER_PX.start(),
            RASTER_PX.end()
        )));
    }
    let grid = TagGrid::new(id, SPEC_SIZE_MM)?;
    let quiet = px.div_ceil(10);
    let side = px + 2 * quiet;
    let mm = SPEC_SIZE_MM / px as f64;
    let half = side as f64 * mm / 2.0;
    let h = (mm / 2.0) as f32;
    let mut out = vec![255u8; side * side];
    for (row, line) in out.chunks_exact_mut(side).enumerate() {
        let v = (half - (row as f64 + 0.5) * mm) as f32;
        for (col, p) in line.iter_mut().enumerate() {
            let u = ((col as f64 + 0.5) * mm - half) as f32;
            let (ink, paper) = grid.coverage(u, v, h, h);
            // Anything beyond the 5 mm paper square (only when rounding widened it) is paper too.
            let white = paper + (1.0 - ink - paper).max(0.0);
            *p = (255.0 * white).round().clamp(0.0, 255.0) as u8;
        }
    }
    Ok((side, out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_lines_are_the_spec_edges_in_mm() {
        assert_eq!(
            U_LINES,
            [-30.0, -25.0, -15.0, -9.0, -5.0, 5.0, 9.0, 15.0, 25.0, 30.0]
        );
        assert_eq!(
            V_LINES,
            [-30.0, -25.0, -15.0, -5.0, 5.0, 15.0, 19.0, 21.0, 25.0, 30.0]
        );
        assert_eq!((SPEC_SIZE_MM, QUIET_FRACTION), (50.0, 0.1));
    }
}
