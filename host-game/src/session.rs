//! The session: link messages in, game ticks and a summary of the games played out.
//!
//! [`Session`] is the body of the host's frame loop ([`crate::app`]), the same for a camera
//! box, a replay and the demo's virtual box: table model + game + the record of every game.

use serde::Serialize;
use trax_wire::Msg;

use crate::game::{
    role_ids, tile_for_tag, ConfigError, EndCause, Event, Game, GameConfig, Phase, TagInput,
};
use crate::link;
use crate::preview::{PreviewCounters, Previews};
use crate::render::ending_label;
use crate::table::{Applied, TableModel};

/// The dictionary a profile's tag IDs are indices into: the project's printed tags
/// (docs/tag-spec.md, defined once in trax-model). A box reporting another family in its
/// Hello gets a note.
pub const ROLES_FAMILY: &str = trax_model::dictionary::FAMILY;

/// One game as summary.json records it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GameRecord {
    /// Final score (or the score so far for a game still running).
    pub score: u32,
    /// How it ended ("no track ahead", "track ahead but not joined", "tag lost",
    /// "box disconnected"), or None while it runs.
    pub ending: Option<&'static str>,
    /// For "track ahead but not joined": the gap between the connectors (mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gap_mm: Option<f32>,
    /// For "track ahead but not joined": how far they were from facing (degrees).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub angle_deg: Option<f32>,
    /// Game time (s).
    pub time_s: f32,
    /// Pieces the train crossed.
    pub pieces_crossed: u32,
    /// True for the game still running when the session ended.
    pub in_progress: bool,
}

/// The board as the game fitted it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct BoardRecord {
    /// Tiles along the upper side.
    pub cols: u32,
    /// Tiles along the left side.
    pub rows: u32,
}

/// What a session did: written as DIR/summary.json by `--record DIR`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    /// The game's seed: `--seed` with it replays the same deals, stations and rolls.
    pub seed: u64,
    /// Every game started, in order (the last one may be in progress).
    pub games: Vec<GameRecord>,
    /// Games started.
    pub games_started: u32,
    /// The box's tracker found the table frame (a Board message arrived).
    pub board_seen: bool,
    /// The board the game fitted, once it did.
    pub board: Option<BoardRecord>,
    /// Frames received from the box.
    pub frames: u64,
    /// Game time simulated (s).
    pub game_seconds: f64,
    /// PNG frames written.
    pub pngs: u32,
    /// Link counters at the end.
    pub link: Option<link::LinkCounters>,
    /// Camera previews and set-up reports received.
    pub previews: PreviewCounters,
}

/// Table model + game + record: the host's loop body, the same for every source.
pub struct Session {
    table: TableModel,
    game: Game,
    inputs: Vec<TagInput>,
    summary: Summary,
    notes: Vec<String>,
    previews: Previews,
}

impl Session {
    /// A session playing with `cfg`.
    pub fn new(cfg: GameConfig) -> Result<Self, ConfigError> {
        let seed = cfg.seed;
        Ok(Self {
            table: TableModel::new(),
            game: Game::new(cfg)?,
            inputs: Vec::new(),
            summary: Summary {
                seed,
                ..Summary::default()
            },
            notes: Vec::new(),
            previews: Previews::new(),
        })
    }

    /// Takes one message from the link.
    pub fn take(&mut self, msg: &Msg) -> Applied {
        let a = self.table.apply(msg);
        match a {
            Applied::Frame => {
                self.inputs = self.table.inputs();
                self.summary.frames += 1;
                if let Msg::Frame(f) = msg {
                    self.previews.frame(f.seq, f.capture_us, self.table.tags());
                }
            }
            Applied::Board => self.summary.board_seen = true,
            Applied::Hello => {
                if let Msg::Hello(h) = msg {
                    self.apply_hello(h);
                }
            }
            _ => {
                if matches!(msg, Msg::PreviewChunk(_) | Msg::Setup(_)) {
                    if let Some(n) = self.previews.take(msg) {
                        self.notes.push(n);
                    }
                    self.summary.previews = self.previews.counters();
                }
            }
        }
        a
    }

