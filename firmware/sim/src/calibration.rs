//! The calibration sheet: a grid of trax9 tags at known places on one printed page, its
//! layout in millimetres, its SVG, and simulated views of it with ground truth.
//!
//! With 13 codes the IDs repeat on a sheet, so the grid's IDs follow a fixed pattern in which
//! every pair of neighbouring tags (across, down and both diagonals) occurs once only: a tag
//! and any one of its neighbours name their place on the sheet, so a view that shows only
//! part of the sheet still counts. Every paper size uses the top-left part of one pattern.
//!
//! Sheet frame: origin at the page's top-left corner, x to the right and y down the page in
//! millimetres (as in the SVG), so z points into the paper. Tags are printed upright (slot
//! toward the top of the page); corners are listed TL, TR, BR, BL as the detector reports them.

use crate::camera::{mat_mul, mat_vec, Camera, CameraPlacement, Mat3};
use crate::render::FrameTruth;
use crate::rng::Rng;
use crate::scene::{pixel_on_table, Ink, Lighting, Scenario, Scene, Surface, TagPlacement};
use crate::tag::TagGrid;
use crate::SimError;
use core::fmt::Write;
use trax_model::layout::{Layout, LayoutTag};
use trax_model::DICTIONARY_LEN;

/// Side of the outer square of every tag on the calibration sheet, mm.
pub const TAG_MM: f64 = 30.0;
/// Distance between neighbouring tag centres, mm (leaves 5 mm of quiet zone each side).
pub const PITCH_MM: f64 = 40.0;
/// Rows of the ID pattern (the largest sheet, A3, uses all of them).
pub const PATTERN_ROWS: usize = 9;
/// Columns of the ID pattern.
pub const PATTERN_COLS: usize = 7;
/// Length of the printed scale bar, mm.
pub const SCALE_BAR_MM: f64 = 100.0;
/// Height of the page header (title, instructions, scale bar), mm.
const HEADER_MM: f64 = 36.0;
/// Smallest margin left at the page edges (printers do not print the last few mm), mm.
const MARGIN_MM: f64 = 6.0;

/// Neighbour directions (row, column) whose ID pairs are unique on the sheet.
pub const NEIGHBOURS: [(i32, i32); 4] = [(0, 1), (1, 0), (1, 1), (1, -1)];

/// The paper a sheet is printed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Paper {
    /// ISO A4, 210 x 297 mm.
    A4,
    /// ISO A3, 297 x 420 mm.
    A3,
    /// US Letter, 215.9 x 279.4 mm.
    Letter,
}

impl Paper {
    /// Every paper size.
    pub const ALL: [Paper; 3] = [Paper::A4, Paper::A3, Paper::Letter];

    /// Page width and height (portrait), mm.
    pub fn size_mm(self) -> (f64, f64) {
        match self {
            Paper::A4 => (210.0, 297.0),
            Paper::A3 => (297.0, 420.0),
            Paper::Letter => (215.9, 279.4),
        }
    }

    /// The name used on the command line: `a4`, `a3` or `letter`.
    pub fn name(self) -> &'static str {
        match self {
            Paper::A4 => "a4",
            Paper::A3 => "a3",
            Paper::Letter => "letter",
        }
    }

    /// Parses [`Paper::name`] (any case); the error lists the valid names.
    pub fn from_name(name: &str) -> Result<Paper, String> {
        Paper::ALL
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(name))
            .ok_or_else(|| format!("unknown paper {name:?}: use a4, a3 or letter"))
    }

    /// Rows and columns of tags that fit on this paper.
    pub fn grid(self) -> (usize, usize) {
        let (w, h) = self.size_mm();
        let fit = |len: f64| ((len + PITCH_MM - TAG_MM * 1.2) / PITCH_MM).floor() as usize;
        let cols = fit(w - 2.0 * MARGIN_MM).min(PATTERN_COLS);
        let rows = fit(h - HEADER_MM - MARGIN_MM).min(PATTERN_ROWS);
        (rows, cols)
    }
}

