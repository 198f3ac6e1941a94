//! The scripted player: the game state in, moves of tags and hands in the scene out.
//!
//! It plays as the thesis's players did, only through the scene the virtual camera renders:
//! it lays the board, holds the start tag up until a game starts, then lays tracks ahead of
//! the train where [`AutoPlayer`] says, after a human reaction time and with a few mm and
//! degrees of placement error. By chance ([`Faults`]) it lays nothing (a miss), lays a
//! track turned a quarter wrong, starts only as the train arrives, moves a second tag at
//! the same time, rests a hand on a track for seconds, or lifts the train's track and
//! carries it elsewhere. It keeps the truth the judge needs: when each tag last moved,
//! whether it has lain still and in view, and what it did on purpose.

use host_game::game::autoplay::{pose_at, AutoParams, AutoPlayer, Lay, Placement};
use host_game::game::{
    ConnectorRef, GameState, NextConnection, Phase, Piece, PieceId, Pose, Presence, Rng, TrackKind,
    Vec2,
};
use trax_demo::player::BoardFrame;
use trax_model::rotation::wrap_deg_below_180;
use trax_sim::{Hand, Scene};

use super::table::{Table, AWAY};

/// Sliding speed of a tag laid by the player (mm/s), as the demo's player.
const SLIDE_MM_S: f64 = 450.0;
/// Speed of a carried track (mm/s): held up and moved more carefully.
const CARRY_MM_S: f64 = 200.0;
/// A tag that has lain still, flat and uncovered this long counts as placed (s).
pub const SETTLE_S: f64 = 1.0;
/// The start tag is held this high above the table (mm) while the game counts.
const START_HOLD_LIFT_MM: f64 = 30.0;
/// Seconds the player holds the start tag up while the game asks for it to be taken away
/// first, before doing so.
const START_HEED_S: f64 = 2.0;
/// A game ends by the player's choice after this much game time (s): it stops laying.
pub const DEFAULT_MAX_GAME_S: f64 = 150.0;

/// Middle fingertip of a [`Hand`] in its local frame (fingers toward +y, palm centre at the
/// origin), mm: where a hand pushing a card touches it.
pub const FINGERTIP_LOCAL_MM: [f64; 2] = [-10.0, 124.0];
/// Height of a hand whose fingertip rests on a card (mm): the simulator's hands are flat, so
/// a hand held this low, with one fingertip on the card, stands for the fingers on it.
pub const FINGER_HEIGHT_MM: f64 = 3.5;
/// How far above a carried card the palm holding it is (mm).
const PALM_OVER_CARD_MM: f64 = 15.0;
/// Duration of an accidental nudge (s): a knock, not a move.
const NUDGE_S: f64 = 0.25;

/// The two players the black-box games are played with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Player {
    /// The thesis's habits ([`Faults::rough`]): fingers on the cards, cards carried in the
    /// hand, long resting hands, nudges, wide placements, two hands at work.
    Rough,
    /// The careful player the harness first played with ([`Faults::default`]), kept for
    /// comparison.
    Gentle,
}

impl Player {
    /// The name on the command line and in the JSON report.
    pub fn name(self) -> &'static str {
        match self {
            Player::Rough => "rough",
            Player::Gentle => "gentle",
        }
    }

    /// The player named `name`.
    pub fn from_name(name: &str) -> Option<Player> {
        match name {
            "rough" => Some(Player::Rough),
            "gentle" => Some(Player::Gentle),
            _ => None,
        }
    }

    /// Its habits.
    pub fn faults(self) -> Faults {
        match self {
            Player::Rough => Faults::rough(),
            Player::Gentle => Faults::default(),
        }
    }
}

/// What the player does wrong, and how often.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Faults {
    /// Chance per required connection of laying nothing there.
    pub miss: f32,
    /// Chance per required connection of laying the track a quarter turn wrong.
    pub wrong_turn: f32,
    /// Chance per required connection of starting to lay only as the train arrives.
    pub late: f32,
    /// Chance per track laid of moving a second tag at the same time.
    pub double_move: f32,
    /// Mean time between hands resting on a track during a game (s); 0 for none.
    pub hand_every_s: f64,
    /// How long a resting hand stays (s, range).
    pub hand_s: [f64; 2],
    /// Chance per game of lifting the train's track and carrying it elsewhere.
    pub carry: f32,
    /// Largest placement error of a track's centre (mm).
    pub error_mm: f64,
    /// Largest placement error of a track's angle (degrees).
    pub error_deg: f64,
    /// Reaction time once the next track is due (s, range).
    pub reaction_s: [f64; 2],
    /// A fault made on purpose once the train has crossed this many pieces.
    pub deliberate: Option<(u32, Deliberate)>,
    /// Game time after which the player stops laying (s).
    pub max_game_s: f64,
    /// A fingertip on the card for the whole of every slide of a track card (a flat card is
    /// pushed, not lifted).
    pub finger_slide: bool,
    /// Chance per track laid that the fingertip stays on the card after it stops.
    pub finger_rest: f32,
    /// How long it stays there (s, range).
    pub finger_rest_s: [f64; 2],
    /// A carried card is held in the hand, the palm over it, all the way.
    pub carry_covered: bool,
    /// Mean time between accidental nudges of a resting card of the route (s); 0 for none.
    pub nudge_every_s: f64,
    /// How far a nudge moves the card (mm, range).
    pub nudge_mm: [f64; 2],
    /// Chance per track laid of leaving its edge lying over a neighbouring card's.
    pub overlap: f32,
    /// Chance per track laid of laying the random track instead, when it lies free.
    pub random_lay: f32,
}

impl Default for Faults {
    /// The mix the 200-game run plays: mostly careful, now and then each fault.
    fn default() -> Self {
        Faults {
            miss: 0.06,
            wrong_turn: 0.02,
            late: 0.02,
            double_move: 0.08,
            hand_every_s: 14.0,
            hand_s: [1.5, 8.0],
            carry: 0.3,
            error_mm: 3.0,
            error_deg: 3.0,
            reaction_s: [0.15, 0.6],
            deliberate: None,
            max_game_s: DEFAULT_MAX_GAME_S,
            finger_slide: false,
            finger_rest: 0.0,
            finger_rest_s: [0.0, 0.0],
            carry_covered: false,
            nudge_every_s: 0.0,
            nudge_mm: [0.0, 0.0],
            overlap: 0.0,
            random_lay: 0.0,
        }
    }
}

