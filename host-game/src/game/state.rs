//! What goes in and out of a tick: tags in board coordinates and the link's state in,
//! the whole game state (phase, pieces, train, score, the next connection) out.

use super::board::{BoardCorners, BoardError, BoardGrid, Tile};
use super::events::Ending;
use super::geom::{Pose, Vec2};
use super::track::{ConnectorRef, Exit, Piece, PieceId, TrackKind};
use trax_model::rotation::wrap_deg_shifted;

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
    /// Not in view, and it was moving when it went (the box's InHand): most likely carried
    /// in a hand, so the pose is the last one seen and no resting place. Its piece is off
    /// the route, as a lifted one, until the tag is seen again.
    InHand,
}

impl TagState {
    /// Whether the box sees the tag now (seen on the table or held up).
    pub fn in_view(self) -> bool {
        matches!(self, TagState::Seen | TagState::Lifted)
    }

    /// Whether the box reports the tag from memory: not in view now (occluded or in hand).
    pub fn remembered(self) -> bool {
        !self.in_view()
    }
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

/// The exit a random track drew as the train entered it, said on screen from that tick for
/// [`RANDOM_DRAW_SHOW_S`]. The track gives no hint before (the thesis's rule); the player
/// learns the draw the moment it is made, in time to lay the track it asks for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RandomDraw {
    /// The random track.
    pub piece: PieceId,
    /// The way out drawn.
    pub exit: Exit,
    /// Seconds since the draw (0 on the tick it was made).
    pub age_s: f32,
}

/// How long a random track's draw stays in [`GameState::random_draw`] (s).
pub const RANDOM_DRAW_SHOW_S: f32 = 2.0;

/// One tag on the table this tick, in board coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TagInput {
    /// Dictionary ID.
    pub id: u16,
    /// The box's track number (with `id`, names the physical tag).
    pub track: u16,
    /// Seen, occluded, lifted or in hand.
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
        ok.then(|| Pose::new(self.x_mm, self.y_mm, wrap_deg_shifted(self.theta_deg)))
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
    /// While the train waits at the end of its line for a track ([`super::GameConfig::end_grace_s`]):
    /// the time left before it runs off (s).
    pub end_grace_left_s: Option<f32>,
    /// Joins that broke in the last [`BROKEN_JOIN_SHOW_S`] seconds, oldest first, for display.
    pub broken_joins: Vec<BrokenJoin>,
    /// The exit a random track drew in the last [`RANDOM_DRAW_SHOW_S`] seconds, for display.
    pub random_draw: Option<RandomDraw>,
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
