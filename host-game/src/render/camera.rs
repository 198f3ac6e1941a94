//! The camera view: the box's camera preview with the board scene drawn over it in
//! perspective (an AR view), or the scene alone (a schematic) until a preview arrives.
//!
//! Board points (mm, z into the table) go through the Board message's camera-from-board
//! transform and the Hello intrinsics with all five distortion coefficients (the model
//! crate's lens, the one the box measured with) to camera pixels, then scale from the
//! camera's image into the view's area. A preview is a downscaled copy of the camera's
//! image, so it is stretched over the same rectangle: preview pixel (i, j) of a preview
//! `d` times smaller covers camera pixels `d i .. d (i + 1)`.
//!
//! A preview is seconds old by the time it is whole (a 160 x 120 one takes about 3 s at
//! 115200 baud), so over a preview the tags outlined are those of the preview's own Frame
//! (kept by `seq`, see [`crate::preview`]), in their state colours, and the view says how old
//! the picture is; a tag whose pose now differs from that Frame's is drawn apart, thin and in
//! [`TAG_NOW`], where it is now.

use tiny_skia::Pixmap;

use super::{fill_poly, fill_rect, kind_colour, polyline, text, Area, Scene};
use super::{BACKGROUND, BOARD, GHOST_ALPHA, JOINED, NEXT, RAIL, TRACK, TRAIN};
use crate::game::{Presence, TagState, TrackKind, Vec2};
use crate::preview::Preview;
use crate::table::{TableModel, TableTag};
use trax_model::board::board_to_camera;
use trax_model::rotation::{angle_diff_deg, matrix_from_rotvec};
use trax_model::CameraModel;

/// Outline colour of a tag the box sees.
pub const TAG_SEEN: [u8; 3] = [40, 255, 60];
/// Outline colour of a covered tag (its last pose).
pub const TAG_OCCLUDED: [u8; 3] = [255, 170, 30];
/// Outline colour of a tag picked up off the table.
pub const TAG_LIFTED: [u8; 3] = [80, 200, 255];
/// Outline colour of a tag that went while moving (in a hand; its last pose).
pub const TAG_IN_HAND: [u8; 3] = [200, 120, 255];
/// Outline colour of the board in the AR view.
pub const BOARD_OUTLINE: [u8; 3] = [255, 60, 220];
/// Outline colour of a tag where it is now, over a preview taken before it moved there.
pub const TAG_NOW: [u8; 3] = [235, 235, 255];

/// A tag that moved less than this (mm, or degrees of heading) since the preview's Frame is
/// drawn only once, as the preview shows it.
const MOVED_MM: f32 = 2.0;
/// See [`MOVED_MM`].
const MOVED_DEG: f32 = 2.0;

/// The outline colour of a tag in `state`.
pub fn tag_colour(state: TagState) -> [u8; 3] {
    match state {
        TagState::Seen => TAG_SEEN,
        TagState::Occluded => TAG_OCCLUDED,
        TagState::Lifted => TAG_LIFTED,
        TagState::InHand => TAG_IN_HAND,
    }
}