impl Faults {
    /// The thesis's players (section 11.2): each habit as they were seen playing.
    ///
    /// - a fingertip on the card for the whole slide, and for 0.5-4 s after it half the time
    ///   ("picking the tags up and not obscuring them is unwieldy": the cards were pushed and
    ///   held);
    /// - a picked-up card carried in the hand, covered ("the tracks were almost always
    ///   obscured when picked up");
    /// - hands resting on the route for 1.5-30 s (the occlusion every player complained of,
    ///   "when the situation was most dire"), as often as the gentle player's;
    /// - route cards nudged 1-8 mm by accident every 20 s on average (every player who
    ///   "usually accidentally" moved the train's track; the cardboard itself was knocked);
    /// - placements spread over 0-10 mm and 0-15 degrees (a tag "placed too far from the
    ///   adjoining tag" or "facing the wrong way" ended 34 of 73 games as the player's);
    /// - one lay in 8 overlapping a neighbour's edge by up to its quiet zone ("one tag had
    ///   been placed slightly on top of another"; deeper would hide the printed square, a
    ///   hiding the judge does not model for cards);
    /// - the random track laid like any other when it lies free, at its share of the deck
    ///   (1 in 8);
    /// - a second card moved by the other hand on one lay in 4 ("often multiple tags were
    ///   moved by the player").
    pub fn rough() -> Self {
        Faults {
            hand_s: [1.5, 30.0],
            double_move: 0.25,
            error_mm: 10.0,
            error_deg: 15.0,
            finger_slide: true,
            finger_rest: 0.5,
            finger_rest_s: [0.5, 4.0],
            carry_covered: true,
            nudge_every_s: 20.0,
            nudge_mm: [1.0, 8.0],
            overlap: 0.125,
            random_lay: 0.125,
            ..Faults::default()
        }
    }

    /// A careful player: small errors, short covering hands (under the box's occlusion
    /// memory), no other fault; the game ends only by `deliberate`.
    pub fn careful(deliberate: Option<(u32, Deliberate)>) -> Self {
        Faults {
            miss: 0.0,
            wrong_turn: 0.0,
            late: 0.0,
            double_move: 0.0,
            hand_every_s: 0.0,
            carry: 0.0,
            error_mm: 2.0,
            error_deg: 2.0,
            deliberate,
            ..Faults::default()
        }
    }
}

/// A fault the script makes on purpose to end a game.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Deliberate {
    /// Lay nothing at the next required connection.
    Miss,
    /// Lay the next track a quarter turn wrong.
    WrongTurn,
    /// Lay the next track [`MISPLACE_MM`] too far out along the connection.
    Misplace,
}

/// How far [`Deliberate::Misplace`] lays the track out (mm): beyond the game's 18 mm break
/// with the careful player's 2 mm error, so that a join made while the card slid past its
/// place (kept up to 18 mm) breaks too.
pub const MISPLACE_MM: f64 = 25.0;

/// What the player plans for one required connection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Plan {
    Lay,
    Miss,
    WrongTurn,
    Late,
    Misplace,
}

/// A hand at a card: a fingertip on it (pushing or resting), or the palm over it (carried).
#[derive(Clone, Copy, Debug)]
struct Finger {
    /// Scene index of the card.
    tag: usize,
    /// The fingertip's place on the card, in the card's frame (mm); unused for a palm.
    on_card: [f64; 2],
    /// Direction the fingers point (degrees, table frame).
    angle_deg: f64,
    /// The palm over the card rather than a fingertip on it.
    palm: bool,
    /// While the card slides: None; after it stops, the fingertip stays until this time.
    until: Option<f64>,
    /// Whether it stays on after the slide, and for how long (s).
    rest_s: Option<f64>,
}

#[derive(Clone, Copy, Debug)]
struct Slide {
    tag: usize,
    from: [f64; 3],
    to: [f64; 3],
    t: f64,
    dur: f64,
    /// Highest lift on the way (mm): 0 for a tag slid on the table.
    lift_mm: f64,
    /// Tilt while held up (degrees).
    tilt_deg: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Stage {
    Setup,
    /// Holding the start tag up since `since`.
    Starting {
        since: f64,
    },
    Playing,
    Over {
        since: f64,
    },
}

/// The scripted player of the black-box games.
pub struct Script {
    faults: Faults,
    frame: BoardFrame,
    tray: Vec<[f64; 2]>,
    board: [(usize, [f64; 2]); 3],
    start_idx: usize,
    track_idx: Vec<usize>,
    seed: u64,
    rng: Rng,
    auto: AutoPlayer,
    slides: Vec<Slide>,
    stage: Stage,
    clock: f64,
    /// Per scene tag: clock time it last moved.
    moved_at: Vec<f64>,
    /// Per scene tag: time it has lain still, flat and uncovered since it last moved.
    still_for: Vec<f64>,
    /// The connection planned for, its plan, when the lay became due, and whether it is laid.
    conn: Option<(ConnectorRef, Plan, Option<f64>, bool)>,
    reaction: f64,
    hand_until: Option<f64>,
    next_hand: f64,
    carry_at: Option<f64>,
    carrying: Option<usize>,
    deliberate_done: Option<Deliberate>,
    stopped: bool,
    loop_wait: LoopPatience,
    tile_mm: f32,
    notes: Vec<String>,
    /// The hand resting on the route, if one is.
    rest_hand: Option<Hand>,
    /// Hands at cards: fingertips on cards, palms over carried cards.
    fingers: Vec<Finger>,
    next_nudge: f64,
    /// Tracks laid so far, and the last one: (scene index, where it goes: x, y, theta).
    lays: u32,
    last_lay: Option<(usize, [f64; 3])>,
    /// The connection the player wanted to lay at but the game showed no free card for.
    no_card: Option<ConnectorRef>,
    /// Per scene tag: its ID.
    ids: Vec<u16>,
    /// Where the last card laid lay before (table mm).
    lay_from: Option<[f64; 2]>,
}

impl Script {
    /// The player for `table`, its choices drawn from `seed`.
    pub fn new(table: &Table, seed: u64, faults: Faults) -> Self {
        let n = table.scene.tags.len();
        Script {
            faults,
            frame: table.frame,
            tray: table.tray.clone(),
            board: table.board,
            start_idx: table.start_idx,
            track_idx: table.track_idx.clone(),
            seed,
            rng: Rng::new(seed ^ 0xb1ac_cb0c),
            auto: auto_player(seed),
            slides: Vec::new(),
            stage: Stage::Setup,
            clock: 0.0,
            moved_at: vec![f64::NEG_INFINITY; n],
            still_for: vec![0.0; n],
            conn: None,
            reaction: 0.3,
            hand_until: None,
            next_hand: f64::INFINITY,
            carry_at: None,
            carrying: None,
            deliberate_done: None,
            stopped: false,
            loop_wait: LoopPatience::default(),
            tile_mm: trax_demo::player::TILE_MM,
            notes: Vec::new(),
            rest_hand: None,
            fingers: Vec::new(),
            next_nudge: f64::INFINITY,
            lays: 0,
            last_lay: None,
            no_card: None,
            ids: table.scene.tags.iter().map(|t| t.id).collect(),
            lay_from: None,
        }
    }

