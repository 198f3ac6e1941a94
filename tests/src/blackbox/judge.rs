//! The judge: a game's ending and the truth of the table in, the thesis's classification out.
//!
//! The thesis sorted its 73 endings into three kinds, and the harness can do it exactly
//! because it knows where every tag really is and what the player did. The box cannot
//! fool it: "properly placed" is the game's own join rule ([`host_game::game::joins`]) on
//! the true poses, whatever the box reported.
//! - [`Class::Player`]: no track in time, a track whose true pose does not join (wrongly
//!   turned or misplaced), the next track out of reach (off the board, past the edge of the
//!   camera's view, or blocked by the route itself);
//! - [`Class::Program`]: a failed join between two tracks whose true poses join, a lay the
//!   player could not make because the box reported no free card on the table, the train
//!   on a piece where no card of its ID lies (a ghost, or a tag mistaken for another), a
//!   covered (or carried and set down) track lost;
//! - [`Class::Grey`], only what the thesis calls grey: the transfer failed while a card
//!   that matters was being moved (or held up), or the card was placed but never seen
//!   because the player hides it (covered, or not yet lain still uncovered) and the box
//!   indeed never reported it there.

use host_game::game::{
    joins, mismatch, EndCause, Ending, GameConfig, GameState, NextConnection, Piece, PieceId, Pose,
    TagKey,
};
use serde::Serialize;
use trax_sim::Scene;

use super::script::{covered, Script};
use super::watch::BoxWatch;

/// The train's piece has a card of its ID within this distance (mm) of where the game has
/// it, or the box put it there.
pub const TRAIN_CARD_MM: f64 = 20.0;
/// A tag that moved this recently (s) is still in motion as far as the box can know.
pub const MOTION_S: f64 = 0.5;

/// The three kinds of ending.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Class {
    /// The player's fault.
    Player,
    /// The program's fault.
    Program,
    /// Tags in motion or hidden at the moment of the ending.
    Grey,
}

impl Class {
    /// The name used in tables and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Class::Player => "player",
            Class::Program => "program",
            Class::Grey => "grey",
        }
    }

    /// All three, in table order.
    pub const ALL: [Class; 3] = [Class::Player, Class::Program, Class::Grey];
}

/// A classified ending.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Verdict {
    /// Which kind.
    pub class: Class,
    /// The cause in a few words ("no track in time", "failed transfer", ...).
    pub cause: String,
}

impl Verdict {
    fn new(class: Class, cause: &str) -> Self {
        Verdict {
            class,
            cause: cause.to_string(),
        }
    }
}

/// Everything the judge looks at.
pub struct Evidence<'a> {
    /// The ending as the game recorded it.
    pub ending: &'a Ending,
    /// The game's state on the last tick before the ending.
    pub last: &'a GameState,
    /// The last required connection the game showed during the game.
    pub last_conn: Option<NextConnection>,
    /// The scene as the last frame rendered it.
    pub scene: &'a Scene,
    /// The player, with its record of motion.
    pub script: &'a Script,
    /// The game's configuration: its tile and its join rule.
    pub cfg: &'a GameConfig,
    /// What the box reported, against the truth.
    pub watch: &'a BoxWatch,
    /// The tags the box's last Frame reported in hand (vanished while moving): the game
    /// keeps their pieces off the route, as lifted ones.
    pub in_hand: &'a [TagKey],
}

/// Classifies the ending in `ev`.
pub fn classify(ev: &Evidence<'_>) -> Verdict {
    match ev.ending.cause {
        EndCause::BoxDisconnected => Verdict::new(Class::Program, "box disconnected"),
        EndCause::TagLost { piece } => train_track(ev, piece, false),
        EndCause::TrackLifted { piece } => train_track(ev, piece, true),
        EndCause::NoTrackAhead | EndCause::NotJoined { .. } => track_ahead(ev),
    }
}

