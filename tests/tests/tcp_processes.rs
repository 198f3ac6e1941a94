//! The two real programs on loopback TCP, as players run them on their own PCs (issue 31):
//!
//! ```text
//! traxbox run --source sim --sink tcp:127.0.0.1:0
//! trax-game --port tcp:127.0.0.1:PORT --headless --seconds N --record DIR --record-stream FILE
//! ```
//!
//! The box says which port it took; the game connects, finds the board and starts a game
//! (the start hold is shortened to 1 s by a profile, as a player's profile can shorten it);
//! the box is killed and started again on the same port; the game reconnects by itself,
//! gets a fresh Hello and frames again, and ends after its seconds with a summary; then
//! `trax-game --replay FILE` reads the whole recording. `tcp_link.rs` plays the same story
//! in one process (with a Wi-Fi drop); this one checks the binaries, their flags and their
//! output. Every wait has a deadline, and every child is killed however the test ends.
//!
//! Cargo builds binaries for the tests of their own package only, so this test looks for
//! `traxbox` and `trax-game` where `cargo test --workspace` (or `cargo build -p traxbox -p
//! host-game`) puts them, beside its own executable's directory, and refuses binaries older
//! than their sources (it reads cargo's `.d` file next to each).
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{self, Receiver};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime};

use host_game::link::recording::{Piece, ReplayReader};
use trax_tests::e2e::board_error_mm;
use trax_wire::{Decoder, Msg};

/// How long the game runs (wall-clock s); the phases below fit in it with room.
const HOST_SECONDS: f64 = 10.0;
/// Capture time (s) the first box streams to the game before it is killed: the board is
/// found and, with the 1 s start hold of [`PROFILE`], a game starts well within it.
const FIRST_BOX_S: f64 = 3.0;
/// Capture time (s) the restarted box streams to the game before the test lets it end.
const SECOND_BOX_S: f64 = 1.5;
/// The game's profile: the default roles and rules, with a start hold of 1 s instead of 5.
const PROFILE: &str = "[game]\nstart_hold_s = 1.0\n";

/// A child process with its stderr read line by line (and its stdout kept, if piped); killed
/// when dropped, so that no failure leaves it running. A panicking test prints its lines.
struct Proc {
    name: &'static str,
    child: Child,
    lines: Receiver<String>,
    seen: Vec<String>,
    stdout: Option<JoinHandle<String>>,
}

impl Proc {
    /// Starts `cmd` with no stdin and stderr piped; stdout is kept when `keep_stdout`.
    fn spawn(name: &'static str, cmd: &mut Command, keep_stdout: bool) -> Proc {
        cmd.stdin(Stdio::null()).stderr(Stdio::piped());
        cmd.stdout(if keep_stdout {
            Stdio::piped()
        } else {
            Stdio::null()
        });
        let mut child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name} ({cmd:?}): {e}"));
        let stderr = child.stderr.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let stdout = child.stdout.take().map(|mut out| {
            std::thread::spawn(move || {
                let mut s = String::new();
                let _ = out.read_to_string(&mut s);
                s
            })
        });
        Proc {
            name,
            child,
            lines,
            seen: Vec::new(),
            stdout,
        }
    }

    /// Moves the stderr lines that have arrived into `seen`.
    fn drain(&mut self) {
        while let Ok(l) = self.lines.try_recv() {
            self.seen.push(l);
        }
    }

    /// Waits (at most `limit`) for a stderr line containing `want`, after the `from`-th
    /// line; returns its index in [`Proc::seen`].
    fn line_after(&mut self, from: usize, want: &str, limit: Duration) -> usize {
        let deadline = Instant::now() + limit;
        loop {
            if let Some(k) = self.seen.iter().skip(from).position(|l| l.contains(want)) {
                return from + k;
            }
            let Some(left) = deadline.checked_duration_since(Instant::now()) else {
                break;
            };
            match self.lines.recv_timeout(left) {
                Ok(l) => self.seen.push(l),
                // Its stderr closed: it ended without saying it.
                Err(_) => break,
            }
        }
        panic!(
            "{} wrote no line with {want:?} within {limit:?}: {:#?}",
            self.name, self.seen
        );
    }

    /// Whether the process has ended.
    fn ended(&mut self) -> bool {
        self.child.try_wait().unwrap().is_some()
    }

    /// Waits (at most `limit`) for the process to end; its status and stdout.
    fn wait(&mut self, limit: Duration) -> (ExitStatus, String) {
        let deadline = Instant::now() + limit;
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            assert!(
                Instant::now() < deadline,
                "{} did not end within {limit:?}",
                self.name
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        // Its pipes close with it; the readers finish at once.
        let out = self
            .stdout
            .take()
            .map(|t| t.join().unwrap())
            .unwrap_or_default();
        let deadline = Instant::now() + Duration::from_secs(2);
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            match self.lines.recv_timeout(left) {
                Ok(l) => self.seen.push(l),
                Err(_) => break,
            }
        }
        (status, out)
    }

    /// Waits for a successful end; its stdout.
    fn succeed(&mut self, limit: Duration) -> String {
        let (status, out) = self.wait(limit);
        assert!(
            status.success(),
            "{} failed ({status}): {:#?}",
            self.name,
            self.seen
        );
        out
    }

    /// Kills the process at once (as a power cut or `kill -9` would) and reaps it.
    fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        self.drain();
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill();
        if std::thread::panicking() {
            eprintln!("--- {} stderr ---", self.name);
            for l in &self.seen {
                eprintln!("{l}");
            }
        }
    }
}

