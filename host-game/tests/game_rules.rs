//! Train Trax rules, one test per rule, driven through the public game API with scripted
//! tag inputs in board millimetres.

use host_game::game::autoplay::{pose_at, Lay};
use host_game::game::{
    BoardCorners, BoardError, EndCause, Event, Exit, Game, GameConfig, LinkState, NextConnection,
    Phase, PieceId, Pose, Presence, Rng, Segment, StartTrigger, TagInput, TagKey, TagState,
    TickInput, TrackKind, Vec2,
};

const S: f32 = 50.0;

fn board() -> BoardCorners {
    BoardCorners::from_three(
        Vec2::new(0.0, 0.0),
        Vec2::new(600.0, 0.0),
        Vec2::new(600.0, 400.0),
    )
}

/// A scripted table: the tags the box would report, fed to the game tick by tick.
struct Table {
    game: Game,
    tags: Vec<TagInput>,
    link: LinkState,
    events: Vec<Event>,
}

impl Table {
    fn new(cfg: GameConfig) -> Self {
        Self {
            game: Game::new(cfg).expect("valid config"),
            tags: Vec::new(),
            link: LinkState::Connected,
            events: Vec::new(),
        }
    }

    fn with_seed(seed: u64) -> Self {
        Self::new(GameConfig {
            seed,
            ..GameConfig::default()
        })
    }

    fn step(&mut self) -> Vec<Event> {
        let b = board();
        let ev = self
            .game
            .step(&TickInput {
                tags: &self.tags,
                board: Some(b),
                link: self.link,
            })
            .to_vec();
        self.events.extend_from_slice(&ev);
        ev
    }

    fn run(&mut self, seconds: f32) -> Vec<Event> {
        let n = (seconds * 60.0).round() as usize;
        let mut all = Vec::new();
        for _ in 0..n {
            all.extend(self.step());
        }
        all
    }

    /// Runs until `pred` holds on an event or the time runs out; returns the event.
    fn run_until(&mut self, max_s: f32, pred: impl Fn(&Event) -> bool) -> Option<Event> {
        for _ in 0..(max_s * 60.0) as usize {
            if let Some(e) = self.step().into_iter().find(|e| pred(e)) {
                return Some(e);
            }
        }
        None
    }

    fn put(&mut self, id: u16, track: u16, pose: Pose) {
        self.tags.retain(|t| !(t.id == id && t.track == track));
        self.tags.push(TagInput::seen(
            id,
            track,
            pose.pos.x,
            pose.pos.y,
            pose.theta_deg,
        ));
    }

    fn set_state(&mut self, id: u16, track: u16, state: TagState) {
        for t in &mut self.tags {
            if t.id == id && t.track == track {
                t.state = state;
            }
        }
    }

    fn remove(&mut self, id: u16, track: u16) {
        self.tags.retain(|t| !(t.id == id && t.track == track));
    }

    /// Holds the start tag until the game is set up.
    fn start(&mut self) {
        self.step();
        self.put(3, 0, Pose::new(300.0, 200.0, 0.0));
        let started = self.run_until(6.0, |e| *e == Event::GameStarted);
        assert!(started.is_some(), "start tag did not start a game");
        self.remove(3, 0);
    }

    fn id_of(&self, kind: TrackKind) -> u16 {
        self.game.state().ids_of(kind)[0]
    }

    fn next(&self) -> NextConnection {
        self.game
            .state()
            .next_connection
            .expect("a required connection")
    }

    /// Lays a tag of `kind` flush at the next required connection; returns its pose.
    fn lay(&mut self, kind: TrackKind, track: u16, lay: Lay) -> Pose {
        let pose = pose_at(&self.next(), kind, lay, S).expect("layable");
        let id = self.id_of(kind);
        self.put(id, track, pose);
        self.step();
        pose
    }
}

fn key(id: u16, track: u16) -> PieceId {
    PieceId::Tag(TagKey { id, track })
}

fn scores(events: &[Event]) -> Vec<(u32, TrackKind)> {
    events
        .iter()
        .filter_map(|e| match e {
            Event::Score { points, piece, .. } => Some((*points, *piece)),
            _ => None,
        })
        .collect()
}

fn ending(events: &[Event]) -> Option<EndCause> {
    events.iter().find_map(|e| match e {
        Event::GameOver { ending } => Some(ending.cause),
        _ => None,
    })
}

/// A connection-like turtle for laying pieces where no connection is required yet.
fn at(pos: Vec2, dir: Vec2) -> NextConnection {
    NextConnection {
        connector: host_game::game::ConnectorRef {
            piece: PieceId::Station,
            edge: 0,
        },
        pos,
        dir,
        distance_mm: 0.0,
    }
}

#[test]
fn board_grid_from_three_tags_with_mirrored_fourth_corner() {
    let mut game = Game::new(GameConfig::default()).unwrap();
    // A skewed parallelogram: the fourth corner mirrors the upper-right one.
    let tags = [
        TagInput::seen(0, 0, 0.0, 0.0, 0.0),
        TagInput::seen(1, 1, 620.0, 0.0, 0.0),
        TagInput::seen(2, 2, 640.0, 430.0, 0.0),
    ];
    let ev = game
        .step(&TickInput {
            tags: &tags,
            board: None,
            link: LinkState::Connected,
        })
        .to_vec();
    assert_eq!(ev, vec![Event::BoardFound { cols: 12, rows: 8 }]);
    let st = game.state();
    let grid = st.board.expect("board fitted");
    assert_eq!(grid.corners.lower_left, Vec2::new(20.0, 430.0));
    assert_eq!((grid.cols, grid.rows), (12, 8));
    // 620 mm holds 12 tiles with 10 mm to spare: centred, the first tile centre sits 30 mm in.
    let c = grid.tile_centre(host_game::game::Tile { col: 0, row: 0 });
    let side_v = Vec2::new(20.0, 430.0);
    let axis_v = side_v * (1.0 / side_v.length());
    let margin_v = (side_v.length() - 400.0) / 2.0;
    let want = Vec2::new(10.0 + 25.0, 0.0) + axis_v * (margin_v + 25.0);
    assert!(c.distance(want) < 1e-3, "{c:?} vs {want:?}");
    assert!(matches!(st.phase, Phase::WaitingForStart { .. }));

    // Too small for an edge tile that is not a corner.
    let mut small = Game::new(GameConfig::default()).unwrap();
    let corners = BoardCorners::from_three(
        Vec2::new(0.0, 0.0),
        Vec2::new(120.0, 0.0),
        Vec2::new(120.0, 90.0),
    );
    small.step(&TickInput {
        tags: &[],
        board: Some(corners),
        link: LinkState::Connected,
    });
    assert_eq!(
        small.state().board_error,
        Some(BoardError::TooSmall { cols: 2, rows: 1 })
    );
    assert_eq!(small.state().phase, Phase::WaitingForBoard);
}

#[test]
fn start_tag_held_five_seconds_starts_and_deals_the_thesis_set() {
    let mut t = Table::with_seed(3);
    t.step();
    t.put(3, 0, Pose::new(300.0, 200.0, 0.0));
    let ev = t.run(4.9);
    let Phase::WaitingForStart { progress } = t.game.state().phase else {
        panic!("started early: {:?}", t.game.state().phase);
    };
    assert!((progress - 0.98).abs() < 0.01, "progress {progress}");
    let countdown: Vec<u32> = ev
        .iter()
        .filter_map(|e| match e {
            Event::StartProgress { remaining_s } => Some(*remaining_s),
            _ => None,
        })
        .collect();
    assert_eq!(countdown, vec![4, 3, 2, 1]);
    let ev = t.run(0.1);
    assert!(ev.contains(&Event::GameStarted));
    assert!(matches!(t.game.state().phase, Phase::Station { .. }));
    // Nine track IDs: exactly the thesis's eight pieces, the ninth ID is a spare.
    let st = t.game.state();
    assert_eq!(st.dealt.len(), 8);
    assert_eq!(st.ids_of(TrackKind::Straight).len(), 3);
    assert_eq!(st.ids_of(TrackKind::Turn).len(), 3);
    assert_eq!(st.ids_of(TrackKind::Crossing).len(), 1);
    assert_eq!(st.ids_of(TrackKind::Random).len(), 1);

    // A hold interrupted for longer than the dropout (2 s) starts from zero.
    let mut t = Table::with_seed(3);
    t.step();
    t.put(3, 0, Pose::new(300.0, 200.0, 0.0));
    t.run(3.0);
    t.remove(3, 0);
    let ev = t.run(2.5);
    assert!(ev.contains(&Event::StartCancelled));
    t.put(3, 0, Pose::new(300.0, 200.0, 0.0));
    t.run(4.5);
    assert!(matches!(
        t.game.state().phase,
        Phase::WaitingForStart { .. }
    ));
    t.run(0.6);
    assert!(matches!(t.game.state().phase, Phase::Station { .. }));
}

#[test]
fn station_on_edge_tile_never_corner_facing_middle_then_departs_after_wait() {
    let mut sides = [0u32; 4];
    for seed in 0..120 {
        let mut t = Table::with_seed(seed);
        t.start();
        let st = t.game.state();
        let grid = st.board.unwrap();
        let tile = st.station_tile.expect("station placed");
        assert!(!grid.is_corner(tile), "seed {seed}: corner tile {tile:?}");
        let on_edge = tile.col == 0
            || tile.row == 0
            || tile.col == grid.cols - 1
            || tile.row == grid.rows - 1;
        assert!(on_edge, "seed {seed}: {tile:?} not on the edge");
        let station = st.piece(PieceId::Station).unwrap();
        let dir = station.connector(0).unwrap().dir;
        let inward = if tile.row == 0 {
            sides[0] += 1;
            Vec2::new(0.0, 1.0)
        } else if tile.col == grid.cols - 1 {
            sides[1] += 1;
            Vec2::new(-1.0, 0.0)
        } else if tile.row == grid.rows - 1 {
            sides[2] += 1;
            Vec2::new(0.0, -1.0)
        } else {
            sides[3] += 1;
            Vec2::new(1.0, 0.0)
        };
        assert!(dir.distance(inward) < 1e-5, "seed {seed}: faces {dir:?}");
        assert!((grid.centre() - station.pose.pos).dot(dir) > 0.0);
        let train = st.train.unwrap();
        assert!(train.pos.distance(grid.tile_centre(tile)) < 1e-3);
        assert_eq!(train.speed_mm_s, 0.0);
    }
    assert!(sides.iter().all(|&n| n > 10), "sides {sides:?}");

    let mut t = Table::with_seed(5);
    t.start();
    t.run_until(4.0, |e| *e == Event::Departure)
        .expect("departure");
    let time = t.game.state().time_s;
    assert!((time - 3.0).abs() < 0.02, "departed at {time} s");
    assert_eq!(t.game.state().phase, Phase::Running);
    t.step();
    assert!((t.game.state().train.unwrap().speed_mm_s - 20.0).abs() < 1e-3);
}

