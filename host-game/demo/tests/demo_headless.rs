//! The headless demo end to end through the binary: simulator -> tracker -> wire -> TCP ->
//! link -> table model -> game -> renderer, with simulated time, plus the recorded stream;
//! and the demo's command line.
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

#[path = "../../tests/cli_common.rs"]
mod cli_common;

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_trax-demo"))
}

#[test]
fn twenty_second_demo_starts_a_game_and_records_pngs_and_stream() {
    let dir = std::env::temp_dir().join(format!("trax-demo-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let stream = dir.join("stream.trxrec");
    std::fs::create_dir_all(&dir).unwrap();
    let out = bin()
        .args(["--headless", "--seconds", "20", "--record"])
        .arg(&dir)
        .arg("--record-stream")
        .arg(&stream)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let s: serde_json::Value = serde_json::from_str(&text).unwrap();
    // 20 simulated seconds at 30 fps, every frame through the link.
    assert_eq!(s["frames"], 600, "{text}");
    assert_eq!(s["link"]["frames_ok"], 600, "{text}");
    assert_eq!(s["link"]["rejected_crc"], 0);
    assert_eq!(s["board_seen"], true, "{text}");
    // 420 x 300 mm between the board tag centres, 60 mm tiles.
    let cols = s["board"]["cols"].as_u64().unwrap();
    let rows = s["board"]["rows"].as_u64().unwrap();
    assert!((6..=7).contains(&cols) && (4..=5).contains(&rows), "{text}");
    assert!(s["games_started"].as_u64().unwrap() >= 1, "{text}");
    let g = &s["games"][0];
    assert!(g["time_s"].as_f64().unwrap() > 3.0, "{text}");
    // One PNG per 2 s and a last one.
    let mut pngs: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    pngs.sort();
    assert_eq!(pngs.len(), 11, "{pngs:?}");
    // The last frame shows the train and track colours.
    let img = image::open(pngs.last().unwrap()).unwrap().to_rgb8();
    let count = |c: [u8; 3]| img.pixels().filter(|p| p.0 == c).count();
    assert!(count(host_game::render::TRAIN) > 50, "train pixels");
    assert!(count(host_game::render::TRACK) > 200, "track pixels");
    // The saved stream replays to the same frame count, undamaged.
    let st = serde_json::to_value(host_game::link::link_stats(&stream).unwrap()).unwrap();
    assert_eq!(st["frames_ok"], 600, "{st}");
    assert_eq!(st["rejected"], 0, "{st}");
    assert_eq!(st["format"], "recording");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn old_demo_flag_is_accepted_and_the_same_seed_plays_the_same_games() {
    // `--demo` from scripts written for `trax-game --demo` is a no-op: both runs are the
    // same deterministic stepped demo.
    let run = |extra: &[&str]| {
        let out = bin()
            .args(["--headless", "--seconds", "4", "--seed", "77"])
            .args(extra)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(out.status.success(), "{err}");
        assert!(err.contains("trax-demo: seed 77"), "{err}");
        let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        s
    };
    let a = run(&[]);
    let b = run(&["--demo"]);
    assert_eq!(a["frames"], 120, "{a}");
    assert_eq!(a["seed"], 77);
    assert_eq!(a["frames"], b["frames"]);
    assert_eq!(a["board"], b["board"]);
    assert_eq!(a["games"], b["games"]);
}

#[test]
fn command_line_errors_are_clear() {
    // A window without a display says how to run headless (only X11/Wayland systems can
    // lack one; Windows and macOS always open the window).
    #[cfg(all(unix, not(target_os = "macos")))]
    cli_common::window_without_a_display_says_how_to_run_headless(bin().args(["--seconds", "1"]));
    let out = bin()
        .args(["--headless", "--seconds", "NaN"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--seconds NaN"));
    // A profile whose roles the printed demo set does not have is refused, naming the file.
    let dir = std::env::temp_dir().join(format!("trax-demo-roles-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("other.toml");
    std::fs::write(&p, "[tags]\nstart = 20\n").unwrap();
    let out = bin()
        .args(["--headless", "--seconds", "1", "--profile"])
        .arg(&p)
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("other.toml") && err.contains("start tag 3") && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn demo_reads_the_profile_and_the_box_hello_overrides_its_tag_size() {
    // The profile says 40 mm tags (48 mm tiles); the virtual box renders the simulator's
    // 50 mm tags and says so in its Hello, which wins: 60 mm tiles, and a note naming the key.
    let dir = std::env::temp_dir().join(format!("trax-demo-profile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("small.toml");
    std::fs::write(&p, "[tags]\ntag_mm = 40.0\n[game]\ncarry_timeout_s = 3.0\n").unwrap();
    let out = bin()
        .args(["--headless", "--seconds", "4", "--seed", "5", "--profile"])
        .arg(&p)
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("the box's tags are 50 mm (Hello): tiles of 60 mm, not 48 mm")
            && err.contains("tag_mm = 50"),
        "{err}"
    );
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(s["frames"], 120, "{s}");
    // 420 x 300 mm between the board tag centres in 60 mm tiles, as with the default profile.
    let cols = s["board"]["cols"].as_u64().unwrap_or(0);
    let rows = s["board"]["rows"].as_u64().unwrap_or(0);
    assert!((6..=7).contains(&cols) && (4..=5).contains(&rows), "{s}");
}

/// Runs `trax-demo --setup --headless --seconds N --record DIR`; its summary and PNGs.
fn setup_run(seconds: &str, tag: &str) -> (serde_json::Value, Vec<std::path::PathBuf>, String) {
    let dir = std::env::temp_dir().join(format!("trax-demo-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = bin()
        .args([
            "--setup",
            "--headless",
            "--seed",
            "3",
            "--seconds",
            seconds,
            "--record",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let mut pngs: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    pngs.sort();
    let keep = std::env::temp_dir().join(format!("trax-demo-{tag}-last.png"));
    if let Some(last) = pngs.last() {
        let _ = std::fs::copy(last, &keep);
    }
    let _ = std::fs::remove_dir_all(&dir);
    (s, pngs, err)
}

#[test]
fn setup_view_runs_headless_and_records_pngs() {
    // 4 s are too short for a 320 x 240 preview (about 12 s at 115200 baud): the view waits
    // for one and says so; the run, its frames and its PNGs are those of the game.
    let (s, pngs, err) = setup_run("4", "setup");
    assert_eq!(s["frames"], 120, "{s}");
    assert_eq!(s["link"]["rejected_crc"], 0, "{s}");
    assert_eq!(s["link"]["rejected_malformed"], 0, "{s}");
    assert!(s["previews"]["complete"].is_u64(), "{s}");
    assert_eq!(pngs.len(), 3, "{pngs:?}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn setup_view_shows_the_simulators_real_frame_through_the_virtual_box() {
    let (s, _, _) = setup_run("20", "setup-e2e");
    assert!(s["previews"]["complete"].as_u64().unwrap() >= 1, "{s}");
    assert!(s["previews"]["setups"].as_u64().unwrap() >= 1, "{s}");
    // The last PNG's large preview is the sim frame (grey table, dark tags), not the
    // schematic's background colour.
    // setup_run keeps a copy of the last PNG (the run's directory is removed).
    let last = std::env::temp_dir().join("trax-demo-setup-e2e-last.png");
    let img = image::open(&last).unwrap().to_rgb8();
    let (mut grey, mut schematic, mut n) = (0u32, 0u32, 0u32);
    for y in 80..560 {
        for x in 20..650 {
            let p = img.get_pixel(x, y).0;
            n += 1;
            grey += u32::from(p[0] == p[1] && p[1] == p[2] && p[0] > 100);
            schematic += u32::from(p == host_game::render::BACKGROUND);
        }
    }
    assert!(
        f64::from(grey) / f64::from(n) > 0.5,
        "{grey} of {n} table-grey pixels"
    );
    assert_eq!(schematic, 0);
}
