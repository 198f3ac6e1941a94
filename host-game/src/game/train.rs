//! The train's path: its place on a piece (or in a gap) in, travel, scores and endings out.
//!
//! The train's place is kept relative to the piece it is on (segment and distance along
//! it), so a piece that moves carries the train with it. Between two joined connectors
//! that do not quite touch, the train glides along the straight gap from one to the other;
//! the gap is kept in the frame of the piece ahead, so a piece moved while the train glides
//! toward it takes the whole glide along and the train never crosses bare table. A random
//! track's exit is rolled when the train enters it, not before, and said on screen then
//! ([`super::GameState::random_draw`]).

use super::events::{EndCause, Event};
use super::track::{exit_edge, ConnectorRef, Edge, Exit, PieceId, Presence, Segment, TrackKind};
use super::{Game, NextConnection, PieceScore, Vec2};

/// Gaps shorter than this (mm) are stepped over without a glide.
const MIN_GAP_MM: f32 = 0.01;
/// Pieces crossed per tick or looked ahead at most; far above any real speed, it bounds
/// the work when something degenerate (zero-length gaps in a loop) comes up.
const MAX_HOPS: usize = 64;

/// Where the train is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Loc {
    /// On `piece`, `s` mm along `seg`.
    On {
        piece: PieceId,
        seg: Segment,
        s: f32,
    },
    /// Gliding from where the train left its last piece (`from`, outward `from_dir`) to the
    /// joined connector `to`, `s` mm along the gap. The start is kept as a point in the
    /// local frame of `to`'s piece: the piece left behind is free to be picked up at once,
    /// and the glide follows the piece ahead wherever it moves.
    Gap {
        from: Vec2,
        from_dir: Vec2,
        to: ConnectorRef,
        s: f32,
    },
}

impl Loc {
    /// The piece the train is on, or heading for while in a gap.
    pub(crate) fn piece(&self) -> PieceId {
        match self {
            Loc::On { piece, .. } => *piece,
            Loc::Gap { to, .. } => to.piece,
        }
    }

    /// Every piece the train's place depends on.
    pub(crate) fn pieces(&self) -> Vec<PieceId> {
        match self {
            Loc::On { piece, .. } => vec![*piece],
            Loc::Gap { to, .. } => vec![to.piece],
        }
    }

    /// The same place with piece `old` called `new`.
    pub(crate) fn renamed(self, old: PieceId, new: PieceId) -> Loc {
        let ren = |p: PieceId| if p == old { new } else { p };
        match self {
            Loc::On { piece, seg, s } => Loc::On {
                piece: ren(piece),
                seg,
                s,
            },
            Loc::Gap {
                from,
                from_dir,
                to,
                s,
            } => Loc::Gap {
                from,
                from_dir,
                to: ConnectorRef {
                    piece: ren(to.piece),
                    edge: to.edge,
                },
                s,
            },
        }
    }
}

impl Game {
    fn connector_pose(&self, r: ConnectorRef) -> Option<(Vec2, Vec2)> {
        let c = self.state.piece(r.piece)?.connector(r.edge)?;
        Some((c.pos, c.dir))
    }

    /// A gap's start (kept in the frame of `to`'s piece) on the board, with its direction,
    /// and the target connector's position and direction.
    fn gap_ends(&self, from: Vec2, from_dir: Vec2, to: ConnectorRef) -> Option<[Vec2; 4]> {
        let p = self.state.piece(to.piece)?;
        let c = p.connector(to.edge)?;
        Some([p.pose.apply(from), p.pose.apply_dir(from_dir), c.pos, c.dir])
    }