/// Cards left from the last game lie on the table when the next starts: the station goes on
/// an edge tile clear of them (one lying there would sit under the station, and the first
/// track would not join it), and on any edge tile when none is clear.
#[test]
fn station_is_set_on_an_edge_tile_clear_of_cards_left_on_the_table() {
    let mut chosen = std::collections::BTreeSet::new();
    for seed in 0..60u64 {
        let mut t = Table::with_seed(seed);
        t.step();
        let grid = t.game.state().board.expect("board");
        let edges = grid.edge_tiles();
        // Two tiles left clear, the rest covered by cards a few mm off their centres; the
        // cards on the edge tiles beside the clear ones do not count against them. (The tile
        // in front of a clear one is its first track's: see
        // station_clearance_includes_the_tile_in_front_of_its_exit.)
        let clear = [
            (seed as usize * 7) % edges.len(),
            (seed as usize * 7 + 5) % edges.len(),
        ];
        for (i, (tile, _)) in edges.iter().enumerate() {
            let c = grid.tile_centre(*tile);
            if !clear.contains(&i) {
                let off = Vec2::new(4.0, -6.0);
                t.put(9, i as u16, Pose::new(c.x + off.x, c.y + off.y, 30.0));
            }
        }
        t.start();
        let tile = t.game.state().station_tile.expect("station placed");
        let at = edges.iter().position(|e| e.0 == tile).expect("edge tile");
        assert!(
            clear.contains(&at),
            "seed {seed}: station on tile {tile:?}, where a card lies (clear: {clear:?})"
        );
        chosen.insert(at);
    }
    assert!(chosen.len() >= 8, "clear tiles used: {chosen:?}");

    // Every edge tile taken: the station still goes on one.
    let mut t = Table::with_seed(3);
    t.step();
    let grid = t.game.state().board.expect("board");
    for (i, (tile, _)) in grid.edge_tiles().iter().enumerate() {
        let c = grid.tile_centre(*tile);
        t.put(9, i as u16, Pose::new(c.x, c.y, 0.0));
    }
    t.start();
    let tile = t.game.state().station_tile.expect("station placed");
    assert!(grid.edge_tiles().iter().any(|e| e.0 == tile));
}

#[test]
fn random_track_takes_all_three_exits_and_never_goes_back() {
    let mut seen = [0u32; 3];
    for seed in 0..60 {
        let mut t = Table::with_seed(seed);
        t.start();
        t.lay(TrackKind::Straight, 1, Lay::Straight);
        let r = t.lay(TrackKind::Random, 1, Lay::Straight);
        // Straights on all three open sides of the random track.
        let d = Vec2::from_angle_deg(r.theta_deg);
        let station_dir = t
            .game
            .state()
            .piece(PieceId::Station)
            .unwrap()
            .connector(0)
            .unwrap()
            .dir;
        assert!(d.distance(station_dir) < 1e-4);
        let sid = t.id_of(TrackKind::Straight);
        let mut exits = Vec::new();
        for (n, turn) in [(-90.0f32, 10u16), (0.0, 11), (90.0, 12)] {
            let out = station_dir.rotated_deg(n);
            let centre = r.pos + out * S;
            t.put(
                sid,
                turn,
                Pose {
                    pos: centre,
                    theta_deg: out.angle_deg(),
                },
            );
            exits.push((turn, out));
        }
        let ev = t.run(12.0);
        let exit = ev
            .iter()
            .find_map(|e| match e {
                Event::RandomExit { exit, .. } => Some(*exit),
                _ => None,
            })
            .expect("train entered the random track");
        let idx = match exit {
            Exit::Left => 0,
            Exit::Straight => 1,
            Exit::Right => 2,
        };
        seen[idx] += 1;
        // The piece after the random one is the exit's straight, never the way back.
        let pieces: Vec<PieceId> = ev
            .iter()
            .filter_map(|e| match e {
                Event::Score { id, .. } => Some(*id),
                _ => None,
            })
            .collect();
        assert_eq!(pieces.len(), 3, "seed {seed}: {pieces:?}");
        assert_eq!(pieces[2], key(sid, exits[idx].0), "seed {seed}: {exit:?}");
        assert_eq!(ending(&ev), Some(EndCause::NoTrackAhead));
        let stop = t.game.state().train.unwrap();
        let want = r.pos + exits[idx].1 * (S * 1.5);
        assert!(
            stop.pos.distance(want) < 0.01,
            "seed {seed}: {:?} vs {want:?}",
            stop.pos
        );
    }
    assert!(seen.iter().all(|&n| n >= 10), "exits {seen:?}");
}

#[test]
fn crossing_goes_straight_through() {
    let mut t = Table::with_seed(11);
    t.start();
    let c = t.lay(TrackKind::Crossing, 1, Lay::Straight);
    let dir = t.next().dir;
    t.lay(TrackKind::Straight, 1, Lay::Straight);
    // Pieces on both sides of the crossing: the train must ignore them.
    let sid = t.id_of(TrackKind::Straight);
    for (n, track) in [(-90.0f32, 2u16), (90.0, 3)] {
        let out = dir.rotated_deg(n);
        t.put(
            sid,
            track,
            Pose {
                pos: c.pos + out * S,
                theta_deg: out.angle_deg(),
            },
        );
    }
    let ev = t.run(15.0);
    assert_eq!(
        scores(&ev),
        vec![(50, TrackKind::Crossing), (100, TrackKind::Straight)]
    );
    let stop = t.game.state().train.unwrap();
    assert!(stop.pos.distance(c.pos + dir * (S * 1.5)) < 0.01);
    assert!((stop.heading_deg - dir.angle_deg()).abs() < 0.01);
    assert_eq!(ending(&ev), Some(EndCause::NoTrackAhead));
}

#[test]
fn turn_is_a_true_quarter_circle_arc() {
    let seg = Segment::new(0, 1, S);
    assert!((seg.length() - std::f32::consts::PI * S / 4.0).abs() < 1e-4);
    assert!((seg.length() - 39.27).abs() < 0.01);

    let mut t = Table::with_seed(2);
    t.start();
    let turn = t.lay(TrackKind::Turn, 1, Lay::TurnRight);
    let conn_after = t.next();
    t.lay(TrackKind::Straight, 1, Lay::Straight);
    // The arc centre is the tile corner between the entry and exit edges.
    let station_dir = t
        .game
        .state()
        .piece(PieceId::Station)
        .unwrap()
        .connector(0)
        .unwrap()
        .dir;
    let corner = turn.pos - station_dir * (S / 2.0) + conn_after.dir * (S / 2.0);
    let mut on_turn = 0;
    let mut marks = Vec::new();
    for _ in 0..(20 * 60) {
        let ev = t.step();
        let tr = t.game.state().train.unwrap();
        if tr.piece == key(t.id_of(TrackKind::Turn), 1) && !tr.in_gap {
            on_turn += 1;
            assert!(
                (tr.pos.distance(corner) - 25.0).abs() < 0.01,
                "off the arc: {:?}",
                tr.pos
            );
        }
        for e in ev {
            if let Event::Score { .. } = e {
                marks.push(tr.distance_mm);
            }
        }
    }
    assert!(on_turn > 60);
    // Distance from leaving the station to leaving the turn, and across the next straight.
    assert_eq!(marks.len(), 2);
    let d_turn = marks[0] - 25.0;
    let d_straight = marks[1] - marks[0];
    let step = 0.5; // at most one tick of travel at these speeds
    assert!((d_turn - 39.27).abs() < step, "turn {d_turn}");
    assert!((d_straight - 50.0).abs() < step, "straight {d_straight}");
    assert!((conn_after.dir.angle_deg() - station_dir.rotated_deg(90.0).angle_deg()).abs() < 1e-3);
}

#[test]
fn score_per_piece_crossed_with_last_piece_shown() {
    let mut t = Table::with_seed(21);
    t.start();
    t.lay(TrackKind::Straight, 1, Lay::Straight);
    t.lay(TrackKind::Turn, 1, Lay::TurnLeft);
    t.lay(TrackKind::Crossing, 1, Lay::Straight);
    t.lay(TrackKind::Turn, 2, Lay::TurnRight);
    let ev = t.run(40.0);
    assert_eq!(
        scores(&ev),
        vec![
            (100, TrackKind::Straight),
            (200, TrackKind::Turn),
            (50, TrackKind::Crossing),
            (200, TrackKind::Turn)
        ]
    );
    let st = t.game.state();
    assert_eq!(st.score, 550);
    assert_eq!(st.pieces_crossed, 4);
    let last = st.last_piece.unwrap();
    assert_eq!((last.points, last.kind), (200, TrackKind::Turn));
    assert_eq!(last.id, key(t.id_of(TrackKind::Turn), 2));
    let Phase::Over { ending } = st.phase else {
        panic!("not over")
    };
    assert_eq!(ending.score, 550);
    assert_eq!(ending.cause, EndCause::NoTrackAhead);
}

#[test]
fn next_required_connection_is_highlighted_ahead() {
    let mut t = Table::with_seed(4);
    t.start();
    let st = t.game.state();
    let exit = st
        .piece(PieceId::Station)
        .unwrap()
        .connector(0)
        .unwrap()
        .pos;
    let n = t.next();
    assert!(n.pos.distance(exit) < 1e-4);
    assert!((n.distance_mm - 25.0).abs() < 1e-3);
    let p = t.lay(TrackKind::Straight, 1, Lay::Straight);
    let n = t.next();
    assert_eq!(n.connector.piece, key(t.id_of(TrackKind::Straight), 1));
    assert!(n.pos.distance(p.pos + n.dir * 25.0) < 1e-3);
    assert!((n.distance_mm - 75.0).abs() < 1e-3);
    assert_eq!(
        t.game.state().route_ahead,
        vec![PieceId::Station, n.connector.piece]
    );
}

