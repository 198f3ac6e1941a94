//! Track pieces in the board view: tiles, rails and connectors, joins (made and just
//! broken) and the next connection the train needs.

use tiny_skia::PathBuilder;

use super::{kind_colour, text, Renderer, BROKEN, GHOST_ALPHA, JOINED, NEXT, RAIL, TRACK};
use crate::game::{GameState, Piece, Presence, TrackKind, Vec2};

impl Renderer {
    pub(super) fn draw_piece(&mut self, p: &Piece, tile: f32) {
        let alpha = match p.presence {
            Presence::Seen => 255,
            Presence::Ghost | Presence::Missing => GHOST_ALPHA,
            Presence::Lifted => 170,
        };
        let h = tile / 2.0;
        let corners =
            [(-h, -h), (h, -h), (h, h), (-h, h)].map(|(u, v)| p.pose.apply(Vec2::new(u, v)));
        if let Some(path) = self.polygon(&corners) {
            self.fill(&path, kind_colour(p.kind), alpha);
            let edge = if p.presence == Presence::Lifted {
                [255, 255, 255]
            } else {
                [24, 24, 24]
            };
            self.line(&path, edge, alpha, 1.5);
        }
        let paths: &[(u8, u8)] = match p.kind {
            TrackKind::Straight => &[(0, 2)],
            TrackKind::Turn => &[(0, 1)],
            TrackKind::Crossing => &[(0, 2), (1, 3)],
            TrackKind::Random => &[(0, 2), (1, 3), (0, 1), (1, 2), (2, 3), (3, 0)],
            TrackKind::Station => &[],
        };
        let s = self.view.scale;
        let mut bed = PathBuilder::new();
        let mut rails = PathBuilder::new();
        for &(a, b) in paths {
            self.add_segment(&mut bed, p, a, b, tile, 0.0);
            self.add_segment(&mut rails, p, a, b, tile, 0.12 * tile);
            self.add_segment(&mut rails, p, a, b, tile, -0.12 * tile);
        }
        if p.kind == TrackKind::Station {
            // Half a track from the platform (tile centre) out through edge 0.
            let a = p.pose.apply(Vec2::new(-0.1 * tile, 0.0));
            let b = p.pose.apply(Vec2::new(h, 0.0));
            let (ax, ay) = self.view.to_px(a);
            let (bx, by) = self.view.to_px(b);
            bed.move_to(ax, ay);
            bed.line_to(bx, by);
            for off in [0.12 * tile, -0.12 * tile] {
                let a = p.pose.apply(Vec2::new(-0.1 * tile, off));
                let b = p.pose.apply(Vec2::new(h, off));
                let (ax, ay) = self.view.to_px(a);
                let (bx, by) = self.view.to_px(b);
                rails.move_to(ax, ay);
                rails.line_to(bx, by);
            }
            // The station building behind the platform.
            let roof = [(-0.45, -0.4), (-0.15, -0.4), (-0.15, 0.4), (-0.45, 0.4)]
                .map(|(u, v)| p.pose.apply(Vec2::new(u * tile, v * tile)));
            if let Some(path) = self.polygon(&roof) {
                self.fill(&path, [120, 60, 40], alpha);
            }
        }
        if let Some(path) = bed.finish() {
            self.line(&path, TRACK, alpha, 0.36 * tile * s);
        }
        if let Some(path) = rails.finish() {
            let w = (0.045 * tile * s).max(1.0);
            self.line(&path, RAIL, alpha, w);
        }
        if p.kind == TrackKind::Random {
            let (x, y) = self.view.to_px(p.pose.pos);
            let sc = ((tile * s) / 24.0).max(1.0) as u32;
            let hw = (text::GLYPH * sc) as f32 / 2.0;
            text::draw(
                &mut self.pixmap,
                (x - hw) as i32,
                (y - hw) as i32,
                sc,
                [255, 255, 255],
                "?",
            );
        }
    }

