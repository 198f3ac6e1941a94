//! Pixel primitives: paths in pixels (or board mm through the board view) in, strokes and
//! fills on the pixmap out.

use tiny_skia::{FillRule, LineCap, Paint, Path, PathBuilder, Pixmap, Rect, Stroke, Transform};

use super::{Area, Renderer};
use crate::game::Vec2;

pub(super) fn paint(rgb: [u8; 3], alpha: u8) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(rgb[0], rgb[1], rgb[2], alpha);
    p.anti_alias = true;
    p
}

pub(super) fn stroke(width: f32) -> Stroke {
    Stroke {
        width,
        line_cap: LineCap::Round,
        ..Stroke::default()
    }
}
impl Renderer {
    pub(super) fn fill(&mut self, path: &Path, rgb: [u8; 3], alpha: u8) {
        self.pixmap.fill_path(
            path,
            &paint(rgb, alpha),
            FillRule::Winding,
            Transform::identity(),
            None,
        );
    }

    pub(super) fn line(&mut self, path: &Path, rgb: [u8; 3], alpha: u8, width: f32) {
        self.pixmap.stroke_path(
            path,
            &paint(rgb, alpha),
            &stroke(width),
            Transform::identity(),
            None,
        );
    }

    pub(super) fn polygon(&self, pts: &[Vec2]) -> Option<Path> {
        let mut pb = PathBuilder::new();
        for (i, p) in pts.iter().enumerate() {
            let (x, y) = self.view.to_px(*p);
            if i == 0 {
                pb.move_to(x, y);
            } else {
                pb.line_to(x, y);
            }
        }
        pb.close();
        pb.finish()
    }
}

/// Draws a filled rectangle of `rgb` (opaque), clipped; for panels and banners.
pub(crate) fn fill_rect(p: &mut Pixmap, a: Area, rgb: [u8; 3], alpha: u8) {
    if let Some(r) = Rect::from_xywh(a.x, a.y, a.w, a.h) {
        p.fill_rect(r, &paint(rgb, alpha), Transform::identity(), None);
    }
}

/// Strokes a polyline of pixel points.
pub(crate) fn polyline(
    p: &mut Pixmap,
    pts: &[(f32, f32)],
    close: bool,
    rgb: [u8; 3],
    alpha: u8,
    width: f32,
) {
    if let Some(path) = poly_path(pts, close) {
        p.stroke_path(
            &path,
            &paint(rgb, alpha),
            &stroke(width),
            Transform::identity(),
            None,
        );
    }
}

/// Fills a polygon of pixel points.
pub(crate) fn fill_poly(p: &mut Pixmap, pts: &[(f32, f32)], rgb: [u8; 3], alpha: u8) {
    if let Some(path) = poly_path(pts, true) {
        p.fill_path(
            &path,
            &paint(rgb, alpha),
            FillRule::Winding,
            Transform::identity(),
            None,
        );
    }
}

fn poly_path(pts: &[(f32, f32)], close: bool) -> Option<Path> {
    if pts.len() < 2 || pts.iter().any(|p| !(p.0.is_finite() && p.1.is_finite())) {
        return None;
    }
    let mut pb = PathBuilder::new();
    pb.move_to(pts[0].0, pts[0].1);
    for p in &pts[1..] {
        pb.line_to(p.0, p.1);
    }
    if close {
        pb.close();
    }
    pb.finish()
}
