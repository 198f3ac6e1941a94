//! Shared scene builders for the renderer's image tests and benchmark.
#![allow(dead_code)]

use host_game::game::{
    BoardCorners, BoardGrid, ConnectorRef, GameState, Phase, Piece, PieceId, Pose, Presence,
    TagKey, TrackKind, TrainState, Vec2,
};
use host_game::table::TableModel;
use trax_wire::{Board, CameraPose, Msg};

/// Side of a board tile in the scenes, mm.
pub const TILE: f32 = 60.0;

/// The key of tag `id` on track `track`.
pub fn key(id: u16, track: u16) -> TagKey {
    TagKey { id, track }
}

/// A running game on a 420 x 300 mm board with the given pieces and a train.
pub fn state(pieces: Vec<Piece>, train: Option<TrainState>) -> GameState {
    let corners = BoardCorners::from_three(
        Vec2::new(0.0, 0.0),
        Vec2::new(420.0, 0.0),
        Vec2::new(420.0, 300.0),
    );
    let grid = BoardGrid::fit(corners, TILE).expect("board fits");
    let mut pieces = pieces;
    pieces.sort_by_key(|p| p.id);
    GameState {
        phase: Phase::Running,
        start_progress: 0.0,
        start_armed: true,
        carry_left_s: None,
        end_grace_left_s: None,
        broken_joins: Vec::new(),
        random_draw: None,
        tick: 100,
        time_s: 10.0,
        board: Some(grid),
        board_error: None,
        link: Default::default(),
        dealt: vec![(4, TrackKind::Straight), (5, TrackKind::Turn)],
        station_tile: None,
        pieces,
        train,
        score: 1200,
        pieces_crossed: 7,
        last_piece: None,
        next_connection: None,
        route_ahead: Vec::new(),
    }
}

/// A straight piece of tag `id`, track `track`, at (`x`, `y`) mm turned `theta` degrees.
pub fn straight(id: u16, track: u16, x: f32, y: f32, theta: f32, presence: Presence) -> Piece {
    let mut p = Piece::new(
        PieceId::Tag(key(id, track)),
        TrackKind::Straight,
        Pose::new(x, y, theta),
        TILE,
    );
    p.presence = presence;
    p
}

/// A train at (`x`, `y`) mm heading `heading` degrees.
pub fn train_at(x: f32, y: f32, heading: f32) -> TrainState {
    TrainState {
        pos: Vec2::new(x, y),
        heading_deg: heading,
        speed_mm_s: 30.0,
        piece: PieceId::Station,
        in_gap: false,
        carried: false,
        distance_mm: 500.0,
    }
}

/// Joins connector `ea` of `a` with `eb` of `b` (both ways).
pub fn join(pieces: &mut [Piece], a: usize, ea: u8, b: usize, eb: u8) {
    let ra = ConnectorRef {
        piece: pieces[a].id,
        edge: ea,
    };
    let rb = ConnectorRef {
        piece: pieces[b].id,
        edge: eb,
    };
    for c in &mut pieces[a].connectors {
        if c.edge == ea {
            c.joined = Some(rb);
        }
    }
    for c in &mut pieces[b].connectors {
        if c.edge == eb {
            c.joined = Some(ra);
        }
    }
}

/// The Hello of a box with the reference webcam (640 x 480 px, 560 px focal length, mild
/// barrel distortion) and 50 mm tags, written out by hand: the host's tests need no box.
/// Its 13 codes are placeholders (the host only counts them).
pub fn hello_640x480() -> trax_wire::Hello {
    let mut family = trax_wire::heapless::String::new();
    let _ = family.push_str("trax9");
    let mut codes = trax_wire::heapless::Vec::new();
    for c in 0..13u16 {
        let _ = codes.push(c);
    }
    trax_wire::Hello {
        protocol: trax_wire::PROTOCOL_VERSION,
        firmware: trax_wire::heapless::String::new(),
        width: 640,
        height: 480,
        fx: 560.0,
        fy: 560.0,
        cx: 319.5,
        cy: 239.5,
        dist: [-0.05, 0.01, 0.0005, -0.0004, 0.0],
        tag_size_mm: 50.0,
        family,
        codes,
    }
}

/// A table model whose box looks straight down from 700 mm above the board centre.
pub fn table_with_camera() -> TableModel {
    let mut t = TableModel::new();
    t.apply(&Msg::Hello(hello_640x480()));
    t.apply(&Msg::Board(Board {
        camera_from_board: CameraPose::from_rotvec_mm([0.0; 3], [-210.0, -150.0, 700.0])
            .expect("in range"),
        corners: [[0, 0], [4200, 0], [4200, 3000], [0, 3000]],
    }));
    t
}

/// Largest channel difference between two colours.
pub fn dist(a: [u8; 3], b: [u8; 3]) -> i32 {
    (0..3)
        .map(|i| (a[i] as i32 - b[i] as i32).abs())
        .max()
        .unwrap_or(0)
}