    /// Advances the player by `dt_s` after the game's latest state; changes `scene`.
    pub fn update(&mut self, state: &GameState, scene: &mut Scene, dt_s: f64) {
        self.clock += dt_s;
        if let Some(g) = state.board {
            self.tile_mm = g.tile_mm;
        }
        match self.stage {
            Stage::Setup => {
                self.lay_board(scene);
                if self.clock > 1.5 && state.board.is_some() {
                    self.hold_start(scene, true);
                    self.stage = Stage::Starting { since: self.clock };
                }
            }
            Stage::Starting { since } => {
                if in_game(state) {
                    self.hold_start(scene, false);
                    self.begin_game();
                } else if !state.start_armed && self.clock - since > START_HEED_S {
                    // The screen says "take the start tag away, then show it again": the
                    // player does, as a person reading it would.
                    self.notes
                        .push("the game asks for the start tag away and back: done".into());
                    self.hold_start(scene, false);
                    self.stage = Stage::Over { since: self.clock };
                }
            }
            Stage::Playing => {
                if matches!(state.phase, Phase::Over { .. }) {
                    self.stage = Stage::Over { since: self.clock };
                    self.rest_hand = None;
                    self.fingers.retain(|f| f.until.is_none());
                    self.hand_until = None;
                    self.no_card = None;
                }
            }
            Stage::Over { since } => {
                if in_game(state) {
                    self.begin_game();
                } else if self.clock - since > 3.0 {
                    self.hold_start(scene, true);
                    self.stage = Stage::Starting { since: self.clock };
                }
            }
        }
        if self.stage == Stage::Playing && in_game(state) {
            if f64::from(state.time_s) > self.faults.max_game_s && !self.stopped {
                self.stopped = true;
                self.notes
                    .push("game time limit: the player stops laying".into());
            }
            // The first track goes down while the train waits at the station; hands,
            // carries and loops only once it runs.
            let running = state.phase == Phase::Running;
            if running {
                self.carry(state, scene);
            }
            if self.carrying.is_none() {
                self.play(state, scene);
                if running {
                    self.hands(state, scene);
                    self.break_loop(state, scene);
                    self.nudge(state, scene);
                }
            }
        }
        self.advance(scene, dt_s);
    }

    fn begin_game(&mut self) {
        self.stage = Stage::Playing;
        self.auto = auto_player(self.rng.next_u64());
        self.conn = None;
        self.stopped = false;
        self.deliberate_done = None;
        self.loop_wait = LoopPatience::default();
        self.next_hand = if self.faults.hand_every_s > 0.0 {
            self.clock + self.faults.hand_every_s * (0.5 + f64::from(self.rng.unit()))
        } else {
            f64::INFINITY
        };
        self.carry_at = (self.rng.unit() < self.faults.carry)
            .then(|| self.clock + f64::from(self.rng.range(12.0, 40.0)));
        self.next_nudge = if self.faults.nudge_every_s > 0.0 {
            self.clock + self.faults.nudge_every_s * (0.5 + f64::from(self.rng.unit()))
        } else {
            f64::INFINITY
        };
    }

    /// Slides the board tags in from the viewer's side, one after another.
    fn lay_board(&mut self, scene: &mut Scene) {
        for (k, (idx, home)) in self.board.into_iter().enumerate() {
            let due = 0.2 + 0.3 * k as f64;
            let placed = scene.tags.get(idx).is_some_and(|t| t.x_mm != AWAY[0]);
            if self.clock >= due && !placed {
                if let Some(t) = scene.tags.get_mut(idx) {
                    t.x_mm = home[0];
                    t.y_mm = home[1] - 500.0;
                }
                self.slide(
                    scene,
                    idx,
                    [home[0], home[1], 0.0],
                    0.0,
                    0.0,
                    500.0 / SLIDE_MM_S,
                );
            }
        }
    }

    /// Holds the start tag up over a free spot of the board (or takes it away).
    fn hold_start(&mut self, scene: &mut Scene, held: bool) {
        let me = self.start_idx;
        let at = if held {
            let mut spots = vec![Vec2::new(210.0, 150.0)];
            for j in 0..4 {
                for i in 0..6 {
                    spots.push(Vec2::new(45.0 + 66.0 * i as f32, 40.0 + 70.0 * j as f32));
                }
            }
            let free = |p: [f64; 2]| {
                scene
                    .tags
                    .iter()
                    .enumerate()
                    .all(|(i, t)| i == me || (t.x_mm - p[0]).hypot(t.y_mm - p[1]) > 80.0)
            };
            spots
                .into_iter()
                .map(|b| self.frame.to_table(b))
                .find(|p| free(*p))
                .unwrap_or_else(|| self.frame.to_table(Vec2::new(210.0, 150.0)))
        } else {
            AWAY
        };
        if let Some(t) = scene.tags.get_mut(me) {
            t.x_mm = at[0];
            t.y_mm = at[1];
            t.theta_deg = 8.0;
            t.lift_mm = if held { START_HOLD_LIFT_MM } else { 0.0 };
            t.tilt_deg = if held { 6.0 } else { 0.0 };
        }
        if let Some(m) = self.moved_at.get_mut(me) {
            *m = self.clock;
        }
    }