#[test]
fn train_glides_across_a_small_gap() {
    let mut t = Table::with_seed(8);
    t.start();
    let n = t.next();
    // 6 mm short of flush: inside the join distance, so joined, but a visible gap.
    let mut pose = pose_at(&n, TrackKind::Straight, Lay::Straight, S).unwrap();
    pose.pos = pose.pos + n.dir * 6.0;
    let sid = t.id_of(TrackKind::Straight);
    t.put(sid, 1, pose);
    let ev = t.step();
    assert!(ev.iter().any(|e| matches!(e, Event::Joined { .. })));
    let mut last = t.game.state().train.unwrap();
    let mut gap_ticks = 0;
    for _ in 0..(10 * 60) {
        t.step();
        let tr = t.game.state().train.unwrap();
        let jump = tr.pos.distance(last.pos);
        let limit = tr.speed_mm_s.max(last.speed_mm_s) / 60.0 + 1e-3;
        assert!(jump <= limit, "jumped {jump} mm");
        if tr.in_gap {
            gap_ticks += 1;
            let from = n.pos;
            let along = (tr.pos - from).dot(n.dir);
            assert!((0.0..=6.0).contains(&along) && (tr.pos - from).cross(n.dir).abs() < 1e-3);
        }
        last = tr;
    }
    // 6 mm at 20 mm/s: about 18 ticks.
    assert!(
        (15..=20).contains(&gap_ticks),
        "{gap_ticks} ticks in the gap"
    );
    assert_eq!(scores(&t.events), vec![(100, TrackKind::Straight)]);
}

/// Lays a ring of 4 turns and 4 straights through the station's tile; the last straight
/// goes where the station was once it has gone.
#[test]
fn loop_of_four_turns_and_four_straights_runs_for_minutes() {
    let mut t = Table::with_seed(9);
    t.start();
    let station = t.game.state().piece(PieceId::Station).unwrap().pose;
    let (tid, sid) = (t.id_of(TrackKind::Turn), t.id_of(TrackKind::Straight));
    let mut conn = t.next();
    let seq = [
        (TrackKind::Turn, Lay::TurnRight),
        (TrackKind::Straight, Lay::Straight),
        (TrackKind::Turn, Lay::TurnRight),
        (TrackKind::Straight, Lay::Straight),
        (TrackKind::Turn, Lay::TurnRight),
        (TrackKind::Straight, Lay::Straight),
        (TrackKind::Turn, Lay::TurnRight),
    ];
    for (i, (kind, lay)) in seq.iter().enumerate() {
        let pose = pose_at(&conn, *kind, *lay, S).unwrap();
        let id = if *kind == TrackKind::Turn { tid } else { sid };
        t.put(id, i as u16 + 1, pose);
        let out = match lay {
            Lay::TurnRight => conn.dir.rotated_deg(90.0),
            _ => conn.dir,
        };
        conn = at(pose.pos + out * (S / 2.0), out);
    }
    t.step();
    assert_eq!(
        t.game.state().joins().len(),
        7,
        "station plus six joins in the open ring"
    );
    t.run_until(15.0, |e| *e == Event::StationGone)
        .expect("station goes");
    assert!(t.game.state().piece(PieceId::Station).is_none());
    t.put(sid, 20, station);
    t.step();
    assert_eq!(t.game.state().joins().len(), 8, "ring closed");
    assert_eq!(
        t.game.state().next_connection,
        None,
        "a closed loop needs nothing"
    );

    let ring_len = 4.0 * std::f32::consts::PI * S / 4.0 + 4.0 * S;
    let mut last_score = t.game.state().score;
    for minute in 0..5 {
        let ev = t.run(60.0);
        assert_eq!(ending(&ev), None, "ended in minute {minute}");
        let st = t.game.state();
        assert!(
            st.score > last_score + 1200,
            "minute {minute}: {} -> {}",
            last_score,
            st.score
        );
        last_score = st.score;
        let tr = st.train.unwrap();
        // Inside the ring's 3 x 3 tiles at all times.
        let c = station.pos + Vec2::from_angle_deg(station.theta_deg).rotated_deg(90.0) * S;
        assert!((tr.pos.x - c.x).abs() <= 75.0 && (tr.pos.y - c.y).abs() <= 75.0);
    }
    let st = t.game.state();
    let tr = st.train.unwrap();
    // Accelerating without end since the first track, reached at 3 s + 25 mm / 20 mm/s.
    let want_speed = 20.0 + 1.0 * (st.time_s - 4.25);
    assert!(
        (tr.speed_mm_s - want_speed).abs() < 0.05,
        "{} vs {want_speed}",
        tr.speed_mm_s
    );
    // From the station centre: 25 mm to its exit, then whole pieces around the ring.
    let laps = (tr.distance_mm - 25.0) / ring_len;
    let expected = (laps * 8.0) as i64;
    assert!(
        (st.pieces_crossed as i64 - expected).abs() <= 1,
        "{} vs {expected}",
        st.pieces_crossed
    );
    assert!(laps > 50.0, "only {laps} laps");
    assert_eq!(st.score % 50, 0);
}

#[test]
fn carry_train_rides_with_a_lifted_track() {
    let mut t = Table::with_seed(13);
    t.start();
    t.lay(TrackKind::Straight, 1, Lay::Straight);
    let p2 = t.lay(TrackKind::Straight, 2, Lay::Straight);
    let sid = t.id_of(TrackKind::Straight);
    t.run_until(20.0, |e| matches!(e, Event::Score { .. }))
        .unwrap();
    t.run(1.0);
    let before = t.game.state().train.unwrap();
    assert_eq!(before.piece, key(sid, 2));
    // Pick it up and carry it 120 mm sideways, turned by 90 degrees.
    t.set_state(sid, 2, TagState::Lifted);
    let ev = t.run(0.1);
    assert!(ev.contains(&Event::TrainLifted));
    let lifted = t.game.state().train.unwrap();
    let moved = Pose::new(p2.pos.x + 120.0, p2.pos.y + 10.0, p2.theta_deg + 90.0);
    t.put(sid, 2, moved);
    t.set_state(sid, 2, TagState::Lifted);
    t.run(2.0);
    let carried = t.game.state().train.unwrap();
    assert!(carried.carried && carried.speed_mm_s == 0.0);
    let local = (lifted.pos - p2.pos).rotated_deg(90.0);
    assert!(
        carried.pos.distance(moved.pos + local) < 0.01,
        "{:?}",
        carried.pos
    );
    // Down again with a straight ahead: the train goes on from the new place.
    t.set_state(sid, 2, TagState::Seen);
    let dir = Vec2::from_angle_deg(moved.theta_deg);
    t.put(
        sid,
        3,
        Pose {
            pos: moved.pos + dir * S,
            theta_deg: moved.theta_deg,
        },
    );
    t.step();
    // The wait in the air did not count as acceleration time.
    let going = t.game.state().train.unwrap().speed_mm_s;
    assert!(
        (going - before.speed_mm_s).abs() < 0.04,
        "{going} vs {}",
        before.speed_mm_s
    );
    let ev = t.run(10.0);
    assert!(t.events.contains(&Event::TrainSetDown));
    assert_eq!(scores(&ev).len(), 2, "{ev:?}");
    assert_eq!(t.game.state().train.unwrap().piece, key(sid, 3));

    // A tag that vanishes and comes back with a new track number is the carried track.
    let mut t = Table::with_seed(13);
    t.start();
    let p = t.lay(TrackKind::Straight, 1, Lay::Straight);
    t.run_until(10.0, |e| *e == Event::FirstTrack).unwrap();
    t.remove(sid, 1);
    t.run(2.0);
    assert!(t.game.state().train.unwrap().carried);
    t.put(sid, 7, p);
    t.run(0.1);
    let tr = t.game.state().train.unwrap();
    assert!(!tr.carried && tr.piece == key(sid, 7));
    assert_eq!(t.game.state().phase, Phase::Running);
}

#[test]
fn ghost_track_keeps_the_train_going_and_goes_when_the_tag_goes() {
    let mut t = Table::with_seed(17);
    t.start();
    t.lay(TrackKind::Straight, 1, Lay::Straight);
    t.lay(TrackKind::Turn, 1, Lay::TurnLeft);
    t.lay(TrackKind::Straight, 2, Lay::Straight);
    let (sid, tid) = (t.id_of(TrackKind::Straight), t.id_of(TrackKind::Turn));
    // A hand covers the turn before the train gets there.
    t.set_state(tid, 1, TagState::Occluded);
    let ev = t.run(30.0);
    assert_eq!(
        scores(&ev),
        vec![
            (100, TrackKind::Straight),
            (200, TrackKind::Turn),
            (100, TrackKind::Straight)
        ]
    );
    assert_eq!(
        t.game.state().piece(key(tid, 1)).unwrap().presence,
        Presence::Ghost
    );
    assert_eq!(ending(&ev), Some(EndCause::NoTrackAhead));
    // The tag really went away: the ghost goes.
    t.remove(tid, 1);
    t.step();
    assert!(t.game.state().piece(key(tid, 1)).is_none());
    assert!(t.game.state().piece(key(sid, 2)).is_some());
}

