//! The trax-game command line: clear errors, never a panic. (The demo's own command line is
//! tested in host-game/demo/tests.)
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

#[path = "cli_common.rs"]
mod cli_common;

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_trax-game"))
}

#[test]
fn the_old_demo_flag_names_the_new_command() {
    for args in [&["--demo"][..], &["--demo", "--headless", "--seconds", "5"]] {
        let out = bin().args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(1));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("cargo run --release -p trax-demo") && !err.contains("panicked"),
            "{err}"
        );
    }
}

// Only X11/Wayland systems can lack a display; Windows and macOS always open the window.
#[cfg(all(unix, not(target_os = "macos")))]
#[test]
fn window_mode_without_a_display_says_how_to_run_headless() {
    cli_common::window_without_a_display_says_how_to_run_headless(bin().args([
        "--replay",
        "/nonexistent/x.bin",
        "--seconds",
        "1",
    ]));
}

#[test]
fn link_stats_of_a_missing_file_is_a_clear_error_and_of_garbage_is_zero() {
    let out = bin()
        .args(["--replay", "/nonexistent/stream.bin", "--link-stats"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/stream.bin"), "{err}");

    let path = std::env::temp_dir().join(format!("garbage-{}.bin", std::process::id()));
    std::fs::write(&path, [0x13u8, 0x37, 0x00, 0xff, 0xfe, 0x00, 0x42]).unwrap();
    let out = bin()
        .arg("--replay")
        .arg(&path)
        .arg("--link-stats")
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&path);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["frames_ok"], 0);
    assert_eq!(v["rejected"], 3, "{v}");
}

