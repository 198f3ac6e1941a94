//! One black-box game, or a soak of many: the table, the player, the virtual box (the real
//! daemon: tracker, wire, writer) on loopback TCP, the host's link, the session and the game.
//!
//! The box runs stepped: one rendered and tracked frame per step, and two ticks of the
//! game's fixed 1/60 s step per frame, so a game's outcome depends on its seed alone, not
//! on the machine's speed. A soak paces the steps to 30 fps in wall time.

use std::time::{Duration, Instant};

use host_game::game::{Event, GameConfig, GameState, NextConnection, Phase};
use host_game::link::{Link, LinkConfig, LinkState};
use host_game::session::Session;
use host_game::table::Applied;
use trax_demo::player::BoardFrame;
use trax_demo::vbox::{Pacing, VirtualBox};
use trax_wire::Msg;

use super::judge::{classify, Class, Evidence, Verdict};
use super::script::{Deliberate, Faults, Script};
use super::table::{build, GameSpec};
use super::watch::{BoxFault, BoxWatch, Injection, Injector};

/// Camera frames per second, as the webcam delivers them.
pub const FPS: f64 = 30.0;
/// Game ticks per camera frame (the game's 1/60 s step at 30 fps).
const TICKS_PER_FRAME: u32 = 2;
/// A game whose board is not found within this time (s) ends as the program's fault.
const BOARD_WAIT_S: f64 = 20.0;
/// A game that does not start within this time (s) ends as the program's fault.
const START_WAIT_S: f64 = 45.0;
/// How long to wait for one frame's packet before calling the box stuck.
const FRAME_TIMEOUT: Duration = Duration::from_secs(20);

/// How games are played.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunOptions {
    /// The player's faults.
    pub faults: Faults,
    /// A game that has not ended after this many frames is stopped and counted as the
    /// program's (it never ended, or never started).
    pub max_frames: u64,
    /// Print what the player does and how the game ends, one line each, to stderr.
    pub verbose: bool,
    /// A box fault put into the stream on purpose (the negative controls); None plays the
    /// box as it is.
    pub inject: Option<Injection>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            faults: Faults::default(),
            max_frames: (FPS * 240.0) as u64,
            verbose: false,
            inject: None,
        }
    }
}

/// How one game went.
#[derive(Clone, Debug, PartialEq)]
pub struct GameOutcome {
    /// The game's seed.
    pub seed: u64,
    /// Lighting scenario name.
    pub scenario: &'static str,
    /// Camera height (mm) and tilt (degrees) as played.
    pub camera: [f64; 2],
    /// The classification.
    pub verdict: Verdict,
    /// The game's own name for the ending ("no track ahead", "tag lost", ...).
    pub game_ending: &'static str,
    /// Final score.
    pub score: u32,
    /// Pieces the train crossed.
    pub pieces_crossed: u32,
    /// Camera frames from the first one to the ending.
    pub frames: u64,
    /// The fault the script made on purpose, if it did.
    pub deliberate: Option<Deliberate>,
    /// Wall time the game took (s).
    pub wall_s: f64,
    /// What the judge saw the box get wrong during the game, each with its frame.
    pub box_faults: Vec<BoxFault>,
    /// Whether an injected fault was at work by the ending.
    pub injected: bool,
}

/// The whole chain for one table.
struct Rig {
    // The link closes before the box goes, so the box never writes to a closed connection.
    link: Link,
    vb: VirtualBox,
    session: Session,
    script: Script,
    frames: u64,
    last_state: Option<GameState>,
    last_conn: Option<NextConnection>,
    verbose: bool,
    seed: u64,
    /// The box's last Board message.
    board: Option<trax_wire::Board>,
    /// With `verbose`: the box's reports (ID, track, state) of the last frames.
    history: std::collections::VecDeque<Vec<(u16, u16, host_game::game::TagState)>>,
    /// The box's reports against the truth.
    watch: BoxWatch,
    /// A fault put into the stream on purpose.
    injector: Option<Injector>,
}

