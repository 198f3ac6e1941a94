//! The camera view: the board scene projected through the box's camera, as the box sees it.
//!
//! Board points (mm, z into the table) go through the Board message's camera-from-board
//! transform and the Hello intrinsics with all five distortion coefficients (the model
//! crate's lens, the one the box measured with), then scale from the camera's image into
//! the view's area.

use tiny_skia::Pixmap;

use super::{fill_poly, fill_rect, kind_colour, polyline, text, Area, Scene};
use super::{BACKGROUND, BOARD, GHOST_ALPHA, JOINED, NEXT, RAIL, TRACK, TRAIN};
use crate::game::{Presence, TrackKind, Vec2};
use crate::table::{rotvec_to_matrix, TableModel};
use trax_model::board::board_to_camera;
use trax_model::CameraModel;

/// Board mm -> camera-view pixels for one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraProjection {
    r: [[f32; 3]; 3],
    t: [f32; 3],
    lens: CameraModel<f32>,
    scale: f32,
    offset: (f32, f32),
}

impl CameraProjection {
    /// The projection from the box's Hello and Board, or None until both have arrived.
    pub fn from_table(table: &TableModel, area: Area) -> Option<Self> {
        let h = table.hello()?;
        let b = table.board()?;
        let lens = CameraModel {
            fx: h.fx,
            fy: h.fy,
            cx: h.cx,
            cy: h.cy,
            dist: h.dist,
        };
        if !(lens.is_valid() && h.width > 0 && h.height > 0) {
            return None;
        }
        let scale = (area.w / f32::from(h.width)).min(area.h / f32::from(h.height));
        Some(Self {
            r: rotvec_to_matrix(b.camera_from_board.rotvec_rad()),
            t: b.camera_from_board.t_mm(),
            lens,
            scale,
            offset: (
                area.x + (area.w - f32::from(h.width) * scale) / 2.0,
                area.y + (area.h - f32::from(h.height) * scale) / 2.0,
            ),
        })
    }

    /// View pixel of board point (x, y, z) (z into the table), or None behind the camera.
    pub fn project(&self, p: [f32; 3]) -> Option<(f32, f32)> {
        let c = board_to_camera(&self.r, self.t, p);
        if c[2] < 1.0 {
            return None;
        }
        let [u, v] = self.lens.project(c);
        Some((
            self.offset.0 + u * self.scale,
            self.offset.1 + v * self.scale,
        ))
    }

    fn flat(&self, p: Vec2) -> Option<(f32, f32)> {
        self.project([p.x, p.y, 0.0])
    }
}

fn project_all(proj: &CameraProjection, pts: &[Vec2]) -> Option<Vec<(f32, f32)>> {
    pts.iter().map(|p| proj.flat(*p)).collect()
}