/// The train's own track went away (lost, or `lifted` too long).
fn train_track(ev: &Evidence<'_>, piece: PieceId, lifted: bool) -> Verdict {
    let Some(idx) = scene_tag_of(ev, piece) else {
        return Verdict::new(Class::Program, "train's track not on the table");
    };
    let s = ev.script;
    if s.carrying() == Some(idx) || s.moving(idx) || ev.scene.tags[idx].lift_mm > 0.0 {
        return Verdict::new(Class::Grey, "train's track in motion");
    }
    if s.since_moved(idx) < MOTION_S {
        return Verdict::new(Class::Grey, "train's track just set down");
    }
    if let Some(v) = train_card_astray(ev) {
        return v;
    }
    // The box reported it in hand, as the game takes it (off the route): right when it
    // went hidden before it lay still in view, wrong when it had settled.
    if matches!(piece, PieceId::Tag(k) if ev.in_hand.contains(&k)) {
        return if s.settled(idx) {
            Verdict::new(Class::Program, "resting track reported in hand")
        } else {
            Verdict::new(Class::Grey, "train's track hidden in hand")
        };
    }
    if covered(ev.scene, idx) {
        return Verdict::new(Class::Program, "covered track lost");
    }
    if let Some(v) = mistaken_near(ev, idx) {
        return v;
    }
    if lifted {
        return Verdict::new(Class::Program, "resting track reported lifted");
    }
    if s.since_moved(idx) < 10.0 {
        return Verdict::new(Class::Program, "carried track lost");
    }
    Verdict::new(Class::Program, "track lost in view")
}

