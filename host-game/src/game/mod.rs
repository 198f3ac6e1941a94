//! Train Trax: tags in board coordinates in, game state and events out, on a fixed time step.
//!
//! The game knows board millimetres and tag roles, never pixels or wire types. Each call to
//! [`Game::step`] advances one tick of [`GameConfig::dt_s`]; the same seed and the same
//! inputs give the same game. The rules follow the thesis's Train Trax (board, start tag,
//! dealt types, station, scores, continuous joining, train path), plus what its testers
//! asked for: covered tracks that stay while covered, a track picked up and laid anywhere
//! kept as the same piece, a countdown while the train's track is off the table,
//! hysteretic joins, gliding across small gaps, the next required connection, per-piece
//! scores, sound events, an optional track-ahead start and a recorded cause for every ending.
//!
//! Modules: [`board`] (grid and edge tiles), [`track`] (pieces, connectors, path segments),
//! `joins` (making and breaking connections), `train` (the train's path), [`events`],
//! [`config`], [`rng`], [`geom`], and [`autoplay`] (a scripted player for the demo).

pub mod autoplay;
pub mod board;
pub mod config;
pub mod events;
pub mod geom;
mod joins;
pub mod rng;
pub mod track;
mod train;

pub use board::{BoardCorners, BoardError, BoardGrid, Tile};
pub use config::{
    board_ids, role_ids, tile_for_tag, ConfigError, GameConfig, StartTrigger, TagRoles,
};
pub use events::{EndCause, Ending, Event};
pub use geom::{Pose, Vec2};
pub use joins::mismatch;
pub use rng::Rng;
pub use track::{
    Connector, ConnectorRef, Edge, Exit, Piece, PieceId, Presence, Segment, TrackKind,
};

use std::collections::BTreeMap;

use train::Loc;

/// Bookkeeping for one tag piece: when it appeared and when it was last seen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct PieceMeta {
    born: u64,
    last_seen: u64,
}

/// A physical tag: several tags can share an ID (only 13 codes exist), the box's track
/// number tells them apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct TagKey {
    /// Dictionary ID (its role comes from [`TagRoles`]).
    pub id: u16,
    /// The box's track number for this physical tag.
    pub track: u16,
}

/// How the box sees a tag this tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TagState {
    /// In view.
    Seen,
    /// Not in view but believed covered (a hand); the pose is the last one seen.
    Occluded,
    /// Off the table surface (picked up); the pose follows it while the box still sees it.
    Lifted,
}

/// A join that broke recently, shown for [`BROKEN_JOIN_SHOW_S`] where its two connectors were.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrokenJoin {
    /// Where one connector was when the join broke (mm).
    pub a: Vec2,
    /// Where the other one was (mm).
    pub b: Vec2,
    /// Seconds since it broke.
    pub age_s: f32,
}

/// How long a broken join stays in [`GameState::broken_joins`] (s).
pub const BROKEN_JOIN_SHOW_S: f32 = 1.5;

/// One tag on the table this tick, in board coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TagInput {
    /// Dictionary ID.
    pub id: u16,
    /// The box's track number (with `id`, names the physical tag).
    pub track: u16,
    /// Seen, occluded or lifted.
    pub state: TagState,
    /// Centre, mm toward the upper-right board tag.
    pub x_mm: f32,
    /// Centre, mm toward the lower side.
    pub y_mm: f32,
    /// Direction of the tag's +x axis, degrees from board +x toward +y.
    pub theta_deg: f32,
}

impl TagInput {
    /// A seen tag at (x, y) mm turned by theta degrees.
    pub fn seen(id: u16, track: u16, x_mm: f32, y_mm: f32, theta_deg: f32) -> Self {
        Self {
            id,
            track,
            state: TagState::Seen,
            x_mm,
            y_mm,
            theta_deg,
        }
    }

    /// Its physical identity.
    pub fn key(&self) -> TagKey {
        TagKey {
            id: self.id,
            track: self.track,
        }
    }