/// The ID pattern: `PATTERN_ROWS` x `PATTERN_COLS` IDs, row-major, in which no two
/// neighbours (8-neighbourhood) share an ID and every ordered pair of IDs occurs at most once
/// per direction of [`NEIGHBOURS`]. Deterministic: the same on every machine.
pub fn id_pattern() -> Vec<u16> {
    let n = PATTERN_ROWS * PATTERN_COLS;
    let k = DICTIONARY_LEN;
    let mut ids = vec![u16::MAX; n];
    let mut used = vec![false; NEIGHBOURS.len() * k * k];
    // Depth-first search over cells in row-major order; each cell tries the IDs in an order
    // that rotates with its index, which spreads the IDs and rarely needs to back up.
    let mut choice = vec![0usize; n];
    let mut cell = 0usize;
    let fits = |ids: &[u16], used: &[bool], cell: usize, id: u16| -> bool {
        let (r, c) = ((cell / PATTERN_COLS) as i32, (cell % PATTERN_COLS) as i32);
        for (d, &(dr, dc)) in NEIGHBOURS.iter().enumerate() {
            // Earlier neighbours of this cell are at -direction.
            let (pr, pc) = (r - dr, c - dc);
            if pr < 0 || pc < 0 || pc >= PATTERN_COLS as i32 {
                continue;
            }
            let p = ids[pr as usize * PATTERN_COLS + pc as usize];
            if p == u16::MAX {
                continue;
            }
            if p == id || used[(d * k + p as usize) * k + id as usize] {
                return false;
            }
        }
        true
    };
    let mark = |ids: &[u16], used: &mut [bool], cell: usize, on: bool| {
        let (r, c) = ((cell / PATTERN_COLS) as i32, (cell % PATTERN_COLS) as i32);
        let id = ids[cell];
        for (d, &(dr, dc)) in NEIGHBOURS.iter().enumerate() {
            let (pr, pc) = (r - dr, c - dc);
            if pr < 0 || pc < 0 || pc >= PATTERN_COLS as i32 {
                continue;
            }
            let p = ids[pr as usize * PATTERN_COLS + pc as usize];
            used[(d * k + p as usize) * k + id as usize] = on;
        }
    };
    while cell < n {
        let mut placed = false;
        while choice[cell] < k {
            let id = ((choice[cell] + cell * 5) % k) as u16;
            choice[cell] += 1;
            if fits(&ids, &used, cell, id) {
                ids[cell] = id;
                mark(&ids, &mut used, cell, true);
                placed = true;
                break;
            }
        }
        if placed {
            cell += 1;
        } else {
            // Back up one cell (the search space is far larger than the grid needs).
            choice[cell] = 0;
            ids[cell] = u16::MAX;
            if cell == 0 {
                break;
            }
            cell -= 1;
            mark(&ids, &mut used, cell, false);
            ids[cell] = u16::MAX;
        }
    }
    ids
}

/// One tag of a calibration sheet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SheetTagPos {
    /// Dictionary ID.
    pub id: u16,
    /// Row on the sheet, from the top.
    pub row: usize,
    /// Column on the sheet, from the left.
    pub col: usize,
    /// Tag centre in the sheet frame, mm.
    pub center_mm: [f64; 2],
}

impl SheetTagPos {
    /// Corners TL, TR, BR, BL in the sheet frame (y down the page), mm.
    pub fn corners_mm(&self, tag_mm: f64) -> [[f64; 2]; 4] {
        let h = tag_mm / 2.0;
        let [x, y] = self.center_mm;
        [
            [x - h, y - h],
            [x + h, y - h],
            [x + h, y + h],
            [x - h, y + h],
        ]
    }
}

/// A calibration sheet: the paper, the tag size and where every tag is.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationSheet {
    /// The paper it is printed on.
    pub paper: Paper,
    /// Side of every tag's outer square, mm.
    pub tag_mm: f64,
    /// The tags, row by row.
    pub tags: Vec<SheetTagPos>,
}

impl CalibrationSheet {
    /// The sheet for `paper`: as many rows and columns of the ID pattern as fit, centred
    /// across the page below the header.
    pub fn new(paper: Paper) -> CalibrationSheet {
        let (w, _) = paper.size_mm();
        let (rows, cols) = paper.grid();
        let ids = id_pattern();
        let span = (cols - 1) as f64 * PITCH_MM;
        let x0 = (w - span) / 2.0;
        let y0 = HEADER_MM + 0.6 * TAG_MM;
        let mut tags = Vec::with_capacity(rows * cols);
        for row in 0..rows {
            for col in 0..cols {
                tags.push(SheetTagPos {
                    id: ids[row * PATTERN_COLS + col],
                    row,
                    col,
                    center_mm: [x0 + col as f64 * PITCH_MM, y0 + row as f64 * PITCH_MM],
                });
            }
        }
        CalibrationSheet {
            paper,
            tag_mm: TAG_MM,
            tags,
        }
    }