/// The train reached the end of its track: is the next one there, and right?
fn track_ahead(ev: &Evidence<'_>) -> Verdict {
    let Some(conn) = ev.last_conn.or(ev.last.next_connection) else {
        return Verdict::new(Class::Program, "ended with no connection required");
    };
    let frame = ev.script.frame();
    let tile_mm = ev.cfg.tag_size_mm;
    let s = ev.script;
    // The train's own card where the game has it, under its ID?
    if let Some(v) = train_card_astray(ev) {
        return v;
    }
    let conn = true_connector(ev, conn);
    let want = conn.pos + conn.dir * (tile_mm / 2.0);
    let want_t = frame.to_table(want);
    let near = |p: [f64; 2]| (p[0] - want_t[0]).hypot(p[1] - want_t[1]) < f64::from(tile_mm) * 0.75;
    // A tag on its way there, or one there that moved a moment ago: the box cannot know.
    let on_way = s.destinations().iter().any(|(_, d)| near(*d));
    let here: Vec<usize> = s
        .track_tags()
        .iter()
        .copied()
        .filter(|&i| ev.scene.tags.get(i).is_some_and(|t| near([t.x_mm, t.y_mm])))
        .collect();
    if on_way
        || here
            .iter()
            .any(|&i| s.moving(i) || s.since_moved(i) < MOTION_S)
    {
        return Verdict::new(Class::Grey, "track in motion");
    }
    if here.is_empty() {
        if ev.watch.blocked(conn.connector) {
            return Verdict::new(Class::Program, "free card not reported");
        }
        let inside = ev
            .last
            .board
            .as_ref()
            .is_none_or(|g| g.contains(want, tile_mm * 0.45));
        if !inside {
            return Verdict::new(Class::Player, "out of reach");
        }
        return Verdict::new(Class::Player, "no track in time");
    }
    // The tags there by their true poses and the types dealt to their IDs: one that joins
    // by the game's rule, else the best-facing.
    let mut best: Option<(f32, f32, usize)> = None;
    let mut joined: Option<usize> = None;
    for &i in &here {
        let t = &ev.scene.tags[i];
        let Some(kind) = ev.last.kind_of(t.id) else {
            continue;
        };
        let pose = Pose {
            pos: frame.to_board([t.x_mm, t.y_mm]),
            theta_deg: frame.to_board_deg(t.theta_deg),
        };
        let piece = Piece::new(PieceId::Station, kind, pose, tile_mm);
        for c in &piece.connectors {
            if joined.is_none() && joins(ev.cfg, conn.pos, conn.dir, c.pos, c.dir) {
                joined = Some(i);
            }
            let (gap, angle) = mismatch(conn.pos, conn.dir, c.pos, c.dir);
            if best.is_none_or(|b| gap + angle * 0.5 < b.0 + b.1 * 0.5) {
                best = Some((gap, angle, i));
            }
        }
    }
    let Some((_, angle, best_idx)) = best else {
        return Verdict::new(Class::Player, "no track in time");
    };
    let idx = joined.unwrap_or(best_idx);
    // A piece the route itself still needs, lying where the next must go.
    let blocking = ev.last.route_ahead.iter().any(|id| {
        ev.last.piece(*id).is_some_and(|p| {
            let pt = frame.to_table(p.pose.pos);
            matches!(id, PieceId::Tag(k) if k.id == ev.scene.tags[idx].id)
                && (pt[0] - ev.scene.tags[idx].x_mm).hypot(pt[1] - ev.scene.tags[idx].y_mm) < 20.0
        })
    });
    if blocking {
        return Verdict::new(Class::Player, "out of reach");
    }
    // Laid where the camera cannot see all of it (past the edge of its view, which can lie
    // inside the board when the camera is low): no box could read it.
    if !in_camera_view(ev.scene, idx) {
        return Verdict::new(Class::Player, "out of reach");
    }
    if joined.is_some() {
        // Placed but never seen because the player hides it: grey only if the box indeed
        // never reported it where it lies.
        let hidden = covered(ev.scene, idx) || !s.settled(idx);
        if hidden && !ev.watch.seen_placed(idx) {
            return Verdict::new(Class::Grey, "track hidden");
        }
        // The true poses join: whatever the box reported, the program failed.
        if covered(ev.scene, idx) {
            return Verdict::new(Class::Program, "covered track lost");
        }
        if let Some(v) = mistaken_near(ev, idx) {
            return v;
        }
        return if ev.ending.cause == EndCause::NoTrackAhead {
            Verdict::new(Class::Program, "placed track not seen")
        } else {
            Verdict::new(Class::Program, "failed transfer")
        };
    }
    if angle > ev.cfg.join_angle_deg {
        return Verdict::new(Class::Player, "wrong orientation");
    }
    Verdict::new(Class::Player, "misplaced")
}

/// The train's piece as the game has it, against the cards on the table: a program ending
/// when no card of its ID lies within [`TRAIN_CARD_MM`] of it (a ghost of the box, or
/// another card read as it), grey when its card is on its way; None when it is there (or
/// the train is at the station).
fn train_card_astray(ev: &Evidence<'_>) -> Option<Verdict> {
    let train = ev.last.train?;
    let PieceId::Tag(key) = train.piece else {
        return None;
    };
    let frame = ev.script.frame();
    let at = frame.to_table(ev.last.piece(train.piece)?.pose.pos);
    let d = |i: usize| {
        let t = &ev.scene.tags[i];
        (t.x_mm - at[0]).hypot(t.y_mm - at[1])
    };
    let s = ev.script;
    let own: Vec<usize> = s
        .track_tags()
        .iter()
        .copied()
        .filter(|&i| ev.scene.tags.get(i).is_some_and(|t| t.id == key.id))
        .collect();
    if own.iter().any(|&i| d(i) < TRAIN_CARD_MM) {
        return None;
    }
    if own
        .iter()
        .any(|&i| s.moving(i) || s.since_moved(i) < MOTION_S || ev.scene.tags[i].lift_mm > 0.0)
    {
        return Some(Verdict::new(Class::Grey, "train's track in motion"));
    }
    let other = s
        .track_tags()
        .iter()
        .any(|&i| ev.scene.tags.get(i).is_some_and(|t| t.id != key.id) && d(i) < TRAIN_CARD_MM);
    Some(if other {
        Verdict::new(Class::Program, "tag mistaken for another")
    } else {
        Verdict::new(Class::Program, "train on a ghost")
    })
}

