//! The renderer: game state and table model in, one RGBA frame (board view, camera view, HUD) out.
//!
//! It draws into a tiny-skia pixmap and needs no display, so the window, the `--record`
//! PNGs and the image tests all show the same pixels. The game speaks board millimetres;
//! only this module turns them into pixels: the board view maps board mm onto the left
//! part of the frame (board upright, y down), the camera view projects the same scene
//! through the box's camera (Hello intrinsics, Board camera-from-board transform) as the
//! thesis's augmented view did. Arcs are cubic Beziers (tiny-skia has no arc primitive),
//! text is font8x8 glyphs.

mod camera;
mod hud;
pub mod text;

use tiny_skia::{FillRule, LineCap, Paint, Path, PathBuilder, Pixmap, Rect, Stroke, Transform};

use crate::game::{EndCause, GameState, Phase, Piece, PieceId, Presence, TrackKind, Vec2};
use crate::link;
use crate::table::TableModel;

pub use camera::CameraProjection;

/// Table (outside the board) colour.
pub const BACKGROUND: [u8; 3] = [34, 40, 38];
/// Board area colour.
pub const BOARD: [u8; 3] = [64, 84, 66];
/// Track bed colour (the path the train runs on).
pub const TRACK: [u8; 3] = [150, 104, 56];
/// Rail colour.
pub const RAIL: [u8; 3] = [226, 226, 214];
/// Train body colour.
pub const TRAIN: [u8; 3] = [232, 36, 36];
/// A joined connector's mark.
pub const JOINED: [u8; 3] = [60, 230, 90];
/// The next required connection's highlight.
pub const NEXT: [u8; 3] = [255, 220, 40];
/// Right-hand panel background.
pub const PANEL: [u8; 3] = [20, 22, 26];
/// Opacity of a ghost track (a covered tag's piece), 0..=255.
pub const GHOST_ALPHA: u8 = 90;
/// A join that just broke: a red ring that fades out.
pub const BROKEN: [u8; 3] = [255, 60, 40];

/// Tile colour of each track type.
pub fn kind_colour(kind: TrackKind) -> [u8; 3] {
    match kind {
        TrackKind::Straight => [92, 122, 176],
        TrackKind::Turn => [150, 104, 176],
        TrackKind::Crossing => [178, 150, 72],
        TrackKind::Random => [190, 84, 84],
        TrackKind::Station => [196, 196, 204],
    }
}

/// The ending cause as a short lowercase string (as summary.json and the HUD show it).
pub fn ending_label(cause: &EndCause) -> &'static str {
    match cause {
        EndCause::NoTrackAhead => "no track ahead",
        EndCause::NotJoined { .. } => "track ahead but not joined",
        EndCause::TagLost { .. } => "tag lost",
        EndCause::TrackLifted { .. } => "track held up too long",
        EndCause::BoxDisconnected => "box disconnected",
    }
}

/// Why a renderer cannot be made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RenderError {
    /// The frame size is outside 320x240 ..= 4096x4096.
    BadSize {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
    },
}

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RenderError::BadSize { width, height } => write!(
                f,
                "frame size {width}x{height} is not usable: use 320x240 up to 4096x4096"
            ),
        }
    }
}

impl std::error::Error for RenderError {}

/// Everything one frame shows.
#[derive(Clone, Copy, Debug)]
pub struct Scene<'a> {
    /// The game after its last tick.
    pub game: &'a GameState,
    /// The tags as the box reported them.
    pub table: &'a TableModel,
    /// The link's state.
    pub link: link::LinkState,
    /// Draw the debug overlay (raw tag poses, IDs, states).
    pub debug: bool,
    /// Source name for the HUD (e.g. "demo", "/dev/ttyACM0", a replay file).
    pub source: &'a str,
    /// Host frame rate and render time (ms), when measured.
    pub host: Option<(f32, f32)>,
}

/// A rectangle of the frame, pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Area {
    /// Left edge.
    pub x: f32,
    /// Top edge.
    pub y: f32,
    /// Width.
    pub w: f32,
    /// Height.
    pub h: f32,
}

impl Area {
    /// True when pixel (x, y) lies inside.
    pub fn contains(&self, x: f32, y: f32) -> bool {
        x >= self.x && y >= self.y && x < self.x + self.w && y < self.y + self.h
    }
}

/// Board millimetres -> board-view pixels: a uniform scale and an offset (board upright).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoardView {
    /// Pixels per millimetre.
    pub scale: f32,
    /// Pixel position of board (0, 0).
    pub origin: (f32, f32),
    /// The board view's area of the frame.
    pub area: Area,
}

