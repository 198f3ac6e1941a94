//! End to end over TCP on loopback: the box as `traxbox run --source sim --sink
//! tcp:127.0.0.1:0` runs it, the game as `trax-game --port tcp:127.0.0.1:PORT --headless
//! --record-stream FILE` runs it (the same library calls, in threads), with a proxy between
//! them that plays the Wi-Fi.
//!
//! The game plays; the Wi-Fi drops without a word (the proxy stops forwarding but keeps both
//! sockets open), so the game calls the box not responding, and after the link's silence
//! limit the host connects again: the box takes that connection over from the dead one
//! (closing it) and the game goes on. Then the box restarts on the same port: the game shows
//! it disconnected and reconnects once more. The recording of it all reads back as
//! `trax-game --replay FILE` reads it. Every wait has a deadline; nothing can hang.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use host_game::app::{self, App, Driver, RunArgs};
use host_game::game::{GameState, LinkState as GameLink, Phase};
use host_game::link::{self, Endpoint, Link, LinkConfig, Pacing};
use host_game::session::{Session, Summary};
use trax_tests::e2e::board_error_mm;
use trax_tracker::source::FrameSource;
use traxbox::daemon::{Daemon, Options};
use traxbox::source::AnySource;
use traxbox::spec::{SinkSpec, SourceSpec};

/// How long the game runs in all (s of wall time); the phases below fit in it with room.
const GAME_SECONDS: f64 = 30.0;

/// The box in a thread, opened as `traxbox run --source sim --sink SINK` opens it.
struct SimBox {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<u64, String>>>,
}

impl SimBox {
    fn start(sink: &str) -> SimBox {
        let mut profile = board_config::Profile::default();
        let sink: SinkSpec = sink.parse().expect("a tcp sink spec");
        let mut src = AnySource::open(&SourceSpec::Sim(None), &profile.camera).expect("the sim");
        src.calibrate(&mut profile.camera);
        let link = traxbox::sink::open(&sink, profile.link.baud).expect("the box listens");
        let addr = link.tcp.as_ref().expect("a TCP sink").local_addr();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = std::thread::spawn(move || {
            let size = src.size();
            let mut daemon =
                Daemon::new(&profile, size, link, Options::default()).map_err(|e| e.to_string())?;
            let run = daemon.run(&mut src, None, &flag);
            let frames = daemon.frames().0;
            daemon.finish();
            run.map_err(|e| e.to_string())?;
            Ok(frames)
        });
        SimBox {
            addr,
            stop,
            thread: Some(thread),
        }
    }

    /// Stops the loop (within a frame) and returns the frames it tracked.
    fn stop(mut self) -> u64 {
        self.stop.store(true, Ordering::Relaxed);
        let t = self.thread.take().expect("running");
        t.join().expect("the box thread").expect("the box ran")
    }
}