    /// The camera previews and set-up reports from the box (the latest of each).
    pub fn previews(&self) -> &Previews {
        &self.previews
    }

    /// The stream ended or the link was lost: a preview still arriving is lost (its note
    /// is queued for [`Session::drain_notes`]); the next one after a reconnect starts clean.
    pub fn end_of_stream(&mut self) {
        if let Some(n) = self.previews.finish() {
            self.notes.push(n);
        }
        self.summary.previews = self.previews.counters();
    }

    /// The box's Hello: its tag size sets the tile (the box measured with it, so it wins
    /// over the profile), and its dictionary (family and codes) must be the one the roles
    /// are written for and hold every role's ID; a mismatch is a note for the operator.
    fn apply_hello(&mut self, h: &trax_wire::Hello) {
        let tile = tile_for_tag(h.tag_size_mm);
        let now = self.game.config().tag_size_mm;
        // A NaN from the box counts as different (and is then refused).
        if !tile.is_finite() || (tile - now).abs() > 0.01 {
            match self.game.set_tag_size_mm(tile) {
                Ok(()) => self.notes.push(format!(
                    "the box's tags are {} mm (Hello): tiles of {tile} mm, not {now} mm; \
                     set [tags] tag_mm = {} in the profile to match",
                    h.tag_size_mm, h.tag_size_mm
                )),
                Err(_) => self.notes.push(format!(
                    "the box reports a tag size of {} mm, which cannot work: kept {now} mm tiles; \
                     check [tags] tag_mm in the box's profile",
                    h.tag_size_mm
                )),
            }
        }
        let codes = h.codes.len();
        if h.family.as_str() != ROLES_FAMILY {
            self.notes.push(format!(
                "the box reads the `{}` dictionary ({codes} codes), not {ROLES_FAMILY}: the tag \
                 IDs in [tags] name {ROLES_FAMILY} tags, so the roles may fall on other tags; \
                 run the box with {ROLES_FAMILY} or print the set from its dictionary",
                h.family.as_str()
            ));
        }
        let outside: Vec<u16> = role_ids(&self.game.config().roles)
            .into_iter()
            .filter(|&i| usize::from(i) >= codes)
            .collect();
        if !outside.is_empty() {
            self.notes.push(format!(
                "tag IDs {outside:?} are not in the box's {} dictionary ({codes} codes, IDs \
                 0..={}): those tags can never be seen; fix [tags] in the profile",
                h.family.as_str(),
                codes.saturating_sub(1)
            ));
        }
    }