fn gauss(rng: &mut Rng) -> f32 {
    let u1 = rng.unit().max(1e-7);
    let u2 = rng.unit();
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

#[test]
fn hysteresis_pose_noise_never_breaks_resting_joins_but_separation_does() {
    let cfg = GameConfig {
        start_trigger: StartTrigger::TrackAhead,
        ..GameConfig::default()
    };
    let mut t = Table::new(cfg.clone());
    t.step();
    assert!(matches!(t.game.state().phase, Phase::Station { .. }));
    let sid = t.id_of(TrackKind::Straight);
    // A sloppy chain of six straights away from the station: each 0.8 mm inside the join
    // distance (11 mm) short of flush and turned by 15 degrees (limit 20).
    let mut rest = Vec::new();
    let mut pos = Vec2::new(150.0, 200.0);
    let mut theta = 0.0f32;
    for i in 0..6u16 {
        rest.push(Pose {
            pos,
            theta_deg: theta,
        });
        let dir = Vec2::from_angle_deg(theta);
        let turn = if i % 2 == 0 { 15.0 } else { -15.0 };
        let next_theta = theta + turn;
        let next_dir = Vec2::from_angle_deg(next_theta);
        pos = pos + dir * 25.0 + dir * (cfg.join_distance_mm - 0.8) + next_dir * 25.0;
        theta = next_theta;
    }
    for (i, p) in rest.iter().enumerate() {
        t.put(sid, i as u16 + 1, *p);
    }
    t.step();
    assert_eq!(t.game.state().joins().len(), 5);
    let mut rng = Rng::new(99);
    let mut beyond_join = 0u32;
    let start = t.events.len();
    for _ in 0..(10 * 60 * 60) {
        for (i, p) in rest.iter().enumerate() {
            let noisy = Pose::new(
                p.pos.x + 0.3 * gauss(&mut rng),
                p.pos.y + 0.3 * gauss(&mut rng),
                p.theta_deg + 0.2 * gauss(&mut rng),
            );
            t.put(sid, i as u16 + 1, noisy);
        }
        t.step();
        // How often a plain threshold would have dropped a link.
        let st = t.game.state();
        for (a, b) in st.joins() {
            let ca = st.piece(a.piece).unwrap().connector(a.edge).unwrap();
            let cb = st.piece(b.piece).unwrap().connector(b.edge).unwrap();
            let (d, ang) = host_game::game::mismatch(ca.pos, ca.dir, cb.pos, cb.dir);
            if d >= cfg.join_distance_mm || ang >= cfg.join_angle_deg {
                beyond_join += 1;
            }
        }
        assert_eq!(st.joins().len(), 5);
    }
    assert!(!t.events[start..]
        .iter()
        .any(|e| matches!(e, Event::Unjoined { .. })));
    assert!(
        beyond_join > 100,
        "the noise never reached the join limit ({beyond_join})"
    );

    // A clear separation (20 mm more: 30 mm) breaks; 5.5 mm more (15.7 mm, between the
    // thresholds) does not rejoin.
    let last = rest[5];
    let dir = Vec2::from_angle_deg(last.theta_deg);
    t.put(
        sid,
        6,
        Pose {
            pos: last.pos + dir * 20.0,
            ..last
        },
    );
    let ev = t.step();
    assert_eq!(
        ev.iter()
            .filter(|e| matches!(e, Event::Unjoined { .. }))
            .count(),
        1
    );
    t.put(
        sid,
        6,
        Pose {
            pos: last.pos + dir * 5.5,
            ..last
        },
    );
    t.step();
    assert_eq!(t.game.state().joins().len(), 4);
    t.put(sid, 6, last);
    let ev = t.step();
    assert_eq!(
        ev.iter()
            .filter(|e| matches!(e, Event::Joined { .. }))
            .count(),
        1
    );
}

#[test]
fn end_causes_no_track_not_joined_tag_lost_box_disconnected() {
    // No track ahead: the train leaves the station, stops at its exit (at 4.25 s) and runs
    // off once the end-of-line grace (0.5 s) is over.
    let mut t = Table::with_seed(30);
    t.start();
    let exit = t.next().pos;
    let ev = t.run(10.0);
    assert_eq!(ending(&ev), Some(EndCause::NoTrackAhead));
    let Phase::Over { ending: over } = t.game.state().phase else {
        panic!()
    };
    assert!(
        (over.time_s - 4.75).abs() < 0.05,
        "ended at {}",
        over.time_s
    );
    assert!(over.train_pos.distance(exit) < 0.01);

    // Track ahead but not joined: 12 mm away, then facing 30 degrees off.
    for (gap, turn) in [(12.0f32, 0.0f32), (0.0, 30.0)] {
        let mut t = Table::with_seed(30);
        t.start();
        let n = t.next();
        let mut pose = pose_at(&n, TrackKind::Straight, Lay::Straight, S).unwrap();
        pose.pos = pose.pos + n.dir * gap;
        pose.theta_deg += turn;
        // Turning about the tag centre moves the near connector: recompute it.
        let near = pose.pos - Vec2::from_angle_deg(pose.theta_deg) * 25.0;
        let sid = t.id_of(TrackKind::Straight);
        t.put(sid, 1, pose);
        let ev = t.run(10.0);
        match ending(&ev) {
            Some(EndCause::NotJoined { gap_mm, angle_deg }) => {
                assert!((gap_mm - near.distance(n.pos)).abs() < 0.01, "gap {gap_mm}");
                assert!((angle_deg - turn).abs() < 0.01, "angle {angle_deg}");
            }
            other => panic!("{other:?}"),
        }
    }

    // Tag lost: the train's track is taken away and not laid again within 5 s.
    let mut t = Table::with_seed(30);
    t.start();
    t.lay(TrackKind::Straight, 1, Lay::Straight);
    let sid = t.id_of(TrackKind::Straight);
    t.run_until(10.0, |e| *e == Event::FirstTrack).unwrap();
    t.remove(sid, 1);
    let ev = t.run(4.9);
    assert_eq!(ending(&ev), None);
    let ev = t.run(0.2);
    assert_eq!(ending(&ev), Some(EndCause::TagLost { piece: key(sid, 1) }));

    // Box disconnected while running.
    let mut t = Table::with_seed(30);
    t.start();
    t.lay(TrackKind::Straight, 1, Lay::Straight);
    t.run(4.0);
    t.link = LinkState::Disconnected;
    let ev = t.run(1.0 / 60.0);
    assert_eq!(ending(&ev), Some(EndCause::BoxDisconnected));
    // A stale link keeps missing tags as ghosts instead of ending or removing them.
    let mut t = Table::with_seed(30);
    t.start();
    t.lay(TrackKind::Straight, 1, Lay::Straight);
    t.link = LinkState::Stale;
    t.remove(sid, 1);
    t.run(1.0);
    assert_eq!(
        t.game.state().piece(key(sid, 1)).unwrap().presence,
        Presence::Ghost
    );
}

fn scripted_game(seed: u64) -> (Vec<Event>, String) {
    use host_game::game::autoplay::{AutoParams, AutoPlayer};
    let mut t = Table::with_seed(seed);
    t.start();
    // The player's tray: every track tag lies off the board until used.
    let ids: Vec<(u16, TrackKind)> = t.game.state().dealt.clone();
    for (i, (id, _)) in ids.iter().enumerate() {
        t.put(*id, 0, Pose::new(40.0 + 60.0 * i as f32, -150.0, 0.0));
    }
    let mut player = AutoPlayer::new(AutoParams {
        miss_chance: 0.1,
        seed,
        ..AutoParams::default()
    });
    for _ in 0..(180 * 60) {
        if let Some(p) = player.decide(t.game.state(), S) {
            t.put(
                p.tag.id,
                p.tag.track,
                Pose::new(p.x_mm, p.y_mm, p.theta_deg),
            );
        }
        t.step();
        if matches!(t.game.state().phase, Phase::Over { .. }) {
            break;
        }
    }
    (t.events.clone(), format!("{:?}", t.game.state()))
}

#[test]
fn determinism_same_seed_same_game() {
    let a = scripted_game(42);
    let b = scripted_game(42);
    assert_eq!(a, b);
    assert!(
        scores(&a.0).len() >= 3,
        "too short to mean anything: {:?}",
        scores(&a.0)
    );
    let c = scripted_game(43);
    assert_ne!(a.1, c.1);
}

#[test]
fn start_trigger_option_track_ahead_starts_the_train() {
    assert_eq!(GameConfig::default().start_trigger, StartTrigger::StartTag);
    let mut t = Table::new(GameConfig {
        start_trigger: StartTrigger::TrackAhead,
        ..GameConfig::default()
    });
    let ev = t.step();
    assert!(ev.contains(&Event::GameStarted));
    t.run(20.0);
    assert_eq!(t.game.state().phase, Phase::Station { departs_in_s: None });
    assert_eq!(t.game.state().train.unwrap().speed_mm_s, 0.0);
    let n = t.next();
    let pose = pose_at(&n, TrackKind::Straight, Lay::Straight, S).unwrap();
    let sid = t.id_of(TrackKind::Straight);
    t.put(sid, 1, pose);
    let ev = t.step();
    assert!(ev.contains(&Event::Departure), "{ev:?}");
    assert_eq!(t.game.state().phase, Phase::Running);
    // After the ending a new station comes by itself, 5 s later.
    let over = t.run_until(20.0, |e| matches!(e, Event::GameOver { .. }));
    assert!(matches!(
        over,
        Some(Event::GameOver { ending }) if ending.cause == EndCause::NoTrackAhead
    ));
    let ev = t.run(4.9);
    assert!(!ev.contains(&Event::GameStarted));
    let ev = t.run(0.2);
    assert!(ev.contains(&Event::GameStarted));
}

/// Garbage from a broken box (NaN, huge poses, unknown IDs, flapping states and links,
/// impossible boards) never panics, and the bookkeeping stays consistent.
#[test]
fn garbage_input_never_panics_and_keeps_invariants() {
    let mut rng = Rng::new(2024);
    let odd = [
        f32::NAN,
        f32::INFINITY,
        -f32::INFINITY,
        1e30,
        -1e30,
        0.0,
        1e-30,
    ];
    let (mut started, mut with_pieces) = (0, 0);
    for round in 0..20u64 {
        let cfg = GameConfig {
            seed: round,
            start_hold_s: 0.2,
            start_trigger: if round % 2 == 0 {
                StartTrigger::StartTag
            } else {
                StartTrigger::TrackAhead
            },
            ..GameConfig::default()
        };
        let mut game = Game::new(cfg).unwrap();
        let mut total = 0u32;
        for _ in 0..3000 {
            let mut tags = Vec::new();
            for _ in 0..rng.below(14) {
                let mut v = |lo: f32, hi: f32| {
                    if rng.below(50) == 0 {
                        odd[rng.below(odd.len() as u32) as usize]
                    } else {
                        rng.range(lo, hi)
                    }
                };
                let (x, y, th) = (v(-100.0, 700.0), v(-100.0, 500.0), v(-400.0, 400.0));
                let state =
                    [TagState::Seen, TagState::Occluded, TagState::Lifted][rng.below(3) as usize];
                tags.push(TagInput {
                    id: rng.below(16) as u16,
                    track: rng.below(3) as u16,
                    state,
                    x_mm: x,
                    y_mm: y,
                    theta_deg: th,
                });
            }
            let board = match rng.below(4) {
                0 => None,
                1 => Some(BoardCorners::from_three(
                    Vec2::new(0.0, 0.0),
                    Vec2::new(odd[rng.below(7) as usize], 0.0),
                    Vec2::new(10.0, 10.0),
                )),
                _ => Some(board()),
            };
            let link = [
                LinkState::Connected,
                LinkState::Stale,
                LinkState::Disconnected,
            ][(rng.below(20) / 18) as usize];
            let ev = game
                .step(&TickInput {
                    tags: &tags,
                    board,
                    link,
                })
                .to_vec();
            for e in &ev {
                match e {
                    Event::Score {
                        points, total: t, ..
                    } => {
                        total += points;
                        assert_eq!(*t, total);
                    }
                    Event::GameStarted => {
                        total = 0;
                        started += 1;
                    }
                    _ => {}
                }
            }
            let st = game.state();
            assert_eq!(st.score, total);
            for (a, b) in st.joins() {
                let back = st
                    .piece(b.piece)
                    .and_then(|p| p.connector(b.edge))
                    .and_then(|c| c.joined);
                assert_eq!(back, Some(a), "join not mutual");
            }
            assert!(st.pieces.windows(2).all(|w| w[0].id < w[1].id));
            if st.pieces.len() > 3 {
                with_pieces += 1;
            }
        }
    }
    // The garbage must reach the game, or the test proves nothing.
    assert!(
        started >= 20 && with_pieces > 1000,
        "{started} games, {with_pieces} ticks with pieces"
    );
}

// ---- Issue 13: the rules made right. Each test is named after its rule. ----

/// Pieces crossed, in order, by identity.
fn crossed(events: &[Event]) -> Vec<PieceId> {
    events
        .iter()
        .filter_map(|e| match e {
            Event::Score { id, .. } => Some(*id),
            _ => None,
        })
        .collect()
}

fn deal_of(t: &Table) -> Vec<(u16, TrackKind)> {
    t.game.state().dealt.clone()
}

/// Plays `games` games on one table (start tag shown, game ends at the station's exit, start
/// tag taken away and shown again) and returns each deal.
fn deals(cfg: GameConfig, games: usize) -> Vec<Vec<(u16, TrackKind)>> {
    let mut t = Table::new(GameConfig {
        start_hold_s: 0.1,
        station_wait_s: 0.0,
        ..cfg
    });
    let mut out = Vec::new();
    for g in 0..games {
        t.step();
        t.put(3, 0, Pose::new(300.0, 200.0, 0.0));
        let started = t.run_until(1.0, |e| *e == Event::GameStarted);
        assert!(started.is_some(), "game {g} did not start");
        out.push(deal_of(&t));
        t.remove(3, 0);
        let over = t.run_until(10.0, |e| matches!(e, Event::GameOver { .. }));
        assert!(over.is_some(), "game {g} did not end");
        t.run(0.6);
    }
    out
}

#[test]
fn deal_counted_over_1000_starts_is_exactly_the_thesis_set_and_every_permutation_is_reachable() {
    let all = deals(GameConfig::default(), 1000);
    let ids: Vec<u16> = (4..=12).collect();
    let mut per_id: std::collections::BTreeMap<(u16, Option<TrackKind>), u32> = Default::default();
    let mut distinct = std::collections::BTreeSet::new();
    for d in &all {
        let count = |k| d.iter().filter(|x| x.1 == k).count();
        assert_eq!(
            [
                count(TrackKind::Straight),
                count(TrackKind::Turn),
                count(TrackKind::Crossing),
                count(TrackKind::Random)
            ],
            [3, 3, 1, 1],
            "{d:?}"
        );
        for id in &ids {
            let kind = d.iter().find(|x| x.0 == *id).map(|x| x.1);
            *per_id.entry((*id, kind)).or_default() += 1;
        }
        distinct.insert(d.clone());
    }
    // Every ID plays every role, the spare included, at about its share (1/9 for a crossing).
    for id in &ids {
        for (kind, share) in [
            (Some(TrackKind::Straight), 3.0),
            (Some(TrackKind::Turn), 3.0),
            (Some(TrackKind::Crossing), 1.0),
            (Some(TrackKind::Random), 1.0),
            (None, 1.0),
        ] {
            let n = per_id.get(&(*id, kind)).copied().unwrap_or(0) as f32;
            let want = 1000.0 * share / 9.0;
            assert!(
                (n - want).abs() < 0.35 * want,
                "ID {id} as {kind:?}: {n} of 1000, expected about {want}"
            );
        }
    }
    // 10080 different deals exist; 1000 draws repeat about 50 of them.
    assert!(
        distinct.len() > 900,
        "only {} different deals",
        distinct.len()
    );

    // Every permutation reachable: four pieces over four IDs, all 24 orders come up.
    use board_config::TrackKind::*;
    let four = GameConfig {
        roles: host_game::game::TagRoles {
            track: vec![4, 5, 6, 7],
            ..Default::default()
        },
        deck: vec![Straight, Turn, Crossing, Random],
        ..GameConfig::default()
    };
    let orders: std::collections::BTreeSet<_> = deals(four, 400).into_iter().collect();
    assert_eq!(orders.len(), 24, "{orders:?}");
}

#[test]
fn deal_extra_track_ids_are_what_the_config_says() {
    let d = deals(
        GameConfig {
            extra_tracks: board_config::ExtraTracks::Straight,
            ..GameConfig::default()
        },
        20,
    );
    for deal in d {
        assert_eq!(deal.len(), 9);
        let straights = deal.iter().filter(|x| x.1 == TrackKind::Straight).count();
        assert_eq!(straights, 4);
    }
    // Too few track IDs for the deck is a configuration error naming both keys.
    let e = Game::new(GameConfig {
        roles: host_game::game::TagRoles {
            track: vec![4, 5, 6],
            ..Default::default()
        },
        ..GameConfig::default()
    })
    .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("tags.track") && msg.contains("game.deck"),
        "{msg}"
    );
}

