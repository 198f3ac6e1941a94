//! `[game]`: how a game starts and which track pieces are dealt.

use serde::{Deserialize, Serialize};

use crate::check::Checker;

/// What starts a game.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartTrigger {
    /// The start tag held in view for `start_hold_s` (the thesis' rule).
    StartTag,
    /// A track tag placed ahead of the train.
    TrackAhead,
}

/// A track type a profile can deal (`[game] deck`, `[game] extra_tracks`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackKind {
    /// Two connectors on opposite sides.
    Straight,
    /// A quarter circle between two adjacent sides.
    Turn,
    /// Two straight paths that cross.
    Crossing,
    /// Four connectors; the exit is rolled when the train enters.
    Random,
}

/// What the track IDs beyond the deck's length are (`[game] extra_tracks`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExtraTracks {
    /// Spares: not dealt, the game ignores them (the default).
    Spare,
    /// Dealt as straights.
    Straight,
    /// Dealt as turns.
    Turn,
    /// Dealt as crossings.
    Crossing,
    /// Dealt as random tracks.
    Random,
}

/// The thesis's set: three straights, three turns, one crossing, one random track.
pub const THESIS_DECK: [TrackKind; 8] = [
    TrackKind::Straight,
    TrackKind::Straight,
    TrackKind::Straight,
    TrackKind::Turn,
    TrackKind::Turn,
    TrackKind::Turn,
    TrackKind::Crossing,
    TrackKind::Random,
];

/// `[game]`: how a game starts and what is dealt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Game {
    /// `"start_tag"` (default) or `"track_ahead"`.
    pub start_trigger: StartTrigger,
    /// Seconds the start tag must be in view in total (0.5..=60, default 5).
    pub start_hold_s: f64,
    /// The pieces dealt at every start, one per track ID, to IDs drawn at random (default
    /// the thesis's set: 3 straights, 3 turns, 1 crossing, 1 random). `tags.track` needs at
    /// least this many IDs (the game checks that).
    pub deck: Vec<TrackKind>,
    /// What the track IDs beyond the deck are: `"spare"` (default: not dealt) or a type.
    pub extra_tracks: ExtraTracks,
    /// Seconds the train's track may be off the table (lifted, or gone from view) before
    /// the game ends; the player sees the countdown (1..=30, default 5).
    pub carry_timeout_s: f64,
}

impl Default for Game {
    fn default() -> Self {
        Game {
            start_trigger: StartTrigger::StartTag,
            start_hold_s: 5.0,
            deck: THESIS_DECK.to_vec(),
            extra_tracks: ExtraTracks::Spare,
            carry_timeout_s: 5.0,
        }
    }
}

impl Game {
    /// Reports every out-of-range `[game]` value to `c`.
    pub(crate) fn check(&self, c: &mut Checker) {
        c.range(
            "game.start_hold_s",
            self.start_hold_s,
            &(0.5..=60.0),
            "0.5..=60 seconds",
        );
        // The deck's length against tags.track is the game's check (trax-game names both
        // keys): the box does not deal, and must not refuse a profile for it.
        c.check(
            "game.deck",
            &format!("{:?}", self.deck),
            !self.deck.is_empty(),
            "a non-empty list of \"straight\", \"turn\", \"crossing\", \"random\"",
        );
        c.range(
            "game.carry_timeout_s",
            self.carry_timeout_s,
            &(1.0..=30.0),
            "1..=30 seconds",
        );
    }
}
