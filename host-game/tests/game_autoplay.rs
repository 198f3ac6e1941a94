//! The scripted demo player: it keeps a game going on the board and is late when told to.
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use host_game::game::autoplay::{AutoParams, AutoPlayer};
use host_game::game::{
    BoardCorners, EndCause, Event, Game, GameConfig, LinkState, Phase, TagInput, TickInput, Vec2,
};

const S: f32 = 50.0;

struct Outcome {
    seconds: f32,
    crossed: u32,
    score: u32,
    cause: Option<EndCause>,
    /// The farthest any placed piece lay outside the board (mm).
    worst_outside_mm: f32,
}

/// Plays one game with the autoplayer moving tags; the whole tag set starts in a tray off
/// the board, as the demo's virtual table will have it.
fn play(seed: u64, miss_chance: f32, max_s: f32) -> Outcome {
    let corners = BoardCorners::from_three(
        Vec2::new(0.0, 0.0),
        Vec2::new(700.0, 0.0),
        Vec2::new(700.0, 500.0),
    );
    let mut game = Game::new(GameConfig {
        seed,
        ..GameConfig::default()
    })
    .unwrap();
    let mut tags = vec![TagInput::seen(3, 0, 350.0, 250.0, 0.0)];
    let mut player = AutoPlayer::new(AutoParams {
        miss_chance,
        seed: seed + 100,
        ..AutoParams::default()
    });
    let mut worst_outside_mm = 0.0f32;
    let grid_contains =
        |p: Vec2, m: f32| p.x >= -m && p.y >= -m && p.x <= 700.0 + m && p.y <= 500.0 + m;
    for _ in 0..(max_s * 60.0) as usize + 400 {
        let ev = game
            .step(&TickInput {
                tags: &tags,
                board: Some(corners),
                link: LinkState::Connected,
            })
            .to_vec();
        if ev.contains(&Event::GameStarted) {
            tags.clear();
            for (i, (id, _)) in game.state().dealt.iter().enumerate() {
                tags.push(TagInput::seen(*id, 0, 40.0 + 60.0 * i as f32, -150.0, 0.0));
            }
        }
        let st = game.state();
        if let Phase::Over { ending } = st.phase {
            return Outcome {
                seconds: ending.time_s,
                crossed: ending.pieces_crossed,
                score: ending.score,
                cause: Some(ending.cause),
                worst_outside_mm,
            };
        }
        if st.time_s >= max_s {
            break;
        }
        if let Some(p) = player.decide(st, S) {
            let pos = Vec2::new(p.x_mm, p.y_mm);
            if !grid_contains(pos, 0.0) {
                let d = [-pos.x, -pos.y, pos.x - 700.0, pos.y - 500.0]
                    .into_iter()
                    .fold(0.0f32, f32::max);
                worst_outside_mm = worst_outside_mm.max(d);
            }
            let t = tags
                .iter_mut()
                .find(|t| t.id == p.tag.id && t.track == p.tag.track)
                .expect("the player moves a tag that is on the table");
            *t = TagInput::seen(p.tag.id, p.tag.track, p.x_mm, p.y_mm, p.theta_deg);
        }
    }
    let st = game.state();
    Outcome {
        seconds: st.time_s,
        crossed: st.pieces_crossed,
        score: st.score,
        cause: None,
        worst_outside_mm,
    }
}

#[test]
fn autoplay_without_misses_keeps_the_game_going_on_the_board() {
    for seed in 0..6 {
        let o = play(seed, 0.0, 180.0);
        eprintln!(
            "seed {seed}: {:.1} s, {} pieces, score {}, {:?}, outside {:.1} mm",
            o.seconds, o.crossed, o.score, o.cause, o.worst_outside_mm
        );
        assert!(
            o.seconds >= 60.0,
            "seed {seed}: ended after {} s: {:?}",
            o.seconds,
            o.cause
        );
        assert!(o.crossed >= 40, "seed {seed}: only {} pieces", o.crossed);
        assert!(
            o.worst_outside_mm <= S / 2.0,
            "seed {seed}: laid {} mm outside",
            o.worst_outside_mm
        );
    }
}

#[test]
fn autoplay_is_sometimes_too_late_so_games_end() {
    let mut ended = 0;
    let mut longest = 0;
    for seed in 0..6 {
        let o = play(seed, 0.05, 180.0);
        eprintln!(
            "seed {seed}: {:.1} s, {} pieces, {:?}",
            o.seconds, o.crossed, o.cause
        );
        longest = longest.max(o.crossed);
        if let Some(cause) = o.cause {
            assert_eq!(cause, EndCause::NoTrackAhead, "seed {seed}");
            ended += 1;
        }
    }
    // A 5 % miss chance ends every game within three minutes, but not at once.
    assert_eq!(ended, 6);
    assert!(longest >= 20, "no game got going: at most {longest} pieces");
}