    /// Adds the path from edge `a` to edge `b` of piece `p`, shifted sideways by `off` mm
    /// (positive to the left of travel from `a`), to `pb`: a line for opposite edges, a
    /// quarter circle as one cubic Bezier for adjacent ones.
    pub(super) fn add_segment(
        &self,
        pb: &mut PathBuilder,
        p: &Piece,
        a: u8,
        b: u8,
        tile: f32,
        off: f32,
    ) {
        use crate::game::track::edge_dir;
        let h = tile / 2.0;
        let (da, db) = (edge_dir(a), edge_dir(b));
        let px = |v: Vec2| self.view.to_px(p.pose.apply(v));
        if (a + 2) % 4 == b {
            let side = Vec2::new(da.y, -da.x) * off;
            let (x0, y0) = px(da * h + side);
            let (x1, y1) = px(db * h + side);
            pb.move_to(x0, y0);
            pb.line_to(x1, y1);
            return;
        }
        // Centre on the shared corner; radius r from it to both edge midpoints.
        let centre = (da + db) * h;
        let sign = db.cross(da).signum();
        let r = h + off * sign;
        let (u0, u1) = (-db, -da);
        // Quarter circle: control points at 0.5523 r along the tangents.
        let k = 0.552_284_8 * r;
        let p0 = centre + u0 * r;
        let p3 = centre + u1 * r;
        let p1 = p0 + u1 * k;
        let p2 = p3 + u0 * k;
        let (x0, y0) = px(p0);
        let (x1, y1) = px(p1);
        let (x2, y2) = px(p2);
        let (x3, y3) = px(p3);
        pb.move_to(x0, y0);
        pb.cubic_to(x1, y1, x2, y2, x3, y3);
    }

    pub(super) fn draw_joins(&mut self, game: &GameState, tile: f32) {
        let s = self.view.scale;
        for p in &game.pieces {
            for c in &p.connectors {
                let (x, y) = self.view.to_px(c.pos);
                let (rgb, r) = if c.joined.is_some() {
                    (JOINED, 0.09 * tile * s)
                } else {
                    ([120, 120, 120], 0.05 * tile * s)
                };
                if let Some(path) = PathBuilder::from_circle(x, y, r.max(1.5)) {
                    let a = if p.presence == Presence::Seen {
                        255
                    } else {
                        GHOST_ALPHA
                    };
                    self.fill(&path, rgb, a);
                }
            }
        }
    }

    /// Joins that broke a moment ago: a red ring at each connector, fading, so the player
    /// sees which connection came apart.
    pub(super) fn draw_broken_joins(&mut self, game: &GameState, tile: f32) {
        let s = self.view.scale;
        for b in &game.broken_joins {
            let fade = (1.0 - b.age_s / crate::game::BROKEN_JOIN_SHOW_S).clamp(0.0, 1.0);
            let alpha = (255.0 * fade) as u8;
            let r = (0.12 + 0.1 * (1.0 - fade)) * tile * s;
            for at in [b.a, b.b] {
                let (x, y) = self.view.to_px(at);
                if let Some(path) = PathBuilder::from_circle(x, y, r.max(2.0)) {
                    self.line(&path, BROKEN, alpha, (0.04 * tile * s).max(2.0));
                }
            }
        }
    }

    pub(super) fn draw_next(&mut self, game: &GameState, tile: f32) {
        let Some(n) = game.next_connection else {
            return;
        };
        let s = self.view.scale;
        // Pulse with game time so the highlight catches the eye.
        let pulse = 0.75 + 0.25 * (game.time_s * 6.0).sin();
        let (x, y) = self.view.to_px(n.pos);
        if let Some(path) = PathBuilder::from_circle(x, y, 0.22 * tile * s * pulse) {
            self.line(&path, NEXT, 255, (0.05 * tile * s).max(2.0));
        }
        // An outline of where the next tile goes.
        let c = n.pos + n.dir * (tile / 2.0);
        let u = n.dir * (tile / 2.0);
        let v = Vec2::new(-n.dir.y, n.dir.x) * (tile / 2.0);
        let pts = [c - u - v, c + u - v, c + u + v, c - u + v];
        if let Some(path) = self.polygon(&pts) {
            self.fill(&path, NEXT, 40);
            self.line(&path, NEXT, 200, 1.5);
        }
    }
}
