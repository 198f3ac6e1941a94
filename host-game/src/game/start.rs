//! Setting up a game: the board found from its tags, the start tag's hold, the station
//! placed and the deck dealt to the track IDs.

use super::board::{BoardCorners, BoardGrid, Tile};
use super::config::StartTrigger;
use super::events::Event;
use super::geom::{Pose, Vec2};
use super::state::{Phase, TagInput, TagState, TickInput};
use super::track::{Piece, PieceId, Segment, TrackKind};
use super::train::Loc;
use super::Game;

impl Game {
    pub(super) fn update_board(&mut self, input: &TickInput<'_>) {
        let corners = input.board.or_else(|| {
            let find = |id: u16| {
                input
                    .tags
                    .iter()
                    .find(|t| t.id == id && matches!(t.state, TagState::Seen | TagState::Occluded))
                    .and_then(|t| t.pose())
                    .map(|p| p.pos)
            };
            let [a, b, c] = self.cfg.roles.board_ids().ids();
            Some(BoardCorners::from_three(find(a)?, find(b)?, find(c)?))
        });
        let Some(corners) = corners else {
            return;
        };
        match BoardGrid::fit(corners, self.cfg.tag_size_mm) {
            Ok(grid) => {
                self.state.board_error = None;
                let first = self.state.board.is_none();
                self.state.board = Some(grid);
                if first {
                    self.events.push(Event::BoardFound {
                        cols: grid.cols,
                        rows: grid.rows,
                    });
                }
                if self.state.phase == Phase::WaitingForBoard {
                    self.state.phase = Phase::WaitingForStart { progress: 0.0 };
                }
            }
            Err(e) => self.state.board_error = Some(e),
        }
    }

    /// The start tag: its hold adds up while it is in view (seen on the table or held up),
    /// survives absences up to `start_dropout_s`, and after a game is set up counts again
    /// only once the tag has left the box's report for `start_rearm_s` (a covered tag has
    /// not left: the box still reports it).
    pub(super) fn update_start(&mut self, input: &TickInput<'_>) {
        let start = self.cfg.roles.start;
        let mut reported = input.tags.iter().filter(|t| t.id == start).peekable();
        let gone = reported.peek().is_none();
        let in_view = reported.any(|t| t.state.in_view());
        if gone {
            self.start_gone_ticks += 1;
        } else {
            self.start_gone_ticks = 0;
        }
        if !self.start_armed
            && self.start_gone_ticks >= self.ticks_for(self.cfg.start_rearm_s).max(1)
        {
            self.start_armed = true;
        }
        self.state.start_armed = self.start_armed;
        let waiting = matches!(
            self.state.phase,
            Phase::WaitingForStart { .. } | Phase::Over { .. }
        );
        if !waiting || self.state.board.is_none() {
            self.start_held_ticks = 0;
            self.state.start_progress = 0.0;
            return;
        }
        if self.cfg.start_trigger == StartTrigger::TrackAhead {
            let due = match self.over_since {
                None => true,
                Some(t) => self.state.tick - t >= self.ticks_for(self.cfg.restart_after_s),
            };
            if due {
                self.setup_game(input.tags);
                return;
            }
        }
        if !self.start_armed {
            self.start_held_ticks = 0;
            self.state.start_progress = 0.0;
            return;
        }
        let need = self.ticks_for(self.cfg.start_hold_s).max(1);
        if in_view {
            self.start_absent_ticks = 0;
            let before = need.saturating_sub(self.start_held_ticks);
            self.start_held_ticks += 1;
            let left = need.saturating_sub(self.start_held_ticks);
            let per_s = self.ticks_for(1.0).max(1);
            // One event per whole second still to hold, for a countdown beep.
            if left > 0 && (before.div_ceil(per_s)) != left.div_ceil(per_s) {
                self.events.push(Event::StartProgress {
                    remaining_s: left.div_ceil(per_s) as u32,
                });
            }
        } else if self.start_held_ticks > 0 {
            self.start_absent_ticks += 1;
            if self.start_absent_ticks > self.ticks_for(self.cfg.start_dropout_s) {
                self.start_held_ticks = 0;
                self.events.push(Event::StartCancelled);
            }
        }
        let progress = (self.start_held_ticks as f32 / need as f32).min(1.0);
        self.state.start_progress = progress;
        if self.start_held_ticks >= need {
            self.start_held_ticks = 0;
            self.state.start_progress = 0.0;
            self.setup_game(input.tags);
        } else if let Phase::WaitingForStart { progress: p } = &mut self.state.phase {
            *p = progress;
        }
    }

