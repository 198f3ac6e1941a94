//! The demo player: the game state in, moves of virtual tags in the simulator's scene out.
//!
//! It plays as a person at the table would, only through the scene the virtual camera
//! renders: it lays the board, holds the start tag in view until a game starts, then lays
//! track tags in front of the train where [`AutoPlayer`] says (board coordinates, turned
//! into the simulator's table frame here), sliding each tag from where it lies. Spare
//! tags wait in a tray beside the board. Now and then a hand covers a track ahead of the
//! train for a moment; sometimes the player is too late on purpose, so games end.
//! The user can take a tag over ([`DemoPlayer::grab`]): the player then leaves the table
//! alone for a while.

use trax_model::rotation::wrap_deg_below_180;
use trax_model::BoardOnTable;
use trax_sim::{Hand, Ink, Scenario, Scene, TagPlacement};

use host_game::game::autoplay::{AutoParams, AutoPlayer};
use host_game::game::{GameState, Phase, PieceId, Rng, Vec2};

/// Sliding speed of a tag moved by the player (mm/s): slow enough for the tracker to
/// follow it frame by frame (about 20 mm per frame at 30 fps).
const SLIDE_MM_S: f64 = 450.0;
/// How long a covering hand stays (s): under the tracker's one-second occlusion memory.
const HAND_S: f64 = 0.6;
/// Mean time between hands during a game (s).
const HAND_EVERY_S: f64 = 9.0;
/// Seconds of user inactivity before the player takes over again.
const USER_IDLE_S: f64 = 10.0;
/// A closed loop is broken after this long (s): the player takes a piece away, so that
/// the game asks for track again and can end.
const LOOP_BREAK_S: f64 = 15.0;
/// Wait after a game ends before the start tag comes back (s).
const RESTART_AFTER_S: f64 = 3.0;

/// Board frame <-> simulator table frame: `trax_model`'s [`BoardOnTable`], which does the
/// geometry, with the game's `Vec2` (f32) on the board side and table mm in f64.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoardFrame(pub BoardOnTable<f64>);

impl BoardFrame {
    /// The frame whose origin is the upper-left tag and x toward the upper-right one (y is
    /// 90 degrees clockwise from x, seen from above), in table mm; `None` when they coincide.
    pub fn from_tags(ul: [f64; 2], ur: [f64; 2]) -> Option<Self> {
        BoardOnTable::from_tags(ul, ur).map(BoardFrame)
    }

    /// Table point of board point (mm).
    pub fn to_table(&self, b: Vec2) -> [f64; 2] {
        self.0.to_table([f64::from(b.x), f64::from(b.y)])
    }

    /// Board point of table point (mm).
    pub fn to_board(&self, t: [f64; 2]) -> Vec2 {
        let [x, y] = self.0.to_board(t);
        Vec2::new(x as f32, y as f32)
    }

    /// Table angle (ccw from above) of a board angle (from board +x toward +y).
    pub fn to_table_deg(&self, board_deg: f32) -> f64 {
        self.0.to_table_deg(f64::from(board_deg))
    }

    /// Board angle of a table angle.
    pub fn to_board_deg(&self, table_deg: f64) -> f32 {
        self.0.to_board_deg(table_deg) as f32
    }
}

#[derive(Clone, Copy, Debug)]
struct Slide {
    tag: usize,
    from: [f64; 3],
    to: [f64; 3],
    t: f64,
    dur: f64,
}

#[derive(Clone, Copy, Debug)]
enum Stage {
    /// Board tags down; the start tag comes into view at `at`.
    Setup,
    /// The start tag is held in view.
    Starting,
    /// A game runs.
    Playing,
    /// A game ended at game-clock time `since`.
    Over { since: f64 },
}

/// The game's tile: one card, the 50 mm tag plus its 5 mm quiet zone on each side (60 mm).
pub const TILE_MM: f32 = host_game::game::tile_for_tag(trax_model::tag::SPEC_SIDE_MM);