/// The box's board frame in true table coordinates: its board corners through its
/// camera-from-board pose and the simulator's true camera placement (`None` when its upper
/// corners coincide, which the box never sends).
fn box_frame(b: &trax_wire::Board, placement: &trax_sim::CameraPlacement) -> Option<BoardFrame> {
    let r = trax_model::rotation::matrix_from_rotvec(b.camera_from_board.rotvec_rad());
    let t = b.camera_from_board.t_mm();
    let w = placement.world_from_camera();
    let c = placement.center();
    let to_table = |corner: [i32; 2]| {
        let p = trax_model::board::from_tenth_mm(corner);
        let cam = trax_model::board::board_to_camera(&r, t, [p[0], p[1], 0.0]).map(f64::from);
        let x = w[0][0] * cam[0] + w[0][1] * cam[1] + w[0][2] * cam[2] + c[0];
        let y = w[1][0] * cam[0] + w[1][1] * cam[1] + w[1][2] * cam[2] + c[1];
        [x, y]
    };
    BoardFrame::from_tags(to_table(b.corners[0]), to_table(b.corners[1]))
}

/// One game ending seen during a frame.
struct Ended {
    verdict: Verdict,
    game_ending: &'static str,
    score: u32,
    pieces_crossed: u32,
}

/// What one frame cost.
#[derive(Clone, Copy, Debug, Default)]
struct FrameCost {
    /// From letting the frame through to its packet at the host (us): render, track, wire, TCP.
    round_trip_us: u64,
    /// The tracker's processing time the frame reported (us).
    processing_us: u32,
}