    /// Its pose, if every number is finite.
    pub fn pose(&self) -> Option<Pose> {
        let ok = self.x_mm.is_finite() && self.y_mm.is_finite() && self.theta_deg.is_finite();
        ok.then(|| Pose::new(self.x_mm, self.y_mm, geom::wrap_deg(self.theta_deg)))
    }
}

/// The state of the link to the camera box.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LinkState {
    /// Packets arrive.
    #[default]
    Connected,
    /// No packet for a while: tags missing from the input are kept as ghosts, none removed.
    Stale,
    /// The link is down: a game in progress ends with [`EndCause::BoxDisconnected`].
    Disconnected,
}

/// Everything the game needs for one tick.
#[derive(Clone, Copy, Debug)]
pub struct TickInput<'a> {
    /// The tags on the table now (every role). A tag missing here really went away.
    pub tags: &'a [TagInput],
    /// The board corners when known; otherwise the board tags in `tags` are used, and
    /// failing that the last known board.
    pub board: Option<BoardCorners>,
    /// The link state.
    pub link: LinkState,
}

/// Where the game is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    /// No usable board yet (see [`GameState::board_error`]).
    WaitingForBoard,
    /// Board known; waiting for the start tag. `progress` runs from 0 to 1 while it is held.
    WaitingForStart {
        /// Fraction of the hold done.
        progress: f32,
    },
    /// The train waits at the station. `departs_in_s` is the time left, or None when a
    /// track joined in front of it is what starts it ([`StartTrigger::TrackAhead`]).
    Station {
        /// Seconds until departure.
        departs_in_s: Option<f32>,
    },
    /// The train is moving.
    Running,
    /// The game ended; the start tag starts another once it has been taken away and shown
    /// again ([`GameState::start_armed`]), or by itself with [`StartTrigger::TrackAhead`].
    Over {
        /// How it ended.
        ending: Ending,
    },
}

/// The train as drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrainState {
    /// Position on the board (mm).
    pub pos: Vec2,
    /// Heading, degrees from board +x toward +y.
    pub heading_deg: f32,
    /// Speed (mm/s); 0 before departure, while carried and after the ending.
    pub speed_mm_s: f32,
    /// The piece it is on (while gliding across a gap: the piece it is heading for).
    pub piece: PieceId,
    /// True while it glides across the gap between two joined connectors.
    pub in_gap: bool,
    /// True while its track is lifted or missing: it rides with the track and waits.
    pub carried: bool,
    /// Distance travelled since departure (mm).
    pub distance_mm: f32,
}

/// The score of the piece crossed last, for display next to it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PieceScore {
    /// Points.
    pub points: u32,
    /// Type.
    pub kind: TrackKind,
    /// Which piece.
    pub id: PieceId,
    /// Where the train left it (mm).
    pub pos: Vec2,
    /// Game time when crossed (s).
    pub time_s: f32,
}

/// The first connector ahead of the train that is not joined: where the next track must go.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NextConnection {
    /// The connector.
    pub connector: ConnectorRef,
    /// Its position (mm).
    pub pos: Vec2,
    /// Its outward direction: the next track goes there.
    pub dir: Vec2,
    /// Distance the train still travels before it reaches it (mm).
    pub distance_mm: f32,
}

