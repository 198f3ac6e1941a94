//! Not a test: what the host's binaries (trax-game here, trax-demo in host-game/demo/tests)
//! must do on the same mistakes (included with `#[path]`).
#![allow(dead_code)]
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::process::Command;

/// Runs `cmd` (a window mode) with no display and checks the one clear line it must end
/// with: exit 1, "no display found" and the headless command, no panic.
pub fn window_without_a_display_says_how_to_run_headless(cmd: &mut Command) {
    let out = cmd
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