#[test]
fn start_tag_left_in_view_after_a_game_over_does_not_restart() {
    let mut t = Table::with_seed(21);
    t.step();
    t.put(3, 0, Pose::new(300.0, 200.0, 0.0));
    t.run_until(6.0, |e| *e == Event::GameStarted)
        .expect("first game");
    // The start tag stays where it was: the game ends at the station's exit ...
    let over = t.run_until(10.0, |e| matches!(e, Event::GameOver { .. }));
    assert!(over.is_some());
    // ... and 30 s later no other game has started.
    let ev = t.run(30.0);
    assert!(!ev.contains(&Event::GameStarted), "restarted by itself");
    assert!(matches!(t.game.state().phase, Phase::Over { .. }));
    assert_eq!(t.game.state().start_progress, 0.0);
    assert!(!t.game.state().start_armed);
    // A hand covering it and going away is not taking it away.
    t.set_state(3, 0, TagState::Occluded);
    t.run(2.0);
    t.set_state(3, 0, TagState::Seen);
    let ev = t.run(6.0);
    assert!(!ev.contains(&Event::GameStarted));
    // Taken away and shown again: five seconds later a new game.
    t.remove(3, 0);
    t.run(1.0);
    assert!(t.game.state().start_armed);
    t.put(3, 0, Pose::new(300.0, 200.0, 0.0));
    let ev = t.run(4.9);
    assert!(!ev.contains(&Event::GameStarted));
    let ev = t.run(0.2);
    assert!(ev.contains(&Event::GameStarted));
}

#[test]
fn start_tag_hold_adds_up_to_five_seconds_in_view_with_short_gaps() {
    let mut t = Table::with_seed(22);
    t.step();
    // Four bursts of 1.5 s with 1 s gaps: 6 s in view in total, started during the fourth.
    let mut started_at = None;
    for burst in 0..4 {
        t.put(3, 0, Pose::new(300.0, 200.0, 0.0));
        for tick in 0..90 {
            if t.step().contains(&Event::GameStarted) {
                started_at = Some((burst, tick));
            }
        }
        if started_at.is_some() {
            break;
        }
        let Phase::WaitingForStart { progress } = t.game.state().phase else {
            panic!("{:?}", t.game.state().phase);
        };
        let want = 1.5 * (burst + 1) as f32 / 5.0;
        assert!((progress - want).abs() < 0.01, "{progress} vs {want}");
        // Held up in the air counts as in view too; covered does not.
        t.set_state(3, 0, TagState::Occluded);
        t.run(1.0);
    }
    // 3 x 1.5 s = 4.5 s before the last burst: 0.5 s more, 30 ticks.
    assert_eq!(started_at, Some((3, 29)));
}

#[test]
fn start_tag_held_up_in_the_air_counts_as_in_view() {
    let mut t = Table::with_seed(23);
    t.step();
    t.tags.push(TagInput {
        state: TagState::Lifted,
        ..TagInput::seen(3, 0, 300.0, 200.0, 0.0)
    });
    let ev = t.run(5.1);
    assert!(ev.contains(&Event::GameStarted));
}

#[test]
fn hand_resting_ten_seconds_on_the_track_ahead_keeps_it_and_the_train_crosses_it() {
    let mut t = Table::with_seed(24);
    t.start();
    t.lay(TrackKind::Straight, 1, Lay::Straight);
    t.lay(TrackKind::Straight, 2, Lay::Straight);
    t.lay(TrackKind::Straight, 3, Lay::Straight);
    let sid = t.id_of(TrackKind::Straight);
    // The hand comes down on the second straight before the train is there, for 10 s.
    t.set_state(sid, 2, TagState::Occluded);
    let mut ev = Vec::new();
    for _ in 0..600 {
        ev.extend(t.step());
        let p = t
            .game
            .state()
            .piece(key(sid, 2))
            .expect("covered track stays");
        assert_eq!(p.presence, Presence::Ghost);
        assert!(p.connectors.iter().all(|c| c.joined.is_some()));
    }
    assert_eq!(ending(&ev), None, "{ev:?}");
    assert_eq!(t.game.state().phase, Phase::Running);
    // Under the hand the whole time, the covered straight carried the train across.
    assert_eq!(crossed(&ev), [key(sid, 1), key(sid, 2)], "{ev:?}");
    // Hand off: the train ends at the third straight's exit, 300 points.
    t.set_state(sid, 2, TagState::Seen);
    let ev = t.run(10.0);
    assert_eq!(ending(&ev), Some(EndCause::NoTrackAhead));
    assert_eq!(t.game.state().score, 300);
    assert!(t.game.state().piece(key(sid, 2)).is_some());
}

/// Joins of the piece `k`.
fn joins_of(t: &Table, k: PieceId) -> usize {
    t.game
        .state()
        .joins()
        .iter()
        .filter(|(a, b)| a.piece == k || b.piece == k)
        .count()
}