/// Where the start tag is held (board mm): the middle of the default board.
const START_AT: Vec2 = Vec2::new(210.0, 150.0);

/// The scripted player of the demo.
pub struct DemoPlayer {
    frame: BoardFrame,
    auto: AutoPlayer,
    rng: Rng,
    slides: Vec<Slide>,
    /// Scene index of the start tag.
    start_idx: usize,
    /// Scene indices of the track tags.
    track_idx: Vec<usize>,
    /// Tray slots (table mm) beside the board.
    tray: Vec<[f64; 2]>,
    stage: Stage,
    clock: f64,
    hand_until: Option<f64>,
    next_hand: f64,
    user_until: f64,
    tile_mm: f32,
    loop_since: Option<f64>,
}

/// Table point where a tag is hidden from the camera (the start tag while not held).
const AWAY: [f64; 2] = [2000.0, 2000.0];

impl DemoPlayer {
    /// The demo's scene and its player: the default game set's camera and board tags, the
    /// start tag out of view, 12 track tags (IDs 4..=12, 4, 5, 6) in trays left and right of
    /// the board. `seed` varies the player's choices.
    pub fn new(seed: u64, miss_chance: f32) -> (Scene, DemoPlayer) {
        let mut scene = Scene::board_default(Scenario::Indirect);
        let board: Vec<TagPlacement> = scene.tags.iter().copied().filter(|t| t.id <= 2).collect();
        let pos = |id: u16| {
            board
                .iter()
                .find(|t| t.id == id)
                .map(|t| [t.x_mm, t.y_mm])
                .unwrap_or([0.0, 0.0])
        };
        // The default scene's board tags are always apart; centred is where they lie.
        let frame = BoardFrame::from_tags(pos(0), pos(1)).unwrap_or(BoardFrame(
            BoardOnTable::centred(trax_sim::scene::BOARD_AREA_MM),
        ));
        let (hx, hy) = (
            trax_sim::scene::BOARD_AREA_MM[0] / 2.0,
            trax_sim::scene::BOARD_AREA_MM[1] / 2.0,
        );
        // Two tray columns outside the board tags' paper, six slots each; cards 60 mm
        // square (tag plus quiet zone) must not cover each other.
        let mut tray = Vec::new();
        for side in [-1.0, 1.0] {
            for k in 0..6 {
                let y = hy + 4.0 - 61.5 * f64::from(k);
                tray.push([side * (hx + 72.0), y]);
            }
        }
        scene.tags = board;
        let start_idx = scene.tags.len();
        let mut start = TagPlacement::new(3, AWAY[0], AWAY[1], 0.0);
        start.theta_deg = 10.0;
        scene.tags.push(start);
        let ids = [4u16, 5, 6, 7, 8, 9, 10, 11, 12, 4, 5, 6];
        let mut track_idx = Vec::new();
        for (k, &id) in ids.iter().enumerate() {
            let slot = tray[k % tray.len()];
            let mut t = TagPlacement::new(id, slot[0], slot[1], 0.0);
            t.ink = if k % 2 == 0 {
                Ink::DarkBlue
            } else {
                Ink::DarkGreen
            };
            track_idx.push(scene.tags.len());
            scene.tags.push(t);
        }
        let player = DemoPlayer {
            frame,
            auto: AutoPlayer::new(AutoParams {
                lead_mm: 90.0,
                miss_chance,
                seed,
            }),
            rng: Rng::new(seed ^ 0x5eed),
            slides: Vec::new(),
            start_idx,
            track_idx,
            tray,
            stage: Stage::Setup,
            clock: 0.0,
            hand_until: None,
            next_hand: HAND_EVERY_S,
            user_until: 0.0,
            tile_mm: TILE_MM,
            loop_since: None,
        };
        (scene, player)
    }

    /// Board <-> table conversion used for the scene.
    pub fn board_frame(&self) -> &BoardFrame {
        &self.frame
    }

