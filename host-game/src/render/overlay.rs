//! The debug overlay: every tag the box reports, with its ID, track number and state.

use tiny_skia::PathBuilder;

use super::{text, Renderer, Scene};
use crate::game::Vec2;

impl Renderer {
    pub(super) fn draw_debug(&mut self, scene: &Scene<'_>) {
        for t in scene.table.tags() {
            let Some([x, y, th]) = t.planar else { continue };
            let (px, py) = self.view.to_px(Vec2::new(x, y));
            let d = Vec2::from_angle_deg(th);
            let mut pb = PathBuilder::new();
            pb.move_to(px - 5.0, py);
            pb.line_to(px + 5.0, py);
            pb.move_to(px, py - 5.0);
            pb.line_to(px, py + 5.0);
            pb.move_to(px, py);
            pb.line_to(px + d.x * 18.0, py + d.y * 18.0);
            if let Some(path) = pb.finish() {
                self.line(&path, [0, 255, 255], 255, 1.5);
            }
            let st = match t.state {
                crate::game::TagState::Seen => "seen",
                crate::game::TagState::Occluded => "occl",
                crate::game::TagState::Lifted => "lift",
            };
            let l1 = format!(
                "{}/{} {st}{}",
                t.id,
                t.track,
                if t.remembered { "*" } else { "" }
            );
            let l2 = format!("{:.0},{:.0} {:.0}", x, y, th);
            text::draw(
                &mut self.pixmap,
                px as i32 + 6,
                py as i32 + 4,
                1,
                [0, 255, 255],
                &l1,
            );
            text::draw(
                &mut self.pixmap,
                px as i32 + 6,
                py as i32 + 13,
                1,
                [180, 255, 255],
                &l2,
            );
        }
        let label = "DEBUG: id/track state, x,y mm theta deg (* = remembered pose)";
        let a = self.board_area;
        text::draw(
            &mut self.pixmap,
            a.x as i32 + 6,
            (a.y + a.h) as i32 - 12,
            1,
            [0, 255, 255],
            label,
        );
    }
}