    /// The sheet's layout: every tag's ID and corners (TL, TR, BR, BL) in the sheet frame, mm.
    pub fn layout(&self) -> Layout {
        Layout {
            family: trax_model::FAMILY.into(),
            tag_mm: self.tag_mm,
            tags: self
                .tags
                .iter()
                .map(|t| LayoutTag {
                    corners_mm: t.corners_mm(self.tag_mm),
                    id: t.id,
                })
                .collect(),
        }
    }

    /// The layout as the JSON value `traxbox tags calibration-sheet --json` prints:
    /// `{"family", "tag_mm", "tags": [{"corners_mm": [[x, y] x 4], "id"}]}`.
    pub fn layout_json(&self) -> serde_json::Value {
        // Strings, numbers and arrays only: the conversion cannot fail.
        serde_json::json!(self.layout())
    }

    /// The printable page as an SVG document at true scale (user units are mm), with a
    /// scale bar and the tag size printed on it.
    pub fn svg(&self) -> Result<String, SimError> {
        let (w, h) = self.paper.size_mm();
        let (rows, cols) = self.paper.grid();
        let left = MARGIN_MM + 4.0;
        let mut s = String::new();
        let _ = writeln!(
            s,
            r##"<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" width="{w}mm" height="{h}mm" viewBox="0 0 {w} {h}">
<title>{fam} calibration sheet ({paper})</title>
<rect x="0" y="0" width="{w}" height="{h}" fill="#ffffff"/>
<g font-family="sans-serif" fill="#000000">
<text x="{left}" y="{y1}" font-size="5">{fam} camera calibration sheet, {paper}: {n} tags, {rows} x {cols}, tag side {tag} mm, pitch {pitch} mm</text>
<text x="{left}" y="{y2}" font-size="3">Print at 100 % (actual size, no fit-to-page). Each tag's black square must measure {tag} mm and the bar {bar} mm.</text>
<text x="{left}" y="{y3}" font-size="3">Keep the sheet flat (glue it to card). Then: traxbox calibrate --images DIR -o camera.toml (docs/build-guide.md).</text>
</g>"##,
            fam = trax_model::FAMILY,
            paper = self.paper.name(),
            n = self.tags.len(),
            tag = self.tag_mm,
            pitch = PITCH_MM,
            bar = SCALE_BAR_MM,
            y1 = MARGIN_MM + 4.0,
            y2 = MARGIN_MM + 10.0,
            y3 = MARGIN_MM + 15.0,
        );
        // Scale bar: 100 mm in 10 mm steps, alternating ink and paper, with end ticks.
        let bar_y = MARGIN_MM + 19.0;
        for k in 0..10 {
            if k % 2 == 0 {
                let _ = writeln!(
                    s,
                    r##"<rect x="{:.2}" y="{bar_y:.2}" width="10" height="2.5" fill="#000000"/>"##,
                    left + 10.0 * k as f64
                );
            }
        }
        let _ = writeln!(
            s,
            r##"<rect x="{left:.2}" y="{bar_y:.2}" width="{SCALE_BAR_MM}" height="2.5" fill="none" stroke="#000000" stroke-width="0.15"/>
<text x="{:.2}" y="{:.2}" font-family="sans-serif" font-size="3">0</text>
<text x="{:.2}" y="{:.2}" font-family="sans-serif" font-size="3">{SCALE_BAR_MM} mm</text>"##,
            left - 0.8,
            bar_y + 6.0,
            left + SCALE_BAR_MM - 6.0,
            bar_y + 6.0,
        );
        for t in &self.tags {
            let grid = TagGrid::new(t.id, self.tag_mm)?;
            let [ox, oy] = t.center_mm;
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
            let _ = writeln!(s, r##"<path d="{d}" fill="#000000"/>"##);
        }
        s.push_str("</svg>\n");
        Ok(s)
    }

    /// Rotation and origin of the sheet frame in the table frame when the sheet lies on the
    /// table centred on the origin (sheet x = table x, sheet y = table -y, z into the table).
    pub fn table_from_sheet(&self) -> (Mat3, [f64; 3]) {
        let (w, h) = self.paper.size_mm();
        (
            [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]],
            [-w / 2.0, h / 2.0, 0.0],
        )
    }

