//! Image tests of the headless renderer: known scenes, pixels checked at known places.

#[path = "render_common.rs"]
mod common;

use common::*;
use host_game::game::{PieceId, Presence, TrackKind, Vec2};
use host_game::link::LinkState;
use host_game::render::{self, Renderer, Scene};
use host_game::table::TableModel;

fn draw(
    r: &mut Renderer,
    game: &host_game::game::GameState,
    table: &TableModel,
    link: LinkState,
    debug: bool,
) {
    r.render(&Scene {
        game,
        table,
        link,
        debug,
        source: "test",
        host: None,
        preview: None,
        setup: None,
        preview_loss: None,
    });
}

fn px(r: &Renderer, p: Vec2) -> [u8; 3] {
    let (x, y) = r.board_view().to_px(p);
    r.pixel(x.round() as u32, y.round() as u32)
        .expect("inside the frame")
}

#[test]
fn straight_track_shows_track_at_its_centre_and_tile_and_board_beside_it() {
    let mut r = Renderer::new(1024, 640).unwrap();
    let g = state(
        vec![straight(4, 1, 150.0, 120.0, 0.0, Presence::Seen)],
        None,
    );
    draw(&mut r, &g, &TableModel::new(), LinkState::Connected, false);
    // The bed runs along the tag's x axis through the centre.
    assert!(
        dist(px(&r, Vec2::new(150.0, 120.0)), render::TRACK) <= 2,
        "{:?}",
        px(&r, Vec2::new(150.0, 120.0))
    );
    assert!(dist(px(&r, Vec2::new(170.0, 120.0)), render::TRACK) <= 2);
    // 0.3 tile beside the path: the tile's type colour.
    let beside = px(&r, Vec2::new(150.0, 120.0 + 0.3 * TILE));
    assert!(
        dist(beside, render::kind_colour(TrackKind::Straight)) <= 2,
        "{beside:?}"
    );
    // A tile centre of the grid far from the piece: the board colour.
    let grid = g.board.unwrap();
    let far = grid.tile_centre(host_game::game::Tile { col: 5, row: 3 });
    assert_eq!(px(&r, far), render::BOARD);
    // Outside the board: the table.
    assert_eq!(px(&r, Vec2::new(-80.0, 150.0)), render::BACKGROUND);
}

#[test]
fn turned_track_follows_its_pose() {
    let mut r = Renderer::new(1024, 640).unwrap();
    let g = state(
        vec![straight(4, 1, 150.0, 120.0, 90.0, Presence::Seen)],
        None,
    );
    draw(&mut r, &g, &TableModel::new(), LinkState::Connected, false);
    // Turned 90 degrees the bed runs along board y: track above the centre, tile beside.
    assert!(dist(px(&r, Vec2::new(150.0, 100.0)), render::TRACK) <= 2);
    assert!(
        dist(
            px(&r, Vec2::new(168.0, 120.0)),
            render::kind_colour(TrackKind::Straight)
        ) <= 2
    );
}

#[test]
fn train_colour_at_the_train_and_ghost_tracks_lighter() {
    let mut r = Renderer::new(1024, 640).unwrap();
    let pieces = vec![
        straight(4, 1, 90.0, 90.0, 0.0, Presence::Seen),
        straight(4, 2, 330.0, 210.0, 0.0, Presence::Ghost),
    ];
    let g = state(pieces, Some(train_at(270.0, 90.0, 0.0)));
    draw(&mut r, &g, &TableModel::new(), LinkState::Connected, false);
    assert!(dist(px(&r, Vec2::new(270.0, 90.0)), render::TRAIN) <= 2);
    // Its nose (0.3 tile ahead) is the train too, behind it (0.45 tile) is not.
    assert!(dist(px(&r, Vec2::new(270.0 + 0.25 * TILE, 90.0)), render::TRAIN) <= 2);
    assert_ne!(px(&r, Vec2::new(270.0 - 0.45 * TILE, 90.0)), render::TRAIN);
    let solid = px(&r, Vec2::new(90.0, 90.0));
    let ghost = px(&r, Vec2::new(330.0, 210.0));
    // The ghost is drawn (not plain board), but much closer to the board than the solid one.
    assert!(dist(ghost, render::BOARD) > 10, "{ghost:?}");
    assert!(
        dist(ghost, render::BOARD) * 2 < dist(solid, render::BOARD),
        "{ghost:?} vs {solid:?}"
    );
}

#[test]
fn joined_connectors_are_marked_and_free_ones_are_not() {
    let mut r = Renderer::new(1024, 640).unwrap();
    let mut pieces = vec![
        straight(4, 1, 90.0, 150.0, 0.0, Presence::Seen),
        straight(4, 2, 90.0 + TILE, 150.0, 0.0, Presence::Seen),
    ];
    join(&mut pieces, 0, 0, 1, 2);
    let g = state(pieces, None);
    draw(&mut r, &g, &TableModel::new(), LinkState::Connected, false);
    assert_eq!(px(&r, Vec2::new(90.0 + TILE / 2.0, 150.0)), render::JOINED);
    assert_ne!(px(&r, Vec2::new(90.0 - TILE / 2.0, 150.0)), render::JOINED);
}