/// Board mm -> camera-view pixels for one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraProjection {
    r: [[f32; 3]; 3],
    t: [f32; 3],
    lens: CameraModel<f32>,
    frame: (f32, f32),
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
        let frame = (f32::from(h.width), f32::from(h.height));
        let scale = (area.w / frame.0).min(area.h / frame.1);
        Some(Self {
            r: matrix_from_rotvec(b.camera_from_board.rotvec_rad()),
            t: b.camera_from_board.t_mm(),
            lens,
            frame,
            scale,
            offset: (
                area.x + (area.w - frame.0 * scale) / 2.0,
                area.y + (area.h - frame.1 * scale) / 2.0,
            ),
        })
    }

    /// Camera-image pixel (full frame, as the box captures it) of board point (x, y, z)
    /// (z into the table), or None behind the camera.
    pub fn frame_pixel(&self, p: [f32; 3]) -> Option<(f32, f32)> {
        let c = board_to_camera(&self.r, self.t, p);
        if c[2] < 1.0 {
            return None;
        }
        let [u, v] = self.lens.project(c);
        (u.is_finite() && v.is_finite()).then_some((u, v))
    }

    /// View pixel of camera-image pixel (u, v).
    pub fn frame_to_view(&self, (u, v): (f32, f32)) -> (f32, f32) {
        (
            self.offset.0 + u * self.scale,
            self.offset.1 + v * self.scale,
        )
    }

    /// View pixel of board point (x, y, z) (z into the table), or None behind the camera.
    pub fn project(&self, p: [f32; 3]) -> Option<(f32, f32)> {
        self.frame_pixel(p).map(|f| self.frame_to_view(f))
    }

    /// View pixels per camera pixel.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// Where the camera's whole image lies in the view.
    pub fn image_rect(&self) -> Area {
        Area {
            x: self.offset.0,
            y: self.offset.1,
            w: self.frame.0 * self.scale,
            h: self.frame.1 * self.scale,
        }
    }

    fn flat(&self, p: Vec2) -> Option<(f32, f32)> {
        self.project([p.x, p.y, 0.0])
    }
}

/// One tag as the AR overlay outlines it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TagOutline {
    /// Dictionary ID.
    pub id: u16,
    /// The box's track number.
    pub track: u16,
    /// Seen, occluded or lifted (the outline's colour).
    pub state: TagState,
    /// The outer square's corners in camera-image pixels (full frame), in the order of the
    /// tag frame's (-s, +s), (+s, +s), (+s, -s), (-s, -s) (s = half the side).
    pub frame_px: [(f32, f32); 4],
    /// The same corners in view pixels.
    pub view_px: [(f32, f32); 4],
}

/// The outline of every tag of the last Frame with a board pose: its planar pose (x, y,
/// theta) in the board frame, its side from the Hello's tag size, projected through `proj`.
/// A tag without a pose, or with a corner behind the camera, is left out.
pub fn tag_outlines(table: &TableModel, proj: &CameraProjection) -> Vec<TagOutline> {
    outlines_of(table, table.tags(), proj)
}

/// The tags the camera view outlines in their state colours: over `preview`, those of the
/// preview's own Frame when the host has it; otherwise those of the last Frame.
pub fn shown_tag_outlines(
    table: &TableModel,
    preview: Option<&Preview>,
    proj: &CameraProjection,
) -> Vec<TagOutline> {
    match preview.and_then(|p| p.frame.as_ref()) {
        Some(f) => outlines_of(table, &f.tags, proj),
        None => tag_outlines(table, proj),
    }
}

/// Over a preview with its Frame: the tags of the last Frame that are not where that Frame
/// had them (moved more than 2 mm or 2 degrees, or new), drawn apart in [`TAG_NOW`] without
/// a label. Empty
/// without a preview or without its Frame (then the last Frame's tags are the ones shown).
pub fn moved_tag_outlines(
    table: &TableModel,
    preview: Option<&Preview>,
    proj: &CameraProjection,
) -> Vec<TagOutline> {
    let Some(then) = preview.and_then(|p| p.frame.as_ref()) else {
        return Vec::new();
    };
    let moved: Vec<TableTag> = table
        .tags()
        .iter()
        .filter(|now| {
            let Some([x, y, th]) = now.planar else {
                return false;
            };
            !then.tags.iter().any(|t| {
                t.id == now.id
                    && t.track == now.track
                    && t.planar.is_some_and(|[tx, ty, tth]| {
                        (x - tx).hypot(y - ty) <= MOVED_MM && angle_diff_deg(th, tth) <= MOVED_DEG
                    })
            })
        })
        .copied()
        .collect();
    outlines_of(table, &moved, proj)
}

