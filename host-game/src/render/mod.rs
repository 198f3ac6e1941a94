//! The renderer: game state and table model in, one RGBA frame (board view, camera view, HUD) out.
//!
//! It draws into a tiny-skia pixmap and needs no display, so the window, the `--record`
//! PNGs and the image tests all show the same pixels. The game speaks board millimetres;
//! only this module turns them into pixels: the board view maps board mm onto the left
//! part of the frame (board upright, y down), the camera view projects the same scene
//! through the box's camera (Hello intrinsics, Board camera-from-board transform) as the
//! thesis's augmented view did. Arcs are cubic Beziers (tiny-skia has no arc primitive),
//! text is font8x8 glyphs.
//!
//! Modules, by responsibility: this file holds the layout (areas, the board view, the
//! frame); `draw` the pixel primitives; `board` the board view's board, grid and tags;
//! `tracks` the pieces, joins and the next connection; `train` the train and its score
//! popup; `overlay` the debug overlay; `camera` the camera view (the AR view over the box's preview, or a
//! schematic); `hud` the side panel; `setup` the `--setup` view's panel.

mod board;
mod camera;
mod draw;
mod hud;
mod overlay;
mod setup;
pub mod text;
mod tracks;
mod train;

use tiny_skia::Pixmap;

use crate::game::{EndCause, GameState, TrackKind, Vec2};
use crate::link;
use crate::table::TableModel;

pub use camera::{
    moved_tag_outlines, preview_label, shown_tag_outlines, tag_colour, tag_outlines,
    CameraProjection, TagOutline, BOARD_OUTLINE, TAG_IN_HAND, TAG_LIFTED, TAG_NOW, TAG_OCCLUDED,
    TAG_SEEN,
};
pub(crate) use draw::{fill_poly, fill_rect, polyline};
pub use hud::{phase_line, random_exit_line};
pub use setup::{setup_lines, LineKind};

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
    /// The box's latest camera preview: the camera view draws over it (None: schematic).
    pub preview: Option<&'a crate::preview::Preview>,
    /// The box's latest set-up report (shown by the set-up view).
    pub setup: Option<&'a trax_wire::Setup>,
    /// The latest preview that did not arrive whole, and why (shown by the set-up view).
    pub preview_loss: Option<&'a crate::preview::PreviewLoss>,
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

    /// The area the set-up view's large preview fills (the board view's place).
    pub fn setup_area(&self) -> Area {
        Area {
            x: self.board_area.x + 8.0,
            y: self.board_area.y + 8.0,
            w: self.board_area.w - 16.0,
            h: self.board_area.h - 16.0,
        }
    }

    /// The tag outlines the camera view draws in state colours for `scene` (the set-up
    /// view's when `setup`): over a preview those of its own Frame, else the last Frame's;
    /// none until the Hello and Board have arrived.
    pub fn tag_outlines(&self, scene: &Scene<'_>, setup: bool) -> Vec<TagOutline> {
        CameraProjection::from_table(scene.table, self.view_area(setup))
            .map(|proj| shown_tag_outlines(scene.table, scene.preview, &proj))
            .unwrap_or_default()
    }

    /// The tags the camera view draws apart in [`TAG_NOW`] over a preview: where they are
    /// now, when that differs from the preview's Frame (see [`moved_tag_outlines`]).
    pub fn moved_tag_outlines(&self, scene: &Scene<'_>, setup: bool) -> Vec<TagOutline> {
        CameraProjection::from_table(scene.table, self.view_area(setup))
            .map(|proj| moved_tag_outlines(scene.table, scene.preview, &proj))
            .unwrap_or_default()
    }

    fn view_area(&self, setup: bool) -> Area {
        if setup {
            self.setup_area()
        } else {
            self.camera_area
        }
    }

    /// Draws one frame of the set-up view (`trax-game --setup`): the camera view large
    /// (preview and AR overlay) and the box's set-up figures and problems beside it.
    pub fn render_setup(&mut self, scene: &Scene<'_>) {
        self.pixmap.fill(tiny_skia::Color::from_rgba8(
            PANEL[0], PANEL[1], PANEL[2], 255,
        ));
        let area = self.setup_area();
        let proj = CameraProjection::from_table(scene.table, area);
        camera::draw(&mut self.pixmap, area, proj.as_ref(), scene, true);
        let panel = Area {
            x: self.camera_area.x,
            y: 8.0,
            w: self.camera_area.w,
            h: self.pixmap.height() as f32 - 16.0,
        };
        setup::draw(&mut self.pixmap, panel, scene);
    }

    /// Draws one frame.
    pub fn render(&mut self, scene: &Scene<'_>) {
        self.pixmap.fill(tiny_skia::Color::from_rgba8(
            PANEL[0], PANEL[1], PANEL[2], 255,
        ));
        self.view = self.fit_view(scene);
        self.draw_board_view(scene);
        let proj = CameraProjection::from_table(scene.table, self.camera_area);
        camera::draw(
            &mut self.pixmap,
            self.camera_area,
            proj.as_ref(),
            scene,
            false,
        );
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
}