/// The whole game state, up to date after each tick.
#[derive(Clone, Debug, PartialEq)]
pub struct GameState {
    /// Where the game is.
    pub phase: Phase,
    /// How much of the start tag hold is done (0 to 1), in every phase that accepts it.
    pub start_progress: f32,
    /// False from the moment a game is set up until the start tag has left the box's view:
    /// a start tag left lying in view starts no new game (the HUD asks to take it away).
    pub start_armed: bool,
    /// While the train's track is off the table (lifted, or gone from the box's report): the
    /// seconds left before the game ends.
    pub carry_left_s: Option<f32>,
    /// Joins that broke in the last [`BROKEN_JOIN_SHOW_S`] seconds, oldest first, for display.
    pub broken_joins: Vec<BrokenJoin>,
    /// Ticks since [`Game::new`].
    pub tick: u64,
    /// Game time since the current game was set up (s).
    pub time_s: f32,
    /// The fitted board, once known.
    pub board: Option<BoardGrid>,
    /// Why the last board seen could not be used.
    pub board_error: Option<BoardError>,
    /// The link state last given.
    pub link: LinkState,
    /// Track type dealt to each track ID this game, sorted by ID (empty before a game).
    pub dealt: Vec<(u16, TrackKind)>,
    /// The station tile while the station is on the board.
    pub station_tile: Option<Tile>,
    /// Every piece on the table (the station too), sorted by id.
    pub pieces: Vec<Piece>,
    /// The train, once a game is set up.
    pub train: Option<TrainState>,
    /// Score so far.
    pub score: u32,
    /// Pieces crossed so far.
    pub pieces_crossed: u32,
    /// The piece crossed last.
    pub last_piece: Option<PieceScore>,
    /// Where the next track is needed (highlight); None when the track ahead closes a loop
    /// or leads onto a random track the train has not entered yet (its exit is rolled then).
    pub next_connection: Option<NextConnection>,
    /// The pieces the train will still cross before the next required connection (or
    /// around the loop), starting with the one it is on.
    pub route_ahead: Vec<PieceId>,
}

impl GameState {
    /// The piece with `id`, if on the table.
    pub fn piece(&self, id: PieceId) -> Option<&Piece> {
        self.pieces
            .binary_search_by_key(&id, |p| p.id)
            .ok()
            .map(|i| &self.pieces[i])
    }

    /// The type dealt to track ID `id` this game.
    pub fn kind_of(&self, id: u16) -> Option<TrackKind> {
        self.dealt.iter().find(|d| d.0 == id).map(|d| d.1)
    }

    /// Track IDs dealt `kind`, in ID order.
    pub fn ids_of(&self, kind: TrackKind) -> Vec<u16> {
        self.dealt
            .iter()
            .filter(|d| d.1 == kind)
            .map(|d| d.0)
            .collect()
    }

    /// All joined connector pairs, each once (smaller side first).
    pub fn joins(&self) -> Vec<(ConnectorRef, ConnectorRef)> {
        let mut out = Vec::new();
        for p in &self.pieces {
            for c in &p.connectors {
                let me = ConnectorRef {
                    piece: p.id,
                    edge: c.edge,
                };
                if let Some(o) = c.joined {
                    if me < o {
                        out.push((me, o));
                    }
                }
            }
        }
        out
    }
}

/// Train Trax on a fixed time step.
#[derive(Clone, Debug)]
pub struct Game {
    cfg: GameConfig,
    rng: Rng,
    state: GameState,
    events: Vec<Event>,
    /// Ticks since the current game was set up.
    game_ticks: u64,
    start_held_ticks: u64,
    start_absent_ticks: u64,
    loc: Option<Loc>,
    /// Game tick at which the train reached the first player-placed track.
    first_track_tick: Option<u64>,
    departure_tick: Option<u64>,
    /// Ticks the train has spent accelerating (on player track, not carried).
    accel_ticks: u64,
    /// Tick (since `new`) at which the train's piece went off the table (lifted or missing).
    off_table_since: Option<u64>,
    /// False from a game's set-up until the start tag has been gone for `start_rearm_s`.
    start_armed: bool,
    /// Ticks the start tag has been absent from the box's report.
    start_gone_ticks: u64,
    /// Pieces adopted under a new key while the box still reports the old key as covered:
    /// (old, new). Occluded reports of the old key are ignored until the box drops it.
    aliases: Vec<(TagKey, TagKey)>,
    /// When each tag piece appeared and was last seen (ticks since `new`), for adoption.
    meta: BTreeMap<TagKey, PieceMeta>,
    over_since: Option<u64>,
    carried: bool,
    distance_mm: f64,
}

