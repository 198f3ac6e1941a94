//! The HUD: game and link state in, text lines in the side panel and banners over the board out.

use tiny_skia::Pixmap;

use super::{ending_label, fill_rect, text, Area, Scene, NEXT};
use crate::game::{Exit, GameState, Phase, TrackKind};
use crate::link;

fn kind_name(k: TrackKind) -> &'static str {
    match k {
        TrackKind::Straight => "straight",
        TrackKind::Turn => "turn",
        TrackKind::Crossing => "crossing",
        TrackKind::Random => "random",
        TrackKind::Station => "station",
    }
}

/// The link state as the HUD shows it.
pub fn link_line(s: link::LinkState) -> String {
    match s {
        link::LinkState::Connected => "link: connected".into(),
        link::LinkState::Stale => format!("link: stale, {}", link::STALE_MESSAGE),
        link::LinkState::Reconnecting => "link: reconnecting".into(),
        link::LinkState::Ended => "link: recording ended".into(),
    }
}

pub(super) fn draw(p: &mut Pixmap, area: Area, board: Area, scene: &Scene<'_>) {
    let g = scene.game;
    let (x, mut y) = (area.x as i32, area.y as i32 + 4);
    let white = [235, 235, 235];
    let grey = [160, 160, 170];
    text::draw(p, x, y, 2, [255, 200, 60], "TRAIN TRAX");
    y += 22;
    text::draw(p, x, y, 2, white, &format!("score {}", g.score));
    y += 20;
    let speed = g.train.map(|t| t.speed_mm_s).unwrap_or(0.0);
    text::draw(p, x, y, 1, white, &format!("speed {speed:.1} mm/s"));
    y += 11;
    text::draw(p, x, y, 1, white, &format!("time  {:.1} s", g.time_s));
    y += 11;
    let last = match g.last_piece {
        Some(l) => format!("last piece +{} ({})", l.points, kind_name(l.kind)),
        None => "last piece -".into(),
    };
    text::draw(p, x, y, 1, white, &last);
    y += 11;
    text::draw(
        p,
        x,
        y,
        1,
        white,
        &format!("pieces crossed {}", g.pieces_crossed),
    );
    y += 15;
    // The phase line can be long (board errors): wrap it to the panel.
    let cols = (area.w as usize / 8).max(8);
    for chunk in wrap(&phase_line(g), cols) {
        text::draw(p, x, y, 1, NEXT, &chunk);
        y += 10;
    }
    if let Some(line) = random_exit_line(g) {
        text::draw(p, x, y, 1, NEXT, &line);
        y += 10;
    }
    y += 5;
    let link_rgb = match scene.link {
        link::LinkState::Connected => [90, 230, 110],
        _ => [255, 90, 80],
    };
    for chunk in wrap(&link_line(scene.link), cols) {
        text::draw(p, x, y, 1, link_rgb, &chunk);
        y += 10;
    }
    let tracker = match scene.table.stats() {
        Some(s) => format!(
            "tracker {:.1} fps, latency {:.1} ms",
            f32::from(s.fps_centi) / 100.0,
            s.latency_us as f32 / 1000.0
        ),
        None => "tracker: no stats yet".into(),
    };
    text::draw(p, x, y, 1, grey, &tracker);
    y += 10;
    text::draw(
        p,
        x,
        y,
        1,
        grey,
        &format!(
            "frames {}  tags {}  proc {:.1} ms",
            scene.table.frames(),
            scene.table.tags().len(),
            scene.table.last_processing_us() as f32 / 1000.0
        ),
    );
    y += 10;
    if let Some(pre) = scene.preview {
        text::draw(
            p,
            x,
            y,
            1,
            grey,
            &match pre.age_s(scene.table.last_capture_us()) {
                Some(age) => format!(
                    "preview {} x {}, frame {}, {age:.1} s old",
                    pre.width, pre.height, pre.seq
                ),
                None => format!(
                    "camera preview {} x {} of frame {}",
                    pre.width, pre.height, pre.seq
                ),
            },
        );
        y += 10;
    }
    if let Some((fps, ms)) = scene.host {
        text::draw(
            p,
            x,
            y,
            1,
            grey,
            &format!("display {fps:.0} fps, render {ms:.1} ms"),
        );
        y += 10;
    }
    for chunk in wrap(&format!("source: {}", scene.source), cols) {
        text::draw(p, x, y, 1, grey, &chunk);
        y += 10;
    }
    if let Some(l) = scene.table.last_log() {
        for chunk in wrap(&format!("box: {}", l.text.as_str()), cols)
            .into_iter()
            .take(2)
        {
            text::draw(p, x, y, 1, grey, &chunk);
            y += 10;
        }
    }
    let bottom = (area.y + area.h) as i32 - 10;
    text::draw(p, x, bottom, 1, grey, "D debug   Q/Esc quit");

    // Banners over the board view for what the player must see at once.
    let banner = match scene.link {
        link::LinkState::Stale => Some((link::STALE_MESSAGE.to_string(), [200, 40, 40])),
        link::LinkState::Reconnecting => Some((
            "camera box disconnected: reconnecting".into(),
            [200, 40, 40],
        )),
        _ => None,
    }
    .or_else(|| match g.phase {
        Phase::Over { .. } if g.start_progress > 0.0 => Some((
            format!("new game... {:.0}%", g.start_progress * 100.0),
            [40, 110, 40],
        )),
        Phase::Over { ending } => Some((
            format!(
                "GAME OVER: {}  score {}",
                ending_label(&ending.cause),
                ending.score
            ),
            [40, 40, 140],
        )),
        Phase::Running | Phase::Station { .. } if g.carry_left_s.is_some() => Some((
            format!(
                "PUT THE TRACK DOWN: {:.1} s",
                g.carry_left_s.unwrap_or_default()
            ),
            [200, 120, 20],
        )),
        Phase::Running if g.end_grace_left_s.is_some() => Some((
            format!(
                "END OF THE LINE: {:.1} s",
                g.end_grace_left_s.unwrap_or_default()
            ),
            [200, 60, 20],
        )),
        Phase::Running if g.random_draw.is_some() => random_exit_line(g).map(|line| {
            (
                line.to_uppercase(),
                crate::render::kind_colour(TrackKind::Random),
            )
        }),
        Phase::WaitingForStart { progress } if progress > 0.0 => Some((
            format!("starting... {:.0}%", progress * 100.0),
            [40, 110, 40],
        )),
        _ => None,
    });
    if let Some((msg, rgb)) = banner {
        let sc = 2;
        let w = text::width(&msg, sc) as f32 + 16.0;
        let bx = board.x + (board.w - w) / 2.0;
        fill_rect(
            p,
            Area {
                x: bx,
                y: board.y + 10.0,
                w,
                h: 28.0,
            },
            rgb,
            220,
        );
        text::draw(
            p,
            bx as i32 + 8,
            board.y as i32 + 16,
            sc,
            [255, 255, 255],
            &msg,
        );
    }
}

