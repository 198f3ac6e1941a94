//! The printed trax9 tag's geometry (docs/tag-spec.md, "Geometry").
//!
//! Lengths are given in spec millimetres: the tag at its reference side of
//! [`SPEC_SIDE_MM`] = 50 mm, in the tag frame (origin at the centre, x to the right, y toward
//! the slot side, z out of the printed face). A tag printed at side S scales every length by
//! S / 50. The `UNIT_*` constants give the same places on the unit square the tracker
//! samples in: (0, 0) at the top-left corner, (1, 1) at the bottom-right, s to the right,
//! t downward (away from the slot).

use crate::real::Real;

/// Reference side of the outer (tracked) square, mm; every other length scales with it.
/// The printed game set has this side, so it is also the default tag size wherever one is
/// configured (profile `[tags] tag_mm`, `traxbox detect --tag-mm`, the game's tile).
pub const SPEC_SIDE_MM: f32 = 50.0;
/// Half the outer square: ink for `|x|, |y| <= 25`.
pub const OUTER_HALF_MM: f32 = SPEC_SIDE_MM / 2.0;
/// Half the data window (paper, holding the cells): `|x|, |y| <= 15`.
pub const DATA_HALF_MM: f32 = 15.0;
/// Width of the ink border between the outer square and the data window (10 mm).
pub const BORDER_MM: f32 = OUTER_HALF_MM - DATA_HALF_MM;
/// Side of one data cell; the 3 x 3 cells fill the data window.
pub const CELL_MM: f32 = 10.0;
/// Cells per row and per column.
pub const CELLS: usize = 3;
/// Half the orientation slot's length along the top border: `|x| <= 9`.
pub const SLOT_HALF_LENGTH_MM: f32 = 9.0;
/// Lower edge of the slot (toward the centre): `y >= 19`.
pub const SLOT_INNER_Y_MM: f32 = 19.0;
/// Upper edge of the slot (toward the outside): `y <= 21`.
pub const SLOT_OUTER_Y_MM: f32 = 21.0;
/// The slot's centre line, `y = 20`, in the middle of the top border.
pub const SLOT_CENTRE_Y_MM: f32 = (SLOT_INNER_Y_MM + SLOT_OUTER_Y_MM) / 2.0;
/// Width of the quiet zone of paper around the outer square (at least this much).
pub const QUIET_MM: f32 = 5.0;
/// Half the paper square (outer square plus quiet zone).
pub const PAPER_HALF_MM: f32 = OUTER_HALF_MM + QUIET_MM;

/// Unit-square t of the slot's centre line (0.1: 5 mm below the top edge).
pub const UNIT_SLOT_T: f32 = (OUTER_HALF_MM - SLOT_CENTRE_Y_MM) / SPEC_SIDE_MM;
/// Unit-square s where the slot starts (0.32); it ends at `1 - UNIT_SLOT_START`.
pub const UNIT_SLOT_START: f32 = (OUTER_HALF_MM - SLOT_HALF_LENGTH_MM) / SPEC_SIDE_MM;
/// Unit-square s (or t) of the first cell's centre (0.3).
pub const UNIT_FIRST_CELL: f32 = (OUTER_HALF_MM - DATA_HALF_MM + CELL_MM / 2.0) / SPEC_SIDE_MM;
/// Unit-square distance between neighbouring cell centres (0.2).
pub const UNIT_CELL: f32 = CELL_MM / SPEC_SIDE_MM;
/// Unit-square width of the quiet zone (0.1).
pub const UNIT_QUIET: f32 = QUIET_MM / SPEC_SIDE_MM;

/// The outer square's corners in units of half a side, in the reported order TL, TR, BR, BL
/// ("top" = slot side): clockwise in an image of the printed face.
pub const UNIT_CORNERS: [[f32; 2]; 4] = [[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]];

/// The corners of a tag of side `side` as 3D object points (tag frame, z = 0), TL, TR, BR,
/// BL: the same convention as OpenCV's SOLVEPNP_IPPE_SQUARE.
#[inline]
pub fn object_points<T: Real>(side: T) -> [[T; 3]; 4] {
    let h = side * T::lit(0.5);
    [
        [-h, h, T::ZERO],
        [h, h, T::ZERO],
        [h, -h, T::ZERO],
        [-h, -h, T::ZERO],
    ]
}

