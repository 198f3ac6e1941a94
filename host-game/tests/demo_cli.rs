//! The trax-game command line: clear errors, never a panic.

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_trax-game"))
}

#[test]
fn window_mode_without_a_display_says_how_to_run_headless() {
    let out = bin()
        .args(["--demo", "--seconds", "1"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no display found") && err.contains("--headless --record DIR"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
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
    assert!(String::from_utf8_lossy(&out.stderr).contains("choose a source"));
    let out = bin()
        .args(["--headless", "--demo", "--seconds", "NaN"])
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