/// A track the box reports in hand (it vanished while moving, so its last pose is no resting
/// place) is off the route: its joins break, nothing joins it while it stays in hand, and
/// seen again where it lies it joins again.
#[test]
fn a_track_in_hand_joins_nothing_until_it_is_seen_again() {
    let mut t = Table::with_seed(27);
    t.start();
    t.lay(TrackKind::Straight, 1, Lay::Straight);
    t.lay(TrackKind::Turn, 1, Lay::TurnLeft);
    let tid = t.id_of(TrackKind::Turn);
    let turn = key(tid, 1);
    assert_eq!(joins_of(&t, turn), 1);
    t.set_state(tid, 1, TagState::InHand);
    let ev = t.step();
    assert!(ev.iter().any(|e| matches!(e, Event::Unjoined { .. })));
    assert_eq!(joins_of(&t, turn), 0);
    let p = t.game.state().piece(turn).expect("kept at its last pose");
    assert_eq!(p.presence, Presence::Lifted);
    assert!(!p.joinable() && !p.is_ghost());
    assert!(!t.game.state().route_ahead.contains(&turn));
    // Flush at its neighbour all along, and still no join while in hand.
    let ev = t.run(1.0);
    assert!(!ev.iter().any(|e| matches!(e, Event::Joined { .. })));
    assert_eq!(joins_of(&t, turn), 0);
    // Seen again where it lies: joined again, back on the route.
    t.set_state(tid, 1, TagState::Seen);
    let ev = t.step();
    assert!(ev.iter().any(|e| matches!(e, Event::Joined { .. })));
    assert_eq!(joins_of(&t, turn), 1);
    assert_eq!(t.game.state().piece(turn).unwrap().presence, Presence::Seen);
}

/// A tag in hand laid elsewhere: the box finds it there under a new track number while it
/// still reports the old one in hand. One piece, at the new place; the in-hand report
/// makes no second piece and is not taken for a tag in view.
#[test]
fn a_track_in_hand_laid_elsewhere_is_the_same_piece_and_its_old_report_makes_none() {
    let mut t = Table::with_seed(28);
    t.start();
    t.lay(TrackKind::Straight, 1, Lay::Straight);
    let p2 = t.lay(TrackKind::Turn, 1, Lay::TurnLeft);
    let tid = t.id_of(TrackKind::Turn);
    t.set_state(tid, 1, TagState::InHand);
    // Carried for half a second: time enough for a hand to take it 200 mm.
    t.run(0.5);
    let away = Pose::new(p2.pos.x + 200.0, p2.pos.y, p2.theta_deg);
    t.put(tid, 5, away);
    t.run(0.5);
    let st = t.game.state();
    assert!(st.piece(key(tid, 1)).is_none());
    assert_eq!(st.piece(key(tid, 5)).expect("adopted").pose, away);
    let turns = st
        .pieces
        .iter()
        .filter(|p| p.kind == TrackKind::Turn)
        .count();
    assert_eq!(turns, 1);
    // An in-hand report alone (a tag the game never had a piece for) lays no piece.
    t.remove(tid, 5);
    t.remove(tid, 1);
    t.step();
    t.put(tid, 9, p2);
    t.set_state(tid, 9, TagState::InHand);
    t.run(0.2);
    assert!(t.game.state().piece(key(tid, 9)).is_none());
}

#[test]
fn covered_track_goes_when_the_box_drops_it_or_it_is_seen_elsewhere() {
    let mut t = Table::with_seed(25);
    t.start();
    t.lay(TrackKind::Straight, 1, Lay::Straight);
    let p2 = t.lay(TrackKind::Turn, 1, Lay::TurnLeft);
    let tid = t.id_of(TrackKind::Turn);
    t.set_state(tid, 1, TagState::Occluded);
    t.run(1.0);
    // Seen elsewhere under a new track number while the box still reports the covered one:
    // one piece, at the new place, under the new name; the old report is ignored.
    let away = Pose::new(p2.pos.x + 200.0, p2.pos.y, p2.theta_deg);
    t.put(tid, 5, away);
    t.step();
    t.run(1.0);
    let st = t.game.state();
    assert!(st.piece(key(tid, 1)).is_none());
    let moved = st.piece(key(tid, 5)).expect("adopted");
    assert_eq!(moved.pose, away);
    assert_eq!(
        st.pieces
            .iter()
            .filter(|p| p.kind == TrackKind::Turn)
            .count(),
        1
    );
    // Covered again and dropped by the box: gone.
    t.remove(tid, 1);
    t.set_state(tid, 5, TagState::Occluded);
    t.run(1.0);
    assert!(t.game.state().piece(key(tid, 5)).is_some());
    t.remove(tid, 5);
    t.step();
    assert!(t.game.state().piece(key(tid, 5)).is_none());
}

#[test]
fn train_track_carried_300_mm_and_set_down_is_the_same_piece_and_the_game_goes_on() {
    let mut t = Table::with_seed(26);
    t.start();
    let p1 = t.lay(TrackKind::Straight, 1, Lay::Straight);
    let sid = t.id_of(TrackKind::Straight);
    t.run_until(10.0, |e| *e == Event::FirstTrack).unwrap();
    t.run(0.2);
    let before = t.game.state().train.unwrap();
    assert_eq!(before.piece, key(sid, 1));
    let local = (before.pos - p1.pos).rotated_deg(-p1.theta_deg);
    // The hand covers it (the box reports it covered), lifts it and carries it 300 mm; the
    // box finds it there under a new track number while still reporting the old place as
    // covered for a few frames, then drops the old one.
    t.set_state(sid, 1, TagState::Occluded);
    t.run(0.3);
    let down = Pose::new(
        p1.pos.x + 300.0 * 0.6,
        p1.pos.y + 300.0 * 0.8,
        p1.theta_deg + 30.0,
    );
    t.put(sid, 8, down);
    // A straight ahead of it at the new place, so the train can go on.
    // (Laid straight on, the train runs along the tag's +x axis.)
    let ahead = Vec2::from_angle_deg(down.theta_deg) * S;
    t.put(
        sid,
        9,
        Pose {
            pos: down.pos + ahead,
            theta_deg: down.theta_deg,
        },
    );
    let ev = t.run(0.2);
    t.remove(sid, 1);
    let mut all = ev;
    all.extend(t.run(0.1));
    let tr = t.game.state().train.unwrap();
    assert_eq!(tr.piece, key(sid, 8), "the same piece under its new number");
    assert!(!tr.carried);
    // It rode along: same place on the piece, give or take the 0.6 s it kept running.
    let now_local = (tr.pos - down.pos).rotated_deg(-down.theta_deg);
    assert!(
        (now_local - local).length() < 0.6 * 30.0,
        "{now_local:?} vs {local:?}"
    );
    all.extend(t.run(8.0));
    assert!(t.game.state().piece(key(sid, 1)).is_none());
    assert!(
        !all.iter().any(|e| matches!(e, Event::GameOver { ending } if matches!(ending.cause, EndCause::TagLost { .. }))),
        "{all:?}"
    );
    assert!(crossed(&all).contains(&key(sid, 9)), "{all:?}");
}

#[test]
fn lifted_train_track_counts_down_then_ends_the_game_naming_the_cause() {
    let mut t = Table::new(GameConfig {
        seed: 27,
        carry_timeout_s: 4.0,
        ..GameConfig::default()
    });
    t.start();
    let p = t.lay(TrackKind::Straight, 1, Lay::Straight);
    let sid = t.id_of(TrackKind::Straight);
    t.run_until(10.0, |e| *e == Event::FirstTrack).unwrap();
    t.run(0.2);
    assert_eq!(t.game.state().carry_left_s, None);
    // Picked up and held 40 mm above the table, moving a little.
    t.set_state(sid, 1, TagState::Lifted);
    let mut ev = t.step();
    assert!(ev.contains(&Event::TrainLifted), "{ev:?}");
    let left = t.game.state().carry_left_s.expect("a countdown");
    assert!((left - 4.0).abs() < 0.02, "{left}");
    let mut seen_left = vec![left];
    for k in 0..(3 * 60) {
        let drift = Pose::new(p.pos.x + k as f32 * 0.2, p.pos.y, p.theta_deg);
        t.put(sid, 1, drift);
        t.set_state(sid, 1, TagState::Lifted);
        ev.extend(t.step());
        seen_left.push(t.game.state().carry_left_s.expect("still counting"));
    }
    assert!(seen_left.windows(2).all(|w| w[1] < w[0]), "counts down");
    assert!((seen_left.last().unwrap() - 1.0).abs() < 0.02);
    assert_eq!(t.game.state().phase, Phase::Running);
    let beeps: Vec<u32> = ev
        .iter()
        .filter_map(|e| match e {
            Event::CarryCountdown { remaining_s } => Some(*remaining_s),
            _ => None,
        })
        .collect();
    assert_eq!(beeps, [4, 3, 2, 1]);
    let ev = t.run(1.1);
    assert_eq!(
        ending(&ev),
        Some(EndCause::TrackLifted { piece: key(sid, 1) })
    );
    assert_eq!(
        host_game::render::ending_label(&EndCause::TrackLifted { piece: key(sid, 1) }),
        "track held up too long"
    );
    let Phase::Over { ending: over } = t.game.state().phase else {
        panic!("{:?}", t.game.state().phase);
    };
    assert_eq!(over.score, 0);
    assert!((over.time_s - t.game.state().time_s).abs() < 1e-6);

    // Set down in time: the countdown goes and the game goes on.
    let mut t = Table::with_seed(27);
    t.start();
    t.lay(TrackKind::Straight, 1, Lay::Straight);
    t.run_until(10.0, |e| *e == Event::FirstTrack).unwrap();
    t.set_state(sid, 1, TagState::Lifted);
    t.run(4.5);
    assert!(t.game.state().carry_left_s.is_some());
    t.set_state(sid, 1, TagState::Seen);
    let ev = t.run(1.0);
    assert_eq!(t.game.state().carry_left_s, None);
    assert!(ev.contains(&Event::TrainSetDown));
    assert_eq!(t.game.state().phase, Phase::Running);
}

