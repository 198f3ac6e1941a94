//! Marker matching: a view's detections and the sheet layout in; which layout tag each
//! detection is, and the view's `(sheet mm, pixel)` corner pairs, out.

use super::homography::{apply, homography};
use super::layout::{Layout, LayoutTag};
use nalgebra::Matrix3;

/// One detected tag: ID and image corners TL, TR, BR, BL (distorted pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seen {
    /// Dictionary ID.
    pub id: u16,
    /// Corners in pixels.
    pub corners: [[f64; 2]; 4],
}

/// Centre of a layout tag, mm: the mean of its corners.
fn centre(t: &LayoutTag) -> [f64; 2] {
    let c = &t.corners_mm;
    [
        (c[0][0] + c[1][0] + c[2][0] + c[3][0]) / 4.0,
        (c[0][1] + c[1][1] + c[2][1] + c[3][1]) / 4.0,
    ]
}

/// A tag's corners TL, TR, BR, BL in its own frame: half sides, y toward the slot.
const UNIT_SQUARE: [[f64; 2]; 4] = [[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]];

/// Which layout tag each detection is: `result[i]` is the layout index of `seen[i]`, or
/// `None` when it cannot be told. A tag is placed by its neighbours in the image (within
/// about two tag sides): the ID and relative position of any one neighbour pick its place
/// among the layout tags of its ID, so any part of the sheet with two neighbouring tags is
/// enough. Two detections claiming one place are both dropped.
pub fn match_layout(layout: &Layout, seen: &[Seen]) -> Vec<Option<usize>> {
    // Image -> tag frame (half sides, y toward the slot) of every detection.
    let frames: Vec<Option<(Matrix3<f64>, [f64; 2])>> = seen
        .iter()
        .map(|s| {
            let h = homography(&UNIT_SQUARE, &s.corners)?;
            let c = apply(&h, [0.0, 0.0])?;
            Some((h.try_inverse()?, c))
        })
        .collect();
    let centres: Vec<[f64; 2]> = layout.tags.iter().map(centre).collect();
    let mut out = vec![None; seen.len()];
    for (i, s) in seen.iter().enumerate() {
        let Some((inv, _)) = &frames[i] else { continue };
        let mut votes: Vec<(usize, usize)> = Vec::new();
        for (j, e) in seen.iter().enumerate() {
            let Some((_, ce)) = frames[j] else { continue };
            if i == j {
                continue;
            }
            let Some([a, b]) = apply(inv, ce) else {
                continue;
            };
            if a * a + b * b > 25.0 {
                continue;
            }
            for (l, lt) in layout.tags.iter().enumerate() {
                if lt.id != s.id {
                    continue;
                }
                let c = &lt.corners_mm;
                let ex = [(c[1][0] - c[0][0]) / 2.0, (c[1][1] - c[0][1]) / 2.0];
                let ey = [(c[0][0] - c[3][0]) / 2.0, (c[0][1] - c[3][1]) / 2.0];
                let side = 2.0 * (ex[0].hypot(ex[1]) + ey[0].hypot(ey[1])) / 2.0;
                let p = [
                    centres[l][0] + a * ex[0] + b * ey[0],
                    centres[l][1] + a * ex[1] + b * ey[1],
                ];
                let hit = layout.tags.iter().zip(&centres).any(|(m, cm)| {
                    m.id == e.id && (cm[0] - p[0]).hypot(cm[1] - p[1]) < 0.35 * side
                });
                if hit {
                    match votes.iter_mut().find(|v| v.0 == l) {
                        Some(v) => v.1 += 1,
                        None => votes.push((l, 1)),
                    }
                }
            }
        }
        votes.sort_by_key(|v| std::cmp::Reverse(v.1));
        match votes.as_slice() {
            [(l, _)] => out[i] = Some(*l),
            [(l, n1), (_, n2), ..] if n1 > n2 => out[i] = Some(*l),
            _ => {}
        }
    }
    for i in 0..out.len() {
        if let Some(l) = out[i] {
            let dup: Vec<usize> = (0..out.len()).filter(|&k| out[k] == Some(l)).collect();
            if dup.len() > 1 {
                for k in dup {
                    out[k] = None;
                }
            }
        }
    }
    out
}

/// The corners of one view matched to the sheet: `(sheet mm, image pixel)` pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewPoints {
    /// Name shown in reports (the image file).
    pub name: String,
    /// Sheet-plane point (mm) and its pixel, four per matched tag.
    pub points: Vec<([f64; 2], [f64; 2])>,
    /// Layout tag index of each group of four points.
    pub tags: Vec<usize>,
}

impl ViewPoints {
    /// Matches `seen` against `layout` and keeps the identified tags' corners.
    pub fn new(name: &str, layout: &Layout, seen: &[Seen]) -> ViewPoints {
        let m = match_layout(layout, seen);
        let mut points = Vec::new();
        let mut tags = Vec::new();
        for (s, l) in seen.iter().zip(m) {
            if let Some(l) = l {
                for k in 0..4 {
                    points.push((layout.tags[l].corners_mm[k], s.corners[k]));
                }
                tags.push(l);
            }
        }
        ViewPoints {
            name: name.to_string(),
            points,
            tags,
        }
    }
}