    /// Lays the track for the next required connection, as planned for it.
    fn play(&mut self, state: &GameState, scene: &mut Scene) {
        if self.stopped {
            return;
        }
        let Some(next) = state.next_connection else {
            return;
        };
        if self.conn.is_none_or(|c| c.0 != next.connector) {
            let plan = match self.faults.deliberate {
                Some((n, d)) if state.pieces_crossed >= n && self.deliberate_done.is_none() => {
                    self.deliberate_done = Some(d);
                    self.notes.push(format!(
                        "deliberate {d:?} after {} pieces",
                        state.pieces_crossed
                    ));
                    match d {
                        Deliberate::Miss => Plan::Miss,
                        Deliberate::WrongTurn => Plan::WrongTurn,
                        Deliberate::Misplace => Plan::Misplace,
                    }
                }
                _ => {
                    let u = self.rng.unit();
                    let f = &self.faults;
                    if u < f.miss {
                        Plan::Miss
                    } else if u < f.miss + f.wrong_turn {
                        Plan::WrongTurn
                    } else if u < f.miss + f.wrong_turn + f.late {
                        Plan::Late
                    } else {
                        Plan::Lay
                    }
                }
            };
            self.conn = Some((next.connector, plan, None, false));
            let [lo, hi] = self.faults.reaction_s;
            self.reaction = lo + (hi - lo) * f64::from(self.rng.unit());
        }
        let Some((key, plan, mut due, laid)) = self.conn else {
            return;
        };
        // After its fault on purpose the player leaves the game to end by it.
        if self.deliberate_done.is_some() && laid {
            self.stopped = true;
            return;
        }
        if laid || plan == Plan::Miss {
            return;
        }
        if plan == Plan::Late && next.distance_mm > 6.0 {
            return;
        }
        let Some(mut p) = self.auto.decide(state, self.tile_mm) else {
            // Due (the player's lead) and no free card on the screen to lay.
            self.no_card = (next.distance_mm <= LEAD_MM).then_some(next.connector);
            return;
        };
        self.no_card = None;
        let due = *due.get_or_insert(self.clock);
        self.conn = Some((key, plan, Some(due), false));
        if plan != Plan::Late && self.clock - due < self.reaction {
            return;
        }
        if self.faults.random_lay > 0.0 && self.rng.unit() < self.faults.random_lay {
            if let Some(r) = random_card(state, &next, self.tile_mm) {
                p = r;
            }
        }
        if self.lay(state, scene, &p, plan) {
            self.notes.push(format!(
                "lays tag {} ({:?}, {plan:?}) {:.0} mm before the train",
                p.tag.id, p.kind, next.distance_mm
            ));
            self.conn = Some((key, plan, Some(due), true));
            if self.rng.unit() < self.faults.double_move {
                self.move_second(state, scene, p.tag);
            }
        }
    }

    /// Starts sliding the tag of placement `p` to its place (with the player's error).
    fn lay(&mut self, state: &GameState, scene: &mut Scene, p: &Placement, plan: Plan) -> bool {
        let wrong = plan == Plan::WrongTurn;
        let Some(idx) = self.scene_tag(state, scene, PieceId::Tag(p.tag)) else {
            return false;
        };
        // The player lays against the physical track, not against the screen: the place
        // the game asks for, moved with the difference between the connector as the game
        // sees it and where that tag really is (the station is only on the screen).
        let (mut xy, mut th) = (
            self.frame.to_table(Vec2::new(p.x_mm, p.y_mm)),
            self.frame.to_table_deg(p.theta_deg),
        );
        if let Some((seen, truth)) = state
            .next_connection
            .and_then(|c| Some((c, self.true_connector(state, scene, c.connector)?)))
        {
            let (sp, tp) = (self.frame.to_table(seen.pos), self.frame.to_table(truth.0));
            let turn = self.frame.to_table_deg(truth.1.angle_deg())
                - self.frame.to_table_deg(seen.dir.angle_deg());
            let (sn, cs) = turn.to_radians().sin_cos();
            let d = [xy[0] - sp[0], xy[1] - sp[1]];
            xy = [tp[0] + cs * d[0] - sn * d[1], tp[1] + sn * d[0] + cs * d[1]];
            th += turn;
        }
        let e = self.faults.error_mm;
        let r = e * f64::from(self.rng.unit()).sqrt();
        let a = f64::from(self.rng.range(0.0, std::f32::consts::TAU));
        th += f64::from(self.rng.range(-1.0, 1.0)) * self.faults.error_deg;
        if wrong {
            // Turned so that no connector faces the train's: a quarter for a straight, a
            // half for a turn (a quarter would only make it turn the other way), an eighth
            // for a crossing.
            th += match p.kind {
                TrackKind::Turn => 180.0,
                TrackKind::Crossing => 45.0,
                _ => 90.0,
            };
        }
        if plan == Plan::Misplace {
            // Out along the connection, away from the train's card.
            if let Some(c) = state.next_connection {
                let d = self.frame.to_table_deg(c.dir.angle_deg()).to_radians();
                xy = [xy[0] + MISPLACE_MM * d.cos(), xy[1] + MISPLACE_MM * d.sin()];
            }
        }
        let to = [
            xy[0] + r * a.cos(),
            xy[1] + r * a.sin(),
            wrap_deg_below_180(th),
        ];
        let mut margin = 0.5;
        if self.faults.overlap > 0.0 && self.rng.unit() < self.faults.overlap {
            // Its edge over a neighbour's, by up to the neighbour's quiet zone.
            let quiet = (trax_sim::tag::PAPER_HALF_FRACTION - 0.5) * scene.tags[idx].size_mm;
            margin = -f64::from(self.rng.range(0.5, quiet as f32));
        }
        let to = self.clear_of_cards(scene, idx, to, margin);
        // Nobody sets a track down under their own resting hand: the hand lifts first.
        let reach = scene.tags[idx].size_mm * 0.75;
        if self.rest_hand.is_some_and(|h| h.sdf(to[0], to[1]) < reach) {
            self.rest_hand = None;
            self.hand_until = None;
            self.notes
                .push("lifts the resting hand to lay a track there".into());
        }
        let t = &scene.tags[idx];
        let dist = (t.x_mm - to[0]).hypot(t.y_mm - to[1]);
        self.lay_from = Some([t.x_mm, t.y_mm]);
        self.slide(scene, idx, to, 0.0, 0.0, (dist / SLIDE_MM_S).max(0.3));
        self.lays += 1;
        self.last_lay = Some((idx, to));
        true
    }

    /// `to` moved, if the card would overlap another card (resting, or on its way to a
    /// place), until the two just abut: cards are flat and a player pushes a new one up
    /// against its neighbour rather than onto it. The place stays within a few mm of the aim.
    /// `margin` is the gap left between them (mm); negative, the new card's edge lies over
    /// the other's by that much.
    fn clear_of_cards(&self, scene: &Scene, idx: usize, mut to: [f64; 3], margin: f64) -> [f64; 3] {
        // Cards are the tag and its quiet zone: 60 mm for a 50 mm tag.
        let card = |size_mm: f64| 2.0 * trax_sim::tag::PAPER_HALF_FRACTION * size_mm;
        let size = card(scene.tags[idx].size_mm);
        for _ in 0..3 {
            for (j, t) in scene.tags.iter().enumerate() {
                if j == idx {
                    continue;
                }
                let at = self
                    .slides
                    .iter()
                    .find(|s| s.tag == j)
                    .map_or([t.x_mm, t.y_mm, t.theta_deg], |s| s.to);
                // In the other card's frame, where that card spans half its side either
                // way and the new one, turned by `turn` against it, half its side times
                // |cos| + |sin| of the turn.
                let (sn, cs) = at[2].to_radians().sin_cos();
                let (dx, dy) = (to[0] - at[0], to[1] - at[1]);
                let (u, v) = (cs * dx + sn * dy, -sn * dx + cs * dy);
                let turn = (to[2] - at[2]).to_radians();
                let reach =
                    0.5 * (card(t.size_mm) + size * (turn.cos().abs() + turn.sin().abs())) + margin;
                if u.abs() >= reach || v.abs() >= reach {
                    continue;
                }
                let (u, v) = if reach - u.abs() < reach - v.abs() {
                    (reach.copysign(u), v)
                } else {
                    (u, reach.copysign(v))
                };
                to[0] = at[0] + cs * u - sn * v;
                to[1] = at[1] + sn * u + cs * v;
            }
        }
        to
    }