    /// Messages for the operator since the last call (a Hello that disagrees with the
    /// configuration), each one line.
    pub fn drain_notes(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notes)
    }

    /// Advances the game one tick with the link in state `link`; returns its events.
    pub fn tick(&mut self, link: link::LinkState) -> &[Event] {
        let input = self.table.tick_input(&self.inputs, link);
        self.game.step(&input);
        self.summary.game_seconds += f64::from(self.game.config().dt_s);
        for e in self.game.events() {
            match e {
                Event::GameStarted => {
                    self.summary.games_started += 1;
                    self.summary.games.push(GameRecord {
                        score: 0,
                        ending: None,
                        gap_mm: None,
                        angle_deg: None,
                        time_s: 0.0,
                        pieces_crossed: 0,
                        in_progress: true,
                    });
                }
                Event::BoardFound { cols, rows } => {
                    self.summary.board = Some(BoardRecord {
                        cols: *cols,
                        rows: *rows,
                    })
                }
                Event::GameOver { ending } => {
                    if let Some(g) = self.summary.games.last_mut() {
                        g.score = ending.score;
                        g.ending = Some(ending_label(&ending.cause));
                        if let EndCause::NotJoined { gap_mm, angle_deg } = ending.cause {
                            g.gap_mm = Some(gap_mm);
                            g.angle_deg = Some(angle_deg);
                        }
                        g.time_s = ending.time_s;
                        g.pieces_crossed = ending.pieces_crossed;
                        g.in_progress = false;
                    }
                }
                _ => {}
            }
        }
        let s = self.game.state();
        if matches!(s.phase, Phase::Station { .. } | Phase::Running) {
            if let Some(g) = self.summary.games.last_mut() {
                g.score = s.score;
                g.time_s = s.time_s;
                g.pieces_crossed = s.pieces_crossed;
            }
        }
        self.game.events()
    }

    /// The table model.
    pub fn table(&self) -> &TableModel {
        &self.table
    }

    /// The game.
    pub fn game(&self) -> &Game {
        &self.game
    }

    /// The record so far.
    pub fn summary(&self) -> &Summary {
        &self.summary
    }

    /// The record so far, to add the figures only the caller knows (PNGs, link counters).
    pub fn summary_mut(&mut self) -> &mut Summary {
        &mut self.summary
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hello(tag_mm: f32, codes: usize) -> Msg {
        hello_of("trax9", tag_mm, codes)
    }

    fn hello_of(family_name: &str, tag_mm: f32, codes: usize) -> Msg {
        let mut c = trax_wire::heapless::Vec::new();
        for i in 0..codes {
            let _ = c.push(i as u16);
        }
        let mut family = trax_wire::heapless::String::new();
        let _ = family.push_str(family_name);
        Msg::Hello(trax_wire::Hello {
            protocol: trax_wire::PROTOCOL_VERSION,
            firmware: trax_wire::heapless::String::new(),
            width: 640,
            height: 480,
            fx: 500.0,
            fy: 500.0,
            cx: 319.5,
            cy: 239.5,
            dist: [0.0; 5],
            tag_size_mm: tag_mm,
            family,
            codes: c,
        })
    }

    #[test]
    fn hello_tag_size_sets_the_tile_and_its_codes_check_the_roles() {
        let cfg = GameConfig::default()
            .with_profile(&board_config::Profile::default())
            .unwrap();
        let mut s = Session::new(cfg).unwrap();
        assert_eq!(s.game().config().tag_size_mm, 60.0);
        // The box agrees (50 mm tags, 13 codes): nothing to say.
        assert_eq!(s.take(&hello(50.0, 13)), Applied::Hello);
        assert!(s.drain_notes().is_empty());
        assert_eq!(s.game().config().tag_size_mm, 60.0);
        // 40 mm tags: 48 mm tiles, and the operator is told which key to fix.
        s.take(&hello(40.0, 13));
        assert_eq!(s.game().config().tag_size_mm, 48.0);
        let notes = s.drain_notes();
        assert!(
            notes.len() == 1 && notes[0].contains("tag_mm = 40"),
            "{notes:?}"
        );
        // A dictionary of 10 codes cannot show tags 10, 11, 12.
        s.take(&hello(40.0, 10));
        let notes = s.drain_notes();
        assert!(
            notes.len() == 1 && notes[0].contains("[10, 11, 12]"),
            "{notes:?}"
        );
        // Nonsense from the box is refused, the tile kept.
        s.take(&hello(f32::NAN, 13));
        assert_eq!(s.game().config().tag_size_mm, 48.0);
        assert_eq!(s.drain_notes().len(), 1);
    }

    #[test]
    fn hello_from_a_box_with_another_dictionary_is_named() {
        let cfg = GameConfig::default()
            .with_profile(&board_config::Profile::default())
            .unwrap();
        let mut s = Session::new(cfg).unwrap();
        // Another family with 32 codes: the roles fit, but they name other tags.
        s.take(&hello_of("tag16h5", 50.0, 32));
        let notes = s.drain_notes();
        assert!(
            notes.len() == 1
                && notes[0].contains("`tag16h5` dictionary (32 codes), not trax9")
                && notes[0].contains("[tags]"),
            "{notes:?}"
        );
        // Another family with 8 codes: both the family and tags 8..=12 are named.
        s.take(&hello_of("tiny", 50.0, 8));
        let notes = s.drain_notes();
        assert_eq!(notes.len(), 2, "{notes:?}");
        assert!(notes[0].contains("`tiny`"), "{notes:?}");
        assert!(
            notes[1].contains("[8, 9, 10, 11, 12]") && notes[1].contains("IDs 0..=7"),
            "{notes:?}"
        );
        // The tile stayed: both boxes said 50 mm, as the profile.
        assert_eq!(s.game().config().tag_size_mm, 60.0);
    }
}