/// Whether the camera sees the whole outer square of scene tag `idx`, with a pixel to spare
/// on every side (its corners project inside the image).
pub fn in_camera_view(scene: &Scene, idx: usize) -> bool {
    let Some(t) = scene.tags.get(idx) else {
        return false;
    };
    let h = t.size_mm / 2.0;
    let (w, ht) = (scene.camera.width as f64, scene.camera.height as f64);
    [(-h, -h), (h, -h), (h, h), (-h, h)].iter().all(|&(u, v)| {
        let p = scene.placement.to_camera(t.to_world([u, v, 0.0]));
        scene
            .camera
            .project(p)
            .is_some_and(|[x, y]| x >= 1.0 && y >= 1.0 && x <= w - 2.0 && y <= ht - 2.0)
    })
}

/// The required connector where it really is: the train's piece's connector nearest the
/// one the game showed, from that tag's true pose (the game's view has the box's error).
fn true_connector(ev: &Evidence<'_>, conn: NextConnection) -> NextConnection {
    let Some(train) = ev.last.train else {
        return conn;
    };
    let Some(kind) = ev.last.piece(train.piece).map(|p| p.kind) else {
        return conn;
    };
    let Some(idx) = scene_tag_of(ev, train.piece) else {
        return conn;
    };
    let frame = ev.script.frame();
    let t = &ev.scene.tags[idx];
    let pose = Pose {
        pos: frame.to_board([t.x_mm, t.y_mm]),
        theta_deg: frame.to_board_deg(t.theta_deg),
    };
    let piece = Piece::new(PieceId::Station, kind, pose, ev.cfg.tag_size_mm);
    piece
        .connectors
        .iter()
        .filter(|c| c.pos.distance(conn.pos) < 15.0)
        .min_by(|a, b| {
            a.pos
                .distance(conn.pos)
                .total_cmp(&b.pos.distance(conn.pos))
        })
        .map_or(conn, |c| NextConnection {
            pos: c.pos,
            dir: c.dir,
            ..conn
        })
}

/// The scene tag a game piece stands for: its ID, nearest the game's last pose of it.
fn scene_tag_of(ev: &Evidence<'_>, piece: PieceId) -> Option<usize> {
    let PieceId::Tag(key) = piece else {
        return None;
    };
    let frame = ev.script.frame();
    let at = ev
        .last
        .piece(piece)
        .map(|p| frame.to_table(p.pose.pos))
        .unwrap_or([0.0, 0.0]);
    ev.script
        .track_tags()
        .iter()
        .copied()
        .filter(|&i| ev.scene.tags.get(i).is_some_and(|t| t.id == key.id))
        .min_by(|&a, &b| {
            let d = |i: usize| (ev.scene.tags[i].x_mm - at[0]).hypot(ev.scene.tags[i].y_mm - at[1]);
            d(a).total_cmp(&d(b))
        })
}

/// A game piece at scene tag `idx`'s place with another ID than the tag's own.
fn mistaken_near(ev: &Evidence<'_>, idx: usize) -> Option<Verdict> {
    let t = ev.scene.tags.get(idx)?;
    let frame = ev.script.frame();
    let wrong = ev.last.pieces.iter().any(|p| {
        let PieceId::Tag(k) = p.id else {
            return false;
        };
        let pt = frame.to_table(p.pose.pos);
        k.id != t.id && (pt[0] - t.x_mm).hypot(pt[1] - t.y_mm) < 15.0
    });
    wrong.then(|| Verdict::new(Class::Program, "tag mistaken for another"))
}
