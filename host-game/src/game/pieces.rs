//! Tags -> pieces: pieces follow their tags, a tag laid again under a new track number
//! takes over its piece, and the train's track may be carried off the table for a while.

use super::events::{EndCause, Event};
use super::state::{BrokenJoin, LinkState, TagKey, TagState, TickInput, BROKEN_JOIN_SHOW_S};
use super::track::{ConnectorRef, Piece, PieceId, Presence};
use super::{Game, PieceMeta, Vec2};

/// The fastest a hand carries a card across the table (mm/s): a brisk move across a 42 cm
/// board in under a third of a second (the black-box player carries at 200 mm/s).
const HAND_SPEED_MM_S: f32 = 1500.0;

impl Game {
    /// Brings the pieces in line with this tick's tags.
    ///
    /// A covered tag (Occluded) keeps its piece, usable, for as long as the box reports it.
    /// A tag that vanished while moving (InHand) keeps its piece off the route, as a lifted
    /// one: it joins nothing (its joins break) until the tag is seen again, and a report of
    /// it makes no piece and takes over none. A tag the box no longer reports takes its
    /// piece away, except the train's, which waits as Missing for `carry_timeout_s`. A tag
    /// under a new track number (the box numbers a tag it found again afresh) takes over a
    /// piece with its ID that has left its place: missing, lifted (or in hand), or covered
    /// when no other tag with that ID is on the table.
    pub(super) fn update_pieces(&mut self, input: &TickInput<'_>) {
        let s = self.cfg.tag_size_mm;
        let tick = self.state.tick;
        // An alias lasts while the box still reports the old key from memory.
        self.aliases.retain(|(old, _)| {
            input
                .tags
                .iter()
                .any(|t| t.key() == *old && t.state.remembered())
        });
        let mut present: Vec<TagKey> = Vec::new();
        for t in input.tags {
            let key = t.key();
            let Some(kind) = self.state.kind_of(t.id) else {
                continue;
            };
            if present.contains(&key) || self.aliases.iter().any(|a| a.0 == key) {
                // A duplicate entry, or the box remembering a covered place the tag has left.
                continue;
            }
            present.push(key);
            let id = PieceId::Tag(key);
            let presence = match t.state {
                TagState::Seen => Presence::Seen,
                TagState::Occluded => Presence::Ghost,
                // Off the route until seen again, like a tag held up.
                TagState::Lifted | TagState::InHand => Presence::Lifted,
            };
            let idx = match self.state.pieces.binary_search_by_key(&id, |p| p.id) {
                Ok(i) => Some(i),
                Err(_) if t.state.in_view() => self.adopt(key, input),
                // A stale pose of a tag in a hand: nothing to lay a piece at.
                Err(_) if t.state == TagState::InHand => continue,
                Err(_) => None,
            };
            let idx = match idx {
                Some(i) => {
                    let p = &mut self.state.pieces[i];
                    match t.pose() {
                        Some(pose) => p.place(pose, s),
                        // A garbled pose keeps the last good one; the piece counts as covered
                        // (one in a hand stays off the route).
                        None => {
                            p.presence = if t.state == TagState::InHand {
                                Presence::Lifted
                            } else {
                                Presence::Ghost
                            };
                            continue;
                        }
                    }
                    p.presence = presence;
                    i
                }
                None => {
                    let Some(pose) = t.pose() else {
                        continue;
                    };
                    let mut p = Piece::new(id, kind, pose, s);
                    p.presence = presence;
                    let at = self
                        .state
                        .pieces
                        .binary_search_by_key(&id, |q| q.id)
                        .unwrap_or_else(|e| e);
                    self.state.pieces.insert(at, p);
                    self.meta.insert(
                        key,
                        PieceMeta {
                            born: tick,
                            born_pos: pose.pos,
                            last_seen: tick,
                            placed: tick,
                        },
                    );
                    at
                }
            };
            let presence = self.state.pieces[idx].presence;
            if let Some(m) = self.meta.get_mut(&key) {
                if presence == Presence::Seen {
                    m.last_seen = tick;
                }
                // A pose of its own: seen, or held up and followed (a tag in hand keeps the
                // pose it vanished at).
                if matches!(t.state, TagState::Seen | TagState::Lifted) {
                    m.placed = tick;
                }
            }
        }
        let stale = input.link != LinkState::Connected;
        let train_pieces = self.loc.map(|l| l.pieces()).unwrap_or_default();
        self.state.pieces.retain_mut(|p| {
            let PieceId::Tag(key) = p.id else {
                return true;
            };
            if present.contains(&key) {
                return true;
            }
            if stale {
                p.presence = Presence::Ghost;
                return true;
            }
            if train_pieces.contains(&p.id) {
                p.presence = Presence::Missing;
                return true;
            }
            false
        });
        let pieces = &self.state.pieces;
        self.meta.retain(|k, _| {
            pieces
                .binary_search_by_key(&PieceId::Tag(*k), |p| p.id)
                .is_ok()
        });
        self.merge_missing();
    }

