//! A scripted player: the game state in, where to lay the next track tag out.
//!
//! It drives the no-hardware demo: the demo moves the chosen virtual tag in the simulator
//! and the tracker then sees it, so the game is played through the same path as a real
//! table. The player recycles pieces the train has left behind, steers away from the board
//! edge and from pieces still ahead of the train, and is sometimes too late on purpose
//! ([`AutoParams::miss_chance`]) so that games end.

use super::geom::{Pose, Vec2};
use super::rng::Rng;
use super::track::{ConnectorRef, PieceId, Presence, TrackKind};
use super::{GameState, NextConnection, Phase, TagKey};

/// How the scripted player plays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoParams {
    /// Lay the next track once the train is this close to the required connection (mm,
    /// along its path). Typical 80: about one and a half tiles.
    pub lead_mm: f32,
    /// Chance (0 to 1) that the player misses a required connection altogether, so that the
    /// game ends there. 0 plays forever where the board allows it.
    pub miss_chance: f32,
    /// Seed for the player's own choices (independent of the game's).
    pub seed: u64,
}

impl Default for AutoParams {
    fn default() -> Self {
        Self {
            lead_mm: 80.0,
            miss_chance: 0.05,
            seed: 7,
        }
    }
}

/// Move this tag to this pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// The physical tag to move.
    pub tag: TagKey,
    /// Its dealt type (for the demo's log).
    pub kind: TrackKind,
    /// Where its centre goes (mm).
    pub x_mm: f32,
    /// Where its centre goes (mm).
    pub y_mm: f32,
    /// Its +x axis direction (degrees from board +x toward +y).
    pub theta_deg: f32,
}

/// Which way a piece laid at a connection leads on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lay {
    /// A straight (or crossing) continuing in the connection's direction.
    Straight,
    /// A turn toward -90 degrees of the connection's direction.
    TurnLeft,
    /// A turn toward +90 degrees.
    TurnRight,
}

/// The pose for a piece of `kind` laid flush at `conn`, so that one of its connectors faces
/// the connection exactly and, for a turn, the other leads to `lay`'s side. Returns None
/// for combinations that do not exist (a straight that turns, a random track).
pub fn pose_at(conn: &NextConnection, kind: TrackKind, lay: Lay, tile_mm: f32) -> Option<Pose> {
    let centre = conn.pos + conn.dir * (tile_mm / 2.0);
    let a = conn.dir.angle_deg();
    // Turn edges are 0 (+u) and 1 (+v): entering through edge 0 turns toward -90 degrees,
    // entering through edge 1 toward +90 degrees.
    let theta = match (kind, lay) {
        (TrackKind::Straight | TrackKind::Crossing | TrackKind::Random, Lay::Straight) => a,
        (TrackKind::Turn, Lay::TurnLeft) => a + 180.0,
        (TrackKind::Turn, Lay::TurnRight) => a + 90.0,
        _ => return None,
    };
    Some(Pose {
        pos: centre,
        theta_deg: trax_model::rotation::wrap_deg_shifted(theta),
    })
}

/// The scripted player. Call [`AutoPlayer::decide`] once per tick and move the tag it names.
///
/// It only moves pieces the game can see, so keep the whole tag set in view (unused tags
/// in a tray beside the board); it never moves a piece the train still has to cross.
#[derive(Clone, Debug)]
pub struct AutoPlayer {
    params: AutoParams,
    rng: Rng,
    /// The connection last decided on, whether it is missed, and the placement chosen.
    current: Option<(ConnectorRef, bool, Option<Placement>)>,
}

impl AutoPlayer {
    /// A player with `params`.
    pub fn new(params: AutoParams) -> Self {
        Self {
            rng: Rng::new(params.seed),
            params,
            current: None,
        }
    }

