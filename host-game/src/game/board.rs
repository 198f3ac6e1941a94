//! The board: corner positions in, the fitted grid of tag-sized tiles and its edge tiles out.
//!
//! The board only matters for where the station may appear. Three board tags mark the
//! upper-left, upper-right and lower-right corners; the fourth corner mirrors the
//! upper-right one (any parallelogram). As many whole tag widths as fit along each side
//! give the columns and rows; the grid is centred between the board tag centres.

use super::geom::Vec2;

/// The board corners in board millimetres (tag centres); the upper-left one is the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoardCorners {
    /// Upper-left board tag centre, normally (0, 0).
    pub upper_left: Vec2,
    /// Upper-right board tag centre.
    pub upper_right: Vec2,
    /// Lower-right board tag centre.
    pub lower_right: Vec2,
    /// Lower-left corner (no tag there); upper_left + lower_right - upper_right for a parallelogram.
    pub lower_left: Vec2,
}

impl BoardCorners {
    /// The board from its three tagged corners; the fourth mirrors the upper-right one.
    pub fn from_three(upper_left: Vec2, upper_right: Vec2, lower_right: Vec2) -> Self {
        Self {
            upper_left,
            upper_right,
            lower_right,
            lower_left: upper_left + lower_right - upper_right,
        }
    }
}

/// Why a board cannot host a game.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BoardError {
    /// A corner is not a finite number.
    NotFinite,
    /// The corners do not span an area (two coincide or all lie on a line).
    Degenerate,
    /// Fewer than two tiles fit along a side, or fewer than three along both, so there is
    /// no edge tile that is not a corner: move the board tags further apart.
    TooSmall {
        /// Whole tiles along the upper side.
        cols: u32,
        /// Whole tiles along the left side.
        rows: u32,
    },
}

impl core::fmt::Display for BoardError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            BoardError::NotFinite => write!(f, "board corners are not finite numbers"),
            BoardError::Degenerate => {
                write!(f, "board tags lie on a line; place them at three corners of the play area")
            }
            BoardError::TooSmall { cols, rows } => write!(
                f,
                "board fits only {cols} x {rows} tiles; move the board tags apart so that at least 3 tiles fit along a side"
            ),
        }
    }
}

/// A tile of the grid: column from the upper-left corner toward upper-right, row toward lower.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Tile {
    /// Column, 0 at the left side.
    pub col: u32,
    /// Row, 0 at the upper side.
    pub row: u32,
}

/// The grid of tag-sized tiles fitted inside the board.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoardGrid {
    /// The corners it was fitted to.
    pub corners: BoardCorners,
    /// Whole tiles along the upper side.
    pub cols: u32,
    /// Whole tiles along the left side.
    pub rows: u32,
    /// Tile side in mm (the tag size).
    pub tile_mm: f32,
    /// Unit vector along the upper side (upper-left toward upper-right).
    pub axis_u: Vec2,
    /// Unit vector along the left side (upper-left toward lower-left).
    pub axis_v: Vec2,
    /// Centre of tile (0, 0).
    pub origin: Vec2,
}

impl BoardGrid {
    /// Fits the grid of `tile_mm` tiles inside `corners`.
    pub fn fit(corners: BoardCorners, tile_mm: f32) -> Result<Self, BoardError> {
        let c = corners;
        let all = [c.upper_left, c.upper_right, c.lower_right, c.lower_left];
        if !(all.iter().all(|p| p.is_finite()) && tile_mm.is_finite() && tile_mm > 0.0) {
            return Err(BoardError::NotFinite);
        }
        let side_u = c.upper_right - c.upper_left;
        let side_v = c.lower_left - c.upper_left;
        let (wu, wv) = (side_u.length(), side_v.length());
        if wu < 1e-3 || wv < 1e-3 || side_u.cross(side_v).abs() < 1e-3 * wu * wv {
            return Err(BoardError::Degenerate);
        }
        let cols = (wu / tile_mm).floor().min(10_000.0) as u32;
        let rows = (wv / tile_mm).floor().min(10_000.0) as u32;
        if cols < 2 || rows < 2 || (cols < 3 && rows < 3) {
            return Err(BoardError::TooSmall { cols, rows });
        }
        let axis_u = side_u * (1.0 / wu);
        let axis_v = side_v * (1.0 / wv);
        let margin_u = (wu - cols as f32 * tile_mm) / 2.0;
        let margin_v = (wv - rows as f32 * tile_mm) / 2.0;
        let origin = c.upper_left
            + axis_u * (margin_u + tile_mm / 2.0)
            + axis_v * (margin_v + tile_mm / 2.0);
        Ok(Self {
            corners,
            cols,
            rows,
            tile_mm,
            axis_u,
            axis_v,
            origin,
        })
    }

    /// Centre of `tile` on the board.
    pub fn tile_centre(&self, tile: Tile) -> Vec2 {
        self.origin
            + self.axis_u * (tile.col as f32 * self.tile_mm)
            + self.axis_v * (tile.row as f32 * self.tile_mm)
    }

    /// The middle of the board (the mean of its corners).
    pub fn centre(&self) -> Vec2 {
        let c = self.corners;
        let four = [c.upper_left, c.upper_right, c.lower_right, c.lower_left].map(|v| [v.x, v.y]);
        let [x, y] = trax_model::tag::centre(&four);
        Vec2::new(x, y)
    }

    /// True when `tile` is one of the four corner tiles.
    pub fn is_corner(&self, tile: Tile) -> bool {
        let edge_c = tile.col == 0 || tile.col + 1 == self.cols;
        let edge_r = tile.row == 0 || tile.row + 1 == self.rows;
        edge_c && edge_r
    }

    /// Tiles along the edge of the grid that are not corners, in a fixed order (upper side
    /// left to right, right side, lower side, left side). Each comes with the direction
    /// that faces the middle of the board: straight in from its side.
    pub fn edge_tiles(&self) -> Vec<(Tile, Vec2)> {
        let mut out = Vec::new();
        let (cols, rows) = (self.cols, self.rows);
        for col in 1..cols.saturating_sub(1) {
            out.push((Tile { col, row: 0 }, self.axis_v));
        }
        // `fit` guarantees at least two columns and rows, so opposite sides never coincide.
        for row in 1..rows.saturating_sub(1) {
            out.push((
                Tile {
                    col: cols.saturating_sub(1),
                    row,
                },
                -self.axis_u,
            ));
        }
        for col in 1..cols.saturating_sub(1) {
            out.push((
                Tile {
                    col,
                    row: rows.saturating_sub(1),
                },
                -self.axis_v,
            ));
        }
        for row in 1..rows.saturating_sub(1) {
            out.push((Tile { col: 0, row }, self.axis_u));
        }
        out
    }

    /// True when `p` lies inside the board parallelogram shrunk by `inset_mm` on every side.
    pub fn contains(&self, p: Vec2, inset_mm: f32) -> bool {
        let c = self.corners;
        let side_u = c.upper_right - c.upper_left;
        let side_v = c.lower_left - c.upper_left;
        let d = p - c.upper_left;
        // Coordinates along the two (possibly skewed) sides, measured in mm along each side.
        let det = side_u.cross(side_v);
        if det.abs() < 1e-9 {
            return false;
        }
        let a = d.cross(side_v) / det * side_u.length();
        let b = side_u.cross(d) / det * side_v.length();
        a >= inset_mm
            && b >= inset_mm
            && a <= side_u.length() - inset_mm
            && b <= side_v.length() - inset_mm
    }
}
