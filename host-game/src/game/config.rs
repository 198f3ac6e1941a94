//! Game configuration: tag roles, tag size, connection thresholds, timings and speeds.
//!
//! Which IDs play which role is configuration, not code, and it is board-config's: the
//! roles are a profile's `[tags]` section ([`TagRoles`] is `board_config::Tags`), the start
//! trigger and the deck its `[game]` section, so the box and the host read one definition.
//! The defaults match the printed set (board 0, 1, 2; start 3; tracks 4..=12).

use super::track::TrackKind;

/// Which tag IDs play which role on the table: a profile's `[tags]` section. The game reads
/// its IDs; its `tag_mm` is the printed size the tile ([`GameConfig::tag_size_mm`]) was made
/// from by [`GameConfig::with_profile`].
pub type TagRoles = board_config::Tags;

/// What makes the train leave the station: a profile's `[game] start_trigger`. With
/// `StartTag` (the thesis rule) the start tag held for `start_hold_s` sets up a game and the
/// train leaves after `station_wait_s`; with `TrackAhead` the station is set up as soon as
/// the board is known (and again `restart_after_s` after a game ends), and laying a track
/// joined in front of the train starts it (the start tag still restarts a game).
pub use board_config::StartTrigger;

/// Every ID with a role: the board tags, the start tag, then the track tags (in the
/// profile's order, repeats kept).
pub fn role_ids(roles: &TagRoles) -> Vec<u16> {
    let mut ids = roles.board_ids().ids().to_vec();
    ids.push(roles.start);
    ids.extend_from_slice(&roles.track);
    ids
}

/// Every tunable of the game, with units. `Default` gives the values the tests and the demo use.
#[derive(Clone, Debug, PartialEq)]
pub struct GameConfig {
    /// Tag roles.
    pub roles: TagRoles,
    /// Printed tag side length in mm; a track tile is one tag size square. Typical 50.
    pub tag_size_mm: f32,
    /// Fixed time step in seconds (1/60). Every rule runs on whole ticks of this length.
    pub dt_s: f32,
    /// Seed for dealing, the station tile and random tracks.
    pub seed: u64,
    /// The pieces dealt at every start, each to one track ID drawn at random (every
    /// assignment of pieces to IDs equally likely). Thesis: three straights, three turns,
    /// one crossing, one random (`board_config::THESIS_DECK`). Needs at least as many
    /// track IDs as pieces.
    pub deck: Vec<board_config::TrackKind>,
    /// What the track IDs beyond the deck's length are: `Spare` (default) leaves them
    /// undealt (the game ignores them); a kind deals them all as that kind.
    pub extra_tracks: board_config::ExtraTracks,
    /// Two free connectors join when closer than this (mm). Typical 11: a player's few mm of
    /// placement plus the box's pose error on both pieces, up to 3-4 mm each on a small far
    /// tag in a dim room, must still join (8 left well-placed tracks unjoined).
    pub join_distance_mm: f32,
    /// ... and facing each other within this many degrees. Typical 20.
    pub join_angle_deg: f32,
    /// A join breaks only beyond this distance (mm); must exceed `join_distance_mm`. Typical 18.
    pub break_distance_mm: f32,
    /// ... or beyond this facing error (degrees); must exceed `join_angle_deg`. Typical 35.
    pub break_angle_deg: f32,
    /// When the train stops at an unjoined connector, connectors of other tracks within this
    /// distance (mm) make the ending `NotJoined` rather than `NoTrackAhead`. Typical 60.
    pub near_miss_mm: f32,
    /// What starts the train.
    pub start_trigger: StartTrigger,
    /// How long in total the start tag must be in view (seen or held up: lifted) to start a
    /// game (s). Thesis: 5. The time adds up over short absences (a hand covering it, the
    /// tracker missing a frame); see `start_dropout_s`.
    pub start_hold_s: f32,
    /// The hold so far is kept while the start tag is out of view for up to this long (s),
    /// and cleared after that (a tag shown minutes ago does not count). Typical 2.
    pub start_dropout_s: f32,
    /// After a game is set up, the start tag starts another only once it has left the box's
    /// report (taken away, not merely covered) for this long and come back (s). Typical 0.5.
    pub start_rearm_s: f32,
    /// Wait at the station before departure with the start-tag trigger (s). Typical 3.
    pub station_wait_s: f32,
    /// Speed leaving the station (mm/s). Typical 20.
    pub departure_speed_mm_s: f32,
    /// Acceleration once the train is on the first player-placed track (mm/s^2), without end.
    pub acceleration_mm_s2: f32,
    /// The station disappears this long after the train reached the first track (s).
    pub station_vanish_s: f32,
    /// How long the train's track may be off the table before the game ends (s): lifted
    /// (ends with `TrackLifted`) or gone from the box's report (ends with `TagLost`). The
    /// player sees the countdown; a tag with the same ID laid within this time anywhere a
    /// hand could have carried it since is the carried track (one laid farther is its twin,
    /// another card). The thesis's "short time"; typical 5.
    pub carry_timeout_s: f32,
    /// With [`StartTrigger::TrackAhead`], a new station is set up this long after an ending (s).
    pub restart_after_s: f32,
    /// The train that reaches the end of its line waits there this long before it runs off
    /// (s): a track set down just in time is on the table before the box has confirmed it
    /// (a few frames) and joined, and should carry the train on. The wait starts again when
    /// the train's own card, carried meanwhile, is set down. 0 ends at once. Typical 0.5.
    pub end_grace_s: f32,
}