impl Game {
    /// A game with `cfg`, waiting for the board.
    pub fn new(cfg: GameConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Self {
            rng: Rng::new(cfg.seed),
            cfg,
            state: GameState {
                phase: Phase::WaitingForBoard,
                start_progress: 0.0,
                start_armed: true,
                carry_left_s: None,
                broken_joins: Vec::new(),
                tick: 0,
                time_s: 0.0,
                board: None,
                board_error: None,
                link: LinkState::Connected,
                dealt: Vec::new(),
                station_tile: None,
                pieces: Vec::new(),
                train: None,
                score: 0,
                pieces_crossed: 0,
                last_piece: None,
                next_connection: None,
                route_ahead: Vec::new(),
            },
            events: Vec::new(),
            game_ticks: 0,
            start_held_ticks: 0,
            start_absent_ticks: 0,
            loc: None,
            first_track_tick: None,
            departure_tick: None,
            accel_ticks: 0,
            off_table_since: None,
            start_armed: true,
            start_gone_ticks: 0,
            aliases: Vec::new(),
            meta: BTreeMap::new(),
            over_since: None,
            carried: false,
            distance_mm: 0.0,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &GameConfig {
        &self.cfg
    }

    /// The state after the last tick.
    pub fn state(&self) -> &GameState {
        &self.state
    }

    /// The events of the last tick.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// Changes the tile side (mm) to `mm`, e.g. when the box's Hello gives its tag size:
    /// the board is fitted again on the next tick and pieces and the train keep their poses.
    pub fn set_tag_size_mm(&mut self, mm: f32) -> Result<(), ConfigError> {
        if !(mm.is_finite() && mm > 0.0) {
            return Err(ConfigError::NotPositive("tag_size_mm"));
        }
        let ratio = mm / self.cfg.tag_size_mm;
        self.cfg.tag_size_mm = mm;
        for p in &mut self.state.pieces {
            p.place(p.pose, mm);
        }
        self.loc = self.loc.map(|l| match l {
            Loc::On { piece, seg, s } => Loc::On {
                piece,
                seg: Segment::new(seg.entry, seg.exit, mm),
                s: s * ratio,
            },
            Loc::Gap {
                from,
                from_dir,
                to,
                s,
            } => Loc::Gap {
                from: from * ratio,
                from_dir,
                to,
                s: s * ratio,
            },
        });
        Ok(())
    }

    fn dt(&self) -> f64 {
        f64::from(self.cfg.dt_s)
    }

    fn ticks_for(&self, seconds: f32) -> u64 {
        (f64::from(seconds) / self.dt()).round().max(0.0) as u64
    }

    fn in_game(&self) -> bool {
        matches!(self.state.phase, Phase::Station { .. } | Phase::Running)
    }

    /// Advances one tick with this tick's input and returns what happened.
    pub fn step(&mut self, input: &TickInput<'_>) -> &[Event] {
        self.events.clear();
        self.state.tick += 1;
        self.state.link = input.link;

        self.update_board(input);
        if input.link == LinkState::Disconnected && self.in_game() {
            self.end(EndCause::BoxDisconnected);
        }
        self.update_start(input);
        if !self.state.dealt.is_empty() {
            self.update_pieces(input);
        }
        self.update_carry();
        let first_new = self.events.len();
        joins::update(&mut self.state.pieces, &self.cfg, &mut self.events);
        self.note_broken_joins(first_new);

        match self.state.phase {
            Phase::Station { .. } => self.station_tick(),
            Phase::Running => self.running_tick(),
            _ => {}
        }
        if self.in_game() {
            self.game_ticks += 1;
        }
        self.state.time_s = (self.game_ticks as f64 * self.dt()) as f32;
        self.refresh_views();
        &self.events
    }

    fn update_board(&mut self, input: &TickInput<'_>) {
        let corners = input.board.or_else(|| {
            let find = |id: u16| {
                input
                    .tags
                    .iter()
                    .find(|t| t.id == id && t.state != TagState::Lifted)
                    .and_then(|t| t.pose())
                    .map(|p| p.pos)
            };
            let [a, b, c] = board_ids(&self.cfg.roles);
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
    fn update_start(&mut self, input: &TickInput<'_>) {
        let start = self.cfg.roles.start;
        let mut reported = input.tags.iter().filter(|t| t.id == start).peekable();
        let gone = reported.peek().is_none();
        let in_view = reported.any(|t| matches!(t.state, TagState::Seen | TagState::Lifted));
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
                self.setup_game();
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
            self.setup_game();
        } else if let Phase::WaitingForStart { progress: p } = &mut self.state.phase {
            *p = progress;
        }
    }

    /// Deals the track types, places the station with the train and resets the score.
    fn setup_game(&mut self) {
        let Some(grid) = self.state.board else {
            return;
        };
        let edges = grid.edge_tiles();
        if edges.is_empty() {
            return;
        }
        self.state.dealt = self.deal();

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
        self.state.broken_joins.clear();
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
    fn deal(&mut self) -> Vec<(u16, TrackKind)> {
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

    /// Brings the pieces in line with this tick's tags.
    ///
    /// A covered tag (Occluded) keeps its piece, usable, for as long as the box reports it.
    /// A tag the box no longer reports takes its piece away, except the train's, which waits
    /// as Missing for `carry_timeout_s`. A tag under a new track number (the box numbers a
    /// tag it found again afresh) takes over a piece with its ID that has left its place:
    /// missing, lifted, or covered when no other tag with that ID is on the table.
    fn update_pieces(&mut self, input: &TickInput<'_>) {
        let s = self.cfg.tag_size_mm;
        let tick = self.state.tick;
        // An alias lasts while the box still reports the old key as covered.
        self.aliases.retain(|(old, _)| {
            input
                .tags
                .iter()
                .any(|t| t.key() == *old && t.state == TagState::Occluded)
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
                TagState::Lifted => Presence::Lifted,
            };
            let idx = match self.state.pieces.binary_search_by_key(&id, |p| p.id) {
                Ok(i) => Some(i),
                Err(_) if t.state != TagState::Occluded => self.adopt(key, input),
                Err(_) => None,
            };
            let idx = match idx {
                Some(i) => {
                    let p = &mut self.state.pieces[i];
                    match t.pose() {
                        Some(pose) => p.place(pose, s),
                        // A garbled pose keeps the last good one; the piece counts as covered.
                        None => {
                            p.presence = Presence::Ghost;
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
                            last_seen: tick,
                        },
                    );
                    at
                }
            };
            if self.state.pieces[idx].presence == Presence::Seen {
                if let Some(m) = self.meta.get_mut(&key) {
                    m.last_seen = tick;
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

    /// A piece with `key`'s ID that the new tag `key` is: one that has left its place and
    /// is not in view itself. Missing and lifted pieces first (the train's first), then a
    /// covered one if it is the only piece with this ID (with duplicates printed, a covered
    /// tag cannot be told from its twin: it stays until the box drops it, see
    /// [`Game::merge_missing`]). Renames it to `key` and returns its index.
    fn adopt(&mut self, key: TagKey, input: &TickInput<'_>) -> Option<usize> {
        let in_view = |k: TagKey| {
            input
                .tags
                .iter()
                .any(|t| t.key() == k && t.state != TagState::Occluded)
        };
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
            if in_view(k) {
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
    fn rename(&mut self, old: PieceId, new: PieceId) {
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
    /// the train's piece. The newer piece takes the train; the missing one goes.
    fn merge_missing(&mut self) {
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
                        let born = self.meta.get(&k).map_or(0, |m| m.born);
                        (born >= left_at).then_some((born, q.id))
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
    fn update_carry(&mut self) {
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
    fn note_broken_joins(&mut self, from: usize) {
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

    fn station_tick(&mut self) {
        let Phase::Station { departs_in_s } = self.state.phase else {
            return;
        };
        let go = match departs_in_s {
            Some(_) => {
                let wait = self.ticks_for(self.cfg.station_wait_s);
                let left = wait.saturating_sub(self.game_ticks + 1);
                self.state.phase = Phase::Station {
                    departs_in_s: Some((left as f64 * self.dt()) as f32),
                };
                left == 0
            }
            None => self
                .state
                .piece(PieceId::Station)
                .and_then(|p| p.connector(0))
                .is_some_and(|c| c.joined.is_some()),
        };
        if go {
            self.state.phase = Phase::Running;
            self.departure_tick = Some(self.game_ticks);
            self.events.push(Event::Departure);
        }
    }

    /// Current speed: the departure speed plus the acceleration over the time spent moving
    /// on player track (a carried train does not speed up while it waits). Counted in whole
    /// ticks, so it never drifts and stays deterministic.
    fn speed(&self) -> f32 {
        if self.departure_tick.is_none() {
            return 0.0;
        }
        let accel_s = self.accel_ticks as f64 * self.dt();
        (f64::from(self.cfg.departure_speed_mm_s)
            + f64::from(self.cfg.acceleration_mm_s2) * accel_s) as f32
    }

    fn running_tick(&mut self) {
        if let Some(t) = self.first_track_tick {
            let due = t + self.ticks_for(self.cfg.station_vanish_s);
            let on_station = self
                .loc
                .is_some_and(|l| l.pieces().contains(&PieceId::Station));
            if self.game_ticks >= due && !on_station && self.state.station_tile.is_some() {
                self.remove_station();
            }
        }
        let carried = self.loc.is_some_and(|l| {
            self.state
                .piece(l.piece())
                .is_some_and(|p| matches!(p.presence, Presence::Lifted | Presence::Missing))
        });
        if carried != self.carried {
            self.carried = carried;
            self.events.push(if carried {
                Event::TrainLifted
            } else {
                Event::TrainSetDown
            });
        }
        if carried {
            return;
        }
        if self.first_track_tick.is_some() {
            self.accel_ticks += 1;
        }
        let dist = f64::from(self.speed()) * self.dt();
        if let Err(cause) = self.advance(dist as f32) {
            self.end(cause);
        }
    }

    fn remove_station(&mut self) {
        self.state.pieces.retain(|p| p.id != PieceId::Station);
        for p in &mut self.state.pieces {
            for c in &mut p.connectors {
                if c.joined.is_some_and(|r| r.piece == PieceId::Station) {
                    let a = ConnectorRef {
                        piece: p.id,
                        edge: c.edge,
                    };
                    let b = ConnectorRef {
                        piece: PieceId::Station,
                        edge: 0,
                    };
                    c.joined = None;
                    self.events.push(Event::Unjoined {
                        a: a.min(b),
                        b: a.max(b),
                    });
                }
            }
        }
        self.state.station_tile = None;
        self.events.push(Event::StationGone);
    }

    fn end(&mut self, cause: EndCause) {
        if !self.in_game() {
            return;
        }
        let train_pos = self.train_pose().map(|(p, _)| p).unwrap_or_default();
        let ending = Ending {
            cause,
            score: self.state.score,
            time_s: (self.game_ticks as f64 * self.dt()) as f32,
            train_pos,
            pieces_crossed: self.state.pieces_crossed,
        };
        self.state.phase = Phase::Over { ending };
        self.over_since = Some(self.state.tick);
        self.events.push(Event::GameOver { ending });
    }

    fn refresh_views(&mut self) {
        let Some(loc) = self.loc else {
            self.state.train = None;
            self.state.next_connection = None;
            self.state.route_ahead.clear();
            return;
        };
        let (pos, heading) = self.train_pose().unwrap_or_default();
        let running = self.state.phase == Phase::Running && !self.carried;
        self.state.train = Some(TrainState {
            pos,
            heading_deg: heading.angle_deg(),
            speed_mm_s: if running { self.speed() } else { 0.0 },
            piece: loc.piece(),
            in_gap: matches!(loc, Loc::Gap { .. }),
            carried: self.carried,
            distance_mm: self.distance_mm as f32,
        });
        let mut route = Vec::new();
        self.state.next_connection = if self.in_game() {
            self.look_ahead(&mut route)
        } else {
            None
        };
        self.state.route_ahead = route;
    }
}