    /// Where to lay a track now, or None (nothing needed yet, no free piece, or too late on
    /// purpose). The same connection gets the same answer until it is joined.
    pub fn decide(&mut self, state: &GameState, tile_mm: f32) -> Option<Placement> {
        if !matches!(state.phase, Phase::Station { .. } | Phase::Running) {
            self.current = None;
            return None;
        }
        let conn = state.next_connection?;
        if conn.distance_mm > self.params.lead_mm {
            return None;
        }
        match self.current {
            Some((c, missed, placed)) if c == conn.connector => {
                if missed {
                    return None;
                }
                if placed.is_some() {
                    return placed;
                }
            }
            _ => {
                let missed = self.rng.unit() < self.params.miss_chance;
                self.current = Some((conn.connector, missed, None));
                if missed {
                    return None;
                }
            }
        }
        let placed = self.choose(state, &conn, tile_mm);
        self.current = Some((conn.connector, false, placed));
        placed
    }

    fn choose(
        &mut self,
        state: &GameState,
        conn: &NextConnection,
        tile_mm: f32,
    ) -> Option<Placement> {
        let train_pos = state.train.map(|t| t.pos).unwrap_or(conn.pos);
        let blocked: Vec<Vec2> = state
            .pieces
            .iter()
            .filter(|p| state.route_ahead.contains(&p.id) || p.id == PieceId::Station)
            .map(|p| p.pose.pos)
            .collect();
        let occupied = |p: Vec2| blocked.iter().any(|b| b.distance(p) < tile_mm * 0.9);
        let inside = |p: Vec2| {
            state
                .board
                .as_ref()
                .is_none_or(|g| g.contains(p, tile_mm * 0.5))
        };
        let centre = conn.pos + conn.dir * (tile_mm / 2.0);
        if occupied(centre) {
            return None;
        }
        // A piece left behind may lie where the next one must go: lay that one (turned as
        // needed) rather than stack a second piece on top of it.
        let squatter = state
            .pieces
            .iter()
            .find(|p| {
                matches!(p.id, PieceId::Tag(_)) && p.pose.pos.distance(centre) < tile_mm * 0.9
            })
            .map(|p| p.id);
        let mut best: Option<(f32, Placement)> = None;
        for p in &state.pieces {
            let PieceId::Tag(key) = p.id else {
                continue;
            };
            // A piece still ahead of the train, or one in a hand, is not free to move.
            if state.route_ahead.contains(&p.id) || p.presence != Presence::Seen {
                continue;
            }
            if squatter.is_some_and(|q| q != p.id) {
                continue;
            }
            let lays: &[Lay] = match p.kind {
                TrackKind::Straight | TrackKind::Crossing => &[Lay::Straight],
                TrackKind::Turn => &[Lay::TurnLeft, Lay::TurnRight],
                TrackKind::Random | TrackKind::Station => &[],
            };
            for &lay in lays {
                let Some(pose) = pose_at(conn, p.kind, lay, tile_mm) else {
                    continue;
                };
                let out = match lay {
                    Lay::Straight => conn.dir,
                    Lay::TurnLeft => conn.dir.rotated_deg(-90.0),
                    Lay::TurnRight => conn.dir.rotated_deg(90.0),
                };
                let next = centre + out * tile_mm;
                let after = next + out * tile_mm;
                let mut score = 0.0;
                if inside(next) && !occupied(next) {
                    score += 4.0;
                }
                if inside(after) {
                    score += 1.0;
                }
                if p.kind == TrackKind::Crossing {
                    score -= 0.5;
                }
                // Prefer recycling pieces far behind the train; a little noise varies games.
                score += p.pose.pos.distance(train_pos) / 1000.0 + self.rng.range(0.0, 0.3);
                let placement = Placement {
                    tag: key,
                    kind: p.kind,
                    x_mm: pose.pos.x,
                    y_mm: pose.pos.y,
                    theta_deg: pose.theta_deg,
                };
                if best.as_ref().is_none_or(|b| score > b.0) {
                    best = Some((score, placement));
                }
            }
        }
        best.map(|b| b.1)
    }
}