    /// Deals the track types, places the station with the train and resets the score. The
    /// station goes on an edge tile that no card in `tags` lies on, nor on the tile in front
    /// of its exit, where the first track goes (a card left from the last game would sit
    /// under the station, or where the first track must be laid, and keep it from joining);
    /// failing that on an edge tile that is clear itself, and on any edge tile when every
    /// one is taken.
    pub(super) fn setup_game(&mut self, tags: &[TagInput]) {
        let Some(grid) = self.state.board else {
            return;
        };
        let all = grid.edge_tiles();
        if all.is_empty() {
            return;
        }
        self.state.dealt = self.deal();

        // A card whose centre lies on the tile or within a quarter of a card of it (one on a
        // neighbouring tile, a little off its centre, does not count).
        let reach = 0.5 * grid.tile_mm + 0.25 * self.cfg.tag_size_mm;
        let card_on = |c: Vec2| {
            tags.iter().any(|t| {
                let d = Vec2::new(t.x_mm, t.y_mm) - c;
                d.dot(grid.axis_u).abs() < reach && d.dot(grid.axis_v).abs() < reach
            })
        };
        let taken = |tile: Tile| card_on(grid.tile_centre(tile));
        let front =
            |(tile, facing): (Tile, Vec2)| card_on(grid.tile_centre(tile) + facing * grid.tile_mm);
        let own: Vec<(Tile, Vec2)> = all.iter().copied().filter(|e| !taken(e.0)).collect();
        let free: Vec<(Tile, Vec2)> = own.iter().copied().filter(|&e| !front(e)).collect();
        let edges = [&free, &own, &all]
            .into_iter()
            .find(|e| !e.is_empty())
            .unwrap_or(&all);
        let (tile, facing) = edges[self.rng.below(edges.len() as u32) as usize];
        let centre = grid.tile_centre(tile);
        let pose = Pose {
            pos: centre,
            theta_deg: facing.angle_deg(),
        };
        let s = self.cfg.tag_size_mm;
        self.state.pieces = vec![Piece::new(PieceId::Station, TrackKind::Station, pose, s)];
        self.state.station_tile = Some(tile);
        self.loc = Some(Loc::On {
            piece: PieceId::Station,
            seg: Segment::new(2, 0, s),
            s: s / 2.0,
        });
        self.state.score = 0;
        self.state.pieces_crossed = 0;
        self.state.last_piece = None;
        self.state.carry_left_s = None;
        self.state.end_grace_left_s = None;
        self.at_end_since = None;
        self.state.broken_joins.clear();
        self.state.random_draw = None;
        self.game_ticks = 0;
        self.first_track_tick = None;
        self.departure_tick = None;
        self.accel_ticks = 0;
        self.off_table_since = None;
        self.aliases.clear();
        self.meta.clear();
        self.over_since = None;
        self.carried = false;
        self.distance_mm = 0.0;
        self.start_armed = false;
        self.state.start_armed = false;
        self.state.phase = Phase::Station {
            departs_in_s: match self.cfg.start_trigger {
                StartTrigger::StartTag => Some(self.cfg.station_wait_s),
                StartTrigger::TrackAhead => None,
            },
        };
        self.events.push(Event::GameStarted);
    }

    /// The deck dealt to the track IDs drawn at random: the shuffled IDs take the deck's
    /// pieces in order, so every assignment of pieces to IDs is equally likely; the IDs
    /// left over get the extra kind, or nothing (spares). Sorted by ID.
    pub(super) fn deal(&mut self) -> Vec<(u16, TrackKind)> {
        let mut ids = self.cfg.roles.track.clone();
        ids.sort_unstable();
        ids.dedup();
        self.rng.shuffle(&mut ids);
        let mut dealt: Vec<(u16, TrackKind)> = ids
            .iter()
            .enumerate()
            .filter_map(|(i, &id)| {
                let kind = self.cfg.dealt_kind(i)?;
                Some((id, kind))
            })
            .collect();
        dealt.sort_unstable();
        dealt
    }
}