#[test]
fn random_exit_is_rolled_at_entry_and_never_rerolled_by_turning_the_piece() {
    let mut exits = std::collections::BTreeSet::new();
    for seed in 0..30 {
        let mut t = Table::with_seed(seed);
        t.start();
        t.lay(TrackKind::Straight, 1, Lay::Straight);
        let r = t.lay(TrackKind::Random, 1, Lay::Straight);
        let rid = t.id_of(TrackKind::Random);
        // Before the train comes: nothing rolled, nothing shown beyond the random track.
        let st = t.game.state();
        assert_eq!(st.piece(key(rid, 1)).unwrap().random_choice, None);
        assert_eq!(st.next_connection, None, "seed {seed}");
        assert!(st.route_ahead.contains(&key(rid, 1)));
        // The player turns it a quarter and back while the train approaches.
        let mut ev = Vec::new();
        for _ in 0..3 {
            t.put(
                rid,
                1,
                Pose {
                    theta_deg: r.theta_deg + 90.0,
                    ..r
                },
            );
            ev.extend(t.run(0.3));
            t.put(rid, 1, r);
            ev.extend(t.run(0.3));
        }
        assert!(!ev.iter().any(|e| matches!(e, Event::RandomExit { .. })));
        assert_eq!(
            t.game.state().piece(key(rid, 1)).unwrap().random_choice,
            None
        );
        // The train enters: one roll, shown as the next connection at the rolled exit.
        let rolled = t
            .run_until(20.0, |e| matches!(e, Event::RandomExit { .. }))
            .expect("train entered");
        let Event::RandomExit { exit, .. } = rolled else {
            unreachable!()
        };
        exits.insert(exit);
        let choice = t.game.state().piece(key(rid, 1)).unwrap().random_choice;
        let (entry, out) = choice.expect("shown once rolled");
        assert_eq!(entry, 2);
        let n = t.next();
        assert_eq!(
            n.connector,
            host_game::game::ConnectorRef {
                piece: key(rid, 1),
                edge: out
            }
        );
        // Turning it now (the train rides with it) changes nothing either.
        let mut ev = Vec::new();
        t.put(
            rid,
            1,
            Pose {
                theta_deg: r.theta_deg + 90.0,
                ..r
            },
        );
        ev.extend(t.run(0.2));
        t.put(rid, 1, r);
        ev.extend(t.run(0.2));
        assert!(!ev.iter().any(|e| matches!(e, Event::RandomExit { .. })));
        assert_eq!(
            t.game.state().piece(key(rid, 1)).unwrap().random_choice,
            Some((entry, out))
        );
        // It leaves through the rolled exit: the game ends there with no track ahead.
        let ev = t.run(10.0);
        assert_eq!(ending(&ev), Some(EndCause::NoTrackAhead));
        let stop = t.game.state().train.unwrap().pos;
        let want = r.pos + Vec2::from_angle_deg(r.theta_deg + 90.0 * f32::from(out)) * (S / 2.0);
        assert!(
            stop.distance(want) < 0.01,
            "seed {seed}: {stop:?} vs {want:?}"
        );
    }
    assert_eq!(exits.len(), 3, "{exits:?}");
}

#[test]
fn gliding_train_follows_the_target_pieces_full_pose_when_it_moves() {
    let mut t = Table::with_seed(8);
    t.start();
    let n = t.next();
    // 6 mm short of flush: joined across a visible gap.
    let mut pose = pose_at(&n, TrackKind::Straight, Lay::Straight, S).unwrap();
    pose.pos = pose.pos + n.dir * 6.0;
    let sid = t.id_of(TrackKind::Straight);
    t.put(sid, 1, pose);
    // Run to the middle of the gap.
    let mut ticks = 0;
    while !t.game.state().train.unwrap().in_gap {
        t.step();
        ticks += 1;
        assert!(ticks < 600, "never reached the gap");
    }
    t.run(0.1);
    let tr = t.game.state().train.unwrap();
    assert!(tr.in_gap);
    let local = pose_local(pose, tr.pos);
    let heading_local = tr.heading_deg - pose.theta_deg;
    // The player slides and turns the piece ahead within the join's tolerance.
    let moved = Pose::new(pose.pos.x + 4.0, pose.pos.y - 5.0, pose.theta_deg + 15.0);
    t.put(sid, 1, moved);
    t.step();
    let tr2 = t.game.state().train.unwrap();
    assert!(tr2.in_gap, "still gliding");
    // The glide moved with the piece: the same place and heading in its frame, give or
    // take one tick of travel.
    let local2 = pose_local(moved, tr2.pos);
    assert!(
        local2.distance(local) < tr2.speed_mm_s / 60.0 + 0.01,
        "{local2:?} vs {local:?}"
    );
    let turn =
        host_game::game::geom::angle_diff_deg(tr2.heading_deg - moved.theta_deg, heading_local);
    assert!(turn < 0.5, "heading off by {turn} deg");
    let ev = t.run(5.0);
    assert_eq!(crossed(&ev), [key(sid, 1)]);
}

fn pose_local(p: Pose, at: Vec2) -> Vec2 {
    (at - p.pos).rotated_deg(-p.theta_deg)
}

#[test]
fn broken_join_is_shown_where_it_broke_and_fades() {
    let mut t = Table::with_seed(28);
    t.start();
    let p = t.lay(TrackKind::Straight, 1, Lay::Straight);
    let sid = t.id_of(TrackKind::Straight);
    let n = t.next();
    let q = t.lay(TrackKind::Straight, 2, Lay::Straight);
    assert!(t.game.state().broken_joins.is_empty());
    t.put(
        sid,
        2,
        Pose::new(
            q.pos.x + n.dir.x * 40.0,
            q.pos.y + n.dir.y * 40.0,
            q.theta_deg,
        ),
    );
    let ev = t.step();
    assert!(ev.iter().any(|e| matches!(e, Event::Unjoined { .. })));
    let b = t.game.state().broken_joins.clone();
    assert_eq!(b.len(), 1, "{b:?}");
    // Shown at the connector left behind (the first straight's exit).
    let exit = p.pos + n.dir * (S / 2.0);
    assert!(
        b[0].a.distance(exit) < 0.01 || b[0].b.distance(exit) < 0.01,
        "{b:?}"
    );
    let unjoined = ev.iter().find(|e| matches!(e, Event::Unjoined { .. }));
    assert_eq!(
        unjoined.and_then(host_game::sound::cue_for),
        Some(host_game::sound::Cue::Unjoined)
    );
    t.run(1.0);
    assert!(t.game.state().broken_joins[0].age_s > 0.99);
    t.run(0.6);
    assert!(t.game.state().broken_joins.is_empty());
}

#[test]
fn start_trigger_track_ahead_is_reachable_from_a_profile() {
    let profile = board_config::Profile::from_toml(
        "[tags]\nstart = 3\ntrack = [4, 5, 6, 7, 8, 9, 10, 11]\n[game]\n\
         start_trigger = \"track_ahead\"\nstart_hold_s = 2.0\ncarry_timeout_s = 3.0\n",
        "p.toml",
    )
    .unwrap();
    let cfg = GameConfig::default().with_profile(&profile).unwrap();
    assert_eq!(cfg.start_trigger, StartTrigger::TrackAhead);
    assert_eq!((cfg.start_hold_s, cfg.carry_timeout_s), (2.0, 3.0));
    assert_eq!(cfg.roles.track, (4..=11).collect::<Vec<u16>>());
    assert_eq!(cfg.tag_size_mm, 60.0);
    let mut t = Table::new(GameConfig {
        tag_size_mm: S,
        ..cfg
    });
    let ev = t.step();
    assert!(ev.contains(&Event::GameStarted));
    assert_eq!(t.game.state().phase, Phase::Station { departs_in_s: None });
    assert_eq!(t.game.state().dealt.len(), 8);
    // A deck longer than the track IDs is refused, naming both keys.
    let short = board_config::Profile::from_toml("[tags]\ntrack = [4, 5]\n", "p.toml").unwrap();
    let e = GameConfig::default().with_profile(&short).unwrap_err();
    assert!(e.to_string().contains("2 track IDs"), "{e}");
}

/// The train at the end of its line waits `end_grace_s` for a track: one set down in that
/// time (the box confirms a new tag a few frames after it lands) carries it on, the station
/// is scored once however long it waited, and without a track the game ends when the
/// grace is over, not before, with the countdown shown meanwhile.
#[test]
fn a_track_set_down_while_the_train_waits_at_the_end_of_the_line_carries_it_on() {
    // Reference: with no grace the same table ends the moment the train reaches the exit.
    let mut t = Table::new(GameConfig {
        seed: 30,
        end_grace_s: 0.0,
        ..GameConfig::default()
    });
    t.start();
    let ev = t.run(10.0);
    assert_eq!(ending(&ev), Some(EndCause::NoTrackAhead));
    let Phase::Over { ending: over } = t.game.state().phase else {
        panic!()
    };
    let arrival = over.time_s;
    assert!((arrival - 4.25).abs() < 0.05, "arrived at {arrival}");

    // With the default grace (0.5 s): 0.3 s after arriving the train still stands there,
    // the countdown says how long is left, and a straight laid now is joined and taken.
    let mut t = Table::with_seed(30);
    t.start();
    let start_s = t.game.state().time_s;
    let ev = t.run(arrival - start_s + 0.3);
    assert_eq!(ending(&ev), None);
    let left = t
        .game
        .state()
        .end_grace_left_s
        .expect("the countdown is shown");
    assert!((left - 0.2).abs() < 0.03, "left {left}");
    let before = t.game.state().score;
    t.lay(TrackKind::Straight, 1, Lay::Straight);
    let sid = t.id_of(TrackKind::Straight);
    let ev = t.run(1.0);
    assert_eq!(ending(&ev), None, "the train went on");
    assert!(t.game.state().end_grace_left_s.is_none());
    let train = t.game.state().train.expect("train");
    assert_eq!(train.piece, key(sid, 1), "the train is on the new straight");
    assert!(train.speed_mm_s > 0.0);
    // Waiting scored nothing twice: the station scores 0 and the straight not yet.
    assert_eq!(t.game.state().score, before);
    assert_eq!(t.game.state().pieces_crossed, 0);
    // At the straight's own end the train waits again; the straight counts once.
    let mut waited = 0;
    for _ in 0..60 * 30 {
        t.step();
        if t.game.state().end_grace_left_s.is_some() {
            waited += 1;
            if waited == 20 {
                break;
            }
        }
    }
    assert_eq!(waited, 20, "the train never reached the straight's end");
    assert_eq!(t.game.state().pieces_crossed, 1);
    assert_eq!(t.game.state().score, before + TrackKind::Straight.score());

    // Laid too late (0.6 s after arriving): the game is over at arrival + 0.5 s.
    let mut t = Table::with_seed(30);
    t.start();
    let start_s = t.game.state().time_s;
    let ev = t.run(arrival - start_s + 0.6);
    assert_eq!(ending(&ev), Some(EndCause::NoTrackAhead));
    let Phase::Over { ending: over } = t.game.state().phase else {
        panic!()
    };
    assert!(
        (over.time_s - arrival - 0.5).abs() < 0.03,
        "ended at {}",
        over.time_s
    );
}

