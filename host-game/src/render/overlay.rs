//! The debug overlay: every tag the box reports, with its ID, track number and state.

use tiny_skia::PathBuilder;

use super::{text, Renderer, Scene};
use crate::game::Vec2;

/// Colour of a tag whose pose was measured through a cover (part of its outline hidden).
const COVERED: [u8; 3] = [255, 120, 255];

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
            // A pose measured through a cover is drawn in its own colour, thinner.
            let (rgb, width) = if t.cover.is_some() {
                (COVERED, 1.0)
            } else {
                ([0, 255, 255], 1.5)
            };
            if let Some(path) = pb.finish() {
                self.line(&path, rgb, 255, width);
            }
            let st = match t.state {
                crate::game::TagState::Seen => "seen",
                crate::game::TagState::Occluded => "occl",
                crate::game::TagState::Lifted => "lift",
                crate::game::TagState::InHand => "in hand",
            };
            // A pose measured through a cover says how much of the outline it saw.
            let seen = t
                .cover
                .map(|c| format!(" {}%", c.outline_seen))
                .unwrap_or_default();
            let l1 = format!(
                "{}/{} {st}{}{seen}",
                t.id,
                t.track,
                if t.remembered { "*" } else { "" }
            );
            let l2 = format!("{:.0},{:.0} {:.0}", x, y, th);
            text::draw(&mut self.pixmap, px as i32 + 6, py as i32 + 4, 1, rgb, &l1);
            text::draw(
                &mut self.pixmap,
                px as i32 + 6,
                py as i32 + 13,
                1,
                [180, 255, 255],
                &l2,
            );
        }
        let label =
            "DEBUG: id/track state, x,y mm theta deg (* = remembered pose, N% = outline seen)";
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