impl BoardView {
    /// Fits the board-mm rectangle `min`..`max` into `area`, centred.
    pub fn fit(area: Area, min: Vec2, max: Vec2) -> Self {
        let (bw, bh) = ((max.x - min.x).max(1.0), (max.y - min.y).max(1.0));
        let scale = (area.w / bw).min(area.h / bh);
        let ox = area.x + (area.w - bw * scale) / 2.0 - min.x * scale;
        let oy = area.y + (area.h - bh * scale) / 2.0 - min.y * scale;
        Self {
            scale,
            origin: (ox, oy),
            area,
        }
    }

    /// Pixel position of board point `p`.
    pub fn to_px(&self, p: Vec2) -> (f32, f32) {
        (
            self.origin.0 + p.x * self.scale,
            self.origin.1 + p.y * self.scale,
        )
    }

    /// Board point under pixel (x, y), if it is inside the board view.
    pub fn to_board(&self, x: f32, y: f32) -> Option<Vec2> {
        self.area.contains(x, y).then(|| {
            Vec2::new(
                (x - self.origin.0) / self.scale,
                (y - self.origin.1) / self.scale,
            )
        })
    }
}

/// The renderer: owns the frame's pixels and its layout.
pub struct Renderer {
    pixmap: Pixmap,
    board_area: Area,
    camera_area: Area,
    hud_area: Area,
    view: BoardView,
}

/// Board-mm bounds shown when no board is known: the default 420 x 300 mm play area with
/// room around it for a tray of spare tags.
const DEFAULT_BOUNDS: (Vec2, Vec2) = (Vec2::new(-130.0, -60.0), Vec2::new(550.0, 360.0));

/// Room around the board in the board view (mm): the tray of spare tags lies there.
const BOARD_PAD_MM: (f32, f32) = (125.0, 45.0);

fn paint(rgb: [u8; 3], alpha: u8) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(rgb[0], rgb[1], rgb[2], alpha);
    p.anti_alias = true;
    p
}

fn stroke(width: f32) -> Stroke {
    Stroke {
        width,
        line_cap: LineCap::Round,
        ..Stroke::default()
    }
}

impl Renderer {
    /// A renderer for `width` x `height` frames.
    pub fn new(width: u32, height: u32) -> Result<Self, RenderError> {
        if !(320..=4096).contains(&width) || !(240..=4096).contains(&height) {
            return Err(RenderError::BadSize { width, height });
        }
        let pixmap = Pixmap::new(width, height).ok_or(RenderError::BadSize { width, height })?;
        let (w, h) = (width as f32, height as f32);
        let panel = (w * 0.34).round();
        let board_area = Area {
            x: 0.0,
            y: 0.0,
            w: w - panel,
            h,
        };
        let cam_w = panel - 16.0;
        let camera_area = Area {
            x: w - panel + 8.0,
            y: 8.0,
            w: cam_w,
            h: (cam_w * 0.75).round(),
        };
        let hud_area = Area {
            x: w - panel + 8.0,
            y: camera_area.y + camera_area.h + 8.0,
            w: cam_w,
            h: h - camera_area.h - 24.0,
        };
        let view = BoardView::fit(board_area, DEFAULT_BOUNDS.0, DEFAULT_BOUNDS.1);
        Ok(Self {
            pixmap,
            board_area,
            camera_area,
            hud_area,
            view,
        })
    }

    /// Frame width in pixels.
    pub fn width(&self) -> u32 {
        self.pixmap.width()
    }

    /// Frame height in pixels.
    pub fn height(&self) -> u32 {
        self.pixmap.height()
    }

    /// The last frame as RGBA bytes (every pixel opaque, so premultiplied = straight).
    pub fn rgba(&self) -> &[u8] {
        self.pixmap.data()
    }

