//! What happened during a tick: events for sound and display, and the causes of an ending.

use super::geom::Vec2;
use super::track::{ConnectorRef, Exit, PieceId, TrackKind};

/// Why a game ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EndCause {
    /// The train reached the end of its track and no other track was near.
    NoTrackAhead,
    /// A track lay ahead but was not joined: the nearest connector's gap and facing error.
    NotJoined {
        /// Distance between the train's exit connector and the nearest connector (mm).
        gap_mm: f32,
        /// How far the two connectors are from facing each other (degrees, 0 = facing).
        angle_deg: f32,
    },
    /// The track the train was on went away and did not come back in time.
    TagLost {
        /// The tag that went away.
        piece: PieceId,
    },
    /// The track the train was on was held off the table longer than `carry_timeout_s`.
    TrackLifted {
        /// The lifted track.
        piece: PieceId,
    },
    /// The link to the camera box went down during a game.
    BoxDisconnected,
}

/// A recorded ending.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ending {
    /// The cause.
    pub cause: EndCause,
    /// Final score.
    pub score: u32,
    /// Game time at the ending (s since the station appeared).
    pub time_s: f32,
    /// Where the train stopped (board mm).
    pub train_pos: Vec2,
    /// Number of pieces crossed.
    pub pieces_crossed: u32,
}

/// Something that happened during a tick, in the order it happened.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    /// The board became usable (grid fitted).
    BoardFound {
        /// Whole tiles along the upper side.
        cols: u32,
        /// Whole tiles along the left side.
        rows: u32,
    },
    /// The start tag has been held long enough that only `remaining_s` whole seconds are
    /// left (one event per second, for a countdown beep).
    StartProgress {
        /// Whole seconds still to hold.
        remaining_s: u32,
    },
    /// The start tag was out of view longer than `start_dropout_s` before the hold was
    /// complete: the hold starts again from zero.
    StartCancelled,
    /// A game was set up: types dealt, the station placed with the train on it.
    GameStarted,
    /// Two connectors joined.
    Joined {
        /// One side.
        a: ConnectorRef,
        /// The other side.
        b: ConnectorRef,
    },
    /// Two joined connectors moved apart (or a piece went away).
    Unjoined {
        /// One side.
        a: ConnectorRef,
        /// The other side.
        b: ConnectorRef,
    },
    /// The train left the station.
    Departure,
    /// The train reached the first player-placed track and starts to accelerate.
    FirstTrack,
    /// The station was removed from the board.
    StationGone,
    /// A random track rolled where to send the train, as the train entered it.
    RandomExit {
        /// The random track.
        piece: PieceId,
        /// The chosen way out.
        exit: Exit,
    },
    /// The train crossed a piece.
    Score {
        /// Points for this piece.
        points: u32,
        /// The piece's type.
        piece: TrackKind,
        /// Which piece.
        id: PieceId,
        /// Score after adding the points.
        total: u32,
    },
    /// The train's track was picked up: the train is carried and waits.
    TrainLifted,
    /// The train's track is down again: the train goes on.
    TrainSetDown,
    /// The train's track is off the table (lifted or gone from view): `remaining_s` whole
    /// seconds are left to put it down (one event when it goes, then one per second).
    CarryCountdown {
        /// Whole seconds left before the game ends.
        remaining_s: u32,
    },
    /// The game ended.
    GameOver {
        /// Why and with what score.
        ending: Ending,
    },
}