    /// Where connector `c` of a tag piece really is (board mm, outward direction): from its
    /// tag's true pose and dealt type. None for the station.
    fn true_connector(
        &self,
        state: &GameState,
        scene: &Scene,
        c: ConnectorRef,
    ) -> Option<(Vec2, Vec2)> {
        let kind = state.piece(c.piece)?.kind;
        let idx = self.scene_tag(state, scene, c.piece)?;
        let t = &scene.tags[idx];
        let pose = Pose {
            pos: self.frame.to_board([t.x_mm, t.y_mm]),
            theta_deg: self.frame.to_board_deg(t.theta_deg),
        };
        let piece = Piece::new(PieceId::Station, kind, pose, self.tile_mm);
        let k = piece.connector(c.edge)?;
        Some((k.pos, k.dir))
    }

    /// The scene tag of game piece `id`: the one with its ID nearest where the game sees it.
    fn scene_tag(&self, state: &GameState, scene: &Scene, id: PieceId) -> Option<usize> {
        let piece = state.piece(id)?;
        let PieceId::Tag(key) = id else {
            return None;
        };
        let at = self.frame.to_table(piece.pose.pos);
        self.track_idx
            .iter()
            .copied()
            .filter(|&i| scene.tags.get(i).is_some_and(|t| t.id == key.id))
            .min_by(|&a, &b| {
                let d = |i: usize| (scene.tags[i].x_mm - at[0]).hypot(scene.tags[i].y_mm - at[1]);
                d(a).total_cmp(&d(b))
            })
    }

    /// Moves a second free tag at the same time: to a free tray slot.
    fn move_second(&mut self, state: &GameState, scene: &mut Scene, laid: host_game::game::TagKey) {
        let free_piece = state.pieces.iter().find(|p| {
            matches!(p.id, PieceId::Tag(k) if k != laid)
                && p.presence == Presence::Seen
                && !state.route_ahead.contains(&p.id)
                && self.frame.to_board(self.frame.to_table(p.pose.pos)).x > -1.0
                && !self.tray.iter().any(|s| {
                    let t = self.frame.to_table(p.pose.pos);
                    (t[0] - s[0]).hypot(t[1] - s[1]) < 20.0
                })
        });
        let Some(piece) = free_piece else {
            return;
        };
        let Some(idx) = self.scene_tag(state, scene, piece.id) else {
            return;
        };
        let Some(slot) = self.free_slot(scene) else {
            return;
        };
        self.notes.push(format!(
            "two tags at once: tag {} to the tray",
            scene.tags[idx].id
        ));
        let t = &scene.tags[idx];
        let dist = (t.x_mm - slot[0]).hypot(t.y_mm - slot[1]);
        self.slide(
            scene,
            idx,
            [slot[0], slot[1], 0.0],
            0.0,
            0.0,
            (dist / SLIDE_MM_S).max(0.3),
        );
    }

    fn free_slot(&self, scene: &Scene) -> Option<[f64; 2]> {
        self.tray.iter().copied().find(|s| {
            scene
                .tags
                .iter()
                .all(|t| (t.x_mm - s[0]).hypot(t.y_mm - s[1]) > 45.0)
                && self
                    .slides
                    .iter()
                    .all(|m| (m.to[0] - s[0]).hypot(m.to[1] - s[1]) > 45.0)
        })
    }

    /// Now and then a hand rests on a track of the route (the train's own, sometimes).
    fn hands(&mut self, state: &GameState, _scene: &mut Scene) {
        if let Some(until) = self.hand_until {
            if self.clock >= until {
                self.rest_hand = None;
                self.hand_until = None;
            }
            return;
        }
        if self.clock < self.next_hand {
            return;
        }
        self.next_hand = self.clock + self.faults.hand_every_s * (0.5 + f64::from(self.rng.unit()));
        let skip = if self.rng.unit() < 0.3 { 0 } else { 1 };
        let Some(id) = state
            .route_ahead
            .iter()
            .skip(skip)
            .find(|id| matches!(id, PieceId::Tag(_)))
        else {
            return;
        };
        let Some(piece) = state.piece(*id) else {
            return;
        };
        let at = self.frame.to_table(piece.pose.pos);
        let [lo, hi] = self.faults.hand_s;
        let stay = lo + (hi - lo) * f64::from(self.rng.unit());
        let mut hand = Hand::new(at[0], at[1], 90.0 + f64::from(self.rng.range(-25.0, 25.0)));
        // Resting on the track: just above the card.
        hand.height_mm = 12.0;
        self.rest_hand = Some(hand);
        self.hand_until = Some(self.clock + stay);
        self.notes.push(format!("hand resting {stay:.1} s"));
    }