/// The cargo command that builds what `dir` (target/PROFILE) should hold.
fn build_command(dir: &Path) -> String {
    let profile = match dir.file_name().and_then(|n| n.to_str()) {
        Some("debug") | None => String::new(),
        Some("release") => " --release".into(),
        Some(p) => format!(" --profile {p}"),
    };
    format!("cargo build{profile} -p traxbox -p host-game")
}

/// The files cargo's dep-info `text` (`OUTPUT: DEP DEP ...`, spaces in paths escaped with
/// a backslash) says the output was built from.
fn dep_info_files(text: &str) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for line in text.lines().filter(|l| !l.starts_with('#')) {
        // The output's own path may hold a colon (C:\ on Windows): the list starts after
        // the first ": ".
        let Some((_, deps)) = line.split_once(": ") else {
            continue;
        };
        let mut cur = String::new();
        let mut chars = deps.chars().peekable();
        while let Some(c) = chars.next() {
            match c {
                '\\' if chars.peek() == Some(&' ') => {
                    cur.push(' ');
                    chars.next();
                }
                c if c.is_whitespace() => {
                    if !cur.is_empty() {
                        files.push(PathBuf::from(std::mem::take(&mut cur)));
                    }
                }
                c => cur.push(c),
            }
        }
        if !cur.is_empty() {
            files.push(PathBuf::from(cur));
        }
    }
    files
}

fn modified(p: &Path) -> Option<SystemTime> {
    std::fs::metadata(p).and_then(|m| m.modified()).ok()
}

/// The workspace binary `name`, from the directory cargo put this test's own package's
/// binaries in (target/PROFILE, the parent of the test executable's deps/); fails naming
/// the command that builds it when it is missing or older than one of its sources.
fn binary(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("the test runs from target/PROFILE/deps")
        .to_path_buf();
    let build = build_command(&dir);
    let path = dir.join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    let Some(built) = modified(&path) else {
        panic!(
            "{} is not built: run `{build}` first (`cargo test --workspace` builds it too)",
            path.display()
        );
    };
    if let Ok(deps) = std::fs::read_to_string(dir.join(format!("{name}.d"))) {
        if let Some(newer) = dep_info_files(&deps)
            .into_iter()
            .find(|f| modified(f).is_none_or(|t| t > built))
        {
            panic!(
                "{} is older than {} (its source): run `{build}` first",
                path.display(),
                newer.display()
            );
        }
    }
    path
}

/// A message of the recording with the time its chunk arrived (µs since the recording
/// started).
type Stamped = (u64, Msg);

/// The messages in the host's recording at `path` so far (it may be growing: a chunk cut
/// short ends the read), each stamped with its chunk's time.
fn recorded(path: &Path) -> Vec<Stamped> {
    let Ok(file) = std::fs::File::open(path) else {
        return Vec::new();
    };
    let mut reader = ReplayReader::new(BufReader::new(file)).unwrap();
    let mut dec = Decoder::new();
    let mut out = Vec::new();
    while let Ok(Some(Piece::Bytes { t_us, data })) = reader.next_piece() {
        let t = t_us.expect("a recording: its chunks are timed");
        // A packet cut by a restart is skipped: the link would reject it too.
        out.extend(dec.feed(&data).filter_map(Result::ok).map(|m| (t, m)));
    }
    out
}

