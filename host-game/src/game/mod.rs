//! Train Trax: tags in board coordinates in, game state and events out, on a fixed time step.
//!
//! The game knows board millimetres and tag roles, never pixels or wire types. Each call to
//! [`Game::step`] advances one tick of [`GameConfig::dt_s`]; the same seed and the same
//! inputs give the same game. The rules follow the thesis's Train Trax (board, start tag,
//! dealt types, station, scores, continuous joining, train path), plus what its testers
//! asked for: covered tracks that stay while covered, a track picked up and laid anywhere
//! kept as the same piece, a countdown while the train's track is off the table,
//! hysteretic joins wide enough for the box's pose error, gliding across small gaps, a
//! short wait at the end of the line for a track just set down, the next required
//! connection, per-piece scores, sound events, an optional track-ahead start and a recorded
//! cause for every ending.
//!
//! Modules, by responsibility:
//! - this file: the [`Game`] state machine (one [`Game::step`] calls the stages in order,
//!   endings, the views refreshed after each tick);
//! - [`state`]: what goes in and comes out of a tick ([`TickInput`], [`GameState`], ...);
//! - `start`: finding the board, the start tag's hold, setting up a game and dealing;
//! - `pieces`: tags -> pieces, adoption of a tag laid again, carrying the train's track;
//! - `running`: the station, the train's speed and the end of the station;
//! - `train`: the train's path and scoring; `joins`: making and breaking connections;
//! - [`board`] (grid and edge tiles), [`track`] (pieces, connectors, path segments),
//!   [`events`], [`config`], [`rng`], [`geom`], and [`autoplay`] (a scripted player for
//!   the demo).

pub mod autoplay;
pub mod board;
pub mod config;
pub mod events;
pub mod geom;
mod joins;
mod pieces;
pub mod rng;
mod running;
mod start;
pub mod state;
pub mod track;
mod train;

pub use board::{BoardCorners, BoardError, BoardGrid, Tile};
pub use config::{role_ids, tile_for_tag, ConfigError, GameConfig, StartTrigger, TagRoles};
pub use events::{EndCause, Ending, Event};
pub use geom::{Pose, Vec2};
pub use joins::{joins, mismatch};
pub use rng::Rng;
pub use state::{
    BrokenJoin, GameState, LinkState, NextConnection, Phase, PieceScore, RandomDraw, TagInput,
    TagKey, TagState, TickInput, TrainState, BROKEN_JOIN_SHOW_S, RANDOM_DRAW_SHOW_S,
};
pub use track::{
    Connector, ConnectorRef, Edge, Exit, Piece, PieceId, Presence, Segment, TrackKind,
};

use std::collections::BTreeMap;

use train::Loc;

/// Bookkeeping for one tag piece: when and where it appeared, when it was last seen.
#[derive(Clone, Copy, Debug, PartialEq)]
struct PieceMeta {
    born: u64,
    /// Where it appeared (board mm).
    born_pos: Vec2,
    last_seen: u64,
    /// The last tick the box gave it a pose of its own (seen, or lifted and followed).
    placed: u64,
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
    /// Game tick at which the train reached the unjoined end of its line (see
    /// `GameConfig::end_grace_s`); None while it runs, and while its card is off the table
    /// (the wait starts again when the card is set down).
    at_end_since: Option<u64>,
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
                end_grace_left_s: None,
                broken_joins: Vec::new(),
                random_draw: None,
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
            at_end_since: None,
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
        self.age_random_draw();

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

    /// Ages the random track's draw on screen by a tick; it goes after [`RANDOM_DRAW_SHOW_S`].
    fn age_random_draw(&mut self) {
        let dt = self.cfg.dt_s;
        self.state.random_draw = self
            .state
            .random_draw
            .map(|d| RandomDraw {
                age_s: d.age_s + dt,
                ..d
            })
            .filter(|d| d.age_s < RANDOM_DRAW_SHOW_S);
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
