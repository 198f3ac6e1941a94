//! `traxbox doctor --preview FILE.png`: the binary looks through the simulator, writes the
//! annotated frame and prints the figures and every problem's sentence; problems are advice
//! (exit 0), a source that cannot be opened is exit 2 with one clear line.
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::path::PathBuf;
use std::process::{Command, Output};

fn traxbox(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_traxbox"))
        .args(args)
        .output()
        .expect("the test binary runs")
}

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("traxbox-doctor-{}-{name}", std::process::id()))
}

/// Runs `doctor --preview` with `extra` arguments; returns stdout and the PNG's size.
fn preview(name: &str, extra: &[&str]) -> (String, (u32, u32)) {
    let file = tmp(name);
    let _ = std::fs::remove_file(&file);
    let path = file.to_str().unwrap();
    let mut args = vec!["doctor", "--preview", path];
    args.extend_from_slice(extra);
    let out = traxbox(&args);
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{args:?}: {stdout}\n{stderr}");
    let img = image::open(&file).expect("the PNG was written and decodes");
    let size = (img.width(), img.height());
    let _ = std::fs::remove_file(&file);
    println!("{args:?} -> {}x{}:\n{stdout}", size.0, size.1);
    (stdout, size)
}

#[test]
fn the_default_sim_board_has_no_problem() {
    let (out, (w, h)) = preview("good.png", &["--source", "sim"]);
    assert_eq!(w, 640);
    assert!(h >= 480, "height {h}");
    assert!(!out.lines().any(|l| l.starts_with("problem:")), "{out}");
    assert!(out.contains("no problem: the box is set up well"), "{out}");
    assert!(out.contains("board UL ok UR ok LR ok"), "{out}");
    // The summary names the tags found: the default board shows 15 or 16 of its 16.
    let tags: u32 = out
        .lines()
        .find_map(|l| l.split(" tags,").next().and_then(|n| n.trim().parse().ok()))
        .expect("a summary line");
    assert!((15..=16).contains(&tags), "{tags} tags: {out}");
}

#[test]
fn a_defocused_sim_lens_and_a_lamp_are_named() {
    let (out, (w, h)) = preview("blur.png", &["--source", "sim", "--sim-defocus", "3"]);
    assert_eq!(w, 640);
    // One panel line per wrapped sentence: the picture is taller than the good one.
    assert!(h > 480 + 24, "height {h}");
    assert!(
        out.lines()
            .any(|l| l.starts_with("problem: the camera is out of focus")),
        "{out}"
    );
    let (out, _) = preview(
        "spot.png",
        &["--source", "sim:direct_spot", "--frames", "3"],
    );
    assert!(
        out.lines()
            .any(|l| l.starts_with("problem: the picture is over-exposed")),
        "{out}"
    );
}

#[test]
fn a_source_that_cannot_be_opened_is_exit_2_with_the_fix() {
    let file = tmp("none.png");
    for (source, want) in [
        ("dir:/nonexistent-traxbox-frames", "pass --source dir:PATH"),
        ("sim:nosuchscene", "valid names are"),
        ("bogus", "use v4l:/dev/videoN, sim"),
    ] {
        let out = traxbox(&[
            "doctor",
            "--preview",
            file.to_str().unwrap(),
            "--source",
            source,
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{source}: {err}");
        let lines: Vec<&str> = err.lines().collect();
        assert_eq!(lines.len(), 1, "{source}: {err}");
        assert!(lines[0].starts_with("traxbox: error: "), "{err}");
        assert!(lines[0].contains(want), "{source}: {err}");
        assert!(!file.exists(), "no PNG without a frame");
    }
}
