//! The train in the board view and the score popup of the piece it crossed last.

use tiny_skia::PathBuilder;

use super::{text, Renderer, NEXT, TRAIN};
use crate::game::{GameState, Vec2};

impl Renderer {
    pub(super) fn draw_train(&mut self, game: &GameState, tile: f32) {
        let Some(t) = game.train else { return };
        let d = Vec2::from_angle_deg(t.heading_deg);
        let n = Vec2::new(-d.y, d.x);
        let (l, w) = (0.3 * tile, 0.2 * tile);
        let c = t.pos;
        let body = [
            c - d * l - n * w,
            c + d * (l * 0.6) - n * w,
            c + d * l,
            c + d * (l * 0.6) + n * w,
            c - d * l + n * w,
        ];
        let alpha = if t.carried { 150 } else { 255 };
        if let Some(path) = self.polygon(&body) {
            self.fill(&path, TRAIN, alpha);
            self.line(&path, [60, 0, 0], alpha, 1.5);
        }
        // Cab window: shows the heading.
        let (x, y) = self.view.to_px(c + d * (l * 0.35));
        if let Some(path) = PathBuilder::from_circle(x, y, 0.07 * tile * self.view.scale) {
            self.fill(&path, [255, 240, 200], alpha);
        }
    }

    pub(super) fn draw_score_popup(&mut self, game: &GameState, tile: f32) {
        let Some(last) = game.last_piece else { return };
        let age = game.time_s - last.time_s;
        if !(0.0..1.6).contains(&age) {
            return;
        }
        // Rises from the piece as it fades from memory.
        let (x, y) = self.view.to_px(last.pos);
        let sc = ((tile * self.view.scale) / 26.0).clamp(1.0, 4.0) as u32;
        let label = format!("+{}", last.points);
        let lw = text::width(&label, sc) as f32;
        let y = y - age * 24.0 - (tile * self.view.scale) * 0.4;
        text::draw(
            &mut self.pixmap,
            (x - lw / 2.0 + 1.0) as i32,
            y as i32 + 1,
            sc,
            [0, 0, 0],
            &label,
        );
        text::draw(
            &mut self.pixmap,
            (x - lw / 2.0) as i32,
            y as i32,
            sc,
            NEXT,
            &label,
        );
    }
}