    /// Advances the player by `dt_s` seconds after the game's latest state and changes
    /// `scene` accordingly (call once per camera frame).
    pub fn update(&mut self, state: &GameState, scene: &mut Scene, dt_s: f64) {
        self.clock += dt_s;
        if let Some(g) = state.board {
            self.tile_mm = g.tile_mm;
        }
        let user = self.clock < self.user_until;
        match self.stage {
            Stage::Setup => {
                if self.clock > 1.0 && state.board.is_some() {
                    self.place_start(scene, true);
                    self.stage = Stage::Starting;
                }
            }
            Stage::Starting => {
                if matches!(state.phase, Phase::Station { .. } | Phase::Running) {
                    self.place_start(scene, false);
                    self.stage = Stage::Playing;
                    self.next_hand = self.clock + HAND_EVERY_S * (0.5 + self.rng.unit() as f64);
                }
            }
            Stage::Playing => {
                if matches!(state.phase, Phase::Over { .. }) {
                    self.stage = Stage::Over { since: self.clock };
                }
            }
            Stage::Over { since } => {
                if matches!(state.phase, Phase::Station { .. } | Phase::Running) {
                    self.stage = Stage::Playing;
                } else if self.clock - since > RESTART_AFTER_S && !user {
                    self.place_start(scene, true);
                    self.stage = Stage::Starting;
                }
            }
        }
        if !user {
            if let Some(p) = self.auto.decide(state, self.tile_mm) {
                self.lay(state, scene, p);
            }
            self.hands(state, scene);
            self.break_loop(state, scene);
        }
        self.advance_slides(scene, dt_s);
    }

    fn place_start(&mut self, scene: &mut Scene, held: bool) {
        if self.start_idx >= scene.tags.len() {
            return;
        }
        // Held where no card lies, or its tag would cover another's border.
        let free = |p: [f64; 2], tags: &[TagPlacement], me: usize| {
            tags.iter()
                .enumerate()
                .all(|(i, t)| i == me || (t.x_mm - p[0]).hypot(t.y_mm - p[1]) > 70.0)
        };
        let at = if held {
            let mut spots = vec![START_AT];
            for j in 0..4 {
                for i in 0..6 {
                    spots.push(Vec2::new(45.0 + 66.0 * i as f32, 40.0 + 70.0 * j as f32));
                }
            }
            spots
                .into_iter()
                .map(|b| self.frame.to_table(b))
                .find(|p| free(*p, &scene.tags, self.start_idx))
                .unwrap_or_else(|| self.frame.to_table(START_AT))
        } else {
            AWAY
        };
        if let Some(t) = scene.tags.get_mut(self.start_idx) {
            t.x_mm = at[0];
            t.y_mm = at[1];
        }
    }

    /// Starts sliding the tag a placement names to its target, unless it is on its way.
    fn lay(
        &mut self,
        state: &GameState,
        scene: &mut Scene,
        p: host_game::game::autoplay::Placement,
    ) {
        let Some(piece) = state.piece(PieceId::Tag(p.tag)) else {
            return;
        };
        let target_xy = self.frame.to_table(Vec2::new(p.x_mm, p.y_mm));
        let target_th = self.frame.to_table_deg(p.theta_deg);
        // The scene tag with that ID nearest where the box sees the piece.
        let seen_at = self.frame.to_table(piece.pose.pos);
        let Some(idx) = self
            .track_idx
            .iter()
            .copied()
            .filter(|&i| scene.tags.get(i).is_some_and(|t| t.id == p.tag.id))
            .min_by(|&a, &b| {
                let d = |i: usize| {
                    let t = &scene.tags[i];
                    (t.x_mm - seen_at[0]).hypot(t.y_mm - seen_at[1])
                };
                d(a).total_cmp(&d(b))
            })
        else {
            return;
        };
        let to = [target_xy[0], target_xy[1], target_th];
        if let Some(s) = self.slides.iter().find(|s| s.tag == idx) {
            if (s.to[0] - to[0]).hypot(s.to[1] - to[1]) < 1.0 {
                return;
            }
        }
        let t = &scene.tags[idx];
        let from = [t.x_mm, t.y_mm, t.theta_deg];
        if (from[0] - to[0]).hypot(from[1] - to[1]) < 0.5
            && wrap_deg_below_180(from[2] - to[2]).abs() < 0.5
        {
            return;
        }
        self.slides.retain(|s| s.tag != idx);
        let dist = (from[0] - to[0]).hypot(from[1] - to[1]);
        self.slides.push(Slide {
            tag: idx,
            from,
            to,
            t: 0.0,
            dur: (dist / SLIDE_MM_S).max(0.25),
        });
    }