    /// The train's board position and unit heading.
    pub(crate) fn train_pose(&self) -> Option<(Vec2, Vec2)> {
        match self.loc? {
            Loc::On { piece, seg, s } => Some(self.state.piece(piece)?.point_on(&seg, s)),
            Loc::Gap {
                from,
                from_dir,
                to,
                s,
            } => {
                let [pa, da, pb, db] = self.gap_ends(from, from_dir, to)?;
                let len = pa.distance(pb);
                let t = if len > 0.0 {
                    (s / len).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                let heading = (da * (1.0 - t) + (-db) * t).normalized_or(da);
                Some((pa + (pb - pa) * t, heading))
            }
        }
    }

    /// The exit a train entering `piece` through `entry` will take, when it is known now:
    /// fixed by the type, or for a random track the one rolled when the train entered it
    /// (None before: the roll happens at entry).
    fn known_exit(&self, piece: PieceId, entry: Edge) -> Option<Edge> {
        let p = self.state.piece(piece)?;
        if p.kind != TrackKind::Random {
            return p.kind.fixed_exit(entry);
        }
        p.random_choice.filter(|c| c.0 == entry).map(|c| c.1)
    }

    /// Moves the train `dist` mm along its path; Err with the cause when it must stop.
    pub(crate) fn advance(&mut self, mut dist: f32) -> Result<(), EndCause> {
        for _ in 0..MAX_HOPS {
            let Some(loc) = self.loc else {
                return Ok(());
            };
            match loc {
                Loc::On { piece, seg, s } => {
                    let len = seg.length();
                    if s + dist < len {
                        self.loc = Some(Loc::On {
                            piece,
                            seg,
                            s: s + dist,
                        });
                        self.distance_mm += f64::from(dist);
                        return Ok(());
                    }
                    dist -= len - s;
                    self.distance_mm += f64::from(len - s);
                    self.loc = Some(Loc::On { piece, seg, s: len });
                    let here = ConnectorRef {
                        piece,
                        edge: seg.exit,
                    };
                    let Some(p) = self.state.piece(piece) else {
                        return Err(EndCause::TagLost { piece });
                    };
                    let joined = p.connector(seg.exit).and_then(|c| c.joined);
                    // The piece is crossed once the train reaches its exit, even if the
                    // game ends there; a train waiting at the exit for a track (it stands
                    // at the end already) has scored it.
                    if s < len {
                        self.score_piece(piece);
                    }
                    let Some(to) = joined else {
                        return Err(self.stop_cause(here));
                    };
                    let (at, at_dir) = self.connector_pose(here).unwrap_or_default();
                    let Some(target) = self.state.piece(to.piece) else {
                        return Err(EndCause::TagLost { piece: to.piece });
                    };
                    let (from, from_dir) =
                        (target.pose.to_local(at), target.pose.to_local_dir(at_dir));
                    // A random track's roll is for one visit: the next entry rolls again.
                    if let Ok(i) = self.state.pieces.binary_search_by_key(&piece, |p| p.id) {
                        self.state.pieces[i].random_choice = None;
                    }
                    self.loc = Some(Loc::Gap {
                        from,
                        from_dir,
                        to,
                        s: 0.0,
                    });
                }
                Loc::Gap {
                    from,
                    from_dir,
                    to,
                    s,
                } => {
                    let Some([pa, _, pb, _]) = self.gap_ends(from, from_dir, to) else {
                        return Err(EndCause::TagLost { piece: to.piece });
                    };
                    let len = pa.distance(pb);
                    if len >= MIN_GAP_MM && s + dist < len {
                        self.loc = Some(Loc::Gap {
                            from,
                            from_dir,
                            to,
                            s: s + dist,
                        });
                        self.distance_mm += f64::from(dist);
                        return Ok(());
                    }
                    let rest = (len - s).max(0.0);
                    dist = (dist - rest).max(0.0);
                    self.distance_mm += f64::from(rest);
                    self.enter(to)?;
                }
            }
        }
        Ok(())
    }

    /// The train arrives on `to.piece` through `to.edge`.
    fn enter(&mut self, to: ConnectorRef) -> Result<(), EndCause> {
        let s = self.cfg.tag_size_mm;
        let Ok(i) = self.state.pieces.binary_search_by_key(&to.piece, |p| p.id) else {
            return Err(EndCause::TagLost { piece: to.piece });
        };
        let exit = if self.state.pieces[i].kind == TrackKind::Random {
            // Rolled now, as the train comes in, and shown from now on (random_choice).
            let rolled = [Exit::Left, Exit::Straight, Exit::Right][self.rng.below(3) as usize];
            let x = exit_edge(to.edge, rolled);
            self.state.pieces[i].random_choice = Some((to.edge, x));
            self.events.push(Event::RandomExit {
                piece: to.piece,
                exit: rolled,
            });
            // Said on screen from this tick (the track gave no hint before).
            self.state.random_draw = Some(super::RandomDraw {
                piece: to.piece,
                exit: rolled,
                age_s: 0.0,
            });
            x
        } else {
            match self.state.pieces[i].kind.fixed_exit(to.edge) {
                Some(x) => x,
                None => return Err(self.stop_cause(to)),
            }
        };
        if to.piece != PieceId::Station && self.first_track_tick.is_none() {
            self.first_track_tick = Some(self.game_ticks);
            self.events.push(Event::FirstTrack);
        }
        self.loc = Some(super::train::Loc::On {
            piece: to.piece,
            seg: Segment::new(to.edge, exit, s),
            s: 0.0,
        });
        Ok(())
    }

    fn score_piece(&mut self, id: PieceId) {
        let Some(p) = self.state.piece(id) else {
            return;
        };
        let kind = p.kind;
        let points = kind.score();
        if kind == TrackKind::Station {
            return;
        }
        let pos = self.train_pose().map(|(p, _)| p).unwrap_or_default();
        self.state.score += points;
        self.state.pieces_crossed += 1;
        let time_s = (self.game_ticks as f64 * self.dt()) as f32;
        self.state.last_piece = Some(PieceScore {
            points,
            kind,
            id,
            pos,
            time_s,
        });
        self.events.push(Event::Score {
            points,
            piece: kind,
            id,
            total: self.state.score,
        });
    }

    /// Why the train cannot leave through the unjoined connector `here`: the nearest
    /// connector ahead of it on another usable piece, or nothing.
    fn stop_cause(&self, here: ConnectorRef) -> EndCause {
        let Some((pos, dir)) = self.connector_pose(here) else {
            return EndCause::TagLost { piece: here.piece };
        };
        let mut best: Option<(f32, f32)> = None;
        for p in self
            .state
            .pieces
            .iter()
            .filter(|p| p.id != here.piece && p.joinable())
        {
            for c in &p.connectors {
                // Only what lies ahead counts (a cone widened by half a tile): a neighbour
                // beside or behind the exit is no near miss.
                let rel = c.pos - pos;
                let (ahead, side) = (rel.dot(dir), rel.cross(dir).abs());
                let half = self.cfg.tag_size_mm / 2.0;
                if ahead < -half / 2.0 || side > half + ahead.max(0.0) {
                    continue;
                }
                let (d, ang) = super::joins::mismatch(pos, dir, c.pos, c.dir);
                if d <= self.cfg.near_miss_mm && best.is_none_or(|b| d < b.0) {
                    best = Some((d, ang));
                }
            }
        }
        match best {
            Some((gap_mm, angle_deg)) => EndCause::NotJoined { gap_mm, angle_deg },
            None => EndCause::NoTrackAhead,
        }
    }

    /// Follows the joined track ahead of the train to the first connector not joined.
    /// `route` receives the pieces passed on the way, starting with the train's own.
    pub(crate) fn look_ahead(&self, route: &mut Vec<PieceId>) -> Option<NextConnection> {
        let loc = self.loc?;
        route.push(loc.piece());
        let (mut at, mut dist) = match loc {
            Loc::On { piece, seg, s } => (
                ConnectorRef {
                    piece,
                    edge: seg.exit,
                },
                seg.length() - s,
            ),
            Loc::Gap {
                from,
                from_dir,
                to,
                s,
            } => {
                let len = self
                    .gap_ends(from, from_dir, to)
                    .map_or(0.0, |[a, _, b, _]| a.distance(b));
                // A random track ahead: where it leads is rolled at entry, so nothing
                // beyond it can be required yet.
                let exit = self.known_exit(to.piece, to.edge)?;
                let seg = Segment::new(to.edge, exit, self.cfg.tag_size_mm);
                (
                    ConnectorRef {
                        piece: to.piece,
                        edge: exit,
                    },
                    (len - s).max(0.0) + seg.length(),
                )
            }
        };
        let mut visited: Vec<ConnectorRef> = Vec::new();
        for _ in 0..MAX_HOPS {
            let p = self.state.piece(at.piece)?;
            let c = p.connector(at.edge)?;
            let Some(next) = c.joined else {
                // A lifted piece ahead needs no connection yet: it is in the player's hand.
                if matches!(p.presence, Presence::Lifted | Presence::Missing) {
                    return None;
                }
                return Some(NextConnection {
                    connector: at,
                    pos: c.pos,
                    dir: c.dir,
                    distance_mm: dist,
                });
            };
            if visited.contains(&at) {
                // The track ahead closes a loop: nothing is required.
                return None;
            }
            visited.push(at);
            if !route.contains(&next.piece) {
                route.push(next.piece);
            }
            let gap = self
                .connector_pose(next)
                .map_or(0.0, |(b, _)| b.distance(c.pos));
            // Past the train's own piece, a random track's roll is still to come.
            if self.state.piece(next.piece)?.kind == TrackKind::Random {
                return None;
            }
            let exit = self.known_exit(next.piece, next.edge)?;
            dist += gap + Segment::new(next.edge, exit, self.cfg.tag_size_mm).length();
            at = ConnectorRef {
                piece: next.piece,
                edge: exit,
            };
        }
        None
    }
}