    /// Once in some games: lifts the train's track, carries it across the board, sets it down.
    fn carry(&mut self, state: &GameState, scene: &mut Scene) {
        if let Some(idx) = self.carrying {
            if !self.slides.iter().any(|s| s.tag == idx) {
                self.carrying = None;
                // A fresh plan for the connections of the piece where it lies now.
                self.auto = auto_player(self.rng.next_u64());
                self.conn = None;
            }
            return;
        }
        let Some(at) = self.carry_at else {
            return;
        };
        let Some(train) = state.train else {
            return;
        };
        if self.clock < at || train.in_gap || !self.slides.is_empty() || self.hand_until.is_some() {
            return;
        }
        let PieceId::Tag(_) = train.piece else {
            return;
        };
        let Some(idx) = self.scene_tag(state, scene, train.piece) else {
            return;
        };
        let from = [scene.tags[idx].x_mm, scene.tags[idx].y_mm];
        // A free spot on the board 150-300 mm away, clear of every other card.
        let mut to = None;
        for _ in 0..60 {
            let b = Vec2::new(self.rng.range(60.0, 360.0), self.rng.range(60.0, 240.0));
            let p = self.frame.to_table(b);
            let d = (p[0] - from[0]).hypot(p[1] - from[1]);
            let clear = scene
                .tags
                .iter()
                .enumerate()
                .all(|(i, t)| i == idx || (t.x_mm - p[0]).hypot(t.y_mm - p[1]) > 80.0);
            if (150.0..=300.0).contains(&d) && clear {
                to = Some((p, d));
                break;
            }
        }
        let Some((p, d)) = to else {
            return;
        };
        self.carry_at = None;
        self.carrying = Some(idx);
        let th =
            wrap_deg_below_180(scene.tags[idx].theta_deg + f64::from(self.rng.range(-40.0, 40.0)));
        let lift = f64::from(self.rng.range(35.0, 70.0));
        let tilt = f64::from(self.rng.range(4.0, 14.0));
        self.slide(
            scene,
            idx,
            [p[0], p[1], th],
            lift,
            tilt,
            d / CARRY_MM_S + 0.6,
        );
        if self.faults.carry_covered {
            let angle = 90.0 + f64::from(self.rng.range(-30.0, 30.0));
            self.fingers.push(Finger {
                tag: idx,
                on_card: [0.0, 0.0],
                angle_deg: angle,
                palm: true,
                until: None,
                rest_s: None,
            });
        }
        self.notes
            .push(format!("carrying the train's track {d:.0} mm"));
    }

    /// Takes a piece out of a loop the train has been circling for a while, to the tray.
    fn break_loop(&mut self, state: &GameState, scene: &mut Scene) {
        let looping = state.next_connection.is_none();
        if !self.loop_wait.due(self.clock, looping, self.stopped) {
            return;
        }
        let Some(id) = state.route_ahead.get(3).copied() else {
            return;
        };
        let (Some(idx), Some(slot)) = (self.scene_tag(state, scene, id), self.free_slot(scene))
        else {
            return;
        };
        self.notes.push("breaking a loop".into());
        let t = &scene.tags[idx];
        let dist = (t.x_mm - slot[0]).hypot(t.y_mm - slot[1]);
        self.slide(
            scene,
            idx,
            [slot[0], slot[1], 0.0],
            0.0,
            0.0,
            (dist / SLIDE_MM_S).max(0.3),
        );
    }

    fn slide(
        &mut self,
        scene: &Scene,
        tag: usize,
        to: [f64; 3],
        lift_mm: f64,
        tilt: f64,
        dur: f64,
    ) {
        let Some(t) = scene.tags.get(tag) else {
            return;
        };
        self.slides.retain(|s| s.tag != tag);
        self.fingers.retain(|f| f.tag != tag);
        if self.faults.finger_slide
            && lift_mm == 0.0
            && self.stage == Stage::Playing
            && self.track_idx.contains(&tag)
        {
            let on_card = [
                f64::from(self.rng.range(-12.0, 12.0)),
                f64::from(self.rng.range(-12.0, 12.0)),
            ];
            let angle_deg = 90.0 + f64::from(self.rng.range(-30.0, 30.0));
            let rest_s = (self.rng.unit() < self.faults.finger_rest).then(|| {
                let [lo, hi] = self.faults.finger_rest_s;
                lo + (hi - lo) * f64::from(self.rng.unit())
            });
            self.fingers.push(Finger {
                tag,
                on_card,
                angle_deg,
                palm: false,
                until: None,
                rest_s,
            });
        }
        self.slides.push(Slide {
            tag,
            from: [t.x_mm, t.y_mm, t.theta_deg],
            to,
            t: 0.0,
            dur,
            lift_mm,
            tilt_deg: tilt,
        });
    }

    fn advance(&mut self, scene: &mut Scene, dt: f64) {
        for s in &mut self.slides {
            s.t = (s.t + dt).min(s.dur);
            let k = s.t / s.dur;
            // Ease in and out, as a hand moves; a carried tag goes up first and down last.
            let e = k * k * (3.0 - 2.0 * k);
            let up = (k / 0.2).min((1.0 - k) / 0.2).clamp(0.0, 1.0);
            if let Some(t) = scene.tags.get_mut(s.tag) {
                t.x_mm = s.from[0] + (s.to[0] - s.from[0]) * e;
                t.y_mm = s.from[1] + (s.to[1] - s.from[1]) * e;
                t.theta_deg =
                    wrap_deg_below_180(s.from[2] + wrap_deg_below_180(s.to[2] - s.from[2]) * e);
                t.lift_mm = s.lift_mm * up;
                t.tilt_deg = s.tilt_deg * up;
            }
            if let Some(m) = self.moved_at.get_mut(s.tag) {
                *m = self.clock;
            }
        }
        self.slides.retain(|s| s.t < s.dur);
        // Hands at cards: a fingertip stays on after the slide if it rests; then lifts.
        let (clock, slides) = (self.clock, &self.slides);
        self.fingers.retain_mut(|f| {
            if f.until.is_none() && !slides.iter().any(|s| s.tag == f.tag) {
                match f.rest_s {
                    Some(r) => f.until = Some(clock + r),
                    None => return false,
                }
            }
            f.until.is_none_or(|u| clock < u)
        });
        scene.hands.clear();
        scene.hands.extend(self.rest_hand);
        for f in &self.fingers {
            let Some(t) = scene.tags.get(f.tag) else {
                continue;
            };
            let (sn, cs) = t.theta_deg.to_radians().sin_cos();
            let mut hand = if f.palm {
                let mut h = Hand::new(t.x_mm, t.y_mm, f.angle_deg);
                h.height_mm = t.lift_mm + PALM_OVER_CARD_MM;
                h
            } else {
                // The fingertip's place on the card, then the palm back from it.
                let tip = [
                    t.x_mm + cs * f.on_card[0] - sn * f.on_card[1],
                    t.y_mm + sn * f.on_card[0] + cs * f.on_card[1],
                ];
                let (hs, hc) = (f.angle_deg - 90.0).to_radians().sin_cos();
                let [lx, ly] = FINGERTIP_LOCAL_MM;
                let mut h = Hand::new(
                    tip[0] - (hc * lx - hs * ly),
                    tip[1] - (hs * lx + hc * ly),
                    f.angle_deg,
                );
                h.height_mm = FINGER_HEIGHT_MM;
                h
            };
            hand.scale = 1.0;
            scene.hands.push(hand);
        }
        for i in 0..scene.tags.len().min(self.still_for.len()) {
            let t = &scene.tags[i];
            if self.moved_at[i] >= self.clock || t.lift_mm > 0.0 {
                self.still_for[i] = 0.0;
            } else if !covered(scene, i) {
                self.still_for[i] += dt;
            }
        }
    }

