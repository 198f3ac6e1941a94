//! Train Trax: tags in board coordinates in, game state and events out, on a fixed time step.
//!
//! The game knows board millimetres and tag roles, never pixels or wire types. Each call to
//! [`Game::step`] advances one tick of [`GameConfig::dt_s`]; the same seed and the same
//! inputs give the same game. The rules follow the thesis's Train Trax (board, start tag,
//! dealt types, station, scores, continuous joining, train path), plus what its testers
//! asked for: ghost tracks for covered tags, hysteretic joins, gliding across small gaps,
//! the next required connection, per-piece scores, sound events, an optional track-ahead
//! start and a recorded cause for every ending.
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
pub use config::{ConfigError, GameConfig, StartTrigger, TagRoles};
pub use events::{EndCause, Ending, Event};
pub use geom::{Pose, Vec2};
pub use joins::mismatch;
pub use rng::Rng;
pub use track::{
    Connector, ConnectorRef, Edge, Exit, Piece, PieceId, Presence, Segment, TrackKind,
};

use train::Loc;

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
    /// The game ended; the start tag starts another.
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
    /// Where the next track is needed (highlight), None when the track ahead closes a loop.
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
    /// Tick (since `new`) at which the train's piece went missing from the input.
    missing_since: Option<u64>,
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
            missing_since: None,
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
        if let (Some(since), true) = (self.missing_since, self.in_game()) {
            if self.state.tick - since > self.ticks_for(self.cfg.carry_timeout_s) {
                if let Some(piece) = self.loc.map(|l| l.piece()) {
                    self.end(EndCause::TagLost { piece });
                }
            }
        }
        joins::update(&mut self.state.pieces, &self.cfg, &mut self.events);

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
            let [a, b, c] = self.cfg.roles.board;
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

    fn update_start(&mut self, input: &TickInput<'_>) {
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
        let start = self.cfg.roles.start;
        let seen = input
            .tags
            .iter()
            .any(|t| t.id == start && t.state == TagState::Seen);
        let need = self.ticks_for(self.cfg.start_hold_s).max(1);
        if seen {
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
        let mut ids = self.cfg.roles.tracks.clone();
        ids.sort_unstable();
        ids.dedup();
        self.rng.shuffle(&mut ids);
        let mut dealt: Vec<(u16, TrackKind)> = ids
            .iter()
            .enumerate()
            .map(|(i, &id)| (id, self.cfg.deck[i % self.cfg.deck.len()]))
            .collect();
        dealt.sort_unstable();
        self.state.dealt = dealt;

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
        self.game_ticks = 0;
        self.first_track_tick = None;
        self.departure_tick = None;
        self.accel_ticks = 0;
        self.missing_since = None;
        self.over_since = None;
        self.carried = false;
        self.distance_mm = 0.0;
        self.state.phase = Phase::Station {
            departs_in_s: match self.cfg.start_trigger {
                StartTrigger::StartTag => Some(self.cfg.station_wait_s),
                StartTrigger::TrackAhead => None,
            },
        };
        self.events.push(Event::GameStarted);
    }

    /// Brings the pieces in line with this tick's tags.
    fn update_pieces(&mut self, input: &TickInput<'_>) {
        let s = self.cfg.tag_size_mm;
        let train_pieces = self.loc.map(|l| l.pieces()).unwrap_or_default();
        let mut present: Vec<TagKey> = Vec::new();
        for t in input.tags {
            let key = t.key();
            let Some(kind) = self.state.kind_of(t.id) else {
                continue;
            };
            if present.contains(&key) {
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
                Err(_) => self.adopt_missing(key),
            };
            match idx {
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
                }
            }
        }
        let stale = input.link != LinkState::Connected;
        let mut missing_train_piece = false;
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
                missing_train_piece = true;
                return true;
            }
            false
        });
        // The carry timer runs while any piece the train needs is missing.
        let still_missing = self.loc.is_some_and(|l| {
            l.pieces().iter().any(|id| {
                self.state
                    .piece(*id)
                    .is_some_and(|p| p.presence == Presence::Missing)
            })
        });
        if missing_train_piece || still_missing {
            self.missing_since.get_or_insert(self.state.tick);
        } else {
            self.missing_since = None;
        }
    }

    /// A new tag with the ID of the train's missing piece is that piece laid again: the box
    /// may give a re-found tag a new track number. Returns its index under the new key.
    fn adopt_missing(&mut self, key: TagKey) -> Option<usize> {
        let loc = self.loc?;
        let old = self.state.pieces.iter().position(|p| {
            p.presence == Presence::Missing
                && matches!(p.id, PieceId::Tag(k) if k.id == key.id)
                && loc.pieces().contains(&p.id)
        })?;
        let mut p = self.state.pieces.remove(old);
        let old_id = p.id;
        let new_id = PieceId::Tag(key);
        p.id = new_id;
        // Joins to the old name are gone already (a missing piece joins nothing).
        for c in &mut p.connectors {
            c.joined = None;
        }
        self.loc = Some(loc.renamed(old_id, new_id));
        self.missing_since = None;
        let at = self
            .state
            .pieces
            .binary_search_by_key(&new_id, |q| q.id)
            .unwrap_or_else(|e| e);
        self.state.pieces.insert(at, p);
        Some(at)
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