    /// Whether a card that appeared at `at` on tick `when` can be the card of the piece
    /// `old` (with bookkeeping `m`): a hand could have carried it there since the box last
    /// gave `old` a pose of its own, at [`HAND_SPEED_MM_S`], give or take a tile (where the
    /// card was picked up and how it was put down). A card beyond that reach is another
    /// physical card with the same ID (a game set prints some IDs twice): it must never take
    /// the train, or the train would jump across the table to the twin.
    fn could_be(&self, old: &Piece, m: Option<&PieceMeta>, at: Vec2, when: u64) -> bool {
        let since = m.map_or(0, |m| m.placed);
        let t = when.saturating_sub(since) as f32 * self.cfg.dt_s;
        old.pose.pos.distance(at) <= self.cfg.tag_size_mm + HAND_SPEED_MM_S * t
    }

    /// A piece with `key`'s ID that the new tag `key` is: one that has left its place, is
    /// not in view itself, and could have been carried to where `key` appeared
    /// ([`Game::could_be`]). Missing and lifted pieces first (the train's first), then a
    /// covered one if it is the only piece with this ID (with duplicates printed, a covered
    /// tag cannot be told from its twin: it stays until the box drops it, see
    /// [`Game::merge_missing`]). Renames it to `key` and returns its index.
    pub(super) fn adopt(&mut self, key: TagKey, input: &TickInput<'_>) -> Option<usize> {
        let in_view = |k: TagKey| input.tags.iter().any(|t| t.key() == k && t.state.in_view());
        let at = input
            .tags
            .iter()
            .find(|t| t.key() == key)
            .and_then(|t| t.pose())?
            .pos;
        let tick = self.state.tick;
        let train = self.loc.map(|l| l.pieces()).unwrap_or_default();
        let same_id: Vec<&Piece> = self
            .state
            .pieces
            .iter()
            .filter(|p| matches!(p.id, PieceId::Tag(k) if k.id == key.id && k != key))
            .collect();
        let rank = |p: &Piece| -> Option<(u8, bool, u64)> {
            let PieceId::Tag(k) = p.id else {
                return None;
            };
            if in_view(k) || !self.could_be(p, self.meta.get(&k), at, tick) {
                return None;
            }
            let class = match p.presence {
                Presence::Missing => 0,
                Presence::Lifted => 1,
                Presence::Ghost if same_id.len() == 1 => 2,
                _ => return None,
            };
            let last_seen = self.meta.get(&k).map_or(0, |m| m.last_seen);
            // Lower is better: class, then the train's piece, then the most recently seen.
            Some((class, !train.contains(&p.id), u64::MAX - last_seen))
        };
        let old = same_id
            .iter()
            .filter_map(|p| rank(p).map(|r| (r, p.id)))
            .min()
            .map(|(_, id)| id)?;
        let PieceId::Tag(old_key) = old else {
            return None;
        };
        if self
            .state
            .pieces
            .iter()
            .any(|p| p.id == old && p.presence == Presence::Ghost)
        {
            self.aliases.push((old_key, key));
        }
        self.rename(old, PieceId::Tag(key));
        self.state
            .pieces
            .binary_search_by_key(&PieceId::Tag(key), |p| p.id)
            .ok()
    }

    /// Renames piece `old` to `new` everywhere (joins, the train, bookkeeping); keeps the
    /// pieces sorted.
    pub(super) fn rename(&mut self, old: PieceId, new: PieceId) {
        let Ok(i) = self.state.pieces.binary_search_by_key(&old, |p| p.id) else {
            return;
        };
        let mut p = self.state.pieces.remove(i);
        p.id = new;
        for q in &mut self.state.pieces {
            for c in &mut q.connectors {
                if let Some(j) = c.joined.as_mut().filter(|j| j.piece == old) {
                    j.piece = new;
                }
            }
        }
        let at = self
            .state
            .pieces
            .binary_search_by_key(&new, |q| q.id)
            .unwrap_or_else(|e| e);
        self.state.pieces.insert(at, p);
        self.loc = self.loc.map(|l| l.renamed(old, new));
        if let (PieceId::Tag(o), PieceId::Tag(n)) = (old, new) {
            if let Some(m) = self.meta.remove(&o) {
                self.meta.insert(n, m);
            }
        }
    }