impl Default for GameConfig {
    fn default() -> Self {
        Self {
            roles: TagRoles::default(),
            tag_size_mm: trax_model::tag::SPEC_SIDE_MM,
            dt_s: 1.0 / 60.0,
            seed: 1,
            deck: board_config::THESIS_DECK.to_vec(),
            extra_tracks: board_config::ExtraTracks::Spare,
            join_distance_mm: 11.0,
            join_angle_deg: 20.0,
            break_distance_mm: 18.0,
            break_angle_deg: 35.0,
            near_miss_mm: 60.0,
            start_trigger: StartTrigger::StartTag,
            start_hold_s: 5.0,
            start_dropout_s: 2.0,
            start_rearm_s: 0.5,
            station_wait_s: 3.0,
            departure_speed_mm_s: 20.0,
            acceleration_mm_s2: 1.0,
            station_vanish_s: 4.0,
            carry_timeout_s: 5.0,
            restart_after_s: 5.0,
            end_grace_s: 0.5,
        }
    }
}

/// A configuration value that cannot work.
#[derive(Clone, Debug, PartialEq)]
pub enum ConfigError {
    /// A length, time or speed that must be positive and finite is not; the field is named.
    NotPositive(&'static str),
    /// A break threshold does not exceed its join threshold: the link would flicker.
    NoHysteresis(&'static str),
    /// The deck is empty.
    BadDeck,
    /// A tag ID has two roles.
    RoleClash(u16),
    /// Fewer track IDs than pieces in the deck: the set cannot be dealt.
    TooFewTrackIds {
        /// Distinct track IDs given.
        ids: usize,
        /// Pieces in the deck.
        pieces: usize,
    },
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ConfigError::NotPositive(name) => {
                write!(f, "game config: `{name}` must be a positive finite number")
            }
            ConfigError::NoHysteresis(name) => write!(
                f,
                "game config: `{name}` must be larger than its join threshold, or resting tracks flicker"
            ),
            ConfigError::BadDeck => write!(
                f,
                "game config: the deck must list at least one of straight, turn, crossing, random"
            ),
            ConfigError::RoleClash(id) => {
                write!(f, "game config: tag ID {id} has more than one role; give each ID one role")
            }
            ConfigError::TooFewTrackIds { ids, pieces } => write!(
                f,
                "game config: {ids} track IDs (tags.track) for a deck of {pieces} pieces (game.deck); \
                 list at least {pieces} track IDs or shorten the deck"
            ),
        }
    }
}

impl std::error::Error for ConfigError {}