fn frames(msgs: &[Stamped]) -> impl Iterator<Item = &trax_wire::Frame> {
    msgs.iter().filter_map(|(_, m)| match m {
        Msg::Frame(f) => Some(f),
        _ => None,
    })
}

/// The messages of each box's connection in `msgs`: a box numbers its frames from 0, so a
/// restart is where the frame numbers fall, and the restarted box's connection starts with
/// the last Hello before its first frame (its greeting; the old box's last Hello comes
/// before it). `None` when there is no Hello between the two boxes' frames.
fn split_at_restart(msgs: &[Stamped]) -> Option<Vec<&[Stamped]>> {
    let frame_at: Vec<(usize, u32)> = msgs
        .iter()
        .enumerate()
        .filter_map(|(k, (_, m))| match m {
            Msg::Frame(f) => Some((k, f.seq)),
            _ => None,
        })
        .collect();
    let mut starts = vec![0];
    for w in frame_at.windows(2) {
        let ((last, seq_a), (first, seq_b)) = (w[0], w[1]);
        if seq_b < seq_a {
            starts.push(
                (last + 1..first)
                    .rev()
                    .find(|&k| matches!(msgs[k].1, Msg::Hello(_)))?,
            );
        }
    }
    Some(
        starts
            .iter()
            .zip(starts.iter().skip(1).chain([&msgs.len()]))
            .map(|(&a, &b)| &msgs[a..b])
            .collect(),
    )
}

/// Capture time (s) from the first to the last frame of `msgs`.
fn frame_span_s(msgs: &[Stamped]) -> f64 {
    let mut f = frames(msgs);
    match (f.next(), f.last()) {
        (Some(a), Some(b)) => b.capture_us.saturating_sub(a.capture_us) as f64 / 1e6,
        _ => 0.0,
    }
}