/// Draws the camera view into `area`.
pub(super) fn draw(p: &mut Pixmap, area: Area, proj: Option<&CameraProjection>, scene: &Scene<'_>) {
    fill_rect(p, area, [10, 10, 12], 255);
    let Some(proj) = proj else {
        text::draw(
            p,
            area.x as i32 + 8,
            (area.y + area.h / 2.0) as i32,
            1,
            [160, 160, 160],
            "camera view: waiting for",
        );
        text::draw(
            p,
            area.x as i32 + 8,
            (area.y + area.h / 2.0) as i32 + 10,
            1,
            [160, 160, 160],
            "the box's optics and board",
        );
        return;
    };
    fill_rect(p, area, BACKGROUND, 255);
    let game = scene.game;
    let tile = game.board.map(|g| g.tile_mm).unwrap_or(50.0);
    if let Some(c) = game
        .board
        .map(|g| g.corners)
        .or_else(|| scene.table.board_corners())
    {
        if let Some(q) = project_all(
            proj,
            &[c.upper_left, c.upper_right, c.lower_right, c.lower_left],
        ) {
            fill_poly(p, &q, BOARD, 255);
            polyline(p, &q, true, [200, 210, 200], 255, 1.5);
        }
    }
    let h = tile / 2.0;
    for piece in &game.pieces {
        let alpha = match piece.presence {
            Presence::Seen => 255,
            Presence::Ghost | Presence::Missing => GHOST_ALPHA,
            Presence::Lifted => 170,
        };
        let corners =
            [(-h, -h), (h, -h), (h, h), (-h, h)].map(|(u, v)| piece.pose.apply(Vec2::new(u, v)));
        if let Some(q) = project_all(proj, &corners) {
            fill_poly(p, &q, kind_colour(piece.kind), alpha);
        }
        let paths: &[(u8, u8)] = match piece.kind {
            TrackKind::Straight => &[(0, 2)],
            TrackKind::Turn => &[(0, 1)],
            TrackKind::Crossing | TrackKind::Random => &[(0, 2), (1, 3)],
            TrackKind::Station => &[(2, 0)],
        };
        for &(a, b) in paths {
            let seg = crate::game::Segment::new(a, b, tile);
            let n = 8;
            let pts: Option<Vec<(f32, f32)>> = (0..=n)
                .map(|i| {
                    let (pt, _) = piece.point_on(&seg, seg.length() * i as f32 / n as f32);
                    proj.flat(pt)
                })
                .collect();
            if let Some(pts) = pts {
                // Width from the projected tile size, so near tracks look wider.
                let w = pts
                    .first()
                    .zip(pts.last())
                    .map(|(a, b)| ((a.0 - b.0).hypot(a.1 - b.1) * 0.3).clamp(1.0, 12.0))
                    .unwrap_or(2.0);
                polyline(p, &pts, false, TRACK, alpha, w);
                polyline(p, &pts, false, RAIL, alpha, (w * 0.2).max(1.0));
            }
        }
        for c in &piece.connectors {
            if c.joined.is_some() {
                if let Some((x, y)) = proj.flat(c.pos) {
                    fill_rect(
                        p,
                        Area {
                            x: x - 2.0,
                            y: y - 2.0,
                            w: 4.0,
                            h: 4.0,
                        },
                        JOINED,
                        255,
                    );
                }
            }
        }
    }
    if let Some(n) = game.next_connection {
        let c = n.pos + n.dir * h;
        let u = n.dir * h;
        let v = Vec2::new(-n.dir.y, n.dir.x) * h;
        if let Some(q) = project_all(proj, &[c - u - v, c + u - v, c + u + v, c - u + v]) {
            polyline(p, &q, true, NEXT, 220, 1.5);
        }
    }
    if let Some(t) = game.train {
        let d = Vec2::from_angle_deg(t.heading_deg);
        let nrm = Vec2::new(-d.y, d.x);
        let (l, w) = (0.3 * tile, 0.2 * tile);
        let c = t.pos;
        // The train stands 15 mm tall: its roof projects a little toward the camera.
        let base = [
            c - d * l - nrm * w,
            c + d * l - nrm * w,
            c + d * l + nrm * w,
            c - d * l + nrm * w,
        ];
        let roof: Option<Vec<(f32, f32)>> = base
            .iter()
            .map(|b| proj.project([b.x, b.y, -15.0]))
            .collect();
        if let (Some(b), Some(r)) = (project_all(proj, &base), roof) {
            fill_poly(p, &b, [120, 20, 20], 255);
            fill_poly(p, &r, TRAIN, 255);
        }
    }
    if scene.debug {
        for t in scene.table.tags() {
            if let Some([x, y, _]) = t.planar {
                if let Some((u, v)) = proj.flat(Vec2::new(x, y)) {
                    text::draw(
                        p,
                        u as i32 + 3,
                        v as i32 - 3,
                        1,
                        [0, 255, 255],
                        &format!("{}", t.id),
                    );
                }
            }
        }
    }
    polyline(
        p,
        &[
            (area.x, area.y),
            (area.x + area.w, area.y),
            (area.x + area.w, area.y + area.h),
            (area.x, area.y + area.h),
        ],
        true,
        [90, 90, 100],
        255,
        1.0,
    );
    text::draw(
        p,
        area.x as i32 + 4,
        area.y as i32 + 4,
        1,
        [200, 200, 200],
        "camera view",
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use trax_wire::{Board, CameraPose, Hello, Msg};

    /// A table whose box looks straight down from 700 mm above board point (210, 150),
    /// through a lens with distortion `dist`, drawn 1:1 into a 640 x 480 area.
    fn projection(dist: [f32; 5]) -> CameraProjection {
        let mut t = TableModel::new();
        t.apply(&Msg::Hello(Hello {
            protocol: trax_wire::PROTOCOL_VERSION,
            firmware: trax_wire::heapless::String::new(),
            width: 640,
            height: 480,
            fx: 560.0,
            fy: 560.0,
            cx: 319.5,
            cy: 239.5,
            dist,
            tag_size_mm: 50.0,
            family: trax_wire::heapless::String::new(),
            codes: trax_wire::heapless::Vec::new(),
        }));
        t.apply(&Msg::Board(Board {
            camera_from_board: CameraPose::from_rotvec_mm([0.0; 3], [-210.0, -150.0, 700.0])
                .expect("in range"),
            corners: [[0, 0], [4200, 0], [4200, 3000], [0, 3000]],
        }));
        let area = Area {
            x: 0.0,
            y: 0.0,
            w: 640.0,
            h: 480.0,
        };
        CameraProjection::from_table(&t, area).expect("hello and board")
    }

    #[test]
    fn camera_view_applies_all_five_distortion_coefficients() {
        // Board corner (0, 0) is 210 mm left and 150 mm up of the optical axis at 700 mm:
        // normalised (-0.3, -0.2142857).
        let (x, y) = (-210.0f32 / 700.0, -150.0f32 / 700.0);
        let pinhole = projection([0.0; 5]).project([0.0, 0.0, 0.0]).unwrap();
        assert!(
            (pinhole.0 - (319.5 + 560.0 * x)).abs() < 1e-3,
            "{pinhole:?}"
        );
        assert!(
            (pinhole.1 - (239.5 + 560.0 * y)).abs() < 1e-3,
            "{pinhole:?}"
        );
        // Tangential p1 = 0.01 alone moves the point by fx (2 p1 x y, p1 (r2 + 2 y^2)):
        // 0.72 px right and 1.28 px down of the pinhole pixel; a k1/k2-only view ignored it.
        let p1 = projection([0.0, 0.0, 0.01, 0.0, 0.0])
            .project([0.0, 0.0, 0.0])
            .unwrap();
        let (r2, dx, dy) = (
            x * x + y * y,
            2.0 * 0.01 * x * y,
            0.01 * (x * x + 3.0 * y * y),
        );
        assert!((r2 - 0.1359).abs() < 1e-4);
        assert!((p1.0 - pinhole.0 - 560.0 * dx).abs() < 1e-3, "{p1:?}");
        assert!((p1.1 - pinhole.1 - 560.0 * dy).abs() < 1e-3, "{p1:?}");
        assert!((560.0 * dx - 0.72).abs() < 0.01 && (560.0 * dy - 1.2754).abs() < 0.01);
        // k3 counts too: r^6 = 0.00251 of 0.5 moves x by 560 * 0.3 * 0.5 * 0.00251 = 0.21 px.
        let k3 = projection([0.0, 0.0, 0.0, 0.0, 0.5])
            .project([0.0, 0.0, 0.0])
            .unwrap();
        let moved = 560.0 * x * 0.5 * r2 * r2 * r2;
        assert!((k3.0 - pinhole.0 - moved).abs() < 1e-3, "{k3:?}");
        assert!((moved + 0.2109).abs() < 0.01, "{moved}");
    }
}