/// The outlines of `tags` with a board pose, sized by the Hello's tag size.
fn outlines_of(table: &TableModel, tags: &[TableTag], proj: &CameraProjection) -> Vec<TagOutline> {
    let Some(side) = table
        .hello()
        .map(|h| h.tag_size_mm)
        .filter(|s| s.is_finite() && *s > 0.0)
    else {
        return Vec::new();
    };
    let h = side / 2.0;
    tags.iter()
        .filter_map(|t| {
            let [x, y, th] = t.planar?;
            let pose = crate::game::Pose::new(x, y, th);
            let mut frame_px = [(0.0, 0.0); 4];
            for (i, (u, v)) in [(-h, h), (h, h), (h, -h), (-h, -h)].into_iter().enumerate() {
                let b = pose.apply(Vec2::new(u, v));
                frame_px[i] = proj.frame_pixel([b.x, b.y, 0.0])?;
            }
            Some(TagOutline {
                id: t.id,
                track: t.track,
                state: t.state,
                frame_px,
                view_px: frame_px.map(|f| proj.frame_to_view(f)),
            })
        })
        .collect()
}

fn project_all(proj: &CameraProjection, pts: &[Vec2]) -> Option<Vec<(f32, f32)>> {
    pts.iter().map(|p| proj.flat(*p)).collect()
}

/// Draws `pre` stretched over `rect` (nearest pixel), clipped to `clip` and the pixmap.
pub(super) fn blit_preview(p: &mut Pixmap, rect: Area, clip: Area, pre: &Preview) {
    let (pw, ph) = (u32::from(pre.width), u32::from(pre.height));
    if pw == 0 || ph == 0 || rect.w <= 0.0 || rect.h <= 0.0 {
        return;
    }
    let (w, h) = (p.width() as i64, p.height() as i64);
    let x0 = rect.x.max(clip.x).max(0.0).floor() as i64;
    let y0 = rect.y.max(clip.y).max(0.0).floor() as i64;
    let x1 = ((rect.x + rect.w).min(clip.x + clip.w).ceil() as i64).min(w);
    let y1 = ((rect.y + rect.h).min(clip.y + clip.h).ceil() as i64).min(h);
    let data = p.data_mut();
    for y in y0..y1 {
        let sy = ((y as f32 + 0.5 - rect.y) / rect.h * ph as f32).floor();
        if !(0.0..ph as f32).contains(&sy) {
            continue;
        }
        for x in x0..x1 {
            let sx = ((x as f32 + 0.5 - rect.x) / rect.w * pw as f32).floor();
            if !(0.0..pw as f32).contains(&sx) {
                continue;
            }
            let g = pre.at(sx as u32, sy as u32).unwrap_or(0);
            let i = ((y * w + x) * 4) as usize;
            data[i..i + 4].copy_from_slice(&[g, g, g, 255]);
        }
    }
}

/// The rectangle of `area` a preview of `pre`'s shape fills, centred.
fn fit(area: Area, pre: &Preview) -> Area {
    let (pw, ph) = (f32::from(pre.width), f32::from(pre.height));
    let s = (area.w / pw).min(area.h / ph);
    Area {
        x: area.x + (area.w - pw * s) / 2.0,
        y: area.y + (area.h - ph * s) / 2.0,
        w: pw * s,
        h: ph * s,
    }
}

/// Draws the camera view into `area`: the AR view over the latest preview, or the
/// schematic without one (with the tags outlined too when `outline_tags`).
pub(super) fn draw(
    p: &mut Pixmap,
    area: Area,
    proj: Option<&CameraProjection>,
    scene: &Scene<'_>,
    outline_tags: bool,
) {
    fill_rect(p, area, [10, 10, 12], 255);
    let label = match (scene.preview, proj) {
        (Some(pre), Some(proj)) => {
            blit_preview(p, proj.image_rect(), area, pre);
            layers(p, proj, scene, true, true);
            preview_label(pre, scene.table)
        }
        (Some(pre), None) => {
            blit_preview(p, fit(area, pre), area, pre);
            text::draw(
                p,
                area.x as i32 + 8,
                (area.y + area.h) as i32 - 14,
                1,
                [255, 220, 40],
                "no overlay: waiting for the box's optics and board",
            );
            preview_label(pre, scene.table)
        }
        (None, Some(proj)) => {
            fill_rect(p, area, BACKGROUND, 255);
            layers(p, proj, scene, false, outline_tags);
            "camera view (schematic: no preview yet)".into()
        }
        (None, None) => {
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
        }
    };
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
        [0, 0, 0],
        &label,
    );
    text::draw(
        p,
        area.x as i32 + 3,
        area.y as i32 + 3,
        1,
        [230, 230, 230],
        &label,
    );
}