/// Waits (at most `limit`) until the `box_k`-th box's stream in the recording spans `span_s`
/// of capture time; fails early, saying so, if the game ends first.
fn wait_recorded(path: &Path, game: &mut Proc, box_k: usize, span_s: f64, limit: Duration) {
    let deadline = Instant::now() + limit;
    loop {
        let msgs = recorded(path);
        let Some(parts) = split_at_restart(&msgs) else {
            panic!("the restarted box's frames came without a Hello before them");
        };
        if parts.get(box_k).is_some_and(|p| frame_span_s(p) >= span_s) {
            return;
        }
        assert!(
            !game.ended(),
            "the game ended before box {} had sent {span_s} s of frames ({} messages \
             recorded): raise HOST_SECONDS",
            box_k + 1,
            msgs.len()
        );
        assert!(
            Instant::now() < deadline,
            "box {} sent the game less than {span_s} s of frames within {limit:?} ({} \
             messages recorded, {} frames)",
            box_k + 1,
            msgs.len(),
            frames(&msgs).count()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// `traxbox run --source sim --sink SINK`, once it says where it listens; and its port.
fn start_box(traxbox: &Path, sink: &str) -> (Proc, u16) {
    let mut p = Proc::spawn(
        "traxbox",
        Command::new(traxbox).args(["run", "--source", "sim", "--sink", sink]),
        false,
    );
    let prefix = "traxbox: listening on tcp:";
    let k = p.line_after(0, prefix, Duration::from_secs(30));
    let addr: std::net::SocketAddr = p.seen[k].trim_start_matches(prefix).parse().unwrap();
    assert_eq!(addr.ip().to_string(), "127.0.0.1", "{}", p.seen[k]);
    assert_ne!(addr.port(), 0, "port 0 takes a free port");
    (p, addr.port())
}

/// Reads DIR/summary.json.
fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// The last frame of a box's stream: it sees the whole default board scene, with poses.
fn check_sees_the_board(part: &[Stamped], which: &str) {
    let last = frames(part).last().unwrap();
    let ids: Vec<u16> = last
        .tags
        .iter()
        .filter(|t| t.planar.is_some())
        .map(|t| u16::from(t.id))
        .collect();
    let roles = board_config::Profile::default().tags;
    let wanted = [roles.board_ul, roles.board_ur, roles.board_lr, roles.start];
    assert!(
        ids.len() >= 12 && wanted.iter().all(|w| ids.contains(w)),
        "{which}: the last frame (seq {}) has planar poses for {ids:?}",
        last.seq
    );
    let board = part
        .iter()
        .rev()
        .find_map(|(_, m)| match m {
            Msg::Board(b) => Some(b),
            _ => None,
        })
        .unwrap_or_else(|| panic!("{which}: no Board message"));
    assert!(
        board_error_mm(board) < 2.0,
        "{which}: board corners {:?}",
        board.corners
    );
}

#[test]
fn the_game_plays_the_box_over_tcp_through_a_restart_and_replays_the_recording() {
    let traxbox = binary("traxbox");
    let trax_game = binary("trax-game");
    let started = Instant::now();
    let dir = std::env::temp_dir().join(format!("trax-tcp-processes-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let profile = dir.join("game.toml");
    std::fs::write(&profile, PROFILE).unwrap();
    let stream = dir.join("game.trxrec");
    let (live_dir, replay_dir) = (dir.join("live"), dir.join("replay"));

    let (mut first_box, port) = start_box(&traxbox, "tcp:127.0.0.1:0");
    let link = format!("tcp:127.0.0.1:{port}");
    let mut game = Proc::spawn(
        "trax-game",
        Command::new(&trax_game)
            .args(["--port", &link, "--headless", "--seed", "7"])
            .arg("--seconds")
            .arg(HOST_SECONDS.to_string())
            .arg("--profile")
            .arg(&profile)
            .arg("--record")
            .arg(&live_dir)
            .arg("--record-stream")
            .arg(&stream),
        false,
    );
    let game_started = Instant::now();
    let connected = format!("trax link {link}: connected to 127.0.0.1:{port}");
    let first = game.line_after(0, &connected, Duration::from_secs(10));

    // The game gets the box's frames: it finds the board and a game starts.
    wait_recorded(&stream, &mut game, 0, FIRST_BOX_S, Duration::from_secs(20));

    // The box dies (kill -9) and is started again on the same port.
    first_box.kill();
    let lost = game.line_after(
        first,
        &format!("trax link {link}: lost ("),
        Duration::from_secs(5),
    );
    let (mut second_box, again) = start_box(&traxbox, &format!("tcp:127.0.0.1:{port}"));
    assert_eq!(again, port, "the restarted box listens where it did");

    // The game connects again by itself and gets frames again.
    let back = game.line_after(lost, &connected, Duration::from_secs(10));
    game.line_after(
        back,
        &format!("trax link {link}: reopened"),
        Duration::from_secs(1),
    );
    wait_recorded(&stream, &mut game, 1, SECOND_BOX_S, Duration::from_secs(10));
    let game_limit = Duration::from_secs_f64(HOST_SECONDS) + Duration::from_secs(20);
    game.succeed(game_limit.saturating_sub(game_started.elapsed()));
    let live_s = game_started.elapsed().as_secs_f64();
    assert!(
        game.seen
            .iter()
            .any(|l| l == "trax-game: seed 7 (replay this deal with --seed 7)"),
        "{:#?}",
        game.seen
    );
    second_box.kill();

    // The recording: a Hello first on each connection, the whole board in both.
    let msgs = recorded(&stream);
    let parts = split_at_restart(&msgs)
        .expect("a Hello from the restarted box between the two boxes' frames");
    assert_eq!(parts.len(), 2, "one restart: {} parts", parts.len());
    for (k, part) in parts.iter().enumerate() {
        let which = format!("box {}", k + 1);
        assert!(
            matches!(part[0].1, Msg::Hello(_)),
            "{which}: the connection starts with {:?}, not Hello",
            part[0].1
        );
        check_sees_the_board(part, &which);
    }
    let (first_frames, second_frames) = (frames(parts[0]).count(), frames(parts[1]).count());
    let recorded_frames = (first_frames + second_frames) as u64;
    println!(
        "recorded {} messages: {first_frames} frames from the first box, {second_frames} from \
         the restarted one; {:.0} ms from the first box's last message to the second's Hello",
        msgs.len(),
        (parts[1][0].0 - parts[0].last().unwrap().0) as f64 / 1000.0
    );

    // The game's summary: it played, counted one reconnection, and took the frames it
    // recorded (all but the last few, which it may not have polled before its end).
    let live = summary(&live_dir);
    println!("live summary: {live}");
    let link_counters = &live["link"];
    assert_eq!(live["seed"], 7);
    // Once for the restart; a connection the dying box's kernel took into its backlog
    // just before its listening socket closed is reset, and counts once more.
    let reconnects = link_counters["reconnects"].as_u64().unwrap();
    let reopened = game
        .seen
        .iter()
        .filter(|l| l.ends_with(": reopened"))
        .count();
    assert!(
        (1..=3).contains(&reconnects) && reconnects == reopened as u64,
        "{reconnects} reconnects, {reopened} said: {live}"
    );
    assert!(
        link_counters["rejected_crc"] == 0 && link_counters["rejected_version"] == 0,
        "{live}"
    );
    assert_eq!(link_counters["queue_full"], 0, "{live}");
    assert_eq!(live["board_seen"], true, "{live}");
    assert!(live["board"]["cols"].as_u64() > Some(0), "{live}");
    assert!(
        live["games_started"].as_u64() >= Some(1),
        "no game started: {live}"
    );
    assert!(live["pngs"].as_u64() >= Some(1), "{live}");
    let live_frames = live["frames"].as_u64().unwrap();
    let counted = link_counters["frames_ok"].as_u64().unwrap();
    assert!(
        live_frames > first_frames as u64 && live_frames <= counted && counted <= recorded_frames,
        "the game took {live_frames} frames, its link counted {counted}, the recording holds \
         {recorded_frames} ({first_frames} before the restart)"
    );

    // `trax-game --replay FILE --link-stats` and `trax-game --replay FILE` read all of it.
    let mut stats = Proc::spawn(
        "trax-game --link-stats",
        Command::new(&trax_game)
            .arg("--replay")
            .arg(&stream)
            .arg("--link-stats"),
        true,
    );
    let stats: serde_json::Value =
        serde_json::from_str(&stats.succeed(Duration::from_secs(20))).unwrap();
    println!("link stats: {stats}");
    assert_eq!(stats["format"], "recording", "{stats}");
    assert_eq!(stats["recording_damaged"], false, "{stats}");
    assert_eq!(stats["frames_ok"], recorded_frames, "{stats}");
    assert!(
        stats["rejected"].as_u64() <= Some(1),
        "only a packet cut by the kill: {stats}"
    );

    let mut replay = Proc::spawn(
        "trax-game --replay",
        Command::new(&trax_game)
            .arg("--replay")
            .arg(&stream)
            .args(["--headless", "--seed", "7"])
            .arg("--profile")
            .arg(&profile)
            .arg("--record")
            .arg(&replay_dir),
        false,
    );
    // Paced as recorded: as long as the live game, less the silences over 2 s.
    replay.succeed(Duration::from_secs_f64(live_s) + Duration::from_secs(20));
    let replayed = summary(&replay_dir);
    println!("replay summary: {replayed}");
    assert_eq!(replayed["frames"], recorded_frames, "{replayed}");
    assert_eq!(replayed["link"]["frames_ok"], recorded_frames, "{replayed}");
    assert_eq!(replayed["link"]["reconnects"], 0, "{replayed}");
    assert_eq!(replayed["board"], live["board"], "{replayed}");
    assert!(replayed["games_started"].as_u64() >= Some(1), "{replayed}");

    println!("took {:.1} s", started.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn dep_info_lists_each_source_once_with_escaped_spaces() {
    let text = "/t/debug/traxbox: /w/a.rs /w/my\\ dir/b.rs\n\n/w/a.rs:\n/w/my\\ dir/b.rs:\n";
    assert_eq!(
        dep_info_files(text),
        [PathBuf::from("/w/a.rs"), PathBuf::from("/w/my dir/b.rs")]
    );
    let windows = "C:\\t\\debug\\traxbox.exe: C:\\w\\a.rs\n";
    assert_eq!(dep_info_files(windows), [PathBuf::from("C:\\w\\a.rs")]);
}

#[test]
fn the_build_command_names_the_profile_of_the_target_directory() {
    assert_eq!(
        build_command(Path::new("target/debug")),
        "cargo build -p traxbox -p host-game"
    );
    assert_eq!(
        build_command(Path::new("target/release")),
        "cargo build --release -p traxbox -p host-game"
    );
    assert_eq!(
        build_command(Path::new("target/board")),
        "cargo build --profile board -p traxbox -p host-game"
    );
}