    /// The train's piece went missing after a tag with its ID had already appeared
    /// elsewhere (laid down while the box still reported the old one covered): that tag is
    /// the train's piece if it could have been carried to where it appeared
    /// ([`Game::could_be`]). The newer piece takes the train; the missing one goes.
    pub(super) fn merge_missing(&mut self) {
        let Some(loc) = self.loc else {
            return;
        };
        for old in loc.pieces() {
            let Some(p) = self.state.piece(old) else {
                continue;
            };
            let PieceId::Tag(old_key) = old else {
                continue;
            };
            if p.presence != Presence::Missing {
                continue;
            }
            let left_at = self.meta.get(&old_key).map_or(0, |m| m.last_seen);
            let newer = self
                .state
                .pieces
                .iter()
                .filter(|q| matches!(q.presence, Presence::Seen | Presence::Lifted))
                .filter_map(|q| match q.id {
                    PieceId::Tag(k) if k.id == old_key.id && k != old_key => {
                        let m = self.meta.get(&k)?;
                        let reach = self.could_be(p, self.meta.get(&old_key), m.born_pos, m.born);
                        (m.born >= left_at && reach).then_some((m.born, q.id))
                    }
                    _ => None,
                })
                .max();
            let Some((_, new)) = newer else {
                continue;
            };
            let choice = p.random_choice;
            self.state.pieces.retain(|q| q.id != old);
            self.meta.remove(&old_key);
            if let Ok(i) = self.state.pieces.binary_search_by_key(&new, |q| q.id) {
                self.state.pieces[i].random_choice = choice;
            }
            self.loc = self.loc.map(|l| l.renamed(old, new));
        }
    }

    /// The countdown while the train's track is off the table: lifted, or gone from the
    /// box's report. It ends the game when it runs out, naming the cause.
    pub(super) fn update_carry(&mut self) {
        let off = self.loc.and_then(|l| {
            let id = l.piece();
            let p = self.state.piece(id)?;
            matches!(p.presence, Presence::Lifted | Presence::Missing).then_some((id, p.presence))
        });
        let Some((piece, presence)) = off.filter(|_| self.in_game()) else {
            self.off_table_since = None;
            self.state.carry_left_s = None;
            return;
        };
        let tick = self.state.tick;
        let since = *self.off_table_since.get_or_insert(tick);
        let limit = self.ticks_for(self.cfg.carry_timeout_s);
        let elapsed = tick - since;
        if elapsed > limit {
            self.state.carry_left_s = None;
            self.end(match presence {
                Presence::Lifted => EndCause::TrackLifted { piece },
                _ => EndCause::TagLost { piece },
            });
            return;
        }
        let left = limit - elapsed;
        self.state.carry_left_s = Some((left as f64 * self.dt()) as f32);
        let per_s = self.ticks_for(1.0).max(1);
        // One event per whole second left (and one at the start), for a warning beep.
        if elapsed == 0 || (left + 1).div_ceil(per_s) != left.div_ceil(per_s) {
            self.events.push(Event::CarryCountdown {
                remaining_s: left.div_ceil(per_s) as u32,
            });
        }
    }

    /// Records where the joins broken since event `from` were, and ages the older records.
    /// The station's removal breaks its join on purpose: that one is not shown.
    pub(super) fn note_broken_joins(&mut self, from: usize) {
        let dt = self.cfg.dt_s;
        for b in &mut self.state.broken_joins {
            b.age_s += dt;
        }
        self.state
            .broken_joins
            .retain(|b| b.age_s < BROKEN_JOIN_SHOW_S);
        for e in &self.events[from..] {
            let Event::Unjoined { a, b } = *e else {
                continue;
            };
            if a.piece == PieceId::Station || b.piece == PieceId::Station {
                continue;
            }
            let pos = |r: ConnectorRef| {
                self.state
                    .piece(r.piece)
                    .and_then(|p| p.connector(r.edge))
                    .map(|c| c.pos)
            };
            let (pa, pb) = match (pos(a), pos(b)) {
                (Some(x), Some(y)) => (x, y),
                (Some(x), None) | (None, Some(x)) => (x, x),
                (None, None) => continue,
            };
            self.state.broken_joins.push(BrokenJoin {
                a: pa,
                b: pb,
                age_s: 0.0,
            });
        }
    }
}
