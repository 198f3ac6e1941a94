//! The board view: the board and its tile grid, the tags the game does not use as pieces,
//! then the pieces, joins, train and overlays on top, in that order.

use tiny_skia::{PathBuilder, Rect, Transform};

use super::draw::paint;
use super::{Renderer, Scene, BACKGROUND, BOARD};
use crate::game::{Piece, PieceId, Presence, Vec2};

impl Renderer {
    pub(super) fn draw_board_view(&mut self, scene: &Scene<'_>) {
        let a = self.board_area;
        if let Some(r) = Rect::from_xywh(a.x, a.y, a.w, a.h) {
            self.pixmap
                .fill_rect(r, &paint(BACKGROUND, 255), Transform::identity(), None);
        }
        let game = scene.game;
        let tile = game
            .board
            .map(|g| g.tile_mm)
            .unwrap_or(trax_model::tag::SPEC_SIDE_MM);
        if let Some(grid) = game.board {
            let c = grid.corners;
            if let Some(p) =
                self.polygon(&[c.upper_left, c.upper_right, c.lower_right, c.lower_left])
            {
                self.fill(&p, BOARD, 255);
                self.line(&p, [200, 210, 200], 255, 2.0);
            }
            // Tile grid.
            let h = grid.tile_mm / 2.0;
            let mut pb = PathBuilder::new();
            for col in 0..=grid.cols {
                let a =
                    grid.origin + grid.axis_u * (col as f32 * grid.tile_mm - h) - grid.axis_v * h;
                let b = a + grid.axis_v * (grid.rows as f32 * grid.tile_mm);
                let (ax, ay) = self.view.to_px(a);
                let (bx, by) = self.view.to_px(b);
                pb.move_to(ax, ay);
                pb.line_to(bx, by);
            }
            for row in 0..=grid.rows {
                let a =
                    grid.origin + grid.axis_v * (row as f32 * grid.tile_mm - h) - grid.axis_u * h;
                let b = a + grid.axis_u * (grid.cols as f32 * grid.tile_mm);
                let (ax, ay) = self.view.to_px(a);
                let (bx, by) = self.view.to_px(b);
                pb.move_to(ax, ay);
                pb.line_to(bx, by);
            }
            if let Some(p) = pb.finish() {
                self.line(&p, [96, 118, 98], 255, 1.0);
            }
        } else if let Some(c) = scene.table.board_corners() {
            if let Some(p) =
                self.polygon(&[c.upper_left, c.upper_right, c.lower_right, c.lower_left])
            {
                self.line(&p, [200, 210, 200], 160, 2.0);
            }
        }
        // Tags the game does not use as pieces (board, start, spares before a game): outlines.
        let piece_keys: Vec<(u16, u16)> = game
            .pieces
            .iter()
            .filter_map(|p| match p.id {
                PieceId::Tag(k) => Some((k.id, k.track)),
                PieceId::Station => None,
            })
            .collect();
        for t in scene.table.tags() {
            if piece_keys.contains(&(t.id, t.track)) {
                continue;
            }
            let Some([x, y, th]) = t.planar else { continue };
            let pose = crate::game::Pose::new(x, y, th);
            let h = tile / 2.0;
            let pts =
                [(-h, -h), (h, -h), (h, h), (-h, h)].map(|(u, v)| pose.apply(Vec2::new(u, v)));
            if let Some(p) = self.polygon(&pts) {
                let alpha = if t.state == crate::game::TagState::Seen {
                    255
                } else {
                    110
                };
                self.fill(&p, [230, 230, 225], alpha);
                let inner = [(-0.6, -0.6), (0.6, -0.6), (0.6, 0.6), (-0.6, 0.6)]
                    .map(|(u, v)| pose.apply(Vec2::new(u * h, v * h)));
                if let Some(q) = self.polygon(&inner) {
                    self.fill(&q, [20, 20, 20], alpha);
                }
            }
        }
        // Pieces: solid ones over ghosts, so a ghost never hides a real track.
        let mut order: Vec<&Piece> = game.pieces.iter().collect();
        order.sort_by_key(|p| match p.presence {
            Presence::Ghost | Presence::Missing => 0,
            Presence::Seen => 1,
            Presence::Lifted => 2,
        });
        for p in order {
            self.draw_piece(p, tile);
        }
        self.draw_joins(game, tile);
        self.draw_broken_joins(game, tile);
        self.draw_next(game, tile);
        self.draw_train(game, tile);
        self.draw_score_popup(game, tile);
        if scene.debug {
            self.draw_debug(scene);
        }
    }
}