    fn advance_slides(&mut self, scene: &mut Scene, dt: f64) {
        for s in &mut self.slides {
            s.t = (s.t + dt).min(s.dur);
            let k = s.t / s.dur;
            // Ease in and out, as a hand moves.
            let e = k * k * (3.0 - 2.0 * k);
            if let Some(t) = scene.tags.get_mut(s.tag) {
                t.x_mm = s.from[0] + (s.to[0] - s.from[0]) * e;
                t.y_mm = s.from[1] + (s.to[1] - s.from[1]) * e;
                let d = wrap_deg_below_180(s.to[2] - s.from[2]);
                t.theta_deg = wrap_deg_below_180(s.from[2] + d * e);
            }
        }
        self.slides.retain(|s| s.t < s.dur);
    }

    /// Takes a piece out of a loop the train has been circling for a while, back to the tray.
    fn break_loop(&mut self, state: &GameState, scene: &mut Scene) {
        if state.phase != Phase::Running || state.next_connection.is_some() {
            self.loop_since = None;
            return;
        }
        let since = *self.loop_since.get_or_insert(self.clock);
        if self.clock - since < LOOP_BREAK_S {
            return;
        }
        self.loop_since = None;
        let Some(piece) = state.route_ahead.get(3).and_then(|id| state.piece(*id)) else {
            return;
        };
        let seen_at = self.frame.to_table(piece.pose.pos);
        let Some(idx) = self.track_idx.iter().copied().min_by(|&a, &b| {
            let d =
                |i: usize| (scene.tags[i].x_mm - seen_at[0]).hypot(scene.tags[i].y_mm - seen_at[1]);
            d(a).total_cmp(&d(b))
        }) else {
            return;
        };
        let free = self.tray.iter().copied().find(|slot| {
            scene
                .tags
                .iter()
                .all(|t| (t.x_mm - slot[0]).hypot(t.y_mm - slot[1]) > 40.0)
        });
        let Some(slot) = free else { return };
        let t = &scene.tags[idx];
        let from = [t.x_mm, t.y_mm, t.theta_deg];
        let dist = (from[0] - slot[0]).hypot(from[1] - slot[1]);
        self.slides.retain(|s| s.tag != idx);
        self.slides.push(Slide {
            tag: idx,
            from,
            to: [slot[0], slot[1], 0.0],
            t: 0.0,
            dur: (dist / SLIDE_MM_S).max(0.25),
        });
    }

    fn hands(&mut self, state: &GameState, scene: &mut Scene) {
        if let Some(until) = self.hand_until {
            if self.clock >= until {
                scene.hands.clear();
                self.hand_until = None;
            }
            return;
        }
        if self.clock < self.next_hand || state.phase != Phase::Running {
            return;
        }
        self.next_hand = self.clock + HAND_EVERY_S * (0.5 + self.rng.unit() as f64);
        // Cover a piece ahead of the train (not the one it is on): its ghost must carry on.
        let Some(id) = state
            .route_ahead
            .iter()
            .skip(1)
            .find(|id| matches!(id, PieceId::Tag(_)))
        else {
            return;
        };
        let Some(piece) = state.piece(*id) else {
            return;
        };
        let at = self.frame.to_table(piece.pose.pos);
        // The palm right over the tag, the arm reaching in from the viewer's side: a tag
        // half under a finger can read as tilted (lifted), a covered one reads as occluded.
        let hand = Hand::new(at[0], at[1], 90.0);
        scene.hands.push(hand);
        self.hand_until = Some(self.clock + HAND_S);
    }