/// The centre of a tag's four corners (or of any four points): their mean, the four summed
/// in order and then times 0.25, exactly as the tracker has always computed it.
#[inline]
pub fn centre<T: Real>(corners: &[[T; 2]; 4]) -> [T; 2] {
    let [a, b, c, d] = corners;
    let quarter = T::lit(0.25);
    [
        (a[0] + b[0] + c[0] + d[0]) * quarter,
        (a[1] + b[1] + c[1] + d[1]) * quarter,
    ]
}

/// What the printed face shows at one point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Material {
    /// Beyond the paper square (the table shows).
    Outside,
    /// White paper: data window, unset cells, slot, quiet zone.
    Paper,
    /// Ink: border and set cells.
    Ink,
}

/// What a tag with the 9-bit `code` prints at `(x, y)`, in spec millimetres (tag frame).
/// A set cell joins the border where it touches it; only the outer square and the slot
/// define the quad and its orientation.
pub fn material_at<T: Real>(code: u16, x: T, y: T) -> Material {
    let mm = |v: f32| T::lit(f64::from(v));
    let (ax, ay) = (x.abs(), y.abs());
    if ax > mm(PAPER_HALF_MM) || ay > mm(PAPER_HALF_MM) {
        Material::Outside
    } else if ax > mm(OUTER_HALF_MM) || ay > mm(OUTER_HALF_MM) {
        Material::Paper
    } else if ax < mm(DATA_HALF_MM) && ay < mm(DATA_HALF_MM) {
        let (c, r) = (
            cell_index(x + mm(DATA_HALF_MM)),
            cell_index(mm(DATA_HALF_MM) - y),
        );
        if crate::dictionary::code_cell_is_ink(code, r, c) {
            Material::Ink
        } else {
            Material::Paper
        }
    } else if ax <= mm(SLOT_HALF_LENGTH_MM) && y >= mm(SLOT_INNER_Y_MM) && y <= mm(SLOT_OUTER_Y_MM)
    {
        Material::Paper
    } else {
        Material::Ink
    }
}

/// The cell (0..3) at distance `d` (mm) from the data window's left or top edge.
fn cell_index<T: Real>(d: T) -> usize {
    let k = (d / T::lit(f64::from(CELL_MM))).floor();
    if k < T::ONE {
        0
    } else if k < T::lit(2.0) {
        1
    } else {
        2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_lengths_and_their_unit_square_places() {
        assert_eq!(
            (OUTER_HALF_MM, BORDER_MM, SLOT_CENTRE_Y_MM, PAPER_HALF_MM),
            (25.0, 10.0, 20.0, 30.0)
        );
        assert_eq!(DATA_HALF_MM * 2.0, CELL_MM * CELLS as f32);
        // The tracker's unit-square literals, exactly.
        assert_eq!(UNIT_SLOT_T, 0.1);
        assert_eq!(UNIT_SLOT_START, 0.32);
        assert_eq!(UNIT_FIRST_CELL, 0.3);
        assert_eq!(UNIT_CELL, 0.2);
        assert_eq!(UNIT_QUIET, 0.1);
        assert_eq!(object_points(50.0f32)[0], [-25.0, 25.0, 0.0]);
        assert_eq!(object_points(50.0f64)[2], [25.0, -25.0, 0.0]);
        let quad = [
            [100.0, 50.0],
            [150.0, 80.0],
            [120.0, 130.0],
            [70.0, 101.0f32],
        ];
        assert_eq!(centre(&quad), [110.0, 90.25]);
    }

    #[test]
    fn material_of_border_slot_cells_and_quiet_zone() {
        // Code with only bit 0 (top-left cell) and bit 8 (bottom-right cell) set.
        let code = 0b100_000_001;
        assert_eq!(
            material_at(code, 0.0, 27.0f64),
            Material::Paper,
            "quiet zone"
        );
        assert_eq!(material_at(code, 0.0, 31.0f64), Material::Outside);
        assert_eq!(material_at(code, 0.0, 20.0f64), Material::Paper, "slot");
        assert_eq!(
            material_at(code, 9.5, 20.0f64),
            Material::Ink,
            "beside the slot"
        );
        assert_eq!(
            material_at(code, 0.0, -20.0f64),
            Material::Ink,
            "bottom border"
        );
        assert_eq!(
            material_at(code, -10.0, 10.0f64),
            Material::Ink,
            "cell (0, 0)"
        );
        assert_eq!(
            material_at(code, 0.0, 10.0f64),
            Material::Paper,
            "cell (0, 1)"
        );
        assert_eq!(
            material_at(code, 10.0, -10.0f32),
            Material::Ink,
            "cell (2, 2)"
        );
        assert_eq!(
            material_at(code, 0.0, 0.0f32),
            Material::Paper,
            "cell (1, 1)"
        );
    }
}