    /// The pixel at (x, y) as RGB, if inside.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        self.pixmap
            .pixel(x, y)
            .map(|c| [c.red(), c.green(), c.blue()])
    }

    /// The last frame as 0RGB words (what minifb shows); `out` is resized to fit.
    pub fn to_0rgb(&self, out: &mut Vec<u32>) {
        out.clear();
        out.extend(
            self.pixmap
                .data()
                .chunks_exact(4)
                .map(|p| (u32::from(p[0]) << 16) | (u32::from(p[1]) << 8) | u32::from(p[2])),
        );
    }

    /// Writes the last frame as a PNG file.
    pub fn save_png(&self, path: &std::path::Path) -> std::io::Result<()> {
        self.pixmap
            .save_png(path)
            .map_err(|e| std::io::Error::other(format!("cannot write PNG {}: {e}", path.display())))
    }

    /// The board view of the last frame (board mm <-> pixels), e.g. for mouse input.
    pub fn board_view(&self) -> BoardView {
        self.view
    }

    /// The camera view's area.
    pub fn camera_area(&self) -> Area {
        self.camera_area
    }

    /// Draws one frame.
    pub fn render(&mut self, scene: &Scene<'_>) {
        self.pixmap.fill(tiny_skia::Color::from_rgba8(
            PANEL[0], PANEL[1], PANEL[2], 255,
        ));
        self.view = self.fit_view(scene);
        self.draw_board_view(scene);
        let proj = CameraProjection::from_table(scene.table, self.camera_area);
        camera::draw(&mut self.pixmap, self.camera_area, proj.as_ref(), scene);
        hud::draw(&mut self.pixmap, self.hud_area, self.board_area, scene);
    }

    fn fit_view(&self, scene: &Scene<'_>) -> BoardView {
        let corners = scene
            .game
            .board
            .map(|g| g.corners)
            .or_else(|| scene.table.board_corners());
        let (min, max) = match corners {
            Some(c) => {
                let pts = [c.upper_left, c.upper_right, c.lower_right, c.lower_left];
                let mut min = Vec2::new(f32::MAX, f32::MAX);
                let mut max = Vec2::new(f32::MIN, f32::MIN);
                for p in pts {
                    min = Vec2::new(min.x.min(p.x), min.y.min(p.y));
                    max = Vec2::new(max.x.max(p.x), max.y.max(p.y));
                }
                if !(min.is_finite() && max.is_finite()) {
                    DEFAULT_BOUNDS
                } else {
                    (
                        Vec2::new(min.x - BOARD_PAD_MM.0, min.y - BOARD_PAD_MM.1),
                        Vec2::new(max.x + BOARD_PAD_MM.0, max.y + BOARD_PAD_MM.1),
                    )
                }
            }
            None => DEFAULT_BOUNDS,
        };
        BoardView::fit(self.board_area, min, max)
    }

    fn fill(&mut self, path: &Path, rgb: [u8; 3], alpha: u8) {
        self.pixmap.fill_path(
            path,
            &paint(rgb, alpha),
            FillRule::Winding,
            Transform::identity(),
            None,
        );
    }

    fn line(&mut self, path: &Path, rgb: [u8; 3], alpha: u8, width: f32) {
        self.pixmap.stroke_path(
            path,
            &paint(rgb, alpha),
            &stroke(width),
            Transform::identity(),
            None,
        );
    }

    fn polygon(&self, pts: &[Vec2]) -> Option<Path> {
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

    fn draw_board_view(&mut self, scene: &Scene<'_>) {
        let a = self.board_area;
        if let Some(r) = Rect::from_xywh(a.x, a.y, a.w, a.h) {
            self.pixmap
                .fill_rect(r, &paint(BACKGROUND, 255), Transform::identity(), None);
        }
        let game = scene.game;
        let tile = game.board.map(|g| g.tile_mm).unwrap_or(50.0);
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

    fn draw_piece(&mut self, p: &Piece, tile: f32) {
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
    fn add_segment(&self, pb: &mut PathBuilder, p: &Piece, a: u8, b: u8, tile: f32, off: f32) {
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

    fn draw_joins(&mut self, game: &GameState, tile: f32) {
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
    fn draw_broken_joins(&mut self, game: &GameState, tile: f32) {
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

    fn draw_next(&mut self, game: &GameState, tile: f32) {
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

    fn draw_train(&mut self, game: &GameState, tile: f32) {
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

    fn draw_score_popup(&mut self, game: &GameState, tile: f32) {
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

    fn draw_debug(&mut self, scene: &Scene<'_>) {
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

/// The phase as one HUD line.
pub fn phase_line(game: &GameState) -> String {
    match game.phase {
        Phase::WaitingForBoard => match game.board_error {
            Some(e) => format!("board: {e}"),
            None => "lay the three board tags".into(),
        },
        Phase::WaitingForStart { progress } if game.start_armed => {
            format!("hold the start tag in view: {:.0}%", progress * 100.0)
        }
        Phase::WaitingForStart { .. } => "take the start tag away, then show it again".into(),
        Phase::Station { departs_in_s } => match departs_in_s {
            Some(s) => format!("station: train leaves in {s:.1} s"),
            None => "station: lay a track in front of the train".into(),
        },
        Phase::Running => match game.carry_left_s {
            Some(s) => format!("put the train's track down: {s:.1} s left"),
            None => "running".into(),
        },
        Phase::Over { ending } => {
            let next = if !game.start_armed {
                "take the start tag away, then show it again".to_string()
            } else if game.start_progress > 0.0 {
                format!("new game {:.0}%", game.start_progress * 100.0)
            } else {
                "hold the start tag in view for a new game".to_string()
            };
            format!(
                "game over: {} (score {}); {next}",
                ending_label(&ending.cause),
                ending.score
            )
        }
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