    /// The user grabbed the tag nearest board point `at` (within a tile): returns its scene
    /// index. The player leaves the table alone while the user plays.
    pub fn grab(&mut self, scene: &Scene, at: Vec2) -> Option<usize> {
        let p = self.frame.to_table(at);
        let idx = self
            .track_idx
            .iter()
            .chain(std::iter::once(&self.start_idx))
            .copied()
            .filter(|&i| {
                scene.tags.get(i).is_some_and(|t| {
                    (t.x_mm - p[0]).hypot(t.y_mm - p[1]) < f64::from(self.tile_mm) * 0.7
                })
            })
            .min_by(|&a, &b| {
                let d = |i: usize| (scene.tags[i].x_mm - p[0]).hypot(scene.tags[i].y_mm - p[1]);
                d(a).total_cmp(&d(b))
            })?;
        self.user_until = self.clock + USER_IDLE_S;
        self.slides.retain(|s| s.tag != idx);
        Some(idx)
    }

    /// Moves grabbed tag `idx` to board point `at`, turned by `turn_deg` more.
    pub fn drag(&mut self, scene: &mut Scene, idx: usize, at: Vec2, turn_deg: f32) {
        self.user_until = self.clock + USER_IDLE_S;
        let p = self.frame.to_table(at);
        if let Some(t) = scene.tags.get_mut(idx) {
            t.x_mm = p[0];
            t.y_mm = p[1];
            // Board angles grow clockwise on screen; table angles counter-clockwise.
            t.theta_deg = wrap_deg_below_180(t.theta_deg - f64::from(turn_deg));
        }
    }

    /// Tray slots beside the board (table mm).
    pub fn tray(&self) -> &[[f64; 2]] {
        &self.tray
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn board_frame_of_the_default_scene_flips_y_and_angles() {
        // Default board tags: UL (-210, 150), UR (210, 150), LR (210, -150) in table mm.
        let f = BoardFrame::from_tags([-210.0, 150.0], [210.0, 150.0]).expect("a frame");
        let t = f.to_table(Vec2::new(100.0, 50.0));
        assert!(
            (t[0] + 110.0).abs() < 1e-9 && (t[1] - 100.0).abs() < 1e-9,
            "{t:?}"
        );
        let b = f.to_board([-110.0, 100.0]);
        assert!((b.x - 100.0).abs() < 1e-4 && (b.y - 50.0).abs() < 1e-4);
        // Board angles turn toward board +y (table -y): the sign flips.
        assert!((f.to_table_deg(30.0) + 30.0).abs() < 1e-9);
        assert!((f.to_board_deg(-30.0) - 30.0).abs() < 1e-4);
    }

    #[test]
    fn tray_and_start_tag_are_in_view_and_off_the_board() {
        let (scene, player) = DemoPlayer::new(1, 0.0);
        assert_eq!(scene.tags.len(), 3 + 1 + 12);
        let cam = scene.camera;
        for t in &scene.tags {
            if t.id == 3 {
                continue;
            }
            let h = 30.0;
            for (dx, dy) in [(-h, -h), (h, -h), (h, h), (-h, h)] {
                let w = t.to_world([dx, dy, 0.0]);
                let px = cam.project(scene.placement.to_camera(w));
                let ok = px.is_some_and(|[u, v]| u > 2.0 && v > 2.0 && u < 637.0 && v < 477.0);
                assert!(
                    ok,
                    "tag {} at ({}, {}) corner {dx},{dy} out of view: {px:?}",
                    t.id, t.x_mm, t.y_mm
                );
            }
        }
        for s in player.tray() {
            let b = player.board_frame().to_board(*s);
            assert!(b.x < -30.0 || b.x > 450.0, "tray slot {s:?} on the board");
        }
    }
}