/// Splits `s` into lines of at most `cols` characters, at spaces where possible.
pub(super) fn wrap(s: &str, cols: usize) -> Vec<String> {
    let mut out = Vec::new();
    let mut line = String::new();
    for word in s.split(' ') {
        let extra = if line.is_empty() { 0 } else { 1 };
        if line.chars().count() + extra + word.chars().count() > cols && !line.is_empty() {
            out.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
        while line.chars().count() > cols {
            let rest: String = line.chars().skip(cols).collect();
            out.push(line.chars().take(cols).collect());
            line = rest;
        }
    }
    if !line.is_empty() {
        out.push(line);
    }
    out
}

/// The exit a random track drew, as the HUD says it from the tick of the draw for
/// [`crate::game::RANDOM_DRAW_SHOW_S`] ("random track: left"); None when there is none.
pub fn random_exit_line(game: &GameState) -> Option<String> {
    let d = game.random_draw?;
    let way = match d.exit {
        Exit::Left => "left",
        Exit::Straight => "straight on",
        Exit::Right => "right",
    };
    Some(format!("random track: {way}"))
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
        Phase::Running => match (game.carry_left_s, game.end_grace_left_s) {
            (Some(s), _) => format!("put the train's track down: {s:.1} s left"),
            (None, Some(s)) => format!("end of the line: a track in {s:.1} s or it runs off"),
            (None, None) => "running".into(),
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
