//! Render time per frame: a busy game (12 pieces, train, camera view, HUD) at 1024x640.

use criterion::{criterion_group, criterion_main, Criterion};

#[path = "../tests/render_common.rs"]
mod common;

use common::*;
use host_game::game::{Piece, PieceId, Pose, Presence, TrackKind};
use host_game::link::LinkState;
use host_game::render::{Renderer, Scene};

fn busy_state() -> host_game::game::GameState {
    let kinds = [
        TrackKind::Straight,
        TrackKind::Turn,
        TrackKind::Crossing,
        TrackKind::Random,
    ];
    let mut pieces = Vec::new();
    for k in 0..12u16 {
        let (col, row) = (f32::from(k % 6), f32::from(k / 6));
        let mut p = Piece::new(
            PieceId::Tag(key(4 + k % 9, k)),
            kinds[usize::from(k) % 4],
            Pose::new(60.0 + 60.0 * col, 90.0 + 90.0 * row, 15.0 * f32::from(k)),
            TILE,
        );
        if k % 5 == 0 {
            p.presence = Presence::Ghost;
        }
        pieces.push(p);
    }
    join(&mut pieces, 0, 0, 1, 2);
    state(pieces, Some(train_at(200.0, 150.0, 30.0)))
}

fn bench(c: &mut Criterion) {
    let game = busy_state();
    let table = table_with_camera();
    let mut r = Renderer::new(1024, 640).expect("size");
    for (name, debug) in [("render_1024x640", false), ("render_1024x640_debug", true)] {
        c.bench_function(name, |b| {
            b.iter(|| {
                r.render(&Scene {
                    game: &game,
                    table: &table,
                    link: LinkState::Connected,
                    debug,
                    source: "bench",
                    host: Some((60.0, 2.0)),
                    preview: None,
                    setup: None,
                    preview_loss: None,
                })
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