#[test]
fn end_of_line_wait_starts_again_when_the_train_s_card_is_set_down() {
    // The train runs onto a straight and waits at its far end (no track ahead).
    let run_to_the_end = || {
        let mut t = Table::with_seed(31);
        t.start();
        let p = t.lay(TrackKind::Straight, 1, Lay::Straight);
        for _ in 0..60 * 30 {
            t.step();
            if t.game.state().end_grace_left_s.is_some()
                && t.game
                    .state()
                    .train
                    .is_some_and(|tr| tr.piece != PieceId::Station)
            {
                break;
            }
        }
        assert!(t.game.state().end_grace_left_s.is_some(), "never waited");
        (t, p)
    };
    let (mut t, p) = run_to_the_end();
    let sid = t.id_of(TrackKind::Straight);
    // Picked up, carried 1 s (longer than the wait) and set down 120 mm aside.
    t.set_state(sid, 1, TagState::Lifted);
    t.run(1.0);
    assert_eq!(t.game.state().phase, Phase::Running);
    let down = Pose::new(p.pos.x, p.pos.y + 120.0, p.theta_deg);
    t.put(sid, 1, down);
    // The box needs a few frames to confirm the next track: laid 0.2 s after the set-down,
    // it still carries the train on.
    let mut ev = t.run(0.2);
    assert_eq!(ending(&ev), None, "ended at the set-down: {ev:?}");
    let left = t.game.state().end_grace_left_s.expect("waiting again");
    assert!(left > 0.2, "left {left}");
    t.lay(TrackKind::Straight, 2, Lay::Straight);
    ev.extend(t.run(1.0));
    assert_eq!(ending(&ev), None, "{ev:?}");
    let train = t.game.state().train.expect("train");
    assert_eq!(train.piece, key(sid, 2), "the train went on");
    assert!(train.speed_mm_s > 0.0);

    // Nothing laid: the train runs off a whole wait (0.5 s) after the set-down.
    let (mut t, p) = run_to_the_end();
    t.set_state(sid, 1, TagState::Lifted);
    t.run(1.0);
    t.put(sid, 1, Pose::new(p.pos.x, p.pos.y + 120.0, p.theta_deg));
    let down_s = t.game.state().time_s;
    let ev = t.run(1.0);
    assert_eq!(ending(&ev), Some(EndCause::NoTrackAhead));
    let Phase::Over { ending: over } = t.game.state().phase else {
        panic!("{:?}", t.game.state().phase)
    };
    assert!(
        (over.time_s - down_s - 0.5).abs() < 0.04,
        "set down at {down_s}, ended at {}",
        over.time_s
    );
}

#[test]
fn train_never_jumps_to_a_twin_card_seen_while_its_own_is_missing() {
    // The train's card gone from the box's report (a hand swept it away), and its twin
    // (same ID, so the same type) laid 300 mm away two frames later: that is another card.
    let mut t = Table::with_seed(32);
    t.start();
    let p = t.lay(TrackKind::Straight, 1, Lay::Straight);
    let sid = t.id_of(TrackKind::Straight);
    t.run_until(10.0, |e| *e == Event::FirstTrack).unwrap();
    t.run(0.2);
    let before = t.game.state().train.unwrap();
    assert_eq!(before.piece, key(sid, 1));
    t.remove(sid, 1);
    t.run(2.0 / 60.0);
    let twin = Pose::new(p.pos.x + 180.0, p.pos.y + 240.0, p.theta_deg + 40.0);
    t.put(sid, 7, twin);
    let mut ev = t.run(0.5);
    let st = t.game.state();
    let train = st.train.unwrap();
    assert_eq!(train.piece, key(sid, 1), "the train jumped to the twin");
    assert!(train.carried);
    assert!(st.carry_left_s.is_some());
    assert!((train.pos - before.pos).length() < 1.0, "{train:?}");
    assert_eq!(st.piece(key(sid, 7)).map(|q| q.pose), Some(twin));
    // Its own card comes back where it was, under a new number: the train rides on.
    t.put(sid, 8, p);
    ev.extend(t.run(0.5));
    let st = t.game.state();
    assert_eq!(st.train.unwrap().piece, key(sid, 8));
    assert!(!st.train.unwrap().carried && st.carry_left_s.is_none());
    assert!(
        st.piece(key(sid, 7)).is_some(),
        "the twin is a piece of its own"
    );
    assert_eq!(ending(&ev), None, "{ev:?}");

    // The train's card covered (the box still reports it) when the twin is laid far away,
    // then dropped by the box: the train still waits on its own card.
    let mut t = Table::with_seed(32);
    t.start();
    t.lay(TrackKind::Straight, 1, Lay::Straight);
    t.run_until(10.0, |e| *e == Event::FirstTrack).unwrap();
    t.run(0.2);
    t.set_state(sid, 1, TagState::Occluded);
    t.step();
    t.put(sid, 7, twin);
    t.run(0.1);
    t.remove(sid, 1);
    let ev = t.run(0.5);
    let st = t.game.state();
    assert_eq!(st.train.unwrap().piece, key(sid, 1), "{ev:?}");
    assert!(st.train.unwrap().carried);
    assert_eq!(st.piece(key(sid, 7)).map(|q| q.pose), Some(twin));
    assert_eq!(ending(&ev), None);
    // Not back in time: the game ends with the train's own card lost.
    let ev = t.run(5.0);
    assert_eq!(ending(&ev), Some(EndCause::TagLost { piece: key(sid, 1) }));
}

#[test]
fn station_clearance_includes_the_tile_in_front_of_its_exit() {
    let mut chosen = std::collections::BTreeSet::new();
    for seed in 0..40u64 {
        let mut t = Table::with_seed(seed);
        t.step();
        let grid = t.game.state().board.expect("board");
        let edges = grid.edge_tiles();
        // Edge tiles away from the corners, whose front tiles no other edge tile shares.
        let middle: Vec<usize> = (0..edges.len())
            .filter(|&i| {
                let tl = edges[i].0;
                (2..grid.cols - 2).contains(&tl.col) || (2..grid.rows - 2).contains(&tl.row)
            })
            .collect();
        let clear = [
            middle[(seed as usize * 7) % middle.len()],
            middle[(seed as usize * 7 + 5) % middle.len()],
        ];
        // Every edge tile bare; a card, a few mm off centre, on the tile in front of each
        // one but the two clear ones (where the first track would have to go).
        for (i, (tile, facing)) in edges.iter().enumerate() {
            if clear.contains(&i) {
                continue;
            }
            let front = grid.tile_centre(*tile) + *facing * grid.tile_mm;
            t.put(9, i as u16, Pose::new(front.x + 4.0, front.y - 6.0, 20.0));
        }
        t.start();
        let tile = t.game.state().station_tile.expect("station placed");
        let at = edges.iter().position(|e| e.0 == tile).expect("edge tile");
        assert!(
            clear.contains(&at),
            "seed {seed}: station on tile {tile:?}, a card lies in front of it (clear: {clear:?})"
        );
        chosen.insert(at);
        // The first track's place is bare table.
        let next = t.next();
        let first = next.pos + next.dir * (S / 2.0);
        assert!(
            t.tags
                .iter()
                .all(|c| Vec2::new(c.x_mm, c.y_mm).distance(first) > S * 0.75),
            "seed {seed}: a card lies where the first track goes"
        );
    }
    assert!(chosen.len() >= 8, "clear tiles used: {chosen:?}");

    // Every front tile taken and every edge tile but one: the station goes on that one
    // (its own tile clear beats a tile with a card on it).
    let mut t = Table::with_seed(5);
    t.step();
    let grid = t.game.state().board.expect("board");
    let edges = grid.edge_tiles();
    let keep = 11;
    for (i, (tile, facing)) in edges.iter().enumerate() {
        let front = grid.tile_centre(*tile) + *facing * grid.tile_mm;
        t.put(9, 100 + i as u16, Pose::new(front.x, front.y, 0.0));
        if i != keep {
            let c = grid.tile_centre(*tile);
            t.put(9, i as u16, Pose::new(c.x, c.y, 0.0));
        }
    }
    t.start();
    assert_eq!(t.game.state().station_tile, Some(edges[keep].0));
}

#[test]
fn random_track_says_which_exit_was_drawn_the_moment_it_is_drawn() {
    let mut seen = std::collections::BTreeSet::new();
    for seed in 0..12 {
        let mut t = Table::with_seed(seed);
        t.start();
        t.lay(TrackKind::Straight, 1, Lay::Straight);
        t.lay(TrackKind::Random, 1, Lay::Straight);
        let rid = t.id_of(TrackKind::Random);
        // No hint before the train enters it (the thesis's rule): nothing said yet.
        let mut drawn = None;
        for _ in 0..60 * 20 {
            let st = t.game.state();
            assert_eq!(st.random_draw, None, "seed {seed}: said before the draw");
            assert_eq!(host_game::render::random_exit_line(st), None);
            let ev = t.step();
            if let Some(e) = ev.iter().find_map(|e| match e {
                Event::RandomExit { piece, exit } => Some((*piece, *exit)),
                _ => None,
            }) {
                drawn = Some(e);
                break;
            }
        }
        let (piece, exit) = drawn.expect("the train entered the random track");
        assert_eq!(piece, key(rid, 1));
        seen.insert(exit);
        // Said on the very tick of the draw, naming the exit drawn.
        let st = t.game.state();
        let d = st.random_draw.expect("the draw is in the state");
        assert_eq!((d.piece, d.exit, d.age_s), (piece, exit, 0.0));
        let words = match exit {
            Exit::Left => "left",
            Exit::Straight => "straight on",
            Exit::Right => "right",
        };
        assert_eq!(
            host_game::render::random_exit_line(st).as_deref(),
            Some(format!("random track: {words}").as_str())
        );
        // Still said a second later (unless the game ended), gone after RANDOM_DRAW_SHOW_S.
        t.run(1.0);
        if t.game.state().phase == Phase::Running {
            assert!(t.game.state().random_draw.is_some(), "seed {seed}");
        }
        t.run(host_game::game::RANDOM_DRAW_SHOW_S);
        assert_eq!(t.game.state().random_draw, None);
    }
    assert_eq!(seen.len(), 3, "{seen:?}");
}