impl Drop for SimBox {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The Wi-Fi between game and box: forwards both ways until [`Proxy::cut`], after which the
/// connections of that moment carry nothing more but stay open (no FIN, no reset), as when
/// a radio link drops. Connections made after the cut are forwarded again.
struct Proxy {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    /// One flag per connection so far: set, it carries nothing more.
    cut: Arc<Mutex<Vec<Arc<AtomicBool>>>>,
    /// Set when the box closed a connection that had been cut (it took another one over).
    box_closed_a_cut_one: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Proxy {
    fn start(upstream: SocketAddr) -> Proxy {
        let l = TcpListener::bind("127.0.0.1:0").expect("a loopback port");
        l.set_nonblocking(true).expect("non-blocking listener");
        let addr = l.local_addr().expect("its address");
        let stop = Arc::new(AtomicBool::new(false));
        let cut: Arc<Mutex<Vec<Arc<AtomicBool>>>> = Arc::default();
        let closed = Arc::new(AtomicBool::new(false));
        let (s, c, k) = (Arc::clone(&stop), Arc::clone(&cut), Arc::clone(&closed));
        let thread = std::thread::spawn(move || {
            let mut pumps = Vec::new();
            while !s.load(Ordering::Relaxed) {
                let Ok((down, _)) = l.accept() else {
                    std::thread::sleep(Duration::from_millis(5));
                    continue;
                };
                let _ = down.set_nonblocking(false);
                // No box there (it is restarting): the host sees its connection end.
                let Ok(up) = TcpStream::connect_timeout(&upstream, Duration::from_secs(1)) else {
                    continue;
                };
                let dead = Arc::new(AtomicBool::new(false));
                c.lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .push(Arc::clone(&dead));
                for (from, to, watch_close) in [
                    (up.try_clone(), down.try_clone(), true),
                    (down.try_clone(), up.try_clone(), false),
                ] {
                    let (Ok(from), Ok(to)) = (from, to) else {
                        continue;
                    };
                    let (dead, stop, closed) = (Arc::clone(&dead), Arc::clone(&s), Arc::clone(&k));
                    pumps.push(std::thread::spawn(move || {
                        pump(from, to, &dead, &stop, watch_close.then_some(&*closed))
                    }));
                }
            }
            for p in pumps {
                let _ = p.join();
            }
        });
        Proxy {
            addr,
            stop,
            cut,
            box_closed_a_cut_one: closed,
            thread: Some(thread),
        }
    }

    /// The radio link drops: the connections of this moment carry nothing more.
    fn cut(&self) {
        for d in self.cut.lock().unwrap_or_else(|p| p.into_inner()).iter() {
            d.store(true, Ordering::Relaxed);
        }
    }
}

impl Drop for Proxy {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Copies `from` to `to` until either ends; once `dead`, reads are thrown away and nothing is
/// written or closed. With `closed`, the end of `from` after the cut is reported there.
fn pump(
    mut from: TcpStream,
    mut to: TcpStream,
    dead: &AtomicBool,
    stop: &AtomicBool,
    closed: Option<&AtomicBool>,
) {
    let _ = from.set_read_timeout(Some(Duration::from_millis(50)));
    let mut buf = [0u8; 4096];
    while !stop.load(Ordering::Relaxed) {
        match from.read(&mut buf) {
            Ok(0) => {
                if dead.load(Ordering::Relaxed) {
                    if let Some(c) = closed {
                        c.store(true, Ordering::Relaxed);
                    }
                    // Keep the host's side open and silent: the radio is still down for it.
                    while !stop.load(Ordering::Relaxed) {
                        std::thread::sleep(Duration::from_millis(20));
                    }
                    return;
                }
                let _ = to.shutdown(std::net::Shutdown::Both);
                return;
            }
            Ok(n) => {
                if !dead.load(Ordering::Relaxed) && to.write_all(&buf[..n]).is_err() {
                    return;
                }
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(_) => return,
        }
    }
}

/// One change in what the game showed: seconds since the start, the link as the game saw
/// it, and the phase.
type Shown = (f64, GameLink, &'static str);

/// What the game showed, tick by tick, changes only.
#[derive(Clone, Default)]
struct Watch {
    seen: Arc<Mutex<Vec<Shown>>>,
    start: Option<Instant>,
}

fn phase_name(p: &Phase) -> &'static str {
    match p {
        Phase::Station { .. } | Phase::Running => "playing",
        Phase::Over { .. } => "over",
        _ => "waiting",
    }
}

impl Driver for Watch {
    fn advance(&mut self, state: &GameState, _dt_s: f64) {
        let t = self.start.get_or_insert_with(Instant::now).elapsed();
        let now = (state.link, phase_name(&state.phase));
        let mut seen = self.seen.lock().unwrap_or_else(|p| p.into_inner());
        if seen.last().map(|&(_, l, p)| (l, p)) != Some(now) {
            seen.push((t.as_secs_f64(), now.0, now.1));
        }
    }
}

impl Watch {
    /// Waits (at most `limit`) until the game shows `link` (and `phase`, if given) after
    /// `from` changes; returns the index of that change.
    fn until(&self, from: usize, link: GameLink, phase: Option<&str>, limit: Duration) -> usize {
        let deadline = Instant::now() + limit;
        loop {
            {
                let seen = self.seen.lock().unwrap_or_else(|p| p.into_inner());
                if let Some(k) = seen
                    .iter()
                    .enumerate()
                    .skip(from)
                    .find(|(_, &(_, l, p))| l == link && phase.is_none_or(|want| want == p))
                    .map(|(k, _)| k)
                {
                    return k;
                }
                assert!(
                    Instant::now() < deadline,
                    "the game never showed {link:?} {phase:?} within {limit:?}: {:?}",
                    *seen
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// What the game played: its summary and the last Board it had.
struct Played {
    summary: Summary,
    board: Option<trax_wire::Board>,
}

/// The game as `trax-game --port PORT --headless --seconds N --seed 7 --record-stream FILE`
/// runs it, in a thread.
fn play(port: String, record_stream: PathBuf, watch: Watch) -> JoinHandle<Result<Played, String>> {
    std::thread::spawn(move || {
        let args = RunArgs {
            seconds: Some(GAME_SECONDS),
            headless: true,
            seed: Some(7),
            record_stream: Some(record_stream),
            ..RunArgs::default()
        };
        let (profile, cfg) = app::game_config(None, 7).map_err(|e| e.to_string())?;
        let endpoint =
            Endpoint::from_port(&port, profile.link.sink_baud()).map_err(|e| e.to_string())?;
        let name = endpoint.name();
        let session = Session::new(cfg).map_err(|e| e.to_string())?;
        let mut app = App::new("trax-game", session, &args).map_err(|e| e.to_string())?;
        let link = Link::open(
            endpoint,
            LinkConfig {
                record_to: args.record_stream.clone(),
                preview: args.preview_request(),
                ..LinkConfig::default()
            },
        )
        .map_err(|e| e.to_string())?;
        let mut watch = watch;
        app.run_live(&link, &name, &mut watch, false)
            .map_err(|e| e.to_string())?;
        let mut summary = app.session().summary().clone();
        summary.link = Some(link.counters());
        Ok(Played {
            summary,
            board: app.session().table().board().copied(),
        })
    })
}

#[test]
fn a_game_over_tcp_survives_a_dropped_wifi_and_a_box_restart_and_replays() {
    let dir = std::env::temp_dir().join(format!("trax-tcp-link-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a temp dir");
    let stream = dir.join("game.trxrec");

    let first_box = SimBox::start("tcp:127.0.0.1:0");
    let box_addr = first_box.addr;
    assert_eq!(box_addr.ip().to_string(), "127.0.0.1");
    assert_ne!(box_addr.port(), 0, "port 0 takes a free port");
    let wifi = Proxy::start(box_addr);
    let watch = Watch::default();
    let game = play(format!("tcp:{}", wifi.addr), stream.clone(), watch.clone());

    // The game finds the board, the start tag stays in view for its hold, and a game runs.
    let k = watch.until(
        0,
        GameLink::Connected,
        Some("playing"),
        Duration::from_secs(60),
    );

    // The Wi-Fi drops without a word: the game says the box is not responding; after the
    // link's silence limit the host connects again (so quickly here that the game may not
    // tick while it is disconnected) and the box takes that connection over from the dead
    // one, which it closes.
    wifi.cut();
    let k = watch.until(k, GameLink::Stale, None, Duration::from_secs(10));
    let k = watch.until(k, GameLink::Connected, None, Duration::from_secs(15));
    let deadline = Instant::now() + Duration::from_secs(10);
    while !wifi.box_closed_a_cut_one.load(Ordering::Relaxed) {
        assert!(
            Instant::now() < deadline,
            "the box did not close the dead connection when the host came back"
        );
        std::thread::sleep(Duration::from_millis(20));
    }

    // The box restarts on the same port: the game sees it go and come back.
    std::thread::sleep(Duration::from_secs(2));
    let frames_first = first_box.stop();
    let k = watch.until(k, GameLink::Disconnected, None, Duration::from_secs(10));
    let second_box = SimBox::start(&format!("tcp:127.0.0.1:{}", box_addr.port()));
    assert_eq!(
        second_box.addr, box_addr,
        "the restarted box listens where it did"
    );
    watch.until(k, GameLink::Connected, None, Duration::from_secs(15));
    let connected_at = Instant::now();

    let played = game
        .join()
        .expect("the game thread")
        .expect("the game ran to its end");
    assert!(
        connected_at.elapsed() > Duration::from_secs(1),
        "the game ended too soon after the box came back: raise GAME_SECONDS"
    );
    let frames_second = second_box.stop();
    drop(wifi);
    let seen = watch.seen.lock().unwrap_or_else(|p| p.into_inner()).clone();
    println!("the game showed: {seen:?}");
    println!("box frames: {frames_first} then {frames_second}");

    let s = &played.summary;
    let counters = s.link.expect("link counters");
    println!(
        "{} frames, {} games, reconnects {}, rejected {}",
        s.frames,
        s.games_started,
        counters.reconnects,
        counters.rejected()
    );
    assert!(s.board_seen, "the Board came over TCP");
    let board = played.board.expect("a Board");
    assert!(
        board_error_mm(&board) < 2.0,
        "board corners {:?}",
        board.corners
    );
    assert!(s.games_started >= 1, "no game started");
    println!("games: {:?}", s.games);
    // Once for the Wi-Fi, at least once for the box's restart (the proxy takes the host's
    // connection while the box is down and ends it, so there may be a few).
    assert!(counters.reconnects >= 2, "{counters:?}");
    assert!(counters.reconnects <= 12, "the link spun: {counters:?}");
    assert!(s.frames >= 300, "only {} frames reached the game", s.frames);
    assert!(
        s.previews.complete >= 1,
        "previews asked over TCP: {:?}",
        s.previews
    );

    // The recording reads back: `trax-game --replay FILE --link-stats` ...
    let stats = link::link_stats(&stream).expect("the recording reads");
    println!("replay: {stats:?}");
    assert_eq!(stats.format, host_game::link::StreamKind::Recording);
    assert!(
        stats.frames_ok >= s.frames,
        "{stats:?} vs {} frames",
        s.frames
    );
    // Only a packet cut by a reconnection may be lost.
    assert!(stats.rejected <= 3, "{stats:?}");
    // ... and `trax-game --replay FILE` plays the same frames and board.
    let replay = Link::open(
        Endpoint::Replay {
            path: stream.clone(),
            pacing: Pacing::Fast,
        },
        LinkConfig::default(),
    )
    .expect("the replay opens");
    let mut session =
        Session::new(app::game_config(None, 7).expect("config").1).expect("a session");
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        assert!(
            Instant::now() < deadline,
            "the replay did not end within 30 s"
        );
        let Some(m) = replay.recv_timeout(Duration::from_millis(100)) else {
            if replay.state() == link::LinkState::Ended {
                break;
            }
            continue;
        };
        if session.take(&m) == host_game::table::Applied::Frame {
            session.tick(link::LinkState::Connected);
        }
    }
    let replayed = session.summary().frames;
    assert!(
        replayed >= s.frames && replayed <= stats.frames_ok,
        "replayed {replayed} frames; live {}, recorded {}",
        s.frames,
        stats.frames_ok
    );
    // The replay's last Board may be one the game did not poll before it ended.
    let replayed_board = session
        .table()
        .board()
        .copied()
        .expect("a Board in the replay");
    assert!(
        board_error_mm(&replayed_board) < 2.0,
        "replayed board corners {:?}",
        replayed_board.corners
    );
    let _ = std::fs::remove_dir_all(&dir);
}