    /// The sheet's tags as flat black tags on the table (sheet centred on the origin).
    pub fn placements(&self) -> Vec<TagPlacement> {
        let (r, o) = self.table_from_sheet();
        self.tags
            .iter()
            .map(|t| {
                let p = mat_vec(&r, [t.center_mm[0], t.center_mm[1], 0.0]);
                let mut tp = TagPlacement::new(t.id, p[0] + o[0], p[1] + o[1], 0.0);
                tp.size_mm = self.tag_mm;
                tp.ink = Ink::Black;
                tp
            })
            .collect()
    }
}

/// One simulated view of a calibration sheet and where the sheet was.
#[derive(Debug, Clone)]
pub struct CalibrationView {
    /// The scene to render (the sheet on a white table, seen by the view's camera).
    pub scene: Scene,
    /// Rotation from the sheet frame to the camera frame.
    pub r: Mat3,
    /// Sheet origin (page top-left corner) in the camera frame, mm.
    pub t: [f64; 3],
}

/// `n` views of `sheet` through `camera`, drawn from `seed`: the camera 15-55 degrees off
/// the sheet's normal in every direction, near enough that the sheet fills most of the frame
/// and often runs past its edges (so tags reach the corners, where distortion is largest),
/// with at least 12 tags wholly in view. The same arguments give the same views.
pub fn calibration_views(
    sheet: &CalibrationSheet,
    camera: &Camera,
    n: usize,
    seed: u64,
) -> Result<Vec<CalibrationView>, SimError> {
    camera.validate()?;
    let mut rng = Rng::new(seed ^ 0xca11_b5a7);
    let (w, h) = sheet.paper.size_mm();
    let tags = sheet.placements();
    // Distance at which the sheet's height fills the frame's height.
    let fill = camera.fy * h / camera.height as f64;
    let mut views = Vec::with_capacity(n);
    let mut attempts = 0;
    while views.len() < n {
        attempts += 1;
        if attempts > 200 * n.max(1) {
            return Err(SimError::BadCamera(
                "no view of the calibration sheet shows 12 tags: the lens is too narrow or too wide for the sheet".into(),
            ));
        }
        let tilt = rng.range(15.0, 55.0);
        let distance = rng.range(0.6, 1.05) * fill;
        let placement = CameraPlacement {
            height_mm: distance * tilt.to_radians().cos(),
            tilt_deg: tilt,
            target_mm: [rng.range(-0.3, 0.3) * w, rng.range(-0.3, 0.3) * h],
            yaw_deg: rng.range(-180.0, 180.0),
        };
        let mut scene = Scene::new(*camera, placement, Scenario::Indirect);
        scene.surface = Surface::Paper;
        scene.texture_seed = rng.next_u64();
        scene.defocus_px = rng.range(0.3, 0.6);
        scene.lighting = Lighting::for_scenario(
            Scenario::Indirect,
            placement.target_mm,
            w,
            placement.target_mm,
            rng.next_u64(),
        );
        scene.tags = tags.clone();
        let in_view = count_in_view(&scene);
        // The optical axis must meet the sheet for the view to be of the sheet at all.
        let centre = pixel_on_table(camera, &placement, camera.cx, camera.cy);
        if in_view < 12 || centre.is_none() {
            continue;
        }
        let (rts, ots) = sheet.table_from_sheet();
        let rcw = placement.camera_from_world();
        let c = placement.center();
        let r = mat_mul(&rcw, &rts);
        let t = mat_vec(&rcw, [ots[0] - c[0], ots[1] - c[1], ots[2] - c[2]]);
        views.push(CalibrationView { scene, r, t });
    }
    Ok(views)
}