impl Rig {
    fn new(
        spec: &GameSpec,
        faults: Faults,
        verbose: bool,
        inject: Option<Injection>,
    ) -> Result<Rig, String> {
        let table = build(spec)?;
        let script = Script::new(&table, spec.seed, faults);
        let vb = VirtualBox::start(table.scene.clone(), spec.seed, Pacing::Stepped)?;
        let link = Link::open(
            vb.endpoint(),
            LinkConfig {
                log_rejections: false,
                ..LinkConfig::default()
            },
        )
        .map_err(|e| format!("cannot connect to the virtual box at {}: {e}", vb.addr()))?;
        let deadline = Instant::now() + Duration::from_secs(5);
        while link.state() == LinkState::Reconnecting {
            if Instant::now() > deadline {
                return Err("the virtual box's link did not connect within 5 s".into());
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let cfg = GameConfig {
            seed: spec.seed,
            ..GameConfig::default()
        }
        .with_profile(&board_config::Profile::default())
        .map_err(|e| format!("game configuration: {e}"))?;
        let session = Session::new(cfg).map_err(|e| format!("game configuration: {e}"))?;
        Ok(Rig {
            vb,
            link,
            session,
            script,
            frames: 0,
            last_state: None,
            last_conn: None,
            verbose,
            seed: spec.seed,
            history: std::collections::VecDeque::new(),
            board: None,
            watch: BoxWatch::default(),
            injector: inject.map(Injector::new),
        })
    }

    /// One camera frame through the chain; the endings it brought, judged.
    fn frame(&mut self) -> Result<(Vec<Ended>, FrameCost), String> {
        let t0 = Instant::now();
        if !self.vb.step() {
            return Err(format!(
                "the virtual box stopped: {}",
                self.vb.error().unwrap_or_default()
            ));
        }
        let mut cost = FrameCost::default();
        let deadline = t0 + FRAME_TIMEOUT;
        loop {
            let Some(mut msg) = self.link.recv_timeout(Duration::from_millis(200)) else {
                if Instant::now() > deadline {
                    return Err(format!(
                        "no frame from the virtual box for {} s: {}",
                        FRAME_TIMEOUT.as_secs(),
                        self.vb.error().unwrap_or_else(|| "it may be stuck".into())
                    ));
                }
                continue;
            };
            if let Msg::Frame(f) = &mut msg {
                cost.processing_us = f.processing_us;
                if let Some(inj) = &self.injector {
                    inj.apply(f);
                }
            }
            if self.session.take(&msg) == Applied::Frame {
                break;
            }
        }
        cost.round_trip_us = t0.elapsed().as_micros() as u64;
        if let Some(b) = self.session.table().board().copied() {
            if self.board != Some(b) {
                self.board = Some(b);
                let shared = self.vb.scene();
                let scene = shared.lock().unwrap_or_else(|p| p.into_inner());
                if let Some(frame) = box_frame(&b, &scene.placement) {
                    self.script.set_frame(frame);
                }
            }
        }
        if self.verbose {
            let tags = self.session.table().tags();
            self.history
                .push_back(tags.iter().map(|t| (t.id, t.track, t.state)).collect());
            if self.history.len() > 200 {
                self.history.pop_front();
            }
        }
        self.frames += 1;
        {
            let shared = self.vb.scene();
            let scene = shared.lock().unwrap_or_else(|p| p.into_inner());
            self.watch.observe(
                self.frames,
                self.session.table().tags(),
                &scene,
                &self.script,
                self.session.game().state(),
            );
        }
        // BLACKBOX_TRACE=ID,ID,...: one line a frame and ID on stderr: every card of that ID
        // as it really lies (scene index, table mm and degrees, lifted mm, moving, cover of
        // its centre and outline points, settled) and every track the box reported of it
        // (track, state, its pose in table mm through the box's board frame, remembered,
        // cover). A diagnostic: the game plays the same.
        if let Ok(ids) = std::env::var("BLACKBOX_TRACE") {
            let shared = self.vb.scene();
            let scene = shared.lock().unwrap_or_else(|p| p.into_inner());
            let frame = self.script.frame();
            for id in ids.split(',').filter_map(|s| s.parse::<u16>().ok()) {
                let truth: Vec<String> = scene
                    .tags
                    .iter()
                    .enumerate()
                    .filter(|(_, t)| t.id == id)
                    .map(|(i, t)| {
                        format!(
                            "[{i} ({:.1},{:.1},{:.1}) lift {:.0} mv {} cov {:?} st {}]",
                            t.x_mm,
                            t.y_mm,
                            t.theta_deg,
                            t.lift_mm,
                            self.script.moving(i) as u8,
                            super::script::outline_hidden(&scene, i),
                            self.script.settled(i) as u8
                        )
                    })
                    .collect();
                let reps: Vec<String> = self
                    .session
                    .table()
                    .tags()
                    .iter()
                    .filter(|t| t.id == id)
                    .map(|t| {
                        let at = t.planar.map(|[x, y, th]| {
                            let p = frame.to_table(host_game::game::Vec2::new(x, y));
                            (p[0], p[1], frame.to_table_deg(th))
                        });
                        format!(
                            "<{} {:?} {:?} rem {} cov {:?}>",
                            t.track,
                            t.state,
                            at.map(|a| format!("({:.1},{:.1},{:.1})", a.0, a.1, a.2)),
                            t.remembered as u8,
                            t.cover
                        )
                    })
                    .collect();
                eprintln!(
                    "TRACE f{} id {id}: truth {} box {}",
                    self.frames,
                    truth.join(" "),
                    reps.join(" ")
                );
            }
        }
        if let Some((dir, a, b)) = dump_range() {
            if (a..=b).contains(&self.frames) {
                let shared = self.vb.scene();
                let scene = shared.lock().unwrap_or_else(|p| p.into_inner());
                let noise = self.seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ self.frames;
                let path = format!("{dir}/game-{}-{:04}.pgm", self.seed, self.frames);
                if write_pgm(&scene, noise, &path) && self.frames == a {
                    let m = scene.camera.model();
                    let d = m.dist;
                    let _ = std::fs::write(
                        format!("{dir}/camera.txt"),
                        format!(
                            "{} {} {} {} {} {} {} {} {} {}",
                            m.fx,
                            m.fy,
                            m.cx,
                            m.cy,
                            d[0],
                            d[1],
                            d[2],
                            d[3],
                            d[4],
                            scene.tags[0].size_mm
                        ),
                    );
                }
            }
        }
        let mut ended = Vec::new();
        for _ in 0..TICKS_PER_FRAME {
            let state = self.session.game().state();
            if matches!(state.phase, Phase::Station { .. } | Phase::Running) {
                if state.next_connection.is_some() {
                    self.last_conn = state.next_connection;
                }
                self.last_state = Some(state.clone());
            }
            let endings: Vec<_> = self
                .session
                .tick(LinkState::Connected)
                .iter()
                .filter_map(|e| match e {
                    Event::GameOver { ending } => Some(*ending),
                    _ => None,
                })
                .collect();
            for ending in endings {
                let Some(last) = self.last_state.take() else {
                    continue;
                };
                let shared = self.vb.scene();
                let scene = shared.lock().unwrap_or_else(|p| p.into_inner());
                let cfg = self.session.game().config();
                let in_hand: Vec<host_game::game::TagKey> = self
                    .session
                    .table()
                    .tags()
                    .iter()
                    .filter(|t| t.state == host_game::game::TagState::InHand)
                    .map(|t| host_game::game::TagKey {
                        id: t.id,
                        track: t.track,
                    })
                    .collect();
                let verdict = classify(&Evidence {
                    ending: &ending,
                    last: &last,
                    last_conn: self.last_conn.take(),
                    scene: &scene,
                    script: &self.script,
                    cfg,
                    watch: &self.watch,
                    in_hand: &in_hand,
                });
                let game_ending = host_game::render::ending_label(&ending.cause);
                if self.verbose {
                    if let host_game::game::EndCause::TagLost {
                        piece: host_game::game::PieceId::Tag(k),
                    } = ending.cause
                    {
                        let seen: Vec<String> = self
                            .history
                            .iter()
                            .map(|f| {
                                f.iter()
                                    .filter(|t| t.0 == k.id)
                                    .map(|t| format!("{}:{:?}", t.1, t.2))
                                    .collect::<Vec<_>>()
                                    .join(",")
                            })
                            .collect();
                        eprintln!(
                            "game {}: box reports of tag {} (last frames): {seen:?}",
                            self.seed, k.id
                        );
                    }
                    if let Some(last) = self.history.back() {
                        eprintln!(
                            "game {}: the box's last report (id, track, state): {last:?}",
                            self.seed
                        );
                    }
                    let truth: Vec<String> = scene
                        .tags
                        .iter()
                        .map(|t| {
                            format!(
                                "{} at ({:.0}, {:.0}) {:.0} deg",
                                t.id, t.x_mm, t.y_mm, t.theta_deg
                            )
                        })
                        .collect();
                    eprintln!("game {}: on the table: {truth:?}", self.seed);
                    // The game's own view, in the same table mm, to set beside the truth.
                    let frame = self.script.frame();
                    let pieces: Vec<String> = last
                        .pieces
                        .iter()
                        .map(|p| {
                            let at = frame.to_table(p.pose.pos);
                            format!(
                                "{:?} {:?} at ({:.0}, {:.0}) {:.0} deg {:?}",
                                p.id,
                                p.kind,
                                at[0],
                                at[1],
                                frame.to_table_deg(p.pose.theta_deg),
                                p.presence
                            )
                        })
                        .collect();
                    eprintln!(
                        "game {}: the game's pieces: {pieces:?}; train {:?}; route ahead {:?}",
                        self.seed, last.train, last.route_ahead
                    );
                    let mut counts = std::collections::BTreeMap::new();
                    for f in &self.history {
                        for t in f {
                            *counts
                                .entry((t.0, t.1, format!("{:?}", t.2)))
                                .or_insert(0u32) += 1;
                        }
                    }
                    eprintln!(
                        "game {}: reports (id, track, state) in the last {} frames: {counts:?}",
                        self.seed,
                        self.history.len()
                    );
                    if let Ok(dir) = std::env::var("BLACKBOX_DUMP") {
                        let path = format!("{dir}/game-{}.pgm", self.seed);
                        if write_pgm(&scene, self.seed, &path) {
                            eprintln!("game {}: last frame in {path}", self.seed);
                        }
                    }
                    eprintln!(
                        "game {}: {} after {} pieces, score {} ({:?}): {} ({})",
                        self.seed,
                        game_ending,
                        ending.pieces_crossed,
                        ending.score,
                        ending.cause,
                        verdict.class.name(),
                        verdict.cause
                    );
                }
                ended.push(Ended {
                    verdict,
                    game_ending,
                    score: ending.score,
                    pieces_crossed: ending.pieces_crossed,
                });
            }
        }
        {
            let shared = self.vb.scene();
            let mut scene = shared.lock().unwrap_or_else(|p| p.into_inner());
            self.script
                .update(self.session.game().state(), &mut scene, 1.0 / FPS);
        }
        if let Some(inj) = &mut self.injector {
            inj.after_player(
                self.session.game().state(),
                &self.script,
                self.session.table().tags(),
            );
        }
        if self.verbose {
            for n in self.script.drain_notes() {
                eprintln!("game {} frame {}: {n}", self.seed, self.frames);
            }
        }
        Ok((ended, cost))
    }
}

/// Renders `scene` with sensor noise `seed` and writes it to `path` as a PGM; false when
/// either fails (a diagnostic: the game goes on).
fn write_pgm(scene: &trax_sim::Scene, seed: u64, path: &str) -> bool {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let Ok(mut r) = trax_sim::Renderer::new(w, h) else {
        return false;
    };
    if r.render(scene, seed).is_err() {
        return false;
    }
    let mut out = format!("P5 {w} {h} 255\n").into_bytes();
    out.extend_from_slice(r.pixels());
    std::fs::write(path, out).is_ok()
}

/// `BLACKBOX_FRAMES=DIR:FROM-TO`: frames FROM..=TO of each game are written to DIR (PGM),
/// for looking at what the box saw.
fn dump_range() -> Option<(String, u64, u64)> {
    let v = std::env::var("BLACKBOX_FRAMES").ok()?;
    let (dir, range) = v.rsplit_once(':')?;
    let (a, b) = range.split_once('-')?;
    Some((dir.to_string(), a.parse().ok()?, b.parse().ok()?))
}

/// Plays game `spec` to its first ending and judges it.
pub fn run_game(spec: &GameSpec, opts: &RunOptions) -> Result<GameOutcome, String> {
    let start = Instant::now();
    let mut rig = Rig::new(spec, opts.faults, opts.verbose, opts.inject)?;
    let camera = {
        let s = rig.vb.scene();
        let s = s.lock().unwrap_or_else(|p| p.into_inner());
        [s.placement.height_mm, s.placement.tilt_deg]
    };
    let outcome = |rig: &Rig, verdict: Verdict, game_ending, score, pieces_crossed| GameOutcome {
        seed: spec.seed,
        scenario: spec.scenario.name(),
        camera,
        verdict,
        game_ending,
        score,
        pieces_crossed,
        frames: rig.frames,
        deliberate: rig.script.deliberate(),
        wall_s: start.elapsed().as_secs_f64(),
        box_faults: rig.watch.faults().to_vec(),
        injected: rig.injector.as_ref().is_some_and(Injector::active),
    };
    while rig.frames < opts.max_frames {
        // A box that never finds the board, or a game that never starts, ends the game early.
        let waited_s = rig.frames as f64 / FPS;
        match rig.session.game().state().phase {
            Phase::WaitingForBoard if waited_s > BOARD_WAIT_S => break,
            Phase::WaitingForStart { .. } if waited_s > START_WAIT_S => break,
            _ => {}
        }
        let (ended, _) = rig.frame()?;
        if let Some(e) = ended.into_iter().next() {
            return Ok(outcome(
                &rig,
                e.verdict,
                e.game_ending,
                e.score,
                e.pieces_crossed,
            ));
        }
    }
    let state = rig.session.game().state();
    if opts.verbose {
        eprintln!(
            "game {}: ended in {:?}, board error {:?}; the box's last report: {:?}",
            spec.seed,
            state.phase,
            state.board_error,
            rig.history.back()
        );
    }
    let cause = match state.phase {
        Phase::WaitingForBoard => "board never found",
        Phase::WaitingForStart { .. } => "game never started",
        _ => "game never ended",
    };
    let (score, crossed) = (state.score, state.pieces_crossed);
    Ok(outcome(
        &rig,
        Verdict {
            class: Class::Program,
            cause: cause.into(),
        },
        "none",
        score,
        crossed,
    ))
}

/// One minute of a soak.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoakMinute {
    /// Minute number from 1.
    pub minute: u32,
    /// Resident set size at its end (KiB).
    pub rss_kib: u64,
    /// Mean frame round trip (let through -> packet at the host), ms.
    pub round_trip_mean_ms: f64,
    /// 99th percentile of the round trip, ms.
    pub round_trip_p99_ms: f64,
    /// Worst round trip, ms.
    pub round_trip_max_ms: f64,
    /// Mean tracker processing time the frames reported, ms.
    pub processing_mean_ms: f64,
    /// Games ended so far.
    pub games: u32,
}

/// What a soak measured.
#[derive(Clone, Debug, PartialEq)]
pub struct SoakReport {
    /// Per minute.
    pub minutes: Vec<SoakMinute>,
    /// Every ending, judged.
    pub endings: Vec<(Verdict, u32)>,
    /// Frames played.
    pub frames: u64,
}

/// Plays `minutes` minutes at 30 fps in wall time on one table, game after game (the
/// player starts a new one after each ending), and measures memory and latency per minute.
/// `progress` is called after each minute; `verbose` prints the player's actions and each
/// ending's evidence to stderr, as for a game.
pub fn soak(
    spec: &GameSpec,
    minutes: u32,
    faults: Faults,
    verbose: bool,
    mut progress: impl FnMut(&SoakMinute),
) -> Result<SoakReport, String> {
    let mut rig = Rig::new(spec, faults, verbose, None)?;
    let per_minute = (FPS * 60.0) as u64;
    let frame_period = Duration::from_secs_f64(1.0 / FPS);
    let start = Instant::now();
    let mut report = SoakReport {
        minutes: Vec::new(),
        endings: Vec::new(),
        frames: 0,
    };
    for minute in 1..=minutes {
        let mut trips = Vec::with_capacity(per_minute as usize);
        let mut processing = 0u64;
        for _ in 0..per_minute {
            let (ended, cost) = rig.frame()?;
            for e in ended {
                report.endings.push((e.verdict, e.score));
            }
            trips.push(cost.round_trip_us);
            processing += u64::from(cost.processing_us);
            report.frames += 1;
            let due = frame_period * report.frames as u32;
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        trips.sort_unstable();
        let n = trips.len().max(1);
        let m = SoakMinute {
            minute,
            rss_kib: rss_kib().unwrap_or(0),
            round_trip_mean_ms: trips.iter().sum::<u64>() as f64 / n as f64 / 1000.0,
            round_trip_p99_ms: trips.get(n * 99 / 100).copied().unwrap_or(0) as f64 / 1000.0,
            round_trip_max_ms: trips.last().copied().unwrap_or(0) as f64 / 1000.0,
            processing_mean_ms: processing as f64 / n as f64 / 1000.0,
            games: report.endings.len() as u32,
        };
        progress(&m);
        report.minutes.push(m);
    }
    Ok(report)
}

/// This process's resident set size (KiB), from /proc/self/status.
pub fn rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}