    /// Now and then a resting card of the route is knocked a few mm by accident.
    fn nudge(&mut self, state: &GameState, scene: &mut Scene) {
        if self.clock < self.next_nudge {
            return;
        }
        self.next_nudge =
            self.clock + self.faults.nudge_every_s * (0.5 + f64::from(self.rng.unit()));
        let route: Vec<PieceId> = state
            .route_ahead
            .iter()
            .copied()
            .filter(|id| matches!(id, PieceId::Tag(_)))
            .collect();
        if route.is_empty() {
            return;
        }
        let pick = route[((self.rng.unit() * route.len() as f32) as usize).min(route.len() - 1)];
        let Some(idx) = self.scene_tag(state, scene, pick) else {
            return;
        };
        if self.moving(idx) || self.carrying == Some(idx) {
            return;
        }
        let [lo, hi] = self.faults.nudge_mm;
        let d = lo + (hi - lo) * f64::from(self.rng.unit());
        let a = f64::from(self.rng.range(0.0, std::f32::consts::TAU));
        let t = &scene.tags[idx];
        let to = [
            t.x_mm + d * a.cos(),
            t.y_mm + d * a.sin(),
            wrap_deg_below_180(t.theta_deg + f64::from(self.rng.range(-3.0, 3.0))),
        ];
        self.slide(scene, idx, to, 0.0, 0.0, NUDGE_S);
        // A knock: the finger does not stay.
        for f in self.fingers.iter_mut().filter(|f| f.tag == idx) {
            f.rest_s = None;
        }
        self.notes
            .push(format!("nudges tag {} {d:.1} mm", scene.tags[idx].id));
    }

    /// Board <-> table frame.
    pub fn frame(&self) -> &BoardFrame {
        &self.frame
    }

    /// Takes the board frame as the box measured it (in true table coordinates): the
    /// station and every pose on the screen are in that frame, so the player lays by it.
    pub fn set_frame(&mut self, frame: BoardFrame) {
        self.frame = frame;
    }

    /// Scene indices of the track tags.
    pub fn track_tags(&self) -> &[usize] {
        &self.track_idx
    }

    /// Seconds since scene tag `idx` last moved (infinite if never).
    pub fn since_moved(&self, idx: usize) -> f64 {
        self.moved_at
            .get(idx)
            .map_or(f64::INFINITY, |m| self.clock - m)
    }

    /// Whether scene tag `idx` has lain still, flat and uncovered for [`SETTLE_S`] since it
    /// last moved: the box had every chance to see it placed.
    pub fn settled(&self, idx: usize) -> bool {
        self.still_for.get(idx).is_some_and(|s| *s >= SETTLE_S)
    }

    /// Whether scene tag `idx` is on its way somewhere (slid or carried) now.
    pub fn moving(&self, idx: usize) -> bool {
        self.slides.iter().any(|s| s.tag == idx)
    }

    /// Where the tags in motion are going (table mm).
    pub fn destinations(&self) -> Vec<(usize, [f64; 2])> {
        self.slides
            .iter()
            .map(|s| (s.tag, [s.to[0], s.to[1]]))
            .collect()
    }

    /// The scene tag being carried, if any.
    pub fn carrying(&self) -> Option<usize> {
        self.carrying
    }

    /// The fault made on purpose this game, once made.
    pub fn deliberate(&self) -> Option<Deliberate> {
        self.deliberate_done
    }

    /// Whether the player stopped laying (the game time limit).
    pub fn stopped(&self) -> bool {
        self.stopped
    }

    /// The ID of scene tag `idx`, if it is a track tag.
    pub fn tag_id(&self, idx: usize) -> Option<u16> {
        self.track_idx
            .contains(&idx)
            .then(|| self.ids.get(idx).copied())
            .flatten()
    }

    /// Tracks laid so far, and the last: its scene index and where it goes (x, y mm, theta).
    pub fn last_lay(&self) -> (u32, Option<(usize, [f64; 3])>) {
        (self.lays, self.last_lay)
    }

    /// Where the last card laid lay before it was laid (table mm).
    pub fn lay_from(&self) -> Option<[f64; 2]> {
        self.lay_from
    }

    /// The connection the player is due to lay at but finds no free card for on the screen.
    pub fn no_card(&self) -> Option<ConnectorRef> {
        self.no_card
    }

    /// The player's seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// What the player did that is worth a line in a log, since the last call.
    pub fn drain_notes(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notes)
    }
}

/// How far ahead of the train (mm, along its path) the player lays the next track.
pub const LEAD_MM: f32 = 110.0;

/// The random track, where it lies free on the screen, as the placement for `conn` (laid
/// straight on), unless another card lies where it must go.
fn random_card(state: &GameState, conn: &NextConnection, tile_mm: f32) -> Option<Placement> {
    let centre = conn.pos + conn.dir * (tile_mm / 2.0);
    let squatter = state
        .pieces
        .iter()
        .any(|p| matches!(p.id, PieceId::Tag(_)) && p.pose.pos.distance(centre) < tile_mm * 0.9);
    if squatter {
        return None;
    }
    let p = state.pieces.iter().find(|p| {
        p.kind == TrackKind::Random
            && matches!(p.id, PieceId::Tag(_))
            && p.presence == Presence::Seen
            && !state.route_ahead.contains(&p.id)
    })?;
    let PieceId::Tag(tag) = p.id else {
        return None;
    };
    let pose = pose_at(conn, TrackKind::Random, Lay::Straight, tile_mm)?;
    Some(Placement {
        tag,
        kind: TrackKind::Random,
        x_mm: pose.pos.x,
        y_mm: pose.pos.y,
        theta_deg: pose.theta_deg,
    })
}

fn auto_player(seed: u64) -> AutoPlayer {
    AutoPlayer::new(AutoParams {
        lead_mm: LEAD_MM,
        miss_chance: 0.0,
        seed,
    })
}

fn in_game(state: &GameState) -> bool {
    matches!(state.phase, Phase::Station { .. } | Phase::Running)
}

/// Whether the camera sees a hand over scene tag `idx`: over its centre, or over at least
/// [`HIDDEN_POINTS`] points of its printed square's outline (a corner and a few mm of a
/// side). A square-tag detector needs the whole outline, so such a tag is hidden from any
/// box; with only the very tip of a corner under a hand the box still reads most tags.
pub fn covered(scene: &Scene, idx: usize) -> bool {
    outline_hidden(scene, idx).is_some_and(|(centre, points)| centre || points >= HIDDEN_POINTS)
}