/// Tags whose four corners project at least 4 pixels inside the frame.
fn count_in_view(scene: &Scene) -> usize {
    let truth: FrameTruth = crate::render::truth(scene);
    let (w, h) = (scene.camera.width as f64, scene.camera.height as f64);
    truth
        .tags
        .iter()
        .filter(|t| {
            t.corners
                .iter()
                .all(|c| c[0] >= 4.0 && c[1] >= 4.0 && c[0] <= w - 5.0 && c[1] <= h - 5.0)
        })
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn pattern_is_complete_and_neighbour_pairs_are_unique() {
        let ids = id_pattern();
        assert!(
            ids.iter().all(|&i| (i as usize) < DICTIONARY_LEN),
            "{ids:?}"
        );
        let at = |r: i32, c: i32| -> Option<u16> {
            (r >= 0 && c >= 0 && (r as usize) < PATTERN_ROWS && (c as usize) < PATTERN_COLS)
                .then(|| ids[r as usize * PATTERN_COLS + c as usize])
        };
        for (dr, dc) in NEIGHBOURS {
            let mut seen = HashSet::new();
            for r in 0..PATTERN_ROWS as i32 {
                for c in 0..PATTERN_COLS as i32 {
                    if let (Some(a), Some(b)) = (at(r, c), at(r + dr, c + dc)) {
                        assert_ne!(a, b, "neighbours ({r},{c}) and +({dr},{dc}) share ID {a}");
                        assert!(
                            seen.insert((a, b)),
                            "pair ({a},{b}) along ({dr},{dc}) twice"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn sheets_fit_their_paper() {
        for paper in Paper::ALL {
            let s = CalibrationSheet::new(paper);
            let (w, h) = paper.size_mm();
            assert!(s.tags.len() >= 30, "{paper:?}: {} tags", s.tags.len());
            for t in &s.tags {
                for [x, y] in t.corners_mm(s.tag_mm) {
                    assert!(x >= MARGIN_MM && x <= w - MARGIN_MM, "{paper:?} x {x}");
                    assert!(y >= HEADER_MM && y <= h - MARGIN_MM, "{paper:?} y {y}");
                }
            }
        }
        assert_eq!(Paper::from_name("A4"), Ok(Paper::A4));
        assert!(Paper::from_name("a5")
            .unwrap_err()
            .contains("a4, a3 or letter"));
    }

    /// The A4 layout exactly as `traxbox tags calibration-sheet --json` prints it: outside
    /// tools read this text, so a change to the layout type must print it byte for byte.
    const A4_LAYOUT: &str = include_str!("../tests/data/calibration-layout-a4.json");

    #[test]
    fn layout_json_text_is_pinned() {
        let sheet = CalibrationSheet::new(Paper::A4);
        assert_eq!(format!("{}\n", sheet.layout_json()), A4_LAYOUT);
        // The struct itself prints the same text as its JSON value.
        let text = serde_json::to_string(&sheet.layout()).expect("serialises");
        assert_eq!(format!("{text}\n"), A4_LAYOUT);
    }

    #[test]
    fn layouts_round_trip_through_json() {
        let read: Layout = serde_json::from_str(A4_LAYOUT).expect("the pinned text parses");
        assert_eq!(read, CalibrationSheet::new(Paper::A4).layout());
        let text = serde_json::to_string(&read).expect("serialises");
        assert_eq!(format!("{text}\n"), A4_LAYOUT);
        for paper in Paper::ALL {
            let layout = CalibrationSheet::new(paper).layout();
            let text = serde_json::to_string(&layout).expect("serialises");
            let back: Layout = serde_json::from_str(&text).expect("parses");
            assert_eq!(
                (&back.family, back.tag_mm, back.tags.len()),
                (&layout.family, layout.tag_mm, layout.tags.len())
            );
            // serde_json (without its `float_roundtrip` feature) may read a decimal such as
            // Letter's 12.950000000000003 one unit in the last place off.
            for (b, t) in back.tags.iter().zip(&layout.tags) {
                assert_eq!(b.id, t.id, "{paper:?}");
                for (p, q) in b
                    .corners_mm
                    .iter()
                    .flatten()
                    .zip(t.corners_mm.iter().flatten())
                {
                    assert!((p - q).abs() <= 1e-12 * q.abs(), "{paper:?}: {p} != {q}");
                }
            }
        }
    }
}