/// The camera view's title over preview `pre`: its frame and how old the picture is (from
/// the capture times of its own Frame and of the last one), e.g. "preview of frame 77, 3.2 s
/// old"; "age unknown" when its Frame did not arrive (the tags shown are then today's).
pub fn preview_label(pre: &Preview, table: &TableModel) -> String {
    match pre.age_s(table.last_capture_us()) {
        Some(age) => format!("preview of frame {}, {age:.1} s old", pre.seq),
        None => format!("preview of frame {}, age unknown", pre.seq),
    }
}

/// The board scene through `proj`: filled (schematic) or outlined over a preview (`ar`);
/// the tags outlined when `outline` (their IDs also with the debug overlay).
fn layers(p: &mut Pixmap, proj: &CameraProjection, scene: &Scene<'_>, ar: bool, outline: bool) {
    let game = scene.game;
    let tile = game
        .board
        .map(|g| g.tile_mm)
        .unwrap_or(trax_model::tag::SPEC_SIDE_MM);
    if let Some(c) = game
        .board
        .map(|g| g.corners)
        .or_else(|| scene.table.board_corners())
    {
        if let Some(q) = project_all(
            proj,
            &[c.upper_left, c.upper_right, c.lower_right, c.lower_left],
        ) {
            if ar {
                polyline(p, &q, true, BOARD_OUTLINE, 230, 2.0);
            } else {
                fill_poly(p, &q, BOARD, 255);
                polyline(p, &q, true, [200, 210, 200], 255, 1.5);
            }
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
        if !ar {
            if let Some(q) = project_all(proj, &corners) {
                fill_poly(p, &q, kind_colour(piece.kind), alpha);
            }
        }
        let paths: &[(u8, u8)] = match piece.kind {
            TrackKind::Straight => &[(0, 2)],
            TrackKind::Turn => &[(0, 1)],
            TrackKind::Crossing | TrackKind::Random => &[(0, 2), (1, 3)],
            TrackKind::Station => &[(2, 0)],
        };
        // Over a preview the tracks are drawn see-through, so the tags under them show.
        let alpha = if ar { alpha.min(170) } else { alpha };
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
                let w = if ar { (w * 0.5).max(1.0) } else { w };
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
    if outline || scene.debug {
        let preview = if ar { scene.preview } else { None };
        if outline {
            for t in moved_tag_outlines(scene.table, preview, proj) {
                polyline(p, &t.view_px, true, TAG_NOW, 255, 1.5);
            }
        }
        for t in shown_tag_outlines(scene.table, preview, proj) {
            let rgb = tag_colour(t.state);
            if outline {
                polyline(p, &t.view_px, true, rgb, 255, 1.5);
            }
            let (x, y) = t
                .view_px
                .iter()
                .fold((f32::MAX, f32::MAX), |m, q| (m.0.min(q.0), m.1.min(q.1)));
            let label = match t.state {
                TagState::Seen => format!("{}", t.id),
                TagState::Occluded => format!("{} occl", t.id),
                TagState::Lifted => format!("{} lifted", t.id),
                TagState::InHand => format!("{} in hand", t.id),
            };
            text::draw(p, x as i32, y as i32 - 10, 1, rgb, &label);
        }
    }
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