/// Hidden points of the [`OUTLINE_POINTS`] on a tag's outline that make it [`covered`].
pub const HIDDEN_POINTS: usize = 2;

/// How much of scene tag `idx` the camera sees under a hand: whether its centre is hidden,
/// and how many of the [`OUTLINE_POINTS`] points of its outline are; `None` if no such tag.
pub fn outline_hidden(scene: &Scene, idx: usize) -> Option<(bool, usize)> {
    let t = scene.tags.get(idx)?;
    let h = t.size_mm / 2.0;
    let corners = [(-h, -h), (h, -h), (h, h), (-h, h)];
    let hidden = |x: f64, y: f64| scene.hand_hides(t.to_world([x, y, 0.0]));
    let points = (0..OUTLINE_POINTS)
        .filter(|k| {
            let (side, step) = (k / OUTLINE_STEPS, k % OUTLINE_STEPS);
            let (a, b) = (corners[side], corners[(side + 1) % 4]);
            let f = step as f64 / OUTLINE_STEPS as f64;
            hidden(a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f)
        })
        .count();
    Some((hidden(0.0, 0.0), points))
}

/// How long the player watches the train circle a loop before taking a piece out of it.
#[derive(Debug, Clone, Copy, Default)]
struct LoopPatience {
    /// Since when the train has been circling (the game asks for no track).
    since: Option<f64>,
    /// Since when the game has asked for a track again, while `since` still runs.
    open_since: Option<f64>,
}

/// Seconds of circling before the player breaks a loop while still playing.
const LOOP_PATIENCE_S: f64 = 15.0;
/// The same once the player has stopped laying (the game time limit): they want it over.
const LOOP_PATIENCE_STOPPED_S: f64 = 5.0;
/// How long the game must ask for a track again before the player stops counting the loop:
/// a join lost for a frame or two (a hand over the loop) is still the same loop.
const LOOP_OPEN_S: f64 = 1.0;

impl LoopPatience {
    /// Whether to break the loop now, at `clock` s, the train `looping` or not; restarts the
    /// count when it says so.
    fn due(&mut self, clock: f64, looping: bool, stopped: bool) -> bool {
        if looping {
            self.open_since = None;
        } else {
            let open = *self.open_since.get_or_insert(clock);
            if clock - open >= LOOP_OPEN_S {
                self.since = None;
            }
            return false;
        }
        let since = *self.since.get_or_insert(clock);
        let wait = if stopped {
            LOOP_PATIENCE_STOPPED_S
        } else {
            LOOP_PATIENCE_S
        };
        if clock - since < wait {
            return false;
        }
        self.since = None;
        true
    }
}

/// Points tested along each side of a tag's outline, from its first corner.
const OUTLINE_STEPS: usize = 8;
/// Points tested on a tag's whole outline by [`outline_hidden`].
pub const OUTLINE_POINTS: usize = 4 * OUTLINE_STEPS;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blackbox::run::FPS;
    use crate::blackbox::table::build;
    use crate::blackbox::GameSpec;
    use host_game::game::{BoardCorners, BoardGrid, Game, GameConfig};

    /// Frames (30 fps) at which the start tag went up over the table and came away, while
    /// the game waits for a start with `armed` as given.
    fn start_tag_moves(armed: bool) -> Vec<(u32, bool)> {
        let table = build(&GameSpec::nth(1, 0)).expect("table");
        let mut scene = table.scene.clone();
        let mut script = Script::new(&table, 1, Faults::default());
        let mut state = Game::new(GameConfig::default())
            .expect("game")
            .state()
            .clone();
        let corners = BoardCorners::from_three(
            Vec2::new(30.0, 30.0),
            Vec2::new(390.0, 30.0),
            Vec2::new(390.0, 270.0),
        );
        state.board = Some(BoardGrid::fit(corners, 60.0).expect("board"));
        state.phase = Phase::WaitingForStart { progress: 0.0 };
        state.start_armed = armed;
        let mut moves = Vec::new();
        let mut held = false;
        for f in 0..30 * 12 {
            script.update(&state, &mut scene, 1.0 / FPS);
            let up = scene.tags[table.start_idx].x_mm != AWAY[0];
            if up != held {
                moves.push((f, up));
                held = up;
            }
        }
        moves
    }

    /// Black-box game 2 ran 4 minutes around a loop after the player had stopped laying: a
    /// hand over the loop lost a join for a frame every few seconds, and each time the
    /// player began counting the 15 s again. A join lost that briefly is the same loop.
    #[test]
    fn the_player_breaks_a_loop_whose_join_flickers_and_sooner_once_stopped() {
        let breaks = |stopped: bool, gap_frames: u32| {
            let mut p = LoopPatience::default();
            let mut out = Vec::new();
            for f in 0..30 * 40u32 {
                // Open for `gap_frames` frames every 3 s.
                let looping = f % 90 >= gap_frames;
                if p.due(f64::from(f) / FPS, looping, stopped) {
                    out.push(f);
                }
            }
            out
        };
        let playing = breaks(false, 2);
        assert!(!playing.is_empty(), "never broken");
        assert!((450..=460).contains(&playing[0]), "{playing:?}");
        let stopped = breaks(true, 2);
        assert!((150..=160).contains(&stopped[0]), "{stopped:?}");
        // A loop opened for 1.5 s every 3 s is no loop to wait on.
        assert!(breaks(false, 45).is_empty());
    }

    /// The soak stalled after 11 games with the start tag held up for good while the screen
    /// said "take the start tag away, then show it again" (the box still reported the tag
    /// it had seen taken away; that part is fixed in trax-tracker). A player reads the
    /// screen: after START_HEED_S the tag goes away, and 3 s later it is shown again. An
    /// armed game gets the tag held up without a break.
    #[test]
    fn the_player_takes_the_start_tag_away_and_back_when_the_game_asks_for_it() {
        let asked = start_tag_moves(false);
        let heed = (START_HEED_S * FPS) as u32;
        assert!(asked.len() >= 3, "{asked:?}");
        assert!(asked[0].1, "held up first: {asked:?}");
        let (up, away, again) = (asked[0].0, asked[1].0, asked[2].0);
        assert!(!asked[1].1 && asked[2].1, "{asked:?}");
        assert!((heed..=heed + 2).contains(&(away - up)), "{asked:?}");
        assert!((90..=92).contains(&(again - away)), "{asked:?}");
        let armed = start_tag_moves(true);
        assert_eq!(
            armed.len(),
            1,
            "an armed game: the tag stays up ({armed:?})"
        );
        assert!(armed[0].1);
    }
}