#[test]
fn no_source_and_bad_seconds_are_named() {
    let out = bin().arg("--headless").output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        err.contains("choose a source") && err.contains("-p trax-demo"),
        "{err}"
    );
    let out = bin()
        .args([
            "--headless",
            "--replay",
            "/nonexistent/x.bin",
            "--seconds",
            "NaN",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--seconds"));
}

#[test]
fn headless_replay_of_a_raw_stream_ends_with_the_file() {
    // Two frames in the raw wire format, as `traxbox run --sink file:PATH` writes them.
    let mut bytes = Vec::new();
    for seq in 0..2u32 {
        let f = trax_wire::Msg::Frame(trax_wire::Frame {
            seq,
            capture_us: u64::from(seq) * 33_333,
            processing_us: 1000,
            tags: trax_wire::heapless::Vec::new(),
        });
        trax_wire::write_msg(&mut bytes, &f).unwrap();
    }
    let dir = std::env::temp_dir().join(format!("trax-replay-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("raw.bin");
    std::fs::write(&path, &bytes).unwrap();
    let out = bin()
        .arg("--headless")
        .arg("--replay")
        .arg(&path)
        .arg("--record")
        .arg(dir.join("rec"))
        .arg("--seconds")
        .arg("5")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("rec/summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["frames"], 2, "{s}");
    assert_eq!(s["games_started"], 0);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs a headless replay of an empty stream (nothing to play, ends at once) with `args`
/// and returns the seed the binary printed.
fn launch_seed(args: &[&str]) -> u64 {
    let path = std::env::temp_dir().join(format!("trax-empty-{}.bin", std::process::id()));
    std::fs::write(&path, []).unwrap();
    let out = bin()
        .arg("--headless")
        .arg("--replay")
        .arg(&path)
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{err}");
    let seed = err
        .lines()
        .find_map(|l| l.strip_prefix("trax-game: seed "))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|n| n.parse().ok());
    seed.unwrap_or_else(|| panic!("no seed printed: {err}"))
}

/// The first three deals a game with `seed` makes, as the host's game plays them.
fn first_deals(seed: u64) -> Vec<Vec<(u16, host_game::game::TrackKind)>> {
    use host_game::game::{
        BoardCorners, Event, Game, GameConfig, LinkState, Phase, TagInput, TickInput, Vec2,
    };
    let mut game = Game::new(GameConfig {
        seed,
        start_hold_s: 0.1,
        station_wait_s: 0.0,
        ..GameConfig::default()
    })
    .unwrap();
    let board = BoardCorners::from_three(
        Vec2::new(0.0, 0.0),
        Vec2::new(600.0, 0.0),
        Vec2::new(600.0, 400.0),
    );
    let start = [TagInput::seen(3, 0, 300.0, 200.0, 0.0)];
    let mut deals = Vec::new();
    for _ in 0..(60 * 60) {
        // Shown until the game ends, then away for a second, then shown again.
        let away = matches!(game.state().phase, Phase::Over { .. }) && !game.state().start_armed;
        let tags: &[TagInput] = if away { &[] } else { &start };
        let ev = game.step(&TickInput {
            tags,
            board: Some(board),
            link: LinkState::Connected,
        });
        if ev.contains(&Event::GameStarted) {
            deals.push(game.state().dealt.clone());
            if deals.len() == 3 {
                break;
            }
        }
    }
    assert_eq!(deals.len(), 3);
    deals
}

#[test]
fn two_launches_without_seed_deal_differently_and_print_the_seed() {
    let a = launch_seed(&[]);
    let b = launch_seed(&[]);
    assert_ne!(a, b, "two launches drew the same seed");
    assert_ne!(first_deals(a), first_deals(b));
    // The printed seed replays: --seed N prints N.
    assert_eq!(launch_seed(&["--seed", "1234"]), 1234);
    assert_eq!(first_deals(1234), first_deals(1234));
}

#[test]
fn profile_errors_name_the_file_and_the_key() {
    let dir = std::env::temp_dir().join(format!("trax-profile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |text: &str| {
        let p = dir.join("p.toml");
        std::fs::write(&p, text).unwrap();
        let out = bin()
            .args(["--headless", "--replay", "/nonexistent/x.bin", "--profile"])
            .arg(&p)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1));
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(!err.contains("panicked"), "{err}");
        err
    };
    let e = run("[game]\nstart_trigger = \"whenever\"\n");
    assert!(e.contains("p.toml:2:") && e.contains("track_ahead"), "{e}");
    let e = run("[tags]\ntrack = [4, 5, 6]\n");
    assert!(
        e.contains("p.toml") && e.contains("tags.track") && e.contains("game.deck"),
        "{e}"
    );
    let out = bin()
        .args([
            "--headless",
            "--replay",
            "/nonexistent/x.bin",
            "--profile",
            "/nonexistent/p.toml",
        ])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains("/nonexistent/p.toml: cannot read the profile"),
        "{e}"
    );
    // A shipped profile is accepted (then the missing replay file is the error).
    let shipped = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../board-config/profiles/rpi4-usb-webcam.toml"
    );
    let out = bin()
        .args([
            "--headless",
            "--replay",
            "/nonexistent/x.bin",
            "--profile",
            shipped,
        ])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains("replay file /nonexistent/x.bin does not exist"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn setup_view_of_a_replay_writes_the_preview_and_the_problem_sentences_to_pngs() {
    // A stream with one Frame, a 320 x 240 preview (a vertical gradient) and a Setup
    // saying the lower-right board tag is out of view, as `--setup` would receive it.
    use trax_wire::{BoardCorner, Msg, Setup, SetupProblem};
    let mut bytes = Vec::new();
    let f = Msg::Frame(trax_wire::Frame {
        seq: 0,
        capture_us: 0,
        processing_us: 1000,
        tags: trax_wire::heapless::Vec::new(),
    });
    trax_wire::write_msg(&mut bytes, &f).unwrap();
    let img: Vec<u8> = (0..320 * 240)
        .map(|i| (20 + (i / 320) * 200 / 240) as u8)
        .collect();
    let mut enc = trax_wire::PreviewEncoder::new(img.clone(), 320, 240, 1, 0).unwrap();
    while let Some(c) = enc.next_chunk() {
        trax_wire::write_msg(&mut bytes, &Msg::PreviewChunk(c)).unwrap();
    }
    let mut problems = trax_wire::heapless::Vec::new();
    let _ = problems.push(SetupProblem::BoardTagMissing {
        corner: BoardCorner::LowerRight,
        id: 2,
    });
    let setup = Setup {
        seq: 0,
        blur_centi_px: Some(90),
        clipped_white_permille: 0,
        clipped_black_permille: 0,
        p99: 215,
        paper: None,
        histogram_permille: [62; 16],
        board_seen: [true, true, false],
        tags_seen: 2,
        problems,
    };
    trax_wire::write_msg(&mut bytes, &Msg::Setup(setup)).unwrap();
    let dir = std::env::temp_dir().join(format!("trax-setup-replay-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("raw.bin");
    std::fs::write(&path, &bytes).unwrap();
    let rec = dir.join("rec");
    let out = bin()
        .args(["--setup", "--headless", "--replay"])
        .arg(&path)
        .arg("--record")
        .arg(&rec)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rec.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["previews"]["complete"], 1, "{s}");
    assert_eq!(s["previews"]["setups"], 1, "{s}");
    let png = image::open(rec.join("frame-0000.png")).unwrap().to_rgb8();
    let _ = std::fs::remove_dir_all(&dir);
    // Without optics the preview fills the set-up area by its own shape (8, 72.5, 660 x
    // 495 of a 1024 x 640 frame): the gradient shows row for row.
    let mut worst = 0i32;
    for j in (10..230).step_by(20) {
        let y = 72.5 + (j as f32 + 0.5) * 495.0 / 240.0;
        let p = png.get_pixel(338, y as u32).0;
        let want = img[j * 320 + 160];
        assert!(p[0] == p[1] && p[1] == p[2], "{p:?}");
        worst = worst.max((i32::from(p[0]) - i32::from(want)).abs());
    }
    assert!(worst <= 1, "grey off by {worst}");
    // The problem's sentence is drawn in the problem colour (the HUD's NEXT yellow) in
    // the panel.
    let yellow = (680..1024)
        .flat_map(|x| (0..640).map(move |y| (x, y)))
        .filter(|&(x, y)| png.get_pixel(x, y).0 == host_game::render::NEXT)
        .count();
    assert!(yellow > 500, "{yellow} sentence pixels");
}

#[test]
fn the_profiles_link_gives_port_and_baud_and_the_flags_override_them() {
    let p = std::env::temp_dir().join(format!("trax-link-{}.toml", std::process::id()));
    std::fs::write(&p, "[link]\nport = \"/dev/ttyNOSUCH7\"\nbaud = 115200\n").unwrap();
    // A port that is not there is waited for; --seconds 0 ends the run at once.
    let run = |extra: &[&str]| {
        let out = bin()
            .args(["--headless", "--seconds", "0", "--profile"])
            .arg(&p)
            .args(extra)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(out.status.success() && !err.contains("panicked"), "{err}");
        err
    };
    let e = run(&[]);
    assert!(
        e.contains("trax-game: /dev/ttyNOSUCH7 at 115200 baud (the box's rate in the profile)"),
        "{e}"
    );
    let e = run(&["--port", "/dev/ttyNOSUCH8", "--baud", "57600"]);
    assert!(
        e.contains("trax-game: /dev/ttyNOSUCH8 at 57600 baud (--baud)"),
        "{e}"
    );
    let _ = std::fs::remove_file(&p);
    let out = bin()
        .args(["--headless", "--seconds", "0", "--port", "/dev/ttyNOSUCH9"])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    let default = format!(
        "/dev/ttyNOSUCH9 at {} baud (the box's default rate)",
        board_config::DEFAULT_BAUD
    );
    assert!(out.status.success() && e.contains(&default), "{e}");
}
