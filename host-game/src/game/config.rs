//! Game configuration: tag roles, tag size, connection thresholds, timings and speeds.
//!
//! Which IDs play which role is configuration, not code: a board-config profile fills
//! [`TagRoles`]; the defaults match the printed set (board 0, 1, 2; start 3; tracks 4..=12).

use super::track::TrackKind;

/// Which tag IDs play which role on the table.
#[derive(Clone, Debug, PartialEq)]
pub struct TagRoles {
    /// Board tags marking the upper-left, upper-right and lower-right corners, in that order.
    pub board: [u16; 3],
    /// The start tag: held in view for [`GameConfig::start_hold_s`] it starts a game.
    pub start: u16,
    /// Track tags; each is dealt a track type when a game starts.
    pub tracks: Vec<u16>,
}

impl Default for TagRoles {
    fn default() -> Self {
        Self {
            board: [0, 1, 2],
            start: 3,
            tracks: (4..=12).collect(),
        }
    }
}

impl TagRoles {
    /// True when `id` is one of the track tags.
    pub fn is_track(&self, id: u16) -> bool {
        self.tracks.contains(&id)
    }
}

/// What makes the train leave the station.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StartTrigger {
    /// The thesis rule: the start tag held for `start_hold_s` sets up a game; the train
    /// leaves the station after `station_wait_s`.
    #[default]
    StartTag,
    /// A tester's suggestion: the station is set up as soon as the board is known (and again
    /// `restart_after_s` after a game ends); laying a track joined in front of the train
    /// starts it. The start tag still restarts a game.
    TrackAhead,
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
    /// Track types dealt at the start of a game; tag i of the shuffled track IDs gets
    /// `deck[i % deck.len()]`. Thesis: three straights, three turns, one crossing, one random.
    pub deck: Vec<TrackKind>,
    /// Two free connectors join when closer than this (mm). Typical 8.
    pub join_distance_mm: f32,
    /// ... and facing each other within this many degrees. Typical 20.
    pub join_angle_deg: f32,
    /// A join breaks only beyond this distance (mm); must exceed `join_distance_mm`. Typical 15.
    pub break_distance_mm: f32,
    /// ... or beyond this facing error (degrees); must exceed `join_angle_deg`. Typical 35.
    pub break_angle_deg: f32,
    /// When the train stops at an unjoined connector, connectors of other tracks within this
    /// distance (mm) make the ending `NotJoined` rather than `NoTrackAhead`. Typical 60.
    pub near_miss_mm: f32,
    /// What starts the train.
    pub start_trigger: StartTrigger,
    /// How long the start tag must be held in view (s). Thesis: 5.
    pub start_hold_s: f32,
    /// How long the start tag may drop out of view without losing the progress (s).
    pub start_dropout_s: f32,
    /// Wait at the station before departure with the start-tag trigger (s). Typical 3.
    pub station_wait_s: f32,
    /// Speed leaving the station (mm/s). Typical 20.
    pub departure_speed_mm_s: f32,
    /// Acceleration once the train is on the first player-placed track (mm/s^2), without end.
    pub acceleration_mm_s2: f32,
    /// The station disappears this long after the train reached the first track (s).
    pub station_vanish_s: f32,
    /// How long the train's track may be missing from the input (picked up and not seen)
    /// before the game ends with `TagLost` (s). A tag that reappears with the same ID within
    /// this time is the carried track.
    pub carry_timeout_s: f32,
    /// With [`StartTrigger::TrackAhead`], a new station is set up this long after an ending (s).
    pub restart_after_s: f32,
}

impl Default for GameConfig {
    fn default() -> Self {
        use TrackKind::*;
        Self {
            roles: TagRoles::default(),
            tag_size_mm: 50.0,
            dt_s: 1.0 / 60.0,
            seed: 1,
            deck: vec![
                Straight, Straight, Straight, Turn, Turn, Turn, Crossing, Random,
            ],
            join_distance_mm: 8.0,
            join_angle_deg: 20.0,
            break_distance_mm: 15.0,
            break_angle_deg: 35.0,
            near_miss_mm: 60.0,
            start_trigger: StartTrigger::StartTag,
            start_hold_s: 5.0,
            start_dropout_s: 0.5,
            station_wait_s: 3.0,
            departure_speed_mm_s: 20.0,
            acceleration_mm_s2: 1.0,
            station_vanish_s: 4.0,
            carry_timeout_s: 5.0,
            restart_after_s: 5.0,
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
    /// The deck is empty or contains the station.
    BadDeck,
    /// A tag ID has two roles.
    RoleClash(u16),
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
            ("station_wait_s", self.station_wait_s),
            ("acceleration_mm_s2", self.acceleration_mm_s2),
            ("station_vanish_s", self.station_vanish_s),
            ("carry_timeout_s", self.carry_timeout_s),
            ("restart_after_s", self.restart_after_s),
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
        if self.deck.is_empty() || self.deck.contains(&TrackKind::Station) {
            return Err(ConfigError::BadDeck);
        }
        let r = &self.roles;
        let mut ids: Vec<u16> = r.board.to_vec();
        ids.push(r.start);
        ids.extend_from_slice(&r.tracks);
        let mut sorted = ids.clone();
        sorted.sort_unstable();
        if let Some(w) = sorted.windows(2).find(|w| w[0] == w[1]) {
            return Err(ConfigError::RoleClash(w[0]));
        }
        Ok(())
    }
}