#[test]
fn camera_view_projects_the_track_through_the_box_pose() {
    let mut r = Renderer::new(1024, 640).unwrap();
    let table = table_with_camera();
    let g = state(
        vec![straight(4, 1, 210.0, 150.0, 0.0, Presence::Seen)],
        Some(train_at(90.0, 60.0, 0.0)),
    );
    draw(&mut r, &g, &table, LinkState::Connected, false);
    let proj =
        render::CameraProjection::from_table(&table, r.camera_area()).expect("hello and board");
    // The board centre lies on the optical axis: the middle of the camera view.
    let (u, v) = proj.project([210.0, 150.0, 0.0]).unwrap();
    let a = r.camera_area();
    assert!(
        (u - (a.x + a.w / 2.0)).abs() < 1.0 && (v - (a.y + a.h / 2.0)).abs() < 1.0,
        "{u} {v}"
    );
    let c = r.pixel(u as u32, v as u32).unwrap();
    assert!(
        dist(c, render::RAIL) <= 3 || dist(c, render::TRACK) <= 3,
        "{c:?}"
    );
    // 0.35 tile off the path: the tile colour; the train's roof shows at its place.
    let (u, v) = proj.project([210.0, 150.0 + 0.4 * TILE, 0.0]).unwrap();
    assert!(
        dist(
            r.pixel(u as u32, v as u32).unwrap(),
            render::kind_colour(TrackKind::Straight)
        ) <= 3
    );
    let (u, v) = proj.project([90.0, 60.0, -15.0]).unwrap();
    assert!(dist(r.pixel(u as u32, v as u32).unwrap(), render::TRAIN) <= 3);
}

#[test]
fn stale_link_shows_a_red_banner_and_debug_marks_raw_tags() {
    let mut r = Renderer::new(1024, 640).unwrap();
    let mut table = TableModel::new();
    let mut tags = trax_wire::heapless::Vec::new();
    let _ = tags.push(trax_wire::TagEntry {
        id: 7,
        track: 3,
        state: trax_wire::TagState::Occluded,
        planar: trax_wire::PlanarPose::from_mm_deg(300.0, 240.0, 0.0),
        camera: None,
        quality: 100,
        cover: None,
    });
    table.apply(&trax_wire::Msg::Frame(trax_wire::Frame {
        seq: 1,
        capture_us: 0,
        processing_us: 0,
        tags,
    }));
    let g = state(vec![], None);
    draw(&mut r, &g, &table, LinkState::Stale, true);
    let view = r.board_view();
    let top = r.pixel((view.area.w / 2.0) as u32, 12).unwrap();
    assert!(top[0] > 150 && top[1] < 80 && top[2] < 80, "{top:?}");
    // The debug cross sits on the raw tag's pose (cyan), and is gone without the overlay.
    let (x, y) = view.to_px(Vec2::new(300.0, 240.0));
    let cyan = |r: &Renderer| {
        let c = r.pixel(x.round() as u32 + 3, y.round() as u32).unwrap();
        c[0] < 100 && c[1] > 150 && c[2] > 150
    };
    assert!(cyan(&r));
    draw(&mut r, &g, &table, LinkState::Connected, false);
    assert!(!cyan(&r));
}

#[test]
fn random_track_draw_shows_a_banner_naming_the_exit() {
    let mut r = Renderer::new(1024, 640).unwrap();
    let table = TableModel::new();
    let mut g = state(vec![], None);
    let banner = |r: &Renderer| {
        let top = r.pixel((r.board_view().area.w / 2.0) as u32, 12).unwrap();
        top[0] > 150 && top[1] < 100 && top[2] < 100
    };
    draw(&mut r, &g, &table, LinkState::Connected, false);
    assert!(!banner(&r));
    g.random_draw = Some(host_game::game::RandomDraw {
        piece: PieceId::Tag(key(6, 1)),
        exit: host_game::game::Exit::Right,
        age_s: 0.0,
    });
    draw(&mut r, &g, &table, LinkState::Connected, false);
    assert!(banner(&r));
    assert_eq!(
        render::random_exit_line(&g).as_deref(),
        Some("random track: right")
    );
}

#[test]
fn renderer_refuses_unusable_sizes_and_png_round_trips() {
    assert!(Renderer::new(10, 10).is_err());
    let mut r = Renderer::new(640, 400).unwrap();
    let g = state(
        vec![straight(4, 1, 150.0, 120.0, 0.0, Presence::Seen)],
        None,
    );
    draw(&mut r, &g, &TableModel::new(), LinkState::Connected, false);
    let path = std::env::temp_dir().join(format!("render-test-{}.png", std::process::id()));
    r.save_png(&path).unwrap();
    let img = image::open(&path).unwrap().to_rgba8();
    let _ = std::fs::remove_file(&path);
    assert_eq!(img.dimensions(), (640, 400));
    let (x, y) = r.board_view().to_px(Vec2::new(150.0, 120.0));
    let p = img.get_pixel(x.round() as u32, y.round() as u32).0;
    assert!(dist([p[0], p[1], p[2]], render::TRACK) <= 2);
}