impl GameConfig {
    /// Checks that every value can work; [`super::Game::new`] calls this.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = [
            ("tag_size_mm", self.tag_size_mm),
            ("dt_s", self.dt_s),
            ("join_distance_mm", self.join_distance_mm),
            ("join_angle_deg", self.join_angle_deg),
            ("break_distance_mm", self.break_distance_mm),
            ("break_angle_deg", self.break_angle_deg),
            ("start_hold_s", self.start_hold_s),
            ("departure_speed_mm_s", self.departure_speed_mm_s),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError::NotPositive(name));
            }
        }
        let non_negative = [
            ("near_miss_mm", self.near_miss_mm),
            ("start_dropout_s", self.start_dropout_s),
            ("start_rearm_s", self.start_rearm_s),
            ("station_wait_s", self.station_wait_s),
            ("acceleration_mm_s2", self.acceleration_mm_s2),
            ("station_vanish_s", self.station_vanish_s),
            ("carry_timeout_s", self.carry_timeout_s),
            ("restart_after_s", self.restart_after_s),
            ("end_grace_s", self.end_grace_s),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::NotPositive(name));
            }
        }
        if self.break_distance_mm <= self.join_distance_mm {
            return Err(ConfigError::NoHysteresis("break_distance_mm"));
        }
        if self.break_angle_deg <= self.join_angle_deg {
            return Err(ConfigError::NoHysteresis("break_angle_deg"));
        }
        if self.deck.is_empty() {
            return Err(ConfigError::BadDeck);
        }
        let mut tracks = self.roles.track.clone();
        tracks.sort_unstable();
        tracks.dedup();
        if tracks.len() < self.deck.len() {
            return Err(ConfigError::TooFewTrackIds {
                ids: tracks.len(),
                pieces: self.deck.len(),
            });
        }
        let mut sorted = role_ids(&self.roles);
        sorted.sort_unstable();
        if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
            return Err(ConfigError::RoleClash(w[0]));
        }
        Ok(())
    }
}

impl GameConfig {
    /// This configuration with the `[tags]` and `[game]` sections of a board-config profile:
    /// roles, start trigger, start hold, deck, extra tracks and carry time. The tile is one
    /// card: the printed tag plus its quiet zone on both sides (docs/tag-spec.md: 5 mm for 50 mm),
    /// so cards laid edge to edge join. Checked with [`GameConfig::validate`].
    pub fn with_profile(mut self, p: &board_config::Profile) -> Result<Self, ConfigError> {
        self.roles = p.tags.clone();
        self.tag_size_mm = tile_for_tag(p.tags.tag_mm as f32);
        let g = &p.game;
        self.start_trigger = g.start_trigger;
        self.start_hold_s = g.start_hold_s as f32;
        self.deck = g.deck.clone();
        self.extra_tracks = g.extra_tracks;
        self.carry_timeout_s = g.carry_timeout_s as f32;
        self.validate()?;
        Ok(self)
    }

    /// The kind dealt to track ID number `i` of a shuffled deal: the deck's `i`-th piece,
    /// past the deck the extra kind, or None for a spare.
    pub fn dealt_kind(&self, i: usize) -> Option<TrackKind> {
        match self.deck.get(i) {
            Some(&k) => Some(k.into()),
            None => extra_kind(self.extra_tracks),
        }
    }
}

/// The tile side (mm) for a printed tag side: the tag and a quiet zone of a tenth of its
/// side on each end (docs/tag-spec.md: 5 mm around a 50 mm tag, so 60 mm).
pub const fn tile_for_tag(tag_mm: f32) -> f32 {
    // Times 6, then divided by 5: exact for whole millimetres (1.2 is not a binary fraction).
    tag_mm * 6.0 / 5.0
}

/// The piece kind `[game] extra_tracks` deals, or None for spares.
pub fn extra_kind(e: board_config::ExtraTracks) -> Option<TrackKind> {
    match e {
        board_config::ExtraTracks::Spare => None,
        board_config::ExtraTracks::Straight => Some(TrackKind::Straight),
        board_config::ExtraTracks::Turn => Some(TrackKind::Turn),
        board_config::ExtraTracks::Crossing => Some(TrackKind::Crossing),
        board_config::ExtraTracks::Random => Some(TrackKind::Random),
    }
}
